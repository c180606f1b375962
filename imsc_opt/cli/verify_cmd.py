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
        epilog="example: imsc-opt verify --json > verify.json")
    p.add_argument("case", nargs="?", default=None, help="packaged case name (default ch6)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(func=run)


def run(args) -> int:
    def progress(k, n, name):
        if not args.quiet:
            print(f"[{k + 1}/{n}] {name}", file=sys.stderr, flush=True)

    res = run_campaign(args.case, progress=progress)
    if args.json:
        print_json({"case": res.case, "passed": res.passed, "seconds": res.seconds,
                    "checks": [{"name": c.name, "passed": c.passed, "error": c.error,
                                "tolerance": c.tolerance, "detail": c.detail}
                               for c in res.checks]})
    else:
        rows = [[c.name, fmt(c.error, 3), fmt(c.tolerance, 3), "pass" if c.passed else "FAIL"]
                for c in res.checks]
        print(format_table(["check", "error", "tolerance", "result"], rows, "<>><"))
        n_fail = sum(not c.passed for c in res.checks)
        print(f"\n{len(res.checks) - n_fail} passed, {n_fail} failed "
              f"({res.seconds:.1f} s, case {res.case})")
    return 0 if res.passed else 1
