"""The robust minimum time: the shortest horizon at which the robust problem has a plan,
certified from both sides on a zero-order-hold grid of fixed step.

The grid.  The horizons examined are the multiples ``T = n dt`` of one step ``dt`` (the
problem's ``T / N`` unless ``tol`` says otherwise), each with ``n`` steps: the answer is the
least number of steps ``n*`` of that grid at which a plan exists, not the minimum time of
the continuous-time problem (which it bounds from above: a grid plan is a plan).

Monotonicity.  On a grid of fixed step a plan of ``n`` steps followed by one zero step is a
plan of ``n + 1`` steps: the rigid mode stays at rest at its target and the free undamped
mode keeps its amplitude ``|Z(omega)|`` (hence its residual, in either norm) for every
``omega``.  So a horizon proven infeasible proves every shorter horizon of the grid
infeasible, and the bracket below is a bracket of the least feasible horizon.

The bracket.

* **Upper** ``T_hi = n_hi dt``: a plan certified robust by
  :func:`~imsc_opt.robust.exchange.robust_min_fuel` (residual proven at most ``epsilon``
  on the whole interval in interval arithmetic, rigid move exact).
* **Lower** ``T_lo = n_lo dt``: the robust problem of ``n_lo`` steps proven infeasible by a
  Farkas multiplier of its finite relaxation (outer polygons at finitely many frequencies:
  fewer, weaker constraints than the semi-infinite problem, so its infeasibility is the
  robust problem's), the dual bound evaluated with a stated rounding allowance
  (:func:`~imsc_opt.robust.exchange.infeasibility_certificate`).

A horizon may be neither (the exchange's design margin fails where the relaxation is still
feasible, or the proof's budget runs out): it is recorded as ``unknown`` and the bracket
stays wider.  The search: ``n_hi`` by bisection on "proven feasible" from the problem's
own horizon (doubled while it is not), then ``n_lo`` by bisection on "proven infeasible"
below it.  The result is **certified** when ``n_hi - n_lo = 1``: the least feasible
horizon of the grid is then exactly ``T_hi``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.exchange import RobustInfeasible, RobustPlan, robust_min_fuel
from imsc_opt.robust.modes import RobustProblem

__all__ = ["HorizonTrial", "InfeasibleHorizon", "RobustMinTime", "robust_min_time",
           "MAX_DOUBLINGS"]

#: Doublings of the problem's horizon tried for a first feasible one.
MAX_DOUBLINGS = 3


@dataclass(frozen=True)
class HorizonTrial:
    """One horizon examined by :func:`robust_min_time`.

    Attributes
    ----------
    steps : int
    T : float
        ``steps dt`` (s).
    status : str
        ``"feasible"`` (a plan proven robust), ``"infeasible"`` (proven) or ``"unknown"``.
    detail : str
        The fuel of the plan, the Farkas bound, or why the horizon is unknown.
    """

    steps: int
    T: float
    status: str
    detail: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class InfeasibleHorizon:
    """The infeasibility certificate at ``T_lo``, re-evaluable by anyone
    (:func:`imsc_opt.robust.checks.check_infeasibility`).

    Attributes
    ----------
    problem : RobustProblem
        The robust problem of ``steps`` steps over ``T_lo``.
    samples : tuple of float
        Frequencies of the finite relaxation.
    sides : int
        ``K``: sides of its outer polygons.
    multipliers : tuple of float
        The scaled Farkas multipliers: ``lam`` (one per polygon row, for each end gain, for
        each sample, for each side) then ``nu`` (the rigid rows).
    dual_bound : float
        The certified dual bound at them (rounding allowance subtracted).
    fuel_limit : float
        ``M T_lo``: the most fuel any plan can spend; ``dual_bound > fuel_limit`` is the
        proof.
    """

    problem: RobustProblem
    samples: tuple
    sides: int
    multipliers: tuple
    dual_bound: float
    fuel_limit: float

    def to_dict(self) -> dict:
        return {"problem": self.problem.to_dict(), "samples": list(self.samples),
                "sides": self.sides, "multipliers": list(self.multipliers),
                "dual_bound": self.dual_bound, "fuel_limit": self.fuel_limit}


@dataclass(frozen=True)
class RobustMinTime:
    """The certified robust minimum time on a grid (module docstring).

    Attributes
    ----------
    dt : float
        The grid step (s): the answer is for the zero-order-hold grid of this step.
    T_hi : float
        Least horizon found with a plan proven robust (s).
    T_lo : float or None
        Largest horizon proven infeasible (s), None when none was proven.
    steps_hi, steps_lo : int, int or None
        The same in steps.
    plan : RobustPlan
        The certified robust (minimum-fuel) plan at ``T_hi``.
    infeasible : InfeasibleHorizon or None
        The certificate at ``T_lo``.
    certified : bool
        ``steps_hi - steps_lo == 1``: ``T_hi`` is the least feasible horizon of the grid.
    trials : tuple of HorizonTrial
        Every horizon examined, in order.
    """

    dt: float
    T_hi: float
    T_lo: float | None
    steps_hi: int
    steps_lo: int | None
    plan: RobustPlan
    infeasible: InfeasibleHorizon | None
    certified: bool
    trials: tuple

    @property
    def width(self) -> float | None:
        """``T_hi - T_lo`` (s), None without ``T_lo``."""
        return None if self.T_lo is None else self.T_hi - self.T_lo

    def to_dict(self) -> dict:
        return {"grid": f"zero-order hold, fixed step dt = {self.dt!r} s",
                "dt": self.dt, "T_hi": self.T_hi, "T_lo": self.T_lo,
                "steps_hi": self.steps_hi, "steps_lo": self.steps_lo, "width": self.width,
                "certified": self.certified, "plan": self.plan.to_dict(),
                "infeasibility_certificate": None if self.infeasible is None
                else self.infeasible.to_dict(),
                "trials": [t.to_dict() for t in self.trials],
                "trials_note": "the search's record: only the bracket's two ends carry "
                               "certificates (re-checked by imsc-opt verify)"}


def _positive_time(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(name, "a positive time (s)", value) from exc
    if not (np.isfinite(v) and v > 0):
        raise InputError(name, "a positive time (s)", value)
    return v


def robust_min_time(problem, *, tol: float | None = None, horizon: float | None = None,
                    progress=None, **options) -> RobustMinTime:
    """The shortest horizon of a grid at which the robust problem has a plan, certified
    (module docstring).

    Parameters
    ----------
    problem : RobustProblem or callable
        The robust problem (everything but the horizon: its ``T`` is where the search
        starts, its ``T / N`` the grid step), or a factory ``problem(T, N)`` returning the
        robust problem of ``N`` steps over ``T`` (the monotonicity of the module docstring
        holds when it changes nothing else).
    tol : float, optional
        The grid step ``dt`` (s), and so the width of a certified bracket; default the
        problem's ``T / N`` (required with a factory).
    horizon : float, optional
        Where the search starts (the least multiple of ``dt`` not below it): default the
        problem's ``T`` (required with a factory).
    progress : callable, optional
        Called with one-line messages as horizons are examined.
    **options
        Passed to :func:`~imsc_opt.robust.exchange.robust_min_fuel`.

    Returns
    -------
    RobustMinTime

    Raises
    ------
    InputError
        Not a problem, or a bad ``tol``.
    CertificationError
        No horizon up to ``2^MAX_DOUBLINGS`` times the problem's has a plan proven robust,
        or the trials contradict the monotonicity of the module docstring (a defect).
    """
    if isinstance(problem, RobustProblem):
        base = problem

        def make(T, N):
            return dataclasses.replace(base, T=float(T), N=int(N))

        start = float(base.T) if horizon is None else horizon
        if tol is None:
            tol = base.dt
    elif callable(problem):
        make = problem
        if tol is None or horizon is None:
            raise InputError("tol, horizon", "the grid step and the first horizon (s), "
                             "both required with a factory", (tol, horizon))
        start = horizon
    else:
        raise InputError("problem", "a RobustProblem or a factory (T, N) -> RobustProblem",
                         type(problem).__name__)
    dt, start = (_positive_time(name, v) for name, v in (("tol", tol), ("horizon", start)))
    say = progress or (lambda msg: None)
    n0 = max(2, int(np.ceil(start / dt * (1 - 1e-12))))
    cache: dict = {}
    plans: dict = {}
    certs: dict = {}

    def status(n: int) -> str:
        if n in cache:
            return cache[n]
        p = make(n * dt, n)
        if not isinstance(p, RobustProblem):
            raise InputError("problem", "a factory (T, N) -> RobustProblem",
                             type(p).__name__)
        try:
            r = robust_min_fuel(p, **options)
        except RobustInfeasible as exc:
            cache[n] = "infeasible"
            certs[n] = (p, exc)
            detail = f"dual bound {exc.certificate.certified:.6g} > M T = " \
                     f"{float(p.bound) * p.T:.6g}"
        except CertificationError as exc:
            cache[n], detail = "unknown", str(exc)
        else:
            if r.robust:
                cache[n], plans[n] = "feasible", r
                detail = f"robust plan, fuel {r.fuel:.6g}, proof on {r.proof.cells} cells"
            else:
                cache[n], detail = "unknown", f"plan not proven: {r.proof.reason}"
        trials.append(HorizonTrial(steps=n, T=n * dt, status=cache[n], detail=detail))
        say(f"T = {n * dt:.6g} s ({n} steps): {cache[n]}")
        return cache[n]

    trials: list = []
    hi = n0
    for _ in range(MAX_DOUBLINGS + 1):
        if status(hi) == "feasible":
            break
        hi *= 2
    else:
        raise CertificationError(
            f"robust minimum time not found: no plan proven robust up to T = "
            f"{hi // 2 * dt:.6g} s on the grid of step {dt:.6g} s")
    lo = 1                                   # fewer than 2 steps: no problem to pose
    while hi - lo > 1:                       # least horizon proven feasible
        mid = (lo + hi) // 2
        if status(mid) == "feasible":
            hi = mid
        else:
            lo = mid
    lo_b, hi_b = 1, hi
    if hi - 1 >= 2 and status(hi - 1) == "infeasible":
        lo_b = hi - 1
    while hi_b - lo_b > 1:                   # largest horizon proven infeasible below
        mid = (lo_b + hi_b) // 2
        if status(mid) == "infeasible":
            lo_b = mid
        else:
            hi_b = mid
    n_lo = lo_b if cache.get(lo_b) == "infeasible" else None
    inf = [n for n, s in cache.items() if s == "infeasible"]
    if inf and max(inf) >= min(n for n, s in cache.items() if s == "feasible"):
        raise CertificationError(
            f"robust minimum time: horizon {max(inf) * dt:.6g} s proven infeasible but a "
            f"shorter one feasible (contradicts monotonicity: a defect)")
    cert = None
    if n_lo is not None:
        p, exc = certs[n_lo]
        cert = InfeasibleHorizon(problem=p, samples=exc.samples, sides=exc.sides,
                                 multipliers=tuple(float(x) for x in exc.certificate.nu),
                                 dual_bound=float(exc.certificate.certified),
                                 fuel_limit=float(p.bound) * p.T)
    return RobustMinTime(dt=float(dt), T_hi=hi * dt, T_lo=None if n_lo is None else n_lo * dt,
                         steps_hi=int(hi), steps_lo=n_lo, plan=plans[hi], infeasible=cert,
                         certified=bool(n_lo is not None and hi - n_lo == 1),
                         trials=tuple(trials))
