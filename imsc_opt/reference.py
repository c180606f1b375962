"""Access to reference data: the report's (``imsc_opt/data/cr3760.toml``) and other
published benchmarks (``imsc_opt/data/literature.toml``).

``cr3760.toml`` is the single place where numbers printed in NASA CR-3760 live and
``literature.toml`` the single place for values from other publications (e.g. CAREX), each
table with its source.  Code compares against these values; it never uses them as answers.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

import tomllib


@lru_cache(maxsize=2)
def _load(filename: str) -> dict:
    text = resources.files("imsc_opt.data").joinpath(filename).read_text()
    return tomllib.loads(text)


def report_data() -> dict:
    """Return the report's reference tables as a nested dict (read once, cached)."""
    return _load("cr3760.toml")


def literature(name: str) -> dict:
    """Return one benchmark from the literature, e.g. ``literature("carex_1_1")``."""
    data = _load("literature.toml")
    if name not in data:
        raise KeyError(f"no literature reference {name!r}; known: {sorted(data)}")
    return data[name]


def table(name: str) -> dict:
    """Return one reference table, e.g. ``table("table_6_1")``."""
    data = report_data()
    if name not in data:
        raise KeyError(f"no reference table {name!r}; known: {sorted(data)}")
    return data[name]
