"""``imsc-opt minfuel``: JSON keys, negative numbers after --x0, errors, case mode."""

from __future__ import annotations

import json

import pytest

from imsc_opt.cli import main


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_single_mode_json_keys(capsys):
    out = run_json(capsys, ["minfuel", "--omega", "3", "--x0", "-0.5", "0.2", "--bound", "1",
                            "--horizon", "4", "--json"])
    for key in ("fuel", "final_time", "arcs", "switch_times", "terminal_error", "exists",
                "message", "minimum_time", "infimum_fuel"):
        assert key in out
    assert out["exists"] is True and out["x0"] == [-0.5, 0.2]
    assert out["terminal_error"] < 1e-12
    assert set(out["arcs"][0]) == {"start", "end", "level"}
    assert out["final_time"] <= 4.0


def test_rigid_free_time_and_no_minimum(capsys):
    out = run_json(capsys, ["minfuel", "--omega", "0", "--x0", "-1", "1", "--bound", "1",
                            "--json"])
    assert out["exists"] and out["fuel"] == pytest.approx(1.0)
    out = run_json(capsys, ["minfuel", "--omega", "0", "--x0", "1", "1", "--bound", "1",
                            "--json"])
    assert out["exists"] is False and "App. B.1" in out["message"]
    assert out["fuel"] is None and out["arcs"] == []
    out = run_json(capsys, ["minfuel", "--omega", "2", "--x0", "0", "1", "--bound", "1",
                            "--json"])
    assert out["exists"] is False and out["infimum_fuel"] == pytest.approx(1.0)


def test_strokes_and_text_output(capsys):
    out = run_json(capsys, ["minfuel", "--omega", "3", "--x0", "0", "0.2", "--bound", "1",
                            "--strokes", "3", "--json"])
    assert out["strokes"] == 3
    assert main(["minfuel", "--omega", "0", "--x0", "1", "0", "--bound", "1",
                 "--horizon", "5"]) == 0
    text = capsys.readouterr().out
    # x0 = (1, 0), Nhat = 1, T = 5: two burns of tau with tau (T - tau) = 1 (App. B.1),
    # fuel 2 tau = 5 - sqrt(21)
    assert "{-N, 0, +N}" in text and f"fuel {5 - 21 ** 0.5:.6g}" in text


def test_errors_are_one_line(capsys):
    assert main(["minfuel", "--omega", "3", "--x0", "0", "0.2", "--bound", "1",
                 "--horizon", "0.01"]) == 2
    err = capsys.readouterr().err
    assert "minimum time 0.4438" in err and err.count("\n") == 1
    assert main(["minfuel", "--omega", "3", "--x0", "0", "0.2", "--bound", "0"]) == 2
    assert "bound" in capsys.readouterr().err
    assert main(["minfuel", "--omega", "3", "--x0", "nan", "0.2", "--bound", "1"]) == 2
    assert "x0" in capsys.readouterr().err
    assert main(["minfuel", "--omega", "3", "--bound", "1"]) == 2
    assert "--x0" in capsys.readouterr().err


def test_case_json(capsys):
    out = run_json(capsys, ["minfuel", "ch6", "--bound", "180", "--json"])
    assert out["horizon"] == pytest.approx(5.0)
    assert len(out["modes"]) == 6 and out["max_terminal_error"] < 1e-10
    for key in ("fuel", "modal_fuel", "actuators", "bounds", "all_within_bounds"):
        assert key in out
    assert len(out["actuators"]["peak_ratio"]) == 6
    assert out["sum_bound_holds"] is True
    out = run_json(capsys, ["minfuel", "--horizon", "min", "--json"])
    assert out["horizon"] == pytest.approx(max(out["minimum_time"]))


def test_table_and_compare(capsys):
    out = run_json(capsys, ["minfuel", "--table-6-2", "--json"])
    assert len(out["rows"]) == 12 and out["findings"]
    assert main(["minfuel", "--compare-lqr"]) == 0
    assert "LQR" in capsys.readouterr().out


def test_fuel_margin(capsys):
    out = run_json(capsys, ["minfuel", "--omega", "3", "--x0", "0.5", "0.2", "--bound", "1",
                            "--fuel-margin", "0.01", "--json"])
    assert out["exists"] and out["fuel"] <= 1.01 * out["infimum_fuel"]
    assert main(["minfuel", "--omega", "0", "--x0", "1", "0", "--bound", "1",
                 "--fuel-margin", "0.01"]) == 2
