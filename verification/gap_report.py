"""Optimality gaps of the IMSC decomposition: Ch. VI at M = 100, 180, 200 and the free lattice.

Run:  python verification/gap_report.py [--out reports/gap.md]

For each case: the modal closed-form fuel, the IMSC actuator fuel, the certified global
optimum with its interval, the norm-one bounds, the ratio, the largest |F_i|/M_i, the LQR
design's fuel and the global problem with the residual modes at rest; then the
fuel-versus-final-time curve of the default case.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from imsc_opt.gap import fuel_versus_time, optimality_gap

CASES = [("ch6-m100", None), ("ch6-m180", None), ("ch6-m200", None), ("free", None)]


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
    for name, bound in CASES:
        g = optimality_gap(name, bound=bound)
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
    lines += ["", f"Wall time {time.perf_counter() - t0:.0f} s."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
