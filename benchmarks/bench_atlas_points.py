"""Benchmark: the per-point cost of the gap atlas, this tree against a reference tree,
side by side on the same sampled points (ratios, and the numbers compared).

    git worktree add /tmp/atlas_ref <commit>   # or: git archive <commit> | tar -x -C DIR
    python benchmarks/bench_atlas_points.py --ref /tmp/atlas_ref --count 200

Samples ``--count`` points of the default plan's ``placement`` family without anatomy
(seed ``--seed``), and evaluates them with :func:`imsc_opt.atlas.point.gap_point` in
one process per tree and chunk (``--chunks``; the two trees' processes run at the
same time, one per core, so both see the same machine load), each after one untimed
warm-up point.  Prints the mean
and median seconds of each tree, their ratios, and the largest relative difference of
``J_imsc``, ``J_global`` and ``J_global_lower`` between the trees (the speedups must not
change a number beyond the certificate's rounding).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

from timing import json_rows, start_in_tree


def _sample(count: int, seed: int) -> list[dict]:
    import numpy as np

    from imsc_opt.atlas.plan import first_phase, get_plan

    pts = [p for p in first_phase(get_plan("default"))
           if p["family"] == "placement" and not p["anatomy"]]
    idx = np.random.default_rng(seed).choice(len(pts), count, replace=False)
    return [pts[i] for i in sorted(idx)]


def _child(args) -> int:
    import imsc_opt
    from imsc_opt.atlas.point import gap_point

    print(f"# {imsc_opt.__file__}", flush=True)

    pts = json.loads(Path(args.points).read_text())
    gap_point(pts[-1])      # warm-up: the case's modes, imports
    for k in range(args.start, args.stop):
        t = time.perf_counter()
        try:
            r = gap_point(pts[k])
            row = {k2: r.get(k2) for k2 in ("J_imsc", "J_global", "J_global_lower")}
            row["status"] = "ok"
        except Exception as exc:  # a failed point is a result
            row = {"status": f"{type(exc).__name__}: {str(exc)[:120]}"}
        row.update(index=k, seconds=time.perf_counter() - t)
        print(json.dumps(row), flush=True)
    return 0


def _start(tree: str, points: Path, start: int, stop: int, rows: Path) -> subprocess.Popen:
    return start_in_tree(tree, str(Path(__file__).resolve()),
                         ["--child", "--points", str(points), "--start", str(start),
                          "--stop", str(stop)], rows.open("w"))


def _rows(proc: subprocess.Popen, rows: Path) -> list[dict]:
    proc.wait()
    if proc.returncode:
        raise SystemExit(f"a benchmark process failed (exit {proc.returncode}); its rows "
                         f"so far: {rows}")
    return json_rows(rows.read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", help="reference tree (a checkout of another commit)")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--chunks", type=int, default=2)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--points", help=argparse.SUPPRESS)
    ap.add_argument("--start", type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument("--stop", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return _child(args)
    if not args.ref:
        ap.error("--ref is required")
    here = str(Path(__file__).resolve().parent.parent)
    ref = str(Path(args.ref).resolve())
    pts = _sample(args.count, args.seed)
    points = Path(f"/tmp/bench_atlas_points_{os.getpid()}.json")
    points.write_text(json.dumps(pts))
    rows = {"ref": [], "new": []}
    edges = [round(k * args.count / args.chunks) for k in range(args.chunks + 1)]
    for a, b in zip(edges[:-1], edges[1:]):
        # both trees at once, one process each (the two cores), on the same points
        files = {name: points.with_name(f"{points.stem}_{name}_{a}.jsonl")
                 for name in rows}
        procs = {name: _start(tree, points, a, b, files[name])
                 for name, tree in (("ref", ref), ("new", here))}
        for name, proc in procs.items():
            rows[name] += _rows(proc, files[name])
            files[name].unlink()
        print(f"  points {a}-{b} done", flush=True)
    points.unlink()
    s = {n: [r["seconds"] for r in rows[n]] for n in rows}
    for n in ("ref", "new"):
        ok = sum(r["status"] == "ok" for r in rows[n])
        print(f"{n}: {len(s[n])} points ({ok} ok), mean {statistics.mean(s[n]):.3f} s, "
              f"median {statistics.median(s[n]):.3f} s, total {sum(s[n]):.1f} s")
    print(f"ratio ref/new: mean {statistics.mean(s['ref']) / statistics.mean(s['new']):.2f}, "
          f"median {statistics.median(s['ref']) / statistics.median(s['new']):.2f}, "
          f"per point median "
          f"{statistics.median(x / y for x, y in zip(s['ref'], s['new'])):.2f}")
    for col in ("J_imsc", "J_global", "J_global_lower"):
        d = [abs(x[col] - y[col]) / abs(x[col]) for x, y in zip(rows["ref"], rows["new"])
             if x["status"] == "ok" and y["status"] == "ok" and x.get(col) and y.get(col)]
        print(f"  {col}: {len(d)} compared, largest relative difference "
              f"{max(d, default=0.0):.1e}")
    st = sum(x["status"] != y["status"] for x, y in zip(rows["ref"], rows["new"]))
    print(f"  points whose status differs: {st}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
