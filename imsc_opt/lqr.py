"""Closed-form modal LQR of the IMSC method (report Ch. III).

Each controlled mode ``xi_r'' + w_r^2 xi_r = N_r`` (2.69) is controlled on its own.  With
the state ``x = [xi, xi']``, ``A = [[0, 1], [-w^2, 0]]``, ``b = [0, 1]^T`` and the cost
``J = int_0^inf (x^T Q x + R N^2) dt``, ``Q = diag(Q11, Q22)`` (3.5-3.7), the steady-state
Riccati equation ``A^T K + K A - K b b^T K / R + Q = 0`` has the solution (3.11)

* ``K12 = -R w^2 + sqrt(R^2 w^4 + R Q11) = R Q11 / (R w^2 + sqrt(R^2 w^4 + R Q11))``
  (the second form is free of cancellation when ``R w^4 >> Q11``),
* ``K22 = sqrt(R (Q22 + 2 K12))``,
* ``K11 = K22 (w^2 + K12 / R)``,

the optimal cost is ``x0^T K x0`` and the control (3.8, 3.12) ``N = -(K12 xi + K22 xi')/R``.
The closed loop ``xi'' + (K22/R) xi' + (w^2 + K12/R) xi = 0`` has (3.13-3.15)
``w_n^2 = w^2 + K12/R``, ``2 zeta w_n = K22/R``, ``w_d = w_n sqrt(1 - zeta^2)`` and phase
``phi = arctan(zeta / sqrt(1 - zeta^2))``.

For elastic modes the report uses ``Q11 = w^2, Q22 = 1`` (3.7, the modal energy) and the
parameter ``rho = R w^2`` (3.19); then ``w_n = w (1 + 1/rho)^(1/4)`` and ``zeta(rho)`` is
(3.18).  Rigid-body modes (``w = 0``) keep a free diagonal ``Q`` (3.6).

Ch. VI chooses ``rho = 4``: control damping ``zeta = 0.32968`` (the text's "0.33").
Table 6.1 lists 0.379679 for every mode: the control damping *plus* a structural damping
ratio of 0.05, added to ``zeta`` with ``w_n`` unchanged.  :func:`modal_lqr` does the same
with ``structural_damping``; with that reading every column of Table 6.1 is reproduced.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from imsc_opt.errors import InputError

#: the settling band of Ch. VI: "settling time of 3 seconds for 5 % of the initial amplitude"
SETTLING_FRACTION = 0.05


@dataclass(frozen=True)
class ModalLQR:
    """Closed-form modal LQR of a set of modes (all fields are arrays over the modes).

    Attributes
    ----------
    omega : ndarray
        Natural frequencies ``w_r`` (rad/s); 0 for rigid-body modes.
    R, Q11, Q22 : ndarray
        Weights of the modal cost (3.5-3.7).
    K11, K12, K22 : ndarray
        Steady-state Riccati matrix entries (3.11).
    gain_position, gain_velocity : ndarray
        ``K12/R`` and ``K22/R``: ``N = -(gain_position xi + gain_velocity xi')`` (3.12).
    omega_n : ndarray
        Closed-loop natural frequency (3.13), "modified frequency" of Table 6.1.
    zeta_control : ndarray
        Damping ratio produced by the control alone, ``K22 / (2 R w_n)``.
    structural_damping : ndarray
        Structural damping ratio added to it (Table 6.1: 0.05).
    zeta : ndarray
        ``zeta_control + structural_damping``, the "damping ratio" of Table 6.1.
    omega_d : ndarray
        Damped frequency ``w_n sqrt(1 - zeta^2)`` (3.15).
    phase : ndarray
        Phase angle ``arctan(zeta / sqrt(1 - zeta^2))`` (3.15).
    """

    omega: np.ndarray
    R: np.ndarray
    Q11: np.ndarray
    Q22: np.ndarray
    K11: np.ndarray
    K12: np.ndarray
    K22: np.ndarray
    gain_position: np.ndarray
    gain_velocity: np.ndarray
    omega_n: np.ndarray
    zeta_control: np.ndarray
    structural_damping: np.ndarray
    zeta: np.ndarray
    omega_d: np.ndarray
    phase: np.ndarray

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    def riccati_matrix(self, r: int) -> np.ndarray:
        """The 2x2 Riccati matrix ``K`` of mode ``r``."""
        return np.array([[self.K11[r], self.K12[r]], [self.K12[r], self.K22[r]]])

    def control(self, xi, xi_dot) -> np.ndarray:
        """Modal control forces ``N_r = -(K12 xi + K22 xi')/R`` (3.12), broadcast over time."""
        xi, xi_dot = np.asarray(xi, float), np.asarray(xi_dot, float)
        gp = self.gain_position.reshape((-1,) + (1,) * (xi.ndim - 1))
        gv = self.gain_velocity.reshape((-1,) + (1,) * (xi.ndim - 1))
        return -(gp * xi + gv * xi_dot)

    def cost(self, xi0, xi_dot0) -> np.ndarray:
        """Optimal infinite-horizon cost ``x0^T K x0`` of each mode."""
        xi0, xi_dot0 = np.asarray(xi0, float), np.asarray(xi_dot0, float)
        return self.K11 * xi0**2 + 2 * self.K12 * xi0 * xi_dot0 + self.K22 * xi_dot0**2


def _as_array(name: str, value, n: int | None = None) -> np.ndarray:
    a = np.atleast_1d(np.asarray(value, dtype=float))
    if a.ndim != 1:
        raise InputError(name, "a number or a 1-D sequence of numbers", value)
    if not np.all(np.isfinite(a)):
        raise InputError(name, "finite numbers", value)
    if n is not None and a.size not in (1, n):
        raise InputError(name, f"one value or {n} values (one per mode)", f"{a.size} values")
    return a if n is None else np.broadcast_to(a, (n,)).copy()


def modal_lqr(omega, R=None, Q11=None, Q22=None, rho=None, structural_damping=0.0,
              allow_overdamped: bool = False) -> ModalLQR:
    """Closed-form steady-state modal LQR (3.8-3.15), vectorised over modes.

    Parameters
    ----------
    omega : array_like
        Natural frequencies (rad/s), ``>= 0``; 0 marks a rigid-body mode.
    R : array_like, optional
        Control weights (> 0).  Give either ``R`` or ``rho``.
    Q11, Q22 : array_like, optional
        State weights; default ``Q11 = w^2``, ``Q22 = 1`` (3.7).  Rigid-body modes need an
        explicit ``Q11 > 0`` (3.6): with ``Q11 = 0`` the rigid mode is not stabilised.
    rho : array_like, optional
        ``rho = R w^2`` (3.19), elastic modes only: ``R = rho / w^2``.
    structural_damping : array_like
        Structural damping ratio added to the control damping (Table 6.1 uses 0.05).
    allow_overdamped : bool
        By default a weight that makes a mode critically or over-damped is an error
        (3.16, 3.17: the report's design needs ``zeta < 1``); with True, ``omega_d`` and
        ``phase`` are NaN for such modes.

    Returns
    -------
    ModalLQR

    Raises
    ------
    InputError
        Negative or non-finite frequencies, non-positive ``R``, mismatched lengths, a
        rigid mode without ``Q11 > 0``, or an inadmissible ``R`` (3.16, 3.17).
    """
    w = _as_array("omega", omega)
    n = w.size
    if np.any(w < 0):
        raise InputError("omega", "natural frequencies >= 0 (0 for rigid-body modes)", omega)
    if (R is None) == (rho is None):
        raise InputError("R / rho", "exactly one of R and rho")
    if rho is not None:
        rho_a = _as_array("rho", rho, n)
        if np.any(w == 0):
            raise InputError("rho", "elastic modes only (rho = R w^2 is 0 for w = 0): give R",
                             rho)
        if np.any(rho_a <= 0):
            raise InputError("rho", "positive values", rho)
        R_a = rho_a / w**2
    else:
        R_a = _as_array("R", R, n)
        if np.any(R_a <= 0):
            raise InputError("R", "positive control weights", R)
    q11 = w**2 if Q11 is None else _as_array("Q11", Q11, n)
    q22 = np.ones(n) if Q22 is None else _as_array("Q22", Q22, n)
    if np.any(q11 < 0) or np.any(q22 < 0):
        raise InputError("Q11 / Q22", "non-negative state weights", (Q11, Q22))
    if np.any(q11 == 0):
        bad = np.flatnonzero(q11 == 0)
        raise InputError("Q11", "Q11 > 0 for every mode (a rigid-body mode needs an explicit "
                                "position weight, eq. 3.6)", f"Q11 = 0 for mode(s) {bad + 1}")
    zs = _as_array("structural_damping", structural_damping, n)
    if np.any(zs < 0) or np.any(zs >= 1):
        raise InputError("structural_damping", "damping ratios in [0, 1)", structural_damping)

    Rw2 = R_a * w**2
    root = np.sqrt(Rw2**2 + R_a * q11)
    K12 = R_a * q11 / (Rw2 + root)  # (3.11), cancellation-free form
    K22 = np.sqrt(R_a * (q22 + 2 * K12))
    wn2 = w**2 + K12 / R_a
    K11 = K22 * wn2
    wn = np.sqrt(wn2)
    zeta_c = K22 / (2 * R_a * wn)
    zeta = zeta_c + zs
    over = zeta >= 1
    if np.any(over) and not allow_overdamped:
        r = int(np.flatnonzero(over)[0])
        if w[r] == 0:
            bound = f"R > Q22^2/(4 Q11) = {q22[r] ** 2 / (4 * q11[r]):.6g} (3.17a)"
        elif Q11 is None and Q22 is None and zs[r] == 0:
            bound = f"rho = R w^2 > 1/8, i.e. R > {0.125 / w[r] ** 2:.6g} (3.17b)"
        else:
            bound = "Q22 < 4 R w^2 + 2 K12 (3.16) with zeta_control + structural < 1"
        raise InputError("R", f"an underdamped design for mode {r + 1}: {bound}",
                         f"R = {R_a[r]:.6g} giving zeta = {zeta[r]:.6g}")
    with np.errstate(invalid="ignore"):
        s = np.sqrt(1 - zeta**2)
        wd = np.where(over, np.nan, wn * s)
        phase = np.where(over, np.nan, np.arctan2(zeta, s))
    return ModalLQR(omega=w, R=R_a, Q11=q11, Q22=q22, K11=K11, K12=K12, K22=K22,
                    gain_position=K12 / R_a, gain_velocity=K22 / R_a, omega_n=wn,
                    zeta_control=zeta_c, structural_damping=zs, zeta=zeta, omega_d=wd,
                    phase=phase)


def damping_ratio(rho) -> np.ndarray:
    """Control damping ratio of an elastic mode with ``Q = diag(w^2, 1)`` (3.18).

    ``zeta = sqrt(1 - 2 rho + 2 sqrt(rho (1 + rho))) / (2 (rho (1 + rho))^(1/4))``,
    decreasing from 1 at ``rho = 1/8`` to 0 as ``rho -> inf`` (Fig. 3.1).
    """
    rho = np.asarray(rho, dtype=float)
    if np.any(~np.isfinite(rho)) or np.any(rho <= 0):
        raise InputError("rho", "positive finite values", rho)
    s = np.sqrt(rho * (1 + rho))
    # 1 - 2 rho + 2 s = 1 + 2 rho / (rho + s) ... written without cancellation:
    num = 1 + 2 * rho / (s + rho)
    return np.sqrt(num) / (2 * np.sqrt(s))


def rho_for_damping(zeta) -> np.ndarray:
    """Inverse of (3.18): the ``rho`` giving control damping ``zeta`` in (0, 1).

    From (3.18), with ``s = sqrt(rho (1+rho))``: ``s (4 zeta^2 - 2) = 1 - 2 rho``; squaring,
    ``(c - 4) rho^2 + (c + 4) rho - 1 = 0`` with ``c = (4 zeta^2 - 2)^2``, of which the root
    with ``rho > 1/8`` consistent with the sign of ``s`` is taken.
    """
    z = np.asarray(zeta, dtype=float)
    if np.any(~np.isfinite(z)) or np.any(z <= 0) or np.any(z >= 1):
        raise InputError("zeta", "damping ratios in (0, 1) (rho > 1/8, eq. 3.17b)", zeta)
    c = (4 * z**2 - 2) ** 2
    a, b = c - 4, c + 4
    # stable roots of a rho^2 + b rho - 1 = 0; a = 0 at zeta^2 = 0 or 1 only
    disc = np.sqrt(b**2 + 4 * a)
    r1 = 2.0 / (b + disc)  # = (-b + disc) / (2a), without cancellation
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = np.where(a != 0, (-b - disc) / (2 * a), np.inf)
    ok1 = (r1 > 0.125) & np.isclose(damping_ratio(np.maximum(r1, 1e-300)), z, rtol=1e-9)
    return np.where(ok1, r1, r2)


def rho_for_settling_time(omega, settling_time, fraction: float = SETTLING_FRACTION,
                          structural_damping: float = 0.0) -> np.ndarray:
    """``rho`` for which an elastic mode's envelope decays to ``fraction`` in a given time.

    The envelope ``exp(-zeta w_n t)`` reaches ``fraction`` at
    ``t_s = -ln(fraction) / (zeta w_n)``; ``zeta w_n = K22/(2R)`` decreases monotonically
    in ``rho``, so the root is bracketed on ``(1/8, inf)``.  Ch. VI: the lowest mode settles
    to 5 % in about 3 s, whence ``zeta = 0.33`` and ``rho = 4``.
    """
    w = _as_array("omega", omega)
    ts = _as_array("settling_time", settling_time, w.size)
    if np.any(w <= 0):
        raise InputError("omega", "elastic modes (w > 0)", omega)
    if np.any(ts <= 0):
        raise InputError("settling_time", "positive times", settling_time)
    if not 0 < fraction < 1:
        raise InputError("fraction", "a number in (0, 1)", fraction)
    target = -np.log(fraction) / ts  # required zeta * w_n

    def decay(rho, wr):
        d = modal_lqr(wr, rho=rho, allow_overdamped=True)
        return float((d.zeta_control[0] + structural_damping) * d.omega_n[0])

    out = np.empty(w.size)
    for k, (wr, tg) in enumerate(zip(w, target)):
        lo, hi = 0.125, 1e12
        if not decay(hi, wr) < tg < decay(lo, wr):
            raise InputError("settling_time",
                             f"a time reachable with an underdamped design for w = {wr:g} "
                             f"(between {-np.log(fraction) / decay(lo, wr):.4g} s and "
                             f"{-np.log(fraction) / decay(hi, wr):.4g} s)", ts[k])
        out[k] = brentq(lambda r, wr=wr, tg=tg: decay(r, wr) - tg, lo, hi, xtol=1e-14,
                        rtol=1e-14)
    return out
