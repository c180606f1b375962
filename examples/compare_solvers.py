"""Solvers compared on the global problem
======================================

LP and NLP solvers on the same global minimum-fuel problem, by size.

Each solver solves the case's global transcription at each size ``K``; the table gives
the median solve time, the objective and its error against the certified continuous
optimum (solvers that are not installed are listed as unavailable).

Run it with::

    python examples/compare_solvers.py [CASE]
"""

import sys

import imsc_opt

STEPS = (100, 200)
SOLVERS = ("highs", "clarabel", "dual")


def main(case: str = "ch6") -> int:
    rep = imsc_opt.compare_solvers(case, steps=STEPS, solvers=SOLVERS, repeats=1)
    ref = rep["reference"]
    print(f"case {rep['case']}, T = {rep['horizon']:.4g} s: certified optimum "
          f"{ref['fuel']:.8f} lbf s (lower bound {ref['lower']:.8f})")
    print(f"{'solver':10} {'K':>5} {'status':>12} {'time (s)':>9} {'objective':>12} "
          f"{'error':>10}")
    for r in rep["rows"]:
        if r["status"] == "optimal":
            print(f"{r['solver']:10} {r['steps']:>5} {r['status']:>12} {r['time']:>9.3f} "
                  f"{r['objective']:>12.8f} {r['error']:>10.2e}")
        else:
            print(f"{r['solver']:10} {r['steps'] or '-':>5} {r['status']:>12}  "
                  f"{r.get('message', '')}")
    ok = [r for r in rep["rows"] if r["status"] == "optimal"]
    return 0 if ok else 3


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "ch6"))
