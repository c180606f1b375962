"""Speed of the dual path to the certified continuous-time optimum (issue 11).

Run:  python benchmarks/bench_dual.py      (a few minutes; the growth 6..60:
      python benchmarks/bench_dual_growth.py)

Side by side in one run, on the Ch. VI case (six modes, six actuators, ``|F_i| <= 100``,
``T = 5`` s, the modal impulse state):

* the dual path :func:`~imsc_opt.optimum.dual.dual_optimum` (its warm-start LP, 764
  steps here, Newton on switch times and multiplier, certificate) -- target at most 50 ms;
* today's path: LP at ``K = 2000`` + :func:`certified_switch_times` (IPOPT refinement,
  certificate) -- the 0.57 s of the issue;
* the plain cvxpy condensed model at ``K = 2000`` (defaults; an LP value on the grid, not
  certified, O(h^2) above the optimum);

with the certified values, which must agree within the certificates (1e-9 relative).
Then the 30-mode / 30-actuator lattice problem
(:func:`~imsc_opt.optimum.lattice_problem.lattice_problem`: 8 x 4 bays, actuators
chosen for ``kappa1(C)`` below 100, ``|F_i| <= 1`` lbf, ``T = 1.5`` s) by the dual path
and by today's path side by side, and the same 30 modes in the near-impulsive regime
(``|F_i| <= 100`` lbf, ``T = 5`` s).  Times are wall-clock medians;
the machine is shared, so the ratios are the figures to compare.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")      # shared machine: see bench_dual_growth

import sys  # noqa: E402
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_lp import ch6_problem, median_time, naive_cvxpy  # noqa: E402

from imsc_opt.errors import SolverError  # noqa: E402
from imsc_opt.optimum.dual import dual_optimum  # noqa: E402
from imsc_opt.optimum.dual_ascent import DualFailure
from imsc_opt.optimum.lp import solve_fuel_lp  # noqa: E402
from imsc_opt.optimum.nlp import certified_switch_times  # noqa: E402


def ok(flag: bool) -> str:
    return "ok" if flag else "MISSED"


def today(p, K: int = 2000):
    return certified_switch_times(p, solve_fuel_lp(p, K))


def kappa1(p) -> float:
    C = p.B[1::2]
    return float(np.linalg.norm(C, 1) * np.linalg.norm(np.linalg.inv(C), 1))


def dual_beside_lp(label: str, q, target: float | None = None) -> bool:
    """One line: the dual path on ``q`` (against ``target`` seconds, if given) beside the
    LP path, whose certified intervals must overlap; False when the dual path did not
    certify."""
    try:
        t, d = median_time(lambda: dual_optimum(q), 1)
    except DualFailure as exc:
        print(f"{label}: dual path did not certify [MISSED] ({str(exc)[:160]})")
        return False
    goal = "" if target is None else f" [{ok(t <= target)} <= {target:g} s]"
    try:
        tlp, c = median_time(lambda: today(q), 1)
    except SolverError as exc:      # the LP path's own failure: the dual line still stands
        print(f"{label}: dual path {t:.2f} s{goal} (warm start K = {d.lp_steps}) "
              f"J = {d.upper:.12f} interval {d.gap:.1e}; LP path did not certify "
              f"({str(exc)[:160]})")
        return True
    (l1, u1), (l2, u2) = d.certificate.interval, c.certificate.interval
    agree = l1 <= u2 * (1 + 1e-12) and l2 <= u1 * (1 + 1e-12)
    print(f"{label}: dual path {t:.2f} s{goal} (warm start K = {d.lp_steps}) "
          f"J = {d.upper:.12f} interval {d.gap:.1e}; LP path {tlp:.2f} s "
          f"({tlp / t:.1f}x), J = {c.upper:.12f} [{ok(agree)} intervals overlap]")
    return True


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
    print(f"  dual path (LP K={d.lp_steps} + Newton + certificate): {t_dual * 1e3:8.1f} ms "
          f"[{ok(t_dual <= 0.05)} <= 50 ms]  J = {d.upper:.13f}  interval {d.gap:.1e}  "
          f"({d.iterations} Newton iterations, structure {d.source})")
    print(f"  today (LP K=2000 + IPOPT refinement + cert): {t_today * 1e3:8.1f} ms "
          f"          J = {c.upper:.13f}  interval {c.gap:.1e}")
    print(f"  plain cvxpy condensed K=2000 (not certified): {t_cvx * 1e3:7.1f} ms "
          f"          J_h = {v_cvx:.13f}")
    print(f"  speed-up {t_today / t_dual:.1f}x [{ok(t_today / t_dual >= 10)} >= 10x] over "
          f"today, {t_cvx / t_dual:.1f}x over plain cvxpy; |J_dual - J_today| / J = "
          f"{rel:.1e} [{ok(rel <= 1e-9 and overlap)} <= 1e-9, intervals overlap]")

    from imsc_opt.optimum.lattice_problem import lattice_problem

    L = lattice_problem(30, M=1.0, T=1.5)
    label = (f"30 modes / 30 actuators (lattice 8x4, kappa1(C) = {L.kappa1:.1f}, |F| <= 1, "
             "T = 1.5 s)")
    if not dual_beside_lp(label, L.problem, target=2.0):
        return
    # the near-impulsive regime at 30 modes: the Ch. VI bound and horizon (pulses of
    # ~0.1-1 ms against warm-start cells of ~25 ms; certified after the retry ladder)
    if not dual_beside_lp("30 modes near-impulsive (|F| <= 100, T = 5 s)",
                          lattice_problem(30, M=100.0, T=5.0).problem):
        return
    if growth:
        print("growth: python benchmarks/bench_dual_growth.py")

if __name__ == "__main__":
    main("--growth" in sys.argv)
