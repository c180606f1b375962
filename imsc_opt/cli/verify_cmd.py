"""``imsc-opt verify``: run the verification campaign; exit 1 when any check fails."""

from __future__ import annotations

import sys

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.verify import run_campaign


def register(sub) -> None:
    p = sub.add_parser(
        "verify", help="run every verification check on a case (default: report Ch. VI)",
        description="Compare every closed form and model property with an independent "
                    "numerical counterpart. Prints a table of checks (name, measured error, "
                    "tolerance, pass/fail); exit status 1 when any check fails.",
        epilog="examples:\n  imsc-opt verify\n  imsc-opt verify free verification/*.toml\n"
               "  imsc-opt verify --json > verify.json",
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("cases", nargs="*", metavar="CASE",
                   help="packaged case names or .toml case files (default: ch6)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def verify_cases(cases: list | None = None, progress=None) -> dict:
    """Run the campaign on each case; the dict ``imsc-opt verify --json`` prints."""
    results = [run_campaign(c, progress=progress) for c in (cases or [None])]
    checks = [{"case": r.case, "name": c.name, "passed": c.passed, "error": c.error,
               "tolerance": c.tolerance, "detail": c.detail, "seconds": c.seconds}
              for r in results for c in r.checks]
    return {"passed": all(r.passed for r in results), "cases": [r.case for r in results],
            "seconds": sum(r.seconds for r in results), "checks": checks}


def run(args) -> int:
    def progress(k, n, name):
        if not args.quiet:
            print(f"[{k + 1}/{n}] {name}", file=sys.stderr, flush=True)

    rep = verify_cases(args.cases, progress)
    if args.json:
        print_json(rep)
    else:
        multi = len(rep["cases"]) > 1
        rows = [([c["case"]] if multi else []) + [c["name"], fmt(c["error"], 3),
                                                 fmt(c["tolerance"], 3),
                                                 "pass" if c["passed"] else "FAIL"]
                for c in rep["checks"]]
        head = (["case"] if multi else []) + ["check", "error", "tolerance", "result"]
        print(format_table(head, rows, ("<" if multi else "") + "<>><"))
        n_fail = sum(not c["passed"] for c in rep["checks"])
        print(f"\n{len(rep['checks']) - n_fail} checks passed, {n_fail} failed "
              f"({rep['seconds']:.1f} s, {', '.join(rep['cases'])})")
    return 0 if rep["passed"] else 1
