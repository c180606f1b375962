"""The robust coupled plan: its certificates, its independent checks, planted leaks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.coupled import (
    CoupledRobustProblem,
    _plan_lp,
    coupled_problem,
    robust_coupled_optimum,
)
from imsc_opt.robust.coupled_checks import (
    box_points,
    check_coupled_fuel,
    check_coupled_scan,
    terminal_energy,
)
from imsc_opt.robust.coupled_proof import energy_certificate, prove_mode


def _small(gamma=0.0, bounds=(1.0, 1.0), delta=0.05) -> CoupledRobustProblem:
    """Two coupled modes, two actuators (both drive both modes), an impulse."""
    return CoupledRobustProblem(case="two-mode test", omega0=np.array([1.0, 2.3]),
                                C=np.array([[1.0, 0.5], [0.3, -1.0]]),
                                q0=np.zeros(2), v0=np.array([1.0, 0.5]),
                                bounds=np.asarray(bounds, float), T=8.0, N=32,
                                delta=delta, epsilon=0.01, gamma=gamma)


@pytest.fixture(scope="module")
def plan():
    return robust_coupled_optimum(_small())


@pytest.fixture(scope="module")
def gain_plan():
    return robust_coupled_optimum(_small(gamma=0.05))


def test_plan_is_certified_and_its_checks_pass(plan):
    assert plan.robust and plan.status == "robust" and not plan.reason
    fi = plan.fuel_interval
    assert fi.valid and 0 < fi.lower <= fi.upper and fi.width < 0.01
    assert plan.energy_bound <= plan.problem.epsilon
    assert all(q.proven for q in plan.proofs)
    assert plan.forces.shape == (2, 32)
    checks = [check_coupled_scan(plan)] + check_coupled_fuel(plan)
    assert [c.status for c in checks] == ["pass"] * 3, [c.detail for c in checks]


def test_box_points_cover_corners_and_gains():
    p = _small(gamma=0.05)
    W, G = box_points(p, 50)
    assert np.allclose(W[0], p.omega_lo) and np.allclose(W[1], p.omega_hi)
    assert np.all(W >= p.omega_lo) and np.all(W <= p.omega_hi)
    assert np.allclose(G[1], 0.05) and np.all(np.abs(G) <= 0.05)


def test_gain_plan_holds_over_the_gain_box(gain_plan, plan):
    assert gain_plan.robust
    assert gain_plan.fuel >= plan.fuel_interval.lower     # the gains cost fuel
    c = check_coupled_scan(gain_plan)
    assert c.status == "pass", c.detail
    # the nominal-gain plan is not robust to the gains: at some gain vertex it leaks
    p = gain_plan.problem
    worst = max(terminal_energy(p, plan.forces, w, g) for w in (p.omega_lo, p.omega_hi)
                for g in (np.array([s1, s2]) * 0.05 for s1 in (-1, 1) for s2 in (-1, 1)))
    assert worst > p.epsilon


def test_planted_leak_is_refused_by_proof_and_check(plan):
    """A plan designed on the nominal frequencies alone leaks between them."""
    p = plan.problem
    R = float(np.sqrt(p.epsilon * p.energy0(p.omega_lo))) * (1 - 1e-4)
    F, b = _plan_lp(p, [[float(w)] for w in p.omega0], [R * e for e in np.eye(p.c)],
                    1e-3)
    proofs = [prove_mode(p, F, r, float(b[r]) + 1e-6 * R) for r in range(p.c)]
    assert not all(q.proven for q in proofs)
    assert any(q.refuted and "leaks" in q.reason for q in proofs)
    leaky = dataclasses.replace(plan, forces=F)
    assert check_coupled_scan(leaky).status == "fail"


def test_planted_wrong_budget_is_refused(plan):
    p, r = plan.problem, 0
    q = prove_mode(p, plan.forces, r, 0.9 * float(plan.budgets[r]))
    assert not q.proven and q.refuted
    # budgets past the ball: the energy certificate exceeds epsilon
    assert energy_certificate(p, 1.01 * plan.budgets / np.sqrt(
        np.sum(plan.budgets ** 2) / (p.epsilon * p.energy0(p.omega_lo)))) > p.epsilon


def test_planted_fuel_faults_fail_the_certificate_check(plan):
    fi = plan.fuel_interval
    high = dataclasses.replace(plan, fuel_interval=dataclasses.replace(
        fi, lower=fi.lower + 1e-3 * fi.upper))
    assert check_coupled_fuel(high)[1].status == "fail"
    wrong = dataclasses.replace(plan, fuel_interval=dataclasses.replace(
        fi, upper=fi.upper * 0.99))
    assert check_coupled_fuel(wrong)[0].status == "fail"


def test_infeasible_problem_is_proven_infeasible():
    with pytest.raises(CertificationError, match=r"infeasible \(proven"):
        robust_coupled_optimum(_small(bounds=(1e-3, 1e-3)))


@pytest.mark.parametrize("kw, name", [
    (dict(delta=0.0), "delta"), (dict(delta=1.0), "delta"), (dict(delta=-0.1), "delta"),
    (dict(delta=0.05, epsilon=0.0), "epsilon"), (dict(delta=0.05, epsilon=-1), "epsilon"),
    (dict(delta=0.05, gamma=1.0), "gamma"), (dict(delta=0.05, gamma=-0.01), "gamma"),
    (dict(delta=0.05, steps=1), "steps"), (dict(delta=0.05, horizon=0), "horizon"),
])
def test_bad_input_names_the_input(kw, name):
    with pytest.raises(InputError) as exc:
        coupled_problem("ch6", **kw)
    assert exc.value.name == name


def test_ch6_problem_is_the_global_problem():
    """The coupled problem's data are the global optimum's (5.1-5.4)."""
    from imsc_opt.optimum import global_problem
    from imsc_opt.sensitivity.coupled_problem import coupled_setup

    p = coupled_problem("ch6", delta=0.05)
    s = coupled_setup("ch6")
    g = global_problem(s, s.case.bounds(s.c), s.case.minfuel_horizon)
    assert p.c == 6 and p.m == 6 and p.T == g.T
    assert np.allclose(g.B[1::2], p.C) and np.allclose(g.bounds, p.bounds)
    assert np.allclose(g.x0[1::2], p.v0) and np.allclose(g.x0[0::2], p.q0)
    assert np.allclose(np.sqrt(-np.diag(g.A[1::2, 0::2])), p.omega0)


def test_verify_group_on_ch6_and_not_applicable_without_actuators():
    from imsc_opt.cases import load_case
    from imsc_opt.robust.coupled_checks import coupled_plan_checks
    from imsc_opt.verify import Context

    res = coupled_plan_checks(Context(load_case("ch6")))
    assert [c.status for c in res] == ["pass"] * 4, [c.detail for c in res]
    assert [c.name for c in res] == ["robust.coupled_scan",
                                     "robust.coupled_fuel_certificate.upper",
                                     "robust.coupled_fuel_certificate.lower",
                                     "robust.coupled_proof"]
    assert all("[6 modes, 6 actuators, +-5 %, N = 40]" in c.detail for c in res)
    bare = dataclasses.replace(load_case("ch6"), actuators=(), actuator_dofs=())
    na = coupled_plan_checks(Context(bare))
    assert {c.status for c in na} == {"n/a"} and "no actuator set" in na[0].detail
