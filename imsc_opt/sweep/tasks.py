"""The packaged sweep tasks: ``lqr_fuel`` (Ch. VI), ``actuators`` (Ch. IV), ``rigid_minfuel``
and ``elastic_minfuel`` (Ch. V), each registered in :data:`imsc_opt.sweep.TASKS`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.sweep.parameters import CASE_FILE_SUFFIXES
from imsc_opt.sweep.registry import Param, Task, register_task


# ----------------------------------------------------------------------- the tasks
def _case(params: dict):
    """The point's case with the swept case fields replaced."""
    from imsc_opt.cases import load_case

    case = load_case(params.get("case"))
    changes = {"lqr_rho": "rho", "structural_damping": "structural_damping",
               "horizon": "horizon", "impulse_node": "impulse_node"}
    return replace(case, **{f: params[p] for f, p in changes.items() if p in params})


def lqr_fuel_task(params: dict) -> dict:
    """LQR closed loop of a case (Ch. VI.1): fuel and damping for one design.

    Parameters: ``case``, ``rho`` (= R w^2, 3.19, every controlled mode),
    ``structural_damping``, ``horizon`` (s), ``impulse_node``.
    """
    from imsc_opt.closed_loop import lqr_case

    res = lqr_case(_case(params))
    zeta = np.asarray(res.design.zeta, dtype=float)
    return {"fuel": res.fuel, "fuel_undamped": res.controlled_undamped.total_fuel,
            "peak_actuator_force": float(np.abs(res.controlled.actuator_force).max()),
            "zeta_min": float(zeta.min()), "zeta_max": float(zeta.max())}


def _case_modes(case: str):
    """Structure and modes of a case; cached per worker for packaged cases (a file may
    change between sweeps on a long-lived worker)."""
    if Path(case).suffix.lower() in CASE_FILE_SUFFIXES:
        return _compute_modes(case)
    return _packaged_modes(case)


def _compute_modes(case: str):
    from imsc_opt.cases import load_case
    from imsc_opt.modal import modal_analysis

    c = load_case(case)
    structure = c.structure()
    return structure, modal_analysis(structure, c.computed_modes(structure.n_dof))


_packaged_modes = lru_cache(maxsize=8)(_compute_modes)


def actuators_task(params: dict) -> dict:
    """Regularity of an actuator layout on a case (Ch. IV, 4.9-4.12): ``C = U_C^T B``
    with ``c`` = the number of actuators."""
    from imsc_opt.actuators import analyse_actuators

    structure, modal = _case_modes(params["case"])
    a = analyse_actuators(modal, structure.dof_map, params["actuators"])
    return {"n_actuators": a.c, "rank": a.rank, "singular": a.singular,
            "relative_sigma_min": float(a.relative_singular_values[-1]),
            "condition_number_1": a.condition_number_1,
            "condition_number_2": a.condition_number_2, "symmetric_set": a.symmetric_set,
            "symmetry_forces_singular": a.symmetry_forces_singular}


def _plan_outputs(plan, audit) -> dict:
    return {"exists": plan.exists, "fuel": plan.fuel, "infimum_fuel": plan.infimum_fuel,
            "final_time": plan.final_time, "minimum_time": plan.minimum_time,
            "terminal_error": plan.terminal_error, "strokes": plan.strokes,
            "kind": plan.kind, "terminal_error_relative": audit.terminal_error_relative,
            "fuel_lower_bound": audit.fuel_lower_bound}


def _horizon(params: dict):
    T = params["horizon"]
    return None if T is None or math.isinf(T) else T


def rigid_minfuel_task(params: dict) -> dict:
    """Closed-form minimum-fuel plan of a rigid-body mode (Ch. V.2, App. B, C), audited
    (:func:`imsc_opt.minfuel.audit.certified_plan`): a plan failing its audit is a failed
    row with the reason."""
    from imsc_opt.minfuel.audit import certified_plan

    return _plan_outputs(*certified_plan(0.0, [params["x1"], params["x2"]], params["bound"],
                                         _horizon(params)))


def elastic_minfuel_task(params: dict) -> dict:
    """Closed-form minimum-fuel plan of an elastic mode (Ch. V.3, App. D), audited like
    :func:`rigid_minfuel_task`."""
    from imsc_opt.minfuel.audit import certified_plan
    from imsc_opt.minfuel.plan import check_omega

    w = check_omega(params["omega"])
    if w == 0:
        raise InputError("omega", "a positive frequency (elastic mode; rigid_minfuel for 0)",
                         w)
    return _plan_outputs(*certified_plan(w, [params["x1"], params["x2"]], params["bound"],
                                         _horizon(params)))


_CASE = Param("case", "case", "ch6",
              help="packaged case (ch6, free, ...), a .toml case file or a model file")


_PLAN_OUTPUTS = (("exists", "bool"), ("fuel", "float"), ("infimum_fuel", "float"),
                 ("final_time", "float"), ("minimum_time", "float"),
                 ("terminal_error", "float"), ("strokes", "int"), ("kind", "str"),
                 ("terminal_error_relative", "float"), ("fuel_lower_bound", "float"))


_STATE = (Param("x1", "float", 1.0, help="initial modal displacement xi(0)"),
          Param("x2", "float", 0.0, help="initial modal velocity xi'(0)"))


register_task(Task(
    "lqr_fuel", lqr_fuel_task,
    (_CASE,
     Param("rho", "float", case_attr="lqr_rho", help="rho = R w^2 (3.19), every mode"),
     Param("structural_damping", "float", case_attr="structural_damping",
           help="structural damping ratio"),
     Param("horizon", "float", case_attr="horizon", help="simulated time (s)"),
     Param("impulse_node", "int", case_attr="impulse_node", help="node of the impulse")),
    (("fuel", "float"), ("fuel_undamped", "float"), ("peak_actuator_force", "float"),
     ("zeta_min", "float"), ("zeta_max", "float")),
    "modal LQR closed loop of a case: fuel int sum|F| dt, peak force, damping (Ch. VI)"))


register_task(Task(
    "actuators", actuators_task,
    (_CASE,
     Param("actuators", "actuators", case_attr="actuators",
           help="actuator set i,j,k;... (sets separated by |)")),
    (("n_actuators", "int"), ("rank", "int"), ("singular", "bool"),
     ("relative_sigma_min", "float"), ("condition_number_1", "float"),
     ("condition_number_2", "float"), ("symmetric_set", "bool"),
     ("symmetry_forces_singular", "bool")),
    "actuator layout: rank and condition numbers of C = U_C^T B (Ch. IV)"))


register_task(Task(
    "rigid_minfuel", rigid_minfuel_task,
    (*_STATE, Param("bound", "float", 1.0, help="control bound Nhat"),
     Param("horizon", "float", math.inf, allow_free=True,
           help="final time T (s), or free")),
    _PLAN_OUTPUTS,
    "minimum-fuel plan of a rigid-body mode, closed form (Ch. V.2)"))


register_task(Task(
    "elastic_minfuel", elastic_minfuel_task,
    (*_STATE, Param("omega", "float", 1.0, help="natural frequency w > 0 (rad/s)"),
     Param("bound", "float", 1.0, help="control bound Nhat"),
     Param("horizon", "float", math.inf, allow_free=True,
           help="final time T (s), or free (no minimum, 5.97)")),
    _PLAN_OUTPUTS,
    "minimum-fuel plan of an elastic mode, closed form (Ch. V.3)"))
