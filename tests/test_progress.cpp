// Progress output of long work (apps/cli.hpp Progress): one line rewritten in place on a terminal,
// separate lines when stderr is a file, nothing for short work. The terminal is a real
// pseudo-terminal made by util-linux `script`.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "test_util.hpp"
#include "tpgmm/tasks.hpp"
#include "tpgmm/techniques.hpp"

namespace {

using tpgmm::test::data_path;
using tpgmm::test::read_all;

std::string temp(const std::string& name) {
  return ::testing::TempDir() + "/tpgmm_progress_" + name;
}

long count(const std::string& s, char c) { return std::count(s.begin(), s.end(), c); }

TEST(Progress, ExperimentStepsAreLinesWhenStderrIsAFile) {
  const std::string err = temp("experiment.err");
  const std::string cmd = std::string(TPGMM_CLI) + " experiment pbdlib --no-plot --out " +
                          temp("xp") + " --data " + data_path("pbdlib-tpgmr01/demos.json") +
                          " > /dev/null 2> " + err;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string text = read_all(err);
  // The steps (existing, every registered technique, batch) and "done": one line each, no
  // carriage return.
  const long steps = 2 + static_cast<long>(tpgmm::techniques().size());
  EXPECT_EQ(count(text, '\n'), steps + 1) << text;
  EXPECT_EQ(count(text, '\r'), 0) << text;
  const std::string n = std::to_string(steps);
  std::string last("[");
  last.append(n).append("/").append(n).append("]");
  EXPECT_NE(text.find(last), std::string::npos) << text;
}

TEST(Progress, ExperimentIsOneUpdatingLineOnATerminal) {
  if (!std::filesystem::exists("/usr/bin/script")) GTEST_SKIP() << "util-linux script missing";
  // The sweeping experiment (0.7 s, its model additions 0.05-0.15 s each): on a terminal the line
  // is rewritten at most every 0.1 s, so several of its steps are shown, not only the first (the
  // pbdlib experiment is over in 0.07 s and shows one).
  const std::string log = temp("tty.log");
  // Only stderr goes to the terminal: stdout (the tables) is a file.
  const std::string inner = std::string(TPGMM_CLI) + " experiment sweeping --no-plot --out " +
                            temp("xp_tty") + " > " + temp("tty.out");
  const std::string cmd = "/usr/bin/script -qec '" + inner + "' " + log + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string text = read_all(log);
  // The counter's total from the library, not a literal: the existing skill, then every
  // registered technique and the batch re-estimate for each addition (each added demonstration
  // alone, then all of them together).
  const std::size_t adds = tpgmm::make_sweeping({}).add.size() + 1;
  const std::string total = std::to_string(1 + (tpgmm::techniques().size() + 1) * adds);
  // Every step shown starts with a carriage return (rewritten in place; `script` itself writes
  // line ends as "\r\n", so look for "\r" right before the text), shows the real total, and
  // after the first no step follows a line end (steps do not end lines of their own).
  const std::string prefix = "experiment sweeping: [";
  int shown = 0;
  for (std::size_t at = text.find(prefix); at != std::string::npos;
       at = text.find(prefix, at + 1)) {
    const std::size_t slash = text.find('/', at), close = text.find(']', at);
    ASSERT_NE(close, std::string::npos) << text;
    const std::string step = text.substr(at, close + 1 - at);
    EXPECT_EQ(text.substr(slash + 1, close - slash - 1), total) << step << ":\n" << text;
    ASSERT_GE(at, 2u) << text;
    EXPECT_EQ(text[at - 1], '\r') << step << " does not rewrite the line:\n" << text;
    if (shown > 0) {
      EXPECT_NE(text[at - 2], '\n') << step << " follows a line end:\n" << text;
    }
    ++shown;
  }
  EXPECT_GE(shown, 2) << "fewer than two steps shown on the terminal:\n" << text;
}

TEST(Progress, ShortFitPrintsNothingOnStderr) {
  const std::string err = temp("fit.err");
  const std::string cmd = std::string(TPGMM_CLI) + " fit " +
                          data_path("pbdlib-tpgmm01/demos.json") + " -k 3 -o " + temp("s.json") +
                          " > /dev/null 2> " + err;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(read_all(err), "");  // under a second: no progress at all
}

}  // namespace
