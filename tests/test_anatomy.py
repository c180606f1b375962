"""The anatomy of the decomposition gap (issue 10, sect. 1-2): the certified ladder
J_global <= J_box <= J_imsc, the product identity, the allocated bounds, the minimum
times and an independent check of the Farkas certificate."""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla

from imsc_opt.cli import main
from imsc_opt.errors import InputError

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def ch6():
    from imsc_opt.anatomy.ladder import gap_anatomy
    from imsc_opt.control_setup import control_setup

    s = control_setup("ch6")
    return s, gap_anatomy(s, s.case.bounds(s.c), 5.0, method="auto")


def _independent_phi0(problem, nu, cells=50_000):
    """``phi_0(nu) = nu . d - sum_i M_i int |g_i|`` by midpoint quadrature with
    scipy.linalg.expm (not the closed-form maps of the package: a fresh exponential every
    1000 cells, the exponential of one cell in between), minus a proven error
    bound of the quadrature: ``G2_i >= max |g_i''|`` from the undamped modes
    (``p_(2r+1)(s) = nu_(2r+1) cos(w s) + nu_(2r) sin(w s) / w``) and, per cell, the
    slope bound ``L = |g'(mid)| + G2 dt / 2``; a cell with ``|g(mid)| > L dt / 2`` has no
    zero of ``g``, so the midpoint error of ``|g|`` there is at most ``G2 dt^3 / 24``;
    elsewhere at most ``L dt^2 / 4``."""
    T, A, B = problem.T, problem.A, problem.B
    d = sla.expm(A * T) @ problem.x0 - problem.target
    dt = T / cells
    w = np.sqrt(np.maximum(-np.diag(A, -1)[::2], 0))
    v1, v0 = nu[1::2], nu[0::2]
    R = np.hypot(v1, np.divide(v0, w, out=np.zeros_like(v0), where=w > 0))
    G2 = (w**2 * R) @ np.abs(B[1::2, :]) * (1 + 1e-9)
    integral = np.zeros(problem.m)
    err = np.zeros(problem.m)
    step = sla.expm(-A.T * dt)  # p(t + dt) = expm(-A^T dt) p(t)
    chunk = 1000  # a fresh expm every chunk: the recurrence's rounding stays ~1e3 eps
    for k0 in range(0, cells, chunk):
        tm = (np.arange(k0, min(cells, k0 + chunk)) + 0.5) * dt
        p = np.empty((tm.size, nu.size))
        p[0] = sla.expm(A.T * (T - tm[0])) @ nu
        for k in range(1, tm.size):
            p[k] = step @ p[k - 1]
        g = p @ B
        slope = np.abs(p @ (A @ B))                     # |g'| = |B^T A^T p|
        L = slope + G2 * dt / 2
        integral += np.abs(g).sum(axis=0) * dt
        kink = np.abs(g) <= L * dt / 2
        err += np.where(kink, L * dt**2 / 4, G2 * dt**3 / 24).sum(axis=0)
    return float(nu @ d - problem.bounds @ (integral + err))


def test_ladder_ch6(ch6):
    _, a = ch6
    assert a.J_global_lower <= a.J_global
    assert a.J_box is not None and a.J_box_lower is not None
    assert a.J_global_lower <= a.J_box and a.J_box_lower <= a.J_box
    assert a.imsc_within_bounds and a.J_box_lower <= a.J_imsc
    assert a.box_width < 1e-4
    # the upper bound's control is admissible: bounds, box and rest by exact propagation
    assert a.box.max_force_ratio <= 1.0 and a.box.max_box_ratio <= 1.0
    assert a.box.terminal_error <= 1e-9


def test_a_wide_box_interval_is_not_reported_as_j_box(ch6, monkeypatch):
    """A box interval wider than ``BOX_WIDTH_TOL`` leaves ``J_box`` and the losses None
    and says why, with the interval (here the tolerance is set below ch6's 1.7e-5)."""
    from imsc_opt.anatomy import ladder, rungs

    s, a = ch6
    monkeypatch.setattr(rungs, "BOX_WIDTH_TOL", a.box_width / 2)
    b = ladder.gap_anatomy(s, s.case.bounds(s.c), 5.0, method="auto", J_imsc=a.J_imsc,
                           imsc_within_bounds=a.imsc_within_bounds, J_global=a.J_global,
                           J_global_lower=a.J_global_lower, allocation=False,
                           minimum_time=False)
    assert b.J_box is None and b.loss_box is None and b.loss_objective is None
    assert b.box_message.startswith("not certified: interval [")
    assert b.J_box_lower == pytest.approx(a.J_box_lower, rel=1e-12)


def test_product_identity(ch6):
    _, a = ch6
    assert a.loss_objective * a.loss_box == pytest.approx(a.ratio, rel=1e-14)
    lo, hi = a.loss_objective_interval
    assert lo <= a.loss_objective <= hi
    lo, hi = a.loss_box_interval
    assert lo <= a.loss_box <= hi and lo >= 1.0


def test_allocated_bounds_in_polytope(ch6):
    s, a = ch6
    N = np.asarray(a.bounds_allocated)
    M = np.asarray(a.bounds)
    assert np.all(N >= 0)
    assert np.all(np.abs(np.linalg.inv(s.C)) @ N <= M)
    assert a.allocation.max_force_ratio <= 1.0
    assert a.allocation.convexity.decreasing and a.allocation.convexity.convex
    # the allocated design is a closed-form IMSC design: recompute its fuel
    from imsc_opt.anatomy.allocation import design_fuel

    X = np.column_stack([s.initial.displacement[:s.c], s.initial.velocity[:s.c]])
    fuel, peak = design_fuel(s.omega_controlled, X, s.C, M, N, a.horizon)
    assert fuel == pytest.approx(a.J_imsc_allocated, rel=1e-12) and peak <= 1.0
    # never worse than (5.23) scaled into the polytope (one of its starts)
    from imsc_opt.minfuel.bounds import modal_bounds

    b = modal_bounds(s.C, M, omega=s.omega_controlled).Nhat
    lam = float(np.min(M / (np.abs(np.linalg.inv(s.C)) @ b)))
    assert a.J_imsc_allocated <= design_fuel(s.omega_controlled, X, s.C, M, lam * b,
                                             a.horizon)[0] * (1 + 1e-12)


def test_minimum_times_ch6(ch6):
    s, a = ch6
    mt = a.minimum_time
    assert mt.global_lower is not None and mt.global_lower < mt.global_
    assert (mt.global_ - mt.global_lower) / mt.global_ < 1e-3
    assert mt.global_ <= mt.imsc_allocated * (1 + 1e-6)
    # the allocated minimum-time bounds are admissible and reach rest in that time
    from imsc_opt.anatomy.min_time import imsc_minimum_time

    N = np.asarray(mt.allocated_bounds)
    assert np.all(np.abs(np.linalg.inv(s.C)) @ N <= np.asarray(a.bounds))
    X = np.column_stack([s.initial.displacement[:s.c], s.initial.velocity[:s.c]])
    assert imsc_minimum_time(s.omega_controlled, X, N) <= mt.imsc_allocated


def test_farkas_checked_independently(ch6):
    s, a = ch6
    from imsc_opt.optimum import global_problem

    f = a.minimum_time.farkas
    prob = global_problem(s, a.bounds, f.T)
    assert _independent_phi0(prob, f.nu) > 0
    # and the same vector proves nothing at the proven feasible horizon
    assert _independent_phi0(prob.with_horizon(a.minimum_time.global_ * 1.01), f.nu) < 0


def _random_case(seed, c=3):
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system

    rng = np.random.default_rng(seed)
    w = np.sort(rng.uniform(0.5, 4.0, c))
    C = rng.normal(size=(c, c))
    x0 = rng.normal(size=(c, 2)) * 0.05
    M = np.full(c, 2.0)
    A, B = modal_system(w, C)
    return w, C, x0, M, A, B, fuel_problem


def test_ladder_random_small_case():
    from imsc_opt.anatomy.box import box_optimum
    from imsc_opt.minfuel.synthesis import design_modes
    from imsc_opt.optimum import certified_optimum

    w, C, X, M, A, B, fuel_problem = _random_case(7)
    d = design_modes(w, X, C, M, None)
    T = 1.5 * d.horizon
    d = design_modes(w, X, C, M, T)
    prob = fuel_problem(A, B, X.reshape(-1), T, M)
    g = certified_optimum(prob, 1000, "auto")
    b = box_optimum(prob, C, d.bounds.Nhat, 1000)
    assert b.feasible and b.lower <= b.upper
    assert g.lower <= b.upper
    if np.all(d.synthesis.within_bounds):
        assert b.lower <= d.fuel
    assert (d.fuel / b.upper) * (b.upper / g.fuel) == pytest.approx(d.fuel / g.fuel,
                                                                     rel=1e-14)


def test_box_lower_bound_is_a_lower_bound_for_any_multiplier():
    """Weak duality holds for any (nu, y), not only the LP's: random multipliers give
    values below the feasible upper bound."""
    from imsc_opt.anatomy.box import box_lower_bound, box_optimum
    from imsc_opt.minfuel.bounds import modal_bounds

    w, C, X, M, A, B, fuel_problem = _random_case(3)
    Nhat = modal_bounds(C, M, omega=w).Nhat
    prob = fuel_problem(A, B, X.reshape(-1), 6.0, M)
    b = box_optimum(prob, C, Nhat, 400)
    rng = np.random.default_rng(0)
    for _ in range(5):
        nu = rng.normal(size=prob.n) * 3
        y = rng.normal(size=(50, C.shape[0]))
        lo, _, _ = box_lower_bound(prob, C, Nhat, nu, y, prob.T / 50)
        assert lo <= b.upper


def test_zero_disturbance():
    from imsc_opt.anatomy.allocation import allocate
    from imsc_opt.anatomy.min_time import global_minimum_time

    w, C, X, M, A, B, fuel_problem = _random_case(1)
    prob = fuel_problem(A, B, np.zeros(A.shape[0]), 2.0, M)
    assert global_minimum_time(prob) == (0.0, 0.0, None, None)
    al = allocate(w, np.zeros_like(X), C, M, 2.0)
    assert al.fuel == 0.0 and al.bounds == (0.0,) * len(w)


def test_degenerate_C_refused():
    from imsc_opt.anatomy.allocation import allocate

    w, C, X, M, *_ = _random_case(2)
    C[1] = C[0]
    with pytest.raises((InputError, np.linalg.LinAlgError)):
        allocate(w, X, C, M, 5.0)


def test_horizon_below_minimum_time_exit_2(capsys):
    assert main(["gap", "ch6", "--horizon", "0.001", "--json"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "horizon" in err and "minimum time" in err


def test_json_keys(ch6):
    _, a = ch6
    d = json.loads(json.dumps(a.to_json()))
    for key in ("J_box", "J_box_lower", "loss_objective", "loss_box", "J_imsc_allocated",
                "bounds_allocated", "minimum_time"):
        assert key in d
    assert set(d["minimum_time"]) >= {"imsc", "imsc_allocated", "global", "global_lower"}


def test_cli_gap_json_carries_the_anatomy(ch6, capsys, monkeypatch):
    """The CLI wiring: gap --json prints the anatomy that optimality_gap returns (computed
    once, by the fixture), from the gap's own design and certified optimum."""
    import imsc_opt.anatomy.rungs as rungs

    _, a = ch6
    seen = {}

    def fake(setup, M, T, prob, Nhat, **kw):
        seen.update(kw, horizon=T)
        return a

    monkeypatch.setattr(rungs, "anatomy_rungs", fake)
    assert main(["gap", "ch6", "--json", "--steps", "400", "--method", "auto"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["J_box"] == a.J_box and d["minimum_time"]["global"] == a.minimum_time.global_
    assert seen["J_global"] == d["J_global"] and seen["horizon"] == d["horizon"]
    assert seen["J_global_lower"] == d["J_global_lower"] and seen["J_imsc"] == d["J_imsc"]
    assert main(["gap", "ch6", "--steps", "400", "--method", "auto"]) == 0
    out = capsys.readouterr().out
    assert "ladder" in out and "loss_objective" in out and "minimum times" in out
    assert main(["gap", "ch6", "--json", "--steps", "400", "--method", "auto",
                 "--no-anatomy"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["J_box"] is None and d["minimum_time"] is None


def test_fine_verdicts_of_the_interior_point_method_match_the_simplex(monkeypatch):
    """The fine bisection's verdicts come from HiGHS' interior point method
    (:data:`FINE_METHOD`); forced to the dual simplex instead, the bisection ends at the
    same fine minimum time within its tolerance, and both are proven on both sides."""
    import imsc_opt.anatomy.min_time as mt
    import imsc_opt.optimum.box_lp as bl

    w, C, X, M, A, B, fuel_problem = _random_case(3)
    prob = fuel_problem(A, B, X.reshape(-1), 5.0, M)
    methods = []
    real = bl.solve_box_lp

    def spy(*a, method="highs-ds", **k):
        methods.append(method)
        return real(*a, method=method, **k)

    monkeypatch.setattr(bl, "solve_box_lp", spy)
    up, _, lo, f = mt.global_minimum_time(prob, steps=400)
    assert set(methods) == {mt.FINE_METHOD} == {"highs-ipm"}
    monkeypatch.setattr(mt, "FINE_METHOD", "highs-ds")
    methods.clear()
    up2, _, lo2, f2 = mt.global_minimum_time(prob, steps=400)
    assert set(methods) == {"highs-ds"}
    assert up2 == pytest.approx(up, rel=2 * mt.FINE_RTOL)
    assert f.proven and f2.proven and lo < up and lo2 < up2


def test_a_fine_time_far_below_the_coarse_one_widens_the_bracket(monkeypatch):
    """When the first trial below the coarse time is still feasible, the bracket widens
    to the next of :data:`FINE_GAPS` (and to 0 after the last): the same minimum time
    as from the default first bracket."""
    import imsc_opt.anatomy.min_time as mt
    import imsc_opt.optimum.box_lp as bl

    w, C, X, M, A, B, fuel_problem = _random_case(3)
    prob = fuel_problem(A, B, X.reshape(-1), 5.0, M)
    up, _, lo, _ = mt.global_minimum_time(prob, steps=400)
    tried = []
    real = bl.solve_box_lp

    def spy(p, *a, **k):
        tried.append(p.T)
        return real(p, *a, **k)

    monkeypatch.setattr(bl, "solve_box_lp", spy)
    for gaps in ((1e-9,) + mt.FINE_GAPS, (1e-9, 1e-8)):
        tried.clear()
        monkeypatch.setattr(mt, "FINE_GAPS", gaps)
        up2, _, lo2, f2 = mt.global_minimum_time(prob, steps=400)
        # the first two trials were feasible: the bracket moved past them
        assert tried[1] == pytest.approx(tried[0] * (1 - 1e-9), rel=1e-12)
        assert up2 == pytest.approx(up, rel=2 * mt.FINE_RTOL)
        assert f2.proven and lo2 < up2


def test_box_lp_method_is_checked_and_both_methods_agree():
    """``solve_box_lp(method=...)`` accepts the two HiGHS methods and names the input
    otherwise; on a feasible horizon both reach the same minimum fuel (to the LP's
    tolerance)."""
    import imsc_opt.optimum.box_lp as bl

    w, C, X, M, A, B, fuel_problem = _random_case(4)
    prob = fuel_problem(A, B, X.reshape(-1), 5.0, M)
    none = np.zeros((0, prob.m))
    with pytest.raises(InputError, match="method"):
        bl.solve_box_lp(prob, 200, none, np.zeros(0), method="simplex")
    ds = bl.solve_box_lp(prob, 200, none, np.zeros(0))
    ipm = bl.solve_box_lp(prob, 200, none, np.zeros(0), method="highs-ipm")
    assert ipm.fuel == pytest.approx(ds.fuel, rel=1e-7)


def test_box_verdict_is_the_global_optimums_rule():
    """[lower, upper] of J_box: certified only within CERT_TOL, a negative interval beyond
    the rounding margin is invalid (an error in one of the bounds), an interval wider
    than CERT_TOL is valid but only proven bounds."""
    from types import SimpleNamespace

    from imsc_opt.anatomy.box import box_verdict
    from imsc_opt.optimum.certificate import CERT_TOL

    terms = SimpleNamespace(cells=1000, linear_term=1.0, penalty=0.0)
    m, valid, cert, why = box_verdict(1.0, 1.0 - 0.5 * CERT_TOL, terms)
    assert valid and cert and why == "" and 0 < m < 1e-9
    assert box_verdict(1.0, 1.0 - 2 * CERT_TOL, terms)[1:3] == (True, False)
    _, valid, cert, why = box_verdict(1.0, 1.0 + 1e-6, terms)
    assert not valid and not cert and why.startswith("negative interval")
    assert box_verdict(1.0, 1.0 + 0.5 * m, terms)[1:3] == (True, True)   # rounding
    assert box_verdict(None, 0.5, terms, "leaves the box")[1:] == (
        False, False, "upper bound not feasible: leaves the box")


def test_j_box_wider_than_cert_tol_is_reported_as_bounds(ch6):
    """ch6's box interval (1.7e-5) is valid but wider than the global optimum's 1e-6:
    J_box and the losses are printed as proven bounds, certified false."""
    from imsc_opt.optimum.certificate import CERT_TOL

    _, a = ch6
    assert a.box.valid and not a.box.certified and a.box_width > CERT_TOL
    assert a.J_box is not None and a.J_box_certified is False and a.loss_certified is False
    assert a.box_message.startswith("proven bounds [")
    d = a.to_json()
    assert d["J_box_certified"] is False and d["loss_certified"] is False
    assert d["minimum_time"]["certified"] is a.minimum_time.certified


def test_a_negative_box_interval_is_refused(ch6, monkeypatch):
    """A box lower bound planted 1e-3 above the feasible upper bound (a fault in one of
    the bounds) is refused: no J_box, no lower bound, no (inverted) loss interval."""
    from imsc_opt.anatomy import box as box_mod
    from imsc_opt.anatomy import ladder

    real = box_mod._lower_terms

    def planted(problem, C, Nhat, nu, y, h, reference):
        lo, ierr, cells, linear, penalty = real(problem, C, Nhat, nu, y, h, reference)
        return lo + 1e-3 * abs(reference), ierr, cells, linear, penalty

    monkeypatch.setattr(box_mod, "_lower_terms", planted)
    s, a = ch6
    b = ladder.gap_anatomy(s, s.case.bounds(s.c), 5.0, method="auto", J_imsc=a.J_imsc,
                           imsc_within_bounds=a.imsc_within_bounds, J_global=a.J_global,
                           J_global_lower=a.J_global_lower, allocation=False,
                           minimum_time=False)
    assert b.box is not None and b.box.feasible and not b.box.valid
    assert b.J_box is None and b.J_box_lower is None and b.loss_box_interval is None
    assert b.loss_objective_interval is None and not b.J_box_certified
    assert b.box_message.startswith("refused: negative interval")


def test_minimum_time_bracket_certified_only_within_cert_tol():
    from imsc_opt.anatomy.min_time import MinimumTimes

    def mt(lo, hi=1.0):
        return MinimumTimes(imsc=2.0, imsc_allocated=1.5, allocated_bounds=(1.0,),
                            global_=hi, global_lower=lo, farkas=None, global_fuel=1.0)

    assert mt(1 - 5e-7).certified and mt(1 - 5e-7).global_width == pytest.approx(5e-7)
    assert not mt(1 - 5e-6).certified                     # ch6: a proven bracket only
    assert not mt(None).certified and mt(None).global_width is None
    assert not mt(1 + 1e-9).certified                     # inverted
    assert mt(None, 0.0).certified                         # at rest: exactly 0


def test_gap_at_minimum_time_labels_its_wide_interval(capsys):
    """At --horizon min the fuel interval (5.5e-3 on ch6) is not certified: the JSON says
    certified false with the reason, the text labels the values as bounds."""
    assert main(["gap", "ch6", "--horizon", "min", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["at_minimum_time"] and d["certified"] is False
    assert d["certificate_gap"] > 1e-6 and "wider than" in d["certificate_message"]
    assert d["J_global_lower"] <= d["J_global"]
    assert set(d["minimum_time"]) >= {"certified", "global_width"}
    assert main(["gap", "ch6", "--horizon", "min"]) == 0
    out = capsys.readouterr().out
    assert "J_global at T (feasible control; proven bounds, NOT certified)" in out


_ALLOCATE_CH6 = """
import json, numpy as np
from imsc_opt.anatomy.allocation import allocate
from imsc_opt.control_setup import control_setup
s = control_setup("ch6")
X = np.column_stack([s.initial.displacement[:s.c], s.initial.velocity[:s.c]])
a = allocate(s.omega_controlled, X, s.C, np.asarray(s.case.bounds(s.c), float), 5.0)
print(json.dumps({"bounds": [b.hex() for b in a.bounds], "fuel": a.fuel.hex(),
                  "digits": a.fuel_digits, "pinned": a.deterministic}))
"""


def test_allocation_does_not_depend_on_the_blas_thread_count():
    """The allocated bounds on ch6 moved by up to 27 % between OPENBLAS_NUM_THREADS=1 and
    2 (SLSQP on a flat objective); pinned to one thread, the same inputs give the same
    bounds and fuel bit for bit whatever the environment's thread count."""
    import os
    import subprocess
    import sys

    out = []
    for n in ("1", "2"):
        env = {**os.environ, "OPENBLAS_NUM_THREADS": n, "OMP_NUM_THREADS": n}
        r = subprocess.run([sys.executable, "-c", _ALLOCATE_CH6], env=env, check=True,
                           capture_output=True, text=True, timeout=600)
        out.append(json.loads(r.stdout))
    assert out[0]["pinned"] and out[0] == out[1]


def test_allocated_fuel_reported_to_its_stable_digits(ch6):
    """The objective is flat: the fuel is given with the digits its local minima agree on
    and the minimiser is said not to be unique."""
    from imsc_opt.anatomy.allocation import stable_digits
    from imsc_opt.threads import blas_threads, single_thread_blas

    _, a = ch6
    al = a.allocation
    assert 0 < al.fuel_spread < 1e-5 and al.fuel_digits == stable_digits(al.fuel_spread)
    assert 3 <= al.fuel_digits <= 7 and not al.minimiser_unique
    assert "not unique" in al.message and f"{al.fuel:.{al.fuel_digits}g}" in al.message
    d = a.to_json()["allocation"]
    assert d["minimiser_unique"] is False and d["fuel_digits"] == al.fuel_digits
    assert stable_digits(2.7e-7) == 5 and stable_digits(0.0) == 12 and stable_digits(1) == 1
    before = blas_threads()
    with single_thread_blas() as pinned:
        assert pinned == bool(before) and blas_threads() == [1] * len(before)
    assert blas_threads() == before


def test_an_impulse_at_the_clamped_grid_has_no_ratio(capsys):
    """An impulse at the beam's clamped grid 1 leaves every mode at rest: every fuel is
    0, the ratio is null with the reason (it was a ZeroDivisionError)."""
    assert main(["gap", "beam", "--impulse-dof", "1,2", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["J_global"] == 0.0 and d["J_imsc"] == 0.0 and d["ratio"] is None
    assert "no ratio" in d["ratio_message"] and d["loss_box"] is None
    assert d["J_box"] == 0.0 and d["J_box_certified"] is True


def test_minimum_times_are_compared_within_their_bracket(tmp_path, capsys):
    """One mode, one actuator: IMSC is the global optimum and the bisected feasible time
    lies 1.3e-6 above IMSC's (it used to exit 3); only a proven infeasible horizon above
    IMSC's feasible one is a contradiction."""
    from imsc_opt.anatomy.ladder import check_minimum_times
    from imsc_opt.anatomy.min_time import MinimumTimes
    from imsc_opt.errors import CertificationError

    def mt(lo, hi):
        return MinimumTimes(imsc=1.0, imsc_allocated=1.0, allocated_bounds=(1.0,),
                            global_=hi, global_lower=lo, farkas=None, global_fuel=1.0)

    check_minimum_times(mt(1 - 1e-6, 1 + 1.3e-6))
    check_minimum_times(mt(None, 1.1))
    with pytest.raises(CertificationError, match="proven infeasible"):
        check_minimum_times(mt(1 + 1e-6, 1 + 2e-6))
    case = tmp_path / "ch6c1.toml"
    case.write_text('base = "ch6"\nname = "ch6c1"\n[modes]\ncontrolled = 1\n'
                    '[actuators]\nset = "-2,-1,1"\n', encoding="utf-8")
    assert main(["gap", str(case), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    t = d["minimum_time"]
    assert t["global_lower"] <= t["imsc_allocated"] and d["ratio"] == pytest.approx(1.0)


def test_the_allocated_design_is_audited(monkeypatch):
    """J_imsc_allocated is the fuel of a design audited as minfuel audits a case: modal
    plans planted 1e-6 low (they miss rest) make allocate refuse, naming the design."""
    import imsc_opt.minfuel.synthesis as syn
    from imsc_opt.anatomy.allocation import allocate
    from imsc_opt.control_setup import control_setup
    from imsc_opt.errors import CertificationError
    from imsc_opt.minfuel.plan import make_plan

    s = control_setup("ch6")
    X = np.column_stack([s.initial.displacement[:s.c], s.initial.velocity[:s.c]])
    true_plan = syn.modal_plan

    def tampered(*args, **kw):
        p = true_plan(*args, **kw)
        return make_plan(p.omega, p.x0, p.starts, p.ends, (1 - 1e-6) * p.levels,
                         bound=p.bound, horizon=p.horizon, infimum_fuel=p.infimum_fuel)

    monkeypatch.setattr(syn, "modal_plan", tampered)
    with pytest.raises(CertificationError, match="allocated bounds failed its audit"):
        allocate(s.omega_controlled, X, s.C, np.asarray(s.case.bounds(s.c), float), 5.0)


def test_optimality_gap_returns_the_anatomy_the_cli_prints(ch6):
    """optimality_gap carries the anatomy (the same ladder as the stand-alone call, from
    the gap's own certified optimum), says when it starts, and leaves it out on request."""
    from imsc_opt.gap import optimality_gap

    s, a = ch6
    lines = []
    g = optimality_gap(setup=s, method="auto", with_lqr=False, residual_modes=False,
                       progress=lines.append)
    assert g.anatomy is not None and g.basis_ranges == ()
    assert g.anatomy.J_global == g.J_global and g.anatomy.J_imsc == g.J_imsc
    got = {k: v for k, v in g.anatomy.to_json().items() if k != "anatomy_seconds"}
    want = {k: v for k, v in a.to_json().items() if k != "anatomy_seconds"}
    assert got == want
    assert any(line.startswith("anatomy:") for line in lines), lines
    assert g.to_dict()["anatomy"]["J_box"] == a.J_box
    assert "anatomy=GapAnatomy" in repr(g)
    bare = optimality_gap(setup=s, method="auto", with_lqr=False, residual_modes=False,
                          anatomy=False)
    assert bare.anatomy is None and bare.basis_ranges == () and bare.J_global == g.J_global


def test_the_gap_command_computes_nothing_beyond_the_library_call(ch6, capsys,
                                                                  monkeypatch):
    """gap --json is optimality_gap's result formatted: with the stand-alone anatomy and
    basis-range calls disabled, it prints the same anatomy."""
    import imsc_opt.anatomy.basis_range as br
    import imsc_opt.anatomy.ladder as ladder

    def forbidden(*args, **kwargs):
        raise AssertionError("the CLI computed the anatomy itself")

    monkeypatch.setattr(ladder, "gap_anatomy", forbidden)
    real = br.basis_ranges
    calls = []
    monkeypatch.setattr(br, "basis_ranges", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert main(["gap", "ch6", "--json", "--method", "auto"]) == 0
    d = json.loads(capsys.readouterr().out)
    _, a = ch6
    assert d["J_box"] == a.J_box and d["loss_objective"] == a.loss_objective
    assert d["basis_ranges"] == [] and calls == [1]   # once, inside optimality_gap
