"""Whether a matplotlib figure labels every numeric axis with its unit (shared by the
``--plot`` tests and the report's)."""

from __future__ import annotations

import re

UNIT = re.compile(r"\(([^)]+)\)")


def _numeric(axis) -> bool:
    """Whether an axis' tick labels are numbers (not categories such as rung names)."""
    labels = [t.get_text() for t in axis.get_ticklabels() if t.get_text()]
    return not labels or all(re.fullmatch(r"[-−+0-9.eE×^{}$\\ ]+", s) for s in labels)


def unlabelled_axes(fig) -> list[str]:
    """Visible axes whose x or y axis carries numbers without a ``(unit)`` label, on it
    or on an axes sharing it (the bottom row of a shared-x grid labels its column)."""
    bad = []
    for ax in fig.axes:
        if not ax.get_visible() or not ax.axison:
            continue
        for which in ("x", "y"):
            axis = ax.xaxis if which == "x" else ax.yaxis
            if not _numeric(axis):
                continue
            shared = (ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes())
            labels = [(s.get_xlabel() if which == "x" else s.get_ylabel())
                      for s in shared.get_siblings(ax)]
            if not any(UNIT.search(lab) for lab in labels):
                bad.append(f"{ax.get_title() or fig.texts}: {which} {labels}")
    return bad
