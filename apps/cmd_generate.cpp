#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/tasks.hpp"

namespace tpgmm::cli {
namespace {

struct GenerateArgs {
  std::string task, out, group = "all";
  std::uint64_t seed = 1;
  int samples = 200;
  bool quiet = false;
};

int run_generate(const GenerateArgs& a) {
  tpgmm::TaskOptions o;
  o.seed = a.seed;
  o.samples = a.samples;
  tpgmm::TaskSet set = tpgmm::make_task(a.task, o);
  if (a.group != "all") {
    const auto& names = a.group == "learn" ? set.learn : a.group == "add" ? set.add : set.distant;
    if (names.empty()) {
      throw tpgmm::InvalidInput("--group " + a.group + ": task '" + a.task +
                                "' has no such demonstrations");
    }
    set.demos = set.select(names);
    for (auto* g : {&set.learn, &set.add, &set.distant}) {
      if (g != &names) g->clear();
    }
  }
  tpgmm::write_file_atomic(a.out, tpgmm::task_to_json(set));
  if (!a.quiet) {
    std::cout << "generate: " << a.task << " (seed " << a.seed << "), " << set.demos.size()
              << " demonstrations of " << a.samples << " samples, dim " << set.demos.front().dim()
              << ", " << set.demos.front().frame_count() << " frames";
    const char* sep = "; ";
    for (const auto& [label, g] :
         {std::pair{"learn", &set.learn}, {"add", &set.add}, {"distant", &set.distant}}) {
      if (g->empty()) continue;
      std::cout << sep << label << " " << g->size();
      sep = ", ";
    }
    std::cout << " -> " << a.out << "\n";
  }
  return 0;
}

}  // namespace

Command add_generate_command(CLI::App& app) {
  auto a = std::make_shared<GenerateArgs>();
  auto* gen = app.add_subcommand(
      "generate",
      "Write the seeded demonstrations of one of the paper's tasks (sweeping, grid, sleeve)");
  gen->add_option("TASK", a->task,
                  "sweeping (2-D, 10 demos), grid (2-D, 5 x 5 object positions) or sleeve (3-D + "
                  "quaternion, 11 demos)")
      ->required()
      ->check(one_of({"sweeping", "grid", "sleeve"}));
  gen->add_option("-o,--output", a->out,
                  "demonstrations file to write (tpgmm.demonstrations JSON, with groups)")
      ->required();
  gen->add_option("--seed", a->seed, "generator seed: the same seed gives the same file everywhere")
      ->capture_default_str();
  gen->add_option("--samples", a->samples, "samples T per demonstration")
      ->capture_default_str()
      ->check(integer_in(20, 100000));
  gen->add_option("--group", a->group, "write only this group: all, learn, add or distant")
      ->capture_default_str()
      ->check(one_of({"all", "learn", "add", "distant"}));
  gen->add_flag("-q,--quiet", a->quiet, "print nothing on success");
  return {gen, [a] { return run_generate(*a); }};
}

}  // namespace tpgmm::cli
