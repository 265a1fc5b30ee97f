// The skill format of docs/FORMATS.md ("tpgmm.skill"), Euclidean (version 2, versions 1 and 2
// read) and riemannian (version 3: "geometry", "space", a manifold model). Every reader checks
// types, shapes, finiteness and ranges and names the file and the field in its message.

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "../riemannian/detail.hpp"
#include "json.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/io.hpp"

namespace tpgmm {

using namespace io_detail;

// ---- skills -----------------------------------------------------------------------------------

namespace {

// Uniform time grids are stored as {"t0", "t1", "T"} when this reconstruction gives back every
// sample bit for bit; otherwise as the full list.
double grid_sample(double t0, double t1, Eigen::Index T, Eigen::Index k) {
  return T == 1 ? t0 : t0 + (t1 - t0) * static_cast<double>(k) / static_cast<double>(T - 1);
}

bool is_uniform_grid(const Eigen::VectorXd& t) {
  const Eigen::Index T = t.size();
  if (T < 2) return false;
  for (Eigen::Index k = 0; k < T; ++k) {
    if (grid_sample(t[0], t[T - 1], T, k) != t[k]) return false;
  }
  return true;
}

Eigen::VectorXd time_samples(const json& j, const std::string& where) {
  if (j.is_object()) {
    const double t0 = number(field(j, "t0", where), where + ".t0");
    const double t1 = number(field(j, "t1", where), where + ".t1");
    const std::int64_t T = integer(field(j, "T", where), where + ".T");
    if (T < 1 || T > 100000000)
      fail(where + ".T", "must be between 1 and 1e8 (got " + std::to_string(T) + ")");
    if (T > 1 && !(t1 > t0)) fail(where, "t1 must be larger than t0");
    Eigen::VectorXd t(T);
    for (Eigen::Index k = 0; k < T; ++k) t[k] = grid_sample(t0, t1, T, k);
    return t;
  }
  return vector(j, -1, where);
}

// The model arrays of a skill, Euclidean (Model) or riemannian (ManifoldModel): priors, then mu and
// sigma per frame and component.
template <class M>
json model_to_json(const M& m) {
  json mu = json::array(), sigma = json::array();
  for (Eigen::Index j = 0; j < m.frames(); ++j) {
    json mj = json::array(), sj = json::array();
    for (Eigen::Index i = 0; i < m.components(); ++i) {
      mj.push_back(to_json(m.mu(j, i)));
      sj.push_back(to_json(m.sigma(j, i)));
    }
    mu.push_back(std::move(mj));
    sigma.push_back(std::move(sj));
  }
  return {{"priors", to_json(m.priors())}, {"mu", std::move(mu)}, {"sigma", std::move(sigma)}};
}

json option_to_json(const OptionValue& v) {
  return std::visit([](const auto& x) { return json(x); }, v);
}

// The arrays of a skill's model: priors (K), mu[P][K] of mean_size entries and sigma[P][K] of
// cov_size × cov_size. mean_size -1: the first mean's length, and cov_size the same. Every entry
// is read before a model is allocated, so its size follows from what the input holds, not from
// three array lengths a short file can state.
struct ModelArrays {
  Eigen::VectorXd priors;
  Eigen::Index K = 0, P = 0, mean_size = 0;
  std::vector<Eigen::VectorXd> means;  // frame-major, as Model stores them
  std::vector<Eigen::MatrixXd> covs;
};

ModelArrays parse_model_arrays(const json& j, Eigen::Index mean_size, Eigen::Index cov_size,
                               const std::string& where) {
  ModelArrays a;
  a.priors = vector(field(j, "priors", where), -1, where + ".priors");
  a.K = a.priors.size();
  if (a.K < 1) fail(where + ".priors", "is empty");
  const json& mu = array(field(j, "mu", where), where + ".mu");
  const json& sigma = array(field(j, "sigma", where), where + ".sigma");
  a.P = static_cast<Eigen::Index>(mu.size());
  if (a.P < 1) fail(where + ".mu", "is empty");
  if (static_cast<Eigen::Index>(sigma.size()) != a.P) {
    fail(where + ".sigma",
         "has " + std::to_string(sigma.size()) + " frames, mu has " + std::to_string(a.P));
  }
  if (mean_size < 0) {
    const json& first = array(mu[0], where + ".mu[0]");
    if (first.empty() || !first[0].is_array() || first[0].size() < 2) {
      fail(where + ".mu[0][0]", "expected an array of 1+dim numbers");
    }
    mean_size = cov_size = static_cast<Eigen::Index>(first[0].size());
  }
  a.mean_size = mean_size;
  for (Eigen::Index jf = 0; jf < a.P; ++jf) {
    const std::string mw = where + ".mu[" + std::to_string(jf + 1) + "]";
    const std::string sw = where + ".sigma[" + std::to_string(jf + 1) + "]";
    const json& mj = array(mu[static_cast<std::size_t>(jf)], mw);
    const json& sj = array(sigma[static_cast<std::size_t>(jf)], sw);
    if (static_cast<Eigen::Index>(mj.size()) != a.K)
      fail(mw,
           "has " + std::to_string(mj.size()) + " components, priors has " + std::to_string(a.K));
    if (static_cast<Eigen::Index>(sj.size()) != a.K)
      fail(sw,
           "has " + std::to_string(sj.size()) + " components, priors has " + std::to_string(a.K));
    for (Eigen::Index i = 0; i < a.K; ++i) {
      const auto ii = static_cast<std::size_t>(i);
      a.means.push_back(vector(mj[ii], mean_size, mw + "[" + std::to_string(i + 1) + "]"));
      a.covs.push_back(matrix(sj[ii], cov_size, cov_size, sw + "[" + std::to_string(i + 1) + "]"));
    }
  }
  return a;
}

template <class M>
M fill_model(M m, ModelArrays&& a, const std::string& where) {
  m.priors() = a.priors;
  for (Eigen::Index jf = 0; jf < a.P; ++jf) {
    for (Eigen::Index i = 0; i < a.K; ++i) {
      const auto q = static_cast<std::size_t>(jf * a.K + i);
      m.mu(jf, i) = std::move(a.means[q]);
      m.sigma(jf, i) = std::move(a.covs[q]);
    }
  }
  m.validate(where);
  return m;
}

Model parse_model(const json& j, const std::string& where) {
  ModelArrays a = parse_model_arrays(j, -1, -1, where);
  const Model m(a.K, a.P, a.mean_size - 1);
  return fill_model(m, std::move(a), where);
}

FitReport parse_fit(const json& j, const std::string& where) {
  FitReport r;
  const std::int64_t it = integer(field(j, "iterations", where), where + ".iterations");
  // Stored in an int: a larger count would come back negative and the rewritten file be rejected.
  if (it < 0 || it > std::numeric_limits<int>::max()) {
    fail(where + ".iterations", "must be between 0 and " +
                                    std::to_string(std::numeric_limits<int>::max()) + " (got " +
                                    std::to_string(it) + ")");
  }
  r.iterations = static_cast<int>(it);
  const json& c = field(j, "converged", where);
  if (!c.is_boolean())
    fail(where + ".converged", std::string("expected a boolean, got ") + type_name(c));
  r.converged = c.get<bool>();
  r.loglik = number(field(j, "loglik", where), where + ".loglik");
  const Eigen::VectorXd trace =
      vector(field(j, "loglik_trace", where), -1, where + ".loglik_trace");
  r.loglik_trace.assign(trace.data(), trace.data() + trace.size());
  r.reg = number(field(j, "reg", where), where + ".reg");
  if (r.reg < 0) fail(where + ".reg", "must be >= 0");
  r.stop = r.converged ? StopReason::Converged : StopReason::MaxIterations;
  if (const auto s = j.find("stop"); s != j.end() && s->is_string()) {
    const std::string v = s->get<std::string>();
    if (v == "loglik decreased")
      r.stop = StopReason::LogLikDecreased;
    else if (v == "converged")
      r.stop = StopReason::Converged;
    else if (v == "max iterations")
      r.stop = StopReason::MaxIterations;
    else
      fail(where + ".stop", "unknown value '" + v + "'");
  }
  if (const auto s = j.find("message"); s != j.end() && s->is_string())
    r.message = s->get<std::string>();
  return r;
}

}  // namespace

namespace {

// memory: sample_count, demos (names, times, frames) and the optional stats pieces (version 2;
// riemannian skills: means of 1 + D entries, covariances of 1 + d, the tangent dimension).
Memory parse_memory(const json& root, Eigen::Index D, Eigen::Index P, const std::string& source,
                    Eigen::Index cov_var) {
  Memory memory;
  const std::string mw = source + ": memory";
  const json& mem = field(root, "memory", source);
  memory.sample_count = integer(field(mem, "sample_count", mw), mw + ".sample_count");
  if (memory.sample_count < 1)
    fail(mw + ".sample_count",
         "must be positive (got " + std::to_string(memory.sample_count) + ")");
  const json& md = array(field(mem, "demos", mw), mw + ".demos");
  for (std::size_t m = 0; m < md.size(); ++m) {
    const json& d = md[m];
    const std::string dw = source + ": memory " + demo_where("", d, m).substr(2);
    RememberedDemo r;
    const json& name = field(d, "name", dw);
    if (!name.is_string()) fail(dw + ": name", "expected a string");
    r.name = name.get<std::string>();
    r.t = time_samples(field(d, "t", dw), dw + ": t");
    r.frames = task_parameters(field(d, "frames", dw), D, P, dw);
    memory.demos.push_back(std::move(r));
  }
  // memory.stats (version 2, optional): per-demonstration sufficient statistics.
  if (mem.contains("stats")) {
    const json& st = array(mem["stats"], mw + ".stats");
    const Eigen::Index var = D + 1;
    for (std::size_t k = 0; k < st.size(); ++k) {
      const std::string pw = mw + ".stats[" + std::to_string(k + 1) + "]";
      const json& p = st[k];
      StatPiece piece;
      const json& demo = field(p, "demo", pw);
      if (!demo.is_string()) fail(pw + ": demo", "expected a string");
      piece.demo = demo.get<std::string>();
      const json& count = field(p, "count", pw);
      if (!count.is_number() || !(count.get<double>() > 0.0))
        fail(pw + ": count", "expected a positive number");
      piece.count = count.get<double>();
      const json& mean = array(field(p, "mean", pw), pw + ": mean");
      const json& cov = array(field(p, "cov", pw), pw + ": cov");
      if (static_cast<Eigen::Index>(mean.size()) != P || static_cast<Eigen::Index>(cov.size()) != P)
        fail(pw, "expected mean and cov for each of the " + std::to_string(P) + " frames");
      for (Eigen::Index j = 0; j < P; ++j) {
        const auto jj = static_cast<std::size_t>(j);
        const json& m = array(mean[jj], pw + ": mean");
        const json& c = array(cov[jj], pw + ": cov");
        if (static_cast<Eigen::Index>(m.size()) != var ||
            static_cast<Eigen::Index>(c.size()) != cov_var)
          fail(pw,
               cov_var == var
                   ? "mean and cov must have 1 + dim = " + std::to_string(var) + " entries per row"
                   : "mean must have 1 + dim = " + std::to_string(var) +
                         " entries and cov 1 + tangent dim = " + std::to_string(cov_var) + " rows");
        Eigen::VectorXd mu(var);
        Eigen::MatrixXd sg(cov_var, cov_var);
        for (Eigen::Index a = 0; a < var; ++a) {
          const auto aa = static_cast<std::size_t>(a);
          if (!m[aa].is_number()) fail(pw + ": mean", "expected numbers");
          mu[a] = m[aa].get<double>();
        }
        for (Eigen::Index a = 0; a < cov_var; ++a) {
          const auto aa = static_cast<std::size_t>(a);
          const json& row = array(c[aa], pw + ": cov");
          if (static_cast<Eigen::Index>(row.size()) != cov_var)
            fail(pw + ": cov", "expected a square matrix");
          for (Eigen::Index b = 0; b < cov_var; ++b) {
            const auto bb = static_cast<std::size_t>(b);
            if (!row[bb].is_number()) fail(pw + ": cov", "expected numbers");
            sg(a, b) = row[bb].get<double>();
          }
        }
        if (!mu.allFinite() || !sg.allFinite()) fail(pw, "values must be finite");
        piece.mean.push_back(std::move(mu));
        piece.cov.push_back(std::move(sg));
      }
      memory.stats.push_back(std::move(piece));
    }
  }
  return memory;
}

std::vector<HistoryEntry> parse_history(const json& root, const std::string& source) {
  std::vector<HistoryEntry> history;
  const json& hist = array(field(root, "history", source), source + ": history");
  for (std::size_t h = 0; h < hist.size(); ++h) {
    const std::string hw = source + ": history[" + std::to_string(h + 1) + "]";
    HistoryEntry e;
    const json& op = field(hist[h], "op", hw);
    if (!op.is_string()) fail(hw + ".op", "expected a string");
    e.op = op.get<std::string>();
    if (const auto it = hist[h].find("demos"); it != hist[h].end()) {
      array(*it, hw + ".demos");
      for (const auto& n : *it) {
        if (!n.is_string()) fail(hw + ".demos", "expected strings");
        e.demos.push_back(n.get<std::string>());
      }
    }
    if (const auto it = hist[h].find("options"); it != hist[h].end()) {
      if (!it->is_object()) fail(hw + ".options", "expected an object");
      for (const auto& [k, v] : it->items()) {
        if (v.is_boolean())
          e.options.emplace_back(k, v.get<bool>());
        else if (v.is_number_integer())
          e.options.emplace_back(k, v.get<std::int64_t>());
        else if (v.is_number())
          e.options.emplace_back(k, v.get<double>());
        else if (v.is_string())
          e.options.emplace_back(k, v.get<std::string>());
        else
          e.options.emplace_back(k, v.dump());
      }
    }
    history.push_back(std::move(e));
  }
  return history;
}

// A Euclidean skill from its parsed file, whose header was checked.
Skill euclidean_skill_from_root(const json& root, const std::string& source) {
  Skill s;
  s.model = parse_model(field(root, "model", source), source + ": model");
  s.fit = parse_fit(field(root, "fit", source), source + ": fit");
  s.memory = parse_memory(root, s.model.dim(), s.model.frames(), source, s.model.dim() + 1);
  s.history = parse_history(root, source);
  validate_skill(s, source);
  return s;
}

}  // namespace

Skill parse_skill(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  check_header(root, "tpgmm.skill", kSkillVersion, source);
  if (const auto g = root.find("geometry"); g != root.end() && *g != "euclidean") {
    fail(source, "a riemannian skill (\"geometry\": " + g->dump() +
                     "): tpgmm reproduce, evaluate and add read it (read_riemannian_skill); this "
                     "reads Euclidean skills only");
  }
  return euclidean_skill_from_root(root, source);
}

Skill read_skill(const std::string& path) { return parse_skill(read_text_file(path), path); }

namespace {

json fit_to_json(const FitReport& f) {
  json fit = {{"iterations", f.iterations},     {"converged", f.converged},
              {"stop", to_string(f.stop)},      {"loglik", f.loglik},
              {"loglik_trace", f.loglik_trace}, {"reg", f.reg}};
  if (!f.message.empty()) fit["message"] = f.message;
  return fit;
}

json memory_to_json(const Memory& m) {
  json demos = json::array();
  for (const auto& d : m.demos) {
    json t = is_uniform_grid(d.t)
                 ? json{{"t0", d.t[0]}, {"t1", d.t[d.t.size() - 1]}, {"T", d.t.size()}}
                 : to_json(d.t);
    demos.push_back({{"name", d.name}, {"t", std::move(t)}, {"frames", to_json(d.frames)}});
  }
  json memory = {{"sample_count", m.sample_count}, {"demos", std::move(demos)}};
  if (!m.stats.empty()) {  // version 2
    json stats = json::array();
    for (const auto& p : m.stats) {
      json mean = json::array(), cov = json::array();
      for (const auto& mv : p.mean) mean.push_back(to_json(mv));
      for (const auto& c : p.cov) {
        json rows = json::array();
        for (Eigen::Index a = 0; a < c.rows(); ++a)
          rows.push_back(to_json(Eigen::VectorXd(c.row(a).transpose())));
        cov.push_back(std::move(rows));
      }
      stats.push_back({{"demo", p.demo},
                       {"count", p.count},
                       {"mean", std::move(mean)},
                       {"cov", std::move(cov)}});
    }
    memory["stats"] = std::move(stats);
  }
  return memory;
}

json history_to_json(const std::vector<HistoryEntry>& hist) {
  json history = json::array();
  for (const auto& h : hist) {
    json options = json::object();
    for (const auto& [k, v] : h.options) options[k] = option_to_json(v);
    history.push_back({{"op", h.op}, {"demos", h.demos}, {"options", std::move(options)}});
  }
  return history;
}

}  // namespace

std::string skill_to_json(const Skill& s) {
  validate_skill(s, "skill to write");
  json root = {{"format", "tpgmm.skill"},
               {"version", kEuclideanSkillVersion},
               {"model", model_to_json(s.model)},
               {"fit", fit_to_json(s.fit)},
               {"memory", memory_to_json(s.memory)},
               {"history", history_to_json(s.history)}};
  return root.dump(1) + "\n";
}

void write_skill(const std::string& path, const Skill& skill) {
  write_file_atomic(path, skill_to_json(skill));
}

// ---- riemannian skills (version 3) ------------------------------------------------------------

namespace {

ManifoldModel parse_manifold_model(const json& j, const Space& space, const std::string& where) {
  ModelArrays a = parse_model_arrays(j, space.ambient_dim() + 1, space.tangent_dim() + 1, where);
  if (a.P > 1000) fail(where + ".mu", "must hold at most 1000 frames");
  const ManifoldModel m(space, a.K, a.P);
  return fill_model(m, std::move(a), where);
}

// The geometry a parsed skill file declares (none: Euclidean).
Geometry root_geometry(const json& root, const std::string& source) {
  const auto g = root.find("geometry");
  if (g == root.end()) return Geometry::Euclidean;
  if (!g->is_string()) fail(source + ": geometry", "expected a string");
  try {
    return parse_geometry(g->get<std::string>());
  } catch (const InvalidInput& e) {
    throw InvalidInput(source + ": " + e.what());
  }
}

// A riemannian skill from its parsed file, whose header and geometry were checked.
RiemannianSkill riemannian_skill_from_root(const json& root, const std::string& source) {
  const json& sp = array(field(root, "space", source), source + ": space");
  std::vector<std::string> names;
  for (const auto& n : sp) {
    if (!n.is_string()) fail(source + ": space", "expected strings");
    names.push_back(n.get<std::string>());
  }
  const Space space = parse_space(names, source + ": space");
  RiemannianSkill s;
  s.model = parse_manifold_model(field(root, "model", source), space, source + ": model");
  s.fit = parse_fit(field(root, "fit", source), source + ": fit");
  s.memory = parse_memory(root, s.model.dim(), s.model.frames(), source, s.model.tangent());
  riemannian_detail::check_stat_pieces(s.model, s.memory.stats, source);
  s.history = parse_history(root, source);
  validate_skill(s, source);
  return s;
}

}  // namespace

Geometry skill_geometry(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  check_header(root, "tpgmm.skill", kSkillVersion, source);
  return root_geometry(root, source);
}

RiemannianSkill parse_riemannian_skill(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  check_header(root, "tpgmm.skill", kSkillVersion, source);
  if (root_geometry(root, source) != Geometry::Riemannian)
    fail(source, "not a riemannian skill (no \"geometry\": \"riemannian\")");
  return riemannian_skill_from_root(root, source);
}

RiemannianSkill read_riemannian_skill(const std::string& path) {
  return parse_riemannian_skill(read_text_file(path), path);
}

std::string riemannian_skill_to_json(const RiemannianSkill& s) {
  validate_skill(s, "skill to write");
  riemannian_detail::check_stat_pieces(s.model, s.memory.stats, "skill to write");
  json root = {{"format", "tpgmm.skill"},
               {"version", kRiemannianSkillVersion},
               {"geometry", "riemannian"},
               {"space", s.model.space().names()},
               {"model", model_to_json(s.model)},
               {"fit", fit_to_json(s.fit)},
               {"memory", memory_to_json(s.memory)},
               {"history", history_to_json(s.history)}};
  return root.dump(1) + "\n";
}

void write_riemannian_skill(const std::string& path, const RiemannianSkill& skill) {
  write_file_atomic(path, riemannian_skill_to_json(skill));
}

std::string skill_to_json(const RiemannianSkill& skill) { return riemannian_skill_to_json(skill); }

void write_skill(const std::string& path, const RiemannianSkill& skill) {
  write_riemannian_skill(path, skill);
}

// One parse of the text whatever its geometry (the studio reads every skill it is sent so).
AnySkill parse_any_skill(const std::string& text, const std::string& source) {
  const json root = parse_json(text, source);
  check_header(root, "tpgmm.skill", kSkillVersion, source);
  if (root_geometry(root, source) == Geometry::Riemannian)
    return riemannian_skill_from_root(root, source);
  return euclidean_skill_from_root(root, source);
}

AnySkill read_any_skill(const std::string& path) {
  return parse_any_skill(read_text_file(path), path);
}

Geometry geometry_of_skill(const AnySkill& skill) {
  return std::holds_alternative<Skill>(skill) ? Geometry::Euclidean : Geometry::Riemannian;
}

}  // namespace tpgmm
