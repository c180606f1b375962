"""Regenerate every canonical report under ``reports/`` from the current code.

Run from the repository root, in the project's virtualenv::

    python verification/regenerate_reports.py            # the fast ones (~26 min)
    python verification/regenerate_reports.py --all      # every report (~76 min more)
    python verification/regenerate_reports.py ch6 gap    # some of them (slow ones too)
    python verification/regenerate_reports.py --list     # the commands, nothing run

:data:`REPORTS` lists every generator in the order they run (the gap atlas before the
ch6 report, which reads its table) with every file it writes; every file under
``reports/`` is one of them, but for the hand-written :data:`HAND_WRITTEN`
(``tests/test_reports_fresh.py`` checks it).  The slow ones (the gap atlas, the two dual
path studies, the robust campaign: tens of minutes on two cores, or timings that only a
quiet machine measures) run with ``--all`` or by name.

Each report records the command that made it; ``tests/test_reports_fresh.py`` checks that
the recorded command is the one in :data:`REPORTS`, that the numbers of the fast reports
are those a fresh run prints, and that the slow reports' numbers are those of the table
they were computed from (the atlas's Parquet table, the robustness run's counts), so a
committed report that was not regenerated after a change, or was edited by hand, fails.

Exit status: 0 when every generator succeeded, else 1 (the failures are listed).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Report:
    """One generator.

    Attributes
    ----------
    text : str
        The Markdown file that records the command (relative to the repository root).
    command : str
        The command, as the report records it.
    outputs : tuple of str
        Glob patterns of every file the command writes under ``reports/``.
    minutes : float
        About how long it takes on the project's 2-core machine.
    slow : bool
        Run only with ``--all`` or by name.
    """

    text: str
    command: str
    outputs: tuple
    minutes: float
    slow: bool = False


#: report name -> its generator, in the order they run
REPORTS = {
    "gap_atlas": Report(
        "reports/gap_atlas.md",
        "imsc-opt atlas --out reports/gap_atlas.parquet --report reports/gap_atlas.md",
        ("reports/gap_atlas.md", "reports/gap_atlas.parquet", "reports/gap_atlas_*.png"),
        25, slow=True),
    "ch6": Report(
        "reports/ch6/report.md",
        "imsc-opt report ch6 --out reports/ch6 --atlas reports/gap_atlas.parquet",
        ("reports/ch6/report.md", "reports/ch6/report.html", "reports/ch6/fig*.png",
         "reports/ch6/.imsc-opt-report.json"), 3),
    "gap": Report("reports/gap.md",
                  "python verification/gap_report.py --out reports/gap.md",
                  ("reports/gap.md",), 2),
    "verification_minfuel": Report(
        "reports/verification_minfuel.md",
        "python verification/minfuel_vs_lp.py --samples 100 --seed 20261214 "
        "--out reports/verification_minfuel.md",
        ("reports/verification_minfuel.md",), 7),
    "sensitivity": Report(
        "reports/sensitivity_ch6.md",
        "python verification/sensitivity_report.py --out reports/sensitivity_ch6.md",
        ("reports/sensitivity_ch6.md",), 0.2),
    "sensitivity_structure": Report(
        "reports/sensitivity_structure.md",
        "python verification/sensitivity_structure_report.py "
        "--out reports/sensitivity_structure.md",
        ("reports/sensitivity_structure.md",), 3),
    "bench_sensitivity": Report(
        "reports/benchmarks/sensitivity.txt",
        "python benchmarks/bench_sensitivity.py ch6 --out reports/benchmarks/sensitivity.txt",
        ("reports/benchmarks/sensitivity.txt",), 0.5, slow=True),
    "bench_monte_carlo": Report(
        "reports/benchmarks/monte_carlo.txt",
        "python benchmarks/bench_monte_carlo.py --out reports/benchmarks/monte_carlo.txt "
        "--plot reports/benchmarks",
        ("reports/benchmarks/monte_carlo.txt", "reports/benchmarks/monte_carlo_ch6.png"), 4,
        slow=True),
    "conjecture": Report(
        "reports/conjecture.md",
        "python verification/conjecture.py --exhaustive --report reports/conjecture.md",
        ("reports/conjecture.md",), 9),
    "dual_robustness": Report(
        "reports/dual_robustness.md",
        "python verification/dual_robustness.py --count 1000 --seed 0 --time-limit 3 "
        "--workers 2",
        ("reports/dual_robustness.md",), 35, slow=True),
    "dual_growth": Report(
        "reports/dual_growth.md",
        "python benchmarks/bench_dual_growth.py --modes 6,10,15,20,30,40,60 --lp-up-to 20",
        ("reports/dual_growth.md", "reports/dual_growth.png"), 5, slow=True),
    "robust_benchmark": Report(
        "reports/robust_benchmark.md",
        "python verification/robust_benchmark.py --out reports/robust_benchmark.md",
        ("reports/robust_benchmark.md",), 6),
    "robust_imsc_ch6": Report(
        "reports/robust_imsc_ch6.md",
        "python verification/robust_imsc_ch6.py --out reports/robust_imsc_ch6.md",
        ("reports/robust_imsc_ch6.md",), 1),
    "robust_coupled": Report(
        "reports/robust_coupled_ch6.md",
        "python verification/robust_coupled_report.py --out reports/robust_coupled_ch6.md",
        ("reports/robust_coupled_ch6.md",), 3),
    "robust_gap": Report(
        "reports/robust_gap_ch6.md",
        "python verification/robust_gap_report.py --out reports/robust_gap_ch6.md",
        ("reports/robust_gap_ch6.md", "reports/robust_gap_atlas.csv"), 12, slow=True),
    "bench_robust_coupled": Report(
        "reports/benchmarks/robust_coupled.txt",
        "python benchmarks/bench_robust_coupled.py --out reports/benchmarks/robust_coupled.txt",
        ("reports/benchmarks/robust_coupled.txt",), 3, slow=True),
    "bench_robust": Report(
        "reports/benchmarks/robust.txt",
        "python benchmarks/bench_robust.py --out reports/benchmarks/robust.txt",
        ("reports/benchmarks/robust.txt",), 1, slow=True),
    "robust_campaign": Report(
        "reports/robust_campaign.md",
        "python verification/robust_campaign.py --count 1000 --seed 0 "
        "--out reports/robust_campaign.md",
        ("reports/robust_campaign.md",), 10, slow=True),
}

#: files under ``reports/`` written by hand (derivations), not by a generator
HAND_WRITTEN = ("reports/minfuel_errata.md",)


def outputs_of(name: str) -> list[Path]:
    """The files of ``reports/`` that report ``name`` writes, as they exist now."""
    return sorted(p for pat in REPORTS[name].outputs for p in ROOT.glob(pat))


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
                    help=f"reports to regenerate (default: the fast ones; any of "
                         f"{', '.join(REPORTS)})")
    ap.add_argument("--all", action="store_true",
                    help="every report, the slow ones too ("
                         + ", ".join(f"{n} ~{r.minutes:g} min" for n, r in REPORTS.items()
                                     if r.slow) + ")")
    ap.add_argument("--list", action="store_true", help="print the commands and stop")
    args = ap.parse_args(argv)
    unknown = [n for n in args.names if n not in REPORTS]
    if unknown:
        print(f"regenerate_reports: error: NAME: '{unknown[0]}' is not a report (expected "
              f"one of {', '.join(REPORTS)})", file=sys.stderr)
        return 2
    if args.all and args.names:
        print("regenerate_reports: error: --all: expected no NAME with it (it runs every "
              "report)", file=sys.stderr)
        return 2
    if args.list:
        for n in args.names or REPORTS:
            r = REPORTS[n]
            print(f"{n}: {r.command}" + ("   [slow: --all]" if r.slow else ""))
        return 0
    names = [n for n in REPORTS if n in args.names or args.all
             or (not args.names and not REPORTS[n].slow)]
    skipped = [n for n in REPORTS if REPORTS[n].slow and n not in names and not args.names]
    if skipped:
        print(f"regenerate_reports: not run (slow; --all or by name): {', '.join(skipped)}",
              file=sys.stderr)
    failed = []
    for n in names:
        r = REPORTS[n]
        t0 = time.perf_counter()
        print(f"[{n}] {r.command}", file=sys.stderr, flush=True)
        res = subprocess.run(argv_of(r.command), cwd=ROOT, stdout=subprocess.DEVNULL)
        dt = time.perf_counter() - t0
        ok = res.returncode == 0 and (ROOT / r.text).is_file()
        print(f"[{n}] {'ok' if ok else f'FAILED (exit {res.returncode})'} in {dt:.0f} s "
              f"-> {r.text}", file=sys.stderr, flush=True)
        if not ok:
            failed.append(n)
    if failed:
        print(f"regenerate_reports: {len(failed)} failed: {', '.join(failed)}",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
