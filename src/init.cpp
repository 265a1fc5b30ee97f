// Initial models for the tensor EM.

#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <random>

#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"

namespace tpgmm {

namespace {

// Fills component i of `model` from the samples in `members` (column indices of the data):
// per-frame mean and covariance normalised by n - 1, plus reg·I.
void set_component(const LocalData& data, const std::vector<Eigen::Index>& members, Eigen::Index i,
                   double reg, Model& model) {
  const Eigen::Index var = data.D + 1;
  const auto n = static_cast<double>(members.size());
  for (Eigen::Index j = 0; j < data.P; ++j) {
    const auto& X = data.X[static_cast<std::size_t>(j)];
    Eigen::MatrixXd sub(var, static_cast<Eigen::Index>(members.size()));
    for (std::size_t c = 0; c < members.size(); ++c) {
      sub.col(static_cast<Eigen::Index>(c)) = X.row(members[c]).transpose();
    }
    const Eigen::VectorXd mean = sub.rowwise().sum() / n;
    const Eigen::MatrixXd centered = sub.colwise() - mean;
    model.mu(j, i) = mean;
    model.sigma(j, i) =
        centered * centered.transpose() / (n - 1.0) + reg * Eigen::MatrixXd::Identity(var, var);
  }
}

void check_data(const LocalData& data, Eigen::Index K) {
  if (K < 1) throw InvalidInput("K must be at least 1 (got " + std::to_string(K) + ")");
  if (data.N == 0) throw InvalidInput("no samples to initialise from");
  if (K > data.N) {
    throw InvalidInput("K = " + std::to_string(K) + " is larger than the number of samples (" +
                       std::to_string(data.N) + ")");
  }
}

// splitmix64: a small, fully specified generator, so a seed gives the same model on every
// platform (std:: distributions are implementation-defined).
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
};

}  // namespace

std::vector<std::vector<Eigen::Index>> time_bins(const Eigen::VectorXd& t, Eigen::Index K,
                                                 bool close_last_bin) {
  const double tmin = t.minCoeff();
  const double tmax = t.maxCoeff();
  // Bin edges as Octave's linspace(tmin, tmax, K+1) computes them: tmin + i*delta, last = tmax.
  std::vector<double> sep(static_cast<std::size_t>(K + 1));
  const double delta = (tmax - tmin) / static_cast<double>(K);
  sep.front() = tmin;
  for (Eigen::Index i = 1; i < K; ++i)
    sep[static_cast<std::size_t>(i)] = tmin + static_cast<double>(i) * delta;
  sep.back() = tmax;

  std::vector<std::vector<Eigen::Index>> bins(static_cast<std::size_t>(K));
  for (Eigen::Index n = 0; n < t.size(); ++n) {
    const double tn = t[n];
    for (Eigen::Index i = 0; i < K; ++i) {
      const double lo = sep[static_cast<std::size_t>(i)], hi = sep[static_cast<std::size_t>(i + 1)];
      const bool last = (i == K - 1);
      if (tn >= lo && (tn < hi || (last && close_last_bin && tn <= hi))) {
        bins[static_cast<std::size_t>(i)].push_back(n);
        break;
      }
    }
  }
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto& b = bins[static_cast<std::size_t>(i)];
    if (b.size() < 2) {
      throw InvalidInput("time-based initialisation: time bin " + std::to_string(i + 1) + " of " +
                         std::to_string(K) + " holds " + std::to_string(b.size()) +
                         " sample(s); at least 2 are needed (use fewer components)");
    }
  }
  return bins;
}

Model init_time_based(const LocalData& data, Eigen::Index K, const InitOptions& options) {
  check_data(data, K);
  const auto bins = time_bins(data.t, K, options.close_last_bin);
  Model model(K, data.P, data.D);
  double binned = 0.0;
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto& b = bins[static_cast<std::size_t>(i)];
    set_component(data, b, i, options.reg, model);
    model.priors()[i] = static_cast<double>(b.size());
    binned += static_cast<double>(b.size());
  }
  model.priors() /= binned;
  return model;
}

Model init_kmeans(const LocalData& data, Eigen::Index K, const InitOptions& options) {
  check_data(data, K);
  const Eigen::Index var = data.D + 1;
  const Eigen::Index dim = var * data.P;
  Eigen::MatrixXd Z(dim, data.N);  // the flattened tensor, one sample per column
  for (Eigen::Index j = 0; j < data.P; ++j) {
    Z.middleRows(j * var, var) = data.X[static_cast<std::size_t>(j)].transpose();
  }

  // k-means++ seeding.
  SplitMix64 rng{options.seed};
  Eigen::MatrixXd centers(dim, K);
  centers.col(0) =
      Z.col(static_cast<Eigen::Index>(rng.next() % static_cast<std::uint64_t>(data.N)));
  Eigen::VectorXd d2 = (Z.colwise() - centers.col(0)).colwise().squaredNorm().transpose();
  for (Eigen::Index c = 1; c < K; ++c) {
    const double total = d2.sum();
    Eigen::Index pick = 0;
    if (total > 0.0) {
      double u = rng.uniform() * total;
      for (pick = 0; pick < data.N - 1; ++pick) {
        u -= d2[pick];
        if (u < 0.0) break;
      }
    } else {
      pick = static_cast<Eigen::Index>(rng.next() % static_cast<std::uint64_t>(data.N));
    }
    centers.col(c) = Z.col(pick);
    d2 = d2.cwiseMin((Z.colwise() - centers.col(c)).colwise().squaredNorm().transpose());
  }

  // Lloyd iterations until the assignment no longer changes.
  std::vector<Eigen::Index> label(static_cast<std::size_t>(data.N), -1);
  for (int it = 0; it < options.kmeans_max_iter; ++it) {
    bool changed = false;
    for (Eigen::Index n = 0; n < data.N; ++n) {
      Eigen::Index best = 0;
      (centers.colwise() - Z.col(n)).colwise().squaredNorm().minCoeff(&best);
      if (label[static_cast<std::size_t>(n)] != best) {
        label[static_cast<std::size_t>(n)] = best;
        changed = true;
      }
    }
    Eigen::MatrixXd sums = Eigen::MatrixXd::Zero(dim, K);
    Eigen::VectorXd counts = Eigen::VectorXd::Zero(K);
    for (Eigen::Index n = 0; n < data.N; ++n) {
      sums.col(label[static_cast<std::size_t>(n)]) += Z.col(n);
      counts[label[static_cast<std::size_t>(n)]] += 1.0;
    }
    for (Eigen::Index c = 0; c < K; ++c) {
      if (counts[c] > 0) centers.col(c) = sums.col(c) / counts[c];
    }
    if (!changed) break;
  }

  std::vector<std::vector<Eigen::Index>> members(static_cast<std::size_t>(K));
  for (Eigen::Index n = 0; n < data.N; ++n)
    members[static_cast<std::size_t>(label[static_cast<std::size_t>(n)])].push_back(n);
  Model model(K, data.P, data.D);
  for (Eigen::Index i = 0; i < K; ++i) {
    const auto& m = members[static_cast<std::size_t>(i)];
    if (m.size() < 2) {
      throw InvalidInput("k-means initialisation: cluster " + std::to_string(i + 1) + " of " +
                         std::to_string(K) + " holds " + std::to_string(m.size()) +
                         " sample(s); at least 2 are needed (use fewer components)");
    }
    set_component(data, m, i, options.reg, model);
    model.priors()[i] = static_cast<double>(m.size()) / static_cast<double>(data.N);
  }
  return model;
}

Model initialise(const LocalData& data, Eigen::Index K, const InitOptions& options) {
  switch (options.method) {
    case InitMethod::TimeBased:
      return init_time_based(data, K, options);
    case InitMethod::KMeans:
      return init_kmeans(data, K, options);
  }
  throw InvalidInput("unknown initialisation method");
}

}  // namespace tpgmm
