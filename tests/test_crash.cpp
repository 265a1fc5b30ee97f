// Crash safety of skill updates: `tpgmm add SKILL NEW --method addition -o SKILL` (output = input)
// is killed with SIGKILL at seeded random moments of the whole run, and the write of the skill it
// produces is killed at each step of the atomic write (the crash points of
// src/io/atomic_file.cpp, which this binary alone compiles in: tests/CMakeLists.txt builds that
// file again here with TPGMM_CRASH_POINTS, so the library and the tool have none). After every
// kill SKILL must be either byte-identical to the old skill or a complete new one (read_skill
// succeeds, one more remembered demonstration, N + 200 samples). Temporary files SKILL.tmp.PID.N
// that a killed process leaves behind are allowed (docs/RELIABILITY.md) but must never be what
// SKILL holds and must never stop a later write.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "test_util.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/skill.hpp"

extern char** environ;

namespace tpgmm {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
  out.close();
  ASSERT_TRUE(out) << "cannot write " << path;
}

// A fresh directory per test under the gtest temp dir.
fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  fs::path dir =
      fs::path(::testing::TempDir()) / ("tpgmm_crash_" + std::string(info->test_suite_name()) +
                                        "_" + info->name() + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// Starts `tpgmm args...` with stdout and stderr to /dev/null; returns the pid. crash_point > 0
// sets TPGMM_CRASH_POINT for it, which the shipped tool must ignore.
pid_t spawn_cli(const std::vector<std::string>& args, int crash_point = 0) {
  std::vector<std::string> all{TPGMM_CLI};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    if (std::strncmp(*e, "TPGMM_CRASH_POINT=", 18) != 0) env_strings.emplace_back(*e);
  }
  if (crash_point > 0) env_strings.push_back("TPGMM_CRASH_POINT=" + std::to_string(crash_point));
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("posix_spawn failed: " + std::string(std::strerror(rc)));
  return pid;
}

std::vector<std::string> temp_files(const fs::path& dir, const std::string& skill_name) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(skill_name + ".tmp.", 0) == 0) out.push_back(n);
  }
  return out;
}

struct Scenario {
  fs::path dir;
  std::string skill, news, old_bytes;
  std::size_t old_demos = 0;
  Eigen::Index old_samples = 0;
};

// demo01-03 of pbdlib-tpgmm01 fitted with K = 3 as SKILL, demo04 as NEW.
Scenario make_scenario() {
  Scenario s;
  s.dir = test_dir();
  const auto demos = read_demonstrations(test::data_path("pbdlib-tpgmm01/demos.json"));
  const std::vector<Demonstration> learn(demos.begin(), demos.begin() + 3);
  const std::vector<Demonstration> add(demos.begin() + 3, demos.end());
  FitOptions o;
  o.K = 3;
  s.skill = (s.dir / "skill.json").string();
  s.news = (s.dir / "new.json").string();
  write_skill(s.skill, fit_skill(learn, o));
  write_demonstrations(s.news, add);
  s.old_bytes = read_bytes(s.skill);
  const Skill old = read_skill(s.skill);
  s.old_demos = old.memory.demos.size();
  s.old_samples = old.memory.sample_count;
  return s;
}

// No temporary file beside SKILL is SKILL itself (fs::equivalent: the same device and inode).
void expect_no_temp_is_the_skill(const Scenario& s, const std::string& when) {
  for (const auto& t : temp_files(s.dir, "skill.json")) {
    EXPECT_FALSE(fs::equivalent(s.dir / t, s.skill))
        << when << ": temporary file " << t << " is the same file as SKILL";
  }
}

std::vector<std::string> add_args(const Scenario& s) {
  return {"add", s.skill, s.news, "--method", "addition", "-o", s.skill, "-q"};
}

// What SKILL holds now: "old" (byte-identical), "new" (a complete valid skill with demo04 added)
// or a description of the corruption.
std::string classify(const Scenario& s) {
  const std::string bytes = read_bytes(s.skill);
  if (bytes == s.old_bytes) return "old";
  try {
    const Skill now = read_skill(s.skill);
    if (now.memory.demos.size() != s.old_demos + 1) {
      return "a valid skill with " + std::to_string(now.memory.demos.size()) + " demos";
    }
    if (now.memory.demos.back().name != "demo04") return "a valid skill without demo04";
    if (now.memory.sample_count != s.old_samples + 200)
      return "a valid skill with a wrong sample count";
    return "new";
  } catch (const std::exception& e) {
    return std::string("corrupt: ") + e.what();
  }
}

TEST(CrashSafety, SigkillDuringAddLeavesTheOldOrTheNewSkillWhole) {
  const Scenario s = make_scenario();

  // How long one uninterrupted add takes here, so the kills spread over its run.
  std::vector<double> durations;
  for (int k = 0; k < 3; ++k) {
    write_bytes(s.skill, s.old_bytes);
    const auto t0 = Clock::now();
    const pid_t pid = spawn_cli(add_args(s));
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    durations.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "add failed, status " << status;
    ASSERT_EQ(classify(s), "new");
  }
  std::sort(durations.begin(), durations.end());
  // The fastest of 3: delays below it land inside a run even when this one is the slow one.
  const double run = durations[0];

  // The write itself is covered step by step by CrashPointsOfTheWrite; these kills land at
  // seeded moments anywhere in the run (mostly the computation, some in the write).
  constexpr int kKills = 15;
  std::mt19937_64 rng(20240601);  // seeded: the same kill moments on every run of the test
  int killed_old = 0, finished_new = 0, killed_new = 0;
  for (int k = 0; k < kKills; ++k) {
    write_bytes(s.skill, s.old_bytes);
    // Two thirds anywhere in [0, run], a third around the end (the write and rename).
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    const double delay = k % 3 == 2 ? run * (0.85 + 0.2 * u) : run * u;
    const pid_t pid = spawn_cli(add_args(s));
    std::this_thread::sleep_for(std::chrono::duration<double>(delay));
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    const bool was_killed = WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
    if (!was_killed) {
      ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
          << "kill " << k << ": add exited with status " << status;
    }
    const std::string state = classify(s);
    ASSERT_TRUE(state == "old" || state == "new")
        << "kill " << k << " after " << delay << " s (run " << run << " s): SKILL is " << state;
    if (state == "old") {
      ASSERT_TRUE(was_killed) << "kill " << k << ": add finished but SKILL is unchanged";
      ++killed_old;
    } else if (was_killed) {
      ++killed_new;  // killed after the rename (during the directory fsync or the exit)
    } else {
      ++finished_new;
    }
    // No temporary file ever takes SKILL's place, whatever is left beside it: by identity (the
    // same inode, as a hard link or a copy-free swap would make it), not by name — every
    // candidate's name starts with "skill.json.tmp." and so can never equal "skill.json".
    expect_no_temp_is_the_skill(s, "kill " + std::to_string(k));
  }
  const auto left = temp_files(s.dir, "skill.json");
  std::cout << "[ crash    ] " << kKills << " kills over a " << run << " s add: " << killed_old
            << " killed with the old skill kept, " << killed_new
            << " killed after the new skill was in place, " << finished_new
            << " finished before the kill; " << left.size() << " temporary file(s) left\n";
  // The kills must have landed mid-work (otherwise nothing was tested), and some runs completed.
  EXPECT_GE(killed_old, 3) << "too few kills landed before the rename";

  // Leftover temporary files do not disturb later runs: an uninterrupted add still succeeds and
  // leaves a complete new skill.
  write_bytes(s.skill, s.old_bytes);
  const pid_t pid = spawn_cli(add_args(s));
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
  EXPECT_EQ(classify(s), "new");
  fs::remove_all(s.dir);
}

// A child process that writes `content` over `path` with write_file_atomic, killed at crash point
// `point` (this binary's write_file_atomic has them; TPGMM_CRASH_POINT in the child's environment).
pid_t spawn_write(const std::string& path, const std::string& content, int point) {
  std::string env = "TPGMM_CRASH_POINT=" + std::to_string(point);  // built before the fork
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    ::putenv(env.data());
    try {
      write_file_atomic(path, content);
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  return pid;
}

// Every step of the atomic write, deterministically: the new skill that `tpgmm add` writes is
// written over the old one and the writing process is killed after creating the temporary file,
// after writing half of it, after writing all of it, after flushing it: the skill is the old one
// byte for byte and the temporary file left is empty, half (size / 2 + 1 bytes) or whole; killed
// after the rename it is the complete new one and no temporary file is left. The torn temporary
// files stay beside it and never become SKILL.
TEST(CrashSafety, CrashPointsOfTheWrite) {
  const Scenario s = make_scenario();
  // The bytes an uninterrupted add writes: the new skill.
  {
    write_bytes(s.skill, s.old_bytes);
    const pid_t pid = spawn_cli(add_args(s));
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "add failed, status " << status;
    ASSERT_EQ(classify(s), "new");
  }
  const std::string new_bytes = read_bytes(s.skill);
  const std::uintmax_t left_at[] = {0, 0, new_bytes.size() / 2 + 1, new_bytes.size(),
                                    new_bytes.size()};
  for (int point = 1; point <= 5; ++point) {
    write_bytes(s.skill, s.old_bytes);
    const auto before = temp_files(s.dir, "skill.json");
    const pid_t pid = spawn_write(s.skill, new_bytes, point);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
        << "crash point " << point << ": the write was not killed (status " << status << ")";
    EXPECT_EQ(classify(s), point <= 4 ? "old" : "new") << "crash point " << point;
    std::vector<std::string> added;
    for (const auto& t : temp_files(s.dir, "skill.json")) {
      if (std::find(before.begin(), before.end(), t) == before.end()) added.push_back(t);
    }
    if (point <= 4) {
      // Its temporary file is there: empty, torn, or complete but never renamed.
      ASSERT_EQ(added.size(), 1u) << "crash point " << point;
      EXPECT_EQ(fs::file_size(s.dir / added[0]), left_at[point]) << "crash point " << point;
    } else {
      EXPECT_TRUE(added.empty()) << "crash point 5: the temporary file was renamed over SKILL";
    }
    expect_no_temp_is_the_skill(s, "crash point " + std::to_string(point));
  }
  // Leftovers of all five do not stop an uninterrupted add.
  write_bytes(s.skill, s.old_bytes);
  const pid_t pid = spawn_cli(add_args(s));
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
  EXPECT_EQ(classify(s), "new");
  expect_no_temp_is_the_skill(s, "after the uninterrupted add");
  fs::remove_all(s.dir);
}

// The crash points are the test's alone: the shipped tool, given TPGMM_CRASH_POINT, writes the
// whole new skill and exits 0.
TEST(CrashSafety, TheShippedToolHasNoCrashPoints) {
  const Scenario s = make_scenario();
  for (int point = 1; point <= 5; ++point) {
    write_bytes(s.skill, s.old_bytes);
    const pid_t pid = spawn_cli(add_args(s), point);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
        << "TPGMM_CRASH_POINT=" << point << ": status " << status;
    EXPECT_EQ(classify(s), "new") << "TPGMM_CRASH_POINT=" << point;
  }
  EXPECT_TRUE(temp_files(s.dir, "skill.json").empty());
  fs::remove_all(s.dir);
}

TEST(CrashSafety, StaleTemporaryFilesOfTheSamePidAreSkippedNotReused) {
  // A killed process leaves SKILL.tmp.PID.N; a later process can get the same pid. Pre-create
  // the names this process would use first, with garbage in them: the write must still succeed,
  // leave the garbage files untouched and produce the exact content.
  const fs::path dir = test_dir();
  const std::string path = (dir / "skill.json").string();
  const std::string garbage = "{\"format\": \"tpgmm.skill\", trunc";
  for (int n = 0; n < 50; ++n) {
    write_bytes(path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(n), garbage);
  }
  const std::string content = "{\"the\": \"new content\"}\n";
  write_file_atomic(path, content);
  EXPECT_EQ(read_bytes(path), content);
  for (int n = 0; n < 50; ++n) {
    EXPECT_EQ(read_bytes(path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(n)),
              garbage);
  }
  fs::remove_all(dir);
}

TEST(CrashSafety, AFailedAddLeavesTheSkillAndNoTemporaryFile) {
  // An add that fails (here: demo01 is already in the skill's memory) exits 2, leaves SKILL
  // byte-identical and creates no temporary file.
  const Scenario s = make_scenario();
  const auto demos = read_demonstrations(test::data_path("pbdlib-tpgmm01/demos.json"));
  const std::string dup = (s.dir / "dup.json").string();
  write_demonstrations(dup, {demos.front()});
  const auto r = test::run_cli("add " + s.skill + " " + dup + " --method addition -o " + s.skill,
                               "crash_failed_add");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("already in the skill's memory"), std::string::npos) << r.err;
  EXPECT_EQ(read_bytes(s.skill), s.old_bytes);
  EXPECT_TRUE(temp_files(s.dir, "skill.json").empty());
  fs::remove_all(s.dir);
}

}  // namespace
}  // namespace tpgmm
