#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <iostream>
#include <nlohmann/json.hpp>
#include <variant>

#include "cli.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::cli {
namespace {

using json = nlohmann::ordered_json;

struct InfoArgs {
  std::string path, format = "table";
};

json to_json(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index k = 0; k < v.size(); ++k) a.push_back(v[k]);
  return a;
}

// What a person checks of one Gaussian of the model: its determinant and eigenvalues (ascending),
// of the spatial part (without time, D × D) and of the whole (1+D) × (1+D) covariance.
struct Spread {
  double det_spatial, det;
  Eigen::VectorXd eig_spatial, eig;
};

Spread spread(const Eigen::MatrixXd& sigma) {
  const Eigen::Index D = sigma.rows() - 1;
  const Eigen::MatrixXd spatial = sigma.bottomRightCorner(D, D);
  Spread s;
  s.det_spatial = spatial.partialPivLu().determinant();
  s.det = sigma.partialPivLu().determinant();
  s.eig_spatial =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(spatial, Eigen::EigenvaluesOnly).eigenvalues();
  s.eig =
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(sigma, Eigen::EigenvaluesOnly).eigenvalues();
  return s;
}

// Per component (model order), its prior and per frame (model order) its mean and spread (on the
// manifold: the mean's ambient entries, the spread of the covariance in the tangent space at it).
template <class M>
json components_json(const M& m) {
  json out = json::array();
  for (Eigen::Index i = 0; i < m.components(); ++i) {
    json frames = json::array();
    for (Eigen::Index j = 0; j < m.frames(); ++j) {
      const Spread s = spread(m.sigma(j, i));
      frames.push_back({{"mu", to_json(m.mu(j, i))},
                        {"det_spatial", s.det_spatial},
                        {"det", s.det},
                        {"eig_spatial", to_json(s.eig_spatial)},
                        {"eig", to_json(s.eig)}});
    }
    out.push_back({{"prior", m.priors()[i]}, {"per_frame", std::move(frames)}});
  }
  return out;
}

std::string list_text(const Eigen::VectorXd& v, int digits) {
  std::string s;
  for (Eigen::Index k = 0; k < v.size(); ++k) s += (k ? ", " : "") + fmt(v[k], digits);
  return s;
}

// One row per component and frame, both numbered from 1.
template <class M>
void components_table(const M& m) {
  const char* whole = geometry_of<M> == Geometry::Riemannian ? "(1+d, tangent)" : "(1+D)";
  std::cout << "\n| component | prior | frame | mean (t, y1..y" << m.dim()
            << ") | det spatial | det " << whole << " | eigenvalues spatial | eigenvalues " << whole
            << " |\n"
            << "|---:|---:|---:|---|---:|---:|---|---|\n";
  for (Eigen::Index i = 0; i < m.components(); ++i) {
    for (Eigen::Index j = 0; j < m.frames(); ++j) {
      const Spread s = spread(m.sigma(j, i));
      std::cout << "| " << i + 1 << " | " << (j == 0 ? fmt(m.priors()[i], 4) : std::string())
                << " | " << j + 1 << " | " << list_text(m.mu(j, i), 4) << " | "
                << fmt(s.det_spatial, 4) << " | " << fmt(s.det, 4) << " | "
                << list_text(s.eig_spatial, 4) << " | " << list_text(s.eig, 4) << " |\n";
    }
  }
}

// The space's names ("R3", "S3"), on the manifold; the Euclidean model has none.
json space_json(const Model&) { return nullptr; }
json space_json(const ManifoldModel& m) { return m.space().names(); }

template <class M>
int print_info(const BasicSkill<M>& s, const std::string& format) {
  const char* geometry = to_string(geometry_of<M>);
  if (format == "json") {
    json names = json::array();
    for (const auto& d : s.memory.demos) names.push_back(d.name);
    json ops = json::array();
    for (const auto& h : s.history) ops.push_back(h.op);
    json root = {{"geometry", geometry},
                 {"K", s.model.components()},
                 {"frames", s.model.frames()},
                 {"dim", s.model.dim()},
                 {"iterations", s.fit.iterations},
                 {"converged", s.fit.converged},
                 {"stop", tpgmm::to_string(s.fit.stop)},
                 {"loglik", s.fit.loglik},
                 {"reg", s.fit.reg},
                 {"sample_count", s.memory.sample_count},
                 {"memory_demos", s.memory.demos.size()},
                 {"memory_demo_names", std::move(names)},
                 {"history", std::move(ops)},
                 {"priors", to_json(s.model.priors())},
                 {"components", components_json(s.model)}};
    if (geometry_of<M> == Geometry::Riemannian) root["space"] = space_json(s.model);
    std::cout << root.dump(1) << "\n";
  } else {
    std::cout << "| field | value |\n|---|---|\n"
              << "| geometry | " << geometry << " |\n";
    if (geometry_of<M> == Geometry::Riemannian) {
      std::string space;
      for (const auto& n : space_json(s.model))
        space += (space.empty() ? "" : " x ") + n.template get<std::string>();
      std::cout << "| space | " << space << " |\n";
    }
    std::cout << "| K | " << s.model.components() << " |\n"
              << "| frames | " << s.model.frames() << " |\n"
              << "| dim | " << s.model.dim() << " |\n"
              << "| iterations | " << s.fit.iterations << " |\n"
              << "| converged | " << (s.fit.converged ? "yes" : "no") << " ("
              << tpgmm::to_string(s.fit.stop) << ") |\n"
              << "| loglik (mean per sample) | " << fmt(s.fit.loglik) << " |\n"
              << "| reg | " << s.fit.reg << " |\n"
              << "| sample_count | " << s.memory.sample_count << " |\n"
              << "| memory_demos | " << s.memory.demos.size() << " |\n";
    std::string ops;
    for (const auto& h : s.history) ops += (ops.empty() ? "" : ", ") + h.op;
    std::cout << "| history | " << ops << " |\n";
    std::cout << "| priors |";
    for (Eigen::Index i = 0; i < s.model.components(); ++i)
      std::cout << " " << fmt(s.model.priors()[i], 4);
    std::cout << " |\n";
    components_table(s.model);
  }
  return 0;
}

// Either geometry, read once here.
int run_info(const std::string& path, const std::string& format) {
  return std::visit([&](const auto& s) { return print_info(s, format); },
                    tpgmm::read_any_skill(path));
}

}  // namespace

Command add_info_command(CLI::App& app) {
  auto a = std::make_shared<InfoArgs>();
  auto* info = app.add_subcommand(
      "info",
      "Show what a skill holds: K, frames, dim, fit report, memory, history, and per component "
      "its prior and per frame its mean, covariance determinants and eigenvalues; either geometry "
      "(a riemannian skill adds its space; its covariances are in the tangent space at the mean)");
  info->add_option("SKILL", a->path, "skill file")->required();
  info->add_option("--format", a->format, "output: table (Markdown) or json")
      ->capture_default_str()
      ->check(one_of({"table", "json"}));
  return {info, [a] { return run_info(a->path, a->format); }};
}

}  // namespace tpgmm::cli
