"""The Riemannian TP-GMM from Python (issue 12): geometry="riemannian" on tpgmm.fit and the
estimator, the RiemannianSkill through reproduce / evaluate / evaluate_pose / the additions /
the skill files, and Demonstration.space.

References: the `tpgmm` tool of the same build (fit, reproduce and evaluate on a riemannian
skill: the same library code path, so 1e-12 allows only for the text round trip, which is exact
at %.17g), and invariants (unit quaternions to 1e-12, the EM's reported log-likelihood of the
returned model, bit-for-bit file round trips).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import tpgmm
from conftest import REPO

K = 3


def quaternion_norms(mean: np.ndarray) -> np.ndarray:
    """|q| of the S3 part of a sleeve state [x y z qx qy qz qw] (T x 7)."""
    assert mean.shape[1] == 7
    return np.linalg.norm(mean[:, 3:7], axis=1)


@pytest.fixture(scope="module")
def sleeve():
    return tpgmm.make_sleeve()


@pytest.fixture(scope="module")
def learn(sleeve):
    return [d for d in sleeve.demos if d.name in sleeve.learn]


@pytest.fixture(scope="module")
def added(sleeve):
    return [d for d in sleeve.demos if d.name in sleeve.add]


@pytest.fixture(scope="module")
def skill(learn):
    return tpgmm.fit(learn, K, geometry="riemannian")


@pytest.fixture()
def learn_file(tmp_path, learn):
    path = tmp_path / "learn.json"
    tpgmm.save_demonstrations(path, learn)
    assert json.loads(path.read_text())["space"] == ["R3", "S3"]
    return path


def max_rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


# ---- the types ---------------------------------------------------------------------------------


def test_fit_returns_a_riemannian_skill(skill, learn):
    assert isinstance(skill, tpgmm.RiemannianSkill) and skill.geometry == "riemannian"
    m = skill.model
    assert isinstance(m, tpgmm.ManifoldModel)
    assert m.space == ["R3", "S3"] and (m.K, m.P, m.D, m.d) == (K, 3, 7, 6)
    assert m.priors.shape == (K,) and m.mu.shape == (3, K, 8) and m.sigma.shape == (3, K, 7, 7)
    assert abs(m.priors.sum() - 1) < 1e-12
    # means on the manifold: unit quaternions; covariances symmetric positive definite
    assert np.max(np.abs(np.linalg.norm(m.mu[:, :, 4:8], axis=2) - 1)) < 1e-9
    assert np.max(np.abs(m.sigma - np.swapaxes(m.sigma, 2, 3))) <= 1e-12 * np.max(np.abs(m.sigma))
    assert np.all(np.linalg.eigvalsh(m.sigma) > 0)
    assert skill.memory.sample_count == sum(d.T for d in learn)
    assert [r.name for r in skill.memory.demos] == [d.name for d in learn]
    assert skill.history[0].op == "fit"
    assert "RiemannianSkill(K=3, P=3, space=['R3', 'S3']" in repr(skill)
    # the Euclidean default is unchanged: a Skill, and the same one as without the keyword
    e = tpgmm.fit(learn, K, geometry="euclidean")
    assert isinstance(e, tpgmm.Skill) and e.geometry == "euclidean"
    assert e.model == tpgmm.fit(learn, K).model


def test_fit_equals_the_tool(cli, skill, learn_file, tmp_path):
    out = tmp_path / "skill.json"
    cli("fit", learn_file, "-k", K, "--geometry", "riemannian", "-o", out, "-q")
    ref = json.loads(out.read_text())
    assert ref["geometry"] == "riemannian" and ref["space"] == ["R3", "S3"]
    assert max_rel(skill.model.priors, ref["model"]["priors"]) <= 1e-12
    assert max_rel(skill.model.mu, ref["model"]["mu"]) <= 1e-12
    assert max_rel(skill.model.sigma, ref["model"]["sigma"]) <= 1e-12
    assert skill.fit.iterations == ref["fit"]["iterations"]
    # and the tool's file loads as a RiemannianSkill with those numbers
    loaded = tpgmm.load_skill(out)
    assert isinstance(loaded, tpgmm.RiemannianSkill)
    assert max_rel(loaded.model.sigma, skill.model.sigma) <= 1e-12


def test_threads_and_kmeans_are_the_librarys_refusals(learn):
    with pytest.raises(tpgmm.InvalidInput, match="threads must be 1"):
        tpgmm.fit(learn, K, geometry="riemannian", threads=2)
    with pytest.raises(tpgmm.InvalidInput):
        tpgmm.fit(learn, K, geometry="riemannian", init="kmeans")
    with pytest.raises(tpgmm.InvalidInput, match="geometry"):
        tpgmm.fit(learn, K, geometry="spherical")


# ---- reproduce / evaluate ----------------------------------------------------------------------


def test_every_reproduced_quaternion_is_unit(skill, sleeve):
    for d in sleeve.demos:  # learned, added and distant task parameters
        mean, sigma = tpgmm.reproduce(skill, d.frames, d.t)
        assert mean.shape == (d.T, 7) and sigma.shape == (d.T, 6, 6)
        assert np.max(np.abs(quaternion_norms(mean) - 1)) <= 1e-12, d.name
        assert np.max(np.abs(sigma - np.swapaxes(sigma, 1, 2))) <= 1e-12 * np.max(np.abs(sigma))
        smoothed, none = tpgmm.reproduce(skill.model, d.frames, d.t, smooth=2, covariance=False)
        assert none is None
        assert np.max(np.abs(quaternion_norms(smoothed) - 1)) <= 1e-12, d.name


def test_reproduce_and_evaluate_equal_the_tool(cli, skill, sleeve, tmp_path):
    skill_path, demos_path = tmp_path / "skill.json", tmp_path / "all.json"
    tpgmm.save_skill(skill_path, skill)
    tpgmm.save_demonstrations(demos_path, sleeve.demos)
    cli("reproduce", skill_path, demos_path, "-o", tmp_path / "tr.json")
    trajectories = json.loads((tmp_path / "tr.json").read_text())["trajectories"]
    assert [t["name"] for t in trajectories] == [d.name for d in sleeve.demos]
    for d, ref in zip(sleeve.demos, trajectories):
        mean, sigma = tpgmm.reproduce(skill, d.frames, d.t)
        assert max_rel(mean, ref["mean"]) <= 1e-12, d.name
        assert max_rel(sigma, ref["sigma"]) <= 1e-12, d.name
    report = json.loads(cli("evaluate", skill_path, demos_path, "--format", "json").stdout)
    assert report["geometry"] == "riemannian"
    pose = tpgmm.evaluate_pose(skill, sleeve.demos)
    errors = tpgmm.evaluate(skill, sleeve.demos)
    assert [e.name for e in pose] == [e.name for e in errors] == [d.name for d in sleeve.demos]
    for p, e, ref in zip(pose, errors, report["demos"]):
        assert isinstance(p, tpgmm.PoseError) and isinstance(e, tpgmm.DemoError)
        assert p.name == ref["name"] and e.error == p.full
        for ours, theirs in [(p.full, ref["error"]), (p.position, ref["position_error"]),
                             (p.angle_mean_deg, ref["angle_mean_deg"]),
                             (p.angle_max_deg, ref["angle_max_deg"])]:
            assert abs(ours - theirs) <= 1e-12 * max(abs(theirs), 1e-300), p.name
        assert p.norm_deviation <= 1e-12
        assert p.angle_deg.shape == (next(d.T for d in sleeve.demos if d.name == p.name),)
        assert abs(p.angle_deg.mean() - p.angle_mean_deg) <= 1e-12 * p.angle_mean_deg
        assert abs(p.angle_deg.max() - p.angle_max_deg) <= 1e-12 * p.angle_max_deg


def test_lqt_of_a_riemannian_skill_equals_the_tool(cli, skill, sleeve, tmp_path):
    """tpgmm.lqt on a riemannian skill: the controller on the manifold, as `tpgmm reproduce
    --controller lqt` writes it (the same library code: equal to the last bit, the text round
    trip at %.17g being exact), for both targets; poses with unit quaternions (1e-12); a start of
    the pose only has zero derivatives; a start of the wrong size is the library's refusal."""
    skill_path, demos_path = tmp_path / "skill.json", tmp_path / "all.json"
    tpgmm.save_skill(skill_path, skill)
    tpgmm.save_demonstrations(demos_path, sleeve.demos[:3])
    for target, order in [("gmr", 2), ("components", 3)]:
        out = tmp_path / f"{target}.json"
        cli("reproduce", skill_path, demos_path, "--controller", "lqt", "--target", target,
            "--order", str(order), "-o", out)
        entries = json.loads(out.read_text())["trajectories"]
        for d, ref in zip(sleeve.demos[:3], entries):
            s = tpgmm.lqt(skill, d.frames, d.t, order=order, target=target)
            assert s.geometry == "riemannian" and s.target == target and s.order == order
            for name in ["pose", "x", "u", "f", "K"]:
                assert np.array_equal(getattr(s, name), np.asarray(ref["lqt"][name])), name
            assert s.state.shape == (d.T, 7 + (order - 1) * 6)
            assert np.array_equal(s.state[:, :7], s.pose)
            assert np.abs(quaternion_norms(s.pose) - 1).max() <= 1e-12
            assert np.array_equal(s.mean, np.asarray(ref["mean"]))
    d = sleeve.demos[0]
    start = tpgmm.lqt(skill, d.frames, d.t).pose[0]
    s = tpgmm.lqt(skill, d.frames, d.t, x0=start)
    # the start as given, its quaternion normalised again (a change of at most an ulp or two)
    assert np.abs(s.state[0] - np.concatenate([start, np.zeros(6)])).max() <= 1e-15
    with pytest.raises(tpgmm.InvalidInput, match="start state has 5 values, expected 13"):
        tpgmm.lqt(skill, d.frames, d.t, x0=np.zeros(5))


def test_evaluate_pose_of_a_euclidean_skill_equals_the_tool(cli, learn, learn_file, tmp_path):
    out = tmp_path / "e.json"
    cli("fit", learn_file, "-k", K, "-o", out, "-q")
    report = json.loads(cli("evaluate", out, learn_file, "--format", "json").stdout)
    assert report["geometry"] == "euclidean"
    skill = tpgmm.fit(learn, K)
    for model in (skill, skill.model):
        pose = tpgmm.evaluate_pose(model, learn)
        assert [p.name for p in pose] == [r["name"] for r in report["demos"]]
        for p, ref in zip(pose, report["demos"]):
            assert abs(p.angle_mean_deg - ref["angle_mean_deg"]) <= 1e-12 * ref["angle_mean_deg"]
            assert abs(p.full - ref["error"]) <= 1e-12 * ref["error"]
            assert abs(p.norm_deviation - ref["norm_deviation"]) <= 1e-12
    # the Euclidean reproduction is not unit: evaluate_pose says by how much
    assert max(p.norm_deviation for p in tpgmm.evaluate_pose(skill, learn)) > 1e-6


def test_mean_log_likelihood_is_the_ems(skill, learn):
    # FitReport.loglik is the E-step of the returned model on the fitted data (final_loglik)
    assert abs(tpgmm.mean_log_likelihood(skill, learn) - skill.fit.loglik) <= \
        1e-12 * abs(skill.fit.loglik)


# ---- files -------------------------------------------------------------------------------------


def test_save_load_round_trip(skill, tmp_path):
    path = tmp_path / "r.json"
    tpgmm.save_skill(path, skill)
    text = tpgmm.skill_to_json(skill)
    assert path.read_text() == text
    for back in (tpgmm.load_skill(path), tpgmm.skill_from_json(text)):
        assert isinstance(back, tpgmm.RiemannianSkill)
        assert back.model.space == skill.model.space
        assert max_rel(back.model.priors, skill.model.priors) <= 1e-15
        assert max_rel(back.model.mu, skill.model.mu) <= 1e-15
        assert max_rel(back.model.sigma, skill.model.sigma) <= 1e-15
        assert back.fit.iterations == skill.fit.iterations and back.fit.loglik == skill.fit.loglik
        assert back.memory.sample_count == skill.memory.sample_count
        assert [r.name for r in back.memory.demos] == [r.name for r in skill.memory.demos]
        assert tpgmm.skill_to_json(back) == text
    # a Euclidean file still loads as a Skill
    e = tpgmm.skill_from_json(tpgmm.skill_to_json(tpgmm.fit(
        [tpgmm.make_sleeve().demos[0]], 2)))
    assert isinstance(e, tpgmm.Skill)


# ---- the incremental techniques ----------------------------------------------------------------


@pytest.mark.parametrize("add", [tpgmm.add_generative, tpgmm.add_by_direct_update])
def test_generative_and_direct_give_unit_quaternions(add, skill, added, sleeve):
    result = add(skill, added)
    assert isinstance(result, tpgmm.RiemannianAddResult)
    new = result.skill
    assert isinstance(new, tpgmm.RiemannianSkill) and new.model.K == K
    assert new.memory.sample_count == skill.memory.sample_count + sum(d.T for d in added)
    assert [r.name for r in new.memory.demos] == sleeve.learn + sleeve.add
    assert new.history[-1].op == "add"
    for d in sleeve.demos:
        mean, _ = tpgmm.reproduce(new, d.frames, d.t, covariance=False)
        assert np.max(np.abs(quaternion_norms(mean) - 1)) <= 1e-12, d.name
    # the registry's add gives the same skill
    method = "generative" if add is tpgmm.add_generative else "direct"
    same = tpgmm.add(skill, added, method).skill
    assert np.array_equal(same.model.mu, new.model.mu)
    assert np.array_equal(same.model.sigma, new.model.sigma)


def test_info_reads_a_riemannian_skill(cli, skill, tmp_path):
    """tpgmm info on a riemannian skill: its geometry and space, and per component and frame the
    mean (ambient, 1 + D) and the spread of the covariance in the tangent space (1 + d), equal to
    the file's numbers (numpy's det and eigvalsh, rel 1e-10)."""
    path = tmp_path / "r.json"
    tpgmm.save_skill(path, skill)
    info = json.loads(cli("info", path, "--format", "json").stdout)
    stored = json.loads(path.read_text())
    assert info["geometry"] == "riemannian" and info["space"] == stored["space"] == ["R3", "S3"]
    assert (info["K"], info["frames"], info["dim"]) == (K, 3, 7)
    assert info["sample_count"] == skill.memory.sample_count
    for i, c in enumerate(info["components"]):
        assert c["prior"] == stored["model"]["priors"][i]
        for j, f in enumerate(c["per_frame"]):
            S = np.array(stored["model"]["sigma"][j][i])
            assert S.shape == (7, 7) and f["mu"] == stored["model"]["mu"][j][i]
            assert f["det"] == pytest.approx(np.linalg.det(S), rel=1e-10)
            np.testing.assert_allclose(f["eig"], np.linalg.eigvalsh(S), rtol=1e-10)
            np.testing.assert_allclose(f["eig_spatial"], np.linalg.eigvalsh(S[1:, 1:]), rtol=1e-10)
    table = cli("info", path).stdout
    assert "| geometry | riemannian |" in table and "| space | R3 x S3 |" in table
    assert "eigenvalues (1+d, tangent)" in table


def test_fit_k_auto_on_the_manifold_is_the_lowest_bic(cli, learn, tmp_path):
    """tpgmm fit -k auto --geometry riemannian: per K the riemannian EM's mean log-likelihood and
    BIC = -2 N loglik + p ln N with p = parameter_count(K, P, d) (the Gaussians live in the 1 + d
    tangent space: d = 6 for R3 x S3), the lowest kept; checked against Python's fits (rel 1e-12)."""
    demos_path, out = tmp_path / "learn.json", tmp_path / "auto.json"
    tpgmm.save_demonstrations(demos_path, learn)
    table = cli("fit", demos_path, "-k", "auto", "--k-range", "2..4", "--geometry", "riemannian",
                "-o", out).stdout
    N = sum(d.T for d in learn)
    bics = {}
    for k in (2, 3, 4):
        s = tpgmm.fit(learn, k, geometry="riemannian")
        p = tpgmm.parameter_count(k, 3, 6)
        bics[k] = -2 * N * s.fit.loglik + p * np.log(N)
        row = next(line for line in table.splitlines() if line.startswith(f"| {k}"))
        assert f"| {p} |" in row
    best = min(bics, key=bics.get)
    chosen = tpgmm.load_skill(str(out))
    assert isinstance(chosen, tpgmm.RiemannianSkill) and chosen.model.K == best
    assert f"| {best} (chosen) |" in table
    ref = tpgmm.fit(learn, best, geometry="riemannian")
    np.testing.assert_allclose(chosen.model.mu, ref.model.mu, rtol=1e-12, atol=0)


def test_generative_equals_the_tool(cli, skill, added, tmp_path):
    skill_path, new_path = tmp_path / "s.json", tmp_path / "new.json"
    tpgmm.save_skill(skill_path, skill)
    tpgmm.save_demonstrations(new_path, added)
    for method, fn in [("generative", tpgmm.add_generative),
                       ("direct", tpgmm.add_by_direct_update)]:
        out = tmp_path / f"{method}.json"
        cli("add", skill_path, new_path, "--method", method, "-o", out, "-q")
        ref = json.loads(out.read_text())["model"]
        ours = fn(skill, added).skill.model
        assert max_rel(ours.mu, ref["mu"]) <= 1e-12, method
        assert max_rel(ours.sigma, ref["sigma"]) <= 1e-12, method


def test_model_addition_on_the_manifold_equals_the_tool(cli, skill, added, tmp_path):
    # The binding and the registry's add are one computation (bit for bit); the tool runs it with
    # the same settings (its history entry is the same). The tool's model is not compared: the
    # module is built with LTO, and rounding-level differences send the optimiser on another path
    # (measured with bobyqa: eq. 13 after 120 evaluations 0.052586 here, 0.052617 by the tool).
    skill_path, new_path = tmp_path / "s.json", tmp_path / "new.json"
    tpgmm.save_skill(skill_path, skill)
    tpgmm.save_demonstrations(new_path, added)
    out = tmp_path / "addition.json"
    cli("add", skill_path, new_path, "--method", "addition", "--max-evals", "120", "-o", out, "-q")
    tool = tpgmm.load_skill(str(out))
    assert isinstance(tool, tpgmm.RiemannianSkill) and len(tool.memory.demos) == 8
    a = tpgmm.add_by_model_addition(skill, added, max_evaluations=120)
    b = tpgmm.add(skill, added, "addition", max_evaluations=120)
    for field in ("priors", "mu", "sigma"):
        assert np.array_equal(getattr(a.skill.model, field), getattr(b.skill.model, field))
    for r in (a, b):
        assert isinstance(r.skill, tpgmm.RiemannianSkill)
        assert r.report.method == "addition" and r.report.eq13["optimizer"] == "lbfgs"
        assert r.report.eq13["after"] < r.report.eq13["before"]
        assert r.report.eq13["evaluations"] <= 121  # the start, then at most the budget
        assert r.skill.history[-1].options == tool.history[-1].options
        opts = r.skill.history[-1].options
        assert opts["optimizer"] == "lbfgs" and opts["ftol_rel"] == 1e-5  # the manifold's defaults
        assert np.max(np.abs(quaternion_norms(tpgmm.reproduce(r.skill, added[0].frames,
                                                              added[0].t)[0]) - 1)) <= 1e-12
    addition = next(t for t in tpgmm.techniques() if t["name"] == "addition")
    assert "riemannian" in addition["geometries"]
    # The registry declares the manifold's defaults that the run used (and the Euclidean ones).
    declared = {o["name"]: o for o in addition["options"]}
    assert "riemannian_default" not in declared["optimizer"]  # lbfgs in both geometries
    assert declared["optimizer"]["default"] == opts["optimizer"]
    assert declared["ftol_rel"]["riemannian_default"] == opts["ftol_rel"]
    assert declared["optimizer"]["default"] == "lbfgs" and declared["ftol_rel"]["default"] == 1e-8
    assert "riemannian_default" not in declared["f1"]
    # A derivative-free optimiser on the manifold (the C++ tests pin where lbfgs ends against it).
    c = tpgmm.add_by_model_addition(skill, added, optimizer="bobyqa", max_evaluations=70)
    assert c.report.eq13["optimizer"] == "bobyqa" and c.skill.history[-1].options["optimizer"] == "bobyqa"
    assert c.report.eq13["after"] < c.report.eq13["before"]
    # grow on the manifold: K' among K..2K by BIC, recorded in the history.
    g = tpgmm.add(skill, added, "addition", grow=True, max_evaluations=30)
    assert g.report.grow is not None and g.report.grow["K_before"] == skill.model.K
    assert g.skill.model.K == g.report.grow["K_after"] == g.skill.history[-1].options["K_after"]
    assert [c["K"] for c in g.report.grow["candidates"]] == list(range(skill.model.K,
                                                                       2 * skill.model.K + 1))


# ---- the estimator -----------------------------------------------------------------------------


def test_estimator_riemannian(skill, learn, added, sleeve):
    est = tpgmm.TaskParameterizedGMM(n_components=K, geometry="riemannian")
    params = est.get_params()
    assert params["geometry"] == "riemannian"
    assert type(est)(**params).get_params() == params
    assert tpgmm.TaskParameterizedGMM().get_params()["geometry"] == "euclidean"
    assert repr(est) == "TaskParameterizedGMM(n_components=3, geometry='riemannian')"
    assert est.fit(learn) is est
    assert isinstance(est.skill_, tpgmm.RiemannianSkill)
    assert np.array_equal(est.means_, skill.model.mu)
    assert np.array_equal(est.covariances_, skill.model.sigma)
    assert est.covariances_.shape == (3, K, 7, 7) and est.n_dims_ == 7
    d = sleeve.demos[-1]  # distant task parameters
    mean = est.predict(d.frames, d.t)
    assert np.max(np.abs(quaternion_norms(mean) - 1)) <= 1e-12
    ref_mean, ref_sigma = tpgmm.reproduce(skill, d.frames, d.t)
    assert np.array_equal(mean, ref_mean)
    mean2, cov = est.predict(d.frames, d.t, return_cov=True)
    assert np.array_equal(cov, ref_sigma) and cov.shape == (d.T, 6, 6)
    assert est.score(learn) == tpgmm.mean_log_likelihood(skill, learn)
    assert abs(est.score(learn) - est.lower_bound_) <= 1e-12 * abs(est.lower_bound_)
    assert est.error(learn) == tpgmm.mean_error(tpgmm.evaluate(skill, learn))
    V = 7  # 1 + d
    assert est.n_parameters() == (K - 1) + K * 3 * (V + V * (V + 1) // 2)
    est.add(added, "direct")
    assert isinstance(est.last_add_report_, tpgmm.AddReport)
    assert est.last_add_report_.method == "direct"
    assert np.array_equal(est.means_, tpgmm.add_by_direct_update(skill, added).skill.model.mu)
    # from a skill: the geometry is the skill's
    assert tpgmm.TaskParameterizedGMM.from_skill(skill).geometry == "riemannian"


def quat_mul(a, b):
    """a (x) b for quaternions [qx qy qz qw] along the last axis (written here, not the library's)."""
    av, aw, bv, bw = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    return np.concatenate([aw * bv + bw * av + np.cross(av, bv),
                           aw * bw - np.sum(av * bv, axis=-1, keepdims=True)], axis=-1)


def quat_log_at(m, q):
    """Log_m(q) = log(q (x) m^-1), the sign with w >= 0 so |u| = arccos|w| <= pi/2."""
    r = quat_mul(q, m * np.array([-1.0, -1.0, -1.0, 1.0]))
    r = np.where(r[..., 3:] < 0, -r, r)
    n = np.linalg.norm(r[..., :3], axis=-1, keepdims=True)
    return r[..., :3] * np.arctan2(n, r[..., 3:]) / np.where(n > 0, n, 1.0)


def test_sample_on_the_manifold(skill, learn, sleeve):
    # A wrapped Gaussian: v ~ N(0, cov_k) in the tangent space at the GMR mean, y = Exp_mean(v).
    # Checked (1) exactly: Log_mean(y) computed here from quaternion algebra equals the v drawn
    # from the same seed (1e-10: the exp/log round trip in double precision); (2) every drawn
    # quaternion is unit (1e-12); (3) statistically: n = 2000 draws, the tangent samples' mean
    # within 5 standard errors of 0 and their covariance within 5 standard errors of cov.
    est = tpgmm.TaskParameterizedGMM.from_skill(skill)
    d = sleeve.demos[-1]
    n = 2000
    mean, cov = est.predict(d.frames, d.t, return_cov=True)
    draws = est.sample(d.frames, d.t, n_samples=n, random_state=7)
    assert draws.shape == (n, d.T, 7)
    assert np.max(np.abs(np.linalg.norm(draws[..., 3:], axis=-1) - 1)) <= 1e-12
    z = np.random.default_rng(7).standard_normal((n, d.T, 6))
    v = np.einsum("kij,nkj->nki", np.linalg.cholesky(cov), z)
    u = np.concatenate([draws[..., :3] - mean[None, :, :3],
                        quat_log_at(mean[None, :, 3:], draws[..., 3:])], axis=-1)
    np.testing.assert_allclose(u, v, rtol=0, atol=1e-10)
    var = np.diagonal(cov, axis1=1, axis2=2)
    assert np.all(np.abs(u.mean(axis=0)) <= 5 * np.sqrt(var / n))
    centred = u - u.mean(axis=0)
    emp = np.einsum("nki,nkj->kij", centred, centred) / (n - 1)
    assert np.all(np.abs(emp - cov) <= 5 * np.sqrt((var[:, :, None] * var[:, None, :] + cov ** 2) / n))
    # exp_map and log_map are each other's inverse on these points (1e-12)
    back = tpgmm.log_map(["R3", "S3"], mean, draws[0])
    np.testing.assert_allclose(back, v[0], rtol=0, atol=1e-10)
    with pytest.raises(tpgmm.InvalidInput, match="exp_map: mean must be T x 7"):
        tpgmm.exp_map(["R3", "S3"], mean[:, :6], v[0])


def test_estimator_refusals(learn):
    with pytest.raises(tpgmm.InvalidInput, match="threads must be 1"):
        tpgmm.TaskParameterizedGMM(K, geometry="riemannian", threads=2).fit(learn)
    with pytest.raises(tpgmm.InvalidInput, match="geometry must be 'euclidean' or 'riemannian'"):
        tpgmm.TaskParameterizedGMM(K, geometry="manifold").fit(learn)
    est = tpgmm.TaskParameterizedGMM(K).set_params(geometry="riemannian")
    assert isinstance(est.fit(learn).skill_, tpgmm.RiemannianSkill)
    assert "stats" in tpgmm.TaskParameterizedGMM.add_methods
    # The techniques without a manifold run are refused with the registry's reason; the others
    # (read from the registry, stats among them) run.
    assert "stats" in tpgmm.estimator.RIEMANNIAN_ADD_METHODS
    for name in tpgmm.estimator.TECHNIQUES:
        if name not in tpgmm.estimator.RIEMANNIAN_ADD_METHODS:
            with pytest.raises(tpgmm.InvalidInput,
                               match=f"technique '{name}' has no riemannian version"):
                est.add(learn[:1], name)


def test_stats_on_the_manifold(skill, added, sleeve):
    """stats on a riemannian skill (its pieces: Karcher means and tangent covariances): unit
    quaternions, the memory extended, a file that round-trips, and the estimator runs it."""
    result = tpgmm.add(skill, added, "stats", start="time")
    new = result.skill
    assert isinstance(new, tpgmm.RiemannianSkill) and result.report.method == "stats"
    assert new.memory.sample_count == skill.memory.sample_count + sum(d.T for d in added)
    assert [r.name for r in new.memory.demos] == sleeve.learn + sleeve.add
    for d in sleeve.demos:
        mean, _ = tpgmm.reproduce(new, d.frames, d.t, covariance=False)
        assert np.max(np.abs(quaternion_norms(mean) - 1)) <= 1e-12, d.name
    text = tpgmm.skill_to_json(new)
    assert tpgmm.skill_to_json(tpgmm.skill_from_json(text)) == text
    est = tpgmm.TaskParameterizedGMM.from_skill(skill)
    est.add(added, "stats", start="time")
    assert est.last_add_report_.method == "stats"
    assert isinstance(est.skill_, tpgmm.RiemannianSkill)


# ---- Demonstration.space -----------------------------------------------------------------------


def test_demonstration_space(sleeve, demos):
    d = tpgmm.make_sleeve().demos[0]
    assert d.space == ["R3", "S3"]
    d.space = []
    assert d.space == []
    d.space = ["R3", "S3"]
    assert d.space == ["R3", "S3"]
    d.space = ["R7"]
    assert d.space == ["R7"]
    with pytest.raises(tpgmm.InvalidInput, match="S2"):
        d.space = ["R3", "S2"]
    assert d.space == ["R7"]  # unchanged by a refused value
    with pytest.raises(tpgmm.InvalidInput):
        d.space = ["R3"]  # 3 entries for D = 7
    assert demos[0].space == []  # pbdlib: undeclared
    # a round trip through the file keeps it
    back = tpgmm.demonstrations_from_json(tpgmm.demonstrations_to_json(sleeve.demos[:2]))
    assert [b.space for b in back] == [["R3", "S3"]] * 2


def test_the_manifold_example_in_the_docs_runs(tmp_path, monkeypatch):
    text = (REPO / "docs" / "PYTHON.md").read_text()
    section = text.split("## Orientation on the manifold", 1)[1]
    blocks = re.findall(r"```py\n(.*?)```", section, flags=re.S)
    assert blocks, "no ```py block in the section"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0], "docs/PYTHON.md", "exec"), namespace)
    assert isinstance(namespace["skill"], tpgmm.RiemannianSkill)


def test_on_an_undeclared_space_it_is_the_euclidean_model(learn, sleeve):
    """Without S3 parts (space [] = R^7) the manifold is flat: Log/Exp are differences and sums,
    the Gauss-Newton mean is the weighted mean in one step and the iterated product and GMR are
    the closed forms, so the riemannian path must give the paper's model (independent code:
    the Euclidean EM, product and GMR) to rounding."""
    flat = [tpgmm.Demonstration(d.name, d.t, d.y, d.frames) for d in learn]
    assert all(d.space == [] for d in flat)
    r = tpgmm.fit(flat, K, geometry="riemannian")
    e = tpgmm.fit(flat, K)
    assert r.model.space == ["R7"] and r.fit.iterations == e.fit.iterations
    assert max_rel(r.model.priors, e.model.priors) <= 1e-12
    assert max_rel(r.model.mu, e.model.mu) <= 1e-12
    assert max_rel(r.model.sigma, e.model.sigma) <= 1e-12
    for d in sleeve.demos:
        m_r, s_r = tpgmm.reproduce(r, d.frames, d.t)
        m_e, s_e = tpgmm.reproduce(e, d.frames, d.t)
        assert max_rel(m_r, m_e) <= 1e-12 and max_rel(s_r, s_e) <= 1e-12, d.name
    ll_r, ll_e = tpgmm.mean_log_likelihood(r, flat), tpgmm.mean_log_likelihood(e, flat)
    assert abs(ll_r - ll_e) <= 1e-12 * abs(ll_e)


def test_batch_refit_on_the_manifold_is_the_riemannian_fit_of_all(skill, learn, added):
    """batch_refit(geometry="riemannian") runs the Riemannian EM of fit(geometry="riemannian") on
    old + new (the same code): the same model bit for bit, unit quaternion means, a "batch"
    history entry led by the geometry; the Euclidean one is still fit() on old + new."""
    r = tpgmm.batch_refit(learn, added, K, geometry="riemannian")
    assert isinstance(r, tpgmm.RiemannianAddResult)
    assert isinstance(r.skill, tpgmm.RiemannianSkill) and r.report.method == "batch"
    f = tpgmm.fit(learn + added, K, geometry="riemannian")
    for a, b in [(r.skill.model.priors, f.model.priors), (r.skill.model.mu, f.model.mu),
                 (r.skill.model.sigma, f.model.sigma)]:
        np.testing.assert_array_equal(a, b)
    assert r.skill.fit.iterations == f.fit.iterations
    mu = np.asarray(r.skill.model.mu)  # P x K x (1 + 7): [t, x y z, qx qy qz qw]
    assert np.max(np.abs(np.linalg.norm(mu[..., 4:8], axis=-1) - 1)) <= 1e-12
    assert r.skill.memory.sample_count == sum(d.T for d in learn + added)
    assert len(r.skill.history) == 1 and r.skill.history[0].op == "batch"
    assert list(r.skill.history[0].options)[0] == "geometry"
    assert r.skill.history[0].options["geometry"] == "riemannian"
    assert r.report.demos_added == len(added)
    # Its error on the added demonstrations is below the skill fitted on the old ones only.
    before = np.mean([e.error for e in tpgmm.evaluate(skill, added)])
    assert np.mean([e.error for e in tpgmm.evaluate(r.skill, added)]) < before
    e = tpgmm.batch_refit(learn, added, K)
    assert isinstance(e, tpgmm.AddResult) and isinstance(e.skill, tpgmm.Skill)
    assert e.skill.model == tpgmm.fit(learn + added, K).model
    with pytest.raises(tpgmm.InvalidInput, match="geometry"):
        tpgmm.batch_refit(learn, added, K, geometry="spherical")
