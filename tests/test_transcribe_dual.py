"""The dual (indirect) path to the certified minimum fuel (issue 11).

References, none from the dual's own internals: the double integrator's closed-form
optimum and multiplier (``test_transcribe_lp.di_reference``, derived there), exact ZOH
propagation of the induced control (:func:`arcs_terminal_state`, matrix exponential of
the augmented system), finite differences of ``phi``, and the LP + IPOPT refinement path
(HiGHS, :func:`certified_switch_times`) with its own certificate.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_transcribe_lp import di_problem, di_reference

from imsc_opt.cli import main
from imsc_opt.optimum import certified_optimum
from imsc_opt.optimum.dual import DUAL_WIDTH, dual_optimum
from imsc_opt.optimum.dual_ascent import DualFailure, dual_function
from imsc_opt.optimum.dual_bound import arcs_from_costate, fuel_lower_bound
from imsc_opt.optimum.fuel_problem import (
    arcs_fuel,
    arcs_terminal_state,
    fuel_problem,
    modal_system,
)
from imsc_opt.optimum.lp import solve_fuel_lp
from imsc_opt.optimum.nlp import certified_switch_times


def coupled_problem(c: int, seed: int, T: float = 6.0, M: float = 1.0):
    """``c`` modes at 1, 1.7, ... rad/s driven through a random well-conditioned ``C``."""
    rng = np.random.default_rng(seed)
    C = np.eye(c) + 0.4 * rng.normal(size=(c, c))
    A, B = modal_system(1.0 + 0.7 * np.arange(c), C)
    x0 = rng.uniform(-0.5, 0.5, 2 * c)
    return fuel_problem(A, B, x0, T, M)


def ch6_problem(M: float = 100.0, T: float = 5.0):
    """The Ch. VI global problem (5.1-5.4), as ``imsc-opt gap`` builds it."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import global_problem

    return global_problem(control_setup(), M, T)


def lp_path(p, K=1000):
    return certified_switch_times(p, solve_fuel_lp(p, K))


def intervals_agree(d, c):
    """Both intervals contain the optimum: they overlap (rounding allowed), and the dual's
    is within 1e-9 relative."""
    (l1, u1), (l2, u2) = d.certificate.interval, c.certificate.interval
    slack = 1e-12 * u2
    return d.gap <= DUAL_WIDTH and l1 <= u2 + slack and l2 <= u1 + slack


@pytest.mark.parametrize("seed", [0, 1])
def test_gradient_is_the_terminal_miss_and_the_slope_of_phi(seed):
    """At a random multiplier: the gradient equals the terminal miss of the induced control
    propagated independently (ZOH, matrix exponentials) to 1e-9 of its size (one
    propagation rounds at ~1e-15 per piece), and the central differences of the
    independently evaluated lower bound (h = 1e-6 |nu|: truncation O(h^2 |H|) ~ 1e-8 of
    the gradient here, kinks crossed by at most h) to 1e-5 relative."""
    p = coupled_problem(2, seed)
    rng = np.random.default_rng(10 + seed)
    nu = rng.normal(size=p.n) * 3.0
    ev = dual_function(p, nu)
    miss = arcs_terminal_state(p, arcs_from_costate(p, nu)) - p.target
    scale = np.abs(miss).max()
    assert scale > 1e-3
    assert np.abs(ev.gradient - miss).max() <= 1e-9 * scale
    h = 1e-6 * np.linalg.norm(nu)
    fd = np.array([(fuel_lower_bound(p, nu + h * e).value
                    - fuel_lower_bound(p, nu - h * e).value) / (2 * h)
                   for e in np.eye(p.n)])
    assert np.abs(fd - ev.gradient).max() <= 1e-5 * scale
    # the generalised Hessian is the derivative of the gradient (forward differences
    # of the miss, O(h |D3 phi|) ~ 1e-4 relative) and negative semidefinite
    Hfd = np.column_stack([(dual_function(p, nu + h * e).gradient - ev.gradient) / h
                           for e in np.eye(p.n)])
    assert np.abs(Hfd - ev.hessian).max() <= 1e-3 * np.abs(ev.hessian).max()
    assert np.linalg.eigvalsh(ev.hessian).max() <= 1e-12 * np.abs(ev.hessian).max()


def test_weak_duality_against_the_lp_certified_optimum():
    """phi(nu) <= the LP path's certified upper bound for random nu of all sizes."""
    p = coupled_problem(3, 2)
    U = lp_path(p).upper
    rng = np.random.default_rng(5)
    for _ in range(20):
        nu = rng.normal(size=p.n) * 10 ** rng.uniform(-2, 1)
        assert dual_function(p, nu).value <= U * (1 + 1e-12)


def test_double_integrator_closed_form():
    """The dual path lands on the closed-form optimum and multiplier."""
    x1, x2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(x1, x2, N, T)
    d = dual_optimum(di_problem(x1, x2, N, T))
    assert d.upper == pytest.approx(ref["J"], rel=1e-12)
    assert np.allclose(d.nu, ref["nu"], rtol=1e-9, atol=1e-12)
    assert d.gap <= DUAL_WIDTH


def test_ch6_dual_equals_the_lp_path():
    """Ch. VI case (6 modes, 6 actuators, M = 100, T = 5 s): the dual's certified interval
    is within 1e-9 and overlaps the LP path's; the upper-bound plan rests to 1e-9."""
    p = ch6_problem()
    d = dual_optimum(p)
    c = lp_path(p, 2000)
    assert intervals_agree(d, c)
    assert abs(d.upper - c.upper) <= 1e-9 * c.upper
    assert d.certificate.upper.terminal_error <= 1e-9


@pytest.mark.parametrize("c,seed,T", [(2, 3, 6.0), (3, 4, 8.0), (4, 7, 10.0)])
def test_small_random_problems_agree_with_the_lp_path(c, seed, T):
    p = coupled_problem(c, seed, T)
    d = dual_optimum(p)
    ref = lp_path(p)
    assert intervals_agree(d, ref)


@pytest.mark.parametrize("name,problem", [
    # x' = u from 1 to 0: g = nu constant, |g| = w on the whole horizon (singular arc)
    ("singular arc", lambda: fuel_problem([[0.0]], [[1.0]], [1.0], 2.0, 1.0)),
    # rigid mode beyond its minimum time (App. B.2): sigma = 1 throughout, a face of optima
    ("App. B.2", lambda: di_problem(1.0, -0.5, 1.0, 3.0)),
])
def test_degenerate_problems_fall_back_to_the_lp_path(name, problem):
    p = problem()
    with pytest.raises(DualFailure, match="singular arc"):
        dual_optimum(p)
    g = certified_optimum(p, 400, "auto")
    assert g.method == "lp" and g.certified and "singular arc" in g.fallback
    # the value is the hand-derived one: the total impulse |x2(0)| (or |x(0)|)
    assert g.fuel == pytest.approx(abs(p.x0[-1]), rel=1e-9)


def test_cli_gap_method_json(capsys):
    """``--method auto`` reports its path in ``global.method``; its certified value
    agrees with ``--method lp`` within the certificates."""
    assert main(["gap", "ch6", "--method", "auto", "--json"]) == 0
    auto = json.loads(capsys.readouterr().out)
    assert auto["global"]["method"] in ("dual", "lp") and auto["certified"]
    assert main(["gap", "ch6", "--method", "lp", "--json"]) == 0
    lp = json.loads(capsys.readouterr().out)
    assert lp["global"]["method"] == "lp" and lp["global"]["fallback"] == ""
    assert auto["J_global_lower"] <= lp["J_global"] * (1 + 1e-12)
    assert lp["J_global_lower"] <= auto["J_global"] * (1 + 1e-12)
    assert abs(auto["J_global"] - lp["J_global"]) <= 1e-9 * lp["J_global"]


def test_cli_rejects_an_unknown_method(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["gap", "--method", "newton"])
    assert exc.value.code == 2


def test_compare_solvers_lists_the_dual_beside_the_lp():
    """The dual row's objective is the certified optimum: its error against the LP path's
    reference is within the certificates (1e-9), the LP row's is the grid error
    (O(h^2), positive: the LP value is an upper bound)."""
    from imsc_opt.compare import compare_solvers

    rep = compare_solvers("ch6", steps=[200], solvers=["highs", "dual"], repeats=1)
    rows = {r["solver"]: r for r in rep["rows"]}
    assert rows["dual"]["status"] == "optimal"
    assert abs(rows["dual"]["error"]) <= 1e-9
    assert rows["highs"]["error"] > 1e-6


def test_trust_region_ascent_reaches_the_closed_form_multiplier():
    """:func:`maximise_dual` alone (generalised Hessian, trust region) from a multiplier
    20 % off converges to the closed-form one (unique here: two crossings, full-rank
    Hessian) with a terminal miss below 1e-13 of the initial state."""
    from imsc_opt.optimum.dual_ascent import maximise_dual

    x1, x2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(x1, x2, N, T)
    asc = maximise_dual(di_problem(x1, x2, N, T), np.asarray(ref["nu"]) * 1.2)
    assert asc.converged, asc.reason
    assert np.allclose(asc.ev.nu, ref["nu"], rtol=1e-9, atol=1e-12)
    assert asc.ev.value == pytest.approx(ref["J"], rel=1e-12)


def test_warm_start_resolves_the_fastest_mode():
    """200 steps where the horizon holds few periods, 64 per period of the fastest mode
    up to 9,600 LP columns, then 8 per period (the LP multiplier of 200 steps over ~100
    periods induces chatter), capped."""
    from imsc_opt.optimum.dual import (
        LP_STEPS,
        LP_STEPS_MAX,
        STEPS_PER_PERIOD,
        WARM_COLUMNS_FINE_MAX,
        WARM_STEPS_PER_PERIOD,
        horizon_periods,
        warm_start_steps,
    )

    p = coupled_problem(3, 0)                   # 2.4 rad/s over 6 s: 2.3 periods
    w = float(np.abs(np.linalg.eigvals(p.A).imag).max())
    assert warm_start_steps(p) == LP_STEPS
    T = 12 * 2 * np.pi / w                      # 12 periods: 64 per period
    periods = horizon_periods(p.with_horizon(T))[0]
    assert periods == pytest.approx(12.0, rel=1e-12)
    assert warm_start_steps(p.with_horizon(T)) == int(np.ceil(WARM_STEPS_PER_PERIOD
                                                              * periods))
    T = 100 * 2 * np.pi / w                     # 100 periods: the fine grid's cap
    assert warm_start_steps(p.with_horizon(T)) == WARM_COLUMNS_FINE_MAX // p.m
    T = 450 * 2 * np.pi / w                     # 450 periods: 8 per period
    periods = horizon_periods(p.with_horizon(T))[0]
    assert warm_start_steps(p.with_horizon(T)) == int(np.ceil(STEPS_PER_PERIOD * periods))
    assert warm_start_steps(p.with_horizon(1e5)) == LP_STEPS_MAX


def test_warm_start_lp_uses_the_primal_simplex_on_few_rows_only(monkeypatch):
    """The warm-start LP gets HiGHS' primal simplex with at most WARM_PRIMAL_ROWS state
    rows (measured faster there), the default elsewhere (35-160 times slower from 20
    rows); the retry's larger LP keeps the default; the optimum is the same either way."""
    import imsc_opt.optimum.lp as lp_mod
    from imsc_opt.optimum import dual as dual_mod
    from imsc_opt.optimum.lattice_problem import lattice_problem

    seen = []
    real = lp_mod.solve_fuel_lp

    def spy(problem, K, **kw):
        seen.append((problem.n, K * problem.m, kw.get("solver_options")))
        return real(problem, K, **kw)

    monkeypatch.setattr(lp_mod, "solve_fuel_lp", spy)
    small = coupled_problem(3, 0)
    d = dual_optimum(small)
    assert seen == [(6, d.lp_steps * small.m, dual_mod.WARM_LP_OPTIONS)]
    seen.clear()
    dual_optimum(small, lp_steps=dual_mod.WARM_COLUMNS_FINE_MAX // small.m + 1)
    assert seen[0][2] is None                       # beyond the measured LP sizes
    seen.clear()
    big = lattice_problem(12, M=1.0, T=1.5).problem  # 24 rows
    dual_optimum(big)
    assert seen[0][0] == 24 > dual_mod.WARM_PRIMAL_ROWS and seen[0][2] is None
    monkeypatch.setattr(dual_mod, "WARM_PRIMAL_ROWS", 0)
    assert dual_optimum(small).upper == pytest.approx(d.upper, rel=2 * DUAL_WIDTH)


def test_lattice_problem_is_well_conditioned_and_certified():
    """The finer-lattice builder (8 x 4 bays): ``c`` actuators with ``kappa1(C) < 100``
    (checked from its own ``C``, recomputed from the modes), and the dual path certifies
    it within 1e-9, agreeing with the LP path's independent certificate."""
    from imsc_opt.optimum.lattice_problem import kappa1, lattice_problem

    L = lattice_problem(6, M=1.0, T=1.5)
    assert L.n_dof == 135 and L.C.shape == (6, 6)
    assert kappa1(L.C) == pytest.approx(L.kappa1) and L.kappa1 < 100
    np.testing.assert_allclose(L.problem.B[1::2], L.C)
    d = dual_optimum(L.problem)
    assert d.gap <= DUAL_WIDTH
    c = certified_switch_times(L.problem, solve_fuel_lp(L.problem, 1000))
    (l1, u1), (l2, u2) = d.certificate.interval, c.certificate.interval
    assert l1 <= u2 * (1 + 1e-12) and l2 <= u1 * (1 + 1e-12)


def test_block_zoh_equals_the_full_exponential():
    """The block-by-block ZOH of a modal ``A`` (vectorised Pade 13, balanced) against
    scipy's exponential of the whole augmented system, and its oscillator block against
    ``cos``/``sin`` (rigid mode included, ``w h`` up to 600 rad)."""
    import scipy.linalg as sla

    from imsc_opt.transcribe.discretize import _decoupled, _expm_batch, zoh

    rng = np.random.default_rng(3)
    w = np.array([0.0, 0.7, 5.0, 34.0, 300.0])
    A, B = modal_system(w, rng.normal(size=(5, 3)))
    assert _decoupled(A) is not None
    h = rng.uniform(1e-5, 2.0, 40)
    Ad, Bd = zoh(A, B, h)
    n, m = B.shape
    F = np.zeros((n + m, n + m))
    F[:n, :n], F[:n, n:] = A, B
    E = sla.expm(h[:, None, None] * F[None])
    scale = np.abs(E[:, :n, :n]).max(axis=(1, 2))[:, None, None]
    assert (np.abs(Ad - E[:, :n, :n]) / scale).max() <= 1e-10
    assert (np.abs(Bd - E[:, :n, n:]) / np.abs(E[:, :n, n:]).max()).max() <= 1e-10
    for wr in w[1:]:
        R = _expm_batch(h[:, None, None] * np.array([[0.0, 1.0], [-wr * wr, 0.0]]))
        c, s = np.cos(wr * h), np.sin(wr * h)
        exact = np.stack([np.stack([c, s / wr], -1), np.stack([-wr * s, c], -1)], -2)
        assert (np.abs(R - exact) / max(wr, 1.0)).max() <= 1e-11
    coupled = A + 0.1 * np.triu(np.ones_like(A), 1)
    assert _decoupled(coupled) is None


def test_chatter_seed_is_refused_and_the_finer_warm_start_certifies():
    """120 s of three modes (~46 periods of the fastest): the multiplier of a 200-step LP
    induces bang-bang chatter (tens of arcs where the LP control has 8), refused by name
    without a Newton solve on it; the default warm start (64 steps per period, then 2x
    finer) certifies, and its lower bound is below an independent LP's value."""
    p = coupled_problem(3, 0).with_horizon(120.0)
    with pytest.raises(DualFailure, match="chatter"):
        dual_optimum(p, lp_steps=200, retry=False)
    d = dual_optimum(p)
    assert d.gap <= DUAL_WIDTH and d.lp_steps > 200
    lo, hi = d.certificate.interval
    assert lo <= solve_fuel_lp(p, 3000).fuel * (1 + 1e-12)
    assert hi <= arcs_fuel(p, d.arcs) * (1 + 1e-6) + 1e-12


def free_lattice_problem(actuators: str, T: float = 5.0):
    """The free lattice (3 rigid modes), ``actuators``, M = 100, the impulse at node 8."""
    from imsc_opt.atlas.point import _setup
    from imsc_opt.optimum import global_problem

    s = _setup({"case": "free", "actuators": actuators, "controlled": 6, "bound": 100.0,
                "impulse_node": 8, "impulse_dof": 1})
    return global_problem(s, np.full(6, 100.0), T)


#: an actuator at the impulse's node (0, 0): the optimum uses it alone, and it does not
#: reach modes 3 and 5 (nodal lines through the centre), mode 6 (B ~ 1e-12) nor more than
#: one combination of the two rigid translations behind it
AT_IMPULSE = "2,-1,1;0,0,1;1,0,1;2,0,1;0,1,1;1,1,1"


def test_unreached_multipliers_are_invisible_to_the_active_input():
    """``_unreached`` of the lone active input: 12 - 4 = 8 directions (modes 3, 5, 6 and
    one rigid combination), orthonormal, and the input's switching function does not see
    them at any time (checked with scipy's expm, not the closed-form maps)."""
    from scipy.linalg import expm

    from imsc_opt.optimum.dual_newton import _unreached

    p = free_lattice_problem(AT_IMPULSE)
    N = _unreached(p, [1])
    assert N.shape == (12, 8)
    assert np.allclose(N.T @ N, np.eye(8), atol=1e-12)
    for t in np.linspace(0.0, p.T, 7):
        g = p.B[:, 1] @ expm(p.A.T * (p.T - t)) @ N
        assert np.abs(g).max() <= 1e-9
    # a second input (node (2, -1), off the centre's nodal lines) sees all but mode 6
    assert _unreached(p, [0, 1]).shape[1] < 8


def test_newton_step_of_a_rank_deficient_structure_is_finite_and_small():
    """Two states, one switch reaching only the first: LU of the singular Jacobian gives
    a step of ~1e16 (or fails); the step on the reached span is the exact Newton step
    there and does not move the unreached multiplier."""
    from imsc_opt.optimum.dual_newton import _newton_step

    n, nc = 2, 1
    e = np.array([[0.8, 1e-18]])
    J = np.zeros((n + nc, nc + n))
    J[:n, :nc] = e.T
    J[n:, :nc] = 0.5
    J[n:, nc:] = e
    r = np.array([0.2, 0.0, 0.1])
    s = _newton_step(J, r, e, n, nc)
    assert np.all(np.isfinite(s)) and s[2] == 0.0
    assert np.allclose(J @ s + r, 0.0, atol=1e-15)


def test_free_lattice_actuator_at_the_impulse_is_certified_by_the_dual_path():
    """The rank-deficient structure (``AT_IMPULSE``): the dual path failed on it (Newton
    on a singular Jacobian, then a warm-start multiplier outside the coasting inputs'
    band) and ``auto`` took the LP path; now it certifies, inside the LP path's interval."""
    p = free_lattice_problem(AT_IMPULSE)
    d = dual_optimum(p)
    c = lp_path(p, 2000)
    assert intervals_agree(d, c)
    active = [i for i, seq in enumerate(d.arcs) if any(a[2] != 0.0 for a in seq)]
    assert active == [1]


#: a free-lattice set at 10 s whose Newton iterations converge linearly to a zero-length
#: arc from every seed: each full step inverts it, the halved step halves it (terminal
#: miss ~1e-10 after 40 iterations), so without removing the arc every warm start up to
#: 16,000 steps fails and ``auto`` takes the LP path
ZENO = "-1,-1,1;0,-1,1;2,-1,1;0,0,1;-2,1,1;0,1,1"


def test_an_arc_newton_shrinks_to_nothing_is_removed_and_the_optimum_certified(
        monkeypatch):
    """With the arc removed after :data:`ZENO_STEPS` inversions running, the dual path
    certifies the set inside the LP path's interval; without it, it fails."""
    import imsc_opt.optimum.dual_newton as newton

    p = free_lattice_problem(ZENO, T=10.0)
    d = dual_optimum(p)
    assert intervals_agree(d, lp_path(p, 4000))
    monkeypatch.setattr(newton, "ZENO_STEPS", 10**9)
    with pytest.raises(DualFailure):
        dual_optimum(p)
