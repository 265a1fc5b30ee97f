// The Riemannian TP-GMM (issue 12, tpgmm/riemannian.hpp): Demonstration.space, ManifoldModel,
// RiemannianSkill, PoseError, and the overloads of reproduce / evaluate / the incremental
// techniques / mean_log_likelihood / save_skill / skill_to_json that take a riemannian skill.
// tpgmm.fit(..., geometry="riemannian") (bindings_core.cpp) and load_skill / skill_from_json
// (bindings_io.cpp) return a RiemannianSkill by geometry. Everything is computed by the library,
// as `tpgmm fit/reproduce/evaluate/add` do for a riemannian skill (apps/cmd_*.cpp).

#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <optional>

#include "bindings.hpp"
#include "tpgmm/error.hpp"
#include "tpgmm/evaluate.hpp"
#include "tpgmm/incremental.hpp"
#include "tpgmm/io.hpp"
#include "tpgmm/manifold.hpp"
#include "tpgmm/riemannian.hpp"
#include "tpgmm/skill.hpp"
#include "tpgmm/techniques.hpp"

namespace tpgmm::python {

namespace {

Space space_from_names(const std::vector<std::string>& names, const std::string& where) {
  if (names.empty()) return Space{};
  return parse_space(names, where);
}

py::array_t<double> manifold_mu(const ManifoldModel& m) {
  const Eigen::Index P = m.frames(), K = m.components(), V = m.ambient();
  py::array_t<double> out({P, K, V});
  auto o = out.mutable_unchecked<3>();
  for (Eigen::Index j = 0; j < P; ++j)
    for (Eigen::Index i = 0; i < K; ++i)
      for (Eigen::Index r = 0; r < V; ++r) o(j, i, r) = m.mu(j, i)[r];
  return out;
}

py::array_t<double> manifold_sigma(const ManifoldModel& m) {
  const Eigen::Index P = m.frames(), K = m.components(), V = m.tangent();
  py::array_t<double> out({P, K, V, V});
  auto o = out.mutable_unchecked<4>();
  for (Eigen::Index j = 0; j < P; ++j)
    for (Eigen::Index i = 0; i < K; ++i)
      for (Eigen::Index r = 0; r < V; ++r)
        for (Eigen::Index c = 0; c < V; ++c) o(j, i, r, c) = m.sigma(j, i)(r, c);
  return out;
}

// The demonstrations must have the model's D and P (as `tpgmm evaluate` checks for a riemannian
// skill) before the library reproduces or scores them.
void check_matches(const ManifoldModel& model, const std::vector<Demonstration>& demos,
                   const std::string& where) {
  if (demos.empty()) throw InvalidInput(where + ": the list of demonstrations is empty");
  for (const auto& d : demos) {
    if (d.dim() != model.dim() || d.frame_count() != model.frames()) {
      throw InvalidInput(where + ": demo '" + d.name + "' has dim " + std::to_string(d.dim()) +
                         " and " + std::to_string(d.frame_count()) +
                         " frames; the model's dim is " + std::to_string(model.dim()) + " and " +
                         std::to_string(model.frames()) + " frames");
    }
  }
}

// sigma d x d, in the tangent space at the mean.
py::tuple reproduce_manifold(const ManifoldModel& model, const py::object& frames,
                             const py::object& t, int smooth, bool covariance) {
  return reproduce_call(
      frames, t, smooth, covariance, model.tangent() - 1,
      [&model](const TaskParameters& tp, const Eigen::VectorXd& tv, const ReproduceOptions& o) {
        return reproduce_riemannian(model, tp, tv, o);
      });
}

std::vector<DemoError> evaluate_manifold(const ManifoldModel& model,
                                         const std::vector<Demonstration>& demos, int smooth) {
  check_matches(model, demos, "evaluate");
  std::vector<PoseError> pose;
  {
    py::gil_scoped_release nogil;
    pose = evaluate_riemannian(model, demos, smooth);
  }
  std::vector<DemoError> out;
  out.reserve(pose.size());
  for (const auto& e : pose) out.push_back(DemoError{e.name, e.full});
  return out;
}

std::vector<PoseError> evaluate_pose_manifold(const ManifoldModel& model,
                                              const std::vector<Demonstration>& demos, int smooth) {
  check_matches(model, demos, "evaluate_pose");
  py::gil_scoped_release nogil;
  return evaluate_riemannian(model, demos, smooth);
}

std::vector<PoseError> evaluate_pose_euclidean(const Model& model,
                                               const std::vector<Demonstration>& demos,
                                               int smooth) {
  if (demos.empty()) throw InvalidInput("evaluate_pose: the list of demonstrations is empty");
  for (const auto& d : demos) validate_demonstration(d, model.dim(), model.frames());
  py::gil_scoped_release nogil;
  return evaluate_pose(model, demos, smooth);
}

// The mean log-likelihood per sample on the manifold: the riemannian EM's own E-step (the
// quantity its FitReport.loglik reports for the data it was fitted on).
double log_likelihood_manifold(const ManifoldModel& model,
                               const std::vector<Demonstration>& demos) {
  check_matches(model, demos, "mean_log_likelihood");
  py::gil_scoped_release nogil;
  return mean_log_likelihood_riemannian(model, demos);
}

std::string skill_repr(const RiemannianSkill& s) {
  std::string space;
  for (const auto& n : s.model.space().names()) space += (space.empty() ? "'" : ", '") + n + "'";
  return "RiemannianSkill(K=" + std::to_string(s.model.components()) +
         ", P=" + std::to_string(s.model.frames()) + ", space=[" + space +
         "], sample_count=" + std::to_string(s.memory.sample_count) +
         ", memory_demos=" + std::to_string(s.memory.demos.size()) + ")";
}

// Exp_{m_k}(v_k) (exp) or Log_{m_k}(x_k) (log) for every row k, part by part (the library's
// StateSpace, time left out): means and points T x D, tangent vectors T x d.
Eigen::MatrixXd map_rows(const std::vector<std::string>& names, const py::object& means,
                         const py::object& other, bool exp) {
  const Space space = space_from_names(names, "space");
  const manifold::StateSpace ss(space);
  const Eigen::MatrixXd m = to_matrix(means, "mean");
  const Eigen::MatrixXd x = to_matrix(other, exp ? "tangent" : "y");
  const Eigen::Index D = space.ambient_dim(), d = space.tangent_dim();
  if (m.cols() != D || x.rows() != m.rows() || x.cols() != (exp ? d : D)) {
    throw InvalidInput(std::string(exp ? "exp_map" : "log_map") + ": mean must be T x " +
                       std::to_string(D) + " and " + (exp ? "tangent T x " : "y T x ") +
                       std::to_string(exp ? d : D) + " for space of D = " + std::to_string(D) +
                       ", d = " + std::to_string(d) + "; got " + std::to_string(m.rows()) + " x " +
                       std::to_string(m.cols()) + " and " + std::to_string(x.rows()) + " x " +
                       std::to_string(x.cols()));
  }
  check_unit_quaternions(space, m, "mean");
  if (!exp) check_unit_quaternions(space, x, "y");
  if (!x.allFinite()) throw InvalidInput(std::string(exp ? "tangent" : "y") + ": not finite");
  Eigen::MatrixXd out(m.rows(), exp ? D : d);
  Eigen::VectorXd a(1 + D), b(1 + (exp ? d : D)), r(1 + (exp ? D : d));
  for (Eigen::Index k = 0; k < m.rows(); ++k) {
    a << 0.0, m.row(k).transpose();
    b << 0.0, x.row(k).transpose();
    if (exp) {
      ss.exp(a, b, r);
    } else {
      ss.log(a, b, r);
    }
    out.row(k) = r.tail(r.size() - 1).transpose();
  }
  return out;
}

}  // namespace

void init_riemannian(py::module_& m) {
  // ---- Demonstration.space and Skill.geometry on the classes of bindings_core.cpp -------------
  auto demo = py::reinterpret_borrow<py::class_<Demonstration>>(m.attr("Demonstration"));
  demo.def_property(
      "space", [](const Demonstration& d) { return d.space.names(); },
      [](Demonstration& d, const std::vector<std::string>& names) {
        const std::string where = "demo '" + d.name + "': space";
        Demonstration checked = d;
        checked.space = space_from_names(names, where);
        validate_demonstration(checked, d.dim(), d.frame_count());
        d.space = std::move(checked.space);
      },
      "How y is made of parts, e.g. ['R3', 'S3'] (a position and a unit quaternion [qx qy qz\n"
      "qw], D = 7 entries); [] = undeclared (all of y Euclidean). Setting it checks the names\n"
      "('R<n>' or 'S3'), that they add up to D and that every quaternion has unit norm\n"
      "(InvalidInput otherwise). fit(geometry='riemannian') reads it.");
  auto skill_cls = py::reinterpret_borrow<py::class_<Skill>>(m.attr("Skill"));
  skill_cls.def_property_readonly(
      "geometry", [](const Skill&) { return std::string("euclidean"); },
      "'euclidean' (a RiemannianSkill says 'riemannian')");

  // ---- ManifoldModel ---------------------------------------------------------------------------
  py::class_<ManifoldModel>(
      m, "ManifoldModel",
      "A Riemannian TP-GMM: K components, P frames, states [t; y] on R x (the space's parts).\n\n"
      "priors (K); mu (P x K x (1+D)), the mean of component i in frame j at [j, i] on the\n"
      "manifold (time first, quaternion parts of unit norm); sigma (P x K x (1+d) x (1+d)), its\n"
      "covariance in the tangent space at that mean (d = D with 3 instead of 4 per S3 part).\n"
      "Made by fit(geometry='riemannian'); read-only.")
      .def_property_readonly(
          "space", [](const ManifoldModel& mo) { return mo.space().names(); },
          "the parts of y, e.g. ['R3', 'S3']")
      .def_property_readonly("K", &ManifoldModel::components, "number of components K")
      .def_property_readonly("P", &ManifoldModel::frames, "number of frames P")
      .def_property_readonly("D", &ManifoldModel::dim, "entries of y D (without time)")
      .def_property_readonly(
          "d", [](const ManifoldModel& mo) { return mo.tangent() - 1; },
          "dimension d of y's tangent space (3 per S3 part)")
      .def_property_readonly(
          "priors", [](const ManifoldModel& mo) -> const Eigen::VectorXd& { return mo.priors(); },
          py::return_value_policy::reference_internal, "priors (K), a read-only view")
      .def_property_readonly("mu", &manifold_mu, "means, a new array P x K x (1+D)")
      .def_property_readonly("sigma", &manifold_sigma,
                             "tangent covariances, a new array P x K x (1+d) x (1+d)")
      .def("__repr__", [](const ManifoldModel& mo) {
        return "ManifoldModel(K=" + std::to_string(mo.components()) +
               ", P=" + std::to_string(mo.frames()) + ", D=" + std::to_string(mo.dim()) +
               ", d=" + std::to_string(mo.tangent() - 1) + ")";
      });

  py::class_<RiemannianSkill>(
      m, "RiemannianSkill",
      "A riemannian skill (skill file version 3, \"geometry\": \"riemannian\"): the\n"
      "ManifoldModel, the fit report, the memory of the demonstrations (names, times, frames,\n"
      "sample count) and the history. Made by fit(geometry='riemannian'), load_skill() and\n"
      "add_generative / add_by_direct_update; read-only.")
      .def_readonly("model", &RiemannianSkill::model, "the ManifoldModel")
      .def_readonly("fit", &RiemannianSkill::fit, "the FitReport of the last estimation")
      .def_readonly("memory", &RiemannianSkill::memory, "the Memory")
      .def_readonly("history", &RiemannianSkill::history, "list of HistoryEntry (a copy)")
      .def_property_readonly(
          "geometry", [](const RiemannianSkill&) { return std::string("riemannian"); },
          "'riemannian'")
      .def("__repr__", &skill_repr);

  py::class_<RiemannianAddResult>(
      m, "RiemannianAddResult",
      "The new RiemannianSkill of an addition on the manifold and its AddReport; unpacks as\n"
      "(skill, report).")
      .def_readonly("skill", &RiemannianAddResult::skill,
                    "the new RiemannianSkill (the input skill is unchanged)")
      .def_readonly("report", &RiemannianAddResult::report, "the AddReport")
      .def("__iter__",
           [](py::object self) {
             return py::iter(py::make_tuple(self.attr("skill"), self.attr("report")));
           })
      .def("__repr__", [](const RiemannianAddResult& r) {
        return "RiemannianAddResult(K=" + std::to_string(r.skill.model.components()) +
               ", sample_count=" + std::to_string(r.skill.memory.sample_count) + ")";
      });

  py::class_<PoseError>(
      m, "PoseError",
      "The errors of a pose reproduction against a demonstration (evaluate_pose): eq. 17\n"
      "over all of y and over its Euclidean parts, the geodesic angle of the orientations.")
      .def_readonly("name", &PoseError::name)
      .def_readonly("full", &PoseError::full,
                    "eq. 17 over all of y (quaternions as four numbers): evaluate()'s error")
      .def_readonly("position", &PoseError::position, "eq. 17 over the Euclidean parts")
      .def_readonly("angle_mean_deg", &PoseError::angle_mean_deg,
                    "mean geodesic angle between reproduced and demonstrated rotations, degrees")
      .def_readonly("angle_max_deg", &PoseError::angle_max_deg, "its maximum, degrees")
      .def_readonly("norm_deviation", &PoseError::norm_deviation,
                    "largest | |q| - 1 | of the reproduced quaternions")
      .def_property_readonly(
          "angle_deg",
          [](const PoseError& e) {
            return Eigen::Map<const Eigen::VectorXd>(e.angle_deg.data(),
                                                     static_cast<Eigen::Index>(e.angle_deg.size()))
                .eval();
          },
          "array (T): the angle per sample (the first quaternion part), degrees")
      .def("__repr__", [](const PoseError& e) {
        return "PoseError('" + e.name + "', full=" + std::string(py::repr(py::float_(e.full))) +
               ", angle_mean_deg=" + std::string(py::repr(py::float_(e.angle_mean_deg))) + ")";
      });

  // ---- the manifold's maps
  // ------------------------------------------------------------------------
  m.def(
      "exp_map",
      [](const std::vector<std::string>& space, const py::object& mean, const py::object& tangent) {
        return map_rows(space, mean, tangent, true);
      },
      py::arg("space"), py::arg("mean"), py::arg("tangent"),
      "Exp_{mean_k}(tangent_k) for every row k, part by part: R<n> parts mean + v, S3 parts\n"
      "exp(v) * mean (quaternions [qx qy qz qw]). mean T x D (unit quaternions), tangent T x d\n"
      "(3 per S3 part); space as Demonstration.space, e.g. ['R3', 'S3']. Returns T x D.");
  m.def(
      "log_map",
      [](const std::vector<std::string>& space, const py::object& mean, const py::object& y) {
        return map_rows(space, mean, y, false);
      },
      py::arg("space"), py::arg("mean"), py::arg("y"),
      "Log_{mean_k}(y_k) for every row k (the inverse of exp_map within a quarter turn):\n"
      "T x d tangent vectors at the means.");

  // ---- reproduce / evaluate / mean_log_likelihood ----------------------------------------------
  m.def("reproduce", &reproduce_manifold, py::arg("model"), py::arg("frames"), py::arg("t"),
        py::arg("smooth") = 1, py::arg("covariance") = true,
        "A ManifoldModel or RiemannianSkill: the product of the frames' Gaussians and GMR on\n"
        "the manifold (tpgmm reproduce on a riemannian skill). Returns mean (T x D, quaternion\n"
        "parts of unit norm) and sigma (T x d x d, in the tangent space at the mean), or None\n"
        "for sigma when covariance=False.");
  m.def(
      "reproduce",
      [](const RiemannianSkill& s, const py::object& frames, const py::object& t, int smooth,
         bool covariance) { return reproduce_manifold(s.model, frames, t, smooth, covariance); },
      py::arg("model"), py::arg("frames"), py::arg("t"), py::arg("smooth") = 1,
      py::arg("covariance") = true);

  m.def("evaluate", &evaluate_manifold, py::arg("model"), py::arg("demos"), py::arg("smooth") = 1,
        "A ManifoldModel or RiemannianSkill: DemoError(name, eq. 17 over all of y) per\n"
        "demonstration, reproduced on the manifold (the error column of `tpgmm evaluate`).");
  m.def(
      "evaluate",
      [](const RiemannianSkill& s, const std::vector<Demonstration>& demos, int smooth) {
        return evaluate_manifold(s.model, demos, smooth);
      },
      py::arg("model"), py::arg("demos"), py::arg("smooth") = 1);

  const char* pose_doc =
      "The pose errors per demonstration (a list of PoseError), as `tpgmm evaluate` reports\n"
      "them when y has a quaternion part: each of `demos` (y T x D, the skill's D and P) is\n"
      "reproduced with its own frames and times (moving average `smooth`) and compared: eq. 17\n"
      "over all of y (full) and over the positions, the geodesic angle between the rotations\n"
      "(after normalising a Euclidean reproduction) and the largest | |q| - 1 |. skill: a Skill\n"
      "or Model (measured in the demonstrations' declared space) or a RiemannianSkill or\n"
      "ManifoldModel (reproduced on the manifold).";
  m.def("evaluate_pose", &evaluate_pose_euclidean, py::arg("skill"), py::arg("demos"),
        py::arg("smooth") = 1, pose_doc);
  m.def(
      "evaluate_pose",
      [](const Skill& s, const std::vector<Demonstration>& demos, int smooth) {
        return evaluate_pose_euclidean(s.model, demos, smooth);
      },
      py::arg("skill"), py::arg("demos"), py::arg("smooth") = 1);
  m.def("evaluate_pose", &evaluate_pose_manifold, py::arg("skill"), py::arg("demos"),
        py::arg("smooth") = 1);
  m.def(
      "evaluate_pose",
      [](const RiemannianSkill& s, const std::vector<Demonstration>& demos, int smooth) {
        return evaluate_pose_manifold(s.model, demos, smooth);
      },
      py::arg("skill"), py::arg("demos"), py::arg("smooth") = 1);

  m.def("mean_log_likelihood", &log_likelihood_manifold, py::arg("model"), py::arg("demos"),
        "A ManifoldModel or RiemannianSkill: (1/N) sum_n log sum_i pi_i prod_j\n"
        "N(Log_mu[j, i](X_j[n]) | 0, sigma[j, i]) over the N samples (y T x D each), the\n"
        "quantity the riemannian EM reports.");
  m.def(
      "mean_log_likelihood",
      [](const RiemannianSkill& s, const std::vector<Demonstration>& demos) {
        return log_likelihood_manifold(s.model, demos);
      },
      py::arg("model"), py::arg("demos"));

  // ---- the incremental techniques on the manifold ----------------------------------------------
  const FitOptions d;
  const GenerativeOptions gen;
  m.def(
      "add_generative",
      [](const RiemannianSkill& skill, const std::vector<Demonstration>& new_demos, int smooth,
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
      "A RiemannianSkill: replays every remembered demonstration's mean on the manifold\n"
      "(smoothing `smooth`), appends new_demos (y T x D each, the skill's space and P) and\n"
      "refits on the manifold (`tpgmm add --method generative` on a riemannian skill).\n"
      "Returns a RiemannianAddResult.");
  m.def(
      "add_by_direct_update",
      [](const RiemannianSkill& skill, const std::vector<Demonstration>& new_demos,
         std::optional<double> reg, int min_iter, int max_iter, double tol, const std::string& init,
         double init_reg, bool close_last_bin, std::uint64_t seed, int kmeans_max_iter) {
        DirectUpdateOptions o;
        o.reg = reg;
        o.em = em_fit_options(skill, reg, min_iter, max_iter, tol, init, init_reg, close_last_bin,
                              seed, kmeans_max_iter);
        py::gil_scoped_release nogil;
        return add_by_direct_update(skill, new_demos, o);
      },
      py::arg("skill"), py::arg("new_demos"), py::kw_only(), py::arg("reg") = py::none(),
      TPGMM_EM_KEYWORDS(d),
      "A RiemannianSkill: eq. 14-16 with the statistics in the tangent space at each\n"
      "component's mean (EM on new_demos, y T x D each, the old component weighted by\n"
      "E_i = N pi_i; `tpgmm add --method direct` on a riemannian skill). Returns a\n"
      "RiemannianAddResult.");
  const ModelAdditionOptions addition;  // the defaults (optimizer and ftol_rel: the registry's)
  m.def(
      "add_by_model_addition",
      [](const RiemannianSkill& skill, const std::vector<Demonstration>& new_demos, double f1,
         double w0, const std::optional<std::string>& optimizer, std::int64_t max_evaluations,
         const std::optional<double>& ftol_rel, double xtol_rel, std::optional<double> reg,
         int min_iter, int max_iter, double tol, const std::string& init, double init_reg,
         bool close_last_bin, std::uint64_t seed, int kmeans_max_iter, const py::object& progress,
         bool grow) {
        if (!progress.is_none())
          throw InvalidInput(
              "model addition on a riemannian skill: progress is taken by "
              "tpgmm.add(skill, new, 'addition', progress=...)");
        AddSettings s;
        s.reg = reg;
        s.em = em_fit_options(skill, reg, min_iter, max_iter, tol, init, init_reg, close_last_bin,
                              seed, kmeans_max_iter);
        s.set("f1", f1).set("w0", w0).set("max_evaluations", max_evaluations);
        s.set("xtol_rel", xtol_rel).set("grow", grow);
        // Not given: the registry's defaults on the manifold (lbfgs, ftol_rel 1e-5).
        if (optimizer) s.set("optimizer", *optimizer);
        if (ftol_rel) s.set("ftol_rel", *ftol_rel);
        py::gil_scoped_release nogil;
        return add(skill, new_demos, "addition", s);
      },
      py::arg("skill"), py::arg("new_demos"), py::kw_only(), py::arg("f1") = addition.f1,
      py::arg("w0") = addition.w0, py::arg("optimizer") = py::none(),
      py::arg("max_evaluations") = std::int64_t{addition.max_evaluations},
      py::arg("ftol_rel") = py::none(), py::arg("xtol_rel") = addition.xtol_rel,
      py::arg("reg") = py::none(), TPGMM_EM_KEYWORDS(d), py::arg("progress") = py::none(),
      py::arg("grow") = addition.grow,
      "A RiemannianSkill: §4.2 on the manifold (`tpgmm add --method addition` on a riemannian\n"
      "skill): the new demonstrations' riemannian EM, concatenation (eq. 6), simplification by\n"
      "weighted Karcher means and transported tangent covariances (eq. 7-9), eq. 13 by the\n"
      "manifold GMR (tangent-space residuals) minimised from w0 [I; I] (eq. 12). optimizer:\n"
      "'lbfgs' (default, with eq. 13's gradient through the manifold GMR; ftol_rel default 1e-5),\n"
      "'bobyqa', 'sbplx' or 'neldermead'; grow=True keeps K' in K..2K by BIC (KL divergences\n"
      "and BIC in the tangent spaces).\n"
      "Returns a RiemannianAddResult.");
  // ---- files -----------------------------------------------------------------------------------
  m.def(
      "save_skill",
      [](const std::filesystem::path& path, const RiemannianSkill& skill) {
        py::gil_scoped_release nogil;
        write_riemannian_skill(path.string(), skill);
      },
      py::arg("path"), py::arg("skill"),
      "A RiemannianSkill: written as a version-3 tpgmm.skill (\"geometry\": \"riemannian\"),\n"
      "atomically; load_skill and `tpgmm` read it.");
  m.def(
      "skill_to_json", [](const RiemannianSkill& skill) { return riemannian_skill_to_json(skill); },
      py::arg("skill"), "A RiemannianSkill: the version-3 tpgmm.skill JSON text of save_skill.");
}

}  // namespace tpgmm::python
