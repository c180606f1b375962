"""Speed of the closed-form modal LQR (issue: LQR).

Run:  python benchmarks/bench_lqr.py

* closed-form gains (3.11) for 10^6 modes (target: under 1 s);
* closed form against per-mode ``scipy.linalg.solve_continuous_are`` for 1,000 modes,
  measured side by side in one run (target: at least 100 times faster).
Medians of repeats; machines here are noisy, so the ratio is the figure to compare.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from timing import median_time

from imsc_opt.lqr import modal_lqr


def main() -> None:
    rng = np.random.default_rng(0)
    w6 = rng.uniform(0.1, 100.0, 1_000_000)
    t6 = median_time(lambda: modal_lqr(w6, rho=4.0), 5)
    print(f"closed form, 10^6 modes: {t6:.3f} s (target < 1 s) {'ok' if t6 < 1 else 'SLOW'}")

    w3 = w6[:1000]
    R3 = 4.0 / w3**2

    def scipy_loop():
        for wr, r in zip(w3, R3):
            A = np.array([[0.0, 1.0], [-wr * wr, 0.0]])
            sla.solve_continuous_are(A, np.array([[0.0], [1.0]]), np.diag([wr * wr, 1.0]),
                                     np.array([[r]]))

    t_cf = median_time(lambda: modal_lqr(w3, R=R3), 20)
    t_sp = median_time(scipy_loop, 3)
    ratio = t_sp / t_cf
    print(f"1,000 modes: closed form {1e3 * t_cf:.3f} ms, scipy per mode {1e3 * t_sp:.1f} ms, "
          f"ratio {ratio:.0f}x (target >= 100x) {'ok' if ratio >= 100 else 'SLOW'}")


if __name__ == "__main__":
    main()
