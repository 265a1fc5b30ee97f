#pragma once
// Eq. 13 of model addition (§4.2): the objective over the targets, the concatenated model (eq. 6)
// and its simplification by a mixing matrix (eq. 7-9), and the objective's exact gradient with
// respect to the mixing matrix. Private to the library (src/incremental/).

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "../reproduce_detail.hpp"
#include "tpgmm/demonstration.hpp"
#include "tpgmm/model.hpp"
#include "tpgmm/reproduce.hpp"

namespace tpgmm::detail {

// Eq. 13 over targets whose frames are constant and were validated once: the optimiser's inner
// loop, free of per-evaluation validation.
class Eq13Targets {
 public:
  Eq13Targets(const std::vector<Demonstration>& targets, Eigen::Index K) {
    for (const auto& d : targets) {
      demos_.push_back(&d);
      std::vector<Frame> f;
      bool constant = true;
      for (const auto& track : d.frames) {
        constant = constant && track.is_constant();
        f.push_back(track.samples.front());
      }
      if (constant) {
        fast_.push_back(std::make_unique<ConstantFramesMean>(f, d.t, K));
      } else {
        fast_.push_back(nullptr);  // time-varying frames take the general path
      }
    }
  }
  double operator()(const Model& model) const {
    double f = 0.0;
    for (std::size_t m = 0; m < demos_.size(); ++m) {
      const Demonstration& d = *demos_[m];
      if (fast_[m]) {
        f += ((*fast_[m])(model)-d.y).rowwise().squaredNorm().sum() /
             static_cast<double>(d.samples());
      } else {
        ReproduceOptions ro;
        ro.covariance = false;
        f += (reproduce(model, d.frames, d.t, ro).mean - d.y).rowwise().squaredNorm().sum() /
             static_cast<double>(d.samples());
      }
    }
    return f;
  }

 private:
  std::vector<const Demonstration*> demos_;
  std::vector<std::unique_ptr<ConstantFramesMean>> fast_;
};

// The concatenated model (eq. 6) and the simplification by a mixing matrix (eq. 7-9) to `K`
// components (default: the existing model's; model addition's --grow asks for more, up to
// K1 + K2).
class Simplifier {
 public:
  Simplifier(const Model& existing, const Model& added, double f1, Eigen::Index K = 0)
      : K_(K > 0 ? K : existing.components()),
        P_(existing.frames()),
        K12_(existing.components() + added.components()),
        beta_(K12_),
        pi_(K_),
        a_(K12_),
        d_(existing.dim() + 1) {
    beta_.head(existing.components()) = f1 * existing.priors();
    beta_.tail(added.components()) = (1.0 - f1) * added.priors();
    for (Eigen::Index j = 0; j < P_; ++j) {
      for (Eigen::Index i = 0; i < K12_; ++i) {
        const bool old = i < existing.components();
        const Model& m = old ? existing : added;
        const Eigen::Index ii = old ? i : i - existing.components();
        theta_.push_back(m.mu(j, ii));
        xi_.push_back(m.sigma(j, ii));
      }
    }
  }

  Eigen::Index rows() const { return K12_; }
  Eigen::Index cols() const { return K_; }
  const Eigen::VectorXd& beta() const { return beta_; }
  const Eigen::VectorXd& theta(Eigen::Index j, Eigen::Index i) const { return theta_[idx(j, i)]; }
  const Eigen::MatrixXd& xi(Eigen::Index j, Eigen::Index i) const { return xi_[idx(j, i)]; }

  // Eq. 7-9 for w ((K1+K2) × K, column-major in `w`). False if a column of w carries no weight
  // (that component would be undefined).
  bool simplify(const double* w, Model& out) const {
    const Eigen::Map<const Eigen::MatrixXd> W(w, K12_, K_);
    pi_.noalias() = W.transpose() * beta_;  // eq. 7
    for (Eigen::Index l = 0; l < K_; ++l) {
      if (!(pi_[l] > 1e-300)) return false;
    }
    out.priors() = pi_ / pi_.sum();  // priors that sum to one, by construction
    for (Eigen::Index l = 0; l < K_; ++l) {
      // Effective weights w_il beta_i / pi_l sum to one for any w >= 0.
      a_ = W.col(l).cwiseProduct(beta_) / pi_[l];
      for (Eigen::Index j = 0; j < P_; ++j) {
        Eigen::VectorXd& mu = out.mu(j, l);
        mu.setZero();
        for (Eigen::Index i = 0; i < K12_; ++i) mu += a_[i] * theta_[idx(j, i)];  // eq. 8
        Eigen::MatrixXd& s = out.sigma(j, l);
        s.setZero();
        for (Eigen::Index i = 0; i < K12_; ++i) {
          if (a_[i] == 0.0) continue;
          // eq. 9, written about the merged mean: sum a_i (Xi_i + (th_i - mu)(th_i - mu)^T).
          d_ = theta_[idx(j, i)] - mu;
          s += a_[i] * xi_[idx(j, i)];
          s.noalias() += a_[i] * d_ * d_.transpose();
        }
        s = 0.5 * (s + s.transpose()).eval();  // exactly symmetric; the outer product is not
      }
    }
    return true;
  }

 private:
  std::size_t idx(Eigen::Index j, Eigen::Index i) const {
    return static_cast<std::size_t>(j * K12_ + i);
  }
  Eigen::Index K_, P_, K12_;
  Eigen::VectorXd beta_;
  mutable Eigen::VectorXd pi_, a_, d_;  // workspaces of simplify()
  std::vector<Eigen::VectorXd> theta_;
  std::vector<Eigen::MatrixXd> xi_;
};

// Eq. 13 and its exact gradient with respect to w, by reverse-mode differentiation through the
// simplification (eq. 7-9), the product of Gaussians (eq. 2) and GMR on time, for targets whose
// frames are constant. Used by the gradient optimizer (lbfgs).
class Eq13Gradient {
 public:
  Eq13Gradient(const Simplifier& simplifier, const std::vector<Demonstration>& targets)
      : s_(simplifier), K_(simplifier.cols()), K12_(simplifier.rows()) {
    for (const auto& d : targets) {
      Target tg;
      tg.t = d.t;
      tg.y = d.y;
      for (const auto& track : d.frames) {
        if (!track.is_constant()) {
          usable_ = false;
          return;
        }
        const Frame& f = track.samples.front();
        const Eigen::Index D = f.A.rows();
        Eigen::MatrixXd A = Eigen::MatrixXd::Zero(D + 1, D + 1);
        A(0, 0) = 1.0;
        A.bottomRightCorner(D, D) = f.A;
        Eigen::VectorXd b = Eigen::VectorXd::Zero(D + 1);
        b.tail(D) = f.b;
        tg.A.push_back(std::move(A));
        tg.b.push_back(std::move(b));
      }
      targets_.push_back(std::move(tg));
    }
  }
  bool usable() const { return usable_; }

  /// f(w) and, into grad (K12 × K, column-major), df/dw. False if w leaves a component undefined
  /// or a covariance not positive definite.
  bool operator()(const double* w, Model& model, double& f, double* grad) const;

 private:
  struct Target {
    Eigen::VectorXd t;
    Eigen::MatrixXd y;
    std::vector<Eigen::MatrixXd> A;
    std::vector<Eigen::VectorXd> b;
  };
  const Simplifier& s_;
  Eigen::Index K_, K12_;
  std::vector<Target> targets_;
  bool usable_ = true;
};

}  // namespace tpgmm::detail
