"""``imsc-opt robust``: the certified robust minimum-fuel plan over a frequency interval.

``imsc-opt robust [CASE] --delta D [--epsilon E] [--gamma G] [--mode R]
[--shaper zv|zvd|ei|ei2] [--horizon T|min] [--steps N] [--front] [--zeta-max Z] [--json]
[--plot DIR] [--quiet]``: the plan whose residual is proven at most ``epsilon`` for every
frequency in
``omega0 [1 - D, 1 + D]``, with its fuel interval (weak duality), the certified nominal
plan, and the baselines (a shaped nominal plan if asked; the first- and second-order
robust time-optimal designs on the two-mass benchmark), each with its verified band.
The library call is :func:`imsc_opt.robust.study.robust_study`.

``--horizon min`` asks instead for the robust minimum time on the zero-order-hold grid of
step ``T / N`` (the default horizon over ``--steps``): the least horizon of the grid with
a plan proven robust and the one a step shorter proven infeasible
(:func:`imsc_opt.robust.min_time.robust_min_time`; :func:`run_min_time`).
A lattice case without ``--mode`` runs the coupled problem: every controlled frequency
uncertain at once, the actuator gains within ``+-G``, the residual energy of the
controlled modes at most ``E`` of the initial energy, the actuator forces bounded by the
case's ``M_i`` (:func:`imsc_opt.robust.coupled.robust_coupled_optimum`); a plan whose
robustness is not proven exits 3 with the reason.

``--zeta-max Z`` makes the modal damping ratio uncertain as well, anywhere in ``[0, Z]``
(two_mass or one mode, :mod:`imsc_opt.robust.damping`; :func:`run_damped`).
"""

from __future__ import annotations

import argparse
import sys
import time

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.formatting import schema_name
from imsc_opt.robust.coupled import DEFAULT_STEPS as COUPLED_STEPS
from imsc_opt.robust.front import DEFAULT_DELTAS as FRONT_DELTAS

#: grid steps of one mode, the two-mass benchmark and robust IMSC
SINGLE_STEPS = 200

EPILOG = """examples:
  imsc-opt robust two_mass --delta 0.05                 the two-mass benchmark, +-5 %
  imsc-opt robust two_mass --delta 0.2 --shaper ei      beside the EI-shaped nominal plan
  imsc-opt robust ch6 --mode 1 --delta 0.05 --json      mode 1 of the Ch. VI case
  imsc-opt robust two_mass --delta 0.05 --front --plot figs
  imsc-opt robust two_mass --delta 0.105 --epsilon 0.05 --horizon min
                                                        the robust minimum time (certified)
  imsc-opt robust ch6 --imsc --delta 0.05               robust IMSC: every mode on its own
  imsc-opt robust ch6 --delta 0.05 --gamma 0.05   the coupled problem: all modes, 6 actuators
  imsc-opt robust two_mass --delta 0.1 --zeta-max 0.05  damping ratio uncertain in [0, 0.05]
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
    p.add_argument("--horizon", type=_horizon,
                   help="final time T (s); default 10 (two_mass) or the case's [minfuel] "
                        "horizon; 'min': the robust minimum time on the grid of step "
                        "(default horizon) / N")
    p.add_argument("--steps", type=int, default=None,
                   help=f"grid steps N (default {SINGLE_STEPS}; the coupled problem "
                        f"{COUPLED_STEPS})")
    p.add_argument("--front", action="store_true",
                   help="also the certified fuel-robustness front fuel(delta), delta in "
                        + ", ".join(f"{d:g}" for d in FRONT_DELTAS))
    p.add_argument("--zeta-max", type=float, default=0.0, metavar="Z",
                   help="the damping ratio is uncertain too, anywhere in [0, Z] (two_mass "
                        "or --mode R; default 0: undamped)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--plot", metavar="DIR", help="write the figures to DIR")
    _add_imsc(p)
    p.set_defaults(func=run)


def _horizon(text: str):
    """``--horizon``: a time (s) or ``min``."""
    if text.strip().lower() == "min":
        return "min"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a time (s) or 'min', got {text!r}") \
            from None
def _add_imsc(p) -> None:
    """``--imsc`` (robust IMSC, :mod:`imsc_opt.cli.robust_imsc_cmd`)."""
    from imsc_opt.cli.robust_imsc_cmd import add_imsc_arguments

    add_imsc_arguments(p)
    from imsc_opt.cli.robust_gap_cmd import add_gap_arguments

    add_gap_arguments(p)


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


def _run_imsc(args) -> int:
    """``--imsc``: :func:`imsc_opt.cli.robust_imsc_cmd.run_imsc`."""
    from imsc_opt.cli.robust_imsc_cmd import run_imsc
    from imsc_opt.errors import InputError

    if not args.imsc:
        raise InputError("--structures", "used together with --imsc", "--structures alone")
    return run_imsc(args, _progress(args.quiet or args.json))


def _run_gap(args) -> int:
    """``--gap``: :func:`imsc_opt.cli.robust_gap_cmd.run_gap`."""
    from imsc_opt.cli.robust_gap_cmd import run_gap

    return run_gap(args, _progress(args.quiet or args.json))


def coupled_report(plan) -> dict:
    """The JSON document of a :class:`~imsc_opt.robust.coupled.CoupledRobustPlan`."""
    return {"schema": SCHEMA, "units": COUPLED_UNITS, "kind": "coupled",
            **plan.to_dict(),
            "certificates": {"fuel_interval": plan.fuel_interval.to_dict(),
                             "robustness_proofs": [q.to_dict() for q in plan.proofs],
                             "energy_bound": plan.energy_bound}}


COUPLED_UNITS = {"omega": "rad/s", "time": "s", "force": "case force units (|F_i| <= M_i)",
                 "fuel": "case force units x s (sum_i of int |F_i| dt)",
                 "budgets": "sqrt of modal energy (mass-normalised modes)",
                 "energy_bound": "residual energy / initial energy"}


def coupled_verdict(plan) -> str:
    """The first line of the coupled human output."""
    p, fi = plan.problem, plan.fuel_interval
    return (f"robust over every controlled frequency within +-{100 * p.delta:g} % and gains "
            f"within +-{100 * p.gamma:g} %: fuel in [{fmt(fi.lower)}, {fmt(fi.upper)}] "
            f"(certified), residual energy <= {plan.energy_bound:.6g} of the initial "
            f"(epsilon {p.epsilon:g}) proven on {sum(q.cells for q in plan.proofs)} cells")


def _is_coupled(args) -> bool:
    """No ``--mode`` and a case that is not a move case (the two-mass benchmark or a
    user's move case file run the single study)."""
    from imsc_opt.robust.study import BENCHMARK

    if args.mode is not None or (args.case or BENCHMARK) == BENCHMARK:
        return False
    from imsc_opt.cases import load_case
    from imsc_opt.robust.case_problem import is_move_case

    return not is_move_case(load_case(args.case))


def run_coupled(args) -> int:
    """``imsc-opt robust CASE`` without ``--mode``: the coupled robust plan."""
    from imsc_opt.errors import CertificationError, InputError
    from imsc_opt.robust.coupled import (
        DEFAULT_STEPS,
        coupled_problem,
        robust_coupled_optimum,
    )

    for flag, val in (("--shaper", args.shaper), ("--front", args.front or None)):
        if val is not None:
            raise InputError(flag, "no value for the coupled problem (it applies to one "
                             "mode: add --mode R)", val)
    if args.plot:                                   # refused before any work
        from imsc_opt.report.robust_coupled_figures import COUPLED_FIGURE_NAMES
        from imsc_opt.report.robust_figures import check_plot_dir

        check_plot_dir(args.plot, COUPLED_FIGURE_NAMES)
    say = _progress(args.quiet or args.json)
    prob = coupled_problem(args.case, delta=args.delta, epsilon=args.epsilon,
                           gamma=args.gamma, horizon=args.horizon,
                           steps=DEFAULT_STEPS if args.steps is None else args.steps)
    plan = robust_coupled_optimum(prob, progress=say)
    if not plan.robust:
        raise CertificationError(f"robust coupled plan not certified: {plan.reason}")
    figures = []
    if args.plot:
        from imsc_opt.report.robust_coupled_figures import write_coupled_figures

        figures = [str(f) for f in write_coupled_figures(plan, args.plot)]
    if args.json:
        print_json({**coupled_report(plan), "figures": figures})
        return 0
    print(coupled_verdict(plan))
    Ms = ", ".join(f"{m:g}" for m in prob.bounds)
    print(f"case {prob.case}: {prob.c} controlled modes, {prob.m} actuators (|F_i| <= {Ms}), "
          f"T = {prob.T:g} s, N = {prob.N}")
    rows = [[str(q.mode), f"{w:.6g}", f"{q.budget ** 2 / prob.energy0(prob.omega_lo):.4g}",
             str(q.cells)] for q, w in zip(plan.proofs, prob.omega0)]
    print()
    print("per mode (energy budgets proven over the frequency interval and the gain box):")
    print(format_table(["mode", "omega0 (rad/s)", "budget / E0", "cells"], rows, ">>>>"))
    if figures:
        print()
        print("figures: " + ", ".join(figures))
    return 0


def run(args) -> int:
    from imsc_opt.robust.study import NotAvailable, robust_study

    imsc = getattr(args, "imsc", False) or getattr(args, "structures", False)
    if args.zeta_max:
        if imsc or getattr(args, "gap", False):
            raise InputError("--zeta-max", f"0 with --imsc or --gap ({DAMPED_SCOPE})",
                             args.zeta_max)
        if args.steps is None:
            args.steps = SINGLE_STEPS
        return run_damped(args)
    if getattr(args, "gap", False):
        if args.steps is None:
            args.steps = COUPLED_STEPS              # the coupled problem's grid
        return _run_gap(args)
    if args.steps is None and (imsc or args.horizon == "min" or not _is_coupled(args)):
        args.steps = SINGLE_STEPS                   # one mode, two_mass, robust IMSC
    if imsc:
        return _run_imsc(args)
    if args.horizon == "min":
        return run_min_time(args)
    if _is_coupled(args):
        return run_coupled(args)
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


# ------------------------------------------------------------- --horizon min
def min_time_verdict(result) -> str:
    """The first line of the ``--horizon min`` output."""
    r = result
    head = f"robust minimum time on the zero-order-hold grid of step dt = {r.dt:.6g} s: "
    if r.certified:
        return (head + f"T = {r.T_hi:.6g} s (certified: a plan proven robust at "
                f"{r.T_hi:.6g} s, none at {r.T_lo:.6g} s by a Farkas certificate)")
    low = "no horizon proven infeasible" if r.T_lo is None else \
        f"proven infeasible at {r.T_lo:.6g} s"
    return head + f"T in ({r.T_lo or 0:.6g}, {r.T_hi:.6g}] s, not certified ({low})"


def run_min_time(args) -> int:
    """Run ``imsc-opt robust CASE --horizon min`` (module docstring)."""
    from imsc_opt.errors import InputError
    from imsc_opt.robust.min_time import robust_min_time
    from imsc_opt.robust.study import NotAvailable, study_problem

    if args.shaper or args.front or args.plot:
        raise InputError("--horizon", "a time (s) with --shaper, --front or --plot", "min")
    try:
        p, note = study_problem(args.case, delta=args.delta, epsilon=args.epsilon,
                                gamma=args.gamma, mode=args.mode, steps=args.steps)
    except NotAvailable as exc:
        print(f"imsc-opt robust: not available: {exc}", file=sys.stderr)
        return 3
    say = _progress(args.quiet or args.json)
    r = robust_min_time(p, progress=say)
    code = 0 if r.certified else 3
    if args.json:
        print_json({"schema": SCHEMA, "units": UNITS, "case": args.case or "two_mass",
                    "mode": args.mode, "bound": note, "problem": p.to_dict(),
                    "min_time": r.to_dict()})
        return code
    print(min_time_verdict(r))
    print(note)
    print(f"omega in [{p.omega_lo / p.omega0:.6g}, {p.omega_hi / p.omega0:.6g}] omega0 "
          f"(omega0 = {p.omega0:.6g} rad/s), residual <= {p.epsilon:g} ({p.norm}), grid "
          f"of the horizon {p.T:g} s over {p.N} steps"
          + (f", gain error +-{p.gain_error:g}" if p.gain_error else ""))
    rp = r.plan
    print(f"plan at {r.T_hi:.6g} s: fuel in [{fmt(rp.fuel_interval.lower)}, "
          f"{fmt(rp.fuel_interval.upper)}] (certified), residual <= {p.epsilon:g} proven on "
          f"{rp.proof.cells} cells")
    print()
    print("horizons examined by the search (certificates at the bracket's two ends only):")
    print(format_table(["T (s)", "steps", "status"],
                       [[f"{t.T:.6g}", str(t.steps), t.status] for t in
                        sorted(r.trials, key=lambda t: t.steps)], ">><"))
    return code


# ------------------------------------------------------------- --zeta-max
DAMPED_SCOPE = "damping uncertainty is for one mode or two_mass"


def damped_verdict(plan) -> str:
    """The first line of the ``--zeta-max`` output."""
    p, fi = plan.problem, plan.fuel_interval
    where = (f"omega in [{p.omega_lo / p.omega0:.6g}, {p.omega_hi / p.omega0:.6g}] omega0 "
             f"and damping ratio zeta in [0, {p.zeta_max:g}]")
    if not plan.robust:
        return f"not proven robust over {where}: {plan.proof.reason}"
    return (f"robust over {where}: fuel in [{fmt(fi.lower)}, {fmt(fi.upper)}] "
            f"(certified), residual <= {p.epsilon:g} proven on {plan.proof.cells} cells "
            f"(omega x zeta)")


def run_damped(args) -> int:
    """Run ``imsc-opt robust [CASE] --delta D --zeta-max Z`` (module docstring): the
    certified plan over the (omega, zeta) rectangle, and the undamped robust plan's fate
    on the same rectangle (proven, or the leak's witness re-evaluated by ``expm``)."""
    from imsc_opt.errors import InputError
    from imsc_opt.robust.checks import independent_residual
    from imsc_opt.robust.damping import prove_damped
    from imsc_opt.robust.exchange import robust_min_fuel
    from imsc_opt.robust.study import NotAvailable, study_problem

    if args.shaper or args.front or args.plot or args.horizon == "min" or args.gamma:
        raise InputError("--zeta-max", "no --shaper, --front, --plot, --horizon min or "
                         "--gamma beside it", args.zeta_max)
    try:
        p, note = study_problem(args.case, delta=args.delta, epsilon=args.epsilon,
                                mode=args.mode, horizon=args.horizon, steps=args.steps)
    except NotAvailable:
        raise InputError("--zeta-max", f"0 for the coupled problem ({DAMPED_SCOPE})",
                         args.zeta_max) from None
    import dataclasses

    pd = dataclasses.replace(p, zeta_max=args.zeta_max)
    say = _progress(args.quiet or args.json)
    rp = robust_min_fuel(pd, on_iteration=None if say is None else (
        lambda it, n, mx: say(f"exchange {it}: {n} (omega, zeta) pairs, scan max {mx:.6g}")))
    und = robust_min_fuel(p)
    up = prove_damped(pd, und.plan)
    witness = None
    if up.refuted:                  # the refuting cell's centre and corners, by expm
        a, b, z1, z2 = up.worst_cell
        pw = [0.5 * (a + b), a, a, b, b]
        pz = [0.5 * (z1 + z2), z1, z2, z1, z2]
        r = independent_residual(pd, und.levels, pw, pz)
        k = int(r.argmax())
        witness = (pw[k], pz[k], float(r[k]))
    code = 0 if rp.robust else 3
    if args.json:
        print_json({"schema": SCHEMA, "units": UNITS, "case": args.case or "two_mass",
                    "mode": args.mode, "bound": note, "zeta_max": pd.zeta_max,
                    "problem": pd.to_dict(), "robust": rp.to_dict(),
                    "certificates": {"fuel_interval": rp.fuel_interval.to_dict(),
                                     "robustness_proof": rp.proof.to_dict()},
                    "undamped_plan": {"fuel": und.fuel, "proof": up.to_dict(),
                                      "leak_expm": None if witness is None else
                                      dict(zip(("omega", "zeta", "residual"), witness))}})
        return code
    print(damped_verdict(rp))
    print(note)
    print(f"omega0 = {p.omega0:.6g} rad/s, T = {p.T:g} s, N = {p.N}, norm: {p.norm} (on "
          f"q + i q'/omega of the damped mode)")
    if witness is not None and witness[2] <= p.epsilon:
        print(f"the undamped robust plan (fuel {fmt(und.fuel)}): refuted by the closed form "
              f"but not confirmed by expm ({witness[2]:.6g} <= {p.epsilon:g}): {up.reason}")
    elif witness is not None:
        print(f"the undamped robust plan (fuel {fmt(und.fuel)}) leaks on this rectangle: "
              f"residual {witness[2]:.6g} > {p.epsilon:g} at omega = {witness[0]:.6g} "
              f"rad/s, zeta = {witness[1]:.4g} (expm propagation)")
    elif up.proven:
        print(f"the undamped robust plan (fuel {fmt(und.fuel)}) is also proven on this "
              f"rectangle ({up.cells} cells)")
    else:
        print(f"the undamped robust plan (fuel {fmt(und.fuel)}): {up.reason}")
    return code
