"""Benchmark: the gap atlas's throughput (issue "gap atlas", target: the default plan, at
least 20,000 points each with a certified global optimum, in at most 30 minutes on the
2-core machine).

    python benchmarks/bench_atlas.py --plan quick            # ~2 minutes
    python benchmarks/bench_atlas.py --plan default --out atlas.parquet

Runs (or resumes, with ``--out``) the plan on a local cluster of ``--workers`` processes
and prints the wall time, the points, how many have a certified global optimum, how many
failed (grouped by their error, numbers masked), and the seconds per point by family and with or
without the anatomy columns.  A resumed run counts only the points it computed.
"""

from __future__ import annotations

import argparse
import re
import statistics
import time
from collections import Counter, defaultdict


def main(argv=None) -> int:
    from imsc_opt.atlas.run import run_atlas

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plan", default="quick")
    ap.add_argument("--out", default=None)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    res = run_atlas(args.plan, args.out, n_workers=args.workers)
    wall = time.perf_counter() - t0
    rows = res.rows
    cert = [r for r in rows if r.get("status") == "ok" and r.get("J_global_lower") is not None]
    print(f"plan {res.plan}: {len(rows)} points ({res.computed} computed, {res.resumed} "
          f"resumed) in {wall:.1f} s on {args.workers} workers")
    print(f"  certified global optimum: {len(cert)}; failed: {res.n_failed}")
    by = defaultdict(list)
    for r in rows:
        if r.get("seconds") is not None:
            by[(r["family"], int(r["anatomy"]))].append(float(r["seconds"]))
    print(f"  {'family':12s} {'anatomy':>7s} {'points':>7s} {'median s':>9s} {'total s':>9s}")
    for (f, a), s in sorted(by.items()):
        print(f"  {f:12s} {a:7d} {len(s):7d} {statistics.median(s):9.3f} {sum(s):9.1f}")
    pre = [float(p["seconds"]) for p in res.prerequisites if p.get("seconds") is not None]
    if pre:
        print(f"  grid minimum times (one task per grid design, shared by its horizons): "
              f"{len(pre)} tasks, {sum(pre):.1f} s, the longest {max(pre):.1f} s; "
              f"{sum(p['status'] != 'ok' for p in res.prerequisites)} failed")
    tasks = sum(float(r["seconds"]) for r in rows if r.get("seconds") is not None)
    print(f"  task core-seconds: {tasks + sum(pre):.0f} ({tasks:.0f} points, "
          f"{sum(pre):.0f} minimum times) over {args.workers} workers x {wall:.0f} s wall")
    if res.computed:
        print(f"  {res.computed / wall:.2f} points/s computed ({wall / res.computed:.3f} s "
              "wall a point)")
    groups: dict[str, list] = defaultdict(list)
    for r in rows:
        if r.get("status") != "ok":
            e = str(r.get("error") or r.get("status"))
            groups[re.sub(r"-?\d[\d.eE+-]*", "#", e)[:110]].append(
                (r["family"], r["case"]))
    for g, who in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        fams = ", ".join(f"{f}/{c} {n}" for (f, c), n in
                         sorted(Counter(who).items()))
        print(f"  failed {len(who):5d} ({fams}): {g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
