"""Robustness of the dual path over random coupled minimum-fuel problems.

For each of ``--count`` seeded random problems (2 to 4 modes, one rigid with probability
1/5, as many actuators; participation matrix ``C = U diag(s) V^T`` with random orthogonal
``U, V`` and singular values spread so that ``kappa1(C)`` runs log-uniformly from about
2 to 1e4; random initial state, bounds ``M_i`` in 0.3..10, horizon 1.05..10 times the
numerical minimum time of a 200-step LP, log-uniform) it runs

* the dual path :func:`~imsc_opt.optimum.dual.dual_optimum` (certified within 1e-9, or
  :class:`~imsc_opt.optimum.dual_ascent.DualFailure`),
* the LP path (HiGHS LP at ``K = 500``, or 16 steps per period of the fastest mode when
  more, + :func:`certified_switch_times`, certified within 1e-6), independently,

and classifies: **dual** (certified by the dual; where the LP path certified too, the two
intervals must overlap to rounding), **fell back** (the dual did not certify, the LP path
did), **neither** (neither path certified: ``auto`` would fail with exit 3, an honest
refusal), **failed** (the dual and LP intervals are disjoint beyond the sum of the two
certificates' rounding margins: one bound would be wrong).
The last must be zero.  Also counted: problems where the
LP path failed but the dual certified (``dual only``).

Run from the repository root::

    python verification/dual_robustness.py --count 1000 --time-limit 3 --workers 2
    python verification/dual_robustness.py --count 200 --json out.json --report ""

The table (counts, the distribution of ``kappa1(C)`` and of the horizon factor, the
problems that fell back or that neither path certified, with their seeds and reasons)
goes to ``--report`` (default ``reports/dual_robustness.md``); progress every 10
problems to stderr.
"""

from __future__ import annotations

import os

# one BLAS thread: the run is one process on a shared machine, and OpenBLAS threads
# under oversubscription make a 200x200 solve 60 times slower (measured 110 ms vs 1.7 ms)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import signal  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from imsc_opt.errors import InputError, SolverError  # noqa: E402
from imsc_opt.optimum.dual import dual_optimum, warm_start_steps  # noqa: E402
from imsc_opt.optimum.dual_ascent import DualFailure
from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system  # noqa: E402
from imsc_opt.optimum.lp import minimum_time_lp, solve_fuel_lp  # noqa: E402
from imsc_opt.optimum.nlp import certified_switch_times  # noqa: E402


def random_problem(seed: int):
    """One random coupled problem (module docstring) and its ``kappa1(C)``."""
    rng = np.random.default_rng(seed)
    c = int(rng.integers(2, 5))
    w = np.sort(rng.uniform(0.5, 6.0, c))
    if rng.random() < 0.2:
        w[0] = 0.0
    target = 10 ** rng.uniform(np.log10(2.0), 4.0)
    U, _ = np.linalg.qr(rng.normal(size=(c, c)))
    V, _ = np.linalg.qr(rng.normal(size=(c, c)))
    s = np.logspace(0.0, -np.log10(target), c)
    C = U @ np.diag(s) @ V.T
    C /= np.abs(C).max()
    A, B = modal_system(w, C)
    x0 = rng.uniform(-1.0, 1.0, 2 * c)
    M = 10 ** rng.uniform(np.log10(0.3), 1.0, c)
    p = fuel_problem(A, B, x0, 1.0, M)
    tmin = minimum_time_lp(p, 200, rtol=1e-4)
    factor = 10 ** rng.uniform(np.log10(1.05), 1.0)
    kappa = float(np.linalg.norm(C, 1) * np.linalg.norm(np.linalg.inv(C), 1))
    return p.with_horizon(factor * tmin), kappa, factor


#: LP steps of the LP path, or twice the dual path's warm start where that is more (16
#: steps per period of the fastest mode: at 500 steps a horizon of 100 periods leaves
#: the refinement a structure it cannot certify)
LP_PATH_STEPS = 500


class _Timeout(Exception):
    pass


def _alarm(signum, frame):
    raise _Timeout


def _limited(fn, seconds: int):
    """``fn()`` or :class:`_Timeout` after ``seconds`` (SIGALRM; 0: no limit)."""
    signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(int(seconds))
    try:
        return fn()
    finally:
        signal.alarm(0)


def dual_part(p, limit: int = 0) -> dict:
    """The dual path on ``p`` (within ``limit`` s by SIGALRM)."""
    row = {"dual": None, "dual_reason": ""}
    t0 = time.perf_counter()
    try:
        d = _limited(lambda: dual_optimum(p), limit)
        row["dual"] = d.certificate.interval
        row["dual_margin"] = d.certificate.margin * abs(d.certificate.interval[1])
    except DualFailure as exc:
        row["dual_reason"] = str(exc)[:300]
    except _Timeout:
        row["dual_reason"] = f"time limit {limit} s"
    row["dual_seconds"] = time.perf_counter() - t0
    return row


def lp_part(p, limit: int = 0) -> dict:
    """The LP path on ``p`` (within ``limit`` s by SIGALRM)."""
    row = {"lp": None, "lp_reason": ""}
    t0 = time.perf_counter()
    try:
        K = max(LP_PATH_STEPS, 2 * warm_start_steps(p))
        c = _limited(lambda: certified_switch_times(p, solve_fuel_lp(p, K)), limit)
        row["lp"] = c.certificate.interval
        row["lp_margin"] = c.certificate.margin * abs(c.certificate.interval[1])
    except (SolverError, InputError) as exc:
        row["lp_reason"] = str(exc)[:300]
    except _Timeout:
        row["lp_reason"] = f"time limit {limit} s"
    row["lp_seconds"] = time.perf_counter() - t0
    return row


def judge(row: dict) -> dict:
    """The class of a row with both paths' results (module docstring)."""
    if row["dual"] is not None:
        if row["lp"] is not None:
            (l1, u1), (l2, u2) = row["dual"], row["lp"]
            # each certificate accepts U - L down to minus its own rounding allowance
            # (certificate.rounding_margin: ~cells eps of the summed cell integrals), so
            # two certified intervals are consistent when they overlap within the sum
            slack = max(row["dual_margin"] + row["lp_margin"],
                        1e-12 * max(abs(u1), abs(u2), 1e-300))
            row["class"] = "dual" if (l1 <= u2 + slack and l2 <= u1 + slack) else "failed"
            row["class_reason"] = "" if row["class"] == "dual" else "intervals disjoint"
        else:
            row["class"] = "dual only"
    else:
        row["class"] = "fell back" if row["lp"] is not None else "neither"
    return row


def classify(p, limit: int = 0) -> dict:
    """Both paths on ``p`` and the row's class."""
    return judge({**dual_part(p, limit), **lp_part(p, limit)})


#: seconds a draw may take beyond its two paths' limits (drawing the problem: a
#: minimum-time bisection) before its process is killed
GRACE = 60


def _child(seed: int, limit: int, conn) -> None:
    """One draw in its own process: sends ``("problem", info)`` or ``("skipped",
    reason)``, then ``("dual", part)`` and ``("lp", part)`` as each path ends, so that a
    kill (a path stuck in a C extension, which SIGALRM cannot interrupt) loses only what
    had not finished."""
    try:
        p, kappa, factor = random_problem(seed)
    except (SolverError, InputError) as exc:
        conn.send(("skipped", str(exc)[:200]))
        return
    conn.send(("problem", {"seed": seed, "modes": p.n // 2, "kappa1": kappa,
                           "horizon_factor": factor}))
    try:
        conn.send(("dual", dual_part(p, limit)))
        conn.send(("lp", lp_part(p, limit)))
    except InputError as exc:
        # the horizon is refused as below the minimum time (the 200-step bisection's
        # estimate was not an upper one for this draw): not a problem to solve
        conn.send(("skipped", str(exc)[:200]))


def run_draws(seeds, limit: int, workers: int):
    """Yield ``(seed, row or skip reason)`` for every seed, each draw in its own forked
    process (at most ``workers`` at once), killed after ``2 limit + GRACE`` s: its
    unfinished paths get the reason "killed"."""
    import multiprocessing
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context("fork")
    todo, running = list(seeds), {}
    hard = 2 * limit + GRACE if limit else None
    while todo or running:
        while todo and len(running) < max(1, workers):
            seed = todo.pop(0)
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(seed, limit, send), daemon=True)
            proc.start()
            send.close()
            running[recv] = (seed, proc, time.monotonic(), {})
        ready = wait(list(running), timeout=1.0)
        now = time.monotonic()
        for conn in list(running):
            seed, proc, t0, got = running[conn]
            if conn in ready:
                try:
                    while conn.poll():
                        kind, val = conn.recv()
                        got[kind] = val
                except (EOFError, OSError):
                    got.setdefault("eof", True)
            done = "skipped" in got or "lp" in got or "eof" in got
            killed = not done and hard is not None and now - t0 > hard
            if not (done or killed):
                continue
            if killed:
                proc.kill()
            proc.join()
            conn.close()
            del running[conn]
            if "skipped" in got:
                yield seed, got["skipped"]
                continue
            if "problem" not in got:
                yield seed, ("drawing the problem was killed after "
                             f"{now - t0:.0f} s" if killed else "the draw's process died")
                continue
            why = (f"killed after {now - t0:.0f} s (a C extension SIGALRM cannot "
                   "interrupt)" if killed else "the draw's process died")
            row = {**got["problem"],
                   **got.get("dual", {"dual": None, "dual_reason": why, "dual_seconds": None}),
                   **got.get("lp", {"lp": None, "lp_reason": why, "lp_seconds": None})}
            yield seed, judge(row)


def _histogram(values, edges, fmt) -> str:
    counts, _ = np.histogram(values, bins=edges)
    head = " | ".join(f"{fmt(a)}-{fmt(b)}" for a, b in zip(edges[:-1], edges[1:]))
    return (f"| {head} |\n|{'---|' * (len(edges) - 1)}\n| "
            + " | ".join(str(int(c)) for c in counts) + " |\n")


def write_report(args, rows, counts, seconds: float, done: int) -> None:
    """The markdown table of a run (module docstring) to ``args.report``; ``done`` of
    ``args.count`` problems so far."""
    from pathlib import Path

    last = args.seed + args.count - 1
    out = [f"# Dual path robustness\n\n`python verification/dual_robustness.py "
           f"--count {args.count} --seed {args.seed} --time-limit {args.time_limit} "
           f"--workers {args.workers}` "
           f"(seeds {args.seed}..{last}, {seconds:.0f} s wall"
           + ("" if done == args.count else
              f"; PARTIAL: {done} of {args.count} problems done") + ")\n\n",
           "| class | count |\n|---|---|\n"]
    labels = {"dual": "certified by the dual path, agreeing with the LP path",
              "dual only": "certified by the dual path only (LP path not certified)",
              "fell back": "dual fell back, LP path certified",
              "neither": "neither path certified (auto refuses, exit 3)",
              "failed": "failed: dual and LP intervals disjoint (must be 0)",
              "skipped": "skipped (no minimum time found / horizon refused)"}
    out += [f"| {labels[k]} | {v} |\n" for k, v in counts.items()]
    if rows:
        kap = np.array([r["kappa1"] for r in rows])
        fac = np.array([r["horizon_factor"] for r in rows])
        out.append("\n`kappa1(C)` of the problems solved:\n\n")
        out.append(_histogram(kap, [1, 10, 100, 1e3, 1e4, 1e5], lambda v: f"{v:g}"))
        out.append("\nHorizon `T / T_min`:\n\n")
        out.append(_histogram(fac, [1.0, 1.5, 2.0, 3.0, 5.0, 10.01], lambda v: f"{v:g}"))
        dual_t = [r["dual_seconds"] for r in rows if r["dual"] is not None]
        lp_t = [r["lp_seconds"] for r in rows if r["lp"] is not None]
        if dual_t and lp_t:
            out.append(f"\nMedian time: dual path {np.median(dual_t) * 1e3:.0f} ms, LP path "
                       f"{np.median(lp_t) * 1e3:.0f} ms.\n")
        bad = sorted((r for r in rows if r["class"] not in ("dual",)),
                     key=lambda r: r["seed"])
        if bad:
            out.append("\n| seed | class | modes | kappa1 | T/T_min | reason |\n"
                       "|---|---|---|---|---|---|\n")
            for r in bad:
                why = r["class_reason"] if r["class"] == "failed" else (
                    r["lp_reason"] if r["class"] == "dual only" else
                    r["dual_reason"] + ("" if r["lp"] is not None else
                                        " // LP: " + r["lp_reason"]))
                why = why.replace("|", "/").replace("\n", " ")[:240]
                out.append(f"| {r['seed']} | {r['class']} | {r['modes']} | "
                           f"{r['kappa1']:.3g} | {r['horizon_factor']:.3f} | {why} |\n")
    path = Path(args.report)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(out))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write every row here")
    ap.add_argument("--report", default="reports/dual_robustness.md",
                    help="markdown table of the run (empty: none)")
    ap.add_argument("--time-limit", type=int, default=60,
                    help="seconds per path and problem (0: none); a path over it counts as "
                         "not certified (its reason says so)")
    ap.add_argument("--workers", type=int, default=1,
                    help="draws at once (each in its own process, killed after twice the "
                         "time limit plus a grace period)")
    args = ap.parse_args(argv)
    rows, counts = [], {"dual": 0, "dual only": 0, "fell back": 0, "neither": 0,
                        "failed": 0, "skipped": 0}
    t0 = time.perf_counter()
    results = run_draws(range(args.seed, args.seed + args.count), args.time_limit,
                        args.workers)
    for k, (seed, row) in enumerate(results):
        if isinstance(row, str):
            counts["skipped"] += 1
            print(f"SKIPPED seed {seed}: {row}", file=sys.stderr, flush=True)
            continue
        counts[row["class"]] += 1
        rows.append(row)
        if row["class"] in ("failed", "neither"):
            print(f"{row['class'].upper()} seed {seed}: dual {row['dual']} "
                  f"{row['dual_reason']}; lp {row['lp']} {row['lp_reason']}",
                  file=sys.stderr, flush=True)
        if (k + 1) % 10 == 0:
            print(f"[{k + 1}/{args.count}] {time.perf_counter() - t0:.0f} s {counts}",
                  file=sys.stderr, flush=True)
            if args.report and k + 1 < args.count:
                # partial table, so that an interrupted run still leaves its counts
                write_report(args, rows, counts, time.perf_counter() - t0, k + 1)
    dual_t = [r["dual_seconds"] for r in rows if r["dual"] is not None]
    lp_t = [r["lp_seconds"] for r in rows if r["lp"] is not None]
    kap = [r["kappa1"] for r in rows] or [float("nan")]
    print(f"{args.count} random coupled problems (seeds {args.seed}..{args.seed + args.count - 1},"
          f" kappa1(C) {min(kap):.3g}..{max(kap):.3g}, {time.perf_counter() - t0:.0f} s):")
    print(f"  certified by the dual path, agreeing with the LP path: {counts['dual']}")
    print(f"  certified by the dual path only (LP path not certified): {counts['dual only']}")
    print(f"  dual fell back, LP path certified: {counts['fell back']}")
    print(f"  neither path certified (auto fails; LP path limit): {counts['neither']}")
    print(f"  failed (dual and LP intervals disjoint): {counts['failed']}")
    print(f"  skipped (no minimum time found for the draw): {counts['skipped']}")
    if dual_t and lp_t:
        print(f"  median time: dual {np.median(dual_t) * 1e3:.0f} ms, LP path "
              f"{np.median(lp_t) * 1e3:.0f} ms")
    if args.report:
        write_report(args, rows, counts, time.perf_counter() - t0, args.count)
        print(f"  table: {args.report}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"counts": counts, "rows": rows}, fh, indent=1)
    return 0 if counts["failed"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
