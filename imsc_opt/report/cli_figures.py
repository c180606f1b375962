"""The figures of ``--plot DIR`` on ``gap``, ``minfuel`` and ``place`` (PNG, matplotlib Agg).

* ``gap``: where the fuel goes (IMSC's and the global optimum's actuator forces side by
  side, and each actuator's fuel), and the gap's ladder
  (:func:`imsc_opt.report.gap_anatomy.ladder_figure`);
* ``minfuel``: the bang-off-bang plan ``N(t)`` and the state-plane trajectory
  ``(xi, xi')`` of a mode, or of every controlled mode of a case (Ch. V, Figs. 5.2-5.8);
* ``place``: the best actuator sets drawn on the lattice
  (:func:`imsc_opt.report.plots.structure_plan`).

``DIR`` is checked before any work (:func:`check_figure_dir`: a writable folder, created
if missing, holding no file of a figure's name that imsc_opt did not write); each
function returns the paths written.  Every axis is labelled with its unit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.files import check_output_dir, output_error

#: the files each command's --plot writes
GAP_FIGURES = ("gap_forces.png", "gap_fuel_by_actuator.png", "gap_ladder.png")
MINFUEL_FIGURES = ("minfuel_plan.png", "minfuel_state_plane.png")
PLACE_FIGURES = ("place_best_sets.png",)

#: sets drawn by ``place --plot`` (the best ones of the ranking)
PLACE_SHOWN = 3


def check_figure_dir(out_dir, names, flag: str = "--plot") -> Path:
    """Validate ``DIR`` before any work: a writable folder (created if missing, its
    parent must exist) where no file of the names ``names`` exists unless imsc_opt wrote
    it (never overwrite a user's file); :class:`InputError` naming ``flag`` otherwise."""
    from imsc_opt.report.figures import written_by_us

    out = check_output_dir(out_dir, flag)
    theirs = [n for n in names if (out / n).exists() and not written_by_us(out / n)]
    if theirs:
        raise InputError(flag, "a folder without files of the figures' names that "
                               "imsc-opt did not write", f"{out}: {', '.join(theirs)}")
    return out


def write_figures(out_dir, figures: dict, flag: str = "--plot") -> list[Path]:
    """Save ``{file name: matplotlib figure}`` in ``out_dir`` (created if missing); an
    OSError while writing is one :class:`InputError` naming ``flag``."""
    from imsc_opt.report.figures import plt, save

    out = check_figure_dir(out_dir, list(figures), flag)
    try:
        out.mkdir(exist_ok=True)
        return [save(fig, out / name) for name, fig in figures.items()]
    except OSError as exc:
        for fig in figures.values():
            plt.close(fig)
        raise output_error(flag, out, exc) from exc


# ----------------------------------------------------------------------- gap

def arcs_fuel(arcs) -> float:
    """``sum |level| (end - start)`` of one actuator's arcs ``(start, end, level)``."""
    return float(sum(abs(u) * (b - a) for a, b, u in arcs))


def _arcs_steps(arcs, T: float):
    """Step-plot abscissae and values of piecewise-constant arcs on ``[0, T]`` (zero
    between and after them)."""
    t, v = [0.0], [0.0]
    for a, b, u in sorted(arcs):
        t += [a, a, b, b]
        v += [v[-1], u, u, 0.0]
    t.append(T)
    v.append(0.0)
    return np.array(t), np.array(v)


def gap_figures(out_dir, rep: dict, synthesis, global_arcs, anatomy=None) -> list[Path]:
    """``gap --plot DIR``: where the fuel goes and the ladder.

    Parameters
    ----------
    rep : dict
        ``imsc-opt gap``'s report (:func:`imsc_opt.cli.gap_cmd.gap_report`).
    synthesis : imsc_opt.minfuel.synthesis.Synthesis
        IMSC's actuator forces ``F = C^-1 N`` (2.75), piecewise constant.
    global_arcs : list
        Per actuator, the certified global optimum's arcs ``(start, end, level)``.
    anatomy : GapAnatomy, optional
        The ladder's rungs; without it (``--no-anatomy``) the ladder has J_global and
        J_imsc only.
    """
    from imsc_opt.report.figures import plt

    T = float(rep["horizon"])
    F = np.asarray(synthesis.actuator_force)
    c = F.shape[0]
    edges = np.asarray(synthesis.times, dtype=float)
    fuel_imsc = np.asarray(synthesis.actuator_fuel, dtype=float)
    fuel_glob = np.array([arcs_fuel(a) for a in global_arcs])
    fig, axes = plt.subplots(c, 2, figsize=(9.5, 1.35 * c + 1.0), sharex=True, sharey="row",
                             squeeze=False)
    for i in range(c):
        a, b = axes[i]
        if F.shape[1]:
            a.stairs(F[i], edges, lw=1.0, color="tab:red", baseline=None)
        a.plot([edges[-1] if edges.size else 0.0, T], [0.0, 0.0], lw=1.0, color="tab:red")
        gt, gv = _arcs_steps(global_arcs[i], T)
        b.plot(gt, gv, lw=1.0, color="tab:blue")
        a.set_ylabel(f"F{i + 1} (lbf)", fontsize=8)
        for ax, f in ((a, fuel_imsc[i]), (b, fuel_glob[i])):
            ax.axhline(0, color="0.6", lw=0.5)
            ax.text(0.99, 0.9, f"{f:.4g} lbf s", transform=ax.transAxes, ha="right",
                    va="top", fontsize=7)
    axes[0, 0].set_title(f"IMSC, F = C^-1 N (J_imsc = {rep['J_imsc']:.4g} lbf s)",
                         fontsize=9)
    axes[0, 1].set_title(f"global optimum (J_global = {rep['J_global']:.5g} lbf s)",
                         fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(f"Where the fuel goes: actuator forces, {rep['case']}, T = {T:g} s")
    fig.tight_layout()
    figs = {GAP_FIGURES[0]: fig, GAP_FIGURES[1]: fuel_by_actuator_figure(rep, fuel_imsc,
                                                                          fuel_glob)}
    if anatomy is not None:
        from imsc_opt.report.gap_anatomy import ladder_figure

        figs[GAP_FIGURES[2]] = ladder_figure(anatomy)
    else:
        figs[GAP_FIGURES[2]] = _two_rung_ladder(rep)
    return write_figures(out_dir, figs)


def fuel_by_actuator_figure(rep: dict, fuel_imsc, fuel_global):
    """Each actuator's fuel ``int |F_i| dt``, IMSC beside the global optimum (bars)."""
    from imsc_opt.report.figures import plt

    c = len(fuel_imsc)
    x = np.arange(1, c + 1)
    fig, ax = plt.subplots(figsize=(6.0, 3.2))
    ax.bar(x - 0.2, fuel_imsc, 0.4, color="tab:red",
           label=f"IMSC (total {rep['J_imsc']:.4g})")
    ax.bar(x + 0.2, fuel_global, 0.4, color="tab:blue",
           label=f"global optimum (total {rep['J_global']:.5g})")
    ax.set_xticks(x)
    ax.set(xlabel="actuator i (number)", ylabel="fuel int |F_i| dt (lbf s)",
           title=f"Where the fuel goes: IMSC spends {rep['J_imsc'] / rep['J_global']:.3g}x "
                 f"the optimum ({rep['case']})")
    ax.set_ylim(0, 1.3 * max(max(fuel_imsc), max(fuel_global), 1e-300))
    ax.legend(fontsize=8, loc="upper left", ncols=2)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return fig


def _two_rung_ladder(rep: dict):
    from imsc_opt.report.figures import plt

    fig, ax = plt.subplots(figsize=(6.0, 2.0))
    vals = [rep["J_global"], rep["J_imsc"]]
    bars = ax.barh(["J_global", "J_imsc"], vals, color=["0.35", "tab:red"])
    for b, v in zip(bars, vals):
        ax.text(b.get_width(), b.get_y() + b.get_height() / 2, f" {v:.4g}", va="center",
                fontsize=8)
    ax.invert_yaxis()
    ax.set(xlabel="actuator fuel (lbf s)",
           title=f"The gap, {rep['case']}, T = {rep['horizon']:g} s (no anatomy)")
    ax.set_xlim(0, max(vals) * 1.18)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------- minfuel

def _plan_time(plans, horizon: float | None) -> np.ndarray:
    ends = [float(p.ends[-1]) for p in plans if p.exists and p.ends.size]
    T = max([horizon or 0.0, *ends, 1e-9])
    n = int(min(20000, max(2000, 40 * sum(p.levels.size for p in plans if p.exists))))
    return np.linspace(0.0, T, n)


def minfuel_figures(out_dir, plans, labels, horizon=None,
                    force_unit: str = "units of --bound",
                    state_unit: str = "units of --x0") -> list[Path]:
    """``minfuel --plot DIR``: each plan's control ``N(t)`` (bang-off-bang) and its exact
    state-plane trajectory ``(xi, xi')`` (:meth:`~imsc_opt.minfuel.plan.Plan.state`).

    ``plans`` are :class:`~imsc_opt.minfuel.plan.Plan` objects (one mode, or every
    controlled mode of a case), ``labels`` their titles; ``force_unit`` and
    ``state_unit`` name the units on the axes.
    """
    from imsc_opt.report.figures import plt

    t = _plan_time(plans, horizon)
    n = len(plans)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    f1, a1 = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.2 * rows + 0.6), sharex=True,
                          squeeze=False)
    f2, a2 = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.0 * rows + 0.6),
                          squeeze=False)
    for k in range(rows * cols):
        ax, bx = a1.flat[k], a2.flat[k]
        if k >= n:
            ax.set_visible(False)
            bx.set_visible(False)
            continue
        p = plans[k]
        ax.step(t, p.control(t), where="post", lw=1.0)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.set_title(labels[k], fontsize=9)
        ax.set_ylabel(f"N ({force_unit})", fontsize=8)
        x = p.state(t)
        bx.plot(x[:, 0], x[:, 1], lw=1.0)
        bx.plot(*p.x0, "o", color="tab:green", ms=5, label="start")
        bx.plot(0, 0, "s", color="k", ms=4, label="rest")
        bx.set_title(labels[k], fontsize=9)
        bx.set_xlabel(f"xi ({state_unit})", fontsize=8)
        bx.set_ylabel(f"xi' ({state_unit} / s)", fontsize=8)
        bx.grid(alpha=0.3)
    for ax in a1[-1]:
        ax.set_xlabel("time (s)")
    a2.flat[0].legend(fontsize=7)
    f1.suptitle("Minimum-fuel plan: bang-off-bang control N(t)")
    f1.tight_layout()
    f2.suptitle("State-plane trajectory to rest (exact propagation)")
    f2.tight_layout()
    return write_figures(out_dir, dict(zip(MINFUEL_FIGURES, (f1, f2))))


# ----------------------------------------------------------------------- place

def place_figures(out_dir, case, sets, title: str) -> list[Path]:
    """``place --plot DIR``: the best actuator sets on the lattice drawing, one panel
    each (``sets``: ``(actuators text, caption)`` pairs, best first)."""
    from imsc_opt.actuators import parse_actuators
    from imsc_opt.report import plots
    from imsc_opt.report.figures import plt

    if case.lattice is None:
        raise InputError("--plot", "a lattice case (the drawing needs its grid)", case.name)
    dm = case.structure().dof_map
    fig, axes = plt.subplots(len(sets), 1, figsize=(8.6, 5.0 * len(sets)), squeeze=False)
    for ax, (acts, caption) in zip(axes[:, 0], sets):
        nodes = [(dm.grid_node(i, j), k) for i, j, k in parse_actuators(acts)]
        plots.structure_plan(dm, case.lattice, nodes, case.impulse_node, title=caption,
                             ax=ax)
    fig.suptitle(title)
    fig.tight_layout()
    return write_figures(out_dir, {PLACE_FIGURES[0]: fig})
