"""Plain-text tables, compact numbers and JSON-ready values.

Shared by the report (:mod:`imsc_opt.report`) and the command line (:mod:`imsc_opt.cli`),
below both.
"""

from __future__ import annotations

import math
from dataclasses import asdict, is_dataclass

import numpy as np


def to_jsonable(obj):
    """Convert numpy values, dataclasses and tuples into JSON-ready Python objects.

    Non-finite floats become ``null`` so that the output is strict JSON.
    """
    if is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(asdict(obj))
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def format_table(headers: list[str], rows: list[list], align: str | None = None) -> str:
    """A plain-text table; ``align`` has one of ``<`` or ``>`` per column."""
    cells = [[str(c) for c in r] for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(headers)]
    align = align or "<" * len(headers)

    def line(items):
        return "  ".join(f"{it:{a}{w}}" for it, a, w in zip(items, align, widths)).rstrip()

    out = [line(headers), line(["-" * w for w in widths])]
    out += [line(r) for r in cells]
    return "\n".join(out)


def fmt(x, digits: int = 6) -> str:
    """Compact number formatting for tables."""
    if x is None:
        return "-"
    if isinstance(x, (float, np.floating)):
        if not math.isfinite(x):
            return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
        if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e6):
            return f"{x:.{max(digits - 3, 1)}e}"
        return f"{x:.{digits}g}"
    return str(x)
