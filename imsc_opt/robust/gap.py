"""The robust decomposition gap: robust IMSC against the certified robust coupled optimum.

The nominal gap (:func:`imsc_opt.gap.optimality_gap`) compares IMSC, every mode
controlled on its own with the modal bounds (5.23) and the forces synthesised by
``F = C^-1 N`` (2.75), with the certified coupled optimum of (5.1-5.4).  The robust gap
asks the same of the plans that hold for **every** controlled frequency within
``omega_r0 [1 - delta, 1 + delta]`` at once:

    gap_robust = J_imsc_robust / J*_robust

* ``J_imsc_robust``: the fuel ``sum_i int |F_i| dt`` of robust IMSC
  (:func:`~imsc_opt.robust.imsc.robust_imsc`: each mode's robust modal problem, total
  residual energy proven at most ``epsilon`` of the initial energy over the whole box);
* ``J*_robust``: the robust coupled optimum, certified in ``[lower, upper]``
  (:func:`~imsc_opt.robust.coupled.robust_coupled_optimum`).

Both on the **same** zero-order-hold grid (``steps`` equal steps of the case's horizon),
with the same residual (energy of the controlled modes at ``T`` relative to the initial
energy) and nominal actuator gains (robust IMSC refuses gain errors, whose mixing of the
modal controls no single-mode proof bounds).  The certified gap is then the interval
``[J_imsc_robust / upper, J_imsc_robust / lower]`` (rounded outwards), and it contains
the true ratio on that grid.

The check that can fail: a robust IMSC plan within the actuator bounds is a feasible
plan of the coupled robust problem (same grid, bounds, box and residual), so
``J_imsc_robust >= J*_robust >= lower`` must hold; a lower bound above the IMSC fuel
proves an error in one of the two certificates, and :func:`robust_gap` raises rather
than print a ratio below 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from imsc_opt.errors import CertificationError, InputError

__all__ = ["RobustGap", "robust_gap", "robust_gap_front", "gap_interval", "FEASIBILITY_TOL",
           "FRONT_DELTAS"]

#: relative slack of ``J_imsc_robust >= lower`` (the IMSC fuel is summed in float64)
FEASIBILITY_TOL = 1e-9
#: frequency half-widths of :func:`robust_gap_front`
FRONT_DELTAS = (0.02, 0.05, 0.10)


def gap_interval(imsc_fuel: float, lower: float, upper: float) -> tuple[float, float]:
    """``[imsc_fuel / upper, imsc_fuel / lower]``, each end rounded outwards by one ulp.

    Raises
    ------
    InputError
        A fuel that is not finite and positive, or ``lower > upper``.
    """
    vals = {"imsc_fuel": imsc_fuel, "lower": lower, "upper": upper}
    for name, v in vals.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(name, "a finite positive fuel", v)
    if lower > upper:
        raise InputError("lower", f"at most upper = {upper!r}", lower)
    return (math.nextafter(imsc_fuel / upper, 0.0),
            math.nextafter(imsc_fuel / lower, math.inf))


@dataclass(frozen=True)
class RobustGap:
    """The certified robust decomposition gap of one case (:func:`robust_gap`).

    Attributes
    ----------
    case : str
    delta, epsilon : float
        Frequency half-width and residual energy tolerance (relative).
    horizon : float
        ``T`` (s).
    steps : int
        Grid steps of both plans.
    imsc_fuel : float
        ``J_imsc_robust`` (case force units x s).
    imsc_nominal_fuel : float
        Robust IMSC's nominal counterpart on the same grid (every mode at ``omega_r0``
        only, same ``epsilon``).
    imsc_closed_form_fuel : float
        The closed-form IMSC design (exact rest at ``omega_r0``): the nominal gap's
        numerator.
    imsc_within_bounds : bool
        Every ``|F_i| <= M_i`` for the robust IMSC forces.
    imsc_residual_bound : float
        Robust IMSC's proven total residual over the box (relative energy).
    global_lower, global_upper : float
        The robust coupled optimum's certified fuel interval.
    global_energy_bound : float
        The coupled plan's proven residual over the box (relative energy).
    ratio_lower, ratio_upper : float
        The certified gap interval (:func:`gap_interval`).
    nominal_ratio : float or None
        The nominal gap ``J_imsc / J_global`` of :func:`imsc_opt.gap.optimality_gap` at the
        same horizon (continuous time, exact rest; the ``gap`` group of ``imsc-opt verify``
        checks it), for comparison; None where it has no certified value.
    imsc_forces : ndarray, shape (m, N)
        The robust IMSC actuator forces (for the independent checks, not in ``to_dict``).
    problem : CoupledRobustProblem
        The coupled robust problem both plans are for (not in ``to_dict``).
    """

    case: str
    delta: float
    epsilon: float
    horizon: float
    steps: int
    imsc_fuel: float
    imsc_nominal_fuel: float
    imsc_closed_form_fuel: float
    imsc_within_bounds: bool
    imsc_residual_bound: float
    global_lower: float
    global_upper: float
    global_energy_bound: float
    ratio_lower: float
    ratio_upper: float
    nominal_ratio: float | None = None
    imsc_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    problem: object = field(default=None, repr=False)

    @property
    def ratio(self) -> float:
        """The interval's midpoint (the interval is the certified statement)."""
        return 0.5 * (self.ratio_lower + self.ratio_upper)

    def to_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items() if k not in ("imsc_forces", "problem")}
        return {**out, "ratio": self.ratio}


def robust_gap(case_or_setup, *, delta: float, epsilon: float = 0.01, steps: int | None = None,
               horizon: float | None = None, coupled=None, progress=None) -> RobustGap:
    """The robust decomposition gap ``J_imsc_robust / J*_robust`` (module docstring).

    Parameters
    ----------
    case_or_setup : str, Case or ControlSetup
        A case with an actuator set and elastic controlled modes.
    delta : float
        Relative frequency half-width of every controlled mode, in ``(0, 1)``.
    epsilon : float
        Residual energy of the controlled modes at ``T`` relative to the initial energy.
    steps : int, optional
        Grid steps of both plans; default the coupled problem's
        (:data:`imsc_opt.robust.coupled.DEFAULT_STEPS`).
    horizon : float, optional
        ``T``; default the case's ``[minfuel]`` horizon.
    coupled : CoupledRobustPlan, optional
        The robust coupled plan of this very problem, already solved (it must match the
        case's problem at ``delta``, ``epsilon``, ``steps`` and ``horizon``, with nominal
        gains); default: solved here.
    progress : callable, optional
        Called with one-line messages.

    Returns
    -------
    RobustGap

    Raises
    ------
    InputError
        Bad ``delta``, ``epsilon``, ``steps`` or ``horizon``; a case without actuators.
    CertificationError
        Either plan not proven robust, robust IMSC outside the actuator bounds (it is
        then no plan of the coupled problem), or ``J_imsc_robust`` below the certified
        lower bound (a contradiction between the certificates).
    """
    from imsc_opt.control_setup import as_setup
    from imsc_opt.robust.coupled import DEFAULT_STEPS, coupled_problem, robust_coupled_optimum
    from imsc_opt.robust.imsc import robust_imsc

    say = progress or (lambda msg: None)
    setup = as_setup(case_or_setup)
    n = DEFAULT_STEPS if steps is None else steps
    name = setup.case.name
    prob = coupled_problem(name, delta=delta, epsilon=epsilon, steps=n, horizon=horizon,
                           setup=setup)
    say(f"robust gap of {name}: robust IMSC on {n} steps")
    imsc = robust_imsc(setup, delta=delta, epsilon=epsilon, steps=n, horizon=prob.T,
                       progress=progress)
    if not imsc.robust:
        raise CertificationError(f"robust gap: robust IMSC not proven ({imsc.status})")
    if not imsc.within_bounds:
        raise CertificationError("robust gap: the robust IMSC forces exceed the actuator "
                                 "bounds, so they are no plan of the coupled problem")
    if coupled is None:
        say(f"robust gap of {name}: the robust coupled optimum on {n} steps")
        plan = robust_coupled_optimum(prob, progress=progress)
    else:
        plan = coupled
        q = getattr(plan, "problem", None)
        same = q is not None and (q.N, q.T, q.delta, q.epsilon, q.gamma) == \
            (prob.N, prob.T, prob.delta, prob.epsilon, 0.0) and \
            np.array_equal(q.omega0, prob.omega0) and np.array_equal(q.C, prob.C)
        if not same:
            raise InputError("coupled", "the robust coupled plan of the same problem "
                             "(case, delta, epsilon, steps, horizon, nominal gains)",
                             type(plan).__name__)
    if not plan.robust:
        raise CertificationError(f"robust gap: the robust coupled plan not proven "
                                 f"({plan.reason})")
    fi = plan.fuel_interval
    if imsc.fuel < fi.lower * (1 - FEASIBILITY_TOL):
        raise CertificationError(
            f"robust gap: J_imsc_robust = {imsc.fuel!r} is below the certified lower bound "
            f"{fi.lower!r} of the coupled optimum, of which it is a feasible plan: one "
            f"of the two certificates is wrong")
    lo, hi = gap_interval(imsc.fuel, fi.lower, fi.upper)
    from imsc_opt.gap import optimality_gap

    nominal = optimality_gap(setup=setup, horizon=prob.T, residual_modes=False,
                             with_lqr=False, anatomy=False).ratio
    return RobustGap(case=name, delta=float(delta), epsilon=float(epsilon),
                     horizon=float(prob.T), steps=int(n), imsc_fuel=float(imsc.fuel),
                     imsc_nominal_fuel=float(imsc.nominal_fuel),
                     imsc_closed_form_fuel=float(imsc.closed_form_fuel),
                     imsc_within_bounds=bool(imsc.within_bounds),
                     imsc_residual_bound=float(imsc.residual_bound),
                     global_lower=float(fi.lower), global_upper=float(fi.upper),
                     global_energy_bound=float(plan.energy_bound),
                     ratio_lower=lo, ratio_upper=hi,
                     nominal_ratio=None if nominal is None else float(nominal),
                     imsc_forces=np.asarray(imsc.forces, dtype=float), problem=prob)


def robust_gap_front(case_or_setup, *, deltas=FRONT_DELTAS, epsilon: float = 0.01,
                     steps: int | None = None, horizon: float | None = None,
                     progress=None) -> tuple:
    """:func:`robust_gap` at every ``delta`` of ``deltas`` (the robust gap's front).

    Returns
    -------
    tuple of RobustGap
        In the order of ``deltas``.
    """
    from imsc_opt.control_setup import as_setup

    ds = tuple(deltas)
    if not ds:
        raise InputError("deltas", "at least one frequency half-width", deltas)
    setup = as_setup(case_or_setup)
    return tuple(robust_gap(setup, delta=d, epsilon=epsilon, steps=steps, horizon=horizon,
                            progress=progress) for d in ds)
