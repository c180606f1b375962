"""Growth of the dual path's certified optimum with the number of modes.

Run:  python benchmarks/bench_dual_growth.py [--modes 6,10,15,20,30,40,60] [--lp-up-to 20]

For each ``c`` the lattice problem of :func:`~imsc_opt.optimum.lattice_problem.
lattice_problem` (8 x 4 bays, 135 DOF; ``c`` modes, ``c`` actuators chosen for a small
``kappa1(C)``; unit impulse off the mirror axes; ``|F_i| <= 1`` lbf, ``T = 1.5`` s) is
solved by the dual path (:func:`~imsc_opt.optimum.dual.dual_optimum`, certified within
1e-9) and, up to ``--lp-up-to`` modes, by the LP path (LP at ``K = 2000`` +
:func:`~imsc_opt.optimum.nlp.certified_switch_times`, certified within 1e-6) in the
same run; the two certified intervals must overlap.  Wall-clock time of one solve each
(after a warm-up of the solvers), a log-log least-squares exponent of the dual path's
times, the plot ``reports/dual_growth.png`` and the table ``reports/dual_growth.md``.
One BLAS thread (the machine is shared: OpenBLAS threads under oversubscription make the
dense solves tens of times slower).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from imsc_opt.errors import InputError, SolverError  # noqa: E402
from imsc_opt.optimum.dual import dual_optimum  # noqa: E402
from imsc_opt.optimum.dual_ascent import DualFailure
from imsc_opt.optimum.lattice_problem import lattice_problem  # noqa: E402
from imsc_opt.optimum.lp import solve_fuel_lp  # noqa: E402
from imsc_opt.optimum.nlp import certified_switch_times  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
#: The regime of the growth study: resolved bang arcs (``T`` about 3.5 times the
#: minimum time at 30 modes), not the near-impulsive Ch. VI regime (M = 100 lbf, T = 5 s).
M_BOUND, HORIZON = 1.0, 1.5


def lp_path(p, K: int = 2000):
    return certified_switch_times(p, solve_fuel_lp(p, K))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", default="6,10,15,20,30,40,60")
    ap.add_argument("--lp-up-to", type=int, default=20,
                    help="run the LP path too up to this many modes")
    ap.add_argument("--out", default=str(ROOT / "reports" / "dual_growth"))
    args = ap.parse_args(argv)
    modes = [int(v) for v in args.modes.split(",")]
    load = os.getloadavg()
    solve_fuel_lp(lattice_problem(6, M=M_BOUND, T=HORIZON).problem, 50)   # warm-up
    rows = []
    for c in modes:
        L = lattice_problem(c, M=M_BOUND, T=HORIZON)
        p = L.problem
        row = {"c": c, "kappa1": L.kappa1, "wmax": float(L.omegas.max()), "dual": None,
               "lp": None, "note": ""}
        t0 = time.perf_counter()
        try:
            d = dual_optimum(p)
            row.update(dual=time.perf_counter() - t0, J=d.upper, gap=d.gap,
                       K=d.lp_steps, interval=d.certificate.interval)
        except DualFailure as exc:
            row["note"] = f"dual fell back: {str(exc)[:120]}"
        if c <= args.lp_up_to:
            t0 = time.perf_counter()
            try:
                r = lp_path(p)
                row["lp"] = time.perf_counter() - t0
                row["lp_J"] = r.upper
                if row["dual"] is not None:
                    (l1, u1), (l2, u2) = row["interval"], r.certificate.interval
                    s = 1e-12 * max(abs(u1), abs(u2))
                    row["agree"] = l1 <= u2 + s and l2 <= u1 + s
            except (SolverError, InputError) as exc:
                row["note"] += f" LP path: {str(exc)[:120]}"
        rows.append(row)
        print(f"{c:3d} modes: kappa1 {L.kappa1:6.1f}, w_max {row['wmax']:7.1f} rad/s, "
              + (f"dual {row['dual']:7.2f} s (K={row['K']}, J = {row['J']:.10f}, "
                 f"interval {row['gap']:.1e})" if row["dual"] is not None else "dual -")
              + (f", LP path {row['lp']:7.2f} s (ratio {row['lp'] / row['dual']:.1f}x, "
                 f"agree {row.get('agree')})" if row["lp"] and row["dual"] else "")
              + (f"  [{row['note']}]" if row["note"] else ""), flush=True)
    ok = [(r["c"], r["dual"]) for r in rows if r["dual"] is not None]
    k = None
    if len(ok) >= 3:
        k = float(np.polyfit(np.log([c for c, _ in ok]), np.log([t for _, t in ok]), 1)[0])
        print(f"fitted exponent (log-log least squares): time ~ modes^{k:.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    lines = ["# Growth of the dual path with the number of modes\n\n",
             f"`python benchmarks/bench_dual_growth.py --modes {args.modes} --lp-up-to "
             f"{args.lp_up_to}`: lattice 8 x 4 bays (135 DOF), c modes and c actuators, "
             f"|F_i| <= {M_BOUND:g} lbf, T = {HORIZON:g} s, unit impulse; one process, one "
             f"BLAS thread, on the 2-core machine, {time.strftime('%Y-%m-%d %H:%M')}, "
             f"load average {load[0]:.1f} at the start and {os.getloadavg()[0]:.1f} at "
             "the end (a shared machine inflates the absolute times; the ratios are "
             "measured side by side).\n\n",
             "| modes | kappa1(C) | w_max (rad/s) | warm-start K | dual (s) | interval | "
             "LP path (s) | LP / dual | intervals overlap |\n",
             "|---|---|---|---|---|---|---|---|---|\n"]
    for r in rows:
        dual = f"{r['dual']:.2f}" if r["dual"] is not None else "fell back"
        gap = f"{r['gap']:.1e}" if r["dual"] is not None else "-"
        lpt = f"{r['lp']:.2f}" if r["lp"] else "-"
        ratio = f"{r['lp'] / r['dual']:.1f}" if r["lp"] and r["dual"] else "-"
        lines.append(f"| {r['c']} | {r['kappa1']:.1f} | {r['wmax']:.1f} | "
                     f"{r.get('K', '-')} | {dual} | {gap} | {lpt} | {ratio} | "
                     f"{r.get('agree', '-')} |\n")
    if k is not None:
        lines.append(f"\nFitted exponent (log-log least squares over the certified "
                     f"points): time ~ modes^{k:.2f}.\n")
    notes = [f"- {r['c']} modes: {r['note']}\n" for r in rows if r["note"]]
    if notes:
        lines += ["\n"] + notes
    out.with_suffix(".md").write_text("".join(lines))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5.5, 3.8))
        if ok:
            ax.loglog(*zip(*ok), "o-", label="dual path" + (f" (slope {k:.2f})" if k else ""))
        lp = [(r["c"], r["lp"]) for r in rows if r["lp"]]
        if lp:
            ax.loglog(*zip(*lp), "s--", label="LP K=2000 + refinement")
        ax.set(xlabel="modes (= actuators)", ylabel="certified optimum (s)",
               title="lattice 8x4, |F| <= 1 lbf, T = 1.5 s")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
        fig.tight_layout()
        fig.savefig(out.with_suffix(".png"), dpi=120)
    except ImportError:
        print("matplotlib not installed: no plot")
    print(f"table: {out.with_suffix('.md')}, plot: {out.with_suffix('.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
