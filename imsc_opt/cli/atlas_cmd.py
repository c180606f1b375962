"""``imsc-opt atlas``: the decomposition gap mapped over designs (:mod:`imsc_opt.atlas`).

Runs (or resumes) the plan's points on dask, shows the progress on stderr, writes the
table to ``--out`` and, with ``--report``, the atlas report (:mod:`imsc_opt.atlas.summary`).
Exit status 0 when every point succeeded, 1 when some failed (their rows keep the error),
2 for a bad input.
"""

from __future__ import annotations

import argparse

from imsc_opt.cli.output import print_json
from imsc_opt.cli.sweep_cmd import _Progress
from imsc_opt.errors import InputError


def register(sub) -> None:
    from imsc_opt.atlas.plan import PLANS

    p = sub.add_parser(
        "atlas", help="map the IMSC / global fuel gap over placements, horizons, bounds, "
                      "disturbances and mode counts",
        description="Map the gap between the IMSC minimum-fuel design and the certified "
                    "global optimum over the\ndesigns a user could choose: every regular "
                    "set of force actuators, horizons x bounds, the\ndisturbance at every "
                    "node and DOF type, 2..8 controlled modes, the cable-supported and the\n"
                    "free lattice (see imsc_opt.atlas.plan).  One dask task per point; a "
                    "killed run resumes from\n--out without redoing finished points.",
        epilog="examples:\n"
               "  imsc-opt atlas --plan quick --out quick.parquet\n"
               "  imsc-opt atlas --out atlas.parquet --report reports/gap_atlas.md\n"
               "  imsc-opt atlas ch6 --scheduler tcp://127.0.0.1:8786 --out ch6.parquet",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", metavar="CASE", nargs="?", default=None,
                   help="map only this lattice case (default: the plan's, ch6 and free)")
    p.add_argument("--plan", default="default", metavar="|".join(PLANS),
                   help="which points (default: default; quick runs in under 2 minutes)")
    p.add_argument("--out", metavar="FILE", help="table of every point (.parquet or .csv); "
                                                 "an existing one is resumed")
    p.add_argument("--report", metavar="FILE.md",
                   help="also write the atlas report (markdown, figures beside it)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="a running dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="processes of the local cluster (default 2)")
    p.add_argument("--json", action="store_true", help="machine-readable summary")
    p.set_defaults(func=run)


def verdict(summary: dict) -> str:
    """The one-line answer of ``imsc-opt atlas``, from the summary's own numbers
    (:func:`imsc_opt.atlas.summary.summarise`): the ratio's median and range, and the
    share of designs within 10 % of the optimum."""
    if "ratio_median" not in summary:
        return (f"no design with both an IMSC plan and a certified optimum among "
                f"{summary['points']} points ({summary['failed']} failed)")
    return (f"IMSC spends a median {summary['ratio_median']:.3g}x the certified minimum fuel "
            f"(range {summary['ratio_min']:.3g} to {summary['ratio_max']:.3g}) over "
            f"{summary['with_ratio']} designs; {100 * summary['fraction_within_10pct']:.1f} % "
            f"within 10 % of the optimum")


def run(args) -> int:
    from imsc_opt.atlas.run import run_atlas
    from imsc_opt.files import check_output_file

    if args.out is not None:
        check_output_file(args.out, "--out", (".parquet", ".csv"))
    if args.report is not None:
        from imsc_opt.atlas.summary import check_report_path

        check_report_path(args.report, "--report")
    if args.scheduler is not None and args.workers != 2:
        raise InputError("--workers", "no --workers with --scheduler", args.workers)
    from imsc_opt.atlas.plan import get_plan

    try:
        get_plan(args.plan)
    except InputError as exc:
        raise InputError("--plan", exc.expected, exc.got) from None
    cases = None if args.case is None else (args.case,)
    progress = _Progress(("family", "case", "actuators", "horizon", "bound"),
                         enabled=not args.quiet)
    try:
        res = run_atlas(args.plan, args.out, scheduler=args.scheduler,
                        n_workers=args.workers, progress=progress, cases=cases)
    except InputError as exc:
        if exc.name in ("scheduler", "out", "case"):
            flag = {"case": "CASE"}.get(exc.name, "--" + exc.name)
            raise InputError(flag, exc.expected, exc.got) from exc
        raise
    from imsc_opt.atlas.summary import summarise

    summary = summarise(res.rows)
    if args.report is not None:
        from imsc_opt.atlas.summary import write_report

        command = " ".join(["imsc-opt atlas", *([args.case] if args.case else []),
                            *([] if args.plan == "default" else ["--plan", args.plan]),
                            *(["--out", args.out] if args.out else []),
                            "--report", args.report])
        try:
            write_report(res.rows, args.report, plan=res.plan, command=command)
        except InputError as exc:
            raise InputError("--report", exc.expected, exc.got) from None
    if args.json:
        print_json({"plan": res.plan, "out": res.path, "points": len(res.rows),
                    "computed": res.computed, "resumed": res.resumed,
                    "failed": res.n_failed, "seconds": res.seconds, "summary": summary},
                   kind="atlas", units={"points": "count", "computed": "count",
                                        "resumed": "count", "failed": "count",
                                        "seconds": "s", "summary.ratio_median": "-",
                                        "summary.ratio_min": "-", "summary.ratio_max": "-",
                                        "summary.fraction_within_10pct": "-"})
    else:
        print(verdict(summary))
        print(f"atlas ({res.plan}): {len(res.rows)} points, {res.computed} computed, "
              f"{res.resumed} resumed, {res.n_failed} failed, {res.seconds:.1f} s")
        for line in summary["lines"]:
            print("  " + line)
        if res.path:
            print(f"table: {res.path}")
    return 1 if res.n_failed else 0
