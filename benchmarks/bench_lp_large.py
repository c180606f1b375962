"""The minimum-fuel LP at K = 2,000 and 20,000: the current route against the previous one
(issue 11: "LP at K = 20,000 for 6 x 6 in at most 1 s (was 2.46 s), with peak memory").

Run:  python benchmarks/bench_lp_large.py            (about a minute)
      python benchmarks/bench_lp_large.py --clarabel  (adds cvxpy + Clarabel at K = 2,000)

The Ch. VI case (six modes, six actuators, ``|F_i| <= 100``, ``T = 5`` s) from
:func:`imsc_opt.optimum.entry.global_problem`.  Configurations, each in a fresh child process, one
after the other:

* ``new``: :func:`~imsc_opt.optimum.lp.solve_fuel_lp` as it is (direct HiGHS on the
  whole condensed LP at K = 2,000; the working-set route at K = 20,000);
* ``old``: the previous route, kept here as the reference implementation: ``G`` by
  concatenating doubled blocks, ``[G, -G]`` stacked and copied to CSC, the model handed
  to HiGHS attribute by attribute (``HighsLp``), HiGHS' dual simplex on the whole LP,
  the states propagated by a Python loop over ``K``;
* ``clarabel`` (with ``--clarabel``): the same LP through cvxpy and Clarabel.

Per configuration: median wall time of repeated calls after a warm-up (imports and
HiGHS' first construction excluded), the child's peak resident set size
(``ru_maxrss``: everything, HiGHS' own memory included; the RSS after the warm-up is
shown so the increment is visible) and tracemalloc peaks (Python and numpy allocations,
not HiGHS') of the whole call and of building the whole LP (``lp._build`` for ``new``,
the reference build for ``old``).  The fuel of every configuration is compared with
``old`` at the same ``K`` (target: 1e-9 relative).  Machines here are shared and noisy
(the load average is printed): the ratio is the figure to compare.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
import tracemalloc

import numpy as np

REPEATS = {2000: 5, 20000: 3}
CONFIGS = [("new", 2000), ("old", 2000), ("new", 20000), ("old", 20000)]


def ch6_problem():
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import global_problem

    return global_problem(control_setup("ch6"), [100.0] * 6, 5.0)


# --------------------------------------------------------------------------- old route
def old_condensed_matrix(Ad, Bd, K):
    """``G`` by concatenating doubled blocks (the previous ``condensed_matrix``)."""
    n, m = Bd.shape
    P = Bd[None]
    Apow = Ad.copy()
    while P.shape[0] < K:
        P = np.concatenate([P, np.matmul(Apow, P)], axis=0)
        Apow = Apow @ Apow
    return np.ascontiguousarray(P[:K][::-1].transpose(1, 0, 2).reshape(n, K * m))


def old_build(problem, K):
    """The previous condensed LP: ``(c, Aeq, beq, ub, Ad, Bd, h)``."""
    import scipy.sparse as sp

    Ad, Bd, h = problem.discretize(K)
    cost = np.tile(h * problem.weights, K)
    Mv = np.tile(problem.bounds, K)
    G = old_condensed_matrix(Ad, Bd, K)
    D = np.hstack([G, -G])
    n, N2 = D.shape
    Aeq = sp.csc_matrix((np.asfortranarray(D).reshape(-1, order="F"),
                         np.tile(np.arange(n, dtype=np.int32), N2),
                         np.arange(0, n * N2 + 1, n, dtype=np.int64)), shape=(n, N2))
    d = problem.target - problem.free_response()
    return np.concatenate([cost, cost]), Aeq, d, np.concatenate([Mv, Mv]), Ad, Bd, h


def old_solve(problem, K):
    """The previous ``solve_fuel_lp`` (direct HiGHS, condensed): ``(fuel, iterations)``."""
    import highspy

    from imsc_opt.optimum.costate import discrete_switching_function
    from imsc_opt.optimum.lp import HIGHS_DEFAULTS, _new_highs

    c, Aeq, d, ub, Ad, Bd, h = old_build(problem, K)
    hs = _new_highs()
    hs.setOptionValue("output_flag", False)
    for k, v in HIGHS_DEFAULTS.items():
        hs.setOptionValue(k, v)
    model = highspy.HighsLp()
    model.num_col_ = c.size
    model.num_row_ = d.size
    model.col_cost_ = c
    model.col_lower_ = np.zeros(c.size)
    model.col_upper_ = ub
    model.row_lower_ = d
    model.row_upper_ = d
    model.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    model.a_matrix_.start_ = Aeq.indptr
    model.a_matrix_.index_ = Aeq.indices
    model.a_matrix_.value_ = Aeq.data
    hs.passModel(model)
    hs.run()
    assert hs.getModelStatus() == highspy.HighsModelStatus.kOptimal
    sol = hs.getSolution()
    z, nu = np.asarray(sol.col_value), -np.asarray(sol.row_dual)
    m, N = problem.m, K * problem.m
    u = np.clip((z[:N] - z[N:]).reshape(K, m), -problem.bounds, problem.bounds)
    x = np.empty((K + 1, problem.n))
    x[0] = problem.x0
    for k in range(K):
        x[k + 1] = Ad @ x[k] + Bd @ u[k]
    resid = float(np.abs(x[-1] - problem.target).max() / problem.state_scale())
    assert resid <= 1e-6, resid
    discrete_switching_function(Ad, Bd, h, K, nu)
    info = hs.getInfo()
    return float(h * np.sum(np.abs(u) * problem.weights)), int(info.simplex_iteration_count)


# --------------------------------------------------------------------------- child
def child(config: str, K: int) -> None:
    """One configuration in this (fresh) process; prints one JSON line."""
    from imsc_opt.optimum import lp

    p = ch6_problem()
    if config == "new":
        def call():
            r = lp.solve_fuel_lp(p, K)
            return r.fuel, r.iterations

        def build():
            lp._build(p, K, "condensed")
    elif config == "old":
        def call():
            return old_solve(p, K)

        def build():
            old_build(p, K)
    else:
        def call():
            r = lp.solve_fuel_lp(p, K, solver="CLARABEL")
            return r.fuel, r.iterations

        def build():
            lp._build(p, K, "condensed")
    lp.solve_fuel_lp(p, 200)                      # imports, HiGHS' banner, caches
    call_small = {"new": lambda: lp.solve_fuel_lp(p, 200), "old": lambda: old_solve(p, 200),
                  "clarabel": lambda: lp.solve_fuel_lp(p, 200, solver="CLARABEL")}
    call_small[config]()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024   # kB on Linux
    ts = []
    for _ in range(REPEATS.get(K, 1) if config != "clarabel" else 1):
        t0 = time.perf_counter()
        fuel, iters = call()
        ts.append(time.perf_counter() - t0)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    tracemalloc.start()
    call()
    call_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.reset_peak()
    build()
    build_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(json.dumps({"time": float(np.median(ts)), "time_min": min(ts), "fuel": fuel,
                      "iterations": iters, "rss_warm": rss0, "rss_peak": rss,
                      "call_peak": call_peak, "build_peak": build_peak}))


def run_child(config: str, K: int) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", config, str(K)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def ok(flag: bool) -> str:
    return "ok" if flag else "MISSED"


def main() -> None:
    configs = list(CONFIGS)
    if "--clarabel" in sys.argv:
        configs.append(("clarabel", 2000))
    load = os.getloadavg()
    print(f"Ch. VI case, 6 modes x 6 actuators, M = 100, T = 5 s; load average "
          f"{load[0]:.2f} on {os.cpu_count()} cores; one fresh process per row")
    res = {c: run_child(*c) for c in configs}
    mb = 1e6
    print(f"{'route':9s} {'K':>6s} {'time s':>8s} {'min s':>7s} {'iters':>6s} "
          f"{'peak RSS MB':>11s} {'(after warm-up)':>15s} {'trace call MB':>13s} "
          f"{'trace build MB':>14s}  fuel")
    for (cfg, K), r in res.items():
        print(f"{cfg:9s} {K:6d} {r['time']:8.3f} {r['time_min']:7.3f} {r['iterations']:6d} "
              f"{r['rss_peak'] / mb:11.0f} {r['rss_warm'] / mb:15.0f} "
              f"{r['call_peak'] / mb:13.1f} {r['build_peak'] / mb:14.1f}  {r['fuel']:.12f}")
    for K in sorted({K for _, K in configs}):
        new, old = res[("new", K)], res[("old", K)]
        rel = abs(new["fuel"] - old["fuel"]) / old["fuel"]
        print(f"K = {K}: old / new time {old['time'] / new['time']:.1f}x, peak RSS "
              f"{old['rss_peak'] / new['rss_peak']:.2f}x (increment over warm-up "
              f"{(old['rss_peak'] - old['rss_warm']) / mb:.0f} vs "
              f"{(new['rss_peak'] - new['rss_warm']) / mb:.0f} MB), traced call peak "
              f"{old['call_peak'] / new['call_peak']:.1f}x; fuel new - old "
              f"{rel:.1e} relative [{ok(rel <= 1e-9)} <= 1e-9]")
        if ("clarabel", K) in res:
            c = res[("clarabel", K)]
            crel = abs(c["fuel"] - old["fuel"]) / old["fuel"]
            print(f"    cvxpy + Clarabel / new time {c['time'] / new['time']:.1f}x, fuel "
                  f"{crel:.1e} relative")
    t = res[("new", 20000)]["time"]
    print(f"new route at K = 20000: {t:.3f} s [{ok(t <= 1.0)} <= 1 s]")


if __name__ == "__main__":
    if "--child" in sys.argv:
        i = sys.argv.index("--child")
        child(sys.argv[i + 1], int(sys.argv[i + 2]))
    else:
        main()
