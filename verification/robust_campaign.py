"""Zero-violation campaign of the certified robust plan over random instances.

For each of ``--count`` seeded random instances (half two-mass rest-to-rest moves, half
one disturbed elastic mode; nominal frequency, relative band ``delta`` in [0, 0.25],
horizon of 1.5 to 6 periods, tolerance, grid, bound, initial state drawn at random) it
runs :func:`imsc_opt.robust.robust_min_fuel` and classifies the outcome: **robust** (the
plan and its proof), **infeasible** (proven by a Farkas multiplier), **not certified**
(an honest refusal, with its reason).  Every plan called robust is then scanned
**independently** at ``--scan`` frequencies spread over its band (default 100,000): the
mode (and, for the two-mass case, the rigid mode) propagated exactly by the matrix
exponential of the augmented system, nothing of the closed form or the proof used, the
vectorised exponential re-checked against ``scipy.linalg.expm`` on every scan.  A
**violation** is a robust plan whose scanned residual exceeds its tolerance, whose fuel
interval is inverted, whose rigid move misses by more than 1e-9, or whose scan disagrees
with ``scipy.linalg.expm``; the count must be zero, and no instance may fail (exit 1
otherwise).  The library behind it: :mod:`imsc_opt.robust.campaign`.

The instances run on the sweep engine (``--workers`` local single-threaded processes,
default 2; ``--workers 0`` in this process); with ``--journal FILE`` every finished
instance is appended to ``FILE`` and a run started again with it does only the others.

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

from imsc_opt.robust.campaign import (  # noqa: E402,F401  (the names the tests use)
    SCAN_POINTS,
    independent_residual,
    random_instance,
    rigid_miss,
    run_campaign,
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scan", type=int, default=SCAN_POINTS)
    ap.add_argument("--workers", type=int, default=2,
                    help="local worker processes (0: in this process)")
    ap.add_argument("--scheduler", help="tcp://HOST:PORT of a running dask scheduler")
    ap.add_argument("--journal", help="JSON-lines journal to resume from and append to")
    ap.add_argument("--json", default="")
    args = ap.parse_args(argv)
    t0 = time.time()

    def progress(done, total, counts):
        if done % 10 == 0 or done == total:
            print(f"{done}/{total} {counts} {time.time() - t0:.0f} s", file=sys.stderr,
                  flush=True)

    res = run_campaign(args.count, args.seed, args.scan, workers=args.workers,
                       scheduler=args.scheduler, journal=args.journal, progress=progress)
    summary = res.summary()
    print(json.dumps(summary, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"summary": summary, "instances": list(res.rows)}, fh, indent=1)
    return 0 if res.passed else 1


if __name__ == "__main__":
    sys.exit(main())
