// Shared by `tpgmm reproduce --controller lqt` and `tpgmm simulate` (docs/FORMATS.md
// "Trajectories", DESIGN.md "Additions, second round"): the LQT options on the command line, the
// start state, and the trajectory file's "lqt" entry.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm::cli {

struct LqtArgs {
  int order = 2;
  double r = 1e-3;
  std::string target = "gmr", x0;
};

inline void add_lqt_options(CLI::App* app, LqtArgs& a) {
  app->add_option("--order", a.order,
                  "LQT: order of the integrator chain per dimension (1 velocity, 2 acceleration, "
                  "3 jerk control)")
      ->capture_default_str()
      ->check(integer_in(1, 3));
  app->add_option("--r", a.r, "LQT: control cost r (R = r I), positive")
      ->capture_default_str()
      ->check(positive_number());
  app->add_option("--target", a.target,
                  "LQT: track the reproduction (gmr: GMR mean with precision Sigmahat^-1) or the "
                  "most likely product Gaussian at each time (components)")
      ->capture_default_str()
      ->check(one_of({"gmr", "components"}));
  app->add_option("--x0", a.x0,
                  "LQT: start state, D comma-separated positions (derivatives 0) or all order x D "
                  "values [y; y'; y''] (default [yhat_1; 0]); on a riemannian skill the pose (D, "
                  "unit quaternions) or the pose and its derivatives as tangent vectors "
                  "(D + (order - 1) d)");
}

inline tpgmm::LqtOptions lqt_options(const LqtArgs& a, int smooth) {
  tpgmm::LqtOptions o;
  o.order = a.order;
  o.r = a.r;
  o.target = tpgmm::parse_lqt_target(a.target);
  o.smooth = smooth;
  o.validate();
  return o;
}

// "1.5,-2" -> {1.5, -2}; `what` names the option in the message.
inline std::vector<double> parse_numbers(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t end = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, end - pos);
    char* stop = nullptr;
    const double v = std::strtod(item.c_str(), &stop);
    if (item.empty() || stop != item.c_str() + item.size() || !std::isfinite(v)) {
      throw tpgmm::InvalidInput(what + ": '" + item + "' is not a finite number (in '" + text +
                                "')");
    }
    out.push_back(v);
    pos = end + 1;
  }
  return out;
}

// Exactly one finite number.
inline double parse_number(const std::string& text, const std::string& what) {
  const auto v = parse_numbers(text, what);
  if (v.size() != 1) {
    throw tpgmm::InvalidInput(what + ": '" + text + "' must be one number");
  }
  return v.front();
}

// The --x0 start: empty text = the default start (empty vector); D values = positions with zero
// derivatives; order * D values = the whole state.
inline Eigen::VectorXd start_state(const std::string& text, Eigen::Index D, int order) {
  if (text.empty()) return {};
  const auto v = parse_numbers(text, "--x0");
  const auto n = static_cast<Eigen::Index>(v.size());
  if (n != D && n != order * D) {
    throw tpgmm::InvalidInput("--x0: " + std::to_string(n) + " values, expected " +
                              std::to_string(D) + " (positions) or " + std::to_string(order * D) +
                              " (the state, order " + std::to_string(order) + " x dim " +
                              std::to_string(D) + ")");
  }
  Eigen::VectorXd x = Eigen::VectorXd::Zero(order * D);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = v[static_cast<std::size_t>(i)];
  return x;
}

// The --x0 start of a riemannian skill: empty = the default start; D values = the pose (unit
// quaternion parts) with zero derivatives; D + (order - 1) d values = the pose and its derivatives
// as tangent vectors at it (lqt() on the manifold checks the quaternions).
inline Eigen::VectorXd manifold_start_state(const std::string& text, const tpgmm::Space& space,
                                            int order) {
  if (text.empty()) return {};
  const auto v = parse_numbers(text, "--x0");
  const auto n = static_cast<Eigen::Index>(v.size());
  const Eigen::Index D = space.ambient_dim(), d = space.tangent_dim(), full = D + (order - 1) * d;
  if (n != D && n != full) {
    throw tpgmm::InvalidInput("--x0: " + std::to_string(n) + " values, expected " +
                              std::to_string(D) + " (the pose) or " + std::to_string(full) +
                              " (the pose and " + std::to_string(order - 1) +
                              " derivatives of tangent dim " + std::to_string(d) + ")");
  }
  Eigen::VectorXd x = Eigen::VectorXd::Zero(full);
  for (Eigen::Index i = 0; i < n; ++i) x[i] = v[static_cast<std::size_t>(i)];
  return x;
}

inline nlohmann::json rows_json(const Eigen::MatrixXd& m) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    out.push_back(std::move(row));
  }
  return out;
}

// "lqt": {"order", "r", "target", "dt", "x": [T][nD], "u": [T-1][D], "K": [T-1][D][nD],
// "f": [T-1][D]} with u_k = -K_k x_k + f_k.
inline nlohmann::json lqt_json(const tpgmm::LqtSolution& s, const tpgmm::LqtOptions& o, double dt) {
  nlohmann::json K = nlohmann::json::array();
  for (Eigen::Index k = 0; k < s.u.rows(); ++k) K.push_back(rows_json(Eigen::MatrixXd(s.gain(k))));
  return {{"order", o.order},
          {"r", o.r},
          {"target", tpgmm::to_string(o.target)},
          {"dt", dt},
          {"x", rows_json(s.x)},
          {"u", rows_json(s.u)},
          {"K", std::move(K)},
          {"f", rows_json(s.f)}};
}

// The same entry for a riemannian skill's controller (docs/FORMATS.md): x [T][nd] the state in the
// tangent space at each pose (its position block the tracking error -Log_y(yhat)), u [T-1][d] the
// control applied at the pose, K and f the law solved there; plus "geometry": "riemannian" and
// "pose" [T][D], the poses the plant visits.
inline nlohmann::json lqt_json(const tpgmm::ManifoldLqtSolution& s, const tpgmm::LqtOptions& o,
                               double dt) {
  nlohmann::json out = lqt_json(s.law, o, dt);
  out["geometry"] = "riemannian";
  out["pose"] = rows_json(s.pose);
  return out;
}

}  // namespace tpgmm::cli
