"""The report section ``participation``: Mode participation.
"""

from __future__ import annotations

from imsc_opt.report.document import Figure, ReportContext, Section, Table, num, section


@section("participation", "Mode participation")
def participation_section(ctx: ReportContext) -> Section:
    from imsc_opt.report import plots

    s = ctx.setup
    m, st, c = s.modal, s.initial, s.c
    r0_pub = ctx.reference("table_6_2")["r0"] if ctx.ch6_layout else []
    fig = plots.participation_bars(m.frequencies, st.participation, m.symmetry, c)
    rows = [[r + 1, float(m.frequencies[r]), m.symmetry[r], float(st.velocity[r]),
             float(st.amplitude[r])] + ([float(r0_pub[r]) if r < len(r0_pub) else None]
                                        if r0_pub else []) + [float(st.participation[r])]
            for r in range(m.n_modes)]
    body = [f"Initial condition: an impulse of {num(ctx.case.impulse_magnitude)} lbf s at node "
            f"{ctx.case.impulse_node}, so xi_r(0) = 0 and xi_r'(0) = u_r[node] (the modal "
            "velocities).  The participation factor of a mode is its share of the initial "
            f"energy among the {m.n_modes} computed modes.  An impulse on the mirror line "
            "excites no antisymmetric mode."
            + ("  The model's r0 differ from the published ones because its modes do "
               "(Section 4: frequencies; the published mode shapes are not available)."
               if r0_pub else ""),
            Figure("participation", plots.png_bytes(fig),
                   "Mode participation factors against natural frequency; controlled modes "
                   "dark, residual modes light, each bar labelled with the mode number and "
                   "symmetry class.", ref="Fig. 6.3"),
            Table(["mode", "ω (rad/s)", "class", "xi'(0)", "r0 model"]
                  + (["r0 Table 6.2"] if r0_pub else []) + ["participation"], rows,
                  caption="Modal initial state: r0 = sqrt(xi0^2 + (xi0'/ω)^2) (5.97)"
                          + (" of the model against the published r0 of Table 6.2."
                             if r0_pub else "; NaN for rigid-body modes."))]
    return Section("Mode participation", body)
