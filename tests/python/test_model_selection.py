"""K by BIC from Python: the same table and skill as `tpgmm fit -k auto` (bit for bit), and BIC
recomputed by hand from the candidates' log-likelihoods."""

from __future__ import annotations

import json
import math

import numpy as np

import tpgmm


def test_select_components_matches_the_tool_and_the_formula(cli, tpgmm01, tmp_path):
    demos = tpgmm.load_demonstrations(str(tpgmm01 / "demos.json"))
    sel = tpgmm.select_components(demos, 1, 4)
    assert [c.K for c in sel.candidates] == [1, 2, 3, 4]
    N = sum(len(d.t) for d in demos)
    for c in sel.candidates:
        assert c.failed == ""
        assert c.parameters == tpgmm.parameter_count(c.K, 2, 2) == (c.K - 1) + c.K * 2 * (3 + 6)
        # Hand formula; tolerance 1e-12 relative (the same double operations in another order).
        expected = -2.0 * N * c.loglik + c.parameters * math.log(N)
        assert abs(c.bic - expected) <= 1e-12 * abs(expected)
        # The candidate's loglik is the mean log-likelihood of a plain fit with that K.
        plain = tpgmm.fit(demos, K=c.K)
        assert c.loglik == plain.fit.loglik
    best = min(sel.candidates, key=lambda c: c.bic)
    assert sel.best_K == best.K == sel.skill.model.K
    out = tmp_path / "auto.json"
    cli("fit", tpgmm01 / "demos.json", "-k", "auto", "--k-range", "1..4", "-q", "-o", out)
    tool = tpgmm.load_skill(str(out))
    np.testing.assert_array_equal(tool.model.priors, sel.skill.model.priors)
    np.testing.assert_array_equal(tool.model.sigma, sel.skill.model.sigma)
    assert json.loads(cli("info", out, "--format", "json").stdout)["K"] == sel.best_K
