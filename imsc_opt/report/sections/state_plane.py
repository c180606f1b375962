"""The report section ``state_plane``: modal state-plane trajectories, closed form and LP
(Fig. 6.9).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.report.document import Figure, Section, Table, section


@section("state_plane", "Modal state-plane trajectories: closed form and LP (Fig. 6.9)",
         requires=("imsc_opt.minfuel.synthesis", "imsc_opt.optimum.lp"))
def state_plane_section(ctx):
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system
    from imsc_opt.optimum.original_units import solve_lp as solve_fuel_lp  # in scaled units
    from imsc_opt.report import plots  # noqa: F401
    from imsc_opt.report.figures import plt

    d = ctx.minfuel_design
    amp = np.abs(d.x0).max(axis=1)
    excited = [r for r in range(len(d.plans)) if amp[r] > 1e-9 * amp.max()]
    fig, axes = plt.subplots(1, len(excited), figsize=(3.2 * len(excited), 3.2),
                             squeeze=False)
    errs = []
    for ax, r in zip(axes[0], excited):
        p, w = d.plans[r], d.omega[r]
        nb = float(d.bounds.Nhat[r])
        t = np.linspace(0, d.horizon, 800)
        X = p.state(t)
        scale = w if w > 0 else 1.0
        ax.plot(X[:, 0], X[:, 1] / scale, lw=1.6, label="closed form")
        A, B = modal_system([w], [[1.0]])
        lp = solve_fuel_lp(fuel_problem(A, B, d.x0[r], d.horizon, nb), 1000,
                           minimum_time=False)
        ax.plot(lp.x[:, 0], lp.x[:, 1] / scale, "--", lw=1.0, label="LP (K = 1000)")
        errs.append((r + 1, p.fuel, lp.fuel, lp.fuel / p.fuel - 1))
        ax.set(title=f"mode {r + 1}", xlabel="x1 = xi (modal displacement)",
               ylabel="x2 / w (modal displacement)" if w > 0
               else "x2 = xi' (modal displacement / s)")
        ax.axhline(0, color="0.7", lw=0.5)
        ax.axvline(0, color="0.7", lw=0.5)
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Modal state-plane trajectories (Fig. 6.9)")
    fig.tight_layout()
    return Section("Modal state-plane trajectories: closed form and LP (Fig. 6.9)", [
        "Each excited mode's trajectory from the closed-form plan (exact propagation) and "
        "from an independent LP transcription of the same modal problem (exact ZOH, "
        "1000 steps, HiGHS).",
        Figure("state-plane", plots.png_bytes(fig), "State-plane trajectories, closed "
               "form against LP.", ref="Fig. 6.9"),
        Table(["mode", "closed-form fuel (modal force s)", "LP fuel (modal force s)",
               "LP / closed form - 1 (-)"], errs,
              caption=_lp_caption([e[3] for e in errs]))])


def _lp_caption(excess) -> str:
    """Caption of the LP-against-closed-form table, from the measured excesses: the LP
    value must be an upper bound (ZOH controls are admissible), up to its solver's
    tolerance (``transcription_checks.LP_SLACK``)."""
    from imsc_opt.verify.transcription_checks import LP_SLACK

    lo, hi = min(excess), max(excess)
    if lo >= -LP_SLACK:
        return (f"The LP value is an upper bound, {lo:.1e} to {hi:.1e} above the closed "
                "form (O(h^2)).")
    return (f"The LP value is BELOW the closed form by {-lo:.1e} (more than the LP's "
            f"tolerance {LP_SLACK:g}): one of the two is wrong.")
