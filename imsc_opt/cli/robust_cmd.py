"""``imsc-opt robust``: the certified robust minimum-fuel plan over a frequency interval.

``imsc-opt robust [CASE] --delta D [--epsilon E] [--gamma G] [--mode R]
[--shaper zv|zvd|ei|ei2] [--horizon T] [--steps N] [--front] [--json] [--plot DIR]
[--quiet]``: the plan whose residual is proven at most ``epsilon`` for every frequency in
``omega0 [1 - D, 1 + D]``, with its fuel interval (weak duality), the certified nominal
plan, and the baselines (a shaped nominal plan if asked; the first- and second-order
robust time-optimal designs on the two-mass benchmark), each with its verified band.
The library call is :func:`imsc_opt.robust.study.robust_study`.
"""

from __future__ import annotations

import argparse
import sys
import time

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.formatting import schema_name
from imsc_opt.robust.front import DEFAULT_DELTAS as FRONT_DELTAS

EPILOG = """examples:
  imsc-opt robust two_mass --delta 0.05                 the two-mass benchmark, +-5 %
  imsc-opt robust two_mass --delta 0.2 --shaper ei      beside the EI-shaped nominal plan
  imsc-opt robust ch6 --mode 1 --delta 0.05 --json      mode 1 of the Ch. VI case
  imsc-opt robust two_mass --delta 0.05 --front --plot figs
"""

SCHEMA = schema_name("robust")
UNITS = {"omega": "rad/s", "band": "omega / omega0", "time": "s",
         "fuel": "input x s (sum of |u| dt)", "force": "input units (|u| <= bound)",
         "residual": "amplitude / move (two_mass) or energy / initial energy (a mode)"}


def register(sub) -> None:
    p = sub.add_parser(
        "robust", help="certified robust minimum-fuel plan over a frequency interval",
        description="Minimum fuel with the terminal residual proven at most epsilon for "
                    "every frequency in omega0 [1 - delta, 1 + delta]: the exchange LP, "
                    "its fuel interval and the interval-arithmetic proof, beside the "
                    "nominal plan and the literature's robust designs.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default=None,
                   help="a rest-to-rest move case (two_mass, the benchmark, default, or a "
                        "case file) or a lattice case with --mode")
    p.add_argument("--delta", type=float, required=True,
                   help="relative frequency error, in [0, 1)")
    p.add_argument("--epsilon", type=float, default=0.01,
                   help="residual tolerance: amplitude relative to the move (two_mass) or "
                        "energy relative to the initial one (a mode); default 0.01")
    p.add_argument("--gamma", type=float, default=0.0,
                   help="relative actuator gain error in [0, 1) (a mode only)")
    p.add_argument("--mode", type=int, help="controlled mode R of a lattice case")
    p.add_argument("--shaper", choices=("zv", "zvd", "ei", "ei2"),
                   help="also the nominal plan convolved with this input shaper")
    p.add_argument("--horizon", type=float,
                   help="final time T (s); default 10 (a move case) or the case's "
                        "[minfuel] horizon")
    p.add_argument("--steps", type=int, default=200, help="grid steps N (default 200)")
    p.add_argument("--front", action="store_true",
                   help="also the certified fuel-robustness front fuel(delta), delta in "
                        + ", ".join(f"{d:g}" for d in FRONT_DELTAS))
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", metavar="DIR", help="write the figures to DIR")
    p.set_defaults(func=run)


def _progress(quiet: bool):
    if quiet:
        return None
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", file=sys.stderr, flush=True)

    return say


def report(study) -> dict:
    """The JSON document of a :class:`~imsc_opt.robust.study.RobustStudy`."""
    return {"schema": SCHEMA, "units": UNITS, **study.to_dict(),
            "certificates": {"fuel_interval": study.robust.fuel_interval.to_dict(),
                             "robustness_proof": study.robust.proof.to_dict()}}


def verdict(study) -> str:
    """The first line of the human output."""
    p, rp = study.problem, study.robust
    fi = rp.fuel_interval
    lo, hi = p.omega_lo / p.omega0, p.omega_hi / p.omega0
    a, b = (100 * x for x in study.above_nominal)
    return (f"robust over omega in [{lo:.6g}, {hi:.6g}] omega0: fuel in [{fmt(fi.lower)}, "
            f"{fmt(fi.upper)}] (certified), residual <= {p.epsilon:g} proven on "
            f"{rp.proof.cells} cells; {a:.4g} to {b:.4g} % above the nominal minimum fuel")


def _band(vb) -> str:
    return f"[{vb.band.lo:.5g}, {vb.band.hi:.5g}]" + ("" if vb.proven else " (not proven)")


def run(args) -> int:
    from imsc_opt.robust.study import NotAvailable, robust_study

    if args.plot:                                   # refused before any work
        from imsc_opt.report.robust_figures import check_plot_dir

        check_plot_dir(args.plot)
    try:
        study = robust_study(args.case, delta=args.delta, epsilon=args.epsilon,
                             gamma=args.gamma, mode=args.mode, shaper=args.shaper,
                             horizon=args.horizon, steps=args.steps,
                             front=FRONT_DELTAS if args.front else None,
                             progress=_progress(args.quiet or args.json))
    except NotAvailable as exc:
        print(f"imsc-opt robust: not available: {exc}", file=sys.stderr)
        return 3
    figures = []
    if args.plot:
        from imsc_opt.report.robust_figures import write_robust_figures

        figures = [str(f) for f in write_robust_figures(study, args.plot)]
    if args.json:
        print_json({**report(study), "figures": figures})
        return 0
    p = study.problem
    print(verdict(study))
    print(study.bound_note)
    print(f"omega0 = {p.omega0:.6g} rad/s, T = {p.T:g} s, N = {p.N}, norm: {p.norm}"
          + (f", gain error +-{p.gain_error:g}" if p.gain_error else ""))
    rows = [["certified robust", fmt(study.robust.fuel), fmt(float(study.robust.plan.times[-1])),
             _band(study.band)]]
    rows += [[b.name, fmt(b.fuel), fmt(b.duration), _band(b.band)] for b in study.baselines]
    print()
    print(f"verified bands (omega / omega0) of residual <= {p.epsilon:g}:")
    print(format_table(["design", "fuel", "duration (s)", "band"], rows, "<>><"))
    if study.front is not None:
        print()
        print("fuel-robustness front (certified):")
        print(format_table(["delta", "status", "fuel lower", "fuel upper"],
                           [[f"{pt.delta:g}", pt.status, fmt(pt.fuel_lower),
                             fmt(pt.fuel_upper)] for pt in study.front.points], "><>>"))
    if figures:
        print()
        print("figures: " + ", ".join(figures))
    return 0
