"""Rigid-body mode minimum-fuel control (Ch. V.2, App. B, C): every part of the plane."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from test_minfuel_support import dual_value, lp_fuel, multiplier_from_costate

from imsc_opt.errors import InputError
from imsc_opt.minfuel.rigid import (
    approach_horizon,
    reachable_boundary,
    rigid_free_time,
    rigid_minimum_time,
    rigid_plan,
    rigid_region,
    rigid_solve,
)

bounds = st.floats(0.05, 20.0)
coord = st.floats(-10.0, 10.0).filter(lambda v: v == 0 or abs(v) > 1e-100)


@st.composite
def states(draw):
    """States anywhere: generic, on gamma+ / gamma-, on either axis, the origin."""
    N = draw(bounds)
    kind = draw(st.sampled_from(["generic", "gamma+", "gamma-", "x1 axis", "x2 axis",
                                 "origin"]))
    v = draw(coord)
    if kind == "generic":
        x = (draw(coord), v)
    elif kind == "gamma+":
        x = (v * v / (2 * N), -abs(v))
    elif kind == "gamma-":
        x = (-v * v / (2 * N), abs(v))
    elif kind == "x1 axis":
        x = (v, 0.0)
    elif kind == "x2 axis":
        x = (0.0, v)
    else:
        x = (0.0, 0.0)
    return np.array(x, dtype=float), N


def test_regions_of_5_54():
    N = 2.0
    pts = {(1.0, 0.0): 1, (-1.0, 0.0): 3, (0.0, 1.0): 1, (0.0, -1.0): 3, (-1.0, 1.0): 2,
           (1.0, -1.0): 4, (0.0, 0.0): 0, (0.25, -1.0): 4, (-0.25, 1.0): 2,
           (0.25 - 1e-12, -1.0): 3, (-0.25 + 1e-12, 1.0): 1}
    for (x1, x2), code in pts.items():
        assert rigid_region(x1, x2, N) == code, (x1, x2)


def test_known_values():
    # from (1, 0) with N = 1: T_min = 2 sqrt(x1/N) = 2; T = 5: fuel = 5 - sqrt(25 - 4)
    p = rigid_plan([1.0, 0.0], 1.0, 5.0)
    assert p.minimum_time == pytest.approx(2.0, rel=1e-15)
    assert p.fuel == pytest.approx(5.0 - np.sqrt(21.0), rel=1e-14)
    assert [u for _, _, u in p.arcs] == [-1.0, 0.0, 1.0]
    # switch times (5.56): (T + x2/N -+ sqrt(D)) / 2
    assert p.switch_times == pytest.approx([(5 - np.sqrt(21)) / 2, (5 + np.sqrt(21)) / 2],
                                           rel=1e-14)
    # R2, free final time: {0, -N}, fuel |x2|, t_f (5.57) = |x1|/x2 + x2/(2N)
    p = rigid_plan([-1.0, 1.0], 1.0)
    assert p.exists and p.fuel == pytest.approx(1.0) and p.final_time == pytest.approx(1.5)
    assert [u for _, _, u in p.arcs] == [0.0, -1.0]
    # on gamma+: a single +N arc for every horizon
    for T in (None, 1.0, 7.0):
        p = rigid_plan([0.5, -1.0], 1.0, T)
        assert p.arcs == [(0.0, 1.0, 1.0)]


def test_origin_and_no_minimum():
    p = rigid_plan([0.0, 0.0], 3.0)
    assert p.exists and p.fuel == 0 and p.final_time == 0 and p.arcs == []
    p = rigid_plan([0.0, 0.0], 3.0, 2.0)
    assert p.exists and p.fuel == 0
    for x0 in ([1.0, 0.0], [1.0, 2.0], [-1.0, -2.0], [0.0, 1.0]):
        p = rigid_plan(x0, 1.0)
        assert not p.exists and np.isnan(p.fuel) and p.final_time == np.inf
        assert "App. B.1" in p.message
        assert p.infimum_fuel == abs(x0[1])
        assert rigid_free_time(*x0, 1.0) == np.inf


def test_infimum_approached_along_app_b1():
    """R1: fixed-T fuel = |x2| + 2 eps, with T(eps) of (B1.7); -> |x2| as T -> inf."""
    x0, N = [1.0, 0.7], 2.0
    for eps in (0.5, 0.1, 1e-3):
        T = approach_horizon(x0, N, eps)
        p = rigid_plan(x0, N, T)
        assert p.fuel == pytest.approx(0.7 + 2 * eps, rel=1e-10)
    fuels = [rigid_plan(x0, N, T).fuel for T in (10.0, 100.0, 1e4, 1e6)]
    assert np.all(np.diff(fuels) < 0) and fuels[-1] - 0.7 < 1e-5


@given(states(), st.sampled_from([1.0, 1.0 + 1e-9, 1.01, 1.5, 3.0, 50.0, 1e4]))
@settings(max_examples=examples(400), deadline=None)
def test_fixed_horizon_every_region(sn, factor):
    x0, N = sn
    tmin = float(rigid_minimum_time(x0[0], x0[1], N))
    T = tmin * factor if tmin > 0 else factor
    p = rigid_plan(x0, N, T)
    assert p.exists
    assert p.terminal_error < 1e-9 * max(1.0, factor)
    assert p.final_time <= T * (1 + 1e-12) + 1e-300
    # lower bound |x2(0)| and the trivial upper bound N T (the arcs hold absolute times:
    # the fuel from them carries ~eps N T of rounding)
    assert p.fuel >= abs(x0[1]) * (1 - 1e-12) - 4e-16 * N * T
    assert p.fuel <= N * T * (1 + 1e-12) + 1e-300
    assert np.all(np.abs(p.levels) <= N) and p.n_arcs <= 3
    if factor == 1.0 and tmin > 0:
        # at the minimum time the plan is the bang-bang time-optimal control
        assert p.fuel == pytest.approx(N * tmin, rel=1e-7)


@given(states())
@settings(max_examples=examples(300), deadline=None)
def test_free_final_time_every_region(sn):
    x0, N = sn
    p = rigid_plan(x0, N)
    reg = int(rigid_region(x0[0], x0[1], N))
    if reg in (1, 3):
        assert not p.exists
        return
    # arcs hold absolute times: a long coast (t_f >> T_min) costs ~eps t_f / T_min
    ratio = p.final_time / p.minimum_time if p.minimum_time > 0 else 1.0
    assert p.exists and p.terminal_error < 1e-12 * max(1.0, ratio)
    # the arcs hold absolute times: the fuel from them is exact up to ~eps N t_f
    assert abs(p.fuel - abs(x0[1])) <= 8e-16 * (abs(x0[1]) + N * p.final_time)
    assert p.final_time == pytest.approx(float(rigid_free_time(x0[0], x0[1], N)), rel=1e-12)
    # and it is the same plan for any horizon above (5.57): arrival before T
    q = rigid_plan(x0, N, 2 * p.final_time + 1)
    assert q.fuel == pytest.approx(p.fuel, rel=1e-14) and q.final_time == p.final_time


@given(states(), st.floats(1.0, 20.0), st.floats(1.0, 3.0))
@settings(max_examples=examples(200), deadline=None)
def test_fuel_nonincreasing_in_horizon(sn, f1, f2):
    x0, N = sn
    tmin = max(float(rigid_minimum_time(x0[0], x0[1], N)), 1e-3)
    a = rigid_plan(x0, N, tmin * f1).fuel
    b = rigid_plan(x0, N, tmin * f1 * f2).fuel
    assert b <= a * (1 + 1e-12) + 1e-15


@given(states(), st.sampled_from([1.0001, 1.3, 2.0, 10.0]))
@settings(max_examples=examples(120), deadline=None)
def test_dual_certificate(sn, factor):
    """Zero duality gap with the plan's own costate: the plan is optimal (weak duality)."""
    x0, N = sn
    tmin = float(rigid_minimum_time(x0[0], x0[1], N))
    if tmin == 0:
        return
    T = tmin * factor
    p = rigid_plan(x0, N, T)
    mu = multiplier_from_costate(0.0, T, p.costate)
    g = dual_value(0.0, x0, N, T, mu)
    assert g <= p.fuel * (1 + 1e-9) + 1e-12
    assert p.fuel - g <= 1e-8 * max(p.fuel, 1e-12) + 1e-12


@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(0.2, 5.0),
       st.sampled_from([1.1, 1.5, 3.0]))
@settings(max_examples=examples(25), deadline=None)
def test_lp_cross_check(x1, x2, N, factor):
    """ZOH linear program (HiGHS): an upper bound converging O(h) to the closed form."""
    tmin = float(rigid_minimum_time(x1, x2, N))
    if tmin < 1e-3:
        return
    T = tmin * factor
    K = 400
    p = rigid_plan([x1, x2], N, T)
    lp = lp_fuel(0.0, [x1, x2], N, T, K)
    h = T / K
    assert lp >= p.fuel * (1 - 1e-7) - 1e-9
    assert lp - p.fuel <= N * h * (p.n_arcs + 1)


def test_reachable_zone_boundary():
    """(C4.1): a state on the boundary reaches rest exactly at T (bang-bang)."""
    N, T = 1.5, 2.0
    for x2 in (-1.0, 0.0, 0.5):
        x1 = float(reachable_boundary(x2, T, N))
        assert float(rigid_minimum_time(x1, x2, N)) == pytest.approx(T, rel=1e-12)


def test_vectorised_plans_rest_and_do_not_interact():
    """Each batch element is a plan that rests at its horizon (exact moments of its arcs,
    computed in the test, to 1e-10 of the state) with the fuel of its arcs (1e-12), and
    the batch has no cross-talk: the reversed batch gives the same plans bit for bit.
    (``rigid_plan`` calls ``rigid_solve``: comparing the two would be a tautology.)"""
    from test_minfuel_support import arcs_final_state, arcs_fuel

    rng = np.random.default_rng(3)
    x1, x2 = rng.normal(size=(2, 500))
    N = rng.uniform(0.5, 2, 500)
    T = rigid_minimum_time(x1, x2, N) * rng.uniform(1, 4, 500)
    sol = rigid_solve(x1, x2, N, T)
    rev = rigid_solve(x1[::-1], x2[::-1], N[::-1], T[::-1])
    assert np.array_equal(rev.fuel[::-1], sol.fuel)
    for i in range(0, 500, 37):
        arcs = sol.plan(i).arcs
        assert arcs == rev.plan(499 - i).arcs
        xf = arcs_final_state(0.0, (x1[i], x2[i]), arcs, T[i])
        L = max(abs(x1[i]), x2[i] ** 2 / N[i])
        assert abs(xf[0]) < 1e-10 * L and abs(xf[1]) < 1e-10 * abs(x2[i]) + 1e-12
        assert sol.fuel[i] == pytest.approx(arcs_fuel(arcs), rel=1e-12)


def test_bad_input():
    with pytest.raises(InputError, match="minimum time 2"):
        rigid_plan([1.0, 0.0], 1.0, 1.5)
    with pytest.raises(InputError, match="bound"):
        rigid_plan([1.0, 0.0], 0.0)
    with pytest.raises(InputError, match="bound"):
        rigid_plan([1.0, 0.0], -1.0)
    with pytest.raises(InputError, match="x0"):
        rigid_plan([np.nan, 0.0], 1.0)
    with pytest.raises(InputError, match="x0"):
        rigid_plan([1.0, np.inf], 1.0)
    with pytest.raises(InputError, match="horizon"):
        rigid_plan([1.0, 0.0], 1.0, float("nan"))
    # a horizon equal to the minimum time up to rounding is accepted
    p = rigid_plan([1.0, 0.0], 1.0, 2.0 * (1 - 1e-14))
    assert p.fuel == pytest.approx(2.0)
