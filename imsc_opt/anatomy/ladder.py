"""The ladder ``J_global <= J_box <= J_imsc`` and the minimum times for one case, bound
and horizon (issue 10, sections 1-2).

``J_imsc / J_global = loss_objective * loss_box`` with ``loss_objective = J_imsc / J_box``
(each mode minimises its own modal fuel instead of the actuators' fuel) and ``loss_box =
J_box / J_global`` (the modal bounds (5.23)).  Each rung is certified
(:mod:`~imsc_opt.anatomy.box`, :func:`imsc_opt.optimum.entry.certified_optimum`), so each loss has
a proven interval; the identity holds for the reported (upper-bound) values.  Checks
(a failure is a :class:`~imsc_opt.errors.CertificationError`, never printed as a result):
``J_global_lower <= J_box`` always, and ``J_box_lower <= J_imsc`` whenever the IMSC
forces respect every ``|F_i| <= M_i`` (then they are a feasible control of the box
problem); when they do not, ``imsc_within_bounds`` is False and that check is not made;
and the proven infeasible horizon is not above the allocated IMSC minimum time
(:func:`check_minimum_times`).

:func:`gap_anatomy` takes plain arguments (a :class:`~imsc_opt.control_setup.
ControlSetup`, the bounds, the horizon) and returns a frozen :class:`GapAnatomy`, so an
atlas can call it per point.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.optimum.certificate import CERT_TOL

#: Widest relative interval ``(J_box - J_box_lower) / J_box`` reported at all: ``J_box``
#: is *certified* by the global optimum's rule (:mod:`~imsc_opt.anatomy.box`: width at
#: most :data:`~imsc_opt.optimum.certificate.CERT_TOL`, never negative beyond the
#: rounding margin); the box LP is not refined in continuous time, so its interval is
#: usually wider (1.7e-5 on ch6 at 5 s, 1.4e-3 on the free lattice) and is then reported
#: as proven bounds with ``J_box_certified`` false.  Wider than this (e.g. a lower bound
#: of -3.7 on the free lattice at 315 s) leaves ``J_box`` and the losses None, with the
#: interval in ``box_message``; a negative interval is refused likewise.
BOX_WIDTH_TOL = 1e-2

__all__ = ["GapAnatomy", "gap_anatomy", "ladder_rows", "check_minimum_times", "times_json"]


@dataclass(frozen=True)
class GapAnatomy:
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
        """The ``gap --json`` keys of the anatomy (README)."""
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
    (README): the times, and whether ``[global_lower, global]`` is certified."""
    return {"imsc": mt.imsc, "imsc_allocated": mt.imsc_allocated,
            "global": mt.global_, "global_lower": mt.global_lower,
            "bounds_allocated": list(mt.allocated_bounds),
            "global_fuel": mt.global_fuel,
            "farkas_phi0_lower": None if mt.farkas is None else mt.farkas.phi0_lower,
            "global_width": mt.global_width, "certified": mt.certified}


def _modal_x0(setup) -> np.ndarray:
    return np.column_stack([setup.initial.displacement[:setup.c],
                            setup.initial.velocity[:setup.c]])


def gap_anatomy(setup, bounds, horizon: float, *, J_imsc: float | None = None,
                imsc_within_bounds: bool | None = None, J_global: float | None = None,
                J_global_lower: float | None = None, steps: int = 2000,
                method: str = "lp", minimum_time: bool = True,
                allocation: bool = True) -> GapAnatomy:
    """The certified ladder (module docstring).

    Parameters
    ----------
    setup : ControlSetup
    bounds : array_like, shape (c,)
        Actuator bounds ``M_i``.
    horizon : float
        Common final time ``T`` (at least the IMSC minimum time of (5.23)).
    J_imsc, imsc_within_bounds, J_global, J_global_lower : optional
        Already computed by :func:`imsc_opt.gap.optimality_gap` (else computed here).
    steps : int
        LP steps of the box problem (and of the global one when computed here).
    method : str
        :func:`imsc_opt.optimum.entry.certified_optimum` path when ``J_global`` is computed here.
    minimum_time, allocation : bool
        Also the minimum times / the allocated bounds.

    Raises
    ------
    CertificationError
        A check of the module docstring fails.
    """
    from imsc_opt.anatomy.box import box_optimum
    from imsc_opt.gap import no_ratio
    from imsc_opt.minfuel.audit import certified_design
    from imsc_opt.optimum import certified_optimum, global_problem
    from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError

    t0 = time.perf_counter()
    M = np.broadcast_to(np.asarray(bounds, float), (setup.c,)).copy()
    T = float(horizon)
    design, _ = certified_design(setup=setup, bound=M, horizon=T)
    Nhat = np.asarray(design.bounds.Nhat, float)
    if J_imsc is None:
        J_imsc = float(design.fuel)
        imsc_within_bounds = bool(design.synthesis.all_within_bounds)
    if imsc_within_bounds is None:
        imsc_within_bounds = bool(design.synthesis.all_within_bounds)
    prob = global_problem(setup, M, T)
    if J_global is None:
        g = certified_optimum(prob, steps, method)
        J_global, J_global_lower = g.fuel, g.lower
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
        ratio=no_ratio(float(J_imsc), float(J_global))[0], loss_objective=lo, loss_box=lb,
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


def ladder_rows(a: GapAnatomy) -> list[tuple[str, float | None, str]]:
    """``(rung, value, note)`` from the lowest to the highest fuel, for tables and the
    report's bar chart."""
    rows = [("J_global (coupled optimum)", a.J_global,
             f"certified, lower {a.J_global_lower:.10g}"),
            ("J_box (coupled, inside the modal box 5.23)", a.J_box,
             a.box_message if a.J_box_lower is None else
             f"lower {a.J_box_lower:.10g}"),
            ("J_imsc_allocated (IMSC, allocated bounds)", a.J_imsc_allocated,
             a.allocation_message[:60]),
            ("J_imsc (IMSC as published, 5.23)", a.J_imsc,
             "" if a.imsc_within_bounds else "breaks an actuator bound")]
    return rows


def gap_at_minimum_time(case, bound=None, steps: int = 2000, announce=None) -> dict:
    """``imsc-opt gap --horizon min``: the coupled problem at its certified minimum time.

    At ``T = T_global`` (proven feasible, :func:`~imsc_opt.anatomy.min_time.
    minimum_times`; ``global_lower`` proven infeasible) the global fuel is bounded by
    :func:`~imsc_opt.anatomy.box.box_optimum` with no box rows (feasible corrected
    control; continuous-time dual lower bound).  That interval is certified by the
    global optimum's rule (``certified``, ``certificate_message``): at the minimum time
    the LP is nearly degenerate and the interval is usually wider than
    :data:`~imsc_opt.optimum.certificate.CERT_TOL` (5.5e-3 on ch6), so the two values
    are then proven bounds, not a certified fuel; a negative interval is a
    :class:`~imsc_opt.errors.CertificationError`.  The design IMSC has at ``T`` is
    audited (:func:`~imsc_opt.minfuel.audit.certified_design`).  IMSC has a plan there only if
    ``T >= max_r T_min,r(Nhat_r)``; otherwise ``J_imsc`` is null with the reason.
    """
    from imsc_opt.anatomy.box import box_optimum
    from imsc_opt.anatomy.min_time import minimum_times
    from imsc_opt.control_setup import control_setup
    from imsc_opt.minfuel.audit import certified_design
    from imsc_opt.minfuel.bounds import modal_bounds
    from imsc_opt.optimum import global_problem

    setup = control_setup(case)
    M = np.asarray(setup.case.bounds(setup.c) if bound is None else bound, float)
    M = np.broadcast_to(M, (setup.c,)).copy() if M.ndim == 0 or M.size == 1 else M
    if M.shape != (setup.c,) or np.any(~np.isfinite(M)) or np.any(M <= 0):
        raise InputError("bound", f"one positive bound or {setup.c} (one per actuator)",
                         bound)
    Nhat = modal_bounds(setup.C, M, omega=setup.omega_controlled).Nhat
    if announce is not None:
        announce()
    prob = global_problem(setup, M, float(setup.case.minfuel_horizon))
    mt = minimum_times(setup.omega_controlled, _modal_x0(setup), setup.C, M, Nhat, prob)
    T = mt.global_
    out = {"case": setup.case.name, "horizon": T, "at_minimum_time": True,
           "bounds": [float(m) for m in M], "minimum_time": times_json(mt)}
    none = np.zeros((0, setup.c))
    b = box_optimum(prob.with_horizon(T), none, np.zeros(0), steps)
    if b.feasible and not b.valid:
        raise CertificationError(f"the global fuel at the minimum time T = {T:.9g} s: "
                                 f"{b.verdict}")
    out["J_global"] = b.upper
    out["J_global_lower"] = b.lower
    out["certificate_gap"] = b.width
    out["certified"] = b.certified
    out["certificate_message"] = (
        f"certified interval, width {b.width:.1e}" if b.certified else b.verdict)
    out["J_imsc"] = None
    out["J_imsc_message"] = ""
    if T >= mt.imsc:
        d, _ = certified_design(setup=setup, bound=M, horizon=T)
        out["J_imsc"] = float(d.fuel)
        out["individual_bounds_hold"] = bool(d.synthesis.all_within_bounds)
    else:
        out["J_imsc_message"] = (f"IMSC (5.23) has no plan: T = {T:.9g} s is below its "
                                 f"minimum time {mt.imsc:.9g} s")
    return out
