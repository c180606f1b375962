"""The certified optimum of the coupled minimum-fuel problem (report 5.1-5.4).

Minimise ``sum_i int_0^T w_i |u_i| dt`` subject to ``x' = A x + B u``, ``|u_i| <= M_i``,
``x(0) = x0``, ``x(T) = x_T``, and return the optimum with a weak-duality certificate
``[lower, fuel]`` computed in the problem's own units.  Nothing here imports a closed-form
law (:mod:`imsc_opt.minfuel`, :mod:`imsc_opt.lqr`): the optimum is the independent side
of the comparisons made above it.

**Entry point.**  Users of the optimum (the optimality gap, its anatomy, the atlas,
actuator placement, the solver comparison, sensitivity and robust design) call
:func:`certified_optimum` (or :func:`global_optimum` for a case's global problem,
:func:`global_problem`) from this package; it chooses the path, falls back, owns the BLAS
threading and re-certifies in original units.

Stages
------
Declared in this order (``tests/test_layers.py``, :data:`STAGES`); a module imports only
from its own stage and the stages before it (and from the layers below the package:
:mod:`imsc_opt.transcribe`'s exact discretisation, :mod:`imsc_opt.budget`, ...).

problem
    :mod:`~imsc_opt.optimum.fuel_problem` (the problem, its checks, arcs and their
    fuel), :mod:`~imsc_opt.optimum.scaling` (exact powers-of-two units),
    :mod:`~imsc_opt.optimum.lattice_problem` (the problem of a lattice case).
switching
    :mod:`~imsc_opt.optimum.transition` (exact transition maps),
    :mod:`~imsc_opt.optimum.costate` (switching functions and arcs from a multiplier),
    :mod:`~imsc_opt.optimum.dual_bound` (the weak-duality lower bound),
    :mod:`~imsc_opt.optimum.integrals` (rigorous integrals of the switching excess).
lp
    :mod:`~imsc_opt.optimum.lp_model`, :mod:`~imsc_opt.optimum.lp`,
    :mod:`~imsc_opt.optimum.lp_working_set`, :mod:`~imsc_opt.optimum.box_lp`: the
    discretised LPs and their solvers.
certificate
    :mod:`~imsc_opt.optimum.certificate`: feasible upper bound by exact propagation and
    correction, the interval and its rounding margin.
dual
    The dual path: :mod:`~imsc_opt.optimum.dual_ascent` (the dual function, its
    derivatives, an ascent), :mod:`~imsc_opt.optimum.dual_newton` (Newton on a switching
    structure), :mod:`~imsc_opt.optimum.dual` (warm start, seeds, certificate:
    :func:`~imsc_opt.optimum.dual.dual_optimum`).
refine
    The refinements of the LP path: :mod:`~imsc_opt.optimum.refined_lp`,
    :mod:`~imsc_opt.optimum.nlp`.
entry
    :mod:`~imsc_opt.optimum.original_units` (a scaled solve mapped back and certified
    again) and :mod:`~imsc_opt.optimum.entry` (:func:`certified_optimum`).

The names below are loaded lazily: ``import imsc_opt.optimum.fuel_problem`` does not load
cvxpy, HiGHS or CasADi.
"""

from __future__ import annotations

import importlib

#: the stages of the package, in import order (lowest first), each with its modules
#: (names under ``imsc_opt.optimum``; ``""`` is this package's ``__init__``)
STAGES = (
    ("problem", ("fuel_problem", "scaling", "lattice_problem")),
    ("switching", ("transition", "costate", "dual_bound", "integrals")),
    ("lp", ("lp_model", "lp", "lp_working_set", "box_lp")),
    ("certificate", ("certificate",)),
    ("dual", ("dual_ascent", "dual_newton", "dual")),
    ("refine", ("refined_lp", "nlp")),
    ("entry", ("original_units", "entry", "")),
)

_EXPORTS = {
    "DEFAULT_STEPS": "entry",
    "METHODS": "entry",
    "LONG_PERIODS": "entry",
    "GlobalOptimum": "entry",
    "certified_optimum": "entry",
    "global_optimum": "entry",
    "global_problem": "entry",
    "check_horizon": "entry",
    "lp_path_steps": "entry",
    "blas_threads_for": "entry",
    "ONE_THREAD_STATES": "entry",
    "recertify": "original_units",
    "solve_lp": "original_units",
    "FuelProblem": "fuel_problem",
    "InfeasibleHorizonError": "fuel_problem",
    "modal_system": "fuel_problem",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
