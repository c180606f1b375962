"""The report section ``gap``: Optimality gaps with certificates.
"""

from __future__ import annotations

from imsc_opt.report.document import Section, Table, section


@section("gap", "Optimality gaps with certificates", requires=("imsc_opt.gap",))
def gap_section(ctx):
    from imsc_opt.report.gap_anatomy import gap_section_items

    g = ctx.full_gap
    F, one = "lbf s", "-"
    rows = [["J_modal: sum of the modal closed-form fuels", g.J_modal, "modal force s"],
            ["J_imsc: actuator fuel of F = C^-1 N", g.J_imsc, F],
            ["J_global, certified upper bound", g.J_global, F],
            ["J_global_lower, weak duality", g.J_global_lower, F],
            ["certificate width (relative)", g.certificate_gap, one],
            ["norm-one lower bound sum L_r / ||C||_1", g.lower_bound, F],
            ["norm-one upper bound ||C^-1||_1 J_modal", g.upper_bound, F],
            ["ratio J_imsc / J_global", g.ratio, one],
            ["max |F_i| / M_i of IMSC", g.max_force_ratio, one],
            ["LQR design's fuel", g.J_lqr, F],
            ["global, residual modes also at rest", g.J_global_all_modes, F]]
    return Section("Optimality gaps with certificates", [
        f"Case {g.case}, T = {g.horizon:g} s, bounds "
        f"{', '.join(f'{b:g}' for b in sorted(set(g.bounds)))} lbf (`imsc-opt gap`).  "
        "The global optimum is the LP transcription refined by switch-time optimisation; "
        "its interval is certified by weak duality.",
        Table(["quantity", "value", "unit"], rows, caption="Modal decomposition against "
              "the global optimum.", align="<><"),
        *gap_section_items(ctx)])
