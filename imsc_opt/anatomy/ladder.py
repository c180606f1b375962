"""The ladder ``J_global <= J_box <= J_imsc`` and the minimum times for one case, bound
and horizon.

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
from os import PathLike

import numpy as np

from imsc_opt.anatomy.rungs import (  # noqa: F401 -- re-exported: their documented home
    BOX_WIDTH_TOL,
    TIMES_TOL,
    GapAnatomy,
    _modal_x0,
    anatomy_rungs,
    check_minimum_times,
    times_json,
)
from imsc_opt.cases import Case
from imsc_opt.control_setup import ControlSetup, actuator_bounds, as_setup
from imsc_opt.errors import CertificationError

__all__ = ["GapAnatomy", "gap_anatomy", "ladder_rows", "check_minimum_times", "times_json"]


def gap_anatomy(setup: ControlSetup | Case | str | PathLike | None = None, bounds=None,
                horizon="case", *, J_imsc: float | None = None,
                imsc_within_bounds: bool | None = None, J_global: float | None = None,
                J_global_lower: float | None = None, steps: int = 2000,
                method: str = "lp", minimum_time: bool = True,
                allocation: bool = True) -> GapAnatomy:
    """The certified ladder (module docstring).

    :func:`imsc_opt.gap.optimality_gap` returns it too (``anatomy=True``, its
    ``anatomy`` attribute) without solving the global problem twice.

    Parameters
    ----------
    setup : ControlSetup, Case, str or path-like, optional
        A control setup, or a case in any form :func:`~imsc_opt.cases.load_case` accepts
        (``gap_anatomy("ch6")``); default the Ch. VI case.
    bounds : float or array_like, shape (c,), optional
        Actuator bounds ``M_i``; default the case's.
    horizon : float, "case" or None
        Common final time ``T`` (at least the IMSC minimum time of (5.23)): ``"case"``
        (default) the case's horizon or the largest modal minimum time if longer, None
        that minimum time, as in :func:`imsc_opt.gap.optimality_gap`.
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
    InputError
        A bad case, bound or horizon (one line naming it).
    CertificationError
        A check of the module docstring fails.
    """
    from imsc_opt.gap import no_ratio
    from imsc_opt.minfuel.audit import certified_design
    from imsc_opt.optimum import certified_optimum, global_problem

    t0 = time.perf_counter()
    setup = as_setup(setup)
    M = actuator_bounds(setup, bounds)
    if not (horizon is None or isinstance(horizon, str)):
        horizon = float(horizon)
    design, _ = certified_design(setup=setup, bound=M, horizon=horizon)
    T = float(design.horizon)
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
    return anatomy_rungs(setup, M, T, prob, Nhat, J_imsc=J_imsc,
                         imsc_within_bounds=imsc_within_bounds, J_global=J_global,
                         J_global_lower=J_global_lower,
                         ratio=no_ratio(float(J_imsc), float(J_global))[0], steps=steps,
                         minimum_time=minimum_time, allocation=allocation, t0=t0)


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
    from imsc_opt.minfuel.audit import certified_design
    from imsc_opt.minfuel.bounds import modal_bounds
    from imsc_opt.optimum import global_problem

    setup = as_setup(case)
    M = actuator_bounds(setup, bound)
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
