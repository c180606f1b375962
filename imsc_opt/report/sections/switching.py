"""The report section ``switching``: Switching functions against costates.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.report.document import Figure, Section, section


@section("switching", "Switching functions against costates",
         requires=("imsc_opt.optimum.lp",))
def switching_section(ctx):
    from imsc_opt.optimum.costate import switching_function
    from imsc_opt.report import plots  # noqa: F401
    from imsc_opt.report.figures import plt

    g = ctx.full_gap
    from imsc_opt.optimum import global_problem
    from imsc_opt.optimum.original_units import solve_lp as solve_fuel_lp  # in scaled units

    prob = global_problem(ctx.setup, g.bounds, g.horizon)
    lp = solve_fuel_lp(prob, 1000, minimum_time=False)
    t = np.linspace(0, g.horizon, 1500)
    sig = switching_function(prob, lp.nu, t)
    sig = sig if sig.shape[0] == len(t) else sig.T
    fig, axes = plt.subplots(2, 3, figsize=(10, 4.6), sharex=True)
    tk = lp.t[:-1] + lp.h / 2
    for i, ax in enumerate(axes.flat[: prob.m]):
        ax.plot(t, sig[:, i], lw=1.2, label="costate: -b_i^T p(t)")
        ax.plot(tk, lp.sigma[:, i], ".", ms=1.5, label="LP dual (step averages)")
        ax.axhline(1, color="0.6", lw=0.6, ls=":")
        ax.axhline(-1, color="0.6", lw=0.6, ls=":")
        ax.set_title(f"actuator {i + 1}", fontsize=9)
        ax.set_ylabel("sigma_i (-)", fontsize=8)
    axes.flat[0].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Switching functions of the global problem: |sigma| = 1 on thrust arcs")
    fig.tight_layout()
    return Section("Switching functions against costates", [
        "The global problem's switching function of every actuator, from the LP's dual "
        "(step averages) and from the continuous costate p(t) = expm(-A^T (t - T)) nu "
        "propagated from the recovered terminal multiplier: the actuator thrusts where "
        "|sigma| reaches its weight 1.",
        Figure("switching", plots.png_bytes(fig), "Switching functions, LP dual against "
               "costate.")])
