"""Zero-violation campaign of the certified robust plan over random instances.

For each of ``--count`` seeded random instances (half two-mass rest-to-rest moves, half
one disturbed elastic mode; nominal frequency, relative band ``delta`` in [0, 0.25],
horizon of 1.5 to 6 periods, tolerance, grid, bound, initial state drawn at random) it
runs :func:`imsc_opt.robust.robust_min_fuel` and classifies the outcome: **robust** (the
plan and its proof), **infeasible** (proven by a Farkas multiplier), **not certified**
(an honest refusal, with its reason).  Every plan called robust is then scanned
**independently** at ``--scan`` frequencies spread over its band (default 100,000): the
mode (and, for the two-mass case, the physical system) propagated exactly by ``expm`` of
the augmented matrix, nothing of :mod:`imsc_opt.robust` used.  A **violation** is a
robust plan whose scanned residual exceeds its tolerance, or whose fuel interval is
inverted, or whose rigid move misses by more than 1e-9; the count must be zero (exit 1
otherwise).

Run from the repository root::

    python verification/robust_campaign.py --count 1000 --seed 0
    python verification/robust_campaign.py --count 50 --scan 20000 --json out.json

Progress every 10 instances to stderr; the summary (counts, the largest scanned residual
relative to its tolerance, the worst fuel-interval width, the wall time) to stdout.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import expm  # noqa: E402

from imsc_opt.errors import CertificationError  # noqa: E402
from imsc_opt.robust import RobustProblem, robust_min_fuel  # noqa: E402


def random_instance(seed: int) -> RobustProblem:
    """One random instance (module docstring)."""
    rng = np.random.default_rng(seed)
    w0 = float(np.exp(rng.uniform(np.log(0.5), np.log(3.0))))
    delta = float(rng.uniform(0.0, 0.25)) if rng.random() > 0.1 else 0.0
    T = float(rng.uniform(1.5, 6.0) * 2 * np.pi / w0)
    N = int(rng.integers(20, 81))
    eps = float(np.exp(rng.uniform(np.log(1e-3), np.log(5e-2))))
    lo, hi = w0 * (1 - delta), w0 * (1 + delta)
    if seed % 2 == 0:
        bound = float(rng.uniform(0.5, 4.0))
        return RobustProblem(omega_lo=lo, omega_hi=hi, omega0=w0, T=T, N=N, bound=bound,
                             epsilon=eps, gain=1.0, move=1.0, rigid_gain=0.5,
                             norm="amplitude")
    q0, v0 = rng.normal(0, 1, 2)
    return RobustProblem(omega_lo=lo, omega_hi=hi, omega0=w0, T=T, N=N,
                         bound=float(rng.uniform(0.2, 2.0)), epsilon=eps,
                         gain=float(rng.uniform(0.5, 2.0)), q0=float(q0), v0=float(v0 * w0),
                         move=None, norm="energy")


def independent_residual(p: RobustProblem, levels, omegas, chunk: int = 20000):
    """The residual in the problem's norm at every ``omega``: the elastic mode
    ``q'' = -omega^2 q + b u`` (state ``q, q'``) stepped by ``expm`` of the augmented
    matrix; for the two-mass case the rigid mode is separate (``y'' = u / 2``) and checked
    by :func:`rigid_miss`."""
    u = np.asarray(levels, dtype=float)
    h = p.T / u.size
    out = []
    for s in range(0, len(omegas), chunk):
        w = np.asarray(omegas[s:s + chunk], dtype=float)
        F = np.zeros((w.size, 3, 3))
        F[:, 0, 1] = 1.0
        F[:, 1, 0] = -w * w
        F[:, 1, 2] = p.gain
        E = expm(F * h)
        x = np.tile([p.q0, p.v0], (w.size, 1))
        for uk in u:
            x = np.einsum("kab,kb->ka", E[:, :2, :2], x) + E[:, :2, 2] * uk
        amp2 = x[:, 0] ** 2 + (x[:, 1] / w) ** 2
        if p.norm == "amplitude":
            out.append(np.sqrt(amp2) / abs(p.move))
        else:
            out.append(amp2 / (p.q0 ** 2 + (p.v0 / w) ** 2))
    return np.concatenate(out)


def rigid_miss(p: RobustProblem, levels) -> float:
    """``max(|y(T) - move|, |y'(T)|) / |move|`` by stepping ``y'' = g u`` with ``expm``."""
    if p.move is None:
        return 0.0
    F = np.zeros((3, 3))
    F[0, 1] = 1.0
    F[1, 2] = p.rigid_gain
    E = expm(F * (p.T / len(levels)))
    x = np.zeros(2)
    for uk in levels:
        x = E[:2, :2] @ x + E[:2, 2] * uk
    return max(abs(x[0] - p.move), abs(x[1])) / abs(p.move)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scan", type=int, default=100_000)
    ap.add_argument("--json", default="")
    args = ap.parse_args(argv)
    t0 = time.time()
    counts = {"robust": 0, "infeasible": 0, "not certified": 0, "violations": 0}
    rows, worst_ratio, worst_width = [], 0.0, 0.0
    for i in range(args.count):
        seed = args.seed + i
        p = random_instance(seed)
        row = {"seed": seed, "problem": p.to_dict()}
        try:
            r = robust_min_fuel(p)
        except CertificationError as exc:
            kind = "infeasible" if "infeasible (proven" in str(exc) else "not certified"
            counts[kind] += 1
            row.update(outcome=kind, reason=str(exc))
        else:
            if not r.robust:
                counts["not certified"] += 1
                row.update(outcome="not certified", reason=r.proof.reason)
            else:
                counts["robust"] += 1
                w = np.linspace(p.omega_lo, p.omega_hi, args.scan)
                res = independent_residual(p, r.levels, w)
                ratio = float(res.max() / p.epsilon)
                miss = rigid_miss(p, r.levels)
                fi = r.fuel_interval
                bad = ratio > 1 or miss > 1e-9 or not fi.lower <= fi.upper
                counts["violations"] += int(bad)
                worst_ratio = max(worst_ratio, ratio)
                worst_width = max(worst_width, fi.width)
                row.update(outcome="robust", scan_max_over_eps=ratio, rigid_miss=miss,
                           fuel=[fi.lower, fi.upper], violation=bool(bad))
        rows.append(row)
        if (i + 1) % 10 == 0:
            print(f"{i + 1}/{args.count} {counts} {time.time() - t0:.0f} s", file=sys.stderr,
                  flush=True)
    summary = {"count": args.count, "seed": args.seed, "scan_points": args.scan, **counts,
               "max_scanned_residual_over_epsilon": worst_ratio,
               "max_fuel_interval_width": worst_width,
               "wall_seconds": round(time.time() - t0, 1)}
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"summary": summary, "instances": rows}, fh, indent=1)
    return 1 if counts["violations"] else 0


if __name__ == "__main__":
    sys.exit(main())
