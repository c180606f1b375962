"""Optimally allocated modal bounds for the closed-form IMSC design (issue 10, sect. 1).

(5.23) splits ``sum_i M_i / ||C^-1||_1`` among the modes, which guarantees only
``sum_i |F_i| <= sum_i M_i``.  Here the bounds are chosen in the polytope

    P = { Nhat >= 0 :  sum_r |(C^-1)_ir| Nhat_r <= M_i  for every actuator i },

which guarantees ``|F_i| = |sum_r (C^-1)_ir N_r| <= M_i`` for *any* modal plans within
their bounds, and mode ``r`` must reach rest by ``T``: ``Nhat_r >= Nreq_r(T)``, the least
bound whose minimum time (:func:`~imsc_opt.minfuel.synthesis.modal_minimum_time`) is
``T`` (by bisection; the minimum time decreases with the bound, as the state scales with
it).

**Objective.**  The actuator fuel of the closed-form design, ``J_imsc(Nhat) = sum_i int
|(C^-1 N(t))_i| dt`` with ``N_r`` the closed-form modal plans (:func:`~imsc_opt.minfuel.
synthesis.modal_plan`, :func:`~imsc_opt.minfuel.synthesis.synthesise`).  It is bounded
above by the separable ``U(Nhat) = sum_r a_r J_r(Nhat_r)``, ``a_r = sum_i |(C^-1)_ir|``
(triangle inequality), with ``J_r`` the modal minimum fuel.  Each ``J_r`` is decreasing
in its bound (a larger bound admits every plan of a smaller one) and, **measured** on the
closed forms (:func:`convexity`, second differences on a grid), convex; a separable
convex function over a polytope has every local minimum global, so the minimiser of
``U`` found by SLSQP is global *for U* when the measurement says convex.  ``J_imsc``
itself is not separable (the modes' forces cancel or add in each actuator); it is
minimised locally from the minimiser of ``U`` and from (5.23) scaled into ``P`` (SLSQP)
and the best is kept: that optimum is **not** proven global (:attr:`Allocation.global_`).

**What is determined.**  ``J_imsc`` is flat near its minimum: local minima from the
different starts agree to about 3e-7 of the fuel on ch6 while their bounds differ by up
to 27 %.  So the minimiser is not unique, and only the fuel is reported as a result, to
the digits the local minima agree on (:attr:`Allocation.fuel_digits`,
:func:`stable_digits`); ``bounds`` is one minimiser.  The search runs with BLAS
limited to one thread (:func:`imsc_opt.threads.single_thread_blas`): SLSQP's linear algebra rounds
differently with the thread count, and on a flat objective that moved the printed
minimiser; pinned, the same inputs give the same bounds bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.threads import single_thread_blas

__all__ = ["Allocation", "Convexity", "required_bound", "convexity", "allocate",
           "design_fuel", "audited_design_fuel", "stable_digits"]

#: Grid points of the convexity measurement per mode.
CONVEXITY_POINTS = 25
#: Safety factor of :func:`stable_digits` over the measured spread of the local minima
#: (two starts cannot show the whole spread: across starts and thread counts it was
#: 1.1e-6 of the fuel on ch6 where two starts showed 2.7e-7).
SPREAD_FACTOR = 10.0
#: Most digits :func:`stable_digits` reports (SLSQP's ``ftol`` is 1e-12).
MAX_DIGITS = 12
def stable_digits(spread: float) -> int:
    """Significant digits of a minimum whose local minimisations agree to the relative
    ``spread``: those that :data:`SPREAD_FACTOR` times the spread leaves unchanged, from
    1 to :data:`MAX_DIGITS`."""
    rel = max(SPREAD_FACTOR * abs(float(spread)), 10.0 ** -MAX_DIGITS)
    return int(min(MAX_DIGITS, max(1, np.floor(-np.log10(rel)))))


@dataclass(frozen=True)
class Convexity:
    """Measured shape of ``J_r(N)`` on ``[Nreq_r(T), Nmax_r]`` (uniform grid).

    Attributes
    ----------
    decreasing : bool
        Every first difference ``<= 1e-9`` of ``J_r`` (rounding).
    convex : bool
        Every second difference ``>= -1e-9 * max J_r``.
    min_second_difference : float
        The smallest second difference relative to ``max J_r`` over the excited modes.
    points : int
    """

    decreasing: bool
    convex: bool
    min_second_difference: float
    points: int


@dataclass(frozen=True)
class Allocation:
    """Allocated modal bounds and the closed-form design's fuel with them.

    Attributes
    ----------
    bounds : tuple of float
        ``Nhat`` (in ``P``; 0 for modes at rest).
    fuel : float
        ``J_imsc_allocated``: actuator fuel of the closed-form design with ``bounds``.
    separable_bound : float
        ``U`` at its minimiser (an upper bound of ``J_imsc`` there).
    fuel_5_23 : float
        ``J_imsc`` with (5.23) and the default weights (5.18, 5.19): the published design
        (nan where a mode could not reach rest by ``T``).
    fuel_5_23_equal : float
        ``J_imsc`` with (5.23) and equal weights ``a_r = 1/c`` (nan likewise).
    max_force_ratio : float
        ``max |F_i| / M_i`` of the allocated design (``<= 1`` by construction).
    convexity : Convexity
    global_ : bool
        Always False for ``J_imsc`` (see the module docstring); True would need a proof.
    separable_global : bool
        The minimiser of ``U`` is global (measured convexity).
    message : str
    fuel_spread : float
        Relative spread of the local minima of ``J_imsc`` from the starts.
    fuel_digits : int
        Significant digits of ``fuel`` that are determined (:func:`stable_digits`).
    minimiser_unique : bool
        Always False: uniqueness is not established and, the objective being flat, not
        expected (on ch6 bounds 27 % apart give fuels within 3e-7); ``bounds`` is one
        minimiser.
    deterministic : bool
        The search ran with BLAS limited to one thread
        (:func:`imsc_opt.threads.single_thread_blas`).
    """

    bounds: tuple
    fuel: float
    separable_bound: float
    fuel_5_23: float
    fuel_5_23_equal: float
    max_force_ratio: float
    convexity: Convexity
    global_: bool
    separable_global: bool
    message: str
    fuel_spread: float = 0.0
    fuel_digits: int = MAX_DIGITS
    minimiser_unique: bool = False
    deterministic: bool = False


def _plan(w, x, N, T, memo: dict | None = None):
    """The closed-form modal plan (:func:`~imsc_opt.minfuel.synthesis.modal_plan`),
    remembered in ``memo`` by its exact arguments: a finite-difference gradient of the
    allocation moves one mode's bound at a time, so the other modes' plans repeat."""
    from imsc_opt.minfuel.synthesis import modal_plan

    if memo is None:
        return modal_plan(w, x, float(N), T)
    key = (float(w), tuple(np.asarray(x, float).ravel()), float(N), float(T))
    if key not in memo:
        memo[key] = modal_plan(w, x, float(N), T)
    return memo[key]


def _modal_fuel(w, x, N, T, memo: dict | None = None) -> float:
    return float(_plan(w, x, N, T, memo).fuel)


def required_bound(w: float, x, T: float, rtol: float = 1e-10) -> float:
    """The least bound ``N`` with ``T_min(x, N) <= T`` (Brent on ``log N``; ``T_min``
    is continuous and decreasing in ``N``, the state scaling with the bound).  Returned
    rounded up (``T_min(x, N) <= T`` checked)."""
    from scipy.optimize import brentq

    from imsc_opt.minfuel.synthesis import modal_minimum_time

    x = np.asarray(x, float)
    if not np.any(x != 0):
        return 0.0
    if not T > 0:
        raise InputError("horizon", "a positive horizon", T)

    def f(s):
        return modal_minimum_time(w, x, float(np.exp(s))) - T

    a, b = 0.0, 0.0
    while f(b) > 0:
        a, b = b, b + 2.0
        if b > 690:
            raise InputError("horizon", "a horizon some bound can reach", T)
    if a == b:
        while f(a) <= 0:
            b, a = a, a - 2.0
            if a < -690:
                return float(np.exp(b))
    s = brentq(f, a, b, xtol=rtol, rtol=rtol)
    N = float(np.exp(s))
    while modal_minimum_time(w, x, N) > T:
        N *= 1 + 4 * rtol
    return N


def _design_plans(omega, X, Nhat, T, memo: dict | None = None) -> list:
    """The closed-form modal plans with bounds ``Nhat`` (an "at rest" plan for a mode
    not excited)."""
    from imsc_opt.minfuel.plan import make_plan

    plans = []
    for w, x, N in zip(omega, X, Nhat):
        if not np.any(np.asarray(x) != 0):
            plans.append(make_plan(w, x, [], [], [], bound=max(float(N), 1e-300),
                                   horizon=T, kind="at rest", message="not excited",
                                   minimum_time=0.0, infimum_fuel=0.0))
        else:
            plans.append(_plan(w, x, N, T, memo))
    return plans


def design_fuel(omega, X, C, M, Nhat, T, memo: dict | None = None) -> tuple[float, float]:
    """``(J_imsc, max |F_i| / M_i)`` of the closed-form design with bounds ``Nhat``
    (modal plans remembered in ``memo``, see :func:`_plan`)."""
    from imsc_opt.minfuel.synthesis import synthesise

    syn = synthesise(_design_plans(omega, X, Nhat, T, memo), C, M)
    return float(syn.fuel), float(np.max(syn.peak_ratio))


def audited_design_fuel(omega, X, C, M, Nhat, T) -> tuple[float, float]:
    """:func:`design_fuel` of the design that is reported, audited as ``minfuel`` audits
    a case (:func:`~imsc_opt.minfuel.audit.audit_design`: every modal plan at rest by
    exact propagation within its bound ``Nhat_r``, the forces realising them, the fuel
    recomputed); :class:`~imsc_opt.errors.CertificationError` if the audit fails."""
    from dataclasses import replace

    from imsc_opt.minfuel.audit import audit_design, require
    from imsc_opt.minfuel.bounds import modal_bounds
    from imsc_opt.minfuel.synthesis import CaseDesign, synthesise

    plans = _design_plans(omega, X, Nhat, T)
    b = replace(modal_bounds(C, M, omega=omega), Nhat=np.asarray(Nhat, float).copy())
    d = CaseDesign(case="allocated bounds", omega=np.asarray(omega, float),
                   x0=np.asarray(X, float), bounds=b, horizon=float(T),
                   minimum_time=np.array([p.minimum_time for p in plans], float),
                   plans=tuple(plans), synthesis=synthesise(plans, C, M))
    require(audit_design(d), "IMSC design with the allocated bounds")
    return float(d.fuel), float(np.max(d.synthesis.peak_ratio))


def convexity(omega, X, lo, hi, T, points: int = CONVEXITY_POINTS) -> Convexity:
    """Measure monotonicity and convexity of each excited mode's ``J_r`` on
    ``[lo_r, hi_r]`` (module docstring)."""
    dec, worst = True, np.inf
    for w, x, a, b in zip(omega, X, lo, hi):
        if not np.any(np.asarray(x) != 0) or b <= a:
            continue
        N = np.linspace(a * (1 + 1e-9), b, points)
        J = np.array([_modal_fuel(w, x, n, T) for n in N])
        scale = max(float(J.max()), 1e-300)
        dec &= bool(np.all(np.diff(J) <= 1e-9 * scale))
        worst = min(worst, float((np.diff(J, 2) / scale).min()))
    return Convexity(decreasing=bool(dec), convex=bool(worst >= -1e-9),
                     min_second_difference=float(worst), points=points)


def allocate(omega, X, C, M, T, Nhat_523=None) -> Allocation:
    """Allocate the modal bounds (module docstring).

    Parameters
    ----------
    omega : array_like, shape (c,)
    X : array_like, shape (c, 2)
        Modal initial states.
    C : array_like, shape (c, c)
    M : array_like, shape (c,)
    T : float
        Common final time.
    Nhat_523 : array_like, optional
        The published bounds (5.23) for the comparison (default: computed).

    Raises
    ------
    InputError
        No bounds in ``P`` bring every mode to rest by ``T`` (the horizon is below the
        allocated IMSC minimum time).
    CertificationError
        The reported design fails its audit (:func:`audited_design_fuel`).
    """
    import scipy.optimize  # noqa: F401  (loads scipy's OpenBLAS before it is pinned)

    with single_thread_blas() as pinned:
        return _allocate(omega, X, C, M, T, Nhat_523, pinned)


def _allocate(omega, X, C, M, T, Nhat_523, pinned: bool) -> Allocation:
    """:func:`allocate` with the BLAS threads already pinned (``pinned``)."""
    from scipy.optimize import minimize

    from imsc_opt.minfuel.bounds import modal_bounds

    omega = np.asarray(omega, float)
    X = np.asarray(X, float).reshape(-1, 2)
    C = np.asarray(C, float)
    M = np.asarray(M, float)
    Ci = np.abs(np.linalg.inv(C))                    # |C^-1|, (actuator i, mode r)
    a = Ci.sum(axis=0)
    exc = np.flatnonzero(np.any(X != 0, axis=1))
    req = np.array([required_bound(omega[r], X[r], T) * (1 + 1e-9) for r in range(omega.size)])
    req[~np.isin(np.arange(omega.size), exc)] = 0.0
    slack = M - Ci @ req
    if np.any(slack < 0):
        i = int(np.argmin(slack))
        raise InputError("horizon", "a horizon every mode can reach within |C^-1| Nhat <= "
                         f"M (actuator {i + 1} would need {float((Ci @ req)[i]):.6g} > "
                         f"{M[i]:g})", T)
    # the largest bound of each mode alone in P (others at their least)
    hi = np.array([req[r] + float(np.min(slack / np.where(Ci[:, r] > 0, Ci[:, r], np.nan)))
                   if r in exc else 0.0 for r in range(omega.size)])
    conv = convexity(omega, X, req, hi, T)
    b523 = modal_bounds(C, M, omega=omega).Nhat if Nhat_523 is None else np.asarray(
        Nhat_523, float)
    def fuel_or_nan(b):
        return design_fuel(omega, X, C, M, b, T)[0] if np.all(b[exc] >= req[exc]) \
            else float("nan")

    f523 = fuel_or_nan(b523)
    feq = fuel_or_nan(modal_bounds(C, M, weights=np.full(omega.size, 1.0 / omega.size)).Nhat)
    if exc.size == 0:
        z = np.zeros(omega.size)
        return Allocation(tuple(z), 0.0, 0.0, f523, feq, 0.0, conv, True, True,
                          "no mode excited", deterministic=pinned)
    # variables: the excited modes' bounds scaled by their upper ends
    sc = hi[exc]

    def full(v):
        N = req.copy()
        N[exc] = np.maximum(v * sc, req[exc])
        return N

    cons = [{"type": "ineq", "fun": lambda v: M - Ci @ full(v),
             "jac": lambda v: -Ci[:, exc] * sc}]
    bnds = [(req[r] / s_, 1.0) for r, s_ in zip(exc, sc)]

    memo: dict = {}

    def U(v):
        N = full(v)
        return sum(a[r] * _modal_fuel(omega[r], X[r], N[r], T, memo) for r in exc)

    def J(v):
        return design_fuel(omega, X, C, M, full(v), T, memo)[0]

    # start: the point of P with the most equal room (req plus a share of the slack)
    t = float(np.min(slack / np.maximum(Ci[:, exc].sum(axis=1), 1e-300)))
    v0 = np.minimum((req[exc] + 0.999 * t) / sc, 1.0)
    opts = {"maxiter": 200, "ftol": 1e-12}
    su = minimize(U, v0, method="SLSQP", bounds=bnds, constraints=cons, options=opts)
    vu = np.clip(su.x, [b[0] for b in bnds], 1.0)
    starts = [vu]
    if np.all(b523[exc] >= req[exc]):
        lam = float(np.min(M / np.maximum(Ci @ b523, 1e-300)))
        starts.append(np.clip(np.maximum(lam * b523[exc], req[exc]) / sc,
                              [b[0] for b in bnds], 1.0))
    best_v, best = None, np.inf
    local = []          # the local minima reached from the starts (their spread: below)
    for v in starts:
        s_ = minimize(J, v, method="SLSQP", bounds=bnds, constraints=cons, options=opts)
        for k, cand in enumerate((s_.x, v)):
            cand = np.clip(cand, [b[0] for b in bnds], 1.0)
            N = full(cand)
            if np.all(Ci @ N <= M * (1 + 1e-12)):
                val = J(cand)
                if k == 0:
                    local.append(val)
                if val < best:
                    best, best_v = val, cand
    N = full(best_v)
    # bring the point exactly into P (SLSQP's tolerance): scale the excess away
    over = float(np.max(Ci @ N / M)) / (1 - 1e-12)
    if over > 1:
        N[exc] = np.maximum(N[exc] / over, req[exc])
    fuel, peak = audited_design_fuel(omega, X, C, M, N, T)
    spread = (max(local) - min(local)) / fuel if len(local) > 1 and fuel > 0 else 0.0
    digits = stable_digits(spread)
    msg = ("U minimised by SLSQP (global if U is convex: measured "
           f"{'convex' if conv.convex else 'NOT convex'}); J_imsc minimised locally from it"
           f" and from (5.23) scaled into P: the local minima agree to {spread:.1e} "
           f"(J_imsc_allocated stable to {digits} digits, {fuel:.{digits}g}); the "
           "objective is flat: the minimising bounds are not unique, one is given")
    return Allocation(bounds=tuple(float(v) for v in N), fuel=fuel,
                      separable_bound=float(U(vu)), fuel_5_23=f523, fuel_5_23_equal=feq,
                      max_force_ratio=peak, convexity=conv, global_=False,
                      separable_global=bool(conv.convex and conv.decreasing and su.success),
                      message=msg, fuel_spread=float(spread), fuel_digits=digits,
                      deterministic=pinned)
