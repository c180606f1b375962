"""Verify a case of your own
=========================

Verify a case of your own: a case file built from the Ch. VI lattice, checked.

The case file inherits the packaged ``ch6`` case (``base = "ch6"``) and changes what a
user would change: the actuator layout (six forces, not mirror-symmetric; report Ch. IV),
the bounds, the LQR design (``rho``) and the groups of checks to run.  ``run_campaign``
compares every closed form with its independent numerical counterpart and says which
checks passed.

Run it with::

    python examples/verify_user_case.py [OUT_DIR]

Exit status 0 when every check passed, 1 otherwise.
"""

import sys
import tempfile
from pathlib import Path

import imsc_opt

CASE_FILE = """\
base = "ch6"
name = "my-lattice"
description = "Ch. VI lattice, six forces in an asymmetric layout, rho = 2"

[actuators]
set = "-2,-1,1;-1,-1,1;2,-1,1;-2,1,1;1,1,1;2,1,1"
bounds = [150.0]

[lqr]
rho = 2.0

[checks]
run = ["structure", "modal", "actuators", "lqr"]
"""


def main(out_dir: Path) -> int:
    path = out_dir / "my_case.toml"
    path.write_text(CASE_FILE)
    case = imsc_opt.load_case(str(path))
    print(f"case {case.name}: {case.n_actuators} actuators, rho = {case.lqr_rho}, "
          f"bounds {case.bounds()[0]:g} lbf")
    result = imsc_opt.run_campaign(case)
    for c in result.checks:
        print(f"  {c.status:4}  {c.name:40} error {c.error:.3e}  tolerance {c.tolerance:.1e}")
    counts = result.counts()
    print(f"{counts['pass']} passed, {counts['fail']} failed, {counts['n/a']} n/a")
    return 0 if result.passed else 1


if __name__ == "__main__":
    if len(sys.argv) > 1:
        sys.exit(main(Path(sys.argv[1])))
    with tempfile.TemporaryDirectory() as tmp:
        sys.exit(main(Path(tmp)))
