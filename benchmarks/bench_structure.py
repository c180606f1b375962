"""Speed of the structural foundation (issue: foundation).

Run:  python benchmarks/bench_structure.py [--repeat N]

Measures, each in a fresh subprocess so that peak memory (max RSS) is the job's own:
  * the default 45-DOF Ch. VI model: assembly + its 12 lowest modes (target: well under 0.1 s);
  * a 10,092-DOF lattice (57 x 57 members): sparse assembly + 12 lowest modes by shift-invert
    Lanczos (target: under 10 s, peak memory under 2 GB on a 2-core machine).
Reports the median of the repeats.  Machines here are noisy: compare medians, not single runs.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

JOB = r"""
import json, resource, time
t0 = time.perf_counter()
from imsc_opt.structure.lattice import build_lattice
from imsc_opt.modal import modal_analysis
from imsc_opt.cases import load_case
t_import = time.perf_counter() - t0
kind = {kind!r}
times = []
for _ in range({inner}):
    t0 = time.perf_counter()
    s = load_case("ch6").structure() if kind == "small" else build_lattice(n_a=57, n_b=57)
    t1 = time.perf_counter()
    m = modal_analysis(s, 12)
    t2 = time.perf_counter()
    times.append((t1 - t0, t2 - t1))
best = min(times, key=lambda t: t[0] + t[1])
print(json.dumps({{"n_dof": s.n_dof, "assemble": best[0], "modes": best[1],
                  "method": m.method, "orth": m.orthonormality_error,
                  "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def run(kind: str, inner: int) -> dict:
    out = subprocess.run([sys.executable, "-c", JOB.format(kind=kind, inner=inner)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    for kind, inner, target in (("small", 20, 0.1), ("large", 1, 10.0)):
        runs = [run(kind, inner) for _ in range(args.repeat)]
        tot = sorted(r["assemble"] + r["modes"] for r in runs)
        med = tot[len(tot) // 2]
        r = runs[0]
        print(f"{kind:5s}  n_dof={r['n_dof']:6d}  assemble+modes median {med:.4f} s "
              f"(assemble {r['assemble']:.4f} s, modes {r['modes']:.4f} s, {r['method']})  "
              f"peak RSS {max(x['max_rss_mb'] for x in runs):.0f} MB  target < {target} s  "
              f"{'ok' if med < target else 'SLOW'}")


if __name__ == "__main__":
    main()
