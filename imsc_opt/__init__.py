"""imsc_opt: verify the analytic IMSC optimal controls of NASA CR-3760 (Meirovitch and
Shenhar, 1984) for large flexible spacecraft against direct transcription.

Data flows one way: structure -> modal model -> actuators -> cases and control setup ->
closed-form laws -> numerical counterparts (transcriptions) -> checks, gaps and solver
comparisons -> reports -> command line (``tests/test_layers.py`` holds the order).

The calls the README and the user guide name are importable from here; each is loaded
from its defining module on first use, so ``import imsc_opt`` stays cheap:

>>> import imsc_opt
>>> imsc_opt.modal_lqr([2.0], rho=4).zeta_control.round(5)
array([0.32968])

Every call that takes a case takes it in any form :func:`imsc_opt.cases.load_case`
accepts: a packaged name (``"ch6"``, ``"free"``, ``"beam"``, ...), a :class:`Case`, or
the path of a case file (``str`` or ``pathlib.Path``); anything else is a one-line
:class:`~imsc_opt.errors.InputError`.  The results show their key numbers with units
(``repr``) and convert with ``to_dict()`` and ``to_frame()`` (:mod:`imsc_opt.results`).
"""

from imsc_opt.version import __version__

#: public name -> defining module (the one its documentation lives in)
_API = {
    # cases
    "Case": "imsc_opt.cases",
    "load_case": "imsc_opt.cases",
    "load_case_file": "imsc_opt.case_file",
    # structure and modes (report Ch. II)
    "build_lattice": "imsc_opt.structure.lattice",
    "load_model": "imsc_opt.structure.io",
    "save_model": "imsc_opt.structure.io",
    "modal_analysis": "imsc_opt.control_setup",  # a structure or a case
    "read_op2_modes": "imsc_opt.nastran",
    # actuators (Ch. IV)
    "parse_actuators": "imsc_opt.actuators",
    "analyse_actuators": "imsc_opt.actuators",
    # laws (Ch. III, V)
    "modal_lqr": "imsc_opt.lqr",
    "lqr_case": "imsc_opt.closed_loop",
    "elastic_plan": "imsc_opt.minfuel",
    "rigid_plan": "imsc_opt.minfuel",
    "design_case": "imsc_opt.minfuel",
    # verification, optimality gap, solver comparison, sweeps, export
    "run_campaign": "imsc_opt.verify",
    "optimality_gap": "imsc_opt.gap",
    "fuel_versus_time": "imsc_opt.gap",
    "gap_anatomy": "imsc_opt.anatomy.ladder",
    "run_atlas": "imsc_opt.atlas.run",
    "best_placement": "imsc_opt.atlas.place",
    "compare_solvers": "imsc_opt.compare",
    "run_sweep": "imsc_opt.sweep",
    "modal_plant": "imsc_opt.export_control",
    # how fragile the minimum-fuel plans are (Ch. VII)
    "plan_sensitivity": "imsc_opt.sensitivity",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str):
    module = _API.get(name)
    if module is None:
        raise AttributeError(f"module 'imsc_opt' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(_API))
