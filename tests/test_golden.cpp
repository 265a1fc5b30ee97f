// Golden tests against the reference implementation's own numbers (pbdlib-matlab's tensor EM under
// Octave), in data/*/reference*.json. How each file was produced, and the reference's
// quirks (time scale, open last init bin, stop rule), are in data/README.md.

#include <gtest/gtest.h>

#include <cstdio>

#include "test_util.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"

namespace tpgmm::test {
namespace {

struct Case {
  std::string folder, reference;
  double time_scale;
};

// The reference of pbdlib-tpgmr01 was fitted on t * 0.1 (IEEE multiplication, as demo_TPGMR01).
std::vector<Demonstration> load_demos(const Case& c) {
  auto demos = read_demonstrations(data_path(c.folder + "/demos.json"));
  if (c.time_scale != 1.0)
    for (auto& d : demos) d.t = d.t * c.time_scale;
  return demos;
}

FitOptions reference_options(const nlohmann::json& ref) {
  FitOptions o;
  o.K = ref["settings"]["nbStates"].get<int>();
  o.reg = ref["settings"]["diagRegFact"].get<double>();
  o.min_iter = ref["settings"]["nbMinSteps"].get<int>();
  o.max_iter = ref["settings"]["nbMaxSteps"].get<int>();
  o.tol = ref["settings"]["maxDiffLL"].get<double>();
  o.init.reg = ref["settings"]["init_diagRegFact"].get<double>();
  o.init.close_last_bin = false;  // the reference's bins
  return o;
}

class Golden : public ::testing::TestWithParam<Case> {
 protected:
  void SetUp() override {
    ref = load_json(data_path(GetParam().folder + "/" + GetParam().reference));
    demos = load_demos(GetParam());
    data = to_local(demos);
    options = reference_options(ref);
  }
  nlohmann::json ref;
  std::vector<Demonstration> demos;
  LocalData data;
  FitOptions options;
};

// Our time-based init with the reference's open last bin is its init_model; with the last bin
// closed it is init_model_closed_last_bin. Tolerance 1e-12 relative (mean/cov summation order).
TEST_P(Golden, TimeBasedInitMatchesReference) {
  InitOptions open = options.init;
  const Model ours = init_time_based(data, options.K, open);
  const Model theirs = model_from_reference(ref["init_model"]);
  EXPECT_LT(ours.max_relative_difference(theirs), 1e-12);

  InitOptions closed = open;
  closed.close_last_bin = true;
  const Model ours_closed = init_time_based(data, options.K, closed);
  EXPECT_LT(
      ours_closed.max_relative_difference(model_from_reference(ref["init_model_closed_last_bin"])),
      1e-12);
}

// One E+M step from the reference's init_model gives its one_iteration_model to 1e-9 relative
// (the tolerance), and LL(1) of the trace.
TEST_P(Golden, OneIterationFromReferenceInit) {
  FitOptions one = options;
  one.max_iter = 1;
  const FitResult r = em(data, model_from_reference(ref["init_model"]), one);
  EXPECT_EQ(r.report.iterations, 1);
  const double d =
      r.model.max_relative_difference(model_from_reference(ref["one_iteration_model"]));
  std::printf("[ %s ] one iteration: max relative difference %.3g\n", GetParam().reference.c_str(),
              d);
  EXPECT_LT(d, 1e-9);
  EXPECT_NEAR(r.report.loglik_trace.at(0), ref["loglik_trace"][0].get<double>(), 1e-12);
}

// The full EM from init_model: same iteration count and stop reason, the whole LL trace to 1e-10,
// final model to 1e-8 relative (rounding grows a little over the iterations: we measure about
// 1e-13), final log-likelihood to 1e-10.
TEST_P(Golden, FullFitFromReferenceInit) {
  const FitResult r = em(data, model_from_reference(ref["init_model"]), options);
  EXPECT_EQ(r.report.iterations, ref["iterations"].get<int>());
  ASSERT_EQ(r.report.loglik_trace.size(), ref["loglik_trace"].size());
  for (std::size_t n = 0; n < r.report.loglik_trace.size(); ++n) {
    EXPECT_NEAR(r.report.loglik_trace[n], ref["loglik_trace"][n].get<double>(), 1e-10)
        << "LL(" << n + 1 << ")";
  }
  const double d = r.model.max_relative_difference(model_from_reference(ref["final_model"]));
  std::printf("[ %s ] full fit: %d iterations (%s), max relative difference %.3g\n",
              GetParam().reference.c_str(), r.report.iterations, to_string(r.report.stop), d);
  EXPECT_LT(d, 1e-8);
  EXPECT_NEAR(r.report.loglik, ref["final_model_loglik"].get<double>(), 1e-10);
  const std::string reason = ref["stop_reason"].get<std::string>();
  if (reason.find("decreased") != std::string::npos) {
    EXPECT_EQ(r.report.stop, StopReason::LogLikDecreased);
  } else {
    EXPECT_EQ(r.report.stop, StopReason::Converged);
  }
}

// tpgmm::fit end to end (our init with the reference's open bin + EM) equals the reference.
TEST_P(Golden, FitEndToEndWithReferenceBins) {
  const FitResult r = fit(demos, options);
  EXPECT_EQ(r.report.iterations, ref["iterations"].get<int>());
  EXPECT_LT(r.model.max_relative_difference(model_from_reference(ref["final_model"])), 1e-8);
}

// Our default closes the last bin (every sample initialises a component). Shows how much that
// changes the result: printed, and bounded: the eq. 17 errors stay within 2e-3 of the reference's
// (measured: a few 1e-6 on these sets).
TEST_P(Golden, ClosedLastBinDifferenceIsSmall) {
  FitOptions closed = options;
  closed.init.close_last_bin = true;
  const FitResult r = fit(demos, closed);
  const Model theirs = model_from_reference(ref["final_model"]);
  const auto errors = evaluate(r.model, demos);
  double worst = 0.0;
  for (std::size_t k = 0; k < errors.size(); ++k) {
    worst = std::max(worst, std::abs(errors[k].error - ref["rms"][k]["value"].get<double>()));
  }
  std::printf(
      "[ %s ] closed last bin: %d iterations (reference %d), model max relative "
      "difference %.3g, largest change of an eq. 17 error %.3g\n",
      GetParam().reference.c_str(), r.report.iterations, ref["iterations"].get<int>(),
      r.model.max_relative_difference(theirs), worst);
  EXPECT_LT(worst, 2e-3);
}

// Reproductions with the listed frames from the reference's final_model: the K product Gaussians
// (eq. 2) to 1e-9 relative, the GMR mean to 1e-6 absolute (the tolerance; measured about
// 1e-12); and the same from our own fitted model.
TEST_P(Golden, ReproductionsMatchReference) {
  const Model theirs = model_from_reference(ref["final_model"]);
  const Model ours = fit(demos, options).model;
  for (const auto& rep : ref["reproductions"]) {
    SCOPED_TRACE(rep["demo"].get<std::string>());
    std::vector<Frame> frames;
    TaskParameters tp;
    for (const auto& f : rep["frames"]) {
      frames.push_back({mat(f["A"]), vec(f["b"])});
      tp.emplace_back(frames.back());
    }
    const auto products = product_of_gaussians(theirs, frames);
    for (std::size_t i = 0; i < products.size(); ++i) {
      EXPECT_LT(rel_diff(products[i].mu, vec(rep["product"]["mu"][i])), 1e-9);
      EXPECT_LT(rel_diff(products[i].sigma, mat(rep["product"]["sigma"][i])), 1e-9);
    }
    const Eigen::VectorXd t = vec(rep["t"]);
    const Eigen::MatrixXd expected = mat(rep["mean"]);
    EXPECT_MATRIX_NEAR(reproduce(theirs, tp, t).mean, expected, 1e-6);
    EXPECT_MATRIX_NEAR(reproduce(ours, tp, t).mean, expected, 1e-6);
    if (rep.contains("sigma")) {
      // GMR.m adds model.params_diagRegFact·I (here the fit's diagRegFact) to expSigma; ours has
      // no added regularisation. Tolerance 1e-9 relative.
      const Trajectory tr = reproduce(theirs, tp, t);
      const double gmr_reg = ref["settings"]["diagRegFact"].get<double>();
      for (std::size_t k = 0; k < tr.sigma.size(); ++k) {
        Eigen::MatrixXd s = mat(rep["sigma"][k]);
        s.diagonal().array() -= gmr_reg;
        ASSERT_LT(rel_diff(tr.sigma[k], s), 1e-9) << "sample " << k;
      }
    }
  }
}

// evaluate() on our fit gives the listed eq. 17 errors to 1e-9 relative.
TEST_P(Golden, EvaluateGivesReferenceErrors) {
  const FitResult r = fit(demos, options);
  const auto errors = evaluate(r.model, demos);
  ASSERT_EQ(errors.size(), ref["rms"].size());
  for (std::size_t k = 0; k < errors.size(); ++k) {
    EXPECT_EQ(errors[k].name, ref["rms"][k]["demo"].get<std::string>());
    const double expected = ref["rms"][k]["value"].get<double>();
    EXPECT_NEAR(errors[k].error, expected, 1e-9 * expected) << errors[k].name;
  }
}

INSTANTIATE_TEST_SUITE_P(Pbdlib, Golden,
                         ::testing::Values(Case{"pbdlib-tpgmm01", "reference.json", 1.0},
                                           Case{"pbdlib-tpgmr01", "reference.json", 0.1},
                                           Case{"pbdlib-tpgmr01", "reference-k4-reg1e-8.json",
                                                0.1}),
                         [](const auto& info) {
                           std::string n = info.param.folder + "_" + info.param.reference;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

// The CLI end to end: `tpgmm fit --open-last-bin` then `tpgmm evaluate --format json` prints the
// reference's errors (pbdlib-tpgmm01 needs no time scaling).
TEST(GoldenCli, FitThenEvaluateMatchesReference) {
  const auto ref = load_json(data_path("pbdlib-tpgmm01/reference.json"));
  const std::string demos = data_path("pbdlib-tpgmm01/demos.json");
  const std::string skill = ::testing::TempDir() + "/golden_cli_skill.json";
  const auto f = run_cli("fit " + demos + " -k 3 --open-last-bin -o " + skill, "golden_fit");
  ASSERT_EQ(f.code, 0) << f.err;
  const auto e = run_cli("evaluate " + skill + " " + demos + " --format json", "golden_eval");
  ASSERT_EQ(e.code, 0) << e.err;
  const auto out = nlohmann::json::parse(e.out);
  ASSERT_EQ(out["demos"].size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    const double expected = ref["rms"][k]["value"].get<double>();
    EXPECT_NEAR(out["demos"][k]["error"].get<double>(), expected, 1e-9 * expected);
  }
  const auto i = run_cli("info " + skill + " --format json", "golden_info");
  ASSERT_EQ(i.code, 0) << i.err;
  const auto info = nlohmann::json::parse(i.out);
  EXPECT_EQ(info["iterations"].get<int>(), ref["iterations"].get<int>());
  EXPECT_EQ(info["sample_count"].get<int>(), 800);
  EXPECT_EQ(info["memory_demos"].get<int>(), 4);
  EXPECT_NEAR(info["loglik"].get<double>(), ref["final_model_loglik"].get<double>(), 1e-10);
}

}  // namespace
}  // namespace tpgmm::test
