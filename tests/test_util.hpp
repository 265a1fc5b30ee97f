#pragma once
// Shared helpers of the test suite: matrix assertions that print both sides, the data/ folder
// location, the reference files and running the CLI.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tpgmm/model.hpp"

namespace tpgmm::test {

inline std::string data_path(const std::string& rel) { return std::string(TPGMM_DATA) + "/" + rel; }

inline nlohmann::json load_json(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  return nlohmann::json::parse(in);
}

inline Eigen::VectorXd vec(const nlohmann::json& j) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t k = 0; k < j.size(); ++k) v[static_cast<Eigen::Index>(k)] = j[k].get<double>();
  return v;
}

inline Eigen::MatrixXd mat(const nlohmann::json& j) {
  const auto r = static_cast<Eigen::Index>(j.size());
  const auto c = r ? static_cast<Eigen::Index>(j[0].size()) : 0;
  Eigen::MatrixXd m(r, c);
  for (Eigen::Index a = 0; a < r; ++a)
    for (Eigen::Index b = 0; b < c; ++b)
      m(a, b) = j[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)].get<double>();
  return m;
}

/// A model as stored in the reference files: {"priors", "mu" [P][K][1+D], "sigma" [P][K][..][..]}.
inline Model model_from_reference(const nlohmann::json& j) {
  const auto K = static_cast<Eigen::Index>(j["priors"].size());
  const auto P = static_cast<Eigen::Index>(j["mu"].size());
  const auto var = static_cast<Eigen::Index>(j["mu"][0][0].size());
  Model m(K, P, var - 1);
  m.priors() = vec(j["priors"]);
  for (Eigen::Index p = 0; p < P; ++p)
    for (Eigen::Index i = 0; i < K; ++i) {
      m.mu(p, i) = vec(j["mu"][static_cast<std::size_t>(p)][static_cast<std::size_t>(i)]);
      m.sigma(p, i) = mat(j["sigma"][static_cast<std::size_t>(p)][static_cast<std::size_t>(i)]);
    }
  return m;
}

/// Largest |a - b| / max|b| over the matrix.
inline double rel_diff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  const double scale = std::max(b.cwiseAbs().maxCoeff(), 1e-300);
  return (a - b).cwiseAbs().maxCoeff() / scale;
}

inline ::testing::AssertionResult matrix_near(const char* ea, const char* eb, const char* etol,
                                              const Eigen::MatrixXd& a, const Eigen::MatrixXd& b,
                                              double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << ea << " is " << a.rows() << "x" << a.cols() << ", "
                                         << eb << " is " << b.rows() << "x" << b.cols();
  }
  const double d = a.size() ? (a - b).cwiseAbs().maxCoeff() : 0.0;
  if (d <= tol && a.allFinite() == b.allFinite()) return ::testing::AssertionSuccess();
  Eigen::IOFormat f(Eigen::FullPrecision, 0, ", ", "\n", "[", "]");
  return ::testing::AssertionFailure()
         << "max |" << ea << " - " << eb << "| = " << d << " > " << etol << " = " << tol << "\n"
         << ea << " =\n"
         << a.format(f) << "\n"
         << eb << " =\n"
         << b.format(f);
}

#define EXPECT_MATRIX_NEAR(a, b, tol) EXPECT_PRED_FORMAT3(::tpgmm::test::matrix_near, a, b, tol)

/// Runs the tpgmm CLI with `args` (a shell-quoted string); returns the exit code, stdout and
/// stderr.
struct CliResult {
  int code = -1;
  std::string out, err;
};

inline std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline CliResult run_cli(const std::string& args, const std::string& tag = "cli") {
  const std::string base = ::testing::TempDir() + "/tpgmm_" + tag;
  const std::string cmd =
      std::string(TPGMM_CLI) + " " + args + " >" + base + ".out 2>" + base + ".err";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_all(base + ".out");
  r.err = read_all(base + ".err");
  return r;
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

}  // namespace tpgmm::test
