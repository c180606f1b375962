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
    g = optimality_gap("ch6", steps=300, with_lqr=False, residual_modes=False,
                       anatomy=False)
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


def test_plot_elastic_plan():
    from imsc_opt.minfuel import elastic_plan

    proc = subprocess.run([sys.executable, str(ROOT / "examples" / "plot_elastic_plan.py")],
                          capture_output=True, text=True, cwd=ROOT, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    m = re.search(r"(\d+) strokes, fuel ([0-9.]+) \(infimum r0 w = ([0-9.]+)\), at rest at "
                  r"([0-9.]+) s, terminal error ([0-9.e+-]+)", proc.stdout)
    assert m, proc.stdout
    plan = elastic_plan((0.1, 0.3), 2.0, 1.0, 5.0)
    assert int(m.group(1)) == plan.strokes
    assert float(m.group(2)) == pytest.approx(plan.fuel, rel=1e-5)
    # the printed infimum is r0 w (5.97), below the plan's fuel; the plan ends at rest
    assert float(m.group(3)) == pytest.approx(2 * (0.1 ** 2 + 0.15 ** 2) ** 0.5, rel=1e-5)
    assert float(m.group(3)) <= float(m.group(2))
    assert float(m.group(4)) <= 5.0 and float(m.group(5)) < 1e-9
