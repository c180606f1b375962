"""Minimum-fuel control of a rigid-body mode (double integrator), report Ch. V.2, App. B, C.

Problem (5.36-5.40): ``xi'' = N``, ``|N| <= Nhat``, state ``x = [x1, x2] = [xi, xi']``,
drive ``x(0)`` to rest minimising ``int |N| dt``.  Pontryagin: ``N = -Nhat dez(p2)`` with
``p2 = eta2 - eta1 t`` (5.43-5.45), so an extremal control is a non-repeating sub-sequence
of ``{+-Nhat, 0, -+Nhat}`` (5.46).  Everything below was re-derived (the derivation is in
``reports/minfuel_errata.md``); with ``N = Nhat``:

* switch curve (5.53) ``gamma: x1 = -x2 |x2| / (2N)``; ``gamma+`` (``x2 <= 0``) and
  ``gamma-`` (``x2 >= 0``) are the last arcs into the origin under ``+N`` and ``-N``;
* regions (5.54): R1 ``x2 >= 0, x1 > -x2^2/(2N)``; R2 ``x2 > 0, x1 <= -x2^2/(2N)``;
  R3 ``x2 <= 0, x1 < x2^2/(2N)``; R4 ``x2 < 0, x1 >= x2^2/(2N)``.  The origin is in none.
  ``R1 u R4`` is everything right of ``gamma`` plus ``gamma+``; ``R2 u R3`` is its mirror
  image ``x -> -x``, which is solved by symmetry (``N -> -N``);
* lower bound: ``int |N| dt >= |x2(T) - x2(0)| = |x2(0)|`` for every admissible control;
* minimum time (C1.5, C1.6), on the ``R1 u R4`` side:
  ``T_min = x2/N + sqrt(2 x2^2/N^2 + 4 x1/N)`` (bang-bang ``{-N, +N}``);
* fixed final time ``T >= T_min``, sequence ``{-N, 0, +N}`` with switch times (5.56,
  C2.14, C2.15) ``t_z, t_w = (T + x2/N -+ sqrt(D)) / 2``,
  ``D = (T - x2/N)^2 - 2 x2^2/N^2 - 4 x1/N = (T - T_min)(T + T_min - 2 x2/N)``,
  and fuel (5.63) ``N (t_z + T - t_w) = N (T - sqrt(D))``.  ``D >= 0`` is the reachable
  zone (5.60, C4.1); ``T >= T_min`` is (5.61, 5.62, C4.2, C4.3);
* in R4 the sequence ``{0, +N}`` reaches rest at (5.57)
  ``T4 = (x1 + x2^2/(2N)) / |x2|`` with the lower-bound fuel ``|x2|``; for ``T >= T4`` this
  plan (coast, then brake on ``gamma+``) is optimal and arrives before ``T`` (the report's
  exception, p. 106); the minimum is not unique there (App. B.2): any non-negative control
  with ``x(T) = 0`` costs ``|x2|``.  For ``T_min <= T < T4`` the ``{-N, 0, +N}`` formula
  holds (its ``t_z`` reaches 0 at ``T = T4``);
* free final time: R2/R4 have the minimum ``|x2(0)|`` (the ``{0, -+N}`` plan, fastest
  among the minimisers at ``T4``); R1/R3 have **no minimum** (App. B.1): the fuel of the
  fixed-``T`` optimum, ``|x2(0)| + 2 eps`` with coasting speed ``eps``, tends to the
  infimum ``|x2(0)|`` only as ``T -> inf`` (B1.7).

Since the fixed-final-time problem is convex (linear dynamics, convex cost and constraint
set), a control satisfying Pontryagin's conditions with a normal multiplier is optimal;
the formulas above are such extremals.  The bounded-final-time problem ``t_f <= T``
(Ch. V.2) has the same answer as the fixed one, because a plan may arrive early and rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.minfuel.plan import (
    Plan,
    check_bound,
    check_horizon,
    check_state,
    make_plan,
    no_minimum_plan,
    resolve_strokes,
)

#: region codes returned by :func:`rigid_region`
REGION_NAMES = ("origin", "R1", "R2", "R3", "R4")

#: relative slack under which a horizon counts as the minimum time itself
TIME_TOL = 1e-12


def _arrays(x1, x2, bound):
    x1 = np.asarray(x1, dtype=float)
    x2 = np.asarray(x2, dtype=float)
    if not (np.all(np.isfinite(x1)) and np.all(np.isfinite(x2))):
        raise InputError("x0", "finite initial states (no NaN or infinity)")
    N = np.asarray(bound, dtype=float)
    if not (np.all(np.isfinite(N)) and np.all(N > 0)):
        raise InputError("bound", "positive finite control bounds", bound)
    return np.broadcast_arrays(x1, x2, N)


def switch_curve(x2, bound):
    """``x1`` on the switch curve ``gamma`` (5.53): ``-x2 |x2| / (2 Nhat)``."""
    x2 = np.asarray(x2, dtype=float)
    return -x2 * np.abs(x2) / (2.0 * np.asarray(bound, dtype=float))


def _side(x1, x2, N):
    """``sigma = +1`` on the R1 u R4 side (right of gamma, with gamma+), ``-1`` on R2 u R3,
    and the state mapped to the R1 u R4 side, ``(a, v) = sigma (x1, x2)``."""
    s = x1 + x2 * np.abs(x2) / (2.0 * N)
    sigma = np.where((s > 0) | ((s == 0) & (x2 < 0)), 1.0, -1.0)
    return sigma, sigma * x1, sigma * x2


def rigid_region(x1, x2, bound) -> np.ndarray:
    """Region code of each state (5.54): 0 origin, 1..4 for R1..R4 (see module docs)."""
    x1, x2, N = _arrays(x1, x2, bound)
    sigma, a, v = _side(x1, x2, N)
    right = np.where(v < 0, 4, 1)
    left = np.where(v < 0, 2, 3)
    reg = np.where(sigma > 0, right, left)
    return np.where((x1 == 0) & (x2 == 0), 0, reg).astype(int)


def _tmin(a, v, N):
    """Minimum time on the R1 u R4 side (C1.5): ``v/N + sqrt(2 v^2/N^2 + 4 a/N)``."""
    q = v / N
    S = np.sqrt(np.maximum(2.0 * q * q + 4.0 * a / N, 0.0))
    # for v < 0 the side's x1 >= v^2/(2N) gives S >= 2|q|; keep that under underflow
    return q + np.where(v < 0, np.maximum(S, -2.0 * q), S)


def rigid_minimum_time(x1, x2, bound) -> np.ndarray:
    """Minimum time to rest (C1.5, C1.6), the smallest admissible final time (5.61, 5.62).

    Bang-bang ``{-N, +N}`` right of ``gamma`` (R1 u R4), ``{+N, -N}`` left of it; on
    ``gamma`` itself a single arc, ``|x2|/N``.  0 at the origin.
    """
    x1, x2, N = _arrays(x1, x2, bound)
    _, a, v = _side(x1, x2, N)
    return np.where((x1 == 0) & (x2 == 0), 0.0, _tmin(a, v, N))


def rigid_free_time(x1, x2, bound) -> np.ndarray:
    """Final time (5.57) of the free-final-time minimiser ``{0, -+N}`` in R2/R4,
    ``(|x1| + x2^2/(2N)) / |x2|``; ``inf`` in R1/R3 (no minimum), 0 at the origin."""
    x1, x2, N = _arrays(x1, x2, bound)
    _, a, v = _side(x1, x2, N)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t4 = np.where(v < 0, (a + v * v / (2.0 * N)) / np.abs(v), np.inf)
    return np.where((x1 == 0) & (x2 == 0), 0.0, t4)


def reachable_boundary(x2, horizon, bound):
    """Largest ``x1`` (on the R1 u R4 side) from which rest is reachable by ``horizon``
    (C4.1, 5.60): ``x1 <= -(x2^2 + 2 T N x2 - T^2 N^2) / (4 N)``; the zone is symmetric
    about the origin."""
    x2 = np.asarray(x2, dtype=float)
    T = np.asarray(horizon, dtype=float)
    N = np.asarray(bound, dtype=float)
    return -(x2 * x2 + 2.0 * T * N * x2 - (T * N) ** 2) / (4.0 * N)


def approach_horizon(x0, bound, eps: float) -> float:
    """Final time (B1.7) of the App. B.1 path from R1/R3: brake to the coasting speed
    ``eps`` towards the origin, coast, brake.  Its fuel is ``|x2(0)| + 2 eps``; the
    time grows without bound as ``eps -> 0`` (no minimum).  It is the fixed-final-time
    optimum for this horizon."""
    x = check_state("x0", x0)
    N = check_bound(bound)
    eps = check_bound(eps, "eps")
    sigma, a, v = _side(x[0], x[1], N)
    if not (v >= 0 and x.any()):
        raise InputError("x0", "a state in R1 or R3 (no free-final-time minimum)", list(x))
    return float(v / N + eps / N + (a + v * v / (2.0 * N)) / eps)


@dataclass(frozen=True)
class RigidSolution:
    """Vectorised minimum-fuel solutions of rigid-body modes (arrays of equal shape).

    Every plan has at most three arcs, durations ``durations[..., k]`` and levels
    ``levels[..., k]``, k = 0, 1, 2 (some of zero length).

    Attributes
    ----------
    x1, x2, bound, horizon : ndarray
        Initial states, bounds ``Nhat`` and horizons (``inf``: free final time).
    region : ndarray of int
        0 origin, 1..4 for R1..R4 (5.54).
    exists : ndarray of bool
        False for free final time from R1/R3 (App. B.1).
    minimum_time : ndarray
        (C1.5, C1.6).
    free_time : ndarray
        (5.57) in R2/R4, ``inf`` in R1/R3.
    fuel : ndarray
        Minimum fuel (NaN where none exists).
    infimum_fuel : ndarray
        ``|x2(0)|``, the lower bound of the fuel, attained in R2/R4 for ``T >= T4``.
    final_time : ndarray
        Time at which the mode is at rest (``<= horizon``); ``inf`` where no minimum.
    durations, levels : ndarray, shape (..., 3)
        The arcs.
    switch_z, switch_w : ndarray
        ``t_z, t_w`` of (5.56) for ``{-+N, 0, +-N}`` plans (NaN otherwise).
    """

    x1: np.ndarray
    x2: np.ndarray
    bound: np.ndarray
    horizon: np.ndarray
    region: np.ndarray
    exists: np.ndarray
    minimum_time: np.ndarray
    free_time: np.ndarray
    fuel: np.ndarray
    infimum_fuel: np.ndarray
    final_time: np.ndarray
    durations: np.ndarray
    levels: np.ndarray
    switch_z: np.ndarray
    switch_w: np.ndarray

    def plan(self, index=()) -> Plan:
        """The :class:`Plan` of one entry (``index`` into the arrays)."""
        x0 = [float(self.x1[index]), float(self.x2[index])]
        N = float(self.bound[index])
        reg = int(self.region[index])
        info = dict(bound=N, horizon=float(self.horizon[index]),
                    minimum_time=float(self.minimum_time[index]),
                    infimum_fuel=float(self.infimum_fuel[index]))
        name = REGION_NAMES[reg]
        if not self.exists[index]:
            msg = (f"no minimum-fuel control with free final time from {name} (App. B.1): "
                   f"the fuel |x2(0)| + 2 eps = {abs(x0[1]):.6g} + 2 eps approaches its "
                   "infimum only as the coasting speed eps -> 0, i.e. as the final time "
                   "(B1.7) -> infinity; give a horizon")
            return no_minimum_plan(0.0, x0, msg, kind=f"rigid {name}: no minimum", **info)
        d = self.durations[index]
        lv = self.levels[index]
        t = np.concatenate([[0.0], np.cumsum(d)])
        zz, zw = float(self.switch_z[index]), float(self.switch_w[index])
        if np.isfinite(zz):
            first, last = ("-N", "+N") if lv[0] < 0 else ("+N", "-N")
            seq = f"{{{first}, 0, {last}}}"
            sgn = -np.sign(lv[0])
            eta1 = 2.0 * sgn / (zw - zz) if zw > zz else sgn * np.inf
            costate = {"eta1": eta1, "eta2": sgn + eta1 * zz if zw > zz else np.nan}
            msg = ""
        elif reg == 0:
            seq, costate, msg = "{0}", {}, "already at rest"
        else:
            s = "+N" if lv[2] > 0 else "-N"
            seq = f"{{0, {s}}}" if d[0] > 0 else f"{{{s}}}"
            costate = {"eta1": 0.0, "eta2": -np.sign(lv[2])}
            msg = ("fuel |x2(0)| is the lower bound; the minimiser is not unique (App. B.2): "
                   "this one is the fastest, arriving at (5.57)")
            if np.isfinite(info["horizon"]) and self.final_time[index] < info["horizon"]:
                msg += " before the horizon, then at rest"
        # the control arcs from their exact durations (thin ones widened, same impulse:
        # resolve_strokes); make_plan fills the coasts between them
        on = (lv != 0) & (d > 0)
        lim = info["horizon"] if np.isfinite(info["horizon"]) else np.inf
        s, e, u = resolve_strokes(t[:-1][on], t[1:][on], d[on], lv[on], lim)
        return make_plan(0.0, x0, s, e, u, kind=f"rigid {name} {seq}",
                         message=msg, costate=costate, **info)


def rigid_solve(x1, x2, bound, horizon=None) -> RigidSolution:
    """Minimum-fuel control of rigid-body modes, vectorised over states and horizons.

    Parameters
    ----------
    x1, x2 : array_like
        Initial modal displacement and velocity (broadcast together).
    bound : array_like
        ``Nhat > 0`` (5.40, 5.23).
    horizon : array_like or None
        Final time ``T`` (fixed, or equivalently an upper bound ``t_f <= T``); ``None`` or
        ``inf`` for free final time.  Must be at least the minimum time.

    Returns
    -------
    RigidSolution

    Raises
    ------
    InputError
        Non-finite states, non-positive bounds, or a horizon below the minimum time (the
        message states the minimum time).
    """
    x1, x2, N = _arrays(x1, x2, bound)
    T = np.inf if horizon is None else np.asarray(horizon, dtype=float)
    if np.any(np.isnan(T)) or np.any(T < 0):
        raise InputError("horizon", "numbers >= 0 (or none for free final time)", horizon)
    x1, x2, N, T = (np.array(v, dtype=float) for v in np.broadcast_arrays(x1, x2, N, T))
    origin = (x1 == 0) & (x2 == 0)
    sigma, a, v = _side(x1, x2, N)
    tmin = np.where(origin, 0.0, _tmin(a, v, N))
    short = T < tmin * (1.0 - TIME_TOL)
    if np.any(short):
        k = np.flatnonzero(short.ravel())[0]
        raise InputError("horizon", f"at least the minimum time {tmin.ravel()[k]:.12g} s "
                         f"(C1.5, C1.6) for x0 = [{x1.ravel()[k]:.6g}, {x2.ravel()[k]:.6g}], "
                         f"bound {N.ravel()[k]:.6g}", float(T.ravel()[k]))
    T = np.maximum(T, tmin)
    region = np.where(origin, 0, np.where(sigma > 0, np.where(v < 0, 4, 1),
                                          np.where(v < 0, 2, 3))).astype(int)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t4 = np.where(v < 0, (a + v * v / (2.0 * N)) / np.abs(v), np.inf)
        coast_first = (v < 0) & (T >= t4)           # R2/R4 with slack: {0, +N}
        finite = np.isfinite(T)
        # {-N, 0, +N} on the R1 u R4 side; cancellation-free forms of (5.56)
        q = v / N
        Tf = np.where(finite, T, tmin + 1.0)
        D = np.maximum((Tf - tmin) * (Tf + tmin - 2.0 * q), 0.0)
        sq = np.sqrt(D)
        tz = (2.0 * Tf * q + q * q + 2.0 * a / N) / (Tf + q + sq)
        d3 = (q * q + 2.0 * a / N) / (Tf - q + sq)
        tz = np.where(np.isfinite(tz), np.maximum(tz, 0.0), 0.0)
        d3 = np.where(np.isfinite(d3), np.maximum(d3, 0.0), 0.0)
        d2 = np.maximum(Tf - tz - d3, 0.0)
        # {0, +N} (R4, or R2 mirrored): coast to gamma+, then brake
        c1 = np.where(v < 0, (a - v * v / (2.0 * N)) / np.abs(v), 0.0)
        c1 = np.maximum(c1, 0.0)
        c3 = np.abs(v) / N
    exists = origin | coast_first | finite
    bang = ~origin & ~coast_first & finite
    dur = np.zeros(x1.shape + (3,))
    lev = np.zeros(x1.shape + (3,))
    dur[..., 0] = np.where(bang, tz, np.where(coast_first, c1, 0.0))
    dur[..., 1] = np.where(bang, d2, 0.0)
    dur[..., 2] = np.where(bang, d3, np.where(coast_first, c3, 0.0))
    lev[..., 0] = np.where(bang, -sigma * N, 0.0)
    lev[..., 2] = np.where(bang | coast_first, sigma * N, 0.0)
    fuel = np.where(bang, N * (tz + d3), np.where(coast_first, np.abs(v), 0.0))
    fuel = np.where(exists, fuel, np.nan)
    final = np.where(exists, dur.sum(axis=-1), np.inf)
    sz = np.where(bang, tz, np.nan)
    sw = np.where(bang, tz + d2, np.nan)
    free_time = np.where(origin, 0.0, t4)
    return RigidSolution(x1=x1, x2=x2, bound=N, horizon=np.where(finite, T, np.inf),
                         region=region, exists=exists, minimum_time=tmin,
                         free_time=free_time, fuel=fuel, infimum_fuel=np.abs(x2),
                         final_time=final, durations=dur, levels=lev, switch_z=sz,
                         switch_w=sw)


def rigid_plan(x0, bound, horizon=None) -> Plan:
    """Minimum-fuel plan of one rigid-body mode (see :func:`rigid_solve`).

    Parameters
    ----------
    x0 : sequence of 2 floats
        ``[xi(0), xi'(0)]``.
    bound : float
        ``Nhat > 0``.
    horizon : float or None
        Fixed (or upper-bounded) final time; None for free final time.
    """
    x = check_state("x0", x0)
    N = check_bound(bound)
    T = check_horizon(horizon)
    # solve in scaled variables (time unit tau, length unit L = |x1| + |x2| tau), where
    # the formulas' products (T^2 N^2, x2^2 / N^2) cannot overflow, then scale back:
    # the double integrator is invariant under x -> x / L, t -> t / tau, N -> N tau^2 / L
    with np.errstate(over="ignore", divide="ignore"):
        # the state's own time scale (~ the minimum time), whatever the horizon, so that
        # a plan and the same plan under a longer horizon are computed alike
        tau = abs(x[1]) / N + np.sqrt(abs(x[0])) / np.sqrt(N)
    L = abs(x[0]) + abs(x[1]) * tau
    with np.errstate(all="ignore"):
        # magnitudes the unscaled formulas square (T, T N, x2 / N, sqrt(x1 / N)): scale
        # only when one leaves 1e+-150, where its square would leave the float64 range
        Tm = T if np.isfinite(T) else tau
        mags = np.array([tau, Tm, Tm * N, abs(x[1]) / N, np.sqrt(abs(x[0]) / N)])
    mags = mags[mags != 0]
    if np.all((mags > 1e-150) & (mags < 1e150)) or not (
            np.isfinite(tau) and tau > 0 and np.isfinite(L) and L > 0):
        return rigid_solve(x[0], x[1], N, T).plan()
    Ns = (N * tau) * (tau / L)
    if not (np.isfinite(Ns) and Ns > 0):
        raise InputError("x0, bound, horizon", "a bound N T^2 / (|x1| + |x2| T) within "
                         "float64 range", f"{Ns!r}")
    p = rigid_solve(x[0] / L, x[1] * (tau / L), Ns, T / tau).plan()
    if not p.exists:
        return rigid_solve(x[0], x[1], N, T).plan()
    info = dict(bound=N, horizon=T, kind=p.kind, message=p.message,
                minimum_time=p.minimum_time * tau, infimum_fuel=abs(float(x[1])),
                costate={k: v for k, v in p.costate.items()} and {
                    "eta1": p.costate.get("eta1", np.nan) / tau,
                    "eta2": p.costate.get("eta2", np.nan)})
    lv = (p.levels / Ns) * N
    s, e = p.starts * tau, p.ends * tau
    d = (p.ends - p.starts) * tau
    on = lv != 0
    lim = T if np.isfinite(T) else np.inf
    s2, e2, u2 = resolve_strokes(s[on], e[on], d[on], lv[on], lim)
    return make_plan(0.0, x, s2, e2, u2, **info)
