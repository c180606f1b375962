"""The two-mass benchmark case and the coupled sensitivities (``imsc_opt.sensitivity``'s
``coupled_*`` modules): the case's modal form and target, the commands on it, the
time-optimal plan's switch-time derivatives and the frozen-plan residuals.

Every value compared with the reference (:data:`imsc_opt.reference.TWO_MASS_BENCHMARK`)
comes out of the code; every derivative is compared with central differences of re-solved
plans, every residual with an independent propagation (the closed-form modal rotation of
:func:`imsc_opt.minfuel.plan.propagate_arc`, not the matrix exponentials that produced
it), and each check is shown to catch a planted fault.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from imsc_opt.case import ImscNotApplicable
from imsc_opt.cli import main
from imsc_opt.control_setup import control_setup
from imsc_opt.errors import InputError
from imsc_opt.reference import two_mass_benchmark
from imsc_opt.sensitivity.coupled_switch_times import (
    BangBangPlan,
    solve_switch_times,
    switch_time_sensitivity,
)

SPRING = ((1, 1), (2, 1))      # the two masses' DOFs: the spring's stretch
SQ2 = np.sqrt(2.0)


def _two_mass_system(k: float = 1.0):
    """The two-mass modes written out by hand (rigid mode, elastic mode w^2 = 2k; force
    on mass 1 enters both with 1/sqrt 2), independent of the case file."""
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[3, 2] = -2.0 * k
    B = np.array([[0.0], [1 / SQ2], [0.0], [1 / SQ2]])
    return A, B, np.array([-SQ2, 0.0, 0.0, 0.0])


# ----------------------------------------------------------------------------- the case
def test_two_mass_case_modal_form_and_target_shift():
    s = control_setup("two_mass", imsc=False)
    assert np.allclose(s.modal.frequencies, [0.0, SQ2], rtol=0, atol=1e-14)  # sqrt(2k)
    assert s.C.shape == (2, 1) and s.B.shape == (2, 1)
    # the move of both masses by 1 is xi_T = U^T M q_T = (sqrt 2, 0): the state starts at
    # -xi_T relative to the target, at rest
    assert np.allclose(s.initial.displacement, [-SQ2, 0.0], atol=1e-15)
    assert np.all(s.initial.velocity == 0)


def test_imsc_refused_in_one_line():
    with pytest.raises(ImscNotApplicable) as exc:
        control_setup("two_mass")
    msg = str(exc.value)
    assert "\n" not in msg and "two_mass" in msg and "1 actuator for 2 controlled" in msg


def _case(tmp_path, text: str) -> str:
    p = tmp_path / "c.toml"
    p.write_text('base = "two_mass"\nname = "edited"\n' + text)
    return str(p)


@pytest.mark.parametrize("text, needle", [
    # the planted fault of the equilibrium check: a move of mass 1 alone stretches the
    # spring (K q = (1, -1) != 0): refused
    ("[target]\ndofs = [[1, 1], [2, 1]]\ndisplacement = [1.0, 0.0]\n", "equilibrium"),
    ("[target]\ndofs = [[1, 1], [2, 1]]\ndisplacement = [1.0]\n", "target.displacement"),
    ("[target]\ndofs = [[1, 1], [3, 1]]\ndisplacement = [1.0, 1.0]\n", "target.dofs"),
    ('[actuators]\ndofs = [[1, 1], [2, 1]]\ncoupled_only = true\n', "coupled_only"),
    ('[actuators]\ncoupled_only = false\n', "one per controlled mode"),
])
def test_bad_target_or_actuator_count_is_one_line(tmp_path, text, needle):
    with pytest.raises(InputError) as exc:
        control_setup(_case(tmp_path, text), imsc=False)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_a_larger_move_shifts_the_state_by_it(tmp_path):
    s = control_setup(_case(tmp_path, "[target]\ndofs = [[1, 1], [2, 1]]\n"
                                      "displacement = [2.5, 2.5]\n"), imsc=False)
    assert np.allclose(s.initial.displacement, [-2.5 * SQ2, 0.0], atol=1e-14)


# ------------------------------------------------------------------------- the commands
@pytest.mark.parametrize("command", ["actuators", "lqr", "minfuel", "compare-solvers"])
def test_imsc_commands_say_so_in_one_line(capsys, command):
    assert main([command, "two_mass"]) == 2
    err = capsys.readouterr().err
    assert "IMSC does not apply" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_modes_prints_the_target(capsys):
    assert main(["modes", "two_mass"]) == 0
    out = capsys.readouterr().out
    assert "1.41421" in out and "target (an equilibrium" in out and "-1.41421" in out


@pytest.fixture(scope="module")
def time_optimal():
    from imsc_opt.sensitivity.coupled_time_optimal import time_optimal_sensitivity

    return time_optimal_sensitivity("two_mass", stretch=SPRING)


def test_gap_gives_the_coupled_results(capsys, time_optimal):
    assert main(["gap", "two_mass", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["imsc_applies"] is False and "IMSC does not apply" in rep["imsc_message"]
    assert rep["certified"] and rep["J_global_lower"] <= rep["J_global"]
    assert rep["J_imsc"] is None and rep["ratio"] is None
    mt = rep["minimum_time"]
    # the minimum-time bracket is proven on both sides; Newton's continuous-time minimum
    # time (found from the LP seed, not from this output) lies inside it
    assert mt["global_lower"] <= time_optimal.plan.t_f <= mt["global"]
    assert main(["gap", "two_mass"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("IMSC does not apply") and any("J_global" in x for x in out)


def test_verify_runs_what_applies(capsys):
    code = main(["verify", "two_mass", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert code == 0 and rep["counts"]["fail"] == 0 and rep["counts"]["pass"] >= 10
    na = [c for c in rep["checks"] if c["status"] == "n/a"]
    assert any("IMSC does not apply (1 actuator for 2" in c["detail"] for c in na)


# ----------------------------------------------------------- the time-optimal plan
def test_two_mass_reproduces_the_reference(time_optimal):
    ref = two_mass_benchmark()
    half = 0.5 * 10.0 ** -ref["digits"] + 1e-12     # the values are quoted to 4 decimals
    r = time_optimal
    assert abs(r.plan.t_f - ref["t_f"]) <= half
    assert np.all(np.abs(np.array(r.plan.switches) - ref["switches"]) <= half)
    got = np.append(r.d_switches, r.d_t_f)
    assert np.all(np.abs(got - ref["d_dk"]) <= half)
    assert abs(r.residual_slope - ref["residual_per_dk"]) <= 0.5 * 10.0 ** -ref[
        "residual_digits"]


def test_time_optimal_plan_is_exact_and_inside_the_certified_bracket(time_optimal):
    r = time_optimal
    assert r.valid and r.plan.terminal_error <= 1e-13
    assert r.T_lo is not None and r.T_lo <= r.plan.t_f <= r.T_up
    # Newton started from the LP's switches, which are close but not equal
    assert np.max(np.abs(np.array(r.seed_switches) - r.plan.switches)) < 1e-2
    assert r.plan.levels == ((1.0,), (-1.0,), (1.0,), (-1.0,))


def test_derivatives_agree_with_central_differences_of_resolved_plans(time_optimal):
    # FD truncation O(h^2) ~ 1e-8 and rounding ~ cond(J) 1e-13 / h ~ 2e-8 at h = 1e-4
    assert time_optimal.fd_error <= 1e-6


def test_frozen_residual_first_order_agrees_with_exact_propagation(time_optimal):
    for d, exact, first in time_optimal.residual_points:
        # the residual is analytic in ds and 0 at ds = 0: exact = first (1 + O(ds)); the
        # second-order coefficient measured here is 0.42, bounded by 1
        assert abs(exact - first) <= abs(d) * first


def test_the_frozen_residual_is_the_spring_oscillation(time_optimal):
    # independent: the plan applied to the physical two-mass system (x1, x2) with the
    # spring k = 1 + ds, by scipy's ODE solver; amplitude of the stretch x1 - x2
    from scipy.integrate import solve_ivp

    plan = time_optimal.plan
    d = 0.01
    k = 1.0 + d

    def rhs(t, y):
        u = plan.levels[int(np.searchsorted(plan.switches, t, side="right"))][0]
        x1, x2, v1, v2 = y
        return [v1, v2, u - k * (x1 - x2), -k * (x2 - x1)]

    y = np.zeros(4)
    for a, b in zip(plan.times[:-1], plan.times[1:], strict=True):
        y = solve_ivp(rhs, (a, b), y, rtol=1e-12, atol=1e-14, method="DOP853",
                      first_step=1e-6).y[:, -1]
    q, qd = y[0] - y[1], y[2] - y[3]
    amp = np.hypot(q, qd / np.sqrt(2 * k))
    exact = dict((p[0], p[1]) for p in time_optimal.residual_points)[d]
    assert abs(amp - exact) <= 1e-8
    # planted fault: the nominal spring in the check misses the residual entirely
    k = 1.0
    y = np.zeros(4)
    for a, b in zip(plan.times[:-1], plan.times[1:], strict=True):
        y = solve_ivp(rhs, (a, b), y, rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]
    assert abs(np.hypot(y[0] - y[1], (y[2] - y[3]) / SQ2) - exact) > 1e-3


def _fd(A, B, x0, plan, dA, dB, dx0, h):
    def at(s):
        return solve_switch_times(A + s * dA, B + s * dB, x0 + s * dx0, np.zeros(4),
                                  plan.levels, plan.times)
    hi, lo = at(h), at(-h)
    return (np.append(hi.switches, hi.t_f) - np.append(lo.switches, lo.t_f)) / (2 * h)


def test_random_directions_ift_against_central_differences():
    """For any draw of a direction (dA, dB, dx0) of norm 1, the IFT derivative equals the
    central difference of Newton re-solves: truncation O(h^2 |tau'''|) and rounding
    ~cond(J) 1e-13 / h, both below 1e-6 at h = 1e-5 for the well-conditioned (cond ~16)
    two-mass Jacobian.  Planted fault: dA scaled by 1.01 moves every derivative by ~1 %
    of its size, which the same comparison sees where the derivative is not tiny."""
    A, B, x0 = _two_mass_system()
    plan = solve_switch_times(A, B, x0, np.zeros(4), [[1], [-1], [1], [-1]],
                              [0, 1, 2, 3, 4.2])
    rng = np.random.default_rng(20261223)
    caught = 0
    for _ in range(12):
        dA = rng.standard_normal((4, 4))
        dB = rng.standard_normal((4, 1))
        dx0 = rng.standard_normal(4)
        scale = np.sqrt(np.sum(dA ** 2) + np.sum(dB ** 2) + np.sum(dx0 ** 2))
        dA, dB, dx0 = dA / scale, dB / scale, dx0 / scale
        s = switch_time_sensitivity(A, B, x0, np.zeros(4), plan, dA, dB, dx0)
        assert s.valid
        ift = np.append(s.d_switches, s.d_t_f)
        fd = _fd(A, B, x0, plan, dA, dB, dx0, 1e-5)
        assert np.max(np.abs(ift - fd)) <= 1e-6 * (1 + np.max(np.abs(fd)))
        bad = switch_time_sensitivity(A, B, x0, np.zeros(4), plan, 1.01 * dA, dB, dx0)
        worse = np.max(np.abs(np.append(bad.d_switches, bad.d_t_f) - fd))
        if np.max(np.abs(s.d_switches)) > 1e-2:
            caught += worse > 1e-6 * (1 + np.max(np.abs(fd)))
    assert caught >= 6


def test_coalescing_switches_and_singular_jacobian_are_flagged():
    A, B, x0 = _two_mass_system()
    levels = ((1.0,), (-1.0,), (1.0,), (-1.0,))
    coal = BangBangPlan(switches=(1.0, 1.0, 3.0), t_f=4.0, levels=levels,
                        terminal_error=float("nan"))
    dA = np.zeros((4, 4))
    dA[3, 2] = -2.0
    s = switch_time_sensitivity(A, B, x0, np.zeros(4), coal, dA)
    assert not s.valid and "coalesce" in s.message and np.all(np.isnan(s.d_switches))
    same = BangBangPlan(switches=(1.0, 2.0, 3.0), t_f=4.0, levels=((1.0,),) * 4,
                        terminal_error=float("nan"))
    s = switch_time_sensitivity(A, B, x0, np.zeros(4), same, dA)
    assert not s.valid and "singular" in s.message and np.isnan(s.d_t_f)


def test_a_structure_with_too_few_unknowns_is_refused():
    A, B, x0 = _two_mass_system()
    with pytest.raises(InputError, match="levels"):
        solve_switch_times(A, B, x0, np.zeros(4), [[1], [-1], [1]], [0, 1, 2, 4.2])


# -------------------------------------------------------------- the frozen-plan residual
@pytest.fixture(scope="module")
def ch6_residual():
    from imsc_opt.sensitivity.coupled_residual import coupled_residual

    return coupled_residual("ch6")


def _independent_fraction(setup, arcs, T, factors, E_ref, w_ref):
    """Closed-form modal propagation (rotation about N_r / w_r^2, 5.78-5.81) of the
    forces ``arcs`` on modes of frequencies ``factors * w``."""
    from imsc_opt.minfuel.plan import propagate_arc

    c = setup.c
    w = setup.modal.frequencies[:c] * factors
    cuts = sorted({0.0, T} | {p for seq in arcs for a in seq for p in a[:2]})
    x1 = setup.initial.displacement[:c].astype(float).copy()
    x2 = setup.initial.velocity[:c].astype(float).copy()
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        if b <= a:
            continue
        mid = 0.5 * (a + b)
        F = np.array([sum(lv for s, e, lv in seq if s <= mid < e) for seq in arcs])
        N = setup.C @ F
        for r in range(c):
            x1[r], x2[r] = propagate_arc(float(w[r]), x1[r], x2[r], N[r], b - a)
    ww = np.where(w > 0, w, w_ref)
    return 0.5 * float(np.sum(x2 ** 2 + (ww * x1) ** 2)) / E_ref


def test_residual_is_zero_at_zero_perturbation(ch6_residual):
    k = ch6_residual.rows[0].errors.index(0.0)
    # both plans reach rest to ~1e-9 of the initial state (certified optimum: its exact
    # correction; IMSC: its audit), so the energy left is below (1e-7)^2
    for row in ch6_residual.rows:
        assert row.energy_fraction[k] <= 1e-14


def test_residual_is_quadratic_near_zero(ch6_residual):
    """The residual state is analytic in the error and 0 at 0, so the energy is
    ``a d^2 (1 + O(d))``: halving the error quarters it (continuity, and no jump at 0)."""
    errs = list(ch6_residual.rows[0].errors)
    for row in ch6_residual.rows:
        for d in (0.01, -0.01):
            big, small = row.energy_fraction[errs.index(d)], \
                row.energy_fraction[errs.index(d / 2)]
            if big > 1e-12:
                assert 0.2 <= small / big <= 0.3


def test_residual_agrees_with_independent_propagation(ch6_residual):
    setup = control_setup("ch6")
    r = ch6_residual
    w = setup.modal.frequencies[: setup.c]
    errs = list(r.rows[0].errors)
    k = errs.index(0.02)
    for row in r.rows:
        mask = np.ones(setup.c) if row.scenario == "all" else \
            np.eye(setup.c)[int(row.scenario.split()[1]) - 1]
        f = 1.0 + 0.02 * mask
        ind = _independent_fraction(setup, r.arcs[row.plan], r.horizon, f,
                                    r.reference_energy, float(w[w > 0].min()))
        assert abs(ind - row.energy_fraction[k]) <= 1e-12 + 1e-8 * ind
        # the tolerated error is where the independent residual is 1 %
        for t in (row.tolerated_below, row.tolerated_above):
            if t is not None:
                at = _independent_fraction(setup, r.arcs[row.plan], r.horizon,
                                           1.0 + t * mask, r.reference_energy,
                                           float(w[w > 0].min()))
                assert abs(at - r.tolerance) <= 1e-7
    # planted fault: the check's propagation on the nominal frequencies disagrees
    row = next(x for x in r.rows if x.scenario == "all")
    nominal = _independent_fraction(setup, r.arcs[row.plan], r.horizon, np.ones(setup.c),
                                    r.reference_energy, float(w[w > 0].min()))
    assert abs(nominal - row.energy_fraction[k]) > 1e-3


def test_imsc_and_global_side_by_side(ch6_residual):
    plans = {row.plan for row in ch6_residual.rows}
    assert plans == {"global", "imsc"} and ch6_residual.imsc_message == ""
    assert ch6_residual.imsc_fuel >= ch6_residual.global_fuel
    d = ch6_residual.to_dict()
    assert d["rows"][0]["plan"] == "global" and "tolerated_above" in d["rows"][0]


def test_two_mass_residual_has_the_global_rows_only():
    from imsc_opt.sensitivity.coupled_residual import coupled_residual

    r = coupled_residual("two_mass", errors=(-0.01, 0.0, 0.01))
    assert [x.scenario for x in r.rows] == ["mode 2", "all"]
    assert all(x.plan == "global" for x in r.rows) and "\n" not in r.imsc_message
    assert "rest-to-rest" in r.reference and r.rows[0].energy_fraction[1] <= 1e-14
    setup = control_setup("two_mass", imsc=False)
    ind = _independent_fraction(setup, r.arcs["global"], r.horizon,
                                np.array([1.0, 1.01]), r.reference_energy, SQ2)
    assert abs(ind - r.rows[0].energy_fraction[2]) <= 1e-12 + 1e-8 * ind


@pytest.mark.parametrize("kw, needle", [({"errors": [1.0]}, "domega/omega"),
                                        ({"errors": [-0.1, float("nan")]}, "domega/omega"),
                                        ({"tolerance": 0.0}, "tolerance")])
def test_residual_bad_input(kw, needle):
    from imsc_opt.sensitivity.coupled_residual import coupled_residual

    with pytest.raises(InputError, match=needle):
        coupled_residual("two_mass", **kw)


def test_the_user_guide_quotes_the_computed_tolerances(ch6_residual):
    """The ch6 tolerated errors quoted in docs/guide/gap.rst are this run's, rounded."""
    from pathlib import Path

    text = " ".join((Path(__file__).resolve().parents[1] / "docs" / "guide" / "gap.rst")
                    .read_text().split())
    rows = {(r.plan, r.scenario): r for r in ch6_residual.rows}

    def pct(v, digits):
        return f"{100 * v:.{digits}f}"

    g, i = rows[("global", "all")], rows[("imsc", "all")]
    assert f"tolerates ``{pct(g.tolerated_below, 2)} %`` to ``+{pct(g.tolerated_above, 2)} %``" \
        in text
    assert pct(i.tolerated_above, 2) == pct(-i.tolerated_below, 2)
    assert f"IMSC ``+-{pct(i.tolerated_above, 2)} %``" in text
    g3, i3 = rows[("global", "mode 3")], rows[("imsc", "mode 3")]
    assert f"mode 3 alone (``+-{pct(g3.tolerated_above, 1)} %`` global, " \
           f"``+-{pct(i3.tolerated_above, 1)} %`` IMSC)" in text
    assert pct(g3.tolerated_above, 1) == pct(-g3.tolerated_below, 1)
    g6, i6 = rows[("global", "mode 6")], rows[("imsc", "mode 6")]
    assert f"mode 6 alone (``{pct(g6.tolerated_below, 1)} %`` to " \
           f"``+{pct(g6.tolerated_above, 2)} %`` global, ``+-{pct(i6.tolerated_above, 1)} %``" \
           " IMSC)" in text


def test_the_user_guide_quotes_the_computed_plan(time_optimal):
    from pathlib import Path

    text = " ".join((Path(__file__).resolve().parents[1] / "docs" / "guide" / "gap.rst")
                    .read_text().split())
    r = time_optimal
    sw = r.plan.switches
    assert f"``t_f = {r.plan.t_f:.5f}`` s with switches at ``{sw[0]:.5f}``, " \
           f"``{sw[1]:.5f}`` and ``{sw[2]:.5f}`` s" in text
    d = ", ".join(f"{v:.4f}" for v in (*r.d_switches, r.d_t_f))
    assert f"``d(t1, t2, t3, t_f)/dk = ({d})`` s" in text
    assert f"``{r.residual_slope:.2f} |dk|``" in text


def test_report_marks_the_imsc_sections_as_not_applying(tmp_path, capsys):
    from imsc_opt.report.render import build_report

    rep = build_report("two_mass")
    secs = [r.section for r in rep.sections]
    assert "failed" not in {s.status for s in secs}
    lqr = next(s for s in secs if s.title.startswith("LQR closed loop"))
    assert lqr.status == "unavailable" and "IMSC does not apply" in lqr.note
