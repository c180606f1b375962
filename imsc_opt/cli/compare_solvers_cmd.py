"""``imsc-opt compare-solvers``: LP and NLP solvers on the same global problem."""

from __future__ import annotations

import argparse
import csv
import sys

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.compare import KNOWN_SOLVERS, compare_solvers
from imsc_opt.errors import InputError

#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"horizon": "s", "bounds": "lbf", "reference.fuel": "lbf s",
         "reference.lower": "lbf s", "reference.gap": "-", "reference.terminal_error": "-",
         "rows[].steps": "count", "rows[].time": "s", "rows[].times": "s",
         "rows[].iterations": "count", "rows[].objective": "lbf s", "rows[].error": "-"}


def register(sub) -> None:
    p = sub.add_parser(
        "compare-solvers", help="solve time, iterations and error of LP/NLP solvers by size",
        description="Solve the case's global minimum-fuel transcription with each solver at "
                    "each size K: median solve time, iterations, objective, error against "
                    "the certified continuous optimum, status. Unavailable solvers are "
                    "listed as such.",
        epilog="example:\n  imsc-opt compare-solvers ch6 --steps 500,2000,8000 "
               "--solvers clarabel,highs,ecos,scs,ipopt --csv > solvers.csv",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None, help="case (default ch6)")
    p.add_argument("--steps", default="500,2000,8000", help="comma-separated sizes K")
    p.add_argument("--solvers", default=",".join(KNOWN_SOLVERS),
                   help=f"comma-separated, from {', '.join(KNOWN_SOLVERS)}")
    p.add_argument("--repeats", type=int, default=3, help="solves per point (median time)")
    p.add_argument("--plot", metavar="PNG", help="write the time/error figure")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="machine-readable output")
    out.add_argument("--csv", action="store_true", help="CSV rows on stdout")
    p.set_defaults(func=run)


def verdict(rep: dict) -> str:
    """The one-line answer of ``imsc-opt compare-solvers``, from the report's own numbers:
    the most accurate and the fastest solve that finished, against the certified optimum."""
    ref = rep["reference"]
    head = (f"certified optimum {ref['fuel']:.10g} lbf s (interval {ref['gap']:.1e}) on "
            f"{rep['case']}")
    done = [r for r in rep["rows"] if r["error"] is not None and r["time"] is not None]
    if not done:
        return head + f"; no solve of {len(rep['rows'])} finished"
    acc = min(done, key=lambda r: (r["error"], r["time"]))
    fast = min(done, key=lambda r: (r["time"], r["error"]))
    return (head + f"; most accurate {acc['solver']} at K = {acc['steps']} (relative error "
            f"{acc['error']:.1e}, {acc['time']:.3g} s), fastest {fast['solver']} at K = "
            f"{fast['steps']} ({fast['time']:.3g} s, error {fast['error']:.1e})")


def run(args) -> int:
    if args.plot is not None:
        from imsc_opt.files import check_output_file

        check_output_file(args.plot, "--plot", (".png",))  # before any work
    try:
        steps = [int(k) for k in args.steps.split(",") if k.strip()]
    except ValueError as exc:
        raise InputError("--steps", "comma-separated whole numbers", args.steps) from exc
    solvers = [s.strip() for s in args.solvers.split(",") if s.strip()]
    if not solvers:
        raise InputError("--solvers", f"one or more of {', '.join(KNOWN_SOLVERS)}",
                         args.solvers)
    if not steps:
        raise InputError("--steps", "one or more whole numbers", args.steps)
    from imsc_opt import budget
    from imsc_opt.cases import load_case

    case = load_case(args.case)
    for K in steps:
        budget.check_lp("--steps", K, 2 * case.controlled_modes, case.controlled_modes)

    def progress(k, n, s, K):
        if not args.quiet:
            print(f"[{k + 1}/{n}] {s} K={K}", file=sys.stderr, flush=True)

    rep = compare_solvers(args.case, steps, solvers, args.repeats, progress=progress)
    if args.plot:
        from imsc_opt.report.figures import comparison_figure, save

        try:
            save(comparison_figure(rep), args.plot)
        except OSError as exc:
            from imsc_opt.files import output_error

            raise output_error("--plot", args.plot, exc) from exc
    cols = ["solver", "steps", "status", "time", "iterations", "objective", "error", "message"]
    if args.json:
        print_json(rep, kind="compare_solvers", units=UNITS)
    elif args.csv:
        w = csv.writer(sys.stdout)
        w.writerow(cols)
        for r in rep["rows"]:
            w.writerow(["" if r[c] is None else r[c] for c in cols])
    else:
        ref = rep["reference"]
        print(verdict(rep))
        print(f"case {rep['case']}, T = {rep['horizon']:g} s; certified optimum "
              f"{ref['fuel']:.10g} lbf s (interval {ref['gap']:.1e})")
        rows = [[r["solver"], fmt(r["steps"]), r["status"], fmt(r["time"], 3),
                 fmt(r["iterations"]), fmt(r["objective"], 8), fmt(r["error"], 2)]
                for r in rep["rows"]]
        head = ["solver", "steps (K)", "status", "time (s)", "iterations", "objective (lbf s)",
                "error (relative)"]
        print(format_table(head, rows, "<><>>>>"))
        for r in rep["rows"]:
            if r["status"] == "failed":
                print(f"{r['solver']} K={r['steps']}: {r['message']}")
    return 0
