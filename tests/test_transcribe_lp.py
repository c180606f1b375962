"""The minimum-fuel LP, its duals and the weak-duality bound, on problems solved here.

Every reference value is derived in this file, never taken from ``imsc_opt.minfuel``:

* Double integrator ``x1' = x2, x2' = u``, ``|u| <= N``, fixed ``T``, from ``x1 > 0,
  x2 >= 0``: the control ``-N`` on ``[0, t_z)``, ``0``, ``+N`` on ``[t_w, T]`` with
  ``t_z, t_w = (T + a -/+ sqrt((T - a)^2 - c)) / 2``, ``a = x2/N``,
  ``c = 4 x1/N + 2 a^2`` (EQUATIONS.md section 4) reaches rest (checked below by exact
  polynomial propagation); fuel ``N (t_z + T - t_w)``.  It is optimal: the multiplier
  ``nu = (2/(t_w - t_z), 1 - 2 (T - t_z)/(t_w - t_z))`` gives the linear switching
  function ``sigma(t) = -(nu2 + (T - t) nu1)`` with ``sigma(t_z) = -1``,
  ``sigma(t_w) = +1``, so the control satisfies the minimum principle and weak duality
  closes (``L(nu) = J``, tested).
* Minimum time of the double integrator from the same region: ``-N`` then ``+N``,
  ``T_min = a + 2 sqrt(x1/N + a^2/2)`` (the discriminant above vanishes).
* Undamped oscillator: every control reaching rest costs at least ``r0 w``,
  ``r0 = sqrt(x1^2 + (x2/w)^2)`` (weak duality with a unit-amplitude costate, derived in
  :func:`test_oscillator_infimum_is_a_dual_value`), approached for large bounds.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.costate import (
    check_switching,
    costate,
    discrete_switching_function,
    switching_function,
)
from imsc_opt.optimum.dual_bound import fuel_lower_bound
from imsc_opt.optimum.fuel_problem import (
    InfeasibleHorizonError,
    arcs_fuel,
    arcs_terminal_state,
    fuel_problem,
    modal_blocks,
    modal_system,
)
from imsc_opt.optimum.lp import (
    condensed_matrix,
    lp_arcs,
    minimum_time_lp,
    solve_fuel_lp,
)


# --------------------------------------------------------------------------- references
def di_reference(x1: float, x2: float, N: float, T: float) -> dict:
    """Fixed-time minimum fuel of the double integrator (module docstring)."""
    a = x2 / N
    c = 4 * x1 / N + 2 * a * a
    disc = np.sqrt((T - a) ** 2 - c)
    tz, tw = 0.5 * (T + a - disc), 0.5 * (T + a + disc)
    nu1 = 2.0 / (tw - tz)
    nu2 = 1.0 - 2.0 * (T - tz) / (tw - tz)
    # the plan reaches rest (exact polynomial propagation)
    y1, y2 = x1, x2
    for u, d in ((-N, tz), (0.0, tw - tz), (N, T - tw)):
        y1, y2 = y1 + y2 * d + 0.5 * u * d * d, y2 + u * d
    assert abs(y1) < 1e-12 * max(1, x1) and abs(y2) < 1e-12 * max(1, x2, N * T)
    return {"J": N * (tz + T - tw), "tz": tz, "tw": tw, "nu": np.array([nu1, nu2])}


def di_min_time(x1: float, x2: float, N: float) -> float:
    a = x2 / N
    return a + 2.0 * np.sqrt(x1 / N + a * a / 2.0)


def di_problem(x1, x2, N, T):
    A, B = modal_system([0.0], [[1.0]])
    return fuel_problem(A, B, [x1, x2], T, N)


# --------------------------------------------------------------------------- building
def test_condensed_matrix_is_the_power_sequence():
    rng = np.random.default_rng(1)
    Ad, Bd = rng.normal(size=(4, 4)) * 0.4, rng.normal(size=(4, 3))
    K = 37
    G = condensed_matrix(Ad, Bd, K)
    ref = np.hstack([np.linalg.matrix_power(Ad, K - 1 - k) @ Bd for k in range(K)])
    # doubling and repeated products round differently: 1e-12 relative to |G|
    assert np.allclose(G, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_modal_system_layouts_and_blocks():
    A, B = modal_system([0.0, 2.0], [[1.0, 2.0], [3.0, 4.0]], layout="stacked")
    assert np.array_equal(B[:2], np.zeros((2, 2))) and np.array_equal(B[2:], [[1, 2], [3, 4]])
    assert modal_blocks(A) == [("mode", 0, 2, 0.0), ("mode", 1, 3, 2.0)]
    A, _ = modal_system([1.5], [[1.0]])
    assert modal_blocks(A) == [("mode", 0, 1, 1.5)]
    assert modal_blocks(np.diag([-1.0, 0.5])) == [("scalar", 0, -1.0), ("scalar", 1, 0.5)]
    assert modal_blocks(np.array([[0.0, 1.0], [-4.0, -0.1]])) is None   # damped
    assert modal_blocks(np.array([[1.0, 1.0], [0.0, 1.0]])) is None     # Jordan block


def test_bad_input():
    A, B = modal_system([1.0], [[1.0]])
    with pytest.raises(InputError, match="x0"):
        fuel_problem(A, B, [1.0], 1.0, 1.0)
    with pytest.raises(InputError, match="bounds"):
        fuel_problem(A, B, [1.0, 0.0], 1.0, -1.0)
    with pytest.raises(InputError, match="T"):
        fuel_problem(A, B, [1.0, 0.0], 0.0, 1.0)
    p = fuel_problem(A, B, [1.0, 0.0], 5.0, 1.0)
    with pytest.raises(InputError, match="K"):
        solve_fuel_lp(p, 0)
    with pytest.raises(InputError, match="formulation"):
        solve_fuel_lp(p, 10, formulation="dense")
    with pytest.raises(InputError, match="backend"):
        solve_fuel_lp(p, 10, solver="CLARABEL", backend="highspy")


# --------------------------------------------------------------------------- known answers
@settings(max_examples=examples(25), deadline=None)
@given(x1=st.floats(0.1, 3.0), x2=st.floats(0.0, 2.0), N=st.floats(0.5, 3.0),
       factor=st.floats(1.2, 3.0))
def test_double_integrator_fuel_within_the_h2_bracket(x1, x2, N, factor):
    """LP fuel vs the known optimum, inside the bracket of lp.py's docstring.

    ``sum_s N |sigma'| h^2 min(theta, 1-theta)^2 / 2 <= J_h - J <= N |sigma'| h^2 / 4``
    (two switches, ``|sigma'| = nu1``); both ends are leading-order statements, so 5 %
    of slack on the upper one (the ``o(h^2)`` rest is ``O(h^3)`` here: ``h <= 0.03``) and
    the solver's 1e-9 on both.
    """
    T = factor * di_min_time(x1, x2, N)
    ref = di_reference(x1, x2, N, T)
    K = 400
    h = T / K
    r = solve_fuel_lp(di_problem(x1, x2, N, T), K)
    theta = [(ref["tz"] / h) % 1.0, (ref["tw"] / h) % 1.0]
    lo = N * ref["nu"][0] * h * h * sum(min(t, 1 - t) ** 2 for t in theta) / 2
    hi = N * ref["nu"][0] * h * h / 4
    gap = r.fuel - ref["J"]
    assert lo - 1e-9 <= gap <= 1.05 * hi + 1e-9
    assert r.terminal_residual < 1e-9


def test_convergence_order_is_two():
    """Observed order of ``J_h - J*`` in ``h``, fitted on a sequence where the switches
    keep their place in the grid (``t_z = T/3``, ``t_w = 2T/3``, ``K = 2^j``: ``theta``
    alternates 1/3, 2/3), so the constant does not oscillate: the slope must be 2 (not 1,
    see lp.py) and the constant the sharp ``sum_s N nu1 h^2 theta (1 - theta) / 2``."""
    N, T = 1.0, 3.0
    x1 = 2 * N * T * T / 9            # makes sqrt(T^2 - 4 x1/N) = T/3
    ref = di_reference(x1, 0.0, N, T)
    assert ref["tz"] == pytest.approx(T / 3, rel=1e-14)
    Ks = np.array([64, 128, 256, 512, 1024])
    hs = T / Ks
    gaps = np.array([solve_fuel_lp(di_problem(x1, 0.0, N, T), int(K)).fuel - ref["J"]
                     for K in Ks])
    slope = np.polyfit(np.log(hs), np.log(gaps), 1)[0]
    assert 1.95 < slope < 2.05
    sharp = 2 * N * ref["nu"][0] * hs**2 * (1 / 3) * (2 / 3) / 2
    # leading order: the O(h^3) rest is ~h/T relative, <= 2 % at K = 64
    assert np.allclose(gaps / sharp, 1.0, atol=0.03)


@settings(max_examples=examples(20), deadline=None)
@given(x1=st.floats(0.1, 3.0), x2=st.floats(0.0, 2.0), N=st.floats(0.5, 3.0),
       factor=st.floats(1.2, 3.0), K=st.integers(128, 600))
def test_sharp_constant_for_the_double_integrator(x1, x2, N, factor, K):
    """``J_h - J* = sum_s N nu1 h^2 theta_s (1 - theta_s) / 2`` to leading order (lp.py):
    3 % relative (the O(h^3) rest, h/T <= 1/128) plus 1e-10 absolute for the solver and
    for switches that fall next to a grid point (where the leading term vanishes)."""
    T = factor * di_min_time(x1, x2, N)
    ref = di_reference(x1, x2, N, T)
    h = T / K
    r = solve_fuel_lp(di_problem(x1, x2, N, T), K)
    theta = np.array([(ref["tz"] / h) % 1.0, (ref["tw"] / h) % 1.0])
    sharp = N * ref["nu"][0] * h * h * np.sum(theta * (1 - theta)) / 2
    assert abs((r.fuel - ref["J"]) - sharp) <= 0.03 * sharp + 1e-10


def test_decoupled_modes_add_up():
    """Two double integrators, each driven by its own input: fuel is the sum."""
    A, B = modal_system([0.0, 0.0], np.eye(2))
    x0 = np.array([1.0, 0.2, 0.5, 0.0])
    N = np.array([1.0, 2.0])
    T = 1.5 * max(di_min_time(x0[0], x0[1], N[0]), di_min_time(x0[2], x0[3], N[1]))
    J = di_reference(x0[0], x0[1], N[0], T)["J"] + di_reference(x0[2], x0[3], N[1], T)["J"]
    r = solve_fuel_lp(fuel_problem(A, B, x0, T, N), 1000)
    # each mode within its own h^2 bracket: N nu1 h^2 / 4 ~ 1e-5 here
    assert J <= r.fuel + 1e-9 and r.fuel - J < 2e-5


def test_oscillator_above_its_infimum():
    """Weak duality with ``nu = (w x1, x2) / (w r0)``-style multipliers gives
    ``J >= r0 w`` for every horizon; a large bound and a long horizon approach it."""
    w, x0 = 2.0, np.array([0.5, 0.4])
    r0w = float(np.hypot(x0[0], x0[1] / w) * w)
    A, B = modal_system([w], [[1.0]])
    prev = np.inf
    for M in (1.0, 5.0, 20.0):
        r = solve_fuel_lp(fuel_problem(A, B, x0, 4 * np.pi, M), 1500)
        assert r.fuel >= r0w - 1e-9
        assert r.fuel < prev
        prev = r.fuel
    # measured 6e-5 at M = 20 (the gap scales like the bang arcs' length, ~r0 w / M)
    assert prev / r0w - 1 < 1e-3


def test_oscillator_infimum_is_a_dual_value():
    """The infimum ``r0 w`` is itself a dual value: for ``b = (0, 1)`` the switching term
    is ``g = p2 = P sin(w t + theta)``; with amplitude ``P = 1`` the penalty vanishes and
    ``L = nu^T expm(A T) x0 = p(0)^T x0 = -w cos(theta) x1 + sin(theta) x2``, maximal
    ``w r0`` at ``p(0) = (w x1, x2 / w) / r0`` (a check of the bound's sign and of its
    linear term, at any horizon)."""
    from scipy.linalg import expm

    w, x0, T = 2.0, np.array([0.5, 0.4]), 3.0
    A, B = modal_system([w], [[1.0]])
    p = fuel_problem(A, B, x0, T, 3.0)
    r0 = np.hypot(x0[0], x0[1] / w)
    p0 = np.array([w * x0[0], x0[1] / w]) / r0
    nu = expm(-A.T * T) @ p0
    assert np.allclose(costate(p, nu, 0.0), p0, atol=1e-13)
    lb = fuel_lower_bound(p, nu)
    assert lb.penalty == pytest.approx(0.0, abs=1e-12)
    assert lb.value == pytest.approx(r0 * w, rel=1e-12)


# --------------------------------------------------------------------------- duals
SOLVERS = [("HIGHS", "highspy", 1e-9), ("HIGHS", "cvxpy", 1e-9), ("CLARABEL", "cvxpy", 1e-7),
           ("ECOS", "cvxpy", 1e-7), ("SCS", "cvxpy", 1e-6)]


@pytest.mark.parametrize(("solver", "backend", "tol"), SOLVERS)
def test_every_backend_same_answer_and_dual_sign(solver, backend, tol):
    """One reference problem, every backend (cvxpy's solver_test_helpers style).

    Fuel agrees with HiGHS' vertex solution to the backend's tolerance (interior-point
    solvers stop at a duality gap of 1e-10 relative, SCS at 1e-9 with first-order
    accuracy); the multiplier has the package's sign: ``nu`` is the analytic one to
    ``O(h)`` (measured 0.3 % at ``h = 0.01``; 0.5 h absolute allowed).
    """
    import cvxpy as cp

    # every solver of SOLVERS is installed with the package (cvxpy brings SCS; CLARABEL,
    # ECOS and highspy are dependencies): a missing one is a failure, not a skip
    assert solver in cp.installed_solvers(), f"{solver} is not installed"
    x1, x2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(x1, x2, N, T)
    K = 400
    p = di_problem(x1, x2, N, T)
    base = solve_fuel_lp(p, K, solver="HIGHS", backend="highspy")
    r = solve_fuel_lp(p, K, solver=solver, backend=backend, formulation="condensed")
    assert r.status.lower() == "optimal"
    assert r.solver == solver and r.backend == backend
    assert r.iterations is not None and r.solver_time is not None
    assert r.fuel == pytest.approx(base.fuel, rel=tol)
    assert np.all(np.abs(r.nu - ref["nu"]) < 0.5 * T / K)
    assert r.nu[0] > 0            # the sign: sigma rises from -1 to +1


def test_formulations_agree_on_a_coupled_problem():
    rng = np.random.default_rng(3)
    C = rng.normal(size=(3, 3))
    A, B = modal_system([0.7, 1.3, 2.9], C)
    x0 = rng.normal(size=6) * 0.3
    p = fuel_problem(A, B, x0, 6.0, [1.0, 1.5, 0.8], weights=[1.0, 2.0, 1.0])
    a = solve_fuel_lp(p, 300, formulation="condensed")
    b = solve_fuel_lp(p, 300, formulation="sparse")
    c = solve_fuel_lp(p, 300, solver="CLARABEL", formulation="sparse")
    assert a.formulation == "condensed" and b.formulation == "sparse"
    assert b.fuel == pytest.approx(a.fuel, rel=1e-9)
    assert c.fuel == pytest.approx(a.fuel, rel=1e-7)
    # the LP optimum's dual is unique here (non-degenerate): same nu to solver accuracy
    assert np.allclose(b.nu, a.nu, rtol=1e-6, atol=1e-8 * np.abs(a.nu).max())


def test_switching_function_is_the_lp_stationarity():
    """|sigma| <= w on off steps, |sigma| = w on partial steps, sign(u) sigma >= w at the
    bound: HiGHS returns a vertex with exact complementarity, so violations are at the
    feasibility tolerance (1e-9) times the dual's scale."""
    rng = np.random.default_rng(5)
    A, B = modal_system([0.0, 1.1, 2.3], rng.normal(size=(3, 2)))
    x0 = rng.normal(size=6) * 0.5
    p = fuel_problem(A, B, x0, 8.0, [1.0, 0.7], weights=[1.0, 1.5])
    r = solve_fuel_lp(p, 800)
    chk = check_switching(r.u, r.sigma, p.bounds, p.weights)
    assert chk.n_off > 0 and chk.n_bang > 0
    assert chk.max_violation < 1e-7
    # sigma_k is the step average of the continuous switching function with the same
    # nu: at step midpoints they differ by h^2/24 |sigma''| (midpoint rule)
    tm = r.t[:-1] + r.h / 2
    s_cont = switching_function(p, r.nu, tm) / 1.0
    assert np.allclose(r.sigma, s_cont, atol=r.h**2 * 10 * np.abs(r.sigma).max())


def test_costate_of_the_double_integrator_is_linear():
    x1, x2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(x1, x2, N, T)
    p = di_problem(x1, x2, N, T)
    t = np.linspace(0, T, 9)
    P = costate(p, ref["nu"], t)
    assert np.allclose(P[:, 0], ref["nu"][0], atol=1e-14)
    assert np.allclose(P[:, 1], ref["nu"][1] + (T - t) * ref["nu"][0], atol=1e-13)
    sig = switching_function(p, ref["nu"], np.array([ref["tz"], ref["tw"]]))[:, 0]
    assert np.allclose(sig, [-1.0, 1.0], atol=1e-12)
    Ad, Bd, h = p.discretize(10)
    s = discrete_switching_function(Ad, Bd, h, 10, ref["nu"])[:, 0]
    mid = switching_function(p, ref["nu"], h * (np.arange(10) + 0.5))[:, 0]
    assert np.allclose(s, mid, atol=1e-12)    # sigma linear: the average is the midpoint


# --------------------------------------------------------------------------- weak duality
def test_lower_bound_closes_on_the_known_optimum():
    x1, x2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(x1, x2, N, T)
    p = di_problem(x1, x2, N, T)
    lb = fuel_lower_bound(p, ref["nu"])
    assert lb.value == pytest.approx(ref["J"], rel=1e-13)
    assert lb.crossings == 2 and lb.error_bound < 1e-15
    # the LP dual is O(h) off nu*, and L is flat at its maximum: the gap is O(h^2)
    r = solve_fuel_lp(p, 800)
    lb_lp = fuel_lower_bound(p, r.nu)
    assert lb_lp.value <= ref["J"] + 1e-12
    assert ref["J"] - lb_lp.value < (T / 800) ** 2


@settings(max_examples=examples(15), deadline=None)
@given(nu=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3)))
def test_lower_bound_is_below_the_lp_for_any_multiplier(nu):
    """Weak duality: ``L(nu) <= J* <= J_LP`` for every ``nu`` (two coupled oscillators)."""
    A, B = modal_system([1.0, 2.5], [[1.0, 0.3], [-0.4, 1.0]])
    p = fuel_problem(A, B, [0.3, -0.2, 0.1, 0.5], 5.0, [0.8, 1.2])
    J = _coupled_lp_fuel(p)
    assert fuel_lower_bound(p, np.array(nu)).value <= J + 1e-9


_LP_CACHE: dict = {}


def _coupled_lp_fuel(p) -> float:
    key = (p.x0.tobytes(), p.T)
    if key not in _LP_CACHE:
        _LP_CACHE[key] = solve_fuel_lp(p, 400).fuel
    return _LP_CACHE[key]


def test_lower_bound_penalty_matches_adaptive_quadrature():
    """The exact penalty integral against scipy's adaptive quadrature of the same
    integrand (independent evaluation: expm at each point); quad's own error estimate
    is 1e-10 here, so 1e-8 relative."""
    from scipy.integrate import quad
    from scipy.linalg import expm

    A, B = modal_system([0.0, 3.0], [[1.0, 0.5], [0.2, 1.0]])
    p = fuel_problem(A, B, [0.5, 0.1, -0.2, 0.3], 4.0, [1.0, 2.0], weights=[1.0, 0.5])
    nu = np.array([0.4, -1.1, 0.7, 0.9])
    lb = fuel_lower_bound(p, nu)

    def excess(t, i):
        gi = B[:, i] @ expm(A.T * (p.T - t)) @ nu
        return max(abs(gi) - p.weights[i], 0.0)

    pen = sum(p.bounds[i] * quad(excess, 0, p.T, args=(i,), limit=400, epsabs=1e-12)[0]
              for i in range(2))
    assert lb.penalty == pytest.approx(pen, rel=1e-8)
    assert lb.linear_term == pytest.approx(nu @ (expm(A * p.T) @ p.x0), rel=1e-13)


# --------------------------------------------------------------------------- faults
def test_unavailable_solver_names_the_installed_ones():
    p = di_problem(1.0, 0.0, 1.0, 4.0)
    with pytest.raises(SolverError, match="NO_SUCH_SOLVER.*installed solvers: .*CLARABEL"):
        solve_fuel_lp(p, 20, solver="no_such_solver")


def test_infeasible_horizon_reports_the_minimum_time():
    """T below T_min is an InfeasibleHorizonError (an InputError, not a SolverError)
    carrying the LP bisection's T_min: an upper estimate, O(h^2) above the true one
    (measured 1.9e-5 at K = 200, h ~ 0.01)."""
    x1, x2, N = 1.0, 0.3, 1.5
    tmin = di_min_time(x1, x2, N)
    p = di_problem(x1, x2, N, 0.8 * tmin)
    for solver in ("HIGHS", "CLARABEL"):
        with pytest.raises(InfeasibleHorizonError) as info:
            solve_fuel_lp(p, 200, solver=solver)
        err = info.value
        assert isinstance(err, InputError) and not isinstance(err, SolverError)
        assert err.T == pytest.approx(0.8 * tmin) and "infeasible" in err.status.lower()
        assert tmin * (1 - 1e-6) <= err.minimum_time <= tmin + (tmin / 200) ** 2
        assert "minimum time" in str(err)
    with pytest.raises(InfeasibleHorizonError) as info:
        solve_fuel_lp(p, 200, minimum_time=False)
    assert info.value.minimum_time is None


def test_minimum_time_converges():
    x1, x2, N = 1.0, 0.3, 1.5
    tmin = di_min_time(x1, x2, N)
    e = [minimum_time_lp(di_problem(x1, x2, N, 1.0), K) - tmin for K in (50, 200)]
    assert 0 <= e[1] < e[0] and e[1] < 1e-4


def test_inaccurate_solution_is_refused():
    """SCS stopped after a few iterations: its own status is in the SolverError."""
    import cvxpy as cp

    assert "SCS" in cp.installed_solvers(), "SCS (a dependency of cvxpy) is not installed"
    p = di_problem(1.0, 0.3, 1.5, 4.0)
    with pytest.raises(SolverError, match="status 'optimal_inaccurate'|status 'user_limit'"):
        solve_fuel_lp(p, 200, solver="SCS", solver_options={"max_iters": 5})


def test_large_residual_is_refused():
    p = di_problem(1.0, 0.3, 1.5, 4.0)
    with pytest.raises(SolverError, match="misses the target"):
        solve_fuel_lp(p, 50, residual_tol=-1.0)   # no residual is below -1: forced


# --------------------------------------------------------------------------- arcs
def test_lp_arcs_place_partial_steps_at_the_boundaries():
    h, M = 0.5, 2.0
    u = np.array([-2.0, -2.0, -0.5, 0.0, 0.0, 1.0, 2.0, 0.4, -2.0, 0.0, 0.5, 0.0])
    arcs = lp_arcs(u.reshape(-1, 1), h, [M])[0]
    expect = [(0.0, 1.125, -2.0),           # -M, -M, then 1/4 step of -M
              (1.125, 2.75, 0.0),           # rest of step 2, steps 3-4, half of step 5
              (2.75, 3.5 + 0.6 * 0.5, 2.0),  # +M ... a = (0.4 + 2)/(2 + 2) = 0.6 of step 7
              (3.8, 4.5, -2.0),
              (4.5, 5.0 + 0.1875, 0.0),     # centred pulse of 0.125 in step 10
              (5.1875, 5.3125, 2.0), (5.3125, 6.0, 0.0)]
    assert len(arcs) == len(expect)
    for a, b in zip(arcs, expect):
        assert a == pytest.approx(b, abs=1e-12)
    # the arcs carry the same impulse as the steps; fuel too, except where a partial
    # step joins -M and +M arcs (step 7: a reversal inside the step costs 0.8 more)
    impulse = sum(lv * (b - a) for a, b, lv in arcs)
    assert impulse == pytest.approx(h * u.sum(), abs=1e-12)
    p = fuel_problem(*modal_system([0.0], [[1.0]]), [0.0, 0.0], 6.0, M)
    assert arcs_fuel(p, [arcs]) == pytest.approx(h * np.abs(u).sum() + 0.8, rel=1e-12)


def _arcs_step_by_step(u, h, bounds, tol=1e-6):
    """The rules of :func:`lp_arcs`' docstring applied step by step (the loop it was
    before it was vectorised): the reference its arrays must reproduce exactly."""
    u = np.asarray(u, dtype=float)
    if u.ndim == 1:
        u = u.reshape(-1, 1)
    K, m = u.shape
    M = np.broadcast_to(np.asarray(bounds, dtype=float), (m,))
    out = []
    for i in range(m):
        Mi = float(M[i])
        v = u[:, i] / Mi
        cls = np.where(np.abs(v) <= tol, 0.0, np.where(np.abs(v) >= 1 - tol,
                                                          np.sign(v), np.nan))
        pieces: list[tuple[float, float]] = []       # (duration, level)

        def nxt(k, cls=cls, Mi=Mi):
            for j in range(k + 1, K):
                if not np.isnan(cls[j]):
                    return cls[j] * Mi
            return 0.0

        for k in range(K):
            if not np.isnan(cls[k]):
                pieces.append((h, float(cls[k] * Mi)))
                continue
            uk = float(u[k, i])
            P = pieces[-1][1] if pieces else 0.0
            Q = nxt(k)
            if P != Q and min(P, Q) <= uk <= max(P, Q):
                a = (uk - Q) / (P - Q)
                pieces.extend([(a * h, P), ((1 - a) * h, Q)])
            else:
                d = abs(uk) / Mi * h
                pieces.extend([(0.5 * (h - d), 0.0), (d, float(np.sign(uk) * Mi)),
                               (0.5 * (h - d), 0.0)])
        arcs: list[list[float]] = []
        t = 0.0
        for d, lv in pieces:
            if d <= 0:
                continue
            if arcs and arcs[-1][2] == lv:
                arcs[-1][1] = t + d
            else:
                arcs.append([t, t + d, lv])
            t += d
        if arcs:
            arcs[-1][1] = K * h
        out.append([(float(a), float(b), float(c)) for a, b, c in arcs])
    return out


def test_lp_arcs_equal_the_step_by_step_rules_exactly():
    """Controls with levels, zeros and partial steps in every order (adjacent partial
    steps, partial first and last steps, all-partial and all-zero inputs): the arcs are
    the step-by-step ones to the last bit (the times are the same sums)."""
    rng = np.random.default_rng(11)
    for _ in range(2000):
        K, m = int(rng.integers(1, 40)), int(rng.integers(1, 4))
        M = rng.uniform(0.5, 3.0, m)
        kind = rng.integers(0, 5, (K, m))
        u = np.select([kind == 0, kind == 1, kind == 2],
                      [0.0, M, -M], rng.uniform(-1.0, 1.0, (K, m)) * M)
        h = float(rng.uniform(1e-3, 0.3))
        assert lp_arcs(u, h, M) == _arcs_step_by_step(u, h, M)
    for u in (np.zeros((5, 1)), np.full((5, 1), 0.3), np.array([[0.3], [-0.2], [1.0]])):
        assert lp_arcs(u, 0.1, [1.0]) == _arcs_step_by_step(u, 0.1, [1.0])


def test_arcs_terminal_state_is_exact():
    """Per-input arcs propagated by ZOH pieces equal the closed-form double-integrator
    polynomials (5.47, 5.48) to rounding."""
    A, B = modal_system([0.0], [[1.0]])
    p = fuel_problem(A, B, [1.0, 0.3], 4.0, 1.5)
    ref = di_reference(1.0, 0.3, 1.5, 4.0)
    arcs = [[(0.0, ref["tz"], -1.5), (ref["tw"], 4.0, 1.5)]]
    assert np.allclose(arcs_terminal_state(p, arcs), 0.0, atol=1e-13)


def test_problem_at_rest_or_at_round_off_is_solved_not_refused():
    """A mode the initial condition does not excite (x0 = 0, or 1e-12 of round-off) has
    zero fuel; its residual is judged against the control's reach, not a vanishing x0
    (found on the free lattice, where such modes made every backend 'inaccurate')."""
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system
    from imsc_opt.optimum.lp import solve_fuel_lp

    A, B = modal_system([12.7], [[1.0]])
    for x0 in ([0.0, 0.0], [0.0, -1.5e-12]):
        for solver in ("auto", "CLARABEL"):
            res = solve_fuel_lp(fuel_problem(A, B, x0, 5.0, 41.5), 500, solver=solver,
                                minimum_time=False)
            assert res.fuel <= 1e-10


# ------------------------------------------------------- entries HiGHS would drop
def _near_minimum_time():
    """Ch. VI at 100 lbf and T = 13.5 ms, about 1.01 times its global minimum time
    (13.358 ms), in the transcriptions' units: the condensed columns' displacement rows
    near t = T are ~h^2 b / 2, below HiGHS' small_matrix_value (1e-9)."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import global_problem
    from imsc_opt.optimum.scaling import transcription_scaling

    return transcription_scaling(global_problem(control_setup("ch6"), [100.0] * 6,
                                                0.0135)).problem


@pytest.mark.parametrize("K", [200, 2000])
def test_entries_below_the_highs_threshold_are_not_lost(K):
    """HiGHS dropped thousands of such entries (a row mass of 2e-6..2e-4 against its
    1e-9 tolerance), solved another LP and reported it 'Optimal' with a terminal miss of
    2.7e-6 (K = 200) and a value below the dual bound: refused as inaccurate.  On the
    LP equilibrated by powers of two it is the same LP: exact residual at rounding, and
    the value between the dual function at its multiplier and that plus the grid's
    O(h^2)."""
    p = _near_minimum_time()
    r = solve_fuel_lp(p, K)
    assert r.terminal_residual < 1e-12
    lb = fuel_lower_bound(p, r.nu).certified
    assert lb <= r.fuel and (r.fuel - lb) / r.fuel < (1e-3 if K == 200 else 1e-5)


def test_equilibrated_solve_restores_the_matrix_and_only_where_needed():
    """The in-place powers-of-two scaling is undone bit for bit, and only an LP with
    entries HiGHS would drop that matter is scaled (Ch. VI at 5 s: passed as it is)."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import global_problem
    from imsc_opt.optimum.lp import HIGHS_DEFAULTS
    from imsc_opt.optimum.lp_model import _build, _solve_highspy, dropped_mass

    tol = HIGHS_DEFAULTS["primal_feasibility_tolerance"]
    lp = _build(_near_minimum_time(), 200, "condensed")
    assert dropped_mass(lp) > 1e3 * tol
    data = lp.Aeq.data.copy()
    raw = _solve_highspy(lp, HIGHS_DEFAULTS)
    assert raw.ok and np.array_equal(lp.Aeq.data, data)
    assert np.abs(lp.Aeq @ raw.z - lp.beq).max() < 1e-12
    ch6 = _build(global_problem(control_setup("ch6"), [100.0] * 6, 5.0), 200, "condensed")
    assert dropped_mass(ch6) == 0.0
