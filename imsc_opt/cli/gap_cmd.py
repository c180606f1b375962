"""``imsc-opt gap``: the closed-form IMSC design against the certified global optimum."""

from __future__ import annotations

import argparse
import sys

from imsc_opt.cli.dof_args import add_dof_arguments, dof_case
from imsc_opt.cli.output import fmt, format_table, print_json


def register(sub) -> None:
    p = sub.add_parser(
        "gap", help="optimality gap of the modal decomposition, with certificates",
        description="Minimum fuel of the IMSC design (modal closed forms, forces F = C^-1 N) "
                    "against the global coupled optimum (LP transcription refined by "
                    "switch-time optimisation, certified by weak duality), the norm-one "
                    "bounds (5.11-5.15), the LQR design's fuel, and the global problem with "
                    "the residual modes also at rest.",
        epilog="examples:\n  imsc-opt gap\n  imsc-opt gap ch6 --bound 180 --json\n"
               "  imsc-opt gap free --curve 6\n  imsc-opt gap ch6 --method auto --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None, help="case (default ch6)")
    p.add_argument("--bound", help="actuator bound(s) M_i: one value or one per actuator "
                                   "(default: the case's)")
    p.add_argument("--horizon", default="case",
                   help="common final time T (s), 'case' (default: the case's [minfuel] "
                        "horizon, or the largest modal minimum time if longer) or 'min'")
    p.add_argument("--steps", type=int, default=2000, help="LP steps before refinement")
    p.add_argument("--method", choices=("lp", "dual", "auto"), default="lp",
                   help="path to the certified global optimum: 'lp' (default: LP on "
                        "--steps, switch-time refinement by IPOPT), 'dual' (coarse LP, "
                        "Newton on the switching structure and multiplier, certified "
                        "within 1e-9; exit 3 if it does not certify), 'auto' (dual, "
                        "falling back to lp)")
    p.add_argument("--curve", type=int, default=0, metavar="N",
                   help="also the fuel-versus-final-time curve at N horizons")
    add_dof_arguments(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def gap_report(case=None, bound=None, horizon="case", steps: int = 2000,
               curve: int = 0, announce=None, method: str = "lp",
               actuator_dofs: str | None = None, impulse_dof: str | None = None) -> dict:
    """The data of ``imsc-opt gap`` (the library call behind the CLI); ``announce()`` is
    called once the inputs are validated, before the solves; ``actuator_dofs`` and
    ``impulse_dof`` as the flags (:mod:`imsc_opt.cli.dof_args`)."""
    import numpy as np

    from imsc_opt.errors import InputError
    from imsc_opt.gap import fuel_versus_time, optimality_gap

    if isinstance(bound, str):
        try:
            bound = [float(b) for b in bound.split(",")]
        except ValueError as exc:
            raise InputError("--bound", "comma-separated numbers", bound) from exc
    if isinstance(horizon, str) and horizon not in ("case", "min"):
        try:
            horizon = float(horizon)
        except ValueError as exc:
            raise InputError("--horizon", "a number, 'case' or 'min'", horizon) from exc
    if horizon == "min":
        horizon = None
    if method not in ("lp", "dual", "auto"):
        raise InputError("--method", "lp, dual or auto", method)
    if not isinstance(steps, int) or steps < 10:
        raise InputError("--steps", "a whole number >= 10", steps)
    from imsc_opt import budget
    from imsc_opt.cases import Case, load_case

    c = case if isinstance(case, Case) else load_case(case)  # the largest LP: every mode
    c = dof_case(c, actuator_dofs, impulse_dof)
    budget.check_lp("--steps", steps, 2 * c.n_modes, c.controlled_modes)
    budget.check_count("--curve", curve, "curve horizons")
    if curve and curve < 2:
        raise InputError("--curve", "0 (no curve) or at least 2 horizons", curve)
    g = optimality_gap(c, bound=bound, horizon=horizon, steps=steps, method=method,
                       announce=announce)
    out = {k: getattr(g, k) for k in (
        "case", "horizon", "bounds", "J_modal", "J_imsc", "J_global", "J_global_lower",
        "certificate_gap", "certified", "lower_bound", "upper_bound", "ratio", "max_force_ratio",
        "individual_bounds_hold", "J_lqr", "J_global_all_modes", "all_modes_message")}
    glob = g.global_optimum
    out["terminal_error"] = glob.terminal_error
    out["global"] = {"lp_fuel": glob.lp_fuel, "steps": glob.steps, "solver": glob.solver,
                     "terminal_error": glob.terminal_error, "residual": glob.residual,
                     "correction_fuel": glob.correction_fuel, "source": glob.source,
                     "method": glob.method, "fallback": glob.fallback,
                     "seconds": glob.seconds}
    if curve:
        base = fuel_versus_time(c, bound=bound, steps=min(steps, 1000))
        t_min = base["imsc_minimum_time"]
        Ts = np.linspace(t_min, max(3 * t_min, g.horizon), curve)
        out["curve"] = fuel_versus_time(c, bound=bound, horizons=Ts,
                                        steps=min(steps, 1000))
    return out


def run(args) -> int:
    def announce():
        how = {"lp": "LP, switch-time refinement, certificate",
               "dual": "dual path: coarse LP, switching Newton, certificate",
               "auto": "dual path, falling back to LP and refinement"}[args.method]
        print(f"solving the global problem ({how}) ...", file=sys.stderr, flush=True)

    rep = gap_report(args.case, args.bound, args.horizon, args.steps, args.curve, announce,
                     args.method, args.actuator_dofs, args.impulse_dof)
    if args.json:
        print_json(rep)
        return 0
    print(f"case {rep['case']}, T = {rep['horizon']:.6g} s, M = "
          f"{', '.join(f'{b:g}' for b in sorted(set(rep['bounds'])))} lbf")
    rows = [["J_modal (sum of modal closed-form fuels)", fmt(rep["J_modal"])],
            ["J_imsc (actuator fuel of F = C^-1 N)", fmt(rep["J_imsc"])],
            ["J_global (certified upper)", fmt(rep["J_global"], 10)],
            ["J_global_lower (weak duality)", fmt(rep["J_global_lower"], 10)],
            ["certificate width (relative)", fmt(rep["certificate_gap"], 2)],
            ["terminal error of the upper-bound plan", fmt(rep["terminal_error"], 2)],
            ["certified by", rep["global"]["method"] + (" (dual fell back)"
                                                        if rep["global"]["fallback"] else "")],
            ["norm-one lower bound sum L_r / ||C||_1", fmt(rep["lower_bound"])],
            ["norm-one upper bound ||C^-1||_1 J_modal", fmt(rep["upper_bound"])],
            ["ratio J_imsc / J_global", fmt(rep["ratio"], 4)],
            ["max |F_i| / M_i of IMSC", fmt(rep["max_force_ratio"], 4)],
            ["every |F_i| <= M_i", "yes" if rep["individual_bounds_hold"] else "NO"],
            ["LQR design's fuel", fmt(rep["J_lqr"])],
            ["global, residual modes also at rest", fmt(rep["J_global_all_modes"])]]
    print(format_table(["quantity", "value (lbf s)"], rows, "<>"))
    if "curve" in rep:
        print("\nfuel versus final time (LP values):")
        crow = [[fmt(r["horizon"], 4), fmt(r["J_imsc"]), fmt(r["J_global_lp"]),
                 r["note"][:60]] for r in rep["curve"]["rows"]]
        print(format_table(["T (s)", "J_imsc", "J_global", "note"], crow, ">>><"))
    return 0
