"""Access to the report's reference data (``imsc_opt/data/cr3760.toml``).

The file is the single place where numbers printed in NASA CR-3760 live, each table with its
source.  Code compares against these values; it never uses them as answers.
"""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

import tomllib


@lru_cache(maxsize=1)
def report_data() -> dict:
    """Return the report's reference tables as a nested dict (read once, cached)."""
    text = resources.files("imsc_opt.data").joinpath("cr3760.toml").read_text()
    return tomllib.loads(text)


def table(name: str) -> dict:
    """Return one reference table, e.g. ``table("table_6_1")``."""
    data = report_data()
    if name not in data:
        raise KeyError(f"no reference table {name!r}; known: {sorted(data)}")
    return data[name]
