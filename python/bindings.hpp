#pragma once
// Shared declarations of the `_tpgmm` extension module: one init function per area and the
// conversions between numpy / Python containers and the library's types.
//
// Conventions at the boundary (docs/ALGORITHMS.md): float64 everywhere, rows = samples. A
// demonstration's y is T × D, t is T; a frame is A (D × D) and b (D). Array arguments are taken as
// any object that numpy can turn into a float64 array of the documented number of dimensions;
// anything else is a ValueError (tpgmm::InvalidInput) whose message names the argument and the
// shape that came.

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/fit.hpp"
#include "tpgmm/frame.hpp"
#include "tpgmm/reproduce.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm::python {

namespace py = pybind11;

void init_core(py::module_& m);         // bindings_core.cpp: types, fit, reproduce, evaluate
void init_io(py::module_& m);           // bindings_io.cpp: JSON files of docs/FORMATS.md
void init_incremental(py::module_& m);  // bindings_incremental.cpp: §4 techniques, batch refit
void init_tasks(py::module_& m);        // bindings_tasks.cpp: Appendix A frames, task generators
void init_model_selection(py::module_& m);  // bindings_model_selection.cpp: K by BIC
void init_riemannian(py::module_& m);  // bindings_riemannian.cpp: geometry riemannian (issue 12)
void init_control(py::module_& m);     // bindings_control.cpp: linear quadratic tracking (issue 20)
void init_task_definition(
    py::module_& m);  // bindings_task_definition.cpp: a person's tasks (issue 22)

/// A float64 matrix from a 2-D array-like; InvalidInput naming `what` otherwise.
Eigen::MatrixXd to_matrix(py::handle h, const std::string& what);
/// A float64 vector from a 1-D array-like; InvalidInput naming `what` otherwise.
Eigen::VectorXd to_vector(py::handle h, const std::string& what);

/// P task parameters from a Python list with one entry per frame, each either
///   - a Frame (constant),
///   - a pair (A, b) of arrays D × D and D (constant),
///   - a pair (A, b) of stacked arrays T × D × D and T × D (one frame per time sample), or
///   - a list of T Frames or (A, b) pairs (one frame per time sample),
/// or a pair of stacked arrays for all P frames: A (P × D × D) and b (P × D), constant, or
/// A (T × P × D × D) and b (T × P × D), one frame per time sample. The one conversion of frames
/// on the Python side (the estimator's `as_frames` calls it). `where` prefixes messages
/// ("frames", "demo 'demo01'"); frames are numbered from 1.
TaskParameters to_task_parameters(py::handle frames, const std::string& where);
/// The same, then validated (validate_task_parameters) against the expected dimension D, frame
/// count P and number of time samples T; an unset one is taken from the frames (D from the first
/// frame, T from the first frame given per sample).
TaskParameters to_task_parameters(py::handle frames, const std::string& where,
                                  std::optional<Eigen::Index> D, std::optional<Eigen::Index> P,
                                  std::optional<Eigen::Index> T);
/// The inverse: a list with, per frame, a Frame (constant) or a list of T Frames (per sample).
py::list from_task_parameters(const TaskParameters& frames);

/// The EM options shared by fit, batch_refit and the incremental techniques, from keywords.
FitOptions fit_options(Eigen::Index K, double reg, const std::string& init, int min_iter,
                       int max_iter, double tol, double init_reg, bool close_last_bin,
                       std::uint64_t seed, int kmeans_max_iter);

/// The EM options of an addition to `skill`, in either geometry: K and reg the skill's unless reg
/// is given (as `tpgmm add`), the rest from the keywords, checked now (fit_options), before any
/// work, so a bad keyword is reported as such.
template <class M>
FitOptions em_fit_options(const BasicSkill<M>& skill, const std::optional<double>& reg,
                          int min_iter, int max_iter, double tol, const std::string& init,
                          double init_reg, bool close_last_bin, std::uint64_t seed,
                          int kmeans_max_iter) {
  return fit_options(skill.model.components(), reg.value_or(skill.fit.reg), init, min_iter,
                     max_iter, tol, init_reg, close_last_bin, seed, kmeans_max_iter);
}

/// reproduce(): frames and t converted, `run` called without the GIL, its trajectory returned
/// by reproduction_tuple with sigma n x n.
using ReproduceFunction = std::function<Trajectory(const TaskParameters&, const Eigen::VectorXd&,
                                                   const ReproduceOptions&)>;
py::tuple reproduce_call(const py::object& frames, const py::object& t, int smooth, bool covariance,
                         Eigen::Index n, const ReproduceFunction& run);
/// The (mean, sigma) pair of reproduce: mean T x D handed over, sigma T x n x n (n = D, or d in
/// the tangent space of a riemannian reproduction), or None without covariance.
py::tuple reproduction_tuple(Trajectory&& tr, Eigen::Index n, bool covariance);

// The EM keywords every technique takes, with the library's defaults (a FitOptions `d`).
#define TPGMM_EM_KEYWORDS(d)                                                              \
  py::arg("min_iter") = (d).min_iter, py::arg("max_iter") = (d).max_iter,                 \
  py::arg("tol") = (d).tol, py::arg("init") = "time", py::arg("init_reg") = (d).init.reg, \
  py::arg("close_last_bin") = (d).init.close_last_bin, py::arg("seed") = (d).init.seed,   \
  py::arg("kmeans_max_iter") = (d).init.kmeans_max_iter

}  // namespace tpgmm::python
