"""The certified optimality gap of a case
======================================

How far is IMSC from the optimum?

IMSC designs each mode's minimum-fuel control on its own (report Ch. V); the global
problem optimises all actuators together.  ``optimality_gap`` solves the global problem
as an LP, certifies its value with a proven lower bound, and reports the ratio of the
IMSC fuel to the certified optimum.

Run it with::

    python examples/gap_report.py [CASE] [STEPS]

``STEPS`` (default 400) is the LP's number of steps: a small value keeps the example quick;
the certificate makes the reported global value exact whatever the steps.
"""

import sys

import imsc_opt


def main(case: str = "ch6", steps: int = 400) -> int:
    g = imsc_opt.optimality_gap(case, steps=steps, with_lqr=False, residual_modes=False,
                                anatomy=False)
    print(f"case {g.case}, common final time T = {g.horizon:.4g} s, "
          f"bounds {g.bounds[0]:g} lbf")
    print(f"IMSC fuel (closed form)       J_imsc   = {g.J_imsc:.6f} lbf s")
    print(f"global optimum (certified)    J_global = {g.J_global:.6f} lbf s")
    print(f"  proven lower bound                     {g.J_global_lower:.6f} lbf s")
    print(f"  certificate gap (relative)             {g.certificate_gap:.1e}")
    print(f"ratio J_imsc / J_global = {g.ratio:.4f}")
    print("certified" if g.certified else "NOT certified")
    return 0 if g.certified else 3


if __name__ == "__main__":
    args = sys.argv[1:]
    sys.exit(main(args[0] if args else "ch6", int(args[1]) if len(args) > 1 else 400))
