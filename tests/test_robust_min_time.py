"""The certified robust minimum time (imsc_opt.robust.min_time), its independent checks
(imsc_opt.robust.checks.check_min_time) and planted faults."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from imsc_opt.errors import InputError
from imsc_opt.reference import literature, two_mass_benchmark
from imsc_opt.robust import robust_min_fuel, single_mode, two_mass
from imsc_opt.robust.checks import check_infeasibility, check_min_time, check_scan
from imsc_opt.robust.exchange import RobustInfeasible
from imsc_opt.robust.min_time import robust_min_time


@pytest.fixture(scope="module")
def benchmark():
    # +-10.5 %, A <= 5 %: the band of the first-order robust time-optimal design
    return robust_min_time(two_mass(1.0, delta=0.105, T=10.0, N=200, epsilon=0.05))


def test_the_bracket_is_one_step_of_the_grid_and_both_ends_are_proven(benchmark):
    r = benchmark
    assert r.certified and r.steps_hi - r.steps_lo == 1
    assert r.dt == pytest.approx(0.05) and r.T_hi == pytest.approx(r.steps_hi * r.dt)
    assert r.plan.robust and r.plan.proof.proven
    assert r.plan.problem.T == pytest.approx(r.T_hi) and r.plan.problem.N == r.steps_hi
    assert r.infeasible.dual_bound > r.infeasible.fuel_limit
    # the trials agree with the monotonicity of the grid (infeasible below feasible)
    feas = [t.steps for t in r.trials if t.status == "feasible"]
    inf = [t.steps for t in r.trials if t.status == "infeasible"]
    assert max(inf) < min(feas) == r.steps_hi and max(inf) == r.steps_lo
    d = r.to_dict()
    assert d["grid"].startswith("zero-order hold, fixed step") and d["certified"]


def test_the_robust_minimum_time_beats_the_first_order_design(benchmark):
    # the first-order robust time-optimal design holds A <= 5 % over about +-10.5 % at
    # t_f = 5.8660 (literature); the certified robust plan arrives no later
    assert benchmark.T_hi <= literature("two_mass_robust")["robust_first_order_tf"]
    # and the plan at T_hi holds its band on an independent scan
    p = benchmark.plan.problem
    assert check_scan(p, benchmark.plan.levels, benchmark.plan.samples).passed


def test_a_vanishing_interval_approaches_the_nominal_time_optimum_from_above():
    # delta = 0 and a tiny epsilon: the nominal time-optimal move (t_f = 4.2179), on the
    # grid of 0.01 s: the least feasible horizon is within a step or two above it
    tf = two_mass_benchmark()["t_f"]
    r = robust_min_time(two_mass(1.0, delta=0.0, T=5.0, N=500, epsilon=1e-4))
    assert r.certified and r.dt == pytest.approx(0.01)
    assert tf - 1e-3 <= r.T_hi <= tf + 2 * r.dt
    assert r.T_lo < r.T_hi


def test_a_disturbed_mode_and_a_factory():
    p = single_mode(2.0, delta=0.05, T=5.0, N=50, q0=0.1, v0=0.5, bound=2.0)
    r = robust_min_time(p)
    assert r.certified and all(c.passed for c in check_min_time(r, points=2001))
    # the same grid through a factory (T, N) -> problem
    f = robust_min_time(lambda T, N: dataclasses.replace(p, T=T, N=N), tol=0.1,
                        horizon=5.0)
    assert (f.steps_hi, f.steps_lo) == (r.steps_hi, r.steps_lo)


def test_the_independent_checks_pass_on_the_benchmark(benchmark):
    res = check_min_time(benchmark)
    assert [c.name for c in res] == ["robust.min_time.plan_scan",
                                     "robust.min_time.fuel_certificate.upper",
                                     "robust.min_time.fuel_certificate.lower",
                                     "robust.min_time.infeasibility",
                                     "robust.min_time.bracket"]
    assert all(c.passed for c in res), [c.detail for c in res]


def test_planted_faults_are_caught(benchmark):
    r = benchmark
    # a faulty plan at T_hi: its last level zeroed (the move missed, the residual off)
    u = np.concatenate([np.asarray(r.plan.levels)[:-1], [0.0]])
    bad_plan = dataclasses.replace(r.plan, levels=u)
    assert not check_min_time(dataclasses.replace(r, plan=bad_plan))[0].passed
    # multipliers that prove nothing (scaled down): the infeasibility check refuses
    c = r.infeasible
    weak = dataclasses.replace(c, multipliers=tuple(0.01 * x for x in c.multipliers))
    assert not check_infeasibility(weak).passed
    # the certificate moved to the feasible horizon (a claim that T_hi is infeasible)
    moved = dataclasses.replace(c, problem=r.plan.problem)
    assert not check_infeasibility(moved).passed
    # a bracket wider than claimed: the lower end two steps down
    q = dataclasses.replace(c.problem, T=c.problem.T - r.dt, N=c.problem.N - 1)
    try:
        robust_min_fuel(q)
    except RobustInfeasible as exc:
        lower = dataclasses.replace(c, problem=q, samples=exc.samples,
                                    multipliers=tuple(exc.certificate.nu))
        wide = dataclasses.replace(r, infeasible=lower, T_lo=q.T, steps_lo=q.N)
        res = check_min_time(wide)
        assert res[3].passed and not res[4].passed
    else:  # pragma: no cover - the horizon below an infeasible one is infeasible
        pytest.fail("a horizon below a proven infeasible one had a plan")


def test_bad_input_is_refused():
    p = two_mass(1.0, delta=0.05, N=40)
    with pytest.raises(InputError, match="tol"):
        robust_min_time(p, tol=-1.0)
    with pytest.raises(InputError, match="problem"):
        robust_min_time("two_mass")
    with pytest.raises(InputError, match="tol, horizon"):
        robust_min_time(lambda T, N: p)


def _run(capsys, argv):
    from imsc_opt.cli import main

    code = main(argv)
    return code, capsys.readouterr()


def test_the_command_prints_the_verdict_first_and_the_json_rechecks(capsys):
    import json

    from imsc_opt.robust import RobustProblem

    argv = ["robust", "two_mass", "--delta", "0.105", "--epsilon", "0.05", "--horizon",
            "min", "--steps", "100"]
    code, cap = _run(capsys, argv + ["--quiet"])
    assert code == 0
    first = cap.out.splitlines()[0]
    assert first.startswith("robust minimum time on the zero-order-hold grid of step "
                            "dt = 0.1 s: T = ") and "(certified" in first
    code, cap = _run(capsys, argv + ["--json"])
    d = json.loads(cap.out)
    mt = d["min_time"]
    assert code == 0 and mt["certified"] and mt["steps_hi"] - mt["steps_lo"] == 1
    assert f"T = {mt['T_hi']:.6g} s" in first
    # the printed plan re-checked from the JSON alone (exact propagation)
    p = RobustProblem(**mt["plan"]["problem"])
    assert p.T == pytest.approx(mt["T_hi"]) and p.N == mt["steps_hi"]
    assert check_scan(p, mt["plan"]["levels"]).passed


def test_the_command_refuses_bad_horizons(capsys):
    with pytest.raises(SystemExit) as exc:
        _run(capsys, ["robust", "--delta", "0.05", "--horizon", "soon"])
    assert exc.value.code == 2
    assert "expected a time (s) or 'min'" in capsys.readouterr().err
    code, cap = _run(capsys, ["robust", "--delta", "0.05", "--horizon", "min",
                              "--shaper", "ei"])
    assert code == 2 and "--horizon" in cap.err and len(cap.err.strip().splitlines()) == 1


def test_the_verify_group_on_ch6_and_not_applicable_without_actuators():
    from imsc_opt.cases import load_case
    from imsc_opt.robust.checks import robust_min_time_checks
    from imsc_opt.verify import Context

    res = robust_min_time_checks(Context(load_case("ch6")))
    assert [c.name for c in res] == ["robust.min_time.plan_scan",
                                     "robust.min_time.fuel_certificate.upper",
                                     "robust.min_time.fuel_certificate.lower",
                                     "robust.min_time.infeasibility",
                                     "robust.min_time.bracket"]
    assert [c.status for c in res] == ["pass"] * 5, [c.detail for c in res]
    assert all("[mode 1, +-5 %, grid step" in c.detail for c in res)
    bare = dataclasses.replace(load_case("ch6"), actuators=(), actuator_dofs=())
    na = robust_min_time_checks(Context(bare))
    assert {c.status for c in na} == {"n/a"} and "no actuator set" in na[0].detail


def test_no_plan_up_to_eight_times_the_horizon_is_an_error_with_the_reason():
    from imsc_opt.errors import CertificationError

    p = two_mass(1.0, delta=0.105, T=0.5, N=10, epsilon=0.05)
    with pytest.raises(CertificationError, match="no plan proven robust up to T = 4 s"):
        robust_min_time(p)
