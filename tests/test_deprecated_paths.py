"""The optimum's old import paths keep working for one release, with a warning.

:mod:`imsc_opt.optimum` was :mod:`imsc_opt.transcribe`'s minimum-fuel half and part of
:mod:`imsc_opt.gap`.  Every public name those modules defined (:data:`OLD_NAMES`, read
from the last tree before the move) must still be importable from its old path, return
the very object at its new path and warn with a :class:`DeprecationWarning` naming that
path; and nothing of the project itself may use an old path (:func:`old_path_imports`).
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

#: the public names of each old module (top-level definitions, and the names that
#: ``transcribe.lp`` and ``transcribe.nlp`` re-exported), before the move
OLD_NAMES = {
    "imsc_opt.transcribe.fuel_problem": [
        "InfeasibleHorizonError", "FuelProblem", "fuel_problem", "modal_system",
        "modal_blocks", "check_arcs", "arcs_fuel", "arcs_terminal_state"],
    "imsc_opt.transcribe.scaling": [
        "WINDOW", "Scaling", "unit_scales", "transcription_scaling", "recertify",
        "solve_lp"],
    "imsc_opt.transcribe.lattice_problem": [
        "kappa1", "choose_actuators", "LatticeProblem", "lattice_problem"],
    "imsc_opt.transcribe.lp_model": [
        "condensed_columns", "condensed_matrix", "HIGHS_SMALL_VALUE", "dropped_mass",
        "equilibration"],
    "imsc_opt.transcribe.lp": [
        "HIGHS_DEFAULTS", "CVXPY_DEFAULTS", "RESIDUAL_TOL", "FuelLPResult", "lp_solvers",
        "solve_fuel_lp", "minimum_time_lp", "lp_arcs", "condensed_matrix",
        "condensed_columns"],
    "imsc_opt.transcribe.lp_working_set": [
        "WARM_MIN_COLUMNS", "COARSE_COLUMNS", "COARSE_FACTOR", "WARM_MARGIN",
        "WARM_ROUNDS", "GROW_MIN", "WIDEN", "coarse_steps", "solve_working_set",
        "solve_on_working_set"],
    "imsc_opt.transcribe.box_lp": [
        "BOX_METHODS", "BoxLPResult", "HIGHS_OPTIONS", "solve_box_lp",
        "scaled_feasibility_lp"],
    "imsc_opt.transcribe.costate": [
        "discrete_switching_function", "costate", "switching_function", "SwitchingCheck",
        "check_switching", "LowerBound", "transition_maps", "fuel_lower_bound",
        "arcs_from_costate", "arcs_from_pieces"],
    "imsc_opt.transcribe.integrals": [
        "ROUNDING_FACTOR", "ExcessBound", "curvature_bound", "switching_values",
        "free_terminal_offset", "excess_upper"],
    "imsc_opt.transcribe.certificate": [
        "TERMINAL_TOL", "CERT_TOL", "MARGIN_FACTOR", "initial_scale", "UpperBound",
        "feasible_upper_bound", "rounding_margin", "Certificate", "certify"],
    "imsc_opt.transcribe.dual": [
        "DUAL_WIDTH", "GRAD_TOL", "STALL_TOL", "ZENO_STEPS", "MAX_ITER", "LP_STEPS",
        "STEPS_PER_PERIOD", "LP_STEPS_MAX", "WARM_STEPS_PER_PERIOD",
        "WARM_COLUMNS_FINE_MAX", "WARM_LP_OPTIONS", "WARM_PRIMAL_ROWS", "RETRY_FACTOR",
        "RETRY_STEPS_MAX", "UNREACHED", "TANGENCY", "SINGULAR_NODES", "SEED_ARCS_FACTOR",
        "DualFailure", "DualEvaluation", "dual_function", "maximise_dual",
        "switching_newton", "DualOptimum", "horizon_periods", "warm_start_steps",
        "dual_optimum"],
    "imsc_opt.transcribe.refined_lp": [
        "REFINE_ROUNDS", "SPLIT", "REFINE_WIDTH", "MAX_PIECES", "SNAP", "REFINED_HIGHS",
        "MIN_PIECE", "RefinedLP", "piece_columns", "solve_partition_lp", "piece_gaps",
        "refined_certificate"],
    "imsc_opt.transcribe.nlp": [
        "ADAPTIVE_MU", "FUEL_TIE", "ROUNDS", "SEARCH_WIDTH", "Candidate",
        "CertifiedOptimum", "certified_switch_times", "enrich", "IPOPT_LP_DEFAULTS",
        "IPOPT_SWITCH_DEFAULTS", "RESIDUAL_TOL", "FuelNLPResult", "solve_fuel_nlp",
        "SwitchTimeResult", "arcs_from_lp", "refine_switch_times"],
    "imsc_opt.transcribe.nlp.certified": [
        "FUEL_TIE", "ADAPTIVE_MU", "SEARCH_WIDTH", "ROUNDS", "enrich", "REFINED",
        "Candidate", "CertifiedOptimum", "certified_switch_times"],
    "imsc_opt.transcribe.nlp.ipopt": [
        "IPOPT_LP_DEFAULTS", "IPOPT_SWITCH_DEFAULTS", "RESIDUAL_TOL"],
    "imsc_opt.transcribe.nlp.shooting": ["FuelNLPResult", "solve_fuel_nlp"],
    "imsc_opt.transcribe.nlp.switch_times": [
        "SwitchTimeResult", "MAX_DURATIONS", "arcs_from_lp", "refine_switch_times"],
    "imsc_opt.gap": [
        "DEFAULT_STEPS", "METHODS", "LONG_PERIODS", "GlobalOptimum", "global_problem",
        "global_optimum", "lp_path_steps", "check_horizon", "certified_optimum"],
}

PAIRS = [(old, name) for old, names in OLD_NAMES.items() for name in names]
MOVED = re.compile(r"^(imsc_opt\.[\w.]+)\.(\w+) has moved to (imsc_opt\.optimum[\w.]*)\.(\w+);")


@pytest.mark.parametrize(("old", "name"), PAIRS, ids=[f"{o}.{n}" for o, n in PAIRS])
def test_the_old_path_warns_and_returns_the_same_object(old, name):
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning) as record:
        value = getattr(module, name)
    msgs = [str(w.message) for w in record if issubclass(w.category, DeprecationWarning)]
    assert len(msgs) == 1, msgs
    m = MOVED.match(msgs[0])
    assert m, f"the warning names no new path: {msgs[0]!r}"
    assert (m.group(1), m.group(2), m.group(4)) == (old, name, name)
    assert value is getattr(importlib.import_module(m.group(3)), name)


def test_the_from_import_form_warns_too():
    with pytest.warns(DeprecationWarning, match="imsc_opt.optimum.dual"):
        from imsc_opt.transcribe.dual import dual_optimum
    from imsc_opt.optimum.dual import dual_optimum as new

    assert dual_optimum is new


def test_an_unknown_name_is_still_an_attribute_error():
    import imsc_opt.gap as gap
    import imsc_opt.transcribe.dual as old

    for mod, name in ((old, "no_such_name"), (old, "_private"), (old, "np"),
                      (gap, "solve_fuel_lp")):
        with pytest.raises(AttributeError, match=name):
            getattr(mod, name)


def old_path_imports(source: str, filename: str = "<source>") -> list[str]:
    """The imports of an old path in ``source``: a module of :data:`OLD_NAMES` other than
    ``imsc_opt.gap`` (which keeps its own names), or a moved name from ``imsc_opt.gap``.
    Each as ``"file:line: old path"``."""
    old_modules = set(OLD_NAMES) - {"imsc_opt.gap"}
    bad = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            hits = [a.name for a in node.names if a.name in old_modules]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            hits = []
            if node.module in old_modules:
                hits = [node.module]
            elif node.module == "imsc_opt.transcribe":
                hits = [f"imsc_opt.transcribe.{a.name}" for a in node.names
                        if f"imsc_opt.transcribe.{a.name}" in old_modules]
            elif node.module == "imsc_opt.gap":
                hits = [f"imsc_opt.gap.{a.name}" for a in node.names
                        if a.name in OLD_NAMES["imsc_opt.gap"]]
        else:
            continue
        bad += [f"{filename}:{node.lineno}: {h}" for h in hits]
    return bad


def _project_sources():
    shims = REPO / "imsc_opt" / "transcribe"
    for folder in ("imsc_opt", "tests", "benchmarks", "verification", "docs"):
        for p in sorted((REPO / folder).rglob("*.py")):
            if p.parent in (shims, shims / "nlp") and p.stem not in (
                    "discretize", "riccati", "lq", "blocked"):
                continue  # the shims themselves
            if p.name == Path(__file__).name:
                continue
            yield p


def test_the_project_imports_only_the_new_paths():
    bad = [b for p in _project_sources()
           for b in old_path_imports(p.read_text(), str(p.relative_to(REPO)))]
    assert not bad, "old import paths used: " + "; ".join(bad)


def test_the_old_path_rule_reports_a_planted_import():
    planted = ("import imsc_opt.transcribe.lp\n"
               "from imsc_opt.transcribe.dual import dual_optimum\n"
               "from imsc_opt.transcribe import costate, lq\n"
               "def f():\n    from imsc_opt.gap import certified_optimum, optimality_gap\n")
    assert old_path_imports(planted, "planted.py") == [
        "planted.py:1: imsc_opt.transcribe.lp",
        "planted.py:2: imsc_opt.transcribe.dual",
        "planted.py:3: imsc_opt.transcribe.costate",
        "planted.py:5: imsc_opt.gap.certified_optimum"]
    clean = ("from imsc_opt.optimum import certified_optimum\n"
             "from imsc_opt.transcribe.discretize import zoh\n"
             "from imsc_opt.gap import optimality_gap\n")
    assert old_path_imports(clean) == []
