"""Figs. 6.5-6.8 of a case's modal LQR design (report Ch. VI) as PNG files.

Used by ``imsc-opt lqr CASE --plot DIR`` and by the report's LQR section.
"""

from __future__ import annotations

from pathlib import Path

#: the files ``lqr --plot DIR`` writes
FIGURE_NAMES = ("fig6_5_node_response.png", "fig6_6_modal_forces.png",
                "fig6_7_actuator_forces.png", "fig6_8_fuel.png")


def check_plot_dir(out_dir) -> Path:
    """Validate ``--plot DIR`` before any work: a writable folder (created if missing,
    its parent must exist) where no file of a figure's name exists unless imsc_opt wrote
    it (never overwrite a user's file; :func:`imsc_opt.report.cli_figures.check_figure_dir`)."""
    from imsc_opt.report.cli_figures import check_figure_dir

    return check_figure_dir(out_dir, FIGURE_NAMES)


def lqr_figures(res, out_dir) -> list[Path]:
    """Figs. 6.5-6.8 of a case's LQR design as PNG files in ``out_dir``."""
    from imsc_opt.files import output_error

    out = check_plot_dir(out_dir)
    try:
        out.mkdir(exist_ok=True)
        return _lqr_figures(res, out)
    except OSError as exc:
        raise output_error("--plot", out, exc) from exc


def _lqr_figures(res, out: Path) -> list[Path]:
    from imsc_opt.report import figures as fg

    s = res.setup
    dm = s.structure.dof_map
    nodes = s.case.response_nodes
    dofs = [dm.dof_index(n, 1) for n in nodes]
    U = s.modal.shapes
    unc = dict(zip(nodes, res.uncontrolled.displacement(U, dofs)))
    ctl = dict(zip(nodes, res.controlled.displacement(U, dofs)))
    t = res.controlled.t
    act_nodes = [dm.grid_node(i, j) for i, j, _ in s.case.actuators]
    n5, n6, n7, n8 = (out / n for n in FIGURE_NAMES)
    return [
        fg.save(fg.node_response(t, unc, ctl), n5),
        fg.save(fg.force_grid(t, res.controlled.modal_force,
                              [f"mode {r + 1}" for r in range(s.c)], "N (lbf)",
                              "Modal control forces (Fig. 6.6)"), n6),
        fg.save(fg.force_grid(t, res.controlled.actuator_force,
                              [f"node {n}" for n in act_nodes], "F (lbf)",
                              "Actuator forces (Fig. 6.7)"), n7),
        fg.save(fg.fuel_curve(t, {"LQR": res.controlled.fuel}), n8),
    ]
