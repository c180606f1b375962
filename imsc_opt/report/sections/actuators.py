"""The report section ``actuators``: Actuator placement (Ch. IV).
"""

from __future__ import annotations

from imsc_opt.report.document import ReportContext, Section, Table, Unavailable, num, section


@section("actuators", "Actuator placement (Ch. IV)")
def actuator_section(ctx: ReportContext) -> Section:
    from imsc_opt.actuators import analyse_actuators, format_actuators

    c = ctx.case
    if not c.actuators:
        raise Unavailable("the (i, j, k) analysis (4.6-4.14) needs a lattice actuator set"
                          if c.actuator_dofs else "the case has no actuator set")
    a = analyse_actuators(ctx.modal, ctx.structure.dof_map, c.actuators, c.controlled_modes)
    cnt, one = "count", "-"
    rows = [["actuator set E (4.6)", format_actuators(a.actuators), "grid (i, j, k)"],
            ["nodes", ", ".join(str(n) for n in a.nodes), "node numbers"],
            ["symmetry of the controlled modes", " ".join(a.symmetry), "class"],
            ["s (symmetric controlled modes)", num(a.s), cnt],
            ["symmetric set (4.11)", num(a.symmetric_set), "yes/no"],
            ["p, h, v (4.14)", ", ".join(num(x) for x in (a.p, a.h, a.v)), cnt],
            ["pairs, unpaired, on-axis h, on-axis v",
             ", ".join(num(x) for x in (a.pairs, a.unpaired, a.on_axis_h, a.on_axis_v)), cnt],
            ["Proposition (4.12) predicts singular", num(a.proposition_predicts_singular),
             "yes/no"],
            ["generalised symmetry test predicts singular", num(a.symmetry_forces_singular),
             "yes/no"],
            ["numerical rank of C = U_C^T B (4.9)", f"{a.rank} of {a.c}", cnt],
            ["smallest relative singular value", num(float(a.relative_singular_values[-1]), 3),
             one],
            ["rank threshold", num(a.rank_tolerance, 3), one],
            ["condition numbers (1-norm, 2-norm)",
             f"{num(a.condition_number_1, 4)}, {num(a.condition_number_2, 4)}", one],
            ["det C", num(a.determinant, 4), "(modal force per lbf)^c"]]
    rows += [["note", note, ""] for note in a.notes]
    mat = [[f"mode {r + 1} ({a.symmetry[r]})"] + [float(x) for x in a.C[r]]
           for r in range(a.c)]
    body = [("The actuator set is **regular**: IMSC can invert C to turn modal controls "
             "into actuator forces (2.75)." if not a.singular else
             "The actuator set is **singular**: IMSC cannot invert C (2.75)."),
            Table(["quantity", "value", "unit"], rows,
                  caption="Analysis of the case's actuator set (`imsc-opt actuators`).",
                  align="<<<"),
            Table(["C = U_C^T B"] + [f"node {n} (modal force per lbf)" for n in a.nodes],
                  mat, caption="Mode participation matrix (4.9): the modal force N_r that "
                               "one lbf at each actuator node applies (mass-normalised "
                               "modes)."),
            _conjecture_sentence(ctx, c.controlled_modes)]
    return Section("Actuator placement (Ch. IV)", body)


def _conjecture_sentence(ctx: ReportContext, c: int) -> str:
    """The report's conjecture judged on this model from the exhaustive survey of its
    symmetric sets (a batched SVD, well under a second): false if a symmetric set with
    ``p + h > s`` is singular."""
    from imsc_opt.actuators import survey_symmetric_sets

    where = ("The exhaustive measurement over every six-actuator set, the corrected "
             "statement (singular if p + h + u < s or p + h > s) and its proof are in "
             "`reports/conjecture.md` (`python verification/conjecture.py --exhaustive "
             "--report reports/conjecture.md`).")
    sv = survey_symmetric_sets(ctx.modal, ctx.structure.dof_map, c)
    if sv.s is None:
        return ("The report's conjecture cannot be judged by symmetry counting here: a "
                "controlled mode has no pure symmetry class.  " + where)
    n, k = sv.by_relation["p+h>s"]
    verdict = "false" if k else "not contradicted"
    return (f"The report's conjecture (a set with p + h >= s, or any asymmetric set, is "
            f"regular) is {verdict} on this model: {k:,} of the {n:,} symmetric sets of "
            f"{c} actuators with p + h > s are singular (exhaustive survey, "
            f"{sv.n_sets:,} symmetric sets).  " + where)
