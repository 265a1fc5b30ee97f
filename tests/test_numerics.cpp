// Numerics on degenerate data: the tensor EM (fit), reproduction and every incremental technique
// (generative, model addition, direct update) either return finite results — a model that passes
// Model::validate (priors sum to one within 1e-9, covariances symmetric within 1e-9 relative and
// positive definite, every entry finite) and reproductions whose means and covariances are all
// finite — or stop with tpgmm::InvalidInput / tpgmm::NumericalError carrying a message. Never a
// NaN, never another exception, never a crash. Each case also pins which of the two happened (as
// measured; docs/RELIABILITY.md has the table), so a change of behaviour is seen.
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
};

const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"baseline", "pbdlib-tpgmm01, K = 3 (the reference point)", pbdlib, "FFFFF"},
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
       "FFFFF"},
      {"held_samples", "every position held for two samples (y[2k+1] = y[2k])",
       [] {
         Data x = pbdlib();
         for_each_demo(x, [](Demonstration& d) {
           for (Eigen::Index n = 1; n < d.samples(); n += 2) d.y.row(n) = d.y.row(n - 1);
         });
         return x;
       },
       "FFFFF"},
      {"collinear", "every sample on the line y2 = 0.5 y1 + 1 (rank-one spatial data)",
       [] {
         Data x = pbdlib();
         for_each_demo(x, [](Demonstration& d) { d.y.col(1) = 0.5 * d.y.col(0).array() + 1.0; });
         return x;
       },
       "FFFFF"},
      {"constant", "every demonstration stands still at its first sample",
       [] {
         Data x = pbdlib();
         for_each_demo(x, [](Demonstration& d) { d.y.rowwise() = Eigen::RowVectorXd(d.y.row(0)); });
         return x;
       },
       "FFFFF"},
      {"scaled_1e-6", "positions and frame origins multiplied by 1e-6 (reg 1e-4 as usual)",
       [] { return scaled(1e-6, 1.0); }, "FFFFF"},
      {"scaled_1e-6_reg_1e-16", "the same with reg scaled to the data (1e-16)",
       [] {
         Data x = scaled(1e-6, 1.0);
         x.reg = 1e-16;
         return x;
       },
       "FFFFF"},
      {"scaled_1e6", "positions and frame origins multiplied by 1e6",
       [] { return scaled(1e6, 1.0); }, "FFFFF"},
      {"time_scaled_1e-6", "time multiplied by 1e-6 (t in 1e-8 .. 2e-6)",
       [] { return scaled(1.0, 1e-6); }, "FFFFF"},
      {"time_scaled_1e6", "time multiplied by 1e6 (t in 1e4 .. 2e6)",
       [] { return scaled(1.0, 1e6); }, "FFFFF"},
      {"frames_10", "synthetic, D = 2, P = 10 random frames, T = 100, K = 3",
       [] { return synthetic_data(100, 2, 10, 3); }, "FFFFF"},
      {"dim_10", "synthetic, D = 10, P = 2, T = 100, K = 3",
       [] { return synthetic_data(100, 10, 2, 3); }, "FFFFF"},
      {"K_equals_T", "synthetic, D = 2, P = 2, T = K = 12, 3 learned + 1 added",
       [] { return synthetic_data(12, 2, 2, 12); }, "FFFEE"},
      {"K_equals_T_two_added", "synthetic, D = 2, P = 2, T = K = 12, 3 learned + 2 added",
       [] { return synthetic_data(12, 2, 2, 12, 3, 2); }, "FFFFF"},
      {"K_equals_T_one_demo", "pbdlib demo01 alone, T = K = 200",
       [] {
         Data x = pbdlib();
         x.learn.resize(1);
         x.K = 200;
         return x;
       },
       "EEEEE"},
      {"nearly_singular_frame", "frame 2's A = R diag(1, 1e-10) (condition number 1e10)",
       [] { return nearly_singular(1e-10); }, "FFFFF"},
      {"frame_at_the_limit", "frame 2's A = R diag(1, 2e-12), just inside the accepted 1e-12",
       [] { return nearly_singular(2e-12); }, "FFFFF"},
  };
  return c;
}

// ---- checks -------------------------------------------------------------------------------------

// 'F' with details, 'E' with the message, or a failure description ("NaN ...", "exception ...").
struct Outcome {
  char kind = '?';  // F, E, or X (a failure of the contract)
  std::string text;
};

// A result is finite if the model validates and its reproductions for every demonstration
// (with covariance) are finite everywhere.
Outcome check_model(const Model& m, const Demos& demos, const std::string& what) {
  try {
    m.validate(what);
  } catch (const InvalidInput& e) {
    return {'X', std::string("invalid model: ") + e.what()};
  }
  double worst = 0.0, worst_rel = 0.0;
  for (const auto& d : demos) {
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
  }
  char buf[96];
  if (demos.empty()) return {'F', ""};
  if (std::isfinite(worst_rel)) {
    std::snprintf(buf, sizeof buf, "eq. 17 <= %.3g (%.3g x spread)", worst, worst_rel);
  } else {
    std::snprintf(buf, sizeof buf, "eq. 17 <= %.3g (no spread)", worst);
  }
  return {'F', buf};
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

TEST_P(Numerics, FiniteOrAClearError) {
  const Case& c = GetParam();
  const Data x = c.make();
  Demos all = x.learn;
  all.insert(all.end(), x.add.begin(), x.add.end());
  FitOptions o;
  o.K = x.K;
  o.reg = x.reg;

  const char* ops[] = {"fit", "reproduce", "generative", "addition", "direct"};
  Outcome out[5];
  Skill skill;
  bool have_skill = false;
  out[0] = guarded([&] {
    skill = fit_skill(x.learn, o);
    have_skill = true;
    Outcome r = check_model(skill.model, {}, "fit");  // the model only; reproduction is next
    char buf[96];
    std::snprintf(buf, sizeof buf, "%d EM iterations (%s)", skill.fit.iterations,
                  to_string(skill.fit.stop));
    if (r.kind == 'F') r.text = buf;
    return r;
  });
  if (have_skill && out[0].kind == 'F') {
    out[1] = guarded([&] { return check_model(skill.model, all, "fit"); });
    ModelAdditionOptions ma;
    ma.max_evaluations = 3000;  // bounded: the cases are about numbers, not optimiser budgets
    out[2] = guarded(
        [&] { return check_model(add_generative(skill, x.add).skill.model, all, "generative"); });
    out[3] = guarded([&] {
      return check_model(add_by_model_addition(skill, x.add, ma).skill.model, all, "addition");
    });
    out[4] = guarded(
        [&] { return check_model(add_by_direct_update(skill, x.add).skill.model, all, "direct"); });
  } else {
    for (int k = 1; k < 5; ++k) out[k] = {'E', "(no skill: fit stopped)"};
  }

  std::printf("[ numerics ] %s: %s\n", c.name, c.description);
  for (int k = 0; k < 5; ++k) {
    std::printf("[ numerics ]   %-10s %c %s\n", ops[k], out[k].kind, out[k].text.c_str());
  }
  for (int k = 0; k < 5; ++k) {
    EXPECT_NE(out[k].kind, 'X') << c.name << " / " << ops[k] << ": " << out[k].text;
    EXPECT_EQ(out[k].kind, c.expected[k])
        << c.name << " / " << ops[k] << ": expected "
        << (c.expected[k] == 'F' ? "finite results" : "a clear error") << ", got: " << out[k].text;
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
