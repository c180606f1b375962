"""Optimality gaps of the IMSC decomposition: Ch. VI at M = 100, 180, 200 and the free lattice.

Run:  python verification/gap_report.py [--out reports/gap.md]

For each case: the modal closed-form fuel, the IMSC actuator fuel, the certified global
optimum with its interval, the norm-one bounds, the ratio, the largest |F_i|/M_i, the LQR
design's fuel and the global problem with the residual modes at rest; then the
fuel-versus-final-time curve of the default case; then the anatomy of the gap (issue 10:
the certified ladder J_global <= J_box <= J_imsc, the allocated bounds and the minimum
times, :func:`imsc_opt.anatomy.ladder.gap_anatomy`) for ch6-m100 and the free lattice.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from imsc_opt.gap import fuel_versus_time, optimality_gap

CASES = [("ch6-m100", None), ("ch6-m180", None), ("ch6-m200", None), ("free", None)]


ANATOMY_CASES = ("ch6-m100", "free")


def anatomy_lines(gaps: dict) -> list[str]:
    """The ladder and the minimum times of :data:`ANATOMY_CASES` (Markdown)."""
    from imsc_opt.anatomy.ladder import gap_anatomy
    from imsc_opt.control_setup import control_setup

    res = {}
    for name in ANATOMY_CASES:
        g = gaps[name]
        res[name] = gap_anatomy(control_setup(name), g.bounds, g.horizon, J_imsc=g.J_imsc,
                                imsc_within_bounds=g.individual_bounds_hold,
                                J_global=g.J_global, J_global_lower=g.J_global_lower)

    def f(v, d=8):
        return "-" if v is None else f"{v:.{d}g}"

    def row(label, fn):
        return f"| {label} | " + " | ".join(fn(res[n]) for n in ANATOMY_CASES) + " |"

    head = "| | " + " | ".join(ANATOMY_CASES) + " |"
    out = ["", "## Anatomy of the gap (T = 5 s; `imsc-opt gap CASE --json`)", "",
           "`J_box`: the coupled minimum fuel inside IMSC's modal box `|(C F)_r| <= "
           "Nhat_r` (5.23), a feasible corrected control and a proven continuous-time "
           "Lagrangian lower bound.  `loss_objective = J_imsc / J_box`, `loss_box = J_box "
           "/ J_global` (product: the ratio).  `J_imsc_allocated`: the closed-form design "
           "with bounds allocated in `|C^-1| Nhat <= M` (global for the separable bound, "
           "local for the actuator fuel).  Minimum times: IMSC with (5.23) and allocated "
           "bounds; the coupled problem's, proven feasible, and the horizon proven "
           "infeasible by a Farkas vector.", "", head,
           "|---|" + "---:|" * len(ANATOMY_CASES),
           row("J_global [lower]", lambda a: f"{f(a.J_global, 10)} [{f(a.J_global_lower, 10)}]"),
           row("J_box [lower]", lambda a: f"{f(a.J_box)} [{f(a.J_box_lower)}]"
               + ("" if a.J_box_certified else " (proven bounds, not certified)")),
           row("J_imsc_allocated (its stable digits)",
               lambda a: f(a.J_imsc_allocated, min(6, a.allocation.fuel_digits))),
           row("J_imsc (5.23)", lambda a: f(a.J_imsc, 6)),
           row("loss_objective", lambda a: f(a.loss_objective, 5)),
           row("loss_box [proven interval]", lambda a: f"{f(a.loss_box, 6)} "
               f"[{f(a.loss_box_interval[0], 6)}, {f(a.loss_box_interval[1], 6)}]"
               + ("" if a.loss_certified else " (not certified)")),
           row("allocated Nhat (one minimiser, not unique)",
               lambda a: ", ".join(f"{v:.4g}" for v in a.bounds_allocated)),
           row("T_min IMSC (5.23) (s)", lambda a: f(a.minimum_time.imsc, 6)),
           row("T_min IMSC allocated (s)", lambda a: f(a.minimum_time.imsc_allocated, 6)),
           row("T_min coupled, proven bracket (s)", lambda a: f"({f(a.minimum_time.global_lower)}, "
               f"{f(a.minimum_time.global_)}]")]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="reports/gap.md")
    args = ap.parse_args()
    t0 = time.perf_counter()
    lines = ["# Optimality gap of the modal decomposition", "",
             "Regenerate: `python verification/gap_report.py --out reports/gap.md` "
             "(from the repository root, in the project's virtualenv).", "",
             "All fuels in lbf s (actuator fuel `int sum_i |F_i| dt` unless marked modal). "
             "`J_global` is the certified global optimum (LP transcription refined by "
             "switch-time optimisation; the interval is the weak-duality certificate). "
             "Common final time T: the case horizon (5 s).", "",
             "| case | T (s) | J_modal (modal) | J_imsc | J_global | certificate | "
             "sum L_r/‖C‖₁ | ‖C⁻¹‖₁ J_modal | J_imsc/J_global | max abs(F_i)/M_i | J_lqr | "
             "J_global, all 12 modes at rest |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    gaps = {}
    for name, bound in CASES:
        g = optimality_gap(name, bound=bound)
        gaps[name] = g
        all_modes = "-" if g.J_global_all_modes is None else f"{g.J_global_all_modes:.6g}"
        lines.append(
            f"| {name} | {g.horizon:g} | {g.J_modal:.6g} | {g.J_imsc:.6g} | "
            f"{g.J_global:.10g} | {g.certificate_gap:.1e} | {g.lower_bound:.4g} | "
            f"{g.upper_bound:.4g} | {g.ratio:.4g} | {g.max_force_ratio:.4g} | "
            f"{g.J_lqr:.6g} | {all_modes} |")
    curve = fuel_versus_time("ch6", horizons=[0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0],
                             steps=1000)
    lines += ["", "## Fuel against the common final time (ch6, M = 100; LP values, "
              "K = 1000)", "", "| T (s) | J_imsc | J_global (LP) | note |",
              "|---:|---:|---:|---|"]
    for r in curve["rows"]:
        jg = "-" if r["J_global_lp"] is None else f"{r['J_global_lp']:.6g}"
        lines.append(f"| {r['horizon']:g} | {r['J_imsc']:.6g} | {jg} | {r['note'][:80]} |")
    lines += anatomy_lines(gaps)
    lines += ["", f"Wall time {time.perf_counter() - t0:.0f} s."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
