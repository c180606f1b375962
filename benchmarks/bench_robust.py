"""Speed of the certified robust minimum-fuel plan and of its zero-violation campaign.

Run:  python benchmarks/bench_robust.py [--out FILE]

* one elastic mode (omega0 = 1, +-5 %, 1 % of the initial energy, 50 steps over two
  periods): the whole certified plan (exchange LPs, scan, ball-arithmetic proof, fuel
  interval), median wall and CPU time, target at most 0.5 s (met when either is: on a
  loaded machine the CPU time is what an idle one would take);
* the two-mass benchmark point (T = 10, A <= 1 % over k in [0.681, 1.413]) at 200 and
  1,000 steps, with the share of the LPs, the scan and the proof;
* the campaign (``verification/robust_campaign.py``): instances 0 to 19, one after
  another in this process, each the certified plan and, for a robust one, the
  independent 100,000-point scan; the median wall and CPU time per instance, and the
  1,000-instance campaign projected from the sample's mean CPU time on two worker
  processes (target at most 30 minutes).
Medians of repeats after one warm-up (imports); machines here are noisy, so the CPU
times are the figures to compare.  ``--out FILE`` also writes the output, headed by the
command, the date and the load average (the performance page includes it).
* the same single mode and the two-mass benchmark (+-10 %, 200 steps) with the damping
  ratio uncertain in [0, 0.05] (2-D scan and proof), beside the undamped time.
Medians of repeats after one warm-up (imports); machines here are noisy.
"""

from __future__ import annotations

import cProfile
import dataclasses
import pstats
import sys
import time

import numpy as np
from timing import median_time, write_output

from imsc_opt.robust import robust_min_fuel, single_mode, two_mass
from imsc_opt.robust.campaign import SCAN_POINTS, campaign_instance

#: the campaign's fixed sample of instances (seeds) and its target
CAMPAIGN_SAMPLE = range(20)
CAMPAIGN_COUNT, CAMPAIGN_WORKERS, CAMPAIGN_TARGET = 1000, 2, 30 * 60


def _shares(fn) -> str:
    prof = cProfile.Profile()
    prof.enable()
    fn()
    prof.disable()
    st = pstats.Stats(prof).stats
    total = max(v[3] for v in st.values())

    def cum(name):
        return sum(v[3] for k, v in st.items() if k[2] == name)

    return ", ".join(f"{n} {100 * sum(cum(f) for f in fs) / total:.0f} %" for n, fs in
                     (("LPs", ("_solve_lp",)),
                      ("scan", ("worst_residual", "worst_residual_2d")),
                      ("proof", ("prove_robustness", "prove_damped"))))


def _median_cpu(fn, repeat: int) -> float:
    """Median CPU time (this process) of ``repeat`` calls of ``fn()`` (s)."""
    ts = []
    for _ in range(repeat):
        c0 = time.process_time()
        fn()
        ts.append(time.process_time() - c0)
    return float(np.median(ts))


def campaign_sample() -> str:
    """The campaign's per-instance time on :data:`CAMPAIGN_SAMPLE` (module docstring)."""
    wall, cpu = [], []
    for seed in CAMPAIGN_SAMPLE:
        t0, c0 = time.perf_counter(), time.process_time()
        row = campaign_instance(seed, SCAN_POINTS)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        assert not row["violation"], seed
    proj = CAMPAIGN_COUNT * float(np.mean(cpu)) / CAMPAIGN_WORKERS
    return (f"campaign, instances {CAMPAIGN_SAMPLE.start} to {CAMPAIGN_SAMPLE.stop - 1} "
            f"({SCAN_POINTS:,}-point scans): median {np.median(wall):.2f} s wall, "
            f"{np.median(cpu):.2f} s CPU per instance (mean CPU {np.mean(cpu):.2f} s); "
            f"{CAMPAIGN_COUNT} instances on {CAMPAIGN_WORKERS} idle cores: about "
            f"{proj / 60:.1f} min (target <= {CAMPAIGN_TARGET // 60} min) "
            f"{'ok' if proj <= CAMPAIGN_TARGET else 'SLOW'}")


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    out = argv[argv.index("--out") + 1] if "--out" in argv else None
    lines = []

    def say(line: str) -> None:
        print(line, flush=True)
        lines.append(line)

    p = single_mode(1.0, delta=0.05, T=4 * np.pi, N=50, epsilon=0.01, q0=1.0, bound=0.5)
    r = robust_min_fuel(p)                               # warm-up
    assert r.robust
    t = median_time(lambda: robust_min_fuel(p), 5)
    c = _median_cpu(lambda: robust_min_fuel(p), 5)
    say(f"single mode, 50 steps: {t:.3f} s wall, {c:.3f} s CPU (target <= 0.5 s) "
        f"{'ok' if min(t, c) <= 0.5 else 'SLOW'}; {_shares(lambda: robust_min_fuel(p))}")
    for N in (200, 1000):
        q = two_mass(1.0, k_band=(0.681, 1.413), T=10.0, N=N, epsilon=0.01)
        t = median_time(lambda q=q: robust_min_fuel(q), 3 if N == 200 else 1)
        say(f"two-mass benchmark point, {N} steps: {t:.2f} s; "
            f"{_shares(lambda q=q: robust_min_fuel(q))}")
    for name, q in (("single mode, 50 steps", p),
                    ("two-mass +-10 %, 200 steps", two_mass(1.0, delta=0.1, N=200))):
        d = dataclasses.replace(q, zeta_max=0.05)
        assert robust_min_fuel(d).robust
        t0 = median_time(lambda q=q: robust_min_fuel(q), 3)
        t = median_time(lambda d=d: robust_min_fuel(d), 3)
        say(f"{name}, zeta in [0, 0.05]: {t:.2f} s (undamped {t0:.2f} s); "
            f"{_shares(lambda d=d: robust_min_fuel(d))}")
    say(campaign_sample())
    if out:
        write_output(out, "python benchmarks/bench_robust.py " + " ".join(argv), lines)


if __name__ == "__main__":
    main()
