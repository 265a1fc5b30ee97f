#pragma once
// Internal fast path of reproduction for inputs that were validated once by the caller.

#include <Eigen/Core>
#include <vector>

#include "tpgmm/frame.hpp"
#include "tpgmm/model.hpp"

namespace tpgmm::detail {

/// GMR mean (T × D) of `model` for constant frames (P) at times t, without re-validating frames
/// or times: products once, then all T samples in vectorised passes.
void gmr_mean_constant_frames(const Model& model, const std::vector<Frame>& frames,
                              const Eigen::Ref<const Eigen::VectorXd>& t, Eigen::MatrixXd& mean);

}  // namespace tpgmm::detail
