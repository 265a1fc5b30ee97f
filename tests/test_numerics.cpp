// Numerics on degenerate data: the tensor EM (fit), reproduction and every incremental technique
// (generative, model addition, direct update) either return finite results — a model that passes
// Model::validate (priors sum to one within 1e-9, covariances symmetric within 1e-9 relative and
// positive definite, every entry finite) and reproductions whose means and covariances are all
// finite — or stop with tpgmm::InvalidInput / tpgmm::NumericalError carrying a message. Never a
// NaN, never another exception, never a crash. Each case also pins which of the two happened (as
// measured; docs/RELIABILITY.md has the table), so a change of behaviour is seen.
// Finite is not enough: an EM that returns its start unchanged gives finite results everywhere.
// So each case's results are also held against the clean case (pbdlib-tpgmm01 unchanged, the
// first case): the EM's gain in mean log-likelihood over its start on the learned data (zero for
// an EM that returns its start; invariant under scaling, the log-determinants cancel) at least a
// stated fraction of the clean case's, and, where the degenerate data are the clean data in other
// units or frames (scaled, held samples, nearly singular frames), each result's eq. 17 errors
// within a stated relative distance of the clean case's (below, Bounds).
//
// The cases: duplicated demonstrations, duplicated (held) samples, collinear and constant
// demonstrations, data scaled by 1e-6 and 1e6, 10 frames, D = 10, K equal to the number of time
// steps, nearly singular frames (condition number 1e10).

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/local_data.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {
namespace {

using Demos = std::vector<Demonstration>;

struct Data {
  Demos learn, add;
  Eigen::Index K = 3;
  double reg = 1e-4;  // EM regularisation of the fit (the incremental techniques take the skill's)
};

// ---- data ---------------------------------------------------------------------------------------

// pbdlib-tpgmm01: demo01-03 learned, demo04 added (D = 2, P = 2, T = 200).
Data pbdlib() {
  static const Demos all = read_demonstrations(test::data_path("pbdlib-tpgmm01/demos.json"));
  return {Demos(all.begin(), all.begin() + 3), Demos(all.begin() + 3, all.end()), 3};
}

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

Eigen::MatrixXd random_rotation(std::mt19937_64& rng, Eigen::Index D) {
  Eigen::MatrixXd m(D, D);
  for (Eigen::Index k = 0; k < m.size(); ++k) m.data()[k] = uniform(rng, -1.0, 1.0);
  Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(m).householderQ();
  return q;
}

// A smooth D-dimensional demonstration seen from P random frames: the trajectory is the mean of
// the frames' images of one local curve (so every frame explains part of it).
Demonstration synthetic(const std::string& name, Eigen::Index T, Eigen::Index D, Eigen::Index P,
                        std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  Demonstration d;
  d.name = name;
  d.t = Eigen::VectorXd::LinSpaced(T, 0.01, 2.0);
  d.y = Eigen::MatrixXd::Zero(T, D);
  Eigen::VectorXd phase(D), amp(D);
  for (Eigen::Index k = 0; k < D; ++k) {
    phase[k] = uniform(rng, 0.0, 3.0);
    amp[k] = uniform(rng, 0.5, 1.5);
  }
  for (Eigen::Index j = 0; j < P; ++j) {
    Frame f{random_rotation(rng, D), Eigen::VectorXd(D)};
    for (Eigen::Index k = 0; k < D; ++k) f.b[k] = uniform(rng, -1.0, 1.0);
    for (Eigen::Index n = 0; n < T; ++n) {
      Eigen::VectorXd x(D);
      for (Eigen::Index k = 0; k < D; ++k)
        x[k] = amp[k] * std::sin(1.5 * d.t[n] + phase[k] + 0.3 * static_cast<double>(j));
      d.y.row(n) += ((f.A * x + f.b) / static_cast<double>(P)).transpose();
    }
    d.frames.emplace_back(std::move(f));
  }
  return d;
}

void for_each_demo(Data& x, const std::function<void(Demonstration&)>& f) {
  for (auto& d : x.learn) f(d);
  for (auto& d : x.add) f(d);
}

// n_learn demonstrations learned, n_add added.
Data synthetic_data(Eigen::Index T, Eigen::Index D, Eigen::Index P, Eigen::Index K, int n_learn = 3,
                    int n_add = 1) {
  Data x;
  for (int m = 0; m < n_learn + n_add; ++m) {
    Demonstration d =
        synthetic("demo" + std::to_string(m + 1), T, D, P, 1000 + static_cast<std::uint64_t>(m));
    (m < n_learn ? x.learn : x.add).push_back(std::move(d));
  }
  x.K = K;
  return x;
}

Data scaled(double space, double time) {
  Data x = pbdlib();
  for_each_demo(x, [&](Demonstration& d) {
    d.y *= space;
    d.t *= time;
    for (auto& f : d.frames) f.samples.front().b *= space;
  });
  return x;
}

Data nearly_singular(double s) {
  Data x = pbdlib();
  for_each_demo(x, [s](Demonstration& d) {
    Frame& f = d.frames[1].samples.front();
    f.A = f.A * Eigen::Vector2d(1.0, s).asDiagonal();
  });
  return x;
}

// ---- the cases ----------------------------------------------------------------------------------

struct Case {
  const char* name;
  const char* description;
  std::function<Data()> make;
  // Expected outcome of fit, reproduce, generative, addition, direct: 'F' finite, 'E' a clear
  // InvalidInput / NumericalError (as measured, docs/RELIABILITY.md).
  const char* expected;
  // With a fit: the EM's log-likelihood gain over its start at least gain_floor times the clean
  // case's. Each floor is half the ratio measured (GCC 12 -O3; the comment gives it), so an EM
  // returning its start (gain 0) fails every case.
  double gain_floor = 0.0;
  // The clean data in other units or frames: the mean normalised eq. 17 error on the learned
  // demonstrations of each finite result (reproduce, generative, addition, direct) within
  // same_as_clean relative of the clean case's (NAN: not comparable, the data differ). Each is
  // the largest measured difference, stated in the comment, with room for other compilers.
  double same_as_clean = NAN;
};

// The clean case's loglik gain: measured 0.280886 (8 EM iterations from the time-based init).
// 0.25 is 11 % below; an EM that returns its start gives 0.
constexpr double kCleanGainFloor = 0.25;

// The numbers after each case's expected outcomes are its gain_floor and same_as_clean (Case).
// Measured (GCC 12 -O3), the EM's gain as a ratio of the clean case's, and for the comparable
// cases the largest relative difference of a learned eq. 17 error from the clean case's:
// baseline 1; duplicated_demos 0.9995 (the added demonstration differs: not comparable);
// held_samples 1.029, 3.1e-3; collinear 0.719; constant 0.00697; scaled_1e-6 0.00446 (reg 1e-4
// swamps data of size 1e-6: not comparable); scaled_1e-6_reg_1e-16 142.5, 0.212 (model addition;
// the others 3.5e-4); scaled_1e6 1.026, 0.014; time_scaled_1e-6 1.223 (not comparable: the time
// bins' reg); time_scaled_1e6 0.9999, 4.4e-4; frames_10 0.206; dim_10 64.7; K_equals_T and
// K_equals_T_two_added 0.539; nearly_singular_frame and frame_at_the_limit 0.9998, 1.2e-4.
// The tolerances are 0.02 where the difference measured is below 5e-3, else the measured
// difference rounded up with at least 40 % room (0.05 for 0.014, 0.3 for 0.212).
const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"baseline", "pbdlib-tpgmm01, K = 3 (the reference point)", pbdlib, "FFFFF", 0.5, 0.0},
      {"duplicated_demos", "every learned demonstration twice; the added one a copy of demo01",
       [] {
         Data x = pbdlib();
         const Demos first = x.learn;
         for (auto d : first) {
           d.name += "-copy";
           x.learn.push_back(d);
         }
         x.add = {first.front()};
         x.add.front().name = "demo01-again";
         return x;
       },
       "FFFFF", 0.5, NAN},
      {"held_samples", "every position held for two samples (y[2k+1] = y[2k])",
       [] {
         Data x = pbdlib();
         for_each_demo(x, [](Demonstration& d) {
           for (Eigen::Index n = 1; n < d.samples(); n += 2) d.y.row(n) = d.y.row(n - 1);
         });
         return x;
       },
       "FFFFF", 0.5, 0.02},
      {"collinear", "every sample on the line y2 = 0.5 y1 + 1 (rank-one spatial data)",
       [] {
         Data x = pbdlib();
         for_each_demo(x, [](Demonstration& d) { d.y.col(1) = 0.5 * d.y.col(0).array() + 1.0; });
         return x;
       },
       "FFFFF", 0.35, NAN},
      {"constant", "every demonstration stands still at its first sample",
       [] {
         Data x = pbdlib();
         for_each_demo(x, [](Demonstration& d) { d.y.rowwise() = Eigen::RowVectorXd(d.y.row(0)); });
         return x;
       },
       "FFFFF", 0.0034, NAN},
      {"scaled_1e-6", "positions and frame origins multiplied by 1e-6 (reg 1e-4 as usual)",
       [] { return scaled(1e-6, 1.0); }, "FFFFF", 0.0022, NAN},
      {"scaled_1e-6_reg_1e-16", "the same with reg scaled to the data (1e-16)",
       [] {
         Data x = scaled(1e-6, 1.0);
         x.reg = 1e-16;
         return x;
       },
       "FFFFF", 71, 0.3},
      {"scaled_1e6", "positions and frame origins multiplied by 1e6",
       [] { return scaled(1e6, 1.0); }, "FFFFF", 0.5, 0.05},
      {"time_scaled_1e-6", "time multiplied by 1e-6 (t in 1e-8 .. 2e-6)",
       [] { return scaled(1.0, 1e-6); }, "FFFFF", 0.6, NAN},
      {"time_scaled_1e6", "time multiplied by 1e6 (t in 1e4 .. 2e6)",
       [] { return scaled(1.0, 1e6); }, "FFFFF", 0.5, 0.02},
      {"frames_10", "synthetic, D = 2, P = 10 random frames, T = 100, K = 3",
       [] { return synthetic_data(100, 2, 10, 3); }, "FFFFF", 0.1, NAN},
      {"dim_10", "synthetic, D = 10, P = 2, T = 100, K = 3",
       [] { return synthetic_data(100, 10, 2, 3); }, "FFFFF", 32, NAN},
      {"K_equals_T", "synthetic, D = 2, P = 2, T = K = 12, 3 learned + 1 added",
       [] { return synthetic_data(12, 2, 2, 12); }, "FFFEE", 0.26, NAN},
      {"K_equals_T_two_added", "synthetic, D = 2, P = 2, T = K = 12, 3 learned + 2 added",
       [] { return synthetic_data(12, 2, 2, 12, 3, 2); }, "FFFFF", 0.26, NAN},
      {"K_equals_T_one_demo", "pbdlib demo01 alone, T = K = 200",
       [] {
         Data x = pbdlib();
         x.learn.resize(1);
         x.K = 200;
         return x;
       },
       "EEEEE", 0.0, NAN},
      {"nearly_singular_frame", "frame 2's A = R diag(1, 1e-10) (condition number 1e10)",
       [] { return nearly_singular(1e-10); }, "FFFFF", 0.5, 0.02},
      {"frame_at_the_limit", "frame 2's A = R diag(1, 2e-12), just inside the accepted 1e-12",
       [] { return nearly_singular(2e-12); }, "FFFFF", 0.5, 0.02},
  };
  return c;
}

// ---- checks -------------------------------------------------------------------------------------

// 'F' with details, 'E' with the message, or a failure description ("NaN ...", "exception ...").
struct Outcome {
  char kind = '?';  // F, E, or X (a failure of the contract)
  std::string text;
  // 'F' with demonstrations: the eq. 17 error of each demonstration normalised by its spread (or,
  // for one that stands still, by its size), the mean over the learned ones and the largest.
  double learned = NAN, error = NAN;
};

// A result is finite if the model validates and its reproductions for every demonstration
// (with covariance) are finite everywhere.
Outcome check_model(const Model& m, const Demos& demos, const std::string& what,
                    std::size_t n_learned = 0) {
  try {
    m.validate(what);
  } catch (const InvalidInput& e) {
    return {'X', std::string("invalid model: ") + e.what()};
  }
  double worst = 0.0, worst_rel = 0.0, normalised = 0.0, learned = 0.0;
  for (std::size_t n = 0; n < demos.size(); ++n) {
    const Demonstration& d = demos[n];
    Trajectory tr;
    try {
      tr = reproduce(m, d.frames, d.t);
    } catch (const NumericalError& e) {
      return {'E', std::string("reproduce: ") + e.what()};
    }
    if (!tr.mean.allFinite()) return {'X', "NaN/inf in the reproduced mean of " + d.name};
    for (const auto& s : tr.sigma) {
      if (!s.allFinite()) return {'X', "NaN/inf in a reproduced covariance of " + d.name};
    }
    // The demonstration's spread: mean distance of its samples from their centroid.
    const double spread = (d.y.rowwise() - d.y.colwise().mean()).rowwise().norm().mean();
    const double e = mean_euclidean_error(tr.mean, d.y);
    if (!std::isfinite(e)) return {'X', "eq. 17 error is not finite for " + d.name};
    worst = std::max(worst, e);
    const double size = d.y.cwiseAbs().maxCoeff();
    worst_rel = std::max(worst_rel, spread > 1e-12 * size ? e / spread : HUGE_VAL);
    // Normalised: by the spread, or for a demonstration that stands still by its size.
    const double e_n = e / (spread > 1e-12 * size ? spread : size);
    normalised = std::max(normalised, e_n);
    if (n < n_learned) learned += e_n / static_cast<double>(n_learned);
  }
  char buf[96];
  if (demos.empty()) return {'F', ""};
  if (std::isfinite(worst_rel)) {
    std::snprintf(buf, sizeof buf, "eq. 17 <= %.3g (%.3g x spread)", worst, worst_rel);
  } else {
    std::snprintf(buf, sizeof buf, "eq. 17 <= %.3g (no spread)", worst);
  }
  return {'F', buf, n_learned > 0 ? learned : NAN, normalised};
}

Outcome guarded(const std::function<Outcome()>& f) {
  try {
    return f();
  } catch (const InvalidInput& e) {
    if (std::string(e.what()).size() < 10) return {'X', "InvalidInput without a clear message"};
    return {'E', std::string("InvalidInput: ") + e.what()};
  } catch (const NumericalError& e) {
    if (std::string(e.what()).size() < 10) return {'X', "NumericalError without a clear message"};
    return {'E', std::string("NumericalError: ") + e.what()};
  } catch (const std::exception& e) {
    return {'X', std::string("unexpected exception: ") + e.what()};
  }
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class Numerics : public ::testing::TestWithParam<Case> {};

// Every operation on one case's data, and the EM's gain over its start.
struct Results {
  Outcome out[5];     // fit, reproduce, generative, addition, direct
  Outcome start;      // the EM's start, reproduced on every demonstration
  double gain = NAN;  // mean loglik on the learned data: the fit's minus its start's
};
const char* const kOps[] = {"fit", "reproduce", "generative", "addition", "direct"};

Results run(const Data& x) {
  Results r;
  Outcome* out = r.out;
  Demos all = x.learn;
  all.insert(all.end(), x.add.begin(), x.add.end());
  FitOptions o;
  o.K = x.K;
  o.reg = x.reg;
  Skill skill;
  bool have_skill = false;
  out[0] = guarded([&] {
    skill = fit_skill(x.learn, o);
    have_skill = true;
    Outcome f = check_model(skill.model, {}, "fit");  // the model only; reproduction is next
    char buf[96];
    std::snprintf(buf, sizeof buf, "%d EM iterations (%s)", skill.fit.iterations,
                  to_string(skill.fit.stop));
    if (f.kind == 'F') f.text = buf;
    return f;
  });
  if (have_skill && out[0].kind == 'F') {
    out[1] = guarded([&] { return check_model(skill.model, all, "fit", x.learn.size()); });
    ModelAdditionOptions ma;
    ma.max_evaluations = 3000;  // bounded: the cases are about numbers, not optimiser budgets
    out[2] = guarded([&] {
      return check_model(add_generative(skill, x.add).skill.model, all, "generative",
                         x.learn.size());
    });
    out[3] = guarded([&] {
      return check_model(add_by_model_addition(skill, x.add, ma).skill.model, all, "addition",
                         x.learn.size());
    });
    out[4] = guarded([&] {
      return check_model(add_by_direct_update(skill, x.add).skill.model, all, "direct",
                         x.learn.size());
    });
  } else {
    for (int k = 1; k < 5; ++k) out[k] = {'E', "(no skill: fit stopped)"};
  }
  // The EM's start (the time-based init on the learned data), reproduced on every demonstration:
  // what an EM that returns its start unchanged would give.
  r.start = guarded([&] {
    return check_model(initialise(to_local(x.learn), x.K, o.init), all, "start", x.learn.size());
  });
  if (have_skill && out[0].kind == 'F') {
    const LocalData learned = to_local(x.learn);
    r.gain = mean_log_likelihood(learned, skill.model) -
             mean_log_likelihood(learned, initialise(learned, x.K, o.init));
  }
  return r;
}

const Results& clean() {
  static const Results r = run(pbdlib());
  return r;
}

TEST(Numerics, CleanCaseEmGainsOverItsStart) {
  std::printf("[ numerics ] clean case: loglik gain over the start %.6g\n", clean().gain);
  EXPECT_GT(clean().gain, kCleanGainFloor);
}

TEST_P(Numerics, FiniteOrAClearError) {
  const Case& c = GetParam();
  const Results r = run(c.make());
  const Outcome* out = r.out;
  std::printf("[ numerics ] %s: %s\n", c.name, c.description);
  for (int k = 0; k < 5; ++k) {
    const double rel = out[k].learned / clean().out[k].learned - 1.0;
    std::printf(
        "[ numerics ]   %-10s %c %s (normalised: learned %.4g, largest %.4g; learned vs the clean "
        "case %+.3g)\n",
        kOps[k], out[k].kind, out[k].text.c_str(), out[k].learned, out[k].error, rel);
  }
  std::printf("[ numerics ]   %-10s %c %s (normalised: learned %.4g, largest %.4g)\n", "start",
              r.start.kind, r.start.text.c_str(), r.start.learned, r.start.error);
  std::printf("[ numerics ]   loglik gain over the start %.6g (clean case %.6g, ratio %.4g)\n",
              r.gain, clean().gain, r.gain / clean().gain);
  for (int k = 0; k < 5; ++k) {
    EXPECT_NE(out[k].kind, 'X') << c.name << " / " << kOps[k] << ": " << out[k].text;
    EXPECT_EQ(out[k].kind, c.expected[k])
        << c.name << " / " << kOps[k] << ": expected "
        << (c.expected[k] == 'F' ? "finite results" : "a clear error") << ", got: " << out[k].text;
  }
  if (out[0].kind == 'F') {
    EXPECT_GE(r.gain, c.gain_floor * clean().gain)
        << c.name << ": the EM gained " << r.gain << " in mean log-likelihood over its start, "
        << r.gain / clean().gain << " of the clean case's (floor " << c.gain_floor << ")";
  }
  if (!std::isnan(c.same_as_clean)) {
    for (int k = 1; k < 5; ++k) {
      if (out[k].kind != 'F') continue;
      EXPECT_NEAR(out[k].learned, clean().out[k].learned, c.same_as_clean * clean().out[k].learned)
          << c.name << " / " << kOps[k]
          << ": the learned demonstrations' normalised eq. 17 error differs from the clean "
             "case's";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, Numerics, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<Case>& i) {
                           std::string n = i.param.name;
                           for (auto& ch : n)
                             if (ch == '-') ch = 'm';
                           return n;
                         });

}  // namespace
}  // namespace tpgmm
