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
    assert set(d) >= {"passed", "counts", "checks"}
    # the default case passes every check, none n/a (tests/test_campaign.py says which)
    assert code == 0 and d["passed"] is True
    assert d["counts"] == {"pass": len(d["checks"]), "fail": 0, "n/a": 0}
    for c in d["checks"]:
        assert set(c) >= {"name", "status", "passed", "error", "tolerance"}
        assert c["status"] == "pass" and c["passed"] is True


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


def _case(tmp_path, text, name="c.toml"):
    p = tmp_path / name
    p.write_text('base = "ch6"\nname = "c"\n' + text)
    return str(p)


def test_lqr_flags_override_the_case_only_when_given(tmp_path, capsys):
    """``lqr CASE`` uses the case's [lqr] values; --rho / --structural-damping replace
    them when given, and then equal a case file holding the same values."""
    base = _case(tmp_path, "")
    edited = _case(tmp_path, "[lqr]\nrho = 8.0\nstructural_damping = 0.02\n", "e.toml")
    _, plain = run_json(capsys, ["lqr", base, "--json"])
    _, flags = run_json(capsys, ["lqr", base, "--rho", "8", "--structural-damping", "0.02",
                                 "--json"])
    _, from_file = run_json(capsys, ["lqr", edited, "--json"])
    assert plain["rho"] == 4.0 and plain["structural_damping"] == 0.05
    assert flags["rho"] == from_file["rho"] == 8.0
    assert flags["structural_damping"] == from_file["structural_damping"] == 0.02
    assert flags["fuel"] == from_file["fuel"] != plain["fuel"]
    assert flags["modes"] == from_file["modes"] != plain["modes"]


def test_modes_and_actuators_flags_override_the_case_only_when_given(tmp_path, capsys):
    case = _case(tmp_path, "[modes]\ncomputed = 8\n")
    _, d = run_json(capsys, ["modes", case, "--json"])
    assert d["n_modes"] == 8
    _, d = run_json(capsys, ["modes", case, "--n-modes", "10", "--json"])
    assert d["n_modes"] == 10
    swapped = "-2,1,1;0,1,1;2,1,1;-2,-1,1;0,-1,1;2,-1,1"
    case2 = _case(tmp_path, f'[actuators]\nset = "{swapped}"\n', "a.toml")
    _, d = run_json(capsys, ["actuators", case2, "--json"])
    assert [tuple(a) for a in d["actuators"]] == [(-2, 1, 1), (0, 1, 1), (2, 1, 1),
                                                  (-2, -1, 1), (0, -1, 1), (2, -1, 1)]
    _, d = run_json(capsys, ["actuators", case2, "--actuators=-2,-1,1;0,-1,1;2,-1,1;-2,1,1;"
                             "0,1,1;2,1,1", "--json"])
    assert [tuple(a) for a in d["actuators"]][0] == (-2, -1, 1)


@pytest.mark.parametrize("argv,needle", [
    (["lqr", "ch6", "--rho", "1,2"], "--rho"),
    (["lqr", "ch6", "--rho", "-1"], "--rho"),
    (["lqr", "ch6", "--structural-damping", "1.5"], "--structural-damping"),
    (["lqr", "ch6", "--R", "1"], "--R"),
])
def test_lqr_case_flag_errors(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err
