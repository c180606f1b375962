"""``imsc-opt actuators``: is the mode participation matrix of an actuator set regular?

Builds ``C = U_C^T B`` (4.8, 4.9) for an actuator set in the report's triple-index
notation, decides its numerical rank and compares with the Proposition (4.12).

A set starting with a negative index, ``--actuators "-2,0,2;..."``, looks like an option
to argparse; this parser recognises such values as arguments, and the form
``--actuators=-2,0,2;...`` always works.
"""

from __future__ import annotations

import argparse
import re

from imsc_opt.actuators import (
    ACTUATOR_SYNTAX,
    RANK_RTOL,
    analyse_actuators,
    format_actuators,
    parse_actuators,
)
from imsc_opt.cases import load_case
from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.modal import modal_analysis
from imsc_opt.structure.model import DOF_NAMES

#: argparse's own negative-number pattern, widened to actuator lists such as "-2,0,2;0,0,1"
_NEGATIVE_ARG = re.compile(r"^-\d+$|^-\d*\.\d+$|^-\(?\d[\d.,;()\s+-]*$")


#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"actuators": "grid index", "nodes": "count", "dofs": "count", "c": "count",
         "frequencies": "rad/s", "C": "modal force / lbf", "determinant": "-",
         "singular_values": "modal force / lbf", "relative_singular_values": "-",
         "rank": "count", "rank_tolerance": "-", "norm_1": "modal force / lbf",
         "inverse_norm_1": "lbf / modal force", "condition_number_1": "-",
         "condition_number_2": "-", "p": "count", "h": "count", "v": "count",
         "pairs": "count", "unpaired": "count", "on_axis_h": "count", "on_axis_v": "count",
         "s": "count"}


def register(sub) -> None:
    p = sub.add_parser(
        "actuators", help="regularity of the mode participation matrix U_C^T B of a set",
        description="Build the placement matrix B (4.8) of an actuator set given as triples\n"
                    "(i, j, k) (Fig. 4.1: grid indices i along x, j along y; k = 1 force z,\n"
                    "2 torque x, 3 torque y), the mode participation matrix C = U_C^T B (4.9)\n"
                    "of the lowest C modes, its rank, determinant and condition numbers, and\n"
                    "the disposition (p, h, v, s) of the Proposition (4.12).",
        epilog="examples:\n  imsc-opt actuators\n"
               "  imsc-opt actuators ch6 --actuators \"-2,0,2;-2,0,3;0,0,2;0,0,3;2,0,2;2,0,3\"\n"
               "  imsc-opt actuators --actuators='-2,-1,1;2,-1,1' --json\n"
               "A value starting with '-' is accepted after --actuators; the form\n"
               "--actuators=VALUE always works.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    # let "-2,0,2;..." be an option's value rather than an unknown option
    if hasattr(p, "_negative_number_matcher"):
        p._negative_number_matcher = _NEGATIVE_ARG
    p.add_argument("case", nargs="?", default=None,
                   help="packaged case (ch6, free) or a .npz/.mat/.mtx model; default ch6")
    p.add_argument("--actuators", default=None, metavar="'i,j,k;...'",
                   help=f"{ACTUATOR_SYNTAX}; default the case's set")
    p.add_argument("--modes", type=int, default=None, metavar="C",
                   help="controlled modes (default, and required: the number of actuators)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def actuators_report(case_spec: str | None = None, actuators: str | None = None,
                     modes: int | None = None) -> dict:
    """The data ``imsc-opt actuators`` prints, as a dict (the library call behind the CLI).

    Keys (stable; the user guide's "Output and exit status"): ``case``, ``actuators``
    (list of [i, j, k]), ``nodes``,
    ``dofs``, ``c``, ``symmetry`` and ``frequencies`` of the controlled modes, ``C``,
    ``determinant``, ``singular_values``, ``relative_singular_values``, ``rank``,
    ``rank_tolerance``, ``singular``, ``norm_1``, ``inverse_norm_1``,
    ``condition_number_1``, ``condition_number_2`` (null when singular), ``symmetric_set``,
    ``p``, ``h``, ``v`` (null for an asymmetric set), ``pairs``, ``unpaired``,
    ``on_axis_h``, ``on_axis_v``, ``s``, ``proposition_predicts_singular``,
    ``symmetry_forces_singular``, ``notes``.
    """
    case = load_case(case_spec)
    if actuators is None and case.coupled_only and case.n_actuators < case.controlled_modes:
        from imsc_opt.case import ImscNotApplicable  # the analysis of a square C (2.75)

        raise ImscNotApplicable(case.name, case.n_actuators, case.controlled_modes)
    if case.is_modal:  # the (i, j, k) analysis needs the structure and its lattice grid
        case.structure()
    if actuators is None:
        acts = case.actuators
        if not acts:
            raise InputError("--actuators", "an actuator set (this case defines none): "
                                            + ACTUATOR_SYNTAX)
    else:
        acts = parse_actuators(actuators, "--actuators")
    c = len(acts) if modes is None else modes
    if not isinstance(c, int) or c < 1:
        raise InputError("--modes", "a whole number >= 1", c)
    if c != len(acts):
        raise InputError("--modes", f"the number of actuators ({len(acts)}): IMSC inverts the "
                                    "square matrix C = U_C^T B (2.75)", c)
    structure = case.structure()
    if c > structure.n_dof:
        raise InputError("--modes", f"at most n_dof = {structure.n_dof}", c)
    modal = modal_analysis(structure, min(max(case.n_modes, c + 1), structure.n_dof))
    res = analyse_actuators(modal, structure.dof_map, acts, c, RANK_RTOL, "--actuators")
    return {
        "case": case.name,
        "actuators": [list(t) for t in res.actuators],
        "actuators_text": format_actuators(res.actuators),
        "nodes": list(res.nodes),
        "dofs": res.dofs,
        "c": res.c,
        "symmetry": list(res.symmetry),
        "frequencies": res.frequencies,
        "C": res.C,
        "determinant": res.determinant,
        "singular_values": res.singular_values,
        "relative_singular_values": res.relative_singular_values,
        "rank": res.rank,
        "rank_tolerance": res.rank_tolerance,
        "singular": res.singular,
        "norm_1": res.norm_1,
        "inverse_norm_1": res.inverse_norm_1,
        "condition_number_1": res.condition_number_1,
        "condition_number_2": res.condition_number_2,
        "symmetric_set": res.symmetric_set,
        "p": res.p,
        "h": res.h,
        "v": res.v,
        "pairs": res.pairs,
        "unpaired": res.unpaired,
        "on_axis_h": res.on_axis_h,
        "on_axis_v": res.on_axis_v,
        "s": res.s,
        "proposition_predicts_singular": res.proposition_predicts_singular,
        "symmetry_forces_singular": res.symmetry_forces_singular,
        "notes": list(res.notes),
    }


def _yes_no(x) -> str:
    return "n/a" if x is None else ("yes" if x else "no")


def verdict(rep: dict) -> str:
    """The one-line answer of ``imsc-opt actuators``, from the report's own numbers."""
    c = rep["c"]
    if rep["singular"]:
        return (f"the set {rep['actuators_text']} on {rep['case']} is SINGULAR: rank "
                f"{rep['rank']} of {c} (relative sigma_min "
                f"{rep['relative_singular_values'][-1]:.2e}); IMSC cannot invert C")
    return (f"the set {rep['actuators_text']} on {rep['case']} is regular: rank {rep['rank']} "
            f"of {c}, cond_1(C) = {fmt(rep['condition_number_1'])}")


def run(args) -> int:
    rep = actuators_report(args.case, args.actuators, args.modes)
    if args.json:
        print_json(rep, kind="actuators", units=UNITS)
        return 0
    c = rep["c"]
    print(verdict(rep))
    print(f"case {rep['case']}: {c} actuators, {c} controlled modes "
          f"({' '.join(rep['symmetry'])})")
    rows = [[n + 1, f"({t[0]:g}, {t[1]:g}, {t[2]})", node, DOF_NAMES[t[2]]]
            for n, (t, node) in enumerate(zip(rep["actuators"], rep["nodes"], strict=True))]
    print(format_table(["#", "(i, j, k) (grid index)", "node", "dof"], rows, "><><"))
    print()
    head = ["mode", "omega (rad/s)", "sym"] + [f"a{n + 1} (modal/lbf)" for n in range(c)]
    rows = [[r + 1, fmt(float(rep["frequencies"][r]), 5), rep["symmetry"][r]]
            + [fmt(float(x), 4) for x in rep["C"][r]] for r in range(c)]
    print("C = U_C^T B (4.9):")
    print(format_table(head, rows, "><<" + ">" * c))
    print()
    regular = "SINGULAR" if rep["singular"] else "regular"
    print(f"rank {rep['rank']} of {c}: {regular}   (relative sigma_min = "
          f"{rep['relative_singular_values'][-1]:.2e}, threshold {rep['rank_tolerance']:.0e})")
    print(f"det C = {rep['determinant']:.4e}   cond_1 = {fmt(rep['condition_number_1'])}   "
          f"cond_2 = {fmt(rep['condition_number_2'])}")
    if rep["symmetric_set"]:
        print(f"symmetric set (4.11): p = {rep['p']}, h = {rep['h']}, v = {rep['v']}, "
              f"s = {fmt(rep['s'])}; p + h < s: "
              f"{_yes_no(rep['proposition_predicts_singular'])} "
              "(Proposition 4.12 predicts singular when yes)")
    else:
        print(f"asymmetric set: {rep['pairs']} mirrored pairs, {rep['unpaired']} unpaired "
              f"off-axis, {rep['on_axis_h']} on-axis k=1,2, {rep['on_axis_v']} on-axis k=3; "
              "the Proposition (4.12) does not apply")
    print(f"mirror symmetry forces singularity (p+h+u < s or p+h > s): "
          f"{_yes_no(rep['symmetry_forces_singular'])}")
    for note in rep["notes"]:
        print(f"note: {note}")
    return 0
