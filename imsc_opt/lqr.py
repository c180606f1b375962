"""Closed-form modal LQR of the IMSC method (report Ch. III).

Each controlled mode ``xi_r'' + w_r^2 xi_r = N_r`` (2.69) is controlled on its own.  With
the state ``x = [xi, xi']``, ``A = [[0, 1], [-w^2, 0]]``, ``b = [0, 1]^T`` and the cost
``J = int_0^inf (x^T Q x + R N^2) dt``, ``Q = diag(Q11, Q22)`` (3.5-3.7), the steady-state
Riccati equation ``A^T K + K A - K b b^T K / R + Q = 0`` has the solution (3.11)

* ``K12 = -R w^2 + sqrt(R^2 w^4 + R Q11) = Q11 / (w^2 + sqrt(w^4 + Q11/R))``
  (the second form is free of cancellation when ``R w^4 >> Q11``, and of overflow),
* ``K22 = sqrt(R (Q22 + 2 K12))``,
* ``K11 = K22 (w^2 + K12 / R)``,

the optimal cost is ``x0^T K x0`` and the control (3.8, 3.12) ``N = -(K12 xi + K22 xi')/R``.
The closed loop ``xi'' + (K22/R) xi' + (w^2 + K12/R) xi = 0`` has (3.13-3.15)
``w_n^2 = w^2 + K12/R``, ``2 zeta w_n = K22/R``, ``w_d = w_n sqrt(1 - zeta^2)`` and phase
``phi = arctan(zeta / sqrt(1 - zeta^2))``.  These are the report's parameters for an
underdamped closed loop (``zeta < 1``, the report's design rule 3.16, 3.17); critically and
over-damped designs are valid LQR problems too, for which the two real closed-loop poles
are returned instead of ``w_d`` and ``phi``.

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

from imsc_opt.errors import InputError, SolverError
from imsc_opt.results import Result

#: the settling band of Ch. VI: "settling time of 3 seconds for 5 % of the initial amplitude"
SETTLING_FRACTION = 0.05

#: ``|zeta - 1|`` at or below which a mode is classified critically damped.  ``zeta`` is
#: computed from (3.11, 3.13) in about eight correctly rounded operations (square roots,
#: products, one quotient), each contributing at most half an ulp of relative error, so
#: an exactly critical design (e.g. CAREX 1.1, where every operation is exact) computes
#: within about 4 eps of 1; 8 eps doubles that.  Beyond it the two real poles differ by
#: ``2 w_n sqrt(zeta^2 - 1) > 4e-8 w_n``, which is resolved.
CRITICAL_TOLERANCE = 8 * np.finfo(float).eps

#: Largest entrywise relative Riccati residual (:func:`_riccati_residual`) a design may
#: carry.  The closed form's entries have a few ulps of relative error (measured below
#: 5e-15 against a 60-digit evaluation, tests/test_lqr.py) and the floating-point
#: residual of three terms adds at most ~3 eps = 7e-16 relative to their sum; 1e-13 is
#: over 20 times the sum of both, and far below any formula error (which would show at
#: O(1)).
RESIDUAL_TOLERANCE = 1e-13

#: closed-loop regimes of a mode
REGIMES = ("underdamped", "critical", "overdamped")


@dataclass(frozen=True, repr=False)
class ModalLQR(Result):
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
        Phase angle ``arctan(zeta / sqrt(1 - zeta^2))`` (3.15); NaN like ``omega_d`` for
        critically and over-damped modes.
    regime : ndarray of str
        ``"underdamped"`` (``zeta < 1``), ``"critical"`` (``|zeta - 1| <=``
        :data:`CRITICAL_TOLERANCE`) or ``"overdamped"``.
    poles : ndarray of complex, shape (n_modes, 2)
        Roots of ``s^2 + 2 zeta w_n s + w_n^2`` (3.13-3.15): ``-zeta w_n +- i w_d``
        (underdamped), ``-w_n`` twice (critical), or the two real roots, slower first
        (overdamped).  Without structural damping these are the eigenvalues of
        ``A - b b^T K / R``.
    """

    _summary = (("modes", "omega.size", ""), ("omega", "omega", "rad/s"),
                ("zeta_control", "zeta_control", ""), ("omega_n", "omega_n", "rad/s"),
                ("gain_position", "gain_position", ""),
                ("gain_velocity", "gain_velocity", ""))
    _table = "columns"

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
    regime: np.ndarray
    poles: np.ndarray

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    def riccati_residual(self) -> np.ndarray:
        """Entrywise relative Riccati residual of each mode (floating point, 3.10)."""
        return _riccati_residual(self.omega, self.R, self.Q11, self.Q22, self.K11,
                                 self.K12, self.K22)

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


def design_table(d: ModalLQR) -> list[dict]:
    """One dict per mode: weights, ``K`` (3.11), gains (3.12), closed-loop parameters
    (3.13-3.15; ``omega_d`` and ``phase`` NaN, i.e. JSON null, unless underdamped), the
    ``regime`` and the two closed-loop ``poles`` as ``[re, im]`` pairs."""
    keys = ("omega", "R", "Q11", "Q22", "K11", "K12", "K22", "gain_position",
            "gain_velocity", "zeta_control", "zeta", "omega_n", "omega_d", "phase")
    rows = []
    for r in range(d.n_modes):
        row = {k: float(getattr(d, k)[r]) for k in keys}
        row["regime"] = str(d.regime[r])
        row["poles"] = [[float(p.real), float(p.imag)] for p in d.poles[r]]
        rows.append(row)
    return rows


def _as_array(name: str, value, n: int | None = None) -> np.ndarray:
    try:
        a = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError) as exc:
        raise InputError(name, "a number or a 1-D sequence of numbers", value) from exc
    if a.ndim != 1:
        raise InputError(name, "a number or a 1-D sequence of numbers", value)
    if not np.all(np.isfinite(a)):
        raise InputError(name, "finite numbers", value)
    if n is not None and a.size not in (1, n):
        raise InputError(name, f"one value or {n} values (one per mode)", f"{a.size} values")
    return a if n is None else np.broadcast_to(a, (n,)).copy()


def modal_lqr(omega, R=None, Q11=None, Q22=None, rho=None, structural_damping=0.0,
              allow_overdamped: bool = True) -> ModalLQR:
    """Closed-form steady-state modal LQR (3.8-3.15), vectorised over modes.

    Every admissible weight gives a design: ``R > 0``, ``Q = diag(Q11, Q22) >= 0`` with
    ``(A, Q^1/2)`` detectable, i.e. ``Q11 > 0`` for a rigid-body mode (``w = 0``, 3.6) and
    ``Q11 + Q22 > 0`` for an elastic one (its open-loop poles ``+-i w`` are then
    observable).  The closed loop is classified as underdamped (the report's case, with
    ``omega_d`` and ``phase`` of 3.15), critically damped or overdamped (3.16, 3.17 are
    the conditions for ``zeta < 1``); its poles are returned in every regime.

    Parameters
    ----------
    omega : array_like
        Natural frequencies (rad/s), ``>= 0``; 0 marks a rigid-body mode.
    R : array_like, optional
        Control weights (> 0).  Give either ``R`` or ``rho``.
    Q11, Q22 : array_like, optional
        State weights (``>= 0``); default ``Q11 = w^2``, ``Q22 = 1`` (3.7).  Rigid-body
        modes need an explicit ``Q11 > 0`` (3.6): with ``Q11 = 0`` the rigid mode is not
        detectable and no stabilising solution exists.
    rho : array_like, optional
        ``rho = R w^2`` (3.19), elastic modes only: ``R = rho / w^2``.
    structural_damping : array_like
        Structural damping ratio added to the control damping (Table 6.1 uses 0.05).
    allow_overdamped : bool
        With False (the report's own design rule, 3.16, 3.17) a weight making a mode
        critically or over-damped is refused with the admissible bound; default True.

    Returns
    -------
    ModalLQR
        With ``regime`` and ``poles`` per mode; ``omega_d`` and ``phase`` are NaN for
        critically and over-damped modes.

    Raises
    ------
    InputError
        Non-numeric, negative or non-finite frequencies, non-positive ``R``, negative
        ``Q11``/``Q22``, mismatched lengths, an undetectable mode (see above), weights
        whose solution is not representable in double precision, or (with
        ``allow_overdamped=False``) a design with ``zeta >= 1``.
    SolverError
        The computed ``K`` fails its own Riccati residual check
        (:data:`RESIDUAL_TOLERANCE`); never expected.
    """
    w = _as_array("omega", omega)
    n = w.size
    if n == 0:
        raise InputError("omega", "at least one natural frequency", omega)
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
        with np.errstate(over="ignore", divide="ignore"):
            R_a = rho_a / w**2
        if not np.all(np.isfinite(R_a) & (R_a > 0)):
            raise InputError("rho", "rho / omega^2 representable in double precision "
                                    "(R = rho / w^2 overflows or underflows)", rho)
    else:
        R_a = _as_array("R", R, n)
        if np.any(R_a <= 0):
            raise InputError("R", "positive control weights (R > 0)", R)
    q11 = w**2 if Q11 is None else _as_array("Q11", Q11, n)
    q22 = np.ones(n) if Q22 is None else _as_array("Q22", Q22, n)
    if np.any(q11 < 0):
        raise InputError("Q11", "a non-negative position weight (Q >= 0)", Q11)
    if np.any(q22 < 0):
        raise InputError("Q22", "a non-negative velocity weight (Q >= 0)", Q22)
    rigid_undetectable = (w == 0) & (q11 == 0)
    if np.any(rigid_undetectable):
        bad = np.flatnonzero(rigid_undetectable)
        raise InputError("Q11", "Q11 > 0 for a rigid-body mode (eq. 3.6: with Q11 = 0 it is "
                                "not detectable and no stabilising solution exists)",
                         f"Q11 = 0 for mode(s) {bad + 1}")
    zero_q = (q11 == 0) & (q22 == 0)
    if np.any(zero_q):
        bad = np.flatnonzero(zero_q)
        raise InputError("Q11 / Q22", "Q11 + Q22 > 0 (with Q = 0 the mode's poles +-i w are "
                                      "not detectable and no stabilising solution exists)",
                         f"Q = 0 for mode(s) {bad + 1}")
    zs = _as_array("structural_damping", structural_damping, n)
    if np.any(zs < 0) or np.any(zs >= 1):
        raise InputError("structural_damping", "damping ratios in [0, 1)", structural_damping)

    with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
        w2 = w**2
        sR = np.sqrt(R_a)
        t = np.sqrt(q11) / sR  # sqrt(Q11 / R), without forming the quotient
        # (3.11) divided by R: K12 = Q11 / (w^2 + sqrt(w^4 + Q11/R)), free of cancellation
        # and of the overflow of R w^2 or R^2 w^4
        K12 = np.where(q11 == 0, 0.0, q11 / (w2 + np.hypot(w2, t)))
        K22 = sR * np.sqrt(q22 + 2 * K12)
        wn2 = w2 + K12 / R_a
        K11 = K22 * wn2
        wn = np.sqrt(wn2)
        zeta_c = K22 / (2 * R_a * wn)
        zeta = zeta_c + zs
        a = zeta * wn  # decay rate: closed loop s^2 + 2 a s + wn^2 (3.13-3.15)
        res = _riccati_residual(w, R_a, q11, q22, K11, K12, K22)
    finite = np.isfinite(K11) & np.isfinite(K12) & np.isfinite(K22) & np.isfinite(zeta) & \
        np.isfinite(res) & (wn > 0) & (a > 0)
    if not np.all(finite):
        r = int(np.flatnonzero(~finite)[0])
        raise InputError("omega / R / Q11 / Q22",
                         "a mode whose Riccati solution and closed-loop poles are "
                         "representable in double precision",
                         f"mode {r + 1}: w = {w[r]:.6g}, R = {R_a[r]:.6g}, Q11 = "
                         f"{q11[r]:.6g}, Q22 = {q22[r]:.6g}")
    # a result below the smallest normal double has lost its relative precision (or was
    # flushed to zero): the weights are out of range, a bad input, not a wrong closed form
    tiny = np.finfo(float).tiny
    with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
        outs = np.array([K11, K12, K22, wn2, K12 / R_a, K22 / R_a, zeta_c])
    lost = np.any((outs != 0) & (np.abs(outs) < tiny), axis=0) | \
        ((K12 == 0) & (q11 > 0)) | ((w2 == 0) & (w > 0)) | ((K11 == 0) & (K22 > 0))
    if np.any(lost):
        r = int(np.flatnonzero(lost)[0])
        raise InputError("omega / R / Q11 / Q22",
                         "weights whose Riccati solution is representable in double "
                         f"precision (an entry falls below the smallest normal number "
                         f"{tiny:.3g}; rescale the weights)",
                         f"mode {r + 1}: w = {w[r]:.6g}, R = {R_a[r]:.6g}, Q11 = "
                         f"{q11[r]:.6g}, Q22 = {q22[r]:.6g}")
    if np.any(res > RESIDUAL_TOLERANCE):
        r = int(np.argmax(res))
        raise SolverError(f"closed-form Riccati solution of mode {r + 1} fails its residual "
                          f"check: {res[r]:.3g} > {RESIDUAL_TOLERANCE:g}")
    critical = np.abs(zeta - 1) <= CRITICAL_TOLERANCE
    over = (zeta > 1) & ~critical
    under = ~(critical | over)
    if np.any(~under) and not allow_overdamped:
        r = int(np.flatnonzero(~under)[0])
        if w[r] == 0:
            bound = f"R > Q22^2/(4 Q11) = {q22[r] ** 2 / (4 * q11[r]):.6g} (3.17a)"
        elif Q11 is None and Q22 is None and zs[r] == 0:
            bound = f"rho = R w^2 > 1/8, i.e. R > {0.125 / w[r] ** 2:.6g} (3.17b)"
        else:
            bound = "Q22 < 4 R w^2 + 2 K12 (3.16) with zeta_control + structural < 1"
        raise InputError("R", f"an underdamped design for mode {r + 1}: {bound}",
                         f"R = {R_a[r]:.6g} giving zeta = {zeta[r]:.6g}")
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        root_u = np.sqrt((1 - zeta) * (1 + zeta))  # real for zeta < 1
        wd = np.where(under, wn * root_u, np.nan)
        phase = np.where(under, np.arctan2(zeta, root_u), np.nan)
        inv = 1 / zeta
        q = np.sqrt(np.maximum((1 - inv) * (1 + inv), 0.0))  # sqrt(1 - 1/zeta^2)
        fast = -a * (1 + q)  # -wn (zeta + sqrt(zeta^2 - 1)), without overflow
        slow = np.where(q > 0, -wn2 / (a * (1 + q)), fast)  # product of the roots = wn^2
    poles = np.empty((n, 2), complex)
    poles[:, 0] = np.where(under, -a + 1j * np.nan_to_num(wd), np.where(over, slow, -a))
    poles[:, 1] = np.where(under, -a - 1j * np.nan_to_num(wd), np.where(over, fast, -a))
    good = np.all(np.isfinite(poles) & (poles.real < 0) & (np.abs(poles) >= tiny), axis=1)
    if not np.all(good):
        r = int(np.flatnonzero(~good)[0])
        raise InputError("omega / R / Q11 / Q22",
                         "a mode whose closed-loop poles are representable in double "
                         "precision", f"mode {r + 1}: poles {poles[r]}")
    regime = np.where(under, "underdamped", np.where(critical, "critical", "overdamped"))
    return ModalLQR(omega=w, R=R_a, Q11=q11, Q22=q22, K11=K11, K12=K12, K22=K22,
                    gain_position=K12 / R_a, gain_velocity=K22 / R_a, omega_n=wn,
                    zeta_control=zeta_c, structural_damping=zs, zeta=zeta, omega_d=wd,
                    phase=phase, regime=regime, poles=poles)


def _riccati_residual(w, R, Q11, Q22, K11, K12, K22) -> np.ndarray:
    """Entrywise relative residual of ``A^T K + K A - K b b^T K / R + Q = 0`` (3.10).

    With ``A = [[0, 1], [-w^2, 0]]``, ``b = [0, 1]^T`` the three distinct entries are
    ``Q11 - 2 w^2 K12 - K12^2/R``, ``K11 - w^2 K22 - K12 K22/R`` and
    ``Q22 + 2 K12 - K22^2/R``; each is divided by the sum of its terms' magnitudes, and
    the largest ratio is returned per mode (evaluated in floating point).
    """
    w2 = w**2
    entries = ((Q11, -2 * w2 * K12, -K12**2 / R), (K11, -w2 * K22, -K12 * K22 / R),
               (Q22, 2 * K12, -K22**2 / R))
    out = []
    for terms in entries:
        scale = sum(np.abs(t) for t in terms)
        total = np.abs(sum(terms))
        out.append(np.where(scale > 0, total / np.where(scale > 0, scale, 1.0), 0.0))
    return np.max(out, axis=0)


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
