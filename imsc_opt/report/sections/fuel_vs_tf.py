"""The report section ``fuel_vs_tf``: Fuel against final time.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.report.document import Figure, Section, Table, section


@section("fuel_vs_tf", "Fuel against final time", requires=("imsc_opt.gap",))
def fuel_vs_final_time_section(ctx):
    from imsc_opt.gap import fuel_versus_time
    from imsc_opt.report import plots  # noqa: F401
    from imsc_opt.report.figures import plt

    g = ctx.full_gap
    Ts = np.array([0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0]) * g.horizon / 5.0
    c = fuel_versus_time(setup=ctx.setup, bound=g.bounds, horizons=Ts, steps=1000)
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    rows = c["rows"]
    ax.plot([r["horizon"] for r in rows], [r["J_imsc"] for r in rows], "o-", label="IMSC")
    ok = [r for r in rows if r["J_global_lp"] is not None]
    ax.plot([r["horizon"] for r in ok], [r["J_global_lp"] for r in ok], "s-",
            label="global optimum (LP)")
    ax.set(xlabel="final time T (s)", ylabel="actuator fuel (lbf s)",
           title="Fuel against final time")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    table = [[r["horizon"], r["J_imsc"], r["J_global_lp"], r["note"][:60]] for r in rows]
    return Section("Fuel against final time", [
        Figure("fuel-vs-tf", plots.png_bytes(fig), "Fuel of the IMSC design and of the "
               "global optimum against the common final time."),
        Table(["T (s)", "J_imsc (lbf s)", "J_global (LP, K = 1000) (lbf s)", "note"], table)])
