"""Regenerate every canonical report under ``reports/`` from the current code.

Run from the repository root, in the project's virtualenv::

    python verification/regenerate_reports.py            # all of them (~10 min)
    python verification/regenerate_reports.py ch6 gap    # some of them
    python verification/regenerate_reports.py --list     # the commands, nothing run

Each report records the command that made it; ``tests/test_reports_fresh.py`` checks that
the recorded command is the one in :data:`REPORTS` and that the report's cheap numbers
(the verification campaign's check names and statuses, the closed-form fuels, the
symmetric actuator-set counts) are what the current code computes, so a committed report
that was not regenerated after a change fails the tests.

``reports/minfuel_errata.md`` is written by hand (derivations); it is not generated.
Exit status: 0 when every generator succeeded, else 1 (the failures are listed).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: report name -> (files it writes, the command as the report records it)
REPORTS = {
    "ch6": ("reports/ch6/report.md", "imsc-opt report ch6 --out reports/ch6 --atlas "
            "reports/gap_atlas.parquet"),
    "gap": ("reports/gap.md", "python verification/gap_report.py --out reports/gap.md"),
    "verification_minfuel": (
        "reports/verification_minfuel.md",
        "python verification/minfuel_vs_lp.py --samples 100 --seed 20261214 "
        "--out reports/verification_minfuel.md"),
    "conjecture": ("reports/conjecture.md",
                   "python verification/conjecture.py --exhaustive "
                   "--report reports/conjecture.md"),
}


def argv_of(command: str) -> list[str]:
    """The recorded command as an argv for this interpreter (``imsc-opt`` runs as
    ``python -m imsc_opt``, ``python`` is :data:`sys.executable`)."""
    words = command.split()
    if words[0] == "imsc-opt":
        return [sys.executable, "-m", "imsc_opt", *words[1:]]
    if words[0] == "python":
        return [sys.executable, *words[1:]]
    raise ValueError(f"unknown generator {words[0]!r}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", metavar="NAME",
                    help=f"reports to regenerate (default: all of {', '.join(REPORTS)})")
    ap.add_argument("--list", action="store_true", help="print the commands and stop")
    args = ap.parse_args(argv)
    unknown = [n for n in args.names if n not in REPORTS]
    if unknown:
        print(f"regenerate_reports: error: NAME: '{unknown[0]}' is not a report (expected "
              f"one of {', '.join(REPORTS)})", file=sys.stderr)
        return 2
    names = args.names or list(REPORTS)
    if args.list:
        for n in names:
            print(f"{n}: {REPORTS[n][1]}")
        return 0
    failed = []
    for n in names:
        out, cmd = REPORTS[n]
        t0 = time.perf_counter()
        print(f"[{n}] {cmd}", file=sys.stderr, flush=True)
        res = subprocess.run(argv_of(cmd), cwd=ROOT, stdout=subprocess.DEVNULL)
        dt = time.perf_counter() - t0
        ok = res.returncode == 0 and (ROOT / out).is_file()
        print(f"[{n}] {'ok' if ok else f'FAILED (exit {res.returncode})'} in {dt:.0f} s "
              f"-> {out}", file=sys.stderr, flush=True)
        if not ok:
            failed.append(n)
    if failed:
        print(f"regenerate_reports: {len(failed)} failed: {', '.join(failed)}",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
