"""Guards that decide what counts as certified, each reached by a test that plants the
fault the guard exists for:

* the switch-time refinement refuses an optimum when some candidate's proven lower bound
  lies above the kept upper bound (:func:`~imsc_opt.optimum.nlp.certified_switch_times`);
* the coupled minimum time's upper end is a horizon whose LP control, corrected exactly to
  rest, respects every bound (:func:`~imsc_opt.anatomy.min_time.global_minimum_time`);
* the atlas summary counts as certified only the rows with both ends of the certificate
  (:func:`~imsc_opt.atlas.summary.summarise`).

``tests/test_mutations.py`` disables each guard in a copy of the package and sees these
tests fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from imsc_opt.errors import SolverError
from imsc_opt.verify.transcription_comparison import mode_problem

#: one mode, 2 rad/s, unit displacement, bound 1, 6 s (well above its minimum time)
MODE = (2.0, [1.0, 0.0], 1.0, 6.0)


def _lp(prob, K=200):
    from imsc_opt.optimum.lp import solve_fuel_lp

    return solve_fuel_lp(prob, K)


def test_refinement_refuses_a_lower_bound_above_the_kept_upper(monkeypatch):
    import imsc_opt.optimum.certificate as cm
    from imsc_opt.optimum.nlp import certified_switch_times

    prob = mode_problem(*MODE)
    lp = _lp(prob)
    ok = certified_switch_times(prob, lp)          # the real certificate: certified
    assert ok.certified and ok.lower.certified <= ok.upper * (1 + 1e-12)
    real = cm.certify

    def inflated(*args, **kw):
        """A certificate whose lower bound is twice its own upper bound (flags untouched:
        only the refinement's comparison of the candidates can see it)."""
        c = real(*args, **kw)
        low = dataclasses.replace(c.lower, value=2.0 * c.upper.fuel + c.lower.error_bound)
        return dataclasses.replace(c, lower=low)

    monkeypatch.setattr(cm, "certify", inflated)
    with pytest.raises(SolverError, match="negative interval"):
        certified_switch_times(prob, lp)
    r = certified_switch_times(prob, lp, require=False)
    assert not r.certified and "above the upper bound" in r.reason


def test_minimum_time_upper_end_needs_a_feasible_correction(monkeypatch):
    """Where the exact correction is refused (planted: below ``1.01 T*``), the upper end
    stays at or above the first horizon whose correction is accepted; refused everywhere,
    no upper end is claimed at all."""
    import imsc_opt.anatomy.box as box
    from imsc_opt.anatomy.min_time import global_minimum_time

    prob = mode_problem(*MODE)
    T_star, *_ = global_minimum_time(prob, steps=200, bisections=0)
    real = box.corrected_upper

    def refused_below(limit):
        def fake(problem, *args, **kw):
            c = real(problem, *args, **kw)
            if problem.T < limit:
                return dataclasses.replace(c, feasible=False, reason="planted")
            return c
        return fake

    monkeypatch.setattr(box, "corrected_upper", refused_below(1.01 * T_star))
    T_up, *_ = global_minimum_time(prob, steps=200, bisections=0)
    assert T_up >= 1.01 * T_star
    monkeypatch.setattr(box, "corrected_upper", refused_below(np.inf))
    with pytest.raises(SolverError, match="no exactly corrected"):
        global_minimum_time(prob, steps=200, bisections=0)


def test_atlas_summary_counts_only_certified_rows():
    from imsc_opt.atlas.summary import summarise

    base = {"status": "ok", "case": "ch6", "family": "modes", "controlled": 6,
            "bound": 100.0, "T": 5.0, "kappa1": 8.0}
    rows = [dict(base, J_global=1.0, J_global_lower=0.999, J_imsc=2.0, ratio=2.0),
            dict(base, J_global=1.0, J_global_lower=None, J_imsc=2.0, ratio=None),
            dict(base, J_global=None, J_global_lower=None, J_imsc=None, ratio=None),
            dict(base, J_global=float("nan"), J_global_lower=0.9, J_imsc=None, ratio=None),
            {"status": "failed", "error": "planted", "J_global": 1.0, "J_global_lower": 1.0}]
    s = summarise(rows)
    assert (s["points"], s["ok"], s["failed"]) == (5, 4, 1)
    assert s["certified_global"] == 1
    assert s["with_ratio"] == 1
    assert "1 with a certified global optimum" in s["lines"][0]
