"""The independent checks of a robust plan (imsc_opt.robust.checks) and planted faults."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from imsc_opt.robust import (
    grid_plan,
    residual,
    robust_min_fuel,
    single_mode,
    two_mass,
    verified_band,
)
from imsc_opt.robust.checks import (
    check_band,
    check_fuel_certificate,
    check_scan,
    independent_residual,
    rigid_state,
    scan_frequencies,
)


@pytest.fixture(scope="module")
def mode_plan():
    return robust_min_fuel(single_mode(2.0, delta=0.05, T=5.0, N=60, q0=0.1, v0=0.5,
                                       bound=2.0))


@pytest.fixture(scope="module")
def mass_plan():
    return robust_min_fuel(two_mass(delta=0.1, N=60))


def test_propagation_agrees_with_the_closed_form_on_a_random_plan():
    # two independent computations of the same residual: expm steps and W(omega)
    rng = np.random.default_rng(3)
    p = single_mode(1.7, delta=0.2, T=4.0, N=40, q0=0.3, v0=-0.2, gain=1.3)
    u = rng.uniform(-1, 1, 40)
    w = np.linspace(p.omega_lo, p.omega_hi, 57)
    assert np.allclose(independent_residual(p, u, w), residual(p, grid_plan(u, p.T), w),
                       rtol=1e-11, atol=0)
    q = two_mass(delta=0.1, N=40)
    y, v = rigid_state(q, u)
    dt = q.T / 40
    t = np.arange(40) * dt
    assert v == pytest.approx(0.5 * dt * u.sum(), rel=1e-12)
    assert y == pytest.approx(0.5 * dt * np.sum(u * (q.T - t - dt / 2)), rel=1e-12)


def test_scan_avoids_the_design_frequencies():
    w = scan_frequencies(1.0, 2.0, 100, avoid=[1.0, 1.5])
    assert np.all((w > 1.0) & (w < 2.0)) and w.size == 100
    bad = scan_frequencies(1.0, 2.0, 100)[[3, 50]]
    assert scan_frequencies(1.0, 2.0, 100, avoid=bad).size == 98


@pytest.mark.parametrize("which", ["mode_plan", "mass_plan"])
def test_a_certified_plan_passes_every_check(request, which):
    rp = request.getfixturevalue(which)
    assert rp.robust
    p = rp.problem
    assert check_scan(p, rp.levels, rp.samples).status == "pass"
    vb = verified_band(p, rp.plan)
    assert check_band(p, rp.levels, vb.band, p.epsilon).status == "pass"
    assert [c.status for c in check_fuel_certificate(rp)] == ["pass", "pass"]


def test_a_sampled_minimax_plan_leaks_and_the_scan_fails():
    # planted fault: the multiple-model LP on three frequencies (no exchange) holds its
    # samples and leaks between them
    from imsc_opt.robust.exchange import _solve_lp

    p = two_mass(delta=0.2, N=80)
    S = [p.omega_lo, p.omega0, p.omega_hi]
    u = _solve_lp(p, S, 64, 0.99)[0]
    assert np.all(independent_residual(p, u, S) <= p.epsilon)        # holds its samples
    res = check_scan(p, u, S)
    assert res.status == "fail" and res.error > 1.01


def test_the_nominal_plan_called_robust_fails(mass_plan):
    nom = robust_min_fuel(mass_plan.problem.with_band(mass_plan.problem.omega0,
                                                      mass_plan.problem.omega0))
    assert check_scan(mass_plan.problem, nom.levels).status == "fail"


def test_a_rigid_miss_fails(mass_plan):
    u = mass_plan.levels.copy()
    k = int(np.argmin(np.abs(u)))
    u[k] += 1e-6                       # the residual barely moves, the rigid move does
    res = check_scan(mass_plan.problem, u, mass_plan.samples)
    assert res.status == "fail" and "rigid move error" in res.detail


def test_a_band_too_wide_or_too_narrow_fails(mode_plan):
    p = mode_plan.problem
    band = verified_band(p, mode_plan.plan).band
    wide = dataclasses.replace(band, hi=band.hi + 0.01)
    narrow = dataclasses.replace(band, lo=band.lo + 0.005)
    assert check_band(p, mode_plan.levels, wide, p.epsilon).status == "fail"
    assert check_band(p, mode_plan.levels, narrow, p.epsilon).status == "fail"


def test_planted_faults_in_the_fuel_certificate(mode_plan):
    fi = mode_plan.fuel_interval
    raised = dataclasses.replace(mode_plan, fuel_interval=dataclasses.replace(
        fi, lower=fi.lower + 1e-6 * fi.upper))
    up, lo = check_fuel_certificate(raised)
    assert up.status == "pass" and lo.status == "fail"
    cheap = dataclasses.replace(mode_plan, fuel_interval=dataclasses.replace(
        fi, upper=0.9 * fi.upper))
    assert check_fuel_certificate(cheap)[0].status == "fail"
    over = dataclasses.replace(mode_plan, levels=mode_plan.levels * 1.01
                               * mode_plan.problem.bound / np.abs(mode_plan.levels).max())
    assert check_fuel_certificate(over)[0].status == "fail"
    # multipliers of another problem: not re-evaluable, a failure (never a pass)
    short = dataclasses.replace(mode_plan, fuel_interval=dataclasses.replace(
        fi, multipliers=fi.multipliers[:-3]))
    assert check_fuel_certificate(short)[1].status == "fail"
    # other multipliers give another (valid) bound: the reported lower must be below it
    halved = dataclasses.replace(mode_plan, fuel_interval=dataclasses.replace(
        fi, multipliers=tuple(0.5 * x for x in fi.multipliers)))
    assert check_fuel_certificate(halved)[1].status == "fail"


def test_verify_group_on_ch6_and_not_applicable_without_actuators():
    from imsc_opt.cases import load_case
    from imsc_opt.robust.checks import robust_plan_checks
    from imsc_opt.verify import Context

    res = robust_plan_checks(Context(load_case("ch6")))
    assert [c.status for c in res] == ["pass"] * 7
    assert [c.name for c in res][4:] == ["robust.nominal_scan",
                                         "robust.nominal_certificate.upper",
                                         "robust.nominal_certificate.lower"]
    assert all("[mode 1, +-5 %]" in c.detail for c in res)
    bare = dataclasses.replace(load_case("ch6"), actuators=(), actuator_dofs=())
    na = robust_plan_checks(Context(bare))
    assert {c.status for c in na} == {"n/a"} and "no actuator set" in na[0].detail


def test_verify_group_on_a_horizon_too_short_is_not_applicable_with_the_proof():
    from imsc_opt.cases import load_case
    from imsc_opt.robust.checks import robust_plan_checks
    from imsc_opt.verify import Context

    short = dataclasses.replace(load_case("ch6"), minfuel_horizon=0.002)
    res = robust_plan_checks(Context(short))
    assert {c.status for c in res} == {"n/a"} and "infeasible (proven" in res[0].detail
