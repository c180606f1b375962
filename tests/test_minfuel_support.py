"""Independent references for the minimum-fuel tests (no import of imsc_opt.minfuel).

* :func:`lp_fuel`: the fixed-final-time problem as a linear program over zero-order-hold
  controls on ``K`` equal steps (scipy ``linprog`` with HiGHS).  The terminal condition
  uses the exact ZOH moments ``int_cell Phi(T - t) b dt``, so the only approximation is the
  restriction to piecewise-constant controls: the LP fuel is an upper bound on the
  continuous optimum and converges to it as the step ``h -> 0``.  The continuous optimum
  is bang-off-bang with ``n_s`` switches; rounding each switch to the grid and repairing
  the terminal state costs ``O(h)`` per switch, so ``0 <= F_LP - F <= c Nhat h (n_s + 1)``;
  measured, the gap is even smaller (``O(h^2)``, the cells that straddle a switch take an
  intermediate level), so ``c = 1`` is a safe tolerance.
* :func:`dual_value`: Lagrangian dual of the fixed-final-time problem for a given
  terminal multiplier ``mu``: ``g(mu) = mu^T Phi(T) x0 - Nhat int_0^T (|p2(t)| - 1)_+ dt``
  with ``p2(t) = mu^T Phi(T - t) b``.  Weak duality: ``g(mu) <= F*`` for every ``mu``; so a
  plan whose fuel equals ``g`` of its own costate is certified optimal.  The integral is
  done by adaptive quadrature (scipy ``quad``) between the roots of ``|p2| = 1``, found
  from ``mu`` alone (grid and ``brentq``), not from the plan's switch times.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq, linprog


def zoh_moments(w: float, T: float, K: int):
    """Rows ``int_{t_k}^{t_k+1} Phi(T - t) b dt`` (position, velocity) for K equal cells."""
    t = np.linspace(0.0, T, K + 1)
    if w > 0:
        g1 = (np.cos(w * (T - t[1:])) - np.cos(w * (T - t[:-1]))) / w**2
        g2 = (np.sin(w * (T - t[:-1])) - np.sin(w * (T - t[1:]))) / w
    else:
        g1 = ((T - t[:-1]) ** 2 - (T - t[1:]) ** 2) / 2.0
        g2 = np.diff(t)
    return g1, g2


def free_response(w: float, x0, T: float) -> np.ndarray:
    x1, x2 = x0
    if w > 0:
        c, s = np.cos(w * T), np.sin(w * T)
        return np.array([x1 * c + x2 * s / w, -w * x1 * s + x2 * c])
    return np.array([x1 + x2 * T, x2])


def arcs_final_state(w: float, x0, arcs, T: float) -> np.ndarray:
    """State at ``T`` under a piecewise-constant control ``[(start, end, level), ...]``,
    by the exact moments ``x(T) = Phi(T) x0 + sum level int_a^b Phi(T - t) b dt``."""
    x = free_response(w, x0, T)
    for a, b, lv in arcs:
        if w > 0:
            g1 = (np.cos(w * (T - b)) - np.cos(w * (T - a))) / w**2
            g2 = (np.sin(w * (T - a)) - np.sin(w * (T - b))) / w
        else:
            g1, g2 = ((T - a) ** 2 - (T - b) ** 2) / 2.0, b - a
        x = x + lv * np.array([g1, g2])
    return x


def arcs_fuel(arcs) -> float:
    """``int |u| dt`` of a piecewise-constant control."""
    return float(sum(abs(lv) * (b - a) for a, b, lv in arcs))


def lp_fuel(w: float, x0, bound: float, T: float, K: int) -> float:
    """Minimum fuel over ZOH controls on K steps (NaN if infeasible)."""
    g1, g2 = zoh_moments(w, T, K)
    # variables v = u / bound in [0, 1]; each row scaled to unit reach (sum_j |A_ij| = 1),
    # so HiGHS's absolute feasibility tolerance is relative to the control authority
    Aeq = np.vstack([g1, g2]) * bound
    reach = np.abs(Aeq).sum(axis=1)
    Aeq = Aeq / reach[:, None]
    A = np.hstack([Aeq, -Aeq])
    b = -free_response(w, x0, T) / reach
    h = T / K
    res = linprog(np.full(2 * K, h), A_eq=A, b_eq=b, bounds=[(0.0, 1.0)] * (2 * K),
                  method="highs", options={"primal_feasibility_tolerance": 1e-10,
                                           "dual_feasibility_tolerance": 1e-10})
    return float(res.fun) * bound if res.status == 0 else float("nan")


def multiplier_from_costate(w: float, T: float, costate: dict) -> np.ndarray:
    """``mu`` with ``mu^T Phi(T - t) b`` equal to the plan's ``p2(t)``."""
    if w > 0:
        P, th = costate["P"], costate["theta"]
        # p2 = P sin(w t + th) = mu1 sin(w (T - t)) / w + mu2 cos(w (T - t))
        phi = w * T + th
        return np.array([-P * w * np.cos(phi), P * np.sin(phi)])
    e1, e2 = costate["eta1"], costate["eta2"]
    # p2 = e2 - e1 t = mu1 (T - t) + mu2
    return np.array([e1, e2 - e1 * T])


def dual_value(w: float, x0, bound: float, T: float, mu) -> float:
    mu = np.asarray(mu, dtype=float)
    if w > 0:
        def p2(t):
            return mu[0] * np.sin(w * (T - t)) / w + mu[1] * np.cos(w * (T - t))
        n = max(64, int(64 * w * T / np.pi))
    else:
        def p2(t):
            return mu[0] * (T - t) + mu[1]
        n = 64

    def f(t):
        return abs(p2(t)) - 1.0

    # the kinks of the integrand, |p2| = 1, located from mu alone (grid + brentq)
    grid = np.linspace(0.0, T, n + 1)
    vals = np.array([f(t) for t in grid])
    edges = [0.0]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if fa * fb < 0:
            edges.append(brentq(f, a, b, xtol=1e-15, rtol=1e-15))
        edges.append(b)
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        if b > a:
            total += quad(lambda t: max(f(t), 0.0), a, b, epsabs=1e-15, epsrel=1e-13)[0]
    return float(mu @ free_response(w, x0, T) - bound * total)
