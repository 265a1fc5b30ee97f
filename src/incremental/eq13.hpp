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

// Eq. 13 over targets validated once: the optimiser's inner loop, free of per-evaluation
// validation and allocation. Each target's GMR mean is the library's (reproduce()'s): products
// once for frames that are constant in value (ConstantFramesMean), per sample for frames that
// move (VaryingFramesMean). With `keep_parts` each evaluation keeps what the gradient needs.
class Eq13Targets {
 public:
  Eq13Targets(const std::vector<Demonstration>& targets, Eigen::Index K, bool keep_parts = false) {
    for (const auto& d : targets) {
      Target tg{&d, nullptr, nullptr};
      bool constant = true;
      for (const auto& track : d.frames) constant = constant && constant_in_value(track);
      if (constant) {
        std::vector<Frame> f;
        for (const auto& track : d.frames) f.push_back(track.samples.front());
        tg.constant = std::make_unique<ConstantFramesMean>(f, d.t, K, keep_parts);
      } else {
        tg.varying = std::make_unique<VaryingFramesMean>(d.frames, d.t, K);
      }
      targets_.push_back(std::move(tg));
    }
  }
  double operator()(const Model& model) const {
    double f = 0.0;
    for (const Target& tg : targets_) f += residual(tg, model).squaredNorm() / samples(tg);
    return f;
  }

  struct Target {
    const Demonstration* demo;
    std::unique_ptr<ConstantFramesMean> constant;  // frames constant in value
    std::unique_ptr<VaryingFramesMean> varying;    // frames that move
  };
  const std::vector<Target>& targets() const { return targets_; }
  static double samples(const Target& tg) { return static_cast<double>(tg.demo->samples()); }
  /// GMR mean - y (T × D) of one target for `model`.
  static Eigen::MatrixXd residual(const Target& tg, const Model& model) {
    return (tg.constant ? (*tg.constant)(model) : (*tg.varying)(model)) - tg.demo->y;
  }

 private:
  std::vector<Target> targets_;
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
// simplification (eq. 7-9), the product of Gaussians (eq. 2) and GMR on time. The forward pass is
// the library's own (ConstantFramesMean: ProductWorkspace and condition_on_time, the code that
// reproduce() runs; VaryingFramesMean and its backward pass for frames that move), kept with what
// the backward pass needs. Used by the gradient optimizer (lbfgs).
class Eq13Gradient {
 public:
  Eq13Gradient(const Simplifier& simplifier, const std::vector<Demonstration>& targets);

  /// f(w) and, into grad (K12 × K, column-major), df/dw. False if w leaves a component undefined
  /// or a covariance not positive definite.
  bool operator()(const double* w, Model& model, double& f, double* grad) const;

 private:
  // Reverse mode through GMR and the products of one target whose mean was just computed by
  // `g`, from dmean = d eq. 13 / d mean (T × D): accumulates into dmu_, dsig_, dpn_.
  void backward(const ConstantFramesMean& g, const Eigen::MatrixXd& dmean,
                const Model& model) const;

  const Simplifier& s_;
  Eigen::Index K_, K12_;
  Eq13Targets targets_;  // with their parts
  // d eq. 13 / d (mu(j, l), sigma(j, l), priors(l)) of the simplified model, j * K + l.
  mutable std::vector<Eigen::VectorXd> dmu_;
  mutable std::vector<Eigen::MatrixXd> dsig_;
  mutable Eigen::VectorXd dpn_;
};

}  // namespace tpgmm::detail
