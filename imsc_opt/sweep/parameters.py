"""Parameter values of a sweep from text and files: ``--param name=v1,v2`` lists and
``a:b:n`` ranges coerced to a parameter's kind, and point lists from CSV or JSON.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.sweep.registry import FREE_WORDS, Param, Task, get_task

#: suffixes of case and model files (resolved to absolute paths for the workers)
CASE_FILE_SUFFIXES = (".toml", ".npz", ".mat", ".mtx")


def _coerce(param: Param, value, label: str):
    """A parameter value in its canonical form (float, int or str), or InputError."""
    kind = param.kind
    if kind in ("float", "int"):
        if isinstance(value, str):
            text = value.strip()
            if param.allow_free and text.lower() in FREE_WORDS:
                return math.inf
            try:
                value = float(text)
            except ValueError as exc:
                raise InputError(label, _number_words(param), value) from exc
        if value is None and param.allow_free:
            return math.inf
        if isinstance(value, (bool, np.bool_)) or not isinstance(
                value, (int, float, np.integer, np.floating)):
            raise InputError(label, _number_words(param), value)
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not (param.allow_free and v > 0)):
            raise InputError(label, _number_words(param), value)
        if kind == "int":
            if v != round(v):
                raise InputError(label, "integers", value)
            return int(round(v))
        return v
    if kind == "case":
        from imsc_opt.cases import load_case

        if not isinstance(value, str):
            raise InputError(label, "a packaged case name, a case file or a model file",
                             value)
        try:
            load_case(value)
        except InputError as exc:
            raise InputError(label, exc.expected, value) from exc
        path = Path(value)
        return str(path.resolve()) if path.suffix.lower() in CASE_FILE_SUFFIXES else value
    if kind == "actuators":
        from imsc_opt.actuators import format_actuators, parse_actuators

        text = value if isinstance(value, str) else format_actuators(value)
        return format_actuators(parse_actuators(text, label))
    if kind == "str":
        if not isinstance(value, str) or not value.strip():
            raise InputError(label, "a non-empty text value", value)
        return value.strip()
    raise InputError("kind", "float, int, case, actuators or str", kind)  # pragma: no cover


def _number_words(param: Param) -> str:
    what = "integers" if param.kind == "int" else "finite numbers"
    return what + (" (or 'free' for free final time)" if param.allow_free else "")


def parse_values(task: Task | str, name: str, text: str, label: str | None = None) -> list:
    """Parse the value list of one parameter as the CLI writes it.

    Numbers: ``v1,v2,v3``; each item may also be a range ``a:b:n``, ``n`` values from
    ``a`` to ``b`` inclusive (``numpy.linspace``).  Cases: ``ch6,free``.  Actuator sets
    contain commas and semicolons themselves, so several sets are separated by ``|``:
    ``"-2,-1,1;...;2,1,1|-2,0,1;...;2,0,1"``.

    Parameters
    ----------
    task : Task or str
    name : str
        Parameter name.
    text : str
        The values.
    label : str, optional
        Name of the input in error messages (default ``"parameter NAME"``).
    """
    task = task if isinstance(task, Task) else get_task(task)
    label = label or f"parameter {name}"
    param = task.param(name, label)
    if not isinstance(text, str) or not text.strip():
        raise InputError(label, "one or more values", text)
    if param.kind == "actuators":
        items = [s.strip() for s in text.split("|")]
        if not all(items):
            raise InputError(label, "actuator sets separated by '|'", text)
        return [_coerce(param, s, label) for s in items]
    items = [s.strip() for s in text.split(",")]
    if not all(items):
        raise InputError(label, "comma-separated values without empty items", text)
    if param.kind == "case":
        return [_coerce(param, s, label) for s in items]
    out = []
    for item in items:
        if ":" in item:
            out.extend(_coerce(param, v, label) for v in _linspace(item, label))
        else:
            out.append(_coerce(param, item, label))
    return out


def _linspace(item: str, label: str) -> list[float]:
    parts = item.split(":")
    expected = "a range a:b:n (n >= 1 values from a to b inclusive)"
    if len(parts) != 3:
        raise InputError(label, expected, item)
    try:
        a, b = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError as exc:
        raise InputError(label, expected, item) from exc
    if n < 1 or not (math.isfinite(a) and math.isfinite(b)):
        raise InputError(label, expected, item)
    from imsc_opt.budget import check_count

    check_count(label, n, "sweep points", f"range {item}")
    return [float(v) for v in np.linspace(a, b, n)]


def parse_param(task: Task | str, text: str, label: str = "--param") -> tuple[str, list]:
    """Parse ``NAME=VALUES`` (the CLI's ``--param``) into the name and its value list."""
    task = task if isinstance(task, Task) else get_task(task)
    name, sep, values = (text or "").partition("=")
    name = name.strip()
    if not sep or not name:
        raise InputError(label, "NAME=VALUES, e.g. rho=1,2,4 or rho=1:4:7", text)
    task.param(name, label)
    return name, parse_values(task, name, values, f"{label} {name}")


def load_points(path: str | Path, label: str = "points") -> list[dict]:
    """Explicit parameter points from a JSON file (a list of objects) or a CSV file (a
    header of parameter names, one point per line; values as the CLI writes one value)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(label, "an existing .json or .csv file", str(path))
    suffix = p.suffix.lower()
    from imsc_opt.budget import check_size

    # parsed into Python dicts: measured 6.7 bytes per byte of a JSON points file (200,000
    # points); 20 leaves room for the expanded, completed points
    check_size(label, 20.0 * p.stat().st_size, f"points file of {p.stat().st_size:,} bytes",
               str(path))
    try:
        if suffix == ".json":
            data = json.loads(p.read_text())
        elif suffix == ".csv":
            with p.open(newline="") as fh:
                data = [dict(r) for r in csv.DictReader(fh)]
        else:
            raise InputError(label, "a .json or .csv file", str(path))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, csv.Error) as exc:
        raise InputError(label, f"a readable points file ({exc})", str(path)) from exc
    if not isinstance(data, list) or not all(isinstance(d, dict) for d in data) or not data:
        raise InputError(label, "a non-empty list of parameter objects", str(path))
    return data
