"""One robust study, as ``imsc-opt robust`` runs it: the problem built from a case, the
certified robust plan, the certified nominal plan and the baselines, each with its
verified band.

Problems (:func:`study_problem`):

* a rest-to-rest move case (one rigid and one elastic controlled mode, one actuator, a
  ``[target]``), such as the packaged ``two_mass`` benchmark (the default) or a user's own
  case file: the problem built from the case's modes, actuator, bound and move
  (:func:`~imsc_opt.robust.case_problem.move_problem`; for ``two_mass`` it is
  :func:`~imsc_opt.robust.modes.two_mass` with ``k = 1``, ``|u| <= 1``, move of 1);
  residual amplitude relative to the move;
* a lattice case with ``mode = r``: the controlled mode ``r`` of the case's control setup
  (:func:`imsc_opt.control_setup.control_setup`), its frequency and initial modal state,
  bounded by the modal bound ``Nhat_r = a_r sum_i M_i / ||C^-1||_1`` (5.23) of the case's
  actuator bounds (as ``imsc-opt minfuel CASE`` does), residual energy relative to the
  initial one (:func:`~imsc_opt.robust.modes.single_mode`).

The coupled robust problem over all controlled modes of a case is
:func:`imsc_opt.robust.coupled.robust_coupled_optimum` (``imsc-opt robust CASE`` without
``--mode``); a study is one mode or a move case, so without ``mode`` a case that is not a
move case raises :class:`NotAvailable` here, never a stand-in result.

Every number of a :class:`RobustStudy` is certified or checked: the robust and the
nominal fuels are weak-duality intervals with a proven plan (the nominal plan is the
robust one on the single frequency ``omega0``), and every band is bracketed by exact
evaluation and proven inside (:func:`~imsc_opt.robust.baselines.verified_band`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.baselines import (
    SHAPERS,
    VerifiedBand,
    robust_time_optimal,
    shaped_plan,
    verified_band,
)
from imsc_opt.robust.case_problem import two_mass_form
from imsc_opt.robust.exchange import RobustPlan, robust_min_fuel
from imsc_opt.robust.front import RobustFront, robust_front
from imsc_opt.robust.modes import Plan, RobustProblem, _delta, single_mode

__all__ = ["BENCHMARK", "COUPLED_UNAVAILABLE", "NotAvailable", "Baseline", "RobustStudy",
           "study_problem", "robust_study"]

#: The benchmark problem's case name.
BENCHMARK = "two_mass"
#: Why a lattice case without a mode is refused (exit 3).
COUPLED_UNAVAILABLE = ("a robust study is one mode of a lattice case (give mode R); the "
                       "coupled problem over all its modes is "
                       "imsc_opt.robust.coupled.robust_coupled_optimum")


class NotAvailable(CertificationError):
    """A problem this toolkit does not solve yet (exit 3 with the reason, no result)."""


@dataclass(frozen=True)
class Baseline:
    """A baseline design with its verified band at the study's tolerance.

    Attributes
    ----------
    name : str
        ``"nominal"``, ``"ZV shaped"`` ..., ``"robust time-optimal (order 1)"`` ...
    kind : str
        ``"nominal"``, ``"shaped"`` or ``"derivative"``.
    plan : Plan
    fuel : float
        ``int |u| dt`` of the plan, exactly from its jumps.
    duration : float
        The plan's last jump (s).
    band : VerifiedBand
    """

    name: str
    kind: str
    plan: Plan
    fuel: float
    duration: float
    band: VerifiedBand

    def to_dict(self) -> dict:
        return {"name": self.name, "kind": self.kind, "fuel": self.fuel,
                "duration": self.duration, "band": self.band.to_dict(),
                "plan": self.plan.to_dict()}


@dataclass(frozen=True)
class RobustStudy:
    """Outcome of :func:`robust_study`.

    Attributes
    ----------
    case : str
    mode : int or None
    problem : RobustProblem
    bound_note : str
        Which input bound the problem uses, in one line.
    robust : RobustPlan
        The certified robust plan (``robust.robust`` is True: otherwise
        :func:`robust_study` raised).
    nominal : RobustPlan
        The certified plan of the same problem on ``omega0`` alone.
    band : VerifiedBand
        The robust plan's verified band at ``epsilon`` (contains the design interval).
    above_nominal : (float, float)
        ``fuel / nominal fuel - 1`` bracketed by the two fuel intervals.
    baselines : tuple of Baseline
    front : RobustFront or None
    """

    case: str
    mode: int | None
    problem: RobustProblem
    bound_note: str
    robust: RobustPlan
    nominal: RobustPlan
    band: VerifiedBand
    above_nominal: tuple
    baselines: tuple
    front: RobustFront | None

    def to_dict(self) -> dict:
        return {"case": self.case, "mode": self.mode, "problem": self.problem.to_dict(),
                "bound": self.bound_note, "robust_plan": self.robust.to_dict(),
                "nominal_plan": self.nominal.to_dict(), "verified_band": self.band.to_dict(),
                "above_nominal": list(self.above_nominal),
                "baselines": [b.to_dict() for b in self.baselines],
                "front": None if self.front is None else self.front.to_dict()}


def _plan_fuel(plan: Plan) -> float:
    level = -np.cumsum(plan.jumps)
    return float(np.sum(np.abs(level[:-1]) * np.diff(plan.times)))


def study_problem(case: str | None, *, delta: float, epsilon: float = 0.01,
                  gamma: float = 0.0, mode: int | None = None, horizon: float | None = None,
                  steps: int = 200, setup=None) -> tuple[RobustProblem, str]:
    """The robust problem of a case (module docstring) and the one-line note of its bound.

    ``setup`` may pass the case's :class:`~imsc_opt.control_setup.ControlSetup` when
    already built; with it, ``mode`` also takes one mode of a move case (the disturbed
    mode alone, as ``imsc-opt verify`` checks it), which the command refuses.

    Raises
    ------
    InputError
        Bad ``delta`` (not in ``[0, 1)``), ``epsilon`` (not positive), ``gamma``, ``mode``
        (not a controlled, elastic, excited mode), ``horizon`` or ``steps``.
    NotAvailable
        A case that is not a move case without ``mode`` (:data:`COUPLED_UNAVAILABLE`).
    """
    d = _delta(delta)
    try:
        eps = float(epsilon)
    except (TypeError, ValueError) as exc:
        raise InputError("epsilon", "a positive tolerance", epsilon) from exc
    if not np.isfinite(eps) or eps <= 0:
        raise InputError("epsilon", "a positive tolerance", epsilon)
    if not isinstance(steps, (int, np.integer)) or steps < 2:
        raise InputError("steps", "an integer of at least 2", steps)
    if horizon is not None and not (np.isfinite(float(horizon)) and float(horizon) > 0):
        raise InputError("horizon", "a positive finite time (s)", horizon)
    from imsc_opt.cases import load_case
    from imsc_opt.control_setup import control_setup
    from imsc_opt.robust.case_problem import is_move_case, move_problem

    c = setup.case if setup is not None else load_case(case or BENCHMARK)
    # a move case's problem is the move; one of its modes alone only with a setup given
    # (``imsc-opt verify`` on a case whose initial state excites the elastic mode)
    if is_move_case(c) and (mode is None or setup is None):
        if mode is not None:
            raise InputError("mode", f"none for a rest-to-rest move case such as "
                             f"{BENCHMARK} (one elastic mode)", mode)
        if gamma:
            raise InputError("gamma", f"0 for a rest-to-rest move case such as {BENCHMARK} "
                             "(a gain error would miss the rigid move)", gamma)
        s = setup if setup is not None else control_setup(c, imsc=False)
        return move_problem(s, delta=d, epsilon=eps, horizon=horizon, steps=int(steps))
    if mode is None:
        raise NotAvailable(COUPLED_UNAVAILABLE)
    from imsc_opt.minfuel.bounds import modal_bounds

    s = setup if setup is not None else control_setup(c)
    if not isinstance(mode, (int, np.integer)) or not 1 <= mode <= s.c:
        raise InputError("mode", f"a controlled mode of {s.case.name}, 1 to {s.c}", mode)
    r = int(mode) - 1
    w = float(s.omega_controlled[r])
    if w <= 0:
        raise InputError("mode", f"an elastic mode (mode {mode} is a rigid-body mode)", mode)
    q0, v0 = float(s.initial.displacement[r]), float(s.initial.velocity[r])
    if q0 == 0 and v0 == 0:
        raise InputError("mode", f"a mode the case's initial state excites (mode {mode} of "
                         f"{s.case.name} starts at rest)", mode)
    M = list(s.case.bounds(s.c))
    b = modal_bounds(s.C, M, omega=s.omega_controlled)
    Nhat = float(b.Nhat[r])
    T = float(s.case.minfuel_horizon) if horizon is None else float(horizon)
    p = single_mode(w, delta=d, T=T, N=int(steps), epsilon=eps, q0=q0, v0=v0, bound=Nhat,
                    gain_error=gamma)
    Ms = f"{M[0]:g}" if len(set(M)) == 1 else ",".join(f"{m:g}" for m in M)
    return p, (f"bound: modal bound Nhat_{mode} = {Nhat:.6g} from the case's actuator "
               f"bounds M = {Ms} by (5.23)")


def robust_study(case: str | None, *, delta: float, epsilon: float = 0.01,
                 gamma: float = 0.0, mode: int | None = None, shaper: str | None = None,
                 horizon: float | None = None, steps: int = 200, front=None,
                 progress=None) -> RobustStudy:
    """The certified robust plan of a case's problem with its nominal plan and baselines.

    Parameters
    ----------
    case : str or None
        A move case (``"two_mass"``, the default, or a case file) or a lattice case
        (then ``mode`` is required).
    delta, epsilon, gamma, mode, horizon, steps
        See :func:`study_problem`.
    shaper : {"zv", "zvd", "ei", "ei2"}, optional
        Also the nominal plan convolved with this shaper (over ``T`` minus its duration).
    front : sequence of float, optional
        Also the certified fuel-robustness front at these ``delta``.
    progress : callable, optional
        Called with one-line messages as the steps start (progress).

    Raises
    ------
    InputError
        Bad input (:func:`study_problem`, an unknown shaper).
    NotAvailable
        The coupled problem (no mode).
    CertificationError
        An infeasible robust problem (proven), or a plan
        whose robustness is not proven (the reason from its proof).
    """
    say = progress or (lambda msg: None)
    if shaper is not None and shaper not in SHAPERS:
        raise InputError("shaper", f"one of {', '.join(SHAPERS)}", shaper)
    p, note = study_problem(case, delta=delta, epsilon=epsilon, gamma=gamma, mode=mode,
                            horizon=horizon, steps=steps)
    say(f"robust plan: exchange over [{p.omega_lo:.6g}, {p.omega_hi:.6g}] rad/s")
    rp = robust_min_fuel(p, on_iteration=lambda it, n, m: say(
        f"  iteration {it}: {n} frequencies, worst residual {m:.4g}"))
    if not rp.robust:
        raise CertificationError(f"robust plan not certified: {rp.proof.reason or rp.status}")
    say("nominal plan (omega0 alone) and verified bands")
    nom = robust_min_fuel(p.with_band(p.omega0, p.omega0))
    if not nom.robust:
        raise CertificationError(f"nominal plan not certified: {nom.proof.reason}")
    band = verified_band(p, rp.plan)
    if not band.proven:
        raise CertificationError(f"robust plan's band not proven: {band.reason}")
    fi, fn = rp.fuel_interval, nom.fuel_interval
    above = (fi.lower / fn.upper - 1, fi.upper / fn.lower - 1) if fn.lower > 0 else \
        (float("nan"), float("nan"))
    base = [Baseline("nominal", "nominal", nom.plan, nom.fuel, float(nom.plan.times[-1]),
                     verified_band(p, nom.plan))]
    if shaper is not None:
        say(f"{shaper} shaped nominal plan")
        sp = shaped_plan(p, shaper)
        base.append(Baseline(f"{shaper.upper()} shaped", "shaped", sp.plan, sp.fuel,
                             float(sp.plan.times[-1]), verified_band(p, sp.plan)))
    k = two_mass_form(p)
    if k is not None:                   # the derivative designs of the two-mass form
        for order in (1, 2):
            say(f"robust time-optimal design, order {order}")
            dd = robust_time_optimal(k, order, tol=p.epsilon, move=p.move)
            base.append(Baseline(f"robust time-optimal (order {order})", "derivative",
                                 dd.plan, _plan_fuel(dd.plan), dd.tf, dd.band))
    fr = None
    if front is not None:
        say("fuel-robustness front")
        fr = robust_front(p, front, on_point=lambda pt: say(
            f"  delta {pt.delta:g}: {pt.status}"))
    return RobustStudy(case=case or BENCHMARK, mode=mode, problem=p, bound_note=note,
                       robust=rp, nominal=nom, band=band, above_nominal=above,
                       baselines=tuple(base), front=fr)
