"""``imsc-opt lqr``: closed-form modal LQR gains (Ch. III), for given modes or a case."""

from __future__ import annotations

import numpy as np

from imsc_opt.cli.dof_args import add_dof_arguments
from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.lqr import design_table, modal_lqr
from imsc_opt.report.lqr_figures import check_plot_dir, lqr_figures

#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"rho": "-", "structural_damping": "-", "horizon": "s", "fuel": "lbf s",
         "fuel_undamped": "lbf s", "peak_actuator_force": "lbf", "actuators": "grid index",
         "modes[].omega": "rad/s", "modes[].zeta": "-", "modes[].omega_n": "rad/s",
         "modes[].omega_d": "rad/s", "modes[].phase": "rad", "modes[].poles": "1/s",
         "outputs[].peak_displacement": "in"}


def register(sub) -> None:
    p = sub.add_parser(
        "lqr", help="closed-form modal LQR gains (3.11) and closed-loop parameters",
        description="Steady-state modal Riccati matrices K11, K12, K22 (3.11), gains (3.12) "
                    "and closed-loop frequency, damping and phase (3.13-3.15). Either for "
                    "given frequencies (--omega) or for a case, which is also simulated "
                    "(impulse response, actuator forces, fuel; Figs. 6.5-6.8).",
        epilog="examples:\n  imsc-opt lqr --omega 2.99578,3.25908 --rho 4 "
               "--structural-damping 0.05 --json\n"
               "  imsc-opt lqr --omega 0 --R 2 --Q11 1 --Q22 1\n"
               "  imsc-opt lqr ch6 --json --plot out/",
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None, help="case (default ch6) when no --omega")
    p.add_argument("--omega", help="comma-separated natural frequencies (rad/s), 0 = rigid")
    p.add_argument("--rho", help="rho = R w^2 (3.19), one value or one per mode (with a case: "
                                 "one value, default the case's)")
    p.add_argument("--R", dest="R", help="control weight(s) R, instead of --rho")
    p.add_argument("--Q11", help="position weight(s); default w^2 (3.7)")
    p.add_argument("--Q22", help="velocity weight(s); default 1 (3.7)")
    p.add_argument("--structural-damping", type=float, default=None,
                   help="structural damping ratio added as in Table 6.1 (default 0, or the "
                        "case's)")
    p.add_argument("--plot", metavar="DIR", help="write Figs. 6.5-6.8 as PNG (case mode)")
    add_dof_arguments(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def _floats(name: str, text: str | None):
    if text is None:
        return None
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError as exc:
        raise InputError(name, "comma-separated numbers", text) from exc


def lqr_case_report(case=None, plot_dir=None, rho: float | None = None,
                    structural_damping: float | None = None,
                    actuator_dofs: str | None = None, impulse_dof: str | None = None) -> dict:
    """The data of ``imsc-opt lqr CASE`` (design, peak forces, fuel), optionally with figures.

    ``rho`` and ``structural_damping`` override the case's ``[lqr]`` values when given.
    """
    from dataclasses import replace

    from imsc_opt.cases import Case, load_case, with_dofs
    from imsc_opt.closed_loop import lqr_case

    c = case if isinstance(case, Case) else load_case(case)
    c = with_dofs(c, actuator_dofs, impulse_dof)
    if plot_dir is not None:
        if c.is_modal:  # Figs. 6.5 and 6.7 draw the lattice's nodes
            raise InputError("--plot", "a lattice or model-file case (Figs. 6.5-6.8 need "
                             f"its node map; case '{c.name}' is modal)", plot_dir)
        check_plot_dir(plot_dir)
    changes = {"lqr_rho": rho, "structural_damping": structural_damping}
    c = replace(c, **{k: v for k, v in changes.items() if v is not None})
    res = lqr_case(c)
    s = res.setup
    out = {"case": s.case.name, "rho": s.case.lqr_rho,
           "structural_damping": s.case.structural_damping, "horizon": s.case.horizon,
           "modes": design_table(res.design), "fuel": res.fuel,
           "fuel_undamped": res.controlled_undamped.total_fuel,
           "peak_actuator_force": np.abs(res.controlled.actuator_force).max(axis=1),
           "actuators": [list(a) for a in s.case.actuator_dofs or s.case.actuators]}
    if s.case.output_dofs:  # peak displacement of each output DOF, controlled
        rows = [s.dof_row(g, k, "outputs.dofs") for g, k in s.case.output_dofs]
        q = res.controlled.displacement(s.modal.shapes, rows)
        out["outputs"] = [{"dof": list(d), "peak_displacement": float(np.abs(v).max())}
                          for d, v in zip(s.case.output_dofs, q)]
    if plot_dir is not None:
        out["figures"] = [str(p) for p in lqr_figures(res, plot_dir)]
    return out


def run(args) -> int:
    if args.omega is None:
        for opt in ("R", "Q11", "Q22"):
            if getattr(args, opt) is not None:
                raise InputError(f"--{opt}", "to be used with --omega (a case's design is "
                                             "rho = R w^2 (3.19); use --rho)")
        rho = _floats("--rho", args.rho)
        if rho is not None and (len(rho) != 1 or not 0 < rho[0] < float("inf")):
            raise InputError("--rho", "one positive value rho = R w^2 (3.19) for every "
                                      "controlled mode of the case", args.rho)
        zs = args.structural_damping
        if zs is not None and not 0 <= zs < 1:
            raise InputError("--structural-damping", "a damping ratio in [0, 1)", zs)
        rep = lqr_case_report(args.case, args.plot, rho=rho[0] if rho else None,
                              structural_damping=zs, actuator_dofs=args.actuator_dofs,
                              impulse_dof=args.impulse_dof)
        if args.json:
            print_json(rep, kind="lqr", units=UNITS)
            return 0
        print(verdict(rep))
        _print_modes(rep["modes"])
        print(f"\nfuel over {rep['horizon']:g} s: {rep['fuel']:.6g} lbf s "
              f"(without structural damping {rep['fuel_undamped']:.6g})")
        for f in rep.get("figures", []):
            print(f"wrote {f}")
        return 0
    if args.case is not None:
        raise InputError("CASE", "no case together with --omega")
    if args.plot is not None:
        raise InputError("--plot", "a case (the figures are of a case's simulation), not "
                                   "--omega")
    zs = args.structural_damping or 0.0
    d = modal_lqr(_floats("--omega", args.omega), R=_floats("--R", args.R),
                  Q11=_floats("--Q11", args.Q11), Q22=_floats("--Q22", args.Q22),
                  rho=_floats("--rho", args.rho), structural_damping=zs)
    modes = design_table(d)
    if args.json:
        print_json({"modes": modes}, kind="lqr", units=UNITS)
    else:
        print(verdict({"modes": modes}))
        _print_modes(modes)
    return 0


def verdict(rep: dict) -> str:
    """The one-line answer of ``imsc-opt lqr``, from the report's own numbers: a case's
    closed-loop fuel, or the damping the gains give the modes."""
    z = [m["zeta"] for m in rep["modes"]]
    lo, hi = fmt(min(z), 4), fmt(max(z), 4)
    zs = lo if lo == hi else f"{lo} to {hi}"
    if "fuel" not in rep:
        return f"closed-form LQR of {len(z)} mode(s): closed-loop damping ratio {zs}"
    return (f"LQR on {rep['case']} spends {fmt(rep['fuel'])} lbf s over {rep['horizon']:g} s "
            f"(peak actuator force {fmt(float(max(rep['peak_actuator_force'])))} lbf, "
            f"closed-loop damping ratio {zs})")


def _print_modes(modes: list[dict]) -> None:
    cols = ["omega", "K11", "K12", "K22", "zeta", "omega_n", "omega_d", "phase"]
    rows = []
    for r, m in enumerate(modes):
        under = m["regime"] == "underdamped"
        # omega_d and phase (3.15) exist only for an underdamped mode: its poles instead
        poles = "" if under else ", ".join(fmt(p[0]) for p in m["poles"])
        rows.append([r + 1] + [fmt(m[c]) if under or c not in ("omega_d", "phase") else "-"
                               for c in cols] + [m["regime"], poles])
    units = {"omega": "rad/s", "K11": "modal", "K12": "modal", "K22": "modal", "zeta": "-",
             "omega_n": "rad/s", "omega_d": "rad/s", "phase": "rad"}
    print(format_table(["mode"] + [f"{c} ({units[c]})" for c in cols]
                       + ["regime", "real poles (1/s)"], rows,
                       ">" * (len(cols) + 1) + "<<"))
