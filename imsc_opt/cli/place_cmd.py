"""``imsc-opt place``: the actuator placement minimising IMSC fuel, global fuel or minimum
time (:func:`imsc_opt.atlas.place.best_placement`).

Exit status 0 with the best set, 2 for a bad input, 3 when no set could be evaluated.
"""

from __future__ import annotations

import argparse

from imsc_opt.cli.output import print_json
from imsc_opt.cli.sweep_cmd import _Progress
from imsc_opt.errors import InputError


def _disturbances(text: str | None):
    if text is None:
        return None
    out = []
    for item in text.split(","):
        parts = item.strip().split("/")
        try:
            n, d = (int(x) for x in parts)
        except ValueError:
            raise InputError("--disturbance", "impulses NODE/DOF separated by commas (e.g. "
                             "8/1,3/2)", text) from None
        out.append((n, d))
    return out


def register(sub) -> None:
    from imsc_opt.atlas.place import AGGREGATES, OBJECTIVES

    p = sub.add_parser(
        "place", help="best actuator placement for IMSC fuel, global fuel or minimum time",
        description="Find the regular set of force actuators (one per controlled mode) that "
                    "minimises the\nobjective for the case's disturbance (or the worst case "
                    "or mean over several): every set\nwhere the count allows, otherwise a "
                    "local search; each set is a dask task.",
        epilog="examples:\n  imsc-opt place --objective imsc\n"
               "  imsc-opt place free --objective global --json\n"
               "  imsc-opt place --objective imsc --disturbance 8/1,3/1 --aggregate mean",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", metavar="CASE", nargs="?", default="ch6",
                   help="lattice case (default ch6)")
    p.add_argument("--objective", default="imsc", metavar="|".join(OBJECTIVES),
                   help="what to minimise: IMSC fuel, certified global fuel or certified "
                        "global minimum time (default imsc)")
    p.add_argument("--disturbance", metavar="NODE/DOF,...",
                   help="impulses to design for (default: the case's)")
    p.add_argument("--aggregate", default="worst", metavar="|".join(AGGREGATES),
                   help="over several disturbances (default worst)")
    p.add_argument("--search", default="auto", metavar="auto|exhaustive|local",
                   help="exhaustive up to 60,000 evaluations (auto), or force one")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT")
    p.add_argument("--workers", type=int, default=2, metavar="N")
    p.add_argument("--plot", metavar="DIR",
                   help="write the best sets drawn on the lattice (PNG in DIR)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def verdict(r) -> str:
    """The one-line answer of ``imsc-opt place``, from the result's own numbers."""
    unit = "s" if r.objective == "tmin" else "lbf s"
    proof = "proven optimal" if r.proven_optimal else "not proven optimal"
    out = (f"best {r.objective} placement on {r.case}: {r.actuators}, {r.value:.6g} {unit} "
           f"({proof}, {r.n_sets} sets)")
    if r.report_value is not None:
        out += f"; it saves {100 * r.saving:.1f} % against the case's placement"
    return out


def run(args) -> int:
    from imsc_opt.atlas.place import best_placement

    if args.plot is not None:
        from imsc_opt.report.cli_figures import PLACE_FIGURES, check_figure_dir

        check_figure_dir(args.plot, PLACE_FIGURES)  # before any work

    progress = _Progress(("actuators", "impulse_node", "impulse_dof"),
                         enabled=not args.quiet)
    try:
        r = best_placement(args.case, args.objective, _disturbances(args.disturbance),
                           args.aggregate, scheduler=args.scheduler,
                           n_workers=args.workers, progress=progress, search=args.search,
                           stage=progress.stage)
    except InputError as exc:
        flag = {"case": "CASE", "disturbance": "--disturbance", "objective": "--objective",
                "aggregate": "--aggregate", "search": "--search"}.get(exc.name)
        if flag:
            raise InputError(flag, exc.expected, exc.got) from exc
        raise
    figures = _figures(r, args.plot, args.case) if args.plot is not None else []
    if args.json:
        unit = "s" if r.objective == "tmin" else "lbf s"
        print_json({**r.to_dict(), "figures": figures}, kind="place",
                   units={"value": unit, "lower": unit, "report_value": unit, "saving": "-",
                          "ranking": f"(actuators, {unit}, {unit})", "n_sets": "count",
                          "n_candidates": "count", "n_evaluations": "count",
                          "seconds": "s", "task_seconds": "s"})
        return 0
    unit = "s" if r.objective == "tmin" else "lbf s"
    print(verdict(r))
    print(f"best placement on {r.case} for {r.objective} ({r.aggregate} over "
          f"{len(r.disturbances)} disturbance(s)), {r.method} over {r.n_sets} regular sets "
          f"({r.n_candidates} with a value, {r.n_evaluations} evaluations, "
          f"{r.seconds:.1f} s, {r.task_seconds:.0f} task-seconds):")
    if r.n_pruned or r.objective == "tmin" and r.method == "exhaustive":
        print(f"  {r.n_fully_evaluated} sets fully evaluated, {r.n_pruned} pruned by a "
              f"Farkas vector at an incumbent's minimum time ({r.n_prune_failed} pruning "
              f"failures, evaluated instead)")
    print(f"  {r.actuators}: {r.value:.10g} {unit} (proven lower bound {r.lower:.10g}; "
          + ("proven optimal)" if r.proven_optimal else
             f"not proven optimal: {r.not_proven})"))
    if r.report_value is not None:
        print(f"  the case's placement {r.report_actuators}: {r.report_value:.10g} {unit}; "
              f"the best saves {100 * r.saving:.1f} %")
    else:
        print(f"  the case's placement {r.report_actuators} has no {r.objective} value")
    print("  ten best: " + "; ".join(f"{a} {v:.6g}" for a, v, _ in r.ranking))
    for f in figures:
        print(f"wrote {f}")
    return 0


def _figures(r, plot_dir, case) -> list[str]:
    """The best sets of the ranking on the lattice drawing (``--plot``)."""
    from imsc_opt.cases import load_case
    from imsc_opt.report.cli_figures import PLACE_SHOWN, place_figures

    unit = "s" if r.objective == "tmin" else "lbf s"
    sets = [(a, f"#{k + 1}: {a}  ({r.objective} {v:.6g} {unit})")
            for k, (a, v, _) in enumerate(r.ranking[:PLACE_SHOWN])]
    title = (f"Best actuator sets on {r.case} for {r.objective} ({r.aggregate} over "
             f"{len(r.disturbances)} disturbance(s))")
    return [str(p) for p in place_figures(plot_dir, load_case(case), sets, title)]
