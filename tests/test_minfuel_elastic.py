"""Elastic-mode minimum-fuel control (Ch. V.3, App. D): closed forms against independent
references (exact propagation, Lagrangian dual, reachable-set support function, LP)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from test_minfuel_support import dual_value, lp_fuel, multiplier_from_costate

from imsc_opt.errors import InputError
from imsc_opt.minfuel.elastic import (
    elastic_minimum_time,
    elastic_plan,
    elastic_solve,
    elastic_strokes,
    minimum_strokes,
    stroke_options,
    strokes_for_fuel,
)

omegas = st.floats(0.2, 30.0)
bounds = st.floats(0.05, 50.0)


@st.composite
def states(draw):
    """(x0, w, N): generic points over many amplitude scales, both axes, the two last
    circles (centres +-Nhat/w^2 through the origin), the circle centres, the origin."""
    w, N = draw(omegas), draw(bounds)
    h = N / w**2
    kind = draw(st.sampled_from(["generic", "generic", "x1 axis", "x2 axis", "last circle",
                                 "centre", "origin"]))
    r = h * 10.0 ** draw(st.floats(-3.0, 2.0))
    phi = draw(st.floats(0.01, np.pi - 0.01)) * draw(st.sampled_from([-1.0, 1.0]))
    if kind == "generic":
        z = r * np.exp(1j * phi)
    elif kind == "x1 axis":
        z = draw(st.sampled_from([-1.0, 1.0])) * r
    elif kind == "x2 axis":
        z = 1j * draw(st.sampled_from([-1.0, 1.0])) * r
    elif kind == "last circle":
        c = draw(st.sampled_from([-h, h]))
        z = c + abs(c) * np.exp(1j * phi)
    elif kind == "centre":
        z = draw(st.sampled_from([-h, h]))
    else:
        z = 0.0
    return np.array([np.real(z), np.imag(z) * w]), w, N


def moment_target(x0, w, N):
    return 1j * (x0[0] + 1j * x0[1] / w) * w**2 / N


def tmin_of(x0, w, N):
    return float(elastic_minimum_time(x0[0], x0[1], w, N))


@given(states(), st.sampled_from([1.0, 1.0 + 1e-9, 1.01, 1.3, 2.0, 5.0, 20.0, 200.0]))
@settings(max_examples=examples(500), deadline=None)
def test_fixed_horizon_plan_is_consistent(sxn, factor):
    x0, w, N = sxn
    tmin = tmin_of(x0, w, N)
    T = tmin * factor if tmin > 0 else factor
    sol = elastic_solve(x0[0], x0[1], w, N, T)
    assert sol.violation <= 1.0
    p = sol.plan()
    assert p.exists
    assert p.terminal_error < 1e-9
    r0w = float(np.hypot(x0[0], x0[1] / w)) * w
    assert p.fuel >= r0w * (1 - 1e-12)                  # (5.97) lower bound
    assert p.fuel <= N * T * (1 + 1e-9) + 1e-300         # never more than full thrust
    assert p.final_time <= T * (1 + 1e-9) + 1e-300
    assert float(sol.fuel) == pytest.approx(p.fuel, rel=1e-9, abs=1e-300)
    assert np.all(np.abs(p.levels) <= N)
    # strokes alternate in sign and have equal width except the cut ends (5.83)
    on = p.levels != 0
    lv = p.levels[on]
    assert np.all(lv[1:] * lv[:-1] < 0)
    widths = (p.ends - p.starts)[on]
    if widths.size > 2:
        assert np.allclose(widths[1:-1], widths[1], rtol=1e-9, atol=1e-12 / w)
    if factor == 1.0 and tmin > 0:
        # at the minimum time: bang-bang (no coasting), the time-optimal control
        assert p.fuel == pytest.approx(N * tmin, rel=1e-5)


@given(states(), st.floats(1.0, 30.0), st.floats(1.0, 3.0))
@settings(max_examples=examples(200), deadline=None)
def test_fuel_nonincreasing_in_horizon(sxn, f1, f2):
    x0, w, N = sxn
    tmin = max(tmin_of(x0, w, N), 1e-3 / w)
    a = elastic_plan(x0, w, N, tmin * f1).fuel
    b = elastic_plan(x0, w, N, tmin * f1 * f2).fuel
    assert b <= a * (1 + 1e-10) + 1e-300


@given(states(), st.sampled_from([1.001, 1.2, 2.0, 7.0]))
@settings(max_examples=examples(120), deadline=None)
def test_dual_certificate(sxn, factor):
    """Fuel equals the Lagrangian dual at the plan's costate ``p2 = P sin(wt + theta)``:
    zero duality gap, so the closed form is the minimum (weak duality)."""
    x0, w, N = sxn
    tmin = tmin_of(x0, w, N)
    if tmin == 0:
        return
    T = tmin * factor
    p = elastic_plan(x0, w, N, T)
    mu = multiplier_from_costate(w, T, p.costate)
    g = dual_value(w, x0, N, T, mu)
    assert g <= p.fuel * (1 + 1e-8) + 1e-14
    assert p.fuel - g <= 1e-7 * p.fuel + 1e-14


def support_gap(G, S, n=4096):
    """``max_psi Re(G e^{-i psi}) - h_S(psi)``, ``h_S(psi) = int_0^S |cos(s - psi)| ds`` the
    support function of the set of moments reachable in normalised time ``S``: ``> 0``
    iff ``G`` is not reachable (grid over psi, refined around the maximiser)."""
    def H(psi):
        # int_0^S |cos(s - psi)| ds, with the primitive of |cos| on the real line
        def F(x):
            k = np.floor(x / np.pi + 0.5)
            return 2.0 * k + (-1.0) ** k * np.sin(x)
        return F(S - psi) - F(-psi)

    psi = np.linspace(-np.pi, np.pi, n, endpoint=False)
    g = np.real(G * np.exp(-1j * psi)) - H(psi)
    k = int(np.argmax(g))
    fine = np.linspace(psi[k] - 2 * np.pi / n, psi[k] + 2 * np.pi / n, 4001)
    return float(np.max(np.real(G * np.exp(-1j * fine)) - H(fine)))


@given(states())
@settings(max_examples=examples(300), deadline=None)
def test_minimum_time_against_reachable_set(sxn):
    """The minimum time is where ``G`` enters the reachable set: just outside it below
    ``T_min``, inside at ``T_min`` (support function, independent of the closed form)."""
    x0, w, N = sxn
    G = moment_target(x0, w, N)
    S = tmin_of(x0, w, N) * w
    if S == 0:
        assert abs(G) == 0
        return
    scale = max(abs(G), 1.0)
    assert support_gap(G, S) <= 1e-9 * scale
    assert support_gap(G, S * (1 - 1e-4)) > 0


@given(st.floats(0.5, 4.0), st.floats(0.3, 3.0), st.floats(-2.0, 2.0), st.floats(-4.0, 4.0),
       st.sampled_from([1.05, 1.5, 3.0]))
@settings(max_examples=examples(25), deadline=None)
def test_lp_cross_check(w, N, x1, x2, factor):
    """ZOH linear program (HiGHS) on K = 400 steps: an upper bound within O(h)."""
    x0 = [x1, x2]
    tmin = tmin_of(x0, w, N)
    if tmin < 1e-3:
        return
    T = tmin * factor
    p = elastic_plan(x0, w, N, T)
    lp = lp_fuel(w, x0, N, T, 400)
    h = T / 400
    assert lp >= p.fuel * (1 - 1e-7) - 1e-9
    assert lp - p.fuel <= N * h * (p.n_arcs + 1)


@given(st.floats(0.5, 4.0), st.floats(0.3, 3.0), st.floats(-2.0, 2.0), st.floats(-4.0, 4.0))
@settings(max_examples=examples(10), deadline=None)
def test_lp_infeasible_below_minimum_time(w, N, x1, x2):
    """Below the minimum time the (restricted) ZOH LP must be infeasible."""
    tmin = tmin_of([x1, x2], w, N)
    if tmin < 1e-2:
        return
    assert np.isnan(lp_fuel(w, [x1, x2], N, 0.98 * tmin, 400))


def test_outside_sector_stroke_formulas():
    """Point on the x1 axis (outside the sector, Fig. 5.9's case): (D2.6), (5.93)-(5.96),
    costate (5.85, 5.87)."""
    w, N, r0 = 2.0, 1.0, 1.3
    x0 = [r0, 0.0]
    for n in (3, 4, 7, 40):
        p = elastic_plan(x0, w, N, strokes=n)
        rho1 = r0 * w**2 / (2 * n * N)
        assert p.strokes == n and p.terminal_error < 1e-12
        assert p.fuel == pytest.approx(2 * n * N / w * np.arcsin(rho1), rel=1e-13)
        assert p.fuel / (r0 * w) == pytest.approx(np.arcsin(rho1) / rho1, rel=1e-13)
        assert p.final_time * w == pytest.approx(np.pi / 2 + (n - 1) * np.pi + np.arcsin(rho1),
                                                 rel=1e-13)
        assert p.costate["P"] == pytest.approx(1 / np.sqrt(1 - rho1**2), rel=1e-13)
        phase = np.angle(x0[0] + 1j * x0[1] / w)
        assert np.cos(p.costate["theta"] - (np.pi - phase)) == pytest.approx(1.0, abs=1e-13)
    # fewer strokes than (D2.7) allows: r0 w^2 / (2 N) = 2.6 needs n_c >= 3
    assert minimum_strokes(x0, w, N) == 3
    with pytest.raises(InputError, match="at least 3"):
        elastic_plan(x0, w, N, strokes=2)


def test_infimum_approached_as_strokes_grow():
    """(5.97): the n-stroke fuel decreases to r0 w; no minimum with free final time."""
    w, N, x0 = 3.0, 2.0, [0.2, -1.5]
    opts = stroke_options(x0, w, N, 400)
    assert np.all(np.diff(opts["fuel"]) < 0) and np.all(np.diff(opts["final_time"]) > 0)
    assert opts["fuel_ratio"][-1] - 1 < 1e-5
    p = elastic_plan(x0, w, N)
    assert not p.exists and "5.97" in p.message
    assert p.infimum_fuel == pytest.approx(np.hypot(0.2, 1.5 / 3.0) * 3.0, rel=1e-15)


@given(states(), st.integers(0, 6))
@settings(max_examples=examples(200), deadline=None)
def test_stroke_count_plans_are_fixed_time_optima(sxn, extra):
    """An n-stroke coast-ending plan (Table 6.2's kind) is the fixed-time optimum at its
    own final time; every stroke count from the minimum up exists."""
    x0, w, N = sxn
    if not np.any(x0):
        return
    n = minimum_strokes(x0, w, N) + extra
    p = elastic_plan(x0, w, N, strokes=n)
    # a state on a sector edge (to rounding) can have a first stroke of zero width
    assert n - 1 <= p.strokes <= n and p.terminal_error < 1e-9
    q = elastic_plan(x0, w, N, p.final_time)
    assert q.fuel == pytest.approx(p.fuel, rel=1e-9)


def test_inside_sector_closed_form():
    """Point on the x2/w axis (inside the sector, D.3): sin^2 beta of (D3.5, 5.88) with
    epsilon = 0, i.e. (r0/h)^2 / (4 n (n - 1))."""
    w, N, r0 = 4.0, 3.0, 0.9
    h = N / w**2
    for n in (3, 4, 8):
        p = elastic_plan([0.0, r0 * w], w, N, strokes=n)
        beta = np.arcsin(r0 / h / (2 * np.sqrt(n * (n - 1))))
        assert p.costate["P"] == pytest.approx(1 / np.cos(beta), rel=1e-13)
        assert p.terminal_error < 1e-12 and p.strokes == n
        # the full strokes have the width 2 beta / w
        widths = (p.ends - p.starts)[p.levels != 0]
        assert np.allclose(widths[1:], 2 * beta / w, rtol=1e-12)


def test_vectorised_plans_rest_and_do_not_interact():
    """Each batch element is a plan that rests at its horizon (exact moments of its arcs,
    computed in the test, to 1e-10 of the state) with the fuel of its arcs (1e-12), and
    the batch has no cross-talk: the reversed batch gives the same plans bit for bit.
    (``elastic_plan`` calls ``elastic_solve``: comparing the two would be a tautology.)"""
    from test_minfuel_support import arcs_final_state, arcs_fuel

    rng = np.random.default_rng(7)
    n = 300
    x1, x2 = rng.normal(size=(2, n))
    w = rng.uniform(0.5, 5, n)
    N = rng.uniform(0.2, 5, n)
    T = elastic_minimum_time(x1, x2, w, N) * rng.uniform(1, 6, n)
    sol = elastic_solve(x1, x2, w, N, T)
    rev = elastic_solve(x1[::-1], x2[::-1], w[::-1], N[::-1], T[::-1])
    assert np.array_equal(rev.fuel[::-1], sol.fuel)
    for i in range(0, n, 23):
        arcs = sol.plan(i).arcs
        assert arcs == rev.plan(n - 1 - i).arcs
        xf = arcs_final_state(w[i], (x1[i], x2[i]), arcs, T[i])
        scale = np.hypot(w[i] * x1[i], x2[i])
        assert abs(xf[0]) * w[i] < 1e-10 * scale and abs(xf[1]) < 1e-10 * scale
        assert sol.fuel[i] == pytest.approx(arcs_fuel(arcs), rel=1e-12)


def test_rest_and_bad_input():
    p = elastic_plan([0.0, 0.0], 2.0, 1.0)
    assert p.exists and p.fuel == 0 and p.arcs == []
    assert elastic_plan([0.0, 0.0], 2.0, 1.0, 0.0).fuel == 0
    tmin = tmin_of([1.0, 0.0], 2.0, 1.0)
    with pytest.raises(InputError, match="minimum time") as exc:
        elastic_plan([1.0, 0.0], 2.0, 1.0, 0.9 * tmin)
    stated = float(re.search(r"minimum time ([0-9.e+-]+) s", str(exc.value)).group(1))
    assert stated == pytest.approx(tmin, rel=1e-11)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(InputError, match="bound"):
            elastic_plan([1.0, 0.0], 2.0, bad, 10.0)
    for x0 in ([np.nan, 0.0], [0.0, np.inf], [1.0]):
        with pytest.raises(InputError, match="x0"):
            elastic_plan(x0, 2.0, 1.0, 10.0)
    with pytest.raises(InputError, match="omega"):
        elastic_plan([1.0, 0.0], -2.0, 1.0, 10.0)
    with pytest.raises(InputError, match="strokes"):
        elastic_plan([1.0, 0.0], 2.0, 1.0, 10.0, strokes=3)


@given(st.floats(0.2, 30.0), st.floats(0.05, 50.0), st.floats(-10.0, -6.0),
       st.floats(-np.pi, np.pi), st.sampled_from([1.0, 1.5, 10.0]))
@settings(max_examples=examples(100), deadline=None)
def test_tiny_states_absolute_accuracy(w, N, lg, phi, factor):
    """States far inside the control's own length ``Nhat/w^2`` (``rho = r0 w^2/Nhat`` down
    to 1e-10): short strokes whose ends are computed from angles of order 1, so the
    terminal error is measured absolutely (rounding of ``Nhat/w^2`` and of the horizon).
    The minimum time itself keeps its digits much further (see the next test)."""
    h = N / w**2
    z = h * 10.0**lg * np.exp(1j * phi)
    x0 = [z.real, z.imag * w]
    tmin = tmin_of(x0, w, N)
    # near the origin the oscillator is a double integrator: w T_min ~ 2 sqrt(|xi|/h)
    assert 0 < tmin * w <= 2.01 * np.sqrt(abs(z) / h) + 2 * abs(z) / h
    assert tmin * w >= 0.99 * abs(z) / h          # and at least the velocity-kill time
    p = elastic_plan(x0, w, N, tmin * factor)
    f = p.final_state
    assert np.hypot(f[0], f[1] / w) <= 1e-15 * h * factor
    assert p.fuel >= abs(z) * w * (1 - 1e-6)
    assert p.fuel <= N * tmin * factor * (1 + 1e-9)


def test_stroke_count_vectorised():
    """elastic_strokes over an array of stroke counts equals one plan per count."""
    x0, w, N = [0.3, -2.0], 2.5, 1.5
    ns = np.arange(minimum_strokes(x0, w, N), 30)
    sol = elastic_strokes(x0[0], x0[1], w, N, ns)
    assert np.all(sol.violation <= 1.0)
    for k in (0, 5, len(ns) - 1):
        p = elastic_plan(x0, w, N, strokes=int(ns[k]))
        assert sol.fuel[k] == pytest.approx(p.fuel, rel=1e-12)
        assert sol.final_time[k] == pytest.approx(p.final_time, rel=1e-12)


def test_minimum_time_of_tiny_states():
    """Near the origin the oscillator is a double integrator: T_min -> 2 sqrt(|xi|/N) for a
    displacement and (1 + sqrt 2) |xi'|/N for a velocity (C1.5), down to rho ~ 1e-150."""
    for e in (1e-8, 1e-20, 1e-80, 1e-140):
        assert tmin_of([e, 0.0], 1.0, 1.0) == pytest.approx(2 * np.sqrt(e), rel=1e-6)
        assert tmin_of([0.0, e], 1.0, 1.0) == pytest.approx((1 + np.sqrt(2)) * e, rel=1e-6)


def test_strokes_for_fuel_margin():
    """Fewest strokes within a fuel margin (Figs. 5.9, 5.10's choice of a final time)."""
    x0, w, N = [0.2, -1.5], 3.0, 2.0
    for margin in (0.1, 0.01, 1e-4):
        n = strokes_for_fuel(x0, w, N, margin)
        p = elastic_plan(x0, w, N, strokes=n)
        assert p.fuel <= (1 + margin) * p.infimum_fuel
        if n > minimum_strokes(x0, w, N):
            q = elastic_plan(x0, w, N, strokes=n - 1)
            assert q.fuel > (1 + margin) * q.infimum_fuel
    with pytest.raises(InputError, match="margin"):
        strokes_for_fuel(x0, w, N, 0.0)


def _mp_rest_error(plan, x0, w):
    """Terminal amplitude of ``plan`` from ``x0`` relative to the initial one, propagated
    arc by arc in 50-digit arithmetic (the oscillator's exact solution, independent of
    the package's propagation)."""
    import mpmath as mp

    with mp.workdps(50):
        W = mp.mpf(w)
        x, v = mp.mpf(x0[0]), mp.mpf(x0[1])
        for s, e, u in zip(plan.starts, plan.ends, plan.levels):
            d = mp.mpf(e) - mp.mpf(s)
            c = mp.mpf(u) / W**2
            x, v = (c + (x - c) * mp.cos(W * d) + v / W * mp.sin(W * d),
                    -(x - c) * W * mp.sin(W * d) + v * mp.cos(W * d))
        r0 = mp.sqrt(mp.mpf(x0[0]) ** 2 + (mp.mpf(x0[1]) / W) ** 2)
        return float(mp.sqrt(x**2 + (v / W) ** 2) / r0)


#: the free lattice's elastic mode 6 with the report's placement, M = 100, impulse at
#: node 8 DOF 1 (atlas point grid:k/8): a state 4.6e-13 of the control's own length
FREE_MODE6 = dict(x0=[0.0, -1.51733091e-12], omega=12.710283008447634,
                  bound=41.47894950767698)


@pytest.mark.parametrize("T", [0.01219089181770832, 0.035101074291108085,
                               0.10106606102436073, 0.2909981787528178, 2.412460067038698])
def test_small_state_at_short_horizons_reaches_rest(T):
    """Mode 6 of the free lattice at the atlas's grid horizons 0/8, 1/8, 2/8, 3/8, 5/8:
    its two cut strokes (both cut, m = 2) are ~5e-13 long inside windows of order one;
    the window form ``a + beta`` kept only their absolute digits and left the mode 4e-3,
    1.9e-3, 5e-4 of its amplitude from rest at the first three.  The plan must reach
    rest (50-digit propagation), spend at least the infimum ``r0 w`` (5.97) and, the
    state being a velocity, no more than a hair above it."""
    from imsc_opt.minfuel.audit import TERMINAL_TOL, audit_plan

    x0, w, N = FREE_MODE6["x0"], FREE_MODE6["omega"], FREE_MODE6["bound"]
    sol = elastic_solve(x0[0], x0[1], w, N, T)
    assert T >= float(sol.minimum_time)
    p = elastic_plan(x0, w, N, T)
    assert _mp_rest_error(p, x0, w) <= 1e-12
    a = audit_plan(p, x0, w, N, T)
    assert a.passed and a.terminal_error_relative <= TERMINAL_TOL
    inf = abs(x0[1])
    assert inf * (1 - 1e-12) <= p.fuel <= inf * (1 + 1e-9)
    assert np.max(np.abs(p.levels)) <= N and p.final_time <= T


@pytest.mark.parametrize("rho", [1e-10, 1e-7, 1e-4, 0.3])
def test_two_cut_strokes_of_small_states_reach_rest(rho):
    """Both-cut plans with two strokes (horizons below pi) over phases and horizons from
    the minimum time up: the end strokes' own closed form keeps them at rest to 1e-9 of
    the initial amplitude (the window form missed by up to 6e-6 at rho = 1e-10)."""
    from imsc_opt.minfuel.audit import audit_plan

    for phi in np.linspace(-np.pi, np.pi, 9)[:-1] + 0.1:
        x0 = [rho * np.cos(phi), rho * np.sin(phi)]
        tmin = tmin_of(x0, 1.0, 1.0)
        for S in [tmin, tmin * (1 + 1e-12), tmin * 1.001, tmin * 1.1, tmin * 2, 0.5, 2.0, 3.0]:
            if S < tmin:
                continue
            p = elastic_plan(x0, 1.0, 1.0, S)
            a = audit_plan(p, x0, 1.0, 1.0, S)
            assert a.passed, (phi, S, a.reasons)
            assert _mp_rest_error(p, x0, 1.0) <= 1e-9
