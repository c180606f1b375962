"""Figures of a robust study (:class:`imsc_opt.robust.study.RobustStudy`) as PNG files.

Used by ``imsc-opt robust ... --plot DIR``:

* ``robust_insensitivity.png``: the residual against ``omega / omega0`` of the certified
  robust plan, the nominal plan, the shaped nominal plan (if asked) and the derivative
  (robust time-optimal) designs, on a log scale, with the tolerance and the design
  interval (the "insensitivity curve" of the input-shaping literature); the residual is
  the closed-form terminal state (:func:`imsc_opt.robust.modes.residual`), whose values
  inside the design interval are the ones the study proved;
* ``robust_front.png``: the certified fuel interval against ``delta`` (with ``--front``);
* ``robust_force.png``: the robust plan's input against time, beside the nominal plan's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError

__all__ = ["FIGURE_NAMES", "check_plot_dir", "write_robust_figures", "plan_steps"]

#: the files ``robust --plot DIR`` may write (the front only with ``--front``)
FIGURE_NAMES = ("robust_insensitivity.png", "robust_front.png", "robust_force.png")


def check_plot_dir(out_dir, names=FIGURE_NAMES) -> Path:
    """Validate ``--plot DIR`` before any work: a writable folder (created if missing, its
    parent must exist) where no file of a figure's name (``names``) exists unless imsc_opt
    wrote it."""
    from imsc_opt.files import check_output_dir
    from imsc_opt.report.figures import written_by_us

    out = check_output_dir(out_dir, "--plot")
    theirs = [n for n in names if (out / n).exists() and not written_by_us(out / n)]
    if theirs:
        raise InputError("--plot", "a folder without files of the figures' names that "
                                   "imsc-opt did not write", f"{out}: {', '.join(theirs)}")
    return out


def plan_steps(plan) -> tuple[np.ndarray, np.ndarray]:
    """``(t, u)`` of a plan for a step plot: ``u[k]`` holds on ``[t[k], t[k+1]]``, zero
    before the first and after the last jump (``u = -sum_{t_j <= t} c_j``)."""
    t = np.concatenate([[0.0], np.asarray(plan.times, dtype=float)])
    u = np.concatenate([[0.0], -np.cumsum(plan.jumps)])
    return t, u


def _labels(study) -> tuple[str, str]:
    if study.problem.move is not None:
        return ("residual amplitude A / move (dimensionless)", "force u on mass 1 (|u| <= 1)")
    return ("residual energy / initial energy (dimensionless)",
            f"modal force N_{study.mode} (case force units, |N| <= Nhat)")


def insensitivity_figure(study):
    """The residual of every design against ``omega / omega0`` (module docstring)."""
    import matplotlib.pyplot as plt

    from imsc_opt.robust.modes import residual

    p = study.problem
    half = max(3 * p.delta, 0.2)
    r = np.linspace(max(1 - half, 0.05), 1 + half, 2001)
    w = r * p.omega0
    ylabel, _ = _labels(study)
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    curves = [("certified robust", study.robust.plan, dict(color="C3", lw=2.2))]
    styles = {"nominal": dict(color="k", ls="--"), "shaped": dict(color="C0"),
              "derivative": dict(color="C2", ls="-.")}
    derivative_colors = iter(("C2", "C4", "C8"))
    for b in study.baselines:
        style = dict(styles[b.kind])
        if b.kind == "derivative":
            style["color"] = next(derivative_colors)
        curves.append((b.name, b.plan, style))
    floor = p.epsilon * 1e-4
    for name, plan, style in curves:
        ax.semilogy(r, np.maximum(residual(p, plan, w), floor), label=name, **style)
    ax.axhline(p.epsilon, color="0.4", lw=0.8)
    ax.axvspan(p.omega_lo / p.omega0, p.omega_hi / p.omega0, color="C3", alpha=0.08,
               label="design interval (proven)")
    ax.set_xlabel(f"omega / omega0 (omega0 = {p.omega0:.4g} rad/s)")
    ax.set_ylabel(ylabel)
    ax.set_title(f"Insensitivity curves, tolerance {p.epsilon:g}")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, which="both", alpha=0.3)
    return fig


def front_figure(study):
    """The certified fuel interval against ``delta`` (robust points only)."""
    import matplotlib.pyplot as plt

    pts = [pt for pt in study.front.points if pt.status == "robust"]
    d = np.array([100 * pt.delta for pt in pts])
    lo = np.array([pt.fuel_lower for pt in pts])
    hi = np.array([pt.fuel_upper for pt in pts])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(d, hi, "o-", color="C3", label="robust plan's fuel (upper bound)")
    ax.plot(d, lo, "v", color="k", ms=4, label="certified lower bound")
    for pt in study.front.points:
        if pt.status != "robust":
            ax.axvline(100 * pt.delta, color="0.6", ls=":", lw=1)
    ax.set_xlabel("delta: frequency error (% of omega0)")
    ax.set_ylabel("fuel, integral of |u| dt (force units x s)")
    ax.set_title(f"Fuel-robustness front, tolerance {study.problem.epsilon:g}")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return fig


def force_figure(study):
    """The robust plan's input against time, with the nominal plan's."""
    import matplotlib.pyplot as plt

    _, ylabel = _labels(study)
    T = study.problem.T
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for name, plan, style in (("certified robust", study.robust.plan, dict(color="C3")),
                              ("nominal", study.nominal.plan, dict(color="k", ls="--"))):
        t, u = plan_steps(plan)
        ax.step(np.append(t, T), np.append(u, 0.0), where="post", label=name, **style)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(ylabel)
    ax.set_xlim(0, T)
    ax.set_title("Robust plan's input")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    return fig


def write_robust_figures(study, out_dir) -> list[Path]:
    """Write the study's figures (module docstring) to ``out_dir``; returns the paths."""
    from imsc_opt.files import output_error
    from imsc_opt.report import figures as fg

    out = check_plot_dir(out_dir)
    try:
        out.mkdir(exist_ok=True)
        paths = [fg.save(insensitivity_figure(study), out / FIGURE_NAMES[0])]
        if study.front is not None:
            paths.append(fg.save(front_figure(study), out / FIGURE_NAMES[1]))
        paths.append(fg.save(force_figure(study), out / FIGURE_NAMES[2]))
    except OSError as exc:
        raise output_error("--plot", out, exc) from exc
    return paths
