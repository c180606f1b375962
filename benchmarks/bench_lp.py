"""Speed of the minimum-fuel LP and of the switch-time refinement (issue 5).

Run:  python benchmarks/bench_lp.py            (about a minute)

Measured side by side in one run, on the Ch. VI case (six modes, six actuators,
``|F_i| <= 100``, ``T = 5`` s, the modal impulse state):

* ``K = 2000``: :func:`solve_fuel_lp` (auto: HiGHS dual simplex on the condensed LP,
  passed directly) against the plain cvxpy condensed model with default settings,
  ``cp.Problem(cp.Minimize(h * cp.sum(cp.abs(u))), [G @ cp.vec(u) == d, cp.abs(u) <= M])``
  (target: under 0.5 s and at least 3x faster), plus the other backends and the sparse
  formulation, to show which wins;
* ``K = 20000`` in a child process (target: under 10 s, peak memory under 4 GB; the
  child's peak resident set size, so solver memory counts too);
* the certified switch-time refinement of the case from the ``K = 2000`` LP (target:
  under 2 s);
* growth with ``K`` (6 modes) and with the number of modes (up to 40, synthetic modes and
  a random well-conditioned participation matrix, ``K = 2000``).

Times are wall-clock medians of repeats, including building the LP (every ``solve_fuel_lp``
call builds it from the problem); machines here are shared and noisy, so the ratio is the
figure to compare.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time

import numpy as np

from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system
from imsc_opt.optimum.lp import condensed_matrix, solve_fuel_lp


def ch6_problem(M: float = 100.0, T: float = 5.0):
    from imsc_opt.control_setup import control_setup

    s = control_setup()
    A, B = modal_system(s.omega_controlled, s.C)
    x0 = np.zeros(2 * s.c)
    x0[1::2] = s.initial.velocity[: s.c]
    return fuel_problem(A, B, x0, T, M)


def synthetic_problem(c: int, M: float = 100.0, T: float = 5.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    w = 1.0 + 0.5 * np.arange(c)
    Q, _ = np.linalg.qr(rng.normal(size=(c, c)))
    C = Q + 0.3 * np.eye(c)
    A, B = modal_system(w, C)
    x0 = np.zeros(2 * c)
    x0[1::2] = rng.uniform(-0.6, 0.6, c)
    return fuel_problem(A, B, x0, T, M)


def median_time(fn, repeat: int) -> tuple[float, object]:
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def naive_cvxpy(problem, K: int, solver: str | None = None) -> float:
    """The plain condensed cvxpy model (``abs`` in the objective and the bounds), with
    cvxpy's defaults (or the given solver); returns its value."""
    import warnings

    import cvxpy as cp

    Ad, Bd, h = problem.discretize(K)
    G = condensed_matrix(Ad, Bd, K)           # columns k m + i: u row-major
    d = problem.target - problem.free_response()
    u = cp.Variable((K, problem.m))
    prob = cp.Problem(cp.Minimize(h * cp.sum(cp.abs(u))),
                      [G @ cp.vec(u, order="C") == d, cp.abs(u) <= problem.bounds])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        prob.solve(solver=solver)
    assert prob.status == "optimal", prob.status
    return float(prob.value)


def child_k20000() -> None:
    """Run in a child process: K = 20000, print time and peak RSS as JSON."""
    p = ch6_problem()
    solve_fuel_lp(p, 200)                     # imports and first-call set-up
    t0 = time.perf_counter()
    r = solve_fuel_lp(p, 20000)
    dt = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024   # kB on Linux
    print(json.dumps({"time": dt, "peak_bytes": peak, "fuel": r.fuel,
                      "iterations": r.iterations, "solver_time": r.solver_time}))


def ok(flag: bool) -> str:
    return "ok" if flag else "MISSED"


def main() -> None:
    p = ch6_problem()
    solve_fuel_lp(p, 100)                     # warm-up: imports, HiGHS banner, caches
    K = 2000
    print(f"Ch. VI case: {p.n // 2} modes, {p.m} actuators, M = 100, T = 5 s")
    t_ours, r = median_time(lambda: solve_fuel_lp(p, K), 5)
    t_naive, v_naive = median_time(lambda: naive_cvxpy(p, K), 3)
    ratio = t_naive / t_ours
    print(f"K = {K}: solve_fuel_lp (HiGHS direct, condensed) {t_ours:.3f} s "
          f"[{ok(t_ours < 0.5)} < 0.5 s], plain cvxpy condensed (defaults) {t_naive:.3f} s, "
          f"ratio {ratio:.1f}x [{ok(ratio >= 3)} >= 3x]; fuel {r.fuel:.10f} vs "
          f"{v_naive:.10f}")
    t_abs, _ = median_time(lambda: naive_cvxpy(p, K, "HIGHS"), 3)
    print(f"    {'plain cvxpy abs model + HIGHS':32s} {t_abs:7.3f} s  (abs vs split: same "
          "solver, cvxpy's LP reduction of abs)")
    for label, kw, rep in [
        ("cvxpy + HIGHS, condensed", {"solver": "HIGHS", "backend": "cvxpy"}, 3),
        ("cvxpy + CLARABEL, condensed", {"solver": "CLARABEL"}, 1),
        ("cvxpy + CLARABEL, sparse", {"solver": "CLARABEL", "formulation": "sparse"}, 1),
    ]:
        t, rr = median_time(lambda kw=kw: solve_fuel_lp(p, K, **kw), rep)
        print(f"    {label:32s} {t:7.3f} s  ({rr.iterations} iterations, fuel "
              f"{rr.fuel:.10f})")
    Ks = 500
    for form in ("condensed", "sparse"):
        t, rr = median_time(lambda form=form: solve_fuel_lp(p, Ks, formulation=form), 1)
        print(f"    HiGHS direct, {form:9s} at K = {Ks}: {t:7.3f} s ({rr.iterations} "
              "simplex iterations)")

    out = subprocess.run([sys.executable, __file__, "--child-k20000"], capture_output=True,
                         text=True, check=True)
    info = json.loads(out.stdout.strip().splitlines()[-1])
    gb = info["peak_bytes"] / 1e9
    print(f"K = 20000: {info['time']:.2f} s [{ok(info['time'] < 10)} < 10 s], peak RSS "
          f"{gb:.2f} GB [{ok(gb < 4)} < 4 GB], {info['iterations']} iterations")

    from imsc_opt.optimum.nlp import certified_switch_times

    t_ref, cert = median_time(lambda: certified_switch_times(p, r), 3)
    print(f"switch-time refinement + certificate from the K = {K} LP: {t_ref:.3f} s "
          f"[{ok(t_ref < 2)} < 2 s]; fuel {cert.upper:.12f}, interval {cert.gap:.1e} "
          f"[{ok(cert.gap < 1e-6)} < 1e-6], structure from {cert.source}")

    print("growth with K (Ch. VI case, HiGHS direct, condensed):")
    for k in (500, 1000, 2000, 5000, 10000, 20000):
        t, rr = median_time(lambda k=k: solve_fuel_lp(p, k), 3 if k <= 5000 else 1)
        print(f"    K = {k:6d}: {t:7.3f} s  ({rr.iterations:4d} iterations, fuel "
              f"{rr.fuel:.10f})")
    print(f"growth with the number of modes (synthetic, actuators = modes, K = {K}):")
    for c in (2, 6, 10, 20, 40):
        q = synthetic_problem(c)
        t, rr = median_time(lambda q=q: solve_fuel_lp(q, K), 3 if c <= 10 else 1)
        print(f"    {c:3d} modes: {t:7.3f} s  ({rr.iterations:5d} iterations)")


if __name__ == "__main__":
    if "--child-k20000" in sys.argv:
        child_k20000()
    else:
        main()
