"""Rigorous certificates (issue 9, section 1): feasible upper bounds, weak duality at the
reported multiplier, negative intervals as failures.

References, none from ``imsc_opt.minfuel``: the double integrator's fixed-time optimum
``{-N, 0, +N}`` with its switch times and multiplier (``test_transcribe_lp.di_reference``,
derived there), and problems whose feasibility is decided by hand (a scalar integrator
that cannot reach its target within the bound).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_transcribe_lp import di_problem, di_reference

from imsc_opt.errors import SolverError
from imsc_opt.optimum import dual_bound as bound_mod
from imsc_opt.optimum.certificate import (
    CERT_TOL,
    TERMINAL_TOL,
    certify,
    feasible_upper_bound,
    initial_scale,
)
from imsc_opt.optimum.dual_bound import fuel_lower_bound
from imsc_opt.optimum.fuel_problem import arcs_fuel, arcs_terminal_state, fuel_problem
from imsc_opt.optimum.lp import solve_fuel_lp
from imsc_opt.optimum.nlp import certified_switch_times

X1, X2, N, T = 1.0, 0.3, 1.5, 4.0


def di_optimum_arcs(ref):
    return [[(0.0, ref["tz"], -N), (ref["tw"], T, N)]]


def test_the_optimum_is_certified_with_its_own_multiplier():
    """The exact optimum and multiplier: upper and lower bound meet to rounding (width
    measured ~1e-16), the upper-bound plan rests to rounding, and the reported multiplier
    is the one the lower bound was evaluated at."""
    ref = di_reference(X1, X2, N, T)
    p = di_problem(X1, X2, N, T)
    c = certify(p, di_optimum_arcs(ref), ref["nu"])
    assert c.valid and c.certified and c.reason == ""
    assert abs(c.width) <= 1e-12
    assert c.upper.fuel == pytest.approx(ref["J"], rel=1e-12)
    assert c.upper.terminal_error <= 1e-14
    assert np.array_equal(c.nu, ref["nu"]) and np.array_equal(c.lower.nu, ref["nu"])


@pytest.mark.parametrize("shrink", [0.99, 0.999])
def test_a_plan_that_misses_rest_is_corrected_not_estimated(shrink):
    """A fabricated plan (first bang arc shortened: less fuel than the optimum, misses
    rest by ~1e-3..1e-2) with a valid but inexact multiplier (half the optimal one).  The
    first-order estimate ``J + |nu . x_f|`` of the old certificate lies *below* the
    optimum (it is not an upper bound); the corrected plan's fuel lies above it, rests to
    rounding, and the interval is valid but not certified (it is wide)."""
    ref = di_reference(X1, X2, N, T)
    p = di_problem(X1, X2, N, T)
    arcs = [[(0.0, shrink * ref["tz"], -N), (ref["tw"], T, N)]]
    nu = 0.5 * ref["nu"]
    xf = arcs_terminal_state(p, arcs)
    fuel = arcs_fuel(p, arcs)
    assert fuel < ref["J"]
    assert fuel + abs(float(nu @ xf)) < ref["J"]           # the old "upper bound"
    ub = feasible_upper_bound(p, arcs)
    assert ub.feasible and ub.residual > 1e-4
    assert ub.fuel >= ref["J"] and ub.correction_fuel > 0
    assert ub.terminal_error <= 1e-14                     # rounding only
    # the corrected plan is a plan: its own exact propagation rests, its levels in bounds
    assert np.abs(arcs_terminal_state(p, ub.arcs)).max() <= 1e-14 * initial_scale(p)
    assert all(abs(lv) <= N for seq in ub.arcs for _, _, lv in seq)
    c = certify(p, arcs, nu)
    assert c.valid and not c.certified and "wider" in c.reason
    assert c.lower.certified <= ref["J"] <= c.upper.fuel


def test_no_correction_within_the_bounds_is_not_certified():
    """``x' = u``, ``x(0) = 1``, ``|u| <= 0.99``, ``T = 1``: rest is out of reach.  The
    full-bound plan misses by 0.01 and every correction would need ``|u| > M``: the
    residual is reported and nothing is certified, whatever the lower bound."""
    p = fuel_problem([[0.0]], [[1.0]], [1.0], 1.0, 0.99)
    ub = feasible_upper_bound(p, [[(0.0, 1.0, -0.99)]])
    assert not ub.feasible and "no correction" in ub.reason
    assert ub.residual == pytest.approx(0.01, rel=1e-9)
    c = certify(p, [[(0.0, 1.0, -0.99)]], [1.0])
    assert not c.valid and not c.certified and "not feasible" in c.reason


@pytest.mark.parametrize("shift", [0.0, 1e-9, -1e-9])
def test_a_bang_coast_plan_with_strokes_every_half_period_is_corrected(shift):
    """The closed-form plan of an elastic mode (``w = 3.43``, five strokes, the coasts
    half a period apart: each coast's effect at ``T`` is the same vector up to sign), at
    rest up to rounding or with its last stroke moved by 1e-9 s: the residual is
    corrected within the bounds and the plan certified (the coasts split in halves at
    different phases; whole, they span one direction and the correction failed, the
    random elastic state 34 of ``verification/minfuel_vs_lp.py``)."""
    from imsc_opt.minfuel.synthesis import modal_plan
    from imsc_opt.verify.transcription_comparison import mode_problem

    w, x0, N, T = 3.4321835823258837, (-0.4861211809753571, -3.3506653370065846), \
        2.0499809090641348, 3.672927677194694
    plan = modal_plan(w, x0, N, T)
    arcs = [tuple(a) for a in plan.arcs]
    assert sum(1 for a in arcs if a[2] == 0) == 4
    a, b, lv = arcs[-2]
    arcs[-2], arcs[-1] = (a, b + shift, lv), (b + shift, arcs[-1][1], arcs[-1][2])
    p = mode_problem(w, x0, N, T)
    ub = feasible_upper_bound(p, [arcs])
    assert ub.feasible, ub.reason
    assert ub.terminal_error <= 1e-12
    assert ub.fuel == pytest.approx(plan.fuel, rel=1e-8)


def test_a_level_above_its_bound_is_not_feasible():
    ref = di_reference(X1, X2, N, T)
    p = di_problem(X1, X2, N, T)
    arcs = [[(0.0, ref["tz"], -N * (1 + 1e-12)), (ref["tw"], T, N)]]
    ub = feasible_upper_bound(p, arcs)
    assert not ub.feasible and "exceeds its bound" in ub.reason


def test_terminal_error_is_relative_to_the_initial_state():
    """The scale is the initial state, not ``state_scale``'s reach floor (1e-6 of
    ``M T^2 / 2`` = 50 times the state here, which would accept a miss of 5e-8 of the
    initial state at 1e-9).  A plan with room to correct rests to rounding; one without
    room (a single full-bound arc ending 1e-8 short) is refused with its residual."""
    p = fuel_problem([[0.0]], [[1.0]], [1.0], 100.0, 1e4)
    assert initial_scale(p) == 1.0 and p.state_scale() == pytest.approx(50.0)
    ub = feasible_upper_bound(p, [[(0.0, 1e-4, -1e4)]], tol=TERMINAL_TOL)
    assert ub.feasible and ub.terminal_error <= 1e-15
    q = fuel_problem([[0.0]], [[1.0]], [1.0], 1e-4 * (1 - 1e-8), 1e4)
    ub = feasible_upper_bound(q, [[(0.0, q.T, -1e4)]])
    assert not ub.feasible and ub.residual == pytest.approx(1e-8, rel=1e-6)


def test_negative_interval_is_a_failure_not_clipped(monkeypatch):
    """A lower bound above the upper bound beyond rounding (forced here by inflating the
    dual function by 1e-6 relative) is reported as a failure: ``certify`` marks it
    invalid with the reason; :func:`certified_switch_times` raises one line (and with
    ``require=False`` returns it as not certified); the width stays negative."""
    p = di_problem(X1, X2, N, T)
    ref = di_reference(X1, X2, N, T)
    real = bound_mod.fuel_lower_bound

    def inflated(problem, nu, cells=None):
        lb = real(problem, nu, cells)
        return type(lb)(**{**lb.__dict__, "value": lb.value + 1e-6 * ref["J"]})

    monkeypatch.setattr(bound_mod, "fuel_lower_bound", inflated)
    c = certify(p, di_optimum_arcs(ref), ref["nu"])
    assert not c.valid and not c.certified and "negative interval" in c.reason
    assert c.width < -0.5e-6 and c.margin < 1e-10
    lp = solve_fuel_lp(p, 250)
    with pytest.raises(SolverError, match="negative interval") as err:
        certified_switch_times(p, lp, rounds=0)
    assert "\n" not in str(err.value)
    out = certified_switch_times(p, lp, rounds=0, require=False)
    assert not out.certified and out.gap < 0 and "negative interval" in out.reason


def test_certified_switch_times_reports_its_own_multiplier():
    """The kept certificate's lower bound is evaluated at the kept solution's multiplier
    (no other), and it brackets the known optimum."""
    p = di_problem(X1, X2, N, T)
    ref = di_reference(X1, X2, N, T)
    out = certified_switch_times(p, solve_fuel_lp(p, 250))
    assert out.certified and out.gap <= CERT_TOL
    assert np.array_equal(out.lower.nu, out.solution.nu)
    assert out.lower.value == fuel_lower_bound(p, out.solution.nu).value
    assert out.lower.certified <= ref["J"] * (1 + 1e-13) and ref["J"] <= out.upper
