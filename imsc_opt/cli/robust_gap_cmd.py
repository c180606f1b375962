"""``imsc-opt robust CASE --gap``: the robust decomposition gap
(:func:`imsc_opt.robust.gap.robust_gap`).

``imsc-opt robust CASE --gap --delta D [--epsilon E] [--horizon T] [--steps N] [--front]
[--json] [--quiet]``.  The verdict first (the certified interval of
``J_imsc_robust / J*_robust`` on the grid, beside the nominal gap), then both fuels;
``--front`` adds the gap at every frequency half-width of
:data:`imsc_opt.robust.gap.FRONT_DELTAS`.  Options that do not apply (``--mode``,
``--shaper``, ``--imsc``, ``--structures``, ``--plot``, ``--horizon min``) are refused by
name; gain errors are refused with the reason (exit 3), as for robust IMSC.
"""

from __future__ import annotations

import sys

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.formatting import schema_name

SCHEMA = schema_name("robust_gap")
UNITS = {"fuel": "case force units x s (sum_i int |F_i| dt)", "ratio": "1",
         "delta": "relative frequency half-width", "horizon": "s",
         "epsilon": "residual energy at T / initial energy of the controlled modes"}


def add_gap_arguments(p) -> None:
    """The ``--gap`` flag of ``imsc-opt robust``."""
    p.add_argument("--gap", action="store_true",
                   help="the robust decomposition gap J_imsc_robust / J*_robust of a lattice "
                        "case (both plans certified on the same grid); with --front, its "
                        "front over delta")


def verdict(g) -> str:
    """The first line of the human output."""
    nom = "" if g.nominal_ratio is None else f", nominal gap {g.nominal_ratio:.4g}"
    return (f"robust gap of {g.case} over +-{100 * g.delta:g} % in every controlled "
            f"frequency: J_imsc_robust / J*_robust in [{g.ratio_lower:.5g}, "
            f"{g.ratio_upper:.5g}] (certified on N = {g.steps} steps{nom})")


def _check(args) -> None:
    for flag, value in (("--mode", args.mode), ("--shaper", args.shaper),
                        ("--imsc", args.imsc or None), ("--structures", args.structures or None),
                        ("--plot", args.plot)):
        if value is not None:
            raise InputError(flag, "not given with --gap", value)
    if args.horizon == "min":
        raise InputError("--horizon", "a time in seconds with --gap", "min")
    if args.case in (None, "two_mass"):
        raise InputError("CASE", "a lattice case with one actuator per controlled mode for "
                         "--gap (two_mass has no IMSC)", args.case or "two_mass")


def _rows(gaps) -> list:
    return [[f"{100 * g.delta:g}", fmt(g.imsc_fuel), f"[{fmt(g.global_lower)}, "
             f"{fmt(g.global_upper)}]", f"[{g.ratio_lower:.5g}, {g.ratio_upper:.5g}]"]
            for g in gaps]


def run_gap(args, progress) -> int:
    """Run ``imsc-opt robust CASE --gap`` (module docstring)."""
    from imsc_opt.robust.gap import FRONT_DELTAS, robust_gap, robust_gap_front
    from imsc_opt.robust.study import NotAvailable

    _check(args)
    try:
        g = robust_gap(args.case, delta=args.delta, epsilon=args.epsilon, steps=args.steps,
                       horizon=args.horizon, progress=progress) if args.gamma == 0 else None
        if g is None:
            from imsc_opt.robust.imsc import GAMMA_REFUSED

            raise NotAvailable(GAMMA_REFUSED)
        front = robust_gap_front(args.case, deltas=FRONT_DELTAS, epsilon=args.epsilon,
                                 steps=args.steps, horizon=args.horizon,
                                 progress=progress) if args.front else ()
    except NotAvailable as exc:
        print(f"imsc-opt robust: not available: {exc}", file=sys.stderr)
        return 3
    if args.json:
        print_json({"schema": SCHEMA, "units": UNITS, **g.to_dict(),
                    "front": [x.to_dict() for x in front]})
        return 0
    print(verdict(g))
    print(f"T = {g.horizon:g} s, N = {g.steps} steps, epsilon {g.epsilon:g}, nominal gains")
    print(f"J_imsc_robust = {fmt(g.imsc_fuel)} (robust IMSC, total residual <= "
          f"{g.imsc_residual_bound:.4g} proven; nominal plans on the grid "
          f"{fmt(g.imsc_nominal_fuel)}, closed-form IMSC {fmt(g.imsc_closed_form_fuel)})")
    print(f"J*_robust in [{fmt(g.global_lower)}, {fmt(g.global_upper)}] (robust coupled "
          f"optimum, residual <= {g.global_energy_bound:.4g} proven)")
    if front:
        print()
        print("front over delta (each point certified):")
        print(format_table(["delta %", "J_imsc_robust", "J*_robust", "gap"], _rows(front),
                           ">>>>"))
    return 0
