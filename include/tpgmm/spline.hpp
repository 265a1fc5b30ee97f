#pragma once
// Re-sampling a recorded path by a spline, as the paper's sweeping demonstrations were: "obtained
// manually by using a computer mouse" and "re-sampled using the spline function" (§5.1).

#include <Eigen/Core>

namespace tpgmm {

/// Natural cubic spline interpolation of `points` (n × D, one sample per row) over the strictly
/// increasing parameter `s` (n ≥ 2), evaluated at `samples` points uniformly spaced from s(0) to
/// s(n-1) (both ends included). Each coordinate is interpolated on its own (second derivatives
/// zero at both ends); with n = 2 the result is the straight line. Throws InvalidInput when the
/// shapes disagree, n < 2, samples < 2, s is not strictly increasing or a value is not finite.
Eigen::MatrixXd resample_spline(const Eigen::Ref<const Eigen::VectorXd>& s,
                                const Eigen::Ref<const Eigen::MatrixXd>& points,
                                Eigen::Index samples);

}  // namespace tpgmm
