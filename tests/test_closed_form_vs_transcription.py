"""Closed-form modal minimum-fuel controls against direct transcription (issue 5).

Property tests over random initial states in every region, bounds and horizons, for
rigid-body and elastic modes.  Each example runs
:func:`imsc_opt.verify.transcription_checks.compare_mode` (the closed form of
:mod:`imsc_opt.minfuel` on one side; the ZOH LP, its dual, the switch-time NLP and the
weak-duality bound of :mod:`imsc_opt.transcribe` on the other) and asserts (a)-(d) of
that module with the tolerances argued there (restated next to each assertion):

(a) ``L(nu_h) <= J* <= J_h <= J(u_bar) + nu_h . dx``, and ``J_h - J*`` within 1.5 times
    the leading-order ``sum M |sigma'| h^2 / 8`` where every arc spans two steps;
(b) the refined LP structure's fuel to 1e-8 relative, switch times to 1e-8 of ``T`` where
    the optimum is unique;
(c) ``|sigma_h - sigma*|`` within its O(h) tolerance where the multiplier is unique, the
    LP's control equal to the closed form's away from the threshold, and the NLP's
    multiplier equal to the closed-form costate to 1e-6;
(d) the certificate interval below 1e-6 with the closed-form costate and with the NLP's
    multiplier.

Then: the fixed states of ``imsc-opt verify`` (every region and pattern), the measured
order in ``h``, the App. B.2 non-uniqueness (two LP solvers, two controls, one fuel), and
tampered closed forms that each comparison must reject (so the tests can fail).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, currently_in_test_context, example, given, note, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from imsc_opt.minfuel.plan import plan_from_arcs
from imsc_opt.minfuel.rigid import rigid_free_time, rigid_region
from imsc_opt.minfuel.synthesis import modal_minimum_time, modal_plan
from imsc_opt.verify import transcription_checks as tc
from imsc_opt.verify import transcription_comparison as tcmp

PROPERTY = settings(max_examples=examples(50), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def assert_agreement(c: tc.Comparison) -> None:
    """(a)-(d) of the module docstring for one comparison."""
    if currently_in_test_context():
        note(f"{c.label}: {c.kind}, x0={c.x0}, w={c.omega}, N={c.bound}, T={c.horizon}, "
             f"K={c.K}; {c}")
    J = c.fuel
    # (a) both sides rigorous; J_h is the fuel of a control that misses rest by r_h
    # (accepted up to 1e-6 of the state), whose exact correction costs lp_residual J*
    # (U_h = J_h + lp_residual J* >= J*); LP_SLACK (1e-8) for the solver's optimality
    # tolerance (HiGHS 1e-9)
    slack = tc.LP_SLACK + c.lp_residual
    assert c.lp_lower <= J * (1 + tc.LP_SLACK), "closed form below the LP's dual bound"
    assert c.lp_gap >= -slack, "the LP found less fuel than the closed form"
    assert c.lp_gap <= c.lp_bound + slack, "LP above the grid-averaged closed form"
    # the leading-order analysis (sigma linear across a step) needs arcs of >= 2 steps
    # and a unique multiplier; 1.5: the bound is sharp for a mid-step switch, 0.5 covers
    # the O(h^3) remainder
    if c.min_arc_steps >= 2 and np.isfinite(c.sigma_tol):
        assert c.lp_gap <= tc.H2_FACTOR * c.h2_bound + slack
    # (b) IPOPT at 1e-13 on a structure with exact propagation: 1e-8 (issue 5) is loose
    assert c.nlp_fuel_error <= tc.SWITCH_TOL
    if c.unique:
        assert c.switch_error <= tc.SWITCH_TOL, "switch times differ (or their number)"
    # (c) where the switches determine the multiplier (sigma_tolerance's argument)
    if np.isfinite(c.sigma_tol):
        assert c.sigma_error <= c.sigma_tol
        assert c.class_mismatch == 0
        if c.unique:
            # the NLP's stationarity in the durations fixes nu; conditioned like the
            # switch pairs (<= ~1/sin 2 beta), at IPOPT's dual tolerance 1e-11
            assert c.nu_error <= 1e-6
    # (d) issue 5: below 1e-6 relative; the plan itself rests (exact propagation, 1e-10
    # as in minfuel_checks)
    assert c.terminal_error <= 1e-10
    # the upper bound is a feasible plan (exact correction, rest to 1e-9 of the initial
    # state) and neither interval is negative beyond rounding (never clipped)
    assert c.cert_valid, c.cert_reason
    assert c.upper_terminal_error <= 1e-9
    assert c.nlp_certified
    assert c.interval <= tc.CERT_TOL
    assert c.interval_nlp <= tc.CERT_TOL


# --------------------------------------------------------------------------- rigid
def rigid_state(region: int, N: float, V: float, a: float, b: float) -> tuple:
    """A state in R1..R4 (5.54) of speed scale ``V`` (length ``V^2/N``): ``a`` in (0, 1]
    sets the speed, ``b >= 0`` the distance from the switch curve."""
    L = V * V / N
    if region in (1, 3):
        x2 = V * a
        x1 = -x2 * x2 / (2 * N) + L * (0.05 + b)
    else:
        x2 = -V * max(a, 0.1)
        x1 = x2 * x2 / (2 * N) + L * (0.02 + b)     # off gamma (test_state_on_gamma)
    s = 1.0 if region in (1, 4) else -1.0
    return (s * x1, s * x2)


@PROPERTY
@given(region=st.sampled_from([1, 2, 3, 4]), N=st.floats(0.3, 3.0), V=st.floats(0.2, 2.0),
       a=st.floats(0.0, 1.0), b=st.floats(0.0, 3.0), f=st.floats(1.02, 8.0))
def test_rigid_fixed_horizon(region, N, V, a, b, f):
    """Rigid modes, every region and horizons from near the minimum time to 8 times it:
    ``{-+N, 0, +-N}`` (unique) or, in R2/R4 beyond (5.57), the coast-first plan of
    App. B.2 (fuel compared only; the LP is exact there on any grid with room to spare,
    so K = 40)."""
    x0 = rigid_state(region, N, V, a, b)
    assert int(rigid_region(*x0, N)) == region
    Tmin = modal_minimum_time(0.0, x0, N)
    T = f * Tmin
    b2 = T >= float(rigid_free_time(*x0, N))
    # K = 40 only with room: the grid's own minimum time exceeds T_min by O(h)
    K = 40 if b2 and T - Tmin >= 0.25 * T else 600
    c = tc.compare_mode(0.0, x0, N, T, K, label=f"R{region}", lp_interval=True)
    assert c.unique == (not b2)
    assert_agreement(c)


# --------------------------------------------------------------------------- elastic
#: issue 9's known failure: the refinement of the LP dual's four-switch structure drove
#: the second pulse to zero and locked onto a two-switch plan of fuel 0.054232 (optimum
#: 0.053960), test_elastic_fixed_horizon failed whenever Hypothesis drew it
LOCK_IN = dict(w=2.5, N=0.33828966697299906, lrho=-0.4, phase=-2.4871861089018017, f=5.0)


@example(**LOCK_IN)
@PROPERTY
@given(w=st.floats(0.5, 4.0), N=st.floats(0.3, 3.0), lrho=st.floats(-1.3, 0.9),
       phase=st.floats(-np.pi, np.pi), f=st.floats(1.02, 5.0))
def test_elastic_fixed_horizon(w, N, lrho, phase, f):
    """Elastic modes: states from deep inside the bound's own length (``rho = r0 w^2 /
    Nhat`` = 0.05, thin strokes, P close to 1) to several strokes' worth (rho = 8), every
    direction (inside and outside the control sector), horizons from 1.02 to 5 times the
    minimum time.  K resolves the period by >= 80 steps (w h <= pi/40)."""
    r0 = 10.0**lrho * N / w**2
    x0 = (r0 * np.cos(phase), r0 * w * np.sin(phase))
    T = f * modal_minimum_time(w, x0, N)
    K = int(np.clip(np.ceil(40 * w * T / np.pi), 400, 3000))
    c = tc.compare_mode(w, x0, N, T, K, label="elastic", lp_interval=True)
    assert c.unique
    assert_agreement(c)


def test_refinement_lock_in_is_escaped_and_certified():
    """The known failure of issue 9 (:data:`LOCK_IN`), with the optimum established
    without the closed form: the LP on K = 400 steps brackets it by its own interval,
    ``L(nu_h)`` (weak duality at its dual) and the fuel of its control after the exact
    correction of its terminal miss, 2e-5 wide, which excludes the locked-in 0.054232.
    The LP dual's structure refined alone still locks in (its certificate is valid but
    1.4e-2 wide: not certified); :func:`certified_switch_times` re-derives the structure
    from that refinement's multiplier and certifies 0.053960 to 1e-6, inside the LP's
    interval and equal to the closed form's fuel to 1e-8 (two independent sides)."""
    from imsc_opt.optimum.certificate import certify, feasible_upper_bound
    from imsc_opt.optimum.dual_bound import arcs_from_costate, fuel_lower_bound
    from imsc_opt.optimum.lp import solve_fuel_lp
    from imsc_opt.optimum.nlp import certified_switch_times, refine_switch_times

    w, N = LOCK_IN["w"], LOCK_IN["N"]
    r0 = 10.0 ** LOCK_IN["lrho"] * N / w**2
    x0 = (r0 * np.cos(LOCK_IN["phase"]), r0 * w * np.sin(LOCK_IN["phase"]))
    T = LOCK_IN["f"] * modal_minimum_time(w, x0, N)
    prob = tc.mode_problem(w, x0, N, T)
    lp = solve_fuel_lp(prob, 400)
    lo = fuel_lower_bound(prob, lp.nu).certified
    steps = [[(k * lp.h, (k + 1) * lp.h, float(u)) for k, u in enumerate(lp.u[:, 0])]]
    ub = feasible_upper_bound(prob, steps)
    assert ub.feasible
    hi = ub.fuel
    assert lo <= hi and hi - lo <= 3e-5 * hi        # measured 2.0e-5 (O(h^2) of the LP)
    assert 0.05395 < lo and hi < 0.05397            # the optimum, 0.053960 to 1e-5
    assert not lo <= 0.054232 <= hi                  # the lock-in is refuted
    first = refine_switch_times(prob, arcs_from_costate(prob, lp.nu))
    c1 = certify(prob, first.arcs, first.nu)
    assert first.fuel > hi and c1.valid and not c1.certified
    cert = certified_switch_times(prob, lp)
    # the width may be negative by rounding only (the certificate's own validity rule:
    # -margin, here 1.5e-11; measured -2.2e-15 since the costates are in closed form)
    assert cert.certified and -cert.certificate.margin <= cert.gap <= tc.CERT_TOL
    assert cert.certificate.upper.terminal_error <= 1e-9
    assert lo <= cert.upper <= hi
    assert cert.upper == pytest.approx(modal_plan(w, x0, N, T).fuel, rel=tc.SWITCH_TOL)


def test_switch_times_of_a_large_state():
    """Found by ``test_rigid_fixed_horizon``: a rigid mode 18 lengths from rest with a long
    horizon (x(T) sums terms of ~1e3) made IPOPT stall at its absolute 1e-13 on the
    unscaled terminal rows (rounding floor ~1e-13): 'Maximum_Iterations_Exceeded' even
    from the closed form's own arcs.  :func:`refine_switch_times` now writes those rows in
    units of the state scale; the refined switch times and fuel agree to 1e-12."""
    from imsc_opt.optimum.nlp import refine_switch_times

    x0, N = (18.327272727272728, 0.0), 0.30078125
    T = 6.625 * modal_minimum_time(0.0, x0, N)
    p = modal_plan(0.0, x0, N, T)
    prob = tc.mode_problem(0.0, x0, N, T)
    arcs = [(a, b + 0.01 * (k == 0) - 0.01 * (k == 1), lv) for k, (a, b, lv) in
            enumerate(p.arcs)]
    arcs = [(a + 0.01 * (k == 1) - 0.01 * (k == 2), b, lv) for k, (a, b, lv) in
            enumerate(arcs)]
    r = refine_switch_times(prob, [arcs])
    assert r.status == "Solve_Succeeded"
    assert r.fuel == pytest.approx(p.fuel, rel=1e-12)
    assert np.allclose(r.switch_times[0], p.switch_times, rtol=0, atol=1e-12 * T)
    assert np.allclose(r.nu, tc.plan_nu(p, T), rtol=1e-9)


# --------------------------------------------------------------------------- fixed set
@pytest.mark.parametrize("case", tcmp._fixed_cases(), ids=lambda c: c[0])
def test_fixed_states_of_the_verify_checks(case):
    """The fixed set of ``imsc-opt verify`` (every rigid region, R2/R4 on both sides of
    (5.57), the four elastic patterns, near the minimum time, long horizons)."""
    label, w, x0, N, f, *k = case
    T = f * modal_minimum_time(w, x0, N)
    c = tc.compare_mode(w, x0, N, T, k[0] if k else tc.FIXED_K, label=label,
                        lp_interval=True)
    assert_agreement(c)


def test_fixed_set_covers_every_region_and_pattern():
    kinds = set()
    for _label, w, x0, N, f, *_ in tcmp._fixed_cases():
        p = modal_plan(w, x0, N, f * modal_minimum_time(w, x0, N))
        kinds.add(p.kind.split(",")[0].split(" {")[0])
    assert kinds >= {"rigid R1", "rigid R2", "rigid R3", "rigid R4", "elastic: full",
                     "elastic: first cut", "elastic: last cut", "elastic: both cut"}


def test_observed_order_is_two():
    """``J_h - J*`` is O(h^2) (transcription_checks (a)); a fit over K = 300..2400 on the
    12-switch elastic case gives 2 +- 0.25 (the per-switch constants move with the
    switches' positions in the grid; an O(h) law would give 1)."""
    p, gaps = tc.measured_order()
    assert np.all(gaps > 0)
    assert abs(p - 2.0) <= 0.25


# --------------------------------------------------------------------------- App. B.2
def test_rigid_non_unique_optimum_same_fuel_different_controls():
    """App. B.2: from R4 with a horizon beyond (5.57) every non-negative control reaching
    rest costs ``|x2(0)|``.  HiGHS (a simplex vertex) and Clarabel (an interior point,
    near the centre of the optimal face) return different controls of the same fuel, both
    equal to the closed form's; the closed form's own plan (coast, then brake on gamma+)
    is a third.  So fuel is compared, never control histories."""
    from imsc_opt.optimum.lp import solve_fuel_lp

    x0, N = (1.0, -0.5), 1.0
    T = 3.0 * modal_minimum_time(0.0, x0, N)
    assert T > float(rigid_free_time(*x0, N))
    plan = modal_plan(0.0, x0, N, T)
    assert plan.fuel == pytest.approx(0.5, rel=1e-15)
    prob = tc.mode_problem(0.0, x0, N, T)
    K = 200
    a = solve_fuel_lp(prob, K, solver="HIGHS")
    b = solve_fuel_lp(prob, K, solver="CLARABEL")
    # the fuels: HiGHS to its feasibility tolerance, Clarabel to its gap tolerance 1e-10
    assert a.fuel == pytest.approx(plan.fuel, rel=1e-9)
    assert b.fuel == pytest.approx(plan.fuel, rel=1e-8)
    ua, ub = a.u[:, 0], b.u[:, 0]
    assert np.all(ua >= -1e-9) and np.all(ub >= -1e-9)        # no reverse thrust
    zoh = tc.step_average(plan, a.t)[0]
    # three optimal controls, pairwise different by a sizeable part of the fuel
    for u, v in ((ua, ub), (ua, zoh), (ub, zoh)):
        assert a.h * np.sum(np.abs(u - v)) > 0.05 * plan.fuel
    # the multiplier is unique all the same (sigma = -p2 = 1): both duals agree with the
    # closed form's costate (eta1 = 0, eta2 = -1)
    for r in (a, b):
        assert np.allclose(r.sigma[:, 0], 1.0, atol=1e-6)
    assert np.allclose(tc.plan_nu(plan, T), [0.0, -1.0])


def test_state_on_gamma():
    """On the switch curve (R4's boundary gamma+, measure zero, kept out of the random
    states): the single arc ``{+N}`` is the unique optimum (the control mass ``|x2|``
    must have its centroid at ``|x2|/(2 Nhat)``, the earliest possible) although its
    costate is App. B.2's ``eta1 = 0``; the multipliers form a family, so the switching
    functions are not compared, and the two-arc switch-time NLP is over-determined, so
    (b) is not run.  The LP bracket and the certificate hold."""
    N, x2 = 1.0, -0.6
    x0 = (x2 * x2 / (2 * N), x2)
    T = 2.0 * modal_minimum_time(0.0, x0, N)
    p = modal_plan(0.0, x0, N, T)
    assert p.n_arcs == 1 and p.costate["eta1"] == 0.0 and tc.on_switch_curve(p)
    assert tc.plan_is_unique(p)
    c = tc.compare_mode(0.0, x0, N, T, 600, refine=False, lp_interval=True)
    assert np.isnan(c.sigma_tol)
    assert c.lp_lower <= c.fuel * (1 + tc.LP_SLACK)
    assert -tc.LP_SLACK - c.lp_residual <= c.lp_gap <= c.lp_bound + tc.LP_SLACK + c.lp_residual
    assert c.interval <= tc.CERT_TOL


# --------------------------------------------------------------------------- can fail
def _elastic_case():
    w, x0, N = 2.0, (1.0, 0.0), 1.0
    T = 3.0 * modal_minimum_time(w, x0, N)
    return w, x0, N, T, modal_plan(w, x0, N, T)


def test_a_moved_switch_time_is_caught():
    """A stroke end moved by 1e-6 T: the refined switch times (from the LP, which never
    sees the closed form) disagree by ~1e-6 > 1e-8."""
    w, x0, N, T, p = _elastic_case()
    arcs = [list(a) for a in p.arcs]
    k = next(i for i, a in enumerate(arcs) if a[2] != 0)
    arcs[k][1] += 1e-6 * T
    arcs[k + 1][0] += 1e-6 * T
    bad = plan_from_arcs(w, x0, arcs, bound=N, horizon=T, costate=p.costate, kind=p.kind)
    c = tc.compare_mode(w, x0, N, T, 800, plan=bad)
    assert 3e-7 < c.switch_error
    assert c.switch_error > tc.SWITCH_TOL


def test_a_suboptimal_plan_is_caught():
    """The time-optimal bang-bang control of a rigid mode, then rest, reaches rest by the
    horizon but costs more than the minimum: the LP (and the NLP) find less fuel."""
    x0, N = (1.0, 0.5), 1.0
    Tmin = modal_minimum_time(0.0, x0, N)
    T = 2.0 * Tmin
    good = modal_plan(0.0, x0, N, T)
    tm = modal_plan(0.0, x0, N, Tmin)           # {-N, +N}
    bad = plan_from_arcs(0.0, x0, tm.arcs, bound=N, horizon=T, costate=good.costate,
                         kind="time-optimal")
    assert bad.terminal_error < 1e-12 and bad.fuel > 1.2 * good.fuel
    c = tc.compare_mode(0.0, x0, N, T, 600, plan=bad)
    assert c.lp_gap < -(tc.LP_SLACK + c.lp_residual)
    assert c.nlp_fuel_error > 0.1


@pytest.mark.parametrize("change", ["phase", "sign"])
def test_a_wrong_costate_is_caught(change):
    """A costate phase off by 3e-3 rad: the NLP's multiplier disagrees (> 1e-6) and the
    dual bound at the wrong multiplier no longer closes the interval below 1e-6; a
    costate of the wrong sign: the switching function disagrees by O(1)."""
    w, x0, N, T, p = _elastic_case()
    cs = dict(p.costate)
    if change == "phase":
        cs["theta"] += 3e-3
    else:
        cs["P"] = -cs["P"]
    bad = dataclasses.replace(p, costate=cs)
    c = tc.compare_mode(w, x0, N, T, 800, plan=bad)
    assert c.nu_error > 1e-6
    if change == "phase":
        assert c.interval > tc.CERT_TOL
    else:
        assert c.sigma_error > c.sigma_tol and c.sigma_error > 1.0


def test_the_verify_checks_pass_on_the_default_case():
    """``imsc-opt verify``'s transcription checks on Ch. VI (thin, sub-step strokes:
    arcs of 0.04-0.6 steps at K = 2000)."""
    from imsc_opt.cases import load_case
    from imsc_opt.verify import Context

    ctx = Context(load_case(None))
    results = [f(ctx) for f in tc.CHECKS]
    assert all(r.name.startswith("transcription.") for r in results)
    assert all(r.passed for r in results), [r for r in results if not r.passed]
    case, _ = tc._comparisons(ctx)
    assert len(case) == 4 and max(c.min_arc_steps for c in case) < 1
