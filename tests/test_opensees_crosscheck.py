"""Independent FE cross-check of the free-in-space lattice against OpenSeesPy.

The same lattice (same data, geometry rebuilt independently in :mod:`fe_reference`) is
solved by both codes: static deflections of a clamped lattice, free-free frequencies and
mode shapes, and the assembled ``M`` and ``K``.  The inertia models are aligned (see
:mod:`fe_reference`): with ``elasticBeamColumn`` the two models are then the same
discretisation and must agree to rounding; with ``ElasticTimoshenkoBeam`` the stiffness is
the same but OpenSees' consistent mass uses the shear-dependent interpolation, a named
difference whose size is *measured* (``Delta M``) and whose effect on each frequency is
predicted to first order and checked.

openseespy is part of the ``test`` extra on Linux: there a missing or unloadable
openseespy (a missing ``libblas3``/``liblapack3``, a broken build) is an error of the
module, the cross-check must not vanish silently.  Skipped only on other platforms, where
the extra does not install it.
"""

from __future__ import annotations

import importlib.util
import platform
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

if importlib.util.find_spec("openseespy") is None:
    if platform.system() != "Linux":
        pytest.skip("openseespy: the test extra installs it on Linux only",
                    allow_module_level=True)
    raise ImportError("openseespy is not installed: the test extra installs it "
                      "(pip install -e '.[test]'; it needs Debian's libblas3 and liblapack3)")
try:
    import openseespy.opensees as ops
except Exception as exc:  # installed but cannot load: fail loudly, never skip
    raise ImportError(f"openseespy is installed but openseespy.opensees cannot be loaded "
                      f"({exc!r}); install Debian's libblas3 and liblapack3") from exc

from imsc_opt.modal import modal_analysis
from imsc_opt.structure import DOF_TX, DOF_TY, DOF_W, LatticeParams, RigidBlock, build_lattice
from imsc_opt.structure import elements as el

try:
    from fe_reference import build_opensees_lattice, eigen_solve, mass_stiffness, static_solve
except ImportError:  # tests/ imported as a package
    from tests.fe_reference import (
        build_opensees_lattice,
        eigen_solve,
        mass_stiffness,
        static_solve,
    )

pytestmark = pytest.mark.opensees

#: imsc_opt options matching each OpenSees element (see fe_reference's docstring)
IMSC_OPTIONS = {
    "euler": dict(shear_model="euler", rotary_inertia=False, torsional_inertia=True),
    "timoshenko": dict(shear_model="timoshenko", rotary_inertia=True, torsional_inertia=True),
}

#: the report's 45-DOF lattice, and a variant with interior member nodes, another aspect
#: ratio and a block whose two inertias differ (catches a theta_x/theta_y swap)
CASES = {
    "4x2": LatticeParams(configuration="free"),
    "3x3-m2": LatticeParams(configuration="free", n_a=3, n_b=3, elements_per_member=2,
                            block=RigidBlock(size=1.5, mass=4e-4, inertia_x=2e-4,
                                             inertia_y=6e-5)),
}

N_RIGID = 3
N_ELASTIC = 8


def _params(case: str, element: str) -> LatticeParams:
    return replace(CASES[case], **IMSC_OPTIONS[element])


def _phi(p: LatticeParams) -> float:
    """Shear parameter ``12 EI / (kGA h^2)`` of one beam element."""
    b = p.beam
    h = p.member_length / p.elements_per_member
    return 12 * b.E * b.inertia / (b.shear_factor * b.G * b.area * h**2)


def _to_vector(pairs, values_at) -> np.ndarray:
    """imsc_opt-ordered vector from OpenSees nodal values ``values_at(tag)[dof-3]``."""
    v = np.empty(len(pairs))
    for d, tag, dof in pairs:
        v[d] = values_at(tag)[dof - 3]
    return v


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    return float((a @ b) ** 2 / ((a @ a) * (b @ b)))


# --------------------------------------------------------------------------------------
# assembled matrices
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("element", ["euler", "timoshenko"])
def test_assembled_matrices(case, element):
    """OpenSees' ``K`` and ``M`` equal imsc_opt's on every DOF.

    Tolerance 1e-12 relative to the largest entry: both are sums of a few exact element
    terms (measured 1e-17 to 5e-16).  For the Timoshenko element this holds since
    imsc_opt's mass uses the interdependent interpolation (``bending_mass(..., phi)``);
    with the cubic Hermite mass it differed by 3.0e-4 (4x2) and 9.6e-4 (3x3-m2), of order
    ``phi``, which is how this test found that defect.
    """
    p = _params(case, element)
    st = build_lattice(p)
    model = build_opensees_lattice(ops, p, element=element)
    pairs = model.dof_pairs(st)
    assert len(pairs) == st.n_dof
    M_os, K_os = mass_stiffness(ops, model, pairs)
    K, M = st.K.toarray(), st.M.toarray()
    k_err = np.abs(K_os - K).max() / np.abs(K).max()
    m_err = np.abs(M_os - M).max() / np.abs(M).max()
    assert k_err < 1e-12, f"stiffness differs: {k_err:.2e}"
    assert m_err < 1e-12, f"mass differs: {m_err:.2e} (phi = {_phi(p):.2e})"


@pytest.mark.parametrize("case", sorted(CASES))
def test_rotary_inertia_assembly(case):
    """The rotary-inertia part of the mass (2.39a, ``rho I int N' N'^T``) on its own.

    The rotary mass is a few 1e-4 of ``M`` on these slender members, too little to show in
    the frequencies, so it is isolated: imsc_opt's as ``M(rotary) - M(no rotary)``,
    OpenSees' by scaling its ``rho Iy`` (``rotary_scale``, stiffness unchanged: checked to
    1e-12) and differencing.  Both use the shear-dependent rotary mass of the Timoshenko
    element (``(1+phi)^-2``, ``15 phi - 3``, ...): asserted to 1e-9 relative (the
    difference of two masses loses a few digits; a wrong factor, inertia or member
    orientation would be an O(1) difference, the Hermite rotary mass one of 1.5 phi).
    """
    p = _params(case, "timoshenko")
    st = build_lattice(p)
    R = (st.M - build_lattice(replace(p, rotary_inertia=False)).M).toarray()
    model = build_opensees_lattice(ops, p, element="timoshenko")
    pairs = model.dof_pairs(st)
    M1, K1 = mass_stiffness(ops, model, pairs)
    model = build_opensees_lattice(ops, p, element="timoshenko", rotary_scale=3.0)
    M3, K3 = mass_stiffness(ops, model, pairs)
    assert np.abs(K3 - K1).max() < 1e-12 * np.abs(K1).max()
    R_os = (M3 - M1) / 2.0
    err = np.abs(R_os - R).max() / np.abs(R).max()
    assert err < 1e-9, f"rotary mass differs by {err:.2e} (phi = {_phi(p):.2e})"


# --------------------------------------------------------------------------------------
# static deflections
# --------------------------------------------------------------------------------------

def _static_case(p: LatticeParams):
    """Clamp grid node (0, 0); forces and torques on four other grid nodes."""
    na, nb = p.n_a, p.n_b
    clamp = (0, 0)
    loads = {(na, nb): (1.0, 0.0, 0.0), (na // 2, nb): (0.0, 3.0, 0.0),
             (na, 0): (0.0, 0.0, -2.0), (1, 1): (-0.5, 1.0, 0.7)}
    return clamp, loads


def _imsc_static(st, p, clamp, loads):
    dm = st.dof_map
    node_id = {(c, r): r * (p.n_a + 1) + c + 1 for r in range(p.n_b + 1)
               for c in range(p.n_a + 1)}
    Q = np.zeros(st.n_dof)
    for g, (fz, mx, my) in loads.items():
        n = node_id[g]
        Q[dm.dof_index(n, DOF_W)] += fz
        Q[dm.dof_index(n, DOF_TX)] += mx
        Q[dm.dof_index(n, DOF_TY)] += my
    fixed = [dm.dof_index(node_id[clamp], t) for t in (DOF_W, DOF_TX, DOF_TY)]
    free = np.setdiff1d(np.arange(st.n_dof), fixed)
    q = np.zeros(st.n_dof)
    K = st.K.toarray()
    q[free] = sla.solve(K[np.ix_(free, free)], Q[free], assume_a="pos")
    return q


def _opensees_static(p, element, clamp, loads, st):
    model = build_opensees_lattice(ops, p, element=element, clamp=clamp)
    disp = static_solve(ops, model, {model.grid_tag[g]: f for g, f in loads.items()})
    return _to_vector(model.dof_pairs(st), lambda tag: disp[tag])


def _rel_errors(q_os, q, dof_type):
    """Relative error per DOF type (w in inches, rotations in radians kept apart)."""
    return {t: float(np.linalg.norm(q_os[dof_type == t] - q[dof_type == t])
                     / np.linalg.norm(q[dof_type == t])) for t in (DOF_W, DOF_TX, DOF_TY)}


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("element", ["euler", "timoshenko"])
def test_static_deflections(case, element):
    """Deflections and rotations of every node agree to 1e-8 relative (per DOF type).

    Statics involve no mass, so the two models are identical and differ by rounding only
    (measured 5e-14 to 3e-12); 1e-8 leaves room for the conditioning of a 45-120 DOF solve.
    """
    p = _params(case, element)
    st = build_lattice(p)
    clamp, loads = _static_case(p)
    q = _imsc_static(st, p, clamp, loads)
    q_os = _opensees_static(p, element, clamp, loads, st)
    errs = _rel_errors(q_os, q, st.dof_map.dof_type)
    assert max(errs.values()) < 1e-8, errs


def test_static_discriminates_shear_model():
    """Negative control: OpenSees Euler-Bernoulli vs imsc_opt Timoshenko differ by far more
    than the 1e-8 static tolerance (shear flexibility; measured 1.8e-5 on w), so that
    tolerance has teeth."""
    p = _params("4x2", "timoshenko")
    st = build_lattice(p)
    clamp, loads = _static_case(p)
    q = _imsc_static(st, p, clamp, loads)
    q_os = _opensees_static(p, "euler", clamp, loads, st)
    errs = _rel_errors(q_os, q, st.dof_map.dof_type)
    assert errs[DOF_W] > 1e-6, errs


# --------------------------------------------------------------------------------------
# free-free modes
# --------------------------------------------------------------------------------------

def _opensees_modes(p, element, st, align_torsional_mass=True):
    model = build_opensees_lattice(ops, p, element=element,
                                   align_torsional_mass=align_torsional_mass)
    lam, shapes = eigen_solve(ops, model, N_RIGID + N_ELASTIC)
    pairs = model.dof_pairs(st)
    U = np.column_stack([_to_vector(pairs, lambda tag, r=r: shapes[tag][r])
                         for r in range(lam.size)])
    return lam, U, model, pairs


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("element", ["euler", "timoshenko"])
def test_free_free_modes(case, element):
    """Rigid-body subspace, elastic frequencies and mode shapes (MAC) agree.

    * rigid-body modes: both codes find exactly three eigenvalues below 1e-8 of the first
      elastic one, and the two three-dimensional rigid subspaces coincide (largest
      principal angle below 1e-6 rad): individual rigid vectors are arbitrary within the
      subspace, so they are not compared one by one;
    * same discretisation in both codes (Euler-Bernoulli and Timoshenko), so the elastic
      frequencies agree to 1e-9 relative (the target was 1e-3) and MAC > 1 - 1e-9;
      before imsc_opt's Timoshenko mass was corrected they differed by 1e-6 to 4e-5,
      exactly the first-order effect of the mass difference.
    """
    p = _params(case, element)
    st = build_lattice(p)
    modal = modal_analysis(st, n_modes=N_RIGID + N_ELASTIC)
    lam_os, U_os, model, pairs = _opensees_modes(p, element, st)

    w2 = modal.frequencies**2
    first_elastic = w2[N_RIGID]
    assert modal.n_rigid == N_RIGID
    assert np.sum(np.abs(lam_os) < 1e-8 * first_elastic) == N_RIGID, lam_os[:5]
    angles = sla.subspace_angles(U_os[:, :N_RIGID], modal.shapes[:, :N_RIGID])
    assert angles.max() < 1e-6, angles

    w = modal.frequencies[N_RIGID:]
    w_os = np.sqrt(lam_os[N_RIGID:])
    rel = w_os / w - 1.0
    macs = np.array([_mac(U_os[:, N_RIGID + r], modal.shapes[:, N_RIGID + r])
                     for r in range(N_ELASTIC)])
    assert np.abs(rel).max() < 1e-9, rel
    assert macs.min() > 1 - 1e-9, macs


def test_modes_discriminate_torsional_mass():
    """Negative control: OpenSees' own torsional mass ``rho J`` (instead of imsc_opt's
    ``rho I_p``, 2.39b) moves some elastic frequency by more than the 1e-3 target
    (measured 1e-3 to 4e-3), so the frequency comparison would catch a wrong inertia
    term."""
    p = _params("4x2", "euler")
    st = build_lattice(p)
    modal = modal_analysis(st, n_modes=N_RIGID + N_ELASTIC)
    lam_os, _, _, _ = _opensees_modes(p, "euler", st, align_torsional_mass=False)
    rel = np.sqrt(lam_os[N_RIGID:]) / modal.frequencies[N_RIGID:] - 1.0
    assert np.abs(rel).max() > 1e-3, rel


# --------------------------------------------------------------------------------------
# a single stubby beam: the reference for the rotary-inertia finding of
# test_elements_analytic.test_timoshenko_rotary_inertia_limit
# --------------------------------------------------------------------------------------

def _timoshenko_ss(n, L, EI, kGA, rhoA, rhoI):
    """Lowest (bending) root of the simply-supported Timoshenko frequency equation."""
    q = n * np.pi / L
    a = rhoA * rhoI
    b = rhoA * (EI * q**2 + kGA) + rhoI * kGA * q**2
    c = EI * kGA * q**4
    return np.sqrt(2 * c / (b + np.sqrt(b * b - 4 * a * c)))  # stable small root


def _opensees_ss_beam(n_el, L, E, G, A, Iy, kA, rhoA, n_modes):
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
    for i in range(n_el + 1):
        ops.node(i + 1, i * L / n_el, 0.0, 0.0)
        end = 1 if i in (0, n_el) else 0
        ops.fix(i + 1, 1, 1, end, 1, 0, 1)  # keep only w (uz) and the rotation ry
    for e in range(n_el):
        ops.element("ElasticTimoshenkoBeam", e + 1, e + 1, e + 2, E, G, A, 2 * Iy, Iy, Iy,
                    kA, kA, 1, "-mass", rhoA, "-cMass")
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    return np.sqrt(np.array(ops.eigen("-fullGenLapack", n_modes)))


def test_opensees_stubby_beam_converges_to_timoshenko_theory():
    """OpenSees' Timoshenko element (shear-dependent consistent mass with rotary inertia)
    converges to the Timoshenko-theory frequencies of a stubby (L/t = 5) simply supported
    beam, second order in the element size (error ratio 4 per halving, measured
    4.01-4.04): the reference against which imsc_opt's limit is shown to be off."""
    E, nu, b, t, L, rho = 10e6, 0.3, 1.0, 1.0, 5.0, 0.1 / 386.09
    G = E / (2 * (1 + nu))
    A, Iy = b * t, b * t**3 / 12
    k = el.shear_factor_rectangle(nu)
    exact = np.array([_timoshenko_ss(n, L, E * Iy, k * G * A, rho * A, rho * Iy)
                      for n in (1, 2, 3, 4)])
    errs = [np.abs(_opensees_ss_beam(n, L, E, G, A, Iy, k * A, rho * A, 4) / exact - 1)
            for n in (10, 20, 40)]
    assert np.all(errs[2] < 3e-3), errs[2]  # measured 2.2e-5 ... 2.2e-3
    for coarse, fine in zip(errs[:-1], errs[1:], strict=True):
        assert np.all((coarse / fine > 3.8) & (coarse / fine < 4.2)), coarse / fine
