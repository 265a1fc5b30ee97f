#include <iostream>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm::cli {
namespace {

using json = nlohmann::ordered_json;

struct InfoArgs {
  std::string path, format = "table";
};

int run_info(const std::string& path, const std::string& format) {
  const auto s = tpgmm::read_skill(path);
  if (format == "json") {
    json names = json::array();
    for (const auto& d : s.memory.demos) names.push_back(d.name);
    json ops = json::array();
    for (const auto& h : s.history) ops.push_back(h.op);
    json root = {{"K", s.model.components()},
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
                 {"history", std::move(ops)}};
    std::cout << root.dump(1) << "\n";
  } else {
    std::cout << "| field | value |\n|---|---|\n"
              << "| K | " << s.model.components() << " |\n"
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
  }
  return 0;
}

}  // namespace

Command add_info_command(CLI::App& app) {
  auto a = std::make_shared<InfoArgs>();
  auto* info = app.add_subcommand(
      "info", "Show what a skill holds: K, frames, dim, fit report, memory, history");
  info->add_option("SKILL", a->path, "skill file")->required();
  info->add_option("--format", a->format, "output: table (Markdown) or json")
      ->capture_default_str()
      ->check(CLI::IsMember({"table", "json"}));
  return {info, [a] { return run_info(a->path, a->format); }};
}

}  // namespace tpgmm::cli
