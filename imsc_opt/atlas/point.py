"""One point of the gap atlas: a design a user could choose, and its gap (issue "gap atlas").

A point is a flat dict of parameters (a row of the atlas table): the case (``ch6`` or
``free``), the actuator set, the number ``c`` of controlled modes (as many actuators), the
actuator bound ``M`` (every actuator), the common final time, the impulse (node, DOF
type) and whether to compute the columns that need many solves (``anatomy``).
:func:`gap_point` evaluates it and returns the row's outputs, every number checked:

- ``J_imsc``: the closed-form IMSC design (bounds 5.23, simultaneous arrival 5.55,
  synthesis 2.75), audited (:func:`imsc_opt.minfuel.audit.audit_design`); None with the
  reason in ``imsc_note`` when IMSC has no plan at the horizon (it is below IMSC's
  minimum time ``max_r T_min,r(Nhat_r)``).
- ``J_global``, ``J_global_lower``: the certified optimum of the coupled problem
  (5.1-5.4), :func:`imsc_opt.optimum.entry.certified_optimum` with ``method="auto"`` (the dual path,
  falling back to the LP path); a point whose optimum cannot be certified fails (the row
  keeps the error).
- the anatomy columns (:mod:`imsc_opt.anatomy`) when ``anatomy = 1``.

The structure and its modes are computed once per worker process and case
(:func:`imsc_opt.sweep._case_modes`), so a point costs only the designs and the solves.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np

from imsc_opt.errors import InputError, SolverError

#: the longest horizon of the horizon grid (s), as the issue asks ("to 20 s")
GRID_T_MAX = 20.0

#: the first grid horizon is this multiple of the certified global minimum time: at the
#: minimum time itself the coupled problem has a single feasible control (the LP is
#: degenerate and the fuel equals the minimum-time control's)
GRID_T_FIRST = 1.01


def _setup(params: dict):
    """The control setup of the point (the case with its actuators, c, bound, impulse)."""
    from imsc_opt.actuators import parse_actuators
    from imsc_opt.cases import load_case
    from imsc_opt.control_setup import control_setup
    from imsc_opt.sweep.tasks import _case_modes

    base = load_case(params["case"])
    case = replace(base, actuators=parse_actuators(params["actuators"], "actuators"),
                   actuator_dofs=(), controlled_modes=int(params["controlled"]),
                   actuator_bounds=(float(params["bound"]),),
                   impulse_node=int(params["impulse_node"]),
                   impulse_dof=int(params["impulse_dof"]), impulse_at=None,
                   initial_modal=None, initial_field=None)
    structure, modal = _case_modes(params["case"])
    return control_setup(case, structure=structure, modal=modal)


def kappa1(C) -> float:
    """``kappa_1(C) = ||C||_1 ||C^-1||_1`` of the mode participation matrix (4.9)."""
    C = np.asarray(C, float)
    return float(np.abs(C).sum(axis=0).max() * np.abs(np.linalg.inv(C)).sum(axis=0).max())


def _imsc(setup, M, horizon):
    """Audited closed-form IMSC design at ``horizon`` ("case", a time, None = minimum)."""
    from imsc_opt.minfuel.audit import certified_design

    return certified_design(setup=setup, bound=M, horizon=horizon)[0]


def imsc_minimum_time(setup, M) -> float:
    """IMSC's minimum common final time ``max_r T_min,r(Nhat_r)`` (5.23, 5.55) of the
    point (:func:`imsc_opt.anatomy.min_time.imsc_minimum_time` at the bounds 5.23)."""
    from imsc_opt.anatomy.min_time import imsc_minimum_time as tmin
    from imsc_opt.minfuel.bounds import modal_bounds

    w = setup.omega_controlled
    X = np.column_stack([setup.initial.displacement[: setup.c],
                         setup.initial.velocity[: setup.c]])
    return tmin(w, X, modal_bounds(setup.C, M, omega=w).Nhat)


@lru_cache(maxsize=256)
def _global_minimum_time(key: tuple) -> tuple:
    """``(T_up, T_lo)``: the certified global minimum time of the point's problem
    (:func:`imsc_opt.anatomy.min_time.global_minimum_time`; cached per worker, as every
    horizon of a grid needs it)."""
    from imsc_opt.anatomy.min_time import global_minimum_time
    from imsc_opt.optimum import global_problem

    params = dict(key)
    setup = _setup(params)
    M = np.full(setup.c, float(params["bound"]))
    hint = imsc_minimum_time(setup, M)
    up, _, lo, _ = global_minimum_time(global_problem(setup, M, max(hint, 1e-6)),
                                       hint=hint or None)
    return float(up), None if lo is None else float(lo)


#: the parameters the global minimum time depends on (not the horizon)
DESIGN_KEYS = ("case", "actuators", "controlled", "bound", "impulse_node", "impulse_dof")


def _key(params: dict) -> tuple:
    return tuple((n, params[n]) for n in DESIGN_KEYS)


def grid_minimum_time(params: dict) -> dict:
    """The certified global minimum time of a design (the sweep task
    ``grid_minimum_time``): the prerequisite of its ``grid`` points, computed once for
    all of them (:func:`imsc_opt.atlas.run.run_atlas`) rather than once per worker."""
    up, lo = _global_minimum_time(_key(params))
    return {"T_min_global": up, "T_min_global_lower": lo}


def _minimum_time(params: dict, given) -> tuple:
    """``(T_up, T_lo)`` of the point's design: from ``given`` (the result of its
    ``grid_minimum_time`` prerequisite) where there is one, else computed here."""
    if given is None:
        return _global_minimum_time(_key(params))
    if given.get("status") != "ok":
        raise SolverError("the design's global minimum time (the grid's prerequisite "
                          f"task) failed: {given.get('error')}")
    out = given["outputs"]
    return float(out["T_min_global"]), (None if out.get("T_min_global_lower") is None
                                        else float(out["T_min_global_lower"]))


def case_horizon(case) -> float:
    """The case's common final time of the minimum-fuel problem (s): its
    ``minfuel_horizon`` (Ch. VI: 5 s), else its ``horizon``.  Not raised to IMSC's
    minimum time: a design whose IMSC minimum time exceeds it has no IMSC plan there
    (a row with ``J_imsc`` None) while the coupled problem may have one."""
    return float(case.minfuel_horizon) if case.minfuel_horizon > 0 else float(case.horizon)


def grid_horizon(spec: str, t_min: float) -> float:
    """Horizon ``k`` of ``n`` of the log-spaced grid from ``GRID_T_FIRST t_min`` to
    :data:`GRID_T_MAX` (``spec = "grid:k/n"``)."""
    try:
        k, n = (int(x) for x in spec.split(":", 1)[1].split("/"))
    except ValueError as exc:
        raise InputError("horizon", "'case', a time in s or 'grid:k/n'", spec) from exc
    if not (n >= 2 and 0 <= k < n):
        raise InputError("horizon", "'grid:k/n' with 0 <= k < n and n >= 2", spec)
    lo = GRID_T_FIRST * t_min
    if not lo < GRID_T_MAX:
        raise InputError("horizon", f"a grid whose first horizon {lo:.6g} s is below "
                         f"{GRID_T_MAX:g} s", spec)
    return float(lo * (GRID_T_MAX / lo) ** (k / (n - 1)))


def gap_point(params: dict, given: dict | None = None) -> dict:
    """Evaluate one atlas point (see the module docstring); the sweep task ``gap_point``.

    ``given``: the result of the point's ``grid_minimum_time`` prerequisite (a ``grid``
    point's first horizon is 1.01 times it); without it, computed here.

    Returns
    -------
    dict
        ``T`` (the horizon used, s), ``kappa1``, ``T_min_imsc``, ``J_imsc`` (None when
        IMSC has no plan at ``T``), ``imsc_note``, ``max_force_ratio`` and
        ``imsc_within_bounds`` (every ``|F_i| <= M_i``), ``J_global``,
        ``J_global_lower``, ``global_method``, ``ratio`` (``J_imsc / J_global``), and with
        ``anatomy = 1`` the columns of :func:`imsc_opt.anatomy.anatomy_columns`.
    """
    from imsc_opt.optimum import certified_optimum, global_problem

    setup = _setup(params)
    M = np.full(setup.c, float(params["bound"]))
    out: dict = {"kappa1": kappa1(setup.C)}
    t_imsc = imsc_minimum_time(setup, M)
    out["T_min_imsc"] = t_imsc
    spec = params["horizon"]
    if spec == "case":
        T = case_horizon(setup.case)
    elif spec.startswith("grid:"):
        T = grid_horizon(spec, _minimum_time(params, given)[0])
    else:
        try:
            T = float(spec)
        except ValueError as exc:
            raise InputError("horizon", "'case', a time in s or 'grid:k/n'", spec) from exc
        if not (math.isfinite(T) and T > 0):
            raise InputError("horizon", "a positive finite time (s)", spec)
    out["T"] = T
    design = None
    if T >= t_imsc * (1 - 1e-12):
        design = _imsc(setup, M, T)
        syn = design.synthesis
        out.update(J_imsc=float(design.fuel), imsc_note="",
                   max_force_ratio=float(np.max(syn.peak_ratio)),
                   imsc_within_bounds=bool(np.all(syn.within_bounds)))
    else:
        out.update(J_imsc=None, max_force_ratio=None, imsc_within_bounds=None,
                   imsc_note=f"no IMSC plan: T = {T:.6g} s is below IMSC's minimum time "
                             f"{t_imsc:.6g} s (5.55)")
    glob = certified_optimum(global_problem(setup, M, T), method="auto")
    ratio = None
    if design is not None and glob.fuel > 0:
        ratio = float(design.fuel) / glob.fuel
    elif design is not None:
        # an impulse the controlled modes do not feel (a moment on a nodal line of
        # each): nothing to control, no ratio (0 / 0)
        out["imsc_note"] = (f"no ratio: the certified global optimum is 0 (the impulse "
                            f"does not excite the controlled modes; J_imsc = "
                            f"{float(design.fuel):.3g})")
    out.update(J_global=glob.fuel, J_global_lower=glob.lower, global_method=glob.method,
               ratio=ratio)
    if int(params.get("anatomy", 0)):
        out.update(anatomy_columns(setup, M, T, design, glob,
                                   lambda: _minimum_time(params, given)))
    return out


#: the anatomy columns of a row (None where not computed or not certified)
ANATOMY_COLUMNS = (("J_box", "float"), ("J_box_lower", "float"), ("box_note", "str"),
                   ("loss_objective", "float"), ("loss_box", "float"),
                   ("J_imsc_allocated", "float"), ("bounds_allocated", "str"),
                   ("allocation_global", "bool"), ("T_min_imsc_allocated", "float"),
                   ("T_min_global", "float"), ("T_min_global_lower", "float"),
                   ("J_imsc_basis_min", "float"), ("J_imsc_basis_max", "float"),
                   ("basis_note", "str"))


def anatomy_columns(setup, M, T, design, glob, minimum_time) -> dict:
    """The anatomy of the point's gap (:func:`imsc_opt.anatomy.ladder.gap_anatomy`):
    ``J_box`` and its proven lower bound, the two losses, the allocated design and the
    minimum times.  Without an IMSC plan only the minimum times (``minimum_time()``:
    the design's ``(T_up, T_lo)``)."""
    out = dict.fromkeys(n for n, _ in ANATOMY_COLUMNS)
    if design is None:
        up, lo = minimum_time()
        out.update(T_min_global=up, T_min_global_lower=lo)
        return out
    from imsc_opt.anatomy.ladder import gap_anatomy

    a = gap_anatomy(setup, M, T, J_imsc=float(design.fuel),
                    imsc_within_bounds=bool(np.all(design.synthesis.within_bounds)),
                    J_global=glob.fuel, J_global_lower=glob.lower, method="auto")
    mt, al = a.minimum_time, a.allocation
    out.update(J_box=a.J_box, J_box_lower=a.J_box_lower, box_note=a.box_message,
               loss_objective=a.loss_objective, loss_box=a.loss_box,
               J_imsc_allocated=a.J_imsc_allocated,
               bounds_allocated=None if a.bounds_allocated is None else
               ",".join(repr(float(b)) for b in a.bounds_allocated),
               allocation_global=None if al is None else bool(al.global_))
    if mt is not None:
        out.update(T_min_imsc_allocated=mt.imsc_allocated, T_min_global=mt.global_,
                   T_min_global_lower=mt.global_lower)
    out.update(basis_columns(setup, M, T))
    return out


def basis_columns(setup, M, T) -> dict:
    """``J_imsc`` over the bases of the design's repeated frequency
    (:func:`imsc_opt.anatomy.basis_range.basis_ranges`; sampled, not certified): the
    smallest and largest found where the controlled modes hold exactly one degenerate
    eigenspace (the free lattice's rigid-body modes), each eigenspace's range in
    ``basis_note`` where they hold several; None where none is repeated."""
    from imsc_opt.anatomy.basis_range import basis_ranges

    ranges = basis_ranges(setup, M, T)
    out = {"J_imsc_basis_min": None, "J_imsc_basis_max": None, "basis_note": None}
    if not ranges:
        return out
    if len(ranges) == 1 and ranges[0].J_min is not None:
        out.update(J_imsc_basis_min=ranges[0].J_min, J_imsc_basis_max=ranges[0].J_max)
    out["basis_note"] = "; ".join(
        f"modes {'-'.join(map(str, r.modes))}: " + (
            f"{r.J_min:.7g} to {r.J_max:.7g} (sampled)" if r.J_min is not None
            else r.message) for r in ranges)
    return out


def design_params():
    """The sweep parameters that place a design (shared by the ``gap_point`` and
    ``placement`` tasks): case, actuator set, ``c``, bound and impulse."""
    from imsc_opt.sweep import Param

    return (Param("case", "case", "ch6", help="packaged case (ch6, free) or a case file"),
            Param("actuators", "actuators", "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1",
                  help="actuator set i,j,k;..."),
            Param("controlled", "int", 6, help="controlled modes c (= actuators)"),
            Param("bound", "float", 100.0, help="actuator bound M (lbf, every actuator)"),
            Param("impulse_node", "int", 8, help="node of the impulse"),
            Param("impulse_dof", "int", 1, help="DOF type of the impulse (1, 2, 3)"))


def _register() -> None:
    from imsc_opt.sweep import Param, Task, register_task

    register_task(Task(
        "gap_point", gap_point,
        (Param("family", "str", "single", help="atlas family (a label)"),
         Param("tag", "str", "-", help="placement label of the grid family (a label)"),
         *design_params(),
         Param("horizon", "str", "case",
               help="'case', a time in s, or 'grid:k/n' (log-spaced from 1.01 T_min,global "
                    "to 20 s)"),
         Param("anatomy", "int", 0, help="1: also the box optimum, allocation, minimum "
                                          "times")),
        (("T", "float"), ("kappa1", "float"), ("T_min_imsc", "float"), ("J_imsc", "float"),
         ("imsc_note", "str"), ("max_force_ratio", "float"), ("imsc_within_bounds", "bool"),
         ("J_global", "float"), ("J_global_lower", "float"), ("global_method", "str"),
         ("ratio", "float"), *ANATOMY_COLUMNS),
        "one point of the gap atlas: IMSC and certified global fuel of a design"))
    register_task(Task(
        "grid_minimum_time", grid_minimum_time, design_params(),
        (("T_min_global", "float"), ("T_min_global_lower", "float")),
        "certified global minimum time of a design (the gap atlas' grid prerequisite)"))


_register()
