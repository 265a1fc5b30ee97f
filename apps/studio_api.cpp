#include "studio_api.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <nlohmann/json.hpp>
#include <type_traits>
#include <vector>

#include "cli.hpp"
#include "control_args.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/demonstration.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/frame.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/task.hpp"
#include "tpgmm/techniques.hpp"

#ifndef TPGMM_VERSION
#define TPGMM_VERSION "unknown"
#endif

namespace tpgmm::studio {
namespace {

using json = nlohmann::json;

// Thrown by the progress hook of a cancelled addition: becomes 409.
struct Cancelled : std::exception {
  const char* what() const noexcept override { return "addition cancelled"; }
};

// Coordinates of markers and strokes: the workspace is about 2.6 x 1.8; anything beyond this is a
// mistake (and would make the frames' solves meaningless), not a place.
constexpr double kCoordinateLimit = 100.0;
// A start state's positions and derivatives (workspace units per unit of the skill's time): the
// page's are within a few units; far beyond, the controls would overflow.
constexpr double kStateLimit = 1e6;
// Times of a situation: a skill's time runs over a few units (0 ... 1 drawn, 2/T ... 2 the
// sleeve's); far beyond, the time Gaussians' exponents underflow to nothing to condition on.
constexpr double kTimeLimit = 1e6;

// The remembered samples a skill's memory may hold in total: as many as a body of the limit
// could list in full (each time at least "0," = 2 bytes). A compact grid {"t0", "t1", "T"} is a
// few bytes whatever its T, and the reader expands it: 1e8 samples would be 800 MB.
std::size_t memory_samples_max(const Limits& limits) { return limits.body_bytes / 2; }

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

json parse_body(const std::string& body) {
  if (body.empty()) throw InvalidInput("request: the body is empty; a JSON object was expected");
  json j;
  try {
    j = json::parse(body);
  } catch (const json::exception& e) {  // syntax, and numbers beyond double (1e999)
    throw InvalidInput(std::string("request: malformed JSON: ") + e.what());
  }
  if (!j.is_object()) throw InvalidInput("request: the body must be a JSON object");
  return j;
}

const json& field(const json& body, const char* name) {
  const auto it = body.find(name);
  if (it == body.end()) throw InvalidInput(std::string("request: missing field \"") + name + "\"");
  return *it;
}

int integer_field(const json& body, const char* name, int fallback, int lo, int hi) {
  const auto it = body.find(name);
  if (it == body.end() || it->is_null()) return fallback;
  const bool integral =
      it->is_number_integer() || (it->is_number_float() && std::isfinite(it->get<double>()) &&
                                  std::floor(it->get<double>()) == it->get<double>());
  if (!integral || it->get<double>() < lo || it->get<double>() > hi) {
    throw InvalidInput(std::string("request: \"") + name + "\" must be an integer in [" +
                       std::to_string(lo) + ", " + std::to_string(hi) + "], got " + it->dump());
  }
  return static_cast<int>(it->get<double>());
}

double number_field(const json& body, const char* name, double fallback, double lo, double hi) {
  const auto it = body.find(name);
  if (it == body.end() || it->is_null()) return fallback;
  if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() < lo ||
      it->get<double>() > hi) {
    throw InvalidInput(std::string("request: \"") + name + "\" must be a number in [" +
                       cli::fmt(lo) + ", " + cli::fmt(hi) + "], got " + it->dump());
  }
  return it->get<double>();
}

double finite_number(const json& j, const std::string& where) {
  if (!j.is_number() || !std::isfinite(j.get<double>())) {
    throw InvalidInput("request: " + where + " must be a finite number, got " + j.dump());
  }
  return j.get<double>();
}

Eigen::Vector2d point(const json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 2) {
    throw InvalidInput("request: " + where + " must be [x, y], got " + j.dump());
  }
  Eigen::Vector2d p(finite_number(j[0], where + "[1]"), finite_number(j[1], where + "[2]"));
  if (p.cwiseAbs().maxCoeff() > kCoordinateLimit) {
    throw InvalidInput("request: " + where + " lies outside the workspace (|x|, |y| <= " +
                       cli::fmt(kCoordinateLimit) + "), got " + j.dump());
  }
  return p;
}

// The embedded files: the library's readers, naming the field as the source.
Skill skill_field(const json& body) { return parse_skill(field(body, "skill").dump(), "skill"); }

std::vector<Demonstration> demos_field(const json& body) {
  return parse_demonstrations(field(body, "demonstrations").dump(), "demonstrations");
}

// The request's task (docs/STUDIO.md): the sweeping task when it gives none.
Task task_field(const json& body) {
  const auto it = body.find("task");
  if (it == body.end() || it->is_null()) return sweeping_task();
  return parse_task(it->dump(), "request: task");
}

// The markers of `task`, each inside the workspace.
Markers markers_field(const json& body, const Task& task) {
  Markers markers = parse_markers(field(body, "markers").dump(), task, "request: markers");
  for (const auto& [name, m] : markers) {
    if (m.at.cwiseAbs().maxCoeff() > kCoordinateLimit) {
      throw InvalidInput(
          "request: markers." + name +
          ".at lies outside the workspace (|x|, |y| <= " + cli::fmt(kCoordinateLimit) + ")");
    }
  }
  return markers;
}

// The situation's frames for a model of either geometry (Model, ManifoldModel: dim() is D, the
// ambient entries of y, and frames() is P), each track constant or with one frame per time of the
// request's T (as a demonstrations file writes them: {A, b} or {A: [T x D x D], b: [T x D]}).
template <class M>
TaskParameters frames_field(const json& body, const M& model, Eigen::Index T) {
  TaskParameters tracks;
  if (body.contains("markers")) {
    // Markers are the plane's task (2-D points and angles); a riemannian skill's situation is
    // its frames, whatever its dimension.
    if constexpr (std::is_same_v<M, ManifoldModel>) {
      throw InvalidInput(
          "request: markers are the plane's task; a riemannian skill takes \"frames\" (each "
          "{A, b} of its space)");
    }
    const Task task = task_field(body);
    if (model.dim() != 2 || model.frames() != static_cast<Eigen::Index>(task.frames.size())) {
      throw InvalidInput("request: markers are the task's (dim 2, " +
                         std::to_string(task.frames.size()) + " frames); this skill has dim " +
                         std::to_string(model.dim()) + " and " + std::to_string(model.frames()) +
                         " frames: give the task it was taught with, or \"frames\"");
    }
    for (auto& f : task_frames(task, markers_field(body, task), "request: markers"))
      tracks.emplace_back(std::move(f));
    return tracks;
  }
  // A list of frame tracks, read by the library's frames reader (shapes and conditioning checked).
  tracks =
      parse_frames_file(json{{"frames", field(body, "frames")}}.dump(), "request").front().second;
  if (static_cast<Eigen::Index>(tracks.size()) != model.frames()) {
    throw InvalidInput("request: " + std::to_string(tracks.size()) +
                       " frames do not match the skill's " + std::to_string(model.frames()));
  }
  for (std::size_t j = 0; j < tracks.size(); ++j) {
    const std::string where = "request: frames[" + std::to_string(j + 1) + "]";
    const auto n = static_cast<Eigen::Index>(tracks[j].samples.size());
    if (n != 1 && n != T) {
      throw InvalidInput(where + " has " + std::to_string(n) +
                         " frames: give one constant frame {A, b} or one per time (" +
                         std::to_string(T) + ")");
    }
    for (const Frame& f : tracks[j].samples) {
      if (f.b.size() != model.dim()) {
        throw InvalidInput(where + " is of dim " + std::to_string(f.b.size()) +
                           ", not the skill's dim " + std::to_string(model.dim()));
      }
      // The same bound as the markers': an origin (or a linear part, whose Euclidean block scales
      // the skill's local means) far beyond the task's few units is a mistake, and would carry
      // the products and the GMR past what a double holds. A quaternion part's entries (its unit
      // b, its block L(a)) are within 1 when valid, so one bound serves every entry.
      if (std::max(f.b.cwiseAbs().maxCoeff(), f.A.cwiseAbs().maxCoeff()) > kCoordinateLimit) {
        throw InvalidInput(where + " has an entry of A or b beyond " + cli::fmt(kCoordinateLimit) +
                           " (the coordinate limit)");
      }
    }
  }
  return tracks;
}

json vector_json(const Eigen::Ref<const Eigen::VectorXd>& v) {
  return json(std::vector<double>(v.data(), v.data() + v.size()));
}

json matrix_json(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) rows.push_back(vector_json(m.row(r).transpose()));
  return rows;
}

// The K products of the frames' Gaussians (eq. 2) in the global frame, by the model's geometry:
// Euclidean ones with their covariance over y (D x D); on the manifold the mean is a point of it
// (D ambient entries, unit quaternions) and the covariance lives in the tangent space at that
// mean (d x d).
std::vector<Gaussian> global_products(const Model& model, const std::vector<Frame>& frames) {
  return product_of_gaussians(model, frames);
}
std::vector<ManifoldGaussian> global_products(const ManifoldModel& model,
                                              const std::vector<Frame>& frames) {
  return product_riemannian(model, frames);
}
json space_json(const Model&) { return nullptr; }
json space_json(const ManifoldModel& model) { return model.space().names(); }

// The reproduction as /api/reproduce answers it (without "ms"): the GMR at times t for the frame
// tracks, the K product Gaussians (eq. 2) in the global frame (for time-varying frames those of
// the first time), the tracks, and the skill's geometry and space (null for a Euclidean skill),
// for a model of either geometry.
template <class M>
json reproduction_json(const M& model, const TaskParameters& tracks, const Eigen::VectorXd& t,
                       const Trajectory& traj) {
  std::vector<Frame> first;
  for (const auto& track : tracks) first.push_back(track.at(0));
  const auto products = global_products(model, first);
  // Frames within the limits can still be ill-conditioned enough to overflow; an answer carrying
  // a NaN or an infinity would be JSON's null in a 200, so it is refused instead.
  bool finite = traj.mean.allFinite();
  for (const auto& s : traj.sigma) finite = finite && s.allFinite();
  for (const auto& g : products) finite = finite && g.mu.allFinite() && g.sigma.allFinite();
  if (!finite) {
    throw InvalidInput(
        "request: the reproduction for these frames is not finite (a NaN or an overflow): the "
        "frames are too far from the skill's demonstrations");
  }
  const Eigen::Index D = model.dim();
  json sigma = json::array(), prods = json::array();
  for (const auto& s : traj.sigma) sigma.push_back(matrix_json(s));
  for (std::size_t i = 0; i < products.size(); ++i) {
    const auto& g = products[i];
    const Eigen::Index d = g.sigma.rows() - 1;  // after time: D, or the tangent dimension
    prods.push_back({{"prior", model.priors()(static_cast<Eigen::Index>(i))},
                     {"t", g.mu(0)},
                     {"mu", vector_json(g.mu.tail(D))},
                     {"sigma", matrix_json(g.sigma.bottomRightCorner(d, d))}});
  }
  return {{"geometry", to_string(geometry_of<M>)},
          {"space", space_json(model)},
          {"t", vector_json(t)},
          {"mean", matrix_json(traj.mean)},
          {"sigma", sigma},
          {"products", prods},
          {"frames", json::parse(frames_to_json(tracks))}};
}

json option_value_json(const OptionValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

json technique_json(const Technique& t) {
  json options = json::array();
  for (const auto& o : t.options) {
    options.push_back(
        {{"name", o.name},
         {"flag", o.flag},
         {"help", o.help},
         {"default", option_value_json(o.default_value)},
         {"riemannian_default",
          o.riemannian_default ? option_value_json(*o.riemannian_default) : json(nullptr)},
         {"min", o.min},
         {"max", o.max},
         {"choices", o.choices}});
  }
  return {{"name", t.name},
          {"section", t.section},
          {"summary", t.summary},
          {"needs", to_string(t.needs)},
          {"options", options}};
}

json em_report_json(const FitReport& r) {
  return {{"iterations", r.iterations},
          {"converged", r.converged},
          {"stop", to_string(r.stop)},
          {"loglik", r.loglik},
          {"reg", r.reg}};
}

json add_report_json(const AddReport& r) {
  json j = {{"method", r.method},
            {"demos_added", r.demos_added},
            {"seconds", r.seconds},
            {"ms", r.seconds * 1e3},
            {"summary", r.summary},
            {"message", r.message},
            {"em", em_report_json(r.em)},
            {"eq13", nullptr},
            {"grow", nullptr}};
  if (r.grow) {
    json candidates = json::array();
    for (const auto& c : r.grow->candidates) {
      candidates.push_back({{"K", c.K},
                            {"loglik", c.loglik},
                            {"parameters", c.parameters},
                            {"bic", c.bic},
                            {"failed", c.failed}});
    }
    j["grow"] = {{"K_before", r.grow->K_before},
                 {"K_after", r.grow->K_after},
                 {"samples", r.grow->samples},
                 {"candidates", candidates}};
  }
  if (r.eq13) {
    j["eq13"] = {{"optimizer", r.eq13->optimizer},
                 {"before", r.eq13->before},
                 {"after", r.eq13->after},
                 {"evaluations", r.eq13->evaluations},
                 {"converged", r.eq13->converged}};
  }
  return j;
}

// {"skill": <the skill file>, "report": ...}: the skill is spliced in as the writer prints it, so
// the page saves exactly what `tpgmm` would write.
std::string skill_answer(const Skill& skill, const json& report) {
  return "{\"skill\": " + skill_to_json(skill) + ", \"report\": " + report.dump() + "}";
}

// The named options of a technique from the request, checked against the registry's types,
// ranges and choices.
void read_options(const Technique& t, const json& options, AddSettings& settings) {
  if (options.is_null()) return;
  if (!options.is_object()) throw InvalidInput("request: \"options\" must be an object");
  for (const auto& [key, value] : options.items()) {
    const TechniqueOption* o = nullptr;
    for (const auto& c : t.options) {
      if (c.name == key) o = &c;
    }
    if (o == nullptr) {
      std::string names;
      for (const auto& c : t.options) names += (names.empty() ? "" : ", ") + c.name;
      throw InvalidInput("request: technique " + t.name + " has no option \"" + key + "\" (" +
                         (names.empty() ? "it has none" : "its options: " + names) + ")");
    }
    const std::string where = "options." + key;
    if (std::holds_alternative<bool>(o->default_value)) {
      if (!value.is_boolean()) throw InvalidInput("request: " + where + " must be true or false");
      settings.set(key, value.get<bool>());
    } else if (std::holds_alternative<std::string>(o->default_value)) {
      if (!value.is_string()) throw InvalidInput("request: " + where + " must be a string");
      const auto s = value.get<std::string>();
      if (!o->choices.empty() &&
          std::find(o->choices.begin(), o->choices.end(), s) == o->choices.end()) {
        std::string list;
        for (const auto& c : o->choices) list += (list.empty() ? "" : ", ") + c;
        throw InvalidInput("request: " + where + " must be one of " + list + ", got \"" + s + "\"");
      }
      settings.set(key, s);
    } else {
      const double x = finite_number(value, where);
      if (x < o->min || x > o->max) {
        throw InvalidInput("request: " + where + " must lie in [" + cli::fmt(o->min) + ", " +
                           cli::fmt(o->max) + "], got " + value.dump());
      }
      if (std::holds_alternative<std::int64_t>(o->default_value)) {
        if (std::floor(x) != x) throw InvalidInput("request: " + where + " must be an integer");
        settings.set(key, static_cast<std::int64_t>(x));
      } else {
        settings.set(key, x);
      }
    }
  }
}

}  // namespace

Answer error_answer(int status, const std::string& message) {
  // A message may quote the request's own bytes (a JSON parse error's "last read", a Host or
  // Origin header), which need not be UTF-8: replaced by U+FFFD instead of throwing (found by
  // fuzz_studio: an invalid byte in a body made dump() throw out of the handler).
  return {status, json{{"error", message}}.dump(-1, ' ', false, json::error_handler_t::replace)};
}

std::shared_ptr<std::atomic<bool>> Jobs::start(const std::string& job) {
  auto flag = std::make_shared<std::atomic<bool>>(false);
  if (job.empty()) return flag;
  std::lock_guard<std::mutex> lock(mutex_);
  if (running_.count(job) != 0) {
    throw InvalidInput("request: an addition named \"" + job + "\" is already running");
  }
  running_[job] = flag;
  return flag;
}

void Jobs::release(const std::string& job) {
  if (job.empty()) return;
  std::lock_guard<std::mutex> lock(mutex_);
  running_.erase(job);
}

bool Jobs::cancel(const std::string& job) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = running_.find(job);
  if (it == running_.end()) return false;
  it->second->store(true);
  return true;
}

Answer Api::handle(const std::string& route, const std::string& body,
                   const std::function<bool()>& client_gone) {
  try {
    if (route == "info") return info();
    if (route == "demonstration") return demonstration(body);
    if (route == "fit") return fit(body);
    if (route == "reproduce") return reproduce(body);
    if (route == "control") return control(body);
    if (route == "evaluate") return evaluate(body);
    if (route == "add") return add(body, client_gone);
    if (route == "batch") return batch(body);
    if (route == "cancel") return cancel(body);
    return error_answer(404, "no API route /api/" + route);
  } catch (const Cancelled& e) {
    return error_answer(409, e.what());
  } catch (const InvalidInput& e) {
    return error_answer(400, e.what());
  } catch (const NumericalError& e) {
    // The estimation failed on these data and options (e.g. a covariance not positive definite:
    // "increase reg"): the request's to change, not the server's fault (found by fuzz_studio,
    // which answered 500 to a stats addition on a skill whose EM had stopped at a decrease).
    return error_answer(400, e.what());
  } catch (const std::exception& e) {
    return error_answer(500, std::string("internal error: ") + e.what());
  }
}

Answer Api::info() const {
  json list = json::array();
  for (const auto& t : techniques()) list.push_back(technique_json(t));
  const json j = {{"tool", "tpgmm"},
                  {"version", TPGMM_VERSION},
                  {"techniques", list},
                  {"defaults", {{"k", 4}, {"reg", 1e-4}, {"samples", 200}, {"smooth", 1}}},
                  {"limits",
                   {{"body_bytes", limits_.body_bytes},
                    {"k_max", limits_.k_max},
                    {"samples_max", limits_.samples_max},
                    {"memory_samples_max", memory_samples_max(limits_)},
                    {"stroke_points_max", limits_.stroke_points_max}}},
                  {"dir", has_dir_}};
  return {200, j.dump()};
}

Answer Api::demonstration(const std::string& text) const {
  const json body = parse_body(text);
  const json& name = field(body, "name");
  if (!name.is_string() || name.get<std::string>().empty()) {
    throw InvalidInput("request: \"name\" must be a non-empty string");
  }
  const int T = integer_field(body, "samples", 200, 10, limits_.samples_max);
  const json& stroke = field(body, "stroke");
  if (!stroke.is_array())
    throw InvalidInput("request: \"stroke\" must be a list of [time_ms, x, y]");
  if (stroke.size() > static_cast<std::size_t>(limits_.stroke_points_max)) {
    throw InvalidInput("request: the stroke has " + std::to_string(stroke.size()) +
                       " points, more than the limit of " +
                       std::to_string(limits_.stroke_points_max));
  }
  const Task task = task_field(body);
  Markers markers;
  if (body.contains("markers")) {
    markers = markers_field(body, task);
  } else if (body.contains("object") && task.find("object") >= 0) {
    markers["object"].at = point(body["object"], "object");  // the sweeping body of earlier pages
  }
  Eigen::VectorXd times(static_cast<Eigen::Index>(stroke.size()));
  Eigen::MatrixXd xy(times.size(), 2);
  for (std::size_t k = 0; k < stroke.size(); ++k) {
    const std::string where = "stroke point " + std::to_string(k + 1);
    const json& p = stroke[k];
    if (!p.is_array() || p.size() != 3) {
      throw InvalidInput("request: " + where + " must be [time_ms, x, y], got " + p.dump());
    }
    const auto i = static_cast<Eigen::Index>(k);
    times(i) = finite_number(p[0], where + " time");
    xy.row(i) = point(json{p[1], p[2]}, where).transpose();
  }
  // The movement resampled, its frames by the task's kinds (the library's stroke step).
  const Demonstration d =
      demonstration_from_stroke(name.get<std::string>(), times, xy, task, markers, T);
  const json file = json::parse(demonstrations_to_json({d}));
  const json j = {{"demonstration", file["demos"][0]},
                  {"markers", json::parse(markers_to_json(
                                  task, task_markers(task, d.frames, "demonstration")))}};
  return {200, j.dump()};
}

Answer Api::fit(const std::string& text) const {
  const auto t0 = std::chrono::steady_clock::now();
  const json body = parse_body(text);
  const auto demos = demos_field(body);
  FitOptions o;
  o.K = integer_field(body, "k", 4, 1, limits_.k_max);
  o.reg = number_field(body, "reg", 1e-4, 0.0, 1e3);
  const Skill skill = fit_skill(demos, o);
  json report = em_report_json(skill.fit);
  report["ms"] = ms_since(t0);
  return {200, skill_answer(skill, report)};
}

// What /api/reproduce and /api/control share: the skill, the situation (markers or frames) and
// the time grid t = 0 ... 1 of `samples` points with the moving-average window `smooth`.
namespace {

// The skills these routes read, by a key of their content (docs/STUDIO.md, "Live dragging"): a
// body's "skill" is read and checked by the library's reader once, and the answer gives its
// "skill_key"; later bodies may send "skill_key" instead of the skill (about 140 kB with its
// memory, 7 ms to parse and check, against 0.03 ms for the reproduction itself). The server holds
// the last kSkillsHeld skills in memory only: a key it does not hold (a restart, or evicted) is
// answered 410 and the page sends the skill again. The key is the FNV-1a 64-bit hash of the
// skill's JSON text (as nlohmann dumps the parsed field) and the text's length; a "skill" body
// whose key is held is compared in full with the held text before its skill is reused, so only a
// key-only body relies on the hash, and whatever it names was checked when it was first read.
constexpr std::size_t kSkillsHeld = 32;

struct HeldSkill {
  std::string key, text;
  std::shared_ptr<const AnySkill> skill;  // either geometry: the file's "geometry" decides
};

class HeldSkills {
 public:
  std::shared_ptr<const AnySkill> find(const std::string& key, const std::string* text) {
    const std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = held_.begin(); it != held_.end(); ++it) {
      if (it->key != key || (text != nullptr && it->text != *text)) continue;
      std::rotate(held_.begin(), it, it + 1);  // the most recently used first
      return held_.front().skill;
    }
    return nullptr;
  }
  void hold(HeldSkill entry) {
    const std::lock_guard<std::mutex> lock(mutex_);
    held_.insert(held_.begin(), std::move(entry));
    if (held_.size() > kSkillsHeld) held_.pop_back();
  }

 private:
  std::mutex mutex_;
  std::vector<HeldSkill> held_;
};

HeldSkills& held_skills() {
  static HeldSkills held;
  return held;
}

std::string skill_key_of(const std::string& text) {
  unsigned long long h = 14695981039346656037ull;  // FNV-1a 64
  for (const unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  std::string key(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4)
    key[static_cast<std::size_t>(i)] = "0123456789abcdef"[h & 15];
  return key + "-" + std::to_string(text.size());
}

struct SituationRequest {
  std::shared_ptr<const AnySkill> skill;  // null: "skill_key" names a skill not held (410)
  std::string skill_key;
  TaskParameters tracks;  // each constant or one frame per time of t
  Eigen::VectorXd t;
  int smooth = 1;
};

// What a skill costs the server before the library's reader expands it: K (a riemannian
// reproduction is ~16x the Euclidean per component and sample; K over the fit's own k_max is no
// skill the studio made) and the samples its memory remembers. Only what is countable is
// counted: a field of the wrong type is left to the reader, which names it.
void check_skill_size(const json& skill, const Limits& limits) {
  if (!skill.is_object()) return;
  if (const auto m = skill.find("model"); m != skill.end() && m->is_object()) {
    if (const auto p = m->find("priors");
        p != m->end() && p->is_array() && p->size() > static_cast<std::size_t>(limits.k_max)) {
      throw InvalidInput("skill: " + std::to_string(p->size()) +
                         " components, more than the studio's limit of " +
                         std::to_string(limits.k_max) + " (k_max, the fit's own)");
    }
  }
  const auto mem = skill.find("memory");
  if (mem == skill.end() || !mem->is_object()) return;
  const auto demos = mem->find("demos");
  if (demos == mem->end() || !demos->is_array()) return;
  const double cap = static_cast<double>(memory_samples_max(limits));
  double total = 0.0;
  for (const auto& d : *demos) {
    if (!d.is_object()) continue;
    const auto t = d.find("t");
    if (t == d.end()) continue;
    if (t->is_array()) {
      total += static_cast<double>(t->size());
    } else if (t->is_object()) {
      const auto T = t->find("T");
      if (T != t->end() && T->is_number()) total += std::max(0.0, T->get<double>());
    }
    if (total > cap) {
      throw InvalidInput("skill: memory.demos remember more than " +
                         std::to_string(memory_samples_max(limits)) +
                         " samples in total, the studio's limit (body_bytes / 2)");
    }
  }
}

// The skill of a body: "skill" (the skill file's object) or "skill_key" (an earlier answer's).
void read_situation_skill(const json& body, SituationRequest& s, const Limits& limits) {
  const auto key = body.find("skill_key");
  if (key == body.end() || key->is_null()) {
    check_skill_size(field(body, "skill"), limits);
    std::string text = field(body, "skill").dump();
    s.skill_key = skill_key_of(text);
    s.skill = held_skills().find(s.skill_key, &text);
    if (!s.skill) {
      s.skill = std::make_shared<const AnySkill>(parse_any_skill(text, "skill"));
      held_skills().hold({s.skill_key, std::move(text), s.skill});
    }
    return;
  }
  if (body.contains("skill")) {
    throw InvalidInput("request: give \"skill\" or \"skill_key\", not both");
  }
  if (!key->is_string() || key->get<std::string>().empty() || key->get<std::string>().size() > 64) {
    throw InvalidInput(
        "request: \"skill_key\" must be the string an answer's \"skill_key\" gave, got " +
        key->dump().substr(0, 80));
  }
  s.skill_key = key->get<std::string>();
  s.skill = held_skills().find(s.skill_key, nullptr);
}

// The time grid: "t", the situation's own times (a skill's demonstrations need not run over
// 0 ... 1: the sleeve's run over 2/T ... 2), or "samples" uniform times 0 ... 1 (default 200).
Eigen::VectorXd times_field(const json& body, int samples_max) {
  const auto it = body.find("t");
  if (it == body.end() || it->is_null()) {
    return Eigen::VectorXd::LinSpaced(integer_field(body, "samples", 200, 2, samples_max), 0.0,
                                      1.0);
  }
  if (const auto n = body.find("samples"); n != body.end() && !n->is_null()) {
    throw InvalidInput("request: give \"t\" or \"samples\", not both");
  }
  if (!it->is_array() || it->size() < 2 || it->size() > static_cast<std::size_t>(samples_max)) {
    throw InvalidInput(
        "request: \"t\" must be a list of 2 to " + std::to_string(samples_max) + " times, got " +
        (it->is_array() ? std::to_string(it->size()) + " entries" : it->dump().substr(0, 80)));
  }
  Eigen::VectorXd t(static_cast<Eigen::Index>(it->size()));
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    const std::string where = "t[" + std::to_string(k + 1) + "]";
    t(k) = finite_number((*it)[static_cast<std::size_t>(k)], where);
    if (std::abs(t(k)) > kTimeLimit) {
      throw InvalidInput("request: " + where + " is beyond " + cli::fmt(kTimeLimit) + ", got " +
                         cli::fmt(t(k)));
    }
  }
  // The library's own check of a time axis (strictly increasing), trusted inward from here.
  validate_time_axis(t, "request: \"t\"");
  return t;
}

SituationRequest situation_fields(const json& body, const Limits& limits) {
  SituationRequest s;
  read_situation_skill(body, s, limits);
  if (!s.skill) return s;
  s.t = times_field(body, limits.samples_max);
  const auto T = static_cast<int>(s.t.size());
  s.smooth = integer_field(body, "smooth", 1, 1, T);
  s.tracks = std::visit(
      [&](const auto& skill) { return frames_field(body, skill.model, s.t.size()); }, *s.skill);
  return s;
}

// 410: the skill the key named is not held (the server restarted, or it was evicted).
Answer skill_not_held(const SituationRequest& s) {
  return error_answer(410, "request: \"skill_key\" " + s.skill_key +
                               " names no skill this server holds (it restarted, or read " +
                               std::to_string(kSkillsHeld) +
                               " others since): send \"skill\" again");
}

}  // namespace

Answer Api::reproduce(const std::string& text) const {
  const auto t0 = std::chrono::steady_clock::now();
  const SituationRequest s = situation_fields(parse_body(text), limits_);
  if (!s.skill) return skill_not_held(s);
  ReproduceOptions o;
  o.smooth = s.smooth;
  // Either geometry, by the skill's model type: on the manifold the mean's quaternions are unit
  // and sigma lives in the tangent space at the mean (as `tpgmm reproduce` writes them).
  json j = std::visit(
      [&](const auto& skill) {
        return reproduction_json(skill.model, s.tracks, s.t,
                                 tpgmm::reproduce(skill.model, s.tracks, s.t, o));
      },
      *s.skill);
  j["skill_key"] = s.skill_key;
  j["ms"] = ms_since(t0);
  return {200, j.dump()};
}

namespace {

// The "x0" of a control request: `sizes` the counts it may have (the positions or pose first,
// then the whole state), each entry finite and within kStateLimit; `expected` says them.
Eigen::VectorXd start_field(const json& x, Eigen::Index full,
                            const std::vector<Eigen::Index>& sizes, const std::string& expected) {
  const bool ok = x.is_array() && std::find(sizes.begin(), sizes.end(),
                                            static_cast<Eigen::Index>(x.size())) != sizes.end();
  if (!ok) {
    throw InvalidInput("request: \"x0\" must be a list of " + expected + ", got " +
                       (x.is_array() ? std::to_string(x.size()) + " numbers" : x.dump()));
  }
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(full);  // the positions or pose only: derivatives 0
  for (std::size_t i = 0; i < x.size(); ++i) {
    const std::string where = "x0[" + std::to_string(i + 1) + "]";
    x0[static_cast<Eigen::Index>(i)] = finite_number(x[i], where);
    if (std::abs(x0[static_cast<Eigen::Index>(i)]) > kStateLimit) {
      throw InvalidInput("request: " + where + " is beyond " + cli::fmt(kStateLimit) + ", got " +
                         x[i].dump());
    }
  }
  return x0;
}

}  // namespace

Answer Api::control(const std::string& text) const {
  const auto t0 = std::chrono::steady_clock::now();
  const json body = parse_body(text);
  // The plane's Play sends "samples" (a uniform grid 0 ... 1); the viewer sends a situation's own
  // times "t", which the controller needs uniform (its A and B are for one step).
  const SituationRequest s = situation_fields(body, limits_);
  if (!s.skill) return skill_not_held(s);
  const double dt = uniform_time_step(s.t, "request: \"t\"");
  const auto T = static_cast<int>(s.t.size());
  LqtOptions o;
  o.smooth = s.smooth;
  o.order = integer_field(body, "order", 2, 1, 3);
  if (const auto it = body.find("r"); it != body.end() && !it->is_null()) {
    if (!it->is_number() || !std::isfinite(it->get<double>()) || !(it->get<double>() > 0.0)) {
      throw InvalidInput("request: \"r\" (the control cost) must be a finite number > 0, got " +
                         it->dump());
    }
    o.r = it->get<double>();
  }
  if (const auto it = body.find("target"); it != body.end() && !it->is_null()) {
    if (!it->is_string()) {
      throw InvalidInput("request: \"target\" must be \"gmr\" or \"components\"");
    }
    o.target = parse_lqt_target(it->get<std::string>());
  }
  // The plan runs from sample k0 (0-based; the default start is sample 0) in state x0.
  const int k0 = integer_field(body, "k0", 0, 0, T - 2);
  const auto x0_field = body.find("x0");
  const bool x0_given = x0_field != body.end() && !x0_field->is_null();
  if (k0 > 0 && !x0_given)
    throw InvalidInput("request: \"k0\" needs \"x0\", the state at sample k0");
  json j;
  if (const auto* skill = std::get_if<Skill>(s.skill.get())) {
    const Eigen::Index D = skill->model.dim(), N = o.order * D;
    const Eigen::VectorXd x0 =
        x0_given ? start_field(*x0_field, N, {D, N},
                               std::to_string(D) + " (positions) or " + std::to_string(N) +
                                   " (the state, order " + std::to_string(o.order) + " x dim " +
                                   std::to_string(D) + ") numbers")
                 : Eigen::VectorXd();
    Trajectory reproduction;
    const LqtTargets targets = lqt_targets(skill->model, s.tracks, s.t, o, &reproduction);
    const IntegratorChain chain = integrator_chain(D, o.order, dt);
    const Eigen::VectorXd& x1 = x0.size() != 0 ? x0 : targets.start;
    // From sample k0 on: the whole plan's gains K_k, f_k for k >= k0 (targets_from).
    const LqtSolution plan =
        k0 == 0 ? lqt(chain, targets, o.r, x1) : lqt(chain, targets_from(targets, k0), o.r, x1);
    j = reproduction_json(skill->model, s.tracks, s.t, reproduction);
    j["lqt"] = cli::lqt_json(plan, o, chain.dt);
    j["A"] = matrix_json(chain.A);
    j["B"] = matrix_json(chain.B);
  } else {
    // A riemannian skill: the controller on the manifold (control.hpp), its run from sample 1.
    const auto& model = std::get<RiemannianSkill>(*s.skill).model;
    if (k0 > 0) {
      throw InvalidInput(
          "request: \"k0\" (a plan from a later sample) is for euclidean skills; a riemannian "
          "skill's run starts at sample 1 (give its start as \"x0\")");
    }
    const Eigen::Index D = model.dim(), d = model.space().tangent_dim();
    const Eigen::Index full = D + (o.order - 1) * d;
    const Eigen::VectorXd x0 =
        x0_given ? start_field(*x0_field, full, {D, full},
                               std::to_string(D) + " (the pose) or " + std::to_string(full) +
                                   " (the pose and its derivatives) numbers")
                 : Eigen::VectorXd();
    Trajectory reproduction;
    const ManifoldLqtSolution plan = lqt(model, s.tracks, s.t, o, x0, &reproduction);
    const IntegratorChain chain = integrator_chain(d, o.order, dt);
    j = reproduction_json(model, s.tracks, s.t, reproduction);
    j["lqt"] = cli::lqt_json(plan, o, chain.dt);
    j["A"] = matrix_json(chain.A);
    j["B"] = matrix_json(chain.B);
  }
  j["k0"] = k0;
  j["skill_key"] = s.skill_key;
  j["ms"] = ms_since(t0);
  return {200, j.dump()};
}

Answer Api::evaluate(const std::string& text) const {
  const json body = parse_body(text);
  const Skill skill = skill_field(body);
  const auto demos = demos_field(body);
  cli::check_compatible(skill, demos, "skill", "demonstrations");
  const int smooth = integer_field(body, "smooth", 1, 1, limits_.samples_max);
  const auto errors = tpgmm::evaluate(skill.model, demos, smooth);
  json list = json::array();
  double sum = 0.0;
  for (const auto& e : errors) {
    list.push_back({{"name", e.name}, {"error", e.error}});
    sum += e.error;
  }
  return {200, json{{"errors", list}, {"mean", sum / static_cast<double>(errors.size())}}.dump()};
}

Answer Api::add(const std::string& text, const std::function<bool()>& client_gone) {
  const json body = parse_body(text);
  const Skill skill = skill_field(body);
  const auto demos = demos_field(body);
  cli::check_compatible(skill, demos, "skill", "demonstrations");
  const json& method = field(body, "method");
  if (!method.is_string()) throw InvalidInput("request: \"method\" must be a string");
  const Technique& technique = find_technique(method.get<std::string>());
  AddSettings settings;
  read_options(technique, body.value("options", json()), settings);
  std::string job;
  if (body.contains("job")) {
    if (!body["job"].is_string() || body["job"].get<std::string>().size() > 64) {
      throw InvalidInput("request: \"job\" must be a string of at most 64 characters");
    }
    job = body["job"].get<std::string>();
  }
  const auto cancelled = jobs_.start(job);
  // Long optimisations call the hook; a cancelled job throws from inside the optimiser, which
  // abandons the addition (the skill the page holds is unchanged).
  settings.progress = [cancelled, client_gone](int, double, double) {
    if (cancelled->load() || (client_gone && client_gone())) throw Cancelled();
  };
  AddResult r;
  try {
    r = technique.run(skill, demos, settings);
  } catch (...) {
    jobs_.release(job);
    throw;
  }
  jobs_.release(job);
  return {200, skill_answer(r.skill, add_report_json(r.report))};
}

Answer Api::batch(const std::string& text) const {
  const auto t0 = std::chrono::steady_clock::now();
  const json body = parse_body(text);
  const Skill skill = skill_field(body);
  const auto demos = demos_field(body);
  cli::check_compatible(skill, demos, "skill", "demonstrations");
  FitOptions o;
  o.K = static_cast<int>(skill.model.components());
  if (skill.fit.reg > 0.0) o.reg = skill.fit.reg;
  const Skill refit = fit_skill(demos, o);
  json report = {{"method", "batch"},
                 {"demos", demos.size()},
                 {"em", em_report_json(refit.fit)},
                 {"ms", ms_since(t0)}};
  return {200, skill_answer(refit, report)};
}

Answer Api::cancel(const std::string& text) {
  const json body = parse_body(text);
  const json& job = field(body, "job");
  if (!job.is_string()) throw InvalidInput("request: \"job\" must be a string");
  return {200, json{{"cancelled", jobs_.cancel(job.get<std::string>())}}.dump()};
}

}  // namespace tpgmm::studio
