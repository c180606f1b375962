"""The report section ``minfuel``: Minimum-fuel closed loop (Figs. 6.10-6.12).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.report.document import Figure, Section, Table, section


@section("minfuel", "Minimum-fuel closed loop (Figs. 6.10-6.12)",
         requires=("imsc_opt.minfuel.synthesis",))
def minfuel_section(ctx):
    from imsc_opt.report import figures as fg
    from imsc_opt.report import plots  # noqa: F401

    d = ctx.minfuel_design
    syn = d.synthesis
    t = np.linspace(0.0, d.horizon, 2001)
    F = syn.force_at(t)
    N = np.array([p.control(t) for p in d.plans])
    # F is piecewise constant on syn.times: the cumulative fuel is exact at the breakpoints
    # and linear in between
    cum = np.concatenate([[0.0], np.cumsum(np.abs(syn.actuator_force).sum(axis=0)
                                           * np.diff(syn.times))])
    fuel = np.interp(t, syn.times, cum)
    lqr = ctx.lqr
    figs = [
        Figure("mf-modal-forces", plots.png_bytes(fg.force_grid(
            t, N, [f"mode {r + 1}" for r in range(ctx.setup.c)], "N (lbf)",
            "Modal on-off control forces (Fig. 6.10)")), "Modal bang-off-bang forces of the "
            "simultaneous-arrival design.", ref="Fig. 6.10"),
        Figure("mf-actuator-forces", plots.png_bytes(fg.force_grid(
            t, F, [f"actuator {k + 1}" for k in range(ctx.setup.c)], "F (lbf)",
            "Actuator forces F = C^-1 N (Fig. 6.11)")), "Synthesised actuator forces "
            "(2.75), piecewise constant between the union of the modal switch times.",
            ref="Fig. 6.11"),
        Figure("mf-fuel", plots.png_bytes(_fuel_both(t, fuel, lqr, ctx.full_gap)),
               "Actuator fuel against time: the IMSC minimum-fuel design, the LQR design "
               "and the certified global minimum-fuel optimum of the coupled problem.",
               ref="Fig. 6.12")]
    rows = [[r + 1, w, p.fuel, p.final_time, nb]
            for r, (w, p, nb) in enumerate(zip(d.omega, d.plans, d.bounds.Nhat))]
    verdict = ("every actuator bound holds" if np.all(syn.within_bounds)
               else "an actuator bound is broken")
    body = [f"Simultaneous-arrival design at T = {d.horizon:g} s with the modal bounds "
            f"(5.23); actuator fuel {syn.fuel:.6g} lbf s against {lqr.fuel:.6g} for LQR; "
            f"largest |F_i|/M_i = {float(np.max(syn.peak_ratio)):.4g} "
            f"({verdict}).",
            Table(["mode", "omega (rad/s)", "modal fuel (modal force s)", "at rest at (s)",
                   "Nhat (modal force)"], rows,
                  caption="Modal plans (closed form, exact propagation).")] + figs
    return Section("Minimum-fuel closed loop (Figs. 6.10-6.12)", body)


def global_fuel(arcs, t) -> np.ndarray:
    """Cumulative fuel ``int_0^t sum_i |F_i| dt`` of the global optimum's arcs
    ``(start, end, level)`` per actuator, exact (piecewise linear in ``t``)."""
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    for act in arcs:
        for a, b, u in act:
            out += abs(u) * np.clip(t - a, 0.0, b - a)
    return out


def _fuel_both(t, fuel, lqr, g):
    from imsc_opt.report import figures as fg
    from imsc_opt.report import plots  # noqa: F401

    fig = fg.fuel_curve(t, {"minimum fuel (IMSC)": fuel}, "Consumed fuel (Figs. 6.8, 6.12)")
    ax = fig.axes[0]
    ax.plot(lqr.controlled.t, lqr.controlled.fuel, lw=1.3, label="LQR")
    tg = np.linspace(0.0, g.horizon, 2001)
    ax.plot(tg, global_fuel(g.global_optimum.arcs, tg), lw=1.3, color="0.2", ls="--",
            label=f"global optimum (certified, {g.J_global:.5g} lbf s)")
    ax.legend(fontsize=8)
    return fig
