"""The command line: JSON keys, exit codes, error messages."""

from __future__ import annotations

import json

import pytest

from imsc_opt.cli import main


def run_json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for cmd in ("verify", "modes", "lqr", "calibrate", "actuators"):
        assert cmd in out


def test_modes_json(capsys):
    code, d = run_json(capsys, ["modes", "--json"])
    assert code == 0
    assert d["n_dof"] == 45 and len(d["frequencies"]) == 12
    assert d["symmetry"][:6] == ["S", "A", "S", "S", "A", "S"]
    assert d["orthonormality_error"] < 1e-12


def test_lqr_omega_json(capsys):
    code, d = run_json(capsys, ["lqr", "--omega", "2.99578,3.25908", "--rho", "4",
                                "--structural-damping", "0.05", "--json"])
    assert code == 0
    m = d["modes"][0]
    for key in ("omega", "K11", "K12", "K22", "zeta", "omega_n", "omega_d", "phase"):
        assert key in m
    assert m["zeta"] == pytest.approx(0.379679, rel=1e-5)


def test_lqr_rigid_mode_explicit_weights(capsys):
    code, d = run_json(capsys, ["lqr", "--omega", "0", "--R", "2", "--Q11", "1", "--Q22", "1",
                                "--json"])
    assert code == 0 and d["modes"][0]["K12"] == pytest.approx(2**0.5)


def test_lqr_case_json(capsys, tmp_path):
    code, d = run_json(capsys, ["lqr", "ch6", "--json", "--plot", str(tmp_path)])
    assert code == 0
    assert len(d["modes"]) == 6 and d["fuel"] > 0
    assert len(d["figures"]) == 4 and all((tmp_path / f).exists() for f in
                                          [p.rsplit("/", 1)[-1] for p in d["figures"]])


@pytest.mark.parametrize("argv,needle", [
    (["lqr", "--omega", "2,3", "--rho", "0"], "rho"),
    (["lqr", "--omega", "-1", "--rho", "4"], "omega"),
    (["lqr", "--omega", "1,2", "--R", "1,2,3"], "R"),
    (["lqr", "--omega", "a,b", "--rho", "4"], "--omega"),
    (["modes", "nosuchcase"], "CASE"),
    (["modes", "missing.npz"], "CASE"),
])
def test_bad_input_is_one_line_exit_2(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_verify_json_and_exit_code(capsys):
    code, d = run_json(capsys, ["verify", "--json", "--quiet"])
    assert set(d) >= {"passed", "checks"}
    assert code == (0 if d["passed"] else 1)
    for c in d["checks"]:
        assert set(c) >= {"name", "passed", "error", "tolerance"}


def test_verify_exits_1_when_a_check_fails(capsys, monkeypatch):
    import imsc_opt.verify as v

    def bad(ctx):
        return v.check("demo.failing", 1.0, 0.5)

    def crash(ctx):
        raise RuntimeError("boom")

    monkeypatch.setattr(v, "all_checks", lambda: [bad, crash])
    code, d = run_json(capsys, ["verify", "--json", "--quiet"])
    assert code == 1 and d["passed"] is False
    names = {c["name"]: c for c in d["checks"]}
    assert names["demo.failing"]["passed"] is False
    crashed = [c for c in d["checks"] if "boom" in c["detail"]]
    assert crashed and crashed[0]["passed"] is False
