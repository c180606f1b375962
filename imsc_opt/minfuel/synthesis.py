"""Actuator forces from modal minimum-fuel plans (2.75) and the whole-case design (Ch. V.2).

The modal plans are piecewise constant, so the actuator forces ``F = C^-1 N`` (2.75) are
piecewise constant between the union of all the plans' switch times: the synthesis is
exact on that grid, and so are the actuator fuel ``int sum_i |F_i| dt`` and the peak
forces.  The design premise of Ch. V.2 is *simultaneous arrival*: every controlled mode
is at rest by a common final time ``T`` (each mode's fixed-time optimum for ``T``; a mode
may reach rest earlier when that is cheaper, and then stays at rest).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.minfuel.bounds import ModalBounds, modal_bounds
from imsc_opt.minfuel.plan import Plan, check_bound, check_horizon, make_plan
from imsc_opt.results import Result


@dataclass(frozen=True)
class Synthesis:
    """Actuator forces synthesised from modal plans.

    Attributes
    ----------
    times : ndarray, shape (K+1,)
        Breakpoints: 0, every switch time of every plan, the last final time.
    modal_force : ndarray, shape (c, K)
        ``N_r`` on each interval ``[times[k], times[k+1])``.
    actuator_force : ndarray, shape (c, K)
        ``F = C^-1 N`` (2.75) on each interval.
    modal_fuel : ndarray, shape (c,)
        ``int |N_r| dt``.
    actuator_fuel : ndarray, shape (c,)
        ``int |F_i| dt`` of each actuator.
    fuel : float
        ``int sum_i |F_i| dt``, the global fuel (5.3) actually used.
    peak_force, peak_ratio : ndarray, shape (c,)
        ``max |F_i|`` and ``max |F_i| / M_i``.
    within_bounds : ndarray of bool, shape (c,)
        ``|F_i| <= M_i`` throughout (relative slack 1e-12).
    max_sum_force : float
        ``max_t sum_i |F_i(t)|``.
    sum_bound : float
        ``sum_i M_i``, guaranteed by (5.22) for ``max_sum_force``.
    final_time : float
        Time by which every mode is at rest.
    """

    times: np.ndarray
    modal_force: np.ndarray
    actuator_force: np.ndarray
    modal_fuel: np.ndarray
    actuator_fuel: np.ndarray
    fuel: float
    peak_force: np.ndarray
    peak_ratio: np.ndarray
    within_bounds: np.ndarray
    max_sum_force: float
    sum_bound: float
    final_time: float

    @property
    def all_within_bounds(self) -> bool:
        """Whether every individual actuator bound ``|F_i| <= M_i`` (5.4) holds."""
        return bool(np.all(self.within_bounds))

    @property
    def sum_bound_holds(self) -> bool:
        return bool(self.max_sum_force <= self.sum_bound * (1 + 1e-12))

    def force_at(self, t) -> np.ndarray:
        """Actuator forces at times ``t`` (shape ``(c,) + t.shape``; 0 after the end)."""
        t = np.asarray(t, dtype=float)
        k = np.searchsorted(self.times, t, side="right") - 1
        inside = (k >= 0) & (k < self.actuator_force.shape[1])
        kk = np.clip(k, 0, max(self.actuator_force.shape[1] - 1, 0))
        if self.actuator_force.shape[1] == 0:
            return np.zeros((self.actuator_force.shape[0],) + t.shape)
        return np.where(inside, self.actuator_force[:, kk], 0.0)


def synthesise(plans, C, M) -> Synthesis:
    """Exact actuator forces ``F = C^-1 N`` (2.75) of modal plans on their common grid.

    Parameters
    ----------
    plans : sequence of Plan
        One plan per controlled mode, in the order of the rows of ``C``.
    C : array_like, shape (c, c)
        Mode participation matrix ``U_C^T B``.
    M : float or array_like
        Actuator bounds ``M_i`` (one for all, or one per actuator), for the peak ratios.
    """
    C = np.asarray(C, dtype=float)
    plans = list(plans)
    c = C.shape[0]
    if C.shape != (c, c) or len(plans) != c:
        raise InputError("plans", f"one plan per row of C ({c})", len(plans))
    Mv = np.broadcast_to(np.asarray(M, dtype=float), (c,)).astype(float)
    if not np.all(Mv > 0):
        raise InputError("M", "positive actuator bounds", M)
    for p in plans:
        if not p.exists:
            raise InputError("plans", "plans that exist (give a horizon)", p.message)
    edges = [np.zeros(1)] + [np.concatenate([p.starts, p.ends]) for p in plans]
    times = np.unique(np.concatenate(edges))
    mid = 0.5 * (times[:-1] + times[1:])
    Nm = np.array([p.control(mid) for p in plans]).reshape(c, mid.size)
    F = np.linalg.solve(C, Nm) if mid.size else np.zeros((c, 0))
    dt = np.diff(times)
    af = np.abs(F) @ dt if mid.size else np.zeros(c)
    peak = np.abs(F).max(axis=1) if mid.size else np.zeros(c)
    ratio = peak / Mv
    return Synthesis(times=times, modal_force=Nm, actuator_force=F,
                     modal_fuel=np.array([p.fuel for p in plans]), actuator_fuel=af,
                     fuel=float(af.sum()), peak_force=peak, peak_ratio=ratio,
                     within_bounds=ratio <= 1.0 + 1e-12,
                     max_sum_force=float(np.abs(F).sum(axis=0).max()) if mid.size else 0.0,
                     sum_bound=float(Mv.sum()), final_time=float(times[-1]))


def modal_plan(omega, x0, bound, horizon=None, strokes=None) -> Plan:
    """Minimum-fuel plan of one mode: rigid (``omega = 0``) or elastic (dispatcher)."""
    from imsc_opt.minfuel.elastic import elastic_plan
    from imsc_opt.minfuel.rigid import rigid_plan

    if float(omega) == 0.0:
        if strokes is not None:
            raise InputError("strokes", "stroke counts for elastic modes only (omega > 0)")
        return rigid_plan(x0, bound, horizon)
    return elastic_plan(x0, omega, bound, horizon, strokes)


def modal_minimum_time(omega, x0, bound) -> float:
    """Minimum time to rest of one mode (C1.5, C1.6 or the oscillator's time-optimal).

    A pure function of four numbers, remembered per process (the gap atlas asks for the
    same modes' minimum times at every horizon of a design, and again inside the
    design)."""
    x = np.asarray(x0, dtype=float).reshape(-1)
    return _modal_minimum_time(float(omega), float(x[0]), float(x[1]), float(bound))


@lru_cache(maxsize=65536)
def _modal_minimum_time(omega: float, x1: float, x2: float, bound: float) -> float:
    from imsc_opt.minfuel.elastic import elastic_minimum_time
    from imsc_opt.minfuel.rigid import rigid_minimum_time

    if omega == 0.0:
        return float(rigid_minimum_time(x1, x2, bound))
    return float(elastic_minimum_time(x1, x2, omega, bound))


@dataclass(frozen=True, repr=False)
class CaseDesign(Result):
    """Minimum-fuel IMSC design of a whole case with simultaneous arrival.

    Attributes
    ----------
    case : str
    omega : ndarray
        Frequencies of the controlled modes.
    x0 : ndarray, shape (c, 2)
        Modal initial states ``[xi, xi']``.
    bounds : ModalBounds
        ``Nhat_r`` and the norms of ``C`` (5.17-5.23).
    horizon : float
        The common final time ``T``.
    minimum_time : ndarray
        Each mode's minimum time; ``T`` must be at least their maximum.
    plans : tuple of Plan
    synthesis : Synthesis
    """

    _summary = (("case", "case", ""), ("horizon", "horizon", "s"),
                ("fuel", "fuel", "lbf s"), ("modal_fuel", "modal_fuel", "lbf s"),
                ("minimum_time", "minimum_time", "s"))

    case: str
    omega: np.ndarray
    x0: np.ndarray
    bounds: ModalBounds
    horizon: float
    minimum_time: np.ndarray
    plans: tuple
    synthesis: Synthesis

    @property
    def fuel(self) -> float:
        """Actuator fuel ``int sum |F_i| dt`` actually used."""
        return self.synthesis.fuel

    @property
    def modal_fuel(self) -> float:
        return float(sum(p.fuel for p in self.plans))

    @property
    def infimum_fuel(self) -> float:
        """Sum of the modal infima (``r0 w``, ``|xi0'|``): no design can use less modal fuel."""
        return float(sum(p.infimum_fuel if np.isfinite(p.infimum_fuel) else 0.0
                         for p in self.plans))

    @property
    def max_terminal_error(self) -> float:
        return float(max(p.terminal_error for p in self.plans))


def design_modes(omega, x0, C, M, horizon=None, weights=None, case: str = "") -> CaseDesign:
    """Simultaneous-arrival design from modal data (no structure needed).

    Parameters
    ----------
    omega : array_like, shape (c,)
        Controlled frequencies (0 for rigid-body modes).
    x0 : array_like, shape (c, 2)
        Modal initial states.
    C : array_like, shape (c, c)
        Mode participation matrix.
    M : float or array_like
        Actuator bounds.
    horizon : float, optional
        Common final time; default the largest modal minimum time (the "minimum upper
        bound" of (5.55)).  Below it: an :class:`InputError` stating it.
    weights : array_like, optional
        ``a_r`` (default 5.18, 5.19).
    """
    w = np.asarray(omega, dtype=float).reshape(-1)
    X = np.asarray(x0, dtype=float).reshape(-1, 2)
    if X.shape[0] != w.size:
        raise InputError("x0", f"{w.size} modal initial states (one per mode)", X.shape)
    if not np.all(np.isfinite(X)):
        raise InputError("x0", "finite modal initial states", X)
    b = modal_bounds(C, M, weights=weights, omega=w)
    rest = ~np.any(X != 0, axis=1)
    for r in np.flatnonzero(~rest & (b.Nhat <= 0)):
        raise InputError("weights", f"a positive weight for excited mode {r + 1}", b.weights)
    tmin = np.array([0.0 if rest[r] else modal_minimum_time(w[r], X[r], b.Nhat[r])
                     for r in range(w.size)])
    tmax = float(tmin.max()) if tmin.size else 0.0
    if horizon is None:
        T = tmax
    else:
        T = check_horizon(horizon)
        if not np.isfinite(T):
            raise InputError("horizon", "a finite common final time (simultaneous arrival)")
        if T < tmax * (1 - 1e-12):
            r = int(np.argmax(tmin))
            raise InputError("horizon", f"at least the minimum time {tmax:.12g} s of mode "
                             f"{r + 1} (the minimum upper bound of 5.55)", T)
        T = max(T, tmax)
    plans = []
    for r in range(w.size):
        if rest[r]:
            plans.append(make_plan(w[r], X[r], [], [], [], bound=float(b.Nhat[r]),
                                   horizon=T, kind="at rest", message="not excited",
                                   minimum_time=0.0, infimum_fuel=0.0))
        else:
            plans.append(modal_plan(w[r], X[r], check_bound(b.Nhat[r], "Nhat"),
                                    T))
    syn = synthesise(plans, b.C, b.M)
    return CaseDesign(case=case, omega=w, x0=X, bounds=b, horizon=T, minimum_time=tmin,
                      plans=tuple(plans), synthesis=syn)


def design_case(case=None, bound=None, horizon="case", weights=None, setup=None) -> CaseDesign:
    """Minimum-fuel design of a packaged or user case (default: the Ch. VI case).

    Parameters
    ----------
    case : Case, str or path-like, optional
        Any form :func:`~imsc_opt.cases.load_case` accepts (``"ch6"``, a ``Case``, the
        path of a case file).
    bound : float or array_like, optional
        Actuator bounds ``M_i`` (Ch. VI uses 100, 180 and 200 for every actuator); default
        the case's ``[actuators] bounds``.
    horizon : float, "case" or None
        Common final time: ``"case"`` (default) uses the case's ``[minfuel] horizon``
        (Ch. VI: 5 s, the LQR simulation time) or the largest modal minimum time if that
        is longer; None uses the largest modal minimum time.
    weights : array_like, optional
    setup : ControlSetup, optional
        A precomputed setup (skips the modal analysis).
    """
    from imsc_opt.control_setup import control_setup

    s = setup if setup is not None else control_setup(case)
    c = s.c
    if bound is None:
        bound = list(s.case.bounds(c))
    X = np.column_stack([s.initial.displacement[:c], s.initial.velocity[:c]])
    if isinstance(horizon, str):
        if horizon != "case":
            raise InputError("horizon", "a number, 'case' or none", horizon)
        first = design_modes(s.omega_controlled, X, s.C, bound, None, weights, s.case.name)
        T = max(float(s.case.minfuel_horizon), first.horizon)  # the case's [minfuel] horizon
        return design_modes(s.omega_controlled, X, s.C, bound, T, weights, s.case.name)
    return design_modes(s.omega_controlled, X, s.C, bound, horizon, weights, s.case.name)
