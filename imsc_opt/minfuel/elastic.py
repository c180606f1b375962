"""Minimum-fuel control of an elastic mode (harmonic oscillator), report Ch. V.3, App. D.

Problem (5.66-5.71): ``xi'' + w^2 xi = N``, ``|N| <= Nhat``, drive ``x(0) = [xi0, xi0']``
to rest minimising ``int |N| dt``.  Pontryagin: ``N = -Nhat dez(p2)``,
``p2 = P sin(w t + theta)`` (5.74-5.76).  Everything here was re-derived; the derivation,
the assumptions and the comparison with the report's (OCR-damaged) formulas are in
``reports/minfuel_errata.md``.  Summary, with ``s = w t`` (normalised time, App. D.1),
``h = Nhat / w^2`` and the complex state ``z = xi + i xi'/w``:

* **Rotating frame.**  ``z' = -i (z - u/w^2)``, so ``z(s) e^{is} = z0 + i int u e^{is} ds / w^2``
  and rest at ``s = S`` means the *moment condition* ``int_0^S v(s) e^{is} ds = G``,
  ``G = i z0 / h``, ``v = N / Nhat in [-1, 1]``; fuel ``= (Nhat / w) int |v| ds``.
  Hence ``fuel >= (Nhat/w) |G| = r0 w`` (5.97), ``r0 = |z0|`` (5.86), approached only
  with ever thinner strokes: with free final time **no minimum exists** for ``r0 > 0``.
* **Strokes.**  ``|p2| > 1`` on windows of half-width ``beta`` (``cos beta = 1/P``) about
  the peaks of ``|p2|``, one per half period, alternating sign (5.83): the report's equal
  control strokes of angle ``alpha = 2 beta``.  A full stroke centred at ``c`` adds
  ``+-2 sin(beta) e^{ic}`` to the moment, and the alternation makes every full stroke add
  the *same* vector (the equal radial steps ``Delta r0 = 2 h sin beta`` of D2.3).  Only the
  first and the last stroke can be cut, by ``s = 0`` and by the final time.
* **Closed forms** (``m`` strokes, first stroke sign ``sigma``, first centre ``a``, last
  centre ``a + (m-1) pi``; angles are normalised times):

  - *full strokes, coast before and after* (initial point outside the control sector,
    D.2): ``sin beta = |G| / (2m)`` (D2.6), ``a = arg(sigma G)`` in ``[beta, pi - beta]``;
    rest at ``a + (m-1) pi + beta`` (5.96), fuel ``2 m beta`` (5.93, 5.95); costate
    ``P = 1/cos beta`` (5.85, D2.10), ``theta = pi - arg z0`` (5.87);
  - *first stroke cut by t = 0* (initial point inside the sector, D.3):
    ``sigma G - i = e^{ia} ((2m-1) sin beta - i cos beta)``, so
    ``sin^2 beta = (|sigma G - i|^2 - 1) / (4 m (m-1))`` (D3.5, 5.88) and ``a`` follows
    exactly (no small-``delta`` assumption, cf. 5.105); fuel ``a + (2m-1) beta``;
  - *last stroke cut by the final time S* (rest exactly at ``S``):
    ``sigma_l G e^{-iS} + i = e^{-id} ((2m-1) sin beta + i cos beta)``, ``d = S - a - (m-1) pi``;
  - *both cut*: ``sigma G - i (1 - e^{i Omega}) = 2 (m-1) sin(beta) e^{ia}``,
    ``Omega = S - (m-1) pi``; fuel ``2 (m-1) beta + Omega``.

  For a fixed final time the optimum is the one candidate (over ``m``, ``sigma`` and the
  four patterns) whose stroke windows fit the horizon; the fixed-time problem is convex,
  so this Pontryagin extremal is the minimum, and it is unique.  The report's stroke
  count grid (Table 6.2, Figs. 5.9, 5.10) is the coast-ending family ("grid plans").
* **Minimum time** (time-optimal bang-bang control, switching every half period): the
  limit ``beta = pi/2`` of the *both cut* pattern, ``|sigma G - i + i e^{i Omega}| = 2 (m-1)``,
  solved for ``Omega`` with one ``arccos``.

All of it is closed form (``arcsin``, ``arccos``, ``arg``); no root finding is needed.

Precision: plans hold absolute times.  A stroke far thinner than the spacing of floats
at its time (a state far inside the control's own length, ``rho = r0 w^2 / Nhat << 1``,
or a long plan) keeps its exact impulse: its window is widened to the next float and its
level lowered in proportion (:func:`~imsc_opt.minfuel.plan.resolve_strokes`), so the plan
still ends at rest and spends the minimum fuel.  ``rho`` must lie in :data:`RHO_RANGE`;
a plan needs at most :data:`MAX_STROKES` strokes (refused before allocation otherwise).
The end strokes cut by ``t = 0`` or by the final time are built from their own lengths
(``first_length``, ``last_length``), not from differences of the window angles
``a +- beta``: with two strokes both cut (any horizon below ``pi``: short horizons,
``w T << 1``, small states) the windows are of order one while the strokes may be
tiny, and ``a + beta`` would keep only the absolute digits ``eps`` of a stroke, a miss
of ``eps / rho`` of the initial state; the lengths come from the cancellation-free
closed form of :func:`~imsc_opt.minfuel.elastic_extremals._two_cut_lengths` instead.
What remains is the representation of switch times as float64 absolute times (a miss
``~eps w t / rho``, e.g. ~1e-9 for ``rho = 1e-13`` at its minimum time): every printed
plan is audited
(:mod:`imsc_opt.minfuel.audit`), which refines or refuses such plans.  The minimum time
is computed in cancellation-free form and keeps its digits down to ``rho ~ 1e-150``.

The candidates themselves (the four patterns' closed forms, their validity, the choice of
the one that fits, the minimum time) are :mod:`~imsc_opt.minfuel.elastic_extremals`;
this module turns them into solutions, plans and stroke counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.deprecation import moved_names
from imsc_opt.errors import InputError
from imsc_opt.minfuel.elastic_extremals import (
    PI,
    TIME_TOL,
    _Cand,
    _candidates,
    _canonical,
    _min_time_norm,
    _wrap,
)
from imsc_opt.minfuel.plan import (
    Plan,
    check_bound,
    check_horizon,
    check_omega,
    check_state,
    make_plan,
    no_minimum_plan,
    resolve_strokes,
)

__all__ = ["ElasticSolution", "MAX_STROKES", "PATTERNS", "PATTERN_NOTES", "RHO_RANGE",
           "elastic_minimum_time", "elastic_plan", "elastic_solve", "elastic_strokes",
           "minimum_strokes", "stroke_options", "strokes_for_fuel"]


#: pattern codes of :class:`ElasticSolution`
PATTERNS = ("rest", "both cut", "first cut", "last cut", "full")


PATTERN_NOTES = {
    0: "already at rest",
    1: "first stroke cut by t = 0, last stroke cut by the final time",
    2: "first stroke cut by t = 0 (initial point inside the control sector, D.3), "
       "then full strokes; at rest at the end of the last stroke",
    3: "coast, full strokes, last stroke cut by the final time",
    4: "full strokes (initial point outside the control sector, D.2); at rest at the end "
       "of the last stroke",
}


def _inputs(x1, x2, omega, bound):
    x1 = np.asarray(x1, dtype=float)
    x2 = np.asarray(x2, dtype=float)
    w = np.asarray(omega, dtype=float)
    N = np.asarray(bound, dtype=float)
    if not (np.all(np.isfinite(x1)) and np.all(np.isfinite(x2))):
        raise InputError("x0", "finite initial states (no NaN or infinity)")
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise InputError("omega", "positive finite frequencies (elastic modes)", omega)
    if not (np.all(np.isfinite(N)) and np.all(N > 0)):
        raise InputError("bound", "positive finite control bounds", bound)
    x1, x2, w, N = (np.array(v, dtype=float) for v in np.broadcast_arrays(x1, x2, w, N))
    h = N / w**2
    G = 1j * (x1 + 1j * x2 / w) / h
    return x1, x2, w, N, G


def elastic_minimum_time(x1, x2, omega, bound) -> np.ndarray:
    """Minimum time (s) from ``[x1, x2]`` to rest, the time-optimal bang-bang problem of
    the oscillator (the ``beta = pi/2`` limit of the strokes; see module docs).  Vectorised.
    """
    x1, x2, w, N, G = _inputs(x1, x2, omega, bound)
    return _min_time_norm(G.ravel()).reshape(G.shape) / w


@dataclass(frozen=True)
class ElasticSolution:
    """Vectorised minimum-fuel solutions of elastic modes (arrays of equal shape).

    A plan is ``strokes`` control strokes of sign ``sigma (-1)^k`` (k = 0, 1, ...) on the
    windows ``[a + k pi - beta, a + k pi + beta] / w`` clipped to ``[0, final_time]``.

    Attributes
    ----------
    x1, x2, omega, bound, horizon : ndarray
        Inputs (``horizon`` is ``inf`` for free final time or a stroke-count plan).
    exists : ndarray of bool
        False for free final time from a state not at rest (no minimum, 5.97).
    pattern : ndarray of int
        Index into :data:`PATTERNS` (0 rest, 1 both cut, 2 first cut, 3 last cut, 4 full).
    strokes : ndarray of int
        Number of strokes ``n_c`` (a cut stroke counts as one, as in D3.4).
    sigma : ndarray
        Sign of the first stroke's control.
    centre, half_width : ndarray
        ``a`` and ``beta`` in normalised time (radians): first stroke centre (may be
        negative when cut by 0) and stroke half-angle ``alpha / 2``.
    first_length, last_length : ndarray
        Lengths (normalised time) of the first and the last stroke inside
        ``[0, final_time]`` (``2 beta`` for a stroke not cut; equal for one stroke), to
        relative precision: the plan's end strokes have exactly these widths.
    final_time : ndarray
        Time at rest (s), ``<= horizon``.
    fuel, infimum_fuel : ndarray
        Minimum fuel, and its free-time infimum ``r0 w`` (5.97).
    minimum_time : ndarray
        Time-optimal time (s).
    P, theta : ndarray
        Costate ``p2 = P sin(w t + theta)`` (5.76): ``P = 1/cos beta``,
        ``theta = -sigma pi/2 - a`` (mod 2 pi).
    violation : ndarray
        How far the chosen candidate's stroke windows are from fitting, relative to the
        acceptance tolerance ``1e-9 min(1, r0 w^2 / Nhat)`` (radians): ``<= 1`` for a
        valid solution, ~0 normally; a diagnostic.
    """

    x1: np.ndarray
    x2: np.ndarray
    omega: np.ndarray
    bound: np.ndarray
    horizon: np.ndarray
    exists: np.ndarray
    pattern: np.ndarray
    strokes: np.ndarray
    sigma: np.ndarray
    centre: np.ndarray
    half_width: np.ndarray
    first_length: np.ndarray
    last_length: np.ndarray
    final_time: np.ndarray
    fuel: np.ndarray
    infimum_fuel: np.ndarray
    minimum_time: np.ndarray
    P: np.ndarray
    theta: np.ndarray
    violation: np.ndarray

    def arcs(self, index=()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(starts, ends, levels)`` of one entry, coasts included."""
        if not self.exists[index] or self.pattern[index] == 0:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        w = float(self.omega[index])
        m = int(self.strokes[index])
        a, b = float(self.centre[index]), float(self.half_width[index])
        end = float(self.final_time[index]) * w
        k = np.arange(m)
        lo = np.clip(a + k * PI - b, 0.0, end)
        hi = np.clip(a + k * PI + b, 0.0, end)
        l1, l2 = float(self.first_length[index]), float(self.last_length[index])
        # end strokes cut by 0 or by the final time: placed by their own lengths, which
        # keep their digits where a +- beta cancel (wide windows, small strokes)
        if a - b < 0.0:
            lo[0], hi[0] = 0.0, min(l1, end)
        if m >= 2 and a + (m - 1) * PI + b > end:
            hi[-1], lo[-1] = end, max(end - l2, 0.0)
        # at beta = pi/2 (minimum time) neighbouring windows touch; keep rounding from
        # making them overlap
        lo[1:] = np.maximum(lo[1:], hi[:-1])
        hi = np.maximum(hi, lo)
        lv = float(self.sigma[index]) * float(self.bound[index]) * np.where(k % 2 == 0, 1.0, -1.0)
        # stroke durations: 2 beta exactly for uncut strokes (not hi - lo, which loses
        # everything when beta << eps (a + k pi)), l1 and l2 for the end strokes; thin
        # ones are widened, keeping their impulse (resolve_strokes)
        width = np.full(m, 2.0 * b)
        width[-1] = l2
        width[0] = l1
        lo_t, hi_t, lv = resolve_strokes(lo / w, hi / w, width / w, lv,
                                         float(self.final_time[index]))
        starts = np.ravel(np.column_stack([np.concatenate([[0.0], hi_t[:-1]]), lo_t]))
        ends = np.ravel(np.column_stack([lo_t, hi_t]))
        levels = np.ravel(np.column_stack([np.zeros(m), lv]))
        return starts, ends, levels

    def plan(self, index=()) -> Plan:
        """The :class:`Plan` of one entry."""
        x0 = [float(self.x1[index]), float(self.x2[index])]
        w = float(self.omega[index])
        info = dict(bound=float(self.bound[index]), horizon=float(self.horizon[index]),
                    minimum_time=float(self.minimum_time[index]),
                    infimum_fuel=float(self.infimum_fuel[index]))
        if not self.exists[index]:
            msg = ("no minimum-fuel control with free final time (5.97): the fuel "
                   f"(2 n Nhat / w) arcsin(r0 w^2 / (2 n Nhat)) of n full strokes decreases "
                   f"to its infimum r0 w = {info['infimum_fuel']:.6g} only as n -> infinity, "
                   "i.e. as the final time -> infinity; give a horizon or a stroke count")
            return no_minimum_plan(w, x0, msg, kind="elastic: no minimum", **info)
        pat = int(self.pattern[index])
        s, e, u = self.arcs(index)
        cost = {} if pat == 0 else {"P": float(self.P[index]), "theta": float(self.theta[index])}
        kind = f"elastic: {PATTERNS[pat]}" + (f", {int(self.strokes[index])} strokes"
                                              if pat else "")
        return make_plan(w, x0, s, e, u, kind=kind, message=PATTERN_NOTES[pat],
                         costate=cost, **info)


def _solution(x1, x2, w, N, G, T, c: _Cand, tmin, exists) -> ElasticSolution:
    c = _canonical(c)
    rest = np.abs(G) == 0
    pattern = np.where(rest, 0, c.pattern).astype(int)
    fuel = np.where(rest, 0.0, c.width * N / w)
    fuel = np.where(exists, fuel, np.nan)
    final = np.where(rest, 0.0, c.arrival / w)
    final = np.where(exists, final, np.inf)
    with np.errstate(divide="ignore"):
        P = 1.0 / np.cos(c.beta)
    return ElasticSolution(
        x1=x1, x2=x2, omega=w, bound=N, horizon=T, exists=exists, pattern=pattern,
        strokes=np.where(rest, 0, c.m).astype(int), sigma=c.sigma, centre=c.a,
        half_width=c.beta, first_length=np.where(rest, 0.0, c.l1),
        last_length=np.where(rest, 0.0, c.l2), final_time=final, fuel=fuel,
        infimum_fuel=np.abs(G) * N / w,
        minimum_time=tmin, P=np.where(rest, np.nan, P),
        theta=np.where(rest, np.nan, _wrap(-c.sigma * PI / 2 - c.a)),
        violation=np.where(rest | ~exists, 0.0, c.viol))


def elastic_solve(x1, x2, omega, bound, horizon=None) -> ElasticSolution:
    """Fixed-final-time minimum-fuel control of elastic modes, vectorised.

    Parameters
    ----------
    x1, x2 : array_like
        Initial modal displacement and velocity.
    omega : array_like
        Natural frequencies ``w > 0`` (rad/s).
    bound : array_like
        ``Nhat > 0`` (5.71, 5.23).
    horizon : array_like or None
        Final time ``T`` (s), any value at or above the minimum time; the plan is at rest
        at ``T`` or before (fixed and bounded final time have the same answer).  ``None``
        or ``inf``: free final time, for which no minimum exists unless at rest (5.97).

    Returns
    -------
    ElasticSolution

    Raises
    ------
    InputError
        Bad inputs, or a horizon below the minimum time (the message states it).
    """
    x1, x2, w, N, G = _inputs(x1, x2, omega, bound)
    T = np.inf if horizon is None else np.asarray(horizon, dtype=float)
    if np.any(np.isnan(T)) or np.any(T < 0):
        raise InputError("horizon", "numbers >= 0 (or none for free final time)", horizon)
    T = np.broadcast_to(T, G.shape).astype(float)
    shape = G.shape
    Gf, wf, Tf = G.ravel(), w.ravel(), T.ravel()
    tmin = _min_time_norm(Gf)
    short = wf * Tf < tmin * (1.0 - TIME_TOL)
    if np.any(short):
        k = np.flatnonzero(short)[0]
        raise InputError("horizon", f"at least the minimum time {tmin[k] / wf[k]:.12g} s "
                         f"(time-optimal control) for x0 = [{x1.ravel()[k]:.6g}, "
                         f"{x2.ravel()[k]:.6g}], omega {wf[k]:.6g}, bound {N.ravel()[k]:.6g}",
                         float(Tf[k]))
    finite = np.isfinite(Tf)
    Th = np.where(finite, np.maximum(wf * Tf, tmin), tmin + PI)
    c = _candidates(Gf, Th)
    exists = finite | (np.abs(Gf) == 0)
    c = _Cand(**{k: getattr(c, k).reshape(shape) for k in c.__dataclass_fields__})
    return _solution(x1, x2, w, N, G, np.where(finite, Tf, np.inf).reshape(shape), c,
                     (tmin / wf).reshape(shape), exists.reshape(shape))


def elastic_strokes(x1, x2, omega, bound, strokes) -> ElasticSolution:
    """The report's stroke-count plans: exactly ``strokes`` strokes, rest at the end of the
    last (full) stroke, i.e. the fixed-time optimum for that final time (Table 6.2,
    Figs. 5.9, 5.10; 5.91-5.111 re-derived).  Vectorised.

    A row with no such plan (too few strokes for the bound: ``sin beta > 1``) has
    ``violation > 0`` and NaN fuel and final time.
    """
    n = np.asarray(strokes)
    if np.any(n < 1) or np.any(n != np.round(n)):
        raise InputError("strokes", "integers >= 1", strokes)
    x1, x2, omega, bound, n = np.broadcast_arrays(x1, x2, omega, bound, n)
    x1, x2, w, N, G = _inputs(x1, x2, omega, bound)
    shape = G.shape
    c = _candidates(G.ravel(), np.zeros(G.size), grid_m=n.ravel().astype(float))
    c = _Cand(**{k: getattr(c, k).reshape(shape) for k in c.__dataclass_fields__})
    exists = np.ones(shape, dtype=bool)
    tmin = (_min_time_norm(G.ravel()) / w.ravel()).reshape(shape)
    sol = _solution(x1, x2, w, N, G, np.full(shape, np.inf), c, tmin, exists)
    bad = (sol.violation > 1.0) & (sol.pattern > 0)
    if np.any(bad):
        sol = ElasticSolution(**{**sol.__dict__,
                                 "fuel": np.where(bad, np.nan, sol.fuel),
                                 "final_time": np.where(bad, np.nan, sol.final_time)})
    return sol


def minimum_strokes(x0, omega, bound) -> int:
    """Smallest stroke count with a coast-ending plan (D2.7 for points outside the
    control sector: ``n_c >= r0 w^2 / (2 Nhat)``)."""
    x = check_state("x0", x0)
    w = check_omega(omega)
    N = check_bound(bound)
    if w == 0:
        raise InputError("omega", "a positive frequency (strokes are for elastic modes)", w)
    rho = float(np.hypot(x[0], x[1] / w)) * w * w / N
    if rho == 0:
        return 0
    n0 = max(1, int(np.ceil(rho / 2.0 - 1e-12)))
    ns = np.arange(n0, n0 + 64)
    sol = elastic_strokes(x[0], x[1], w, N, ns)
    ok = np.flatnonzero(sol.violation <= 1.0)
    return int(ns[ok[0]]) if ok.size else int(n0)


def stroke_options(x0, omega, bound, n_max: int = 50) -> dict:
    """Fuel against final time over stroke counts (the curves of Figs. 5.9 and 5.10).

    Returns a dict of arrays ``strokes``, ``final_time``, ``fuel`` and ``fuel_ratio``
    (fuel / ``r0 w``, 5.95) for ``n = n_min .. n_max`` where a coast-ending plan exists.
    """
    x = check_state("x0", x0)
    w = check_omega(omega)
    N = check_bound(bound)
    n0 = minimum_strokes(x, w, N)
    ns = np.arange(max(n0, 1), max(n0, n_max) + 1)
    sol = elastic_strokes(x[0], x[1], w, N, ns)
    ok = sol.violation <= 1.0
    inf = sol.infimum_fuel
    return {"strokes": ns[ok], "final_time": sol.final_time[ok], "fuel": sol.fuel[ok],
            "fuel_ratio": (sol.fuel / np.where(inf > 0, inf, 1.0))[ok]}


def strokes_for_fuel(x0, omega, bound, margin: float, n_max: int = 100_000) -> int:
    """Fewest strokes whose coast-ending plan uses at most ``(1 + margin) r0 w`` (the choice
    of a final time of Figs. 5.9, 5.10: more strokes, longer time, less fuel).

    For a point outside the control sector the fuel ratio is ``arcsin(rho1)/rho1`` (5.95),
    ``rho1 = r0 w^2 / (2 n Nhat)``, decreasing in ``n``; the count is found by bisection on
    the closed-form ratio over ``n`` (an integer search, no root finding).
    """
    x = check_state("x0", x0)
    w = check_omega(omega)
    N = check_bound(bound)
    if not (np.isfinite(margin) and margin > 0):
        raise InputError("margin", "a positive fuel margin (fraction above r0 w)", margin)
    lo = minimum_strokes(x, w, N)
    if lo == 0:
        return 0

    def ratio(n):
        sol = elastic_strokes(x[0], x[1], w, N, n)
        return float(sol.fuel / sol.infimum_fuel) if sol.violation <= 1.0 else np.inf

    if ratio(lo) <= 1 + margin:
        return lo
    hi = lo
    while ratio(hi) > 1 + margin:
        if hi >= n_max:
            raise InputError("margin", f"a margin reachable with at most {n_max} strokes", margin)
        hi = min(2 * hi, n_max)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if ratio(mid) <= 1 + margin else (mid, hi)
    return hi


def elastic_plan(x0, omega, bound, horizon=None, strokes=None) -> Plan:
    """Minimum-fuel plan of one elastic mode.

    Parameters
    ----------
    x0 : sequence of 2 floats
        ``[xi(0), xi'(0)]``.
    omega : float
        ``w > 0`` (rad/s).
    bound : float
        ``Nhat > 0``.
    horizon : float, optional
        Fixed (or upper-bounded) final time, at least the minimum time.  Without a horizon
        and without ``strokes`` the final time is free and no minimum exists (5.97): the
        plan has ``exists=False`` and the infimum ``r0 w``.
    strokes : int, optional
        Instead of a horizon, the report's stroke count ``n_c``: the plan of exactly that
        many strokes at rest at the end of its last stroke.
    """
    x = check_state("x0", x0)
    w = check_omega(omega)
    if w == 0:
        raise InputError("omega", "a positive frequency (use rigid_plan for w = 0)", w)
    N = check_bound(bound)
    with np.errstate(over="ignore", under="ignore"):
        r0 = float(np.hypot(x[0], x[1] / w))
        rho = r0 * w * (w / N)
    if r0 > 0 and not (RHO_RANGE[0] <= rho <= RHO_RANGE[1]):
        raise InputError("x0, omega, bound", f"a state r0 w^2 / Nhat between "
                         f"{RHO_RANGE[0]:g} and {RHO_RANGE[1]:g} (the state in units of the "
                         "control's length Nhat / w^2; outside it the closed forms under- or "
                         "overflow)", f"r0 w^2 / Nhat = {rho:.3g}")
    if strokes is not None:
        if horizon is not None:
            raise InputError("strokes", "either a horizon or a stroke count, not both")
        try:
            n = int(strokes)
        except (TypeError, ValueError) as exc:
            raise InputError("strokes", "an integer >= 1", strokes) from exc
        if n != strokes or n < 1:
            raise InputError("strokes", "an integer >= 1", strokes)
        _check_budget("strokes", n)
        sol = elastic_strokes(x[0], x[1], w, N, n)
        if not np.isfinite(sol.final_time):
            raise InputError("strokes", f"at least {minimum_strokes(x, w, N)} for this state "
                             "and bound (no coast-ending plan with fewer strokes)", n)
        return sol.plan()
    T = check_horizon(horizon)
    sol = elastic_solve(x[0], x[1], w, N, T)
    if sol.exists:
        _check_budget("horizon", int(sol.strokes))
    return sol.plan()


#: Most strokes a plan may have at the default resource budget (``budget.WORK_LIMITS``,
#: scaled by ``IMSC_OPT_BUDGET_MB``): each is two arcs held in memory and printed (~100
#: bytes in arrays, ~150 in JSON), so 1e5 strokes are ~25 MB of output; beyond it float64
#: absolute times also lose accuracy (rounding grows like ``eps n^1.5``; the audit
#: refuses a plan that misses rest).  A stroke count or a horizon needing more is refused
#: before any allocation.
MAX_STROKES = 100_000


#: Range of ``rho = r0 w^2 / Nhat`` the closed forms represent (``|G| = rho`` is formed
#: in float64; below the range a state reads as rest, above it ``sin beta`` overflows).
RHO_RANGE = (1e-290, 1e290)


def _check_budget(name: str, n: int) -> None:
    from imsc_opt import budget

    budget.check_count(name, n, "plan strokes",
                       "each stroke is two arcs held in memory and printed")


#: constants once defined here, served from :mod:`~imsc_opt.minfuel.elastic_extremals`
#: with a DeprecationWarning until the next release
__getattr__ = moved_names(__name__, ("imsc_opt.minfuel.elastic_extremals",),
                          frozenset({"EPS", "VALID_TOL"}))
