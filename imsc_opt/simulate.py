"""Closed-loop response of the IMSC-controlled structure (report Ch. II.3, Ch. VI.1).

The structure is represented by its computed modes ``q = U xi`` (2.66).  The controlled
modes (the first ``c``) receive the modal LQR forces ``N_C = -(G_p xi_C + G_v xi_C')``
(3.12); the actuators produce them as ``F = (U_C^T B)^-1 N_C`` (2.75); the same forces
drive the residual modes through the spillover ``N_R = U_R^T B F`` (2.76).  Structural
damping, when given, is the plant's own: ``2 zeta_s w_r xi_r'`` in every mode (so a
controlled mode's closed-loop damping is ``zeta_control + zeta_s w_r / w_n``; Table 6.1
instead adds ``zeta_s`` to ``zeta_control``, see :mod:`imsc_opt.lqr`).

The closed loop is linear and time-invariant, so it is propagated exactly, by the matrix
exponential of one time step, never by a numerical integrator.  The fuel integrates the
forces between the samples (cubic Hermite interpolation), which is accurate only when the
step resolves the forces: they move with the controlled modes' closed-loop eigenvalues
``s`` (the controlled modes are decoupled from the residual ones, ``U_C^T B C^-1 = I``), so
a step with ``max |s| dt`` above :data:`MAX_PHASE_PER_STEP` is refused
(:func:`check_step`).  The residual modes are exact at the samples whatever the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from imsc_opt.errors import InputError

#: the largest ``|s| dt`` of a controlled closed-loop eigenvalue ``s`` (about 31 samples a
#: period): measured relative error of the fuel 1.5e-8 at ``|s| dt`` = 0.178 (beam case,
#: dt = 1e-5 s) and 3.7e-8 at 0.158 (Ch. VI, dt = 0.01 s); 2.7e-7 at 0.355, 1.6e-3 at 1.78
#: and 0.71 at 17.8 (beam, dt = 1e-3 s)
MAX_PHASE_PER_STEP = 0.2


def check_step(rate: float, dt: float, name: str = "dt") -> None:
    """Refuse a step ``dt`` that does not resolve a closed-loop rate ``|s|`` (rad/s).

    Raises
    ------
    InputError
        Naming ``name``, when ``rate * dt > MAX_PHASE_PER_STEP``.
    """
    if rate * dt > MAX_PHASE_PER_STEP:
        raise InputError(name, f"a step resolving the fastest controlled closed-loop mode "
                         f"(|s| = {rate:.5g} rad/s): dt <= {MAX_PHASE_PER_STEP / rate:.3g} s "
                         f"(|s| dt <= {MAX_PHASE_PER_STEP}, for an accurate fuel integral)", dt)


@dataclass(frozen=True)
class Response:
    """A simulated modal response on a uniform time grid.

    Attributes
    ----------
    t : ndarray, shape (n_t,)
        Times (s), from 0.
    xi, xi_dot : ndarray, shape (n_modes, n_t)
        Modal displacements and velocities of all simulated modes.
    modal_force : ndarray, shape (c, n_t)
        Modal control forces ``N_C(t)`` (Fig. 6.6); zeros when uncontrolled.
    actuator_force : ndarray, shape (c, n_t)
        Actuator forces ``F(t) = C^-1 N_C(t)`` (2.75; Fig. 6.7).
    spillover : ndarray, shape (n_modes - c, n_t)
        Modal forces on the residual modes ``N_R = U_R^T B F`` (2.76).
    fuel : ndarray, shape (n_t,)
        Consumed fuel ``int_0^t sum_i |F_i| dt`` (Fig. 6.8): ``|F_i|`` integrated exactly
        over the cubic Hermite interpolant of ``F_i`` built from the exact values and
        derivatives at the grid points, split at its zero crossings (fourth order in
        ``dt``; the tests show the convergence).
    controlled : int
        Number of controlled modes ``c``.
    """

    t: np.ndarray
    xi: np.ndarray
    xi_dot: np.ndarray
    modal_force: np.ndarray
    actuator_force: np.ndarray
    spillover: np.ndarray
    fuel: np.ndarray
    controlled: int

    def displacement(self, shapes: np.ndarray, dofs) -> np.ndarray:
        """Physical displacements ``q_d(t) = sum_r U[d, r] xi_r(t)`` at the given DOFs."""
        return shapes[np.atleast_1d(dofs)][:, : self.xi.shape[0]] @ self.xi

    @property
    def total_fuel(self) -> float:
        return float(self.fuel[-1])


def simulate_imsc(frequencies, shapes, B, xi0, xi_dot0, gain_position=None,
                  gain_velocity=None, t_end: float = 5.0, dt: float = 1e-3,
                  structural_damping: float = 0.0, dt_name: str = "dt") -> Response:
    """Exact propagation of the IMSC closed loop over the computed modes.

    Parameters
    ----------
    frequencies : array_like, shape (n_modes,)
        Natural frequencies ``w_r`` (rad/s) of all simulated modes.
    shapes : ndarray, shape (n_dof, n_modes)
        Mass-normalised mode shapes ``U``.
    B : ndarray, shape (n_dof, c)
        Actuator placement matrix (4.8); ``c`` actuators control the first ``c`` modes.
    xi0, xi_dot0 : array_like, shape (n_modes,)
        Modal initial state.
    gain_position, gain_velocity : array_like, shape (c,), optional
        Modal gains ``K12/R`` and ``K22/R`` (3.12); omit both for the uncontrolled response.
    t_end, dt : float
        Horizon and time step (s).
    structural_damping : float
        Plant damping ratio ``zeta_s`` of every mode.
    dt_name : str
        The name of ``dt`` in the error of a step too long (:func:`check_step`).

    Returns
    -------
    Response

    Raises
    ------
    InputError
        Inconsistent shapes, a singular participation matrix, a simulation beyond the
        memory budget, or (controlled) a step that does not resolve the fastest
        controlled closed-loop eigenvalue.
    """
    w = np.asarray(frequencies, dtype=float)
    U = np.asarray(shapes, dtype=float)
    B = np.asarray(B, dtype=float)
    n = w.size
    if U.ndim != 2 or U.shape[1] != n:
        raise InputError("shapes", f"an (n_dof, {n}) matrix of mode shapes", U.shape)
    if B.ndim != 2 or B.shape[0] != U.shape[0]:
        raise InputError("B", f"an ({U.shape[0]}, c) placement matrix", B.shape)
    c = B.shape[1]
    if not 1 <= c <= n:
        raise InputError("B", f"between 1 and {n} actuators (one per controlled mode)", c)
    x0 = np.concatenate([np.asarray(xi0, float), np.asarray(xi_dot0, float)])
    if x0.shape != (2 * n,) or not np.all(np.isfinite(x0)):
        raise InputError("xi0 / xi_dot0", f"finite vectors of length {n}", x0.shape)
    if not (t_end > 0 and 0 < dt <= t_end):
        raise InputError("t_end / dt", "0 < dt <= t_end", (t_end, dt))
    from imsc_opt.budget import check_size, simulation_bytes

    check_size("t_end / dt", simulation_bytes(t_end / dt + 1, n, B.shape[1], 1),
               f"{t_end / dt + 1:,.0f} samples", (t_end, dt))
    if not 0 <= structural_damping < 1:
        raise InputError("structural_damping", "a damping ratio in [0, 1)", structural_damping)
    controlled = gain_position is not None or gain_velocity is not None
    C = U[:, :c].T @ B
    if controlled:
        gp = np.broadcast_to(np.asarray(gain_position, float), (c,))
        gv = np.broadcast_to(np.asarray(gain_velocity, float), (c,))
        s = np.linalg.svd(C, compute_uv=False)
        if s[-1] <= 1e-12 * s[0]:
            raise InputError("B", "actuators whose participation matrix U_C^T B is regular "
                                  f"(smallest singular value {s[-1]:.2e} of {s[0]:.2e})")
        Cinv = np.linalg.inv(C)
    else:
        gp = gv = np.zeros(c)
        Cinv = np.zeros((c, c))
    # modal forces on every mode from the controlled-mode feedback: N = U^T B C^-1 N_C
    D = U.T @ B @ Cinv  # (n, c); D[:c] = I up to round-off
    G = np.zeros((c, 2 * n))
    G[np.arange(c), np.arange(c)] = gp
    G[np.arange(c), n + np.arange(c)] = gv
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.diag(w**2)
    A[n:, n:] = -np.diag(2 * structural_damping * w)
    A[n:, :] -= D @ G
    if controlled:  # the forces move with the controlled closed-loop eigenvalues
        idx = np.r_[np.arange(c), n + np.arange(c)]
        check_step(float(np.abs(np.linalg.eigvals(A[np.ix_(idx, idx)])).max()), dt, dt_name)
    n_t = int(round(t_end / dt)) + 1
    t = np.arange(n_t) * dt
    Phi = sla.expm(A * dt)
    X = np.empty((2 * n, n_t))
    X[:, 0] = x0
    for k in range(1, n_t):
        X[:, k] = Phi @ X[:, k - 1]
    NC = -(G @ X)
    F = Cinv @ NC
    NR = (U[:, c:].T @ B) @ F
    dF = -(Cinv @ G @ A) @ X  # exact time derivative of the actuator forces
    per_step = _abs_integral_hermite(F, dF, dt).sum(axis=0)
    fuel = np.concatenate([[0.0], np.cumsum(per_step)])
    return Response(t=t, xi=X[:n], xi_dot=X[n:], modal_force=NC, actuator_force=F,
                    spillover=NR, fuel=fuel, controlled=c)


def _hermite_antiderivative(f0, f1, d0, d1, s):
    """``int_0^s p`` for the cubic Hermite ``p`` on [0, 1] (``d0, d1`` scaled by h)."""
    h00 = s - s**3 + s**4 / 2
    h10 = s**2 / 2 - 2 * s**3 / 3 + s**4 / 4
    h01 = s**3 - s**4 / 2
    h11 = -(s**3) / 3 + s**4 / 4
    return f0 * h00 + d0 * h10 + f1 * h01 + d1 * h11


def _abs_integral_hermite(F: np.ndarray, dF: np.ndarray, dt: float) -> np.ndarray:
    """``int |F|`` over each grid step, shape (n_signals, n_t - 1).

    On each step ``F`` is replaced by its cubic Hermite interpolant (exact values and
    derivatives at both ends, error O(dt^4)); where the interpolant changes sign it is
    split at its root (found by bisection to round-off), so the kink of ``|F|`` costs no
    accuracy.
    """
    f0, f1 = F[:, :-1], F[:, 1:]
    d0, d1 = dF[:, :-1] * dt, dF[:, 1:] * dt
    total = _hermite_antiderivative(f0, f1, d0, d1, 1.0)
    out = np.abs(total)
    cross = np.sign(f0) * np.sign(f1) < 0
    if np.any(cross):
        a, b = f0[cross], f1[cross]
        e, g = d0[cross], d1[cross]

        def p(s):
            return ((2 * s**3 - 3 * s**2 + 1) * a + (s**3 - 2 * s**2 + s) * e
                    + (-2 * s**3 + 3 * s**2) * b + (s**3 - s**2) * g)

        lo, hi = np.zeros_like(a), np.ones_like(a)
        for _ in range(60):  # bisection: the interpolant changes sign on [0, 1]
            mid = 0.5 * (lo + hi)
            left = np.sign(p(mid)) == np.sign(a)
            lo, hi = np.where(left, mid, lo), np.where(left, hi, mid)
        r = 0.5 * (lo + hi)
        first = _hermite_antiderivative(a, b, e, g, r)
        out[cross] = np.abs(first) + np.abs(total[cross] - first)
    return out * dt
