"""The scripts in ``examples/`` run and print what they promise (quick settings)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_example(name: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # this checkout's package
    return subprocess.run([sys.executable, str(ROOT / "examples" / name), *args],
                          capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)


def test_verify_user_case(tmp_path):
    proc = run_example("verify_user_case.py", str(tmp_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    assert "case my-lattice: 6 actuators, rho = 2.0, bounds 150 lbf" in out
    assert (tmp_path / "my_case.toml").exists()
    m = re.search(r"(\d+) passed, 0 failed, (\d+) n/a", out)
    assert m and int(m.group(1)) >= 10
    # only the groups the case file asks for ran
    groups = {line.split()[1].split(".")[0] for line in out.splitlines()
              if line.startswith("  ") and len(line.split()) > 1}
    assert groups <= {"structure", "modal", "actuators", "lqr"}
    assert "actuators.case_set_regular" in out


def test_gap_report():
    from imsc_opt.gap import optimality_gap

    proc = run_example("gap_report.py", "ch6", "300")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    assert "certified" in out.splitlines()[-1] and "NOT" not in out
    ratio = float(re.search(r"ratio J_imsc / J_global = ([0-9.]+)", out).group(1))
    g = optimality_gap("ch6", steps=300, with_lqr=False, residual_modes=False)
    assert ratio == pytest.approx(g.ratio, abs=1e-4)
    assert ratio > 1.0  # IMSC's mode-by-mode design cannot beat the global optimum


def test_compare_solvers():
    proc = run_example("compare_solvers.py")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = [line.split() for line in proc.stdout.splitlines()
            if line.split() and line.split()[0] in ("highs", "clarabel", "dual")]
    optimal = [r for r in rows if r[2] == "optimal"]
    assert {r[1] for r in optimal} >= {"100", "200"}
    for r in optimal:
        # the fixed-step LPs lie above the certified optimum, the dual path is certified
        err = float(r[5])
        assert (abs(err) < 1e-9) if r[0] == "dual" else (0 < err < 1e-2)
