"""Minimum times: IMSC with (5.23), IMSC with allocated bounds, and the coupled problem
with a certificate that a shorter horizon is infeasible (issue 10, sect. 2).

* **IMSC** cannot arrive before ``max_r T_min,r(Nhat_r)`` (each mode's closed-form
  minimum time, :func:`~imsc_opt.minfuel.synthesis.modal_minimum_time`).
* **IMSC allocated**: the least such time over the bounds ``Nhat`` of the polytope
  ``|C^-1| Nhat <= M`` (:mod:`~imsc_opt.anatomy.allocation`): ``tau`` is reachable iff
  ``|C^-1| Nreq(tau) <= M`` with ``Nreq_r(tau)`` the least bound of mode ``r`` for ``tau``
  (:func:`~imsc_opt.anatomy.allocation.required_bound`), a monotone test: bisection.
  Global (the test is exact up to the bisection's tolerance).  Such a design respects
  every ``|F_i| <= M_i``, so it is a feasible control of the coupled problem: ``global
  <= imsc_allocated``.
* **Global** (coupled problem (5.1-5.4)): first the horizon where the scaled
  feasibility LP (:func:`~imsc_opt.optimum.box_lp.scaled_feasibility_lp`) on
  :data:`FARKAS_STEPS` steps reaches ``s* = 1 -`` :data:`SHRINK_T` (Brent); then ``T_up``
  by bisection on the feasibility of the :data:`TIME_STEPS`-step box LP without box rows
  (margin :data:`SHRINK_T`, solved by :data:`FINE_METHOD`), from a bracket
  :data:`FINE_GAPS` below the coarse time, to :data:`FINE_RTOL`.  A horizon counts as
  feasible only when its LP control, corrected exactly to rest, is checked against every
  ``|F_i| <= M_i`` (:func:`~imsc_opt.anatomy.box.corrected_upper`): ``T_up`` is proven
  feasible.  **Lower**: at ``T_lo < T_up`` a Farkas vector ``nu`` with

      phi_0(nu) = nu . d - sum_i M_i int_0^T |g_i(t)| dt > 0

  proves infeasibility (any admissible control reaching rest gives ``nu . d = -int g . u
  <= sum_i M_i int |g_i|``).  ``nu`` is the multiplier of the scaled feasibility LP
  (:func:`~imsc_opt.optimum.box_lp.scaled_feasibility_lp`) and ``int |g_i|`` is bounded
  above rigorously (:func:`~imsc_opt.optimum.integrals.excess_upper`, ``w = 0``).
  ``T_lo = T_up (1 - delta)`` for increasing ``delta`` until proven, then a few bisection
  steps between the proven infeasible and the largest tried horizon.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError

__all__ = ["MinimumTimes", "Farkas", "imsc_minimum_time", "allocated_minimum_time",
           "farkas_certificate", "infeasibility_proof", "global_minimum_time",
           "minimum_times"]

#: Relative shrink of the bounds at ``T_up`` (room for the exact correction).
SHRINK_T = 1e-6
#: Steps of the fine feasibility LPs (the upper bound).
TIME_STEPS = 1000
#: Relative width of the fine bisection bracket of ``T_up``.
FINE_RTOL = 1e-6
#: Relative distances below the coarse minimum time tried, in turn, for the infeasible
#: end of the fine bracket (on the atlas' 30 grid designs the fine time was 1e-5 to 3e-5
#: below the coarse one: a first bracket of 1e-4 halves the bisection, against 5e-3;
#: each infeasible fine LP near the minimum time is the expensive kind).
FINE_GAPS = (1e-4, 5e-3, 0.1)
#: HiGHS method of the fine feasibility LPs
#: (:func:`~imsc_opt.optimum.box_lp.solve_box_lp`): the interior point method, whose
#: infeasibility verdicts near the minimum time take 0.2-0.3 s where the dual simplex
#: took up to 26 s.  A wrong verdict could only loosen ``T_up``: every horizon called
#: feasible is proven so by the exact correction, and ``T_lo`` by its own certificate.
FINE_METHOD = "highs-ipm"
#: Steps of the scaled feasibility LP (coarse search and the Farkas multiplier; the
#: certificate is evaluated in continuous time, so the grid only affects its tightness).
FARKAS_STEPS = 200
#: Relative gaps ``delta`` tried for the Farkas horizon ``T_up (1 - delta)``.
DELTAS = (1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3)
#: Interpolation error target of ``phi_0``, relative to the absolute value of ``nu @ d``.
PHI_TOL = 1e-9


@dataclass(frozen=True)
class Farkas:
    """A proof that horizon ``T`` is infeasible.

    Attributes
    ----------
    T : float
    nu : ndarray
    linear : float
        ``nu . d``.
    penalty_upper : float
        Proven upper bound of ``sum_i M_i int |g_i|``.
    phi0_lower : float
        ``linear - penalty_upper`` (``> 0``: infeasible).
    proven : bool
    cells : int
    """

    T: float
    nu: np.ndarray
    linear: float
    penalty_upper: float
    phi0_lower: float
    proven: bool
    cells: int


@dataclass(frozen=True)
class MinimumTimes:
    """The minimum times (s) of the module docstring.

    Attributes
    ----------
    imsc : float
    imsc_allocated : float
    allocated_bounds : tuple of float
    global_ : float
        Proven feasible (corrected control at rest, bounds respected).
    global_lower : float or None
        Proven infeasible (Farkas), None if no certificate was found.
    farkas : Farkas or None
    global_fuel : float
        Fuel of the feasible control at ``global_``.
    certified : bool
        (Property.)  ``[global_lower, global_]`` is proven (Farkas below, a feasible
        control above) and its relative width :attr:`global_width` is at most
        :data:`~imsc_opt.optimum.certificate.CERT_TOL`, the fuel certificates'
        threshold; False: a proven bracket only (or, without ``global_lower``, an upper
        bound).
    """

    imsc: float
    imsc_allocated: float
    allocated_bounds: tuple
    global_: float
    global_lower: float | None
    farkas: Farkas | None
    global_fuel: float

    @property
    def global_width(self) -> float | None:
        """``(global_ - global_lower) / global_`` (None without ``global_lower``)."""
        if self.global_ == 0.0:          # already at rest: exactly 0
            return 0.0
        if self.global_lower is None:
            return None
        return (self.global_ - self.global_lower) / self.global_ if self.global_ else 0.0

    @property
    def certified(self) -> bool:
        from imsc_opt.optimum.certificate import CERT_TOL

        w = self.global_width
        return bool(w is not None and 0.0 <= w <= CERT_TOL)


def imsc_minimum_time(omega, X, Nhat) -> float:
    """``max_r T_min,r(Nhat_r)`` over the excited modes."""
    from imsc_opt.minfuel.synthesis import modal_minimum_time

    ts = [modal_minimum_time(w, x, n) for w, x, n in zip(omega, np.asarray(X, float), Nhat)
          if np.any(np.asarray(x) != 0)]
    return float(max(ts, default=0.0))


def allocated_minimum_time(omega, X, C, M, rtol: float = 1e-7) -> tuple[float, np.ndarray]:
    """Least IMSC minimum time over the polytope ``|C^-1| Nhat <= M`` (module docstring);
    returns ``(tau, Nhat)`` with ``Nhat`` in the polytope and ``imsc_minimum_time(Nhat)
    <= tau``."""
    from imsc_opt.anatomy.allocation import required_bound
    from imsc_opt.minfuel.bounds import modal_bounds

    X = np.asarray(X, float).reshape(-1, 2)
    Ci = np.abs(np.linalg.inv(np.asarray(C, float)))
    M = np.asarray(M, float)

    def req(tau):
        return np.array([required_bound(w, x, tau) for w, x in zip(omega, X)])

    def ok(tau):
        return bool(np.all(Ci @ req(tau) <= M))

    b = modal_bounds(C, M, omega=omega).Nhat
    lam = float(np.min(M / np.maximum(Ci @ b, 1e-300)))
    hi = imsc_minimum_time(omega, X, lam * b)
    if hi == 0.0:
        return 0.0, np.zeros(len(omega))
    while not ok(hi):                       # rounding of required_bound
        hi *= 1 + 1e-6
    lo = 0.0
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return float(hi), req(hi)


def farkas_certificate(problem, nu) -> Farkas:
    """Evaluate ``phi_0(nu)`` rigorously at ``problem.T`` (module docstring); also tries
    ``-nu`` and keeps the larger lower bound."""
    from imsc_opt.optimum.integrals import (
        curvature_bound,
        excess_upper,
        free_terminal_offset,
        switching_values,
    )

    nu = np.asarray(nu, float).reshape(-1)
    T = problem.T
    d = free_terminal_offset(problem)
    G2 = curvature_bound(problem, nu)
    M = problem.bounds
    lin = float(nu @ d)
    need = float(M @ G2) * T**3 / (8 * PHI_TOL * max(abs(lin), 1e-300))
    P = int(min(max(1000, np.ceil(np.sqrt(need))), 400_000))
    t = np.linspace(0.0, T, P + 1)
    g = switching_values(problem, nu, t)
    eb = excess_upper(g[:-1], g[1:], np.diff(t), G2, 0.0)
    pen = float(M @ eb.upper)
    eps = float(np.finfo(float).eps)
    margin = 16 * eps * (abs(lin) + P * pen)
    best = max(lin, -lin) - pen - margin     # phi_0(-nu): same penalty, opposite linear
    v = nu if lin >= 0 else -nu
    return Farkas(T=float(T), nu=v, linear=abs(lin), penalty_upper=pen,
                  phi0_lower=float(best), proven=bool(best > 0), cells=P)


def infeasibility_proof(problem, T: float) -> tuple[float, Farkas]:
    """``(s*, Farkas)`` at horizon ``T``: the scaled feasibility LP on
    :data:`FARKAS_STEPS` steps and its multiplier's :func:`farkas_certificate`.
    ``Farkas.proven`` proves ``T`` infeasible for the coupled problem (5.1-5.4): its
    minimum time exceeds ``T``.  (With ``s* <= 1`` a ZOH control within the bounds
    reaches the target by ``T`` and no proof can exist.)"""
    from imsc_opt.optimum.box_lp import scaled_feasibility_lp

    p = problem.with_horizon(T)
    s, nu = scaled_feasibility_lp(p, FARKAS_STEPS)
    return float(s), farkas_certificate(p, nu)


def global_minimum_time(problem, steps: int = TIME_STEPS, hint: float | None = None,
                        bisections: int = 6):
    """``(T_up, fuel at T_up, T_lo or None, Farkas or None)`` (module docstring).

    ``T_up`` solves ``s*(T) = 1 - SHRINK_T`` for the scaled feasibility LP (Brent; ``s*``
    decreases with ``T``), starting from ``hint`` (a feasible horizon, e.g. the
    allocated IMSC minimum time) or the problem's horizon.
    """
    from scipy.optimize import brentq

    from imsc_opt.anatomy.box import corrected_upper
    from imsc_opt.errors import SolverError
    from imsc_opt.optimum.box_lp import scaled_feasibility_lp, solve_box_lp
    from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError

    if not np.any(problem.x0 != problem.target):
        return 0.0, 0.0, None, None
    goal = 1.0 - SHRINK_T
    none = np.zeros((0, problem.m))

    def f(T):       # coarse: the scaled LP on FARKAS_STEPS steps
        return scaled_feasibility_lp(problem.with_horizon(T), FARKAS_STEPS)[0] - goal

    hi = float(hint) if hint else problem.T
    for _ in range(60):
        if f(hi) <= 0:
            break
        hi *= 2.0
    else:
        raise InputError("problem", "a target reachable in finite time", hi)
    lo = 0.5 * hi
    while f(lo) <= 0 and lo > 1e-12 * hi:
        hi, lo = lo, 0.5 * lo
    coarse = brentq(f, lo, hi, xtol=1e-9 * hi, rtol=1e-9)
    while f(coarse) > 0:
        coarse *= 1 + 1e-9
    # fine: bisection on the feasibility of the min-fuel LP on `steps` steps (its grid
    # contains the coarse one when FARKAS_STEPS divides steps, so T_fine <= coarse)

    def solve(T):
        """The exactly corrected feasible control at ``T``, or None (LP infeasible,
        not solved, or no feasible correction: ``T`` is then not proven feasible)."""
        p = problem.with_horizon(T)
        try:
            lp = solve_box_lp(p, steps, none, np.zeros(0), shrink=SHRINK_T,
                              method=FINE_METHOD)
        except (InfeasibleHorizonError, SolverError):
            return None
        up = corrected_upper(p, lp.u, lp.h, none, np.zeros(0))
        return up if up.feasible else None

    b = coarse
    up = solve(b)
    for _ in range(20):
        if up is not None:
            break
        b *= 1.001
        up = solve(b)
    else:
        raise SolverError(f"no exactly corrected {steps}-step control near the coarse "
                          f"minimum time {coarse:.9g} s")
    a = 0.0
    for gap in FINE_GAPS:          # the fine time is within ~2e-5 of the coarse one
        trial = b * (1 - gap)
        first = solve(trial)
        if first is None:
            a = trial
            break
        b, up = trial, first
    while b - a > FINE_RTOL * b:
        mid = 0.5 * (a + b)
        um = solve(mid)
        if um is None:
            a = mid
        else:
            b, up = mid, um
    T_up = b
    best, tried = None, T_up
    for dl in DELTAS:
        T_lo = T_up * (1 - dl)
        _, fk = infeasibility_proof(problem, T_lo)
        if fk.proven:
            best = fk
            break
        tried = T_lo
    if best is not None:
        for _ in range(bisections):
            T_mid = 0.5 * (best.T + tried)
            _, fk = infeasibility_proof(problem, T_mid)
            if fk.proven:
                best = fk
            else:
                tried = T_mid
    return float(T_up), float(up.fuel), (best.T if best else None), best


_ALLOCATED: dict = {}
_GLOBAL: dict = {}


def _key(*items) -> tuple:
    """A hashable key of arrays and numbers (arrays by dtype, shape and bytes); the
    caches are cleared when they grow past 256 entries."""
    for cache in (_ALLOCATED, _GLOBAL):
        if len(cache) > 256:
            cache.clear()
    out = []
    for x in items:
        if isinstance(x, np.ndarray) or isinstance(x, (list, tuple)):
            a = np.asarray(x, dtype=float)
            out.append((a.shape, a.tobytes()))
        else:
            out.append(x)
    return tuple(out)


def minimum_times(omega, X, C, M, Nhat, problem, steps: int = TIME_STEPS) -> MinimumTimes:
    """All minimum times of the module docstring for one case (the allocated and the
    global one remembered per process by the bounds, ``C`` and the problem without its
    horizon, on which they do not depend)."""
    if np.asarray(C).shape[0] != np.asarray(C).shape[1]:
        raise InputError("C", "a square mode participation matrix", np.shape(C))
    t_imsc = imsc_minimum_time(omega, X, Nhat)
    # the allocated and the global minimum time depend on the bounds, not on the horizon
    # (the global search starts from the allocated time, not from ``problem.T``): an atlas
    # asks for them at every horizon of a grid, so they are remembered per process
    key = _key(omega, X, C, M)
    if key not in _ALLOCATED:
        _ALLOCATED[key] = allocated_minimum_time(omega, X, C, M)
    t_al, b_al = _ALLOCATED[key]
    gkey = _key(problem.A, problem.B, problem.x0, problem.bounds, problem.weights,
                problem.target, steps, t_al, None if t_al else problem.T)
    if gkey not in _GLOBAL:
        _GLOBAL[gkey] = global_minimum_time(problem, steps, hint=t_al)
    T_up, fuel, T_lo, f = _GLOBAL[gkey]
    return MinimumTimes(imsc=t_imsc, imsc_allocated=t_al,
                        allocated_bounds=tuple(float(v) for v in b_al), global_=T_up,
                        global_lower=T_lo, farkas=f, global_fuel=fuel)
