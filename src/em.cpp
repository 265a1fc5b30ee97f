// Tensor EM (paper §3; pbdlib-matlab EM_tensorGMM), in the log domain, one pass over the data per
// iteration: per block of samples the E-step's responsibilities feed the M-step's moments
// directly, so neither an N × K responsibility matrix nor a second pass exists.

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <numbers>
#include <thread>
#include <vector>

#include "em_loop.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "vector_exp.hpp"

namespace tpgmm {

namespace {

// Samples per block: a block of every frame's columns and its K log-densities stay in L1/L2.
constexpr Eigen::Index kBlock = 512;
// Lanes of the moment sums: sample n adds into lane n % kLanes (vectorisable, and a fixed order).
// Two, the width of an SSE2 register: the 9 sums of 1+D = 3 then stay in registers (with four
// lanes they spilled to the stack, and the fit on pbdlib-tpgmr01 took 14 % longer).
constexpr int kLanes = 2;

// What a pass computes besides the log-likelihood.
enum class Mode {
  Moments,           // the M-step's moments of every component in every frame
  LogLik,            // the log-likelihood only
  Responsibilities,  // h (N × K) and each sample's log-likelihood written out
};

}  // namespace

// Per component and frame (index q = j K + i): the whitening of the current model, and per thread
// the block buffers and the moment sums.
struct EmWorkspace::Impl {
  Eigen::Index K = 0, P = 0, var = 0;
  std::vector<Eigen::MatrixXd> Linv;   // P·K: L^{-1}, lower triangular, of sigma(j,i) = L L^T
  std::vector<Eigen::VectorXd> shift;  // P·K: the current means, the shift of the scatter sums
  Eigen::VectorXd offset;              // P·K: log det L + (1+D)/2 log 2 pi
  Eigen::VectorXd log_prior;           // K
  Eigen::LLT<Eigen::MatrixXd> llt;
  struct Thread {
    Eigen::MatrixXd logp;  // kBlock × K: log densities, then responsibilities, of one block
    Eigen::ArrayXd colmax, colsum, z;  // kBlock
    Eigen::MatrixXd y;                 // kBlock × (1+D): a block about one shift (dynamic path)
    Eigen::VectorXd W;                 // K: sum of responsibilities
    // P·K · moments · lanes: per (j,i) the first moments then the upper triangle of the second
    // moments (row by row) of x - shift, each in kLanes partial sums.
    std::vector<double> mom;
    std::vector<double> x_minus_s;  // 1+D: one sample about one shift (dynamic path)
    double ll = 0.0;
    std::exception_ptr error;
  };
  std::vector<Thread> threads;

  Eigen::Index moments() const { return var + var * (var + 1) / 2; }

  // Sizes everything for the problem; allocates only when a size changes.
  void reserve(Eigen::Index K_, Eigen::Index P_, Eigen::Index var_, int nthreads) {
    if (K_ != K || P_ != P || var_ != var) {
      K = K_;
      P = P_;
      var = var_;
      Linv.assign(static_cast<std::size_t>(K * P), Eigen::MatrixXd(var, var));
      shift.assign(static_cast<std::size_t>(K * P), Eigen::VectorXd(var));
      offset.resize(K * P);
      log_prior.resize(K);
      threads.clear();
    }
    if (threads.size() != static_cast<std::size_t>(nthreads)) {
      threads.resize(static_cast<std::size_t>(nthreads));
      for (Thread& t : threads) {
        t.logp.resize(kBlock, K);
        t.colmax.resize(kBlock);
        t.colsum.resize(kBlock);
        t.z.resize(kBlock);
        t.y.resize(kBlock, var);
        t.W.resize(K);
        t.mom.resize(static_cast<std::size_t>(K * P * moments() * kLanes));
        t.x_minus_s.resize(static_cast<std::size_t>(var));
      }
    }
  }
};

EmWorkspace::EmWorkspace() : impl_(std::make_unique<Impl>()) {}
EmWorkspace::~EmWorkspace() = default;
EmWorkspace::EmWorkspace(EmWorkspace&&) noexcept = default;
EmWorkspace& EmWorkspace::operator=(EmWorkspace&&) noexcept = default;

namespace {

using Impl = EmWorkspace::Impl;
using detail::load2;
using detail::store2;
using detail::Vec2d;

// The whitening of `model` into the workspace: one Cholesky factor per component and frame.
void prepare(const Model& model, Impl& ws) {
  const double log_2pi = std::log(2.0 * std::numbers::pi);
  for (Eigen::Index j = 0; j < ws.P; ++j) {
    for (Eigen::Index i = 0; i < ws.K; ++i) {
      ws.llt.compute(model.sigma(j, i));
      if (ws.llt.info() != Eigen::Success) {
        throw NumericalError("EM: covariance of component " + std::to_string(i + 1) + " in frame " +
                             std::to_string(j + 1) + " is not positive definite (increase reg)");
      }
      const auto q = static_cast<std::size_t>(j * ws.K + i);
      ws.Linv[q].setIdentity();
      ws.llt.matrixL().solveInPlace(ws.Linv[q]);
      ws.shift[q] = model.mu(j, i);
      ws.offset[static_cast<Eigen::Index>(q)] = ws.llt.matrixLLT().diagonal().array().log().sum() +
                                                0.5 * static_cast<double>(ws.var) * log_2pi;
    }
  }
  ws.log_prior = model.priors().array().log();
}

// sum_n log c[n] for the log-sum-exp's sums c[n] in [1, K] (the largest term is exp(0) = 1): one
// log per product of 16 of them instead of one per sample (the per-sample log was 11 % of the
// small fit). A product of 16 is at most K^16 < 1e300 for any K < 1e18, and it carries at most
// 16 roundings, 1.8e-15 absolute in its log, the accuracy of 16 separate logs summed.
double log_sum(const double* c, Eigen::Index B) {
  constexpr Eigen::Index G = 16;
  double s = 0.0;
  Eigen::Index n = 0;
  for (; n + G <= B; n += G) {
    double p0 = c[n], p1 = c[n + 1];
    for (Eigen::Index q = 2; q < G; q += 2) {
      p0 *= c[n + q];
      p1 *= c[n + q + 1];
    }
    s += std::log(p0 * p1);
  }
  double p = 1.0;
  for (; n < B; ++n) p *= c[n];
  return s + std::log(p);
}

// lp[n] -= 0.5 ||L^{-1}(x_n - s)||^2 + offset over one block of frame j's samples, for a
// compile-time dimension V (one fused sweep the compiler vectorises) or any (V = 0: a sweep per
// coordinate over contiguous columns).
template <int V>
void mahalanobis(const Eigen::MatrixXd& X, Eigen::Index n0, Eigen::Index B,
                 const Eigen::MatrixXd& L, const Eigen::VectorXd& s, double offset,
                 Impl::Thread& th, double* lp) {
  if constexpr (V > 0) {
    std::array<const double*, V> x;
    std::array<double, V> sv;
    std::array<double, V * V> Lv;
    for (int c = 0; c < V; ++c) {
      x[c] = X.col(c).data() + n0;
      sv[c] = s[c];
      for (int r = 0; r < V; ++r) Lv[r * V + c] = L(r, c);
    }
    // Two samples per vector (the compiler left this loop scalar); T is Vec2d or double, the
    // same operations in the same order for both, so the tail sample is computed alike.
    auto sweep = [&]<class T>(T* l, const std::array<T, V>& xn) {
      std::array<T, V> y;
      for (int c = 0; c < V; ++c) y[c] = xn[c] - sv[c];
      T m{};
      for (int r = 0; r < V; ++r) {
        T z = Lv[r * V] * y[0];
        for (int c = 1; c <= r; ++c) z += Lv[r * V + c] * y[c];
        m += z * z;
      }
      *l -= 0.5 * m + offset;
    };
    Eigen::Index n = 0;
    for (; n + 2 <= B; n += 2) {
      std::array<Vec2d, V> xn;
      for (int c = 0; c < V; ++c) xn[c] = load2(x[c] + n);
      Vec2d l = load2(lp + n);
      sweep(&l, xn);
      store2(lp + n, l);
    }
    if (n < B) {
      std::array<double, V> xn;
      for (int c = 0; c < V; ++c) xn[c] = x[c][n];
      sweep(lp + n, xn);
    }
  } else {
    const Eigen::Index var = X.cols();
    auto y = th.y.topRows(B);
    y = X.middleRows(n0, B).rowwise() - s.transpose();
    auto z = th.z.head(B);
    Eigen::Map<Eigen::ArrayXd> l(lp, B);
    l -= offset;
    for (Eigen::Index r = 0; r < var; ++r) {
      z = L(r, 0) * y.col(0).array();
      for (Eigen::Index c = 1; c <= r; ++c) z += L(r, c) * y.col(c).array();
      l -= 0.5 * z.square();
    }
  }
}

// The moments of x - s weighted by h over one block of frame j's samples into kLanes partial
// sums each: mom[k kLanes + l] += sum over n = l mod kLanes of the k-th moment's term.
template <int V>
void moments(const Eigen::MatrixXd& X, Eigen::Index n0, Eigen::Index B, const Eigen::VectorXd& s,
             const double* h, Impl::Thread& th, double* mom) {
  const int var = V > 0 ? V : static_cast<int>(X.cols());
  constexpr int kMaxFixed = V > 0 ? V : 1;
  auto add = [&](Eigen::Index n, int l, auto& y) {
    const double w = h[n];
    int k = 0;
    for (int a = 0; a < var; ++a) {
      const double wy = w * y[a];
      mom[k++ * kLanes + l] += wy;
      for (int b = a; b < var; ++b) mom[k++ * kLanes + l] += wy * y[b];
    }
  };
  if constexpr (V > 0) {
    std::array<const double*, kMaxFixed> x;
    std::array<double, kMaxFixed> sv;
    for (int c = 0; c < V; ++c) {
      x[c] = X.col(c).data() + n0;
      sv[c] = s[c];
    }
    // kLanes = 2 samples at a time into the lanes, one vector per moment (the accumulators stay
    // in registers): the same operations on independent lanes.
    static_assert(kLanes == 2, "one Vec2d per moment's lanes");
    constexpr int NM = V + V * (V + 1) / 2;
    std::array<Vec2d, NM> acc;
    for (int k = 0; k < NM; ++k) acc[k] = load2(mom + k * kLanes);
    Eigen::Index n = 0;
    for (; n + kLanes <= B; n += kLanes) {
      const Vec2d w = load2(h + n);
      std::array<Vec2d, V> y;
      for (int c = 0; c < V; ++c) y[c] = load2(x[c] + n) - sv[c];
      int k = 0;
      for (int a = 0; a < V; ++a) {
        const Vec2d wy = w * y[a];
        acc[k++] += wy;
        for (int b = a; b < V; ++b) acc[k++] += wy * y[b];
      }
    }
    for (int k = 0; k < NM; ++k) store2(mom + k * kLanes, acc[k]);
    for (; n < B; ++n) {
      std::array<double, kMaxFixed> y;
      for (int c = 0; c < V; ++c) y[c] = x[c][n] - sv[c];
      add(n, static_cast<int>(n % kLanes), y);
    }
  } else {
    std::vector<double>& y = th.x_minus_s;
    for (Eigen::Index n = 0; n < B; ++n) {
      for (int c = 0; c < var; ++c) y[static_cast<std::size_t>(c)] = X(n0 + n, c) - s[c];
      add(n, static_cast<int>(n % kLanes), y);
    }
  }
}

// One pass over the blocks [b0, b1) of `data` added into thread th's sums.
template <int V>
void pass_range(const LocalData& data, const Impl& ws, Impl::Thread& th, Eigen::Index b0,
                Eigen::Index b1, Mode mode, Eigen::MatrixXd* h_out, Eigen::VectorXd* ll_out) {
  const Eigen::Index K = ws.K, P = ws.P;
  const auto NM = static_cast<std::size_t>(ws.moments() * kLanes);
  for (Eigen::Index b = b0; b < b1; ++b) {
    const Eigen::Index n0 = b * kBlock, B = std::min(kBlock, data.N - n0);
    auto logp = th.logp.topRows(B);
    for (Eigen::Index i = 0; i < K; ++i) {
      logp.col(i).setConstant(ws.log_prior[i]);
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto q = static_cast<std::size_t>(j * K + i);
        mahalanobis<V>(data.X[static_cast<std::size_t>(j)], n0, B, ws.Linv[q], ws.shift[q],
                       ws.offset[static_cast<Eigen::Index>(q)], th, logp.col(i).data());
      }
    }
    // Log-sum-exp over the components of each sample (eq. 15).
    auto colmax = th.colmax.head(B);
    auto colsum = th.colsum.head(B);
    colmax = logp.col(0).array();
    for (Eigen::Index i = 1; i < K; ++i) colmax = colmax.max(logp.col(i).array());
    if (!colmax.isFinite().all()) {
      throw NumericalError("EM: a sample has zero likelihood under every component");
    }
    colsum.setZero();
    for (Eigen::Index i = 0; i < K; ++i) {
      detail::exp_shifted(logp.col(i).data(), colmax.data(), B);
      colsum += logp.col(i).array();
    }
    if (mode == Mode::Responsibilities) {
      ll_out->segment(n0, B) = colmax + colsum.log();
      th.ll += ll_out->segment(n0, B).sum();
    } else {
      th.ll += colmax.sum() + log_sum(colsum.data(), B);
    }
    if (mode == Mode::LogLik) continue;
    // One division per sample, then K products (not K divisions: 5-14 % of the small fit).
    colsum = colsum.inverse();
    for (Eigen::Index i = 0; i < K; ++i) logp.col(i).array() *= colsum;
    if (mode == Mode::Responsibilities) {
      h_out->middleRows(n0, B) = logp;
      continue;
    }
    for (Eigen::Index i = 0; i < K; ++i) {
      th.W[i] += logp.col(i).sum();
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto q = static_cast<std::size_t>(j * K + i);
        moments<V>(data.X[static_cast<std::size_t>(j)], n0, B, ws.shift[q], logp.col(i).data(), th,
                   th.mom.data() + q * NM);
      }
    }
  }
}

// The pass over the samples of `data` (all of them, or one block given by a LocalDataBlocks
// source), split into contiguous ranges of blocks over the workspace's threads, no more threads
// than blocks (the caller's thread takes the first), added into the threads' sums.
template <int V>
void pass_threads(const LocalData& data, Impl& ws, Mode mode, Eigen::MatrixXd* h_out,
                  Eigen::VectorXd* ll_out) {
  const Eigen::Index blocks = (data.N + kBlock - 1) / kBlock;
  const Eigen::Index T = std::min(static_cast<Eigen::Index>(ws.threads.size()), blocks);
  auto range = [&](Eigen::Index t) {
    Impl::Thread& th = ws.threads[static_cast<std::size_t>(t)];
    th.error = nullptr;
    try {
      pass_range<V>(data, ws, th, blocks * t / T, blocks * (t + 1) / T, mode, h_out, ll_out);
    } catch (...) {
      th.error = std::current_exception();
    }
  };
  if (T == 1) {
    range(0);
  } else {
    std::vector<std::jthread> workers;
    workers.reserve(static_cast<std::size_t>(T - 1));
    for (Eigen::Index t = 1; t < T; ++t) workers.emplace_back(range, t);
    range(0);
  }
  for (Eigen::Index t = 0; t < T; ++t) {
    const Impl::Thread& th = ws.threads[static_cast<std::size_t>(t)];
    if (th.error) std::rethrow_exception(th.error);
  }
}

// Zeroes every thread's sums before a pass.
void clear_sums(Impl& ws) {
  for (Impl::Thread& th : ws.threads) {
    th.ll = 0.0;
    th.W.setZero();
    std::fill(th.mom.begin(), th.mom.end(), 0.0);
  }
}

// The summed log-likelihood of a pass, threads in thread order.
double pass_loglik(const Impl& ws) {
  double ll = 0.0;
  for (const Impl::Thread& th : ws.threads) ll += th.ll;
  return ll;
}

void pass(const LocalData& data, Impl& ws, Mode mode, Eigen::MatrixXd* h_out = nullptr,
          Eigen::VectorXd* ll_out = nullptr) {
  // Fixed-size kernels for the common dimensions (time + 1, 2, 3 or 4 spatial), dynamic beyond.
  switch (ws.var) {
    case 2:
      return pass_threads<2>(data, ws, mode, h_out, ll_out);
    case 3:
      return pass_threads<3>(data, ws, mode, h_out, ll_out);
    case 4:
      return pass_threads<4>(data, ws, mode, h_out, ll_out);
    case 5:
      return pass_threads<5>(data, ws, mode, h_out, ll_out);
    default:
      return pass_threads<0>(data, ws, mode, h_out, ll_out);
  }
}

// The M-step from the pass's moments (threads' sums reduced in thread order, lanes in lane
// order): priors W_i / N; mean s + m1 / W_i; covariance m2 / W_i - d d^T with d = m1 / W_i
// (the scatter about the shift s moved to the mean), + reg·I.
void m_step(double N, double reg, Impl& ws, Model& model) {
  const Eigen::Index K = ws.K, var = ws.var;
  const auto NM = static_cast<std::size_t>(ws.moments());
  for (Eigen::Index i = 0; i < K; ++i) {
    double w = 0.0;
    for (const Impl::Thread& th : ws.threads) w += th.W[i];
    if (!(w > 0.0)) {
      throw NumericalError("EM: component " + std::to_string(i + 1) +
                           " has no responsibility left (use fewer components)");
    }
    model.priors()[i] = w / N;
    for (Eigen::Index j = 0; j < ws.P; ++j) {
      const auto q = static_cast<std::size_t>(j * K + i);
      Eigen::VectorXd& mu = model.mu(j, i);
      Eigen::MatrixXd& sigma = model.sigma(j, i);
      std::size_t k = 0;
      for (Eigen::Index a = 0; a < var; ++a) {
        for (Eigen::Index b = a - 1; b < var; ++b, ++k) {
          double m = 0.0;
          for (const Impl::Thread& th : ws.threads) {
            const double* p = th.mom.data() + (q * NM + k) * kLanes;
            m += p[0] + p[1];
          }
          if (b < a) {
            mu[a] = m / w;  // d_a for now
          } else {
            sigma(a, b) = m / w;
          }
        }
      }
      for (Eigen::Index a = 0; a < var; ++a) {
        for (Eigen::Index b = a; b < var; ++b) {
          sigma(a, b) -= mu[a] * mu[b];
          sigma(b, a) = sigma(a, b);
        }
        sigma(a, a) += reg;
      }
      mu += ws.shift[q];
    }
  }
}

void check_match(Eigen::Index P, Eigen::Index D, const Model& model, const char* what) {
  if (model.frames() != P || model.dim() != D) {
    throw InvalidInput(std::string(what) + ": the model has " + std::to_string(model.frames()) +
                       " frames and dim " + std::to_string(model.dim()) + ", the data " +
                       std::to_string(P) + " and " + std::to_string(D));
  }
}
void check_match(const LocalData& data, const Model& model, const char* what) {
  check_match(data.P, data.D, model, what);
}

// The EM over data visited chunk by chunk: for_each(visit) calls visit(const LocalData&) for every
// chunk (the whole data as one chunk, or a LocalDataBlocks source's blocks), the same every pass.
template <class ForEach>
FitResult em_chunks(Eigen::Index P, Eigen::Index D, const ForEach& for_each, const Model& initial,
                    const FitOptions& options, int max_threads, Impl& ws) {
  options.validate();
  check_match(P, D, initial, "EM");
  ws.reserve(initial.components(), P, D + 1, std::clamp(options.threads, 1, max_threads));
  Eigen::Index N = -1;  // samples per pass, fixed by the first pass
  auto run = [&](Mode mode) {
    clear_sums(ws);
    Eigen::Index n = 0;
    for_each([&](const LocalData& chunk) {
      if (chunk.P != P || chunk.D != D || chunk.N < 1 ||
          static_cast<Eigen::Index>(chunk.X.size()) != P) {
        throw InvalidInput("EM: a block of samples has " + std::to_string(chunk.P) +
                           " frames, dim " + std::to_string(chunk.D) + " and " +
                           std::to_string(chunk.N) + " samples; expected " + std::to_string(P) +
                           " frames, dim " + std::to_string(D) + " and at least one sample");
      }
      pass(chunk, ws, mode);
      n += chunk.N;
    });
    if (N < 0) N = n;
    if (n != N || n == 0) {
      throw InvalidInput("EM: a pass over the blocks gave " + std::to_string(n) +
                         " samples, the first " + std::to_string(N) +
                         " (the blocks must be the same, and not none, every pass)");
    }
    return pass_loglik(ws) / static_cast<double>(N);
  };
  FitResult result{initial, {}};
  result.report = detail::iterate(options, [&] {
    prepare(result.model, ws);
    const double ll = run(Mode::Moments);
    m_step(static_cast<double>(N), options.reg, ws, result.model);
    return ll;
  });
  if (options.final_loglik) {
    prepare(result.model, ws);
    result.report.loglik = run(Mode::LogLik);
    result.report.loglik_of = LogLikOf::ReturnedModel;
  } else {
    result.report.loglik = result.report.loglik_trace.back();
    result.report.loglik_of = LogLikOf::LastStepStart;
  }
  return result;
}

// The E-step of `model` alone (one thread): the log-likelihood summed, and h / per-sample when
// given.
double e_pass(const LocalData& data, const Model& model, Mode mode, Eigen::MatrixXd* h,
              Eigen::VectorXd* per_sample) {
  EmWorkspace workspace;
  Impl& ws = workspace.impl();
  ws.reserve(model.components(), data.P, data.D + 1, 1);
  prepare(model, ws);
  clear_sums(ws);
  pass(data, ws, mode, h, per_sample);
  return pass_loglik(ws) / static_cast<double>(data.N);
}

}  // namespace

void detail::weighted_scatter(const Eigen::MatrixXd& X, const Eigen::VectorXd& g,
                              const Eigen::VectorXd& mu, Eigen::MatrixXd& diff_block,
                              Eigen::MatrixXd& sigma) {
  const Eigen::Index N = X.rows(), var = X.cols();
  if (diff_block.rows() != kBlock || diff_block.cols() != var) diff_block.resize(kBlock, var);
  // The upper triangle accumulated one block of samples at a time (the centred block stays in
  // cache), then mirrored.
  sigma.setZero(var, var);
  for (Eigen::Index n0 = 0; n0 < N; n0 += kBlock) {
    const Eigen::Index B = std::min(kBlock, N - n0);
    auto diff = diff_block.topRows(B);
    diff.noalias() = X.middleRows(n0, B).rowwise() - mu.transpose();
    const auto w = g.segment(n0, B).array();
    for (Eigen::Index a = 0; a < var; ++a) {
      for (Eigen::Index b = a; b < var; ++b) {
        sigma(a, b) += (diff.col(a).array() * diff.col(b).array() * w).sum();
      }
    }
  }
  for (Eigen::Index a = 0; a < var; ++a) {
    for (Eigen::Index b = a + 1; b < var; ++b) sigma(b, a) = sigma(a, b);
  }
}

const char* to_string(StopReason reason) {
  switch (reason) {
    case StopReason::Converged:
      return "converged";
    case StopReason::LogLikDecreased:
      return "loglik decreased";
    case StopReason::MaxIterations:
      return "max iterations";
  }
  return "unknown";
}

double responsibilities(const LocalData& data, const Model& model, Eigen::MatrixXd& h) {
  check_match(data, model, "log-likelihood");
  h.resize(data.N, model.components());
  Eigen::VectorXd per_sample(data.N);
  return e_pass(data, model, Mode::Responsibilities, &h, &per_sample);
}

double detail::responsibilities(const LocalData& data, const Model& model, Eigen::MatrixXd& h,
                                Eigen::VectorXd& per_sample) {
  check_match(data, model, "log-likelihood");
  h.resize(data.N, model.components());
  per_sample.resize(data.N);
  return e_pass(data, model, Mode::Responsibilities, &h, &per_sample);
}

double mean_log_likelihood(const LocalData& data, const Model& model) {
  check_match(data, model, "log-likelihood");
  return e_pass(data, model, Mode::LogLik, nullptr, nullptr);
}

FitResult em(const LocalData& data, const Model& initial, const FitOptions& options) {
  EmWorkspace workspace;
  return em(data, initial, options, workspace);
}

FitResult em(const LocalData& data, const Model& initial, const FitOptions& options,
             EmWorkspace& workspace) {
  // No more threads than blocks: every thread has at least one block.
  const Eigen::Index blocks = (data.N + kBlock - 1) / kBlock;
  return em_chunks(
      data.P, data.D, [&](const auto& visit) { visit(data); }, initial, options,
      static_cast<int>(std::min<Eigen::Index>(options.threads, std::max<Eigen::Index>(blocks, 1))),
      workspace.impl());
}

FitResult em(const LocalDataBlocks& data, const Model& initial, const FitOptions& options) {
  EmWorkspace workspace;
  return em(data, initial, options, workspace);
}

FitResult em(const LocalDataBlocks& data, const Model& initial, const FitOptions& options,
             EmWorkspace& workspace) {
  if (!data.for_each_block) throw InvalidInput("EM: the block source has no for_each_block");
  return em_chunks(
      data.P, data.D,
      [&](const auto& visit) {
        data.for_each_block([&](const LocalData& block) { visit(block); });
      },
      initial, options, options.threads, workspace.impl());
}

}  // namespace tpgmm
