"""Independent reader of the printed tables of a Nastran ``.f06`` (the test reference).

The ``.f06`` is the printed output of the same SOL 103 model as the ``.op2``; its numbers
have seven significant digits (``%.6E``).  This parser shares nothing with
:mod:`imsc_opt.nastran` (which reads the binary ``.op2`` through pyyeti).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data" / "nastran"
F06 = DATA / "beam_modes.f06"
OP2 = DATA / "beam_modes_m1.op2"


def eigenvalue_table(path=F06) -> dict:
    """The ``R E A L   E I G E N V A L U E S`` table: columns as float arrays and the
    printed strings (key ``text``)."""
    lines = Path(path).read_text().splitlines()
    start = next(i for i, s in enumerate(lines) if "R E A L   E I G E N V A L U E S" in s)
    rows = []
    for s in lines[start + 3:]:
        parts = s.split()
        if len(parts) != 7 or not parts[0].isdigit():
            break
        rows.append(parts)
    cols = ("mode", "order", "eigenvalue", "radians", "cycles", "genmass", "genstiff")
    out = {c: np.array([float(r[k]) for r in rows]) for k, c in enumerate(cols)}
    out["text"] = {c: [r[k] for r in rows] for k, c in enumerate(cols)}
    return out


def eigenvectors(path=F06) -> tuple[np.ndarray, np.ndarray]:
    """The ``R E A L   E I G E N V E C T O R`` tables: ``(index, vectors)`` with ``index``
    rows ``(grid, component)`` and ``vectors`` of shape (n_dof, n_modes), as printed."""
    lines = Path(path).read_text().splitlines()
    modes: dict[int, dict] = {}
    mode = None
    for s in lines:
        m = re.search(r"R E A L   E I G E N V E C T O R   N O \.\s+(\d+)", s)
        if m:
            mode = int(m.group(1))
            modes.setdefault(mode, {})
            continue
        parts = s.split()
        if mode is not None and len(parts) == 8 and parts[1] == "G" and parts[0].isdigit():
            modes[mode][int(parts[0])] = [float(v) for v in parts[2:]]
        elif mode is not None and parts and parts[0].startswith("1"):
            mode = None if "PAGE" in s else mode
    grids = sorted(modes[1])
    index = np.array([(g, c) for g in grids for c in range(1, 7)])
    vecs = np.column_stack([np.concatenate([modes[r][g] for g in grids])
                            for r in sorted(modes)])
    return index, vecs


def printed_tolerance(value) -> np.ndarray:
    """Half a unit in the last printed digit of ``%.6E`` numbers: ``0.5e-6 * 10**e``."""
    value = np.abs(np.asarray(value, dtype=float))
    exp = np.floor(np.log10(np.where(value > 0, value, 1.0)))
    return 0.5e-6 * 10.0**exp
