"""Checks of actuator placement (report Ch. IV): the Proposition (4.12) against numerical rank.

Each check decides the rank of ``C = U_C^T B`` (4.9) numerically
(:func:`imsc_opt.actuators.numerical_rank`, threshold ``RANK_RTOL = 1e-9`` on the singular
values of the column-equilibrated matrix, argued in :mod:`imsc_opt.actuators`) and compares
it with what the symmetry argument predicts from counting actuators; neither side uses the
other.  The sets these checks judge are far from the threshold: a matrix singular by the
x-mirror measures ~1e-16 in that relative singular value (the modes are projected onto
their exact class) and the regular sets tested measure 1e-5 or more.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.actuators import (
    RANK_RTOL,
    analyse_actuators,
    survey_symmetric_sets,
    validate_actuators,
)
from imsc_opt.errors import InputError
from imsc_opt.reference import table
from imsc_opt.verify import check
from imsc_opt.verify import not_applicable as _not_applicable


def appendix_a_example_2(ctx):
    """App. A example 2 is singular, numerically and by the Proposition (p + h = 3 < s = 4).

    Two results: the relative smallest singular value of the equilibrated ``C`` must be
    below ``RANK_RTOL`` (1e-9; a matrix singular by the mirror measures ~1e-16, a
    regular one 1e-5 or more), and ``p + h < s`` must hold for the measured ``s`` (a
    count: error 1 if not, tolerance 0).  ``n/a`` when the App. A nodes are not on the
    model or a controlled mode has no pure symmetry class.
    """
    names = ("actuators.appendix_a_numerically_singular",
             "actuators.appendix_a_predicted_singular")
    acts = [tuple(t) for t in table("table_4_1")["appendix_a_example_2"]]
    dof_map = ctx.structure.dof_map
    try:
        validate_actuators(dof_map, acts)
    except InputError as exc:
        return [_not_applicable(n, f"the App. A set is not on this model ({exc})") for n in names]
    res = analyse_actuators(ctx.modal, dof_map, acts, len(acts))
    rel = float(res.relative_singular_values[-1])
    out = [check(names[0], rel, RANK_RTOL,
                 f"relative sigma_min of the equilibrated U_C^T B; rank {res.rank} of {res.c}")]
    if res.proposition_predicts_singular is None:
        out.append(_not_applicable(names[1], "a controlled mode has no pure symmetry class"))
    else:
        out.append(check(names[1], 0.0 if res.proposition_predicts_singular else 1.0, 0.0,
                         f"p + h = {res.p} + {res.h} < s = {res.s} (4.12); error 1 if not"))
    return out


def case_set_regular(ctx):
    """The case's own actuator set gives a regular ``C`` (IMSC needs ``C^-1``, 2.75).

    Error: the condition number of the column-equilibrated ``C`` (``sigma_max/sigma_min``);
    tolerance ``1/RANK_RTOL``, the largest value the rank decision calls regular.
    """
    name = "actuators.case_set_regular"
    acts = ctx.case.actuators
    if not acts and ctx.case.actuator_dofs:  # by (grid, component): C from the case's modes
        from imsc_opt.actuators.participation import _relative_singular_values

        C = ctx.setup.C
        rel = float(_relative_singular_values(C)[-1])
        cond = 1.0 / rel if rel > 0 else float("inf")
        return check(name, cond, 1.0 / RANK_RTOL,
                     f"equilibrated cond of U_C^T B at DOFs {list(ctx.case.actuator_dofs)} "
                     f"({C.shape[0]} modes; cond_1 of C = {np.linalg.cond(C, 1):.3g})")
    if not acts:
        return _not_applicable(name, "the case defines no actuators")
    res = analyse_actuators(ctx.modal, ctx.structure.dof_map, acts, len(acts))
    rel = float(res.relative_singular_values[-1])
    cond = 1.0 / rel if rel > 0 else float("inf")
    return check(name, cond, 1.0 / RANK_RTOL,
                 f"equilibrated cond of U_C^T B (rank {res.rank} of {res.c}; "
                 f"cond_1 of C = {res.condition_number_1:.3g})")


def proposition_exhaustive(ctx):
    """The Proposition and its generalisation hold on every symmetric set of size ``c``.

    Exhaustive (8,676 sets of six on the Ch. VI lattice; one batched SVD).  Errors: the
    number of sets with ``p + h < s`` found regular (Proposition 4.12), and the number of
    sets that mirror symmetry forces singular (``p + h < s`` or ``p + h > s``, see
    :mod:`imsc_opt.actuators`) found regular.  Both are theorems for pure modes: tolerance 0.
    """
    names = ("actuators.proposition_exhaustive", "actuators.symmetry_forced_singular")
    c = ctx.case.controlled_modes
    if ctx.structure.dof_map is None:
        return [_not_applicable(n, "the model has no lattice grid") for n in names]
    sv = survey_symmetric_sets(ctx.modal, ctx.structure.dof_map, c)
    if sv.s is None:
        return [_not_applicable(n, "a controlled mode has no pure symmetry class")
                for n in names]
    n_pred = sv.by_relation["p+h<s"][0]
    return [
        check(names[0], sv.n_proposition_violations, 0,
              f"sets with p + h < s found regular, of {n_pred} such sets "
              f"({sv.n_sets} symmetric sets of {c}, {sv.seconds:.2f} s)"),
        check(names[1], sv.n_forced_regular, 0,
              f"sets with p + h != s found regular, of {sv.n_forced}; "
              f"{sv.n_counter_gt} sets with p + h > s are singular (against the conjecture)"),
    ]


def symmetric_mode_count(ctx):
    """``s = 4`` symmetric modes among the six controlled (Table 4.1), Ch. VI case only.

    An integer count, so tolerance 0; ``n/a`` on other cases (the table describes the
    Ch. VI lattice)."""
    name = "actuators.s_matches_table_4_1"
    if ctx.case.name != "ch6":
        return _not_applicable(name, "Table 4.1 describes the Ch. VI lattice")
    ref = table("table_4_1")["symmetric_modes_among_first_six"]
    sym = ctx.modal.symmetry[:6]
    s = sum(x == "S" for x in sym) if all(x in "SA" for x in sym) else float("nan")
    return check(name, abs(s - ref), 0, f"s = {s} measured ({' '.join(sym)}), {ref} in Table 4.1")


#: the name groups of these checks (``[checks] run`` of a case file selects by group)
GROUPS = ("actuators",)
CHECKS = [appendix_a_example_2, case_set_regular, proposition_exhaustive, symmetric_mode_count]
