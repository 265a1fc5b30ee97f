"""The Python package against the C++ tool and the pbdlib references.

- the Python results equal the `tpgmm` tool's (same numbers, bit for bit) on the shared data;
- with pbdlib's init bins, the eq. 17 errors equal reference.json's "rms" to 1e-9 relative;
- bad input raises ValueError (tpgmm.InvalidInput) with the library's message;
- skills round-trip between Python and the tool;
- each incremental technique lowers the error on the added demonstration.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import tpgmm

# Options of `tpgmm fit` and the same options as Python keywords.
FIT_CASES = {
    "defaults": ([], {}),
    "open-last-bin": (["--open-last-bin"], {"close_last_bin": False}),
    "kmeans": (["--init", "kmeans", "--seed", "7"], {"init": "kmeans", "seed": 7}),
    "em-options": (["--reg", "1e-3", "--max-iter", "20", "--min-iter", "3", "--tol", "1e-6"],
                   {"reg": 1e-3, "max_iter": 20, "min_iter": 3, "tol": 1e-6}),
}


def model_from(d: dict) -> tpgmm.Model:
    return tpgmm.Model(d["priors"], d["mu"], d["sigma"])


def rel(a, b) -> float:
    return abs(a - b) / abs(b)


# ---- the package -------------------------------------------------------------------------------

def test_version_is_the_tools(cli):
    assert cli("--version").stdout.strip() == f"tpgmm {tpgmm.__version__}"


def test_exceptions_are_value_and_runtime_errors():
    assert issubclass(tpgmm.InvalidInput, ValueError)
    assert issubclass(tpgmm.NumericalError, RuntimeError)


def test_every_public_function_documents_shapes():
    for name in ["fit", "reproduce", "evaluate", "mean_euclidean_error", "moving_average",
                 "mean_log_likelihood", "add_generative", "add_by_model_addition",
                 "add_by_direct_update", "batch_refit", "eq13_objective",
                 "load_demonstrations"]:
        doc = getattr(tpgmm, name).__doc__
        assert doc and (" x " in doc), f"{name} does not state array shapes"
    for cls in [tpgmm.Frame, tpgmm.Demonstration, tpgmm.Model]:
        assert " x " in cls.__doc__


# ---- same numbers as the tool ------------------------------------------------------------------

@pytest.mark.parametrize("case", FIT_CASES)
def test_fit_and_evaluate_equal_the_tool(case, cli, tpgmm01, demos, tmp_path):
    args, kwargs = FIT_CASES[case]
    path = tpgmm01 / "demos.json"
    skill_path = tmp_path / "skill.json"
    cli("fit", path, "-k", 3, *args, "-o", skill_path, "-q")
    tool = json.loads(cli("evaluate", skill_path, path, "--format", "json").stdout)

    skill = tpgmm.fit(demos, K=3, **kwargs)
    errors = tpgmm.evaluate(skill, demos)
    assert [e.name for e in errors] == [d["name"] for d in tool["demos"]]
    assert [e.error for e in errors] == [d["error"] for d in tool["demos"]]  # bit for bit
    assert tpgmm.mean_error(errors) == tool["mean_error"]

    # The tool's skill, loaded in Python, is the same model bit for bit, with the same report.
    loaded = tpgmm.load_skill(skill_path)
    assert loaded.model == skill.model
    assert loaded.fit.iterations == skill.fit.iterations
    assert loaded.fit.loglik == skill.fit.loglik
    np.testing.assert_array_equal(loaded.fit.loglik_trace, skill.fit.loglik_trace)
    assert loaded.history[0].options == skill.history[0].options
    assert tpgmm.skill_to_json(loaded) == tpgmm.skill_to_json(skill)


def test_evaluate_with_smoothing_equals_the_tool(cli, tpgmm01, demos, tmp_path):
    path = tpgmm01 / "demos.json"
    cli("fit", path, "-k", 3, "-o", tmp_path / "s.json", "-q")
    tool = json.loads(cli("evaluate", tmp_path / "s.json", path, "--smooth", 2,
                          "--format", "json").stdout)
    errors = tpgmm.evaluate(tpgmm.fit(demos, K=3), demos, smooth=2)
    assert [e.error for e in errors] == [d["error"] for d in tool["demos"]]


def test_reproduce_equals_the_tool(cli, tpgmm01, demos, tmp_path):
    path = tpgmm01 / "demos.json"
    cli("fit", path, "-k", 3, "-o", tmp_path / "s.json", "-q")
    cli("reproduce", tmp_path / "s.json", path, "-o", tmp_path / "traj.json")
    tool = json.loads((tmp_path / "traj.json").read_text())["trajectories"]
    skill = tpgmm.fit(demos, K=3)
    for d, traj in zip(demos, tool):
        mean, sigma = tpgmm.reproduce(skill, d.frames, d.t)
        assert traj["name"] == d.name
        assert mean.shape == (d.T, d.D) and sigma.shape == (d.T, d.D, d.D)
        np.testing.assert_array_equal(mean, np.array(traj["mean"]))
        np.testing.assert_array_equal(sigma, np.array(traj["sigma"]))


# ---- the pbdlib reference ----------------------------------------------------------------------

def test_errors_match_the_reference_rms(reference, demos):
    # reference.json was made by pbdlib, whose time bins leave the samples at t_max out.
    skill = tpgmm.fit(demos, K=3, close_last_bin=False)
    errors = {e.name: e.error for e in tpgmm.evaluate(skill, demos)}
    for r in reference["rms"]:
        assert rel(errors[r["demo"]], r["value"]) < 1e-9, r["demo"]
    assert skill.fit.iterations == reference["iterations"]
    assert skill.model.is_approx(model_from(reference["final_model"]), 1e-12)
    np.testing.assert_allclose(skill.fit.loglik_trace, reference["loglik_trace"], rtol=1e-12)
    assert rel(skill.fit.loglik, reference["final_model_loglik"]) < 1e-12


def test_reproductions_match_the_reference(reference, demos):
    skill = tpgmm.fit(demos, K=3, close_last_bin=False)
    reg = reference["settings"]["diagRegFact"]
    for r in reference["reproductions"]:
        frames = [(f["A"], f["b"]) for f in r["frames"]]
        mean, sigma = tpgmm.reproduce(skill, frames, r["t"])
        np.testing.assert_allclose(mean, r["mean"], rtol=0, atol=1e-10)
        # pbdlib's GMR.m adds diagRegFact * I to its covariance; ours has no added term.
        expected = np.array(r["sigma"]) - reg * np.eye(2)
        np.testing.assert_allclose(sigma, expected, rtol=1e-9, atol=1e-14)


def test_model_from_reference_arrays_round_trips(reference):
    m = model_from(reference["final_model"])
    assert (m.K, m.P, m.D) == (3, 2, 2)
    assert m.mu.shape == (2, 3, 3) and m.sigma.shape == (2, 3, 3, 3)
    np.testing.assert_array_equal(m.mu, reference["final_model"]["mu"])
    np.testing.assert_array_equal(m.sigma, reference["final_model"]["sigma"])
    assert tpgmm.Model(m.priors, m.mu, m.sigma) == m


# ---- the functions agree with each other and with numpy ----------------------------------------

def test_error_is_eq17_and_what_evaluate_reports(demos):
    skill = tpgmm.fit(demos, K=3)
    d = demos[1]
    mean, sigma = tpgmm.reproduce(skill, d.frames, d.t, covariance=False)
    assert sigma is None
    e = tpgmm.error(mean, d.y)
    assert e == tpgmm.evaluate(skill, [d])[0].error
    assert e == pytest.approx(np.mean(np.linalg.norm(mean - d.y, axis=1)), rel=1e-14)


def test_moving_average_is_causal_and_shortened_at_the_start():
    y = np.arange(12.0).reshape(6, 2) ** 2
    out = tpgmm.moving_average(y, 3)
    expected = np.array([y[max(0, k - 2):k + 1].mean(axis=0) for k in range(6)])
    np.testing.assert_allclose(out, expected, rtol=1e-15)
    np.testing.assert_array_equal(tpgmm.moving_average(y, 1), y)


def test_smoothed_reproduction_is_the_moving_average_of_the_raw_one(demos):
    skill = tpgmm.fit(demos, K=3)
    d = demos[0]
    raw, _ = tpgmm.reproduce(skill, d.frames, d.t)
    smooth, _ = tpgmm.reproduce(skill, d.frames, d.t, smooth=2)
    np.testing.assert_allclose(smooth, tpgmm.moving_average(raw, 2), rtol=1e-13)


def test_mean_log_likelihood_is_the_fit_reports(demos):
    skill = tpgmm.fit(demos, K=3)
    assert tpgmm.mean_log_likelihood(skill, demos) == pytest.approx(skill.fit.loglik, rel=1e-13)
    assert tpgmm.mean_log_likelihood(skill.model, demos) == tpgmm.mean_log_likelihood(skill, demos)


def test_eq13_objective_is_the_squared_error_of_the_reproductions(demos):
    skill = tpgmm.fit(demos[:3], K=3)
    expected = 0.0
    for d in demos:
        mean, _ = tpgmm.reproduce(skill, d.frames, d.t, covariance=False)
        expected += np.sum((mean - d.y) ** 2) / d.T
    assert tpgmm.eq13_objective(skill, demos) == pytest.approx(expected, rel=1e-13)


def test_frames_in_every_accepted_form_give_the_same_reproduction(demos):
    skill = tpgmm.fit(demos, K=3)
    d = demos[2]
    T = d.T
    pairs = [(np.asarray(f.A), np.asarray(f.b)) for f in d.frames]
    as_lists = [(f.A.tolist(), f.b.tolist()) for f in d.frames]
    per_sample = [[f] * T for f in d.frames]
    stacked = [(np.repeat(A[None], T, axis=0), np.repeat(b[None], T, axis=0)) for A, b in pairs]
    reference_mean, reference_sigma = tpgmm.reproduce(skill, d.frames, d.t)
    for frames in (pairs, as_lists):
        mean, sigma = tpgmm.reproduce(skill, frames, d.t)
        np.testing.assert_array_equal(mean, reference_mean)
        np.testing.assert_array_equal(sigma, reference_sigma)
    a_mean, a_sigma = tpgmm.reproduce(skill, per_sample, d.t)
    b_mean, b_sigma = tpgmm.reproduce(skill, stacked, d.t)
    np.testing.assert_array_equal(a_mean, b_mean)
    np.testing.assert_array_equal(a_sigma, b_sigma)
    np.testing.assert_allclose(a_mean, reference_mean, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a_sigma, reference_sigma, rtol=1e-12, atol=1e-14)


def test_moving_per_sample_frames_reproduce_as_the_products_written_out(
        demos, moving_frames, gmr_written_out):
    """Equal per-sample tracks are collapsed to one constant frame by the library, so the test
    above never runs the per-sample path. Here every sample has its own frame (both frames move),
    given as lists of Frames, lists of (A, b) pairs and stacked arrays: the three are identical bit
    for bit and equal the products of Gaussians and GMR computed in numpy sample by sample
    (conftest.py). Tolerance 1e-11 absolute: O(1) positions and covariances, 3 x 3 inversions and
    the raw-moment covariance (one digit of cancellation); measured ~1e-14."""
    skill = tpgmm.fit(demos, K=3)
    d = demos[2]
    pairs = moving_frames(d)
    frames = [[tpgmm.Frame(A, b) for A, b in track] for track in pairs]
    stacked = [(np.stack([A for A, _ in track]), np.stack([b for _, b in track]))
               for track in pairs]
    mean, sigma = tpgmm.reproduce(skill, frames, d.t)
    for other in (pairs, stacked):
        m, s = tpgmm.reproduce(skill, other, d.t)
        np.testing.assert_array_equal(m, mean)
        np.testing.assert_array_equal(s, sigma)
    ref_mean, ref_sigma = gmr_written_out(skill.model, pairs, d.t)
    assert np.abs(mean - ref_mean).max() <= 1e-11
    assert np.abs(sigma - ref_sigma).max() <= 1e-11
    # The frames do move the reproduction (measured ~5e-2): a per-sample path that kept each
    # track's first frame would fail the comparison above.
    still, _ = tpgmm.reproduce(skill, d.frames, d.t)
    assert np.abs(mean - still).max() > 1e-3


def test_moving_frames_reproduce_sample_by_sample(demos):
    skill = tpgmm.fit(demos, K=3)
    d = demos[0]
    t = d.t[::20]
    A0, b0 = np.asarray(d.frames[1].A), np.asarray(d.frames[1].b)
    moving = [d.frames[0],
              [tpgmm.Frame(A0, b0 + 0.05 * k * np.array([1.0, -0.5])) for k in range(t.size)]]
    mean, sigma = tpgmm.reproduce(skill, moving, t)
    for k in range(t.size):
        at_k = [moving[0], moving[1][k]]
        m_k, s_k = tpgmm.reproduce(skill, at_k, t[k:k + 1])
        np.testing.assert_allclose(mean[k], m_k[0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(sigma[k], s_k[0], rtol=1e-12, atol=1e-14)


def test_per_sample_frames_fit_like_constant_ones(demos):
    moving = [tpgmm.Demonstration(d.name, d.t, d.y, [[f] * d.T for f in d.frames])
              for d in demos]
    assert isinstance(moving[0].frames[0], list) and len(moving[0].frames[0]) == demos[0].T
    a = tpgmm.fit(demos, K=3)
    b = tpgmm.fit(moving, K=3)
    assert b.model.is_approx(a.model, 1e-12)


def test_arrays_are_read_only_views(demos):
    d = demos[0]
    assert not d.y.flags.writeable and not d.t.flags.writeable
    assert np.shares_memory(d.y, d.y)  # two reads, one buffer: a view, not a copy
    with pytest.raises(ValueError):
        d.y[0, 0] = 1.0
    skill = tpgmm.fit(demos, K=3)
    assert np.shares_memory(skill.model.priors, skill.model.priors)
    assert skill.model.priors.sum() == pytest.approx(1.0, abs=1e-12)


def test_demonstration_from_numpy_and_back(demos):
    d = demos[3]
    y = np.ascontiguousarray(d.y)  # C order in, as numpy users make them
    copy = tpgmm.Demonstration("copy", list(d.t), y, [(f.A, f.b) for f in d.frames])
    assert (copy.T, copy.D, copy.P) == (200, 2, 2)
    np.testing.assert_array_equal(copy.y, d.y)
    np.testing.assert_array_equal(copy.t, d.t)
    assert copy.frames == d.frames
    assert repr(copy) == "Demonstration('copy', T=200, D=2, P=2)"


def test_demonstrations_round_trip_through_json(demos, tmp_path):
    path = tmp_path / "demos.json"
    tpgmm.save_demonstrations(path, demos)
    again = tpgmm.load_demonstrations(path)
    for a, b in zip(demos, again):
        assert a.name == b.name and a.frames == b.frames
        np.testing.assert_array_equal(a.y, b.y)
        np.testing.assert_array_equal(a.t, b.t)
    text = tpgmm.demonstrations_to_json(demos)
    assert tpgmm.demonstrations_to_json(tpgmm.demonstrations_from_json(text)) == text


def test_the_gil_is_released_during_a_long_fit(demos):
    """A Python thread counts while a long fit runs in the main thread. With the GIL released
    (py::gil_scoped_release around the C++ call) it keeps counting at its own pace; with the GIL
    held it cannot run at all until the call returns (a C++ call never reaches the interpreter's
    switch points). Its pace is measured first, for CALIBRATION_S with the main thread asleep;
    during the fit it must reach at least a fifth of that pace. Measured (2 cores, other builds
    running): 0.43 of the pace with the release (Release build, a fuzzer busy on the other core),
    0.008 with the GIL held (py::gil_scoped_release taken out of the fit binding by hand, ASan
    build), so 0.2 leaves room for a loaded machine on either side."""
    copies = [tpgmm.Demonstration(f"{d.name}-{c}", d.t, d.y, d.frames)
              for c in range(40) for d in demos]
    count, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        time.sleep(0.05)  # the thread is running
        c0, t0 = count[0], time.perf_counter()
        time.sleep(CALIBRATION_S)
        pace = (count[0] - c0) / (time.perf_counter() - t0)
        c0, t0 = count[0], time.perf_counter()
        tpgmm.fit(copies, K=6, min_iter=60, max_iter=61, tol=0.0, threads=1)
        during, seconds = count[0] - c0, time.perf_counter() - t0
    finally:
        stop.set()
        spinner.join()
    share = during / (pace * seconds)
    print(f"GIL: the counting thread ran at {share:.3f} of its pace during a {seconds:.3f} s fit")
    assert seconds > 0.1, "the fit is too short to tell"
    assert share > 0.2, (f"the counting thread ran at {share:.3f} of its pace during the fit: "
                         "the GIL was held")


CALIBRATION_S = 0.3


def test_threads_agree(demos):
    expected = tpgmm.fit(demos, K=4).model
    results = [None] * 4

    def work(n):
        results[n] = tpgmm.fit(demos, K=4).model

    threads = [threading.Thread(target=work, args=(n,)) for n in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert all(m == expected for m in results)


# ---- bad input ---------------------------------------------------------------------------------

def test_k_larger_than_the_samples_is_the_tools_message(cli, tpgmm01, demos, tmp_path):
    with pytest.raises(ValueError) as err:
        tpgmm.fit(demos, K=1000)
    assert isinstance(err.value, tpgmm.InvalidInput)
    message = str(err.value)
    assert message == "K = 1000 is larger than the number of samples (800)"
    path = tpgmm01 / "demos.json"
    tool = cli("fit", path, "-k", 1000, "-o", tmp_path / "x.json", check=False)
    assert tool.returncode == 2
    assert tool.stderr.strip() == f"tpgmm: error: {path}: {message}"


def test_loading_a_non_skill_is_the_tools_message(cli, tpgmm01):
    path = tpgmm01 / "demos.json"
    with pytest.raises(ValueError) as err:
        tpgmm.load_skill(path)
    assert str(err.value) == (f"{path}: unknown format 'tpgmm.demonstrations' "
                              "(expected 'tpgmm.skill')")
    tool = cli("info", path, "--format", "json", check=False)
    assert tool.returncode == 2
    assert tool.stderr.strip() == f"tpgmm: error: {err.value}"


def test_missing_file_is_a_value_error(tmp_path):
    with pytest.raises(ValueError, match="nope.json"):
        tpgmm.load_demonstrations(tmp_path / "nope.json")


def raises(fn, message: str):
    """fn() raises tpgmm.InvalidInput (a ValueError) with exactly this message."""
    with pytest.raises(ValueError) as err:
        fn()
    assert isinstance(err.value, tpgmm.InvalidInput)
    assert str(err.value) == message


def test_wrong_y_shapes(demos):
    d = demos[0]
    frames = d.frames
    raises(lambda: tpgmm.Demonstration("bad", d.t, np.asarray(d.y).T, frames),
           "demo 'bad': y is 2x200 for 200 time samples; expected T x D, one sample per row "
           "(is it transposed?)")
    raises(lambda: tpgmm.Demonstration("bad", d.t, np.asarray(d.y)[:, 0], frames),
           "demo 'bad': y must be a 2-D array (rows x columns), got a 1-D array of shape (200,)")
    raises(lambda: tpgmm.Demonstration("bad", d.t, np.zeros((200, 2, 1)), frames),
           "demo 'bad': y must be a 2-D array (rows x columns), got a 3-D array of shape "
           "(200, 2, 1)")
    raises(lambda: tpgmm.Demonstration("bad", d.t, "text", frames),
           "demo 'bad': y must be an array of numbers, got str")
    # A demonstration that is valid alone but has another D than the first one: the library's
    # check of the set names it.
    y3 = np.hstack([d.y, d.y[:, :1]])
    three = tpgmm.Demonstration("three", d.t, y3, [(np.eye(3), np.zeros(3))] * 2)
    raises(lambda: tpgmm.fit([demos[1], three], K=3),
           "demo 'three': y is 200x3, expected 200x2 (T x dim)")


def test_nan_in_y(demos):
    d = demos[0]
    y = np.array(d.y)
    y[5, 1] = np.nan
    with pytest.raises(ValueError, match=r"^demo 'nan': y\[6\] has a non-finite value$"):
        tpgmm.Demonstration("nan", d.t, y, d.frames)
    y[5, 1] = np.inf
    with pytest.raises(tpgmm.InvalidInput, match=r"^demo 'inf': y\[6\] has a non-finite"):
        tpgmm.Demonstration("inf", d.t, y, d.frames)


def test_bad_times_are_the_tools_message(cli, tpgmm01, demos, tmp_path):
    d = demos[1]
    t = np.array(d.t)
    t[10] = t[9]
    with pytest.raises(ValueError) as err:
        tpgmm.Demonstration(d.name, t, d.y, d.frames)
    assert str(err.value).startswith("demo 'demo02': time not increasing at sample 11")
    # The same demonstration in a file: the tool's reader prefixes the path to the same message.
    data = json.loads((tpgmm01 / "demos.json").read_text())
    data["demos"][1]["t"] = t.tolist()
    path = tmp_path / "bad-times.json"
    path.write_text(json.dumps(data))
    tool = cli("fit", path, "-k", 3, "-o", tmp_path / "x.json", check=False)
    assert tool.returncode == 2
    assert tool.stderr.strip() == f"tpgmm: error: {path}: {err.value}"
    with pytest.raises(ValueError) as loading:
        tpgmm.load_demonstrations(path)
    assert str(loading.value) == f"{path}: {err.value}"


def test_bad_frames(demos):
    d = demos[0]
    singular = (np.array([[1.0, 2.0], [2.0, 4.0]]), np.zeros(2))
    with pytest.raises(ValueError, match=r"^demo 'x' frame 2: A is singular"):
        tpgmm.Demonstration("x", d.t, d.y, [d.frames[0], singular])
    raises(lambda: tpgmm.Demonstration("x", d.t, d.y, [d.frames[0], (np.eye(3), np.zeros(3))]),
           "demo 'x' frame 2: A is 3x3, expected 2x2")
    raises(lambda: tpgmm.Demonstration("x", d.t, d.y, d.frames[0]),
           "demo 'x': frames must be a list with one entry per frame or a pair of stacked "
           "arrays A (P, D, D), b (P, D), got Frame")
    raises(lambda: tpgmm.Demonstration("x", d.t, d.y, [d.frames[0], [d.frames[1]] * 7]),
           "demo 'x' frame 2: has 7 samples, expected 1 (constant) or 200 (one per time sample)")
    raises(lambda: tpgmm.Demonstration("x", d.t, d.y, [d.frames[0], 3.0]),
           "demo 'x' frame 2: expected a Frame, an (A, b) pair (D x D, D), stacked arrays "
           "(T x D x D, T x D) or a list of T frames, got float")
    raises(lambda: tpgmm.Frame(np.ones((3, 2)), np.zeros(3)),
           "Frame: A is 3x2, expected a square D x D matrix")
    raises(lambda: tpgmm.Frame(np.eye(2), np.zeros(3)),
           "Frame: b has 3 entries, expected 2 (A is 2x2)")


def test_bad_reproduction_and_options(demos):
    skill = tpgmm.fit(demos, K=3)
    d = demos[0]
    raises(lambda: tpgmm.reproduce(skill, d.frames[:1], d.t),
           "reproduction: has 1 frames, expected 2")
    raises(lambda: tpgmm.reproduce(skill, d.frames, d.t, smooth=0),
           "option smooth (moving-average window) must be at least 1 (got 0)")
    raises(lambda: tpgmm.fit(demos, K=0), "option K must be at least 1 (got 0)")
    raises(lambda: tpgmm.fit(demos, K=3, init="random"),
           "option init must be 'time' or 'kmeans' (got 'random')")
    raises(lambda: tpgmm.add_by_model_addition(skill, demos, optimizer="cobyla"),
           "unknown optimizer 'cobyla' (expected neldermead, sbplx, bobyqa or lbfgs)")
    raises(lambda: tpgmm.add_by_direct_update(skill, demos[:1]),
           "demo 'demo01': name already in the skill's memory or given twice; rename it")
    raises(lambda: tpgmm.fit([], K=3), "no demonstrations: the list is empty")
    raises(lambda: tpgmm.error(np.zeros((3, 2)), np.zeros((4, 2))),
           "eq. 17: reproduction is 3x2, demonstration 4x2")
    raises(lambda: tpgmm.Model([0.5, 0.5], np.zeros((1, 2, 3)), np.zeros((1, 2, 3))),
           "Model: sigma must be a 4-D array (P x K x (1+D) x (1+D)), got a 3-D array of shape "
           "(1, 2, 3)")
    with pytest.raises(TypeError):
        tpgmm.fit(demos, K=3, unknown_option=1)


def test_numerical_failure_is_a_runtime_error():
    # A coordinate that never moves, without regularisation: singular covariances.
    y = np.zeros((50, 2))
    y[:, 0] = np.linspace(0.0, 1.0, 50)
    d = tpgmm.Demonstration("flat", np.arange(50.0), y, [(np.eye(2), np.zeros(2))])
    with pytest.raises(tpgmm.NumericalError, match="not positive definite"):
        tpgmm.fit([d], K=2, reg=0.0, init_reg=0.0)


# ---- skills between Python and the tool --------------------------------------------------------

def test_skill_saved_in_python_is_read_by_the_tool(cli, demos, tmp_path):
    skill = tpgmm.fit(demos, K=3)
    path = tmp_path / "py-skill.json"
    tpgmm.save_skill(path, skill)
    info = json.loads(cli("info", path, "--format", "json").stdout)
    assert info["K"] == 3 and info["frames"] == 2 and info["dim"] == 2
    assert info["iterations"] == skill.fit.iterations
    assert info["converged"] == skill.fit.converged
    assert info["stop"] == skill.fit.stop
    assert info["loglik"] == skill.fit.loglik
    assert info["reg"] == skill.fit.reg
    assert info["sample_count"] == skill.memory.sample_count == 800
    assert info["memory_demos"] == 4
    assert info["memory_demo_names"] == [d.name for d in skill.memory.demos]
    assert info["history"] == [h.op for h in skill.history] == ["fit"]


def test_skill_round_trips_in_python(demos, tmp_path):
    skill = tpgmm.fit(demos, K=3)
    tpgmm.save_skill(tmp_path / "s.json", skill)
    tpgmm.save_skill(tmp_path / "s.json", skill)  # atomic replace of an existing file
    loaded = tpgmm.load_skill(str(tmp_path / "s.json"))
    assert loaded.model == skill.model
    assert loaded.memory.sample_count == skill.memory.sample_count
    for a, b in zip(loaded.memory.demos, skill.memory.demos):
        assert a.name == b.name and a.frames == b.frames
        np.testing.assert_array_equal(a.t, b.t)
    text = tpgmm.skill_to_json(skill)
    assert tpgmm.skill_to_json(tpgmm.skill_from_json(text)) == text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]  # no temporary left


# ---- the incremental techniques ----------------------------------------------------------------

TECHNIQUES = {
    "generative": (tpgmm.add_generative, "generative"),
    "addition": (tpgmm.add_by_model_addition, "addition"),
    "direct": (tpgmm.add_by_direct_update, "direct"),
}


@pytest.fixture(scope="module")
def tpgmr01_split(tpgmr01):
    demos = tpgmm.load_demonstrations(tpgmr01 / "demos.json")
    assert [d.name for d in demos] == ["demo01", "demo02", "demo03", "demo04"]
    return demos[:3], demos[3:]


@pytest.mark.parametrize("technique", TECHNIQUES)
def test_each_technique_lowers_the_error_on_the_added_demo(technique, tpgmr01_split):
    old, new = tpgmr01_split
    skill = tpgmm.fit(old, K=3)
    before = tpgmm.evaluate(skill, new)[0].error
    add, method = TECHNIQUES[technique]
    result = add(skill, new)
    after = tpgmm.evaluate(result.skill, new)[0].error
    assert after < before, f"{technique}: eq. 17 on demo04 {before} -> {after}"
    assert after < 0.5 * before

    added, report = result  # unpacks as (skill, report)
    assert report.method == method and report.demos_added == 1 and report.seconds >= 0
    assert [d.name for d in added.memory.demos] == ["demo01", "demo02", "demo03", "demo04"]
    assert added.history[-1].op == "add"
    assert added.history[-1].options["method"] == method
    # The input skill is unchanged.
    assert skill.memory.sample_count == 600 and len(skill.history) == 1


def test_batch_refit_is_the_fit_of_all_demos(tpgmr01_split):
    old, new = tpgmr01_split
    result = tpgmm.batch_refit(old, new, K=3)
    assert result.report.method == "batch"
    assert result.skill.model == tpgmm.fit(old + new, K=3).model
    before = tpgmm.evaluate(tpgmm.fit(old, K=3), new)[0].error
    assert tpgmm.evaluate(result.skill, new)[0].error < before


def test_model_addition_reports_the_eq13_objective(tpgmr01_split):
    old, new = tpgmr01_split
    skill = tpgmm.fit(old, K=3)
    report = tpgmm.add_by_model_addition(skill, new).report
    assert report.eq13["after"] < report.eq13["before"]
    assert report.eq13["converged"] and report.eq13["evaluations"] > 0
    budget = tpgmm.add_by_model_addition(skill, new, max_evaluations=50).report
    assert not budget.eq13["converged"] and budget.eq13["evaluations"] >= 50


@pytest.mark.parametrize("technique", TECHNIQUES)
def test_each_technique_equals_the_tools_add(technique, cli, tpgmr01_split, tmp_path):
    old, new = tpgmr01_split
    tpgmm.save_demonstrations(tmp_path / "old.json", old)
    tpgmm.save_demonstrations(tmp_path / "new.json", new)
    cli("fit", tmp_path / "old.json", "-k", 3, "-o", tmp_path / "old-skill.json", "-q")
    cli("add", tmp_path / "old-skill.json", tmp_path / "new.json", "--method", technique,
        "-o", tmp_path / "added.json", "-q")
    tool = tpgmm.load_skill(tmp_path / "added.json")
    skill = tpgmm.load_skill(tmp_path / "old-skill.json")
    ours = TECHNIQUES[technique][0](skill, new).skill
    assert ours.model == tool.model
    assert ours.memory.sample_count == tool.memory.sample_count


def test_incremental_options_are_keywords(tpgmr01_split):
    old, new = tpgmr01_split
    skill = tpgmm.fit(old, K=3)
    a = tpgmm.add_generative(skill, new, smooth=1, reg=1e-3, max_iter=10).skill
    assert a.fit.reg == 1e-3 and a.fit.iterations <= 9
    assert a.history[-1].options["smooth"] == 1
    b = tpgmm.add_by_model_addition(skill, new, f1=0.7, optimizer="sbplx",
                                    max_evaluations=500).skill
    assert b.history[-1].options["f1"] == 0.7
    assert b.history[-1].options["optimizer"] == "sbplx"
    c = tpgmm.add_by_direct_update(skill, new, reg=1e-3, min_iter=2, tol=1e-4).skill
    assert c.fit.reg == 1e-3 and c.memory.sample_count == 800
    with pytest.raises(TypeError):
        tpgmm.add_generative(skill, new, 2)  # options are keyword-only


def test_model_addition_progress_can_stop_it(tpgmr01_split):
    old, new = tpgmr01_split
    skill = tpgmm.fit(old, K=6)  # 72 weights: Nelder-Mead takes minutes, the test 1.5 s
    calls = []

    class Enough(Exception):
        pass

    def progress(evaluations, best, seconds):
        calls.append((evaluations, best, seconds))
        if len(calls) == 2:
            raise Enough("enough")

    with pytest.raises(Enough, match="enough"):
        tpgmm.add_by_model_addition(skill, new, optimizer="neldermead", ftol_rel=0.0,
                                    xtol_rel=0.0, max_evaluations=10_000_000, progress=progress)
    assert len(calls) == 2
    (e1, b1, s1), (e2, b2, s2) = calls
    assert 0 < e1 < e2 and b2 <= b1 and 1.0 < s1 < s2
    raises(lambda: tpgmm.add_by_model_addition(skill, new, progress=3),
           "model addition: option progress must be callable or None")


def test_ctrl_c_interrupts_a_model_addition(tpgmr01):
    # SIGINT to a Python process inside a long model addition: KeyboardInterrupt within a second.
    # The child installs Python's handler itself: a shell without job control (ctest in the
    # background) starts it with SIGINT ignored, which Python would otherwise keep.
    code = f"""
import signal, time, tpgmm
signal.signal(signal.SIGINT, signal.default_int_handler)
demos = tpgmm.load_demonstrations({str(tpgmr01 / "demos.json")!r})
skill = tpgmm.fit(demos[:3], K=6)
print("start", flush=True)
t0 = time.time()
try:
    tpgmm.add_by_model_addition(skill, demos[3:], optimizer="neldermead", ftol_rel=0.0,
                                xtol_rel=0.0, max_evaluations=10**9)
except KeyboardInterrupt:
    print("interrupted", round(time.time() - t0, 1), flush=True)
"""
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "start"
        time.sleep(1.5)
        child.send_signal(signal.SIGINT)
        out, _ = child.communicate(timeout=120)
    finally:
        child.kill()
        child.wait()
    assert out.startswith("interrupted"), out
    # Measured 1.5-2.0 s on an idle machine (Release and the ASan module), 18.6 s in the ASan
    # stage beside the browser test (the 2 cores starved). Without the check the addition runs on
    # (more than 120 s in Release: ftol and xtol 0, 1e9 evaluations), so 60 s still tells the two
    # apart on a loaded machine.
    assert float(out.split()[1]) < 60.0


def test_model_addition_grow_keeps_the_bic_choice_and_records_it(tpgmr01_split):
    # grow=True through every Python path: the function's keyword, the registry's tpgmm.add and
    # the estimator; each gives the same skill, with the K the report's BIC table chose (the
    # lowest BIC among K' = K..2K), recorded in the history.
    old, new = tpgmr01_split
    skill = tpgmm.fit(old, K=3)
    result = tpgmm.add_by_model_addition(skill, new, grow=True)
    g = result.report.grow
    assert g is not None and g["K_before"] == 3
    assert [c["K"] for c in g["candidates"]] == [3, 4, 5, 6]
    fitted = [c for c in g["candidates"] if "bic" in c]
    assert g["K_after"] == min(fitted, key=lambda c: c["bic"])["K"]
    assert result.skill.model.K == g["K_after"]
    assert g["samples"] == 800  # 3 replayed + 1 new demonstration of 200 samples
    for c in fitted:  # BIC = -2 N loglik + parameters ln N, parameters by hand (P = 2, D = 2)
        assert c["parameters"] == (c["K"] - 1) + c["K"] * 2 * (3 + 6)
        assert c["bic"] == pytest.approx(-2 * 800 * c["loglik"] + c["parameters"] * np.log(800),
                                         rel=1e-9)
    h = result.skill.history[-1].options
    assert h["grow"] is True and h["K_before"] == 3 and h["K_after"] == g["K_after"]
    assert tpgmm.add(skill, new, "addition", grow=True).skill.model == result.skill.model
    assert tpgmm.add_by_model_addition(skill, new).report.grow is None
    est = tpgmm.TaskParameterizedGMM(n_components=3).fit(old)
    est.add(new, method="addition", grow=True)
    assert est.skill_.model == result.skill.model
    assert len(est.weights_) == g["K_after"]
    kept = [c for c in g["candidates"] if c["K"] == g["K_after"]][0]
    assert est.n_parameters() == kept["parameters"]  # the estimator counts the grown K
    grow = [o for t in tpgmm.techniques() if t["name"] == "addition" for o in t["options"]
            if o["name"] == "grow"]
    assert grow and grow[0]["default"] is False
