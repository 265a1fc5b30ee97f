// The `tpgmm._tpgmm` extension module: exception mapping, then one area per bindings_*.cpp.

#include "bindings.hpp"
#include "tpgmm/error.hpp"

#ifndef TPGMM_VERSION
#error "TPGMM_VERSION must be defined by the build (python/CMakeLists.txt)"
#endif

namespace py = pybind11;

PYBIND11_MODULE(_tpgmm, m) {
  m.doc() =
      "Task-parameterized Gaussian mixture models (C++ core of the tpgmm package).\n\n"
      "Use the `tpgmm` package, which re-exports everything here. Arrays are float64 numpy\n"
      "arrays with one sample per row: a demonstration's y is T x D, t is T; a frame is A (D x D)\n"
      "and b (D); a model has priors (K), mu (P x K x (1+D)) and sigma (P x K x (1+D) x (1+D)),\n"
      "time being variable 0.";
  m.attr("__version__") = TPGMM_VERSION;

  // tpgmm::InvalidInput (a std::invalid_argument) arrives as tpgmm.InvalidInput, a subclass of
  // ValueError, with the C++ message unchanged: `except ValueError` catches it.
  // tpgmm::NumericalError arrives as tpgmm.NumericalError, a subclass of RuntimeError.
  static py::exception<tpgmm::InvalidInput> invalid_input(m, "InvalidInput", PyExc_ValueError);
  static py::exception<tpgmm::NumericalError> numerical_error(m, "NumericalError",
                                                              PyExc_RuntimeError);
  invalid_input.attr("__doc__") =
      "Input that does not meet the documented contract (shapes, finiteness, ranges, file "
      "formats). A ValueError; the message says what was expected and what came.";
  numerical_error.attr("__doc__") =
      "A numerical procedure could not continue (an empty cluster, a covariance that is no "
      "longer positive definite). A RuntimeError.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const tpgmm::InvalidInput& e) {
      PyErr_SetString(invalid_input.ptr(), e.what());
    } catch (const tpgmm::NumericalError& e) {
      PyErr_SetString(numerical_error.ptr(), e.what());
    }
  });

  tpgmm::python::init_core(m);
  tpgmm::python::init_io(m);
  tpgmm::python::init_incremental(m);
  tpgmm::python::init_tasks(m);
  tpgmm::python::init_model_selection(m);
  tpgmm::python::init_riemannian(m);       // after init_core: adds to Demonstration and Skill
  tpgmm::python::init_control(m);          // after init_core: takes Model and Skill
  tpgmm::python::init_task_definition(m);  // after init_io: overloads save_demonstrations
}
