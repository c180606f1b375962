"""Hypothesis profiles of the test suite, and :func:`examples` for explicit sizes.

* ``ci`` (default): derandomised (the examples are a function of the test alone, so CI
  runs the same examples every time and a failure reproduces), no example database, no
  deadline (the solvers' times vary with the machine's load), failing blobs printed.
* ``deep``: the same, with 10 times the examples of every test; selected by the
  environment variable ``IMSC_HYPOTHESIS_PROFILE=deep`` (the user guide's verification
  page: the deep run).

Tests that set ``max_examples`` themselves write ``max_examples=examples(n)``: ``n`` under
``ci``, ``10 n`` under ``deep``.  :func:`register` is called by ``tests/conftest.py``.
"""

from __future__ import annotations

import os

from hypothesis import settings

#: factor of the deep run over the CI sizes
DEEP_FACTOR = 10
#: the environment variable selecting the profile
ENV = "IMSC_HYPOTHESIS_PROFILE"
PROFILES = ("ci", "deep")


def profile() -> str:
    """The selected profile name (``ci`` unless ``IMSC_HYPOTHESIS_PROFILE`` says
    otherwise); an unknown name is refused rather than silently ignored."""
    name = os.environ.get(ENV, "ci") or "ci"
    if name not in PROFILES:
        raise ValueError(f"{ENV}: expected one of {', '.join(PROFILES)}, got {name!r}")
    return name


def examples(n: int) -> int:
    """``n`` examples under ``ci``, ``DEEP_FACTOR * n`` under ``deep``."""
    return int(n) * (DEEP_FACTOR if profile() == "deep" else 1)


def register() -> None:
    """Register both profiles and load the selected one."""
    common = dict(derandomize=True, deadline=None, database=None, print_blob=True)
    settings.register_profile("ci", **common)
    settings.register_profile("deep", max_examples=DEEP_FACTOR * settings.default.max_examples,
                              **common)
    settings.load_profile(profile())
