"""Plain-text tables, compact numbers, JSON-ready values and the output schema.

Shared by the report (:mod:`imsc_opt.report`), the sweep and atlas tables and the command
line (:mod:`imsc_opt.cli`), below all of them.

Every JSON document a command prints, and every Parquet table it writes, names its
schema and its units: JSON at the top level, ``"schema": "imsc_opt/<kind>/<version>"``
and ``"units": {key: unit}``; Parquet in the file's key-value metadata,
``imsc_opt.schema`` and ``imsc_opt.units`` (a JSON object, column -> unit).  Units are
the report's (inch, pound-force, second); ``"-"`` marks a pure number, ``"count"`` a
whole count, ``"modal force"`` a force on a mass-normalised mode (``N = U^T F``, 2.75).
The version changes when a key is removed or changes meaning; readers accept every
version up to :data:`SCHEMA_VERSION` (:func:`check_schema`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, is_dataclass

import numpy as np

#: version of the JSON and Parquet outputs' layout (``imsc_opt/<kind>/<version>``)
SCHEMA_VERSION = 1

#: units of the sweep and atlas table columns (:mod:`imsc_opt.sweep`, :mod:`imsc_opt.atlas`)
#: by column name; a column not listed carries no unit (labels, flags, messages)
COLUMN_UNITS = {
    "index": "count", "seconds": "s", "rho": "-", "structural_damping": "-",
    "horizon": "s", "impulse_node": "count", "fuel": "lbf s (actuators) or bound s (a mode)",
    "fuel_undamped": "lbf s", "peak_actuator_force": "lbf", "zeta_min": "-", "zeta_max": "-",
    "n_actuators": "count", "rank": "count", "relative_sigma_min": "-",
    "condition_number_1": "-", "condition_number_2": "-", "x1": "modal displacement",
    "x2": "modal velocity", "bound": "bound (modal force, or lbf for a case)",
    "omega": "rad/s", "infimum_fuel": "bound s", "final_time": "s", "minimum_time": "s",
    "terminal_error": "modal state", "strokes": "count", "terminal_error_relative": "-",
    "fuel_lower_bound": "bound s", "J_imsc": "lbf s", "J_global": "lbf s",
    "J_global_lower": "lbf s", "J_box": "lbf s", "J_box_lower": "lbf s", "ratio": "-",
    "kappa1": "-", "loss_objective": "-", "loss_box": "-", "J_imsc_allocated": "lbf s",
    "J_imsc_basis_min": "lbf s", "J_imsc_basis_max": "lbf s", "impulse_dof": "count",
    "controlled": "count", "anatomy": "-", "T": "s", "T_min_imsc": "s",
    "max_force_ratio": "-", "T_min_imsc_allocated": "s", "T_min_global": "s",
    "T_min_global_lower": "s", "bounds_allocated": "modal force",
}


def schema_name(kind: str) -> str:
    """``imsc_opt/<kind>/<version>``: the schema of one kind of output."""
    return f"imsc_opt/{kind}/{SCHEMA_VERSION}"


def with_schema(doc: dict, kind: str, units: dict) -> dict:
    """``doc`` with its ``schema`` and ``units`` first (the JSON outputs' header); the
    units of keys ``doc`` does not have are left out (``units`` may name nested keys,
    ``rows[].fuel`` or ``global.seconds``, by the top-level key they are under)."""
    def top(key: str) -> str:
        return key.split(".")[0].split("[")[0]

    return {"schema": schema_name(kind),
            "units": {k: u for k, u in units.items() if top(k) in doc}, **doc}


def check_schema(doc, kind: str, name: str = "file") -> dict:
    """The document of an output read back, without its header; accepts a document with
    no header (written before outputs had one) and refuses another kind or a newer
    version (:class:`~imsc_opt.errors.InputError` naming ``name``)."""
    from imsc_opt.errors import InputError

    if not isinstance(doc, dict) or "schema" not in doc:
        return doc
    parts = str(doc["schema"]).split("/")
    ok = len(parts) == 3 and parts[0] == "imsc_opt" and parts[1] == kind
    if not ok or not parts[2].isdigit() or int(parts[2]) > SCHEMA_VERSION:
        raise InputError(name, f"an imsc_opt/{kind} output of schema version at most "
                               f"{SCHEMA_VERSION}", doc["schema"])
    return {k: v for k, v in doc.items() if k not in ("schema", "units")}


def gap_verdict(ratio, J_imsc, J_global, certified: bool, width) -> str:
    """The one-line answer about the decomposition gap (``imsc-opt gap``'s first line and
    the report's summary): how many times the certified minimum fuel IMSC spends, with the
    two fuels (lbf s) and the certificate's relative width."""
    cert = f"interval {width:.1e}" if certified else f"NOT certified, interval {fmt(width, 2)}"
    best = "certified minimum fuel" if certified else "best fuel found"
    return (f"IMSC spends {ratio:.3g}x the {best} (J_imsc {J_imsc:.4g} vs J_global "
            f"{J_global:.5g} lbf s, {cert})")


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
