// Progress output of long work (apps/cli.hpp Progress): one line rewritten in place on a terminal,
// separate lines when stderr is a file, nothing for short work. The terminal is a real
// pseudo-terminal made by util-linux `script`.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "test_util.hpp"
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
  const std::string log = temp("tty.log");
  // Only stderr goes to the terminal: stdout (the tables) is a file.
  const std::string inner = std::string(TPGMM_CLI) + " experiment pbdlib --no-plot --out " +
                            temp("xp_tty") + " --data " + data_path("pbdlib-tpgmr01/demos.json") +
                            " > " + temp("tty.out");
  const std::string cmd = "/usr/bin/script -qec '" + inner + "' " + log + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const std::string text = read_all(log);
  // The line starts with a carriage return (rewritten in place; `script` itself writes line ends
  // as "\r\n", so look for "\r" right before the text), and steps do not end lines of their own.
  EXPECT_NE(text.find("\rexperiment pbdlib: "), std::string::npos) << text;
  EXPECT_EQ(text.find("s\r\nexperiment pbdlib: [2/5]"), std::string::npos) << text;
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
