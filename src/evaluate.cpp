#include "tpgmm/evaluate.hpp"

#include "tpgmm/error.hpp"
#include "tpgmm/reproduce.hpp"

namespace tpgmm {

double mean_euclidean_error(const Eigen::Ref<const Eigen::MatrixXd>& reproduced,
                            const Eigen::Ref<const Eigen::MatrixXd>& demonstrated) {
  if (reproduced.rows() != demonstrated.rows() || reproduced.cols() != demonstrated.cols()) {
    throw InvalidInput("eq. 17: reproduction is " +
                       shape_text(reproduced.rows(), reproduced.cols()) + ", demonstration " +
                       shape_text(demonstrated.rows(), demonstrated.cols()));
  }
  if (reproduced.rows() == 0) throw InvalidInput("eq. 17: no samples");
  // eq. 17: (1/T) sum_k ||y(k) - xi_d(k)||, the mean Euclidean distance.
  return (reproduced - demonstrated).rowwise().norm().mean();
}

namespace {

// Eq. 17 of each demonstration, all validated against the model by the caller.
std::vector<DemoError> evaluate_validated(const Model& model,
                                          const std::vector<Demonstration>& demos, int smooth) {
  std::vector<DemoError> out;
  out.reserve(demos.size());
  ReproduceOptions options;
  options.smooth = smooth;
  options.covariance = false;
  for (const auto& d : demos) {
    const Trajectory traj = reproduce(model, d.frames, d.t, options);
    out.push_back({d.name, mean_euclidean_error(traj.mean, d.y)});
  }
  return out;
}

}  // namespace

std::vector<DemoError> evaluate(const Model& model, const std::vector<Demonstration>& demos,
                                int smooth) {
  for (const auto& d : demos) validate_demonstration(d, model.dim(), model.frames());
  return evaluate_validated(model, demos, smooth);
}

std::vector<DemoError> evaluate(const Model& model, const ValidatedDemonstrations& demos,
                                int smooth) {
  check_dimensions(demos, model.dim(), model.frames());
  return evaluate_validated(model, demos, smooth);
}

double mean_error(const std::vector<DemoError>& errors) {
  if (errors.empty()) return 0.0;
  double s = 0.0;
  for (const auto& e : errors) s += e.error;
  return s / static_cast<double>(errors.size());
}

}  // namespace tpgmm
