"""The report section ``lqr``: LQR closed loop.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from imsc_opt.report.document import (
    Figure,
    ReportContext,
    Section,
    Table,
    Unavailable,
    num,
    section,
)


@section("lqr", "LQR closed loop")
def lqr_section(ctx: ReportContext) -> Section:
    from imsc_opt.lqr import design_table
    from imsc_opt.report.lqr_figures import lqr_figures

    if ctx.case.is_modal:  # Figs. 6.5 and 6.7 draw the lattice's nodes
        raise Unavailable("Figs. 6.5-6.8 draw a lattice's nodes and a modal case has none "
                          f"(`imsc-opt lqr {ctx.case.name}` gives the design and its fuel)")
    res = ctx.lqr
    s, c = res.setup, res.setup.case
    modes = design_table(res.design)
    rows = [[r + 1, m["omega"], m["R"], m["gain_position"], m["gain_velocity"], m["zeta"],
             m["omega_n"], m["omega_d"]] for r, m in enumerate(modes)]
    dm = s.structure.dof_map
    peak = np.abs(res.controlled.actuator_force).max(axis=1)
    bounds = c.bounds()
    act_rows = [[f"({i:g}, {j:g}, {k})", dm.grid_node(i, j), float(p), float(b)]
                for (i, j, k), p, b in zip(c.actuators, peak, bounds)]
    with tempfile.TemporaryDirectory() as tmp:
        paths = lqr_figures(res, tmp)
        pngs = [Path(p).read_bytes() for p in paths]
    nodes = ", ".join(str(n) for n in c.response_nodes)
    N = np.abs(res.controlled.modal_force).max(axis=1)
    quiet = [r + 1 for r in range(s.c) if N[r] <= 1e-12 * N.max()]
    quiet_note = (f"  Mode{'s' if len(quiet) > 1 else ''} "
                  f"{', '.join(map(str, quiet))} {'are' if len(quiet) > 1 else 'is'} not "
                  "excited by the impulse: those panels show rounding noise (below "
                  f"{max(N[q - 1] for q in quiet):.0e} lbf)." if quiet else "")
    caps = [(f"Displacement w at nodes {nodes}, uncontrolled (structural damping "
             f"{num(c.structural_damping)} only) and under the modal LQR; the two columns "
             "have their own vertical scales.", "Fig. 6.5"),
            ("Modal control forces N_r(t) of the controlled modes." + quiet_note, "Fig. 6.6"),
            ("Actuator forces F(t) = C^-1 N_C(t) (2.75), by actuator node.", "Fig. 6.7"),
            ("Consumed fuel, the integral of sum |F_i| over time.", "Fig. 6.8")]
    body = [f"IMSC with the closed-form modal LQR on the model's own frequencies: rho = "
            f"{num(c.lqr_rho)} for every controlled mode, structural damping "
            f"{num(c.structural_damping)}, the {s.modal.n_modes - s.c} residual modes driven "
            f"by spillover only (2.76); simulated for {num(c.horizon)} s by exact "
            "zero-order-hold propagation.  Section 4 runs the same design on the published "
            "frequencies.",
            Table(["mode (#)", "ω (rad/s)", "R (s²)", "position gain K12/R (1/s²)",
                   "velocity gain K22/R (1/s)", "ζ (-)", "ω_n (rad/s)", "ω_d (rad/s)"],
                  rows, caption="Modal LQR design (3.11-3.15): N_r = -(K12 ξ_r + K22 ξ_r')/R "
                                "with the cost weight R of N_r² against the modal energy "
                                "(Q11 = ω², Q22 = 1, 3.7), so R is in s² and the gains in "
                                "1/s² and 1/s."),
            Table(["actuator (i, j, k)", "node (#)", "peak |F| (lbf)", "bound M (lbf)"],
                  act_rows, caption="Peak actuator forces of the LQR design against the "
                                    "bounds of the minimum-fuel design.", align="<>>>"),
            f"Fuel over {num(c.horizon)} s: **{num(res.fuel)} lbf s** "
            f"({num(res.controlled_undamped.total_fuel)} lbf s without structural damping)."]
    for (cap, ref), png, path in zip(caps, pngs, paths):
        body.append(Figure(Path(path).stem.split("_", 2)[-1], png, cap, ref=ref))
    return Section("LQR closed loop", body)
