"""The report section ``structure``: The structure and its lowest modes.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.report.document import Figure, ReportContext, Section, Table, num, section


@section("structure", "The structure and its lowest modes")
def structure_section(ctx: ReportContext) -> Section:
    from imsc_opt.report import plots

    lat = ctx.need_lattice()
    dm, m, c = ctx.structure.dof_map, ctx.modal, ctx.case
    acts = [(dm.grid_node(i, j), k) for i, j, k in c.actuators]
    same = ctx.ch6_layout
    pub = ctx.reference("table_6_1")["frequencies"] if same else []
    pub_sym = ctx.reference("ch6_modes")["symmetry"] if same else []
    n_members = len(plots.lattice_members(dm))
    n_cables = len(plots.cable_lines(dm, lat))
    body = [f"{lat.n_a} x {lat.n_b} lattice: {int(np.isfinite(dm.grid[:, 0]).sum())} rigid "
            f"blocks joined by {n_members} beam members, {lat.configuration} configuration"
            + (f" with {n_cables} suspension cables" if n_cables else "")
            + f"; {ctx.structure.n_dof} degrees of freedom (w, theta_x, theta_y per node).",
            Figure("structure", plots.png_bytes(plots.structure_plan(
                dm, lat, acts, c.impulse_node, c.response_nodes)),
                "Plan view of the lattice: node numbers (bold: the response nodes of Fig. 6.5) "
                "and triple-index grid positions (i, j), beam members, rigid blocks drawn to "
                "scale, the suspension cables and their supports, the actuators and the "
                "impulse node.", ref="Fig. 6.1"),
            f"The {m.n_modes} lowest modes ({m.method} eigensolver, max |U^T M U - I| = "
            f"{num(m.orthonormality_error, 2)}).  Each panel shows w over the lattice; "
            "members are drawn by cubic interpolation of the nodal deflections and slopes, "
            "rigid blocks move rigidly, cables run straight to their fixed supports.",
            Figure("modes", plots.png_bytes(plots.mode_shapes(
                dm, lat, m.frequencies, m.shapes, m.symmetry, pub or None,
                controlled=c.controlled_modes)),
                f"The {min(12, m.n_modes)} lowest mode shapes with their frequencies and "
                "symmetry class about x = 0 (S/A)"
                + (", and the published Table 6.1 frequency of the same mode number." if same
                   else "."), ref="Fig. 6.1")]
    rows = []
    for r in range(m.n_modes):
        rows.append([r + 1, float(m.frequencies[r]), num(pub[r], 7) if r < len(pub) else "-",
                     m.symmetry[r], pub_sym[r] if r < len(pub_sym) else "-",
                     "controlled" if r < c.controlled_modes else "residual"])
    if same:
        body.append(Table(["mode", "ω model (rad/s)", "ω Table 6.1", "class",
                           "class (report)", "role"], rows,
                          caption="Modes of the model against the report.", align=">>><<<"))
    else:
        body.append(Table(["mode", "ω (rad/s)", "class", "role"],
                          [[r[0], r[1], r[3], r[5]] for r in rows],
                          caption="Modes of the model (the report publishes modes of the Ch. "
                                  "VI layout only).", align=">><<"))
    return Section("The structure and its lowest modes", body)
