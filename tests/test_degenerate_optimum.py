"""Certified optima of degenerate minimum-fuel problems (the LP on refined partitions).

The Ch. VI coupled problems the gap atlas found uncertified: the report's symmetric
actuator placement with the impulse at a moment DOF (node 3 or 8, DOF type 2 or 3).
Only the antisymmetric (or symmetric) modes are excited, paired actuators can trade
fuel (a non-unique optimum, a flat dual face) and the pulses are near-impulsive.  The
switch-time refinement finds no structure there and the dual path failed (it certifies
them since Newton removes the arcs it shrinks to nothing, ``ZENO_STEPS``); the LP path
(:func:`imsc_opt.optimum.entry.certified_optimum`, method ``"lp"``) certifies them through
:func:`~imsc_opt.optimum.refined_lp.refined_certificate`.

Independent checks, none through the package's propagation or lower bound: the
upper-bound plan re-propagated here by one augmented ``expm`` per piece, its fuel summed
here, its levels against the bounds; the lower bound re-evaluated by dense quadrature of
the dual function with the costate from an eigendecomposition; weak duality against
independent feasible plans (fine uniform LPs); and small problems with known optima (the
double integrator with its actuator split in two, a scalar integrator whose optimum is
singular throughout).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla
from test_transcribe_lp import di_problem, di_reference

from imsc_opt.actuators import parse_actuators
from imsc_opt.cases import load_case
from imsc_opt.control_setup import control_setup
from imsc_opt.optimum import certified_optimum, global_problem
from imsc_opt.optimum.certificate import CERT_TOL, initial_scale
from imsc_opt.optimum.dual_bound import fuel_lower_bound
from imsc_opt.optimum.fuel_problem import fuel_problem
from imsc_opt.optimum.lp import solve_fuel_lp
from imsc_opt.optimum.nlp import certified_switch_times
from imsc_opt.optimum.refined_lp import (
    piece_columns,
    piece_gaps,
    refined_certificate,
    solve_partition_lp,
)

REPORT = "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"
CASES = [(3, 3), (8, 2), (8, 3), (3, 2)]   # (impulse node, impulse DOF type)


def degenerate_problem(node, dof, T=5.0, M=100.0):
    base = load_case("ch6")
    case = replace(base, actuators=parse_actuators(REPORT), controlled_modes=6,
                   impulse_node=node, impulse_dof=dof)
    return global_problem(control_setup(case), np.full(6, M), T)


def propagate(problem, arcs):
    """Terminal state of per-input contiguous arcs, by one augmented ``expm`` per piece
    of the union grid (written here, not the package's ZOH)."""
    n, m = problem.n, problem.m
    pts = sorted({0.0, problem.T} | {t for seq in arcs for a in seq for t in a[:2]})
    x = np.array(problem.x0, float)
    F = np.zeros((n + 1, n + 1))
    for a, b in zip(pts[:-1], pts[1:]):
        if b <= a:
            continue
        mid = 0.5 * (a + b)
        u = np.zeros(m)
        for i, seq in enumerate(arcs):
            for s, e, lv in seq:
                if s <= mid < e:
                    u[i] = lv
        F[:n, :n] = problem.A
        F[:n, n] = problem.B @ u
        E = sla.expm(F * (b - a))
        x = E[:n, :n] @ x + E[:n, n]
    return x


def quadrature_dual(problem, nu, N=400_000):
    """``phi(nu)`` by the trapezoid rule on ``N`` intervals, the costate
    ``expm(A^T (T - t)) nu`` from an eigendecomposition of ``A^T``."""
    lam, V = np.linalg.eig(problem.A.T)
    c = np.linalg.solve(V, nu.astype(complex))
    t = np.linspace(0.0, problem.T, N + 1)
    Q = ((V[None, :, :] * np.exp(np.outer(problem.T - t, lam))[:, None, :]) @ c).real
    g = Q @ problem.B
    ex = np.maximum(np.abs(g) - problem.weights, 0.0)
    pen = np.trapezoid(ex, t, axis=0) @ problem.bounds
    d = sla.expm(problem.A * problem.T) @ problem.x0 - problem.target
    return float(nu @ d - pen)


@pytest.fixture(scope="module")
def optima():
    """Per case: the problem, the 2000-step LP and the LP path's certified optimum
    (:func:`certified_switch_times`, what ``certified_optimum(method="lp")`` runs)."""
    out = {}
    for node, dof in CASES:
        p = degenerate_problem(node, dof)
        lp = solve_fuel_lp(p, 2000)
        out[node, dof] = (p, lp, certified_switch_times(p, lp))
    return out


@pytest.mark.parametrize("case", CASES)
def test_lp_path_certifies_the_degenerate_case(optima, case):
    """Certified within 1e-6, the plan independently at rest with its levels within the
    bounds and its fuel the reported upper bound, lower <= upper; the interval's width
    re-evaluated here (the fuel summed from the arcs, the dual function at the reported
    multiplier by dense quadrature, accurate to ~1e-8 relative: 1e-7 allowed) is the
    reported gap and within the certification tolerance."""
    p, _, c = optima[case]
    arcs = c.certificate.upper.arcs
    assert c.certified and c.lower.certified <= c.upper and c.gap <= CERT_TOL
    for i, seq in enumerate(arcs):
        assert all(abs(lv) <= p.bounds[i] for _, _, lv in seq)
        assert seq[0][0] == 0.0 and seq[-1][1] == pytest.approx(p.T, rel=1e-15)
    fuel = sum(p.weights[i] * abs(lv) * (b - a) for i, seq in enumerate(arcs)
               for a, b, lv in seq)
    assert fuel == pytest.approx(c.upper, rel=1e-12)
    miss = np.abs(propagate(p, arcs) - p.target).max() / initial_scale(p)
    assert miss <= 1e-9
    q = quadrature_dual(p, c.lower.nu)
    assert c.lower.certified <= q * (1 + 1e-7)      # the lower bound is not overstated
    assert (fuel - q) / fuel <= CERT_TOL + 1e-7
    assert (fuel - q) / fuel == pytest.approx(c.gap, abs=1e-7)


@pytest.mark.parametrize("case", CASES)
def test_bounds_bracket_independent_evaluations(optima, case):
    """Weak duality against plans computed elsewhere: a 20,000-step uniform LP (its own
    fuel, a feasible plan up to its residual) is above the lower bound, and within its
    O(h^2) of the upper bound; the 2000-step LP is above the upper bound.  The lower
    bound is the dual function at the reported multiplier: dense quadrature reproduces
    it."""
    p, coarse, c = optima[case]
    fine = solve_fuel_lp(p, 20_000)
    assert c.lower.certified <= fine.fuel and c.upper <= coarse.fuel * (1 + 1e-12)
    assert fine.fuel - c.upper <= 1e-4 * c.upper
    assert np.array_equal(c.lower.nu, c.solution.nu)
    q = quadrature_dual(p, c.lower.nu)
    assert q == pytest.approx(c.lower.value, rel=1e-7)


def test_gap_methods_on_a_degenerate_case(optima, monkeypatch):
    """``certified_optimum``: "lp" returns the LP path's numbers.  "dual" certifies node 3
    DOF 3 since Newton removes the arc it shrinks to nothing (``ZENO_STEPS``), inside
    the LP path's interval; without that removal it refuses (one line, a DualFailure)
    and "auto" falls back to the LP path with the dual's reason."""
    import imsc_opt.optimum.dual as dual
    import imsc_opt.optimum.dual_newton as newton

    p, _, c = optima[3, 3]
    g = certified_optimum(p, method="lp")
    assert g.certified and g.method == "lp" and g.source == c.source
    # certified_optimum re-certifies the plan in the problem's own units
    # (imsc_opt.optimum.original_units.recertify): propagated and corrected again there, its
    # numbers are not the scaled path's bit for bit (1.4e-9 apart, measured), but both
    # intervals contain the same minimum, so they overlap, each within its own width
    assert g.lower <= c.upper * (1 + 1e-12) and c.lower.certified <= g.fuel * (1 + 1e-12)
    assert abs(g.fuel - c.upper) <= g.gap * g.fuel + c.gap * c.upper + 1e-12 * c.upper
    d = certified_optimum(p, method="dual")
    assert d.method == "dual" and d.lower <= g.fuel * (1 + 1e-12)
    assert g.lower <= d.fuel * (1 + 1e-12)
    monkeypatch.setattr(newton, "ZENO_STEPS", 10**9)
    with pytest.raises(dual.DualFailure) as exc:
        certified_optimum(p, method="dual")
    assert "\n" not in str(exc.value)
    a = certified_optimum(p, method="auto")
    assert a.method == "lp" and a.fallback and a.fuel == g.fuel and a.lower == g.lower


def test_methods_agree_where_both_certify(optima):
    """Node 3, DOF 2 certifies both by a switch-time structure (the LP path's seeds) and
    by the refined LP alone: the two intervals overlap."""
    p, lp, c = optima[3, 2]
    assert c.source != "refined-lp"
    r = refined_certificate(p, lp)
    assert r.certified
    lo, hi = r.certificate.interval
    assert lo <= c.upper and c.lower.certified <= hi
    # the refined LP's plan: its levels are the LP's, the correction small
    assert r.certificate.upper.correction_fuel <= 1e-9 * hi


def test_width_is_the_sum_of_piece_terms():
    """``J_LP - phi(nu) = sum of the pieces' Jensen terms`` (refined_lp docstring), on a
    uniform grid and after one split."""
    p = degenerate_problem(8, 3)
    K = 500
    edges = [np.linspace(0.0, p.T, K + 1) for _ in range(p.m)]
    levels, nu, value, cols = solve_partition_lp(p, edges)
    gap = value - fuel_lower_bound(p, nu).value
    terms = sum(t for gi in piece_gaps(p, edges, cols, nu) for _, t in gi)
    assert gap > 1e-6 * value
    assert terms == pytest.approx(gap, rel=1e-6)
    fuel = sum(p.weights[i] * np.sum(np.abs(lv) * np.diff(edges[i]))
               for i, lv in enumerate(levels))
    assert fuel == pytest.approx(value, rel=1e-9)
    # columns are exact averages: the uniform LP's condensed column / h
    Ad, Bd, h = p.discretize(K)
    assert np.allclose(piece_columns(p, edges[0], 0)[-1], Bd[:, 0] / h, rtol=1e-12,
                       atol=1e-15)


def test_refusal_is_honest_when_rounds_run_out():
    """One round from a coarse grid cannot reach 1e-6 on node 8, DOF 2: the result says
    so (a wide, valid interval with its reason), no certified number."""
    p = degenerate_problem(8, 2)
    r = refined_certificate(p, solve_fuel_lp(p, 2000), rounds=1)
    assert not r.certified and r.certificate.valid
    assert "wider than" in r.certificate.reason
    lo, hi = r.certificate.interval
    assert lo <= hi


def test_split_actuator_double_integrator_is_the_known_optimum():
    """The double integrator with its actuator split into two identical halves: any
    split of the optimal force is optimal (non-unique), the optimum is the single
    actuator's closed form (test_transcribe_lp.di_reference)."""
    X1, X2, N, T = 1.0, 0.3, 1.5, 4.0
    ref = di_reference(X1, X2, N, T)
    one = di_problem(X1, X2, N, T)
    p = fuel_problem(one.A, np.hstack([one.B, one.B]), one.x0, T, [N / 2, N / 2])
    r = refined_certificate(p, solve_fuel_lp(p, 400))
    lo, hi = r.certificate.interval
    assert r.certified and lo <= ref["J"] <= hi
    assert (hi - lo) <= 1e-8 * ref["J"]


def test_singular_scalar_integrator():
    """``x' = u``, ``x(0) = 1``, ``x(T) = 0``, ``|u| <= 1`` over ``T = 3``: every
    ``u <= 0`` of integral -1 is optimal, ``J* = 1``, and ``|sigma| = w`` on the whole
    horizon (a singular arc throughout): nothing to refine, the uniform plan certifies."""
    p = fuel_problem(np.zeros((1, 1)), np.ones((1, 1)), [1.0], 3.0, [1.0])
    r = refined_certificate(p, solve_fuel_lp(p, 60))
    lo, hi = r.certificate.interval
    assert r.certified and lo <= 1.0 <= hi
    assert hi - lo <= 1e-9
