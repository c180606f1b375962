"""Closed-form modal LQR (Ch. III): Table 6.1, (3.18) and its inverses, admissibility."""

from __future__ import annotations

from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from imsc_opt.errors import InputError
from imsc_opt.lqr import (
    CRITICAL_TOLERANCE,
    damping_ratio,
    modal_lqr,
    rho_for_damping,
    rho_for_settling_time,
)
from imsc_opt.reference import literature, table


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
    d = modal_lqr(w, R=R, Q11=q11, Q22=q22)
    res = mp_residual(w, R, q11, q22, d.K11[0], d.K12[0], d.K22[0])
    assert res < 5e-15


def test_rigid_mode():
    d = modal_lqr(0.0, R=2.0, Q11=3.0, Q22=1.0)
    assert d.K12[0] == pytest.approx(np.sqrt(6.0))
    assert d.omega_n[0] == pytest.approx((3.0 / 2.0) ** 0.25)
    with pytest.raises(InputError, match="Q11"):
        modal_lqr(0.0, R=1.0)
    # R < Q22^2 / (4 Q11) = 0.25: overdamped (3.17a), a valid design unless refused
    with pytest.raises(InputError, match="3.17a"):
        modal_lqr(0.0, R=0.01, Q11=1.0, Q22=1.0, allow_overdamped=False)
    d = modal_lqr(0.0, R=0.01, Q11=1.0, Q22=1.0)
    assert d.regime[0] == "overdamped" and d.zeta[0] > 1


def test_carex_1_1_reproduced_exactly():
    """CAREX example 1.1 (Benner, Laub, Mehrmann 1995; data in literature.toml): the double
    integrator is a rigid-body mode (w = 0) with Q = diag(1, 2), R = 1.  The closed form
    gives the printed X = [[2, 1], [1, 2]] bit for bit (every operation is exact: sqrt(1),
    sqrt(4)), its Riccati residual is zero in exact rational arithmetic, and the closed
    loop s^2 + 2 s + 1 is critically damped with the double pole -1."""
    ex = literature("carex_1_1")
    A, B, Q, R = (np.array(ex[k], float) for k in ("A", "B", "Q", "R"))
    # the example is the modal system of a rigid-body mode with a diagonal Q
    assert np.array_equal(A, [[0.0, 1.0], [0.0, 0.0]]) and np.array_equal(B, [[0.0], [1.0]])
    assert Q[0, 1] == Q[1, 0] == 0
    d = modal_lqr(0.0, R=float(R), Q11=Q[0, 0], Q22=Q[1, 1])
    X = d.riccati_matrix(0)
    assert np.array_equal(X, np.array(ex["X"]))
    # exact residual A^T X + X A - X B R^-1 B^T X + Q in rationals (no rounding at all)
    F = lambda M: [[Fraction(float(v)) for v in row] for row in np.atleast_2d(M)]  # noqa: E731

    def mul(P, S):
        return [[sum(P[i][k] * S[k][j] for k in range(len(S))) for j in range(len(S[0]))]
                for i in range(len(P))]

    Af, Bf, Qf, Xf = F(A), F(B), F(Q), F(X)
    Rinv = 1 / Fraction(float(R))
    At = [list(r) for r in zip(*Af)]
    Bt = [list(r) for r in zip(*Bf)]
    XG = mul(mul(Xf, Bf), mul(Bt, Xf))
    res = [[mul(At, Xf)[i][j] + mul(Xf, Af)[i][j] - Rinv * XG[i][j] + Qf[i][j]
            for j in range(2)] for i in range(2)]
    assert res == [[0, 0], [0, 0]]
    assert d.riccati_residual()[0] == 0.0
    # closed loop A - B R^-1 B^T X = [[0, 1], [-1, -2]]: critically damped, pole -1 twice
    assert d.regime[0] == "critical" and d.zeta[0] == 1.0 and d.omega_n[0] == 1.0
    assert np.array_equal(d.poles[0], [-1.0, -1.0])
    assert np.isnan(d.omega_d[0]) and np.isnan(d.phase[0])
    assert np.array_equal(d.gain_position, [1.0]) and np.array_equal(d.gain_velocity, [2.0])


def _mode(w):
    return np.array([[0.0, 1.0], [-w * w, 0.0]]), np.array([[0.0], [1.0]])


log_decades = st.floats(-2, 2).map(lambda e: 10.0**e)


@given(w=st.one_of(st.just(0.0), log_decades), R=log_decades, q11=st.one_of(st.just(0.0),
       log_decades), q22=st.one_of(st.just(0.0), log_decades))
@settings(max_examples=examples(300))
def test_every_admissible_weight_matches_scipy_care(w, R, q11, q22):
    """Random admissible weights (R > 0, Q >= 0 with (A, Q^1/2) detectable: Q11 > 0 for a
    rigid mode, Q11 + Q22 > 0 for an elastic one), every regime, against scipy's
    ``solve_continuous_are`` (Schur method, independent of the closed form).

    scipy is backward stable, not entrywise accurate (tests/test_lqr_verification.py), so
    K is compared normwise, to 100 cond eps with cond = ||H||_2 / sep the conditioning of
    the Hamiltonian's stable subspace (``sep = 2 zeta w_n``, the distance between its
    stable and unstable eigenvalues): e.g. w = 100, Q = diag(1, 0) has zeta = 5e-5 and
    scipy's K is 2e-10 off (the closed form 1e-16, against 50 digits).  The poles are
    compared with the eigenvalues of scipy's closed loop A - b b^T K / R to 1e-7 relative
    to w_n: distinct eigenvalues move by cond * 1e-10, and a near-double pole (zeta within
    1e-4 of 1) is excluded from that comparison, as its eigenvalues are sensitive at
    sqrt(perturbation)."""
    detectable = q11 > 0 if w == 0 else q11 + q22 > 0
    assume(detectable)
    d = modal_lqr(w, R=R, Q11=q11, Q22=q22)
    A, b = _mode(w)
    Ks = sla.solve_continuous_are(A, b, np.diag([q11, q22]), np.array([[R]]))
    K = d.riccati_matrix(0)
    H = np.block([[A, -b @ b.T / R], [-np.diag([q11, q22]), -A.T]])
    cond = np.linalg.norm(H, 2) / (2 * d.zeta[0] * d.omega_n[0])
    assert np.linalg.norm(K - Ks) <= 100 * cond * np.finfo(float).eps * np.linalg.norm(Ks)
    assert d.riccati_residual()[0] <= 1e-13
    eig = np.linalg.eigvals(A - b @ b.T @ Ks / R)
    assert np.all(eig.real < 0)  # scipy's solution is the stabilising one
    assert np.all(d.poles[0].real < 0)
    # the poles are the roots of s^2 + 2 zeta w_n s + w_n^2 (Vieta, to rounding)
    p = d.poles[0]
    assert abs(-(p[0] + p[1]) - 2 * d.zeta[0] * d.omega_n[0]) <= 1e-13 * d.omega_n[0] * (
        1 + d.zeta[0])
    assert abs(p[0] * p[1] - d.omega_n[0] ** 2) <= 1e-13 * d.omega_n[0] ** 2 * (
        1 + d.zeta[0]) ** 2
    if abs(d.zeta[0] - 1) > 1e-4:
        key = lambda z: (z.real, z.imag)  # noqa: E731
        assert np.allclose(sorted(p, key=key), sorted(eig, key=key), rtol=0,
                           atol=1e-7 * d.omega_n[0] * (1 + d.zeta[0]))
        assert (d.regime[0] == "underdamped") == bool(np.any(eig.imag != 0))
        assert d.regime[0] == ("underdamped" if d.zeta[0] < 1 else "overdamped")
    if d.regime[0] == "underdamped":
        assert d.omega_d[0] == pytest.approx(abs(p[0].imag), rel=1e-15)
        assert np.isfinite(d.phase[0])
    else:
        assert np.isnan(d.omega_d[0]) and np.isnan(d.phase[0]) and np.all(p.imag == 0)


def test_regimes_around_the_critical_weight():
    """An elastic mode with Q = diag(w^2, 1): zeta = 1 at rho = 1/8 (3.17b).  Just above
    it the design is underdamped, just below overdamped, and the two real poles of the
    overdamped design multiply to w_n^2 and sum to -2 zeta w_n."""
    w = 2.0
    under = modal_lqr(w, rho=0.125 * (1 + 1e-6))
    over = modal_lqr(w, rho=0.125 * (1 - 1e-6))
    assert under.regime[0] == "underdamped" and over.regime[0] == "overdamped"
    # exact critical point in real arithmetic: rho = 1/8 gives zeta = 1 within rounding
    crit = modal_lqr(w, rho=0.125)
    assert abs(crit.zeta[0] - 1) <= CRITICAL_TOLERANCE and crit.regime[0] == "critical"
    slow, fast = over.poles[0].real
    assert slow > fast and slow * fast == pytest.approx(over.omega_n[0] ** 2, rel=1e-14)
    assert slow + fast == pytest.approx(-2 * over.zeta[0] * over.omega_n[0], rel=1e-14)
    # strongly overdamped: the slow pole is computed without cancellation
    d = modal_lqr(1.0, R=1.0, Q11=1e-12, Q22=1e8)
    slow = d.poles[0, 0].real
    # slow pole ~ -wn^2 / (2 zeta wn) = -wn^2 R / K22, to first order in the small ratio
    assert slow == pytest.approx(-d.omega_n[0] ** 2 * d.R[0] / d.K22[0], rel=1e-6)


def test_elastic_mode_with_velocity_weight_only():
    """Q11 = 0, Q22 > 0 is admissible for an elastic mode (its poles +-i w are observable
    through the velocity): K12 = 0, the frequency is unchanged, zeta = sqrt(Q22/R)/(2w)."""
    d = modal_lqr(3.0, R=2.0, Q11=0.0, Q22=0.5)
    assert d.K12[0] == 0 and d.omega_n[0] == 3.0
    assert d.zeta[0] == pytest.approx(np.sqrt(0.5 / 2.0) / 6.0, rel=1e-15)


def test_bad_inputs():
    with pytest.raises(InputError, match="3.17b"):
        modal_lqr(2.0, rho=0.1, allow_overdamped=False)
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


@pytest.mark.parametrize("kwargs, name", [
    (dict(omega=1.0, R=0.0), "R"), (dict(omega=1.0, R=-2.0), "R"),
    (dict(omega=1.0, R=np.nan), "R"), (dict(omega=1.0, R=np.inf), "R"),
    (dict(omega=1.0, R=1.0, Q11=-1.0), "Q11"), (dict(omega=1.0, R=1.0, Q22=-1e-300), "Q22"),
    (dict(omega=1.0, R=1.0, Q11=np.nan), "Q11"), (dict(omega=1.0, R=1.0, Q22=np.nan), "Q22"),
    (dict(omega=1.0, R=1.0, Q11=0.0, Q22=0.0), "Q11 / Q22"),
    (dict(omega=0.0, R=1.0, Q11=0.0, Q22=1.0), "Q11"),
    (dict(omega=1.0, R="abc"), "R"), (dict(omega=[], R=1.0), "omega"),
    (dict(omega=1e-200, R=1.0, Q11=0.0, Q22=1.0), "omega / R / Q11 / Q22"),
    (dict(omega=1e200, rho=4.0), "rho"),
])
def test_invalid_weight_is_named(kwargs, name):
    with pytest.raises(InputError) as exc:
        modal_lqr(**kwargs)
    assert str(exc.value).startswith(f"{name}: expected")


def test_overdamped_gives_nan_phase():
    d = modal_lqr(2.0, rho=0.05)
    assert d.zeta[0] > 1 and np.isnan(d.omega_d[0]) and np.isnan(d.phase[0])
    assert d.regime[0] == "overdamped" and np.all(d.poles[0].imag == 0)


def test_vectorised_many_modes():
    w = np.linspace(0.1, 1e3, 100_000)
    d = modal_lqr(w, rho=4.0)
    assert d.K12.shape == (100_000,)
    assert np.allclose(d.zeta_control, damping_ratio(4.0), rtol=1e-12)


def test_cli_json_of_every_regime(capsys):
    """``imsc-opt lqr --json``: CAREX 1.1 (critical), an overdamped and an underdamped
    elastic mode; omega_d and phase are null unless underdamped, the poles [re, im] pairs
    (here compared with the eigenvalues of A - b b^T K / R, computed by numpy)."""
    import json

    from imsc_opt.cli import main

    code = main(["lqr", "--omega", "0,2,3", "--R", "1,0.0125,0.5", "--Q11", "1,4,9",
                 "--Q22", "2,1,1", "--json"])
    modes = json.loads(capsys.readouterr().out)["modes"]
    assert code == 0
    assert [m["regime"] for m in modes] == ["critical", "overdamped", "underdamped"]
    assert modes[0]["poles"] == [[-1.0, 0.0], [-1.0, 0.0]]
    assert modes[0]["omega_d"] is None and modes[1]["phase"] is None
    assert modes[2]["omega_d"] > 0 and modes[2]["phase"] > 0
    for m in modes:
        A = np.array([[0.0, 1.0], [-m["omega"] ** 2, 0.0]])
        b = np.array([[0.0], [1.0]])
        K = np.array([[m["K11"], m["K12"]], [m["K12"], m["K22"]]])
        eig = sorted(np.linalg.eigvals(A - b @ b.T @ K / m["R"]), key=lambda z: (z.real, z.imag))
        got = sorted((complex(*p) for p in m["poles"]), key=lambda z: (z.real, z.imag))
        # a double pole (CAREX) is sensitive at sqrt(eps) ~ 1.5e-8 in the eigenvalue solver
        assert np.allclose(got, eig, rtol=0, atol=1e-7)


def test_flags_override_the_case_only_when_given(capsys):
    """``imsc-opt lqr ch6 --structural-damping Z --rho P`` uses Z and P (the damping flag
    was silently ignored): the design's zeta_control is (3.18) at P, zeta is zeta_control
    + Z and the JSON reports both; without the flags the case's rho = 4 and 0.05 are used.
    rho = 0.05 < 1/8 gives an overdamped design of every mode."""
    import json

    from imsc_opt.cli import main

    runs = {}
    for flag in ((), ("--structural-damping", "0.3", "--rho", "2"), ("--rho", "0.05")):
        assert main(["lqr", "ch6", "--json", *flag]) == 0
        runs[flag] = json.loads(capsys.readouterr().out)
    for rep, rho, zs in zip(runs.values(), (4.0, 2.0, 0.05), (0.05, 0.3, 0.05)):
        assert rep["rho"] == rho and rep["structural_damping"] == zs
        assert all(m["zeta_control"] == pytest.approx(damping_ratio(rho), rel=1e-12) and
                   m["zeta"] == pytest.approx(m["zeta_control"] + zs, rel=1e-15)
                   for m in rep["modes"])
    assert all(m["regime"] == "overdamped" for m in runs[("--rho", "0.05")]["modes"])
    fuels = [rep["fuel"] for rep in runs.values()]
    assert len(set(fuels)) == 3


def test_extreme_weights_are_computed_to_a_few_ulps_or_refused():
    """Weights over 300 decades (w, R, Q11, Q22 in 1e-150 .. 1e150, rigid modes and
    Q11 = 0 mixed in): each design is either refused as out of double range (InputError,
    never SolverError or a silent 0/inf) or has K entries within 16 eps of (3.11) evaluated
    at 400 digits.  The float code uses Q11 / (w^2 + hypot(w^2, sqrt(Q11/R))), the
    reference R Q11 / (R w^2 + sqrt(R^2 w^4 + R Q11)); each entry takes at most ~8
    correctly rounded operations (<= 4 eps), 16 eps doubles that twice; measured 3.1 eps."""
    rng = np.random.default_rng(20261215)
    computed = refused = 0
    worst = 0.0
    with mp.workdps(400):
        for _ in range(1000):
            w, R, q11, q22 = 10.0 ** rng.uniform(-150, 150, 4)
            w = 0.0 if rng.random() < 0.2 else w
            q11 = 0.0 if rng.random() < 0.1 and w > 0 else q11
            try:
                d = modal_lqr(w, R=R, Q11=q11, Q22=q22)
            except InputError as exc:
                assert exc.name in ("omega / R / Q11 / Q22", "Q11"), exc
                refused += 1
                continue
            W, Rm, Q1, Q2 = (mp.mpf(float(x)) for x in (w, R, q11, q22))
            K12 = Rm * Q1 / (Rm * W**2 + mp.sqrt(Rm**2 * W**4 + Rm * Q1))
            K22 = mp.sqrt(Rm * (Q2 + 2 * K12))
            K11 = K22 * (W**2 + K12 / Rm)
            for got, ref in ((d.K11[0], K11), (d.K12[0], K12), (d.K22[0], K22)):
                err = abs(mp.mpf(float(got)) - ref) / ref if ref != 0 else mp.mpf(int(got != 0))
                worst = max(worst, float(err))
            computed += 1
    assert computed > 800 and refused > 0
    assert worst <= 16 * np.finfo(float).eps, worst
