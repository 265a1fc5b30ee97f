#include <iostream>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <variant>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::cli {
namespace {

using json = nlohmann::ordered_json;

struct EvaluateArgs {
  std::string skill, demos, format = "table";
  int smooth = 1;
};

// With a quaternion part (a declared S3, or a riemannian skill): eq. 17 over all of y, over the
// positions, the geodesic angle of the orientations and the reproduced quaternions' norms.
void print_pose(const EvaluateArgs& a, const char* geometry,
                const std::vector<tpgmm::PoseError>& errors,
                const std::vector<Demonstration>& demos) {
  double full = 0, pos = 0, ang = 0, ang_max = 0, norm = 0;
  for (const auto& e : errors) {
    full += e.full;
    pos += e.position;
    ang += e.angle_mean_deg;
    ang_max = std::max(ang_max, e.angle_max_deg);
    norm = std::max(norm, e.norm_deviation);
  }
  const double n = static_cast<double>(errors.size());
  if (a.format == "json") {
    json list = json::array();
    for (const auto& e : errors) {
      list.push_back({{"name", e.name},
                      {"error", e.full},
                      {"position_error", e.position},
                      {"angle_mean_deg", e.angle_mean_deg},
                      {"angle_max_deg", e.angle_max_deg},
                      {"norm_deviation", e.norm_deviation}});
    }
    json root = {{"metric", "eq. 17: mean Euclidean distance (1/T) sum_k ||y(k) - xi_d(k)||"},
                 {"geometry", geometry},
                 {"smooth", a.smooth},
                 {"demos", std::move(list)},
                 {"mean_error", full / n},
                 {"mean_position_error", pos / n},
                 {"mean_angle_deg", ang / n},
                 {"max_angle_deg", ang_max},
                 {"max_norm_deviation", norm}};
    std::cout << root.dump(1) << "\n";
    return;
  }
  std::cout << "geometry " << geometry
            << "; eq. 17 over all of y and over the positions; orientation: geodesic angle "
               "between the rotations (degrees); norm: largest | |q| - 1 | reproduced\n\n"
            << "| demo | T | eq. 17 | position | angle mean | angle max | norm |\n"
            << "|---|---:|---:|---:|---:|---:|---:|\n";
  for (std::size_t k = 0; k < errors.size(); ++k) {
    const auto& e = errors[k];
    std::cout << "| " << e.name << " | " << demos[k].samples() << " | " << fmt(e.full) << " | "
              << fmt(e.position) << " | " << fmt(e.angle_mean_deg) << " | " << fmt(e.angle_max_deg)
              << " | " << fmt(e.norm_deviation, 3) << " |\n";
  }
  std::cout << "| mean | | " << fmt(full / n) << " | " << fmt(pos / n) << " | " << fmt(ang / n)
            << " | " << fmt(ang_max) << " (max) | " << fmt(norm, 3) << " (max) |\n";
}

// Eq. 17 alone: the paper's table for a Euclidean skill of Euclidean demonstrations.
void print_plain(const EvaluateArgs& a, const tpgmm::Skill& skill,
                 const tpgmm::ValidatedDemonstrations& demos) {
  const auto errors = tpgmm::evaluate(skill.model, demos, a.smooth);
  const double mean = tpgmm::mean_error(errors);
  if (a.format == "json") {
    json list = json::array();
    for (const auto& e : errors) list.push_back({{"name", e.name}, {"error", e.error}});
    json root = {{"metric", "eq. 17: mean Euclidean distance (1/T) sum_k ||y(k) - xi_d(k)||"},
                 {"smooth", a.smooth},
                 {"demos", std::move(list)},
                 {"mean_error", mean}};
    std::cout << root.dump(1) << "\n";
  } else {
    std::cout << "| demo | T | error (eq. 17, mean Euclidean distance) |\n|---|---:|---:|\n";
    for (std::size_t k = 0; k < errors.size(); ++k) {
      std::cout << "| " << errors[k].name << " | " << demos[k].samples() << " | "
                << fmt(errors[k].error) << " |\n";
    }
    std::cout << "| mean | | " << fmt(mean) << " |\n";
  }
}

// Either geometry, read once: a riemannian skill, or a quaternion part declared by the
// demonstrations, is measured as a pose.
int run_evaluate(const EvaluateArgs& a) {
  const auto any = tpgmm::read_any_skill(a.skill);
  // Validated once here, by the reader; evaluate checks only D and P against the model.
  const auto demos = tpgmm::read_validated_demonstrations(a.demos);
  std::visit(
      [&](const auto& skill) {
        using M = std::decay_t<decltype(skill.model)>;
        check_compatible(skill, demos, a.skill, a.demos);
        if constexpr (tpgmm::geometry_of<M> == tpgmm::Geometry::Euclidean) {
          if (!demos.front().space.has_quaternion()) {
            print_plain(a, skill, demos);
            return;
          }
        }
        print_pose(a, tpgmm::to_string(tpgmm::geometry_of<M>),
                   tpgmm::evaluate_pose(skill.model, demos, a.smooth), demos);
      },
      any);
  return 0;
}

}  // namespace

Command add_evaluate_command(CLI::App& app) {
  auto a = std::make_shared<EvaluateArgs>();
  auto* eval = app.add_subcommand(
      "evaluate",
      "Eq. 17 error (mean Euclidean distance) of each demonstration's reproduction; with a "
      "quaternion part (a declared S3 or a riemannian skill) also the position error, the "
      "orientation's geodesic angle and the reproduced quaternions' norms");
  eval->add_option("SKILL", a->skill, "skill file")->required();
  eval->add_option("DEMOS", a->demos, "demonstrations to reproduce and compare with")->required();
  eval->add_option("--smooth", a->smooth, "moving-average window on the reproduction (1 = none)")
      ->capture_default_str()
      ->check(positive_integer());
  eval->add_option("--format", a->format, "output: table (Markdown) or json")
      ->capture_default_str()
      ->check(one_of({"table", "json"}));
  return {eval, [a] { return run_evaluate(*a); }};
}

}  // namespace tpgmm::cli
