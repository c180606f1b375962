"""Wall time of the default verification campaign (issue: the product).

Run:  python benchmarks/bench_verify.py [--repeat N]

Runs ``imsc-opt verify --json --quiet`` on the packaged default case in a fresh process
(imports included, as a user sees it) and reports the median wall time and the slowest
checks.  Target: under 60 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("cases", nargs="*", default=[])
    args = ap.parse_args()
    walls, last = [], None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "imsc_opt", "verify", "--json",
                              "--quiet", *args.cases], capture_output=True, text=True)
        walls.append(time.perf_counter() - t0)
        last = json.loads(out.stdout)
    walls.sort()
    med = walls[len(walls) // 2]
    print(f"verify {' '.join(args.cases) or 'ch6'}: median wall {med:.1f} s over "
          f"{args.repeat} runs (min {walls[0]:.1f}, max {walls[-1]:.1f}); "
          f"{len(last['checks'])} checks, passed={last['passed']}; target < 60 s "
          f"{'ok' if med < 60 else 'SLOW'}")
    slow = sorted({(c["name"].split(".")[0], c["seconds"]) for c in last["checks"]},
                  key=lambda x: -x[1])[:5]
    for group, sec in slow:
        print(f"  {group:12s} {sec:.2f} s (one check function)")


if __name__ == "__main__":
    main()
