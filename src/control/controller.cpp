// Online execution of the linear quadratic tracking: the feedback law u_k = -K_k x_k + f_k of the
// current frames, replanned when the frames change.

#include <algorithm>
#include <cmath>

#include "control_detail.hpp"
#include "tpgmm/control.hpp"
#include "tpgmm/error.hpp"

namespace tpgmm {

Controller::Controller(Model model, Eigen::VectorXd t, LqtOptions options)
    : model_(std::move(model)), t_(std::move(t)), options_(options) {
  options_.validate();
  model_.validate("controller: model");
  chain_ = integrator_chain(model_.dim(), options_.order, uniform_time_step(t_, "controller"));
  u_ = Eigen::VectorXd::Zero(model_.dim());
}

Controller::Workspace::Workspace() = default;
Controller::Workspace::~Workspace() = default;
Controller::Workspace::Workspace(const Workspace&) {}
Controller::Workspace& Controller::Workspace::operator=(const Workspace&) {
  p.reset();
  return *this;
}
Controller::Workspace::Workspace(Workspace&&) noexcept = default;
Controller::Workspace& Controller::Workspace::operator=(Workspace&&) noexcept = default;

void Controller::replan(const std::vector<Frame>& frames, Eigen::Index k,
                        const Eigen::Ref<const Eigen::VectorXd>& x) {
  if (!ws_.p) {  // the first plan of this controller (or of a copy of it: a fresh workspace)
    TaskParameters tracks;
    tracks.reserve(frames.size());
    for (const auto& f : frames) tracks.emplace_back(f);
    validate_task_parameters(tracks, model_.dim(), model_.frames(), t_.size(),
                             "controller: frames");
    ws_.p = std::make_unique<detail::ReplanWorkspace>(frames, t_, model_.components());
  } else {
    // The frames into the kept tracks in place (no allocation for frames of the right shape).
    TaskParameters& tracks = ws_.p->tracks;
    if (tracks.size() != frames.size()) tracks.resize(frames.size(), FrameTrack(Frame{}));
    for (std::size_t j = 0; j < frames.size(); ++j) tracks[j].samples.front() = frames[j];
    validate_task_parameters(tracks, model_.dim(), model_.frames(), t_.size(),
                             "controller: frames");
  }
  if (replans_ == 0) {  // the whole grid from the default start
    targets_ = lqt_targets(model_, ws_.p->tracks, t_, options_);
    plan_ = detail::lqt_solve(chain_, targets_, options_.r, targets_.start, true);
  } else {
    // The law at sample k depends only on the targets from k on (the backward recursion runs from
    // T down to k), so re-planning the samples k..T-1 gives the law of the whole-grid plan there,
    // at a cost in proportion to what is left. The GMR is computed from smooth - 1 samples
    // earlier (the moving average at k reads them, ReproduceOptions::smooth) and only the products
    // over frames that changed are recomputed (the workspace keeps the others'). Targets, gains
    // and path are written in place from k on (the model, times, options, frames and x were
    // checked).
    detail::targets_into(model_, frames, options_, k, *ws_.p, targets_);
    detail::riccati_from(chain_, targets_, options_.r, x, k, true, plan_);
  }
  frames_ = frames;
  ++replans_;
}

const Eigen::VectorXd& Controller::step(double t, const Eigen::Ref<const Eigen::VectorXd>& x,
                                        const std::vector<Frame>& frames) {
  if (!std::isfinite(t)) throw InvalidInput("controller: time is not finite");
  if (x.size() != chain_.state_dim()) {
    throw InvalidInput("controller: state has " + std::to_string(x.size()) + " values, expected " +
                       std::to_string(chain_.state_dim()) + " (order " +
                       std::to_string(chain_.order) + " x dim " + std::to_string(chain_.dim) + ")");
  }
  if (!x.allFinite()) throw InvalidInput("controller: state is not finite");
  const Eigen::Index T = t_.size();
  // The grid sample with t_k <= t (1e-6 of a step of slack: t passed as t_k itself).
  const double pos = (t - t_[0]) / chain_.dt + 1e-6;
  const Eigen::Index k =
      pos < 0.0 ? 0 : std::min<Eigen::Index>(T - 1, static_cast<Eigen::Index>(std::floor(pos)));
  if (replans_ == 0 || (k < T - 1 && frames != frames_)) replan(frames, k, x);
  if (k >= T - 1) {
    u_.setZero();
    return u_;
  }
  u_.noalias() = -plan_.gain(k) * x;
  u_ += plan_.f.row(k).transpose();
  return u_;
}

}  // namespace tpgmm
