"""The rungs of the ladder ``J_global <= J_box <= J_imsc`` from a solved gap (report
Ch. V.1, 5.1-5.24): the box optimum, the allocated bounds and the minimum times, with
the checks of :mod:`~imsc_opt.anatomy.ladder`.

:func:`anatomy_rungs` takes what :func:`imsc_opt.gap.optimality_gap` has already solved
(the audited IMSC design, the global problem and its certified optimum), so the gap can
carry its anatomy without solving anything twice; :func:`~imsc_opt.anatomy.ladder.
gap_anatomy` is the stand-alone call, which solves those first.  This module imports
nothing from :mod:`imsc_opt.gap` (which imports it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.optimum.certificate import CERT_TOL
from imsc_opt.results import Result

__all__ = ["BOX_WIDTH_TOL", "TIMES_TOL", "GapAnatomy", "anatomy_rungs",
           "check_minimum_times", "times_json"]

#: Widest relative interval ``(J_box - J_box_lower) / J_box`` reported at all: ``J_box``
#: is *certified* by the global optimum's rule (:mod:`~imsc_opt.anatomy.box`: width at
#: most :data:`~imsc_opt.optimum.certificate.CERT_TOL`, never negative beyond the
#: rounding margin); the box LP is not refined in continuous time, so its interval is
#: usually wider (1.7e-5 on ch6 at 5 s, 1.4e-3 on the free lattice) and is then reported
#: as proven bounds with ``J_box_certified`` false.  Wider than this (e.g. a lower bound
#: of -3.7 on the free lattice at 315 s) leaves ``J_box`` and the losses None, with the
#: interval in ``box_message``; a negative interval is refused likewise.
BOX_WIDTH_TOL = 1e-2


@dataclass(frozen=True, repr=False)
class GapAnatomy(Result):
    """The certified ladder for one case, bound and horizon (module docstring).

    Attributes
    ----------
    case : str
    horizon : float
    bounds : tuple of float
        ``M_i``.
    Nhat : tuple of float
        (5.23).
    J_imsc : float
    J_box, J_box_lower : float or None
        ``J_box`` (feasible upper bound) and its proven lower bound; None with
        ``box_message`` when the box LP is infeasible, its interval negative or wider
        than :data:`BOX_WIDTH_TOL`.
    box_width : float or None
    box_message : str
    J_box_certified : bool
        ``[J_box_lower, J_box]`` is certified by the global optimum's rule (width at most
        :data:`~imsc_opt.optimum.certificate.CERT_TOL`); False: proven bounds only.
    J_global, J_global_lower : float
    ratio : float or None
        ``J_imsc / J_global`` (None where ``J_global`` is 0: nothing to control).
    loss_objective, loss_box : float or None
        ``J_imsc / J_box`` and ``J_box / J_global`` (product: ``ratio``).
    loss_objective_interval, loss_box_interval : tuple or None
        Proven ``(low, high)`` from the certificates.
    loss_certified : bool
        The loss intervals are certified (both rungs' intervals are: ``J_box_certified``).
    imsc_within_bounds : bool
        Every ``|F_i| <= M_i`` of the IMSC design.
    J_imsc_allocated : float or None
    bounds_allocated : tuple or None
    allocation : Allocation or None
    allocation_message : str
    minimum_time : MinimumTimes or None
    box : BoxOptimum or None
    seconds : float
    """

    _summary = (("case", "case", ""), ("horizon", "horizon", "s"),
                ("J_global", "J_global", "lbf s"), ("J_box", "J_box", "lbf s"),
                ("J_imsc", "J_imsc", "lbf s"), ("loss_objective", "loss_objective", ""),
                ("loss_box", "loss_box", ""), ("seconds", "seconds", "s"))

    case: str
    horizon: float
    bounds: tuple
    Nhat: tuple
    J_imsc: float
    J_box: float | None
    J_box_lower: float | None
    box_width: float | None
    box_message: str
    J_global: float
    J_global_lower: float
    ratio: float
    loss_objective: float | None
    loss_box: float | None
    loss_objective_interval: tuple | None
    loss_box_interval: tuple | None
    imsc_within_bounds: bool
    J_imsc_allocated: float | None
    bounds_allocated: tuple | None
    allocation: object | None
    allocation_message: str
    minimum_time: object | None
    box: object | None
    seconds: float
    J_box_certified: bool = False
    loss_certified: bool = False

    def to_json(self) -> dict:
        """The ``gap --json`` keys of the anatomy (the user guide's "Output and exit status")."""
        mt = self.minimum_time
        al = self.allocation
        return {
            "J_box": self.J_box, "J_box_lower": self.J_box_lower,
            "box_width": self.box_width, "box_message": self.box_message,
            "J_box_certified": self.J_box_certified, "loss_certified": self.loss_certified,
            "loss_objective": self.loss_objective, "loss_box": self.loss_box,
            "loss_objective_interval": (list(self.loss_objective_interval)
                                        if self.loss_objective_interval else None),
            "loss_box_interval": (list(self.loss_box_interval)
                                  if self.loss_box_interval else None),
            "J_imsc_allocated": self.J_imsc_allocated,
            "bounds_allocated": (list(self.bounds_allocated)
                                 if self.bounds_allocated else None),
            "allocation": None if al is None else {
                "J_imsc_5_23": al.fuel_5_23, "J_imsc_5_23_equal": al.fuel_5_23_equal,
                "separable_bound": al.separable_bound,
                "max_force_ratio": al.max_force_ratio, "global": al.global_,
                "separable_global": al.separable_global,
                "convex_measured": al.convexity.convex,
                "decreasing_measured": al.convexity.decreasing,
                "min_second_difference": al.convexity.min_second_difference,
                "fuel_spread": al.fuel_spread, "fuel_digits": al.fuel_digits,
                "minimiser_unique": al.minimiser_unique,
                "deterministic": al.deterministic, "message": al.message},
            "allocation_message": self.allocation_message,
            "minimum_time": None if mt is None else times_json(mt),
            "anatomy_seconds": self.seconds}


def times_json(mt) -> dict:
    """The ``minimum_time`` JSON of a :class:`~imsc_opt.anatomy.min_time.MinimumTimes`
    (the user guide's "Output and exit status"): the times, and whether
    ``[global_lower, global]`` is certified."""
    return {"imsc": mt.imsc, "imsc_allocated": mt.imsc_allocated,
            "global": mt.global_, "global_lower": mt.global_lower,
            "bounds_allocated": list(mt.allocated_bounds),
            "global_fuel": mt.global_fuel,
            "farkas_phi0_lower": None if mt.farkas is None else mt.farkas.phi0_lower,
            "global_width": mt.global_width, "certified": mt.certified}


def _modal_x0(setup) -> np.ndarray:
    return np.column_stack([setup.initial.displacement[:setup.c],
                            setup.initial.velocity[:setup.c]])



def anatomy_rungs(setup, M, T: float, prob, Nhat, *, J_imsc: float,
                  imsc_within_bounds: bool, J_global: float, J_global_lower: float,
                  ratio: float | None, steps: int = 2000, minimum_time: bool = True,
                  allocation: bool = True, t0: float | None = None) -> GapAnatomy:
    """The ladder from a solved gap (module docstring).

    Parameters
    ----------
    setup : ControlSetup
    M : ndarray, shape (c,)
        Actuator bounds.
    T : float
        Common final time (s).
    prob : FuelProblem
        The global problem (5.1-5.4) at ``T`` (:func:`imsc_opt.optimum.entry.global_problem`).
    Nhat : array_like, shape (c,)
        The modal bounds (5.23) of the audited IMSC design.
    J_imsc, imsc_within_bounds : float, bool
        The audited IMSC design's fuel and whether it respects every ``|F_i| <= M_i``.
    J_global, J_global_lower, ratio
        The certified global optimum's interval and ``J_imsc / J_global``.
    steps : int
        LP steps of the box problem.
    minimum_time, allocation : bool
        Also the minimum times / the allocated bounds.
    t0 : float, optional
        ``time.perf_counter()`` at the start of the anatomy (``seconds``).

    Raises
    ------
    CertificationError
        A check of :mod:`~imsc_opt.anatomy.ladder` fails.
    """
    from imsc_opt.anatomy.box import box_optimum
    from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError

    t0 = time.perf_counter() if t0 is None else t0
    box = None
    J_box = J_box_lower = width = None
    msg = ""
    try:
        box = box_optimum(prob, setup.C, Nhat, steps)
    except InfeasibleHorizonError as exc:
        msg = f"box LP infeasible at T = {T:g} s ({exc.status})"
    if box is not None:
        if box.valid and box.width <= BOX_WIDTH_TOL:
            J_box, J_box_lower, width = box.upper, box.lower, box.width
            msg = (f"certified interval, width {box.width:.1e} ({box.steps} LP steps, "
                   f"lower bound by continuous-time duality)" if box.certified else
                   f"proven bounds [{box.lower:.10g}, {box.upper:.10g}], not certified: "
                   f"width {box.width:.1e} above {CERT_TOL:g}, the global optimum's "
                   f"threshold ({box.steps} LP steps)")
        elif box.valid:
            msg = (f"not certified: interval [{box.lower:.6g}, {box.upper:.6g}], width "
                   f"{box.width:.1e} above {BOX_WIDTH_TOL:g} ({box.steps} LP steps)")
            J_box_lower = box.lower
        elif box.feasible:      # a negative interval: neither bound is used
            msg = f"refused: {box.verdict}"
        else:
            msg = f"upper bound not feasible: {box.reason}"
            J_box_lower = box.lower
    if J_box is not None and J_box < J_global_lower * (1 - 1e-12):
        raise CertificationError(f"J_box = {J_box:.12g} below the proven J_global lower "
                                 f"bound {J_global_lower:.12g}")
    if J_box_lower is not None and imsc_within_bounds and J_box_lower > J_imsc * (1 + 1e-12):
        raise CertificationError(f"J_box lower bound {J_box_lower:.12g} above J_imsc = "
                                 f"{J_imsc:.12g}, a feasible control of the box problem")
    lo_int = lb_int = None
    lo = lb = None
    if J_box is not None and J_box > 0 and J_global > 0:     # else nothing to compare
        lo, lb = J_imsc / J_box, J_box / J_global
        lo_int = (J_imsc / J_box, J_imsc / J_box_lower if J_box_lower > 0 else np.inf)
        lb_int = (max(J_box_lower / J_global, 1.0), J_box / J_global_lower)
    X = _modal_x0(setup)
    alloc = None
    amsg = "not computed"
    if allocation:
        from imsc_opt.anatomy.allocation import allocate

        try:
            alloc = allocate(setup.omega_controlled, X, setup.C, M, T, Nhat)
            amsg = alloc.message
        except InputError as exc:
            amsg = str(exc)
    mt = None
    if minimum_time:
        from imsc_opt.anatomy.min_time import minimum_times

        mt = minimum_times(setup.omega_controlled, X, setup.C, M, Nhat, prob)
        check_minimum_times(mt)
    return GapAnatomy(
        case=setup.case.name, horizon=T, bounds=tuple(float(m) for m in M),
        Nhat=tuple(float(v) for v in Nhat), J_imsc=float(J_imsc), J_box=J_box,
        J_box_lower=J_box_lower, box_width=width, box_message=msg,
        J_global=float(J_global), J_global_lower=float(J_global_lower),
        ratio=ratio, loss_objective=lo, loss_box=lb,
        loss_objective_interval=lo_int, loss_box_interval=lb_int,
        imsc_within_bounds=bool(imsc_within_bounds),
        J_imsc_allocated=None if alloc is None else alloc.fuel,
        bounds_allocated=None if alloc is None else alloc.bounds, allocation=alloc,
        allocation_message=amsg, minimum_time=mt, box=box,
        seconds=time.perf_counter() - t0,
        J_box_certified=bool(J_box is not None and box.certified),
        loss_certified=bool(lo is not None and box.certified))



#: Relative rounding allowed between the proven infeasible horizon and the allocated IMSC
#: minimum time (both exact to a few ulps: a Farkas certificate with its own margin, a
#: closed-form minimum time rounded up)
TIMES_TOL = 1e-9


def check_minimum_times(mt) -> None:
    """The allocated IMSC design is a feasible control of the coupled problem (its forces
    respect every ``|F_i| <= M_i``), so the coupled minimum time is at most
    ``imsc_allocated``: a proven infeasible horizon ``global_lower`` above it is a
    contradiction (:class:`~imsc_opt.errors.CertificationError`).  The feasible ``global_``
    is compared within its bracket, not against ``imsc_allocated``: found by bisection
    on a zero-order-hold grid it may lie above the true minimum time, and does where IMSC
    is the global optimum (one mode, one actuator: 1.3e-6 above on Ch. VI's mode 1)."""
    if mt.global_lower is not None and \
            mt.global_lower > mt.imsc_allocated * (1 + TIMES_TOL):
        raise CertificationError(
            f"horizon {mt.global_lower:.9g} s proven infeasible for the coupled problem, "
            f"above the allocated IMSC minimum time {mt.imsc_allocated:.9g} s, a feasible "
            "control of it")

