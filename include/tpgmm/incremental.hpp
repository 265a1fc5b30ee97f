#pragma once
// Adding demonstrations to an existing skill without its old trajectories (paper §4): generative
// (§4.1), model addition (§4.2) and direct update (§4.3). Each takes a skill and new
// demonstrations and returns a new skill whose memory and history are extended; the input skill is
// never changed. Batch re-estimation (fit_skill on old + new) is the reference they are judged by.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "tpgmm/demonstration.hpp"
#include "tpgmm/model_selection.hpp"
#include "tpgmm/skill.hpp"

namespace tpgmm {

/// The new demonstrations of an addition as a technique's registry entry takes them
/// (Technique::run): a plain list or a ValidatedDemonstrations, both converting implicitly. A
/// plain list is validated once by the technique's driver, member by member against the skill,
/// with the messages that name it; a ValidatedDemonstrations (what read_validated_demonstrations
/// returns) is trusted there and checked only against the skill (D, P, names not in its memory,
/// on the manifold its space). Either way the technique's own estimation (its fits, eq. 13,
/// eq. 17) does not check them again. It refers to the caller's list, which must outlive the
/// call. (The add_* functions below take the plain list; add() in techniques.hpp takes either.)
class NewDemonstrations {
 public:
  NewDemonstrations(const std::vector<Demonstration>& list) noexcept  // NOLINT: implicit
      : list_(&list) {}
  NewDemonstrations(const ValidatedDemonstrations& set) noexcept  // NOLINT: implicit
      : list_(&set.list()), validated_(&set) {}
  const std::vector<Demonstration>& list() const noexcept { return *list_; }
  /// The validated set when one was given, else nullptr (the driver validates the list).
  const ValidatedDemonstrations* validated() const noexcept { return validated_; }

 private:
  const std::vector<Demonstration>* list_;
  const ValidatedDemonstrations* validated_ = nullptr;
};

/// Model addition's own account: eq. 13 at w0 and at the optimum, the evaluations it took, and
/// whether the optimiser stopped by its tolerances (false: the evaluation budget ran out; the
/// best point found is returned).
struct Eq13Report {
  std::string optimizer;
  double before = 0.0;
  double after = 0.0;
  int evaluations = 0;
  bool converged = true;
};

/// Model addition's --grow: the candidate component counts K' = K .. K + K_new and the one kept.
/// Each candidate keeps K' - K of the new demonstrations' components as components of their own
/// (those farthest, by KL divergence, from every existing component first) and minimises eq. 13
/// over a (K + K_new) × K' mixing matrix; its BIC (model_selection.hpp) is computed on the data
/// the technique has, the replayed and the new demonstrations (N samples); the lowest is kept
/// (ties: the smaller K'). KCandidate::iterations holds the candidate's eq. 13 evaluations.
struct GrowReport {
  Eigen::Index K_before = 0, K_after = 0;
  Eigen::Index samples = 0;  ///< N of the BIC
  std::vector<KCandidate> candidates;
};

/// What an addition did, for printing and for the experiments' tables. Each technique fills what
/// is its own: `em` is the report of the EM that produced the model (generative, direct, moments,
/// batch; for model addition the EM of the new demonstrations' model, step 1), `eq13` is set by
/// model addition only; `summary` is the technique's one-line account in its own words.
struct AddReport {
  std::string method;  ///< the registry name: "generative", "addition", "direct", ...
  int demos_added = 0;
  double seconds = 0.0;  ///< wall time of the whole addition
  FitReport em;
  std::optional<Eq13Report> eq13;
  std::optional<GrowReport> grow;  ///< model addition with grow only
  std::string summary;
  std::string message;
};

/// The new skill (the input is never changed) and the technique's report, in either geometry.
template <class M>
struct BasicAddResult {
  BasicSkill<M> skill;
  AddReport report;
};
using AddResult = BasicAddResult<Model>;
using RiemannianAddResult = BasicAddResult<ManifoldModel>;

/// §4.1: replay every remembered demonstration from the current model with its own frames and
/// time samples (GMR, then the moving average), append the new ones (eq. 3), time-based init on
/// the union, tensor EM. Needs memory.demos.
struct GenerativeOptions {
  int smooth = 2;             ///< moving-average window of the replayed trajectories (paper: 2)
  std::optional<double> reg;  ///< EM regularisation; default: the skill's
  FitOptions em;              ///< stopping rule and init of the refit (K is the skill's)
  void validate() const;
};
AddResult add_generative(const Skill& skill, const std::vector<Demonstration>& new_demos,
                         const GenerativeOptions& options = {});
/// The same on the manifold: replays are GMR means on the manifold (quaternions on S^3), the refit
/// is the Riemannian EM.
RiemannianAddResult add_generative(const RiemannianSkill& skill,
                                   const std::vector<Demonstration>& new_demos,
                                   const GenerativeOptions& options = {});

enum class Optimizer {
  NelderMead,  ///< NLopt LN_NELDERMEAD, the paper's choice (fminsearchcon)
  Sbplx,       ///< NLopt LN_SBPLX (Subplex, Nelder-Mead on subspaces)
  Bobyqa,      ///< NLopt LN_BOBYQA (quadratic models, derivative-free)
  Lbfgs,       ///< NLopt LD_LBFGS with the exact gradient of eq. 13 (the default: fastest, lowest)
};
const char* to_string(Optimizer o);
Optimizer optimizer_from_string(const std::string& name);  ///< throws InvalidInput

/// Progress of a long model addition: evaluations so far, best eq. 13 value, seconds elapsed.
using AdditionProgress = std::function<void(int evaluations, double best, double seconds)>;

/// §4.2: fit a K-component model on the new demonstrations, concatenate it with the existing one
/// with weights f1·alpha, (1 - f1)·alpha' (eq. 6), and simplify back to K components by a mixing
/// matrix w ((K1+K2) × K) through moment matching (eq. 7-9). w >= 0 by bounds; the priors are
/// normalised to sum to one, so the constraints hold by construction. w starts at w0 [I; I]
/// (eq. 12) and minimises eq. 13, the squared error between the targets (the existing model's
/// reproductions of the remembered demonstrations and the new demonstrations themselves) and the
/// simplified model's reproductions with the same frames. Needs memory.demos.
struct ModelAdditionOptions {
  double f1 = 0.5;   ///< weight of the existing model (paper: 0.5)
  double w0 = 0.45;  ///< initial mixing matrix w0 [I; I] (eq. 12)
  Optimizer optimizer = Optimizer::Lbfgs;
  int max_evaluations = 20000;  ///< budget; when it runs out the best point is returned
  double ftol_rel = 1e-8;       ///< stop when eq. 13 changes by less than this (relative)
  double xtol_rel = 1e-6;
  std::optional<double> reg;  ///< EM regularisation of the new-demonstration model
  FitOptions em;              ///< the new-demonstration model's EM (K is the skill's)
  AdditionProgress progress;  ///< called about twice a second after the first second
  /// When progress is first called and how often: after progress_after seconds, then at most
  /// once every progress_every seconds (0 and 0: at every evaluation). A progress hook that
  /// throws stops the optimisation (any optimiser) and add_by_model_addition rethrows it.
  double progress_after = 1.0;
  double progress_every = 0.5;
  /// Opt-in: K may grow. Instead of simplifying back to K, keep K' - K of the new components,
  /// K' = K .. K + K_new chosen by BIC on the replayed + new data (GrowReport; docs/ALGORITHMS.md).
  /// The history entry records grow, K_before and K_after. Off: today's K components exactly.
  bool grow = false;
  void validate() const;
};
AddResult add_by_model_addition(const Skill& skill, const std::vector<Demonstration>& new_demos,
                                const ModelAdditionOptions& options = {});

/// §4.3: E_i = N pi_i (eq. 14) from the stored sample count; time-based init on the new data;
/// then EM on the new data only: E-step eq. 15 with the current estimate, M-step eq. 16 merging
/// the old statistics (E_i, old means and covariances moved to the updated mean) with the new,
/// + reg·I, until the new data's log-likelihood stops improving (the reference's rule).
/// Needs memory.sample_count only.
struct DirectUpdateOptions {
  std::optional<double> reg;  ///< default: the skill's
  FitOptions em;              ///< min_iter, max_iter, tol, init of the update (K is the skill's)
  void validate() const;
};
AddResult add_by_direct_update(const Skill& skill, const std::vector<Demonstration>& new_demos,
                               const DirectUpdateOptions& options = {});
/// The same on the manifold: the statistics in the tangent space at each component's mean (the
/// old component enters each M-step as E_i virtual samples at its mean with its covariance,
/// transported to the updated mean; means by weighted Karcher means).
RiemannianAddResult add_by_direct_update(const RiemannianSkill& skill,
                                         const std::vector<Demonstration>& new_demos,
                                         const DirectUpdateOptions& options = {});

/// Batch re-estimate for comparison: fit on the old and new trajectories together (it needs the
/// old trajectories, so it is an evaluation reference, not a product path), in the geometry of M:
/// Model (the default) fit_skill, ManifoldModel fit_riemannian_skill (the Riemannian EM on the
/// demonstrations' space; options.threads 1, time-based init), with options' K and reg. The
/// skill's history is that fit's, its op "batch". Instantiated for Model and ManifoldModel.
template <class M = Model>
BasicAddResult<M> batch_refit(const std::vector<Demonstration>& old_demos,
                              const std::vector<Demonstration>& new_demos,
                              const FitOptions& options);

/// Eq. 13 for a model: sum over demonstrations m of (1/T_m) sum_k ||y_m(k) - y^s_m(k)||^2, with
/// y^s the model's reproduction for the demonstration's frames and times (no smoothing).
double eq13_objective(const Model& model, const std::vector<Demonstration>& targets);
/// The same for validated targets: only their D and P are checked against the model's.
double eq13_objective(const Model& model, const ValidatedDemonstrations& targets);

}  // namespace tpgmm
