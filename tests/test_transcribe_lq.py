"""Tests of the numerical LQ side alone (imsc_opt.transcribe): ZOH maps, Van Loan step
costs, CARE solvers and the three finite-horizon LQ transcriptions.

Every reference here is a problem with a known answer derived in this file (scalar
Riccati equations, the scalar integrator's finite-horizon Riccati ODE, closed-form
scalar step integrals) or an independent numerical method (scipy.signal, solve_ivp);
none of them is the IMSC closed form of report Ch. III, which these tools are meant to
check.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from scipy.integrate import solve_ivp
from scipy.signal import cont2discrete

from imsc_opt.errors import InputError, SolverError
from imsc_opt.transcribe import (
    care_mpmath,
    care_scipy,
    discrete_riccati_cost,
    riccati_residual,
    solve_lq_nlp,
    solve_lq_qp,
    zoh,
    zoh_cost,
)

EPS = np.finfo(float).eps
FEW = settings(max_examples=examples(6), deadline=None,
               suppress_health_check=[HealthCheck.too_slow])


def oscillator(w: float, zeta: float = 0.0) -> np.ndarray:
    """``A`` of ``xi'' + 2 zeta w xi' + w^2 xi = u`` with state ``[xi, xi']``."""
    return np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])


def random_system(seed: int, kind: str):
    """A random (A, B, Q, R) of size n in 1..4, m in 1..2: 'stable' or 'oscillatory'."""
    rng = np.random.default_rng(seed)
    if kind == "stable":
        n = int(rng.integers(1, 5))
        A = rng.standard_normal((n, n))
        A -= (np.linalg.eigvals(A).real.max() + rng.uniform(0.2, 2.0)) * np.eye(n)
    else:  # lightly damped or undamped oscillators, weakly coupled
        n_modes = int(rng.integers(1, 3))
        A = sla.block_diag(*[oscillator(rng.uniform(0.5, 8.0), rng.choice([0.0, 0.02]))
                             for _ in range(n_modes)])
        n = A.shape[0]
        A[1::2, 0::2] += 0.1 * rng.standard_normal((n_modes, n_modes))
    m = int(rng.integers(1, 3))
    B = rng.standard_normal((n, m))
    G = rng.standard_normal((n, n))
    Q = G @ G.T / n + 0.1 * np.eye(n)
    H = rng.standard_normal((m, m))
    R = H @ H.T / m + 0.2 * np.eye(m)
    return A, B, Q, R, rng


# =========================================================================== ZOH maps
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_zoh_matches_cont2discrete(seed):
    rng = np.random.default_rng(seed)
    n, m = 3 + seed, 1 + seed % 2
    A, B = rng.standard_normal((n, n)), rng.standard_normal((n, m))
    for h in (1e-3, 0.1, 1.7):
        Ad, Bd = zoh(A, B, h)
        Ad_ref, Bd_ref, *_ = cont2discrete((A, B, np.eye(n), np.zeros((n, m))), h, "zoh")
        np.testing.assert_allclose(Ad, Ad_ref, rtol=1e-12, atol=1e-14 * np.abs(Ad_ref).max())
        np.testing.assert_allclose(Bd, Bd_ref, rtol=1e-12, atol=1e-14 * np.abs(Bd_ref).max())


def test_zoh_vectorised_steps_and_singular_A():
    # double integrator (singular A): Ad = [[1, h], [0, 1]], Bd = [h^2/2, h]
    hs = np.array([0.1, 0.5, 2.0])
    Ad, Bd = zoh([[0, 1], [0, 0]], [0, 1], hs)
    assert Ad.shape == (3, 2, 2) and Bd.shape == (3, 2, 1)
    for h, a, b in zip(hs, Ad, Bd, strict=True):
        np.testing.assert_allclose(a, [[1, h], [0, 1]], rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(b[:, 0], [h * h / 2, h], rtol=1e-15)


def test_zoh_cache_returns_fresh_copies():
    A, B = oscillator(2.0), np.array([[0.0], [1.0]])
    Ad, _ = zoh(A, B, 0.3)
    Ad[:] = 0.0
    again, _ = zoh(A, B, 0.3)
    assert np.abs(again).max() > 0.5
    W = zoh_cost(A, B, np.eye(2), 1.0, 0.3)
    W[:] = 0.0
    assert np.abs(zoh_cost(A, B, np.eye(2), 1.0, 0.3)).max() > 0


# =========================================================================== step cost
@pytest.mark.parametrize("seed,h", [(0, 0.05), (1, 0.8), (2, 2.5)])
def test_van_loan_step_cost_matches_quadrature(seed, h):
    """z^T W z against an adaptive high-order integration of the continuous running cost
    (DOP853 at rtol 1e-13, independent of the matrix exponential)."""
    rng = np.random.default_rng(seed)
    n, m = 3, 2
    A, B = rng.standard_normal((n, n)), rng.standard_normal((n, m))
    G = rng.standard_normal((n, n))
    Q, R = G @ G.T, np.diag(rng.uniform(0.5, 2.0, m))
    W = zoh_cost(A, B, Q, R, h)
    for _ in range(3):
        x0, u = rng.standard_normal(n), rng.standard_normal(m)

        def rhs(t, y, u=u):
            x = y[:n]
            return np.concatenate([A @ x + B @ u, [x @ Q @ x + u @ R @ u]])

        sol = solve_ivp(rhs, (0.0, h), np.concatenate([x0, [0.0]]), method="DOP853",
                        rtol=1e-13, atol=1e-15)
        z = np.concatenate([x0, u])
        assert z @ W @ z == pytest.approx(sol.y[-1, -1], rel=1e-10)


@pytest.mark.parametrize("a,h", [(-200.0, 1.0), (-3.0, 0.2), (3.0, 2.0)])
def test_van_loan_step_cost_scalar_closed_form(a, h):
    """x' = a x + b u: x(t) = e^{at} x0 + (e^{at} - 1) b u / a, integrated by hand:
    W_xx = q (e^{2ah}-1)/(2a), W_xu = q b/a [(e^{2ah}-1)/(2a) - (e^{ah}-1)/a],
    W_uu = q b^2/a^2 [(e^{2ah}-1)/(2a) - 2 (e^{ah}-1)/a + h] + r h.
    The stiff case a h = -200 needs the substep doubling (one Van Loan exponential would
    multiply blocks of size e^{+200} and e^{-200})."""
    b, q, r = 1.5, 2.0, 0.7
    e2, e1 = np.expm1(2 * a * h) / (2 * a), np.expm1(a * h) / a
    W_ref = np.array([[q * e2, q * b / a * (e2 - e1)],
                      [q * b / a * (e2 - e1), q * b * b / a**2 * (e2 - 2 * e1 + h) + r * h]])
    W = zoh_cost([[a]], [[b]], [[q]], [[r]], h)
    np.testing.assert_allclose(W, W_ref, rtol=1e-12)


def test_step_cost_is_psd_with_definite_input_block():
    A, B = oscillator(5.0), np.array([[0.0], [1.0]])
    W = zoh_cost(A, B, np.zeros((2, 2)), 2.0, 0.1)  # Q = 0: W singular, rank 1
    np.testing.assert_allclose(W, np.diag([0.0, 0.0, 0.2]), atol=1e-18)
    W = zoh_cost(A, B, np.diag([1.0, 0.0]), 2.0, 0.1)
    assert np.linalg.eigvalsh(W).min() > -1e-16 and W[2, 2] > 0.2


# =========================================================================== CARE
@pytest.mark.parametrize("a,b,q,r", [(0.0, 1.0, 2.0, 0.5), (1.3, 0.7, 0.1, 3.0),
                                     (-4.0, 2.0, 1e3, 1e-2)])
def test_care_mpmath_scalar_analytic(a, b, q, r):
    """Scalar CARE 2 a k - k^2 b^2 / r + q = 0: stabilising root k = r (a + s) / b^2 with
    s = sqrt(a^2 + b^2 q / r) (closed loop a - b^2 k / r = -s < 0).  a = 0 is the
    integrator, where the start K0 = 0 is not stabilising."""
    res = care_mpmath([[a]], [[b]], [[q]], [[r]], dps=50)
    with mpmath.workdps(70):
        a_, b_, q_, r_ = (mpmath.mpf(v) for v in (a, b, q, r))
        k = r_ * (a_ + mpmath.sqrt(a_**2 + b_**2 * q_ / r_)) / b_**2
        assert abs(mpmath.mpf(res.K_mp[0, 0]) - k) / k < mpmath.mpf(10) ** -45
    assert res.residual_mp < 1e-45
    assert res.K[0, 0] == pytest.approx(float(k), rel=EPS)


@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(["stable", "oscillatory"]))
@FEW
def test_care_mpmath_matches_scipy_on_well_scaled_problems(seed, kind):
    A, B, Q, R, _ = random_system(seed, kind)
    ref = care_mpmath(A, B, Q, R, dps=50)
    sci = care_scipy(A, B, Q, R)
    assert ref.residual_mp < 1e-40
    assert ref.closed_loop_abscissa < 0
    assert np.linalg.norm(sci.K - ref.K) <= 1e-10 * np.linalg.norm(ref.K)
    # the rounded reference is as good as a double matrix gets
    assert ref.residual < 1e-15


def test_care_block_diagonal_modes_decouple():
    ws, Rs = (0.7, 3.0, 11.0), (0.5, 2.0, 4.0)
    A = sla.block_diag(*[oscillator(w) for w in ws])
    B = sla.block_diag(*[np.array([[0.0], [1.0]])] * 3)
    Q, R = np.eye(6), np.diag(Rs)
    full = care_mpmath(A, B, Q, R)
    assert full.residual_mp < 1e-40
    for i, (w, r) in enumerate(zip(ws, Rs, strict=True)):
        one = care_mpmath(oscillator(w), [[0.0], [1.0]], np.eye(2), r)
        np.testing.assert_allclose(full.K[2 * i:2 * i + 2, 2 * i:2 * i + 2], one.K,
                                   rtol=1e-14)
    off = full.K.copy()
    for i in range(3):
        off[2 * i:2 * i + 2, 2 * i:2 * i + 2] = 0
    assert np.abs(off).max() < 1e-40 + 1e-300


def test_scipy_are_on_ill_scaled_oscillator():
    """ARCHITECTURE.md's ill-scaled mode: w = 22.56, R = 6.13, Q = diag(0.0154, 63.6).

    Measured (scipy 1.17.1): normwise relative error of scipy's K against the 50-digit
    reference 2.3e-14, but the small off-diagonal entry K12 ~ 1.5e-5 (next to
    K11 ~ 1.0e4) is only 3.3e-8 accurate; scipy's residual (exact evaluation) 1.8e-14
    against 1.8e-17 for the rounded reference.  The residual is normwise, so it sees the
    normwise error and is blind to the entrywise one: scipy is backward stable here and
    still loses 7-8 digits of K12 (which sets the closed-loop frequency shift K12 / R).
    The asserted bands bracket the measured values generously (LAPACK builds differ).
    """
    w, R, Q = 22.56, 6.13, np.diag([0.0154, 63.6])
    A, B = oscillator(w), np.array([[0.0], [1.0]])
    ref = care_mpmath(A, B, Q, R, dps=50)
    sci = care_scipy(A, B, Q, R, residual_dps=50)
    assert ref.residual_mp < 1e-40
    normwise = np.linalg.norm(sci.K - ref.K) / np.linalg.norm(ref.K)
    k12 = abs(sci.K[0, 1] - ref.K[0, 1]) / abs(ref.K[0, 1])
    assert normwise < 1e-12
    assert 1e-11 < k12 < 1e-6            # measured 3.3e-8
    assert sci.residual < 1e-12          # measured 1.8e-14: backward stable
    assert ref.residual < sci.residual   # the rounded reference does better
    # the double-evaluated residual says the same as the exact one at this level
    assert riccati_residual(A, B, Q, R, sci.K) == pytest.approx(sci.residual, rel=0.5)


def test_riccati_residual_double_vs_mpmath():
    A, B, Q, R = oscillator(3.0, 0.01), np.array([[0.0], [1.0]]), np.diag([2.0, 1.0]), 0.3
    ref = care_mpmath(A, B, Q, R)
    assert riccati_residual(A, B, Q, R, ref.K_mp, dps=50) < 1e-45
    exact = riccati_residual(A, B, Q, R, ref.K, dps=50)
    assert exact == pytest.approx(ref.residual, rel=1e-10) and exact < 1e-15
    assert riccati_residual(A, B, Q, R, ref.K) < 1e-14       # double: rounding level
    bumped = ref.K * (1 + 1e-9)
    for dps in (None, 50):
        assert 1e-11 < riccati_residual(A, B, Q, R, bumped, dps=dps) < 1e-8


def test_care_without_stabilising_solution_raises():
    # second mode unstable (eigenvalue 2) and uncontrollable
    A, B, Q, R = np.diag([-1.0, 2.0]), [[1.0], [0.0]], np.eye(2), 1.0
    with pytest.raises(SolverError):
        care_mpmath(A, B, Q, R)
    with pytest.raises(SolverError):
        care_scipy(A, B, Q, R)


# =========================================================================== LQ
def test_scalar_integrator_converges_at_order_two():
    """x' = u, J = int_0^T q x^2 + r u^2 dt, free x(T).

    Riccati ODE -P' = q - P^2/r, P(T) = 0 gives P(t) = sqrt(q r) tanh(a (T - t)),
    a = sqrt(q/r), so J* = sqrt(q r) tanh(a T) x0^2; the optimal trajectory is
    x(t) = x0 cosh(a (T-t)) / cosh(a T), u = x' = -a x0 sinh(a (T-t)) / cosh(a T).

    Order: the exact-cost discrete problem is the continuous one restricted to
    piecewise-constant u, so J_h >= J*, and J_h - J* = min over piecewise-constant u of
    (u - u*)^T H (u - u*) with H = r I + (smoothing operator).  The L2 distance from a
    smooth u* to piecewise constants is O(h) (the error is a sawtooth of slope u*'), and
    the smoothing part of H sees a sawtooth only at O(h) relative, so
    J_h - J* = (r h^2 / 12) int_0^T u*'^2 dt (1 + o(1)) -- order 2, with the constant
    int u*'^2 = a^4 x0^2 (T/2 + sinh(2aT)/(4a)) / cosh^2(aT).  (The relative correction is
    measured to be O(h^2), not O(h): the sawtooth is odd about each step's midpoint.)
    """
    q, r, T, x0 = 2.0, 0.5, 1.5, 1.3
    a = np.sqrt(q / r)
    J_star = np.sqrt(q * r) * np.tanh(a * T) * x0**2
    C = r / 12 * a**4 * x0**2 * (T / 2 + np.sinh(2 * a * T) / (4 * a)) / np.cosh(a * T) ** 2
    Ks = np.array([8, 16, 32, 64, 128])
    h = T / Ks
    for method in (solve_lq_qp, solve_lq_nlp, discrete_riccati_cost):
        err = np.array([method([[0.0]], [[1.0]], [[q]], [[r]], [x0], T, int(k)).cost
                        - J_star for k in Ks])
        assert np.all(err > 0)                      # restriction: J_h >= J*
        order = np.polyfit(np.log(h), np.log(err), 1)[0]
        assert abs(order - 2.0) < 0.01              # measured 1.9990 (all three)
        np.testing.assert_allclose(err / (C * h**2), 1.0, rtol=3e-3)  # measured 0.9973-1.0000
    # the constant is approached with the next-order term O(h^2) (measured slope 2.00)
    Ks = np.array([64, 128, 256, 512, 1024])
    err = np.array([discrete_riccati_cost([[0.0]], [[1.0]], [[q]], [[r]], [x0], T,
                                          int(k)).cost - J_star for k in Ks])
    dev = 1.0 - err / (C * (T / Ks) ** 2)
    assert np.all(dev > 0)
    assert abs(np.polyfit(np.log(T / Ks), np.log(dev), 1)[0] - 2.0) < 0.05


@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(["stable", "oscillatory"]),
       terminal=st.booleans())
@FEW
def test_qp_nlp_and_riccati_agree(seed, kind, terminal):
    """Three independent solutions of one discrete problem.  The tolerance 1e-8 relative
    is the QP/NLP solvers' (Clarabel and IPOPT at 1e-12 internal tolerances; on these
    equality-constrained QPs both take one Newton step and land at ~1e-13); each cost is
    the exact cost of the method's own control, so it can only be >= the Riccati optimum
    (up to rounding)."""
    A, B, Q, R, rng = random_system(seed, kind)
    n = A.shape[0]
    x0 = rng.standard_normal(n)
    T, K = float(rng.uniform(0.5, 5.0)), int(rng.integers(10, 60))
    Qf = np.eye(n) * rng.uniform(0.1, 3.0) if terminal else None
    ric = discrete_riccati_cost(A, B, Q, R, x0, T, K, Qf=Qf)
    qp = solve_lq_qp(A, B, Q, R, x0, T, K, Qf=Qf)
    nlp = solve_lq_nlp(A, B, Q, R, x0, T, K, Qf=Qf)
    assert ric.cost == pytest.approx(ric.objective, rel=1e-12)
    for res in (qp, nlp):
        assert res.cost == pytest.approx(ric.cost, rel=1e-8)
        assert res.objective == pytest.approx(ric.cost, rel=1e-8)
        assert res.cost >= ric.cost * (1 - 1e-12)
        assert res.u.shape == (K, B.shape[1]) and res.x.shape == (K + 1, n)
        assert res.dynamics_residual < 1e-8 * max(1.0, np.abs(res.x).max())
    assert qp.status == "optimal" and nlp.status == "Solve_Succeeded"


def test_six_modes_block_diagonal_and_coupled():
    """Six oscillator modes as one block-diagonal system (one input per mode): the cost
    is the sum of the single-mode costs.  The same modes driven by three shared inputs
    (coupled) still give one optimum across the three transcriptions."""
    rng = np.random.default_rng(7)
    ws = np.array([1.0, 2.5, 4.0, 6.3, 9.1, 12.0])
    A = sla.block_diag(*[oscillator(w) for w in ws])
    b = np.array([[0.0], [1.0]])
    B = sla.block_diag(*[b] * 6)
    Q = sla.block_diag(*[np.diag([w * w, 1.0]) for w in ws])
    R = np.diag(rng.uniform(0.1, 1.0, 6))
    x0 = rng.standard_normal(12)
    T, K = 3.0, 120
    full = [f(A, B, Q, R, x0, T, K) for f in (discrete_riccati_cost, solve_lq_qp,
                                              solve_lq_nlp)]
    parts = [discrete_riccati_cost(oscillator(w), b, np.diag([w * w, 1.0]), R[i, i],
                                   x0[2 * i:2 * i + 2], T, K) for i, w in enumerate(ws)]
    total = sum(p.cost for p in parts)
    for res in full:
        assert res.cost == pytest.approx(total, rel=1e-9)
    np.testing.assert_allclose(full[0].u, np.column_stack([p.u[:, 0] for p in parts]),
                               rtol=1e-9, atol=1e-12 * np.abs(full[0].u).max())
    Bc = rng.standard_normal((12, 3))   # coupled: every input drives every mode
    Rc = np.eye(3)
    coupled = [f(A, Bc, Q, Rc, x0, T, K).cost for f in (discrete_riccati_cost, solve_lq_qp,
                                                        solve_lq_nlp)]
    assert coupled[1] == pytest.approx(coupled[0], rel=1e-8)
    assert coupled[2] == pytest.approx(coupled[0], rel=1e-8)


def test_psd_singular_step_weight():
    """Q = diag(1, 0) and Q = 0 make W singular; the eigen-factor keeps the QP convex."""
    A, B = oscillator(3.0), np.array([[0.0], [1.0]])
    for Q in (np.diag([1.0, 0.0]), np.zeros((2, 2))):
        ric = discrete_riccati_cost(A, B, Q, 0.4, [1.0, -0.5], 2.0, 40)
        qp = solve_lq_qp(A, B, Q, 0.4, [1.0, -0.5], 2.0, 40)
        assert qp.cost == pytest.approx(ric.cost, rel=1e-8)
    assert ric.cost == 0.0 and np.all(qp.u == pytest.approx(0.0, abs=1e-9))


# =========================================================================== failures
ARGS = (oscillator(2.0), [[0.0], [1.0]], np.eye(2), 1.0, [1.0, 0.0], 3.0, 30)


def test_unavailable_solvers_raise_solver_error():
    with pytest.raises(SolverError, match=r"NOT_A_SOLVER.*installed solvers: .*CLARABEL"):
        solve_lq_qp(*ARGS, solver="not_a_solver")
    with pytest.raises(SolverError, match=r"not_a_solver.*available: .*ipopt"):
        solve_lq_nlp(*ARGS, solver="not_a_solver")


def test_non_optimal_status_raises_solver_error():
    with pytest.raises(SolverError, match="optimal_inaccurate"):
        solve_lq_qp(*ARGS, solver="SCS", solver_options={"max_iters": 2})
    with pytest.raises(SolverError, match="Maximum_Iterations_Exceeded"):
        solve_lq_nlp(*ARGS, solver_options={"ipopt.max_iter": 0})


@pytest.mark.parametrize("change,name", [
    ({0: np.ones((2, 3))}, "A"), ({1: np.ones((3, 1))}, "B"),
    ({2: np.array([[1.0, 2.0], [0.0, 1.0]])}, "Q"), ({2: -np.eye(2)}, "Q"),
    ({3: 0.0}, "R"), ({4: [1.0, 0.0, 0.0]}, "x0"), ({5: -1.0}, "T"), ({6: 0}, "K"),
    ({6: 2.5}, "K"),
])
def test_bad_inputs_raise_input_error(change, name):
    args = list(ARGS)
    for i, v in change.items():
        args[i] = v
    with pytest.raises(InputError) as info:
        discrete_riccati_cost(*args)
    assert info.value.name == name
