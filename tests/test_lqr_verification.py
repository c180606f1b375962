"""The closed-form modal LQR against independent numerics (issue: LQR verification).

The numerical side (imsc_opt.transcribe) never imports imsc_opt.lqr; these tests compare.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from imsc_opt.lqr import modal_lqr
from imsc_opt.transcribe.lq import discrete_riccati_cost, solve_lq_nlp, solve_lq_qp
from imsc_opt.transcribe.riccati import care_mpmath, care_scipy


def mode(w):
    return np.array([[0.0, 1.0], [-w * w, 0.0]]), np.array([[0.0], [1.0]])


decades = st.floats(-3, 3).map(lambda e: 10.0**e)


@given(w=st.floats(-3, 3.5).map(lambda e: 10.0**e), R=st.floats(-5, 5).map(lambda e: 10.0**e),
       q11=decades, q22=decades)
@settings(max_examples=examples(60), deadline=None)
@example(w=10.0**3.5, R=100.0, q11=1.0, q22=0.01)  # once broke the reference's double stage
def test_closed_form_matches_50_digit_reference(w, R, q11, q22):
    """Entrywise agreement with the mpmath Newton-Kleinman solution to 1e-12 relative,
    over many decades of w, R and Q (the closed form's entries carry a few ulps)."""
    d = modal_lqr(w, R=R, Q11=q11, Q22=q22, allow_overdamped=True)
    A, b = mode(w)
    ref = care_mpmath(A, b, np.diag([q11, q22]), np.array([[R]]), dps=50).K
    K = d.riccati_matrix(0)
    assert np.max(np.abs(K - ref) / np.abs(ref)) < 1e-12


def test_scipy_loses_entrywise_accuracy_on_ill_scaled_modes():
    """Where scipy's ARE solver loses digits the closed form does not (measured, not
    hidden): w = 448, R = 714, Q = diag(0.408, 163): scipy's K12 is ~2e-3 off the
    50-digit reference, the closed form ~1e-16; normwise both agree to ~3e-11."""
    w, R, q = 448.0, 714.0, (0.408, 163.0)
    A, b = mode(w)
    Q, Rm = np.diag(q), np.array([[R]])
    ref = care_mpmath(A, b, Q, Rm, dps=50).K
    Ks = care_scipy(A, b, Q, Rm).K
    Kc = modal_lqr(w, R=R, Q11=q[0], Q22=q[1]).riccati_matrix(0)
    rel = lambda K: np.abs(K - ref) / np.abs(ref)  # noqa: E731
    assert rel(Kc).max() < 1e-15
    assert rel(Ks)[0, 1] > 1e-6  # scipy's small entry is wrong in many digits
    assert np.linalg.norm(Ks - ref) / np.linalg.norm(ref) < 1e-9  # but normwise fine


def test_finite_horizon_cost_converges_to_the_riccati_value():
    """One Ch. VI-like mode (w = 3, rho = 4) from x0 = (0, 1): the exact-ZOH transcription's
    optimal cost approaches x0' K x0 at second order in h (error ratio ~4 per halving);
    one Richardson step leaves O(h^4) (ratio ~16), measured 6.0e-7 relative at h = 0.025.
    QP and NLP agree with the discrete Riccati recursion (the same discrete problem) to
    1e-8."""
    w = 3.0
    d = modal_lqr(w, rho=4.0)
    A, b = mode(w)
    Q, R = np.diag([d.Q11[0], d.Q22[0]]), np.array([[d.R[0]]])
    x0 = np.array([0.0, 1.0])
    exact = d.cost(0.0, 1.0)[0]
    T = 40.0  # tail exp(-2 zeta w_n T) ~ 1e-33
    Ks = [200, 400, 800, 1600]
    J = np.array([discrete_riccati_cost(A, b, Q, R, x0, T, k).cost for k in Ks])
    err = J - exact
    assert np.all(err > 0)  # piecewise-constant controls can only cost more
    ratios = err[:-1] / err[1:]
    assert np.all((ratios > 3.8) & (ratios < 4.2)), ratios
    rich = J[1:] + (J[1:] - J[:-1]) / 3
    rr = (rich[:-1] - exact) / (rich[1:] - exact)
    assert np.all((rr > 12) & (rr < 20)), rr
    assert abs(rich[-1] / exact - 1) < 1e-6  # measured 6.0e-7 at h = 40/1600 (2.3e-9 at 40/6400)
    qp = solve_lq_qp(A, b, Q, R, x0, T, 200).cost
    nlp = solve_lq_nlp(A, b, Q, R, x0, T, 200).cost
    assert qp == pytest.approx(J[0], rel=1e-8) and nlp == pytest.approx(J[0], rel=1e-8)
