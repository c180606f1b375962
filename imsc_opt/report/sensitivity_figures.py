"""Figures of ``imsc-opt sensitivity --plot DIR``: residual energy against the relative
frequency error for every controlled elastic mode, and the switch-time derivatives."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.files import check_output_dir

FIGURE_NAMES = ("sensitivity_residual_energy.png", "sensitivity_switch_derivatives.png",
                "sensitivity_coupled_residual.png")


def check_plot_dir(out_dir) -> Path:
    """A writable folder without files of the figures' names that imsc_opt did not write."""
    from imsc_opt.report.figures import written_by_us

    out = check_output_dir(out_dir, "--plot")
    theirs = [n for n in FIGURE_NAMES if (out / n).exists() and not written_by_us(out / n)]
    if theirs:
        raise InputError("--plot", "a folder without files of the figures' names that "
                                   "imsc-opt did not write", f"{out}: {', '.join(theirs)}")
    return out


def residual_energy_figure(result, design):
    """Residual energy fraction against the relative frequency error (%) of every excited
    elastic controlled mode's nominal plan, switches frozen (exact propagation,
    :func:`~imsc_opt.sensitivity.terminal_offset.residual_energy`), with the level of the
    tolerance table; a Matplotlib figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from imsc_opt.sensitivity.terminal_offset import residual_energy

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m in result.modes:
        if m.tolerance is None:
            continue
        p = design.plans[m.sensitivity.mode - 1]
        lim = min(0.9, 3.0 * m.tolerance.tolerated) if np.isfinite(m.tolerance.tolerated) \
            else result.perturbation
        eps = np.linspace(-lim, lim, 801)
        ax.semilogy(100 * eps, np.maximum(residual_energy(p, eps), 1e-16),
                    label=f"mode {m.sensitivity.mode}")
    ax.axhline(result.level, color="k", lw=0.8, ls="--", label=f"{100 * result.level:g} %")
    ax.set_xlabel("relative frequency error d omega / omega (%)")
    ax.set_ylabel("residual energy / initial energy (dimensionless)")
    ax.set_title(f"{result.case}: nominal plans, switch times frozen")
    ax.legend(fontsize=8)
    return fig


def switch_derivatives_figure(result):
    """``omega d t_i / d omega`` (s) of every switch of every controlled mode's plan
    against the switch time (s), from the implicit-function-theorem derivatives of a
    :class:`~imsc_opt.sensitivity.CaseSensitivity` (flagged ones are not drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for m in result.modes:
        s = m.sensitivity
        for d in s.derivatives:
            if d.parameter != "omega" or d.edges is None:
                continue
            ax.plot(s.edges, np.asarray(d.edges) * d.value, "o-", ms=3,
                    label=f"mode {s.mode}")
    ax.set_xlabel("switch time (s)")
    ax.set_ylabel("omega d t / d omega (s)")
    ax.set_title(f"{result.case}: switch-time sensitivity to the frequency")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    return fig


def sensitivity_figures(result, design, out_dir) -> list[Path]:
    """Write the figures of a :class:`~imsc_opt.sensitivity.CaseSensitivity` (its
    ``design`` gives the plans): :func:`residual_energy_figure` and
    :func:`switch_derivatives_figure`; returns the paths."""
    from imsc_opt.report.figures import save

    out = check_plot_dir(out_dir)
    out.mkdir(exist_ok=True)
    return [save(residual_energy_figure(result, design), out / FIGURE_NAMES[0]),
            save(switch_derivatives_figure(result), out / FIGURE_NAMES[1])]


def coupled_figure(result):
    """The frozen-plan residual energy of the certified coupled optimum and of IMSC
    against the relative frequency error, one curve per plan and scenario, from a
    :class:`~imsc_opt.sensitivity.coupled_residual.CoupledResidual`; a Matplotlib
    figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r in result.rows:
        e = 100 * np.asarray(r.errors)
        order = np.argsort(e)
        ax.semilogy(e[order], np.maximum(np.asarray(r.energy_fraction)[order], 1e-16),
                    "-" if r.plan == "global" else "--", marker="o", ms=3,
                    label=f"{'global optimum' if r.plan == 'global' else 'IMSC'}, "
                          f"{r.scenario}")
    ax.axhline(result.tolerance, color="k", lw=0.8, ls=":",
               label=f"{100 * result.tolerance:g} %")
    ax.set_xlabel("relative frequency error d omega / omega (%)")
    ax.set_ylabel("residual energy / E_ref (dimensionless)")
    ax.set_title(f"{result.case}: frozen plans, coupled optimum and IMSC")
    ax.legend(fontsize=7, ncol=2)
    return fig


def coupled_residual_figure(result, out_dir) -> Path:
    """Write :func:`coupled_figure` of a coupled residual to ``out_dir``; returns the
    path."""
    from imsc_opt.report.figures import save

    out = check_plot_dir(out_dir)
    out.mkdir(exist_ok=True)
    return save(coupled_figure(result), out / FIGURE_NAMES[2])
