#include <iostream>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm::cli {
namespace {

using json = nlohmann::ordered_json;

struct EvaluateArgs {
  std::string skill, demos, format = "table";
  int smooth = 1;
};

int run_evaluate(const EvaluateArgs& a) {
  const auto skill = tpgmm::read_skill(a.skill);
  const auto demos = tpgmm::read_demonstrations(a.demos);
  check_compatible(skill, demos, a.skill, a.demos);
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
  return 0;
}

}  // namespace

Command add_evaluate_command(CLI::App& app) {
  auto a = std::make_shared<EvaluateArgs>();
  auto* eval = app.add_subcommand(
      "evaluate", "Eq. 17 error (mean Euclidean distance) of each demonstration's reproduction");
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
