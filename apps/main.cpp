// The `tpgmm` command-line tool (docs/FORMATS.md, the README): one file per subcommand
// (cmd_*.cpp); this file parses the command line and turns errors into messages and exit codes.
// Exit codes: 0 success, 2 bad usage or bad input (one line on stderr), 1 anything else.

#include <iostream>

#include "cli.hpp"
#include "tpgmm/error.hpp"

#ifndef TPGMM_VERSION
#error "TPGMM_VERSION must be defined by the build (project(tpgmm VERSION ...) in CMakeLists.txt)"
#endif

int main(int argc, char** argv) {
  CLI::App app{
      "tpgmm: task-parameterized Gaussian mixture models (TP-GMM) that learn a skill from\n"
      "demonstrations and reproduce it for new task parameters (frames).\n\n"
      "  tpgmm fit demos.json -k 3 -o skill.json       learn a skill\n"
      "  tpgmm add skill.json new.json --method addition -o skill.json   add demonstrations\n"
      "  tpgmm evaluate skill.json demos.json          eq. 17 error per demonstration\n"
      "  tpgmm reproduce skill.json demos.json -o t.json   trajectories for each demo's frames\n"
      "  tpgmm reproduce skill.json demos.json --controller lqt -o t.json   ... and a controller\n"
      "  tpgmm simulate skill.json demos.json --push 1:0.1,0 -o t.json   closed loop, a push\n"
      "  tpgmm info skill.json                         what a skill holds\n"
      "  tpgmm generate sweeping -o demos.json         the paper's tasks as demonstrations\n"
      "  tpgmm experiment sweeping --out out/sweeping  the paper's experiments: tables, figures\n"
      "  tpgmm plot skill.json demos.json -o fig.png   draw a skill: frames, products, GMR\n"
      "  tpgmm import a.csv --frame start -o demos.json  CSV / NumPy data as demonstrations\n"
      "  tpgmm studio                                  teach with the mouse in a web page\n\n"
      "File formats: docs/FORMATS.md. Exit codes: 0 ok, 2 bad usage or input, 1 other errors."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "tpgmm " TPGMM_VERSION);

  using namespace tpgmm::cli;
  const std::vector<Command> commands = {
      add_fit_command(app),        add_add_command(app),     add_reproduce_command(app),
      add_evaluate_command(app),   add_info_command(app),    add_generate_command(app),
      add_experiment_command(app), add_plot_command(app),    add_import_command(app),
      add_studio_command(app),     add_simulate_command(app)};

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << usage_message(app, e, argc, argv) << "\n";
    return 2;
  }

  try {
    for (const auto& c : commands) {
      if (c.app->parsed()) return c.run();
    }
  } catch (const tpgmm::InvalidInput& e) {
    std::cerr << "tpgmm: error: " << e.what() << "\n";
    return 2;
  } catch (const tpgmm::NumericalError& e) {
    std::cerr << "tpgmm: numerical error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "tpgmm: error: " << e.what() << "\n";
    return 1;
  }
  return 1;
}
