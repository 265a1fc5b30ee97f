// `tpgmm simulate`: the skill's LQT controller in closed loop on its integrator chain, with pushes
// and moving frames; writes the plan ("lqt") and the states actually visited ("executed").

#include <algorithm>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "control_args.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"

namespace tpgmm::cli {
namespace {

struct SimArgs {
  std::string skill, demos, out;
  int smooth = 1;
  LqtArgs lqt;
  std::vector<std::string> pushes, moves;
};

std::pair<std::string, std::string> split_colon(const std::string& s, const std::string& what) {
  const auto c = s.find(':');
  if (c == std::string::npos) throw InvalidInput(what + ": '" + s + "' has no ':'");
  return {s.substr(0, c), s.substr(c + 1)};
}

Eigen::VectorXd offsets(const std::string& text, Eigen::Index D, const std::string& what) {
  const auto v = parse_numbers(text, what);
  if (static_cast<Eigen::Index>(v.size()) != D) {
    throw InvalidInput(what + ": " + std::to_string(v.size()) + " offsets, the skill has dim " +
                       std::to_string(D));
  }
  return Eigen::Map<const Eigen::VectorXd>(v.data(), D);
}

// --push T:DY1,...,DYD: add DY to the position at the first sample with t >= T.
Push parse_push(const std::string& s, Eigen::Index D) {
  const auto [t, dy] = split_colon(s, "--push");
  return {parse_number(t, "--push time"), offsets(dy, D, "--push")};
}

// --moving J:T:DB1,...,DBD: from the first sample with t >= T on, frame J's origin b moves by DB
// (a step: t1 = t0).
FrameMotion parse_move(const std::string& s, Eigen::Index D, Eigen::Index P) {
  const auto [j, rest] = split_colon(s, "--moving");
  const auto [t, db] = split_colon(rest, "--moving");
  const double jf = parse_number(j, "--moving frame");
  if (jf != std::floor(jf) || jf < 1 || jf > static_cast<double>(P)) {
    throw InvalidInput("--moving: frame '" + j + "' must be 1.." + std::to_string(P));
  }
  const double t0 = parse_number(t, "--moving time");
  return {static_cast<std::size_t>(jf) - 1, t0, t0, offsets(db, D, "--moving")};
}

int run_simulate(const SimArgs& a) {
  const std::string text = read_text_file(a.skill);
  if (skill_geometry(text, a.skill) == Geometry::Riemannian) {
    throw InvalidInput(a.skill + ": simulate needs a euclidean skill (this one is riemannian)");
  }
  const Skill skill = parse_skill(text, a.skill);
  const Model& model = skill.model;
  const Eigen::Index D = model.dim();
  const LqtOptions o = lqt_options(a.lqt, a.smooth);
  const Eigen::VectorXd x0 = start_state(a.lqt.x0, D, o.order);
  std::vector<Push> pushes;
  for (const auto& p : a.pushes) pushes.push_back(parse_push(p, D));
  std::vector<FrameMotion> moves;
  for (const auto& m : a.moves) moves.push_back(parse_move(m, D, model.frames()));

  const auto situations = read_situations(a.demos);
  std::vector<std::string> names;
  std::vector<Trajectory> trajs;
  std::vector<nlohmann::json> entries;
  for (const auto& d : situations) {
    try {
      // A push or move that never happens is a mistake, not a no-op.
      for (std::size_t p = 0; p < pushes.size(); ++p) {
        if (!(pushes[p].t <= d.t[d.t.size() - 1])) {
          throw InvalidInput("--push " + a.pushes[p] +
                             ": time after the last sample (t = " + fmt(d.t[d.t.size() - 1]) + ")");
        }
      }
      for (std::size_t m = 0; m < moves.size(); ++m) {
        if (d.t.size() < 2 || !(moves[m].t0 <= d.t[d.t.size() - 2])) {
          throw InvalidInput("--moving " + a.moves[m] +
                             ": time after the last control sample (t = " +
                             fmt(d.t[std::max<Eigen::Index>(d.t.size() - 2, 0)]) + ")");
        }
      }
      Trajectory rep;
      const LqtSolution plan = lqt(model, d.frames, d.t, o, x0, &rep);
      Controller ctl(model, d.t, o);
      const Eigen::MatrixXd executed =
          simulate(ctl, d.frames, x0.size() ? x0 : Eigen::VectorXd(plan.x.row(0).transpose()),
                   pushes, moves);
      nlohmann::json e = lqt_json(plan, o, ctl.chain().dt);
      entries.push_back({{"lqt", std::move(e)}, {"executed", rows_json(executed)}});
      names.push_back(d.name);
      trajs.push_back(std::move(rep));
    } catch (const InvalidInput& e) {
      throw InvalidInput(a.demos + ": demo '" + d.name + "': " + e.what());
    }
  }
  nlohmann::json root = nlohmann::json::parse(trajectories_to_json(names, trajs));
  for (std::size_t k = 0; k < entries.size(); ++k) {
    root["trajectories"][k]["lqt"] = std::move(entries[k]["lqt"]);
    root["trajectories"][k]["executed"] = std::move(entries[k]["executed"]);
  }
  write_file_atomic(a.out, root.dump(1) + "\n");
  std::cout << "simulate: " << names.size() << " closed-loop runs -> " << a.out << "\n";
  return 0;
}

}  // namespace

Command add_simulate_command(CLI::App& app) {
  auto a = std::make_shared<SimArgs>();
  auto* sim = app.add_subcommand(
      "simulate",
      "Run the skill's LQT controller in closed loop on its integrator chain, with pushes and "
      "moving frames, and write the states visited");
  sim->add_option("SKILL", a->skill, "skill file")->required();
  sim->add_option("SITUATIONS", a->demos, "situations or demonstrations (frames and time samples)")
      ->required();
  sim->add_option("--smooth", a->smooth, "moving-average window on the GMR mean (1 = none)")
      ->capture_default_str()
      ->check(positive_integer());
  add_lqt_options(sim, a->lqt);
  sim->add_option("--push", a->pushes,
                  "T:DY1,...,DYD: add DY to the position at the first sample with t >= T "
                  "(repeatable)");
  sim->add_option("--moving", a->moves,
                  "J:T:DB1,...,DBD: from the first sample with t >= T, frame J (from 1) has its "
                  "origin moved by DB; the controller replans (repeatable)");
  sim->add_option("-o,--output", a->out, "trajectories file to write (with lqt and executed)")
      ->required();
  return {sim, [a] { return run_simulate(*a); }};
}

}  // namespace tpgmm::cli
