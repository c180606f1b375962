"""The uncertain plant of the robust problems: one elastic mode (and a rigid mode) whose
frequency lies in a continuous interval, driven by a piecewise-constant input.

For an elastic mode ``q'' = -omega^2 q + b u`` (the modal equation (5.24) of NASA CR-3760
with the input gain ``b``) driven by a piecewise-constant ``u`` with jumps ``c_j`` at the
times ``t_j`` (``u = sum_{t_j <= t} -c_j``: a plan of levels ``u_k`` on ``[t_k, t_{k+1}]``
has ``c_j = u_{j-1} - u_j`` with ``u_{-1} = u_N = 0``), the terminal state in the complex
form ``Z = q(T) + i q'(T) / omega`` is, exactly,

    Z(omega) = exp(-i omega T) W(omega),
    W(omega) = q(0) + i q'(0) / omega + (b / omega^2) S(omega),
    S(omega) = sum_j c_j exp(i omega t_j)

(the response of a step ``u`` switched on at ``t_j`` is ``b u (1 - cos omega (t - t_j)) /
omega^2``).  The residual amplitude is ``A(omega) = |Z| = |W|`` and the modal energy
``E = omega^2 A^2 / 2``; because ``|Z^(j)| = 0`` for ``j <= r`` exactly when
``W^(j) = 0`` for ``j <= r`` (Leibniz), the derivative conditions of the robust
time-optimal designs are conditions on ``W``, whose derivatives in ``omega`` are finite
sums of ``t_j^l c_j exp(i omega t_j)`` (:func:`w_derivatives`).

The two-mass benchmark (``m1 = m2 = 1``, a spring ``k`` between them, ``|u| <= 1`` on mass
1, rest-to-rest move of 1) in modal form: the rigid mode ``y = (x1 + x2) / 2`` with
``y'' = u / 2`` (from 0 to 1, at rest) and the deflection ``q = x1 - x2`` with
``q'' = -2 k q + u`` (``omega = sqrt(2 k)``, ``b = 1``, at rest at both ends);
:func:`two_mass`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from imsc_opt.errors import InputError

__all__ = ["RobustProblem", "two_mass", "single_mode", "Plan", "grid_plan", "arcs_plan",
           "jump_basis", "free_derivatives", "w_values",
           "w_derivatives", "residual", "rigid_terminal", "plan_fuel"]

NORMS = ("amplitude", "energy")


def _positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(name, "a positive number", value) from exc
    if not np.isfinite(v) or v <= 0:
        raise InputError(name, "a positive finite number", value)
    return v


@dataclass(frozen=True)
class RobustProblem:
    """A robust minimum-fuel problem on a grid: one uncertain elastic mode, optionally a
    rigid mode with a prescribed move.

    Minimise ``sum_k |u_k| dt`` over the levels of ``N`` equal steps of ``[0, T]`` subject
    to ``|u_k| <= bound``, the rigid mode (if any) moved by ``move`` and at rest at ``T``,
    and ``residual(omega) <= epsilon`` for every ``omega`` in ``[omega_lo, omega_hi]``.

    Attributes
    ----------
    omega_lo, omega_hi : float
        The frequency interval (rad/s), ``0 < omega_lo <= omega_hi``.
    omega0 : float
        Nominal frequency (inside the interval).
    T : float
        Horizon (s).
    N : int
        Grid steps (inputs piecewise constant on ``T / N``: exact zero-order hold).
    bound : float
        ``M``: the input bound.
    epsilon : float
        Tolerance of the residual, in the stated ``norm``.
    gain : float
        ``b``: the elastic mode's input gain.
    q0, v0 : float
        Elastic initial state (displacement, velocity); the target is rest.
    move : float or None
        Rigid-mode displacement (from rest to rest), or None for no rigid mode.
    rigid_gain : float
        The rigid mode's input gain (``y'' = rigid_gain u``).
    norm : str
        ``"amplitude"``: ``A(omega) / |move|`` (rest-to-rest);  ``"energy"``: the
        elastic energy at ``T`` relative to the initial one, ``A_T^2 / A_0(omega)^2``
        with ``A_0 = |q0 + i v0 / omega|`` (a disturbance).
    gain_error : float
        ``gamma`` in ``[0, 1)``: the actuator gain is uncertain too, anywhere in
        ``gain [1 - gamma, 1 + gamma]`` (disturbance problems only: a rest-to-rest move
        would miss its rigid target by ``gamma``).  At a fixed ``omega`` the amplitude
        ``|z0 + b X|`` is convex in ``b``, so its maximum over the gain interval is at
        one of the two end gains: the robust problem is exactly the one at both
        (:attr:`gains`, :meth:`at_gain`).
    zeta_max : float
        The modal damping ratio is uncertain too, anywhere in ``[0, zeta_max]``
        (``0 <= zeta_max < 1``; :mod:`~imsc_opt.robust.damping`, which also states the
        residual's norm with damping); 0, the default, is the undamped mode and keeps
        every computation the undamped one.  Not combined with ``gain_error``.
    """

    omega_lo: float
    omega_hi: float
    omega0: float
    T: float
    N: int
    bound: float
    epsilon: float
    gain: float = 1.0
    q0: float = 0.0
    v0: float = 0.0
    move: float | None = None
    rigid_gain: float = 0.5
    norm: str = "amplitude"
    gain_error: float = 0.0
    zeta_max: float = 0.0

    def __post_init__(self):
        lo = _positive("omega_lo", self.omega_lo)
        hi = _positive("omega_hi", self.omega_hi)
        if hi < lo:
            raise InputError("omega_hi", f"at least omega_lo = {lo}", hi)
        w0 = _positive("omega0", self.omega0)
        if not lo <= w0 <= hi:
            raise InputError("omega0", f"inside [{lo}, {hi}]", w0)
        _positive("T", self.T)
        if not isinstance(self.N, (int, np.integer)) or self.N < 2:
            raise InputError("N", "an integer of at least 2", self.N)
        _positive("bound", self.bound)
        _positive("epsilon", self.epsilon)
        if float(self.gain) == 0 or not np.isfinite(float(self.gain)):
            raise InputError("gain", "a finite non-zero number", self.gain)
        try:
            ge = float(self.gain_error)
        except (TypeError, ValueError) as exc:
            raise InputError("gain_error", "a number in [0, 1)", self.gain_error) from exc
        if not 0 <= ge < 1:
            raise InputError("gain_error", "a relative gain error in [0, 1)",
                             self.gain_error)
        if ge > 0 and self.move is not None:
            raise InputError("gain_error", "0 for a problem with a rigid move (its "
                             "target would be missed by the gain error)", self.gain_error)
        try:
            zm = float(self.zeta_max)
        except (TypeError, ValueError) as exc:
            raise InputError("zeta_max", "a damping ratio in [0, 1)", self.zeta_max) \
                from exc
        if not 0 <= zm < 1:
            raise InputError("zeta_max", "a damping ratio in [0, 1)", self.zeta_max)
        if zm > 0 and ge > 0:
            raise InputError("zeta_max", "0 with an uncertain gain (gain_error > 0)",
                             self.zeta_max)
        if self.norm not in NORMS:
            raise InputError("norm", f"one of {NORMS}", self.norm)
        if self.norm == "amplitude":
            if self.move is None or float(self.move) == 0:
                raise InputError("move", "a non-zero rigid move for the amplitude norm",
                                 self.move)
        elif float(self.q0) == 0 and float(self.v0) == 0:
            raise InputError("q0, v0", "a non-zero initial elastic state for the energy "
                             "norm", (self.q0, self.v0))

    @property
    def dt(self) -> float:
        """Step length ``T / N``."""
        return float(self.T) / int(self.N)

    @property
    def delta(self) -> float:
        """Half-width of the interval relative to ``omega0`` (the larger side)."""
        return max(self.omega0 - self.omega_lo, self.omega_hi - self.omega0) / self.omega0

    def scale(self, omega) -> np.ndarray:
        """The amplitude ``A(omega)`` may reach: ``epsilon |move|`` or
        ``sqrt(epsilon) A_0(omega)``."""
        omega = np.asarray(omega, dtype=float)
        if self.norm == "amplitude":
            return np.full(omega.shape, self.epsilon * abs(float(self.move)))
        return np.sqrt(self.epsilon) * np.hypot(self.q0, self.v0 / omega)

    @property
    def gains(self) -> tuple:
        """The end gains the residual must be held at (one when the gain is exact)."""
        g, ge = float(self.gain), float(self.gain_error)
        return (g,) if ge == 0 else (g * (1 - ge), g * (1 + ge))

    def at_gain(self, gain: float) -> RobustProblem:
        """The same problem with the exact gain ``gain``."""
        return RobustProblem(**{**self.to_dict(), "gain": float(gain), "gain_error": 0.0})

    def with_band(self, omega_lo: float, omega_hi: float) -> RobustProblem:
        """The same problem on another frequency interval."""
        d = self.to_dict()
        d.update(omega_lo=float(omega_lo), omega_hi=float(omega_hi))
        return RobustProblem(**d)

    def to_dict(self) -> dict:
        return asdict(self)


def _delta(delta) -> float:
    try:
        d = float(delta)
    except (TypeError, ValueError) as exc:
        raise InputError("delta", "a number in [0, 1)", delta) from exc
    if not 0 <= d < 1:
        raise InputError("delta", "a relative frequency error in [0, 1)", delta)
    return d


def two_mass(k: float = 1.0, *, delta: float = 0.0, T: float = 10.0, N: int = 200,
             epsilon: float = 0.01, k_band: tuple[float, float] | None = None,
             bound: float = 1.0, move: float = 1.0) -> RobustProblem:
    """The two-mass-spring benchmark (module docstring) as a robust problem.

    Parameters
    ----------
    k : float
        Nominal spring stiffness (``omega0 = sqrt(2 k)``).
    delta : float
        Relative frequency error: ``omega in omega0 [1 - delta, 1 + delta]``.
    T, N : float, int
        Horizon and grid.
    epsilon : float
        Residual amplitude relative to the move.
    k_band : (float, float), optional
        A stiffness interval instead of ``delta`` (``omega = sqrt(2 k)`` over it).
    bound, move : float
        ``|u| <= bound`` on mass 1; the move of both masses.
    """
    k = _positive("k", k)
    if k_band is not None:
        lo, hi = (_positive("k_band", v) for v in k_band)
        if not lo <= k <= hi:
            raise InputError("k_band", f"an interval containing k = {k}", k_band)
        wl, wh = np.sqrt(2 * lo), np.sqrt(2 * hi)
    else:
        d = _delta(delta)
        wl, wh = np.sqrt(2 * k) * (1 - d), np.sqrt(2 * k) * (1 + d)
    return RobustProblem(omega_lo=float(wl), omega_hi=float(wh), omega0=float(np.sqrt(2 * k)),
                         T=T, N=int(N), bound=bound, epsilon=epsilon, gain=1.0, move=move,
                         rigid_gain=0.5, norm="amplitude")


def single_mode(omega0: float, *, delta: float, T: float, N: int = 200,
                epsilon: float = 0.01, q0: float = 1.0, v0: float = 0.0,
                gain: float = 1.0, bound: float = 1.0,
                gain_error: float = 0.0) -> RobustProblem:
    """One elastic mode brought from a disturbance ``(q0, v0)`` to rest, with at most
    ``epsilon`` of its initial energy left for every ``omega`` in
    ``omega0 [1 - delta, 1 + delta]`` and, with ``gain_error``, every actuator gain in
    ``gain [1 - gain_error, 1 + gain_error]`` (the robust version of the modal problem
    (5.24))."""
    w0 = _positive("omega0", omega0)
    d = _delta(delta)
    return RobustProblem(omega_lo=w0 * (1 - d), omega_hi=w0 * (1 + d), omega0=w0, T=T,
                         N=int(N), bound=bound, epsilon=epsilon, gain=gain, q0=q0, v0=v0,
                         move=None, norm="energy", gain_error=gain_error)


@dataclass(frozen=True)
class Plan:
    """A piecewise-constant input as its jumps: ``u(t) = -sum_{t_j <= t} c_j``.

    Attributes
    ----------
    times : ndarray
        Jump times ``t_j`` (increasing).
    jumps : ndarray
        ``c_j = u(t_j^-) - u(t_j^+)``.
    levels : ndarray or None
        The grid levels ``u_k`` when the plan lives on a grid.
    """

    times: np.ndarray
    jumps: np.ndarray
    levels: np.ndarray | None = None

    def to_dict(self) -> dict:
        return {"times": [float(t) for t in self.times],
                "jumps": [float(c) for c in self.jumps],
                "levels": None if self.levels is None else [float(u) for u in self.levels]}


def grid_plan(levels, T: float) -> Plan:
    """The plan of levels ``u_k`` on ``N`` equal steps of ``[0, T]`` (zero jumps
    dropped)."""
    u = np.asarray(levels, dtype=float)
    N = u.size
    c = np.concatenate([[0.0], u]) - np.concatenate([u, [0.0]])
    t = np.arange(N + 1) * (float(T) / N)
    keep = c != 0
    return Plan(times=t[keep], jumps=c[keep], levels=u.copy())


def arcs_plan(times, levels) -> Plan:
    """The plan of levels ``levels[k]`` on ``[times[k], times[k+1]]`` (any times)."""
    t = np.asarray(times, dtype=float)
    u = np.asarray(levels, dtype=float)
    if t.size != u.size + 1 or np.any(np.diff(t) < 0):
        raise InputError("times", "increasing, one more than the levels", t)
    c = np.concatenate([[0.0], u]) - np.concatenate([u, [0.0]])
    keep = c != 0
    return Plan(times=t[keep], jumps=c[keep])


def jump_basis(problem: RobustProblem, times, omega: float, order: int = 0) -> np.ndarray:
    """``d^j/domega^j [b omega^-2 exp(i omega t)]`` for ``j = 0..order`` at every ``t`` of
    ``times`` (shape ``(order+1, len(times))``): the effect of a unit jump on ``W^(j)``."""
    if order not in (0, 1, 2):
        raise InputError("order", "0, 1 or 2", order)
    t = np.asarray(times, dtype=float)
    w, b = float(omega), problem.gain
    E = np.exp(1j * w * t)
    out = [b * w ** -2 * E]
    if order >= 1:
        out.append(-2 * b * w ** -3 * E + b * w ** -2 * (1j * t) * E)
    if order >= 2:
        out.append(6 * b * w ** -4 * E - 4 * b * w ** -3 * (1j * t) * E
                   + b * w ** -2 * (1j * t) ** 2 * E)
    return np.array(out)


def free_derivatives(problem: RobustProblem, omega: float, order: int = 0) -> np.ndarray:
    """``d^j/domega^j (q0 + i v0 / omega)`` for ``j = 0..order``."""
    w, v0 = float(omega), problem.v0
    return np.array([problem.q0 + 1j * v0 / w, -1j * v0 / w ** 2, 2j * v0 / w ** 3])[:order + 1]


def w_derivatives(problem: RobustProblem, plan: Plan, omega, order: int = 0) -> np.ndarray:
    """``W^(j)(omega)`` for ``j = 0..order`` (module docstring), shape ``(order+1, len)``.

    Closed forms: ``S^(l) = sum_j (i t_j)^l c_j exp(i omega t_j)`` and the Leibniz rule on
    ``b omega^-2 S`` and ``i v0 / omega`` (order at most 2; :func:`jump_basis`)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    out = np.empty((order + 1, w.size), dtype=complex)
    for i, wi in enumerate(w):
        out[:, i] = (free_derivatives(problem, wi, order)
                     + jump_basis(problem, plan.times, wi, order) @ plan.jumps)
    return out


def w_values(problem: RobustProblem, plan: Plan, omega) -> np.ndarray:
    """``W(omega)``: the terminal state ``q(T) + i q'(T)/omega`` up to the phase
    ``exp(-i omega T)``."""
    return w_derivatives(problem, plan, omega, 0)[0]


def residual(problem: RobustProblem, plan: Plan, omega) -> np.ndarray:
    """The residual in the problem's norm: ``A / |move|`` or ``A_T^2 / A_0^2`` (the
    larger of the end gains' when the gain is uncertain), of the undamped mode
    (``zeta = 0``, whatever ``zeta_max``; damped:
    :func:`~imsc_opt.robust.damping.damped_residual`)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if problem.gain_error:
        return np.max([residual(problem.at_gain(g), plan, w) for g in problem.gains], axis=0)
    a = np.abs(w_values(problem, plan, w))
    if problem.norm == "amplitude":
        return a / abs(float(problem.move))
    return a ** 2 / (problem.q0 ** 2 + (problem.v0 / w) ** 2)


def rigid_terminal(problem: RobustProblem, levels) -> tuple[float, float]:
    """Rigid-mode terminal ``(y(T), y'(T))`` of grid levels (exact: ``y'' = g u``)."""
    u = np.asarray(levels, dtype=float)
    dt = problem.dt
    tk = np.arange(u.size) * dt
    g = problem.rigid_gain
    return (float(g * dt * np.sum(u * (problem.T - tk - dt / 2))),
            float(g * dt * np.sum(u)))


def plan_fuel(problem: RobustProblem, levels) -> float:
    """``sum_k |u_k| dt``."""
    return float(np.sum(np.abs(levels)) * problem.dt)
