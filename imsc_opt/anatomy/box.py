"""``J_box``: minimum actuator fuel inside IMSC's modal box, certified (issue 10 sect. 1).

The problem (the global problem (5.1-5.4) plus the modal box of (5.23)):

    minimise   sum_i int_0^T |F_i| dt
    s.t.       modal dynamics (2.64), rest at T,  |F_i| <= M_i,  |(C F)_r(t)| <= Nhat_r.

Every IMSC design whose forces respect ``|F_i| <= M_i`` is feasible here (its modal plans
obey ``|N_r| <= Nhat_r`` and ``F = C^-1 N``), so ``J_global <= J_box <= J_imsc`` then.

**Upper bound**: the ZOH box LP (:func:`~imsc_opt.optimum.box_lp.solve_box_lp`) solved
with bounds and box shrunk by :data:`SHRINK`; its terminal residual, by exact propagation
(:func:`zoh_terminal_state`, closed-form maps), is removed by the
minimum-norm piecewise-constant correction ``G delta = -r`` on the same steps (the idea
of :func:`~imsc_opt.optimum.certificate.feasible_upper_bound`), accepted only if the
corrected control keeps ``|F_i| <= M_i`` and ``|C F| <= Nhat`` on every step (exact for a
piecewise-constant control) and its exact terminal error is at most
:data:`~imsc_opt.optimum.certificate.TERMINAL_TOL` of the initial state.

**Lower bound** (Lagrangian duality in continuous time): for any ``nu`` and any
integrable ``y(t)``,

    J_box >= nu . d - int_0^T [ Nhat . |y(t)| + sum_i M_i (|g_i(t) + (C^T y(t))_i| - 1)_+ ] dt,

``d = expm(A T) x0 - x_T``, ``g_i(t) = b_i^T expm(A^T (T - t)) nu`` (minimise the
Lagrangian pointwise over ``|u_i| <= M_i``).  ``nu`` and ``y`` (piecewise constant, the
box rows' multiplier densities) come from the LP; the integral is bounded above
rigorously by :func:`~imsc_opt.optimum.integrals.excess_upper` on sub-cells of the LP
steps with a proven interpolation error.  So the lower bound holds whatever the LP's
accuracy: only its tightness depends on it.

**Certified** exactly as the global optimum
(:func:`~imsc_opt.optimum.certificate.certify`): the interval is *valid* when the upper
bound is feasible and ``(upper - lower) / upper >= -margin`` (the same rounding margin,
:func:`~imsc_opt.optimum.certificate.rounding_margin`; a more negative interval
proves an error in one of the bounds), and *certified* when valid and its relative width
is at most :data:`~imsc_opt.optimum.certificate.CERT_TOL` (1e-6).  A valid interval
wider than that is a pair of proven bounds, not a certified value.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.optimum.integrals import (
    curvature_bound,
    excess_upper,
    free_terminal_offset,
    switching_values,
)

__all__ = ["SHRINK", "DEFAULT_STEPS", "BoxOptimum", "box_optimum", "box_lower_bound",
           "box_verdict", "step_arcs", "zoh_terminal_state",
           "CorrectedControl", "corrected_upper"]

#: Relative margin of the LP's bounds and box left for the exact terminal correction
#: (the LP meets its terminal rows to ~1e-9; the minimum-norm correction of that miss
#: spread over every step is far below 1e-7 of a bound; it costs at most ~1e-7 of J).
SHRINK = 1e-7
#: LP steps of the box problem.
DEFAULT_STEPS = 2000
#: Target of the interpolation error of the lower bound, relative to the upper bound.
INTERP_TOL = 1e-8
#: Largest number of sub-cells of the lower bound's evaluation.
MAX_CELLS = 400_000


@dataclass(frozen=True)
class BoxOptimum:
    """``[lower, upper]`` for ``J_box`` (module docstring).

    Attributes
    ----------
    upper : float or None
        Fuel of the corrected feasible control (None when not feasible: ``reason``).
    lower : float
        Proven lower bound (``-inf`` if none could be evaluated).
    width : float
        ``(upper - lower) / upper`` (``upper - lower`` where ``upper`` is 0; nan when not
        feasible).
    feasible : bool
        The upper bound's control passed every check.
    reason : str
        Why the upper bound is not feasible ("" when it is).
    lp_fuel : float
    steps : int
    terminal_error : float
        Of the corrected control, relative to the initial state.
    residual : float
        Of the LP control before the correction, same measure.
    max_force_ratio, max_box_ratio : float
        ``max |F_i| / M_i`` and ``max |(C F)_r| / Nhat_r`` of the corrected control.
    interpolation_error : float
        The proven interpolation allowance in ``lower``.
    cells : int
        Sub-cells of the lower bound.
    seconds : float
    margin : float
        Rounding margin of ``upper - lower`` relative to ``upper`` (module docstring).
    valid : bool
        ``feasible`` and ``width >= -margin``.
    certified : bool
        ``valid`` and ``width <= CERT_TOL``.
    verdict : str
        Why not valid or not certified ("" when certified).
    u : ndarray or None
        The corrected ZOH control of ``upper`` (``steps x m``, step ``T / steps``).
    nu, y : ndarray or None
        The multipliers at which ``lower`` was evaluated (``y[k]`` on step ``k``): kept
        so that an independent check can re-evaluate the dual function.
    """

    upper: float | None
    lower: float
    width: float
    feasible: bool
    reason: str
    lp_fuel: float
    steps: int
    terminal_error: float
    residual: float
    max_force_ratio: float
    max_box_ratio: float
    interpolation_error: float
    cells: int
    seconds: float
    margin: float = float("nan")
    valid: bool = False
    certified: bool = False
    verdict: str = ""
    u: np.ndarray | None = None
    nu: np.ndarray | None = None
    y: np.ndarray | None = None


def step_arcs(u: np.ndarray, h: float) -> list:
    """Per input, the arcs ``(k h, (k+1) h, u_ki)`` of a ZOH control."""
    K = u.shape[0]
    t = h * np.arange(K + 1)
    t[-1] = K * h
    return [list(zip(t[:-1], t[1:], u[:, i])) for i in range(u.shape[1])]


def zoh_terminal_state(problem: FuelProblem, u: np.ndarray, h: float) -> np.ndarray:
    """``x(T)`` of the ZOH control ``u`` (steps ``h``) by superposition with the
    closed-form maps (:func:`~imsc_opt.optimum.transition.transition_maps`):
    ``expm(A T) x0 + sum_k expm(A (T - t_(k+1))) S(h) B u_k``."""
    from imsc_opt.optimum.transition import transition_maps

    K = u.shape[0]
    T = problem.T
    tk = h * np.arange(1, K + 1)
    E, _ = transition_maps(problem, np.maximum(T - tk, 0.0))
    ET, _ = transition_maps(problem, [T])
    _, S = transition_maps(problem, [h])
    inc = (S[0] @ problem.B @ u.T).T                          # (K, n)
    return ET[0] @ problem.x0 + np.einsum("kij,kj->i", E, inc)


def box_lower_bound(problem: FuelProblem, C, Nhat, nu, y, h: float,
                    reference: float = 1.0) -> tuple[float, float, int]:
    """The proven lower bound of the module docstring at ``nu`` and the piecewise-constant
    ``y`` (``y[k]`` on ``[k h, (k+1) h)``).

    Returns
    -------
    lower, interpolation_error, cells
    """
    return _lower_terms(problem, C, Nhat, nu, y, h, reference)[:3]


def _lower_terms(problem, C, Nhat, nu, y, h, reference):
    """:func:`box_lower_bound` and its terms ``(lower, interpolation_error, cells,
    linear, penalty)`` (the last two for the rounding margin of the interval)."""
    C = np.asarray(C, float)
    Nhat = np.asarray(Nhat, float)
    y = np.asarray(y, float)
    K = y.shape[0]
    T = problem.T
    nu = np.asarray(nu, float)
    G2 = curvature_bound(problem, nu)
    M = problem.bounds
    need = float(M @ G2) * T / (8.0 * INTERP_TOL * max(abs(reference), 1e-300))
    s = int(min(max(1, np.ceil(h * np.sqrt(need))), max(1, MAX_CELLS // K)))
    sub = h / s
    shift = y @ C                                           # (K, m): (C^T y_k)_i
    chord = np.zeros(problem.m)
    err = np.zeros(problem.m)
    chunk = max(1, 20000 // s)
    for k0 in range(0, K, chunk):
        k1 = min(K, k0 + chunk)
        t = k0 * h + sub * np.arange((k1 - k0) * s + 1)
        g = switching_values(problem, nu, np.minimum(t, T))
        sh = np.repeat(shift[k0:k1], s, axis=0)
        eb = excess_upper(g[:-1] + sh, g[1:] + sh, np.full((k1 - k0) * s, sub), G2, 1.0)
        chord += eb.chord
        err += eb.error
    linear = float(nu @ free_terminal_offset(problem))
    boxterm = float(h * (np.abs(y) @ Nhat).sum())
    penalty = boxterm + float(M @ (chord + err))
    eps = float(np.finfo(float).eps)
    rounding = 16 * eps * (abs(linear) + K * boxterm)
    return linear - penalty - rounding, float(M @ err), K * s, linear, penalty


@dataclass(frozen=True)
class CorrectedControl:
    """A ZOH control corrected exactly to the target (module docstring).

    Attributes
    ----------
    u : ndarray, shape (K, m)
    fuel : float
        ``h sum |u|``.
    feasible : bool
        Every ``|u_i| <= M_i``, ``|C u| <= Nhat`` on every step and terminal error
        at most :data:`~imsc_opt.optimum.certificate.TERMINAL_TOL`.
    reason : str
    terminal_error, residual : float
        After and before the correction, relative to the initial state.
    max_force_ratio, max_box_ratio : float
    """

    u: np.ndarray
    fuel: float
    feasible: bool
    reason: str
    terminal_error: float
    residual: float
    max_force_ratio: float
    max_box_ratio: float


def corrected_upper(problem: FuelProblem, u, h: float, C, Nhat) -> CorrectedControl:
    """Correct a ZOH control's exact terminal residual by the minimum-norm
    piecewise-constant ``delta`` (``G delta = -r``, ``G`` the exact ZOH controllability
    map of the steps) and check bounds, box and terminal error (module docstring)."""
    from imsc_opt.optimum.certificate import TERMINAL_TOL, initial_scale
    from imsc_opt.optimum.lp import condensed_matrix

    u = np.clip(np.asarray(u, float), -problem.bounds, problem.bounds)
    K = u.shape[0]
    C = np.asarray(C, float).reshape(-1, problem.m)
    Nhat = np.asarray(Nhat, float).reshape(-1)
    scale = initial_scale(problem)
    r = zoh_terminal_state(problem, u, h) - problem.target
    residual = float(np.abs(r).max()) / scale
    Ad, Bd, _ = problem.discretize(K)
    G = condensed_matrix(Ad, Bd, K)
    u2 = u + np.linalg.lstsq(G, -r, rcond=None)[0].reshape(K, problem.m)
    fr = float((np.abs(u2) / problem.bounds).max())
    bxr = 0.0
    if C.shape[0]:
        box = np.abs(u2 @ C.T)
        with np.errstate(divide="ignore", invalid="ignore"):
            br = np.where(Nhat > 0, box / np.where(Nhat > 0, Nhat, 1.0),
                          np.where(box > 0, np.inf, 0.0))
        bxr = float(br.max())
    err = float(np.abs(zoh_terminal_state(problem, u2, h) - problem.target).max()) / scale
    reason = ""
    if fr > 1.0:
        reason = f"the corrected control exceeds an actuator bound (max |F|/M = {fr:.12g})"
    elif bxr > 1.0:
        reason = f"the corrected control leaves the modal box (max |CF|/Nhat = {bxr:.12g})"
    elif not err <= TERMINAL_TOL:
        reason = (f"terminal error {err:.2e} of the initial state after the correction "
                  f"(accepted <= {TERMINAL_TOL:.0e})")
    return CorrectedControl(u=u2, fuel=float(h * np.abs(u2).sum()), feasible=not reason,
                            reason=reason, terminal_error=err, residual=residual,
                            max_force_ratio=fr, max_box_ratio=bxr)


def box_optimum(problem: FuelProblem, C, Nhat, steps: int = DEFAULT_STEPS) -> BoxOptimum:
    """Certified ``[lower, upper]`` of ``J_box`` (module docstring).

    Parameters
    ----------
    problem : FuelProblem
        The global problem (:func:`imsc_opt.optimum.entry.global_problem`), unit weights.
    C : array_like, shape (c, m)
        Rows of the modal box (the mode participation matrix).
    Nhat : array_like, shape (c,)
        Modal bounds (5.23), ``>= 0``.
    steps : int

    Raises
    ------
    InfeasibleHorizonError
        The box LP is infeasible on its grid (reported by the caller as no ``J_box``).
    """
    from imsc_opt.optimum.box_lp import solve_box_lp

    t0 = time.perf_counter()
    C = np.asarray(C, float)
    Nhat = np.asarray(Nhat, float).reshape(-1)
    if C.ndim != 2 or C.shape != (Nhat.size, problem.m):
        raise InputError("C", f"a ({Nhat.size}, {problem.m}) box matrix", C.shape)
    lp = solve_box_lp(problem, steps, C, Nhat, shrink=SHRINK)
    K, h = lp.K, lp.h
    up = corrected_upper(problem, lp.u, h, C, Nhat)
    upper = up.fuel if up.feasible else None
    ref = upper if upper is not None else lp.fuel
    lower, ierr, cells, linear, penalty = _lower_terms(problem, C, Nhat, lp.nu, lp.y, h,
                                                       ref)
    # as certify: relative to the upper bound, absolute where it is 0 (nothing to do)
    width = (upper - lower) / (upper if upper > 0 else 1.0) if upper is not None \
        else float("nan")
    margin, valid, certified, verdict = box_verdict(
        upper, lower, SimpleNamespace(cells=cells, linear_term=linear, penalty=penalty),
        up.reason)
    return BoxOptimum(upper=upper, lower=float(lower), width=float(width),
                      feasible=up.feasible, reason=up.reason, lp_fuel=lp.fuel, steps=K,
                      terminal_error=up.terminal_error, residual=up.residual,
                      max_force_ratio=up.max_force_ratio, max_box_ratio=up.max_box_ratio,
                      interpolation_error=ierr, cells=cells,
                      seconds=time.perf_counter() - t0, margin=margin, valid=valid,
                      certified=certified, verdict=verdict, u=up.u,
                      nu=np.asarray(lp.nu, float), y=np.asarray(lp.y, float))


def box_verdict(upper, lower: float, terms, reason: str = ""):
    """``(margin, valid, certified, verdict)`` of ``[lower, upper]`` by the global
    optimum's rule (module docstring; :func:`~imsc_opt.optimum.certificate.certify`):
    ``terms`` carries ``cells``, ``linear_term`` and ``penalty`` of the lower bound for
    :func:`~imsc_opt.optimum.certificate.rounding_margin`; ``upper`` None (with
    ``reason``) is an infeasible upper bound."""
    from imsc_opt.optimum.certificate import CERT_TOL, rounding_margin

    if upper is None:
        return float("nan"), False, False, f"upper bound not feasible: {reason}"
    denom = upper if upper > 0 else 1.0
    width = (upper - lower) / denom
    margin = float(rounding_margin(terms, upper) / denom)
    if not width >= -margin:
        return margin, False, False, (
            f"negative interval: lower bound {lower:.17g} above the upper bound "
            f"{upper:.17g} by {-width:.2e} relative (rounding allows {margin:.1e}): an "
            "error in one of the bounds")
    if not width <= CERT_TOL:
        return margin, True, False, (f"interval {width:.2e} wider than {CERT_TOL:.0e} "
                                     "relative: proven bounds, not a certified value")
    return margin, True, True, ""
