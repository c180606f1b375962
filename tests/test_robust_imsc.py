"""Robust IMSC (imsc_opt.robust.imsc), its independent checks and the forces on the
perturbed lattices (imsc_opt.robust.structure), with planted faults."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from imsc_opt.errors import InputError
from imsc_opt.robust import imsc_checks as ic
from imsc_opt.robust.imsc import robust_imsc
from imsc_opt.robust.study import NotAvailable


@pytest.fixture(scope="module")
def ch6():
    from imsc_opt.control_setup import control_setup

    return control_setup("ch6")


@pytest.fixture(scope="module")
def result(ch6):
    return robust_imsc(ch6, delta=0.05, epsilon=0.01, steps=60)


def test_each_mode_robust_on_its_own_and_the_forces_synthesised(result, ch6):
    assert result.robust and result.residual_bound <= result.epsilon
    assert [m.status for m in result.modes] == ["robust", "at rest", "robust", "robust",
                                                "at rest", "robust"]
    for m in result.modes:
        if m.status == "robust":
            assert m.robust.robust and m.robust.proof.proven
            assert m.robust.problem.bound == pytest.approx(m.bound)
            assert m.residual_bound <= result.epsilon
    N = np.array([np.zeros(60) if m.levels is None else m.levels for m in result.modes])
    np.testing.assert_allclose(ch6.C @ result.forces, N, atol=1e-12 * np.abs(N).max())
    assert result.fuel == pytest.approx(np.abs(result.forces).sum() * 5.0 / 60, rel=1e-14)
    assert result.within_bounds and result.sum_bound_holds
    # the nominal plans leak over the box: robustness is not free of meaning
    assert result.nominal_worst > 10 * result.epsilon
    d = result.to_dict()
    assert d["J_imsc_robust"] == result.fuel and len(d["modes"]) == 6


def test_the_total_is_the_energy_weighted_sum_of_the_modes(result):
    E = np.array([m.initial_energy for m in result.modes])
    b = np.array([m.residual_bound for m in result.modes])
    assert result.residual_bound == pytest.approx(b @ E / E.sum(), rel=1e-14)


def test_bad_input_and_gain_errors_refused(ch6):
    with pytest.raises(InputError, match="delta"):
        robust_imsc(ch6, delta=1.0)
    with pytest.raises(InputError, match="epsilon"):
        robust_imsc(ch6, delta=0.05, epsilon=0.0)
    with pytest.raises(InputError, match="gamma"):
        robust_imsc(ch6, delta=0.05, gamma=-0.1)
    with pytest.raises(NotAvailable, match="gain errors mix"):
        robust_imsc(ch6, delta=0.05, gamma=0.05)
    with pytest.raises(InputError, match="CASE: expected a case"):
        robust_imsc(3.0, delta=0.05)


def test_the_checks_pass(result):
    for c in (ic.check_scan(result), ic.check_modes(result), ic.check_fuel(result),
              ic.check_nominal_worst(result)):
        assert c.status == "pass", c.detail


def test_the_coupled_propagation_agrees_with_the_modal_closed_form(result):
    from imsc_opt.robust.modes import residual

    m = result.modes[0]
    w = np.array([[m.omega0 * 1.03] + [x.omega0 for x in result.modes[1:]]])
    _, per = ic.coupled_residuals(result, w)
    assert per[0, 0] == pytest.approx(residual(m.robust.problem, m.robust.plan,
                                               w[0, 0])[0], rel=1e-9)


def test_a_planted_leak_is_refused(result):
    # one mode's plan replaced by its nominal plan: the forces leak over the box
    F = result.forces.copy()
    leaky = np.array([m.nominal.levels if m.mode == 4 else
                      (np.zeros(60) if m.levels is None else m.levels)
                      for m in result.modes])
    bad = dataclasses.replace(result, forces=np.linalg.solve(result.C, leaky))
    assert ic.check_scan(bad).status == "fail"
    assert ic.check_modes(bad).status == "fail"
    # a wrong synthesis (C^-T instead of C^-1) gives the modes the wrong controls
    N = result.C @ F
    wrong = dataclasses.replace(result, forces=np.linalg.solve(result.C.T, N))
    assert ic.check_scan(wrong).status == "fail"
    # a mode's bound reported below what its plan leaves
    m = result.modes[0]
    low = dataclasses.replace(result, modes=(dataclasses.replace(
        m, residual_bound=0.5 * m.residual_bound),) + result.modes[1:])
    assert ic.check_modes(low).status == "fail"


def test_planted_faults_in_the_fuel_and_the_nominal_worst(result):
    assert ic.check_fuel(dataclasses.replace(result, fuel=result.fuel * (1 + 1e-9))
                         ).status == "fail"
    ratio = result.peak_ratio.copy()
    ratio[1] *= 0.5
    assert ic.check_fuel(dataclasses.replace(result, peak_ratio=ratio)).status == "fail"
    assert ic.check_nominal_worst(dataclasses.replace(
        result, nominal_worst=0.9 * result.nominal_worst)).status == "fail"
    m = result.modes[2]
    one = dataclasses.replace(result, modes=result.modes[:2] + (dataclasses.replace(
        m, nominal_worst=0.9 * m.nominal_worst),) + result.modes[3:])
    assert ic.check_nominal_worst(one).status == "fail"


def test_verify_group_on_ch6_and_not_applicable_without_actuators():
    from imsc_opt.cases import load_case
    from imsc_opt.verify import CHECK_MODULES, Context

    assert "imsc_opt.robust.imsc_checks" in CHECK_MODULES
    res = ic.robust_imsc_checks(Context(load_case("ch6")))
    assert [c.name for c in res] == ["robust.imsc_scan", "robust.imsc_mode_bounds",
                                     "robust.imsc_fuel", "robust.imsc_nominal_worst",
                                     "robust.imsc_structure"]
    assert [c.status for c in res] == ["pass"] * 5
    bare = dataclasses.replace(load_case("ch6"), actuators=(), actuator_dofs=())
    na = ic.robust_imsc_checks(Context(bare))
    assert {c.status for c in na} == {"n/a"} and "no actuator set" in na[0].detail


def test_forces_on_perturbed_structures(result):
    from imsc_opt.robust.structure import forces_on_structures, perturbation_set

    ps = perturbation_set(0.05, random=2, seed=0)
    assert len(ps) == 8 and ps[0] == {"stiffness": -0.05, "mass": 0.0, "tension": 0.0}
    assert all(abs(v) <= 0.05 for p in ps for v in p.values())
    cov = forces_on_structures("ch6", result.piecewise(), delta=0.05, perturbations=ps)
    # the unperturbed lattice: the same controlled residual as the coupled expm scan
    tot, _ = ic.coupled_residuals(result, [[m.omega0 for m in result.modes]])
    assert cov.nominal.controlled == pytest.approx(tot[0], rel=1e-9)
    assert cov.nominal.ratio == pytest.approx((1.0,) * 6, abs=1e-12)
    assert len(cov.runs) == 8 and cov.covered == sum(r.all_inside for r in cov.runs)
    # a stiffer beam raises every frequency, a heavier block lowers them
    assert all(x > 1 for x in cov.runs[1].ratio) and all(x < 1 for x in cov.runs[3].ratio)
    assert all(r.spillover > 0 and r.uncontrolled > 0 for r in cov.runs)
    assert cov.to_dict()["of"] == 8


def test_forces_on_structures_refuses_bad_forces(result):
    from imsc_opt.robust.structure import forces_on_structures
    from imsc_opt.sensitivity.structure_perturb import PiecewiseForces

    with pytest.raises(InputError, match="forces"):
        forces_on_structures("ch6", PiecewiseForces((0.0, 1.0), ((1.0,),)), delta=0.05)
    with pytest.raises(InputError, match="forces"):
        forces_on_structures("ch6", result.forces, delta=0.05)
    with pytest.raises(InputError, match="delta"):
        forces_on_structures("ch6", result.piecewise(), delta=1.5)


def test_the_physical_check_of_the_perturbed_lattice_and_a_planted_fault(result):
    from imsc_opt.robust.structure import forces_on_structures

    pert = ic.STRUCTURE_PERTURBATION
    run = forces_on_structures("ch6", result.piecewise(), delta=0.05,
                               perturbations=[pert]).runs[0]
    assert ic.check_structure(result, run).status == "pass"
    # a modal model that ignores the change of the mode shapes: the nominal lattice's
    # residual reported for the perturbed one
    nominal = forces_on_structures("ch6", result.piecewise(), delta=0.05,
                                   perturbations=[]).nominal
    assert ic.check_structure(result, nominal).status == "fail"
    bad = dataclasses.replace(run, spillover=run.spillover * (1 + 1e-6))
    assert ic.check_structure(result, bad).status == "fail"


def _cli(*argv):
    import contextlib
    import io

    from imsc_opt.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def test_cli_verdict_first_and_json(tmp_path):
    import json

    code, out, _ = _cli("robust", "ch6", "--imsc", "--delta", "0.05", "--steps", "60",
                        "--quiet")
    assert code == 0
    first = out.splitlines()[0]
    assert first.startswith("robust IMSC of ch6 over +-5 % in every controlled frequency: "
                            "robust")
    code, out, _ = _cli("robust", "ch6", "--imsc", "--delta", "0.05", "--steps", "60",
                        "--json", "--structures", "--plot", str(tmp_path / "f"))
    d = json.loads(out)
    assert code == 0 and d["robust"] and d["residual_bound"] <= 0.01
    assert len(d["structures"]) == 2 and d["structures"][0]["label"] == "robust IMSC"
    assert sorted(p.rsplit("/", 1)[1] for p in d["figures"]) == [
        "robust_imsc_forces.png", "robust_imsc_modes.png"]


@pytest.mark.parametrize("argv, code, text", [
    (("--gamma", "0.05"), 3, "gain errors mix"),
    (("--mode", "1"), 2, "--mode"),
    (("--delta", "1.0"), 2, "delta"),
    (("--epsilon", "0"), 2, "epsilon"),
])
def test_cli_refusals(argv, code, text):
    args = ["robust", "ch6", "--imsc", "--delta", "0.05", "--steps", "60", "--quiet"]
    got, _, err = _cli(*args, *argv)
    assert got == code and text in err and len(err.strip().splitlines()) == 1


def test_cli_structures_needs_imsc_and_two_mass_has_no_imsc():
    code, _, err = _cli("robust", "ch6", "--structures", "--delta", "0.05", "--quiet")
    assert code == 2 and "--structures" in err
    code, _, err = _cli("robust", "two_mass", "--imsc", "--delta", "0.05", "--quiet")
    assert code == 2 and "CASE" in err


def test_the_committed_report_is_a_fresh_run(result):
    """``reports/robust_imsc_ch6.md`` (its command registered, its headline numbers and
    per-mode rows those of a fresh run at the same settings)."""
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    sys.path.insert(0, str(root / "verification"))
    try:
        import regenerate_reports
        import robust_imsc_ch6
    finally:
        sys.path.pop(0)
    rep = regenerate_reports.REPORTS["robust_imsc_ch6"]
    assert rep.command == robust_imsc_ch6.COMMAND
    text = (root / rep.text).read_text(encoding="utf-8")
    fresh = robust_imsc("ch6", delta=0.05, epsilon=0.01, steps=200)
    assert f"| J_imsc_robust (sum_i int abs(F_i) dt) | {fresh.fuel:.6g} |" in text
    assert f"| proven total residual over the box | {fresh.residual_bound:.5g} |" in text
    assert f"closed-form design (exact rest at omega0, audited) | " \
           f"{fresh.closed_form_fuel:.6g} |" in text
    for row in robust_imsc_ch6._mode_table(fresh)[2:]:
        assert row in text
    assert f"| 60 | {result.fuel:.6g} | " in text          # the grid table's row
    assert "Failures: 0" in text
