"""Switch-time sensitivities, terminal offsets and tolerances (:mod:`imsc_opt.sensitivity`).

Derivatives are checked against central differences of the closed forms themselves
(:func:`~imsc_opt.minfuel.elastic.elastic_solve`, :func:`~imsc_opt.minfuel.rigid.rigid_solve`
re-solved at ``p +- h``), terminal offsets against exact propagation by the plans' own
arc-by-arc propagation (:attr:`~imsc_opt.minfuel.plan.Plan.final_state`), never against
the formulas they check.

Tolerance of the difference test: with step ``h`` (relative ``1e-7`` of the parameter's
scale), central differences err by ``~(h / dist)^2`` (truncation, ``dist`` the distance to
the nearest structure boundary, where the derivatives lose smoothness; at least ``1e-3``
of the scale for a derivative that is not flagged, so at most ``1e-8``) plus
``~eps / h ~ 2e-9`` times the conditioning (rounding): 1e-6 holds for every draw whose
derivative is not flagged, whatever the seed.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from imsc_opt.minfuel.elastic import elastic_minimum_time, elastic_solve
from imsc_opt.minfuel.plan import make_plan
from imsc_opt.minfuel.rigid import rigid_minimum_time, rigid_solve
from imsc_opt.sensitivity.switch_times import (
    NEAR,
    PARAMETERS,
    elastic_derivatives,
    flagged,
    rigid_derivatives,
)
from imsc_opt.sensitivity.terminal_offset import terminal_offsets
from imsc_opt.sensitivity.tolerance import frequency_tolerance, shifted_residual

H = 1e-7


def _elastic_sample(rng, n):
    w = rng.uniform(0.5, 20.0, n)
    N = rng.uniform(1.0, 100.0, n)
    rho = 10 ** rng.uniform(-1, 1.3, n)
    z = rho * N / w**2 * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    x1, x2 = z.real, z.imag * w
    tmin = elastic_minimum_time(x1, x2, w, N)
    T = tmin * (1 + rng.uniform(0, 1, n) * np.where(rng.random(n) < 0.5, 0.3, 5.0))
    return w, N, x1, x2, T, np.abs(z)


def _elastic_observed(s):
    """First stroke's end, last stroke's start, fuel, final time, from the solver's own
    lengths (``first_length``, ``last_length``), and the structure."""
    fc = np.isin(s.pattern, (1, 2))
    e0 = np.where(fc, s.first_length / s.omega, (s.centre + s.half_width) / s.omega)
    sl = s.final_time - s.last_length / s.omega
    return np.stack([e0, sl, s.fuel, s.final_time], -1), s.pattern * 1_000_000 + s.strokes


def test_elastic_derivatives_match_central_differences():
    rng = np.random.default_rng(24)
    n = 12_000
    w, N, x1, x2, T, r0 = _elastic_sample(rng, n)
    sol = elastic_solve(x1, x2, w, N, T)
    assert set(np.unique(sol.pattern)) >= {1, 2, 3, 4}
    D = elastic_derivatives(sol)
    base, st = _elastic_observed(sol)
    m = sol.strokes.astype(int)
    an = np.stack([D.d_edges[:, 1, :], D.d_edges[np.arange(n), 2 * (m - 1), :], D.d_fuel,
                   D.d_final_time], 1)
    scale = np.stack([w, N, r0, r0 * w, T], -1)
    fl = flagged(D, scale, NEAR)
    values = [w, N, x1, x2, T]
    checked = 0
    for j, _p in enumerate(PARAMETERS):
        h = H * scale[:, j]
        up = [v + (h if k == j else 0) for k, v in enumerate(values)]
        dn = [v - (h if k == j else 0) for k, v in enumerate(values)]
        ou, su = _elastic_observed(elastic_solve(up[2], up[3], up[0], up[1], up[4]))
        od, sd = _elastic_observed(elastic_solve(dn[2], dn[3], dn[0], dn[1], dn[4]))
        fd = (ou - od) / (2 * h)[:, None]
        a = an[:, :, j]
        err = np.abs(fd - a) / (np.abs(a) + np.abs(base) / scale[:, j:j + 1])
        ok = ~fl[:, j]
        # an unflagged derivative keeps its structure across the difference stencil
        assert np.all((su == st)[ok] & (sd == st)[ok])
        assert np.nanmax(err[ok]) <= 1e-6, _p
        checked += int(ok.sum())
    assert checked >= 10_000 * len(PARAMETERS)


def _rigid_structure(s):
    """Side of the switch curve (R1 u R4: 1, R2 u R3: 2) and sequence (bang or not)."""
    return np.where(np.isin(s.region, (1, 4)), 10, 20) + np.isfinite(s.switch_z)


def test_rigid_derivatives_match_central_differences():
    rng = np.random.default_rng(25)
    n = 12_000
    N = rng.uniform(1, 100, n)
    x1, x2 = rng.normal(size=n), rng.normal(size=n) * np.sqrt(N)
    T = rigid_minimum_time(x1, x2, N) * (1 + rng.uniform(0, 3, n))
    sol = rigid_solve(x1, x2, N, T)
    D = rigid_derivatives(sol)
    bang = np.isfinite(sol.switch_z)
    assert bang.any() and (~bang).any()

    def observed(s):
        d = s.durations
        on = np.where(np.isfinite(s.switch_z), d[:, 0], d[:, 0])
        off = np.where(np.isfinite(s.switch_z), d[:, 0] + d[:, 1], d[:, 0] + d[:, 2])
        return np.stack([s.fuel, s.final_time, on, off], -1), _rigid_structure(s)

    an = np.stack([D.d_fuel, D.d_final_time, np.where(bang[:, None], D.d_edges[:, 1],
                                                      D.d_edges[:, 0]),
                   np.where(bang[:, None], D.d_edges[:, 2], D.d_edges[:, 1])], 1)
    V = np.maximum(np.abs(x2), np.sqrt(N * np.abs(x1)))
    scale = np.stack([np.ones(n), N, V * V / N, V, T], -1)
    fl = flagged(D, scale, NEAR)
    base, st = observed(sol)
    values = [None, N, x1, x2, T]
    for j in range(1, 5):
        h = H * scale[:, j]
        up = [v + (h if k == j else 0) if v is not None else None for k, v in enumerate(values)]
        dn = [v - (h if k == j else 0) if v is not None else None for k, v in enumerate(values)]
        ou, su = observed(rigid_solve(up[2], up[3], up[1], up[4]))
        od, sd = observed(rigid_solve(dn[2], dn[3], dn[1], dn[4]))
        fd = (ou - od) / (2 * h)[:, None]
        a = an[:, :, j]
        err = np.abs(fd - a) / (np.abs(a) + np.abs(base) / scale[:, j:j + 1])
        ok = ~fl[:, j]
        assert ok.sum() >= 10_000
        assert np.all((su == st)[ok] & (sd == st)[ok])
        assert np.nanmax(err[ok]) <= 1e-6, PARAMETERS[j]


def test_every_point_near_a_structure_change_is_flagged():
    """Points whose structure (pattern, stroke count) changes within +-delta (relative)
    of the parameter are flagged with ``near = 4 delta``: the first-order distance errs
    by the margin's curvature times delta^2, far below the factor 4 (module docstring of
    switch_times), and a margin at the boundary is flagged whatever its derivative."""
    rng = np.random.default_rng(26)
    n = 20_000
    w, N, x1, x2, T, r0 = _elastic_sample(rng, n)
    sol = elastic_solve(x1, x2, w, N, T)
    D = elastic_derivatives(sol)
    _, st = _elastic_observed(sol)
    scale = np.stack([w, N, r0, r0 * w, T], -1)
    delta = 2.5e-4
    fl = flagged(D, scale, 4 * delta)
    values = [w, N, x1, x2, T]
    changed_total = 0
    for j in range(5):
        h = delta * scale[:, j]
        for sgn in (1, -1):
            v = [x + (sgn * h if k == j else 0) for k, x in enumerate(values)]
            # a horizon pushed below the minimum time: the plan ceases to exist there
            tmin = elastic_minimum_time(v[2], v[3], v[0], v[1])
            gone = v[4] < tmin * (1 - 1e-12)
            _, s2 = _elastic_observed(elastic_solve(v[2], v[3], v[0], v[1],
                                                    np.maximum(v[4], tmin)))
            changed = (s2 != st) | gone
            changed_total += int(changed.sum())
            assert np.all(fl[changed, j]), PARAMETERS[j]
    assert changed_total > 50   # the sample does reach boundaries


def test_a_planted_wrong_derivative_fails_the_difference_test():
    rng = np.random.default_rng(27)
    w, N, x1, x2, T, r0 = _elastic_sample(rng, 500)
    sol = elastic_solve(x1, x2, w, N, T)
    D = elastic_derivatives(sol)
    h = H * w
    fu = elastic_solve(x1, x2, w + h, N, T).fuel
    fdn = elastic_solve(x1, x2, w - h, N, T).fuel
    fd = (fu - fdn) / (2 * h)
    good = np.abs(fd - D.d_fuel[:, 0]) / (np.abs(D.d_fuel[:, 0]) + sol.fuel / w)
    bad = np.abs(fd - 1.001 * D.d_fuel[:, 0]) / (np.abs(D.d_fuel[:, 0]) + sol.fuel / w)
    ok = ~flagged(D, np.stack([w, N, r0, r0 * w, T], -1))[:, 0]
    assert np.nanmax(good[ok]) <= 1e-6 < np.nanmax(bad[ok])


def _plan(omega, x0, N, T):
    from imsc_opt.minfuel.synthesis import modal_plan

    return modal_plan(omega, x0, N, T)


def _exact(plan, omega):
    """Terminal state of the plan's arcs on another frequency: the plan's own propagation."""
    return make_plan(omega, plan.x0, plan.starts, plan.ends, plan.levels).final_state


@pytest.mark.parametrize("omega,x0,N,T", [(2.0, (0.0, 0.6), 50.0, 2.0),
                                          (5.0, (0.3, -1.0), 20.0, 1.5),
                                          (1.3, (1.0, 0.2), 2.0, 9.0)])
def test_offset_derivatives_match_exact_propagation(omega, x0, N, T):
    p = _plan(omega, x0, N, T)
    off = {o.parameter: o for o in terminal_offsets(p)}["omega"]
    h = 1e-5
    xp, xm, x0e = _exact(p, omega * (1 + h)), _exact(p, omega * (1 - h)), p.final_state
    d1 = (xp - xm) / (2 * h)
    d2 = (xp - 2 * x0e + xm) / h**2
    sc = np.array([omega, 1.0])
    assert np.linalg.norm((np.array(off.first) - d1) * sc) <= 1e-6 * np.linalg.norm(d1 * sc)
    assert np.linalg.norm((np.array(off.second) - d2) * sc) <= 1e-3 * np.linalg.norm(d2 * sc)
    # the predictors' remainders shrink as eps^2 and eps^3 (exact propagation)
    errs = []
    for eps in (2e-3, 1e-3):
        ex = _exact(p, omega * (1 + eps)) * sc
        errs.append([np.linalg.norm(off.predict(eps, k) * sc - ex) for k in (1, 2)])
    assert 3.0 < errs[0][0] / errs[1][0] < 5.0
    assert 6.0 < errs[0][1] / errs[1][1] < 10.0


def test_short_plans_meet_the_offset_accuracy_targets():
    """Where the phase error eps w t_f stays small (|eps| <= 2 %, w t_f <= 2) the first
    order is within 2 % and the second within 0.1 % of exact propagation."""
    from imsc_opt.sensitivity.tolerance import offset_validity

    p = _plan(1.0, (0.0, 0.5), 10.0, 1.5)
    assert p.omega * p.final_time <= 2.0
    v1, v2 = offset_validity(p, terminal_offsets(p)[0], limit=0.02)
    assert v1 == pytest.approx(0.02) and v2 == pytest.approx(0.02)


def test_tolerance_bracket_is_a_sign_change_of_exact_propagation():
    p = _plan(4.9, (0.0, 0.49), 51.0, 5.0)
    t = frequency_tolerance(p, 1, 0.01)
    E0 = 0.5 * p.x0[1] ** 2
    for root, (lo, hi, flo, fhi) in ((t.plus, t.bracket_plus), (t.minus, t.bracket_minus)):
        assert flo < 0 < fhi and min(lo, hi) <= root <= max(lo, hi)
        for e, sign in ((lo, -1), (hi, 1)):
            x = _exact(p, p.omega * (1 + e))
            E = 0.5 * (x[1] ** 2 + (p.omega * (1 + e) * x[0]) ** 2) / E0
            assert np.sign(E - 0.01) == sign
    # the jitter residual of a moved switch matches the impulse form for small dt
    s = p.starts[1]
    du = p.levels[1] - p.levels[0]
    dt = 1e-4
    r = shifted_residual(p, s, dt)
    w = p.omega
    assert r == pytest.approx(2 * du**2 * np.sin(w * dt / 2) ** 2 / w**2 / E0, rel=1e-6)


def test_cli_sensitivity(capsys):
    from imsc_opt.cli import main

    assert main(["sensitivity", "free", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["schema"] == "imsc_opt/sensitivity/1" and "units" in out
    assert any(m["tolerance"] for m in out["modes"])
    assert main(["sensitivity", "free", "--quiet"]) == 0
    assert capsys.readouterr().out.startswith("the most fragile controlled mode, 4,")
    for opt, bad in (("--perturbation", "1.0"), ("--level", "2"), ("--near", "-1")):
        assert main(["sensitivity", "free", opt, bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and opt in err


def test_stroke_parameters_read_from_plans_are_the_solvers():
    """:func:`batch_derivatives` reads ``(pattern, m, sigma, a, beta)`` from the plans
    (kind, levels, costate) instead of re-solving: they are the solver's, ``beta`` to
    relative ``eps / (P - 1)`` (at most 1e-10 where it is used)."""
    from imsc_opt.sensitivity.switch_times import _elastic_from_plans

    rng = np.random.default_rng(28)
    w, N, x1, x2, T, _ = _elastic_sample(rng, 2000)
    sol = elastic_solve(x1, x2, w, N, T)
    r = _elastic_from_plans([sol.plan(i) for i in range(w.size)])
    assert r is not None
    for k in ("pattern", "strokes", "sigma"):
        assert np.array_equal(getattr(r, k), getattr(sol, k)), k
    assert np.max(np.abs(r.centre - sol.centre)) <= 1e-14
    assert np.max(np.abs(r.half_width / sol.half_width - 1)) <= 1e-10


@pytest.mark.parametrize("omega,x0,N,T", [(2.0, (1.0, 0.3), 1.0, 6.0),     # full strokes
                                          (2.0, (0.0, 0.6), 50.0, 2.0),    # first cut
                                          (0.0, (0.4, 0.3), 1.0, 3.0)])    # rigid R1
def test_fuel_derivatives_match_re_solved_lp_transcriptions(omega, x0, N, T):
    """Central differences (step 1 %) of the fuel of the ZOH LP transcription
    (:func:`~imsc_opt.optimum.lp.solve_fuel_lp`, re-solved at ``p +- delta``; no closed
    form involved) agree with the implicit-function derivative within their
    discretisation error: the LP's own fuel error at the two stencil points,
    ``(|e+| + |e-|) / (2 delta)`` with ``e = J_LP - J*`` (``J*`` the closed-form fuel
    there), plus the step's truncation, measured by the same difference of ``J*``.  At
    K = 2000 that is below 1e-3 of the derivative's scale."""
    from imsc_opt.optimum.lp import solve_fuel_lp
    from imsc_opt.sensitivity.switch_times import mode_sensitivity
    from imsc_opt.verify.transcription_comparison import mode_problem

    p = _plan(omega, x0, N, T)
    s = mode_sensitivity(p)
    vals = {"omega": omega, "bound": N, "x1": x0[0], "x2": x0[1], "T": T}
    for d in s.derivatives:
        assert not d.flagged
        delta = 1e-2 * d.scale
        J, Jc = [], []
        for sg in (1, -1):
            v = dict(vals)
            v[d.parameter] += sg * delta
            J.append(solve_fuel_lp(mode_problem(v["omega"], (v["x1"], v["x2"]), v["bound"],
                                                v["T"]), 2000).fuel)
            Jc.append(_plan(v["omega"], (v["x1"], v["x2"]), v["bound"], v["T"]).fuel)
        fd, fd_cf = (J[0] - J[1]) / (2 * delta), (Jc[0] - Jc[1]) / (2 * delta)
        allowed = (abs(J[0] - Jc[0]) + abs(J[1] - Jc[1])) / (2 * delta) + abs(fd_cf - d.fuel)
        scale = abs(d.fuel) + p.fuel / d.scale
        assert abs(fd - d.fuel) <= allowed + 1e-9 * scale, (d.parameter, fd, d.fuel, allowed)
        assert abs(fd - d.fuel) <= 1e-3 * scale, (d.parameter, fd, d.fuel)


def test_cli_refuses_a_parameter_the_case_has_no_meaning_for(monkeypatch, capsys):
    """A case whose excited controlled modes are all rigid has no frequency to perturb:
    ``--parameter omega`` is one line, exit 2."""
    from imsc_opt.cli import main
    from imsc_opt.cli import sensitivity_wire as wire
    from imsc_opt.minfuel import synthesis

    rigid = synthesis.design_modes([0.0, 0.0], [[0.0, 0.3], [0.1, 0.0]], np.eye(2), 1.0,
                                   horizon=5.0, case="rigid pair")
    monkeypatch.setattr(synthesis, "design_case", lambda case=None, **kw: rigid)
    # the coupled results belong to the real case, not to the substituted design
    monkeypatch.setattr(wire, "coupled_results", lambda *a, **kw: {})
    assert main(["sensitivity", "--parameter", "omega"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--parameter" in err and "rigid" in err
    assert main(["sensitivity", "--parameter", "x0", "--quiet"]) == 0
    assert "no excited elastic controlled mode" in capsys.readouterr().out


def test_cli_plots(tmp_path, capsys):
    from imsc_opt.cli import main

    assert main(["sensitivity", "free", "--plot", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr().out
    for name in ("sensitivity_residual_energy.png", "sensitivity_switch_derivatives.png"):
        assert (tmp_path / "figs" / name).stat().st_size > 1000 and name in out


def test_stroke_count_plans_derivatives_match_central_differences():
    """The report's stroke-count plans (no horizon; Table 6.2, Figs. 5.9, 5.10): the
    same difference test on the closed form of ``elastic_strokes``."""
    from imsc_opt.minfuel.elastic import elastic_plan, elastic_strokes
    from imsc_opt.sensitivity.switch_times import mode_sensitivity

    rng = np.random.default_rng(29)
    n = 3000
    w, N = rng.uniform(0.5, 20.0, n), rng.uniform(1.0, 100.0, n)
    rho = 10 ** rng.uniform(-1, 1.3, n)
    z = rho * N / w**2 * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    x1, x2 = z.real, z.imag * w
    m = np.ceil(rho / 2 + 1e-9) + rng.integers(0, 6, n)
    sol = elastic_strokes(x1, x2, w, N, m)
    ok0 = sol.violation <= 1.0
    D = elastic_derivatives(sol)
    base, st = _elastic_observed(sol)
    scale = np.stack([w, N, np.abs(z), np.abs(z) * w, np.ones(n)], -1)
    fl = flagged(D, scale)
    values = [w, N, x1, x2]
    an = np.stack([D.d_edges[:, 1, :], D.d_fuel, D.d_final_time], 1)
    for j in range(4):
        h = H * scale[:, j]
        v = [[x + (sg * h if k == j else 0) for k, x in enumerate(values)] for sg in (1, -1)]
        ou, su = _elastic_observed(elastic_strokes(v[0][2], v[0][3], v[0][0], v[0][1], m))
        od, sd = _elastic_observed(elastic_strokes(v[1][2], v[1][3], v[1][0], v[1][1], m))
        fd = ((ou - od) / (2 * h)[:, None])[:, [0, 2, 3]]
        a = an[:, :, j]
        err = np.abs(fd - a) / (np.abs(a) + np.abs(base[:, [0, 2, 3]]) / scale[:, j:j + 1])
        ok = ok0 & ~fl[:, j]
        assert ok.sum() > 2000 and np.all((su == st)[ok] & (sd == st)[ok])
        assert np.nanmax(err[ok]) <= 1e-6, PARAMETERS[j]
    p = elastic_plan((0.3, 0.5), 2.0, 1.0, strokes=4)
    s = mode_sensitivity(p)
    assert not s.degenerate and "T" not in [d.parameter for d in s.derivatives]


def test_a_flagged_derivative_gives_both_sides():
    """A full-stroke plan whose last stroke ends just before the horizon: shortening the
    horizon cuts that stroke (another pattern).  The T derivative is flagged and
    withheld; this side's (fuel independent of T) and the other side's (evaluated past
    the boundary, where the fuel grows as T shrinks) are given, the latter equal to a
    central difference of the closed form at the point where it was evaluated."""
    from imsc_opt.sensitivity.switch_times import mode_sensitivity

    base = _plan(2.0, (1.0, 0.3), 1.0, 6.0)
    assert base.kind.startswith("elastic: full")
    T = base.final_time * (1 + 1e-5)
    s = mode_sensitivity(_plan(2.0, (1.0, 0.3), 1.0, T))
    d = s.derivative("T")
    assert d.flagged and d.edges is None and d.fuel is None
    assert "last stroke ends before the horizon" in d.boundary
    assert 0 < d.distance <= 1e-5 * T
    assert d.this_side["fuel"] == 0.0
    assert d.other_side is not None and d.other_at < T - d.distance
    h = 1e-7 * T
    fd = (_plan(2.0, (1.0, 0.3), 1.0, d.other_at + h).fuel
          - _plan(2.0, (1.0, 0.3), 1.0, d.other_at - h).fuel) / (2 * h)
    assert d.other_side["fuel"] < 0
    assert abs(fd - d.other_side["fuel"]) <= 1e-6 * (abs(fd) + base.fuel / T)
    # S = omega T: the frequency moves the same margin, so it is flagged too
    assert s.derivative("omega").flagged


def test_every_rigid_point_near_a_structure_change_is_flagged():
    """The same property for rigid plans: region, sequence ({-N, 0, +N} or {0, +N}) or
    existence (a horizon below the minimum time) changing within +-delta is flagged with
    ``near = 4 delta``.  The sample crowds the boundaries: horizons near the minimum time
    and near T4, states near the switch curve."""
    rng = np.random.default_rng(30)
    n = 20_000
    N = rng.uniform(1, 100, n)
    x1, x2 = rng.normal(size=n), rng.normal(size=n) * np.sqrt(N)
    on_curve = rng.random(n) < 0.2
    x1 = np.where(on_curve, -x2 * np.abs(x2) / (2 * N) * (1 + 1e-4 * rng.normal(size=n)), x1)
    tmin = rigid_minimum_time(x1, x2, N)
    from imsc_opt.minfuel.rigid import rigid_free_time

    t4 = rigid_free_time(x1, x2, N)
    T = np.where(rng.random(n) < 0.5, tmin * (1 + 10 ** rng.uniform(-6, 0, n)),
                 np.where(np.isfinite(t4), t4 * (1 + 1e-3 * rng.normal(size=n)), 2 * tmin))
    T = np.maximum(T, tmin)
    sol = rigid_solve(x1, x2, N, T)
    D = rigid_derivatives(sol)
    st = _rigid_structure(sol)
    V = np.maximum(np.abs(x2), np.sqrt(N * np.abs(x1)))
    scale = np.stack([np.ones(n), N, V * V / N, V, T], -1)
    delta = 2.5e-4
    fl = flagged(D, scale, 4 * delta)
    values = [None, N, x1, x2, T]
    changed_total = 0
    for j in range(1, 5):
        for sg in (1, -1):
            v = [x if x is None else x + (sg * delta * scale[:, j] if k == j else 0)
                 for k, x in enumerate(values)]
            tm = rigid_minimum_time(v[2], v[3], v[1])
            gone = v[4] < tm * (1 - 1e-12)
            s2 = rigid_solve(v[2], v[3], v[1], np.maximum(v[4], tm))
            changed = (_rigid_structure(s2) != st) | gone
            changed_total += int(changed.sum())
            assert np.all(fl[changed, j]), PARAMETERS[j]
    assert changed_total > 50
