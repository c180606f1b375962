"""Benchmark: the certified global minimum time of the gap atlas' grid designs (the task
``grid_minimum_time``, :func:`imsc_opt.anatomy.min_time.global_minimum_time`), this tree
and optionally a reference tree side by side.

    python benchmarks/bench_min_time.py                       # this tree, ~1 minute
    git worktree add /tmp/atlas_ref <commit>
    python benchmarks/bench_min_time.py --ref /tmp/atlas_ref  # both at once, one core each

The designs are the default plan's ``grid`` designs of the report's placement (both
lattices, the five bounds).  Prints each design's seconds and its bracket ``[T_lo, T_up]``
(``T_up`` proven feasible, ``T_lo`` proven infeasible) per tree, the totals and their
ratio, and the largest relative difference of ``T_up`` between the trees.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import time
from pathlib import Path

from timing import json_rows, start_in_tree


def _designs() -> list[dict]:
    from imsc_opt.atlas.plan import first_phase, get_plan
    from imsc_opt.atlas.point import DESIGN_KEYS

    seen = {}
    for p in first_phase(get_plan("default")):
        if p["family"] == "grid":
            seen.setdefault(tuple(p[k] for k in DESIGN_KEYS), p)
    return list(seen.values())


def _child() -> int:
    from imsc_opt.atlas.point import grid_minimum_time

    for p in _designs():
        t = time.perf_counter()
        out = grid_minimum_time(p)
        print(json.dumps({"case": p["case"], "bound": p["bound"],
                          "seconds": time.perf_counter() - t, **out}), flush=True)
    return 0


def _run(tree: str) -> subprocess.Popen:
    return start_in_tree(tree, str(Path(__file__).resolve()), ["--child"],
                         subprocess.PIPE)


def _rows(proc: subprocess.Popen) -> list[dict]:
    out, _ = proc.communicate()
    if proc.returncode:
        raise SystemExit(f"a benchmark process failed (exit {proc.returncode})")
    return json_rows(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", help="reference tree (a checkout of another commit)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        return _child()
    trees = {"new": str(Path(__file__).resolve().parent.parent)}
    if args.ref:
        trees["ref"] = str(Path(args.ref).resolve())
    procs = {name: _run(tree) for name, tree in trees.items()}
    rows = {name: _rows(proc) for name, proc in procs.items()}
    names = sorted(rows, reverse=True)          # "ref" first when given
    print(f"{'case':5s} {'bound':>6s} " + " ".join(
        f"{n + ' s':>8s} {n + ' [T_lo, T_up] (s)':>34s}" for n in names))
    for k, r in enumerate(rows["new"]):
        cells = []
        for n in names:
            x = rows[n][k]
            lo = x["T_min_global_lower"]
            cells.append(f"{x['seconds']:8.1f} [{'-' if lo is None else f'{lo:.10f}'}, "
                         f"{x['T_min_global']:.10f}]")
        print(f"{r['case']:5s} {r['bound']:6g} " + " ".join(cells))
    tot = {n: sum(x["seconds"] for x in rows[n]) for n in names}
    print("total: " + ", ".join(f"{n} {tot[n]:.1f} s" for n in names))
    if "ref" in rows:
        d = max(abs(a["T_min_global"] - b["T_min_global"]) / b["T_min_global"]
                for a, b in zip(rows["new"], rows["ref"]))
        print(f"ratio ref/new {tot['ref'] / tot['new']:.2f}; largest relative difference "
              f"of T_up {d:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
