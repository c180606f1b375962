"""``imsc-opt verify``: run the verification campaign; exit 1 when any check fails.

A check that does not apply to a case is ``n/a``, never a pass; on the report's own Ch. VI
case every check applies, so there ``n/a`` is a failure
(:data:`~imsc_opt.verify.ALL_APPLY`), and elsewhere a group of checks that were all ``n/a``
is printed as *not verified* (JSON ``not_verified``).
"""

from __future__ import annotations

import sys

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.verify import (
    STATUS_LABEL,
    STATUSES,
    prepare,
    run_campaign,
    summary_line,
)

#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"seconds": "s", "counts": "count", "checks[].seconds": "s",
         "checks[].error": "the check's own (see its detail)",
         "checks[].tolerance": "the check's error's"}


def register(sub) -> None:
    p = sub.add_parser(
        "verify", help="run every verification check on a case (default: report Ch. VI)",
        description="Compare every closed form and model property with an independent "
                    "numerical counterpart. Prints a table of checks (name, measured error, "
                    "tolerance, status pass/FAIL/n/a); n/a marks a check that does not "
                    "apply to the case and is never counted as a pass. On ch6, the "
                    "report's own case, every check applies and n/a counts as a failure; "
                    "elsewhere a group whose every check is n/a is listed as not verified. "
                    "Exit status 1 when any check fails.",
        epilog="examples:\n  imsc-opt verify\n  imsc-opt verify free verification/*.toml\n"
               "  imsc-opt verify --json > verify.json",
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("cases", nargs="*", metavar="CASE",
                   help="packaged case names or .toml case files (default: ch6)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def verify_cases(cases: list | None = None, progress=None) -> dict:
    """Run the campaign on each case; the dict ``imsc-opt verify --json`` prints.

    ``passed`` is true when no check failed; ``counts`` gives the number of checks of
    each status (``pass``, ``fail``, ``n/a``), and every check carries its ``status``;
    ``not_verified`` maps each case to the groups whose every check was ``n/a``
    (:attr:`~imsc_opt.verify.CampaignResult.not_verified`; cases with none are left out).
    """
    # every case is loaded and validated before the first check runs (a bad case file is
    # refused at once, not after the others' campaigns)
    contexts = [prepare(c) for c in (cases or [None])]
    results = [run_campaign(ctx, progress=progress) for ctx in contexts]
    checks = [{"case": r.case, "name": c.name, "status": c.status, "passed": c.passed,
               "error": c.error, "tolerance": c.tolerance, "detail": c.detail,
               "seconds": c.seconds}
              for r in results for c in r.checks]
    counts = {s: sum(c["status"] == s for c in checks) for s in STATUSES}
    return {"passed": all(r.passed for r in results), "counts": counts,
            "cases": [r.case for r in results],
            "not_verified": {r.case: list(r.not_verified) for r in results
                             if r.not_verified},
            "seconds": sum(r.seconds for r in results), "checks": checks}


def verdict(rep: dict) -> str:
    """The one-line answer of ``imsc-opt verify``: passed or failed, with the counts."""
    word = "verification passed" if rep["passed"] else "verification FAILED"
    return (f"{word} on {', '.join(rep['cases'])}: {summary_line(rep['counts'])} "
            f"({rep['seconds']:.1f} s)")


def run(args) -> int:
    def progress(k, n, name):
        if not args.quiet:
            print(f"[{k + 1}/{n}] {name}", file=sys.stderr, flush=True)

    rep = verify_cases(args.cases, progress)
    if args.json:
        print_json(rep, kind="verify", units=UNITS)
    else:
        print(verdict(rep))
        multi = len(rep["cases"]) > 1
        def num(x, c):
            return "-" if c["status"] == "n/a" else fmt(x, 3)

        rows = [([c["case"]] if multi else []) + [c["name"], num(c["error"], c),
                                                 num(c["tolerance"], c),
                                                 STATUS_LABEL[c["status"]]]
                for c in rep["checks"]]
        head = (["case"] if multi else []) + ["check", "error (check's unit)",
                                              "tolerance (same unit)", "result"]
        print(format_table(head, rows, ("<" if multi else "") + "<>><"))
        na = [c for c in rep["checks"] if c["status"] == "n/a"]
        for c in na:
            print(f"n/a: {c['name']}: {c['detail']}")
        for case, groups in rep["not_verified"].items():
            print(f"not verified on {case} (every check n/a): {', '.join(groups)}")
        print(f"\n{summary_line(rep['counts'])} "
              f"({rep['seconds']:.1f} s, {', '.join(rep['cases'])})")
    return 0 if rep["passed"] else 1
