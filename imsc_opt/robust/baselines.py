"""The literature's robust designs, as baselines of the certified robust plan.

* **Input shapers** for an undamped mode, from their defining equations: impulses
  ``A_i`` at ``t_i`` (``sum A_i = 1``, ``A_i >= 0``) whose residual vibration relative to
  one unit impulse is ``V(omega) = |sum_i A_i exp(i omega t_i)|`` (the exact free response
  of ``q'' = -omega^2 q`` to the impulses is ``sum A_i sin(omega (t - t_i)) / omega``).

  - ZV (N. C. Singer and W. P. Seering, "Preshaping command inputs to reduce system
    vibration", ASME J. Dyn. Sys. Meas. Control 112, 1990): ``V(omega0) = 0``, shortest:
    ``[1/2, 1/2]`` at ``[0, pi/omega0]``.
  - ZVD (ibid.): also ``V'(omega0) = 0``: ``[1/4, 1/2, 1/4]`` at ``[0, pi, 2 pi]/omega0``.
  - EI (W. E. Singhose, W. P. Seering, N. C. Singer, "Residual vibration reduction using
    vector diagrams to generate shaped inputs", ASME J. Mech. Des. 116, 1994):
    ``V(omega0) = V_tol``, ``V'(omega0) = 0``, zero at two flanking frequencies:
    ``[(1+V)/4, (1-V)/2, (1+V)/4]`` at ``[0, pi, 2 pi]/omega0``.
  - 2-hump EI (W. Singhose, S. Derezinski, N. Singer, "Extra-insensitive input shapers for
    controlling flexible spacecraft", J. Guid. Control Dyn. 19(2), 1996): two humps of
    height ``V_tol`` around ``omega0`` with ``V(omega0) = 0``: ``A1 = A4 = (3 X^2 + 2 X +
    3 V^2) / (16 X)``, ``A2 = A3 = 1/2 - A1``, ``X = (V^2 (sqrt(1 - V^2) + 1))^(1/3)``, at
    ``[0, 1, 2, 3] pi/omega0``.

  The tests check each against its defining equations (not against these formulas).
* **Robust time-optimal** designs (Q. Liu and B. Wie, "Robust time-optimal control of
  uncertain flexible spacecraft", J. Guid. Control Dyn. 15(3), 1992; T. Singh and S. R.
  Vadali, "Robust time-optimal control: frequency domain approach", J. Guid. Control
  Dyn. 17(2), 1994): the shortest bang-bang rest-to-rest move with
  ``d^j Z(T) / d omega^j = 0`` for ``j <= order`` at ``omega0``
  (:func:`robust_time_optimal`).
* Every design's **verified band** (:func:`verified_band`): the interval around
  ``omega0`` where the residual stays within a tolerance, its ends bracketed by exact
  evaluation of the closed-form terminal state and its inside proven by
  :func:`~imsc_opt.robust.proof.prove_robustness`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.modes import (
    Plan,
    RobustProblem,
    arcs_plan,
    free_derivatives,
    jump_basis,
    residual,
    two_mass,
    w_derivatives,
)
from imsc_opt.robust.proof import prove_robustness

__all__ = ["SHAPERS", "Shaper", "shaper", "shaper_residual", "Band", "insensitivity",
           "convolve", "VerifiedBand", "verified_band", "nominal_min_fuel", "shaped_plan",
           "ShapedPlan",
           "DerivativeDesign", "robust_time_optimal"]

SHAPERS = ("zv", "zvd", "ei", "ei2")
#: Relative distance (``omega / omega0``) from a bracketed band end to the proven part.
SHRINK = 1e-9


@dataclass(frozen=True)
class Shaper:
    """Impulses ``amplitudes`` at ``times`` (s) for the frequency ``omega0``."""

    kind: str
    omega0: float
    amplitudes: tuple
    times: tuple
    V: float

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def to_dict(self) -> dict:
        return {"kind": self.kind, "omega0": self.omega0, "amplitudes": list(self.amplitudes),
                "times": list(self.times), "V": self.V, "duration": self.duration}


def shaper(kind: str, omega0: float, V: float = 0.05) -> Shaper:
    """The shaper ``kind`` (``zv``, ``zvd``, ``ei``, ``ei2``; module docstring) for an
    undamped mode of frequency ``omega0`` and, for EI shapers, the tolerance ``V``."""
    if kind not in SHAPERS:
        raise InputError("shaper", f"one of {SHAPERS}", kind)
    w0 = float(omega0)
    if not np.isfinite(w0) or w0 <= 0:
        raise InputError("omega0", "a positive frequency", omega0)
    if not 0 < float(V) < 1:
        raise InputError("V", "a tolerance in (0, 1)", V)
    half = np.pi / w0
    if kind == "zv":
        A = [0.5, 0.5]
    elif kind == "zvd":
        A = [0.25, 0.5, 0.25]
    elif kind == "ei":
        A = [(1 + V) / 4, (1 - V) / 2, (1 + V) / 4]
    else:
        X = (V * V * (np.sqrt(1 - V * V) + 1)) ** (1 / 3)
        a1 = (3 * X * X + 2 * X + 3 * V * V) / (16 * X)
        A = [a1, 0.5 - a1, 0.5 - a1, a1]
    return Shaper(kind=kind, omega0=w0, amplitudes=tuple(float(a) for a in A),
                  times=tuple(float(i * half) for i in range(len(A))), V=float(V))


def shaper_residual(s: Shaper, omega) -> np.ndarray:
    """``V(omega) = |sum A_i exp(i omega t_i)|``: the shaped impulse's residual amplitude
    relative to the unshaped one (module docstring)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    return np.abs(np.exp(1j * np.outer(w, s.times)) @ np.asarray(s.amplitudes))


@dataclass(frozen=True)
class Band:
    """``[lo, hi]`` (``omega / omega0``) with the residual within ``tol``; each end
    bracketed: ``inside`` within tolerance, ``outside`` not (``None``: the search range's
    end was reached)."""

    lo: float
    hi: float
    width: float
    tol: float
    lo_outside: float | None
    hi_outside: float | None

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _edges(f, tol: float, r0: float, r_min: float, r_max: float, step: float,
           slack: float) -> Band:
    """The band of ``f(r) <= tol (1 + slack)`` containing ``r0``: scan outward by
    ``step``, then bisect each crossing to 1e-13."""
    lim = tol * (1 + slack)
    if not f(r0) <= lim:
        raise CertificationError(f"residual {f(r0):.3g} above the tolerance {tol:g} at the "
                                 "nominal frequency: no band")

    def side(direction, end):
        a = r0
        while True:
            b = a + direction * step
            if (direction > 0 and b >= end) or (direction < 0 and b <= end):
                return (end, None) if f(end) <= lim else _bisect(a, end)
            if not f(b) <= lim:
                return _bisect(a, b)
            a = b

    def _bisect(a, b):                   # f(a) within, f(b) not
        while abs(b - a) > 1e-13 * max(1.0, abs(a)):
            m = 0.5 * (a + b)
            if f(m) <= lim:
                a = m
            else:
                b = m
        return a, b

    lo, lo_out = side(-1, r_min)
    hi, hi_out = side(+1, r_max)
    return Band(lo=float(lo), hi=float(hi), width=float(hi - lo), tol=float(tol),
                lo_outside=lo_out, hi_outside=hi_out)


def insensitivity(s: Shaper, tol: float = 0.05, slack: float = 1e-9) -> Band:
    """The shaper's insensitivity band: ``V(r omega0) <= tol`` over ``r = omega/omega0``
    (the width is the literature's "insensitivity").  ``slack`` (relative) admits the EI
    shapers' humps, which touch ``V_tol`` exactly by construction."""
    def f(r):
        return float(shaper_residual(s, r * s.omega0)[0])
    return _edges(f, tol, 1.0, 1e-3, 3.0, 1e-3, slack)


def convolve(plan: Plan, s: Shaper) -> Plan:
    """The plan convolved with the shaper's impulses (jumps scaled and delayed)."""
    times = np.concatenate([plan.times + t for t in s.times])
    jumps = np.concatenate([plan.jumps * a for a in s.amplitudes])
    order = np.argsort(times, kind="stable")
    return Plan(times=times[order], jumps=jumps[order])


@dataclass(frozen=True)
class VerifiedBand:
    """A plan's band (``omega / omega0``) with its residual proven within ``tol``.

    Attributes
    ----------
    band : Band
        Bracketed ends (inside within tolerance, outside not, by exact evaluation).
    proven : bool
        :func:`~imsc_opt.robust.proof.prove_robustness` on ``[lo + s, hi - s]``,
        ``s = SHRINK``: at the bracketed ends the residual equals the tolerance to
        rounding, where no proof can close.
    k_lo, k_hi : float
        The same band in the two-mass stiffness ``k = omega^2 / 2``.
    """

    band: Band
    proven: bool
    k_lo: float
    k_hi: float
    reason: str

    def to_dict(self) -> dict:
        return {"band": self.band.to_dict(), "proven": self.proven, "k_lo": self.k_lo,
                "k_hi": self.k_hi, "reason": self.reason}


def verified_band(problem: RobustProblem, plan: Plan, tol: float | None = None,
                  r_max: float = 3.0) -> VerifiedBand:
    """The band around ``omega0`` where ``residual <= tol`` (default the problem's
    ``epsilon``), bracketed and proven (class docstring); for an undamped problem only
    (``zeta_max = 0``: a band in ``omega`` alone)."""
    if problem.zeta_max:
        raise InputError("problem", "an undamped problem (zeta_max = 0) for a verified "
                         "band in omega", problem.zeta_max)
    tol = float(problem.epsilon if tol is None else tol)
    w0 = problem.omega0

    def f(r):
        return float(residual(problem, plan, r * w0)[0])

    step = min(1e-3, 2 * np.pi / (50 * w0 * max(float(plan.times[-1]), 1e-9)))
    band = _edges(f, tol, 1.0, 1e-3, r_max, step, 0.0)
    p = RobustProblem(**{**problem.to_dict(), "epsilon": tol,
                         "omega_lo": (band.lo + SHRINK) * w0,
                         "omega_hi": (band.hi - SHRINK) * w0})
    proof = prove_robustness(p, plan)
    return VerifiedBand(band=band, proven=proof.proven, k_lo=float((band.lo * w0) ** 2 / 2),
                        k_hi=float((band.hi * w0) ** 2 / 2), reason=proof.reason)


def _equality_rows(problem: RobustProblem, order: int):
    """``Aeq u = beq``: the rigid move, and ``W^(j)(omega0) = 0`` for ``j <= order``
    (real and imaginary parts) on the problem's grid."""
    N, dt = problem.N, problem.dt
    t = np.arange(N + 1) * dt
    D = jump_basis(problem, t, problem.omega0, order)          # effect of a unit jump
    R = D[:, 1:] - D[:, :-1]                                   # level u_k: jumps -1, +1
    z = free_derivatives(problem, problem.omega0, order)
    rows = [np.vstack([R.real, R.imag])]
    rhs = [-np.concatenate([z.real, z.imag])]
    if problem.move is not None:
        tk = t[:-1]
        g = problem.rigid_gain
        rows.append(np.vstack([g * dt * (problem.T - tk - dt / 2), g * dt * np.ones(N)]))
        rhs.append(np.array([float(problem.move), 0.0]))
    return np.vstack(rows), np.concatenate(rhs)


def _lp(problem: RobustProblem, order: int, objective: str):
    from scipy.optimize import linprog

    N, M = problem.N, float(problem.bound)
    Aeq, beq = _equality_rows(problem, order)
    c = np.full(2 * N, problem.dt) if objective == "fuel" else np.zeros(2 * N)
    res = linprog(c, A_eq=np.hstack([Aeq, -Aeq]), b_eq=beq, bounds=[(0.0, M)] * (2 * N),
                  method="highs")
    if res.status != 0:
        return None
    return res.x[:N] - res.x[N:], float(res.fun)


def nominal_min_fuel(problem: RobustProblem) -> tuple[np.ndarray, float]:
    """The nominal minimum-fuel plan on the problem's grid (elastic mode at rest at
    ``omega0`` exactly, the rigid move; HiGHS): ``(levels, fuel)`` (an intermediate
    of :func:`shaped_plan`, whose result is checked by its verified band)."""
    sol = _lp(problem, 0, "fuel")
    if sol is None:
        raise CertificationError(f"nominal minimum fuel infeasible over T = {problem.T:g}")
    return sol


@dataclass(frozen=True)
class ShapedPlan:
    """A nominal plan convolved with a shaper (:func:`shaped_plan`).

    Attributes
    ----------
    plan : Plan
        The shaped input (jumps at the nominal plan's grid times plus the impulse times).
    fuel : float
        ``int |u| dt`` of the shaped input (between its jumps, exactly).
    shaper : Shaper
    nominal_fuel : float
        The nominal minimum-fuel plan's fuel over ``T - duration``.
    """

    plan: Plan
    fuel: float
    shaper: Shaper
    nominal_fuel: float

    def to_dict(self) -> dict:
        return {"plan": self.plan.to_dict(), "fuel": self.fuel,
                "shaper": self.shaper.to_dict(), "nominal_fuel": self.nominal_fuel}


def shaped_plan(problem: RobustProblem, kind: str, V: float = 0.05) -> ShapedPlan:
    """The nominal minimum-fuel plan over ``T - duration`` (:func:`nominal_min_fuel` on
    the problem's number of steps) convolved with the shaper, so that the shaped plan
    ends by ``T``."""
    s = shaper(kind, problem.omega0, V)
    Tn = problem.T - s.duration
    if Tn <= 0:
        raise InputError("T", f"longer than the {kind} shaper ({s.duration:.4g} s)",
                         problem.T)
    short = RobustProblem(**{**problem.to_dict(), "T": Tn})
    u, nominal = nominal_min_fuel(short)
    base = arcs_plan(np.arange(short.N + 1) * short.dt, u)
    sp = convolve(base, s)
    level = -np.cumsum(sp.jumps)               # the level after each jump
    fuel = float(np.sum(np.abs(level[:-1]) * np.diff(sp.times)))
    return ShapedPlan(plan=sp, fuel=fuel, shaper=s, nominal_fuel=float(nominal))


@dataclass(frozen=True)
class DerivativeDesign:
    """A robust time-optimal bang-bang design (module docstring).

    Attributes
    ----------
    order : int
        Derivatives of the terminal state set to zero (0: time-optimal).
    tf : float
        Final time.
    switches : tuple
        Switch times (the levels alternate ``+M, -M, ...``).
    equations : float
        Largest residual of the design's equations at the solution (exact closed forms).
    band : VerifiedBand
        Its band at the tolerance asked.
    grid_tf : float
        The bisection's shortest feasible horizon on the starting grid (the Newton start).
    plan : Plan or None
        The bang-bang input itself (jumps at ``0``, the switches and ``tf``).
    """

    order: int
    tf: float
    switches: tuple
    equations: float
    band: VerifiedBand
    grid_tf: float
    plan: Plan | None = None

    def to_dict(self) -> dict:
        return {"order": self.order, "tf": self.tf, "switches": list(self.switches),
                "equations": self.equations, "band": self.band.to_dict(),
                "grid_tf": self.grid_tf,
                "plan": None if self.plan is None else self.plan.to_dict()}


def _switch_guess(u: np.ndarray, dt: float):
    """Switch times of a grid bang-bang solution: a step at an intermediate level splits
    between its neighbours' levels in proportion."""
    s = np.sign(np.where(np.abs(u) < 1e-9, 0.0, u))
    out, k, N = [], 0, u.size
    first = s[np.flatnonzero(s)[0]]
    cur = first
    while k < N:
        if s[k] == -cur and abs(u[k]) >= 1 - 1e-6:
            # switch inside or at the start of this run: look back at a partial step
            j = k - 1
            frac = (u[j] + cur) / (2 * cur) if 0 <= j and abs(u[j]) < 1 - 1e-6 else 1.0
            out.append((j + frac) * dt if j >= 0 else k * dt)
            cur = -cur
        k += 1
    return float(first), out


def robust_time_optimal(k: float = 1.0, order: int = 1, *, tol: float = 0.05,
                        N: int = 400, move: float = 1.0) -> DerivativeDesign:
    """The robust time-optimal rest-to-rest move of the two-mass benchmark.

    The shortest horizon on an ``N``-step grid at which the LP ``|u| <= 1``, rigid move,
    ``W^(j)(omega0) = 0`` (``j <= order``) is feasible is found by bisection; its
    bang-bang structure starts a Newton solve (Levenberg-Marquardt on the closed-form
    equations) of the switch times and ``tf`` in continuous time.  The verified band is
    the one of ``A(omega) <= tol`` (relative to the move).
    """
    from scipy.optimize import least_squares

    if order not in (0, 1, 2):
        raise InputError("order", "0, 1 or 2", order)
    base = two_mass(k, T=10.0, N=int(N), epsilon=tol, move=move)

    def feasible(T):
        return _lp(RobustProblem(**{**base.to_dict(), "T": float(T)}), order, "none")

    lo, hi = 1.0, 4.0
    while feasible(hi) is None:
        lo, hi = hi, 2 * hi
        if hi > 1e3:
            raise CertificationError("robust time-optimal: no feasible horizon found")
    while hi - lo > 1e-6 * hi:
        m = 0.5 * (lo + hi)
        if feasible(m) is None:
            lo = m
        else:
            hi = m
    u, _ = feasible(hi)
    first, sw = _switch_guess(u, hi / N)
    p0 = RobustProblem(**{**base.to_dict(), "T": hi})

    def eqs(z):
        times = np.concatenate([[0.0], np.sort(z[:-1]), [z[-1]]])
        levels = first * (-1.0) ** np.arange(times.size - 1)
        plan = arcs_plan(times, levels)
        W = w_derivatives(p0, plan, p0.omega0, order)[:, 0]
        y = 0.5 * np.sum(levels * (z[-1] - times[:-1]) ** 2 / 2
                         - levels * (z[-1] - times[1:]) ** 2 / 2)
        v = 0.5 * np.sum(levels * np.diff(times))
        return np.concatenate([W.real, W.imag, [y - move, v]])

    sol = least_squares(eqs, np.array(sw + [hi]), xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        method="lm")
    z = sol.x
    times = np.concatenate([[0.0], np.sort(z[:-1]), [z[-1]]])
    err = float(np.abs(eqs(z)).max())
    if not err <= 1e-10 or np.any(np.diff(times) <= 0):
        raise CertificationError(f"robust time-optimal (order {order}): the switch-time "
                                 f"equations did not converge (residual {err:.2e})")
    levels = first * (-1.0) ** np.arange(times.size - 1)
    plan = arcs_plan(times, levels)
    prob = RobustProblem(**{**base.to_dict(), "T": float(z[-1])})
    band = verified_band(prob, plan, tol)
    return DerivativeDesign(order=order, tf=float(z[-1]), switches=tuple(times[1:-1]),
                            equations=err, band=band, grid_tf=float(hi), plan=plan)
