"""The report's ladder of the decomposition gap: a table and a bar
chart of ``J_global <= J_box <= J_imsc_allocated, J_imsc`` and the minimum times.

:func:`anatomy_items` returns the body items (paragraph, :class:`~imsc_opt.report.render.
Table`, :class:`~imsc_opt.report.render.Figure`) that the gap section appends; the data
come from :func:`imsc_opt.anatomy.ladder.gap_anatomy`.
"""

from __future__ import annotations

__all__ = ["ladder_figure", "ladder_table_rows", "anatomy_items", "gap_section_items"]


def ladder_table_rows(a) -> list[list]:
    """Rows ``[rung, value, proven lower, ratio to J_global]`` of the ladder."""
    def r(v):
        return None if v is None else v / a.J_global

    return [["J_global: coupled optimum", a.J_global, a.J_global_lower, 1.0],
            ["J_box: coupled, inside the modal box (5.23)", a.J_box, a.J_box_lower,
             r(a.J_box)],
            ["J_imsc_allocated: IMSC, allocated bounds", a.J_imsc_allocated, None,
             r(a.J_imsc_allocated)],
            ["J_imsc: IMSC as published (5.23)", a.J_imsc, None, r(a.J_imsc)]]


def ladder_figure(a):
    """Bar chart of the ladder (matplotlib figure)."""
    from imsc_opt.report.figures import plt

    rows = [row for row in ladder_table_rows(a) if row[1] is not None]
    fig, ax = plt.subplots(figsize=(6.0, 3.0))
    labels = [row[0].split(":")[0] for row in rows]
    vals = [row[1] for row in rows]
    bars = ax.barh(labels, vals, color=["0.35", "tab:blue", "tab:green", "tab:red"][:len(rows)])
    for b, v in zip(bars, vals):
        ax.text(b.get_width(), b.get_y() + b.get_height() / 2, f" {v:.4g}", va="center",
                fontsize=8)
    ax.invert_yaxis()
    ax.set(xlabel="actuator fuel (lbf s)",
           title=f"The gap's ladder, {a.case}, T = {a.horizon:g} s")
    ax.set_xlim(0, max(vals) * 1.18)
    fig.tight_layout()
    return fig


def anatomy_items(a) -> list:
    """The gap section's ladder: a paragraph, the table, the bar chart and the minimum
    times (``a``: :class:`~imsc_opt.anatomy.ladder.GapAnatomy`)."""
    from imsc_opt.report import plots
    from imsc_opt.report.document import Figure, Table

    items = []
    if a.loss_objective is not None:
        items.append(
            f"Anatomy (`imsc-opt gap --json`): of the ratio {a.ratio:.4g}, the objective "
            f"(each mode minimising its own fuel) costs loss_objective = J_imsc / J_box = "
            f"{a.loss_objective:.4g} and the modal box (5.23) loss_box = J_box / J_global "
            f"= {a.loss_box:.6g} (proven within [{a.loss_box_interval[0]:.6g}, "
            f"{a.loss_box_interval[1]:.6g}]).")
    else:
        items.append(f"Anatomy: J_box not available ({a.box_message}).")
    if a.allocation is not None:
        al = a.allocation
        shape = ("decreasing and convex" if al.convexity.convex and al.convexity.decreasing
                 else "NOT convex")
        items.append(
            f"Allocating the modal bounds in |C^-1| Nhat <= M (every |F_i| <= M_i "
            f"guaranteed) gives J_imsc_allocated = {a.J_imsc_allocated:.6g} against "
            f"{a.J_imsc:.6g} with (5.23) ({al.fuel_5_23_equal:.6g} with equal weights "
            f"a_r = 1/c); the modal fuels were measured "
            f"{shape} in their bounds; the optimum is global for the separable bound, local for "
            "the actuator fuel itself.")
    items.append(Table(["rung", "fuel (lbf s)", "proven lower (lbf s)", "/ J_global (-)"],
                       ladder_table_rows(a), caption="The ladder of the decomposition "
                       "gap.", align="<>>>"))
    items.append(Figure("gap-ladder", plots.png_bytes(ladder_figure(a)),
                        "The ladder: coupled optimum, with the modal box, IMSC with "
                        "allocated bounds, IMSC as published."))
    mt = a.minimum_time
    if mt is not None:
        items.append(Table(
            ["minimum time", "T (s)"],
            [["IMSC, bounds (5.23)", f"{mt.imsc:.9g}"],
             ["IMSC, allocated bounds", f"{mt.imsc_allocated:.9g}"],
             ["coupled problem (proven feasible)", f"{mt.global_:.9g}"],
             ["proven infeasible below (Farkas)",
              "-" if mt.global_lower is None else f"{mt.global_lower:.9g}"]],
            caption="The minimum-time gap.", align="<>"))
    return items


def gap_section_items(ctx) -> list:
    """:func:`anatomy_items` of the report's anatomy (:attr:`ReportContext.anatomy
    <imsc_opt.report.document.ReportContext.anatomy>`, computed once for the gap section
    and the summary)."""
    return anatomy_items(ctx.anatomy)
