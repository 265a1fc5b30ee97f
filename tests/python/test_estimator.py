"""tpgmm.TaskParameterizedGMM (python/tpgmm/estimator.py): the scikit-learn-style estimator gives
the function API's numbers, accepts every documented form of frames and demonstrations, and
fails clearly.

Tolerances: "bit for bit" is np.array_equal / ==; each other tolerance is stated where used.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import tpgmm
from tpgmm.estimator import TECHNIQUES, as_frames

K = 3


@pytest.fixture()
def fitted(demos):
    return tpgmm.TaskParameterizedGMM(n_components=K).fit(demos)


def frame_forms(demo):
    """The frames of `demo` (constant) in every accepted form: name -> (frames, per_sample)."""
    frames, T = demo.frames, demo.T
    A = np.stack([np.asarray(f.A) for f in frames])  # P x D x D
    b = np.stack([np.asarray(f.b) for f in frames])  # P x D
    At = np.broadcast_to(A, (T,) + A.shape)           # T x P x D x D
    bt = np.broadcast_to(b, (T,) + b.shape)           # T x P x D
    return {
        "Frame list": (frames, False),
        "(A, b) pairs": ([(f.A, f.b) for f in frames], False),
        "(A, b) pairs of nested lists": ([(np.asarray(f.A).tolist(), np.asarray(f.b).tolist())
                                          for f in frames], False),
        "stacked (P, D, D), (P, D)": ((A, b), False),
        "stacked as lists": ([A.tolist(), b.tolist()], False),
        "per-sample stacked (T, P, D, D), (T, P, D)": ((At, bt), True),
        "per frame: stacked (T, D, D), (T, D)": ([(At[:, j], bt[:, j])
                                                 for j in range(len(frames))], True),
        "per frame: a list of T Frames": ([[f] * T for f in frames], True),
        "per frame: a list of T (A, b) pairs": ([[(f.A, f.b)] * T for f in frames], True),
    }


# ---- fit ----------------------------------------------------------------------------------------


def test_fit_equals_the_function_api_bit_for_bit(demos):
    est = tpgmm.TaskParameterizedGMM(n_components=K)
    assert est.fit(demos) is est
    skill = tpgmm.fit(demos, K=K)
    assert est.skill_.model == skill.model
    assert np.array_equal(est.weights_, skill.model.priors)
    assert np.array_equal(est.means_, skill.model.mu)
    assert np.array_equal(est.covariances_, skill.model.sigma)
    assert est.weights_.shape == (K,)
    assert est.means_.shape == (2, K, 3)          # P, K, 1+D
    assert est.covariances_.shape == (2, K, 3, 3)
    assert est.n_iter_ == skill.fit.iterations
    assert est.converged_ == skill.fit.converged
    assert est.lower_bound_ == skill.fit.loglik
    assert (est.n_frames_, est.n_dims_) == (2, 2)
    assert est.last_add_report_ is None


def test_parameters_map_onto_the_function_api(demos):
    est = tpgmm.TaskParameterizedGMM(n_components=2, reg_covar=1e-3, max_iter=20, tol=1e-6,
                                     init="kmeans", min_iter=3, random_state=7,
                                     close_last_bin=False, init_reg=1e-3, kmeans_max_iter=50)
    skill = tpgmm.fit(demos, K=2, reg=1e-3, max_iter=20, tol=1e-6, init="kmeans", min_iter=3,
                      seed=7, close_last_bin=False, init_reg=1e-3, kmeans_max_iter=50)
    assert est.fit(demos).skill_.model == skill.model
    # random_state None is the library's seed 1 (a deterministic fit)
    assert tpgmm.TaskParameterizedGMM(2, init="kmeans").fit(demos).skill_.model == \
        tpgmm.fit(demos, K=2, init="kmeans", seed=1).model


def test_defaults_are_the_function_apis(demos):
    """The defaults of the constructor are those of tpgmm.fit's signature (so of the tool)."""
    signature = tpgmm.fit.__doc__.splitlines()[0]
    defaults = dict(re.findall(r"(\w+): \w+ = ('[^']*'|[^,)]+)", signature))
    est = tpgmm.TaskParameterizedGMM()
    mapping = {"reg": "reg_covar", "init": "init", "min_iter": "min_iter",
               "max_iter": "max_iter", "tol": "tol", "init_reg": "init_reg",
               "close_last_bin": "close_last_bin", "kmeans_max_iter": "kmeans_max_iter",
               "threads": "threads", "geometry": "geometry"}
    assert set(mapping) | {"seed"} == set(defaults)
    for fn_name, est_name in mapping.items():
        assert repr(getattr(est, est_name)) == defaults[fn_name], \
            (fn_name, est_name)
    assert est.random_state is None and defaults["seed"] == "1"
    assert est.n_components == 4


def test_demonstrations_as_dicts_tuples_or_a_path(demos, tpgmm01):
    reference = tpgmm.fit(demos, K=K).model
    as_dicts = [{"t": d.t, "y": d.y, "frames": d.frames, "name": d.name} for d in demos]
    as_tuples = [(np.asarray(d.t).tolist(), np.asarray(d.y), [(f.A, f.b) for f in d.frames])
                 for d in demos]
    stacked = [(d.t, d.y, (np.stack([f.A for f in d.frames]), np.stack([f.b for f in d.frames])))
               for d in demos]
    for given in (as_dicts, as_tuples, stacked, tpgmm01 / "demos.json",
                  str(tpgmm01 / "demos.json")):
        est = tpgmm.TaskParameterizedGMM(n_components=K).fit(given)
        assert est.skill_.model == reference  # bit for bit
    names = [d.name for d in tpgmm.TaskParameterizedGMM(K).fit(as_tuples).skill_.memory.demos]
    assert names == ["demo01", "demo02", "demo03", "demo04"]


# ---- predict / reproduce ------------------------------------------------------------------------


def test_predict_equals_reproduce_bit_for_bit(fitted, demos):
    d = demos[1]
    mean, sigma = tpgmm.reproduce(fitted.skill_, d.frames, d.t)
    got = fitted.predict(d.frames, d.t)
    assert isinstance(got, np.ndarray) and np.array_equal(got, mean)
    got_mean, got_cov = fitted.predict(d.frames, d.t, return_cov=True)
    assert np.array_equal(got_mean, mean) and np.array_equal(got_cov, sigma)
    r_mean, r_cov = fitted.reproduce(d.frames, d.t)
    assert np.array_equal(r_mean, mean) and np.array_equal(r_cov, sigma)
    smoothed, _ = tpgmm.reproduce(fitted.skill_, d.frames, d.t, smooth=2)
    assert np.array_equal(fitted.predict(d.frames, d.t, smooth=2), smoothed)
    assert mean.shape == (d.T, 2) and sigma.shape == (d.T, 2, 2)


def test_every_frame_form_gives_identical_predictions(fitted, demos):
    """Constant forms: identical to the Frame list, bit for bit. Per-sample forms: identical to
    each other and to tpgmm.reproduce with per-sample frames, bit for bit; the library computes
    the products per sample for them, so they equal the constant result to rounding (1e-12
    relative to the largest entry)."""
    d = demos[2]
    forms = frame_forms(d)
    mean, cov = fitted.reproduce(d.frames, d.t)
    per_sample_ref = tpgmm.reproduce(fitted.skill_, [[f] * d.T for f in d.frames], d.t)
    for name, (frames, per_sample) in forms.items():
        m, c = fitted.reproduce(frames, d.t)
        if per_sample:
            assert np.array_equal(m, per_sample_ref[0]), name
            assert np.array_equal(c, per_sample_ref[1]), name
            assert np.abs(m - mean).max() <= 1e-12 * np.abs(mean).max(), name
            assert np.abs(c - cov).max() <= 1e-12 * np.abs(cov).max(), name
        else:
            assert np.array_equal(m, mean), name
            assert np.array_equal(c, cov), name
        # sample takes the same forms: same seed, same draws
        assert np.array_equal(fitted.sample(frames, d.t, random_state=5),
                              fitted.sample(forms["Frame list"][0] if not per_sample
                                            else forms["per frame: a list of T Frames"][0],
                                            d.t, random_state=5)), name


def test_moving_frames_in_every_per_sample_form_predict_the_products_written_out(
        fitted, demos, moving_frames, gmr_written_out):
    """The per-sample forms above hold equal frames, which the library collapses to constant
    ones, so they never run the per-sample path. Here every sample has its own frame (both frames
    move) in every per-sample form: identical predictions bit for bit, equal to the products of
    Gaussians and GMR computed in numpy sample by sample (conftest.py) within 1e-11 absolute
    (O(1) values, 3 x 3 inversions, the raw-moment covariance; measured ~1e-14)."""
    d = demos[2]
    pairs = moving_frames(d)
    At = np.stack([np.stack([A for A, _ in track]) for track in pairs], axis=1)  # T x P x D x D
    bt = np.stack([np.stack([b for _, b in track]) for track in pairs], axis=1)  # T x P x D
    forms = {
        "per-sample stacked (T, P, D, D), (T, P, D)": (At, bt),
        "per frame: stacked (T, D, D), (T, D)": [(At[:, j], bt[:, j]) for j in range(len(pairs))],
        "per frame: a list of T Frames": [[tpgmm.Frame(A, b) for A, b in track]
                                          for track in pairs],
        "per frame: a list of T (A, b) pairs": pairs,
    }
    ref_mean, ref_cov = gmr_written_out(fitted.skill_.model, pairs, d.t)
    first = None
    for name, frames in forms.items():
        m, c = fitted.reproduce(frames, d.t)
        if first is None:
            first = (m, c)
        assert np.array_equal(m, first[0]) and np.array_equal(c, first[1]), name
        assert np.array_equal(fitted.predict(frames, d.t), m), name
        assert np.abs(m - ref_mean).max() <= 1e-11, name
        assert np.abs(c - ref_cov).max() <= 1e-11, name
    still, _ = fitted.reproduce(d.frames, d.t)
    assert np.abs(first[0] - still).max() > 1e-3  # the frames do move it (measured ~5e-2)


def test_as_frames_refuses_empty_tracks_without_expectations():
    # No D, P, T given: the first frame cannot supply D when it has no samples (it must not be
    # read: it has none).
    with pytest.raises(tpgmm.InvalidInput, match=r"^frames frame 1: has no samples"):
        as_frames([(np.zeros((0, 2, 2)), np.zeros((0, 2)))])
    with pytest.raises(tpgmm.InvalidInput, match=r"^frames: needs at least one frame"):
        as_frames([])


def test_as_frames_returns_the_canonical_pairs(demos):
    d = demos[0]
    out = as_frames(frame_forms(d)["stacked (P, D, D), (P, D)"][0], D=2, P=2)
    assert len(out) == 2
    for (A, b), f in zip(out, d.frames):
        assert A.shape == (2, 2) and b.shape == (2,)
        assert np.array_equal(A, f.A) and np.array_equal(b, f.b)
    out = as_frames(frame_forms(d)["per-sample stacked (T, P, D, D), (T, P, D)"][0], T=d.T)
    assert [(A.shape, b.shape) for A, b in out] == [((d.T, 2, 2), (d.T, 2))] * 2


def test_the_functions_take_every_form_the_estimator_takes(fitted, demos):
    """One conversion (the library's): tpgmm.reproduce and tpgmm.Demonstration take the stacked
    forms as the estimator does, with results bit-identical to the Frame list's."""
    d = demos[0]
    model = fitted.skill_.model
    ref_mean, ref_cov = tpgmm.reproduce(model, d.frames, d.t)
    for name, (frames, _) in frame_forms(d).items():
        mean, cov = tpgmm.reproduce(model, frames, d.t)
        if name.startswith("per"):  # per-sample products: equal to rounding (measured ~1e-16)
            assert np.abs(mean - ref_mean).max() <= 1e-12, name
        else:
            assert np.array_equal(mean, ref_mean) and np.array_equal(cov, ref_cov), name
        again = tpgmm.Demonstration("x", d.t, d.y, frames)
        assert again.P == d.P, name


# ---- score / bic / error ------------------------------------------------------------------------


def numpy_mean_log_likelihood(est, demos):
    """log-sum-exp over components of log prior + sum over frames of log N(X_j | mu, sigma),
    X_j = A_j^-1 (xi - b_j) on [t; y] with A_j = blockdiag(1, A), b_j = [0; b]; mean over all
    samples of all demonstrations."""
    w, mu, sigma = est.weights_, est.means_, est.covariances_
    P, Kc, V = mu.shape
    total, count = 0.0, 0
    for d in demos:
        xi = np.column_stack([d.t, d.y])  # T x (1+D)
        logp = np.tile(np.log(w), (d.T, 1))  # T x K
        for j, f in enumerate(d.frames):
            A = np.eye(V)
            A[1:, 1:] = f.A
            b = np.concatenate([[0.0], f.b])
            X = np.linalg.solve(A, (xi - b).T).T  # T x (1+D)
            for i in range(Kc):
                diff = X - mu[j, i]
                S = sigma[j, i]
                maha = np.einsum("ni,ij,nj->n", diff, np.linalg.inv(S), diff)
                logp[:, i] += -0.5 * (maha + np.linalg.slogdet(S)[1] + V * math.log(2 * math.pi))
        top = logp.max(axis=1)
        total += np.sum(top + np.log(np.exp(logp - top[:, None]).sum(axis=1)))
        count += d.T
    return total / count


def test_score_is_the_mean_log_likelihood_per_sample(fitted, demos):
    """Tolerance 1e-10 (absolute, on a value of about -2.5): numpy's inverses and
    determinants against the library's Cholesky factors."""
    expected = numpy_mean_log_likelihood(fitted, demos)
    assert abs(fitted.score(demos) - expected) <= 1e-10
    assert fitted.score(demos) == tpgmm.mean_log_likelihood(fitted.skill_, demos)
    assert abs(fitted.score(demos[1:2]) - numpy_mean_log_likelihood(fitted, demos[1:2])) <= 1e-10
    # the fitted model's own log-likelihood is the score on the data it was fitted to
    assert abs(fitted.lower_bound_ - fitted.score(demos)) <= 1e-12


def test_bic_is_the_hand_formula(fitted, demos):
    """-2 N score + n_params log N, n_params = (K-1) + K P ((1+D) + (1+D)(2+D)/2); to 1e-12
    relative (the same operations in another order)."""
    N = sum(d.T for d in demos)
    D, P = 2, 2
    n_params = (K - 1) + K * P * ((1 + D) + (1 + D) * (2 + D) // 2)
    assert n_params == 2 + 3 * 2 * (3 + 6) == fitted.n_parameters()
    if hasattr(tpgmm, "parameter_count"):  # the library's count (`tpgmm fit -k auto`), if built
        assert tpgmm.parameter_count(K, P, D) == n_params
    expected = -2 * N * fitted.score(demos) + n_params * math.log(N)
    assert math.isclose(fitted.bic(demos), expected, rel_tol=1e-12)
    # more components fit better but cost more parameters: the BIC is finite and comparable
    assert math.isfinite(tpgmm.TaskParameterizedGMM(n_components=5).fit(demos).bic(demos))


def test_error_is_the_mean_of_eq17(fitted, demos):
    """Bit for bit: the mean of tpgmm.evaluate's numbers; and to 1e-12 relative the mean of
    eq. 17 computed here from predict."""
    errors = tpgmm.evaluate(fitted.skill_, demos)
    assert fitted.error(demos) == tpgmm.mean_error(errors)
    by_hand = np.mean([np.linalg.norm(fitted.predict(d.frames, d.t) - d.y, axis=1).mean()
                       for d in demos])
    assert math.isclose(fitted.error(demos), by_hand, rel_tol=1e-12)
    smoothed = tpgmm.mean_error(tpgmm.evaluate(fitted.skill_, demos, smooth=2))
    assert fitted.error(demos, smooth=2) == smoothed


# ---- add ----------------------------------------------------------------------------------------


#: Each technique's own function (stats has none: the registry's tpgmm.add is its function).
FUNCTIONS = {"generative": tpgmm.add_generative, "addition": tpgmm.add_by_model_addition,
             "direct": tpgmm.add_by_direct_update,
             "stats": lambda skill, new: tpgmm.add(skill, new, "stats")}


def test_every_technique_has_its_function_here():
    assert set(TECHNIQUES) == set(FUNCTIONS)


@pytest.mark.parametrize("method", list(FUNCTIONS))
def test_add_equals_the_function_api(demos, method):
    """Each technique through add(method=...) (the registry, with the estimator's EM options)
    gives the technique's own function's skill with its defaults, bit for bit."""
    est = tpgmm.TaskParameterizedGMM(n_components=K).fit(demos[:3])
    expected = FUNCTIONS[method](tpgmm.fit(demos[:3], K=K), demos[3:])
    assert est.add(demos[3:], method=method) is est
    assert est.skill_.model == expected.skill.model
    assert np.array_equal(est.means_, expected.skill.model.mu)
    assert np.array_equal(est.weights_, expected.skill.model.priors)
    assert est.last_add_report_.method == method == expected.report.method
    assert est.skill_.memory.sample_count == 800
    assert [h.op for h in est.skill_.history] == ["fit", "add"]


def test_add_passes_options_and_names_unnamed_demonstrations(demos):
    est = tpgmm.TaskParameterizedGMM(n_components=K).fit(demos[:3])
    expected = tpgmm.add_generative(tpgmm.fit(demos[:3], K=K), demos[3:], smooth=1)
    est.add(demos[3:], method="generative", smooth=1)
    assert est.skill_.model == expected.skill.model
    d = demos[3]
    est = tpgmm.TaskParameterizedGMM(n_components=K).fit(demos[:3])
    est.add([(d.t, d.y, d.frames)], method="direct")  # demo01-03 are taken: demo04
    assert [m.name for m in est.skill_.memory.demos] == ["demo01", "demo02", "demo03", "demo04"]


def test_add_methods_are_the_tools(cli):
    """The names add() takes are the registry's, those of `tpgmm add --list-methods`."""
    listed = tuple(cli("add", "--list-methods").stdout.split())
    assert tpgmm.TaskParameterizedGMM.add_methods == listed
    assert listed[:3] == ("generative", "addition", "direct") and "stats" in listed


def test_add_by_a_registry_technique_equals_tpgmm_add(demos):
    """A technique without its own function (stats) runs through tpgmm.add, bit for bit."""
    est = tpgmm.TaskParameterizedGMM(n_components=K).fit(demos[:3])
    expected = tpgmm.add(tpgmm.fit(demos[:3], K=K), demos[3:], "stats", reg=1e-4)
    est.add(demos[3:], method="stats")
    assert est.skill_.model == expected.skill.model
    assert est.last_add_report_.method == "stats"


def test_add_rejects_an_unknown_method(fitted, demos):
    with pytest.raises(tpgmm.InvalidInput,
                       match=r"add: method 'batch' is not one of 'generative', 'addition', "
                             r"'direct', 'stats'"):
        fitted.add(demos[3:], method="batch")


# ---- sample -------------------------------------------------------------------------------------


def test_sample_matches_predict_statistically(fitted, demos):
    """n = 4000 seeded draws; per time step and entry, |empirical mean - mean| <= 5 standard
    errors sqrt(cov_ii / n), and |empirical cov_ij - cov_ij| <= 5 sqrt((cov_ii cov_jj +
    cov_ij^2) / n) (the standard error of a sample covariance of a Gaussian). 5 sigma over the
    800 means and 1600 covariance entries: a miss has probability below 1e-3, and the seed
    fixes the draws anyway."""
    d = demos[0]
    n = 4000
    mean, cov = fitted.predict(d.frames, d.t, return_cov=True)
    draws = fitted.sample(d.frames, d.t, n_samples=n, random_state=12345)
    assert draws.shape == (n, d.T, 2)
    emp_mean = draws.mean(axis=0)
    se = np.sqrt(np.diagonal(cov, axis1=1, axis2=2) / n)
    assert np.all(np.abs(emp_mean - mean) <= 5 * se)
    centred = draws - emp_mean
    emp_cov = np.einsum("nki,nkj->kij", centred, centred) / (n - 1)
    var = np.diagonal(cov, axis1=1, axis2=2)
    se_cov = np.sqrt((var[:, :, None] * var[:, None, :] + cov ** 2) / n)
    assert np.all(np.abs(emp_cov - cov) <= 5 * se_cov)


def test_sample_is_seeded(fitted, demos):
    d = demos[0]
    a = fitted.sample(d.frames, d.t, n_samples=3, random_state=1)
    assert np.array_equal(a, fitted.sample(d.frames, d.t, n_samples=3, random_state=1))
    assert np.array_equal(a, fitted.sample(d.frames, d.t, 3, np.random.default_rng(1)))
    assert not np.array_equal(a, fitted.sample(d.frames, d.t, n_samples=3, random_state=2))
    assert fitted.sample(d.frames, d.t).shape == (1, d.T, 2)
    with pytest.raises(tpgmm.InvalidInput, match=r"sample: n_samples must be an integer >= 1"):
        fitted.sample(d.frames, d.t, n_samples=0)


# ---- parameters ---------------------------------------------------------------------------------


def test_get_params_set_params_round_trip(demos):
    est = tpgmm.TaskParameterizedGMM(n_components=2, tol=1e-6)
    params = est.get_params()
    assert params == {"n_components": 2, "reg_covar": 1e-4, "max_iter": 100, "tol": 1e-6,
                      "init": "time", "min_iter": 5, "random_state": None,
                      "close_last_bin": True, "init_reg": 1e-4, "kmeans_max_iter": 100,
                      "threads": 1, "geometry": "euclidean"}
    assert est.get_params(deep=False) == params
    clone = type(est)(**params)  # what scikit-learn's clone does
    assert clone.get_params() == params
    other = tpgmm.TaskParameterizedGMM()
    assert other.set_params(**params) is other
    assert other.get_params() == params
    assert other.fit(demos).skill_.model == clone.fit(demos).skill_.model
    assert repr(est) == "TaskParameterizedGMM(n_components=2, tol=1e-06)"
    assert repr(tpgmm.TaskParameterizedGMM()) == "TaskParameterizedGMM()"
    with pytest.raises(tpgmm.InvalidInput, match=r"set_params: invalid parameter 'K' for "
                                                 r"TaskParameterizedGMM; valid parameters: "
                                                 r"n_components, reg_covar"):
        est.set_params(K=3)
    # set_params takes effect at the next fit
    est.set_params(n_components=3).fit(demos)
    assert est.weights_.shape == (3,)


@pytest.mark.parametrize("params, message", [
    ({"n_components": 0}, r"fit: n_components must be an integer >= 1, got 0"),
    ({"n_components": 2.5}, r"fit: n_components must be an integer >= 1, got 2.5"),
    ({"init": "random"}, r"fit: init must be 'time' or 'kmeans', got 'random'"),
    ({"reg_covar": -1.0}, r"fit: reg_covar must be a finite number >= 0, got -1.0"),
    ({"random_state": -3}, r"fit: random_state must be None or an integer in \[0, 2\*\*64\)"),
    ({"max_iter": 0}, r"fit: max_iter must be an integer >= 1, got 0"),
])
def test_bad_parameters_are_named(demos, params, message):
    with pytest.raises(tpgmm.InvalidInput, match=message):
        tpgmm.TaskParameterizedGMM(**params).fit(demos)


def test_from_skill_wraps_a_loaded_skill(fitted, demos, tmp_path):
    tpgmm.save_skill(tmp_path / "skill.json", fitted.skill_)
    again = tpgmm.TaskParameterizedGMM.from_skill(tpgmm.load_skill(tmp_path / "skill.json"))
    assert again.n_components == K and again.reg_covar == 1e-4
    assert np.array_equal(again.means_, fitted.means_)
    d = demos[0]
    assert np.array_equal(again.predict(d.frames, d.t), fitted.predict(d.frames, d.t))


# ---- errors -------------------------------------------------------------------------------------


def bad_frames(demo):
    """(frames, expected message) pairs for demo's time samples (T = 200, D = 2, P = 2)."""
    f1, f2 = demo.frames
    T = demo.T
    A = np.stack([f1.A, f2.A])
    b = np.stack([f1.b, f2.b])
    # The library's messages (the estimator converts through the C++ conversion every function
    # applies, python/bindings_core.cpp), frames numbered from 1 as everywhere in tpgmm.
    return [
        ([f1, (np.eye(3), np.zeros(3))], r"^predict frame 2: A is 3x3, expected 2x2$"),
        ([f1, (np.eye(2), np.zeros(3))], r"^predict frame 2: b has 3 entries, expected 2$"),
        ([(np.ones((2, 3)), np.zeros(2)), f2], r"^predict frame 1: A is 2x3, expected 2x2$"),
        ([f1], r"^predict: has 1 frames, expected 2$"),
        ([f1, f2, f1], r"^predict: has 3 frames, expected 2$"),
        ((A[:1], b[:1]), r"^predict: has 1 frames, expected 2$"),
        ((A, b[:, :1]), r"^predict: stacked frames A is \(2, 2, 2\) and b \(2, 1\), expected "
                        r"\(P, D, D\) and \(P, D\)$"),
        ((np.zeros((T - 1, 2, 2, 2)), np.zeros((T - 1, 2, 2))),
         r"^predict frame 1: has 199 samples, expected 1 \(constant\) or 200 \(one per time "
         r"sample\)$"),
        ((np.zeros((T, 2, 2, 3)), np.zeros((T, 2, 2))),
         r"^predict: per-sample stacked frames A is \(200, 2, 2, 3\) and b \(200, 2, 2\), "
         r"expected \(T, P, D, D\) and \(T, P, D\)$"),
        ([[f1] * (T - 1), f2], r"^predict frame 1: has 199 samples, expected 1 \(constant\)"),
        ([[f1, "x"], f2],
         r"^predict frame 1 sample 2: expected a Frame or an \(A, b\) pair \(D x D, D\), got "
         r"str$"),
        ([f1, 7], r"^predict frame 2: expected a Frame, an \(A, b\) pair"),
        ([f1, (np.full((2, 2), np.nan), np.zeros(2))],
         r"^predict frame 2: A has a non-finite entry$"),
        ([f1, (["a", "b"], np.zeros(2))], r"^predict frame 2: A must be an array of numbers, got "
                                          r"list$"),
        ([[f1] * (T - 1) + [(np.eye(3), np.zeros(3))], f2],
         r"^predict frame 1 sample 200: A is 3x3, expected 2x2$"),
        ([f1, (np.array([[1.0, 2.0], [2.0, 4.0]]), np.zeros(2))],
         r"^predict frame 2: A is singular"),
        (f1, r"^predict: frames must be a list with one entry per frame or a pair of stacked "
             r"arrays"),
        ([(np.zeros((0, 2, 2)), np.zeros((0, 2))), f2],
         r"^predict frame 1: has no samples \(stacked per-sample arrays with T = 0\)$"),
        ((np.zeros((0, 2, 2, 2)), np.zeros((0, 2, 2))), r"^predict frame 1: has no samples"),
    ]


def test_bad_frames_are_named_with_the_shapes(fitted, demos):
    d = demos[0]
    for frames, message in bad_frames(d):
        with pytest.raises(tpgmm.InvalidInput, match=message):
            fitted.predict(frames, d.t)
    with pytest.raises(ValueError):  # InvalidInput is a ValueError
        fitted.sample([d.frames[0]], d.t)
    with pytest.raises(tpgmm.InvalidInput, match=r"^sample frame 2: A is 3x3, expected 2x2$"):
        fitted.sample([d.frames[0], (np.eye(3), np.zeros(3))], d.t)
    with pytest.raises(tpgmm.InvalidInput, match=r"^predict: t is 200x1, expected a 1-D array"):
        fitted.predict(d.frames, np.asarray(d.t)[:, None])


def test_bad_demonstrations_are_named(fitted, demos):
    d = demos[0]
    with pytest.raises(tpgmm.InvalidInput,
                       match=r"^add: demos\[1\] frame 2: A is 3x3, expected 2x2$"):
        fitted.add([(d.t, d.y, [d.frames[0], (np.eye(3), np.zeros(3))])], method="direct")
    with pytest.raises(tpgmm.InvalidInput,
                       match=r"^score: demos\[1\]: y is 200x3, expected \(200, 2\)"):
        fitted.score([(d.t, np.zeros((200, 3)), d.frames)])
    with pytest.raises(tpgmm.InvalidInput, match=r"^fit: demos is empty"):
        tpgmm.TaskParameterizedGMM().fit([])
    with pytest.raises(tpgmm.InvalidInput, match=r"^fit: demos\[1\]: the dict has no 'frames'"):
        tpgmm.TaskParameterizedGMM().fit([{"t": d.t, "y": d.y}])


def test_use_before_fit_is_a_clear_error(demos):
    est = tpgmm.TaskParameterizedGMM(n_components=K)
    d = demos[0]
    assert issubclass(tpgmm.NotFittedError, ValueError)
    assert issubclass(tpgmm.NotFittedError, AttributeError)
    calls = {"predict": lambda: est.predict(d.frames, d.t),
             "reproduce": lambda: est.reproduce(d.frames, d.t),
             "sample": lambda: est.sample(d.frames, d.t),
             "score": lambda: est.score(demos), "bic": lambda: est.bic(demos),
             "error": lambda: est.error(demos), "add": lambda: est.add(demos, method="direct")}
    for name, call in calls.items():
        with pytest.raises(tpgmm.NotFittedError,
                           match=rf"^{name}: this TaskParameterizedGMM instance is not fitted "
                                 r"yet; call fit\(demos\) first"):
            call()
    with pytest.raises(AttributeError):
        est.weights_  # noqa: B018 -- fitted attributes exist only after fit, as in scikit-learn
