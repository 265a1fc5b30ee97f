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

void Controller::replan(const std::vector<Frame>& frames, Eigen::Index k,
                        const Eigen::Ref<const Eigen::VectorXd>& x) {
  TaskParameters tracks;
  tracks.reserve(frames.size());
  for (const auto& f : frames) tracks.emplace_back(f);
  validate_task_parameters(tracks, model_.dim(), model_.frames(), t_.size(), "controller: frames");
  const Eigen::Index T = t_.size();
  if (replans_ == 0) {  // the whole grid from the default start
    targets_ = lqt_targets(model_, tracks, t_, options_);
    plan_ = detail::lqt_solve(chain_, targets_, options_.r, targets_.start, true);
  } else {
    // The law at sample k depends only on the targets from k on (the backward recursion runs from
    // T down to k), so re-planning the samples k..T-1 gives the law of the whole-grid plan there,
    // at a cost in proportion to what is left. The reproduction starts smooth - 1 samples earlier:
    // the moving average at k reads them (ReproduceOptions::smooth). Targets, gains and path are
    // written in place from k on (the model, times, options, frames and x were checked).
    const Eigen::Index first = std::max<Eigen::Index>(0, k - (options_.smooth - 1));
    detail::targets_into(model_, frames, t_.segment(first, T - first), options_, first, k - first,
                         targets_);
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
