"""The powers-of-two change of units of imsc_opt.optimum.scaling.

References are the definitions themselves (module docstring): ``A' = D^-1 A D / s``,
``B' = D^-1 B / s``, ``z0 = D^-1 x0``, ``T' = s T``, ``J = J'/s``, ``nu = D^-1 nu' / s``,
and the problem-level invariants they imply (the same dual function value, the same
terminal state by exact propagation), computed independently on both problems.
"""

from __future__ import annotations

import numpy as np
import pytest

from imsc_opt.control_setup import control_setup
from imsc_opt.optimum import global_problem
from imsc_opt.optimum.certificate import certify
from imsc_opt.optimum.dual_bound import fuel_lower_bound
from imsc_opt.optimum.fuel_problem import arcs_terminal_state, modal_blocks
from imsc_opt.optimum.original_units import solve_lp
from imsc_opt.optimum.scaling import WINDOW, transcription_scaling


@pytest.fixture(scope="module")
def beam():
    return global_problem(control_setup("beam"), np.full(4, 100.0), 0.004)


def test_ch6_is_left_alone():
    p = global_problem(control_setup("ch6"), np.full(6, 100.0), 5.0)
    sc = transcription_scaling(p)
    assert sc.identity and sc.problem is p


def test_beam_scales_are_exact_powers_of_two(beam):
    sc = transcription_scaling(beam)
    q, s, D = sc.problem, sc.s, sc.D
    assert s == 2048.0 and np.all(np.log2(D) == np.round(np.log2(D)))
    # the definitions, entry by entry, bit for bit (powers of two: no rounding)
    np.testing.assert_array_equal(q.A, beam.A * D[None, :] / D[:, None] / s)
    np.testing.assert_array_equal(q.B * D[:, None] * s, beam.B)
    np.testing.assert_array_equal(q.x0 * D, beam.x0)
    assert q.T == beam.T * s and q.T / s == beam.T
    # still undamped modal pairs (the closed-form maps of the refinement apply), with
    # frequencies w / s and rate and state within the window
    w = sorted(b[3] for b in modal_blocks(q.A))
    w0 = sorted(b[3] for b in modal_blocks(beam.A))
    np.testing.assert_allclose(np.array(w) * s, w0, rtol=1e-15)
    assert WINDOW[0] <= max(w) <= WINDOW[1]
    assert WINDOW[0] <= np.abs(q.x0).max() <= WINDOW[1]


def test_mapped_multiplier_and_arcs_are_the_same_point(beam):
    """Dual function and exact propagation, evaluated separately on the two problems."""
    sc = transcription_scaling(beam)
    from imsc_opt.optimum.lp import solve_fuel_lp

    nu_s = 1.2 * solve_fuel_lp(sc.problem, 200).nu  # past the optimum: a real penalty
    L_s = fuel_lower_bound(sc.problem, nu_s)
    L = fuel_lower_bound(beam, sc.nu(nu_s), cells=L_s.cells)
    assert L.penalty > 0.1 * abs(L.linear_term) and L.crossings == L_s.crossings
    assert L.value == pytest.approx(sc.fuel(L_s.value), rel=1e-12)
    assert L.penalty == pytest.approx(sc.fuel(L_s.penalty), rel=1e-12)
    # the Taylor truncation bound is unit-free: negligible in both units (the bound on
    # the raw coefficients was 9e10 lbf s here, with w^2 ~ 3e8 in seconds)
    assert L.error_bound <= 1e-15 * L.penalty and L_s.error_bound <= 1e-15 * L_s.penalty
    arcs_s = [[(0.0, 1.0, 50.0), (3.0, 4.5, -20.0)], [], [(2.0, 2.5, 100.0)], []]
    x_s = arcs_terminal_state(sc.problem, arcs_s)
    x = arcs_terminal_state(beam, sc.arcs(arcs_s))
    np.testing.assert_allclose(x, x_s * sc.D, rtol=1e-9, atol=1e-12 * np.abs(x).max())


def test_lp_and_certificate_in_original_units(beam):
    """The LP solved in scaled units, mapped back: its fuel, grid and terminal state are
    those of the original problem; the certificate recomputed there closes."""
    sc = transcription_scaling(beam)
    r = solve_lp(beam, 400)
    assert r.h == pytest.approx(beam.T / 400, rel=1e-15) and r.t[-1] == beam.T
    np.testing.assert_allclose(r.x[-1], 0.0, atol=1e-6 * np.abs(beam.x0).max())
    steps = [[(k * r.h, (k + 1) * r.h, float(u)) for k, u in enumerate(r.u[:, i])]
             for i in range(beam.m)]
    c = certify(beam, steps, r.nu)
    assert c.valid and c.upper.fuel == pytest.approx(r.fuel, rel=1e-6)
    assert c.lower.certified <= c.upper.fuel
    assert sc.fuel(2048.0) == 1.0
