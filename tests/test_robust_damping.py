"""Damping uncertainty (imsc_opt.robust.damping): the damped closed form against expm,
the 2-D exchange and proof, the independent check, and a planted leak."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from imsc_opt.errors import InputError
from imsc_opt.robust import grid_plan, residual, robust_min_fuel, single_mode, two_mass
from imsc_opt.robust.checks import check_scan, independent_residual, terminal_states
from imsc_opt.robust.damping import (
    _DampedTerms,
    damped_residual,
    damped_rows,
    damped_state,
    prove_damped,
)


def _mode(**kw):
    return single_mode(2.0, delta=0.05, T=5.0, N=60, q0=0.1, v0=0.5, bound=2.0, **kw)


@pytest.fixture(scope="module")
def undamped_mass_plan():
    return robust_min_fuel(two_mass(delta=0.1, N=60))


@pytest.fixture(scope="module")
def damped_mass_plan():
    return robust_min_fuel(dataclasses.replace(two_mass(delta=0.1, N=60), zeta_max=0.05))


def test_damped_closed_form_is_exact_propagation():
    # the closed form against expm steps of [[0,1,0],[-w^2,-2 zeta w,b],[0,0,0]]
    rng = np.random.default_rng(7)
    p = single_mode(2.0, delta=0.1, T=5.0, N=40, q0=0.3, v0=-0.7, gain=1.3)
    u = rng.uniform(-1, 1, 40)
    w, z = rng.uniform(1.8, 2.2, 8), rng.uniform(0.0, 0.5, 8)
    exact = terminal_states(p, u, w, zeta=z)
    closed = damped_state(p, grid_plan(u, p.T), w, z)
    assert np.max(np.abs(closed - exact)) <= 1e-13 * np.max(np.abs(exact))
    # the LP rows are the same linear map of the levels
    for wi, zi, e in zip(w, z, exact):
        z0, R = damped_rows(p, wi, zi)
        assert abs(z0 + R @ u - e) <= 1e-13
    # zeta = 0 is the undamped closed form
    assert np.allclose(damped_residual(p, grid_plan(u, p.T), w, 0.0),
                       residual(p, grid_plan(u, p.T), w), rtol=1e-12, atol=0)


def test_jets_are_the_taylor_coefficients():
    from flint import arb

    rng = np.random.default_rng(3)
    p = _mode()
    plan = grid_plan(rng.uniform(-1, 1, 60), p.T)
    c = [complex(x) for x in _DampedTerms(p, plan).z_jet(arb(2.03), arb(0.07)).c]
    f = lambda a, b: damped_state(p, plan, a, b)[0]   # noqa: E731
    h, w0, z0 = 1e-4, 2.03, 0.07
    fd = [f(w0, z0), (f(w0 + h, z0) - f(w0 - h, z0)) / (2 * h),
          (f(w0, z0 + h) - f(w0, z0 - h)) / (2 * h),
          (f(w0 + h, z0) - 2 * f(w0, z0) + f(w0 - h, z0)) / (2 * h * h),
          (f(w0 + h, z0 + h) - f(w0 + h, z0 - h) - f(w0 - h, z0 + h)
           + f(w0 - h, z0 - h)) / (4 * h * h),
          (f(w0, z0 + h) - 2 * f(w0, z0) + f(w0, z0 - h)) / (2 * h * h)]
    scale = max(abs(x) for x in fd)
    assert abs(c[0] - fd[0]) <= 1e-14
    assert max(abs(a - b) for a, b in zip(c[1:], fd[1:])) <= 1e-5 * scale


@pytest.mark.parametrize("value", [-0.1, 1.0, 1.5, "x", float("nan")])
def test_zeta_max_input_check(value):
    with pytest.raises(InputError, match="zeta_max"):
        dataclasses.replace(_mode(), zeta_max=value)
    with pytest.raises(InputError, match="zeta_max"):
        dataclasses.replace(_mode(gain_error=0.05), zeta_max=0.05)


def test_zero_damping_is_the_undamped_computation(undamped_mass_plan, monkeypatch):
    # zeta_max = 0 never enters the damped code: the same plan, bit for bit
    import imsc_opt.robust.damping as damping

    def boom(*a, **k):
        raise AssertionError("damped path used at zeta_max = 0")

    for name in ("damped_rows", "worst_residual_2d", "prove_damped"):
        monkeypatch.setattr(damping, name, boom)
    again = robust_min_fuel(two_mass(delta=0.1, N=60))
    assert np.array_equal(again.levels, undamped_mass_plan.levels)
    assert again.fuel_interval == undamped_mass_plan.fuel_interval
    assert again.proof == undamped_mass_plan.proof
    assert two_mass().zeta_max == 0.0


def test_damped_plans_are_certified_and_hold_on_fresh_pairs(damped_mass_plan,
                                                            undamped_mass_plan):
    rp = damped_mass_plan
    assert rp.robust and rp.proof.proven and rp.proof.worst_cell[2:] == (0.0, 0.05)
    assert all(len(s) == 2 for s in rp.samples)
    fi = rp.fuel_interval
    assert fi.lower <= fi.upper and fi.width < 5e-3
    # more uncertainty cannot cost less: the undamped optimum's lower end is below
    assert undamped_mass_plan.fuel_interval.lower <= fi.upper
    c = check_scan(rp.problem, rp.levels, points=300)
    assert c.passed and "zeta" in c.detail
    m = robust_min_fuel(dataclasses.replace(_mode(), zeta_max=0.1))
    assert m.robust and check_scan(m.problem, m.levels, points=300).passed


def test_planted_leak_is_refused_by_proof_and_check(undamped_mass_plan):
    # the plan designed without damping leaks once the damping ratio reaches 0.05
    # (the residual near omega_lo grows with zeta: 1.4 epsilon at zeta = 0.05)
    rp = undamped_mass_plan
    assert rp.robust
    damped = dataclasses.replace(rp.problem, zeta_max=0.05)
    w = np.linspace(damped.omega_lo, damped.omega_hi, 400)
    assert independent_residual(damped, rp.levels, w, 0.05).max() > 1.3 * damped.epsilon
    proof = prove_damped(damped, rp.plan)
    assert not proof.proven and proof.refuted and "leaks" in proof.reason
    assert len(proof.worst_cell) == 4
    c = check_scan(damped, rp.levels, points=300)
    assert not c.passed and c.error > 1.2
    # at zeta_max = 0 the same plan passes both
    assert check_scan(rp.problem, rp.levels, points=300).passed


def test_proof_says_not_proven_with_the_worst_cell_on_a_tiny_budget(damped_mass_plan):
    rp = damped_mass_plan
    proof = prove_damped(rp.problem, rp.plan, max_cells=20)
    assert not proof.proven and not proof.refuted
    a, b, z1, z2 = proof.worst_cell
    assert rp.problem.omega_lo <= a < b <= rp.problem.omega_hi and 0 <= z1 < z2 <= 0.05
    assert "not proven" in proof.reason and "zeta" in proof.reason


def test_damped_fuel_certificate_is_re_evaluated_and_a_planted_fault_caught(
        damped_mass_plan):
    from imsc_opt.robust.checks import check_fuel_certificate

    rp = damped_mass_plan
    up, lo = check_fuel_certificate(rp)
    assert up.passed and lo.passed
    fi = rp.fuel_interval
    bad = dataclasses.replace(rp, fuel_interval=dataclasses.replace(
        fi, lower=fi.lower + 1e-3 * fi.upper))
    assert not check_fuel_certificate(bad)[1].passed


# ------------------------------------------------------------------------- the CLI
def _run(capsys, argv):
    from imsc_opt.cli import main

    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_cli_damped_two_mass_text_and_json(capsys):
    import json

    argv = ["robust", "two_mass", "--delta", "0.1", "--zeta-max", "0.05", "--steps", "60"]
    code, out, _ = _run(capsys, argv + ["--quiet"])
    assert code == 0
    first = out.splitlines()[0]
    assert first.startswith("robust over omega in [0.9, 1.1] omega0 and damping ratio zeta "
                            "in [0, 0.05]: fuel in [")
    assert "(certified)" in first and "(omega x zeta)" in first
    assert "the undamped robust plan" in out and "leaks on this rectangle" in out
    code, out, _ = _run(capsys, argv + ["--json"])
    d = json.loads(out)
    assert code == 0 and d["zeta_max"] == 0.05 and d["problem"]["zeta_max"] == 0.05
    proof = d["certificates"]["robustness_proof"]
    assert d["robust"]["robust"] and proof["proven"] and len(proof["worst_cell"]) == 4
    fi = d["certificates"]["fuel_interval"]
    assert fi["lower"] <= fi["upper"] and fi["upper"] == d["robust"]["fuel"]
    leak = d["undamped_plan"]["leak_expm"]
    assert d["undamped_plan"]["proof"]["refuted"] and leak["residual"] > 0.01
    # the witness is a real leak: re-propagated here at its pair
    p = dataclasses.replace(two_mass(delta=0.1, N=60), zeta_max=0.05)
    und = robust_min_fuel(two_mass(delta=0.1, N=60))
    assert independent_residual(p, und.levels, leak["omega"], leak["zeta"])[0] == \
        pytest.approx(leak["residual"], rel=1e-9)


def test_cli_zero_damping_is_the_undamped_output(capsys):
    argv = ["robust", "two_mass", "--delta", "0.05", "--steps", "40", "--quiet"]
    code, plain, _ = _run(capsys, argv)
    code0, zero, _ = _run(capsys, argv + ["--zeta-max", "0"])
    assert code == code0 == 0 and plain == zero and "zeta" not in plain


@pytest.mark.parametrize("extra, words", [
    (["ch6", "--delta", "0.05", "--zeta-max", "0.02"],
     "damping uncertainty is for one mode or two_mass"),
    (["two_mass", "--delta", "0.05", "--zeta-max", "0.02", "--shaper", "ei"], "--zeta-max"),
    (["two_mass", "--delta", "0.05", "--zeta-max", "0.02", "--horizon", "min"],
     "--zeta-max"),
    (["two_mass", "--delta", "0.05", "--zeta-max", "1"], "zeta_max"),
    (["two_mass", "--delta", "0.05", "--zeta-max", "-0.1"], "zeta_max"),
])
def test_cli_damped_refusals(capsys, extra, words):
    code, out, err = _run(capsys, ["robust", *extra])
    assert code == 2 and out == "" and words in err and len(err.strip().splitlines()) == 1


def test_verified_band_refuses_a_damped_problem(damped_mass_plan):
    from imsc_opt.robust import verified_band

    with pytest.raises(InputError, match="zeta_max = 0"):
        verified_band(damped_mass_plan.problem, damped_mass_plan.plan)


def test_random_damped_instances_called_robust_hold_on_fresh_pairs():
    # every plan called robust holds its rectangle on an independent expm scan
    from imsc_opt.errors import CertificationError

    rng = np.random.default_rng(11)
    robust = 0
    for _ in range(4):
        w0 = float(rng.uniform(1.0, 3.0))
        p = dataclasses.replace(
            single_mode(w0, delta=float(rng.uniform(0.02, 0.1)),
                        T=float(rng.uniform(4.0, 8.0)) * 2 / w0, N=40,
                        q0=float(rng.uniform(-1, 1)), v0=float(rng.uniform(-1, 1)),
                        bound=float(rng.uniform(1.0, 3.0)),
                        epsilon=float(rng.uniform(0.005, 0.05))),
            zeta_max=float(rng.uniform(0.01, 0.2)))
        try:
            rp = robust_min_fuel(p)
        except CertificationError:
            continue
        if rp.robust:
            robust += 1
            c = check_scan(p, rp.levels, points=300)
            assert c.passed, c.detail
    assert robust >= 2


def test_cli_damped_mode_of_a_case(capsys):
    import json

    code, out, _ = _run(capsys, ["robust", "ch6", "--mode", "1", "--delta", "0.05",
                                 "--zeta-max", "0.02", "--steps", "40", "--json"])
    d = json.loads(out)
    assert code == 0 and d["mode"] == 1 and d["problem"]["norm"] == "energy"
    assert d["robust"]["robust"] and d["problem"]["zeta_max"] == 0.02


def test_cli_damped_not_proven_is_exit_3_with_the_reason(capsys, monkeypatch):
    import imsc_opt.robust.damping as damping

    real = damping.prove_damped
    monkeypatch.setattr(damping, "prove_damped",
                        lambda p, plan, **kw: real(p, plan, **{**kw, "max_cells": 5}))
    code, out, _ = _run(capsys, ["robust", "two_mass", "--delta", "0.1", "--zeta-max",
                                 "0.05", "--steps", "40", "--quiet"])
    first = out.splitlines()[0]
    assert code == 3 and first.startswith("not proven robust over omega in [0.9, 1.1] "
                                          "omega0 and damping ratio zeta in [0, 0.05]: ")
    assert "not proven: the cell" in first and "fuel in" not in first


def test_the_one_dimensional_proof_refuses_a_damped_problem(damped_mass_plan):
    from imsc_opt.robust.proof import prove_robustness

    with pytest.raises(InputError, match="prove_damped"):
        prove_robustness(damped_mass_plan.problem, damped_mass_plan.plan)


def test_verify_checks_the_damped_plan_and_catches_an_undamped_one(monkeypatch):
    """The damped rows of the ``robust`` verify group pass on ch6; a plan designed on a
    narrower rectangle (planted: the solver handed +-1 % instead of +-5 %) leaks on the
    damped scan and fails it.  (On ch6's mode 1 the undamped plan happens to hold for
    zeta <= 0.05, the damping only draining the residual, so ignoring the damping is no
    fault there; the two-mass leak of an undamped design is tested above.)"""
    import dataclasses

    from imsc_opt.cases import load_case
    from imsc_opt.robust import checks, exchange
    from imsc_opt.verify import Context

    ctx = Context(load_case("ch6"))
    rows = checks.robust_damped_checks(ctx)
    assert [r.status for r in rows] == ["pass"] * 3, [r.detail for r in rows]
    real = exchange.robust_min_fuel

    def narrow(problem, *a, **k):
        w = problem.omega0
        return real(dataclasses.replace(problem, omega_lo=0.99 * w, omega_hi=1.01 * w),
                    *a, **k)

    monkeypatch.setattr(exchange, "robust_min_fuel", narrow)
    planted = checks.robust_damped_checks(ctx)
    assert planted[0].name.startswith("robust.damped_scan")
    assert planted[0].status == "fail", planted[0].detail
