// Regressions from fuzzing (fuzz/, docs/RELIABILITY.md) and from the review of the readers that
// came with it. Each test names the finding; the inputs are built here, small and deterministic.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/skill.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define TPGMM_TEST_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define TPGMM_TEST_SANITIZED 1
#endif
#endif

namespace tpgmm {
namespace {

std::string temp_file(const std::string& name, const std::string& text) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string path = ::testing::TempDir() + "tpgmm_regress_" + info->name() + "_" + name;
  test::write_text(path, text);
  return path;
}

// Runs the tool with its address space limited to `limit_kb` (ulimit -v), so that a reader that
// reserves far more memory than its input holds fails (std::bad_alloc, exit 1) instead of passing
// slowly. Sanitizer runtimes reserve terabytes of address space, so there the limit is left out
// and only the exit code and message are checked.
test::CliResult run_limited(const std::string& args, long limit_kb, const std::string& tag) {
#ifdef TPGMM_TEST_SANITIZED
  (void)limit_kb;
  return test::run_cli(args, tag);
#else
  const std::string base = ::testing::TempDir() + "/tpgmm_" + tag;
  const std::string cmd = "bash -c 'ulimit -v " + std::to_string(limit_kb) + "; exec " +
                          std::string(TPGMM_CLI) + " " + args + "' >" + base + ".out 2>" + base +
                          ".err";
  const int status = std::system(cmd.c_str());
  test::CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = test::read_all(base + ".out");
  r.err = test::read_all(base + ".err");
  return r;
#endif
}

std::string repeat(const std::string& s, int n) {
  std::string out;
  for (int k = 0; k < n; ++k) out += (k ? "," : "") + s;
  return out;
}

// Review finding (reader): parse_model allocated the whole Model — K·P means and covariances of
// (1+D)^2 — from the lengths of three arrays before reading them. A 24 KB skill with 3000 priors,
// 3000 (empty) frames and a 10-number first mean asked for 9e6 covariances (about 8 GB).
// Fixed: the components are read first; the model is allocated only from what the file holds.
TEST(ReaderRegressions, ShortSkillCannotReserveGigabytesForItsModel) {
  const std::string text =
      "{\"format\": \"tpgmm.skill\", \"version\": 1, \"model\": {\"priors\": [" +
      repeat("0", 3000) + "], \"mu\": [[[" + repeat("0", 10) + "]]," + repeat("[]", 2999) +
      "], \"sigma\": [" + repeat("[]", 3000) + "]}}";
  ASSERT_LT(text.size(), 30000u);
  const std::string path = temp_file("skill.json", text);
  // In process: the message names the first bad component.
  try {
    parse_skill(text, "s.json");
    FAIL() << "accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("s.json: model.mu[1]: has 1 components, priors has 3000"),
              std::string::npos)
        << e.what();
  }
  // Through the tool, with 1 GB of address space.
  const auto r = run_limited("info " + path, 1000000, "regress_model_alloc");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("model.mu[1]: has 1 components, priors has 3000"), std::string::npos)
      << r.err;
}

// Review finding (reader): matrix() allocated rows × cols before checking the rows, so "y" given
// as 100000 empty rows for dim 1000 (500 KB of input) reserved 800 MB before failing at y[0].
// Fixed: every row's length is checked before the allocation.
TEST(ReaderRegressions, EmptyRowsCannotReserveRowsTimesDim) {
  const std::string text =
      "{\"format\": \"tpgmm.demonstrations\", \"version\": 1, \"dim\": 1000, \"frames\": 1, "
      "\"demos\": [{\"name\": \"d\", \"t\": [" +
      repeat("0", 100000) + "], \"y\": [" + repeat("[]", 100000) + "], \"frames\": []}]}";
  const std::string path = temp_file("demos.json", text);
  const std::string out = temp_file("out.json", "");
  std::filesystem::remove(out);
  const auto r = run_limited("fit " + path + " -k 1 -o " + out, 400000, "regress_rows_alloc");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("demo 'd': y[1]: has 0 entries, expected 1000"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

// Review finding, confirmed by fuzz_skill on the input (round-trip failure, an uncaught
// InvalidInput): fit.iterations is read as a 64-bit integer and stored in an int, so 4294967295
// was accepted as -1 (`tpgmm info` printed -1) and writing the skill back produced a file the
// reader then rejected. Fixed: iterations must fit an int; the message names the field.
TEST(ReaderRegressions, FitIterationsBeyondIntAreRejectedNotWrapped) {
  FitOptions o;
  o.K = 3;
  const std::string skill_json = skill_to_json(
      fit_skill(read_demonstrations(test::data_path("pbdlib-tpgmm01/demos.json")), o));
  auto with_iterations = [&](const std::string& value) {
    std::string text = skill_json;
    const auto at = text.find("\"iterations\": ");
    EXPECT_NE(at, std::string::npos);
    const auto end = text.find(',', at);
    return text.replace(at, end - at, "\"iterations\": " + value);
  };
  for (const std::string v : {"4294967295", "2147483648", "9223372036854775807"}) {
    try {
      parse_skill(with_iterations(v), "s.json");
      ADD_FAILURE() << "iterations " << v << " accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(
                    "s.json: fit.iterations: must be between 0 and 2147483647 (got"),
                std::string::npos)
          << e.what();
    }
  }
  // The largest int is accepted and survives a write and a read unchanged.
  const Skill big = parse_skill(with_iterations("2147483647"), "s.json");
  EXPECT_EQ(big.fit.iterations, 2147483647);
  EXPECT_EQ(parse_skill(skill_to_json(big), "again").fit.iterations, 2147483647);
}

}  // namespace
}  // namespace tpgmm
