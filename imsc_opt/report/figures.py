"""Figures as PNG files (matplotlib, Agg backend), reused by ``imsc-opt report``.

Each function takes result objects, draws one figure in the report's layout and returns
the matplotlib Figure; :func:`save` writes it.  No library state is changed.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: the PNG ``Software`` text of every figure written here (marks a file as ours)
SOFTWARE = "imsc_opt"


def save(fig, path) -> Path:
    """Write a figure as PNG (``Software`` metadata :data:`SOFTWARE`) and close it.

    The folder must exist (callers validate output paths before any work,
    :mod:`imsc_opt.files`); it is not created here.
    """
    path = Path(path)
    try:
        fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": SOFTWARE})
    finally:
        plt.close(fig)
    return path


def written_by_us(path) -> bool:
    """Whether ``path`` is a PNG that :func:`save` wrote (its ``Software`` text chunk)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(1 << 16)
    except OSError:
        return False
    return head.startswith(b"\x89PNG") and b"tEXtSoftware\x00" + SOFTWARE.encode() in head


def node_response(t, uncontrolled: dict, controlled: dict, title: str = ""):
    """Fig. 6.5: displacement ``w`` at selected nodes, uncontrolled and controlled.

    ``uncontrolled`` and ``controlled`` map a node number to its displacement history.
    """
    nodes = list(controlled)
    fig, axes = plt.subplots(len(nodes), 2, figsize=(9, 1.9 * len(nodes)), sharex=True,
                             squeeze=False)
    for row, node in enumerate(nodes):
        for col, (data, label) in enumerate(((uncontrolled, "uncontrolled"),
                                             (controlled, "controlled"))):
            ax = axes[row, col]
            ax.plot(t, data[node], lw=1.0)
            ax.axhline(0, color="0.6", lw=0.5)
            ax.set_ylabel(f"node {node}\nw (in)")
            if row == 0:
                ax.set_title(label)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title or "Displacement at selected nodes (Fig. 6.5)")
    fig.tight_layout()
    return fig


def force_grid(t, forces, labels, ylabel: str, title: str, ncols: int = 3):
    """Figs. 6.6/6.7: one panel per modal or actuator force history."""
    forces = np.atleast_2d(forces)
    n = forces.shape[0]
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 2.0 * nrows), sharex=True,
                             squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= n:
            ax.set_visible(False)
            continue
        ax.plot(t, forces[k], lw=1.0)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.set_title(labels[k], fontsize=9)
        ax.set_ylabel(ylabel, fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def fuel_curve(t, curves: dict, title: str = "Total consumed fuel (Fig. 6.8)"):
    """Fig. 6.8/6.12: consumed fuel ``int sum |F_i| dt`` against time, one line per design."""
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    for label, fuel in curves.items():
        ax.plot(t, fuel, lw=1.3, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("fuel (lbf s)")
    ax.set_title(title)
    if len(curves) > 1:
        ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def comparison_figure(rep: dict):
    """Solve time and error against K, one line per solver, from the dict of
    :func:`imsc_opt.compare.compare_solvers`."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    for s in sorted({r["solver"] for r in rep["rows"] if r["status"] == "optimal"}):
        rr = sorted((r for r in rep["rows"] if r["solver"] == s and r["status"] == "optimal"),
                    key=lambda r: r["steps"])
        K = [r["steps"] for r in rr]
        a1.loglog(K, [r["time"] for r in rr], "o-", label=s)
        a2.loglog(K, [max(abs(r["error"]), 1e-16) for r in rr], "o-", label=s)
    a1.set(xlabel="steps K", ylabel="solve time (s, median)", title="time")
    a2.set(xlabel="steps K", ylabel="|fuel - J*| / J*", title="error vs certified optimum")
    for a in (a1, a2):
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    fig.suptitle(f"Solvers on the global minimum-fuel problem, case {rep['case']}")
    fig.tight_layout()
    return fig
