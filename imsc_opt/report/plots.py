"""Report figures beyond :mod:`imsc_opt.report.figures`: the lattice and its modes.

Each function draws one figure (matplotlib, Agg backend) and returns the Figure;
:func:`png_bytes` turns it into PNG bytes for the report.  Library state is not changed.

The lattice drawings need the lattice parameters (block size, cable length and attachment)
besides the DOF map, so they take a :class:`~imsc_opt.structure.lattice.LatticeParams`.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from imsc_opt.structure.elements import hermite  # noqa: E402
from imsc_opt.structure.lattice import top_row_nodes  # noqa: E402
from imsc_opt.structure.model import DOF_TX, DOF_TY, DOF_W, DofMap  # noqa: E402

#: resolution of report figures: modest, so the canonical report stays small
DPI = 100

ACTUATOR_TYPES = {1: ("force along z", "o"), 2: ("torque about x", "s"),
                  3: ("torque about y", "D")}


def png_bytes(fig, dpi: int = DPI) -> bytes:
    """Render a figure as PNG bytes and close it."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


# --- geometry of the lattice -------------------------------------------------------------

def _grid_indices(dm: DofMap) -> np.ndarray:
    return np.flatnonzero(np.all(np.isfinite(dm.grid), axis=1))


def lattice_members(dm: DofMap) -> list[tuple[int, int, str]]:
    """Beam members as ``(node index 1, node index 2, axis)``: grid neighbours along x or y."""
    g = _grid_indices(dm)
    ij = dm.grid[g]
    out = []
    for a, (i, j) in zip(g, ij):
        for di, dj, axis in ((1, 0, "x"), (0, 1, "y")):
            hit = np.flatnonzero(np.all(np.isclose(ij, [i + di, j + dj]), axis=1))
            if hit.size:
                out.append((int(a), int(g[hit[0]]), axis))
    return out


def _member_chain(dm: DofMap, n1: int, n2: int) -> list[int]:
    """Node indices along a member from ``n1`` to ``n2``, interior beam nodes included."""
    p1, p2 = dm.coords[n1], dm.coords[n2]
    d = p2 - p1
    L = float(np.hypot(*d))
    has_ty = set(dm.dof_node[dm.dof_type == DOF_TY].tolist())
    interior = []
    for n in range(len(dm.node_ids)):
        if n in (n1, n2) or n not in has_ty or np.all(np.isfinite(dm.grid[n])):
            continue
        r = dm.coords[n] - p1
        s = float(r @ d) / L
        if 0 < s < L and abs(d[0] * r[1] - d[1] * r[0]) / L < 1e-9 * (1 + L):
            interior.append((s, n))
    return [n1] + [n for _, n in sorted(interior)] + [n2]


def _dof_value(dm: DofMap, shape: np.ndarray, n: int, t: int) -> float:
    idx = np.flatnonzero((dm.dof_node == n) & (dm.dof_type == t))
    return float(shape[idx[0]]) if idx.size else 0.0


def member_curve(dm: DofMap, shape: np.ndarray, n1: int, n2: int, axis: str,
                 block: float, samples: int = 12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points ``(x, y, w)`` along a deflected member, for drawing.

    The rigid blocks (half-width ``block/2`` at each grid end) move rigidly with their
    node; between nodes ``w`` is the cubic Hermite interpolant (2.18a) of the end
    deflections and slopes (``dw/dx = -theta_y`` along x, ``dw/dy = theta_x`` along y).
    Shear deformation is not drawn.
    """
    slope_t, sign = (DOF_TY, -1.0) if axis == "x" else (DOF_TX, 1.0)
    chain = _member_chain(dm, n1, n2)
    u = dm.coords[n2] - dm.coords[n1]
    u = u / np.hypot(*u)
    xs, ys, ws = [], [], []
    for k in range(len(chain) - 1):
        a, b = chain[k], chain[k + 1]
        off_a = block / 2 if k == 0 else 0.0
        off_b = block / 2 if k == len(chain) - 2 else 0.0
        wa, wb = _dof_value(dm, shape, a, DOF_W), _dof_value(dm, shape, b, DOF_W)
        sa = sign * _dof_value(dm, shape, a, slope_t)
        sb = sign * _dof_value(dm, shape, b, slope_t)
        pa, pb = dm.coords[a] + off_a * u, dm.coords[b] - off_b * u
        if off_a:  # rigid half-block at the start
            xs += [dm.coords[a][0], pa[0]]
            ys += [dm.coords[a][1], pa[1]]
            ws += [wa, wa + sa * off_a]
        L = float(np.hypot(*(pb - pa)))
        xi = np.linspace(0.0, 1.0, samples)
        n, *_ = hermite(xi, L)
        w = n @ np.array([wa + sa * off_a, sa, wb - sb * off_b, sb])
        pts = pa + np.outer(xi * L, u)
        xs += pts[:, 0].tolist()
        ys += pts[:, 1].tolist()
        ws += w.tolist()
        if off_b:  # rigid half-block at the end
            xs += [pb[0], dm.coords[b][0]]
            ys += [pb[1], dm.coords[b][1]]
            ws += [wb - sb * off_b, wb]
    return np.array(xs), np.array(ys), np.array(ws)


def cable_lines(dm: DofMap, lattice) -> list[tuple[int, np.ndarray]]:
    """Each cable branch as ``(attach node index, node indices above it)`` (cable nodes)."""
    if lattice is None or lattice.configuration != "cable":
        return []
    attach = lattice.cable.attach_nodes or (top_row_nodes(lattice.n_a, lattice.n_b)[0],
                                            top_row_nodes(lattice.n_a, lattice.n_b)[-1])
    has_ty = set(dm.dof_node[dm.dof_type == DOF_TY].tolist())
    out = []
    for node in attach:
        a = int(np.flatnonzero(dm.node_ids == node)[0])
        x, y = dm.coords[a]
        above = [n for n in range(len(dm.node_ids))
                 if n not in has_ty and abs(dm.coords[n][0] - x) < 1e-9 and dm.coords[n][1] > y]
        out.append((a, np.array(sorted(above, key=lambda n: dm.coords[n][1]), dtype=int)))
    return out


def _cable_top(lattice) -> float:
    c = lattice.cable
    return lattice.block.size / 2 + c.length * c.members_per_branch


# --- figures -----------------------------------------------------------------------------

def structure_plan(dm: DofMap, lattice, actuators=(), impulse_node: int | None = None,
                   response_nodes=(), title: str = "The lattice, its cables and actuators",
                   ax=None):
    """Plan view of the lattice (Fig. 2.1 / 6.1 layout): blocks, members, cables, actuators.

    ``actuators`` are ``(node number, type k)`` pairs; ``impulse_node`` is marked with a
    star; ``response_nodes`` (Fig. 6.5) are underlined in the labels.  Drawn in ``ax``
    when given (a panel of a larger figure), else in a figure of its own.
    """
    a = lattice.block.size
    if ax is None:
        fig, ax = plt.subplots(figsize=(8.6, 5.4))
    else:
        fig = ax.figure
    for n1, n2, _axis in lattice_members(dm):
        (x1, y1), (x2, y2) = dm.coords[n1], dm.coords[n2]
        ax.plot([x1, x2], [y1, y2], color="0.35", lw=3, solid_capstyle="butt", zorder=1)
    top = None
    for att, above in cable_lines(dm, lattice):
        x, y = dm.coords[att]
        top = y + _cable_top(lattice)
        ax.plot([x, x], [y + a / 2, top], color="tab:brown", lw=1.2, zorder=1)
        for n in above:
            ax.plot(*dm.coords[n], marker="|", color="tab:brown", ms=6)
        ax.plot([x - 4, x + 4], [top, top], color="k", lw=1.5)
        for k in range(5):
            ax.plot([x - 4 + 2 * k, x - 3 + 2 * k], [top, top + 1.2], color="k", lw=0.8)
    if top is not None:
        ax.annotate("cable", xy=(dm.coords[cable_lines(dm, lattice)[0][0]][0],
                                 top - 0.45 * lattice.cable.length),
                    xytext=(6, 0), textcoords="offset points", color="tab:brown", fontsize=8)
        ax.annotate("", xy=(dm.coords[0][0] - 9, dm.coords[0][1] - 6),
                    xytext=(dm.coords[0][0] - 9, dm.coords[0][1] + 6),
                    arrowprops=dict(arrowstyle="->", color="0.4"))
        ax.text(dm.coords[0][0] - 10, dm.coords[0][1], "g", ha="right", va="center",
                color="0.4", fontsize=9)
    g = _grid_indices(dm)
    for n in g:
        x, y = dm.coords[n]
        ax.add_patch(Rectangle((x - a / 2, y - a / 2), a, a, facecolor="0.85",
                               edgecolor="0.2", lw=0.8, zorder=2))
        node = int(dm.node_ids[n])
        i, j = dm.grid[n]
        label = f"{node}"
        ax.text(x + a / 2 + 0.4, y + a / 2 + 0.4, label, fontsize=9, zorder=4,
                fontweight="bold" if node in response_nodes else "normal")
        ax.text(x + a / 2 + 0.4, y - a / 2 - 0.4, f"({i:g},{j:g})", fontsize=6.5,
                color="0.45", va="top", zorder=4)
    seen = set()
    for node, k in actuators:
        x, y = dm.coords[int(np.flatnonzero(dm.node_ids == node)[0])]
        name, marker = ACTUATOR_TYPES.get(k, (f"type {k}", "^"))
        ax.plot(x, y, marker=marker, ms=10, mfc="tab:red", mec="darkred", ls="none",
                zorder=5, label=f"actuator: {name}" if k not in seen else None)
        seen.add(k)
    if impulse_node is not None:
        x, y = dm.coords[int(np.flatnonzero(dm.node_ids == impulse_node)[0])]
        ax.plot(x, y, marker="*", ms=16, mfc="gold", mec="k", ls="none", zorder=6,
                label=f"impulse (node {impulse_node})")
    ax.plot([], [], color="0.35", lw=3, label="beam member")
    ax.add_patch(Rectangle((0, 0), 0, 0, facecolor="0.85", edgecolor="0.2",
                           label="rigid block"))
    ax.axvline(0, color="tab:blue", lw=0.7, ls="--", zorder=0)
    ax.text(0.3, dm.coords[g, 1].min() - a, "mirror line x = 0", color="tab:blue",
            fontsize=7.5, va="top")
    ax.set_aspect("equal")
    ax.set_xlabel("x (in)")
    ax.set_ylabel("y (in), up")
    ax.set_title(title, fontsize=11)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.margins(0.08)
    fig.tight_layout()
    return fig


def mode_shapes(dm: DofMap, lattice, frequencies, shapes, symmetry=(), published=None,
                n_modes: int = 12, ncols: int = 3, controlled: int | None = None):
    """The lowest mode shapes as deflected lattices, ``w`` out of the plane (Fig. 6.1).

    Each panel shows one mode scaled to a unit largest ``w`` over the beam nodes, with
    its frequency, its symmetry class (S/A about x = 0) and, when ``published`` is given,
    the Table 6.1 frequency of the same mode number.
    """
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the projection)

    n = min(n_modes, shapes.shape[1])
    nrows = int(np.ceil(n / ncols))
    fig = plt.figure(figsize=(4.0 * ncols, 3.1 * nrows))
    members = lattice_members(dm)
    cables = cable_lines(dm, lattice)
    a = lattice.block.size
    g = _grid_indices(dm)
    beam_w = np.flatnonzero(np.isin(dm.dof_node, g) & (dm.dof_type == DOF_W))
    xr = np.ptp(dm.coords[g, 0])
    yr = np.ptp(dm.coords[g, 1]) + (_cable_top(lattice) if cables else 0.0)
    for r in range(n):
        ax = fig.add_subplot(nrows, ncols, r + 1, projection="3d")
        u = shapes[:, r] / np.max(np.abs(shapes[beam_w, r]))
        for n1, n2, axis in members:
            x, y, _ = member_curve(dm, np.zeros_like(u), n1, n2, axis, a, samples=2)
            ax.plot(x, y, 0 * x, color="0.55", lw=0.6, ls=":")
            x, y, w = member_curve(dm, u, n1, n2, axis, a)
            ax.plot(x, y, w, color="tab:blue", lw=1.4)
        for att, above in cables:
            x0, y0 = dm.coords[att]
            wt = _dof_value(dm, u, att, DOF_W) + a / 2 * _dof_value(dm, u, att, DOF_TX)
            ys = [y0 + a / 2] + [dm.coords[k][1] for k in above] + [y0 + _cable_top(lattice)]
            ws = [wt] + [_dof_value(dm, u, k, DOF_W) for k in above] + [0.0]
            ax.plot([x0] * len(ys), ys, [0] * len(ys), color="0.55", lw=0.6, ls=":")
            ax.plot([x0] * len(ys), ys, ws, color="tab:brown", lw=1.0)
        wn = np.array([_dof_value(dm, u, k, DOF_W) for k in g])
        ax.scatter(dm.coords[g, 0], dm.coords[g, 1], wn, c=wn, cmap="coolwarm", vmin=-1,
                   vmax=1, s=14, depthshade=False, edgecolors="k", linewidths=0.3)
        ax.set_zlim(-1.05, 1.05)
        ax.set_box_aspect((xr, yr, 0.5 * xr), zoom=1.12)
        ax.view_init(elev=22, azim=-72)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_zticks([-1, 0, 1])
        ax.tick_params(labelsize=6, pad=0)
        ax.set_xlabel("x", fontsize=7, labelpad=-12)
        ax.set_ylabel("y", fontsize=7, labelpad=-12)
        for pane in (ax.xaxis.pane, ax.yaxis.pane, ax.zaxis.pane):
            pane.set_alpha(0.25)
        cls = symmetry[r] if r < len(symmetry) else "?"
        line = f"mode {r + 1} ({cls}): ω = {frequencies[r]:.3f} rad/s"
        if published is not None and r < len(published):
            line += f"\nTable 6.1: {published[r]:.3f}"
        if controlled is not None and r < controlled:
            line += "   [controlled]"
        ax.set_title(line, fontsize=8.5, pad=0)
    fig.suptitle("Lowest mode shapes: w (normalised to max |w| = 1) over the lattice, "
                 "S/A = symmetric/antisymmetric about x = 0", fontsize=10)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.93, wspace=0.02, hspace=0.18)
    return fig


def participation_bars(frequencies, participation, symmetry=(), controlled: int = 0,
                       published=None, title: str = "Mode participation factors (Fig. 6.3)"):
    """Share of the initial energy carried by each mode against its frequency (Fig. 6.3).

    Bars of the controlled modes are dark, residual modes light; every mode is labelled
    with its number and symmetry class, so modes that the initial condition does not excite
    (zero bars) remain visible.
    """
    w = np.asarray(frequencies, float)
    p = np.asarray(participation, float)
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    width = 0.012 * (w.max() - w.min() + 1.0)
    colors = ["tab:blue" if r < controlled else "lightsteelblue" for r in range(w.size)]
    ax.bar(w, p, width=width * 1.6, color=colors, edgecolor="k", lw=0.4)
    for r in range(w.size):
        cls = symmetry[r] if r < len(symmetry) else ""
        ax.text(w[r], p[r] + 0.006, f"{r + 1}\n{cls}", ha="center", va="bottom", fontsize=7)
    if published is not None:
        for f in published:
            ax.axvline(f, ymax=0.04, color="tab:red", lw=1.0)
    handles = [Patch(facecolor="tab:blue", edgecolor="k", lw=0.4,
                     label=f"controlled (modes 1-{controlled})"),
               Patch(facecolor="lightsteelblue", edgecolor="k", lw=0.4,
                     label="residual (spillover only)")]
    if published is not None:
        handles.append(Line2D([], [], color="tab:red", label="Table 6.1 frequencies"))
    ax.set_xlabel("natural frequency ω (rad/s)")
    ax.set_ylabel("share of initial energy (-)")
    ax.set_ylim(0, max(p.max() * 1.25, 0.05))
    ax.set_title(title, fontsize=11)
    ax.legend(handles=handles, fontsize=8, loc="upper left")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return fig


def frequency_comparison(model, published, symmetry=(), model_label: str = "FE model",
                         title: str = "FE model against Table 6.1"):
    """Computed and published natural frequencies by mode, with the relative residual."""
    model, published = np.asarray(model, float), np.asarray(published, float)
    n = min(model.size, published.size)
    r = np.arange(1, n + 1)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(9.5, 3.2))
    ax.plot(r, published[:n], "o-", color="tab:red", label="Table 6.1 (published)")
    ax.plot(r, model[:n], "s--", color="tab:blue", mfc="none", label=model_label)
    ax.set_xlabel("mode (number)")
    ax.set_ylabel("ω (rad/s)")
    ax.set_xticks(r)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    res = 100 * (model[:n] / published[:n] - 1)
    ax2.bar(r, res, color=["tab:blue" if v >= 0 else "tab:orange" for v in res])
    for k, v in zip(r, res):
        cls = symmetry[k - 1] if k - 1 < len(symmetry) else ""
        ax2.text(k, v + (1 if v >= 0 else -1), cls, ha="center",
                 va="bottom" if v >= 0 else "top", fontsize=7)
    ax2.axhline(0, color="k", lw=0.6)
    ax2.set_xticks(r)
    ax2.set_xlabel("mode (number)")
    ax2.set_ylabel("model / published - 1 (%)")
    ax2.set_ylim(min(res.min(), 0) - 6, max(res.max(), 0) + 6)
    ax2.grid(axis="y", alpha=0.3)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig
