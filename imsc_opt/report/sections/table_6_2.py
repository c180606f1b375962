"""The report section ``table_6_2``: Table 6.2 reproduction (minimum fuel).
"""

from __future__ import annotations

from imsc_opt.report.document import Section, Table, section


@section("table_6_2", "Table 6.2 reproduction (minimum fuel)",
         requires=("imsc_opt.minfuel.reproduce",))
def table_6_2_section(ctx):
    from imsc_opt.minfuel.reproduce import reproduce_table_6_2

    rep = reproduce_table_6_2()
    rows = [[r.case, r.mode, r.actuator_bound, r.strokes, r.final_time, r.exact_bound,
             r.report_bound, r.report_plan_residual, r.predicted_final_time]
            for r in rep.rows]
    body = ["Each row of Table 6.2 inverted from the published modal data (Table 6.1 "
            "frequencies, r0 and psi): the modal bound its strokes and final time imply, "
            "exactly and by the report's approximate formula (5.107), and the residual of "
            "the report's stroke plan at its final time (exact propagation, relative to "
            "r0).  Derivations: `reports/minfuel_errata.md`.",
            Table(["case", "mode", "M (lbf)", "n_c", "t_f (s)", "Nhat exact (modal force)",
                   "Nhat (5.107) (modal force)", "residual (-)", "t_f predicted (s)"], rows,
                  caption="Table 6.2, row by row (`imsc-opt minfuel --table-6-2`)."),
            "Findings:"] + [f"- {f}" for f in rep.findings]
    return Section("Table 6.2 reproduction (minimum fuel)", body)
