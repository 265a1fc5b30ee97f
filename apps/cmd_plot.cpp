// `tpgmm plot SKILL [DEMOS] -o FIG.png|FIG.svg`: a figure of what a skill holds and does. This
// file computes every number (the Gaussians of each frame in its own coordinates, the product
// Gaussians in the global frame and the GMR reproduction with its covariance for one set of task
// parameters, the demonstrations and their local data) through the library, writes them as a
// `tpgmm.plot` JSON (docs/FORMATS.md) and runs experiments/plot_skill.py, which only draws.
// Either geometry: the skill is read once (AnySkill) and the code below is written over its
// model; a riemannian skill adds the rotation matrices of the reproduced quaternions at regular
// samples (drawn as small frames) and the tangent coordinates of the drawn positions.

#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "cli.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/manifold.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"

namespace tpgmm::cli {
namespace {

using json = nlohmann::ordered_json;

// Exit status of experiments/plot_skill.py (and plot.py) when numpy or matplotlib cannot be
// imported; the script has then printed one line saying what to install.
constexpr int kScriptMissingModule = 3;

struct PlotArgs {
  std::string skill, demos, out, demo, json_path, script, python = "/usr/bin/python3";
  std::string executed;  // a trajectories file with "executed" (tpgmm simulate)
  int smooth = 1;
  std::vector<int> coords = {1, 2};
  bool no_draw = false;
};

// The task parameters and time samples the reproduction is drawn for, and where they came from.
struct Chosen {
  std::string name, source;  // source: the DEMOS path or "the skill's memory"
  Eigen::VectorXd t;
  TaskParameters frames;
};

json to_json(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

json to_json(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) a.push_back(to_json(Eigen::VectorXd(m.row(r))));
  return a;
}

// The frames as the demonstrations file writes them (one implementation, in io).
json to_json(const TaskParameters& frames) { return json::parse(tpgmm::frames_to_json(frames)); }

std::string lower_extension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

// DEMOS: a demonstrations file, or a situations file (entries with `t` and `frames` but no `y`).
// Every entry's times and frames can be chosen for the reproduction; the trajectories are drawn
// when every entry has its `y` (a demonstrations file).
struct DemosFile {
  std::vector<Situation> situations;
  std::vector<Demonstration> demos;  // empty for a situations file
};

template <class M>
DemosFile read_demos_file(const BasicSkill<M>& skill, const PlotArgs& a) {
  DemosFile f;
  f.situations = tpgmm::read_situations(a.demos);
  const auto& first = f.situations.front();
  if (first.dim() != skill.model.dim()) {
    throw InvalidInput(a.demos + ": dim " + std::to_string(first.dim()) +
                       " does not match the skill's dim " + std::to_string(skill.model.dim()) +
                       " (" + a.skill + ")");
  }
  if (first.frame_count() != skill.model.frames()) {
    throw InvalidInput(a.demos + ": " + std::to_string(first.frame_count()) +
                       " frames do not match the skill's " + std::to_string(skill.model.frames()) +
                       " (" + a.skill + ")");
  }
  try {
    f.demos = tpgmm::read_demonstrations(a.demos);
  } catch (const InvalidInput&) {
    // read_situations validated every y that is there: entries without y, nothing to draw.
    f.demos.clear();
  }
  return f;
}

template <class M>
Chosen pick_situation(const BasicSkill<M>& skill, const std::vector<Situation>& situations,
                      const PlotArgs& a) {
  std::vector<std::string> names;
  if (!a.demos.empty()) {
    for (const auto& d : situations) {
      if (a.demo.empty() || d.name == a.demo) return {d.name, a.demos, d.t, d.frames};
      names.push_back(d.name);
    }
  } else {
    for (const auto& d : skill.memory.demos) {
      if (a.demo.empty() || d.name == a.demo) return {d.name, "the skill's memory", d.t, d.frames};
      names.push_back(d.name);
    }
    if (names.empty()) {
      throw InvalidInput(a.skill +
                         ": the skill remembers no demonstration; give DEMOS for the frames");
    }
  }
  std::string list;
  for (std::size_t k = 0; k < names.size() && k < 10; ++k)
    list += (k ? ", '" : "'") + names[k] + "'";
  if (names.size() > 10) list += ", ...";
  throw InvalidInput("plot: --demo '" + a.demo + "' is not in " +
                     (a.demos.empty() ? a.skill + " (its memory)" : a.demos) + " (it has " + list +
                     ")");
}

// The K product Gaussians of one set of frames, as (mean, covariance): eq. 2, or on the manifold
// the product in the tangent space (mean 1+D ambient, covariance 1+d tangent).
std::vector<Gaussian> products_of(const Model& model, const std::vector<Frame>& frames) {
  return product_of_gaussians(model, frames);
}
std::vector<Gaussian> products_of(const ManifoldModel& model, const std::vector<Frame>& frames) {
  std::vector<Gaussian> out;
  for (auto& g : product_riemannian(model, frames)) out.push_back({g.mu, g.sigma});
  return out;
}

// The K product Gaussians for the situation's frames: once when every frame is constant;
// otherwise each component's product at the sample nearest its mean time.
template <class M>
json products_json(const M& model, const Chosen& s) {
  bool constant = true;
  for (const auto& f : s.frames) constant = constant && f.is_constant();
  auto frames_at = [&](Eigen::Index n) {
    std::vector<Frame> at;
    for (const auto& f : s.frames) at.push_back(f.at(n));
    return at;
  };
  std::vector<Gaussian> once;
  if (constant) once = products_of(model, frames_at(0));
  json out = json::array();
  for (Eigen::Index i = 0; i < model.components(); ++i) {
    Gaussian g;
    json at_t = nullptr;
    if (constant) {
      g = once[static_cast<std::size_t>(i)];
    } else {
      double t_mean = 0.0;
      for (Eigen::Index j = 0; j < model.frames(); ++j) t_mean += model.mu(j, i)[0];
      t_mean /= static_cast<double>(model.frames());
      Eigen::Index n = 0;
      (s.t.array() - t_mean).abs().minCoeff(&n);
      g = products_of(model, frames_at(n))[static_cast<std::size_t>(i)];
      at_t = s.t[n];
    }
    out.push_back({{"mu", to_json(g.mu)}, {"sigma", to_json(g.sigma)}, {"frames_at_t", at_t}});
  }
  return out;
}

// y (T × D) of a demonstration in the local coordinates of each of its frames, x = A^-1 (y - b);
// on the manifold the frame's inverse action on [t; y] (quaternions rotated back), time dropped.
json local_data_json(const Model&, const Demonstration& d) {
  json per_frame = json::array();
  for (const auto& track : d.frames) {
    Eigen::MatrixXd x(d.y.rows(), d.y.cols());
    if (track.is_constant()) {
      const Eigen::PartialPivLU<Eigen::MatrixXd> lu(track.samples[0].A);
      x = lu.solve((d.y.transpose().colwise() - track.samples[0].b)).transpose();
    } else {
      for (Eigen::Index n = 0; n < d.y.rows(); ++n) {
        const Frame& f = track.at(n);
        x.row(n) = f.A.partialPivLu().solve(d.y.row(n).transpose() - f.b).transpose();
      }
    }
    per_frame.push_back(to_json(x));
  }
  return per_frame;
}
json local_data_json(const ManifoldModel& model, const Demonstration& d) {
  const manifold::StateSpace S(model.space());
  json per_frame = json::array();
  for (std::size_t j = 0; j < d.frames.size(); ++j) {
    const auto& track = d.frames[j];
    Eigen::MatrixXd x(d.y.rows(), d.y.cols());
    Eigen::VectorXd g(1 + d.y.cols());
    const std::string where = "plot: demo '" + d.name + "' frame " + std::to_string(j + 1);
    std::optional<ManifoldFrame> fixed;
    if (track.is_constant()) fixed = manifold_frame(S, track.samples[0], where);
    for (Eigen::Index n = 0; n < d.y.rows(); ++n) {
      g << d.t[n], d.y.row(n).transpose();
      const ManifoldFrame f = fixed ? *fixed : manifold_frame(S, track.at(n), where);
      x.row(n) = to_local(S, f, g).tail(d.y.cols()).transpose();
    }
    per_frame.push_back(to_json(x));
  }
  return per_frame;
}

// Where the drawn coordinates are in a riemannian state: each --coords entry (1-based in y) must
// be in a Euclidean part; its 1-based index in the tangent vector (after time) is where the
// position block of a tangent covariance is. The rotation's axes are drawn when both coordinates
// lie in one R3 part (coordinate c of it is the rotation's axis c): "axes" 0-based, else null.
struct Placement {
  std::vector<int> tangent;
  json axes = nullptr;
  Eigen::Index quaternion = -1;  // 0-based offset in y of the first quaternion part, -1: none
};

Placement place_coords(const Space& space, const std::vector<int>& coords) {
  Placement p;
  p.tangent.assign(coords.size(), 0);
  std::vector<Eigen::Index> part_of(coords.size(), -1), within(coords.size(), 0);
  Eigen::Index amb = 0, tan = 0;
  for (std::size_t k = 0; k < space.parts.size(); ++k) {
    const SpacePart& part = space.parts[k];
    if (part.kind == PartKind::Quaternion && p.quaternion < 0) p.quaternion = amb;
    for (std::size_t c = 0; c < coords.size(); ++c) {
      const Eigen::Index y = coords[c] - 1;
      if (y < amb || y >= amb + part.dim) continue;
      if (part.kind == PartKind::Quaternion) {
        throw InvalidInput("plot: --coords " + std::to_string(coords[c]) +
                           " is a quaternion entry of the riemannian skill's space (" +
                           std::to_string(y + 1) + " of " + std::to_string(space.ambient_dim()) +
                           "); choose coordinates of its Euclidean parts (positions)");
      }
      part_of[c] = static_cast<Eigen::Index>(k);
      within[c] = y - amb;
      p.tangent[c] = static_cast<int>(tan + (y - amb) + 1);
    }
    amb += part.dim;
    tan += part.kind == PartKind::Quaternion ? 3 : part.dim;
  }
  if (part_of[0] == part_of[1] && space.parts[static_cast<std::size_t>(part_of[0])].dim == 3) {
    p.axes = {within[0], within[1]};
  }
  return p;
}

// The reproduced orientation at 12 regular samples (the first and last among them): its
// quaternion (the mean's first S3 part) and rotation matrix R(q), rows as JSON arrays.
json orientation_json(const Trajectory& traj, const Placement& p) {
  const Eigen::Index T = traj.t.size(), n = std::min<Eigen::Index>(12, T);
  json samples = json::array(), t = json::array(), q = json::array(), R = json::array();
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Index at =
        n == 1 ? 0
               : static_cast<Eigen::Index>(
                     std::lround(static_cast<double>(k * (T - 1)) / static_cast<double>(n - 1)));
    const manifold::Quat quat = traj.mean.row(at).segment<4>(p.quaternion).transpose();
    samples.push_back(at);
    t.push_back(traj.t[at]);
    q.push_back(to_json(Eigen::VectorXd(quat)));
    R.push_back(to_json(Eigen::MatrixXd(manifold::rotation_matrix(quat))));
  }
  return {{"offset", p.quaternion}, {"samples", std::move(samples)},
          {"t", std::move(t)},      {"quaternion", std::move(q)},
          {"R", std::move(R)},      {"axes", p.axes}};
}

// The run of `tpgmm simulate` (or the plan of `reproduce --controller lqt`) for the chosen
// situation, from a trajectories file: the entry named like the situation, its planned states
// (lqt.x) and, if there, the executed ones, position blocks only (what is drawn). Every shape is
// checked against the reproduction it is drawn over (same T, D, time samples).
// A riemannian skill's entry (tangent_dim d > 0) is drawn from its poses: lqt.pose [T][D] and
// executed [T][D + (order - 1) d] (the pose first).
json executed_json(const std::string& path, const Chosen& s, Eigen::Index D,
                   Eigen::Index tangent_dim = 0) {
  const std::string where = "plot: --executed '" + path + "'";
  json root;
  try {
    root = json::parse(read_text_file(path));
  } catch (const json::exception& e) {
    throw InvalidInput(where + ": not JSON (" + e.what() + ")");
  }
  if (!root.is_object() || root.value("format", json()) != "tpgmm.trajectories" ||
      !root.contains("trajectories") || !root["trajectories"].is_array()) {
    throw InvalidInput(where + ": not a tpgmm.trajectories file");
  }
  const json* entry = nullptr;
  std::string names;
  for (const auto& e : root["trajectories"]) {
    if (!e.is_object() || !e.contains("name") || !e["name"].is_string()) {
      throw InvalidInput(where + ": an entry without a name");
    }
    if (e["name"] == s.name) entry = &e;
    names += (names.empty() ? "'" : ", '") + e["name"].get<std::string>() + "'";
  }
  if (!entry) {
    throw InvalidInput(where + ": has no entry '" + s.name + "' (the situation drawn; it has " +
                       names + "); choose one with --demo");
  }
  if (!entry->contains("lqt") || !(*entry)["lqt"].is_object()) {
    throw InvalidInput(where + ": entry '" + s.name +
                       "' has no \"lqt\" (write it with tpgmm simulate or reproduce "
                       "--controller lqt)");
  }
  const json& lqt = (*entry)["lqt"];
  const json order_j = lqt.value("order", json());
  const int order = order_j.is_number_integer() ? order_j.get<int>() : 0;
  if (order < 1 || order > 3) throw InvalidInput(where + ": lqt.order must be 1, 2 or 3");
  const json target = lqt.value("target", json("gmr"));
  const bool riemannian = tangent_dim > 0;
  if (riemannian != (lqt.value("geometry", json("euclidean")) == "riemannian")) {
    throw InvalidInput(where + ": entry '" + s.name + "' is a " +
                       (riemannian ? "euclidean" : "riemannian") + " skill's run; the skill is " +
                       (riemannian ? "riemannian" : "euclidean"));
  }
  const Eigen::Index T = s.t.size();
  // Rows [T][width] of finite numbers, returned as their first D entries [T][D] (the position
  // block; on the manifold the pose).
  auto positions = [&](const json& rows, const std::string& field, Eigen::Index nD) {
    if (!rows.is_array() || static_cast<Eigen::Index>(rows.size()) != T) {
      throw InvalidInput(where + ": " + field + " must have " + std::to_string(T) +
                         " rows (the time samples of '" + s.name + "')");
    }
    json out = json::array();
    for (const auto& row : rows) {
      if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != nD) {
        throw InvalidInput(
            where + ": " + field + " rows must have " + std::to_string(nD) + " numbers (" +
            (riemannian
                 ? "the pose's " + std::to_string(D) + (nD > D ? " and its derivatives'" : "")
                 : "order " + std::to_string(order) + " x dim " + std::to_string(D)) +
            ")");
      }
      json p = json::array();
      for (Eigen::Index c = 0; c < nD; ++c) {
        if (!row[static_cast<std::size_t>(c)].is_number() ||
            !std::isfinite(row[static_cast<std::size_t>(c)].get<double>())) {
          throw InvalidInput(where + ": " + field + " holds a value that is not a finite number");
        }
        if (c < D) p.push_back(row[static_cast<std::size_t>(c)]);
      }
      out.push_back(std::move(p));
    }
    return out;
  };
  if (entry->contains("t")) {
    const json& t = (*entry)["t"];
    bool same = t.is_array() && static_cast<Eigen::Index>(t.size()) == T;
    for (Eigen::Index k = 0; same && k < T; ++k) {
      same = t[static_cast<std::size_t>(k)].is_number() &&
             std::abs(t[static_cast<std::size_t>(k)].get<double>() - s.t[k]) <=
                 1e-9 * (1.0 + std::abs(s.t[k]));
    }
    if (!same) {
      throw InvalidInput(where + ": entry '" + s.name +
                         "' has other time samples than the situation drawn");
    }
  }
  json out = {{"file", path},
              {"order", order},
              {"target", target.is_string() ? target : json("gmr")},
              {"planned", riemannian ? positions(lqt.value("pose", json()), "lqt.pose", D)
                                     : positions(lqt.value("x", json()), "lqt.x", order * D)}};
  const Eigen::Index state = riemannian ? D + (order - 1) * tangent_dim : order * D;
  out["executed"] = entry->contains("executed") ? positions((*entry)["executed"], "executed", state)
                                                : json(nullptr);
  return out;
}

template <class M>
json plot_data(const BasicSkill<M>& skill, const std::vector<Demonstration>& demos, const Chosen& s,
               const PlotArgs& a) {
  constexpr bool riemannian = geometry_of<M> == Geometry::Riemannian;
  const M& m = skill.model;
  json local = json::array();
  for (Eigen::Index j = 0; j < m.frames(); ++j) {
    json mu = json::array(), sigma = json::array();
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      mu.push_back(to_json(m.mu(j, i)));
      sigma.push_back(to_json(m.sigma(j, i)));
    }
    local.push_back({{"mu", std::move(mu)}, {"sigma", std::move(sigma)}});
  }
  ReproduceOptions o;
  o.smooth = a.smooth;
  const Trajectory traj = reproduce(m, s.frames, s.t, o);
  json sig = json::array();
  for (const auto S : traj.sigma) sig.push_back(to_json(Eigen::MatrixXd(S)));
  json ds = json::array();
  for (const auto& d : demos) {
    json e = {{"name", d.name}, {"t", to_json(d.t)}, {"frames", to_json(d.frames)}};
    if (d.y.size() > 0) {
      e["y"] = to_json(d.y);
      e["local"] = local_data_json(m, d);
    }
    ds.push_back(std::move(e));
  }
  json space = nullptr, tangent = nullptr, orientation = nullptr;
  if constexpr (riemannian) {
    const Placement p = place_coords(m.space(), a.coords);
    space = m.space().names();
    tangent = p.tangent;
    if (p.quaternion >= 0) orientation = orientation_json(traj, p);
  }
  json out = {
      {"format", "tpgmm.plot"},
      {"version", 1},
      {"geometry", to_string(geometry_of<M>)},
      {"skill", a.skill},
      {"demos_file", a.demos.empty() ? json(nullptr) : json(a.demos)},
      {"figure", a.out},
      {"K", m.components()},
      {"frames", m.frames()},
      {"dim", m.dim()},
      {"coords", a.coords},
      {"space", std::move(space)},
      {"tangent_coords", std::move(tangent)},
      {"priors", to_json(m.priors())},
      {"local", std::move(local)},
      {"situation", {{"name", s.name}, {"source", s.source}, {"frames", to_json(s.frames)}}},
      {"products", products_json(m, s)},
      {"reproduction",
       {{"smooth", a.smooth},
        {"t", to_json(traj.t)},
        {"mean", to_json(traj.mean)},
        {"sigma", std::move(sig)}}},
      {"orientation", std::move(orientation)},
      {"demos", std::move(ds)}};
  Eigen::Index tangent_dim = 0;
  if constexpr (riemannian) tangent_dim = m.space().tangent_dim();
  out["controller"] =
      a.executed.empty() ? json(nullptr) : executed_json(a.executed, s, m.dim(), tangent_dim);
  return out;
}

// A unique temporary file name for the plot data (removed after drawing).
std::string temp_json_path() {
  std::string pattern = (std::filesystem::temp_directory_path() / "tpgmm-plot-XXXXXX").string();
  const int fd = ::mkstemp(pattern.data());
  if (fd < 0) throw std::runtime_error("plot: cannot create a temporary file in /tmp");
  ::close(fd);
  return pattern;
}

int draw(const PlotArgs& a, const std::string& data_path) {
  const std::filesystem::path script = a.script.empty() ? find_resource("experiments/plot_skill.py")
                                                        : std::filesystem::path(a.script);
  if (script.empty() || !std::filesystem::is_regular_file(script)) {
    std::cerr << "plot: the figure script experiments/plot_skill.py was not found "
              << (a.script.empty()
                      ? "in any of " + resource_places_text("experiments/plot_skill.py")
                      : "at " + a.script)
              << "; give it with --plot-script\n";
    return 1;
  }
  if (::access(a.python.c_str(), X_OK) != 0) {
    std::cerr << "plot: " << a.python
              << " not found; install Debian's python3 and python3-matplotlib "
                 "(apt-get install python3-matplotlib)\n";
    return 1;
  }
  const std::string cmd =
      shell_quote(a.python) + " " + shell_quote(script.string()) + " " + shell_quote(data_path);
  std::cout.flush();
  const int status = std::system(cmd.c_str());
  const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  // The script has said in one line which module is missing and what to install.
  if (rc == kScriptMissingModule) return 1;
  if (rc != 0) {
    std::cerr << "plot: the figure script failed (status " << status << "): " << cmd << "\n";
    return 1;
  }
  return 0;
}

template <class M>
int plot_skill(const PlotArgs& a, const BasicSkill<M>& skill) {
  for (const int c : a.coords) {
    if (c < 1 || c > skill.model.dim() || a.coords[0] == a.coords[1]) {
      throw InvalidInput("plot: --coords " + std::to_string(a.coords[0]) + "," +
                         std::to_string(a.coords[1]) +
                         ": expected two different spatial coordinates from 1 to " +
                         std::to_string(skill.model.dim()) + " (the skill's dim)");
    }
  }
  DemosFile file;
  if (!a.demos.empty()) file = read_demos_file(skill, a);
  const Chosen s = pick_situation(skill, file.situations, a);
  const json data = plot_data(skill, file.demos, s, a);

  const std::string data_path = a.json_path.empty() ? temp_json_path() : a.json_path;
  {
    std::ofstream f(data_path);
    if (!f) throw InvalidInput("plot: --json '" + data_path + "': cannot be written");
    f << data.dump() << "\n";
    if (!f.flush()) throw std::runtime_error("plot: writing " + data_path + " failed");
  }
  if (a.no_draw) {
    std::cout << "plot: data -> " << data_path << " (not drawn: --no-draw)\n";
    return 0;
  }
  const int rc = draw(a, data_path);
  if (a.json_path.empty()) std::filesystem::remove(data_path);
  if (rc == 0) {
    std::cout << "plot: " << a.out << " (frames of '" << s.name << "' from " << s.source << ")"
              << (a.json_path.empty() ? "" : "; data -> " + a.json_path) << "\n";
  }
  return rc;
}

int run_plot(const PlotArgs& a) {
  const std::filesystem::path out(a.out);
  const std::string ext = lower_extension(out);
  if (ext != ".png" && ext != ".svg") {
    throw InvalidInput("plot: -o/--output '" + a.out + "': unknown figure format '" + ext +
                       "' (expected .png or .svg)");
  }
  const auto dir = out.parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir)) {
    throw InvalidInput("plot: -o/--output '" + a.out + "': directory '" + dir.string() +
                       "' does not exist");
  }
  if (a.no_draw && a.json_path.empty()) {
    throw InvalidInput("plot: --no-draw needs --json PATH (the data it would draw)");
  }
  const AnySkill any = tpgmm::read_any_skill(a.skill);
  return std::visit([&](const auto& skill) { return plot_skill(a, skill); }, any);
}

}  // namespace

Command add_plot_command(CLI::App& app) {
  auto a = std::make_shared<PlotArgs>();
  auto* plot = app.add_subcommand(
      "plot",
      "Draw a skill: its Gaussians in each frame's coordinates, the product Gaussians and the "
      "reproduction (GMR mean and covariance) for one set of frames, the demonstrations");
  plot->footer(
      "The reproduction uses the frames and time samples of the first demonstration of DEMOS "
      "(or of the skill's first remembered demonstration without DEMOS); --demo NAME chooses "
      "another. Skills with dim > 2 are drawn projected on their first two spatial coordinates "
      "(--coords chooses others). A riemannian skill (either geometry is read) is drawn by its "
      "positions (--coords of its Euclidean parts; the Gaussians' and the GMR covariance's "
      "position blocks as ellipses) with the reproduced orientation as small frames, the "
      "rotation's axes projected on the drawn plane, at 12 regular samples along the path. "
      "The numbers are computed here and written as a tpgmm.plot JSON (docs/FORMATS.md); "
      "experiments/plot_skill.py draws them with Debian's /usr/bin/python3 and "
      "python3-matplotlib.");
  plot->add_option("SKILL", a->skill, "skill file")->required();
  plot->add_option("DEMOS", a->demos,
                   "demonstrations to draw, whose frames and time samples give the reproduction "
                   "(or situations: entries without y, only their frames and times are used)");
  plot->add_option("-o,--output", a->out, "figure to write: FIG.png or FIG.svg")->required();
  plot->add_option("--demo", a->demo,
                   "the demonstration (of DEMOS, else of the skill's memory) whose frames and "
                   "times are reproduced (default: the first)");
  plot->add_option("--smooth", a->smooth,
                   "moving-average window on the reproduced mean (1 = none; the paper uses 2)")
      ->capture_default_str()
      ->check(positive_integer());
  plot->add_option("--coords", a->coords,
                   "the two spatial coordinates drawn, 1-based (e.g. 1,3 for x and z)")
      ->delimiter(',')
      ->expected(2)
      ->capture_default_str();
  plot->add_option("--executed", a->executed,
                   "TRAJ.json from `tpgmm simulate` (or `reproduce --controller lqt`): draw its "
                   "planned and executed paths for the drawn situation over the reproduction");
  plot->add_option("--json", a->json_path,
                   "also keep the numbers drawn (tpgmm.plot JSON) at this path");
  plot->add_flag("--no-draw", a->no_draw, "write the --json data only, do not run the script");
  plot->add_option("--plot-script", a->script,
                   "the figure script (default: experiments/plot_skill.py shipped with tpgmm)");
  plot->add_option("--python", a->python, "the Python interpreter with matplotlib")
      ->capture_default_str();
  return {plot, [a] { return run_plot(*a); }};
}

}  // namespace tpgmm::cli
