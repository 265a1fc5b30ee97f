// `tpgmm simulate`: the skill's LQT controller in closed loop on its integrator chain, with pushes
// and moving frames; writes the plan ("lqt") and the states actually visited ("executed").

#include <algorithm>
#include <iostream>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <variant>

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

Eigen::VectorXd offsets(const std::string& text, Eigen::Index D, const std::string& what,
                        const char* size_name = "dim") {
  const auto v = parse_numbers(text, what);
  if (static_cast<Eigen::Index>(v.size()) != D) {
    throw InvalidInput(what + ": " + std::to_string(v.size()) + " offsets, the skill has " +
                       size_name + " " + std::to_string(D));
  }
  return Eigen::Map<const Eigen::VectorXd>(v.data(), D);
}

// --push T:DY1,...,DYD: add DY to the position at the first sample with t >= T.
Push parse_push(const std::string& s, Eigen::Index D, const char* size_name) {
  const auto [t, dy] = split_colon(s, "--push");
  return {parse_number(t, "--push time"), offsets(dy, D, "--push", size_name)};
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

// The closed loop per situation for either geometry: Controller on the integrator chain, or
// ManifoldController on the geodesic integrator (a push is then a tangent vector at the pose, d
// values, and a move shifts Euclidean parts of an origin only).
template <class SkillT>
int simulate_skill(const SimArgs& a, const SkillT& skill) {
  constexpr bool euclidean = std::is_same_v<SkillT, Skill>;
  const auto& model = skill.model;
  const Eigen::Index D = model.dim();
  const LqtOptions o = lqt_options(a.lqt, a.smooth);
  Eigen::VectorXd x0;
  Eigen::Index push_dim = D;
  if constexpr (euclidean) {
    x0 = start_state(a.lqt.x0, D, o.order);
  } else {
    x0 = manifold_start_state(a.lqt.x0, model.space(), o.order);
    push_dim = model.space().tangent_dim();
  }
  std::vector<Push> pushes;
  for (const auto& p : a.pushes) {
    pushes.push_back(parse_push(p, push_dim, euclidean ? "dim" : "tangent dim"));
  }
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
      const auto plan = lqt(model, d.frames, d.t, o, x0, &rep);
      Eigen::MatrixXd executed;
      if constexpr (euclidean) {
        Controller ctl(model, d.t, o);
        executed =
            simulate(ctl, d.frames, x0.size() ? x0 : Eigen::VectorXd(plan.x.row(0).transpose()),
                     pushes, moves);
      } else {
        ManifoldController ctl(model, d.t, o);
        executed = simulate(ctl, d.frames, plan.state.row(0).transpose(), pushes, moves);
      }
      entries.push_back(
          {{"lqt", lqt_json(plan, o, d.t[1] - d.t[0])}, {"executed", rows_json(executed)}});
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
  std::cout << "simulate" << (euclidean ? "" : " (riemannian)") << ": " << names.size()
            << " closed-loop runs -> " << a.out << "\n";
  return 0;
}

int run_simulate(const SimArgs& a) {
  const AnySkill any = read_any_skill(a.skill);
  return std::visit([&](const auto& skill) { return simulate_skill(a, skill); }, any);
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
                  "(repeatable); on a riemannian skill DY is a tangent vector at the pose (d "
                  "values; per quaternion part u, a rotation by 2|u| about u) and the pose moves "
                  "to Exp(DY)");
  sim->add_option("--moving", a->moves,
                  "J:T:DB1,...,DBD: from the first sample with t >= T, frame J (from 1) has its "
                  "origin moved by DB; the controller replans (repeatable; on a riemannian skill "
                  "DB's quaternion entries must be 0)");
  sim->add_option("-o,--output", a->out, "trajectories file to write (with lqt and executed)")
      ->required();
  return {sim, [a] { return run_simulate(*a); }};
}

}  // namespace tpgmm::cli
