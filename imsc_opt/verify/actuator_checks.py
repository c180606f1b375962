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
from imsc_opt.verify.result import check
from imsc_opt.verify.result import not_applicable as _not_applicable


def appendix_a_example_2(ctx):
    """App. A example 2 is singular, numerically and by the Proposition (p + h = 3 < s = 4).

    Two results: the relative smallest singular value of the equilibrated ``C`` must be
    below ``RANK_RTOL`` (1e-9; a matrix singular by the mirror measures ~1e-16, a
    regular one 1e-5 or more), and ``p + h < s`` must hold for the measured ``s`` (a
    count: error 1 if not, tolerance 0).  ``n/a`` when the App. A nodes are not on the
    model, the case computes fewer modes than the set has actuators, or a controlled mode
    has no pure symmetry class.
    """
    names = ("actuators.appendix_a_numerically_singular",
             "actuators.appendix_a_predicted_singular")
    acts = [tuple(t) for t in table("table_4_1")["appendix_a_example_2"]]
    dof_map = ctx.structure.dof_map
    try:
        validate_actuators(dof_map, acts)
    except InputError as exc:
        return [_not_applicable(n, f"the App. A set is not on this model ({exc})") for n in names]
    if len(acts) > ctx.modal.n_modes:
        return [_not_applicable(n, f"the App. A set has {len(acts)} actuators, one per "
                                   f"controlled mode; the case computes "
                                   f"{ctx.modal.n_modes} modes") for n in names]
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
    """The case's own actuator set gives a ``C`` (4.9) regular enough to be inverted to the
    campaign's accuracy (IMSC synthesises ``F = C^-1 N``, 2.75).

    A set the rank decision calls singular is refused before any check runs
    (:func:`~imsc_opt.verify.prepare`, the same ``RANK_RTOL``), so this check asks more
    than regularity: the synthesised forces reproduce the modal plans (``C F = N``) to a
    relative error of about ``cond_1(C) eps``, and the campaign judges the plans' terminal
    states at 1e-10 (:func:`~imsc_opt.verify.minfuel_checks.case_terminal_error`).  Error:
    ``max(cond_1(C) eps, max |C X - I|)`` with ``X`` from LU solves of ``C X = I``;
    tolerance 1e-10, so a set accepted by the rank decision (relative singular value down
    to 1e-9) fails here from ``cond_1(C) = 4.5e5`` (Ch. VI: 8).  ``n/a`` when the case
    defines no actuators."""
    from imsc_opt.actuators.participation import _relative_singular_values
    from imsc_opt.verify.minfuel_checks import _inverse_columns

    name = "actuators.case_set_regular"
    if not ctx.case.actuators and not ctx.case.actuator_dofs:
        return _not_applicable(name, "the case defines no actuators")
    C = np.asarray(ctx.setup.C, float)
    _, X, resid = _inverse_columns(C)
    cond = float(np.abs(C).sum(axis=0).max() * np.abs(X).sum(axis=0).max())
    rel = float(_relative_singular_values(C)[-1])
    where = (f"DOFs {list(ctx.case.actuator_dofs)}" if ctx.case.actuator_dofs
             else f"{len(ctx.case.actuators)} actuators")
    return check(name, max(cond * float(np.finfo(float).eps), resid), 1e-10,
                 f"cond_1(C) = {cond:.4g}, max |C X - I| = {resid:.1e} (LU), equilibrated "
                 f"relative sigma_min {rel:.3g} ({where}, {C.shape[0]} modes)")


def proposition_exhaustive(ctx):
    """The Proposition and its generalisation hold on every symmetric set of size ``c``.

    Exhaustive (8,676 sets of six on the Ch. VI lattice; one batched SVD).  Errors: the
    number of sets with ``p + h < s`` found regular (Proposition 4.12), and the number of
    sets that mirror symmetry forces singular (``p + h < s`` or ``p + h > s``, see
    :mod:`imsc_opt.actuators`) found regular.  Both are theorems for pure modes: tolerance 0.
    """
    names = ("actuators.proposition_exhaustive", "actuators.symmetry_forced_singular")
    c = ctx.case.controlled_modes
    dm = ctx.structure.dof_map
    if dm is None or not np.any(np.isfinite(dm.grid)):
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
