"""Speed of the dual path to the certified continuous-time optimum (issue 11).

Run:  python benchmarks/bench_dual.py [--growth]      (about a minute; --growth: 6..60)

Side by side in one run, on the Ch. VI case (six modes, six actuators, ``|F_i| <= 100``,
``T = 5`` s, the modal impulse state):

* the dual path :func:`~imsc_opt.transcribe.dual.dual_optimum` (LP of 200 steps as warm
  start, Newton on switch times and multiplier, certificate) -- target at most 50 ms;
* today's path: LP at ``K = 2000`` + :func:`certified_switch_times` (IPOPT refinement,
  certificate) -- the 0.57 s of the issue;
* the plain cvxpy condensed model at ``K = 2000`` (defaults; an LP value on the grid, not
  certified, O(h^2) above the optimum);

with the certified values, which must agree within the certificates (1e-9 relative).
Then a 30-mode / 30-actuator synthetic problem (participation matrix ``Q + 0.3 I``,
``Q`` random orthogonal: ``kappa1(C)`` printed, below 100) and, with ``--growth``, the
dual path's time for 6..60 modes with a fitted exponent (and a PNG plot when matplotlib
is available: ``benchmarks/bench_dual_growth.png``).  Times are wall-clock medians;
the machine is shared, so the ratios are the figures to compare.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lp import ch6_problem, median_time, naive_cvxpy, synthetic_problem  # noqa: E402

from imsc_opt.transcribe.dual import DualFailure, dual_optimum  # noqa: E402
from imsc_opt.transcribe.lp import solve_fuel_lp  # noqa: E402
from imsc_opt.transcribe.nlp import certified_switch_times  # noqa: E402


def ok(flag: bool) -> str:
    return "ok" if flag else "MISSED"


def today(p, K: int = 2000):
    return certified_switch_times(p, solve_fuel_lp(p, K))


def kappa1(p) -> float:
    C = p.B[1::2]
    return float(np.linalg.norm(C, 1) * np.linalg.norm(np.linalg.inv(C), 1))


def main(growth: bool) -> None:
    p = ch6_problem()
    solve_fuel_lp(p, 100)
    dual_optimum(p)                              # warm-up: imports, caches
    t_dual, d = median_time(lambda: dual_optimum(p), 7)
    t_today, c = median_time(lambda: today(p), 3)
    t_cvx, v_cvx = median_time(lambda: naive_cvxpy(p, 2000), 3)
    rel = abs(d.upper - c.upper) / c.upper
    (l1, u1), (l2, u2) = d.certificate.interval, c.certificate.interval
    overlap = l1 <= u2 * (1 + 1e-12) and l2 <= u1 * (1 + 1e-12)
    print(f"Ch. VI case: {p.n // 2} modes, {p.m} actuators, M = 100, T = 5 s")
    print(f"  dual path (LP K=200 + Newton + certificate): {t_dual * 1e3:8.1f} ms "
          f"[{ok(t_dual <= 0.05)} <= 50 ms]  J = {d.upper:.13f}  interval {d.gap:.1e}  "
          f"({d.iterations} Newton iterations, structure {d.source})")
    print(f"  today (LP K=2000 + IPOPT refinement + cert): {t_today * 1e3:8.1f} ms "
          f"          J = {c.upper:.13f}  interval {c.gap:.1e}")
    print(f"  plain cvxpy condensed K=2000 (not certified): {t_cvx * 1e3:7.1f} ms "
          f"          J_h = {v_cvx:.13f}")
    print(f"  speed-up {t_today / t_dual:.1f}x [{ok(t_today / t_dual >= 10)} >= 10x] over "
          f"today, {t_cvx / t_dual:.1f}x over plain cvxpy; |J_dual - J_today| / J = "
          f"{rel:.1e} [{ok(rel <= 1e-9 and overlap)} <= 1e-9, intervals overlap]")

    q = synthetic_problem(30)
    for K in (200, 2000):
        try:
            t30, d30 = median_time(lambda K=K: dual_optimum(q, lp_steps=K), 1)
        except DualFailure as exc:
            print(f"30 modes / 30 actuators (kappa1(C) = {kappa1(q):.1f}), warm start "
                  f"K = {K}: dual path did not certify [MISSED] ({str(exc)[:160]})")
            continue
        print(f"30 modes / 30 actuators (kappa1(C) = {kappa1(q):.1f}), warm start K = {K}:"
              f" dual path {t30:.3f} s [{ok(t30 <= 2)} <= 2 s]  J = {d30.upper:.12f}  "
              f"interval {d30.gap:.1e}")
        break
    if not growth:
        return
    cs, ts = [], []
    print("growth with the number of modes (synthetic, actuators = modes):")
    for nm in (6, 10, 15, 20, 30, 40, 50, 60):
        r = synthetic_problem(nm)
        try:
            t, dr = median_time(lambda r=r: dual_optimum(r), 3 if nm <= 20 else 1)
        except DualFailure as exc:
            print(f"    {nm:3d} modes: failed ({exc})")
            continue
        cs.append(nm)
        ts.append(t)
        print(f"    {nm:3d} modes: {t:7.3f} s  interval {dr.gap:.1e}, "
              f"{dr.iterations} iterations, kappa1 {kappa1(r):.1f}")
    if len(cs) >= 3:
        k, _ = np.polyfit(np.log(cs), np.log(ts), 1)
        print(f"    fitted exponent: time ~ modes^{k:.2f}")
        try:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig, ax = plt.subplots(figsize=(5, 3.5))
            ax.loglog(cs, ts, "o-", label=f"dual path (slope {k:.2f})")
            ax.set(xlabel="modes (= actuators)", ylabel="certified optimum (s)")
            ax.grid(alpha=0.3, which="both")
            ax.legend()
            out = Path(__file__).resolve().parent / "bench_dual_growth.png"
            fig.tight_layout()
            fig.savefig(out, dpi=120)
            print(f"    plot: {out}")
        except ImportError:
            pass


if __name__ == "__main__":
    main("--growth" in sys.argv)
