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


#: The two-mass-spring benchmark (packaged case ``two_mass``: m1 = m2 = 1, k = 1,
#: |u| <= 1 on mass 1, rest-to-rest move of 1): its time-optimal plan and the plan's
#: stiffness sensitivity.  Reference data for the tests, never an input of the code.
TWO_MASS_BENCHMARK = {
    "source": "independent computations quoted in the issue (the two-mass benchmark of "
              "the robust-control literature; the study asked for in the report's "
              "Ch. VII recommendation on switch-time sensitivity)",
    "digits": 4,                                  # the values are quoted to 4 decimals
    "t_f": 4.2179,                                # s, minimum time
    "switches": [1.0027, 2.1089, 3.2152],         # s
    "d_dk": [-0.0252, -0.5373, -1.0495, -1.0746],  # d(t1, t2, t3, t_f)/dk, s per unit k
    "residual_per_dk": 1.33,                      # frozen-switch residual amplitude /|dk|
                                                  # near k = 1, in units of the move
    "residual_digits": 2,
}


def two_mass_benchmark() -> dict:
    """The two-mass benchmark's reference values (:data:`TWO_MASS_BENCHMARK`)."""
    return dict(TWO_MASS_BENCHMARK)
