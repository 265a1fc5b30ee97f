#pragma once
// The reference's EM iteration and stopping rule, shared by the tensor EM and the direct update.

#include <Eigen/Core>
#include <string>

#include "tpgmm/fit.hpp"

namespace tpgmm::detail {

/// The EM's weighted scatter (M-step): sigma = sum_n g[n] (X[n] - mu)(X[n] - mu)^T over the rows
/// of X (N × (1+D)), accumulated a block of samples at a time (exactly symmetric). diff_block is
/// a workspace (resized as needed). Shared by the tensor EM and the direct update (eq. 16).
void weighted_scatter(const Eigen::MatrixXd& X, const Eigen::VectorXd& g, const Eigen::VectorXd& mu,
                      Eigen::MatrixXd& diff_block, Eigen::MatrixXd& sigma);

/// The E-step (eq. 15) with each sample's log-likelihood log sum_i pi_i prod_j N(...) into
/// per_sample (N); returns their mean.
double responsibilities(const LocalData& data, const Model& model, Eigen::MatrixXd& h,
                        Eigen::VectorXd& per_sample);

/// Runs `step()` (one E-step + M-step, returning the mean log-likelihood computed in its E-step,
/// i.e. of the model before the M-step) under the rule of pbdlib's EM_tensorGMM: after step n
/// (1-based), if n > min_iter, stop when LL(n) - LL(n-1) < tol (a decrease also stops) or when
/// n == max_iter - 1. Fills iterations, stop, converged, loglik_trace and reg of the report.
template <class Step>
FitReport iterate(const FitOptions& options, Step&& step) {
  FitReport rep;
  rep.reg = options.reg;
  rep.loglik_trace.reserve(static_cast<std::size_t>(options.max_iter));
  bool stopped = false;
  int n = 0;
  for (n = 1; n <= options.max_iter; ++n) {
    rep.loglik_trace.push_back(step());
    if (options.progress) options.progress(n, options.max_iter, rep.loglik_trace.back());
    // A gain needs a previous value: with min_iter = 0, n = 1 would read before the trace.
    if (n > options.min_iter && rep.loglik_trace.size() >= 2) {
      const double gain = rep.loglik_trace[rep.loglik_trace.size() - 1] -
                          rep.loglik_trace[rep.loglik_trace.size() - 2];
      if (gain < options.tol) {
        rep.stop = gain < 0.0 ? StopReason::LogLikDecreased : StopReason::Converged;
        stopped = true;
        break;
      }
      if (n == options.max_iter - 1) {
        rep.stop = StopReason::MaxIterations;
        stopped = true;
        break;
      }
    }
  }
  rep.iterations = stopped ? n : options.max_iter;
  if (!stopped) rep.stop = StopReason::MaxIterations;
  // A decrease also ends the loop (the reference's rule), but it is not convergence: it is
  // reported as its own stop reason and converged stays false.
  rep.converged = rep.stop == StopReason::Converged;
  rep.message =
      std::string(to_string(rep.stop)) + " after " + std::to_string(rep.iterations) + " iterations";
  return rep;
}

}  // namespace tpgmm::detail
