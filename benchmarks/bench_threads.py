"""BLAS threads of the certified optimum, side by side with another tree.

Run:  python benchmarks/bench_threads.py [--ref-tree DIR] [--repeat N] [--large]

The certified optimum of Ch. VI (six modes, six actuators, ``|F_i| <= 100``, ``T = 5``
s, the modal impulse state) by the dual path and by the LP path, timed with

* ``blas_threads=None``: the BLAS as the process has it (its default thread count);
* ``blas_threads=1``: one thread;
* ``"auto"``: what :func:`~imsc_opt.optimum.entry.certified_optimum` chooses for the
  problem's size (:func:`~imsc_opt.optimum.entry.blas_threads_for`);

and, with ``--ref-tree``, the same problem in another checkout of the toolkit (e.g. the
version before a refactoring) at its default threads and under an outside limit of one
thread (``threadpoolctl``), so that the two trees are compared at equal threads.  With
``--large`` also the 30-mode lattice problem (60 states) by the dual path at the default
and at one thread: the size the thread rule is set for.

Each configuration runs in its own process (the package imported from its tree), one
warm-up solve and then ``--repeat`` timed solves; the configurations take turns twice
and the median of all the timed solves is printed, with the certified ``[lower, fuel]``
and whether every configuration gave it to the last digit (``identical``; else each
configuration's interval is listed: a different thread count may sum in another order).
The machine is shared, so the ratios between the columns, measured at the same time, are
the figures to compare.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

#: the worker run in a tree: solves one problem ``repeat + 1`` times, prints JSON
WORKER = r"""
import json, sys, time
import numpy as np
from threadpoolctl import threadpool_limits, threadpool_info

problem, method, threads, repeat = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
try:
    from imsc_opt.optimum import certified_optimum
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system
    new_tree = True
except ImportError:                      # a tree from before imsc_opt.optimum
    from imsc_opt.gap import certified_optimum
    from imsc_opt.transcribe.fuel_problem import fuel_problem, modal_system
    new_tree = False
if problem == "ch6":
    from imsc_opt.control_setup import control_setup
    s = control_setup()
    A, B = modal_system(s.omega_controlled, s.C)
    x0 = np.zeros(2 * s.c)
    x0[1::2] = s.initial.velocity[: s.c]
    p = fuel_problem(A, B, x0, 5.0, 100.0)
else:
    try:
        from imsc_opt.optimum.lattice_problem import lattice_problem
    except ImportError:
        from imsc_opt.transcribe.lattice_problem import lattice_problem
    p = lattice_problem(30, M=1.0, T=1.5).problem

def solve():
    if threads == "outside-1":           # a limit from outside the entry point
        with threadpool_limits(limits=1, user_api="blas"):
            return certified_optimum(p, method=method)
    if threads == "tree-default":
        return certified_optimum(p, method=method)
    arg = "auto" if threads == "auto" else None if threads == "none" else int(threads)
    return certified_optimum(p, method=method, blas_threads=arg)

g = solve()
ts = []
for _ in range(repeat):
    t0 = time.perf_counter()
    g = solve()
    ts.append(time.perf_counter() - t0)
blas = [int(i["num_threads"]) for i in threadpool_info() if i.get("user_api") == "blas"]
print(json.dumps({"times": ts, "fuel": repr(g.fuel), "lower": repr(g.lower),
                  "n": int(p.n), "blas_default": blas}))
"""


def run(tree: Path, problem: str, method: str, threads: str, repeat: int) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env["PYTHONPATH"] = str(tree)
    proc = subprocess.run([sys.executable, "-c", WORKER, problem, method, threads,
                           str(repeat)], cwd=tree, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{tree} {problem} {method} {threads}: "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout)


def compare(problem: str, method: str, configs: list[tuple[str, Path, str]],
            repeat: int) -> None:
    """One block: each configuration's median time, and whether the intervals agree."""
    out = {label: {"times": []} for label, _, _ in configs}
    for _round in range(2):
        for label, tree, threads in configs:
            r = run(tree, problem, method, threads, repeat)
            out[label]["times"] += r["times"]
            out[label].update({k: r[k] for k in ("fuel", "lower", "n", "blas_default")})
    first = next(iter(out.values()))
    same = all((o["fuel"], o["lower"]) == (first["fuel"], first["lower"])
               for o in out.values())
    verdict = "identical in every configuration" if same else "DIFFER between configurations"
    print(f"{problem} (n = {first['n']}), {method} path, BLAS default "
          f"{first['blas_default']} threads; [lower, fuel] = [{first['lower']}, "
          f"{first['fuel']}] {verdict}")
    base = float(np.median(next(iter(out.values()))["times"]))
    for label, o in out.items():
        t = float(np.median(o["times"]))
        print(f"  {label:<34} {1e3 * t:9.1f} ms  ({t / base:.2f} x the first)")
    if not same:
        for label, o in out.items():
            print(f"    {label}: [{o['lower']}, {o['fuel']}]")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref-tree", help="another checkout of the toolkit to time beside")
    ap.add_argument("--repeat", type=int, default=5, help="timed solves per turn")
    ap.add_argument("--large", action="store_true", help="also the 30-mode lattice")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error(f"--repeat: a count >= 1, got {args.repeat}")
    ref = Path(args.ref_tree).resolve() if args.ref_tree else None
    if ref is not None and not (ref / "imsc_opt" / "__init__.py").is_file():
        ap.error(f"--ref-tree: {ref} is not a tree of imsc_opt (no imsc_opt/__init__.py)")
    for method in ("dual", "lp"):
        configs = []
        if ref is not None:
            configs += [("reference tree, BLAS default", ref, "tree-default"),
                        ("reference tree, 1 thread (outside)", ref, "outside-1")]
        configs += [("this tree, blas_threads=None", ROOT, "none"),
                    ("this tree, blas_threads=1", ROOT, "1"),
                    ("this tree, blas_threads='auto'", ROOT, "auto")]
        compare("ch6", method, configs, args.repeat)
    if args.large:
        compare("lattice30", "dual", [("this tree, blas_threads=None", ROOT, "none"),
                                      ("this tree, blas_threads=1", ROOT, "1")],
                max(1, args.repeat // 5))
    return 0


if __name__ == "__main__":
    sys.exit(main())
