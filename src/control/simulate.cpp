// The closed loop of the linear quadratic tracking on its integrator chain, with pushes and moving
// frames: what `tpgmm simulate` and `tpgmm experiment control` run.

#include <algorithm>
#include <cmath>

#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

double FrameMotion::fraction(double t) const {
  if (!(t1 > t0)) return t >= t0 ? 1.0 : 0.0;
  return std::clamp((t - t0) / (t1 - t0), 0.0, 1.0);
}

void frames_at(const TaskParameters& frames, const std::vector<FrameMotion>& motions,
               const Eigen::VectorXd& t, Eigen::Index k, std::vector<Frame>& out) {
  out.resize(frames.size());
  for (const auto& m : motions) {
    if (m.frame >= frames.size()) {
      throw InvalidInput("simulate: moving frame " + std::to_string(m.frame + 1) + " of " +
                         std::to_string(frames.size()));
    }
  }
  for (std::size_t j = 0; j < frames.size(); ++j) out[j] = frames[j].at(k);
  for (const auto& m : motions) {
    const double s = m.fraction(t[k]);
    if (s > 0.0) out[m.frame].b += s * m.db;
  }
}

namespace {

void check(const Eigen::Ref<const Eigen::VectorXd>& v, Eigen::Index n, const std::string& what) {
  if (v.size() != n) {
    throw InvalidInput("simulate: " + what + " has " + std::to_string(v.size()) +
                       " values, expected " + std::to_string(n));
  }
  if (!v.allFinite()) throw InvalidInput("simulate: " + what + " is not finite");
}

}  // namespace

Eigen::MatrixXd simulate(Controller& controller, const TaskParameters& frames,
                         const Eigen::Ref<const Eigen::VectorXd>& x1,
                         const std::vector<Push>& pushes, const std::vector<FrameMotion>& motions) {
  const IntegratorChain& chain = controller.chain();
  const Eigen::VectorXd& t = controller.times();
  const Eigen::Index T = t.size(), D = chain.dim;
  check(x1, chain.state_dim(), "start state");
  for (const auto& p : pushes) {
    check(p.dy, D, "push");
    if (!std::isfinite(p.t)) throw InvalidInput("simulate: push time is not finite");
  }
  for (const auto& f : frames) {
    if (!f.is_constant() && static_cast<Eigen::Index>(f.samples.size()) != T) {
      throw InvalidInput("simulate: a frame track has " + std::to_string(f.samples.size()) +
                         " samples, the time grid " + std::to_string(T));
    }
  }
  for (const auto& m : motions) {
    check(m.db, D, "frame motion");
    if (!std::isfinite(m.t0) || !std::isfinite(m.t1)) {
      throw InvalidInput("simulate: frame motion time is not finite");
    }
  }
  Eigen::VectorXd x = x1;
  Eigen::MatrixXd executed(T, chain.state_dim());
  std::vector<bool> pushed(pushes.size(), false);
  std::vector<Frame> now;
  for (Eigen::Index k = 0; k < T; ++k) {
    for (std::size_t p = 0; p < pushes.size(); ++p) {
      if (!pushed[p] && t[k] >= pushes[p].t) {
        x.head(D) += pushes[p].dy;
        pushed[p] = true;
      }
    }
    executed.row(k) = x.transpose();
    if (k + 1 == T) break;
    frames_at(frames, motions, t, k, now);
    const Eigen::VectorXd& u = controller.step(t[k], x, now);
    x = chain.A * x + chain.B * u;
  }
  return executed;
}

}  // namespace tpgmm
