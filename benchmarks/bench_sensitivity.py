"""Speed of the switch-time sensitivities of a case's minimum-fuel plans.

Run:  python benchmarks/bench_sensitivity.py [CASE] [--out FILE]

Times :func:`imsc_opt.sensitivity.plan_sensitivity` with ``tables=False`` (the
derivatives of every switch time, the fuel and the final time of all controlled modes
with respect to every parameter, with their structure flags) on the case's design,
computed once beforehand (the modal analysis is not part of it); target at most 10 ms.
For information, the full result (offsets, tolerated errors, jitter budgets, by exact
propagation and root finding).  Medians of repeats; machines here are noisy.  ``--out
FILE`` also writes the output, headed by the command, the date and the load average (the
documentation includes ``reports/benchmarks/sensitivity.txt``).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from timing import median_time, write_output

from imsc_opt.minfuel.synthesis import design_case
from imsc_opt.sensitivity import plan_sensitivity

TARGET = 0.010


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    out = None
    if "--out" in argv:
        k = argv.index("--out")
        out = argv[k + 1]
        del argv[k:k + 2]
    case = argv[0] if argv else "ch6"
    d = design_case(case)
    live = sum(1 for p in d.plans if p.exists and p.x0.any())
    plan_sensitivity(design=d, tables=False)   # warm up (imports, caches)
    t = median_time(lambda: plan_sensitivity(design=d, tables=False), 21)
    cpu = []
    for _ in range(21):   # CPU time: what the call costs, whatever else the machine runs
        c0 = time.process_time()
        plan_sensitivity(design=d, tables=False)
        cpu.append(time.process_time() - c0)
    c = float(np.median(cpu))
    lines = [f"{case}: sensitivities of {len(d.plans)} controlled modes ({live} excited) in "
          f"{1e3 * t:.2f} ms wall, {1e3 * c:.2f} ms CPU (target <= {1e3 * TARGET:g} ms) "
          f"{'ok' if t <= TARGET else 'SLOW'}"]
    t = median_time(lambda: plan_sensitivity(design=d), 3)
    lines.append(f"{case}: with offsets, tolerated errors and jitter budgets: "
                 f"{1e3 * t:.0f} ms (no target)")
    print("\n".join(lines))
    if out:
        write_output(out, "python benchmarks/bench_sensitivity.py " +
                     " ".join(sys.argv[1:]), lines)


if __name__ == "__main__":
    main()
