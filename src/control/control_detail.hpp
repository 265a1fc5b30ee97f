#pragma once
// Internal pieces of the linear quadratic tracking shared by lqt() and the online controller's
// re-plan (src/control/lqt.cpp, targets.cpp, controller.cpp): the targets and the Riccati
// recursion over the samples from k on, written in place into a whole-grid LqtTargets and
// LqtSolution (no tail copies), for inputs the caller has validated.

#include <Eigen/Core>
#include <vector>

#include "tpgmm/control.hpp"

namespace tpgmm::detail {

/// The backward recursion over samples T-1 down to `from` and the forward pass from state x at
/// `from` (the formulas of lqt(), include/tpgmm/control.hpp), into s's columns and rows from
/// `from` on (s sized for the whole grid; what is before `from` is left as it is). With
/// `positional`, every Q_k is taken as zero outside its top-left D × D block and every m_k as
/// zero outside its first D entries (the targets of the gmr and components builders), and the
/// products with them use those parts only. Nothing is checked: the caller has.
void riccati_from(const IntegratorChain& chain, const LqtTargets& targets, double r,
                  const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Index from, bool positional,
                  LqtSolution& s);

/// lqt(chain, targets, r, x1) (checks included), with `positional` as above: the targets are the
/// builders' (lqt from a skill).
LqtSolution lqt_solve(const IntegratorChain& chain, const LqtTargets& targets, double r,
                      const Eigen::Ref<const Eigen::VectorXd>& x1, bool positional);

/// The targets the options ask for at the times t_tail = t[first..T-1] (T - first samples) for
/// constant frames (P of them, validated by the caller), written into rows first + skip .. T-1 of
/// `out` (sized for the whole grid; rows before are left as they are): the same values as
/// lqt_targets over t_tail for those rows (the first `skip` samples are computed for the
/// reproduction's moving average only). `start` is not touched.
void targets_into(const Model& model, const std::vector<Frame>& frames,
                  const Eigen::Ref<const Eigen::VectorXd>& t_tail, const LqtOptions& options,
                  Eigen::Index first, Eigen::Index skip, LqtTargets& out);

}  // namespace tpgmm::detail
