"""Modal bounds (5.17-5.23), force synthesis (2.75), the Ch. VI case, Table 6.2, vs LQR."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from imsc_opt.errors import InputError
from imsc_opt.minfuel import (
    design_case,
    design_modes,
    elastic_minimum_time,
    modal_bounds,
    modal_plan,
    modal_weights,
    synthesise,
)
from imsc_opt.minfuel.reproduce import (
    compare_with_lqr,
    report_data_modal_comparison,
    report_formula_bound,
    report_formula_plan,
    reproduce_table_6_2,
)
from imsc_opt.reference import table


@pytest.fixture(scope="module")
def setup():
    from imsc_opt.control_setup import control_setup

    return control_setup("ch6")


def test_weights_5_17_to_5_19():
    w = np.array(table("table_6_1")["frequencies"][:6])
    a = modal_weights(w)
    assert a.sum() == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(a) < 0)                      # decreasing with frequency
    S = w.sum()
    assert a == pytest.approx((S - w) / (5 * S), rel=1e-14)
    # two rigid-body modes get 1/c each, the elastic ones share (c - n_r)/c
    a2 = modal_weights([0.0, 0.0, 2.0, 3.0, 7.0])
    assert a2[:2] == pytest.approx([0.2, 0.2]) and a2.sum() == pytest.approx(1.0)
    assert modal_weights([0.0, 4.0]) == pytest.approx([0.5, 0.5])
    assert modal_weights([4.0]) == pytest.approx([1.0])


def test_bounds_norms_and_errors():
    rng = np.random.default_rng(0)
    C = rng.normal(size=(4, 4)) + 3 * np.eye(4)
    b = modal_bounds(C, [1.0, 2.0, 3.0, 4.0], omega=[1.0, 2.0, 3.0, 4.0])
    assert b.norm1_C == pytest.approx(np.linalg.norm(C, 1), rel=1e-15)
    assert b.norm1_Cinv == pytest.approx(np.linalg.norm(np.linalg.inv(C), 1), rel=1e-12)
    assert b.cond1 == pytest.approx(np.linalg.cond(C, 1), rel=1e-12)
    assert b.Nhat.sum() == pytest.approx(10.0 / b.norm1_Cinv, rel=1e-14)
    assert b.report_sum_bound == pytest.approx(10.0 / b.cond1)
    with pytest.raises(InputError, match="C"):
        modal_bounds(np.ones((3, 3)), 1.0, omega=[1, 2, 3])
    with pytest.raises(InputError, match="M"):
        modal_bounds(C, 0.0, omega=[1, 2, 3, 4])
    with pytest.raises(InputError, match="weights"):
        modal_bounds(C, 1.0, weights=[0.5, 0.5, 0.5, 0.5])
    with pytest.raises(InputError, match="weights"):
        modal_bounds(C, 1.0, weights=[1.5, -0.5, 0.0, 0.0])
    b2 = modal_bounds(C, 1.0, weights=[0.4, 0.3, 0.2, 0.1])
    assert b2.Nhat == pytest.approx(np.array([0.4, 0.3, 0.2, 0.1]) * 4 / b2.norm1_Cinv)


@given(st.integers(2, 5), st.integers(0, 10_000), st.floats(1.0, 5.0))
@settings(max_examples=examples(40), deadline=None)
def test_synthesis_exact_and_sum_bound(c, seed, factor):
    """F = C^-1 N on the union grid equals C^-1 of the plans' controls anywhere; the
    actuator fuel is the exact integral; sum |F_i| <= sum M_i (the guarantee of 5.22)."""
    rng = np.random.default_rng(seed)
    C = rng.normal(size=(c, c)) + 2 * np.eye(c)
    if np.linalg.cond(C, 1) > 1e6:
        return
    w = np.sort(rng.uniform(0.5, 6.0, c))
    w[0] = 0.0 if rng.random() < 0.3 else w[0]
    X = rng.normal(size=(c, 2))
    M = rng.uniform(0.5, 2.0, c)
    d = design_modes(w, X, C, M, None, None)
    T = d.horizon * factor
    d = design_modes(w, X, C, M, T, None)
    syn = d.synthesis
    assert d.max_terminal_error < 1e-9
    assert syn.max_sum_force <= M.sum() * (1 + 1e-12) and syn.sum_bound_holds
    t = rng.uniform(0, syn.final_time, 50)
    direct = np.linalg.solve(C, np.array([p.control(t) for p in d.plans]))
    assert np.allclose(syn.force_at(t), direct, rtol=1e-12, atol=1e-12 * M.max())
    # fuel: the exact piecewise-constant integral against a fine midpoint rule, which is
    # off by at most one cell per breakpoint: |error| <= n_breaks * dt * max sum |F_i|
    tt = np.linspace(0, syn.final_time, 200_001)
    mid = 0.5 * (tt[1:] + tt[:-1])
    fine = np.abs(syn.force_at(mid)).sum(axis=0) @ np.diff(tt)
    assert abs(syn.fuel - fine) <= syn.times.size * (tt[1] - tt[0]) * syn.max_sum_force
    assert syn.actuator_fuel.sum() == pytest.approx(syn.fuel, rel=1e-14)
    assert np.allclose(syn.modal_fuel, [p.fuel for p in d.plans])
    assert np.all(syn.within_bounds == (syn.peak_ratio <= 1 + 1e-12))


def test_individual_bounds_can_fail():
    """(5.21, 5.22) bound only the sum: a C whose inverse concentrates on one actuator
    drives that actuator above its own M_i while the sum stays within sum M_i."""
    C = np.array([[1.0, 0.0], [1.0, 1.0]])     # C^-1 = [[1, 0], [-1, 1]]
    M = np.array([1.0, 1.0])
    X = np.array([[0.0, 1.0], [0.0, -1.0]])
    d = design_modes([2.0, 3.0], X, C, M, None, weights=[0.5, 0.5])
    # modes fire together at t = 0 with opposite signs: F2 = -N1 + N2 reaches 2 * 0.5 Nhat
    assert d.synthesis.sum_bound_holds
    assert d.synthesis.max_sum_force <= 2.0 + 1e-12
    assert d.bounds.Nhat == pytest.approx([0.5, 0.5])
    assert d.synthesis.peak_ratio[1] == pytest.approx(1.0, rel=1e-12)
    d3 = design_modes([2.0, 3.0], X, C, [1.0, 0.2], None, weights=[0.5, 0.5])
    assert not d3.synthesis.all_within_bounds and d3.synthesis.sum_bound_holds
    assert d3.synthesis.peak_ratio[1] == pytest.approx(3.0, rel=1e-12)   # 0.6 against 0.2


def test_ch6_case(setup):
    for M in (100.0, 180.0, 200.0):
        d = design_case(setup=setup, bound=M)
        assert d.horizon == pytest.approx(5.0)
        assert d.max_terminal_error < 1e-10
        assert d.synthesis.sum_bound_holds
        # unexcited antisymmetric modes 2, 5 are at rest (symmetric impulse)
        assert d.plans[1].arcs == [] and d.plans[4].arcs == []
        assert d.modal_fuel >= d.infimum_fuel * (1 - 1e-12)
        assert d.bounds.Nhat.sum() == pytest.approx(6 * M / d.bounds.norm1_Cinv)
    d = design_case(setup=setup, bound=100.0, horizon=None)
    assert d.horizon == pytest.approx(d.minimum_time.max())
    with pytest.raises(InputError, match="minimum time"):
        design_case(setup=setup, bound=100.0, horizon=0.5 * d.horizon)


def test_table_6_2_reproduction():
    rep = reproduce_table_6_2()
    assert len(rep.rows) == 12
    # every row that has an exact bound: its plan rests at the printed t_f
    for r in rep.rows:
        if np.isfinite(r.exact_bound):
            assert r.exact_terminal_error < 1e-12
            assert r.fuel_ratio > 1.0
        else:
            assert r.mode == 6                      # 6 strokes in 1.03 s, 4 in 0.53 s
            assert r.final_time < r.feasible_times[0]
    lo, hi = rep.report_common_cinv_norm
    assert rep.outliers == ((2, 1),)
    # the common ||C^-1||_1 is the largest interval whose every value explains every kept
    # row by the report's time formula (5.107, delta = 0, written out here) with the bound
    # (5.23) Nhat = a_r 6 M / kappa, to the printing's +-0.005 s (1e-9 s for the
    # interval's own end points, found by root finding):
    kept = [r for r in rep.rows if np.isfinite(r.report_bound) and (r.case, r.mode) != (2, 1)]
    assert len(kept) >= 2

    def miss(r, kappa):
        n, w = r.strokes, r.omega
        rho2 = r.r0 * w**2 * kappa / (2 * np.sqrt(n * (n - 1.0)) * r.weight * 6 * r.actuator_bound)
        t = ((n - 1) * np.pi + np.arcsin(rho2)) / w if rho2 <= 1 else np.inf
        return abs(t - r.final_time)

    assert 0 < lo < hi
    for kappa in (lo, 0.5 * (lo + hi), hi):
        assert max(miss(r, kappa) for r in kept) <= 0.005 + 1e-9, kappa
    for kappa in (lo * (1 - 1e-4), hi * (1 + 1e-4)):   # nothing wider explains them all
        assert max(miss(r, kappa) for r in kept) > 0.005, kappa
    [outlier] = [r for r in rep.rows if (r.case, r.mode) == (2, 1)]
    assert miss(outlier, 0.5 * (lo + hi)) > 0.005
    assert any("simultaneous-arrival" in f for f in rep.findings)
    # the report-formula plan (delta = 0) misses rest at t_f by exact propagation
    assert all(r.report_plan_residual > 1e-3 for r in rep.rows if np.isfinite(r.report_bound))


def test_report_formula_plan_matches_its_formula():
    """(5.107) with delta = 0 and the pattern it describes end together."""
    r0, w, n, tf = 0.04, 3.0, 3, 2.3
    N = report_formula_bound(r0, w, n, tf)
    p = report_formula_plan((0.0, w * r0), w, N, n)
    assert p.final_time == pytest.approx(tf, rel=1e-14)
    assert p.strokes == n


def test_lqr_comparison(setup):
    cmp = compare_with_lqr(setup=setup, bounds=(100.0,), horizons=("case",))
    row = cmp.rows[0]
    try:
        from lqr_reference import lqr_fuel as reference_lqr_fuel
    except ImportError:  # tests/ imported as a package
        from tests.lqr_reference import lqr_fuel as reference_lqr_fuel
    # independent: scipy ARE gains, closed-form modal closed loop, Gauss-Legendre (1e-9:
    # the package's fourth-order quadrature on a 1 ms grid, measured 3.7e-12)
    assert cmp.lqr_fuel == pytest.approx(reference_lqr_fuel("ch6"), rel=1e-9)
    assert row["horizon"] == pytest.approx(5.0)
    # modal fuel: minimum fuel beats LQR (it is the modal optimum); actuator fuel: not here
    assert row["modal_fuel"] < cmp.lqr_modal_fuel_undamped
    assert row["modal_saving_undamped"] > 0.15
    assert row["saving"] < 0                  # min-fuel uses more actuator fuel on this case


def test_modal_plan_dispatch():
    p = modal_plan(0.0, [1.0, 0.0], 1.0, 5.0)
    assert p.kind.startswith("rigid")
    q = modal_plan(2.0, [1.0, 0.0], 1.0, 5.0)
    assert q.kind.startswith("elastic")
    assert q.minimum_time == pytest.approx(float(elastic_minimum_time(1.0, 0.0, 2.0, 1.0)))
    with pytest.raises(InputError, match="strokes"):
        modal_plan(0.0, [1.0, 0.0], 1.0, strokes=3)
    with pytest.raises(InputError, match="plans"):
        synthesise([modal_plan(0.0, [1.0, 0.0], 1.0)], np.eye(1), 1.0)


def test_verify_checks_pass(setup):
    from imsc_opt.verify import Context, minfuel_checks

    ctx = Context(setup.case)
    ctx.__dict__["setup"] = setup
    results = []
    for fn in minfuel_checks.CHECKS:
        out = fn(ctx)
        results.extend(out if isinstance(out, list) else [out])
    assert all(r.passed for r in results), [(r.name, r.error, r.detail) for r in results
                                            if not r.passed]


def test_report_data_modal_comparison():
    out = report_data_modal_comparison(steps=4000)
    lqr = out["lqr_modal_fuel"]
    assert lqr["undamped"] > lqr["damped"] > out["infimum_modal_fuel"]
    for c in out["cases"]:
        assert out["infimum_modal_fuel"] < c["modal_fuel"] < lqr["damped"]
        assert 0.1 < c["saving_vs_undamped"] < 0.2
