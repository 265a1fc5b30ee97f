#pragma once
// Learning a TP-GMM from demonstrations: initialisation and the tensor EM (paper §3).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/model.hpp"

namespace tpgmm {

enum class InitMethod {
  TimeBased,  ///< K equal-width time bins ("data time-division", pbdlib init_tensorGMM_timeBased)
  KMeans,     ///< seeded k-means++ then Lloyd iterations on the stacked local data
};

struct InitOptions {
  InitMethod method = InitMethod::TimeBased;
  double reg = 1e-4;  ///< added to every initial covariance (the reference hard-codes 1e-4)
  /// Time-based: put the sample(s) at t_max into the last bin. The reference (pbdlib) leaves them
  /// out of every bin; false reproduces that exactly.
  bool close_last_bin = true;
  std::uint64_t seed = 1;  ///< k-means seed: same seed, same model, bit for bit
  int kmeans_max_iter = 100;
};

/// The time-based initialisation's bins: K equal-width bins over [min t, max t] with the edges as
/// Octave's linspace computes them; each sample in the bin [lo, hi) it falls in, the samples at
/// max t in the last one when close_last_bin (the reference leaves them out). Indices into t.
/// A bin with fewer than 2 samples is InvalidInput (use fewer components).
/// Shared by both geometries' initialisations.
std::vector<std::vector<Eigen::Index>> time_bins(const Eigen::VectorXd& t, Eigen::Index K,
                                                 bool close_last_bin);

/// Time-based initialisation over the stacked data: per bin, mean and covariance (normalised by
/// n - 1) in each frame + reg·I, priors by bin count. An empty or single-sample bin is an error.
Model init_time_based(const LocalData& data, Eigen::Index K, const InitOptions& options = {});
/// k-means initialisation on the concatenated P(1+D) local vectors (deterministic for a seed).
Model init_kmeans(const LocalData& data, Eigen::Index K, const InitOptions& options = {});
Model initialise(const LocalData& data, Eigen::Index K, const InitOptions& options);

struct FitOptions {
  Eigen::Index K = 3;
  double reg = 1e-4;   ///< added to every covariance in each M-step (pbdlib's diagRegFact)
  int min_iter = 5;    ///< the reference's nbMinSteps
  int max_iter = 100;  ///< the reference's nbMaxSteps (its rule makes at most max_iter - 1 steps)
  double tol = 1e-5;   ///< stop when the mean log-likelihood improves by less than this
  InitOptions init;
  /// Called after every EM step with the step number (1-based), max_iter and the mean
  /// log-likelihood of the model that step started from; empty = nothing. For progress output.
  std::function<void(int step, int max_iter, double loglik)> progress;
  /// Threads of the EM's pass over the samples: the blocks of samples are split into `threads`
  /// contiguous ranges, each summed into its own accumulators, reduced in thread order. The same
  /// count gives the same model bit for bit; another count changes it at rounding level only.
  int threads = 1;
  /// Compute the log-likelihood of the returned model (one more pass over the data, without the
  /// M-step's sums). false: report.loglik is that of the model the last step started from
  /// (loglik_trace.back(), already computed), and report.loglik_of says so.
  bool final_loglik = true;
  /// Throws InvalidInput naming the bad option.
  void validate() const;
};

enum class StopReason { Converged, LogLikDecreased, MaxIterations };
const char* to_string(StopReason reason);

/// Which model FitReport::loglik belongs to.
enum class LogLikOf {
  ReturnedModel,  ///< the model handed back (FitOptions::final_loglik, the default)
  LastStepStart,  ///< the model the last EM step started from (loglik_trace.back())
};

/// What the EM did. loglik_trace[n] is the mean log-likelihood per sample of the model before the
/// (n+1)-th M-step (the reference's LL vector); loglik is that of the returned model, or of the
/// model the last step started from when FitOptions::final_loglik is false (loglik_of says which).
struct FitReport {
  int iterations = 0;
  bool converged = false;
  StopReason stop = StopReason::MaxIterations;
  double loglik = 0.0;
  LogLikOf loglik_of = LogLikOf::ReturnedModel;
  std::vector<double> loglik_trace;
  double reg = 0.0;
  std::string message;
};

struct FitResult {
  Model model;
  FitReport report;
};

/// The EM's buffers: per thread, one block of samples' log-densities and the moment sums of every
/// component in every frame, sized by K, P, D and the thread count, never by N. em() makes one
/// per call; a caller that fits repeatedly (a server, the incremental techniques) may keep one and
/// pass it, so that repeated calls do not allocate. Not to be shared by two calls at once.
class EmWorkspace {
 public:
  EmWorkspace();
  ~EmWorkspace();
  EmWorkspace(EmWorkspace&&) noexcept;
  EmWorkspace& operator=(EmWorkspace&&) noexcept;
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// Tensor EM from `initial` (paper §3; pbdlib EM_tensorGMM), computed in the log domain:
/// E-step h[n,i] ∝ pi_i prod_j N(X_j[n] | mu(j,i), sigma(j,i)); M-step priors, weighted means and
/// covariances per frame + reg·I. Stop rule of the reference: after step n > min_iter, stop when
/// LL(n) - LL(n-1) < tol (a decrease also stops) or n == max_iter - 1.
/// One pass over the data per iteration: per block of samples, the responsibilities (log domain)
/// feed the zeroth, first and second moments of every component in every frame directly (no
/// N × K matrix), the scatter summed about the current means and corrected.
FitResult em(const LocalData& data, const Model& initial, const FitOptions& options);
/// The same with the caller's workspace (reused: no allocation when the sizes are unchanged).
FitResult em(const LocalData& data, const Model& initial, const FitOptions& options,
             EmWorkspace& workspace);

/// Local data given block by block, so that a fit can run over more samples than fit in memory
/// at once (the data read from a file, or made, a block at a time). The EM makes one pass over
/// the data per iteration (and one more for the final log-likelihood): each pass calls
/// `for_each_block(visit)` once, and the source calls `visit(block)` for every block of samples,
/// in the same order and with the same blocks every pass. Each block is a LocalData with this P and
/// D and at least one sample (its `t` is not read); only one block needs to exist at a time.
/// The model is that of em() on all blocks stacked, at rounding level (the sums are added in
/// block order; blocks whose sizes are multiples of 512 samples give it bit for bit).
struct LocalDataBlocks {
  Eigen::Index P = 0, D = 0;
  std::function<void(const std::function<void(const LocalData& block)>& visit)> for_each_block;
};

/// The EM on data given block by block (see LocalDataBlocks). With FitOptions::threads > 1 each
/// block's samples are split over the threads. Throws InvalidInput when a block's P or D is not
/// the source's, a block is empty, or a pass sees another number of samples than the first.
FitResult em(const LocalDataBlocks& data, const Model& initial, const FitOptions& options);
FitResult em(const LocalDataBlocks& data, const Model& initial, const FitOptions& options,
             EmWorkspace& workspace);

/// Validates the demonstrations, builds the local data, initialises and runs the EM.
FitResult fit(const std::vector<Demonstration>& demos, const FitOptions& options);
/// The same on a set validated already (not checked again): the same model bit for bit.
FitResult fit(const ValidatedDemonstrations& demos, const FitOptions& options);

/// Mean log-likelihood per sample, (1/N) sum_n log sum_i pi_i prod_j N(X_j[n] | ...).
double mean_log_likelihood(const LocalData& data, const Model& model);

/// Responsibilities h (N × K, one sample per row) of the model for the data (E-step, eq. 15);
/// returns the mean log-likelihood per sample.
double responsibilities(const LocalData& data, const Model& model, Eigen::MatrixXd& h);

}  // namespace tpgmm
