"""Output helpers shared by the subcommands: plain tables, JSON, the quiet flag.

The formatting itself lives in :mod:`imsc_opt.formatting` (below the report and the
command line); this module adds the printing.  Every command's human output starts with
its verdict, one line built from the result's own numbers (each command module's
``verdict(rep)``), then its tables.
"""

from __future__ import annotations

import argparse
import json
import sys

from imsc_opt.formatting import fmt, format_table, to_jsonable, with_schema

__all__ = ["add_quiet", "fmt", "format_table", "print_json", "to_jsonable"]


def add_quiet(p: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress on stderr (the one flag of every command).

    ``--no-progress`` is kept as a hidden, deprecated alias for one release.
    """
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--no-progress", dest="quiet", action="store_true",
                   help=argparse.SUPPRESS)


def stage(args, text: str) -> None:
    """One progress line on stderr (unless ``--quiet``)."""
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr, flush=True)


def print_json(obj, stream=None, kind: str | None = None, units: dict | None = None) -> None:
    """``obj`` as strict JSON; with ``kind``, headed by its ``schema`` and ``units``
    (:func:`imsc_opt.formatting.with_schema`: ``units`` maps a key, or a nested one as
    ``rows[].fuel``, to its unit)."""
    if kind is not None:
        obj = with_schema(obj, kind, units or {})
    json.dump(to_jsonable(obj), stream or sys.stdout, indent=2, allow_nan=False)
    (stream or sys.stdout).write("\n")
