"""``imsc-opt lqr``: closed-form modal LQR gains (Ch. III), for given modes or a case."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.lqr import ModalLQR, modal_lqr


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
    p.add_argument("--rho", help="rho = R w^2 (3.19), one value or one per mode; for a case, "
                                 "one value overriding the case's")
    p.add_argument("--R", dest="R", help="control weight(s) R, instead of --rho")
    p.add_argument("--Q11", help="position weight(s); default w^2 (3.7)")
    p.add_argument("--Q22", help="velocity weight(s); default 1 (3.7)")
    p.add_argument("--structural-damping", type=float, default=None,
                   help="structural damping ratio added as in Table 6.1 (default 0, or the "
                        "case's)")
    p.add_argument("--plot", metavar="DIR", help="write Figs. 6.5-6.8 as PNG (case mode)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def _floats(name: str, text: str | None):
    if text is None:
        return None
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError as exc:
        raise InputError(name, "comma-separated numbers", text) from exc


def design_table(d: ModalLQR) -> list[dict]:
    """One dict per mode: weights, ``K`` (3.11), gains (3.12), closed-loop parameters
    (3.13-3.15; ``omega_d`` and ``phase`` NaN, i.e. JSON null, unless underdamped), the
    ``regime`` and the two closed-loop ``poles`` as ``[re, im]`` pairs."""
    keys = ("omega", "R", "Q11", "Q22", "K11", "K12", "K22", "gain_position",
            "gain_velocity", "zeta_control", "zeta", "omega_n", "omega_d", "phase")
    rows = []
    for r in range(d.n_modes):
        row = {k: float(getattr(d, k)[r]) for k in keys}
        row["regime"] = str(d.regime[r])
        row["poles"] = [[float(p.real), float(p.imag)] for p in d.poles[r]]
        rows.append(row)
    return rows


def lqr_case_report(case=None, plot_dir=None) -> dict:
    """The data of ``imsc-opt lqr CASE`` (design, peak forces, fuel), optionally with figures."""
    from imsc_opt.closed_loop import lqr_case

    res = lqr_case(case)
    s = res.setup
    out = {"case": s.case.name, "rho": s.case.lqr_rho,
           "structural_damping": s.case.structural_damping, "horizon": s.case.horizon,
           "modes": design_table(res.design), "fuel": res.fuel,
           "fuel_undamped": res.controlled_undamped.total_fuel,
           "peak_actuator_force": np.abs(res.controlled.actuator_force).max(axis=1),
           "actuators": [list(a) for a in s.case.actuators]}
    if plot_dir:
        out["figures"] = [str(p) for p in lqr_figures(res, plot_dir)]
    return out


def lqr_figures(res, out_dir) -> list[Path]:
    """Figs. 6.5-6.8 of a case's LQR design as PNG files in ``out_dir``."""
    from imsc_opt.report import figures as fg

    s = res.setup
    dm = s.structure.dof_map
    nodes = s.case.response_nodes
    dofs = [dm.dof_index(n, 1) for n in nodes]
    U = s.modal.shapes
    unc = dict(zip(nodes, res.uncontrolled.displacement(U, dofs)))
    ctl = dict(zip(nodes, res.controlled.displacement(U, dofs)))
    t = res.controlled.t
    out = Path(out_dir)
    act_nodes = [dm.grid_node(i, j) for i, j, _ in s.case.actuators]
    return [
        fg.save(fg.node_response(t, unc, ctl), out / "fig6_5_node_response.png"),
        fg.save(fg.force_grid(t, res.controlled.modal_force,
                              [f"mode {r + 1}" for r in range(s.c)], "N (lbf)",
                              "Modal control forces (Fig. 6.6)"), out / "fig6_6_modal_forces.png"),
        fg.save(fg.force_grid(t, res.controlled.actuator_force,
                              [f"node {n}" for n in act_nodes], "F (lbf)",
                              "Actuator forces (Fig. 6.7)"), out / "fig6_7_actuator_forces.png"),
        fg.save(fg.fuel_curve(t, {"LQR": res.controlled.fuel}), out / "fig6_8_fuel.png"),
    ]


def _check_plot_dir(text: str | None) -> None:
    """``--plot DIR`` is checked before any work: a non-empty path to a folder, created if
    missing, in which a file can be written (tried, as permission bits do not tell)."""
    if text is None:
        return
    path = Path(text)
    if not text.strip():
        raise InputError("--plot", "a folder for the figures", text)
    if path.exists() and not path.is_dir():
        raise InputError("--plot", "a folder for the figures (this path is a file)", text)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        raise InputError("--plot", "a folder that can be created and written",
                         f"{text} ({exc.strerror})") from None


def _case_with_flags(args):
    """The case, with ``--rho`` and ``--structural-damping`` overriding its values when
    given (and only then)."""
    if args.rho is None and args.structural_damping is None:
        return args.case
    from dataclasses import replace

    from imsc_opt.cases import load_case

    changes = {}
    if args.rho is not None:
        rho = _floats("--rho", args.rho)
        if len(rho) != 1 or not (np.isfinite(rho[0]) and rho[0] > 0):
            raise InputError("--rho", "one positive number for a case (rho = R w^2 of every "
                                      "controlled mode, 3.19)", args.rho)
        changes["lqr_rho"] = rho[0]
    if args.structural_damping is not None:
        zs = args.structural_damping
        if not (np.isfinite(zs) and 0 <= zs < 1):
            raise InputError("--structural-damping", "a damping ratio in [0, 1)", zs)
        changes["structural_damping"] = zs
    return replace(load_case(args.case), **changes)


def run(args) -> int:
    if args.omega is None:
        for opt in ("R", "Q11", "Q22"):
            if getattr(args, opt) is not None:
                raise InputError(f"--{opt}", "to be used with --omega (a case's design is "
                                             "rho = R w^2 for every mode: use --rho)")
        _check_plot_dir(args.plot)
        case = _case_with_flags(args)
        rep = lqr_case_report(case, args.plot)
        if args.json:
            print_json(rep)
            return 0
        _print_modes(rep["modes"])
        print(f"\nfuel over {rep['horizon']:g} s: {rep['fuel']:.6g} lbf s "
              f"(without structural damping {rep['fuel_undamped']:.6g})")
        for f in rep.get("figures", []):
            print(f"wrote {f}")
        return 0
    if args.case is not None:
        raise InputError("CASE", "no case together with --omega")
    if args.plot is not None:
        raise InputError("--plot", "a case (the figures are of a case's simulation), not --omega")
    zs = args.structural_damping or 0.0
    d = modal_lqr(_floats("--omega", args.omega), R=_floats("--R", args.R),
                  Q11=_floats("--Q11", args.Q11), Q22=_floats("--Q22", args.Q22),
                  rho=_floats("--rho", args.rho), structural_damping=zs)
    modes = design_table(d)
    if args.json:
        print_json({"modes": modes})
    else:
        _print_modes(modes)
    return 0


def _print_modes(modes: list[dict]) -> None:
    cols = ["omega", "K11", "K12", "K22", "zeta", "omega_n", "omega_d", "phase"]
    rows = []
    for r, m in enumerate(modes):
        under = m["regime"] == "underdamped"
        # omega_d and phase (3.15) exist only for an underdamped mode: its poles instead
        poles = "" if under else ", ".join(fmt(p[0]) for p in m["poles"])
        rows.append([r + 1] + [fmt(m[c]) if under or c not in ("omega_d", "phase") else "-"
                               for c in cols] + [m["regime"], poles])
    print(format_table(["mode"] + cols + ["regime", "real poles"], rows,
                       ">" * (len(cols) + 1) + "<<"))
