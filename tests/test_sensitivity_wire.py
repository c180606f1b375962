"""``imsc-opt sensitivity`` with the coupled, perturbed-structure and Monte Carlo
results (small draw counts: the 1,000-draw run is a benchmark)."""

from __future__ import annotations

import json

import pytest

from imsc_opt.cli import main
from imsc_opt.reference import two_mass_benchmark


def _json(capsys, argv):
    code = main(argv)
    return code, json.loads(capsys.readouterr().out)


def test_two_mass_says_imsc_does_not_apply_and_gives_the_coupled_results(capsys):
    ref = two_mass_benchmark()
    assert main(["sensitivity", "two_mass"]) == 0
    cap = capsys.readouterr()
    lines = cap.out.splitlines()
    assert lines[0].startswith("IMSC does not apply to case 'two_mass'")
    assert sum("IMSC does not apply" in ln for ln in lines) == 1
    assert "in the proven bracket" in cap.out and "dt/dk (IFT)" in cap.out
    assert "tolerated below" in cap.out
    assert "coupled time-optimal plan" in cap.err          # progress on stderr
    code, d = _json(capsys, ["sensitivity", "two_mass", "--json"])
    assert code == 0 and d["modes"] == [] and "IMSC does not apply" in d["imsc"]
    t = d["coupled_time_optimal"]
    assert t["valid"] and t["T_lo"] <= t["plan"]["t_f"] <= t["T_up"]
    assert t["plan"]["t_f"] == pytest.approx(ref["t_f"], abs=10 ** -ref["digits"])
    got = [*t["d_switches"], t["d_t_f"]]
    assert got == pytest.approx(ref["d_dk"], abs=10 ** -ref["digits"])
    assert t["residual_slope"] == pytest.approx(ref["residual_per_dk"],
                                                abs=10 ** -ref["residual_digits"])
    r = d["coupled_residual"]
    assert "arcs" not in r and {x["plan"] for x in r["rows"]} == {"global"}
    assert set(d["extra_units"]) == {"coupled_time_optimal", "coupled_residual"}


def test_quiet_silences_the_progress(capsys):
    assert main(["sensitivity", "two_mass", "--quiet"]) == 0
    cap = capsys.readouterr()
    # --quiet silences the progress only (the one meaning it has on every command)
    assert cap.err == "" and cap.out.startswith("IMSC does not apply to case 'two_mass'")


def test_structure_parameter_checked_runs_monte_carlo_and_figures(capsys, tmp_path):
    code, d = _json(capsys, ["sensitivity", "ch6", "--parameter", "stiffness",
                             "--draws", "2", "--json", "--plot", str(tmp_path)])
    assert code == 0
    runs = d["structure_perturbation"]
    assert [r["perturbation"]["stiffness"] for r in runs] == [-0.05, 0.05]
    assert all(c["passed"] for checks in d["checks"] for c in checks)
    mc = d["monte_carlo"]
    assert mc["draws"] == 2 and mc["failed"] == 0 and mc["summary"]["ok"] == 2
    assert {x["plan"] for x in d["coupled_residual"]["rows"]} == {"global", "imsc"}
    names = {p.rsplit("/", 1)[-1] for p in d["figures"]}
    assert {"monte_carlo_ch6.png", "sensitivity_coupled_residual.png"} <= names
    assert all((tmp_path / n).stat().st_size > 0 for n in names)


def test_beam_gets_the_per_mode_frequency_perturbation(capsys):
    code, d = _json(capsys, ["sensitivity", "beam", "--json"])
    assert code == 0
    fp = d["frequency_perturbation"]
    assert [r["kind"] for r in fp] == ["frequency", "frequency"]
    assert fp[0]["perturbation"]["frequency"][0] == pytest.approx(-0.02)
    assert "coupled_residual" in d


@pytest.mark.parametrize("argv, name", [
    (["beam", "--parameter", "mass"], "--parameter"),
    (["two_mass", "--parameter", "omega"], "--parameter"),
    (["ch6", "--parameter", "mass", "--draws", "0"], "--draws"),
    (["ch6", "--parameter", "tension", "--spread", "1"], "--spread"),
])
def test_bad_input_is_one_line_exit_2(capsys, argv, name):
    assert main(["sensitivity", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0]
