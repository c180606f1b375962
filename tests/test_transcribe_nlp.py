"""CasADi/IPOPT transcriptions: multiple shooting, switch times, free final time, and the
weak-duality certificate, on problems whose answers are derived here.

References (none from ``imsc_opt.minfuel``):

* the double integrator's fixed-time optimum ``{-N, 0, +N}`` with switch times
  ``t_z, t_w`` and multiplier ``nu`` (derived and checked in ``test_transcribe_lp``, whose
  helpers are reused);
* its fuel-time trade-off: with ``a = x2/N``, ``c = 4 x1/N + 2 a^2`` the fixed-time fuel
  is ``F(T) = N (T - sqrt((T - a)^2 - c))`` (``t_z + T - t_w``); ``F(T) + k T`` is convex
  in ``s = T - a`` (``-sqrt(s^2 - c)`` is convex) with ``F' + k = 0`` at
  ``s / sqrt(s^2 - c) = rho = 1 + k/N``, i.e. ``T* = a + rho sqrt(c / (rho^2 - 1))``
  (cross-checked against a scalar minimisation of ``F(T) + k T``).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from test_transcribe_lp import di_min_time, di_problem, di_reference

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.costate import costate
from imsc_opt.optimum.dual_bound import arcs_from_costate, fuel_lower_bound
from imsc_opt.optimum.fuel_problem import arcs_terminal_state, fuel_problem, modal_system
from imsc_opt.optimum.lp import solve_fuel_lp
from imsc_opt.optimum.nlp import (
    arcs_from_lp,
    certified_switch_times,
    refine_switch_times,
    solve_fuel_nlp,
)


def di_tradeoff(x1: float, x2: float, N: float, k: float) -> tuple[float, float]:
    """Optimal ``(T*, F(T*))`` of ``F(T) + k T`` (module docstring)."""
    a = x2 / N
    c = 4 * x1 / N + 2 * a * a
    rho = 1 + k / N
    T = a + rho * np.sqrt(c / (rho * rho - 1))
    return T, N * (T - np.sqrt((T - a) ** 2 - c))


def coupled_problem(seed: int = 3, rigid: bool = False):
    rng = np.random.default_rng(seed)
    w = [0.0 if rigid else 0.8, 1.7, 3.1]
    A, B = modal_system(w, rng.normal(size=(3, 3)) + 2 * np.eye(3))
    x0 = rng.normal(size=6) * 0.4
    return fuel_problem(A, B, x0, 7.0, [0.6, 0.8, 0.7], weights=[1.0, 1.3, 0.9])


# --------------------------------------------------------------------------- shooting
def test_shooting_nlp_is_the_lp_solved_by_ipopt():
    """Same discrete problem, independent solver: fuel to 1e-7 (IPOPT tol 1e-10 on the
    scaled KKT error against HiGHS' vertex), ``nu`` to 1e-4 relative (an interior point
    ends at the centre of the optimal face; the dual is unique here), and the shooting
    multipliers give the costate ``p(t_k) = expm(A^T (T - t_k)) nu`` (nlp.py)."""
    p = coupled_problem()
    K = 120
    lp = solve_fuel_lp(p, K)
    r = solve_fuel_nlp(p, K)
    assert r.status == "Solve_Succeeded" and r.iterations and r.solver_time is not None
    assert r.fuel == pytest.approx(lp.fuel, rel=1e-7)
    assert np.allclose(r.nu, lp.nu, rtol=1e-4, atol=1e-6 * np.abs(lp.nu).max())
    P = costate(p, r.nu, r.t)
    assert np.allclose(r.costate, P, atol=1e-6 * np.abs(P).max())


def test_shooting_multiplier_sign_on_the_double_integrator():
    x1, x2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(x1, x2, N, T)
    K = 200
    r = solve_fuel_nlp(di_problem(x1, x2, N, T), K)
    # O(h) from the grid (as for the LP), measured 0.6 % at h = 0.02
    assert np.all(np.abs(r.nu - ref["nu"]) < 0.5 * T / K)
    assert r.costate[0, 1] == pytest.approx(ref["nu"][1] + T * ref["nu"][0], abs=T / K)


def test_shooting_failure_is_a_solver_error():
    with pytest.raises(SolverError, match="Maximum_Iterations_Exceeded"):
        solve_fuel_nlp(coupled_problem(), 50, solver_options={"max_iter": 2})


# --------------------------------------------------------------------------- switch times
@settings(max_examples=examples(10), deadline=None)
@given(x1=st.floats(0.1, 3.0), x2=st.floats(0.0, 2.0), N=st.floats(0.5, 3.0),
       factor=st.floats(1.2, 3.0))
def test_switch_times_of_the_double_integrator(x1, x2, N, factor):
    """From the LP's structure to the continuous optimum: switch times to 1e-10 (IPOPT
    tol 1e-13; the two switches are fixed by two terminal equations with Jacobian of
    order N, so the error is the constraint tolerance over N), fuel to 1e-12 relative,
    the multiplier equal to the analytic one (CasADi's sign convention) to 1e-8."""
    T = factor * di_min_time(x1, x2, N)
    ref = di_reference(x1, x2, N, T)
    p = di_problem(x1, x2, N, T)
    lp = solve_fuel_lp(p, 150)
    r = refine_switch_times(p, arcs_from_lp(lp, p))
    assert [a[2] for a in r.arcs[0]] == [-N, 0.0, N]
    assert np.allclose(r.switch_times[0], [ref["tz"], ref["tw"]], rtol=0, atol=1e-10)
    assert r.fuel == pytest.approx(ref["J"], rel=1e-12)
    assert np.allclose(r.nu, ref["nu"], rtol=0, atol=1e-8 * max(1, np.abs(ref["nu"]).max()))
    assert r.terminal_error < 1e-12
    # the costate route gives the same structure and answer
    c = refine_switch_times(p, arcs_from_costate(p, lp.nu))
    assert np.allclose(c.switch_times[0], r.switch_times[0], atol=1e-10)


def test_closed_form_propagation_matches_the_matrix_exponential():
    """The switch-time NLP's symbolic superposition against exact ZOH pieces (scipy's
    expm of the augmented matrix), for scalar, rigid and elastic blocks in stacked
    order with interleaving switch times: 1e-13 relative (rounding of both)."""
    import casadi as ca

    from imsc_opt.optimum.fuel_problem import modal_blocks
    from imsc_opt.optimum.nlp.switch_times import _terminal_state_expr

    rng = np.random.default_rng(7)
    Am, Bm = modal_system([0.0, 2.2, 5.0], rng.normal(size=(3, 2)), layout="stacked")
    A = np.zeros((7, 7))
    A[:6, :6] = Am
    A[6, 6] = -0.7
    B = np.vstack([Bm, rng.normal(size=(1, 2))])
    p = fuel_problem(A, B, rng.normal(size=7), 3.0, [1.0, 2.0])
    levels = [np.array([1.0, 0.0, -1.0, 0.5]), np.array([0.0, -2.0, 2.0])]
    durs = [np.array([0.4, 1.1, 0.9, 0.6]), np.array([1.7, 0.2, 1.1])]
    D = [[ca.SX(float(d)) for d in ds] for ds in durs]
    x = np.asarray(ca.evalf(_terminal_state_expr(ca, p, modal_blocks(A), levels, D,
                                                 ca.SX(3.0)))).reshape(-1)
    arcs = []
    for lv, ds in zip(levels, durs):
        t = np.concatenate([[0.0], np.cumsum(ds)])
        arcs.append([(t[j], t[j + 1], lv[j]) for j in range(lv.size)])
    ref = arcs_terminal_state(p, arcs)
    assert np.allclose(x, ref, rtol=0, atol=1e-13 * np.abs(ref).max())


def test_switch_times_refuse_a_non_modal_system():
    A = np.array([[0.0, 1.0], [-4.0, -0.2]])     # damped
    p = fuel_problem(A, [[0.0], [1.0]], [1.0, 0.0], 5.0, 1.0)
    with pytest.raises(InputError, match="uncoupled blocks"):
        refine_switch_times(p, [[(0.0, 5.0, 0.0)]])


def test_switch_time_failure_is_a_solver_error():
    p = di_problem(1.0, 0.3, 1.5, 4.0)
    arcs = [[(0.0, 1.0, -1.5), (1.0, 3.0, 0.0), (3.0, 4.0, 1.5)]]
    with pytest.raises(SolverError, match="Maximum_Iterations_Exceeded"):
        refine_switch_times(p, arcs, solver_options={"max_iter": 1})


# --------------------------------------------------------------------------- free time
@settings(max_examples=examples(8), deadline=None)
@given(x1=st.floats(0.2, 3.0), x2=st.floats(0.0, 1.5), N=st.floats(0.5, 3.0),
       k=st.floats(0.05, 2.0))
def test_free_final_time_fuel_time_tradeoff(x1, x2, N, k):
    """``min F(T) + k T`` against the trade-off derived in the module docstring: the
    optimum is smooth and strictly convex in T, so IPOPT's 1e-13 gives T* to ~1e-9 and
    the objective to 1e-12 relative."""
    from scipy.optimize import minimize_scalar

    T_ref, F_ref = di_tradeoff(x1, x2, N, k)
    a = x2 / N
    c = 4 * x1 / N + 2 * a * a
    scalar = minimize_scalar(lambda T: N * (T - np.sqrt((T - a) ** 2 - c)) + k * T,
                             bounds=(a + np.sqrt(c) * (1 + 1e-12), 50 * T_ref + 10),
                             method="bounded", options={"xatol": 1e-10})
    assert scalar.x == pytest.approx(T_ref, rel=1e-6)   # the derivation itself
    p = di_problem(x1, x2, N, 1.3 * di_min_time(x1, x2, N))
    arcs = arcs_from_lp(solve_fuel_lp(p, 100), p)
    r = refine_switch_times(p, arcs, free_time=True, time_weight=k)
    assert r.free_time and r.time_weight == k
    assert r.T == pytest.approx(T_ref, rel=1e-8)
    assert r.fuel == pytest.approx(F_ref, rel=1e-8)
    assert r.objective == pytest.approx(F_ref + k * T_ref, rel=1e-12)


# --------------------------------------------------------------------------- certificates
def test_interval_shrinks_on_the_known_optimum():
    """Upper bound (refined arcs, exact terminal error) and lower bound ``L(nu)`` bracket
    the known optimum; with the refined multipliers the interval is below 1e-6 relative
    (measured ~1e-15); with LP duals it is O(h^2) and drops below 1e-6 by K = 4000."""
    x1, x2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(x1, x2, N, T)
    p = di_problem(x1, x2, N, T)
    widths = []
    for K in (250, 1000, 4000):
        lp = solve_fuel_lp(p, K)
        lb = fuel_lower_bound(p, lp.nu)
        assert lb.value <= ref["J"] + 1e-12 <= lp.fuel + 2e-12
        widths.append((lp.fuel - lb.value) / ref["J"])
    assert widths[0] > widths[1] > widths[2] and widths[2] < 1e-6
    assert widths[0] / widths[2] > 100          # O(h^2): 16^2 / 2.56 ~ 256 ideally
    r = refine_switch_times(p, arcs_from_lp(solve_fuel_lp(p, 250), p))
    lb = fuel_lower_bound(p, r.nu)
    assert lb.certified <= ref["J"] <= r.fuel + 1e-14
    assert (r.fuel - lb.certified) / ref["J"] < 1e-6


@pytest.mark.parametrize("rigid", [False, True])
def test_certified_coupled_optimum(rigid):
    """A coupled three-mode, three-actuator problem (with and without a rigid-body mode):
    no closed form, but the certificate proves the refined fuel optimal to 1e-6 (the
    issue's threshold; measured ~1e-12), and the LP value lies above it by O(h^2)."""
    p = coupled_problem(rigid=rigid)
    lp = solve_fuel_lp(p, 700)
    cert = certified_switch_times(p, lp)
    assert cert.gap < 1e-6
    assert cert.solution.terminal_error < 1e-9
    assert cert.lower.certified <= cert.upper <= lp.fuel + 1e-9
    assert lp.fuel - cert.upper < 1e-3 * lp.fuel


def test_certified_default_case():
    """The Ch. VI case (six modes, six actuators, |F_i| <= 100, T = 5 s, modal impulse
    state): near-impulsive arcs (~1 ms) on a 2.5 ms grid; the costate structure refines to
    a certified optimum (interval < 1e-6; measured ~4e-13)."""
    from imsc_opt.control_setup import control_setup

    s = control_setup()
    A, B = modal_system(s.omega_controlled, s.C)
    x0 = np.zeros(2 * s.c)
    x0[1::2] = s.initial.velocity[: s.c]
    p = fuel_problem(A, B, x0, 5.0, 100.0)
    lp = solve_fuel_lp(p, 2000)
    cert = certified_switch_times(p, lp)
    assert cert.gap < 1e-6
    assert cert.upper <= lp.fuel


def test_a_structure_too_large_for_the_switch_time_nlp_is_refused_before_it_is_built(
        monkeypatch):
    """Above ``MAX_DURATIONS`` arc durations the NLP is not built (its construction grows
    as ~nd^3: minutes and GBs at a few thousand); the refusal says how many there were."""
    import casadi as ca

    from imsc_opt.errors import SolverError
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system
    from imsc_opt.optimum.nlp import switch_times as sw

    A, B = modal_system(np.array([1.0, 2.0]), np.eye(2))
    p = fuel_problem(A, B, np.ones(4), 10.0, np.ones(2))
    edges = np.linspace(0.0, 10.0, 9)
    arcs = [[(edges[k], edges[k + 1], [0.0, 1.0, 0.0, -1.0][k % 4]) for k in range(8)]
            for _ in range(2)]
    monkeypatch.setattr(sw, "MAX_DURATIONS", 15)
    built = []
    monkeypatch.setattr(ca, "nlpsol", lambda *a, **k: built.append(a) or 1 / 0)
    with pytest.raises(SolverError, match="16 arc durations: above 15"):
        sw.refine_switch_times(p, arcs)
    assert not built
