#include "tpgmm/model.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "tpgmm/error.hpp"

namespace tpgmm {

Model::Model(Eigen::Index K, Eigen::Index P, Eigen::Index D)
    : K_(K), P_(P), D_(D), priors_(Eigen::VectorXd::Constant(K, 1.0 / static_cast<double>(K))) {
  mu_.assign(static_cast<std::size_t>(K * P), Eigen::VectorXd::Zero(D + 1));
  sigma_.assign(static_cast<std::size_t>(K * P), Eigen::MatrixXd::Identity(D + 1, D + 1));
}

bool Model::operator==(const Model& o) const {
  return K_ == o.K_ && P_ == o.P_ && D_ == o.D_ && priors_ == o.priors_ && mu_ == o.mu_ &&
         sigma_ == o.sigma_;
}

double Model::max_relative_difference(const Model& o) const {
  if (K_ != o.K_ || P_ != o.P_ || D_ != o.D_) return INFINITY;
  double worst = 0.0;
  auto upd = [&worst](double a, double b, double scale) {
    worst = std::max(worst, std::abs(a - b) / std::max(scale, 1e-300));
  };
  const double ps = o.priors_.cwiseAbs().maxCoeff();
  for (Eigen::Index i = 0; i < K_; ++i) upd(priors_[i], o.priors_[i], ps);
  for (std::size_t q = 0; q < mu_.size(); ++q) {
    const double ms = o.mu_[q].cwiseAbs().maxCoeff();
    for (Eigen::Index r = 0; r < mu_[q].size(); ++r) upd(mu_[q][r], o.mu_[q][r], ms);
    const double ss = o.sigma_[q].cwiseAbs().maxCoeff();
    for (Eigen::Index r = 0; r < sigma_[q].size(); ++r) {
      upd(sigma_[q].data()[r], o.sigma_[q].data()[r], ss);
    }
  }
  return worst;
}

bool Model::isApprox(const Model& other, double rel) const {
  return max_relative_difference(other) <= rel;
}

void Model::validate(const std::string& where) const {
  if (K_ < 1 || P_ < 1 || D_ < 1) {
    throw InvalidInput(where + ": K, frames and dim must be positive (got K=" + std::to_string(K_) +
                       ", frames=" + std::to_string(P_) + ", dim=" + std::to_string(D_) + ")");
  }
  if (priors_.size() != K_) throw InvalidInput(where + ": priors has wrong length");
  if (!priors_.allFinite()) throw InvalidInput(where + ": priors has a non-finite value");
  for (Eigen::Index i = 0; i < K_; ++i) {
    if (priors_[i] < 0.0 || priors_[i] > 1.0) {
      throw InvalidInput(where + ": priors[" + std::to_string(i + 1) +
                         "] = " + number_text(priors_[i]) + " is outside [0, 1]");
    }
  }
  const double sum = priors_.sum();
  if (std::abs(sum - 1.0) > 1e-9) {
    throw InvalidInput(where + ": priors sum to " + number_text(sum) + ", expected 1");
  }
  for (Eigen::Index j = 0; j < P_; ++j) {
    for (Eigen::Index i = 0; i < K_; ++i) {
      const std::string at =
          "[frame " + std::to_string(j + 1) + "][component " + std::to_string(i + 1) + "]";
      const auto& m = mu(j, i);
      const auto& s = sigma(j, i);
      if (m.size() != D_ + 1) throw InvalidInput(where + ": mu" + at + " has wrong length");
      if (!m.allFinite()) throw InvalidInput(where + ": mu" + at + " has a non-finite value");
      if (s.rows() != D_ + 1 || s.cols() != D_ + 1) {
        throw InvalidInput(where + ": sigma" + at + " is " + shape_text(s.rows(), s.cols()) +
                           ", expected " + shape_text(D_ + 1, D_ + 1));
      }
      if (!s.allFinite()) throw InvalidInput(where + ": sigma" + at + " has a non-finite value");
      const double scale = s.cwiseAbs().maxCoeff();
      if ((s - s.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
        throw InvalidInput(where + ": sigma" + at + " is not symmetric");
      }
      Eigen::LLT<Eigen::MatrixXd> llt(s);
      if (llt.info() != Eigen::Success) {
        throw InvalidInput(where + ": sigma" + at + " is not positive definite");
      }
    }
  }
}

}  // namespace tpgmm
