// Choosing K by BIC (tpgmm/model_selection.hpp): the same table `tpgmm fit -k auto` prints.

#include "bindings.hpp"
#include "tpgmm/model_selection.hpp"

namespace py = pybind11;

namespace tpgmm::python {

void init_model_selection(py::module_& m) {
  py::class_<KCandidate>(m, "KCandidate",
                         "One K of a BIC selection: mean log-likelihood per sample of the fitted\n"
                         "model, free parameters, BIC and EM iterations; `failed` says why a K\n"
                         "could not be fitted (then the numbers are 0).")
      .def_readonly("K", &KCandidate::K)
      .def_readonly("loglik", &KCandidate::loglik)
      .def_readonly("parameters", &KCandidate::parameters)
      .def_readonly("bic", &KCandidate::bic)
      .def_readonly("iterations", &KCandidate::iterations)
      .def_readonly("failed", &KCandidate::failed)
      .def("__repr__", [](const KCandidate& c) {
        return "KCandidate(K=" + std::to_string(c.K) +
               (c.failed.empty() ? ", bic=" + std::string(py::repr(py::float_(c.bic)))
                                 : ", failed='" + c.failed + "'") +
               ")";
      });
  py::class_<KSelection>(m, "KSelection",
                         "The result of select_components: candidates (in K order), best_K (the\n"
                         "lowest BIC) and skill (fitted with best_K).")
      .def_readonly("candidates", &KSelection::candidates)
      .def_readonly("best_K", &KSelection::best_K)
      .def_readonly("skill", &KSelection::skill);

  const FitOptions defaults;
  m.def(
      "select_components",
      [](const std::vector<Demonstration>& demos, Eigen::Index k_min, Eigen::Index k_max,
         double reg, const std::string& init, int min_iter, int max_iter, double tol,
         double init_reg, bool close_last_bin, std::uint64_t seed, int kmeans_max_iter) {
        const FitOptions o = fit_options(1, reg, init, min_iter, max_iter, tol, init_reg,
                                         close_last_bin, seed, kmeans_max_iter);
        py::gil_scoped_release nogil;
        return select_components(demos, k_min, k_max, o);
      },
      py::arg("demos"), py::arg("k_min") = 1, py::arg("k_max") = 8, py::kw_only(),
      py::arg("reg") = defaults.reg, py::arg("init") = "time",
      py::arg("min_iter") = defaults.min_iter, py::arg("max_iter") = defaults.max_iter,
      py::arg("tol") = defaults.tol, py::arg("init_reg") = defaults.init.reg,
      py::arg("close_last_bin") = defaults.init.close_last_bin,
      py::arg("seed") = defaults.init.seed,
      py::arg("kmeans_max_iter") = defaults.init.kmeans_max_iter,
      "Fits K = k_min..k_max (the other options as tpgmm.fit) and keeps the lowest BIC =\n"
      "-2 N loglik + parameters ln N (N samples, loglik the mean log-likelihood per sample,\n"
      "parameters = (K - 1) + K P ((1+D) + (1+D)(2+D)/2)). The same as `tpgmm fit -k auto\n"
      "--k-range k_min..k_max`. Returns a KSelection.");
  m.def("parameter_count", &parameter_count, py::arg("K"), py::arg("P"), py::arg("D"),
        "Free parameters of a TP-GMM: (K - 1) + K P ((1+D) + (1+D)(2+D)/2).");
}

}  // namespace tpgmm::python
