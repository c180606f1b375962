"""The large-LP route (issue 11): condensed columns built in place by doubling, ZOH
trajectories by a prefix scan, and the condensed LP solved on its working set.

References are computed here the straightforward way (explicit matrix powers, the
step-by-step recursion, HiGHS on the whole LP); the working-set answer must be the whole
LP's optimum (same value, a control within the bounds that reaches the target, the
minimum principle with its own multiplier on every step).
"""

from __future__ import annotations

import numpy as np
import pytest

from imsc_opt.control_setup import control_setup
from imsc_opt.errors import InputError
from imsc_opt.optimum import global_problem
from imsc_opt.optimum import lp as lpmod
from imsc_opt.optimum import lp_working_set as ws
from imsc_opt.optimum.costate import check_switching, discrete_switching_function
from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError, fuel_problem, modal_system
from imsc_opt.optimum.lp import condensed_columns, condensed_matrix, solve_fuel_lp
from imsc_opt.transcribe.discretize import zoh, zoh_states


def _systems():
    """(name, Ad, Bd): a random stable map, a random one with radius ~1.05 and the exact
    ZOH maps of two undamped oscillators (eigenvalues on the unit circle)."""
    rng = np.random.default_rng(11)
    A = rng.normal(size=(5, 5))
    stable = 0.8 * A / np.max(np.abs(np.linalg.eigvals(A)))
    growing = 1.05 * A / np.max(np.abs(np.linalg.eigvals(A)))
    Ao, Bo = modal_system([1.3, 7.0], rng.normal(size=(2, 3)))
    Ad, Bd = zoh(Ao, Bo, 0.05)
    return [("stable", stable, rng.normal(size=(5, 2))),
            ("growing", growing, rng.normal(size=(5, 3))),
            ("oscillatory", Ad, Bd)]


@pytest.mark.parametrize("K", [1, 2, 3, 5, 8, 37, 64, 129, 1000, 1025])
@pytest.mark.parametrize("name,Ad,Bd", _systems())
def test_condensed_columns_are_the_power_sequence(name, Ad, Bd, K):
    """Row ``k m + i`` of the doubling is column ``i`` of ``Ad^(K-1-k) Bd`` computed by
    repeated multiplication, to 1e-12 of the largest entry (the two round differently)."""
    n, m = Bd.shape
    ref = np.empty((K, n, m))
    P = Bd.copy()
    for j in range(K):                   # P = Ad^j Bd belongs to step K-1-j
        ref[K - 1 - j] = P
        P = Ad @ P
    ref = ref.transpose(1, 0, 2).reshape(n, K * m)
    Gt = condensed_columns(Ad, Bd, K)
    assert Gt.shape == (K * m, n)
    assert np.allclose(Gt.T, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert np.array_equal(condensed_matrix(Ad, Bd, K), Gt.T)
    out = np.full((K * m, n), np.nan)
    assert condensed_columns(Ad, Bd, K, out=out) is out and np.array_equal(out, Gt)


def test_condensed_columns_refuse_a_wrong_output_array():
    Ad, Bd = np.eye(2), np.ones((2, 1))
    with pytest.raises(InputError, match="out"):
        condensed_columns(Ad, Bd, 4, out=np.empty((3, 2)))
    with pytest.raises(InputError, match="out"):
        condensed_columns(Ad, Bd, 4, out=np.empty((2, 4)).T)


@pytest.mark.parametrize("K", [1, 2, 3, 7, 1023, 1024, 1025, 3001])
@pytest.mark.parametrize("name,Ad,Bd", _systems())
def test_zoh_states_is_the_recursion(name, Ad, Bd, K):
    rng = np.random.default_rng(K)
    u = rng.normal(size=(K, Bd.shape[1]))
    x0 = rng.normal(size=Ad.shape[0])
    ref = np.empty((K + 1, Ad.shape[0]))
    ref[0] = x0
    for k in range(K):
        ref[k + 1] = Ad @ ref[k] + Bd @ u[k]
    x = zoh_states(Ad, Bd, x0, u)
    assert np.allclose(x, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


# --------------------------------------------------------------------------- the LP
@pytest.fixture(scope="module")
def ch6():
    return global_problem(control_setup("ch6"), [100.0] * 6, 5.0)


@pytest.fixture(scope="module")
def full_2000(ch6):
    """HiGHS on the whole condensed LP at K = 2000 (the working set switched off)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ws, "WARM_MIN_COLUMNS", 10**12)
        assert ws.coarse_steps(2000, ch6.m) is None
        return solve_fuel_lp(ch6, 2000)


def _assert_same_optimum(r, ref, problem):
    """``r`` is an optimum of the LP ``ref`` solved: same value to 1e-9, bounds kept, the
    target reached (independent step-by-step propagation), the minimum principle on
    every step with ``r``'s own multiplier."""
    assert abs(r.fuel - ref.fuel) <= 1e-9 * ref.fuel
    assert abs(r.objective - ref.objective) <= 1e-9 * ref.objective
    assert np.all(np.abs(r.u) <= problem.bounds)
    Ad, Bd, h = problem.discretize(r.K)
    x = problem.x0.copy()
    for k in range(r.K):
        x = Ad @ x + Bd @ r.u[k]
    assert np.abs(x - problem.target).max() <= 1e-9 * problem.state_scale()
    sigma = discrete_switching_function(Ad, Bd, h, r.K, r.nu)
    assert np.allclose(r.sigma, sigma, rtol=0, atol=1e-9)
    chk = check_switching(r.u, sigma, problem.bounds, problem.weights)
    assert max(chk.off_violation, chk.bang_violation, chk.sign_violation) < 1e-6
    assert chk.n_partial <= problem.n


def test_working_set_gives_the_full_lp_optimum_on_ch6(ch6, full_2000, monkeypatch):
    monkeypatch.setattr(ws, "WARM_MIN_COLUMNS", 0)
    out = ws.solve_working_set(ch6, 2000, lpmod._highs_options(None))
    assert out is not None                       # the route itself, not the fallback
    r = solve_fuel_lp(ch6, 2000)
    _assert_same_optimum(r, full_2000, ch6)
    assert r.objective == out[0].objective


@pytest.mark.parametrize("margin,coarse", [(1e-6, 12000), (1e-4, 1200)])
def test_working_set_repairs_a_bad_prediction(ch6, full_2000, monkeypatch, margin, coarse):
    """A margin too small to hold the switches (and, with a 100-step coarse grid, a
    prediction some steps of which fail the check): the route widens or grows the
    working set over several restricted solves and still ends at the optimum."""
    monkeypatch.setattr(ws, "WARM_MIN_COLUMNS", 0)
    monkeypatch.setattr(ws, "WARM_MARGIN", margin)
    monkeypatch.setattr(ws, "COARSE_COLUMNS", coarse)
    solves = []
    real = lpmod._solve_highspy

    def counting(lp, options):
        raw = real(lp, options)
        solves.append(raw.status)
        return raw

    import imsc_opt.optimum.lp_model as lp_model

    for mod in (lpmod, lp_model):  # the full LP (lp) and the working set (lp_model)
        monkeypatch.setattr(mod, "_solve_highspy", counting)
    r = solve_fuel_lp(ch6, 2000)
    assert len(solves) >= 4 and solves[-1] == "Optimal"
    assert solves[1] != "Optimal"                # the first restricted LP failed
    _assert_same_optimum(r, full_2000, ch6)


def test_working_set_falls_back_to_the_full_lp(ch6, full_2000, monkeypatch):
    monkeypatch.setattr(ws, "WARM_MIN_COLUMNS", 0)
    monkeypatch.setattr(ws, "WARM_ROUNDS", 0)
    assert ws.solve_working_set(ch6, 2000, lpmod._highs_options(None)) is None
    r = solve_fuel_lp(ch6, 2000)
    _assert_same_optimum(r, full_2000, ch6)


def test_working_set_leaves_an_infeasible_horizon_to_the_full_lp(monkeypatch):
    """Double integrator from rest offset 1 with |u| <= 1: T_min = 2; at T = 1.5 the
    coarse LP is infeasible and the full LP's own verdict is raised."""
    monkeypatch.setattr(ws, "WARM_MIN_COLUMNS", 0)
    monkeypatch.setattr(ws, "COARSE_COLUMNS", 40)
    A, B = modal_system([0.0], [[1.0]])
    p = fuel_problem(A, B, [1.0, 0.0], 1.5, 1.0)
    with pytest.raises(InfeasibleHorizonError):
        solve_fuel_lp(p, 200, minimum_time=False)
    assert ws.solve_working_set(p, 200, lpmod._highs_options(None)) is None


def test_cvxpy_backend_unchanged_by_the_route(ch6, full_2000):
    """The cvxpy backend (compare-solvers) builds the same matrix in place: HiGHS through
    cvxpy reaches the same optimum at K = 2000."""
    r = solve_fuel_lp(ch6, 2000, solver="HIGHS", backend="cvxpy")
    assert r.backend == "cvxpy"
    _assert_same_optimum(r, full_2000, ch6)
