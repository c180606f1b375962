"""The certified robust minimum-fuel plan: a semi-infinite LP solved by exchange.

Problem (:class:`~imsc_opt.robust.modes.RobustProblem`): minimise ``sum_k |u_k| dt``
over the levels of ``N`` zero-order-hold steps, ``|u_k| <= M``, the rigid move exact, and
``|W(omega)| <= s(omega)`` (the residual amplitude within its allowance, module
:mod:`~imsc_opt.robust.modes`) for **every** ``omega`` of a continuous interval (and,
with an uncertain gain, at both end gains, which is exact: ``RobustProblem.gain_error``).

The 2-norm constraint at one ``omega`` is second-order-cone; it is replaced here by regular
``K``-gons, which keeps the problem an LP for HiGHS (fast, with accurate duals, the
toolkit's LP solver) and makes both directions exact statements rather than solver
tolerances:

* the **inner** polygon ``Re(exp(-i theta_j) W) <= s cos(pi / K) (1 - eta)``,
  ``theta_j = 2 pi j / K``, lies inside the disc of radius ``s (1 - eta)``: the plan the
  exchange returns meets the true constraint with the margin ``eta`` at its sample
  points, which is what lets the interval proof close between them;
* the **outer** polygon ``Re(exp(-i theta_j) W) <= s`` contains the disc: on a finite set
  of frequencies it is a relaxation of the semi-infinite problem (fewer constraints, each
  weaker), so its optimum is a valid **lower bound** of the robust optimum.

The two differ in the allowance by at most ``1 - cos(pi / K) (1 - eta)`` relative (with
the defaults ``K = 64`` and ``eta = 1e-3``, 2.2e-3), which bounds how far apart the fuel
interval's ends can be pushed by the polygons.

With an uncertain damping ratio (``RobustProblem.zeta_max``) the samples are ``(omega,
zeta)`` pairs, the scan and the proof are 2-D (:mod:`~imsc_opt.robust.damping`); the
rest is unchanged.

Exchange: solve the inner LP on the current set, scan the residual densely over the
interval and maximise it locally (bounded Brent) around every scan maximum, add the local
maxima above ``epsilon (1 - eta / 2)``, repeat; on convergence the plan's rigid residual is
removed exactly on the grid, the robustness is proven in interval arithmetic
(:mod:`~imsc_opt.robust.proof`) and the lower bound is certified by weak duality at the
outer LP's multipliers (the approach of :mod:`imsc_opt.optimum.certificate`: any
multiplier gives a bound, evaluated here exactly up to a stated rounding allowance).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError, ProvenInfeasible
from imsc_opt.optimum.certificate import TERMINAL_TOL, rounding_margin
from imsc_opt.optimum.dual_bound import LowerBound
from imsc_opt.robust.modes import (
    Plan,
    RobustProblem,
    grid_plan,
    plan_fuel,
    residual,
    rigid_terminal,
)
from imsc_opt.robust.proof import RobustnessProof, prove_robustness

__all__ = ["RobustPlan", "FuelInterval", "RobustInfeasible", "robust_min_fuel",
           "worst_residual", "infeasibility_certificate",
           "POLYGON_SIDES", "ETA"]

#: Sides of the polygons replacing the residual's disc (module docstring).
POLYGON_SIDES = 64
#: Design margin of the plan's sample constraints (module docstring).
ETA = 1e-3


class RobustInfeasible(ProvenInfeasible):
    """The robust problem is proven infeasible (:func:`infeasibility_certificate`).

    Attributes
    ----------
    certificate : LowerBound
        The dual bound at the scaled Farkas multiplier (``certified > M T``); its ``nu``
        holds the multipliers in the order of :attr:`FuelInterval.multipliers`.
    samples : tuple of float
        The frequencies of the finite relaxation the multiplier belongs to.
    sides : int
        ``K``: sides of its outer polygons.
    """

    def __init__(self, message: str, certificate: LowerBound, samples, sides: int):
        super().__init__(message)
        self.certificate = certificate
        self.samples = tuple(float(w) for w in samples)
        self.sides = int(sides)


@dataclass(frozen=True)
class FuelInterval:
    """``lower <= J* <= upper`` for the robust problem on the grid.

    Attributes
    ----------
    lower : float
        Certified lower bound: the dual function of the outer finite relaxation at the
        reported multipliers, minus ``error_bound`` and the rounding margin.
    upper : float
        Fuel of the plan (feasible: rigid move exact, robustness proven).
    width : float
        ``(upper - lower) / upper``.
    relaxation_value : float
        The outer LP's optimum as HiGHS reports it (not a certified number).
    error_bound : float
        Bound on the evaluation error of the dual function (float rows; stated in
        :func:`_dual_bound`).
    samples : int
        Frequencies of the finite relaxation.
    valid : bool
        ``upper - lower >= -margin`` (a more negative interval proves an error).
    multipliers : tuple of float
        The outer LP's multipliers the bound was evaluated at: ``lam`` (one per polygon
        row: for each end gain, for each sample of ``RobustPlan.samples``, for each side
        ``j``) then ``nu`` (the rigid rows), so that anyone can re-evaluate the bound
        (:mod:`imsc_opt.robust.checks`).
    sides : int
        ``K``: sides of the outer polygons.
    """

    lower: float
    upper: float
    width: float
    relaxation_value: float
    error_bound: float
    samples: int
    valid: bool
    multipliers: tuple = ()
    sides: int = POLYGON_SIDES

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class RobustPlan:
    """The certified robust minimum-fuel plan (:func:`robust_min_fuel`).

    Attributes
    ----------
    problem : RobustProblem
    levels : ndarray
        ``u_k`` on the grid.
    plan : Plan
        The same as jumps.
    fuel : float
        ``sum |u_k| dt``.
    fuel_interval : FuelInterval
    proof : RobustnessProof
    robust : bool
        ``proof.proven`` and the rigid move exact: only then is the plan called robust.
    status : str
        ``"robust"`` or ``"not proven"`` (with the worst cell in ``proof``).
    samples : tuple of float
        The final exchange set (with damping, ``(omega, zeta)`` pairs).
    iterations : int
        Exchange iterations.
    scan_max : float
        Largest residual found by the last scan and local maximisation (not a bound: the
        bound is ``proof.max_bound``).
    rigid_error : float
        ``max(|y(T) - move|, |y'(T)|) / |move|`` after the exact correction.
    """

    problem: RobustProblem
    levels: np.ndarray
    plan: Plan
    fuel: float
    fuel_interval: FuelInterval
    proof: RobustnessProof
    robust: bool
    status: str
    samples: tuple
    iterations: int
    scan_max: float
    rigid_error: float

    def to_dict(self) -> dict:
        return {"problem": self.problem.to_dict(), "levels": [float(u) for u in self.levels],
                "fuel": self.fuel, "fuel_interval": self.fuel_interval.to_dict(),
                "proof": self.proof.to_dict(), "robust": self.robust, "status": self.status,
                "samples": list(self.samples), "iterations": self.iterations,
                "scan_max": self.scan_max, "rigid_error": self.rigid_error}


# ------------------------------------------------------------------------ the LP rows
def _elastic_rows(problem: RobustProblem, omega: float):
    """``W(omega) = z0 + R u`` (complex): ``R_k = b omega^-2 (e^{i w t_{k+1}} -
    e^{i w t_k})``."""
    t = np.arange(problem.N + 1) * problem.dt
    e = np.exp(1j * omega * t)
    R = problem.gain / omega ** 2 * (e[1:] - e[:-1])
    z0 = problem.q0 + 1j * problem.v0 / omega
    return z0, R


def _polygon_rows(problem: RobustProblem, omegas, sides: int, factor: float):
    """``G u <= h``: ``Re(e^{-i theta_j} W(omega)) <= factor s(omega)`` for every sample
    (with damping, every ``(omega, zeta)`` pair, on ``q + i q' / omega``:
    :func:`~imsc_opt.robust.damping.damped_rows`)."""
    th = 2 * np.pi * np.arange(sides) / sides
    rot = np.exp(-1j * th)
    G, h = [], []
    if problem.zeta_max:                        # samples are (omega, zeta) pairs
        from imsc_opt.robust.damping import damped_rows

        for w, z in omegas:
            z0, R = damped_rows(problem, float(w), float(z))
            G.append((rot[:, None] * R[None, :]).real)
            h.append(factor * float(problem.scale(w)) - (rot * z0).real)
        return np.vstack(G), np.concatenate(h)
    for g in problem.gains:                     # both end gains (RobustProblem.gains)
        pg = problem if g == problem.gain and not problem.gain_error else \
            problem.at_gain(g)
        for w in omegas:
            z0, R = _elastic_rows(pg, float(w))
            G.append((rot[:, None] * R[None, :]).real)
            h.append(factor * float(problem.scale(w)) - (rot * z0).real)
    return np.vstack(G), np.concatenate(h)


def _rigid_rows(problem: RobustProblem):
    if problem.move is None:
        return None, None
    dt, g = problem.dt, problem.rigid_gain
    tk = np.arange(problem.N) * dt
    Aeq = np.vstack([g * dt * (problem.T - tk - dt / 2), g * dt * np.ones(problem.N)])
    return Aeq, np.array([float(problem.move), 0.0])


def _solve_lp(problem: RobustProblem, omegas, sides: int, factor: float):
    """HiGHS on ``u = p - n``, ``0 <= p, n <= M``: returns (levels, value, lam, nu,
    rows) or None when infeasible.  Presolve is off: on these dense rows it costs about
    twice the simplex itself (measured on a 640-row, 100-column instance: 0.41 s with,
    0.13 s without, the same optimum)."""
    from scipy.optimize import linprog

    N, M, dt = problem.N, float(problem.bound), problem.dt
    G, h = _polygon_rows(problem, omegas, sides, factor)
    Aeq, beq = _rigid_rows(problem)
    c = np.full(2 * N, dt)
    res = linprog(c, A_ub=np.hstack([G, -G]), b_ub=h,
                  A_eq=None if Aeq is None else np.hstack([Aeq, -Aeq]), b_eq=beq,
                  bounds=[(0.0, M)] * (2 * N), method="highs",
                  options={"presolve": False})
    if res.status == 2:
        return None
    if res.status != 0:
        raise CertificationError(f"robust LP: HiGHS status {res.status} ({res.message})")
    u = res.x[:N] - res.x[N:]
    lam = np.maximum(-np.asarray(res.ineqlin.marginals), 0.0)
    nu = None if Aeq is None else -np.asarray(res.eqlin.marginals)
    return u, float(res.fun), lam, nu, (G, h, Aeq, beq)


def _dual_bound(problem: RobustProblem, rows, lam, nu) -> LowerBound:
    """Weak duality: for any ``lam >= 0`` and ``nu``,

        L = -lam^T h - nu^T beq - M sum_k (|H_k| - dt)_+,   H = G^T lam + Aeq^T nu,

    is at most the optimum of ``min sum dt |u_k|`` s.t. ``G u <= h``, ``Aeq u = beq``,
    ``|u_k| <= M`` (minimise the Lagrangian over the box coordinate by coordinate).  The
    rows are floating-point values of cosines and sines (each entry within ``4 eps`` of
    its magnitude bound ``2 |b| / omega^2``, the rigid rows within ``4 eps`` relative):
    the effect on ``L`` is bounded by ``error_bound = 8 eps (M N + |h| terms)`` times
    ``|lam|_1 max|G| + |nu|_1 max|Aeq|``.  The damped rows
    (:func:`~imsc_opt.robust.damping.damped_rows`: an exponential, ``1 / lambda`` and
    ``1 / omega_d`` more per entry) are given the same allowance without a separate
    derivation; :func:`~imsc_opt.robust.checks.check_fuel_certificate` re-evaluates the
    bound from rows propagated by ``expm``."""
    G, h, Aeq, beq = rows
    lam = np.maximum(np.asarray(lam, dtype=float), 0.0)
    H = G.T @ lam
    linear = -float(lam @ h)
    if Aeq is not None:
        H = H + Aeq.T @ nu
        linear -= float(nu @ beq)
    M, dt = float(problem.bound), problem.dt
    penalty = float(M * np.sum(np.maximum(np.abs(H) - dt, 0.0)))
    eps = float(np.finfo(float).eps)
    row_err = float(np.abs(lam).sum() * np.abs(G).max())
    if Aeq is not None:
        row_err += float(np.abs(nu).sum() * np.abs(Aeq).max())
    err = 8 * eps * row_err * (M * problem.N + float(np.abs(h).max()) + 1.0)
    return LowerBound(value=linear - penalty, linear_term=linear, penalty=penalty,
                      error_bound=err, cells=problem.N, crossings=0,
                      nu=np.concatenate([lam, [] if nu is None else nu]))


def infeasibility_certificate(problem: RobustProblem, omegas, sides: int = POLYGON_SIDES):
    """A proof that the outer relaxation on ``omegas`` (hence the robust problem) has no
    plan, or None.

    Solves the Farkas LP ``max -lam^T h - nu^T beq - M sum_k |H_k|`` (``H = G^T lam +
    Aeq^T nu``) over ``lam >= 0``, ``sum lam + |nu|_1 = 1``; a positive value ``v`` is a
    direction along which the dual function of :func:`_dual_bound` grows without bound.
    The multipliers scaled by ``t = 2 (M T + 1) / v`` are then evaluated by
    :func:`_dual_bound` itself: a certified lower bound above ``M T`` (more fuel than any
    plan can spend) proves that no feasible plan exists (weak duality).  Returns that
    :class:`~imsc_opt.optimum.dual_bound.LowerBound`, or None when no proof is found."""
    from scipy.optimize import linprog

    G, h = _polygon_rows(problem, omegas, sides, 1.0)
    Aeq, beq = _rigid_rows(problem)
    m, N, M = G.shape[0], problem.N, float(problem.bound)
    e = 0 if Aeq is None else Aeq.shape[0]
    Ae = np.zeros((0, N)) if Aeq is None else Aeq
    be = np.zeros(0) if Aeq is None else beq
    # variables: lam (m), nu+ (e), nu- (e), s (N); minimise the negated value
    c = np.concatenate([h, be, -be, M * np.ones(N)])
    H = np.hstack([G.T, Ae.T, -Ae.T])
    A_ub = np.vstack([np.hstack([H, -np.eye(N)]), np.hstack([-H, -np.eye(N)])])
    A_eq = np.concatenate([np.ones(m + 2 * e), np.zeros(N)])[None, :]
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(2 * N), A_eq=A_eq, b_eq=[1.0],
                  bounds=[(0, None)] * (m + 2 * e + N), method="highs")
    if res.status != 0 or not -res.fun > 0:
        return None
    x = res.x
    t = 2 * (M * problem.T + 1) / (-res.fun)
    lam = t * x[:m]
    nu = None if Aeq is None else t * (x[m:m + e] - x[m + e:m + 2 * e])
    lb = _dual_bound(problem, (G, h, Aeq, beq), lam, nu)
    return lb if lb.certified > M * problem.T else None


# ---------------------------------------------------------------------- the scan
def _scan_grid(problem: RobustProblem, points: int | None = None) -> np.ndarray:
    lo, hi = problem.omega_lo, problem.omega_hi
    if hi == lo:
        return np.array([lo])
    # the residual oscillates in omega with periods down to 2 pi / T: 50 points a period
    n = points or int(max(2000, 50 * (hi - lo) * problem.T / (2 * np.pi)))
    return np.linspace(lo, hi, n)


def worst_residual(problem: RobustProblem, plan: Plan, points: int | None = None):
    """Local maxima of the residual over the interval: a dense scan refined by bounded
    Brent maximisation around every scan maximum.  Returns ``(omegas, values)`` sorted by
    value, largest first (a search, not a bound: :func:`prove_robustness` is the bound)."""
    from scipy.optimize import minimize_scalar

    w = _scan_grid(problem, points)
    r = residual(problem, plan, w)
    if w.size == 1:
        return w, r
    idx = [i for i in range(w.size)
           if (i == 0 or r[i] >= r[i - 1]) and (i == w.size - 1 or r[i] >= r[i + 1])]
    om, val = [], []
    for i in idx:
        a, b = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
        best_w, best_r = w[i], r[i]
        if b > a:
            sol = minimize_scalar(lambda x: -residual(problem, plan, x)[0], bounds=(a, b),
                                  method="bounded", options={"xatol": 1e-12 * b})
            if -sol.fun > best_r:
                best_w, best_r = float(sol.x), float(-sol.fun)
        om.append(best_w)
        val.append(best_r)
    order = np.argsort(val)[::-1]
    return np.asarray(om)[order], np.asarray(val)[order]


def _snap(u: np.ndarray, M: float) -> np.ndarray:
    """LP noise removed: levels within 1e-9 M of 0 or of +-M set to those values."""
    u = np.clip(u.copy(), -M, M)
    u[np.abs(u) <= 1e-9 * M] = 0.0
    u[np.abs(u - M) <= 1e-9 * M] = M
    u[np.abs(u + M) <= 1e-9 * M] = -M
    return u


def _rigid_correction(problem: RobustProblem, u: np.ndarray) -> np.ndarray:
    """The rigid residual removed on the grid: the minimum-norm change of the levels with
    room on both sides, else a bounded least squares over all levels."""
    from scipy.optimize import lsq_linear

    Aeq, beq = _rigid_rows(problem)
    if Aeq is None:
        return u
    r = Aeq @ u - beq
    if not np.any(r):
        return u
    M = float(problem.bound)
    free = np.flatnonzero(np.abs(u) < M)
    new = None
    if free.size >= 2:
        d = np.linalg.lstsq(Aeq[:, free], -r, rcond=None)[0]
        cand = u.copy()
        cand[free] += d
        if np.all(np.abs(cand) <= M):
            new = cand
    if new is None:
        sol = lsq_linear(Aeq, -r, bounds=(-M - u, M - u), method="bvls", tol=1e-15)
        new = np.clip(u + sol.x, -M, M)
    return new


def _rigid_error(problem: RobustProblem, u) -> float:
    if problem.move is None:
        return 0.0
    y, v = rigid_terminal(problem, u)
    return max(abs(y - problem.move), abs(v)) / abs(float(problem.move))


# ---------------------------------------------------------------------- the solver
def robust_min_fuel(problem: RobustProblem, *, samples: int = 9, max_iter: int = 60,
                    sides: int = POLYGON_SIDES, eta: float = ETA,
                    scan_points: int | None = None, max_cells: int | None = None,
                    on_iteration=None) -> RobustPlan:
    """The certified robust minimum-fuel plan (module docstring).

    Parameters
    ----------
    problem : RobustProblem
    samples : int
        Initial equally spaced frequencies of the exchange set (ends included).
    max_iter : int
        Exchange iterations before giving up (CertificationError).
    sides : int
        ``K``: sides of the polygons (at least 8).
    eta : float
        Design margin, in ``(0, 0.1]``.
    scan_points : int, optional
        Points of the dense scan (default: 50 a period ``2 pi / T``, at least 2000).
    max_cells : int, optional
        Budget of the interval proof (default :data:`~imsc_opt.robust.proof.MAX_CELLS`).
    on_iteration : callable, optional
        Called as ``on_iteration(iteration, samples, scan_max)`` (progress).

    Returns
    -------
    RobustPlan
        ``robust`` is True only with a proof; otherwise ``status`` is "not proven" and
        ``proof`` names the worst cell.

    Raises
    ------
    InputError
        Bad options.
    RobustInfeasible
        The robust problem is proven infeasible (:func:`infeasibility_certificate`).
    CertificationError
        The inner LP is infeasible without such a proof (no plan with the design margin),
        or the exchange does not converge.
    """
    if not isinstance(problem, RobustProblem):
        raise InputError("problem", "a RobustProblem", type(problem).__name__)
    if int(sides) < 8:
        raise InputError("sides", "at least 8", sides)
    if not 0 < float(eta) <= 0.1:
        raise InputError("eta", "a design margin in (0, 0.1]", eta)
    if int(samples) < 1:
        raise InputError("samples", "at least 1", samples)
    lo, hi = problem.omega_lo, problem.omega_hi
    S = sorted(set(np.linspace(lo, hi, int(samples)).tolist()) | {problem.omega0})
    damped = bool(problem.zeta_max)
    if damped:                                  # pairs: both ends of the damping range
        S = sorted((w, z) for w in S for z in (0.0, float(problem.zeta_max)))
    inner = np.cos(np.pi / sides) * (1 - eta)
    scan_max, it = np.inf, 0
    u = None
    for it in range(1, max_iter + 1):
        sol = _solve_lp(problem, S, sides, inner)
        if sol is None:
            cert = infeasibility_certificate(problem, S, sides)
            if cert is not None:
                raise RobustInfeasible(
                    f"robust problem infeasible (proven by a Farkas multiplier of the "
                    f"relaxation: dual bound {cert.certified:.3g} > the largest possible "
                    f"fuel {float(problem.bound) * problem.T:.3g}): no plan of {problem.N} "
                    f"steps over T = {problem.T:g} keeps the residual within epsilon = "
                    f"{problem.epsilon:g} at {len(S)} frequencies of [{lo:.6g}, {hi:.6g}]",
                    cert, S, sides)
            raise CertificationError(
                f"robust problem not certified: no plan with the design margin eta = "
                f"{eta:g} at {len(S)} frequencies, and no proof of infeasibility")
        u = _rigid_correction(problem, _snap(sol[0], float(problem.bound)))
        if damped:
            from imsc_opt.robust.damping import worst_residual_2d

            om, val = worst_residual_2d(problem, grid_plan(u, problem.T),
                                        _scan_grid(problem, scan_points))
        else:
            om, val = worst_residual(problem, grid_plan(u, problem.T), scan_points)
        scan_max = float(val[0])
        if on_iteration is not None:
            on_iteration(it, len(S), scan_max)
        if scan_max <= problem.epsilon * (1 - eta / 2):
            break
        if damped:
            new = [(float(w), float(z)) for (w, z), v in zip(om, val)
                   if v > problem.epsilon * (1 - eta)][:12]
            new = [x for x in new if min(max(abs(x[0] - s[0]), abs(x[1] - s[1]) * hi)
                                         for s in S) > 1e-12 * hi]
        else:
            new = [float(w) for w, v in zip(om, val)
                   if v > problem.epsilon * (1 - eta)][:12]
            new = [w for w in new if min(abs(w - s) for s in S) > 1e-12 * hi]
        if not new:
            raise CertificationError("robust exchange stalled: the worst frequency is "
                                     "already in the set")
        S = sorted(set(S) | set(new))
    else:
        raise CertificationError(f"robust exchange did not converge in {max_iter} "
                                 f"iterations (scan max {scan_max:.6g} > epsilon "
                                 f"{problem.epsilon:g})")
    plan = grid_plan(u, problem.T)
    if damped:
        from imsc_opt.robust.damping import prove_damped

        proof = prove_damped(problem, plan, max_cells=max_cells or 200_000)
    else:
        proof = prove_robustness(problem, plan, max_cells=max_cells or 200_000)
    rigid_err = _rigid_error(problem, u)
    fuel = plan_fuel(problem, u)
    outer = _solve_lp(problem, S, sides, 1.0)
    if outer is None:                           # cannot happen: the inner LP was feasible
        raise CertificationError("robust relaxation infeasible although the plan exists")
    lb = _dual_bound(problem, outer[4], outer[2], outer[3])
    margin = rounding_margin(lb, fuel)
    lower = lb.certified - margin
    width = (fuel - lower) / fuel if fuel > 0 else fuel - lower
    interval = FuelInterval(lower=float(lower), upper=float(fuel), width=float(width),
                            relaxation_value=float(outer[1]),
                            error_bound=float(lb.error_bound + margin), samples=len(S),
                            valid=bool(fuel - lower >= -2 * margin),
                            multipliers=tuple(float(x) for x in lb.nu), sides=int(sides))
    robust = bool(proof.proven and rigid_err <= TERMINAL_TOL and interval.valid)
    return RobustPlan(problem=problem, levels=u, plan=plan, fuel=fuel,
                      fuel_interval=interval, proof=proof, robust=robust,
                      status="robust" if robust else "not proven", samples=tuple(S),
                      iterations=it, scan_max=scan_max, rigid_error=float(rigid_err))
