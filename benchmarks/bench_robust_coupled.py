"""Speed and memory of the certified robust coupled plan of the Ch. VI case.

Run:  python benchmarks/bench_robust_coupled.py [--steps N] [--out FILE]

The whole certified plan (exchange rounds of two HiGHS LPs and a scan, the per-mode
ball-arithmetic proofs, the certified fuel interval) of the coupled problem of ``ch6``
(6 controlled modes, 6 actuators, every frequency within +-5 %, energy at most 1 % of
the initial), with nominal gains and with every actuator gain within +-5 %; target at
most 60 s for the latter.  Peak memory: the process's maximum resident set size
(``resource.getrusage``, which includes the interpreter and the imports).  One run each
(a solve takes tens of seconds; machines here are noisy: the wall time is an upper
figure on a loaded machine).  ``--out FILE`` also writes the output, headed by the
command, the date and the load average (the documentation includes
``reports/benchmarks/robust_coupled.txt``).
"""

from __future__ import annotations

import resource
import sys
import time

from timing import write_output

from imsc_opt.robust.coupled import (
    DEFAULT_STEPS,
    coupled_problem,
    robust_coupled_optimum,
)

TARGET = 60.0


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    out, steps = None, DEFAULT_STEPS
    if "--out" in argv:
        k = argv.index("--out")
        out = argv[k + 1]
        del argv[k:k + 2]
    if "--steps" in argv:
        k = argv.index("--steps")
        steps = int(argv[k + 1])
        del argv[k:k + 2]
    lines = []
    for gamma in (0.0, 0.05):
        p = coupled_problem("ch6", delta=0.05, epsilon=0.01, gamma=gamma, steps=steps)
        t0, c0 = time.perf_counter(), time.process_time()
        plan = robust_coupled_optimum(p)
        t, c = time.perf_counter() - t0, time.process_time() - c0
        fi = plan.fuel_interval
        tgt = (f" (target <= {TARGET:g} s) {'ok' if t <= TARGET else 'SLOW'}"
               if gamma else " (no target)")
        lines.append(f"ch6, +-5 % frequencies, +-{100 * gamma:g} % gains, {steps} steps: "
                     f"{plan.status}, fuel in [{fi.lower:.6g}, {fi.upper:.6g}] lbf s, "
                     f"{plan.iterations} rounds, {fi.samples} frequencies, "
                     f"{sum(q.cells for q in plan.proofs)} proof cells; {t:.1f} s wall, "
                     f"{c:.1f} s CPU{tgt}")
        print(lines[-1], flush=True)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    lines.append(f"peak memory (max resident set size of the process): {peak:.0f} MiB")
    print(lines[-1])
    if out:
        write_output(out, "python benchmarks/bench_robust_coupled.py " +
                     " ".join(sys.argv[1:]), lines)


if __name__ == "__main__":
    main()
