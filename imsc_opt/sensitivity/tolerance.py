"""Tolerated errors of a modal plan: frequency error and switch-timing jitter.

For an elastic mode's plan applied unchanged (switch times frozen) to a mode whose
frequency is ``w (1 + eps)``, the residual energy fraction ``E(eps) / E0`` (exact
propagation, :func:`~imsc_opt.sensitivity.terminal_offset.residual_energy`) grows from 0
at ``eps = 0``.  The *tolerated frequency error* on each side is the first ``eps`` at
which it reaches ``level`` (1 % by default): found on a grid from 0 outward (step a
sixteenth of the first-order estimate of the root), then by Brent's method on the first
interval whose ends have opposite signs of ``E/E0 - level``; both ends' values are kept
(the bracket is proven by the sign change, computed by exact propagation).  A first
crossing between two grid points that returns below ``level`` before the next one would
be missed; the grid step makes that need a residual oscillating on a scale of a
sixteenth of the root.

Timing jitter: one switch moved by ``dt`` (the rest frozen) changes the terminal state by
the impulse of the level jump ``du`` over ``dt``; the residual energy fraction is
``E/E0 ~ c dt^2`` with ``c = du^2 / (2 E0)`` for small ``dt``, and the ``dt`` leaving
``level`` is root-found on exact propagation of the plan with that switch moved, within
the neighbouring arcs (``inf`` if the move reaches a neighbour first).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from imsc_opt.sensitivity.terminal_offset import (
    Jet,
    energy,
    residual_energy,
    terminal_state,
)

LEVEL = 0.01
#: largest relative error searched (a perturbation of 100 % is no perturbation)
MAX_REL = 0.9
GRID_DIVISIONS = 16


@dataclass(frozen=True)
class Tolerance:
    """The tolerated relative frequency error of one mode's plan, on each side.

    Attributes
    ----------
    mode : int
    level : float
        Residual energy fraction defining the tolerance.
    minus, plus : float
        ``eps < 0`` and ``eps > 0`` at which ``E/E0 = level`` (NaN: not reached within
        :data:`MAX_REL`).
    bracket_minus, bracket_plus : tuple
        ``(eps_in, eps_out, f_in, f_out)``: the bracket and ``E/E0 - level`` at its ends
        (``f_in < 0 < f_out``).
    tolerated : float
        ``min(|minus|, plus)``.
    """

    mode: int
    level: float
    minus: float
    plus: float
    bracket_minus: tuple
    bracket_plus: tuple

    @property
    def tolerated(self) -> float:
        return float(np.nanmin([abs(self.minus), abs(self.plus)]))

    def to_dict(self) -> dict:
        return {**self.__dict__, "tolerated": self.tolerated}


def _first_crossing(f, step: float, direction: float, limit: float):
    """First sign change of ``f`` on ``0, step, 2 step, ...`` (times ``direction``) up to
    ``limit``, refined by Brent's method; NaN and an empty bracket if none."""
    n = int(np.ceil(limit / step))
    grid = direction * np.minimum(step * np.arange(0, n + 1), limit)
    vals = f(grid)
    up = np.flatnonzero(vals > 0)
    if up.size == 0 or up[0] == 0:
        return float("nan"), ()
    k = int(up[0])
    lo, hi = float(grid[k - 1]), float(grid[k])
    root = brentq(lambda e: float(f(np.array([e]))[0]), lo, hi, xtol=1e-14, rtol=1e-12)
    return float(root), (lo, hi, float(vals[k - 1]), float(vals[k]))


def frequency_tolerance(plan, mode: int = 1, level: float = LEVEL) -> Tolerance:
    """Tolerated relative frequency error of an elastic plan (module docstring)."""
    x1, x2 = terminal_state(plan, Jet(plan.omega, plan.omega, 0.0))
    E0 = energy(plan.x0[0], plan.x0[1], plan.omega)
    rate = float(energy(x1.d, x2.d, plan.omega)) / E0     # E/E0 ~ rate eps^2 (1st order)
    est = np.sqrt(level / rate) if rate > 0 else MAX_REL
    step = min(est, MAX_REL) / GRID_DIVISIONS

    def f(eps):
        return residual_energy(plan, eps) - level

    lo, bl = _first_crossing(f, step, -1.0, MAX_REL)
    hi, bh = _first_crossing(f, step, 1.0, MAX_REL)
    return Tolerance(mode=mode, level=level, minus=lo, plus=hi, bracket_minus=bl,
                     bracket_plus=bh)


@dataclass(frozen=True)
class SwitchJitter:
    """The residual of one switch moved by ``dt``.

    Attributes
    ----------
    time : float
        The switch (s).
    jump : float
        The level jump ``du`` at it.
    rate : float
        ``c`` in ``E/E0 ~ c dt^2`` (1/s^2), ``du^2 / (2 E0)``.
    late, early : float
        The delay and the advance (s, > 0) that leave ``level`` (exact propagation;
        ``inf`` where the move reaches a neighbouring switch first).
    """

    time: float
    jump: float
    rate: float
    late: float
    early: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _boundaries(plan):
    """Level changes of the plan: ``(times, level before, level after)``, the control's
    start and end included where a stroke starts at 0 or ends the plan."""
    s, e, u = (np.asarray(v, dtype=float) for v in (plan.starts, plan.ends, plan.levels))
    t = np.concatenate([s, e[-1:]])
    lev = np.concatenate([[0.0], u, [0.0]])
    out = []
    for k, tk in enumerate(t):
        if lev[k] != lev[k + 1]:
            out.append((float(tk), float(lev[k]), float(lev[k + 1])))
    return out


def shifted_residual(plan, switch: float, dt: float) -> float:
    """Exact residual energy fraction of ``plan`` with the level change at ``switch``
    moved by ``dt`` (all other switches frozen), measured at the later of the two ends."""
    s, e, u = (np.array(v, dtype=float) for v in (plan.starts, plan.ends, plan.levels))
    s = np.where(s == switch, s + dt, s)
    e = np.where(e == switch, e + dt, e)
    tf = max(float(plan.final_time), float(e[-1]))
    x1, x2 = terminal_state(plan, None, 1.0, None, tf, s, e, u)
    return float(energy(x1, x2, plan.omega) / energy(plan.x0[0], plan.x0[1], plan.omega))


def jitter_budget(plan, level: float = LEVEL) -> tuple:
    """:class:`SwitchJitter` for every switch of an elastic plan (module docstring)."""
    E0 = float(energy(plan.x0[0], plan.x0[1], plan.omega))
    bs = _boundaries(plan)
    times = [b[0] for b in bs]
    out = []
    for k, (t, before, after) in enumerate(bs):
        du = after - before
        rate = du * du / (2.0 * E0)
        room_late = (times[k + 1] - t) if k + 1 < len(times) else 10.0 * np.pi / plan.omega
        room_early = (t - times[k - 1]) if k > 0 else t
        res = []
        for sign, room in ((1.0, room_late), (-1.0, room_early)):
            hi = min(room, np.pi / plan.omega) * (1 - 1e-12)

            def g(dt, sign=sign, t=t):
                return shifted_residual(plan, t, sign * dt) - level

            if hi <= 0 or g(hi) <= 0:
                res.append(float("inf"))
            else:
                res.append(float(brentq(g, 0.0, hi, xtol=1e-15, rtol=1e-12)))
        out.append(SwitchJitter(time=t, jump=du, rate=rate, late=res[0], early=res[1]))
    return tuple(out)


def offset_validity(plan, offset, tol_first: float = 0.02, tol_second: float = 1e-3,
                    limit: float = 0.02, points: int = 81) -> tuple:
    """Largest ``|eps| <= limit`` up to which the first- and the second-order offset
    predictors stay within ``tol_first`` / ``tol_second`` of exact propagation (relative,
    in the energy norm ``|(w dx1, dx2)|``), on a grid of ``points`` on each side."""
    eps = limit * np.linspace(-1.0, 1.0, 2 * points - 1)
    eps = eps[eps != 0]
    w = plan.omega
    x1, x2 = terminal_state(plan, w * (1.0 + eps))
    ex = np.stack([w * np.asarray(x1), np.asarray(x2)], -1)
    out = []
    for order, tol in ((1, tol_first), (2, tol_second)):
        pr = np.array([offset.predict(e, order) for e in eps])
        pr = np.stack([w * pr[:, 0], pr[:, 1]], -1)
        err = np.linalg.norm(pr - ex, axis=1) / np.linalg.norm(ex, axis=1)
        bad = np.abs(eps[err > tol])
        first_bad = bad.min() if bad.size else np.inf
        good = np.abs(eps)[np.abs(eps) < first_bad]
        out.append(float(good.max()) if good.size else 0.0)
    return tuple(out)
