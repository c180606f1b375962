"""Closed-form modal LQR (Ch. III): Table 6.1, (3.18) and its inverses, admissibility."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from imsc_opt.errors import InputError
from imsc_opt.lqr import damping_ratio, modal_lqr, rho_for_damping, rho_for_settling_time
from imsc_opt.reference import table


def test_table_6_1_reproduced():
    """Every column of Table 6.1 from its frequencies, rho = 4 and structural damping 0.05.

    The table prints six decimals, i.e. up to 5e-7/2.9 ~ 2e-7 relative rounding on the
    smallest entries; 1e-5 is the issue's bound, and the measured error is ~8e-7.
    """
    t = table("table_6_1")
    w = np.array(t["frequencies"][:6])
    d = modal_lqr(w, rho=t["rho"], structural_damping=t["structural_damping"])
    assert np.allclose(d.zeta, t["damping_ratio"], rtol=1e-5, atol=0)
    assert np.allclose(d.omega_n, t["modified_frequency"], rtol=1e-5, atol=0)
    assert np.allclose(d.omega_d, t["damped_frequency"], rtol=1e-5, atol=0)
    assert np.allclose(d.phase, t["phase_angle"], rtol=1e-5, atol=0)
    # the text's "zeta = 0.33" is the control damping alone
    assert d.zeta_control[0] == pytest.approx(0.33, abs=5e-3)
    # (3.18) at rho = 4, evaluated here: sqrt(1 - 2 rho + 2 sqrt(rho (1 + rho))) /
    # (2 (rho (1 + rho))^(1/4)); the design's value comes from K22 (3.11)
    rho = 4.0
    z318 = np.sqrt(1 - 2 * rho + 2 * np.sqrt(rho * (1 + rho))) / (2 * (rho * (1 + rho)) ** 0.25)
    assert d.zeta_control[0] == pytest.approx(z318, rel=1e-12)


@given(st.floats(0.1251, 1e8))
@settings(max_examples=examples(200), deadline=None)
def test_damping_formula_matches_riccati_route(rho):
    """(3.18) and K22 / (2 R w_n) from (3.11, 3.13) are two routes to the same zeta."""
    d = modal_lqr(3.7, rho=rho)
    assert damping_ratio(rho) == pytest.approx(d.zeta_control[0], rel=1e-12)
    assert d.omega_n[0] == pytest.approx(3.7 * (1 + 1 / rho) ** 0.25, rel=1e-13)


@given(st.floats(1e-3, 0.999))
@settings(max_examples=examples(200), deadline=None)
def test_rho_for_damping_inverts_3_18(zeta):
    rho = rho_for_damping(zeta)
    assert rho > 0.125
    assert damping_ratio(rho) == pytest.approx(zeta, rel=1e-10)


def test_settling_time_choice_of_ch6():
    """Lowest mode settling to 5 % in 3 s needs rho ~ 4.4; the report rounds to rho = 4."""
    w1 = table("table_6_1")["frequencies"][0]
    rho = rho_for_settling_time(w1, 3.0)[0]
    d = modal_lqr(w1, rho=rho)
    assert -np.log(0.05) / (d.zeta_control[0] * d.omega_n[0]) == pytest.approx(3.0, rel=1e-10)
    assert 4.0 < rho < 5.0


def mp_residual(w, R, Q11, Q22, K11, K12, K22, dps=60):
    """The Riccati residual of a candidate K, evaluated in mpmath (no rounding of its own)."""
    with mp.workdps(dps):
        A = mp.matrix([[0, 1], [-mp.mpf(w) ** 2, 0]])
        b = mp.matrix([[0], [1]])
        K = mp.matrix([[mp.mpf(K11), mp.mpf(K12)], [mp.mpf(K12), mp.mpf(K22)]])
        Q = mp.matrix([[mp.mpf(Q11), 0], [0, mp.mpf(Q22)]])
        Res = A.T * K + K * A - K * b * b.T * K / mp.mpf(R) + Q
        scale = mp.norm(A.T * K, 1) + mp.norm(K * b * b.T * K / mp.mpf(R), 1) + mp.norm(Q, 1)
        return float(mp.norm(Res, 1) / scale)


@given(w=st.floats(1e-3, 1e4), R=st.floats(1e-6, 1e6), q11=st.floats(1e-4, 1e4),
       q22=st.floats(1e-4, 1e4))
@settings(max_examples=examples(150), deadline=None)
def test_riccati_residual_near_machine_precision(w, R, q11, q22):
    """Over many decades the closed form's relative Riccati residual is a few ulps."""
    d = modal_lqr(w, R=R, Q11=q11, Q22=q22, allow_overdamped=True)
    res = mp_residual(w, R, q11, q22, d.K11[0], d.K12[0], d.K22[0])
    assert res < 5e-15


def test_rigid_mode():
    d = modal_lqr(0.0, R=2.0, Q11=3.0, Q22=1.0)
    assert d.K12[0] == pytest.approx(np.sqrt(6.0))
    assert d.omega_n[0] == pytest.approx((3.0 / 2.0) ** 0.25)
    with pytest.raises(InputError, match="Q11"):
        modal_lqr(0.0, R=1.0)
    with pytest.raises(InputError, match="3.17a"):
        modal_lqr(0.0, R=0.01, Q11=1.0, Q22=1.0)  # R < Q22^2 / (4 Q11) = 0.25


def test_bad_inputs():
    with pytest.raises(InputError, match="3.17b"):
        modal_lqr(2.0, rho=0.1)
    with pytest.raises(InputError, match="omega"):
        modal_lqr([-1.0, 2.0], rho=4)
    with pytest.raises(InputError, match="R"):
        modal_lqr([1.0, 2.0], R=[1.0, 2.0, 3.0])
    with pytest.raises(InputError, match="R"):
        modal_lqr(1.0, R=-1.0)
    with pytest.raises(InputError, match="omega"):
        modal_lqr([np.nan], rho=4)
    with pytest.raises(InputError, match="rho"):
        modal_lqr(0.0, rho=4)
    with pytest.raises(InputError, match="zeta"):
        rho_for_damping(1.2)
    with pytest.raises(InputError, match="settling_time"):
        rho_for_settling_time(3.0, 1e-6)


def test_overdamped_allowed_gives_nan_phase():
    d = modal_lqr(2.0, rho=0.05, allow_overdamped=True)
    assert d.zeta[0] > 1 and np.isnan(d.omega_d[0]) and np.isnan(d.phase[0])


def test_vectorised_many_modes():
    w = np.linspace(0.1, 1e3, 100_000)
    d = modal_lqr(w, rho=4.0)
    assert d.K12.shape == (100_000,)
    assert np.allclose(d.zeta_control, damping_ratio(4.0), rtol=1e-12)
