"""``imsc-opt robust``: the benchmark and a single mode of a case, JSON, exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from imsc_opt.cli import main


def _json(capsys, argv):
    code = main(argv)
    cap = capsys.readouterr()
    return code, json.loads(cap.out) if code == 0 else None, cap.err


@pytest.fixture(scope="module")
def two_mass_json():
    """One quick benchmark run (60 steps), shared by the tests below."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["robust", "two_mass", "--delta", "0.05", "--steps", "60",
                     "--shaper", "zvd", "--json"])
    assert code == 0
    return json.loads(buf.getvalue())


def test_two_mass_json_holds_both_certificates(two_mass_json):
    d = two_mass_json
    assert d["schema"] == "imsc_opt/robust/1" and "fuel" in d["units"]
    fi = d["certificates"]["fuel_interval"]
    proof = d["certificates"]["robustness_proof"]
    assert fi["valid"] and fi["lower"] <= fi["upper"]
    assert proof["proven"] and proof["max_bound"] <= d["problem"]["epsilon"]
    # the plan's fuel is its levels' (recomputed here), within |u| <= 1
    u = np.array(d["robust_plan"]["levels"])
    T, N = d["problem"]["T"], d["problem"]["N"]
    assert u.size == N == 60 and np.all(np.abs(u) <= 1)
    assert np.sum(np.abs(u)) * T / N == pytest.approx(fi["upper"], rel=1e-12)
    # the verified band contains the design interval
    vb = d["verified_band"]["band"]
    assert d["verified_band"]["proven"] and vb["lo"] <= 0.95 + 1e-9 and vb["hi"] >= 1.05 - 1e-9
    # the printed plan holds its interval on an independent expm scan
    from imsc_opt.robust import RobustProblem
    from imsc_opt.robust.checks import check_scan

    assert check_scan(RobustProblem(**d["problem"]), u, d["robust_plan"]["samples"],
                      points=2001).status == "pass"
    # robust costs more than nominal, and the bracket says so
    lo, hi = d["above_nominal"]
    assert 0 < lo <= hi


def test_two_mass_baselines(two_mass_json):
    names = [b["name"] for b in two_mass_json["baselines"]]
    assert names == ["nominal", "ZVD shaped", "robust time-optimal (order 1)",
                     "robust time-optimal (order 2)"]
    rto = {b["name"]: b for b in two_mass_json["baselines"]}
    assert rto["robust time-optimal (order 1)"]["duration"] == pytest.approx(5.8660, abs=1e-4)
    assert rto["robust time-optimal (order 2)"]["duration"] == pytest.approx(7.6019, abs=1e-4)
    # the nominal plan is certified on omega0 alone: its band is much narrower
    nom = rto["nominal"]["band"]["band"]
    assert nom["hi"] - nom["lo"] < 0.1


def test_two_mass_human_output(capsys):
    code = main(["robust", "--delta", "0.02", "--steps", "40", "--quiet"])
    out = capsys.readouterr()
    assert code == 0 and out.err == ""
    lines = out.out.splitlines()
    assert lines[0].startswith("robust over omega in [0.98, 1.02] omega0: fuel in [")
    assert "(certified)" in lines[0] and "% above the nominal minimum fuel" in lines[0]
    assert lines[1].startswith("bound: |u| <= 1")
    assert any(ln.startswith("robust time-optimal (order 2)") for ln in lines)


def test_progress_goes_to_stderr(capsys):
    assert main(["robust", "--delta", "0.02", "--steps", "40"]) == 0
    err = capsys.readouterr().err
    assert "robust plan: exchange" in err and "iteration 1" in err


def test_mode_of_ch6(capsys):
    code, d, _ = _json(capsys, ["robust", "ch6", "--mode", "1", "--delta", "0.05",
                                "--steps", "60", "--json"])
    assert code == 0
    from imsc_opt.control_setup import control_setup
    from imsc_opt.minfuel.bounds import modal_bounds

    s = control_setup("ch6")
    p = d["problem"]
    assert p["omega0"] == pytest.approx(s.omega_controlled[0], rel=1e-12)
    assert p["v0"] == pytest.approx(s.initial.velocity[0], rel=1e-12)
    Nhat = modal_bounds(s.C, list(s.case.bounds(s.c)), omega=s.omega_controlled).Nhat[0]
    assert p["bound"] == pytest.approx(Nhat, rel=1e-12) and "(5.23)" in d["bound"]
    assert p["norm"] == "energy" and p["T"] == s.case.minfuel_horizon
    assert d["certificates"]["robustness_proof"]["proven"]
    assert [b["kind"] for b in d["baselines"]] == ["nominal"]      # no derivative designs


def test_lattice_without_mode_runs_the_coupled_problem(capsys, tmp_path):
    from imsc_opt.report.figures import written_by_us
    from imsc_opt.robust.coupled_checks import check_coupled_fuel, check_coupled_scan

    code, d, err = _json(capsys, ["robust", "ch6", "--delta", "0.05", "--steps", "30",
                                  "--json", "--plot", str(tmp_path)])
    assert code == 0, err
    assert d["kind"] == "coupled" and d["robust"] and d["status"] == "robust"
    fi = d["certificates"]["fuel_interval"]
    assert fi["valid"] and 0 < fi["lower"] <= fi["upper"] == d["fuel"]
    assert len(d["forces"]) == 6 and len(d["forces"][0]) == 30
    assert d["energy_bound"] <= d["problem"]["epsilon"] == 0.01
    assert all(q["proven"] for q in d["certificates"]["robustness_proofs"])
    for f in d["figures"]:
        assert written_by_us(f)
    # the printed plan, rebuilt from the JSON, passes the independent checks
    import dataclasses

    from imsc_opt.robust.coupled import coupled_problem, robust_coupled_optimum
    plan = robust_coupled_optimum(coupled_problem("ch6", delta=0.05, steps=30))
    assert np.allclose(plan.forces, np.array(d["forces"]), rtol=0, atol=1e-12)
    plan = dataclasses.replace(plan, forces=np.array(d["forces"]))
    assert [c.status for c in [check_coupled_scan(plan, points=100)]
            + check_coupled_fuel(plan)] == ["pass"] * 3


def test_coupled_refuses_single_mode_options(capsys):
    assert main(["robust", "ch6", "--delta", "0.05", "--shaper", "zv"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--shaper" in err[0]
    assert main(["robust", "ch6", "--delta", "0", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "delta" in err[0]


@pytest.mark.parametrize("argv, word", [
    (["--delta", "1"], "delta"),
    (["--delta", "1.5"], "delta"),
    (["--delta", "-0.1"], "delta"),
    (["--delta", "0.05", "--epsilon", "0"], "epsilon"),
    (["--delta", "0.05", "--epsilon", "-0.01"], "epsilon"),
    (["--delta", "0.05", "--steps", "1"], "steps"),
    (["--delta", "0.05", "--gamma", "0.05"], "gamma"),
    (["ch6", "--mode", "7", "--delta", "0.05"], "mode"),
    (["ch6", "--mode", "2", "--delta", "0.05"], "mode"),
])
def test_bad_input_one_line_exit_2(capsys, argv, word):
    assert main(["robust", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]


def test_infeasible_exits_3_with_reason(capsys):
    assert main(["robust", "--delta", "0.05", "--horizon", "2", "--steps", "40",
                 "--quiet"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "infeasible (proven" in err[0]


def test_plot_writes_the_figures(capsys, tmp_path):
    from imsc_opt.report.figures import written_by_us

    out = tmp_path / "figs"
    assert main(["robust", "--delta", "0.05", "--steps", "40", "--shaper", "zv", "--front",
                 "--plot", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    names = ("robust_insensitivity.png", "robust_front.png", "robust_force.png")
    for n in names:
        assert written_by_us(out / n) and n in text
    # without --front there is no front figure
    out2 = tmp_path / "figs2"
    assert main(["robust", "--delta", "0.05", "--steps", "40", "--plot", str(out2),
                 "--quiet"]) == 0
    assert not (out2 / "robust_front.png").exists() and (out2 / "robust_force.png").exists()


def test_plot_never_overwrites_a_users_file(capsys, tmp_path):
    (tmp_path / "robust_force.png").write_text("mine")
    assert main(["robust", "--delta", "0.05", "--steps", "40", "--plot", str(tmp_path)]) == 2
    cap = capsys.readouterr()
    assert "--plot" in cap.err and cap.err.count("\n") == 1
    assert "exchange" not in cap.err                 # refused before any work
    assert (tmp_path / "robust_force.png").read_text() == "mine"


def test_plan_steps_levels():
    from imsc_opt.report.robust_figures import plan_steps
    from imsc_opt.robust import grid_plan

    t, u = plan_steps(grid_plan([0.0, 1.0, 1.0, -0.5], 4.0))
    assert list(t) == [0.0, 1.0, 3.0, 4.0] and list(u) == [0.0, 1.0, -0.5, 0.0]


def test_the_robust_benchmark_is_the_packaged_two_mass_case():
    """``imsc-opt robust two_mass`` builds the benchmark from its definition
    (:func:`imsc_opt.robust.two_mass`); it is the packaged ``two_mass`` case: the same
    elastic frequency (sqrt(2 k), k = 1), a rigid mode, the same bound and a move of the
    benchmark's size."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.robust import two_mass

    s = control_setup("two_mass", imsc=False)
    p = two_mass(1.0)
    f = sorted(float(w) for w in s.modal.frequencies)
    assert f[0] == pytest.approx(0.0, abs=1e-9) and f[1] == pytest.approx(p.omega0, rel=1e-12)
    assert tuple(s.case.bounds(1)) == (p.bound,)
    dofs, values = s.case.target
    assert max(abs(float(v)) for v in values) == pytest.approx(p.move)


def test_coupled_infeasible_exits_3_with_the_proof(capsys):
    assert main(["robust", "ch6", "--delta", "0.05", "--horizon", "0.002", "--steps", "4",
                 "--quiet"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "infeasible (proven" in err[0], err
    assert err[0].startswith("imsc-opt robust: no plan (proven infeasible): "), err


def test_a_proven_infeasible_mode_is_named_so_not_a_solver_failure(capsys):
    assert main(["robust", "two_mass", "--delta", "0.3", "--epsilon", "0.001", "--horizon",
                 "2", "--steps", "40", "--quiet"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(
        "imsc-opt robust: no plan (proven infeasible): robust problem infeasible (proven "
        "by a Farkas multiplier"), err
def test_the_command_builds_the_benchmark_from_the_packaged_case():
    """``imsc-opt robust two_mass`` takes its problem from the loaded case (modes,
    actuator, bound, move): the library's :func:`~imsc_opt.robust.two_mass` to rounding,
    with the benchmark's horizon by default."""
    import dataclasses

    from imsc_opt.robust import two_mass
    from imsc_opt.robust.study import study_problem

    p, note = study_problem("two_mass", delta=0.05, steps=100)
    q = two_mass(1.0, delta=0.05, T=10.0, N=100)
    for f, v in dataclasses.asdict(q).items():
        got = getattr(p, f)
        assert got == (pytest.approx(v, rel=1e-12, abs=1e-15) if isinstance(v, float)
                       else v), f
    assert "|u| <= 1" in note


def _own_two_mass(tmp_path, k=2.0, bound=2.0, move=0.5, dof=2):
    """A user's two-mass case file: spring ``k``, the force on mass ``dof``."""
    K = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    np.savez(tmp_path / "mine.npz", M=np.eye(2), K=K, dof_node=np.array([0, 1]),
             dof_type=np.array([1, 1]), name=np.array("mine"))
    text = (Path(__file__).resolve().parents[1] / "imsc_opt" / "data" / "cases"
            / "two_mass.toml").read_text()
    text = (text.replace('name = "two_mass"', 'name = "mine"')
            .replace('path = "two_mass.npz"', 'path = "mine.npz"')
            .replace("dofs = [[1, 1]]\nbounds = [1.0]", f"dofs = [[{dof}, 1]]\n"
                     f"bounds = [{bound}]")
            .replace("displacement = [1.0, 1.0]", f"displacement = [{move}, {move}]"))
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return str(path)


def test_a_users_two_mass_case_file_runs_through_the_command(tmp_path, capsys):
    """A stiffer spring, a larger bound, a shorter move and the force on the other mass:
    the command's certified robust fuel is the library's for the same benchmark
    parameters (a wrong scaling of the deflection, the move or the gain would change
    it), and the derivative baselines are omitted (not the benchmark's units)."""
    from imsc_opt.robust import robust_min_fuel, two_mass

    case = _own_two_mass(tmp_path)
    code, d, err = _json(capsys, ["robust", case, "--delta", "0.05", "--steps", "60",
                                  "--json"])
    assert code == 0, err
    ref = robust_min_fuel(two_mass(2.0, delta=0.05, T=10.0, N=60, bound=2.0, move=0.5))
    fi = d["certificates"]["fuel_interval"]
    assert fi["upper"] == pytest.approx(ref.fuel_interval.upper, rel=1e-7)
    assert fi["lower"] == pytest.approx(ref.fuel_interval.lower, rel=1e-7)
    assert d["problem"]["omega0"] == pytest.approx(2.0, rel=1e-12)
    assert [b["kind"] for b in d["baselines"]] == ["nominal"]


def test_a_move_case_takes_no_mode(capsys, tmp_path):
    code, _, err = _json(capsys, ["robust", _own_two_mass(tmp_path), "--delta", "0.05",
                                  "--mode", "1"])
    assert code == 2 and "mode" in err and len(err.strip().splitlines()) == 1
