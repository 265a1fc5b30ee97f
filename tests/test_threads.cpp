// Thread safety of reproduction: several std::threads reproduce from one const Model at the same
// time — tpgmm::reproduce (with and without the GMR covariance, constant and per-sample frames),
// tpgmm::evaluate, and one tpgmm::Reproducer per thread — and every result equals the
// single-thread one bit for bit (tolerance 0: operator== on the Eigen matrices). And the EM's own
// threads (FitOptions::threads) while other threads fit at the same time.
// scripts/test.sh also builds and runs this target under ThreadSanitizer (build-tsan).

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <latch>
#include <string>
#include <thread>
#include <vector>

#include "test_util.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {
namespace {

constexpr int kThreads = 4;
constexpr int kRounds = 3;  // each thread goes over every case this many times

// One reproduction request: frames and times (from a demonstration or derived from one).
struct Case {
  std::string name;
  TaskParameters frames;
  Eigen::VectorXd t;
};

// Everything one pass computes for one case.
struct Result {
  Eigen::MatrixXd mean_cov;         // reproduce(), covariance on: mean
  Covariances sigma;                // reproduce(), covariance on: sigma
  Eigen::MatrixXd mean_only;        // reproduce(), covariance off, smooth 2 (fast path)
  Eigen::MatrixXd reproducer_mean;  // Reproducer::at, one sample per row
  std::vector<Eigen::MatrixXd> reproducer_sigma;
  bool operator==(const Result& o) const {
    return mean_cov == o.mean_cov && sigma == o.sigma && mean_only == o.mean_only &&
           reproducer_mean == o.reproducer_mean && reproducer_sigma == o.reproducer_sigma;
  }
};

struct Fixture {
  Skill skill;
  std::vector<Demonstration> demos;
  std::vector<Case> cases;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.demos = read_demonstrations(test::data_path("pbdlib-tpgmm01/demos.json"));
    FitOptions o;
    o.K = 3;
    x.skill = fit_skill(x.demos, o);
    for (const auto& d : x.demos) x.cases.push_back({d.name, d.frames, d.t});
    // Per-sample (time-varying) frames: demo01's frames drifting and turning over time.
    const Demonstration& d = x.demos.front();
    Case moving{"demo01-moving", {}, d.t};
    for (const auto& track : d.frames) {
      std::vector<Frame> samples;
      for (Eigen::Index k = 0; k < d.samples(); ++k) {
        const double a = 0.3 * static_cast<double>(k) / static_cast<double>(d.samples());
        Eigen::Matrix2d R;
        R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
        Frame f = track.samples.front();
        f.A = R * f.A;
        f.b += Eigen::Vector2d(0.01 * static_cast<double>(k), -0.005 * static_cast<double>(k));
        samples.push_back(f);
      }
      moving.frames.emplace_back(std::move(samples));
    }
    x.cases.push_back(std::move(moving));
    // Times outside the demonstrations' range (extrapolation) and denser than the data.
    x.cases.push_back(
        {"demo02-dense", x.demos[1].frames, Eigen::VectorXd::LinSpaced(1001, -0.5, 2.5)});
    return x;
  }();
  return f;
}

Result run_case(const Model& model, const Case& c) {
  Result r;
  const Trajectory full = reproduce(model, c.frames, c.t);
  r.mean_cov = full.mean;
  r.sigma = full.sigma;
  ReproduceOptions fast;
  fast.covariance = false;
  fast.smooth = 2;
  r.mean_only = reproduce(model, c.frames, c.t, fast).mean;

  Reproducer rep(model);
  const Eigen::Index T = c.t.size(), D = model.dim();
  r.reproducer_mean.resize(T, D);
  r.reproducer_sigma.assign(static_cast<std::size_t>(T), Eigen::MatrixXd());
  Eigen::VectorXd mean(D);
  std::vector<Frame> at(c.frames.size());
  bool all_constant = true;
  for (const auto& f : c.frames) all_constant = all_constant && f.is_constant();
  for (Eigen::Index k = 0; k < T; ++k) {
    if (k == 0 || !all_constant) {
      for (std::size_t j = 0; j < c.frames.size(); ++j) at[j] = c.frames[j].at(k);
      rep.set_frames(at);
    }
    rep.at(c.t[k], mean, &r.reproducer_sigma[static_cast<std::size_t>(k)]);
    r.reproducer_mean.row(k) = mean.transpose();
  }
  return r;
}

TEST(Threads, ConcurrentReproductionFromOneConstModelEqualsSingleThreadBitForBit) {
  const Fixture& f = fixture();
  const Model& model = f.skill.model;  // shared, const, read by every thread at once
  std::vector<Result> reference;
  for (const auto& c : f.cases) reference.push_back(run_case(model, c));
  const std::vector<DemoError> reference_errors = evaluate(model, f.demos, 2);

  // results[thread][round * cases + case]; each thread writes only its own slot.
  std::vector<std::vector<Result>> results(kThreads);
  std::vector<std::vector<std::vector<DemoError>>> errors(kThreads);
  std::latch start(kThreads);
  std::vector<std::thread> threads;
  for (int th = 0; th < kThreads; ++th) {
    threads.emplace_back([&, th] {
      start.arrive_and_wait();  // all threads begin together
      for (int round = 0; round < kRounds; ++round) {
        // A different case order per thread, so different code paths overlap in time.
        for (std::size_t q = 0; q < f.cases.size(); ++q) {
          const std::size_t c = (q + static_cast<std::size_t>(th)) % f.cases.size();
          results[static_cast<std::size_t>(th)].push_back(run_case(model, f.cases[c]));
        }
        errors[static_cast<std::size_t>(th)].push_back(evaluate(model, f.demos, 2));
      }
    });
  }
  for (auto& t : threads) t.join();

  for (int th = 0; th < kThreads; ++th) {
    const auto& mine = results[static_cast<std::size_t>(th)];
    ASSERT_EQ(mine.size(), static_cast<std::size_t>(kRounds) * f.cases.size());
    for (std::size_t k = 0; k < mine.size(); ++k) {
      const std::size_t c = (k % f.cases.size() + static_cast<std::size_t>(th)) % f.cases.size();
      EXPECT_TRUE(mine[k] == reference[c])
          << "thread " << th << ", round " << k / f.cases.size() << ", case " << f.cases[c].name
          << ": differs from the single-thread result";
    }
    for (const auto& e : errors[static_cast<std::size_t>(th)]) {
      ASSERT_EQ(e.size(), reference_errors.size());
      for (std::size_t m = 0; m < e.size(); ++m) {
        EXPECT_EQ(e[m].name, reference_errors[m].name);
        EXPECT_EQ(e[m].error, reference_errors[m].error) << "thread " << th << ", " << e[m].name;
      }
    }
  }
  // The reference itself is a real reproduction (not an empty or NaN result).
  for (std::size_t c = 0; c < f.cases.size(); ++c) {
    EXPECT_EQ(reference[c].mean_cov.rows(), f.cases[c].t.size());
    EXPECT_TRUE(reference[c].mean_cov.allFinite()) << f.cases[c].name;
    EXPECT_TRUE(reference[c].mean_only.allFinite()) << f.cases[c].name;
  }
}

TEST(Threads, ConcurrentProductOfGaussiansEqualsSingleThread) {
  const Fixture& f = fixture();
  const Model& model = f.skill.model;
  std::vector<Frame> frames;
  for (const auto& track : f.demos[2].frames) frames.push_back(track.samples.front());
  const std::vector<Gaussian> reference = product_of_gaussians(model, frames);
  std::vector<std::vector<Gaussian>> out(kThreads);
  std::latch start(kThreads);
  std::vector<std::thread> threads;
  for (int th = 0; th < kThreads; ++th) {
    threads.emplace_back([&, th] {
      start.arrive_and_wait();
      for (int k = 0; k < 200; ++k)
        out[static_cast<std::size_t>(th)] = product_of_gaussians(model, frames);
    });
  }
  for (auto& t : threads) t.join();
  for (int th = 0; th < kThreads; ++th) {
    ASSERT_EQ(out[static_cast<std::size_t>(th)].size(), reference.size());
    for (std::size_t i = 0; i < reference.size(); ++i) {
      EXPECT_TRUE(out[static_cast<std::size_t>(th)][i].mu == reference[i].mu)
          << "thread " << th << " component " << i;
      EXPECT_TRUE(out[static_cast<std::size_t>(th)][i].sigma == reference[i].sigma)
          << "thread " << th << " component " << i;
    }
  }
}

// The EM's own threads (FitOptions::threads = 2: blocks of samples split over two threads,
// per-thread sums reduced in thread order) while other threads run their own EMs with their own
// workspaces on the same const data: every result equals the single-call threads = 2 result bit for
// bit, and the one-thread fit to 1e-12 relative (another summation order).
TEST(Threads, ThreadedEmIsRepeatableAndRaceFree) {
  const Fixture& f = fixture();
  const LocalData data = to_local(f.demos);
  FitOptions o;
  o.K = 3;
  o.threads = 2;
  const Model init = init_time_based(data, 3);
  const FitResult reference = em(data, init, o);
  FitOptions one = o;
  one.threads = 1;
  EXPECT_LT(reference.model.max_relative_difference(em(data, init, one).model), 1e-12);
  std::vector<double> differences(kThreads, -1.0);
  std::latch start(kThreads);
  std::vector<std::thread> threads;
  for (int th = 0; th < kThreads; ++th) {
    threads.emplace_back([&, th] {
      EmWorkspace ws;  // kept across this thread's calls
      start.arrive_and_wait();
      double worst = 0.0;
      for (int round = 0; round < kRounds; ++round) {
        const FitResult r = em(data, init, o, ws);
        worst = std::max(worst, r.model.max_relative_difference(reference.model));
        if (r.report.loglik_trace != reference.report.loglik_trace) worst = 1.0;
      }
      differences[static_cast<std::size_t>(th)] = worst;
    });
  }
  for (auto& t : threads) t.join();
  for (int th = 0; th < kThreads; ++th) EXPECT_EQ(differences[static_cast<std::size_t>(th)], 0.0);
}

}  // namespace
}  // namespace tpgmm
