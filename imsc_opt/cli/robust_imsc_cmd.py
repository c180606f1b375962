"""``imsc-opt robust CASE --imsc``: robust IMSC, every controlled mode made robust on its
own and the actuator forces synthesised (:func:`imsc_opt.robust.imsc.robust_imsc`).

``imsc-opt robust CASE --imsc --delta D [--epsilon E] [--horizon T] [--steps N]
[--structures] [--json] [--plot DIR] [--quiet]``.  The verdict first (the synthesised
fuel ``J_imsc_robust`` and the proven total residual over the frequency box), then the
per-mode table, the nominal comparison and the actuator bounds; ``--structures`` adds the
forces, robust and nominal, on the perturbed lattices
(:func:`imsc_opt.robust.structure.forces_on_structures`).

The options of the single-mode study that do not apply (``--mode``, ``--shaper``,
``--front``) are refused with ``--imsc``; ``--gamma`` above 0 is refused with the reason
(exit 3, :data:`imsc_opt.robust.imsc.GAMMA_REFUSED`).
"""

from __future__ import annotations

import sys

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.formatting import schema_name

SCHEMA = schema_name("robust_imsc")
UNITS = {"omega": "rad/s", "ratio": "omega / omega0", "time": "s",
         "fuel": "case force units x s (sum_i int |F_i| dt)",
         "modal fuel": "int |N_r| dt", "force": "case force units",
         "residual": "energy at T / initial energy of the controlled modes",
         "structures": "energies at T / initial energy of the perturbed controlled modes"}


def add_imsc_arguments(p) -> None:
    """The ``--imsc`` and ``--structures`` flags of ``imsc-opt robust``."""
    p.add_argument("--imsc", action="store_true",
                   help="robust IMSC of a lattice case: every controlled mode made robust "
                        "on its own, forces synthesised by F = C^-1 N")
    p.add_argument("--structures", action="store_true",
                   help="with --imsc: also the robust and nominal forces on the perturbed "
                        "lattices (stiffness, mass, tension +-5 %%, random combinations)")


def verdict(res) -> str:
    """The first line of the human output."""
    state = "robust" if res.robust else "NOT robust"
    return (f"robust IMSC of {res.case} over +-{100 * res.delta:g} % in every controlled "
            f"frequency: {state}, total residual <= {res.residual_bound:.4g} proven "
            f"(epsilon {res.epsilon:g}); J_imsc_robust = {fmt(res.fuel)} "
            f"(nominal {fmt(res.nominal_fuel)}, leaving up to "
            f"{res.nominal_worst:.3g} over the box)")


def report(res, structures=()) -> dict:
    """The JSON document."""
    return {"schema": SCHEMA, "units": UNITS, **res.to_dict(),
            "structures": [s.to_dict() for s in structures]}


def _check_options(args) -> None:
    for flag, value in (("--mode", args.mode), ("--shaper", args.shaper),
                        ("--front", args.front or None)):
        if value is not None:
            raise InputError(flag, "not given with --imsc (every controlled mode is made "
                             "robust)", value)
    if getattr(args, "horizon", None) == "min":
        raise InputError("--horizon", "a time in seconds with --imsc (the robust minimum "
                         "time is for one mode or the two-mass benchmark)", "min")
    if args.case in (None, "two_mass"):
        raise InputError("CASE", "a lattice case with actuators for --imsc (two_mass has "
                         "no IMSC)", args.case or "two_mass")


def _mode_rows(res) -> list:
    rows = []
    for m in res.modes:
        if m.status == "at rest":
            rows.append([str(m.mode), fmt(m.omega0), "-", "at rest", "0", "0", "0", "0"])
            continue
        rows.append([str(m.mode), fmt(m.omega0), fmt(m.bound), m.status,
                     fmt(m.robust.fuel), fmt(m.nominal.fuel), f"{m.residual_bound:.4g}",
                     f"{m.nominal_worst:.4g}"])
    return rows


def _structure_rows(cov) -> list:
    rows = []
    for r in (cov.nominal,) + cov.runs:
        p = r.perturbation
        rows.append([f"{100 * p['stiffness']:+.2f}", f"{100 * p['mass']:+.2f}",
                     f"{100 * p['tension']:+.2f}",
                     f"{min(r.ratio):.4f}-{max(r.ratio):.4f}",
                     "yes" if r.all_inside else "no", f"{r.controlled:.4g}",
                     f"{r.uncontrolled:.4g}", f"{r.spillover:.4g}"])
    return rows


def run_imsc(args, progress) -> int:
    """``imsc-opt robust CASE --imsc`` (module docstring)."""
    from imsc_opt.robust.imsc import robust_imsc
    from imsc_opt.robust.study import NotAvailable

    _check_options(args)
    if args.plot:                                   # refused before any work
        from imsc_opt.report.robust_imsc_figures import check_imsc_plot_dir

        check_imsc_plot_dir(args.plot)
    try:
        res = robust_imsc(args.case, delta=args.delta, epsilon=args.epsilon,
                          gamma=args.gamma, steps=args.steps, horizon=args.horizon,
                          progress=progress)
    except NotAvailable as exc:
        print(f"imsc-opt robust: not available: {exc}", file=sys.stderr)
        return 3
    covs = ()
    if args.structures:
        from imsc_opt.robust.structure import forces_on_structures

        covs = tuple(forces_on_structures(args.case, res.piecewise(nominal), delta=res.delta,
                                          label=label, progress=progress)
                     for label, nominal in (("robust IMSC", False), ("nominal IMSC", True)))
    figures = []
    if args.plot:
        from imsc_opt.report.robust_imsc_figures import write_robust_imsc_figures

        figures = [str(f) for f in write_robust_imsc_figures(res, args.plot)]
    if args.json:
        print_json({**report(res, covs), "figures": figures})
        return 0 if res.robust else 3
    print(verdict(res))
    print(f"T = {res.horizon:g} s, N = {res.steps} steps; epsilon split: {res.split}; "
          f"modal bounds Nhat (5.23) from M = "
          + ",".join(f"{m:g}" for m in sorted(set(res.bounds))))
    print()
    print("per mode (residual: E_r(T) / E_r(0); robust proven over the interval, nominal "
          "attained at a frequency of it):")
    print(format_table(["mode", "omega0", "Nhat", "status", "modal fuel", "nominal",
                        "robust residual <=", "nominal residual"], _mode_rows(res),
                       "<>><>>>>"))
    print()
    print(f"actuator fuel sum_i int |F_i| dt: robust {fmt(res.fuel)}, nominal "
          f"(same grid and epsilon) {fmt(res.nominal_fuel)} ({100 * res.price:+.3g} %), "
          f"closed-form IMSC (exact rest, audited) {fmt(res.closed_form_fuel)}")
    over = "within" if res.within_bounds else "EXCEED"
    print("actuator bounds: peak |F_i| / M_i = "
          + ", ".join(f"{x:.3g}" for x in res.peak_ratio)
          + f" ({over} |F_i| <= M_i; sum bound (5.22) "
          + ("holds" if res.sum_bound_holds else "VIOLATED") + ")")
    for cov in covs:
        print()
        print(f"{cov.label} forces on the perturbed lattices (energies relative to the "
              f"controlled modes' initial energy; {cov.covered} of {len(cov.runs)} inside "
              f"the frequency box):")
        print(format_table(["stiffness %", "mass %", "tension %", "omega'/omega0",
                            "in box", "controlled", "uncontrolled", "spillover"],
                           _structure_rows(cov), ">>>>>>>>"))
        print("omega'/omega0 per controlled mode over the runs: "
              + "; ".join(f"{i + 1}: {a:.4f}-{b:.4f}"
                          for i, (a, b) in enumerate(cov.ratio_range)))
    if figures:
        print()
        print("figures: " + ", ".join(figures))
    return 0 if res.robust else 3
