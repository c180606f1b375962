"""Speed of the certified robust minimum-fuel plan.

Run:  python benchmarks/bench_robust.py

* one elastic mode (omega0 = 1, +-5 %, 1 % of the initial energy, 50 steps over two
  periods): the whole certified plan (exchange LPs, scan, ball-arithmetic proof, fuel
  interval), target at most 0.5 s;
* the two-mass benchmark point (T = 10, A <= 1 % over k in [0.681, 1.413]) at 200 and
  1,000 steps, with the share of the LPs, the scan and the proof;
* the same single mode and the two-mass benchmark (+-10 %, 200 steps) with the damping
  ratio uncertain in [0, 0.05] (2-D scan and proof), beside the undamped time.
Medians of repeats after one warm-up (imports); machines here are noisy.
"""

from __future__ import annotations

import cProfile
import dataclasses
import pstats

import numpy as np
from timing import median_time

from imsc_opt.robust import robust_min_fuel, single_mode, two_mass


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


def main() -> None:
    p = single_mode(1.0, delta=0.05, T=4 * np.pi, N=50, epsilon=0.01, q0=1.0, bound=0.5)
    r = robust_min_fuel(p)                               # warm-up
    assert r.robust
    t = median_time(lambda: robust_min_fuel(p), 5)
    print(f"single mode, 50 steps: {t:.3f} s (target <= 0.5 s) "
          f"{'ok' if t <= 0.5 else 'SLOW'}; {_shares(lambda: robust_min_fuel(p))}")
    for N in (200, 1000):
        q = two_mass(1.0, k_band=(0.681, 1.413), T=10.0, N=N, epsilon=0.01)
        t = median_time(lambda q=q: robust_min_fuel(q), 3 if N == 200 else 1)
        print(f"two-mass benchmark point, {N} steps: {t:.2f} s; "
              f"{_shares(lambda q=q: robust_min_fuel(q))}")
    for name, q in (("single mode, 50 steps", p),
                    ("two-mass +-10 %, 200 steps", two_mass(1.0, delta=0.1, N=200))):
        d = dataclasses.replace(q, zeta_max=0.05)
        assert robust_min_fuel(d).robust
        t0 = median_time(lambda q=q: robust_min_fuel(q), 3)
        t = median_time(lambda d=d: robust_min_fuel(d), 3)
        print(f"{name}, zeta in [0, 0.05]: {t:.2f} s (undamped {t0:.2f} s); "
              f"{_shares(lambda d=d: robust_min_fuel(d))}")


if __name__ == "__main__":
    main()
