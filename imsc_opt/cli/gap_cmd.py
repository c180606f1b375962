"""``imsc-opt gap``: the closed-form IMSC design against the certified global optimum."""

from __future__ import annotations

import argparse
import sys

from imsc_opt.cli.dof_args import add_dof_arguments, dof_case
from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.formatting import gap_verdict

#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"horizon": "s", "bounds": "lbf", "J_modal": "modal force s", "J_imsc": "lbf s",
         "J_global": "lbf s", "J_global_lower": "lbf s", "certificate_gap": "-",
         "lower_bound": "lbf s", "upper_bound": "lbf s", "ratio": "-",
         "max_force_ratio": "-", "J_lqr": "lbf s", "J_global_all_modes": "lbf s",
         "terminal_error": "-", "J_box": "lbf s", "J_box_lower": "lbf s", "box_width": "-",
         "loss_objective": "-", "loss_box": "-", "loss_objective_interval": "-",
         "loss_box_interval": "-", "J_imsc_allocated": "lbf s",
         "bounds_allocated": "modal force", "anatomy_seconds": "s", "global.lp_fuel": "lbf s",
         "global.steps": "count", "global.seconds": "s", "global.correction_fuel": "lbf s",
         "minimum_time": "s", "curve.rows[].horizon": "s", "curve.rows[].J_imsc": "lbf s",
         "curve.rows[].J_global_lp": "lbf s", "basis_ranges[].frequency": "rad/s",
         "basis_ranges[].J_canonical": "lbf s", "basis_ranges[].J_min": "lbf s",
         "basis_ranges[].J_max": "lbf s", "basis_ranges[].angles_min": "rad"}


def register(sub) -> None:
    p = sub.add_parser(
        "gap", help="optimality gap of the modal decomposition, with certificates",
        description="Minimum fuel of the IMSC design (modal closed forms, forces F = C^-1 N) "
                    "against the global coupled optimum (LP transcription refined by "
                    "switch-time optimisation, certified by weak duality), the norm-one "
                    "bounds (5.11-5.15), the LQR design's fuel, and the global problem with "
                    "the residual modes also at rest.",
        epilog="examples:\n  imsc-opt gap\n  imsc-opt gap ch6 --bound 180 --json\n"
               "  imsc-opt gap free --curve 6\n  imsc-opt gap ch6 --method auto --json\n"
               "  imsc-opt gap ch6 --horizon min --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None, help="case (default ch6)")
    p.add_argument("--bound", help="actuator bound(s) M_i: one value or one per actuator "
                                   "(default: the case's)")
    p.add_argument("--horizon", default="case",
                   help="common final time T (s), 'case' (default: the case's [minfuel] "
                        "horizon, or the largest modal minimum time if longer) or 'min' "
                        "(the certified global minimum time of the coupled problem)")
    p.add_argument("--steps", type=int, default=2000, help="LP steps before refinement")
    p.add_argument("--method", choices=("lp", "dual", "auto"), default="lp",
                   help="path to the certified global optimum: 'lp' (default: LP on "
                        "--steps, switch-time refinement by IPOPT), 'dual' (coarse LP, "
                        "Newton on the switching structure and multiplier, certified "
                        "within 1e-9; exit 3 if it does not certify), 'auto' (dual, "
                        "falling back to lp)")
    p.add_argument("--curve", type=int, default=0, metavar="N",
                   help="also the fuel-versus-final-time curve at N horizons")
    p.add_argument("--plot", metavar="DIR",
                   help="write the figures: where the fuel goes (IMSC's and the global "
                        "optimum's actuator forces side by side, each actuator's fuel) and "
                        "the gap's ladder, as PNG in DIR")
    p.add_argument("--no-anatomy", dest="anatomy", action="store_false",
                   help="skip the anatomy (J_box, the losses, the allocated bounds and the "
                        "minimum times; their JSON keys are then null)")
    add_dof_arguments(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


ANATOMY_KEYS = ("J_box", "J_box_lower", "box_width", "box_message", "J_box_certified",
                "loss_certified", "loss_objective",
                "loss_box", "loss_objective_interval", "loss_box_interval",
                "J_imsc_allocated", "bounds_allocated", "allocation", "allocation_message",
                "minimum_time", "anatomy_seconds", "basis_ranges")


def gap_report(case=None, bound=None, horizon="case", steps: int = 2000,
               curve: int = 0, announce=None, method: str = "lp",
               anatomy: bool = True, actuator_dofs: str | None = None,
               impulse_dof: str | None = None, progress=None, plot_dir=None) -> dict:
    """The data of ``imsc-opt gap`` (the library call behind the CLI); ``announce()`` is
    called once the inputs are validated, before the solves; ``progress(line)`` with the
    stages of a long global solve (:func:`imsc_opt.optimum.entry.certified_optimum`);
    ``actuator_dofs`` and ``impulse_dof`` as the flags (:mod:`imsc_opt.cli.dof_args`);
    ``plot_dir``: write the figures of ``--plot`` there
    (:func:`imsc_opt.report.cli_figures.gap_figures`; their paths under ``figures``)."""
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
    at_min = horizon == "min"
    if method not in ("lp", "dual", "auto"):
        raise InputError("--method", "lp, dual or auto", method)
    if not isinstance(steps, int) or steps < 10:
        raise InputError("--steps", "a whole number >= 10", steps)
    if plot_dir is not None:
        from imsc_opt.report.cli_figures import GAP_FIGURES, check_figure_dir

        if at_min:
            raise InputError("--plot", "a horizon other than 'min' (the figures are of "
                                       "the gap at a fixed horizon)", plot_dir)
        check_figure_dir(plot_dir, GAP_FIGURES)  # before any work
    from imsc_opt import budget
    from imsc_opt.cases import Case, load_case

    c = case if isinstance(case, Case) else load_case(case)  # the largest LP: every mode
    c = dof_case(c, actuator_dofs, impulse_dof)
    budget.check_lp("--steps", steps, 2 * c.n_modes, c.controlled_modes)
    budget.check_count("--curve", curve, "curve horizons")
    if curve and curve < 2:
        raise InputError("--curve", "0 (no curve) or at least 2 horizons", curve)
    if c.coupled_only and c.n_actuators < c.controlled_modes:
        return coupled_report(c, bound, horizon, steps, method, announce, progress)
    if at_min:
        from imsc_opt.anatomy.ladder import gap_at_minimum_time

        return gap_at_minimum_time(c, bound, steps, announce)
    g = optimality_gap(c, bound=bound, horizon=horizon, steps=steps, method=method,
                       announce=announce, progress=progress, anatomy=anatomy)
    out = {k: getattr(g, k) for k in (
        "case", "horizon", "bounds", "J_modal", "J_imsc", "J_global", "J_global_lower",
        "certificate_gap", "certified", "lower_bound", "upper_bound", "ratio", "max_force_ratio",
        "individual_bounds_hold", "J_lqr", "J_global_all_modes", "all_modes_message",
        "ratio_message")}
    # an LP value on the grid: an upper bound of that optimum, not certified
    out["J_global_all_modes_certified"] = False
    glob = g.global_optimum
    out["terminal_error"] = glob.terminal_error
    out["global"] = _global_dict(glob)
    out.update(dict.fromkeys(ANATOMY_KEYS))
    if g.anatomy is not None:      # the library call's anatomy, formatted
        out.update(g.anatomy.to_json())
        out["basis_ranges"] = [r.to_dict() for r in g.basis_ranges]
    if curve:
        if progress:
            progress(f"fuel versus final time at {curve} horizons ...")
        base = fuel_versus_time(c, bound=bound, steps=min(steps, 1000))
        t_min = base["imsc_minimum_time"]
        Ts = np.linspace(t_min, max(3 * t_min, g.horizon), curve)
        out["curve"] = fuel_versus_time(c, bound=bound, horizons=Ts,
                                        steps=min(steps, 1000))
    if plot_dir is not None:
        from imsc_opt.control_setup import control_setup
        from imsc_opt.minfuel.audit import certified_design
        from imsc_opt.report.cli_figures import gap_figures

        d, _ = certified_design(setup=control_setup(c), bound=list(g.bounds),
                                horizon=g.horizon)
        out["figures"] = [str(p) for p in gap_figures(plot_dir, out, d.synthesis,
                                                       glob.arcs, g.anatomy)]
    return out


def verdict(rep: dict) -> str:
    """The one-line answer of ``imsc-opt gap``, from the report's own numbers: how many
    times the certified minimum fuel IMSC spends (the ratio J_imsc / J_global), with the
    two fuels and the certificate's relative width."""
    J, Jg = rep["J_imsc"], rep["J_global"]
    if rep.get("imsc_applies") is False:   # a coupled-only case: the optimum is the answer
        cert = "certified" if rep["certified"] else "proven bounds, NOT certified"
        return (f"IMSC does not apply to case {rep['case']!r}; the coupled minimum fuel is "
                f"{fmt(Jg, 8)} (force x time) at T = {rep['horizon']:.6g} s ({cert}, "
                f"interval {fmt(rep['certificate_gap'], 2)})")
    if rep.get("at_minimum_time"):
        T = f"at the coupled minimum time T = {rep['horizon']:.9g} s"
        if J is None:
            cert = "certified" if rep["certified"] else "proven bounds, NOT certified"
            return (f"{T} the global optimum spends {fmt(Jg, 8)} lbf s ({cert}); "
                    f"{rep['J_imsc_message']}")
        return f"{T} " + gap_verdict(J / Jg, J, Jg, rep["certified"], rep["certificate_gap"])
    if rep["ratio"] is None:
        return f"no IMSC / global ratio: {rep['ratio_message']}"
    return gap_verdict(rep["ratio"], J, Jg, rep["certified"], rep["certificate_gap"])


def _global_dict(glob) -> dict:
    return {"lp_fuel": glob.lp_fuel, "steps": glob.steps, "solver": glob.solver,
            "terminal_error": glob.terminal_error, "residual": glob.residual,
            "correction_fuel": glob.correction_fuel, "source": glob.source,
            "method": glob.method, "fallback": glob.fallback, "margin": glob.margin,
            "seconds": glob.seconds}


#: keys of the IMSC design, None in the report of a case IMSC does not apply to
IMSC_KEYS = ("J_modal", "J_imsc", "lower_bound", "upper_bound", "ratio", "max_force_ratio",
             "individual_bounds_hold", "J_lqr", "J_global_all_modes")


def coupled_report(case, bound, horizon, steps: int, method: str, announce=None,
                   progress=None) -> dict:
    """``gap``'s data for a case IMSC does not apply to (fewer actuators than controlled
    modes, :attr:`~imsc_opt.cases.Case.coupled_only`): the certified minimum time of the
    coupled problem (:func:`~imsc_opt.anatomy.min_time.global_minimum_time`: ``T_up``
    proven feasible, ``T_lo`` proven infeasible) and its certified optimum
    (:func:`~imsc_opt.optimum.entry.global_optimum`) at ``horizon`` (``"case"``: the case's
    ``[minfuel] horizon``, or the minimum time when that is 0; ``"min"``: the minimum
    time).  The IMSC keys are None and ``imsc_message`` says why in one line."""
    import numpy as np

    from imsc_opt.anatomy.min_time import global_minimum_time
    from imsc_opt.case import ImscNotApplicable
    from imsc_opt.control_setup import control_setup
    from imsc_opt.errors import InputError
    from imsc_opt.optimum import check_horizon, global_optimum, global_problem
    from imsc_opt.optimum.certificate import CERT_TOL

    setup = control_setup(case, imsc=False)
    m = setup.B.shape[1]
    M = np.asarray(case.bounds(m) if bound is None else bound, float).ravel()
    M = np.broadcast_to(M, (m,)).copy() if M.size == 1 else M
    if M.shape != (m,) or np.any(~np.isfinite(M)) or np.any(M <= 0):
        raise InputError("--bound", f"one positive bound or {m} (one per actuator)", bound)
    T_up, _, T_lo, _ = global_minimum_time(global_problem(setup, M, case.minfuel_horizon
                                                          or 1.0))
    width = None if T_lo is None else (T_up - T_lo) / T_up
    if horizon == "min" or (horizon == "case" and not case.minfuel_horizon):
        T = float(T_up)
    else:
        T = float(case.minfuel_horizon if horizon == "case" else horizon)
        if T < T_up:
            raise InputError("--horizon" if horizon != "case" else "minfuel.horizon",
                             f"at least the coupled minimum time {T_up:.9g} s (proven "
                             "feasible; 'min' for it)", T)
    check_horizon(global_problem(setup, M, T), steps)
    if announce is not None:
        announce()
    g = global_optimum(setup, M, T, steps, method, progress)
    out = {"case": case.name, "horizon": T, "bounds": tuple(float(v) for v in M),
           "imsc_applies": False,
           "imsc_message": str(ImscNotApplicable(case.name, case.n_actuators, setup.c,
                                                 "the coupled problem's results:")),
           "J_global": g.fuel, "J_global_lower": g.lower, "certificate_gap": g.gap,
           "certified": g.certified, "terminal_error": g.terminal_error,
           "global": _global_dict(g), "ratio_message": "no ratio: IMSC does not apply",
           "all_modes_message": "not computed", "J_global_all_modes_certified": False,
           "minimum_time": {"imsc": None, "imsc_allocated": None, "global": float(T_up),
                            "global_lower": None if T_lo is None else float(T_lo),
                            "global_width": width,
                            "certified": width is not None and 0.0 <= width <= CERT_TOL}}
    out.update(dict.fromkeys(IMSC_KEYS))
    return out


def _print_coupled(rep: dict) -> None:
    """Human output of :func:`coupled_report` (after the verdict line)."""
    print(rep["imsc_message"])
    print(f"case {rep['case']}, T = {rep['horizon']:.9g} s, M = "
          f"{', '.join(f'{b:g}' for b in sorted(set(rep['bounds'])))}")
    cert = "certified" if rep["certified"] else "NOT certified"
    rows = [[f"J_global ({cert} interval: upper)", fmt(rep["J_global"], 10)],
            [f"J_global_lower ({cert} interval: lower, weak duality)",
             fmt(rep["J_global_lower"], 10)],
            ["certificate width (relative)", fmt(rep["certificate_gap"], 2)],
            ["terminal error of the upper-bound plan", fmt(rep["terminal_error"], 2)],
            ["certified by", rep["global"]["method"]]]
    print(format_table(["coupled optimum", "value (force x time)"], rows, "<>"))
    print("\nminimum times (s):")
    print(format_table(["", "T_min"], _times_rows(rep["minimum_time"]), "<>"))



def run(args) -> int:
    def announce():
        if args.quiet:
            return
        how = {"lp": "LP, switch-time refinement, certificate",
               "dual": "dual path: coarse LP, switching Newton, certificate",
               "auto": "dual path, falling back to LP and refinement"}[args.method]
        print(f"solving the global problem ({how}) ...", file=sys.stderr, flush=True)

    def progress(line: str):
        if not args.quiet:
            print(f"  {line}", file=sys.stderr, flush=True)

    rep = gap_report(args.case, args.bound, args.horizon, args.steps, args.curve, announce,
                     args.method, args.anatomy, args.actuator_dofs, args.impulse_dof,
                     progress, args.plot)
    if args.json:
        print_json(rep, kind="gap", units=UNITS)
        return 0
    print(verdict(rep))
    if rep.get("at_minimum_time"):
        _print_minimum_time_report(rep)
        return 0
    if rep.get("imsc_applies") is False:
        _print_coupled(rep)
        return 0
    print(f"case {rep['case']}, T = {rep['horizon']:.6g} s, M = "
          f"{', '.join(f'{b:g}' for b in sorted(set(rep['bounds'])))} lbf")
    cert = "certified" if rep["certified"] else "NOT certified"
    F, one = "lbf s", "-"   # the unit of each row: fuel, or a pure number
    rows = [["J_modal (sum of modal closed-form fuels, audited)", fmt(rep["J_modal"]),
             "modal force s"],
            ["J_imsc (actuator fuel of F = C^-1 N, audited)", fmt(rep["J_imsc"]), F],
            [f"J_global ({cert} interval: upper)", fmt(rep["J_global"], 10), F],
            [f"J_global_lower ({cert} interval: lower, weak duality)",
             fmt(rep["J_global_lower"], 10), F],
            ["certificate width (relative)", fmt(rep["certificate_gap"], 2), one],
            ["terminal error of the upper-bound plan (of the initial state)",
             fmt(rep["terminal_error"], 2), one],
            ["certified by", rep["global"]["method"] + (" (dual fell back)"
                                                        if rep["global"]["fallback"] else ""),
             ""],
            ["norm-one lower bound sum L_r / ||C||_1", fmt(rep["lower_bound"]), F],
            ["norm-one upper bound ||C^-1||_1 J_modal", fmt(rep["upper_bound"]), F],
            ["ratio J_imsc / J_global", fmt(rep["ratio"], 4), one],
            ["max |F_i| / M_i of IMSC", fmt(rep["max_force_ratio"], 4), one],
            ["every |F_i| <= M_i", "yes" if rep["individual_bounds_hold"] else "NO", ""],
            ["LQR design's fuel", fmt(rep["J_lqr"]), F],
            ["global, residual modes also at rest (LP value, not certified)",
             fmt(rep["J_global_all_modes"]), F]]
    print(format_table(["quantity", "value", "unit"], rows, "<><"))
    if rep["ratio"] is None:
        print(rep["ratio_message"])
    if rep.get("loss_objective") is not None or rep.get("minimum_time") is not None:
        _print_ladder(rep)
    if rep.get("basis_ranges"):
        _print_basis_ranges(rep["basis_ranges"])
    if "curve" in rep:
        print("\nfuel versus final time (J_imsc audited; J_global: LP values, upper "
              "bounds, not certified):")
        crow = [[fmt(r["horizon"], 4), fmt(r["J_imsc"]), fmt(r["J_global_lp"]),
                 r["note"][:60]] for r in rep["curve"]["rows"]]
        print(format_table(["T (s)", "J_imsc (lbf s)", "J_global (lbf s)", "note"], crow,
                           ">>><"))
    for f in rep.get("figures", []):
        print(f"wrote {f}")
    return 0


def _allocated_fuel(rep: dict) -> str:
    """``J_imsc_allocated`` to the digits its local minimisations agree on
    (:func:`imsc_opt.anatomy.allocation.stable_digits`)."""
    v, al = rep.get("J_imsc_allocated"), rep.get("allocation")
    if v is None or al is None:
        return fmt(v, 8)
    return fmt(v, al["fuel_digits"])


def _times_rows(mt: dict) -> list:
    w = mt["global_width"]
    label = ("certified" if mt["certified"] else "proven bracket, NOT certified"
             if w is not None else "upper bound only, NOT certified")
    imsc = [] if mt["imsc"] is None else [
        ["IMSC, bounds (5.23)", fmt(mt["imsc"], 9)],
        ["IMSC, allocated bounds (|C^-1| Nhat <= M)", fmt(mt["imsc_allocated"], 9)]]
    return imsc + [
            ["coupled problem (proven feasible)", fmt(mt["global"], 9)],
            ["proven infeasible below (Farkas)", fmt(mt["global_lower"], 9)],
            [f"coupled interval: {label}", "" if w is None else f"width {w:.1e}"]]


def _print_ladder(rep: dict) -> None:
    """The anatomy's ladder and the minimum times (human output)."""
    if rep.get("loss_objective") is not None or rep.get("J_imsc_allocated") is not None:
        def yes(flag):
            return "yes" if flag else "NO (bounds)"

        box_cert = yes(rep["J_box_certified"]) if rep["J_box"] is not None else ""
        rows = [["J_global (coupled optimum)", fmt(rep["J_global"], 8),
                 fmt(rep["J_global_lower"], 8), yes(rep["certified"])],
                ["J_box (coupled, modal box 5.23)", fmt(rep["J_box"], 8),
                 fmt(rep["J_box_lower"], 8), box_cert],
                ["J_imsc_allocated (allocated bounds)", _allocated_fuel(rep), "",
                 "local minimum"],
                ["J_imsc (5.23)", fmt(rep["J_imsc"], 8), "", "audited"]]
        print("\nladder:")
        print(format_table(["rung", "value (lbf s)", "proven lower (lbf s)", "certified"],
                           rows, "<>><"))
        if rep.get("loss_objective") is not None:
            iv = "certified" if rep["loss_certified"] else "proven bounds, NOT certified"
            lo, lb = rep["loss_objective_interval"], rep["loss_box_interval"]
            print(f"loss_objective J_imsc / J_box = {fmt(rep['loss_objective'], 5)} in "
                  f"[{fmt(lo[0], 6)}, {fmt(lo[1], 6)}], loss_box J_box / J_global = "
                  f"{fmt(rep['loss_box'], 5)} in [{fmt(lb[0], 6)}, {fmt(lb[1], 6)}] ({iv}; "
                  f"product {fmt(rep['loss_objective'] * rep['loss_box'], 5)} = ratio)")
            if not rep["J_box_certified"]:
                print(f"J_box: {rep['box_message']}")
        else:
            print(f"J_box: {rep['box_message']}")
        if rep.get("bounds_allocated") is not None:
            print("allocated Nhat (one minimiser; not unique): "
                  + ", ".join(fmt(v, 4) for v in rep["bounds_allocated"])
                  + f"  ({rep['allocation_message']})")
    if rep.get("minimum_time") is not None:
        print("\nminimum times:")
        print(format_table(["", "T_min (s)"], _times_rows(rep["minimum_time"]), "<>"))


def _print_basis_ranges(ranges: list) -> None:
    """The repeated frequencies' J_imsc ranges (human output)."""
    print("\nJ_imsc over the bases of a repeated frequency (sampled, not certified; the "
          "canonical basis is the toolkit's):")
    rows = []
    for r in ranges:
        found = (f"{fmt(r['J_min'], 7)} to {fmt(r['J_max'], 7)}" if r["J_min"] is not None
                 else r["message"])
        rows.append([", ".join(map(str, r["modes"])), fmt(r["frequency"], 6),
                     fmt(r["J_canonical"], 7), found,
                     ", ".join(f"{a:.4f}" for a in r["angles_min"])])
    print(format_table(["modes", "w (rad/s)", "J_imsc canonical (lbf s)",
                        "J_imsc found over bases (lbf s)", "min at angles (rad)"], rows,
                       "<>>><"))


def _print_minimum_time_report(rep: dict) -> None:
    Ms = ", ".join(f"{b:g}" for b in sorted(set(rep["bounds"])))
    print(f"case {rep['case']}, at the coupled problem's minimum time T = "
          f"{rep['horizon']:.9g} s, M = {Ms} lbf")
    print(format_table(["", "T_min (s)"], _times_rows(rep["minimum_time"]), "<>"))
    cert = "certified" if rep["certified"] else "proven bounds, NOT certified"
    rows = [[f"J_global at T (feasible control; {cert})", fmt(rep["J_global"], 8)],
            [f"J_global lower bound ({cert})", fmt(rep["J_global_lower"], 8)],
            ["J_imsc", fmt(rep["J_imsc"], 8) if rep["J_imsc"] is not None
             else rep["J_imsc_message"]]]
    print(format_table(["quantity", "value (lbf s)"], rows, "<>"))
    if not rep["certified"]:
        print(f"J_global at T: {rep['certificate_message']}")
