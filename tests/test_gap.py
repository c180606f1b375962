"""The optimality gap of the modal decomposition (issue: transcription and gap)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from imsc_opt.cli import main
from imsc_opt.errors import InputError
from imsc_opt.gap import fuel_versus_time, optimality_gap
from imsc_opt.optimum import global_problem


@pytest.fixture(scope="module")
def gap():
    return optimality_gap("ch6", anatomy=False)


def test_relations_between_the_designs(gap):
    """lower bound <= J_global <= J_imsc <= ||C^-1|| J_modal, certified to 1e-6."""
    g = gap
    assert g.certificate_gap < 1e-6
    assert g.J_global_lower <= g.J_global * (1 + 1e-12)
    assert g.lower_bound <= g.J_global_lower
    assert g.individual_bounds_hold and g.J_global <= g.J_imsc
    assert g.J_imsc <= g.upper_bound
    # bringing the residual modes to rest as well can only cost more
    assert g.J_global_all_modes >= g.J_global * (1 - 1e-9)


def test_global_plan_is_feasible_by_exact_propagation(gap):
    """The certified upper bound is a plan whose terminal error is measured exactly,
    relative to the initial state: an independent propagation of the upper-bound plan
    (the arcs after the correction) by the matrix exponential of the augmented system,
    piece by piece, rests to 1e-9 of the initial state, and its fuel is the upper bound."""
    import scipy.linalg as sla

    from imsc_opt.control_setup import control_setup

    glob = gap.global_optimum
    assert gap.certified and glob.certified
    assert glob.terminal_error < 1e-9
    p = global_problem(control_setup("ch6"), gap.bounds, gap.horizon)
    n, m = p.n, p.m
    pts = sorted({t for seq in glob.arcs for a, b, _ in seq for t in (a, b)} | {0.0, p.T})
    x = p.x0.copy()
    fuel = 0.0
    for a, b in zip(pts[:-1], pts[1:]):
        u = np.zeros(m)
        for i, seq in enumerate(glob.arcs):
            for s, e, lv in seq:
                if s <= 0.5 * (a + b) < e:
                    u[i] = lv
        assert np.all(np.abs(u) <= np.asarray(gap.bounds))
        fuel += float(np.sum(np.abs(u))) * (b - a)
        aug = np.zeros((n + m, n + m))
        aug[:n, :n], aug[:n, n:] = p.A, p.B
        x = (sla.expm(aug * (b - a)) @ np.concatenate([x, u]))[:n]
    assert np.abs(x).max() <= 1e-9 * np.abs(p.x0).max()
    assert fuel == pytest.approx(gap.J_global, rel=1e-12)
    # and the LP on the grid is an upper bound of the refined continuous optimum
    assert gap.global_optimum.lp_fuel >= gap.J_global * (1 - 1e-9)


def test_free_lattice_with_rigid_modes():
    g = optimality_gap("free", residual_modes=False, with_lqr=False, anatomy=False)
    assert g.certificate_gap < 1e-6 and g.J_global <= g.J_imsc


def test_global_problem_dimensions():
    from imsc_opt.control_setup import control_setup

    s = control_setup("ch6")
    p = global_problem(s, [100.0] * 6, 5.0)
    assert p.A.shape == (12, 12) and p.B.shape == (12, 6)
    assert np.allclose(p.B[1::2], s.C)  # velocity rows carry U_C^T B
    pr = global_problem(s, [100.0] * 6, 5.0, residual=True)
    assert pr.A.shape == (24, 24)


def test_curve_reports_inaccurate_points_instead_of_values():
    c = fuel_versus_time("ch6", horizons=[0.03, 2.0, 5.0], steps=500)
    assert [r["horizon"] for r in c["rows"]] == [0.03, 2.0, 5.0]
    for r in c["rows"]:
        assert (r["J_global_lp"] is None) == bool(r["note"])
    assert c["rows"][-1]["J_global_lp"] is not None


def test_bad_bound():
    with pytest.raises(InputError, match="bound"):
        optimality_gap("ch6", bound=[1.0, 2.0])
    with pytest.raises(InputError, match="bound"):
        optimality_gap("ch6", bound=-5.0)


def test_cli_json_keys(capsys):
    assert main(["gap", "--json", "--steps", "800", "--no-anatomy"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("horizon", "J_modal", "J_imsc", "J_global", "J_global_lower", "lower_bound",
                "upper_bound", "ratio", "max_force_ratio"):
        assert key in d
    assert d["certified"] is True and d["terminal_error"] <= 1e-9
    assert main(["gap", "--bound", "x"]) == 2


def test_uncertified_global_optimum_exits_3_with_one_line(capsys, monkeypatch):
    """If the global optimum cannot be certified (forced: a width tolerance no interval
    meets), nothing is printed as a result: exit 3, one line with the reason."""
    import imsc_opt.optimum.nlp as nlp

    real = nlp.certified_switch_times
    monkeypatch.setattr(nlp, "certified_switch_times",
                        lambda p, lp, **kw: real(p, lp, **{**kw, "width_tol": 1e-300,
                                                           "rounds": 0}))
    assert main(["gap", "--json", "--steps", "400"]) == 3
    cap = capsys.readouterr()
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 2 and lines[0].startswith("solving the global problem")
    assert lines[1].startswith("imsc-opt gap: solver failure: minimum fuel not certified")


def test_lp_infeasibility_refuted_by_the_imsc_design_is_a_solver_failure(monkeypatch):
    """An LP claiming T infeasible while the IMSC design is a feasible control at T (every
    |F_i| <= M_i, at rest) is a solver failure (exit 3), never "bad input"."""
    import imsc_opt.gap as gap_mod
    import imsc_opt.optimum as optimum
    from imsc_opt.errors import SolverError
    from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError

    def infeasible(setup, M, T, steps=2000, *args, **kwargs):
        raise InfeasibleHorizonError(T, "Infeasible", "HIGHS")

    # the gap calls the optimum's entry point through the package
    monkeypatch.setattr(optimum, "global_optimum", infeasible)
    with pytest.raises(SolverError, match="the IMSC design is one"):
        gap_mod.optimality_gap("ch6", steps=200, residual_modes=False, with_lqr=False,
                               anatomy=False)


def test_gap_on_the_nastran_beam_does_not_call_a_feasible_horizon_infeasible(capsys):
    """The packaged kHz beam at T = 4 ms: HiGHS reports the LP in seconds infeasible; the
    IMSC design proves T feasible, so the command exits 3 with that reason (one line)."""
    from imsc_opt.cli import main

    code = main(["gap", "beam"])
    err = capsys.readouterr().err.strip().splitlines()
    if code == 0:  # a solver that copes is fine: then the result was certified
        return
    assert code == 3 and "the IMSC design is one" in err[-1]


@pytest.mark.parametrize("T", [0.0135, 0.014])
def test_near_the_minimum_time_both_paths_certify_the_same_optimum(T):
    """Ch. VI at 100 lbf, 1.01 and 1.05 times the global minimum time (13.358 ms): the
    warm-start LP was refused ('Optimal' but missing the target by 2.5e-6..3e-5, HiGHS
    having dropped entries below its threshold), so the atlas points failed.  Now the
    dual path certifies, and the LP path certifies an interval that overlaps it."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import certified_optimum

    prob = global_problem(control_setup("ch6"), [100.0] * 6, T)
    d = certified_optimum(prob, method="auto")
    assert d.certified and d.method == "dual" and d.fallback == ""
    assert d.gap <= 1e-9 and d.terminal_error <= 1e-9
    lp = certified_optimum(prob, method="lp")
    slack = 1e-12 * d.fuel
    assert lp.lower <= d.fuel + slack and d.lower <= lp.fuel + slack


def test_auto_falls_back_when_only_the_warm_start_grid_is_too_coarse():
    """At 1.00001 times the minimum time the dual path's 200-step warm start has no
    control (its zero-order hold arrives later), but the horizon is feasible (above the
    proven minimum time 13.3577 ms): "auto" hands it to the LP path on 2000 steps,
    which certifies, instead of calling the horizon infeasible."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import certified_optimum

    g = certified_optimum(global_problem(control_setup("ch6"), [100.0] * 6, 0.0133579),
                          method="auto")
    assert g.certified and g.method == "lp" and "warm-start LP" in g.fallback
    assert g.gap <= 1e-6


def _forbid_solves(monkeypatch):
    """Any LP or dual solve fails the test: a refusal must come before them."""
    import imsc_opt.optimum.dual as dual
    import imsc_opt.optimum.lp as lp

    def solved(*args, **kwargs):
        raise AssertionError("a solve ran before the refusal")

    monkeypatch.setattr(lp, "solve_fuel_lp", solved)
    monkeypatch.setattr(dual, "dual_optimum", solved)


@pytest.mark.parametrize("method", ["lp", "auto"])
def test_too_long_a_horizon_is_refused_before_any_solve(monkeypatch, method):
    """The free lattice at 3150 s is 6,372 periods of its fastest controlled mode (12.7
    rad/s): the LP fallback ran for minutes without progress at a tenth of that; now it
    is refused at once, one line naming the horizon, its periods and the LP steps."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import certified_optimum, lp_path_steps

    _forbid_solves(monkeypatch)
    prob = global_problem(control_setup("free"), [100.0] * 6, 3150.0)
    with pytest.raises(InputError) as exc:
        certified_optimum(prob, method=method)
    msg = str(exc.value)
    assert msg.startswith("horizon: expected at most") and "\n" not in msg
    for part in ("6,372 periods of the fastest mode", "T = 3150 s", "12.71 rad/s",
                 f"{lp_path_steps(prob):,} steps"):
        assert part in msg


def test_cli_refuses_a_too_long_horizon_with_one_line(monkeypatch, capsys):
    _forbid_solves(monkeypatch)
    assert main(["gap", "free", "--horizon", "3150", "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("imsc-opt gap: error: horizon:")
    assert "T = 3150 s" in lines[0]


def test_lp_path_grid_resolves_the_fastest_mode():
    """On 2000 steps the free lattice at 630 s (1.6 steps a period of its 12.7 rad/s
    mode) has a multiplier inducing 13,650 bang arcs: the refinement of that structure
    ran for minutes.  The LP path's grid has 8 steps a period: a structure of the
    LP control's size."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import lp_path_steps
    from imsc_opt.optimum.dual_bound import arcs_from_costate
    from imsc_opt.optimum.lp import lp_arcs, solve_fuel_lp

    prob = global_problem(control_setup("free"), [100.0] * 6, 630.0)
    K = lp_path_steps(prob)
    assert K == 10_196 and lp_path_steps(prob, 20_000) == 20_000
    lp = solve_fuel_lp(prob, K)

    def bangs(arcs):
        return sum(1 for seq in arcs for a in seq if a[2] != 0)

    assert bangs(arcs_from_costate(prob, lp.nu)) <= 20 * bangs(lp_arcs(lp.u, lp.h,
                                                                        prob.bounds))


def test_long_solves_report_their_stages(monkeypatch):
    """Progress lines only from LONG_PERIODS periods (forced down to 1 here on a small
    problem of 5 periods): the path taken, the LP size, the time so far."""
    import imsc_opt.optimum.entry as entry
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system

    A, B = modal_system(np.array([1.0, 1.7]), np.array([[1.0, 0.3], [0.4, 1.0]]))
    prob = fuel_problem(A, B, np.array([0.0, 1.0, 0.0, 0.5]), 20.0, np.array([0.1, 0.1]))
    quiet = []
    entry.certified_optimum(prob, method="auto", progress=quiet.append)
    assert quiet == []
    monkeypatch.setattr(entry, "LONG_PERIODS", 1)
    lines = []
    g = entry.certified_optimum(prob, steps=400, method="lp", progress=lines.append)
    assert g.certified and len(lines) == 3
    assert lines[0].startswith("long horizon: T = 20 s is 5 periods of the fastest mode")
    assert lines[1].startswith("LP path: LP on 400 steps")
    assert lines[2].startswith("LP solved")


def test_gap_refuses_an_imsc_design_that_misses_rest(capsys, monkeypatch):
    """gap audits its IMSC design as minfuel and the atlas do: closed-form modal plans
    whose levels are 1e-6 low (they miss rest by about that much) are refused before any
    solve, exit 3 with one line, nothing printed as a result."""
    import imsc_opt.minfuel.synthesis as syn
    from imsc_opt.minfuel.plan import make_plan

    true_plan = syn.modal_plan

    def tampered(*args, **kw):
        p = true_plan(*args, **kw)
        return make_plan(p.omega, p.x0, p.starts, p.ends, (1 - 1e-6) * p.levels,
                         bound=p.bound, horizon=p.horizon, infimum_fuel=p.infimum_fuel)

    monkeypatch.setattr(syn, "modal_plan", tampered)
    assert main(["gap", "--json", "--no-anatomy", "--steps", "400"]) == 3
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err.count("\n") == 1 and "failed its audit" in cap.err \
        and "misses rest" in cap.err
    with pytest.raises(Exception, match="misses rest"):
        fuel_versus_time("ch6", horizons=[5.0], steps=200)


def test_uncertified_lp_values_are_labelled(capsys):
    """J_global_all_modes and the fuel-versus-time curve are LP values: the JSON says
    certified false next to them and the text labels them so."""
    c = fuel_versus_time("ch6", horizons=[5.0], steps=200)
    assert [r["J_global_lp_certified"] for r in c["rows"]] == [False]
    assert "not certified" in c["certified_note"]
    assert main(["gap", "--steps", "400", "--no-anatomy", "--curve", "2"]) == 0
    out = capsys.readouterr().out
    assert "residual modes also at rest (LP value, not certified)" in out
    assert "J_global: LP values, upper bounds, not certified" in out
    assert main(["gap", "--json", "--steps", "400", "--no-anatomy"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["J_global_all_modes_certified"] is False and d["certified"] is True
    assert d["J_box_certified"] is None and d["loss_certified"] is None
