"""``imsc-opt minfuel``: closed-form minimum-fuel modal control (Ch. V, App. B-D).

One mode (``--omega W --x0 X1 X2 --bound N [--horizon T | --strokes n]``), a whole case
(``imsc-opt minfuel [CASE] [--bound M] [--horizon T]``: per-mode plans, synthesised
actuator forces, fuel, peak force ratios), or the report reproduction
(``--table-6-2``, ``--compare-lqr``).
"""

from __future__ import annotations

import argparse
import re

import numpy as np

from imsc_opt.cli.dof_args import add_dof_arguments, dof_case
from imsc_opt.cli.output import fmt, format_table, print_json, stage
from imsc_opt.errors import InputError

EPILOG = """examples:
  imsc-opt minfuel --omega 0 --x0 1 0 --bound 1 --horizon 5       rigid mode, fixed T
  imsc-opt minfuel --omega 0 --x0 -1 1 --bound 1                  rigid mode, free T (R2)
  imsc-opt minfuel --omega 3 --x0 -0.5 0.2 --bound 1 --horizon 4 --json
  imsc-opt minfuel --omega 3 --x0 0 0.2 --bound 1 --strokes 3     the report's n_c plans
  imsc-opt minfuel --omega 3 --x0 0 0.2 --bound 1 --fuel-margin 0.01   within 1 % of r0 w
  imsc-opt minfuel ch6 --bound 180 --json                         whole case, T = 5 s
  imsc-opt minfuel --table-6-2                                    Table 6.2 inverted
  imsc-opt minfuel --compare-lqr                                  fuel against the LQR design
"""


#: units of the --json outputs' numbers by kind (:func:`imsc_opt.formatting.with_schema`);
#: a mode's bound, fuel and state are in the units of its --bound and --x0
UNITS = {
    "minfuel_mode": {"omega": "rad/s", "x0": "modal state", "bound": "bound",
                     "horizon": "s", "fuel": "bound s", "infimum_fuel": "bound s",
                     "final_time": "s", "minimum_time": "s", "strokes": "count",
                     "arcs[].start": "s", "arcs[].end": "s", "arcs[].level": "bound",
                     "switch_times": "s", "final_state": "modal state",
                     "terminal_error": "modal state", "audit.fuel_lower_bound": "bound s"},
    "minfuel_case": {"horizon": "s", "actuator_bound": "lbf", "bounds.weights": "-",
                     "bounds.Nhat": "modal force", "bounds.norm1_C": "modal force / lbf",
                     "bounds.norm1_Cinv": "lbf / modal force", "bounds.cond1": "-",
                     "bounds.sum_bound": "lbf", "minimum_time": "s",
                     "modes[].fuel": "modal force s", "modes[].final_time": "s",
                     "actuators.times": "s", "actuators.forces": "lbf",
                     "actuators.fuel": "lbf s", "actuators.peak_force": "lbf",
                     "actuators.peak_ratio": "-", "fuel": "lbf s",
                     "modal_fuel": "modal force s", "infimum_modal_fuel": "modal force s",
                     "max_sum_force": "lbf", "max_terminal_error": "modal state",
                     "audit.fuel_lower_bound": "lbf s"},
    "minfuel_table_6_2": {"rows[].actuator_bound": "lbf", "rows[].omega": "rad/s",
                          "rows[].final_time": "s", "rows[].exact_bound": "modal force",
                          "rows[].exact_cinv_norm": "lbf / modal force",
                          "report_common_cinv_norm": "lbf / modal force",
                          "exact_common_cinv_norm": "lbf / modal force",
                          "outliers": "(case, mode) indices"},
    "minfuel_compare_lqr": {"lqr_fuel": "lbf s", "lqr_fuel_undamped": "lbf s",
                            "lqr_modal_fuel": "modal force s",
                            "lqr_modal_fuel_undamped": "modal force s", "lqr_horizon": "s",
                            "rows[].bound": "lbf", "rows[].horizon": "s",
                            "rows[].fuel": "lbf s", "rows[].modal_fuel": "modal force s",
                            "rows[].saving": "-", "rows[].peak_ratio": "-"},
}


def register(sub) -> None:
    p = sub.add_parser(
        "minfuel", help="closed-form minimum-fuel modal plans (Ch. V) for a mode or a case",
        description="Minimum-fuel bang-off-bang control of a rigid (--omega 0) or elastic "
                    "mode, exactly propagated; or the simultaneous-arrival design of a case "
                    "with modal bounds (5.23) and actuator forces F = C^-1 N (2.75).",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None, help="case (default ch6) when no --omega")
    p.add_argument("--omega", type=float, help="natural frequency (rad/s); 0 = rigid-body mode")
    p.add_argument("--x0", nargs=2, type=float, metavar=("XI", "XI_DOT"),
                   help="initial modal state xi(0), xi'(0)")
    p.add_argument("--bound", help="control bound Nhat (one mode) or actuator bound(s) M "
                                   "(case: one value or comma-separated per actuator; "
                                   "default: the case's [actuators] bounds)")
    p.add_argument("--horizon", help="final time T (s); one mode: omitted = free final "
                                     "time; case: a number, 'min' (largest modal minimum "
                                     "time) or 'case' (default: the case's [minfuel] "
                                     "horizon, raised to the largest modal minimum "
                                     "time; 0 = that time)")
    p.add_argument("--strokes", type=int, help="elastic mode: the plan with exactly this "
                                               "many strokes (Table 6.2's n_c), at rest at "
                                               "the end of its last stroke")
    p.add_argument("--fuel-margin", type=float, metavar="EPS",
                   help="elastic mode, free final time: the fewest strokes whose fuel is at "
                        "most (1 + EPS) r0 w, the infimum (5.97) (Figs. 5.9, 5.10)")
    p.add_argument("--table-6-2", dest="table62", action="store_true",
                   help="invert Table 6.2 row by row and list its inconsistencies")
    p.add_argument("--compare-lqr", dest="compare", action="store_true",
                   help="fuel of the minimum-fuel designs (M = 100, 180, 200) against LQR")
    p.add_argument("--plot", metavar="DIR",
                   help="write the figures (PNG in DIR): the bang-off-bang plan N(t) and "
                        "the state-plane trajectory, of the mode or of each controlled "
                        "mode of the case")
    add_dof_arguments(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    # argparse reads "-1e-12" as an option (its negative-number pattern has no exponent):
    # accept every float spelling, so --x0 0 -1.5e-12 is a number
    p._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")
    p.set_defaults(func=run)


def _float(name: str, text) -> float:
    try:
        return float(text)
    except (TypeError, ValueError) as exc:
        raise InputError(name, "a number", text) from exc


def mode_report(omega: float, x0, bound: float, horizon=None, strokes=None,
                plot_dir=None) -> dict:
    """The data of ``imsc-opt minfuel --omega ...``: the plan as a dict (see ``Plan``) with
    its ``audit`` (:func:`imsc_opt.minfuel.audit.audit_plan`); raises
    :class:`~imsc_opt.errors.CertificationError` when the audit fails.  ``plot_dir``:
    write the plan's figures there (:func:`imsc_opt.report.cli_figures.minfuel_figures`;
    their paths under ``figures``)."""
    from imsc_opt.minfuel.audit import certified_plan

    _check_plot(plot_dir)
    plan, audit = certified_plan(omega, x0, bound, horizon, strokes)
    out = {**plan.to_dict(), "audit": audit.to_dict()}
    if plot_dir is not None and plan.exists:
        from imsc_opt.report.cli_figures import minfuel_figures

        label = f"omega = {omega:g} rad/s, bound {bound:g}"
        out["figures"] = [str(p) for p in minfuel_figures(plot_dir, [plan], [label],
                                                           horizon)]
    return out


def _check_plot(plot_dir) -> None:
    if plot_dir is not None:
        from imsc_opt.report.cli_figures import MINFUEL_FIGURES, check_figure_dir

        check_figure_dir(plot_dir, MINFUEL_FIGURES)  # before any work


def case_report(case=None, bound=None, horizon="case", plot_dir=None) -> dict:
    """The data of ``imsc-opt minfuel CASE``: modal bounds, plans, actuator forces, fuel,
    and the ``audit`` of all of them (:func:`imsc_opt.minfuel.audit.audit_design`); raises
    :class:`~imsc_opt.errors.CertificationError` when the audit fails.  ``bound=None``
    and ``horizon="case"`` take the case's actuator bounds and ``[minfuel] horizon``."""
    from imsc_opt.minfuel.audit import audit_design, require
    from imsc_opt.minfuel.synthesis import design_case

    _check_plot(plot_dir)
    d = design_case(case, bound=bound, horizon=horizon)
    audit = require(audit_design(d), f"case {d.case}")
    b, s = d.bounds, d.synthesis
    modes = []
    for r, p in enumerate(d.plans):
        m = p.to_dict()
        m.update(mode=r + 1, Nhat=float(b.Nhat[r]), weight=float(b.weights[r]),
                 audit=audit.modes[r].to_dict())
        modes.append(m)
    aud = audit.to_dict()
    aud.pop("modes")
    figures = None
    if plot_dir is not None:
        from imsc_opt.report.cli_figures import minfuel_figures

        moving = [r for r, p in enumerate(d.plans) if p.exists and p.levels.size]
        figures = [str(p) for p in minfuel_figures(
            plot_dir, [d.plans[r] for r in moving],
            [f"mode {r + 1}, {d.plans[r].omega:.4g} rad/s" for r in moving], d.horizon,
            force_unit="modal force", state_unit="modal displacement")]
    return {**({"figures": figures} if figures else {}),
        "case": d.case, "horizon": d.horizon, "actuator_bound": [float(v) for v in b.M],
        "bounds": {"weights": b.weights, "Nhat": b.Nhat, "norm1_C": b.norm1_C,
                   "norm1_Cinv": b.norm1_Cinv, "cond1": b.cond1, "modal_sum_bound": b.total,
                   "sum_bound": b.sum_bound, "report_sum_bound_5_21": b.report_sum_bound},
        "minimum_time": d.minimum_time, "modes": modes,
        "actuators": {"times": s.times, "forces": s.actuator_force, "fuel": s.actuator_fuel,
                      "peak_force": s.peak_force, "peak_ratio": s.peak_ratio,
                      "within_bounds": s.within_bounds},
        "fuel": d.fuel, "modal_fuel": d.modal_fuel, "infimum_modal_fuel": d.infimum_fuel,
        "max_sum_force": s.max_sum_force, "sum_bound_holds": s.sum_bound_holds,
        "all_within_bounds": s.all_within_bounds,
        "max_terminal_error": d.max_terminal_error, "audit": aud,
    }


def table_report() -> dict:
    from imsc_opt.minfuel.reproduce import reproduce_table_6_2

    return reproduce_table_6_2().to_dict()


def compare_report(case=None) -> dict:
    from imsc_opt.minfuel.reproduce import compare_with_lqr, report_data_modal_comparison

    out = compare_with_lqr(case, horizons=("case", 3.0, 1.0)).to_dict()
    out["report_data"] = report_data_modal_comparison()
    return out


def run(args) -> int:
    if args.table62 or args.compare:
        if args.omega is not None or args.x0 is not None:
            raise InputError("--table-6-2/--compare-lqr", "no --omega or --x0")
        if args.plot is not None:
            raise InputError("--plot", "a mode or a case (no figures of --table-6-2 or "
                                       "--compare-lqr)", args.plot)
        if args.compare:
            stage(args, "minimum-fuel designs against the LQR design ...")
        rep = table_report() if args.table62 else compare_report(args.case)
        if args.json:
            kind = "minfuel_table_6_2" if args.table62 else "minfuel_compare_lqr"
            print_json(rep, kind=kind, units=UNITS[kind])
        elif args.table62:
            _print_table(rep)
        else:
            _print_compare(rep)
        return 0
    if args.omega is not None:
        if args.case is not None:
            raise InputError("CASE", "no case together with --omega")
        if args.actuator_dofs is not None or args.impulse_dof is not None:
            raise InputError("--actuator-dofs/--impulse-dof", "a case, not --omega")
        if args.x0 is None:
            raise InputError("--x0", "the initial state XI XI_DOT with --omega")
        if args.bound is None:
            raise InputError("--bound", "the control bound Nhat with --omega")
        horizon = None if args.horizon is None else _float("--horizon", args.horizon)
        bound = _float("--bound", args.bound)
        strokes = args.strokes
        if args.fuel_margin is not None:
            if strokes is not None or horizon is not None or args.omega == 0:
                raise InputError("--fuel-margin", "an elastic mode without --horizon/--strokes")
            from imsc_opt.minfuel.elastic import strokes_for_fuel

            strokes = strokes_for_fuel(args.x0, args.omega, bound, args.fuel_margin) or None
        rep = mode_report(args.omega, args.x0, bound, horizon, strokes, args.plot)
        if args.json:
            print_json(rep, kind="minfuel_mode", units=UNITS["minfuel_mode"])
        else:
            _print_mode(rep)
            _print_figures(rep, args.plot)
        return 0
    if args.x0 is not None or args.strokes is not None:
        raise InputError("--x0/--strokes", "to be used with --omega (a case has its own state)")
    bound = None                      # the case's actuator bounds unless given
    if args.bound is not None:
        try:
            vals = [float(v) for v in args.bound.split(",") if v.strip()]
        except ValueError as exc:
            raise InputError("--bound", "a number or comma-separated numbers", args.bound) from exc
        if not vals:
            raise InputError("--bound", "a number or comma-separated numbers", args.bound)
        bound = vals[0] if len(vals) == 1 else vals
    horizon = args.horizon or "case"  # the case's [minfuel] horizon unless given
    if horizon == "min":
        horizon = None
    elif horizon != "case":
        horizon = _float("--horizon", horizon)
    case = args.case
    case = dof_case(case, args.actuator_dofs, args.impulse_dof)
    rep = case_report(case, bound, horizon, args.plot)
    if args.json:
        print_json(rep, kind="minfuel_case", units=UNITS["minfuel_case"])
    else:
        _print_case(rep)
        _print_figures(rep, args.plot)
    return 0


def _print_figures(rep: dict, plot_dir) -> None:
    for f in rep.get("figures", []):
        print(f"wrote {f}")
    if plot_dir is not None and not rep.get("figures"):
        print(f"no figures written to {plot_dir}: no plan moves (no minimum, or every mode "
              "already at rest)")


def verdict(rep: dict, kind: str) -> str:
    """The one-line answer of ``imsc-opt minfuel``, from the report's own numbers.

    ``kind`` is ``"mode"``, ``"case"``, ``"table"`` (``--table-6-2``) or ``"compare"``
    (``--compare-lqr``).
    """
    if kind == "mode":
        if not rep["exists"]:
            return f"no minimum-fuel plan ({rep['kind']}): {rep['message']}"
        audit = "audit passed" if rep["audit"]["passed"] else "audit FAILED"
        return (f"minimum fuel {fmt(rep['fuel'])} (infimum {fmt(rep['infimum_fuel'])}), at "
                f"rest at {fmt(rep['final_time'])} s in {len(rep['arcs'])} arcs; {audit}")
    if kind == "case":
        ok = "every |F_i| <= M_i" if rep["all_within_bounds"] else "some |F_i| > M_i"
        audit = "audit passed" if rep["audit"]["passed"] else "audit FAILED"
        return (f"IMSC minimum-fuel design of {rep['case']}: actuator fuel "
                f"{fmt(rep['fuel'])} lbf s over {fmt(rep['horizon'])} s, {ok}; {audit}")
    if kind == "table":
        bad = sum(1 for r in rep["rows"]
                  if r["exact_bound"] is None or not np.isfinite(r["exact_bound"]))
        return (f"Table 6.2 inverted row by row: {len(rep['rows'])} rows, {bad} with no "
                f"bound at the printed n_c and t_f, {len(rep['findings'])} findings")
    best = max(rep["rows"], key=lambda r: r["saving"])
    word = "saves" if best["saving"] >= 0 else "spends"
    return (f"against LQR ({fmt(rep['lqr_fuel'])} lbf s over {fmt(rep['lqr_horizon'])} s) the "
            f"best minimum-fuel design (M = {fmt(best['bound'])} lbf, T = "
            f"{fmt(best['horizon'])} s) {word} {100 * abs(best['saving']):.1f} % "
            f"{'of' if best['saving'] >= 0 else 'more'} actuator fuel")


def _print_mode(rep: dict) -> None:
    print(verdict(rep, "mode"))
    print(f"{rep['kind']}")
    if not rep["exists"]:
        print(f"no minimum: {rep['message']}")
        print(f"infimum fuel {fmt(rep['infimum_fuel'])}, minimum time "
              f"{fmt(rep['minimum_time'])} s")
        return
    if rep["message"]:
        print(rep["message"])
    print(f"fuel {fmt(rep['fuel'])} (infimum {fmt(rep['infimum_fuel'])}), at rest at "
          f"{fmt(rep['final_time'])} s (minimum time {fmt(rep['minimum_time'])} s), "
          f"terminal error {fmt(rep['terminal_error'])}")
    _print_audit(rep["audit"])
    rows = [[k + 1, fmt(a["start"]), fmt(a["end"]), fmt(a["level"])]
            for k, a in enumerate(rep["arcs"])]
    if rows:
        print(format_table(["arc", "start (s)", "end (s)", "level (of the bound)"], rows,
                           ">>>>"))


def _print_audit(a: dict) -> None:
    terr = a["terminal_error_relative"]
    print(f"audit: {'passed' if a['passed'] else 'FAILED'} (exactly propagated: terminal "
          f"error {fmt(terr)} of the initial state <= {fmt(a.get('tolerance', 1e-9))}; "
          f"fuel >= proven lower bound {fmt(a['fuel_lower_bound'])})")


def _print_case(rep: dict) -> None:
    b = rep["bounds"]
    print(verdict(rep, "case"))
    print(f"case {rep['case']}: common final time {fmt(rep['horizon'])} s; ||C||_1 = "
          f"{fmt(b['norm1_C'])}, ||C^-1||_1 = {fmt(b['norm1_Cinv'])}, cond_1 = "
          f"{fmt(b['cond1'])}")
    rows = [[m["mode"], fmt(m["omega"]), fmt(m["weight"]), fmt(m["Nhat"]), m["strokes"],
             fmt(m["fuel"]), fmt(m["infimum_fuel"]), fmt(m["final_time"]),
             fmt(m["terminal_error"])] for m in rep["modes"]]
    print(format_table(["mode", "omega (rad/s)", "a_r (-)", "Nhat (modal force)", "strokes",
                        "fuel (modal force s)", "infimum (modal force s)", "rest at (s)",
                        "term.err (-)"],
                       rows, ">" * 9))
    a = rep["actuators"]
    rows = [[i + 1, fmt(float(a["peak_force"][i])), fmt(float(a["peak_ratio"][i])),
             "yes" if a["within_bounds"][i] else "NO", fmt(float(a["fuel"][i]))]
            for i in range(len(a["fuel"]))]
    print(format_table(["actuator", "peak |F| (lbf)", "peak/M (-)", "|F|<=M",
                        "fuel (lbf s)"], rows, ">>>>>"))
    print(f"actuator fuel {fmt(rep['fuel'])} (modal {fmt(rep['modal_fuel'])}, modal infimum "
          f"{fmt(rep['infimum_modal_fuel'])}); max sum |F_i| {fmt(rep['max_sum_force'])} <= "
          f"{fmt(b['sum_bound'])}: {'yes' if rep['sum_bound_holds'] else 'NO'}; every "
          f"|F_i| <= M_i: {'yes' if rep['all_within_bounds'] else 'NO'}")
    a = rep["audit"]
    print(f"audit: {'passed' if a['passed'] else 'FAILED'} (every modal plan exactly "
          f"propagated, largest terminal error {fmt(a['terminal_error_relative'])} of its "
          f"initial state; actuator claims recomputed from F = C^-1 N; fuel >= proven "
          f"lower bound {fmt(a['fuel_lower_bound'])})")


def _print_table(rep: dict) -> None:
    print(verdict(rep, "table"))
    rows = []
    for r in rep["rows"]:
        rows.append([r["case"], r["mode"], fmt(r["actuator_bound"]), r["strokes"],
                     fmt(r["final_time"]), fmt(r["exact_bound"]),
                     "-".join(fmt(v, 4) for v in r["exact_cinv_norm"]),
                     fmt(r["report_bound"]),
                     "-".join(fmt(v, 4) for v in r["report_cinv_norm"]),
                     fmt(r["report_plan_residual"]), fmt(r["predicted_final_time"])])
    print(format_table(["case", "mode", "M (lbf)", "n_c", "t_f (s)", "Nhat exact (modal)",
                        "||C^-1|| exact (-)", "Nhat (5.107) (modal)", "||C^-1|| (5.107) (-)",
                        "resid (-)", "t_f pred (s)"], rows, ">" * 11))
    for f in rep["findings"]:
        print(f"- {f}")


def _print_compare(rep: dict) -> None:
    print(verdict(rep, "compare"))
    print(f"LQR ({rep['case']}, {fmt(rep['lqr_horizon'])} s): actuator fuel "
          f"{fmt(rep['lqr_fuel'])} (undamped plant {fmt(rep['lqr_fuel_undamped'])}), modal "
          f"fuel {fmt(rep['lqr_modal_fuel'])} (undamped {fmt(rep['lqr_modal_fuel_undamped'])})")
    rows = [[fmt(r["bound"]), fmt(r["horizon"]), fmt(r["fuel"]),
             f"{100 * r['saving']:+.1f}%", f"{100 * r['saving_undamped']:+.1f}%",
             fmt(r["modal_fuel"]), f"{100 * r['modal_saving']:+.1f}%",
             f"{100 * r['modal_saving_undamped']:+.1f}%",
             fmt(float(np.max(r["peak_ratio"])))] for r in rep["rows"]]
    print(format_table(["M (lbf)", "T (s)", "fuel (lbf s)", "saving", "vs undamped",
                        "modal fuel (modal force s)", "modal saving", "vs undamped",
                        "max peak/M (-)"], rows, ">" * 9))
    print("saving = 1 - fuel / LQR fuel (actuator fuel int sum |F_i| dt; modal: int sum |N_r| dt)")
    rd = rep["report_data"]
    print(f"published modal data (Tables 6.1, 6.2; no C, modal fuel only): LQR "
          f"{fmt(rd['lqr_modal_fuel']['damped'])} (undamped "
          f"{fmt(rd['lqr_modal_fuel']['undamped'])}) over {fmt(rd['horizon'])} s")
    for c in rd["cases"]:
        print(f"  case {c['case']} (M = {fmt(c['actuator_bound'])}): minimum-fuel modal fuel "
              f"{fmt(c['modal_fuel'])}, saving {100 * c['saving_vs_damped']:+.1f}% "
              f"({100 * c['saving_vs_undamped']:+.1f}% vs undamped)")
