"""The summary at the top of ``imsc-opt report``: the answer first.

The verdict of the decomposition gap (the line ``imsc-opt gap`` prints first,
:func:`imsc_opt.formatting.gap_verdict`), the gap's ladder (``J_global <= J_box <=
J_imsc_allocated, J_imsc``) and the figure of where the fuel goes (each actuator's fuel,
IMSC beside the certified global optimum).  The numbers are the report's own: the gap
section's certified optimum and anatomy (:class:`~imsc_opt.report.document.ReportContext`
computes each once).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.report.document import Figure, Table, Unavailable

#: relative agreement required between the IMSC design's actuator fuels (the figure's
#: bars) and the gap's audited J_imsc: the same design, summed in another order
FUEL_RTOL = 1e-9


def summary_items(ctx) -> list:
    """The summary's items (text, :class:`Table`, :class:`Figure`); raises
    :class:`Unavailable` (the caller's note) when the case has no gap."""
    from imsc_opt.formatting import gap_verdict
    from imsc_opt.report import plots
    from imsc_opt.report.cli_figures import arcs_fuel, fuel_by_actuator_figure
    from imsc_opt.report.gap_anatomy import ladder_table_rows

    g = ctx.full_gap
    if g.ratio is None:
        raise Unavailable(g.ratio_message or "no IMSC / global ratio")
    fuel_imsc = np.asarray(ctx.minfuel_design.synthesis.actuator_fuel, dtype=float)
    if abs(fuel_imsc.sum() - g.J_imsc) > FUEL_RTOL * g.J_imsc:
        raise ValueError(f"the summary's IMSC design spends {fuel_imsc.sum():.12g} lbf s, "
                         f"the gap's J_imsc is {g.J_imsc:.12g}: not the same design")
    fuel_glob = np.array([arcs_fuel(a) for a in g.global_optimum.arcs])
    rep = {"case": g.case, "J_imsc": g.J_imsc, "J_global": g.J_global}
    a = ctx.anatomy
    rows = [[name, v, lo, r] for name, v, lo, r in ladder_table_rows(a)]
    worst = int(np.argmax(fuel_imsc - fuel_glob))
    return [
        f"**{gap_verdict(g.ratio, g.J_imsc, g.J_global, g.certified, g.certificate_gap)}** "
        f"(case {g.case}, T = {g.horizon:g} s; `imsc-opt gap {g.case}`).",
        Table(["rung", "fuel (lbf s)", "proven lower (lbf s)", "/ J_global (-)"], rows,
              caption="The gap's ladder: the coupled optimum, the same problem inside the "
                      "modal box (5.23), IMSC with allocated bounds, IMSC as published.",
              align="<>>>"),
        f"Where the fuel goes: actuator {worst + 1} spends {fuel_imsc[worst]:.4g} lbf s "
        f"under IMSC against {fuel_glob[worst]:.4g} in the global optimum, the largest "
        "difference; the sections below give the evidence (the gap section has the "
        "certificates).",
        Figure("summary-fuel", plots.png_bytes(fuel_by_actuator_figure(rep, fuel_imsc,
                                                                        fuel_glob)),
               "Where the fuel goes: each actuator's fuel int |F_i| dt, IMSC (F = C^-1 N, "
               "2.75) beside the certified global optimum."),
    ]
