// libFuzzer target: the tool's argument handling, in process. apps/main.cpp is compiled for this
// target only with -Dmain=tpgmm_cli_main; each input is split at '\n' into at most 24 arguments
// and run as `tpgmm ARGS...` with a private scratch directory as its working directory, holding
// small valid files:
//   d.json (2 demonstrations x 12 samples, D = 2, P = 2), n.json (1 new demonstration),
//   s.json (a K = 2 skill fitted on d.json), t.json (per-sample frames), x.json (not JSON).
// Contract checked: the tool returns 0, 1 or 2 and never crashes, aborts, throws out of main or
// trips a sanitizer. To keep every run short and the machine safe, inputs are skipped (not run)
// when an argument contains '/' (files stay inside the scratch directory), names the `experiment`
// subcommand (it runs whole experiments and a plotting script), or gives --samples, --max-iter,
// --min-iter or --max-evals a value above 1000. After each run the scratch directory is reset.

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "tpgmm/fit.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/skill.hpp"

int tpgmm_cli_main(int argc, char** argv);

namespace {

namespace fs = std::filesystem;

fs::path g_dir;
int g_home = -1;                             // the directory libFuzzer was started in
std::map<std::string, std::string> g_files;  // the scratch directory's fixed content

tpgmm::Demonstration demo(const std::string& name, double shift, bool per_sample) {
  tpgmm::Demonstration d;
  d.name = name;
  const Eigen::Index T = 12;
  d.t = Eigen::VectorXd::LinSpaced(T, 0.1, 1.2);
  d.y.resize(T, 2);
  for (Eigen::Index k = 0; k < T; ++k) {
    const double s = d.t[k];
    d.y(k, 0) = s + shift + 0.05 * std::sin(7.0 * s);
    d.y(k, 1) = s * s - shift + 0.03 * std::cos(5.0 * s);
  }
  Eigen::Matrix2d R;
  R << std::cos(shift), -std::sin(shift), std::sin(shift), std::cos(shift);
  d.frames.emplace_back(tpgmm::Frame{Eigen::Matrix2d::Identity(), Eigen::Vector2d(shift, 0.0)});
  if (per_sample) {
    std::vector<tpgmm::Frame> f;
    for (Eigen::Index k = 0; k < T; ++k)
      f.push_back({R, Eigen::Vector2d(1.0, 0.1 * static_cast<double>(k))});
    d.frames.emplace_back(std::move(f));
  } else {
    d.frames.emplace_back(tpgmm::Frame{R, Eigen::Vector2d(1.0, shift)});
  }
  return d;
}

void reset_dir() {
  for (const auto& e : fs::directory_iterator(g_dir)) {
    const std::string n = e.path().filename().string();
    if (g_files.count(n) == 0) fs::remove_all(e.path());
  }
  for (const auto& [name, content] : g_files) {
    std::ofstream out(g_dir / name, std::ios::binary | std::ios::trunc);
    out << content;
  }
}

void remove_dir() {
  std::error_code ec;
  if (!g_dir.empty()) fs::remove_all(g_dir, ec);
}

bool bounded_option(const std::string& name) {
  return name == "--samples" || name == "--max-iter" || name == "--min-iter" ||
         name == "--max-evals";
}

bool too_large(const std::string& value) {
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  return end != value.c_str() && !(v <= 1000.0);  // NaN and big values count as large
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  char tmpl[] = "/tmp/tpgmm-fuzz-cli-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) {
    std::perror("mkdtemp");
    std::abort();
  }
  g_dir = tmpl;
  std::atexit(remove_dir);
  const std::vector<tpgmm::Demonstration> learn = {demo("a", 0.0, false), demo("b", 0.3, false)};
  tpgmm::FitOptions o;
  o.K = 2;
  g_files["d.json"] = tpgmm::demonstrations_to_json(learn);
  g_files["n.json"] = tpgmm::demonstrations_to_json({demo("c", 0.15, false)});
  g_files["t.json"] = tpgmm::demonstrations_to_json({demo("p", 0.2, true)});
  g_files["s.json"] = tpgmm::skill_to_json(tpgmm::fit_skill(learn, o));
  g_files["x.json"] = "{\"format\": \"tpgmm.skill\", \"version\": 1, \"model\": [";
  g_home = ::open(".", O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (g_home < 0) {
    std::perror("open .");
    std::abort();
  }
  reset_dir();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> args{"tpgmm"};
  std::string cur;
  for (std::size_t k = 0; k < size; ++k) {
    const char c = static_cast<char>(data[k]);
    if (c == '\n') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty() || (size > 0 && data[size - 1] != '\n')) args.push_back(cur);
  if (args.size() > 25) return 0;
  for (std::size_t k = 1; k < args.size(); ++k) {
    const std::string& a = args[k];
    if (a.find('/') != std::string::npos || a.find('\0') != std::string::npos) return 0;
    if (a == "experiment") return 0;
    const auto eq = a.find('=');
    if (eq != std::string::npos && bounded_option(a.substr(0, eq)) && too_large(a.substr(eq + 1)))
      return 0;
    if (bounded_option(a) && k + 1 < args.size() && too_large(args[k + 1])) return 0;
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // Only the tool runs in the scratch directory: libFuzzer's own relative paths (corpus) stay
  // valid. (scripts/fuzz.sh gives an absolute -artifact_prefix, which a crash inside the tool
  // uses.)
  if (::chdir(g_dir.c_str()) != 0) {
    std::perror("chdir");
    std::abort();
  }
  const int rc = tpgmm_cli_main(static_cast<int>(args.size()), argv.data());
  if (rc != 0 && rc != 1 && rc != 2) {
    std::fprintf(stderr, "fuzz_cli: exit code %d (expected 0, 1 or 2)\n", rc);
    std::abort();
  }
  reset_dir();
  if (::fchdir(g_home) != 0) {
    std::perror("fchdir");
    std::abort();
  }
  return 0;
}
