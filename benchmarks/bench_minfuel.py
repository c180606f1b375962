"""Speed of the closed-form minimum-fuel plans (issue 4).

Run:  python benchmarks/bench_minfuel.py

* rigid-body modes, :func:`rigid_solve` on 10^6 random states with fixed horizons and with
  free final time (target: at least 10^5 states per second);
* elastic modes, :func:`elastic_solve` on 10^5 random states with arbitrary horizons
  between the minimum time and 30 times it (minimum time included), and the stroke-count
  plans :func:`elastic_strokes` (target: at least 10^4 plans per second);
* for information, one :class:`Plan` object built and propagated exactly, per plan.

Medians of repeats; machines here are noisy.
"""

from __future__ import annotations

import numpy as np
from timing import median_time

from imsc_opt.minfuel.elastic import elastic_minimum_time, elastic_solve, elastic_strokes
from imsc_opt.minfuel.rigid import rigid_minimum_time, rigid_solve


def report(label: str, n: int, seconds: float, target: float) -> None:
    rate = n / seconds
    print(f"{label}: {n:,} in {1e3 * seconds:.1f} ms = {rate:,.0f}/s "
          f"(target >= {target:,.0f}/s) {'ok' if rate >= target else 'SLOW'}")


def main() -> None:
    rng = np.random.default_rng(0)

    n = 1_000_000
    x1, x2 = rng.normal(size=(2, n)) * 3
    N = rng.uniform(0.1, 10.0, n)
    T = rigid_minimum_time(x1, x2, N) * rng.uniform(1.0, 20.0, n)
    report("rigid, fixed horizon", n, median_time(lambda: rigid_solve(x1, x2, N, T), 5), 1e5)
    report("rigid, free final time", n, median_time(lambda: rigid_solve(x1, x2, N), 5), 1e5)

    n = 100_000
    w = rng.uniform(0.5, 40.0, n)
    N = rng.uniform(0.1, 10.0, n)
    z = (N / w**2) * 10.0 ** rng.uniform(-2, 2, n) * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    e1, e2 = z.real, z.imag * w
    tmin = elastic_minimum_time(e1, e2, w, N)
    Te = tmin * np.where(rng.random(n) < 0.1, 1.0, rng.uniform(1.0, 30.0, n))
    report("elastic, any horizon (incl. minimum time)", n,
           median_time(lambda: elastic_solve(e1, e2, w, N, Te), 5), 1e4)
    report("elastic, minimum time only", n,
           median_time(lambda: elastic_minimum_time(e1, e2, w, N), 5), 1e4)
    rho = np.abs(z) * w**2 / N
    ns = np.ceil(rho / 2 + 1).astype(int) + rng.integers(0, 10, n)
    report("elastic, stroke-count plans", n,
           median_time(lambda: elastic_strokes(e1, e2, w, N, ns), 5), 1e4)

    sol = elastic_solve(e1[:2000], e2[:2000], w[:2000], N[:2000], Te[:2000])
    t = median_time(lambda: [sol.plan(i).terminal_error for i in range(2000)], 3)
    print(f"for information: Plan object + exact propagation, {1e6 * t / 2000:.0f} us per "
          "elastic plan (scalar path)")


if __name__ == "__main__":
    main()
