// Bad input through the CLI: every case writes a small bad file (the real demonstrations or a real
// skill, parsed, broken in one place, dumped), runs `tpgmm` and checks the tool's contract (README,
// docs/FORMATS.md): exit code 2, exactly one line on stderr naming the file, the demonstration or
// frame where there is one, and the problem; nothing on stdout and no output file written.

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_util.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {
namespace {

using json = nlohmann::ordered_json;
using test::CliResult;
using test::data_path;
using test::read_all;
using test::write_text;

const std::string& demos_path() {
  static const std::string path = data_path("pbdlib-tpgmm01/demos.json");
  return path;
}

const std::string& demos_text() {
  static const std::string text = read_all(demos_path());
  return text;
}

json demos_json() { return json::parse(demos_text()); }

// A skill fitted from the real demonstrations, as `fit` writes it.
const std::string& skill_text() {
  static const std::string text = [] {
    FitOptions o;
    o.K = 3;
    return skill_to_json(fit_skill(read_demonstrations(demos_path()), o));
  }();
  return text;
}

json skill_json() { return json::parse(skill_text()); }

// Suite.Name of the running test: keeps the files of parallel test processes apart.
std::string test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  std::replace(name.begin(), name.end(), '/', '_');  // parameterised tests: "Fields/Suite.Name/x"
  return name;
}

// A path in the test temp dir, unique per test.
std::string temp_path(const std::string& what) {
  return ::testing::TempDir() + "tpgmm_bad_" + test_name() + "_" + what;
}

std::string write_temp(const std::string& what, const std::string& text) {
  const std::string path = temp_path(what);
  write_text(path, text);
  return path;
}

std::string write_temp(const std::string& what, const json& j) {
  return write_temp(what, j.dump());
}

CliResult cli(const std::string& args) { return test::run_cli(args, test_name()); }

// Exit 2, one line on stderr (a single '\n', at the end) holding every word, empty stdout.
::testing::AssertionResult bad_input(const CliResult& r, const std::vector<std::string>& words) {
  auto fail = [&r]() {
    return ::testing::AssertionFailure()
           << "exit " << r.code << ", stderr: \"" << r.err << "\", stdout: \"" << r.out << "\"\n";
  };
  if (r.code != 2) return fail() << "expected exit code 2";
  if (r.err.empty() || r.err.back() != '\n' || std::count(r.err.begin(), r.err.end(), '\n') != 1) {
    return fail() << "expected exactly one line on stderr";
  }
  if (!r.out.empty()) return fail() << "expected nothing on stdout";
  for (const auto& w : words) {
    if (r.err.find(w) == std::string::npos)
      return fail() << "stderr does not contain \"" << w << "\"";
  }
  return ::testing::AssertionSuccess();
}

// `tpgmm fit BAD -k K -o OUT` must fail with `words` in the message and write no OUT.
void expect_fit_rejects(const std::string& demos, const std::vector<std::string>& words,
                        int K = 3) {
  const std::string out = temp_path("skill.json");
  std::filesystem::remove(out);
  const CliResult r = cli("fit " + demos + " -k " + std::to_string(K) + " -o " + out);
  EXPECT_TRUE(bad_input(r, words));
  EXPECT_FALSE(std::filesystem::exists(out)) << out << " was written";
}

// ---- demonstration files -------------------------------------------------------------------

TEST(BadDemos, NanInY) {
  // NaN is not JSON: write the literal token where demo02's y[5][0] was.
  json d = demos_json();
  d["demos"][1]["y"][5][0] = 12345.5;
  std::string text = d.dump();
  text.replace(text.find("12345.5"), 7, "NaN");
  expect_fit_rejects(write_temp("demos.json", text), {temp_path("demos.json"), "demo 'demo02'",
                                                      "y[6][1]", "not valid JSON", "NaN"});
}

TEST(BadDemos, InfinityInFrameB) {
  // 1e999 is valid JSON syntax but overflows a double.
  json d = demos_json();
  d["demos"][1]["frames"][1]["b"][0] = 12345.5;
  std::string text = d.dump();
  text.replace(text.find("12345.5"), 7, "1e999");
  expect_fit_rejects(write_temp("demos.json", text),
                     {temp_path("demos.json"), "demo 'demo02'", "frame 2", "b[1]", "not a finite"});
}

TEST(BadDemos, YRowOfTheWrongLength) {
  json d = demos_json();
  d["demos"][1]["y"][5].push_back(1.0);
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "demo 'demo02'", "y[6]", "3 entries, expected 2"});
}

TEST(BadDemos, YWithFewerRowsThanT) {
  json d = demos_json();
  d["demos"][1]["y"].erase(d["demos"][1]["y"].size() - 1);
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "demo 'demo02'", "y", "199 rows, expected 200"});
}

TEST(BadDemos, AWithThreeRowsForDimTwo) {
  json d = demos_json();
  d["demos"][1]["frames"][1]["A"].push_back({1.0, 0.0});  // 3x2
  expect_fit_rejects(write_temp("demos.json", d), {temp_path("demos.json"), "demo 'demo02'",
                                                   "frame 2", "A", "3 rows, expected 2"});
}

TEST(BadDemos, AWithThreeColumnsForDimTwo) {
  json d = demos_json();
  for (auto& row : d["demos"][1]["frames"][1]["A"]) row.push_back(0.0);  // 2x3
  expect_fit_rejects(write_temp("demos.json", d), {temp_path("demos.json"), "demo 'demo02'",
                                                   "frame 2", "A[1]", "3 entries, expected 2"});
}

TEST(BadDemos, FewerFramesThanDeclared) {
  json d = demos_json();
  d["demos"][1]["frames"].erase(1);
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "demo 'demo02'", "1 frames, expected 2"});
}

TEST(BadDemos, MoreFramesThanDeclared) {
  json d = demos_json();
  d["demos"][3]["frames"].push_back(d["demos"][3]["frames"][0]);
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "demo 'demo04'", "3 frames, expected 2"});
}

TEST(BadDemos, SingularAAllZeros) {
  json d = demos_json();
  d["demos"][1]["frames"][1]["A"] = {{0.0, 0.0}, {0.0, 0.0}};
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "demo 'demo02'", "frame 2", "A", "singular"});
}

TEST(BadDemos, SingularARankOne) {
  json d = demos_json();
  d["demos"][1]["frames"][0]["A"] = {{1.0, 2.0}, {2.0, 4.0}};
  expect_fit_rejects(write_temp("demos.json", d), {temp_path("demos.json"), "demo 'demo02'",
                                                   "frame 1", "A is singular", "no inverse"});
  // Not "reciprocal condition number nan": the message says what is wrong in words.
  EXPECT_EQ(
      cli("fit " + temp_path("demos.json") + " -k 3 -o " + temp_path("s.json")).err.find("nan"),
      std::string::npos);
}

TEST(BadDemos, TimeNotIncreasing) {
  json d = demos_json();
  d["demos"][1]["t"][6] = d["demos"][1]["t"][5];
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "demo 'demo02'", "not increasing", "sample 7"});
}

TEST(BadDemos, EmptyDemosList) {
  json d = demos_json();
  d["demos"] = json::array();
  expect_fit_rejects(write_temp("demos.json", d), {temp_path("demos.json"), "empty"});
}

TEST(BadDemos, UnknownFormat) {
  json d = demos_json();
  d["format"] = "tpgmm.demos";
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "unknown format", "tpgmm.demos"});
}

TEST(BadDemos, NewerVersion) {
  json d = demos_json();
  d["version"] = 2;
  expect_fit_rejects(write_temp("demos.json", d), {temp_path("demos.json"), "version 2", "newer"});
}

TEST(BadDemos, TruncatedJson) {
  const std::string& text = demos_text();
  expect_fit_rejects(write_temp("demos.json", text.substr(0, text.size() / 2)),
                     {temp_path("demos.json"), "not valid JSON"});
}

TEST(BadDemos, MissingFile) {
  const std::string path = temp_path("does-not-exist.json");
  std::filesystem::remove(path);
  expect_fit_rejects(path, {path, "cannot open"});
}

// ---- K against the data ------------------------------------------------------------------------

TEST(BadFitOptions, KLargerThanTheNumberOfSamples) {
  expect_fit_rejects(demos_path(), {demos_path(), "K = 1000", "larger than", "800"}, 1000);
}

TEST(BadFitOptions, KLeavesAnEmptyTimeBin) {
  // 300 equal-width bins over 200 distinct time values: some bin holds no sample.
  expect_fit_rejects(demos_path(), {demos_path(), "time bin", "holds 0"}, 300);
}

TEST(BadFitOptions, KLeavesATimeBinWithOneSample) {
  // One demonstration, times 0.1 .. 0.5 and 2.0: with K = 2 the bins are [0.1, 1.05) and
  // [1.05, 2.0]; the second holds only the last sample.
  json d = demos_json();
  json demo = d["demos"][0];
  demo["t"] = {0.1, 0.2, 0.3, 0.4, 0.5, 2.0};
  json y = json::array();
  for (int k = 0; k < 6; ++k) y.push_back(demo["y"][static_cast<std::size_t>(k)]);
  demo["y"] = y;
  d["demos"] = json::array({demo});
  expect_fit_rejects(write_temp("demos.json", d),
                     {temp_path("demos.json"), "time bin 2 of 2", "holds 1 sample", "at least 2"},
                     2);
}

// ---- skill files, read by `info` and by `evaluate` ----------------------------------------

void expect_skill_rejected(const std::string& skill, const std::vector<std::string>& words) {
  {
    SCOPED_TRACE("info");
    EXPECT_TRUE(bad_input(cli("info " + skill), words));
  }
  {
    SCOPED_TRACE("evaluate");
    EXPECT_TRUE(bad_input(cli("evaluate " + skill + " " + demos_path()), words));
  }
  {
    SCOPED_TRACE("reproduce");
    const std::string out = temp_path("traj.json");
    std::filesystem::remove(out);
    EXPECT_TRUE(bad_input(cli("reproduce " + skill + " " + demos_path() + " -o " + out), words));
    EXPECT_FALSE(std::filesystem::exists(out)) << out << " was written";
  }
}

TEST(BadSkill, TheGoodSkillIsAccepted) {
  // The baseline every case below breaks in one place.
  const std::string skill = write_temp("skill.json", skill_text());
  EXPECT_EQ(cli("info " + skill).code, 0);
  EXPECT_EQ(cli("evaluate " + skill + " " + demos_path()).code, 0);
}

TEST(BadSkill, UnknownFormat) {
  json s = skill_json();
  s["format"] = "tpgmm.demonstrations";
  expect_skill_rejected(write_temp("skill.json", s),
                        {temp_path("skill.json"), "unknown format", "tpgmm.skill"});
}

TEST(BadSkill, NewerVersion) {
  json s = skill_json();
  s["version"] = tpgmm::kSkillVersion + 1;  // 3: version 2 (memory.stats) is read
  const std::string v = "version " + std::to_string(tpgmm::kSkillVersion + 1);
  expect_skill_rejected(write_temp("skill.json", s), {temp_path("skill.json"), v, "newer"});
}

TEST(BadSkill, TruncatedJson) {
  const std::string& text = skill_text();
  expect_skill_rejected(write_temp("skill.json", text.substr(0, text.size() / 2)),
                        {temp_path("skill.json"), "not valid JSON"});
}

TEST(BadSkill, MissingPriors) {
  json s = skill_json();
  s["model"].erase("priors");
  expect_skill_rejected(write_temp("skill.json", s),
                        {temp_path("skill.json"), "model", "missing field 'priors'"});
}

TEST(BadSkill, PriorsThatDoNotSumToOne) {
  json s = skill_json();
  s["model"]["priors"][0] = s["model"]["priors"][0].get<double>() * 0.5;
  expect_skill_rejected(write_temp("skill.json", s),
                        {temp_path("skill.json"), "priors", "sum to", "expected 1"});
}

TEST(BadSkill, CovarianceNotPositiveDefinite) {
  json s = skill_json();
  auto& v = s["model"]["sigma"][1][2][1][1];  // frame 2, component 3, a diagonal entry
  v = -v.get<double>();
  expect_skill_rejected(
      write_temp("skill.json", s),
      {temp_path("skill.json"), "sigma[frame 2][component 3]", "not positive definite"});
}

TEST(BadSkill, FlippedDigitBreaksSymmetry) {
  json s = skill_json();
  auto& v = s["model"]["sigma"][0][1][1][2];  // frame 1, component 2, one off-diagonal entry
  std::string digits = v.dump();
  // Change the third significant digit (a typo, not a rounding difference).
  const auto first = digits.find_first_of("123456789");
  ASSERT_NE(first, std::string::npos);
  std::size_t pos = first;
  for (int seen = 0; seen < 2; ++seen) pos = digits.find_first_of("0123456789", pos + 1);
  ASSERT_NE(pos, std::string::npos);
  digits[pos] = digits[pos] == '9' ? '0' : static_cast<char>(digits[pos] + 1);
  v = json::parse(digits);
  ASSERT_NE(v.get<double>(), s["model"]["sigma"][0][1][2][1].get<double>());
  expect_skill_rejected(write_temp("skill.json", s),
                        {temp_path("skill.json"), "sigma[frame 1][component 2]", "not symmetric"});
}

TEST(BadSkill, FlippedDigitOnADiagonalBreaksPositiveDefiniteness) {
  // A typo that keeps the matrix symmetric: the first significant digit of a spatial variance
  // becomes 0 (0.0812 -> 0.0012), which leaves a strongly correlated covariance indefinite. The
  // entry is searched for (the first component and variable where this happens).
  json s = skill_json();
  std::string at;
  for (std::size_t j = 0; j < s["model"]["sigma"].size() && at.empty(); ++j) {
    for (std::size_t i = 0; i < s["model"]["sigma"][j].size() && at.empty(); ++i) {
      const json& sig = s["model"]["sigma"][j][i];
      for (std::size_t d = 1; d < sig.size() && at.empty(); ++d) {
        std::string text = sig[d][d].dump();
        const auto first = text.find_first_of("123456789");
        if (first == std::string::npos ||
            text.find_first_of("123456789", first + 1) == std::string::npos)
          continue;
        text[first] = '0';
        json changed = sig;
        changed[d][d] = json::parse(text);
        Eigen::MatrixXd m(static_cast<Eigen::Index>(sig.size()),
                          static_cast<Eigen::Index>(sig.size()));
        for (std::size_t a = 0; a < sig.size(); ++a)
          for (std::size_t b = 0; b < sig.size(); ++b)
            m(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) =
                changed[a][b].get<double>();
        if (Eigen::LLT<Eigen::MatrixXd>(m).info() == Eigen::Success) continue;
        s["model"]["sigma"][j][i] = changed;
        at = "sigma[frame " + std::to_string(j + 1) + "][component " + std::to_string(i + 1) + "]";
      }
    }
  }
  ASSERT_FALSE(at.empty()) << "no diagonal entry whose flipped digit breaks positive definiteness";
  expect_skill_rejected(write_temp("skill.json", s),
                        {temp_path("skill.json"), at, "not positive definite"});
}

// A required field removed from a skill: the message names the field and where it was expected.
struct RemovedField {
  const char* label;
  std::vector<std::string> path;  // the object holding the field (object keys; "0" = first item)
  const char* field;
  const char* where;  // what the message says before "missing field"
};

void PrintTo(const RemovedField& f, std::ostream* os) { *os << f.label; }

class BadSkillRemovedField : public ::testing::TestWithParam<RemovedField> {};

TEST_P(BadSkillRemovedField, IsRejectedNamingTheField) {
  const RemovedField& p = GetParam();
  json s = skill_json();
  json* obj = &s;
  for (const auto& k : p.path) obj = k == "0" ? &(*obj)[0] : &(*obj)[k];
  ASSERT_TRUE(obj->contains(p.field)) << p.label;
  obj->erase(p.field);
  expect_skill_rejected(
      write_temp("skill.json", s),
      {temp_path("skill.json"), p.where, std::string("missing field '") + p.field + "'"});
}

INSTANTIATE_TEST_SUITE_P(
    Fields, BadSkillRemovedField,
    ::testing::Values(
        RemovedField{"format", {}, "format", ""}, RemovedField{"version", {}, "version", ""},
        RemovedField{"model", {}, "model", ""}, RemovedField{"mu", {"model"}, "mu", "model"},
        RemovedField{"sigma", {"model"}, "sigma", "model"}, RemovedField{"fit", {}, "fit", ""},
        RemovedField{"fit_iterations", {"fit"}, "iterations", "fit"},
        RemovedField{"fit_loglik", {"fit"}, "loglik", "fit"},
        RemovedField{"fit_reg", {"fit"}, "reg", "fit"}, RemovedField{"memory", {}, "memory", ""},
        RemovedField{"sample_count", {"memory"}, "sample_count", "memory"},
        RemovedField{"memory_demos", {"memory"}, "demos", "memory"},
        RemovedField{"memory_demo_t", {"memory", "demos", "0"}, "t", "memory demo 'demo01'"},
        RemovedField{
            "memory_demo_frames", {"memory", "demos", "0"}, "frames", "memory demo 'demo01'"},
        RemovedField{"memory_frame_A",
                     {"memory", "demos", "0", "frames", "0"},
                     "A",
                     "memory demo 'demo01' frame 1"},
        RemovedField{"history", {}, "history", ""},
        RemovedField{"history_op", {"history", "0"}, "op", "history[1]"}),
    [](const ::testing::TestParamInfo<RemovedField>& i) { return std::string(i.param.label); });

// ---- demonstrations that do not match the skill -------------------------------------------

TEST(BadSkillDemos, EvaluateWithDemosOfAnotherDim) {
  json d = demos_json();
  d["dim"] = 3;
  for (auto& demo : d["demos"]) {
    for (auto& row : demo["y"]) row.push_back(0.0);
    for (auto& f : demo["frames"]) {
      for (auto& row : f["A"]) row.push_back(0.0);
      f["A"].push_back({0.0, 0.0, 1.0});
      f["b"].push_back(0.0);
    }
  }
  const std::string skill = write_temp("skill.json", skill_text());
  const std::string demos = write_temp("demos.json", d);
  EXPECT_TRUE(bad_input(cli("evaluate " + skill + " " + demos), {demos, skill, "dim 3", "dim 2"}));
  const std::string out = temp_path("traj.json");
  EXPECT_TRUE(bad_input(cli("reproduce " + skill + " " + demos + " -o " + out),
                        {demos, skill, "dim 3", "dim 2"}));
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(BadSkillDemos, EvaluateWithDemosOfAnotherFrameCount) {
  json d = demos_json();
  d["frames"] = 1;
  for (auto& demo : d["demos"]) demo["frames"].erase(1);
  const std::string skill = write_temp("skill.json", skill_text());
  const std::string demos = write_temp("demos.json", d);
  EXPECT_TRUE(bad_input(cli("evaluate " + skill + " " + demos), {demos, skill, "1 frames", "2"}));
}

// ---- usage errors ----------------------------------------------------------------------------

TEST(BadUsage, UnknownSubcommand) {
  EXPECT_TRUE(
      bad_input(cli("fti " + demos_path() + " -k 3 -o x.json"), {"unknown subcommand", "'fti'"}));
}

TEST(BadUsage, FitWithoutOutput) {
  EXPECT_TRUE(bad_input(cli("fit " + demos_path() + " -k 3"), {"--output", "required"}));
}

// Option errors name the option by all its names and say what is accepted in words; unknown
// names get the nearest one. Each: exit 2, one line, nothing on stdout.
TEST(BadUsage, OptionMessagesInWords) {
  const std::string d = demos_path(), out = " -o " + temp_path("never.json");
  struct Case {
    std::string args;
    std::vector<std::string> words;
  };
  const std::vector<Case> cases = {
      {"fit " + d + " -k 0" + out,
       {"tpgmm fit: -k/--components must be a positive integer or auto, got \"0\""}},
      {"fit " + d + " -k three" + out,
       {"tpgmm fit: -k/--components must be a positive integer or auto, got \"three\""}},
      {"fit " + d + " -k 3 --reg -1" + out, {"--reg must be a finite number >= 0, got \"-1\""}},
      {"fit " + d + " -k 3 --tol=abc" + out, {"--tol must be a finite number >= 0, got \"abc\""}},
      {"fit " + d + " -k 3 --max-iter 0" + out, {"--max-iter must be a positive integer"}},
      {"fit " + d + " -K 3" + out, {"unknown option -K", "did you mean -k?"}},
      {"fit " + d + " --k 3" + out, {"unknown option --k", "did you mean -k?"}},
      {"fit " + d + " -k 3 --regularization 1e-3" + out,
       {"unknown option --regularization", "did you mean --reg?"}},
      {"fit " + d + " -k 3 --init kmean" + out,
       {"--init must be time or kmeans, got \"kmean\"", "did you mean kmeans?"}},
      {"fit " + d + out, {"-k/--components is required", "tpgmm fit --help"}},
      {"add s.json n.json --method foo" + out,
       {"tpgmm add: --method must be generative, addition, direct or stats, got \"foo\""}},
      {"add s.json n.json --method addition --f1 2" + out,
       {"--f1 must be a number from 0 to 1, got \"2\""}},
      {"reproduce s.json d.json --smooth 0" + out, {"--smooth must be a positive integer"}},
      {"generate sweeping --samples 5" + out,
       {"--samples must be an integer from 20 to 100000, got \"5\""}},
      {"fti " + d, {"unknown subcommand 'fti'", "did you mean 'fit'?"}},
  };
  for (const auto& c : cases) {
    const CliResult r = cli(c.args);
    EXPECT_TRUE(bad_input(r, c.words)) << c.args;
    // No C++ number dumps: the old message printed DBL_MAX in full (310 digits).
    EXPECT_EQ(r.err.find("179769313"), std::string::npos) << c.args;
  }
}

// A file that is not JSON says what it looks like and how to convert it.
TEST(BadUsage, CsvGivenAsDemonstrations) {
  const std::string csv = temp_path("trajectory.csv");
  test::write_text(csv, "t,x,y\n0,1,2\n0.1,1.5,2.5\n");
  EXPECT_TRUE(bad_input(cli("fit " + csv + " -k 1 -o " + temp_path("never.json")),
                        {csv, "not a JSON file", "looks like a CSV table", "tpgmm import"}));
}

TEST(BadUsage, UnknownInitMethod) {
  const std::string out = temp_path("skill.json");
  std::filesystem::remove(out);
  EXPECT_TRUE(
      bad_input(cli("fit " + demos_path() + " -k 3 --init foo -o " + out), {"--init", "foo"}));
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace tpgmm
