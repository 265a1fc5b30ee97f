#include "tpgmm/local_data.hpp"

#include <Eigen/LU>

namespace tpgmm {

LocalData to_local(const std::vector<Demonstration>& demos) {
  LocalData data;
  if (demos.empty()) return data;
  data.D = demos.front().dim();
  data.P = demos.front().frame_count();
  for (const auto& d : demos) data.N += d.samples();
  const Eigen::Index var = data.D + 1;
  data.X.assign(static_cast<std::size_t>(data.P), Eigen::MatrixXd(data.N, var));
  data.t.resize(data.N);

  Eigen::Index offset = 0;
  for (const auto& d : demos) {
    const Eigen::Index T = d.samples();
    data.t.segment(offset, T) = d.t;
    for (Eigen::Index j = 0; j < data.P; ++j) {
      auto& X = data.X[static_cast<std::size_t>(j)];
      X.col(0).segment(offset, T) = d.t;
      const auto& track = d.frames[static_cast<std::size_t>(j)];
      auto block = X.block(offset, 1, T, data.D);
      if (track.is_constant()) {
        // One factorisation per constant frame; X = A^{-1} (y - b), solved, not inverted.
        const Frame& f = track.samples.front();
        const Eigen::PartialPivLU<Eigen::MatrixXd> lu(f.A);
        block = lu.solve(d.y.transpose().colwise() - f.b).transpose();
      } else {
        // One factorisation per run of equal samples (a constant frame written per sample: one).
        Eigen::PartialPivLU<Eigen::MatrixXd> lu;
        for (Eigen::Index k = 0; k < T; ++k) {
          const Frame& f = track.at(k);
          if (k == 0 || !(f == track.at(k - 1))) lu.compute(f.A);
          block.row(k) = lu.solve(d.y.row(k).transpose() - f.b).transpose();
        }
      }
    }
    offset += T;
  }
  return data;
}

}  // namespace tpgmm
