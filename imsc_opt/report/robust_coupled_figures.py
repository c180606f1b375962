"""Figures of a robust coupled plan (:class:`imsc_opt.robust.coupled.CoupledRobustPlan`)
as PNG files, for ``imsc-opt robust CASE --plot DIR`` without ``--mode``:

* ``robust_coupled_forces.png``: the actuator forces ``F_i(t)`` of the plan (steps;
  equal forces, e.g. of a symmetric plan, drawn in different line styles);
* ``robust_coupled_residual.png``: per controlled mode, the gain-box energy bound
  ``omega^2 B_r(omega)^2 / (2 E_0)`` (:func:`~imsc_opt.robust.coupled_proof.
  sufficient_amplitude`, the quantity the proofs bound; with ``gamma = 0`` the mode's
  residual energy itself) against ``omega / omega_r0`` over the design interval, with
  each mode's proven budget ``b_r^2 / E_0`` dashed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["COUPLED_FIGURE_NAMES", "write_coupled_figures"]

COUPLED_FIGURE_NAMES = ("robust_coupled_forces.png", "robust_coupled_residual.png")


def forces_figure(plan):
    import matplotlib.pyplot as plt

    p = plan.problem
    t = np.arange(p.N + 1) * p.dt
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, F in enumerate(plan.forces):
        ax.step(t, np.append(F, F[-1]), where="post", label=f"F_{i + 1}",
                lw=2.2 - 0.3 * i, ls=("-", "--", ":")[i % 3])     # equal forces stay visible
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("actuator force (case units)")
    ax.set_xlim(0, p.T)
    ax.set_title(f"Robust coupled plan, {p.case}: +-{100 * p.delta:g} % frequencies, "
                 f"+-{100 * p.gamma:g} % gains", fontsize=9)
    ax.legend(fontsize=7, ncol=3)
    ax.grid(True, alpha=0.3)
    return fig


def residual_figure(plan):
    import matplotlib.pyplot as plt

    from imsc_opt.robust.coupled_proof import sufficient_amplitude

    p = plan.problem
    e0 = p.energy0(p.omega_lo)
    fig, ax = plt.subplots(figsize=(7, 4))
    for r in range(p.c):
        w = np.linspace(p.omega_lo[r], p.omega_hi[r], 600)
        e = sufficient_amplitude(p, plan.forces, r, w) ** 2 / e0
        line, = ax.semilogy(w / p.omega0[r], np.maximum(e, 1e-18), lw=1.2,
                            label=f"mode {r + 1}")
        ax.axhline(plan.budgets[r] ** 2 / e0, color=line.get_color(), ls="--", lw=0.8)
    ax.axhline(p.epsilon, color="k", lw=1, label="epsilon (sum over modes)")
    ax.set_xlabel("omega_r / omega_r0")
    ax.set_ylabel("mode's residual energy bound / E_0")
    ax.set_title("Each mode's residual energy bound over its interval (dashed: proven "
                 "budgets)", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, alpha=0.3)
    return fig


def write_coupled_figures(plan, out_dir) -> list[Path]:
    """Write both figures (module docstring) to ``out_dir``; returns the paths."""
    from imsc_opt.files import output_error
    from imsc_opt.report import figures as fg
    from imsc_opt.report.robust_figures import check_plot_dir

    out = check_plot_dir(out_dir, COUPLED_FIGURE_NAMES)
    try:
        out.mkdir(exist_ok=True)
        return [fg.save(forces_figure(plan), out / COUPLED_FIGURE_NAMES[0]),
                fg.save(residual_figure(plan), out / COUPLED_FIGURE_NAMES[1])]
    except OSError as exc:
        raise output_error("--plot", out, exc) from exc
