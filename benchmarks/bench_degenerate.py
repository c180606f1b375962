"""The certified optimum of degenerate Ch. VI problems: LP path time and interval.

Run:  python benchmarks/bench_degenerate.py        (about half a minute)

The report's symmetric actuator placement with the impulse at a moment DOF (node 3 or
8, DOF type 2 or 3; found uncertified by the gap atlas): paired actuators trade fuel,
the pulses are near-impulsive, no switch-time structure certifies.  Per case, side by
side in one run: the LP path (:func:`imsc_opt.optimum.entry.certified_optimum`, ``method="lp"``:
LP at K = 2000, the switch-time seeds, then the LP on refined partitions,
:func:`~imsc_opt.optimum.refined_lp.refined_certificate`) with its certified
``[lower, J]``, the source that won and its wall time; the refined LP alone from the same
2000-step LP; and the dual path's verdict.  Target: every case certified within 1e-6,
a few seconds each.  The machine is shared: compare the rows, not the absolute times.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from imsc_opt.actuators import parse_actuators
from imsc_opt.cases import load_case
from imsc_opt.control_setup import control_setup
from imsc_opt.errors import SolverError
from imsc_opt.optimum import certified_optimum, global_problem
from imsc_opt.optimum.lp import solve_fuel_lp
from imsc_opt.optimum.refined_lp import refined_certificate

REPORT = "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"
CASES = [(3, 3), (8, 2), (8, 3), (3, 2)]


def problem(node: int, dof: int, T: float = 5.0, M: float = 100.0):
    case = replace(load_case("ch6"), actuators=parse_actuators(REPORT),
                   controlled_modes=6, impulse_node=node, impulse_dof=dof)
    return global_problem(control_setup(case), np.full(6, M), T)


def main() -> None:
    solve_fuel_lp(problem(3, 3), 100)               # warm-up: imports
    print(f"{'node,dof':9} {'J (upper)':>20} {'lower':>20} {'width':>9} {'source':>16} "
          f"{'lp path':>8} {'refined':>8} {'width':>9}  dual")
    for node, dof in CASES:
        p = problem(node, dof)
        t = time.perf_counter()
        g = certified_optimum(p, method="lp")
        t_lp = time.perf_counter() - t
        t = time.perf_counter()
        r = refined_certificate(p, solve_fuel_lp(p, 2000))
        t_ref = time.perf_counter() - t
        try:
            certified_optimum(p, method="dual")
            dual = "certified"
        except SolverError as exc:
            dual = "fails: " + str(exc)[:60]
        print(f"{node},{dof:<7} {g.fuel:20.15f} {g.lower:20.15f} {g.gap:9.1e} "
              f"{g.source:>16} {t_lp:7.2f}s {t_ref:7.2f}s {r.certificate.width:9.1e}  {dual}")


if __name__ == "__main__":
    main()
