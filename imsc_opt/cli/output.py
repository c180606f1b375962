"""Output helpers shared by the subcommands: plain tables and JSON.

The formatting itself lives in :mod:`imsc_opt.formatting` (below the report and the
command line); this module adds the printing.
"""

from __future__ import annotations

import json
import sys

from imsc_opt.formatting import fmt, format_table, to_jsonable

__all__ = ["fmt", "format_table", "print_json", "to_jsonable"]


def print_json(obj, stream=None) -> None:
    json.dump(to_jsonable(obj), stream or sys.stdout, indent=2, allow_nan=False)
    (stream or sys.stdout).write("\n")
