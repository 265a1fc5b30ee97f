#pragma once
// Task parameters: reference frames given in spatial form, global = A * local + b.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace tpgmm {

/// One reference frame in spatial form: A (D × D), b (D). Inside the model it acts on the
/// (1+D) vector [t; y] as blockdiag(1, A) and [0; b]; time is never transformed.
struct Frame {
  Eigen::MatrixXd A;  ///< D × D, invertible
  Eigen::VectorXd b;  ///< D

  bool operator==(const Frame& other) const;
};

/// One task parameter over a demonstration: a single Frame when it is constant, or one Frame per
/// time sample when it moves (time-varying task parameter).
struct FrameTrack {
  std::vector<Frame> samples;  ///< size 1 (constant) or T (per sample)

  FrameTrack() = default;
  explicit FrameTrack(Frame constant) : samples{std::move(constant)} {}
  explicit FrameTrack(std::vector<Frame> per_sample) : samples(std::move(per_sample)) {}

  bool is_constant() const { return samples.size() == 1; }
  /// The frame at sample n (the single frame when constant).
  const Frame& at(Eigen::Index n) const {
    return samples[is_constant() ? 0 : static_cast<std::size_t>(n)];
  }
  bool operator==(const FrameTrack& other) const { return samples == other.samples; }
};

/// The P task parameters of one demonstration or reproduction.
using TaskParameters = std::vector<FrameTrack>;

/// Checks P tracks of D-dimensional frames, each constant or with T samples: shapes, finite values,
/// A invertible (reciprocal condition number above 1e-12). `where` prefixes every message,
/// e.g. "demo 'demo03'"; frames are numbered from 1 in messages.
void validate_task_parameters(const TaskParameters& frames, Eigen::Index dim, Eigen::Index P,
                              Eigen::Index T, const std::string& where);

}  // namespace tpgmm
