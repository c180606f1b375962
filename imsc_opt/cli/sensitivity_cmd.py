"""``imsc-opt sensitivity``: how fragile a case's minimum-fuel plans are (report Ch. VII)."""

from __future__ import annotations

import argparse

import numpy as np

from imsc_opt.cli import sensitivity_wire as wire
from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.cli.sensitivity_wire import STRUCTURE_PARAMETERS
from imsc_opt.errors import InputError
from imsc_opt.formatting import schema_name


def register(sub) -> None:
    from imsc_opt.sensitivity import LEVEL, NEAR, PERTURBATION

    p = sub.add_parser(
        "sensitivity", help="switch-time sensitivities, terminal offset and tolerated "
                            "frequency error of the minimum-fuel plans",
        description="For each controlled mode of a case's minimum-fuel IMSC design: the "
                    "derivatives of the switch times, the fuel and the final time "
                    "(implicit-function theorem on the terminal conditions; flagged and "
                    "withheld near a change of structure), the relative frequency error "
                    "at which the nominal plan leaves a given fraction of the mode's "
                    "energy, and the timing-jitter budget of every switch.  For every "
                    "case, the frozen-plan residual of the certified coupled optimum "
                    "beside IMSC's; for a case with fewer actuators than modes "
                    "(two_mass), the coupled time-optimal plan and its stiffness "
                    "sensitivity; for a lattice with --parameter stiffness|mass|tension, "
                    "the +-5 %% perturbations checked by physical simulation and a Monte "
                    "Carlo on Dask; for a modal (Nastran) case, every frequency "
                    "perturbed by +-PERTURBATION.",
        epilog="examples:\n  imsc-opt sensitivity ch6\n"
               "  imsc-opt sensitivity free --parameter x0 --json\n"
               "  imsc-opt sensitivity beam --plot out/\n"
               "  imsc-opt sensitivity ch6 --parameter stiffness --draws 1000\n"
               "  imsc-opt sensitivity two_mass",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None, help="case name or file (default ch6)")
    p.add_argument("--parameter", default=None,
                   choices=("omega", "bound", "x0", "T", *STRUCTURE_PARAMETERS),
                   help="show the derivatives with respect to this parameter only; "
                        "stiffness, mass or tension: perturb the lattice")
    p.add_argument("--draws", type=int, default=1000,
                   help="Monte Carlo draws of a structure parameter (default 1000)")
    p.add_argument("--spread", type=float, default=0.05,
                   help="Monte Carlo half-width of every drawn relative perturbation "
                        "(default 0.05)")
    p.add_argument("--perturbation", type=float, default=PERTURBATION,
                   help="largest relative frequency error of the offset-validity scan "
                        f"(default {PERTURBATION:g}; below 1)")
    p.add_argument("--level", type=float, default=LEVEL,
                   help=f"residual energy fraction of the tolerance tables (default "
                        f"{LEVEL:g})")
    p.add_argument("--near", type=float, default=NEAR,
                   help="relative distance to a structure change below which a derivative "
                        f"is flagged (default {NEAR:g})")
    p.add_argument("--plot", metavar="DIR", help="write the figures as PNG")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args) -> int:
    from imsc_opt.case import ImscNotApplicable
    from imsc_opt.cases import load_case
    from imsc_opt.minfuel.synthesis import design_case
    from imsc_opt.sensitivity import PARAMETER_GROUPS, PARAMETERS, plan_sensitivity

    if not (np.isfinite(args.perturbation) and 0 < args.perturbation < 1):
        raise InputError("--perturbation", "a relative perturbation in (0, 1) (100 % or "
                         "more is no perturbation)", args.perturbation)
    if not (np.isfinite(args.level) and 0 < args.level < 1):
        raise InputError("--level", "a residual energy fraction in (0, 1)", args.level)
    if not (np.isfinite(args.near) and 0 < args.near < 1):
        raise InputError("--near", "a relative distance in (0, 1)", args.near)
    wire.check_options(args)
    if args.plot is not None:
        from imsc_opt.report.sensitivity_figures import check_plot_dir

        check_plot_dir(args.plot)
    progress = wire.Progress(args.quiet or args.json)
    case = load_case(args.case)
    structural = args.parameter in STRUCTURE_PARAMETERS
    if structural and case.is_modal:
        from imsc_opt.sensitivity.structure_perturb import _lattice_case

        _lattice_case(case, "--parameter")
    try:
        design = design_case(case)
    except ImscNotApplicable as e:
        return _coupled_only(args, case, e, progress)
    live = [p for p in design.plans if p.exists and np.any(np.asarray(p.x0) != 0)]
    if not live:
        raise InputError("CASE", "a case with an excited controlled mode (nothing to "
                         "differentiate)", design.case)
    if structural:
        params = ()
    else:
        params = PARAMETER_GROUPS[args.parameter] if args.parameter else PARAMETERS
    if args.parameter == "omega" and not any(p.omega > 0 for p in live):
        raise InputError("--parameter", "a parameter the case has: its excited controlled "
                         "modes are rigid (omega has no meaning)", "omega")
    res = plan_sensitivity(design=design, parameters=params, near=args.near,
                           level=args.level, perturbation=args.perturbation)
    extra = {}
    if structural:
        extra.update(wire.structure_results(case, args.parameter, args, progress))
    elif case.is_modal and args.parameter in (None, "omega"):
        extra.update(wire.frequency_results(case, args.perturbation, progress))
    extra.update(wire.coupled_results(case, args.parameter, progress, False))
    figures = []
    if args.plot is not None:
        from imsc_opt.report.sensitivity_figures import sensitivity_figures

        figures = [str(p) for p in sensitivity_figures(res, design, args.plot)]
        figures += [str(p) for p in wire.extra_figures(extra, args.plot)]
    status = wire.CHECK_FAILED if wire.failed_checks(extra) else 0
    if args.json:
        out = res.to_dict()
        out.update(wire.to_json(extra))
        out["figures"] = figures
        print_json(out)
        return status
    print(res.verdict())
    _print_tables(res)
    wire.print_results(extra)
    for f in figures:
        print(f"wrote {f}")
    return status


def _coupled_only(args, case, why, progress) -> int:
    """A case IMSC does not apply to: the one line, then its coupled results."""
    extra = wire.coupled_results(case, args.parameter, progress, True)
    figures = ([str(p) for p in wire.extra_figures(extra, args.plot)]
               if args.plot is not None else [])
    if args.json:
        out = {"schema": schema_name("sensitivity"), "case": case.name,
               "verdict": why.short, "imsc": str(why), "modes": []}
        out.update(wire.to_json(extra))
        out["figures"] = figures
        print_json(out)
        return 0
    print(str(why))
    wire.print_results(extra)
    for f in figures:
        print(f"wrote {f}")
    return 0


def _print_tables(res) -> None:
    rows = []
    for m in res.modes:
        t = m.tolerance
        if t is None:
            continue
        rows.append([m.sensitivity.mode, fmt(m.sensitivity.omega), fmt(100 * t.minus, 4),
                     fmt(100 * t.plus, 4), fmt(100 * m.validity[0], 3),
                     fmt(100 * m.validity[1], 3)])
    print(f"\ntolerated frequency error ({100 * res.level:g} % of the initial modal "
          f"energy left; switches frozen; horizon {fmt(res.horizon)} s)")
    print(format_table(["mode", "omega (rad/s)", "eps- (%)", "eps+ (%)",
                        "1st order ok to (%)", "2nd order ok to (%)"], rows,
                       ">>>>>>"))
    rows = []
    for m in res.modes:
        s = m.sensitivity
        if s.degenerate:
            rows.append([s.mode, "-", "-", "-", "-", s.degenerate])
            continue
        for d in s.derivatives:
            if d.flagged:
                rows.append([s.mode, d.parameter, "flagged", "-", "-",
                             f"{d.boundary} at distance {fmt(d.distance, 3)}"])
                continue
            big = int(np.argmax(np.abs(d.edges))) if d.edges else 0
            rows.append([s.mode, d.parameter, fmt(d.fuel), fmt(d.final_time),
                         fmt(d.edges[big]) if d.edges else "-",
                         f"switch {big + 1} of {len(d.edges)}"])
    print("\nderivatives (per unit of the parameter: rad/s, modal force, modal "
          "displacement or velocity, s)")
    print(format_table(["mode", "parameter", "d fuel", "d t_f (s)", "largest d t_i (s)",
                        "note"], rows, ">>>>><"))
    rows = []
    for m in res.modes:
        j = m.tightest_jitter
        if j is None:
            continue
        rows.append([m.sensitivity.mode, len(m.jitter), fmt(j.time), fmt(j.rate, 4),
                     fmt(min(j.late, j.early), 4)])
    print("\ntiming jitter (one switch moved, the others frozen): the tightest switch")
    print(format_table(["mode", "switches", "switch (s)", "E/E0 per s^2", "dt for level (s)"],
                       rows, ">>>>>"))
