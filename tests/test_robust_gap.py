"""The robust decomposition gap (imsc_opt.robust.gap) and its independent checks."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.gap import gap_interval, robust_gap
from imsc_opt.robust.gap_checks import check_gap_duality, check_gap_feasible, check_gap_interval

STEPS = 20


@pytest.fixture(scope="module")
def setup():
    from imsc_opt.control_setup import control_setup

    return control_setup("ch6")


@pytest.fixture(scope="module")
def coupled(setup):
    from imsc_opt.robust.coupled import coupled_problem, robust_coupled_optimum

    return robust_coupled_optimum(coupled_problem("ch6", delta=0.05, steps=STEPS, setup=setup))


@pytest.fixture(scope="module")
def gap(setup, coupled):
    return robust_gap(setup, delta=0.05, steps=STEPS, coupled=coupled)


def test_the_gap_is_a_certified_interval_at_least_one(gap):
    assert 1.0 <= gap.ratio_lower <= gap.ratio_upper
    assert gap.ratio_lower * gap.global_upper <= gap.imsc_fuel <= gap.ratio_upper * gap.global_lower
    assert gap.global_energy_bound <= gap.epsilon and gap.imsc_residual_bound <= gap.epsilon
    assert gap.nominal_ratio is not None and gap.nominal_ratio > 1
    d = gap.to_dict()
    assert "imsc_forces" not in d and d["ratio"] == pytest.approx(gap.ratio)


def test_the_checks_pass_on_the_real_gap(gap):
    for c in (check_gap_feasible(gap), check_gap_duality(gap), check_gap_interval(gap)):
        assert c.status == "pass", c.detail


def test_a_lower_bound_above_the_imsc_fuel_is_caught(gap):
    bad = replace(gap, global_lower=gap.imsc_fuel * 1.001)
    assert check_gap_duality(bad).status == "fail"


def test_weakened_imsc_forces_leak_on_the_coupled_system(gap):
    bad = replace(gap, imsc_forces=0.9 * gap.imsc_forces)
    assert check_gap_feasible(bad).status == "fail"


def test_a_force_above_its_bound_fails_feasibility(gap):
    F = gap.imsc_forces.copy()
    F[0, 0] = 1.5 * gap.problem.bounds[0]
    assert check_gap_feasible(replace(gap, imsc_forces=F)).status == "fail"


def test_a_tampered_ratio_or_fuel_is_caught(gap):
    assert check_gap_interval(replace(gap, ratio_lower=gap.ratio_lower * 1.01)).status == "fail"
    assert check_gap_interval(replace(gap, imsc_fuel=gap.imsc_fuel * 0.99)).status == "fail"


def test_contradicting_certificates_raise_instead_of_a_ratio(setup, coupled):
    fake = replace(coupled, fuel_interval=replace(coupled.fuel_interval,
                                                  lower=10 * coupled.fuel_interval.upper,
                                                  upper=11 * coupled.fuel_interval.upper))
    with pytest.raises(CertificationError, match="below the certified lower bound"):
        robust_gap(setup, delta=0.05, steps=STEPS, coupled=fake)


def test_a_coupled_plan_of_another_problem_is_refused(setup, coupled):
    with pytest.raises(InputError, match="coupled"):
        robust_gap(setup, delta=0.10, steps=STEPS, coupled=coupled)
    with pytest.raises(InputError, match="coupled"):
        robust_gap(setup, delta=0.05, steps=STEPS + 1, coupled=coupled)


@pytest.mark.parametrize("args", [(0.0, 1.0, 2.0), (1.0, 0.0, 2.0), (1.0, 3.0, 2.0),
                                  (float("nan"), 1.0, 2.0), (1.0, 1.0, float("inf"))])
def test_gap_interval_refuses_bad_fuels(args):
    with pytest.raises(InputError):
        gap_interval(*args)


def test_gap_interval_rounds_outwards():
    lo, hi = gap_interval(3.0, 1.0, 1.0)
    assert lo < 3.0 < hi and np.nextafter(lo, 4.0) == 3.0


def test_the_command_prints_the_certified_gap_and_refuses_what_does_not_apply(capsys):
    from imsc_opt.cli import main

    assert main(["robust", "ch6", "--gap", "--delta", "0.05", "--steps", str(STEPS),
                 "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("robust gap of ch6 over +-5 %") and "certified" in out[0]
    for argv in (["robust", "two_mass", "--gap", "--delta", "0.05"],
                 ["robust", "ch6", "--gap", "--delta", "0.05", "--mode", "1"],
                 ["robust", "ch6", "--gap", "--delta", "0.05", "--plot", "/tmp/x"],
                 ["robust", "ch6", "--gap", "--delta", "1.5"]):
        assert main(argv) == 2, argv
    assert main(["robust", "ch6", "--gap", "--delta", "0.05", "--gamma", "0.05"]) == 3
