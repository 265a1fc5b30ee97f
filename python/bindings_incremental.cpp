// The paper's incremental techniques (§4.1-4.3), the batch re-estimate and eq. 13.

#include <memory>

#include "bindings.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/techniques.hpp"

namespace tpgmm::python {

namespace {

// Relays NLopt progress of a model addition to Python. With the GIL released for the addition,
// it is also the only place where the C++ side can notice Ctrl-C: it checks for signals, calls
// the user's callback, and if either raises, keeps the Python error and stops the optimiser by
// throwing (NLopt's C++ wrapper turns any exception in the objective into a forced stop). The
// caller re-raises the kept error once the addition has returned.
class ProgressBridge {
 public:
  struct Stop : std::exception {
    const char* what() const noexcept override { return "stopped from Python"; }
  };

  explicit ProgressBridge(py::object callback) : callback_(std::move(callback)) {}

  AdditionProgress function() {
    return [this](int evaluations, double best, double seconds) {
      if (error_) throw Stop{};
      py::gil_scoped_acquire gil;
      try {
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        if (!callback_.is_none()) callback_(evaluations, best, seconds);
      } catch (py::error_already_set& e) {
        error_ = std::make_unique<py::error_already_set>(std::move(e));
        throw Stop{};
      }
    };
  }

  /// With the GIL held: raises the kept Python error, if any.
  void rethrow() const {
    if (error_) throw *error_;
  }

 private:
  py::object callback_;
  std::unique_ptr<py::error_already_set> error_;
};

constexpr const char* kEmKeywordsDoc =
    "min_iter, max_iter, tol, init, init_reg, close_last_bin, seed, kmeans_max_iter: the EM's\n"
    "options, as fit()'s. K is always the skill's.";

template <class M>
BasicAddResult<M> add_by_registry(const BasicSkill<M>& skill,
                                  const std::vector<Demonstration>& new_demos,
                                  const std::string& method, std::optional<double> reg,
                                  int min_iter, int max_iter, double tol, const std::string& init,
                                  double init_reg, bool close_last_bin, std::uint64_t seed,
                                  int kmeans_max_iter, py::object progress, py::kwargs options) {
  const Technique& t = find_technique(method);
  AddSettings settings;
  settings.reg = reg;
  settings.em = em_fit_options(skill, reg, min_iter, max_iter, tol, init, init_reg, close_last_bin,
                               seed, kmeans_max_iter);
  for (const auto& [key, value] : options) {
    const std::string name = py::str(key);
    const TechniqueOption* known = nullptr;
    for (const auto& o : t.options)
      if (o.name == name) known = &o;
    if (known == nullptr) {
      std::string list;
      for (const auto& o : t.options) list += (list.empty() ? "" : ", ") + o.name;
      throw InvalidInput(method + ": unknown option '" + name +
                         "' (its options: " + (list.empty() ? std::string("none") : list) + ")");
    }
    if (std::holds_alternative<bool>(known->default_value))
      settings.set(name, value.template cast<bool>());
    else if (std::holds_alternative<std::int64_t>(known->default_value))
      settings.set(name, value.template cast<std::int64_t>());
    else if (std::holds_alternative<double>(known->default_value))
      settings.set(name, value.template cast<double>());
    else
      settings.set(name, value.template cast<std::string>());
  }
  if (!progress.is_none() && !PyCallable_Check(progress.ptr())) {
    throw InvalidInput(method + ": option progress must be callable or None");
  }
  ProgressBridge bridge(std::move(progress));
  settings.progress = bridge.function();
  BasicAddResult<M> result;
  try {
    py::gil_scoped_release nogil;
    result = add(skill, new_demos, method, settings);
  } catch (const ProgressBridge::Stop&) {
    // Stopped from Python: the kept error says why.
  }
  bridge.rethrow();
  return result;
}

}  // namespace

void init_incremental(py::module_& m) {
  py::class_<AddReport>(m, "AddReport", "What an addition (or the batch re-estimate) did.")
      .def_readonly("method", &AddReport::method, "'generative', 'addition', 'direct' or 'batch'")
      .def_readonly("demos_added", &AddReport::demos_added)
      .def_readonly("seconds", &AddReport::seconds, "wall time of the whole addition")
      .def_readonly("em", &AddReport::em,
                    "FitReport of the final EM (model addition: of the new demonstrations' model)")
      .def_readonly("summary", &AddReport::summary, "the technique's one-line account")
      .def_property_readonly(
          "eq13",
          [](const AddReport& r) -> py::object {
            if (!r.eq13) return py::none();
            py::dict d;
            d["optimizer"] = r.eq13->optimizer;
            d["before"] = r.eq13->before;
            d["after"] = r.eq13->after;
            d["evaluations"] = r.eq13->evaluations;
            d["converged"] = r.eq13->converged;
            return d;
          },
          "model addition: dict(optimizer, before, after, evaluations, converged); else None")
      .def_property_readonly(
          "grow",
          [](const AddReport& r) -> py::object {
            if (!r.grow) return py::none();
            py::list rows;
            for (const auto& c : r.grow->candidates) {
              py::dict d;
              d["K"] = c.K;
              d["parameters"] = c.parameters;
              if (c.failed.empty()) {
                d["loglik"] = c.loglik;
                d["bic"] = c.bic;
                d["evaluations"] = c.iterations;
              } else {
                d["failed"] = c.failed;
              }
              rows.append(d);
            }
            py::dict d;
            d["K_before"] = r.grow->K_before;
            d["K_after"] = r.grow->K_after;
            d["samples"] = r.grow->samples;
            d["candidates"] = rows;
            return d;
          },
          "model addition with grow=True: dict(K_before, K_after, samples (N of the BIC: the\n"
          "replayed + new samples), candidates: one dict per K' with K, loglik, parameters, bic,\n"
          "evaluations (of eq. 13), or failed); else None")
      .def_readonly("message", &AddReport::message)
      .def("__repr__", [](const AddReport& r) {
        return "AddReport(method='" + r.method + "', demos_added=" + std::to_string(r.demos_added) +
               ", seconds=" + std::string(py::repr(py::float_(r.seconds))) + ")";
      });

  py::class_<AddResult>(m, "AddResult",
                        "The new skill and the report of an addition; unpacks as (skill, report).")
      .def_readonly("skill", &AddResult::skill, "the new Skill (the input skill is unchanged)")
      .def_readonly("report", &AddResult::report, "the AddReport")
      .def("__iter__",
           [](py::object self) {
             return py::iter(py::make_tuple(self.attr("skill"), self.attr("report")));
           })
      .def("__repr__", [](const AddResult& r) {
        return "AddResult(method='" + r.report.method +
               "', K=" + std::to_string(r.skill.model.components()) +
               ", sample_count=" + std::to_string(r.skill.memory.sample_count) + ")";
      });

  // Every default is the library's (the option structs), so Python and `tpgmm add` agree.
  const FitOptions d;
  const GenerativeOptions gen;
  const ModelAdditionOptions add;

  m.def(
      "add_generative",
      [](const Skill& skill, const std::vector<Demonstration>& new_demos, int smooth,
         std::optional<double> reg, int min_iter, int max_iter, double tol, const std::string& init,
         double init_reg, bool close_last_bin, std::uint64_t seed, int kmeans_max_iter) {
        GenerativeOptions o;
        o.smooth = smooth;
        o.reg = reg;
        o.em = em_fit_options(skill, reg, min_iter, max_iter, tol, init, init_reg, close_last_bin,
                              seed, kmeans_max_iter);
        py::gil_scoped_release nogil;
        return add_generative(skill, new_demos, o);
      },
      py::arg("skill"), py::arg("new_demos"), py::kw_only(), py::arg("smooth") = gen.smooth,
      py::arg("reg") = py::none(), TPGMM_EM_KEYWORDS(d),
      (std::string(
           "§4.1: replays every remembered demonstration from the skill's model with its own\n"
           "frames and time samples (GMR, then a moving average of `smooth` samples), appends\n"
           "new_demos (a list of Demonstration, y T x D each, the skill's D and P; eq. 3),\n"
           "time-based init on the union and tensor EM. Needs the skill's memory.demos.\n"
           "reg: EM regularisation, default the skill's.\n") +
       kEmKeywordsDoc)
          .c_str());

  m.def(
      "add_by_model_addition",
      [](const Skill& skill, const std::vector<Demonstration>& new_demos, double f1, double w0,
         const std::string& optimizer, int max_evaluations, double ftol_rel, double xtol_rel,
         std::optional<double> reg, int min_iter, int max_iter, double tol, const std::string& init,
         double init_reg, bool close_last_bin, std::uint64_t seed, int kmeans_max_iter,
         py::object progress, bool grow) {
        if (!progress.is_none() && !PyCallable_Check(progress.ptr())) {
          throw InvalidInput("model addition: option progress must be callable or None");
        }
        ModelAdditionOptions o;
        o.grow = grow;
        o.f1 = f1;
        o.w0 = w0;
        o.optimizer = optimizer_from_string(optimizer);
        o.max_evaluations = max_evaluations;
        o.ftol_rel = ftol_rel;
        o.xtol_rel = xtol_rel;
        o.reg = reg;
        o.em = em_fit_options(skill, reg, min_iter, max_iter, tol, init, init_reg, close_last_bin,
                              seed, kmeans_max_iter);
        ProgressBridge bridge(std::move(progress));
        o.progress = bridge.function();
        AddResult result;
        try {
          py::gil_scoped_release nogil;
          result = add_by_model_addition(skill, new_demos, o);
        } catch (const ProgressBridge::Stop&) {
          // Stopped outside the optimiser: the kept Python error says why.
        }
        bridge.rethrow();
        return result;
      },
      py::arg("skill"), py::arg("new_demos"), py::kw_only(), py::arg("f1") = add.f1,
      py::arg("w0") = add.w0, py::arg("optimizer") = to_string(add.optimizer),
      py::arg("max_evaluations") = add.max_evaluations, py::arg("ftol_rel") = add.ftol_rel,
      py::arg("xtol_rel") = add.xtol_rel, py::arg("reg") = py::none(), TPGMM_EM_KEYWORDS(d),
      py::arg("progress") = py::none(), py::arg("grow") = add.grow,
      (std::string(
           "§4.2: fits a K-component model on new_demos (a list of Demonstration, y T x D each,\n"
           "the skill's D and P), concatenates it with the skill's model with weights f1 and\n"
           "1 - f1 (eq. 6) and simplifies back to K components by a mixing matrix w\n"
           "((2K) x K, eq. 7-9) that starts at w0 [I; I] (eq. 12) and minimises eq. 13 (the\n"
           "squared error to the old model's reproductions of the remembered demonstrations and\n"
           "to the new demonstrations). Needs the skill's memory.demos.\n"
           "optimizer: 'lbfgs' (exact gradient of eq. 13), 'bobyqa', 'sbplx' or 'neldermead'\n"
           "(the paper's).\n"
           "When max_evaluations runs out the best point is returned (report.converged False).\n"
           "progress: None or a callable(evaluations, best_objective, seconds), called about\n"
           "twice a second after the first second; an exception it raises (or Ctrl-C) stops the\n"
           "optimisation and is re-raised.\n"
           "grow: K may grow: keep K' - K of the new components, K' = K..2K with the lowest\n"
           "BIC on the replayed + new data (report.grow; the history records K_before, K_after).\n"
           "reg: EM regularisation of the new demonstrations' model, default the skill's.\n") +
       kEmKeywordsDoc)
          .c_str());

  m.def(
      "add_by_direct_update",
      [](const Skill& skill, const std::vector<Demonstration>& new_demos, std::optional<double> reg,
         int min_iter, int max_iter, double tol, const std::string& init, double init_reg,
         bool close_last_bin, std::uint64_t seed, int kmeans_max_iter) {
        DirectUpdateOptions o;
        o.reg = reg;
        o.em = em_fit_options(skill, reg, min_iter, max_iter, tol, init, init_reg, close_last_bin,
                              seed, kmeans_max_iter);
        py::gil_scoped_release nogil;
        return add_by_direct_update(skill, new_demos, o);
      },
      py::arg("skill"), py::arg("new_demos"), py::kw_only(), py::arg("reg") = py::none(),
      TPGMM_EM_KEYWORDS(d),
      (std::string(
           "§4.3: E_i = N pi_i from the stored sample count N (eq. 14); time-based init on\n"
           "new_demos (a list of Demonstration, y T x D each, the skill's D and P); then EM on\n"
           "the new data only, merging the old statistics in each M-step (eq. 15-16), until the\n"
           "new data's log-likelihood stops improving. Needs only memory.sample_count; the new\n"
           "skill remembers N + N_new.\n"
           "reg: regularisation, default the skill's.\n") +
       kEmKeywordsDoc)
          .c_str());

  m.def(
      "batch_refit",
      [](const std::vector<Demonstration>& old_demos, const std::vector<Demonstration>& new_demos,
         Eigen::Index K, double reg, const std::string& init, int min_iter, int max_iter,
         double tol, double init_reg, bool close_last_bin, std::uint64_t seed, int kmeans_max_iter,
         const std::string& geometry) -> py::object {
        const Geometry g = parse_geometry(geometry);
        const FitOptions o = fit_options(K, reg, init, min_iter, max_iter, tol, init_reg,
                                         close_last_bin, seed, kmeans_max_iter);
        if (g == Geometry::Riemannian) {
          RiemannianAddResult r;
          {
            py::gil_scoped_release nogil;
            r = batch_refit<ManifoldModel>(old_demos, new_demos, o);
          }
          return py::cast(std::move(r));
        }
        AddResult r;
        {
          py::gil_scoped_release nogil;
          r = batch_refit<Model>(old_demos, new_demos, o);
        }
        return py::cast(std::move(r));
      },
      py::arg("old_demos"), py::arg("new_demos"), py::arg("K"), py::kw_only(),
      py::arg("reg") = d.reg, py::arg("init") = "time", py::arg("min_iter") = d.min_iter,
      py::arg("max_iter") = d.max_iter, py::arg("tol") = d.tol, py::arg("init_reg") = d.init.reg,
      py::arg("close_last_bin") = d.init.close_last_bin, py::arg("seed") = d.init.seed,
      py::arg("kmeans_max_iter") = d.init.kmeans_max_iter, py::arg("geometry") = "euclidean",
      "The batch re-estimate the incremental techniques are judged against: fit() on the old\n"
      "and new trajectories together (lists of Demonstration, y T x D each). It needs the old\n"
      "trajectories, so it is an evaluation reference, not a product path.\n"
      "geometry: 'euclidean' (an AddResult, its skill a Skill) or 'riemannian' (the Riemannian\n"
      "EM of fit(geometry='riemannian') on old + new: a RiemannianAddResult, its skill a\n"
      "RiemannianSkill). The skill's history is the fit's, its op 'batch'.");

  // The registry: every technique by name, with its options, as the tool's --method.
  m.def(
      "techniques",
      [] {
        py::list out;
        for (const auto& t : techniques()) {
          py::list options;
          for (const auto& o : t.options) {
            py::dict d;
            d["name"] = o.name;
            d["help"] = o.help;
            std::visit([&](const auto& v) { d["default"] = v; }, o.default_value);
            if (o.riemannian_default) {
              std::visit([&](const auto& v) { d["riemannian_default"] = v; },
                         *o.riemannian_default);
            }
            if (!o.choices.empty()) d["choices"] = o.choices;
            options.append(d);
          }
          py::dict d;
          d["name"] = t.name;
          d["section"] = t.section;
          d["summary"] = t.summary;
          d["needs"] = std::string(to_string(t.needs));
          d["options"] = options;
          py::list geometries;
          for (const Geometry g : t.geometries()) geometries.append(std::string(to_string(g)));
          d["geometries"] = geometries;
          if (!t.supports(Geometry::Riemannian)) d["no_riemannian"] = t.no_manifold;
          out.append(d);
        }
        return out;
      },
      "Every registered incremental technique (the tool's `tpgmm add --method` choices), in\n"
      "order: a list of dicts with name, section, summary, needs ('demos', 'sample_count' or\n"
      "'stats': what it needs from the skill's memory), options (name, help, default,\n"
      "choices), geometries (those it supports: 'euclidean', 'riemannian') and, when it has no\n"
      "manifold version, no_riemannian (why, in the technique's words).");

  // One binding over both geometries: a Skill or a RiemannianSkill, the technique from the
  // registry (a riemannian skill refuses one without a manifold version, with its reason).
  const char* add_doc =
      "Adds new_demos to the skill (a Skill or a RiemannianSkill) by the registered technique\n"
      "`method` (see techniques(); on a riemannian skill those whose geometries include\n"
      "'riemannian', the others refused with their reason), with its options as keywords\n"
      "(e.g. add(skill, new, 'addition', optimizer='bobyqa')). reg: regularisation, default\n"
      "the skill's. The EM keywords (min_iter ... kmeans_max_iter) are those of fit, for the\n"
      "techniques that run an EM (every one but direct). progress: as add_by_model_addition's.";
  const std::string add_doc_full = std::string(add_doc) + "\n" + kEmKeywordsDoc;
  m.def("add", &add_by_registry<Model>, py::arg("skill"), py::arg("new_demos"), py::arg("method"),
        py::kw_only(), py::arg("reg") = py::none(), TPGMM_EM_KEYWORDS(d),
        py::arg("progress") = py::none(), add_doc_full.c_str());
  m.def("add", &add_by_registry<ManifoldModel>, py::arg("skill"), py::arg("new_demos"),
        py::arg("method"), py::kw_only(), py::arg("reg") = py::none(), TPGMM_EM_KEYWORDS(d),
        py::arg("progress") = py::none());

  const char* eq13_doc =
      "Eq. 13: sum over the targets m (a list of Demonstration, y T x D each) of\n"
      "(1/T_m) sum_k ||y_m(k) - y^s_m(k)||^2, with y^s the model's reproduction for the\n"
      "target's frames and times (no smoothing). model: a Model, or a Skill (its model).";
  m.def(
      "eq13_objective",
      [](const Model& model, const std::vector<Demonstration>& targets) {
        py::gil_scoped_release nogil;
        return eq13_objective(model, targets);
      },
      py::arg("model"), py::arg("targets"), eq13_doc);
  m.def(
      "eq13_objective",
      [](const Skill& skill, const std::vector<Demonstration>& targets) {
        py::gil_scoped_release nogil;
        return eq13_objective(skill.model, targets);
      },
      py::arg("model"), py::arg("targets"));
}

}  // namespace tpgmm::python
