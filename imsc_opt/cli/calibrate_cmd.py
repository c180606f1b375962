"""``imsc-opt calibrate``: fit the unpublished block properties to Table 6.1."""

from __future__ import annotations

import sys

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.structure.calibrate import FIT_FIELDS, calibrate_blocks, check_fit_options
from imsc_opt.structure.lattice import LatticeParams

#: units of the --json output's numbers (:func:`imsc_opt.formatting.with_schema`)
UNITS = {"block.size": "in", "block.mass": "lbf s^2/in", "block.inertia_x": "lbf s^2 in",
         "block.inertia_y": "lbf s^2 in", "target": "rad/s", "model": "rad/s",
         "relative_residual": "-", "rms": "-"}


def register(sub) -> None:
    p = sub.add_parser(
        "calibrate", help="fit block mass/inertias/size to the Table 6.1 frequencies",
        description="Least-squares fit of the rigid-block properties the report does not give "
                    "to the twelve published natural frequencies (Table 6.1), reporting the "
                    "residual of every mode. The default case's blocks come from "
                    "--fit mass,inertia_x,inertia_y,size --starts 10 --seed 1.",
        epilog="example: imsc-opt calibrate --fit mass,inertia_x,inertia_y,size --starts 10 "
               "--seed 1")
    p.add_argument("--fit", default=",".join(FIT_FIELDS),
                   help="comma-separated block fields to fit (mass, inertia_x, inertia_y, size)")
    p.add_argument("--starts", type=int, default=4, help="number of starting points")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starting points")
    p.add_argument("--configuration", default="cable", choices=["cable", "free"])
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def verdict(res) -> str:
    """The one-line answer of ``imsc-opt calibrate``, from the fit's own numbers."""
    worst = max(abs(float(e)) for e in res.relative_residual)
    return (f"the fitted blocks reproduce Table 6.1's {len(res.target)} frequencies to "
            f"{100 * res.rms:.2f} % RMS (largest residual {100 * worst:.1f} %)")


def run(args) -> int:
    from imsc_opt.budget import check_count
    from imsc_opt.errors import InputError

    if args.starts < 1:
        raise InputError("--starts", "a whole number >= 1", args.starts)
    check_count("--starts", args.starts, "calibration starts")
    fit = tuple(f.strip() for f in args.fit.split(",") if f.strip())
    check_fit_options(fit, args.starts, args.seed)
    if not args.quiet:
        print(f"fitting {', '.join(fit)} from {args.starts} starting points ...",
              file=sys.stderr)
    res = calibrate_blocks(LatticeParams(configuration=args.configuration), fit=fit,
                           starts=args.starts, seed=args.seed)
    b = res.params.block
    block = {"size": b.size, "mass": b.mass, "inertia_x": b.inertia_x, "inertia_y": b.inertia_y}
    if args.json:
        print_json({"block": block, "target": res.target, "model": res.model,
                    "relative_residual": res.relative_residual, "rms": res.rms,
                    "symmetry": list(res.symmetry), "success": res.success,
                    "message": res.message}, kind="calibrate", units=UNITS)
        return 0
    print(verdict(res))
    rows = [[r + 1, fmt(t), fmt(m), f"{100 * e:+.1f}", s] for r, (t, m, e, s) in
            enumerate(zip(res.target, res.model, res.relative_residual, res.symmetry))]
    print(format_table(["mode", "Table 6.1 (rad/s)", "model (rad/s)", "residual (%)", "sym"],
                       rows, ">>>><"))
    print(f"RMS residual {100 * res.rms:.2f} %  ({res.message})")
    print("block: " + ", ".join(f"{k} = {fmt(float(v), 4)}" for k, v in block.items()))
    return 0
