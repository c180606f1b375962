"""A piecewise-constant modal control plan and its exact propagation.

Every minimum-fuel result of this package is a :class:`Plan`: the arcs ``(start, end,
level)`` of one mode's control ``N(t)``, contiguous from ``t = 0`` to the time at which the
mode is at rest.  The plan is propagated arc by arc **in closed form**, so its terminal
error measures the plan, not an integrator:

* rigid-body mode (``w = 0``, ``xi'' = N``): on an arc of constant level ``u`` and
  duration ``d``, ``x1 <- x1 + x2 d + u d^2 / 2``, ``x2 <- x2 + u d`` (5.47, 5.48);
* elastic mode (``xi'' + w^2 xi = N``): in the plane ``(x1, x2/w)`` the state turns
  clockwise by the angle ``w d`` about the centre ``(u/w^2, 0)`` (5.78-5.81).

Nothing here assumes bang-off-bang levels: a plan built by someone else (a transcription,
a zero-order-hold LP solution, :func:`plan_from_zoh`) is propagated the same way.
Conventions: state ``x = [xi, xi']``, time from 0, fuel ``int |N| dt`` (5.24).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.results import Result


def check_state(name: str, x0) -> np.ndarray:
    """A finite 2-vector ``[xi, xi']`` or an :class:`InputError` naming ``name``."""
    try:
        x = np.asarray(x0, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(name, "two numbers [xi, xi']", x0) from exc
    if x.size != 2:
        raise InputError(name, "two numbers [xi, xi']", x0)
    if not np.all(np.isfinite(x)):
        raise InputError(name, "finite numbers (no NaN or infinity)", x0)
    return x


def check_omega(omega) -> float:
    try:
        w = float(omega)
    except (TypeError, ValueError) as exc:
        raise InputError("omega", "a number >= 0 (0 for a rigid-body mode)", omega) from exc
    if not np.isfinite(w) or w < 0:
        raise InputError("omega", "a finite number >= 0 (0 for a rigid-body mode)", omega)
    return w


def check_bound(bound, name: str = "bound") -> float:
    try:
        n = float(bound)
    except (TypeError, ValueError) as exc:
        raise InputError(name, "a positive finite number", bound) from exc
    if not (np.isfinite(n) and n > 0):
        raise InputError(name, "a positive finite number", bound)
    return n


def check_horizon(horizon) -> float:
    """``None`` (free final time) becomes ``inf``; otherwise a finite number >= 0."""
    if horizon is None:
        return np.inf
    try:
        t = float(horizon)
    except (TypeError, ValueError) as exc:
        raise InputError("horizon", "a finite number >= 0, or none for free final time",
                         horizon) from exc
    if np.isnan(t) or t < 0 or t == -np.inf:
        raise InputError("horizon", "a number >= 0, or none for free final time", horizon)
    return t


def propagate_arc(omega: float, x1, x2, level, duration):
    """Exact state after one arc of constant control (broadcast over arrays).

    Parameters
    ----------
    omega : float
        Natural frequency (rad/s), 0 for a rigid-body mode.
    x1, x2 : array_like
        State ``xi, xi'`` at the start of the arc.
    level : array_like
        Control ``N`` on the arc.
    duration : array_like
        Arc duration (s), ``>= 0``.

    Returns
    -------
    x1, x2 : ndarray
        State at the end of the arc: polynomials (5.47, 5.48) for ``omega = 0``, a
        clockwise rotation about ``(level / omega^2, 0)`` in ``(x1, x2/omega)`` otherwise
        (5.78-5.81).
    """
    x1, x2, u, d = (np.asarray(v, dtype=float) for v in (x1, x2, level, duration))
    if omega == 0.0:
        return x1 + d * (x2 + 0.5 * u * d), x2 + u * d
    # the rotation written without the centre u / w^2, which overflows for tiny w and
    # cancels (relative error ~eps / (w d)^2) when w d << 1:
    # x1 cos + x2 sin/w + u (1 - cos)/w^2,  x2 cos + (u - w^2 x1) sin/w,
    # with (1 - cos(w d))/w^2 = 2 (sin(w d/2)/w)^2 -> d^2/2 and sin(w d)/w -> d
    th = omega * d
    cs = np.cos(th)
    s1 = np.sin(th) / omega
    hs = np.sin(0.5 * th) / omega
    return x1 * cs + x2 * s1 + (u * hs) * (2.0 * hs), x2 * cs + (u - omega * (omega * x1)) * s1


#: relative error of an arc's duration above which :func:`resolve_strokes` widens it
RESOLVE_TOL = 1e-12
#: most float spacings :func:`resolve_strokes` moves an arc end (or start) by: rounding
#: puts a stored time within a spacing or two of the exact one, so an arc further off its
#: duration is not rounding (a closed form in error) and is left for the audit to refuse
RESOLVE_MAX_ULPS = 64


def resolve_strokes(starts, ends, durations, levels, limit=np.inf):
    """Control arcs whose durations float64 absolute times can hold.

    An arc of exact duration ``d`` starting at time ``t`` is stored as ``[t, t + d]``, both
    rounded to float64: when ``d`` is not much larger than the spacing of floats near
    ``t`` (a thin stroke late in a long plan, a tiny state under a large bound), the
    stored duration is wrong by up to ``eps t``, i.e. *relatively* by ``eps t / d`` (the
    plan misses rest, its fuel may fall below the infimum).  Such an arc (relative error
    above :data:`RESOLVE_TOL`) gets the next float end ``e`` with ``e - t >= d`` and the
    level ``N d / (e - t)``: the same impulse ``N d`` (so the same fuel), still within
    the bound, at the same place up to one float spacing.  Its effect on the state is
    that of the exact arc up to ``O(|N| d^2)`` terms times the relative widening, far
    below the rounding of the times themselves.  Arcs that are represented well are
    returned unchanged.

    Parameters
    ----------
    starts, ends : array_like
        The arcs' rounded times (kept wherever they hold the duration well).
    durations, levels : array_like
        Exact durations ``d > 0`` (not differences of rounded times) of the arcs, levels.
    limit : float
        No end may pass it (e.g. the horizon); an arc that would is left as it is.

    Each arc end (or start) moves by at most :data:`RESOLVE_MAX_ULPS` float spacings, so
    the work is bounded whatever the inputs: an arc whose stored times are further from
    its duration than that is not a rounding of it and is returned unchanged (its plan
    then misses rest and the audit, :mod:`~imsc_opt.minfuel.audit`, refuses it).

    Returns
    -------
    starts, ends, levels : ndarray
    """
    s = np.asarray(starts, dtype=float).copy()
    d = np.asarray(durations, dtype=float)
    u = np.asarray(levels, dtype=float).copy()
    e = np.asarray(ends, dtype=float).copy()
    bad = np.abs((e - s) - d) > RESOLVE_TOL * d
    for k in np.flatnonzero(bad & (d > 0)):
        sk = s[k]
        ek = _step_until(max(e[k], s[k] + d[k]),
                         lambda t, a=sk, dk=d[k]: t - a >= dk, np.inf)
        nxt = min(s[k + 1] if k + 1 < s.size else np.inf, limit)
        if ek is None or ek > nxt:
            # no room after: keep the end where it must be and move the start back
            prv = e[k - 1] if k > 0 else 0.0
            ek = min(e[k], nxt)
            sk = _step_until(sk, lambda t, b=ek, dk=d[k], p=prv: b - t >= dk or t <= p,
                             -np.inf)
            if sk is None or sk < prv or ek - sk < d[k]:
                continue
        s[k], e[k] = sk, ek
        u[k] = u[k] * (d[k] / (ek - sk))
    return s, e, u


def _step_until(t: float, done, toward: float):
    """``t`` moved one float spacing at a time toward ``toward`` until ``done(t)``; None
    if that takes more than :data:`RESOLVE_MAX_ULPS` spacings."""
    for _ in range(RESOLVE_MAX_ULPS + 1):
        if done(t):
            return t
        t = np.nextafter(t, toward)
    return None


def normalise_arcs(starts, ends, levels, name: str = "arcs"):
    """Validate arcs and return them contiguous from 0: gaps become coasts (level 0),
    zero-length arcs are dropped and neighbours of equal level merged."""
    s, e, u = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (starts, ends, levels))
    if not (s.shape == e.shape == u.shape and s.ndim == 1):
        raise InputError(name, "equal-length 1-D sequences of start, end and level")
    if s.size and not (np.all(np.isfinite(s)) and np.all(np.isfinite(e))
                       and np.all(np.isfinite(u))):
        raise InputError(name, "finite starts, ends and levels")
    if s.size and (s[0] < 0 or np.any(e < s) or np.any(s[1:] < e[:-1])):
        raise InputError(name, "ordered, non-overlapping arcs with 0 <= start <= end")
    out_s, out_e, out_u = [], [], []
    t = 0.0
    for a, b, lv in zip(s, e, u):
        if b <= a:
            continue
        if a > t:
            out_s.append(t), out_e.append(a), out_u.append(0.0)
        if out_u and out_u[-1] == lv and out_e[-1] == a:
            out_e[-1] = b
        else:
            out_s.append(a), out_e.append(b), out_u.append(lv)
        t = b
    return np.array(out_s), np.array(out_e), np.array(out_u)


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, repr=False)
class Plan(Result):
    """A piecewise-constant control of one mode and everything known about it.

    Attributes
    ----------
    omega : float
        Natural frequency (rad/s); 0 for a rigid-body mode.
    x0 : ndarray, shape (2,)
        Initial state ``[xi(0), xi'(0)]``.
    starts, ends, levels : ndarray
        The arcs: control ``levels[k]`` on ``[starts[k], ends[k])``, contiguous from 0.
        After ``ends[-1]`` the control is 0 (the plan's mode is meant to be at rest).
    bound : float
        Control bound ``Nhat`` (5.23) the plan was designed for (NaN if unknown).
    horizon : float
        The final time asked for (s); ``inf`` for free final time.  A minimum-fuel plan
        may reach rest before it and then stays at rest with zero control.
    exists : bool
        False where the problem has no minimum (free final time from R1/R3 of a rigid
        mode, App. B.1; any elastic state with free final time, 5.97); then there are no
        arcs, ``fuel`` is NaN and ``infimum_fuel`` the value approached.
    message : str
        Why no minimum exists, or notes on the solution (empty if nothing to say).
    kind : str
        Which closed form produced the plan (region, control sequence, stroke pattern).
    minimum_time : float
        Minimum time to reach rest from ``x0`` (time-optimal problem), NaN if unknown.
    infimum_fuel : float
        The free-final-time infimum of the fuel: ``|xi'(0)|`` (rigid) or ``r0 w`` (5.97).
    costate : dict
        Costate constants where known: ``{"P", "theta"}`` with ``p2 = P sin(w t + theta)``
        (5.76) for elastic modes, ``{"eta1", "eta2"}`` with ``p2 = eta2 - eta1 t`` (5.45)
        for rigid modes.  The control is ``N = -Nhat dez(p2)`` (5.33).
    """

    _summary = (("omega", "omega", "rad/s"), ("kind", "kind", ""), ("bound", "bound", ""),
                ("horizon", "horizon", "s"), ("fuel", "fuel", "lbf s"),
                ("arcs", "levels.size", ""))

    omega: float
    x0: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    levels: np.ndarray
    bound: float = float("nan")
    horizon: float = float("inf")
    exists: bool = True
    message: str = ""
    kind: str = ""
    minimum_time: float = float("nan")
    infimum_fuel: float = float("nan")
    costate: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ derived values
    @property
    def n_arcs(self) -> int:
        return int(self.levels.size)

    @property
    def arcs(self) -> list[tuple[float, float, float]]:
        """The arcs as ``(start, end, level)`` tuples."""
        return [(float(a), float(b), float(u)) for a, b, u in
                zip(self.starts, self.ends, self.levels)]

    @property
    def strokes(self) -> int:
        """Number of non-zero control arcs (the report's ``n_c``)."""
        return int(np.count_nonzero(self.levels))

    @property
    def fuel(self) -> float:
        """``int |N| dt`` (5.24); NaN when no minimum exists."""
        if not self.exists:
            return float("nan")
        return float(np.sum(np.abs(self.levels) * (self.ends - self.starts)))

    @property
    def final_time(self) -> float:
        """Time at which the plan's control ends and the mode is at rest (s); ``inf``
        when no minimum exists."""
        if not self.exists:
            return float("inf")
        return float(self.ends[-1]) if self.ends.size else 0.0

    @property
    def switch_times(self) -> np.ndarray:
        """Interior arc boundaries, where the control level changes."""
        return self.starts[1:].copy()

    @cached_property
    def final_state(self) -> np.ndarray:
        """State at ``final_time`` by exact arc-by-arc propagation."""
        x1, x2 = self.x0
        for a, b, u in zip(self.starts, self.ends, self.levels):
            x1, x2 = propagate_arc(self.omega, x1, x2, u, b - a)
        return np.array([float(x1), float(x2)])

    @property
    def state_scale(self) -> tuple[float, float]:
        """Natural sizes ``(s1, s2)`` of ``xi`` and ``xi'`` for this plan's initial state.

        Elastic: ``(r0, w r0)`` with ``r0 = sqrt(xi0^2 + (xi0'/w)^2)``.  Rigid:
        ``(L, V)`` with ``V = max(|xi0'|, sqrt(Nhat |xi0|))`` and ``L = V^2 / Nhat`` (the
        double integrator's own length and speed).  ``(1, 1)`` for a state at rest.
        """
        x1, x2 = (float(v) for v in self.x0)
        if self.omega > 0:
            r0 = float(np.hypot(x1, x2 / self.omega))
            return (r0, self.omega * r0) if r0 > 0 else (1.0, 1.0)
        nb = self.bound if np.isfinite(self.bound) else (
            float(np.max(np.abs(self.levels))) if self.levels.size else 1.0)
        v = max(abs(x2), float(np.sqrt(nb * abs(x1))))
        return (v * v / nb, v) if v > 0 else (1.0, 1.0)

    @property
    def terminal_error(self) -> float:
        """``max(|xi(t_f)| / s1, |xi'(t_f)| / s2)`` with :attr:`state_scale`: the terminal
        error relative to the size of the initial state (dimensionless).  NaN when no
        minimum exists."""
        if not self.exists:
            return float("nan")
        s1, s2 = (max(v, np.finfo(float).tiny) for v in self.state_scale)
        f = self.final_state
        return float(max(abs(f[0]) / s1, abs(f[1]) / s2))

    def control(self, t) -> np.ndarray:
        """Control ``N(t)`` at times ``t`` (0 outside the arcs)."""
        t = np.asarray(t, dtype=float)
        if not self.levels.size:
            return np.zeros_like(t)
        k = np.searchsorted(self.ends, t, side="right")
        inside = (k < self.levels.size) & (t >= 0)
        return np.where(inside, self.levels[np.minimum(k, self.levels.size - 1)], 0.0)

    def state(self, t) -> np.ndarray:
        """Exact state at times ``t`` (array of shape ``t.shape + (2,)``)."""
        t = np.asarray(t, dtype=float)
        # states at the arc boundaries, then one partial arc from the last boundary
        b1, b2 = [float(self.x0[0])], [float(self.x0[1])]
        for a, b, u in zip(self.starts, self.ends, self.levels):
            y1, y2 = propagate_arc(self.omega, b1[-1], b2[-1], u, b - a)
            b1.append(float(y1)), b2.append(float(y2))
        bounds = np.concatenate([[0.0], self.ends]) if self.ends.size else np.array([0.0])
        k = np.clip(np.searchsorted(bounds, t, side="right") - 1, 0, bounds.size - 1)
        lv = np.concatenate([self.levels, [0.0]])[k]
        y1, y2 = propagate_arc(self.omega, np.array(b1)[k], np.array(b2)[k], lv,
                               np.maximum(t - bounds[k], 0.0))
        return np.stack([y1, y2], axis=-1)

    def to_dict(self) -> dict:
        """The plan as plain data (the CLI's JSON)."""
        fin = self.final_state if self.exists else np.array([np.nan, np.nan])
        return {
            "omega": self.omega, "x0": [float(v) for v in self.x0], "bound": self.bound,
            "horizon": self.horizon, "exists": self.exists, "message": self.message,
            "kind": self.kind, "fuel": self.fuel, "infimum_fuel": self.infimum_fuel,
            "final_time": self.final_time, "minimum_time": self.minimum_time,
            "strokes": self.strokes,
            "arcs": [{"start": a, "end": b, "level": u} for a, b, u in self.arcs],
            "switch_times": [float(v) for v in self.switch_times],
            "final_state": [float(v) for v in fin],
            "terminal_error": self.terminal_error,
            "costate": {k: float(v) for k, v in self.costate.items()},
        }


def make_plan(omega, x0, starts, ends, levels, **info) -> Plan:
    """Build a :class:`Plan` from arcs (validated and normalised by :func:`normalise_arcs`).

    ``info`` are the optional fields of :class:`Plan` (``bound``, ``horizon``, ``exists``,
    ``message``, ``kind``, ``minimum_time``, ``infimum_fuel``, ``costate``).
    """
    w = check_omega(omega)
    x = check_state("x0", x0)
    s, e, u = normalise_arcs(starts, ends, levels)
    return Plan(omega=w, x0=_frozen(x), starts=_frozen(s), ends=_frozen(e),
                levels=_frozen(u), **info)


def plan_from_arcs(omega, x0, arcs, **info) -> Plan:
    """A :class:`Plan` from a sequence of ``(start, end, level)`` (e.g. from a solver)."""
    arcs = list(arcs)
    if not arcs:
        return make_plan(omega, x0, [], [], [], **info)
    try:
        s, e, u = (list(c) for c in zip(*arcs))
    except (TypeError, ValueError) as exc:
        raise InputError("arcs", "(start, end, level) triples", arcs) from exc
    return make_plan(omega, x0, s, e, u, **info)


def plan_from_zoh(omega, x0, dt: float, u, **info) -> Plan:
    """A :class:`Plan` from a zero-order-hold control ``u[k]`` on ``[k dt, (k+1) dt)``."""
    dt = check_bound(dt, "dt")
    u = np.asarray(u, dtype=float).reshape(-1)
    t = dt * np.arange(u.size + 1)
    return make_plan(omega, x0, t[:-1], t[1:], u, **info)


def no_minimum_plan(omega: float, x0, message: str, **info) -> Plan:
    """The result where no minimum exists (no arcs, ``exists=False``)."""
    return make_plan(omega, x0, [], [], [], exists=False, message=message, **info)
