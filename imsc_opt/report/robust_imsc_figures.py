"""Figures of robust IMSC (:class:`imsc_opt.robust.imsc.RobustImsc`) as PNG files.

Used by ``imsc-opt robust CASE --imsc ... --plot DIR``:

* ``robust_imsc_modes.png``: for every excited controlled mode, its residual energy at
  ``T`` relative to its initial energy against ``omega / omega0``, of the certified robust
  plan and of the nominal plan (the same problem on ``omega0`` alone), on a log scale, with
  the tolerance and the proven interval shaded; the values are the closed-form terminal
  state (:func:`imsc_opt.robust.modes.residual`), those inside the interval the ones the
  proof bounds;
* ``robust_imsc_forces.png``: the synthesised actuator forces ``F = C^-1 N`` (2.75) against
  time, robust and nominal, with the bounds ``+-M_i``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURE_NAMES", "check_imsc_plot_dir", "write_robust_imsc_figures"]

#: the files ``robust --imsc --plot DIR`` writes
FIGURE_NAMES = ("robust_imsc_modes.png", "robust_imsc_forces.png")


def check_imsc_plot_dir(out_dir) -> Path:
    """``--plot DIR`` validated before any work (as
    :func:`imsc_opt.report.robust_figures.check_plot_dir`, for these files' names)."""
    from imsc_opt.report.robust_figures import check_plot_dir

    return check_plot_dir(out_dir, names=FIGURE_NAMES)


def modes_figure(result):
    """Per-mode insensitivity curves (module docstring)."""
    import matplotlib.pyplot as plt

    from imsc_opt.robust.modes import residual

    excited = [m for m in result.modes if m.status == "robust"]
    cols = min(len(excited), 2)
    rows = -(-len(excited) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(5.2 * cols, 3.2 * rows), squeeze=False)
    half = max(3 * result.delta, 0.15)
    r = np.linspace(max(1 - half, 0.05), 1 + half, 1501)
    for ax, m in zip(axes.flat, excited):
        p = m.robust.problem
        floor = result.epsilon * 1e-4
        for name, plan, style in (("certified robust", m.robust.plan, dict(color="C3", lw=2)),
                                  ("nominal", m.nominal.plan, dict(color="k", ls="--"))):
            ax.semilogy(r, np.maximum(residual(p, plan, r * m.omega0), floor), label=name,
                        **style)
        ax.axhline(result.epsilon, color="0.4", lw=0.8)
        ax.axvspan(1 - result.delta, 1 + result.delta, color="C3", alpha=0.08)
        ax.set_title(f"mode {m.mode}, omega0 = {m.omega0:.4g} rad/s", fontsize=9)
        ax.set_xlabel("omega / omega0")
        ax.set_ylabel("E(T) / E(0)")
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(excited):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8, loc="lower right")
    fig.suptitle(f"Robust IMSC of {result.case}: each mode on its own, tolerance "
                 f"{result.epsilon:g}, interval +-{100 * result.delta:g} % (shaded)",
                 fontsize=10)
    fig.tight_layout()
    return fig


def forces_figure(result):
    """The synthesised actuator forces (module docstring)."""
    import matplotlib.pyplot as plt

    c = result.forces.shape[0]
    fig, axes = plt.subplots(c, 1, figsize=(7.5, 1.3 * c + 0.8), sharex=True, squeeze=False)
    t = result.times
    for i, ax in enumerate(axes[:, 0]):
        for F, name, style in ((result.forces, "robust", dict(color="C3")),
                               (result.nominal_forces, "nominal", dict(color="k", ls="--"))):
            ax.step(t, np.append(F[i], F[i, -1]), where="post", label=name, lw=1, **style)
        ax.set_ylabel(f"F_{i + 1}", fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[0, 0].set_title(f"Synthesised actuator forces F = C^-1 N (bounds M_i = "
                         f"{', '.join(f'{m:g}' for m in sorted(set(result.bounds)))}; "
                         f"peak |F_i| / M_i {result.peak_ratio.max():.3g})", fontsize=9)
    axes[-1, 0].set_xlabel("time t (s)")
    fig.tight_layout()
    return fig


def write_robust_imsc_figures(result, out_dir) -> list[Path]:
    """Write both figures to ``out_dir``; returns the paths."""
    from imsc_opt.files import output_error
    from imsc_opt.report import figures as fg

    out = check_imsc_plot_dir(out_dir)
    try:
        out.mkdir(exist_ok=True)
        return [fg.save(modes_figure(result), out / FIGURE_NAMES[0]),
                fg.save(forces_figure(result), out / FIGURE_NAMES[1])]
    except OSError as exc:
        raise output_error("--plot", out, exc) from exc
