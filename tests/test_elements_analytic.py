"""Element matrices against the report's closed forms, and single beams and strings against
beam and string theory.

The element functions of :mod:`imsc_opt.structure.elements` derive every matrix by
Gauss-Legendre quadrature; here they are compared with the closed forms printed in the
report (Ch. II.1.4) written out by hand, and assembled into one straight beam, shaft or
string whose deflections and frequencies are known in closed form.  Element length
``h = 3.7`` (not 1) so that a wrong power of ``h`` cannot hide.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.special import jn_zeros

from imsc_opt.structure import elements as el

H = 3.7

# a steel-like section used by the single-beam tests (units: in, lbf, s)
E, NU = 30e6, 0.3
G = E / (2 * (1 + NU))
K_SHEAR = el.shear_factor_rectangle(NU)
RHO = 0.283 / 386.09  # mass density


def _section(width, thickness):
    A = width * thickness
    I = width * thickness**3 / 12  # noqa: E741
    return A, I, E * I, K_SHEAR * G * A


# --------------------------------------------------------------------------------------
# closed forms
# --------------------------------------------------------------------------------------

def _bending_pattern(h):
    """The ``[[36, 3h, -36, 3h], ...]`` pattern of (2.33) and the rotary part of (2.39a)."""
    return np.array([[36, 3 * h, -36, 3 * h],
                     [3 * h, 4 * h**2, -3 * h, -(h**2)],
                     [-36, -3 * h, 36, -3 * h],
                     [3 * h, -(h**2), -3 * h, 4 * h**2]])


def test_shear_factor_rectangle():
    """(2.3): ``k = 10(1+nu)/(12+11nu)``; 5/6 at nu = 0, 0.8497 at nu = 0.3."""
    assert el.shear_factor_rectangle(0.0) == pytest.approx(5 / 6, rel=1e-15)
    assert el.shear_factor_rectangle(0.3) == pytest.approx(13 / 15.3, rel=1e-15)


def test_consistent_mass_239a():
    m = 0.37
    expected = m * H / 420 * np.array([[156, 22 * H, 54, -13 * H],
                                       [22 * H, 4 * H**2, 13 * H, -3 * H**2],
                                       [54, 13 * H, 156, -22 * H],
                                       [-13 * H, -3 * H**2, -22 * H, 4 * H**2]])
    np.testing.assert_allclose(el.bending_mass(m, 0.0, H), expected, rtol=1e-13, atol=0)


def test_rotary_inertia_239a():
    J = 0.021
    expected = J / (30 * H) * _bending_pattern(H)
    np.testing.assert_allclose(el.bending_mass(0.0, J, H), expected, rtol=1e-13,
                               atol=1e-16 * J / H)
    # and the two parts simply add
    np.testing.assert_allclose(el.bending_mass(0.37, J, H),
                               el.bending_mass(0.37, 0.0, H) + expected, rtol=1e-13)


def test_geometric_stiffness_233_constant_tension():
    T = 12.5
    np.testing.assert_allclose(el.geometric_stiffness(T, T, H), T / (30 * H) * _bending_pattern(H),
                               rtol=1e-13, atol=1e-14 * T / H)


def test_geometric_stiffness_linear_tension():
    """Tension varying linearly along the element, the two terms of (2.32).

    By hand, ``int_0^1 xi N_i' N_j' dxi`` for the cubic Hermite functions gives
    ``K_G = t0/(30h) S + (t1 - t0)/(60h) V`` with ``S`` the constant-tension pattern and
    ``V = [[36, 6h, -36, 0], [6h, 2h^2, -6h, -h^2], [-36, -6h, 36, 0], [0, -h^2, 0, 6h^2]]``.
    """
    t0, t1 = 3.0, 11.0
    V = np.array([[36, 6 * H, -36, 0], [6 * H, 2 * H**2, -6 * H, -(H**2)],
                  [-36, -6 * H, 36, 0], [0, -(H**2), 0, 6 * H**2]])
    expected = t0 / (30 * H) * _bending_pattern(H) + (t1 - t0) / (60 * H) * V
    np.testing.assert_allclose(el.geometric_stiffness(t0, t1, H), expected, rtol=1e-13,
                               atol=1e-14 * t1 / H)


def test_euler_bending_stiffness():
    EI = 2.6e4
    expected = EI / H**3 * np.array([[12, 6 * H, -12, 6 * H],
                                     [6 * H, 4 * H**2, -6 * H, 2 * H**2],
                                     [-12, -6 * H, 12, -6 * H],
                                     [6 * H, 2 * H**2, -6 * H, 4 * H**2]])
    np.testing.assert_allclose(el.bending_stiffness(EI, H, model="euler"), expected,
                               rtol=1e-13, atol=1e-12 * EI / H**3)


def test_report_shear_term_227a():
    """(2.27a): the report adds ``(EI)^2/(kGA h^5) v v^T``, ``v = [12, 6h, -12, 6h]``."""
    EI, kGA = 2.6e4, 1.6e6
    v = np.array([12, 6 * H, -12, 6 * H])
    extra = el.bending_stiffness(EI, H, kGA, "report") - el.bending_stiffness(EI, H,
                                                                              model="euler")
    np.testing.assert_allclose(extra, EI**2 / (kGA * H**5) * np.outer(v, v), rtol=1e-11,
                               atol=1e-12 * EI**2 / (kGA * H**5))


@pytest.mark.parametrize("model", ["timoshenko", "report", "euler"])
def test_bending_stiffness_rigid_modes(model):
    """Every bending element strains nothing under a rigid translation ``[1, 0, 1, 0]``
    and a rigid rotation ``[0, 1, h, 1]`` (nodal rotation = slope = cross-section rotation),
    and is positive definite on the complement (rank 2)."""
    K = el.bending_stiffness(2.6e4, H, 1.6e6, model)
    scale = np.abs(K).max()
    for r in (np.array([1.0, 0, 1, 0]), np.array([0.0, 1, H, 1])):
        assert np.abs(K @ r).max() < 1e-12 * scale * H
    lam = np.linalg.eigvalsh(K)
    assert np.sum(lam > 1e-10 * scale) == 2


def test_timoshenko_tends_to_euler():
    """``phi = 12EI/(kGA h^2) -> 0`` (infinitely stiff in shear): the Timoshenko element
    becomes the Euler-Bernoulli one, with error O(phi)."""
    EI = 2.6e4
    K_eb = el.bending_stiffness(EI, H, model="euler")
    for kGA in (1e8, 1e10):
        phi = 12 * EI / (kGA * H**2)
        K_t = el.bending_stiffness(EI, H, kGA, "timoshenko")
        err = np.abs(K_t - K_eb).max() / np.abs(K_eb).max()
        assert phi / 10 < err < 2 * phi


def test_torsion_227b_239b():
    """Torsion stiffness ``GJ/h [[1,-1],[-1,1]]`` (from ``V = 1/2 int GJ theta'^2``; the
    report's print, ``E J*/(4(1+nu)h) = GJ/(2h)``, keeps the energy's 1/2: documented in
    :func:`~imsc_opt.structure.elements.torsion_stiffness`, and confirmed by the tip
    twist below), and torsional mass ``J0 h/6 [[2,1],[1,2]]``."""
    GJ, J0 = 4.4e3, 1.3e-3
    np.testing.assert_allclose(el.torsion_stiffness(GJ, H),
                               GJ / H * np.array([[1, -1], [-1, 1]]), rtol=1e-13)
    np.testing.assert_allclose(el.torsion_mass(J0, H),
                               J0 * H / 6 * np.array([[2, 1], [1, 2]]), rtol=1e-13)


def test_string_230_236_241():
    """Cable stiffness (2.30) plus gravity stiffness (2.36) = ``(t0+t1)/(2h) [[1,-1],...]``;
    cable mass (2.41) ``m_c h/6 [[2,1],[1,2]]``."""
    t0, t1, mc = 5.0, 9.0, 2.2e-5
    np.testing.assert_allclose(el.string_stiffness(t0, t1, H),
                               (t0 + t1) / (2 * H) * np.array([[1, -1], [-1, 1]]), rtol=1e-13)
    np.testing.assert_allclose(el.string_stiffness(t0, t0, H),
                               t0 / H * np.array([[1, -1], [-1, 1]]), rtol=1e-13)
    np.testing.assert_allclose(el.string_mass(mc, H), mc * H / 6 * np.array([[2, 1], [1, 2]]),
                               rtol=1e-13)


def test_rigid_offset_222():
    """(2.20, 2.22): ``w_end1 = w1 + o1 s1``, ``w_end2 = w2 - o2 s2``, rotations unchanged."""
    o1, o2 = 0.8, 1.3
    expected = np.array([[1, o1, 0, 0], [0, 1, 0, 0], [0, 0, 1, -o2], [0, 0, 0, 1]])
    np.testing.assert_array_equal(el.rigid_offset(o1, o2), expected)


@pytest.mark.parametrize("model", ["timoshenko", "report", "euler"])
def test_rigid_offset_rigid_body_motion(model):
    """Block - beam - block moved rigidly (block centres ``L = o1 + h + o2`` apart): the
    transformed stiffness ``C^T K C`` strains nothing, while a relative rotation of the
    blocks does strain it (a wrong sign of either offset breaks the first statement)."""
    o1, o2 = 0.8, 1.3
    C = el.rigid_offset(o1, o2)
    K = C.T @ el.bending_stiffness(2.6e4, H, 1.6e6, model) @ C
    L = o1 + H + o2
    for r in (np.array([1.0, 0, 1, 0]), np.array([0.0, 1, L, 1])):
        assert np.abs(K @ r).max() < 1e-12 * np.abs(K).max() * L
    bend = np.array([0.0, 1, 0, -1])
    assert bend @ K @ bend > 1e-3 * np.abs(K).max()


# --------------------------------------------------------------------------------------
# assembled single members
# --------------------------------------------------------------------------------------

def _chain(Ke, Me, n_el, dof_per_node):
    """Assemble ``n_el`` identical elements in a straight chain."""
    n = dof_per_node * (n_el + 1)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    size = Ke.shape[0]
    for e in range(n_el):
        s = slice(dof_per_node * e, dof_per_node * e + size)
        K[s, s] += Ke
        M[s, s] += Me
    return K, M


def _frequencies(K, M, fixed, n_modes):
    free = np.setdiff1d(np.arange(K.shape[0]), fixed)
    lam = sla.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)], eigvals_only=True,
                   subset_by_index=[0, n_modes - 1])
    return np.sqrt(lam)


def _beam(n_el, L, EI, kGA, rhoA, rhoI, model, hermite_mass=False):
    """A straight beam of ``n_el`` elements.  The Timoshenko element uses its consistent
    (interdependent-interpolation) mass, as the lattice does, unless ``hermite_mass``."""
    h = L / n_el
    phi = 12 * EI / (kGA * h**2) if model == "timoshenko" and not hermite_mass else 0.0
    return _chain(el.bending_stiffness(EI, h, kGA, model), el.bending_mass(rhoA, rhoI, h, phi),
                  n_el, 2)


def _cantilever_tip(n_el, L, EI, kGA, model, P):
    K, _ = _beam(n_el, L, EI, kGA, 0.0, 0.0, model)
    free = np.arange(2, K.shape[0])  # clamped: w = 0 and cross-section rotation = 0
    f = np.zeros(K.shape[0])
    f[-2] = P
    q = np.zeros(K.shape[0])
    q[free] = sla.solve(K[np.ix_(free, free)], f[free], assume_a="pos")
    return q[-2], q[-1]


@pytest.mark.parametrize("n_el", [1, 3, 8])
def test_cantilever_tip_load(n_el):
    """Tip load on a stubby cantilever (L/t = 4, so shear adds 4.8 % to the deflection).

    * ``"timoshenko"``: tip deflection ``PL^3/(3EI) + PL/(kGA)`` and tip rotation
      ``PL^2/(2EI)`` to 1e-12 for any number of elements (the element is exact under end
      loads; only rounding remains, measured below 1e-13);
    * ``"euler"``: ``PL^3/(3EI)`` to 1e-12 (cubic Hermite is exact under end loads);
    * ``"report"`` (2.27a): its deflection is *smaller* than even Euler-Bernoulli's,
      although shear can only add flexibility: the erratum documented in
      :func:`~imsc_opt.structure.elements.bending_stiffness`.  Measured 4.0 %, 1.8 % and
      0.36 % below Euler-Bernoulli with 1, 3 and 8 elements (asserted: more than 0.1 %
      below, far beyond rounding); the deficit keeps shrinking with refinement (2.4e-4
      at 32 elements), so the report's element tends to Euler-Bernoulli and never gains
      the shear flexibility ``PL/kGA`` (+4.8 % here) at all.
    """
    L, P = 4.0, 100.0
    A, Iy, EI, kGA = _section(1.0, 1.0)
    w_eb = P * L**3 / (3 * EI)
    w_t, s_t = _cantilever_tip(n_el, L, EI, kGA, "timoshenko", P)
    assert w_t == pytest.approx(w_eb + P * L / kGA, rel=1e-12)
    assert s_t == pytest.approx(P * L**2 / (2 * EI), rel=1e-12)
    w_e, _ = _cantilever_tip(n_el, L, EI, kGA, "euler", P)
    assert w_e == pytest.approx(w_eb, rel=1e-12)
    w_r, _ = _cantilever_tip(n_el, L, EI, kGA, "report", P)
    assert w_r < w_eb * (1 - 1e-3)


def test_euler_simply_supported_frequencies_converge():
    """Slender simply supported beam, ``"euler"`` without rotary inertia, against
    ``(n pi/L)^2 sqrt(EI/(rho A))``.

    The consistent cubic-Hermite element converges from above with error O(h^4): the
    measured error of each of the first four modes falls by 15.2-16.3 per halving of the
    element size from 8 to 32 elements (asserted 14-18), and is 6e-8 to 1.6e-5 with 32
    elements (asserted 5e-5).  Finer meshes are not used: with 64 elements the first
    mode's error (9e-9) reaches the rounding floor of the eigensolver (condition number
    of ``K`` ~ N^4) and the ratio drops to 7.
    """
    L = 100.0
    A, Iy, EI, kGA = _section(2.0, 0.25)
    modes = np.arange(1, 5)
    exact = (modes * np.pi / L) ** 2 * np.sqrt(EI / (RHO * A))
    errs = []
    for n_el in (8, 16, 32):
        K, M = _beam(n_el, L, EI, None, RHO * A, 0.0, "euler")
        w = _frequencies(K, M, [0, 2 * n_el], 4)
        errs.append(w / exact - 1)
    errs = np.array(errs)
    assert np.all(errs > 0)  # Rayleigh-Ritz: consistent mass bounds from above
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 14) & (ratios < 18)), ratios
    assert np.abs(errs[-1]).max() < 5e-5, errs[-1]


def _timoshenko_ss(q, EI, kGA, rhoA, rhoI):
    """Lowest root of the simply supported Timoshenko frequency equation for the wave
    number ``q = n pi / L`` (mode shape ``w = W sin qx``, ``psi = Psi cos qx``):
    ``(kGA q^2 - rhoA w^2)(EI q^2 + kGA - rhoI w^2) - (kGA q)^2 = 0``."""
    b = rhoA * (EI * q**2 + kGA) + rhoI * kGA * q**2
    c = EI * kGA * q**4
    if rhoI == 0.0:
        return np.sqrt(c / b)
    a = rhoA * rhoI
    return np.sqrt(2 * c / (b + np.sqrt(b * b - 4 * a * c)))  # small root, no cancellation


# stubby beam: L/t = 5, where shear and rotary inertia matter (mode 4: 16 % and more)
STUBBY = dict(L=5.0, width=1.0, thickness=1.0)


def _stubby_errors(rotary: bool, n_els=(40, 80, 160), hermite_mass=False):
    L = STUBBY["L"]
    A, Iy, EI, kGA = _section(STUBBY["width"], STUBBY["thickness"])
    rhoI = RHO * Iy if rotary else 0.0
    q = np.arange(1, 5) * np.pi / L
    exact = np.array([_timoshenko_ss(qq, EI, kGA, RHO * A, rhoI) for qq in q])
    w = []
    for n_el in n_els:
        K, M = _beam(n_el, L, EI, kGA, RHO * A, rhoI, "timoshenko", hermite_mass)
        w.append(_frequencies(K, M, [0, 2 * n_el], 4))
    return np.array(w), exact, q


def test_timoshenko_without_rotary_inertia_converges():
    """Stubby beam, ``"timoshenko"`` element, rotary inertia off: converges to the
    Timoshenko frequency equation with ``rho I = 0`` (shear flexibility only; 0.3 % to
    13 % below Euler-Bernoulli for modes 1-4).

    Convergence is second order (error ratio 4.01-4.07 per halving from 10 to 40
    elements, asserted 3.8-4.2): the interdependent interpolation is exact for end loads,
    not for the distributed inertia load.  Error with 40 elements measured 2.3e-5 to
    2.5e-3, asserted 3e-3 (finer meshes: mode 1's error changes sign near 80 elements, so
    its ratio there is meaningless).
    """
    w, exact, _ = _stubby_errors(rotary=False, n_els=(10, 20, 40))
    errs = w / exact - 1
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 3.8) & (ratios < 4.2)), ratios
    assert np.abs(errs[-1]).max() < 3e-3, errs[-1]


def _total_slope_limit(q, EI, kGA, rhoA, rhoI):
    """Frequency of the continuum that imsc_opt's Timoshenko beam with rotary inertia
    converges to (see :func:`test_timoshenko_rotary_inertia_limit`)."""
    Kq = np.array([[kGA * q**2, -kGA * q], [-kGA * q, EI * q**2 + kGA]])
    Mq = np.array([[rhoA + 1.2 * rhoI * q**2, -0.2 * rhoI * q], [-0.2 * rhoI * q, 0.2 * rhoI]])
    return np.sqrt(sla.eigh(Kq, Mq, eigvals_only=True)[0])


def test_hermite_mass_with_timoshenko_stiffness_has_the_wrong_limit():
    """Why the Timoshenko element needs its own mass: with the cubic Hermite mass
    (``phi = 0``) and rotary inertia, the mesh converges (second order) to a limit that is
    *not* Timoshenko theory, and the gap is explained exactly.

    Such a mass integrates the rotary inertia as ``rho I int (w_h')^2`` with the
    Hermite field ``w_h`` whose nodal slopes are the cross-section rotations ``psi_i``.
    On an element ``w_h' = psi_lin + 6 xi (1 - xi) (Delta w/h - psi_mean)``, and the bracket
    tends to the shear strain ``gamma = w' - psi``; with ``int 6xi(1-xi) = 1`` and
    ``int (6xi(1-xi))^2 = 6/5`` the rotary kinetic energy tends to
    ``rho I (psi^2 + 2 psi gamma + 6/5 gamma^2)`` instead of Timoshenko's ``rho I psi^2``.
    The simply supported frequencies of that continuum (:func:`_total_slope_limit`) are
    what the mesh converges to: the Richardson extrapolation (order 2) of 80 and 160
    elements matches them to 1e-6 relative (measured 3e-10 to 4e-8), while it lies
    0.28 %, 2.9 %, 8.9 % and 16.7 % below Timoshenko theory for modes 1-4.  The gap is of
    order ``(q r)^2 * EI q^2/kGA`` (``r`` the radius of gyration): for the report's lattice
    members (h/t = 48) it is about 4e-7 for the first bending wave, which is why the
    OpenSees lattice cross-check agrees to 1e-5 (the named mass difference there).
    """
    w, exact, q = _stubby_errors(rotary=True, hermite_mass=True)
    A, Iy, EI, kGA = _section(STUBBY["width"], STUBBY["thickness"])
    limit = np.array([_total_slope_limit(qq, EI, kGA, RHO * A, RHO * Iy) for qq in q])
    richardson = w[-1] + (w[-1] - w[-2]) / 3
    assert np.abs(richardson / limit - 1).max() < 1e-6, richardson / limit - 1
    gap = limit / exact - 1
    np.testing.assert_allclose(gap, [-0.00278, -0.0292, -0.0888, -0.1671], rtol=0.01)


def test_timoshenko_rotary_inertia_converges_to_theory():
    """With its consistent mass (interdependent interpolation, ``bending_mass(..., phi)``)
    the Timoshenko element with rotary inertia converges to Timoshenko theory at second
    order: measured error 5.6e-6 to 5.5e-4 at 80 elements and ratios 4.00-4.03 per halving
    (asserted: 1e-3 at 160 elements, ratios 3.8-4.2).  The OpenSees cross-check agrees
    (its ElasticTimoshenkoBeam uses the same interpolation)."""
    w, exact, _ = _stubby_errors(rotary=True)
    errs = w / exact - 1
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 3.8) & (ratios < 4.2)), ratios
    assert np.abs(errs[-1]).max() < 1e-3


def test_torsion_shaft():
    """Clamped-free shaft: tip twist ``T L/(GJ)`` exact for any mesh (1e-12), frequencies
    ``(2n-1) pi/(2L) sqrt(GJ/(rho Ip))`` converge at second order from above (linear
    elements, consistent mass; measured ratio 4.00, asserted 3.9-4.1)."""
    L, GJ, J0, T = 30.0, 4.4e3, 1.3e-3 * RHO, 7.0
    exact = (2 * np.arange(1, 4) - 1) * np.pi / (2 * L) * np.sqrt(GJ / J0)
    errs = []
    for n_el in (20, 40, 80):
        h = L / n_el
        K, M = _chain(el.torsion_stiffness(GJ, h), el.torsion_mass(J0, h), n_el, 1)
        free = np.arange(1, n_el + 1)
        f = np.zeros(n_el + 1)
        f[-1] = T
        twist = sla.solve(K[np.ix_(free, free)], f[free])[-1]
        assert twist == pytest.approx(T * L / GJ, rel=1e-12)
        errs.append(_frequencies(K, M, [0], 3) / exact - 1)
    errs = np.array(errs)
    assert np.all(errs > 0)
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 3.9) & (ratios < 4.1)), ratios


def test_string_fixed_fixed():
    """Taut string, fixed ends, uniform tension: ``n pi/L sqrt(T/m)``.

    Linear elements with consistent mass have the exact discrete dispersion relation
    ``w_h^2 = 6T/(m h^2) (1 - cos t)/(2 + cos t)``, ``t = n pi/N``: matched to 1e-12 for
    every mode of a 12-element string (a test of both matrices at once), and the error
    against the continuum falls at second order (ratio 4.00, asserted 3.9-4.1).
    """
    L, T, m = 20.0, 50.0, 1.2e-4
    exact = np.arange(1, 4) * np.pi / L * np.sqrt(T / m)
    n_el = 12
    h = L / n_el
    K, M = _chain(el.string_stiffness(T, T, h), el.string_mass(m, h), n_el, 1)
    w = _frequencies(K, M, [0, n_el], n_el - 1)
    t = np.arange(1, n_el) * np.pi / n_el
    discrete = np.sqrt(6 * T / (m * h**2) * (1 - np.cos(t)) / (2 + np.cos(t)))
    np.testing.assert_allclose(w, discrete, rtol=1e-12)
    errs = []
    for n_el in (20, 40, 80):
        h = L / n_el
        K, M = _chain(el.string_stiffness(T, T, h), el.string_mass(m, h), n_el, 1)
        errs.append(_frequencies(K, M, [0, n_el], 3) / exact - 1)
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 3.9) & (ratios < 4.1)), ratios


def test_hanging_chain():
    """A uniform chain hanging from a fixed point under its own weight (tension ``m g s``,
    ``s`` measured up from the free end, varying linearly along every element): the
    frequencies are ``j_{0,n}/2 sqrt(g/l)`` with ``j_{0,n}`` the zeros of ``J_0``
    (D. Bernoulli 1732).  Second-order convergence (measured ratio 3.92-4.00, asserted
    3.8-4.2); error with 160 elements measured 1.2e-6, 4.0e-5 and 1.7e-4 for modes 1-3
    (asserted 5e-4)."""
    ell, g, m = 40.0, 386.09, 3e-5
    exact = jn_zeros(0, 3) / 2 * np.sqrt(g / ell)
    errs = []
    for n_el in (40, 80, 160):
        h = ell / n_el
        n = n_el + 1
        K, M = np.zeros((n, n)), np.zeros((n, n))
        for e in range(n_el):  # node 0 the free end, node n_el the support
            s = slice(e, e + 2)
            K[s, s] += el.string_stiffness(m * g * e * h, m * g * (e + 1) * h, h)
            M[s, s] += el.string_mass(m, h)
        errs.append(_frequencies(K, M, [n_el], 3) / exact - 1)
    errs = np.array(errs)
    ratios = errs[:-1] / errs[1:]
    assert np.all((ratios > 3.8) & (ratios < 4.2)), ratios
    assert np.abs(errs[-1]).max() < 5e-4, errs[-1]
