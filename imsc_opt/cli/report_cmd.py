"""``imsc-opt report``: the case's report as one self-contained HTML page and as Markdown."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from imsc_opt.cli.output import format_table, print_json

#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"seconds": "s", "failed": "count", "sections[].seconds": "s"}


def register(sub) -> None:
    p = sub.add_parser(
        "report", help="write the report of a case: self-contained HTML + Markdown with PNGs",
        description="Build the report of a case section by section (the model, its modes, "
                    "participation factors, the Table 6.1 reproduction, the LQR closed loop, "
                    "the verification campaign, the actuator analysis, and the "
                    "minimum-fuel, LP and gap sections where this version has them) and "
                    "write DIR/report.html (one page, figures embedded, readable offline), "
                    "DIR/report.md and its PNG figures DIR/figNN-*.png.  A section whose "
                    "data or module is not available is kept with a note.  Exit status 1 "
                    "when a section failed with an error.  The report never overwrites or "
                    "deletes a file it did not write: DIR/.imsc-opt-report.json lists the "
                    "files it wrote, and a DIR holding report.html, report.md or "
                    "figNN-*.png files of other origin is refused.",
        epilog="examples:\n"
               "  imsc-opt report ch6 --out reports/ch6    (the canonical report in reports/)\n"
               "  imsc-opt report free --out /tmp/free --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None, metavar="CASE",
                   help="packaged case name or .toml case file (default ch6)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--json", action="store_true", help="machine-readable summary on stdout")
    p.add_argument("--atlas", metavar="TABLE", default=None,
                   help="atlas table (.parquet or .csv, from imsc-opt atlas --out) for the "
                        "gap-atlas section")
    p.add_argument("--monte-carlo", metavar="DRAWS", type=int, default=None,
                   help="also run the perturbed lattice's Monte Carlo (DRAWS draws on "
                        "Dask, as imsc-opt sensitivity CASE --parameter stiffness --draws "
                        "DRAWS) for the sensitivity section")
    p.set_defaults(func=run)


def verdict(summary: dict) -> str:
    """The one-line answer of ``imsc-opt report``: sections written, failed, where."""
    n = len(summary["sections"])
    ok = sum(s["status"] == "ok" for s in summary["sections"])
    word = "report written" if not summary["failed"] else "report written with FAILED sections"
    return (f"{word} for {summary['case']}: {ok} of {n} sections ok, {summary['failed']} "
            f"failed; open {summary['html']}")


def run(args) -> int:
    from imsc_opt.report.render import build_report, check_report_dir, write_report

    check_report_dir(args.out, "--out")  # before any work
    if args.atlas is not None:
        from imsc_opt.atlas.run import read_rows
        from imsc_opt.errors import InputError

        t = Path(args.atlas)
        if t.suffix.lower() not in (".parquet", ".csv") or not t.is_file():
            raise InputError("--atlas", "an existing atlas table (.parquet or .csv)",
                             args.atlas)
        read_rows(t, "--atlas")   # a bad table is refused before the report's work

    if args.monte_carlo is not None and args.monte_carlo < 1:
        from imsc_opt.errors import InputError

        raise InputError("--monte-carlo", "a number of draws >= 1", args.monte_carlo)

    def progress(k, n, title, done):
        if args.quiet:
            return
        if done is None:
            print(f"[{k + 1}/{n}] {title} ...", file=sys.stderr, flush=True)
        else:
            extra = "" if done.status == "ok" else f": {done.section.note}"
            print(f"[{k + 1}/{n}] {title}: {done.status} ({done.seconds:.1f} s){extra}",
                  file=sys.stderr, flush=True)

    command = (f"imsc-opt report {args.case or 'ch6'} --out {args.out}"
               + (f" --atlas {args.atlas}" if args.atlas else "")
               + (f" --monte-carlo {args.monte_carlo}" if args.monte_carlo else ""))
    report = build_report(args.case, progress=progress, command=command, atlas=args.atlas,
                          monte_carlo=args.monte_carlo)
    paths = write_report(report, Path(args.out))
    summary = {
        "case": report.case, "out": str(Path(args.out)), "html": str(paths["html"]),
        "markdown": str(paths["markdown"]), "figures": [str(f) for f in paths["figures"]],
        "seconds": report.seconds,
        "sections": [{"number": s.number, "key": s.key, "title": s.title, "status": s.status,
                      "note": s.section.note, "seconds": s.seconds}
                     for s in report.sections],
        "failed": len(report.failed)}
    if args.json:
        print_json(summary, kind="report", units=UNITS)
    else:
        print(verdict(summary))
        rows = [[s["number"], s["title"], s["status"], f"{s['seconds']:.1f}"]
                for s in summary["sections"]]
        print(format_table(["#", "section", "status", "time (s)"], rows, "><<>"))
        print(f"\nwrote {summary['html']}, {summary['markdown']} and "
              f"{len(summary['figures'])} figures ({report.seconds:.1f} s)")
    return 1 if report.failed else 0
