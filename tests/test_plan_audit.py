"""Every minimum-fuel plan audits itself before it is printed (issue 9, section 2).

The audit is tested against tampered plans (it must refuse them), and the plans the CLI
prints for extreme inputs are re-propagated here *independently*: each arc by the matrix
exponential of the augmented system ``[[0, 1, 0], [-w^2, 0, N], [0, 0, 0]]`` at 40
digits (mpmath), not by the package's closed-form arc formula.
"""

from __future__ import annotations

import json
from dataclasses import replace

import mpmath as mp
import numpy as np
import pytest

from imsc_opt.cli import main
from imsc_opt.errors import CertificationError
from imsc_opt.minfuel import elastic_plan, make_plan, rigid_plan
from imsc_opt.minfuel.audit import (
    TERMINAL_TOL,
    audit_design,
    audit_plan,
    certified_plan,
)


def independent_check(rep: dict):
    """(relative terminal error, fuel / lower bound, max |level| / bound) of a printed
    plan, from the matrix exponential at 40 digits.  The relative error is the terminal
    amplitude over r0 (elastic) or max(|x1|/L, |x2| T/L), L = |x1(0)| + |x2(0)| T (rigid),
    and never below the terminal certificate's max |x(T)| / max |x(0)|: the initial state
    alone, not the horizon or a slow frequency, sizes the miss."""
    mp.mp.dps = 40
    w = mp.mpf(rep["omega"])
    X1, X2 = (mp.mpf(v) for v in rep["x0"])
    # the dynamics are linear in (state, control) jointly: divide both by one size so
    # that expm's absolute accuracy is relative accuracy (entries of 1e-44 would be lost)
    sc = max([abs(X1), abs(X2)] + [abs(mp.mpf(a["level"])) for a in rep["arcs"]])
    x = mp.matrix([X1 / sc, X2 / sc, 1])
    fuel = mp.mpf(0)
    for a in rep["arcs"]:
        d = mp.mpf(a["end"]) - mp.mpf(a["start"])
        u = mp.mpf(a["level"])
        fuel += abs(u) * d
        A = mp.matrix([[0, 1, 0], [-w**2, 0, u / sc], [0, 0, 0]])
        x = mp.expm(A * d) * x
    x = x * sc
    if w > 0:
        r0 = mp.sqrt(X1**2 + (X2 / w) ** 2)
        err = mp.sqrt(x[0] ** 2 + (x[1] / w) ** 2) / r0
        lb = r0 * w
    else:
        T = mp.mpf(rep["final_time"])
        L = abs(X1) + abs(X2) * T
        err = max(abs(x[0]) / L, abs(x[1]) * T / L)
        lb = abs(X2)
    err = max(err, max(abs(x[0]), abs(x[1])) / max(abs(X1), abs(X2)))
    lev = max([abs(mp.mpf(a["level"])) for a in rep["arcs"]] + [0]) / mp.mpf(rep["bound"])
    return float(err), (float(fuel / lb) if lb > 0 else float("inf")), float(lev)


def run(capsys, args):
    code = main(["minfuel", *args, "--json"])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


# --------------------------------------------------------------------- tampered plans
def test_audit_passes_a_true_plan_and_refuses_a_plan_that_misses_rest():
    p = elastic_plan([-0.5, 0.2], 3.0, 1.0, 4.0)
    a = audit_plan(p, [-0.5, 0.2], 3.0, 1.0, 4.0)
    assert a.passed and a.reasons == () and a.terminal_error_relative < 1e-12
    # move one switch by 1e-6 s: the plan no longer ends at rest
    e = p.ends.copy()
    e[1] += 1e-6
    s = np.concatenate([[0.0], e[:-1]])
    bad = make_plan(3.0, p.x0, s, e, p.levels, bound=1.0, horizon=4.0,
                    infimum_fuel=p.infimum_fuel)
    a = audit_plan(bad, [-0.5, 0.2], 3.0, 1.0, 4.0)
    assert not a.passed and "misses rest" in a.reasons[0]
    assert a.terminal_error_relative > TERMINAL_TOL


def test_audit_refuses_fuel_below_the_infimum_levels_above_the_bound_and_wrong_x0(
        monkeypatch):
    import imsc_opt.minfuel.audit as audit

    p = elastic_plan([0.0, 0.2], 3.0, 1.0, strokes=3)
    lb = 0.2                                  # r0 w = |xi0'| for xi0 = 0
    cheap = make_plan(3.0, p.x0, p.starts, p.ends, 0.9 * p.levels, bound=1.0,
                      infimum_fuel=lb)
    assert cheap.fuel < lb
    a = audit_plan(cheap, [0.0, 0.2], 3.0, 1.0)
    # a cheap plan cannot reach rest: the fuel it spends is consistent with its miss
    assert not a.passed and "misses rest" in a.reasons[0]
    # the fuel bound is a theorem, not a propagation: with a propagation that wrongly
    # reports rest, the cheap plan is still refused
    monkeypatch.setattr(audit, "propagate_arc", lambda w, x1, x2, u, d: (0.0 * x1, 0.0 * x2))
    a = audit_plan(cheap, [0.0, 0.2], 3.0, 1.0)
    assert a.terminal_error_relative == 0.0
    assert not a.passed and a.reasons == (
        f"fuel {cheap.fuel!r} is below the proven lower bound {lb!r} (r0 w, 5.97)",)
    monkeypatch.undo()
    a = audit_plan(p, [0.0, 0.2], 3.0, 0.5)   # claimed bound smaller than the levels
    assert not a.passed and any("exceeds the bound" in r for r in a.reasons)
    a = audit_plan(p, [0.0, 0.25], 3.0, 1.0)  # a plan of another problem
    assert not a.passed and "not the problem's" in a.reasons[0]
    q = rigid_plan([1.0, 0.0], 1.0, 5.0)
    a = audit_plan(q, [1.0, 0.0], 0.0, 1.0, 4.0)   # ends after the horizon
    assert not a.passed and any("after the horizon" in r for r in a.reasons)


def test_cli_exits_3_with_one_line_when_the_plan_fails_its_audit(capsys, monkeypatch):
    import imsc_opt.minfuel.synthesis as syn

    true_plan = syn.modal_plan

    def tampered(*args, **kw):
        p = true_plan(*args, **kw)
        return make_plan(p.omega, p.x0, p.starts, p.ends, 0.999 * p.levels, bound=p.bound,
                         horizon=p.horizon, infimum_fuel=p.infimum_fuel)

    monkeypatch.setattr(syn, "modal_plan", tampered)
    code, out, err = run(capsys, ["--omega", "3", "--x0", "-0.5", "0.2", "--bound", "1",
                                  "--horizon", "4"])
    assert code == 3 and out == ""
    assert err.count("\n") == 1 and "failed its audit" in err and "misses rest" in err


def test_design_audit_refuses_a_false_actuator_claim():
    from imsc_opt.minfuel import design_case

    d = design_case("ch6", bound=100.0)
    assert audit_design(d).passed
    flipped = replace(d.synthesis, within_bounds=~d.synthesis.within_bounds)
    a = audit_design(replace(d, synthesis=flipped))
    assert not a.passed and all("actuator" in r for r in a.reasons) and len(a.reasons) == 6
    scaled = replace(d.synthesis, fuel=0.5 * d.synthesis.fuel)
    a = audit_design(replace(d, synthesis=scaled))
    assert not a.passed and any("recomputed" in r for r in a.reasons)


# ------------------------------------------------------------------- extreme inputs
#: inputs that printed a wrong plan before the audit (missed rest, or fuel below the
#: infimum) and are now computed correctly (scaled variables, thin strokes keeping their
#: impulse): each must pass the audit and the independent check
COMPUTED = [
    ["--omega", "1", "--x0", "1", "0", "--bound", "1e13", "--horizon", "10"],
    ["--omega", "3", "--x0", "1e-12", "0", "--bound", "1", "--horizon", "4"],
    ["--omega", "12.710283008447634", "--x0", "0", "1.5173309078345451e-12",
     "--bound", "14", "--horizon", "5"],
    ["--omega", "1", "--x0", "1", "0", "--bound", "1", "--strokes", "1000"],
    ["--omega", "1", "--x0", "1e-9", "0", "--bound", "1e-9", "--horizon", "10"],
    ["--omega", "1", "--x0", "1e200", "0", "--bound", "1e200", "--horizon", "10"],
    ["--omega", "0", "--x0", "1", "0", "--bound", "1e13", "--horizon", "1"],
    ["--omega", "0", "--x0", "1", "0", "--bound", "1e-9", "--horizon", "1e5"],
    ["--omega", "0", "--x0", "1", "0", "--bound", "1", "--horizon", "1e9"],
    ["--omega", "0", "--x0", "1", "0", "--bound", "1", "--horizon", "1e15"],
    ["--omega", "0", "--x0", "1e-200", "0", "--bound", "1", "--horizon", "1"],
    ["--omega", "0", "--x0", "-1", "1e-7", "--bound", "1e13"],
    ["--omega", "0", "--x0", "1", "0", "--bound", "1e-300", "--horizon", "1e160"],
    ["--omega", "1", "--x0", "1e-200", "0", "--bound", "1", "--horizon", "10"],
    ["--omega", "1e-4", "--x0", "1", "0", "--bound", "1", "--horizon", "10"],   # refined
]

#: inputs refused with one line: exit 2 (outside the supported range, named) or 3 (the
#: audit found the plan inaccurate: the near-rigid limit w T << 1 of a displaced mode)
REFUSED = [
    (["--omega", "1", "--x0", "1", "0", "--bound", "1e-9", "--horizon", "1e10"], 2, "strokes"),
    (["--omega", "1", "--x0", "1", "0", "--bound", "1", "--horizon", "1e9"], 2, "strokes"),
    (["--omega", "1e8", "--x0", "1e-16", "0", "--bound", "1", "--horizon", "10"], 2,
     "strokes"),
    (["--omega", "1", "--x0", "1", "0", "--bound", "1", "--strokes", "1000000"], 2,
     "at most 100,000 plan strokes"),
    (["--omega", "1e-300", "--x0", "1", "0", "--bound", "1", "--horizon", "10"], 2,
     "r0 w^2 / Nhat"),
    (["--omega", "1e-150", "--x0", "1", "0", "--bound", "1", "--horizon", "10"], 2,
     "r0 w^2 / Nhat"),
    (["--omega", "1e-8", "--x0", "1", "0", "--bound", "1", "--horizon", "10"], 3,
     "misses rest"),
    # float64 times near 1e9 s are 1.2e-7 s apart: the plan misses rest by 1e-7 of the
    # initial state (it was judged against |x2(0)| T = 1e9 and passed)
    (["--omega", "0", "--x0", "1", "1", "--bound", "1", "--horizon", "1e9"], 3,
     "misses rest"),
    # near-rigid: the closed form ends with xi' = 0.5 left (it was judged against the
    # amplitude r0 = 1e9 and, after a refinement of the velocity only, xi = 0.5 passed)
    (["--omega", "1e-9", "--x0", "0", "1", "--bound", "1", "--horizon", "100"], 3,
     "misses rest"),
    # a bound of 1e16 over 2e-8 s: the arcs' increments are 1e6 times the state and cancel,
    # so float64 cannot see the plan's miss (1e-8 of the state at 40 digits; the float64
    # propagation said 2e-16): refused with the rounding floor
    (["--omega", "100", "--x0", "1", "0", "--bound", "1e16", "--horizon",
      "1.999999999999583e-08"], 3, "cannot be checked in float64"),
    (["--omega", "nan", "--x0", "1", "0", "--bound", "1", "--horizon", "10"], 2, "omega"),
    (["--omega", "-1", "--x0", "1", "0", "--bound", "1", "--horizon", "10"], 2, "omega"),
    (["--omega", "1", "--x0", "inf", "0", "--bound", "1", "--horizon", "10"], 2, "x0"),
    (["--omega", "1", "--x0", "1", "0", "--bound", "-1", "--horizon", "10"], 2, "bound"),
    (["--omega", "1", "--x0", "1", "0", "--bound", "inf", "--horizon", "10"], 2, "bound"),
    (["--omega", "0", "--x0", "1", "0", "--bound", "1", "--horizon", "nan"], 2, "horizon"),
    (["--omega", "0", "--x0", "1", "0", "--bound", "1", "--horizon", "-1"], 2, "horizon"),
]


@pytest.mark.parametrize("args", COMPUTED, ids=lambda a: " ".join(a))
def test_extreme_inputs_are_computed_correctly(capsys, args):
    code, out, err = run(capsys, args)
    assert code == 0, err
    rep = json.loads(out)
    assert rep["audit"]["passed"] and rep["audit"]["reasons"] == []
    err_rel, fuel_ratio, lev = independent_check(rep)
    assert err_rel <= TERMINAL_TOL                       # at rest, checked independently
    assert fuel_ratio >= 1 - 1e-12                       # not below r0 w or |x2(0)|
    assert lev <= 1.0                                    # every |N| <= Nhat
    assert rep["audit"]["terminal_error_relative"] <= TERMINAL_TOL


@pytest.mark.parametrize("args,code,word", REFUSED, ids=lambda a: " ".join(a)
                         if isinstance(a, list) else str(a))
def test_extreme_inputs_are_refused_with_one_line(capsys, args, code, word):
    got, out, err = run(capsys, args)
    assert got == code and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err and word in err


def test_sweep_task_fails_the_row_of_a_plan_failing_its_audit():
    from imsc_opt.sweep import elastic_minfuel_task, rigid_minfuel_task

    ok = rigid_minfuel_task({"x1": 1.0, "x2": 0.0, "bound": 1.0, "horizon": 1e9})
    assert ok["terminal_error_relative"] <= TERMINAL_TOL and ok["fuel_lower_bound"] == 0.0
    with pytest.raises(CertificationError, match="misses rest"):
        elastic_minfuel_task({"x1": 1.0, "x2": 0.0, "omega": 1e-8, "bound": 1.0,
                              "horizon": 10.0})


def test_closed_form_reaches_rest_at_small_w_T_and_refinement_repairs_a_missed_switch():
    from dataclasses import replace

    from imsc_opt.minfuel.audit import refine_switches

    # w T = 1e-3 from a displaced state: the two cut strokes come from their own closed
    # form (no cancellation of a +- beta), so the plan reaches rest to ~1e-12 (the window
    # form missed by ~1e-8 here)
    p = elastic_plan([1.0, 0.0], 1e-4, 1.0, 10.0)
    a = audit_plan(p, [1.0, 0.0], 1e-4, 1.0, 10.0)
    assert a.passed and a.terminal_error_relative < 1e-10
    # a switch time off by 1e-8 of itself misses rest; refine_switches corrects it
    k = int(np.flatnonzero(p.levels == 0)[0])
    ts = np.concatenate([p.starts, p.ends[-1:]])
    ts[k] *= 1 + 1e-8
    bad = replace(p, starts=ts[:-1], ends=ts[1:])
    a = audit_plan(bad, [1.0, 0.0], 1e-4, 1.0, 10.0)
    assert not a.passed and "misses rest" in a.reasons[0]
    q = refine_switches(bad, [1.0, 0.0], 1e-4, 10.0)
    b = audit_plan(q, [1.0, 0.0], 1e-4, 1.0, 10.0)
    assert b.passed and b.terminal_error_relative < 1e-3 * a.terminal_error_relative
    assert np.array_equal(q.levels, p.levels) and q.final_time <= 10.0
    assert q.fuel == pytest.approx(p.fuel, rel=1e-6) and "refined" in q.message
    _, c = certified_plan(1e-4, [1.0, 0.0], 1.0, 10.0)
    assert c.passed


def test_certified_plan_returns_the_audit():
    p, a = certified_plan(2.0, [0.0, 1.0], 1.0, strokes=4)
    assert a.passed and a.fuel_lower_bound == pytest.approx(1.0, rel=1e-15)
    assert a.fuel == p.fuel and p.fuel >= 1.0


# ------------------------------------------------------------- a case uses the case
def test_case_uses_its_bounds_and_minfuel_horizon_unless_flags_are_given(capsys, tmp_path):
    code, out, _ = run(capsys, ["ch6-m180"])
    rep = json.loads(out)
    assert code == 0 and rep["actuator_bound"] == [180.0] * 6
    assert rep["audit"]["passed"] and rep["modes"][0]["audit"]["passed"]
    f = tmp_path / "own.toml"
    f.write_text('base = "ch6-m180"\nname = "own"\n[minfuel]\nhorizon = 7.0\n')
    rep = json.loads(run(capsys, [str(f)])[1])
    assert rep["horizon"] == 7.0 and rep["actuator_bound"] == [180.0] * 6
    rep = json.loads(run(capsys, [str(f), "--bound", "100", "--horizon", "6"])[1])
    assert rep["horizon"] == 6.0 and rep["actuator_bound"] == [100.0] * 6


def test_free_case_mode_with_a_tiny_state_is_at_rest_and_not_below_its_infimum(capsys):
    # mode 6 of the free lattice is excited at ~1e-12 (r0 w^2 / Nhat ~ 5e-13): before the
    # audit its 18-stroke plan missed rest by 1 % and spent 1 % less than r0 w
    code, out, err = run(capsys, ["free"])
    assert code == 0, err
    rep = json.loads(out)
    assert rep["audit"]["passed"]
    for m in rep["modes"]:
        if not m["arcs"]:
            continue
        e, f, lev = independent_check(m)
        assert e <= TERMINAL_TOL and f >= 1 - 1e-12 and lev <= 1.0, m["mode"]


def _property_settings():
    from hypothesis import settings
    from hypothesis_profiles import examples

    return settings(max_examples=examples(60))


def test_every_printed_plan_passes_an_independent_propagation():
    """Property: over states from 1e-100 to 1e100, bounds making r0 w^2 / Nhat from
    1e-12 to 10, horizons from the minimum time to 100 times it, and stroke counts, a
    plan :func:`certified_plan` returns (i.e. would print) is at rest within the audit's
    tolerance and not below r0 w / |x2(0)| by the 40-digit matrix exponential, or the
    input is refused with an InputError or CertificationError."""
    from hypothesis import given
    from hypothesis import strategies as st

    from imsc_opt.errors import InputError
    from imsc_opt.minfuel import modal_minimum_time

    @_property_settings()
    @given(st.booleans(), st.floats(-3, 3), st.floats(-100, 100), st.floats(-np.pi, np.pi),
           st.floats(-12, 1), st.sampled_from([0.0, 1e-9, 1e-3, 1.0, 99.0, -1.0]),
           st.integers(1, 30))
    def check(rigid, lw, lr, ph, lrho, factor, n):
        w = 0.0 if rigid else 10.0 ** lw
        r = 10.0 ** lr
        x0 = [r * np.cos(ph), r * np.sin(ph) * (w if w > 0 else 1.0)]
        if w > 0:
            N = float(np.hypot(x0[0], x0[1] / w) * w * w / 10.0 ** lrho)
        else:
            N = float(r / 10.0 ** (2 * lrho / 12))
        try:
            if factor < 0 and w > 0:
                p, a = certified_plan(w, x0, N, strokes=n)
            else:
                T = modal_minimum_time(w, x0, N) * (1.0 + max(factor, 0.0))
                p, a = certified_plan(w, x0, N, T)
        except (InputError, CertificationError):
            return
        rep = p.to_dict()
        e, f, lev = independent_check(rep)
        assert a.passed and e <= TERMINAL_TOL and f >= 1 - 1e-12 and lev <= 1.0

    check()


def test_sweep_rows_of_plans_not_at_rest_fail():
    """The sweep tasks audit like minfuel: the near-rigid plan that ends with xi' = 0.5
    (w = 1e-9, x0 = (0, 1), T = 100 s) is a failed row, not 'ok'; the same mode over
    1000 s, at rest to 3e-13 of the initial state, is a row."""
    from imsc_opt.errors import CertificationError
    from imsc_opt.sweep.tasks import elastic_minfuel_task

    p = {"omega": 1e-9, "x1": 0.0, "x2": 1.0, "bound": 1.0, "horizon": 100.0}
    with pytest.raises(CertificationError, match="misses rest"):
        elastic_minfuel_task(p)
    row = elastic_minfuel_task({**p, "horizon": 1000.0})
    assert row["exists"] and row["terminal_error_relative"] <= TERMINAL_TOL
