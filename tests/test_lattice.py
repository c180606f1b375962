"""Structural model of Ch. II: DOF counts, matrix properties, rigid-body modes, gravity."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from imsc_opt.errors import InputError
from imsc_opt.structure.lattice import CableParams, LatticeParams, build_lattice
from imsc_opt.structure.model import DOF_TX, DOF_TY, DOF_W


def report_dof_count(n_a, n_b, m4, n_c, m2, cable=True):
    """Order of q from the report's counting rule (2.52, 2.56, 2.57)."""
    M4 = n_a * (n_b + 1) + n_b * (n_a + 1)
    M2 = 2 * n_c
    N4 = (n_a + 1) * (n_b + 1) + M4 * (m4 - 1)
    N2 = 2 * n_c - 2 + M2 * (m2 - 1) if cable else 0
    return 3 * N4 + N2


@pytest.mark.parametrize("n_a,n_b,m4,n_c,m2", [(4, 2, 1, 1, 1), (4, 2, 2, 1, 1),
                                             (3, 5, 1, 2, 1), (2, 2, 3, 2, 3), (6, 4, 1, 1, 4)])
def test_dof_count_matches_report_formula(n_a, n_b, m4, n_c, m2):
    p = LatticeParams(n_a=n_a, n_b=n_b, elements_per_member=m4,
                      cable=CableParams(members_per_branch=n_c, elements_per_member=m2))
    assert build_lattice(p).n_dof == report_dof_count(n_a, n_b, m4, n_c, m2)
    assert build_lattice(p, configuration="free").n_dof == report_dof_count(
        n_a, n_b, m4, n_c, m2, cable=False)


def test_default_is_the_45_dof_model():
    s = build_lattice()
    assert s.n_dof == 45
    assert s.dof_map.grid_node(0, 0) == 8  # the centre node of Fig. 2.1
    assert s.dof_map.grid_node(-2, -1) == 1 and s.dof_map.grid_node(2, 1) == 15
    assert s.dof_map.dof_index(8, DOF_W) == 21


@pytest.mark.parametrize("configuration", ["cable", "free"])
@pytest.mark.parametrize("shear_model", ["timoshenko", "report", "euler"])
def test_matrices_symmetric_and_definite(configuration, shear_model):
    s = build_lattice(configuration=configuration, shear_model=shear_model)
    M, K = s.M.toarray(), s.K.toarray()
    assert np.abs(M - M.T).max() == 0 and np.abs(K - K.T).max() == 0
    assert np.linalg.eigvalsh(M).min() > 0
    lam = sla.eigh(K, M, eigvals_only=True)
    n_zero = int(np.sum(np.abs(lam) < 1e-8 * lam.max()))
    assert lam.min() > -1e-8 * lam.max()
    assert n_zero == (3 if configuration == "free" else 0)


def rigid_motions(s):
    """The three analytic rigid-body motions: w = 1, w = y (theta_x = 1), w = -x (theta_y = 1)."""
    dm = s.dof_map
    x, y = dm.coords[dm.dof_node, 0], dm.coords[dm.dof_node, 1]
    t = dm.dof_type
    R = np.zeros((s.n_dof, 3))
    R[:, 0] = t == DOF_W
    R[:, 1] = np.where(t == DOF_W, y, 0.0) + (t == DOF_TX)
    R[:, 2] = np.where(t == DOF_W, -x, 0.0) + (t == DOF_TY)
    return R


@pytest.mark.parametrize("m4", [1, 3])
def test_free_lattice_rigid_motions_are_strain_free(m4):
    """K annihilates the analytic rigid motions (right-hand rotations, block offsets)."""
    s = build_lattice(configuration="free", elements_per_member=m4)
    R = rigid_motions(s)
    assert np.abs(s.K @ R).max() < 1e-9 * np.abs(s.K).max()
    # ...and the cable-supported lattice resists them (gravity and cable stiffness)
    sc = build_lattice(elements_per_member=m4)
    Rc = rigid_motions(sc)
    assert np.all(np.diag(Rc.T @ (sc.K @ Rc)) > 0)


def test_rigid_body_mass_is_the_total_mass():
    """w-translation kinetic energy: R^T M R = total mass of blocks and beams."""
    p = LatticeParams(configuration="free")
    s = build_lattice(p)
    R = rigid_motions(s)
    b = p.beam
    n_members = p.n_a * (p.n_b + 1) + p.n_b * (p.n_a + 1)
    total = (p.n_a + 1) * (p.n_b + 1) * p.block.mass \
        + n_members * b.density / p.gravity * b.area * p.member_length
    assert R[:, 0] @ (s.M @ R[:, 0]) == pytest.approx(total, rel=1e-12)


def test_gravity_stiffness_of_a_hanging_column():
    """Rigid motions strain no beam, so they see only gravity and cable stiffness.

    A uniform translation w = 1 meets the two cables' string stiffness, mean tension over
    length each (2.30, 2.36); a rigid rocking about x meets gravity stiffness that scales
    with g when the densities are mass densities.
    """
    p = LatticeParams(n_a=2, n_b=2)
    s1 = build_lattice(p)
    s2 = build_lattice(p, gravity=2 * p.gravity, density_is_weight=False)
    R = rigid_motions(s1)
    k_trans = R[:, 0] @ (s1.K @ R[:, 0])
    tension = s1.info["cable_tension"]
    expected = 2 * 0.5 * (tension["bottom"] + tension["top"]) / p.cable.length
    assert k_trans == pytest.approx(expected, rel=1e-12)
    # with mass densities, doubling g doubles every weight-induced stiffness
    s3 = build_lattice(p, density_is_weight=False)
    assert (R[:, 1] @ (s2.K @ R[:, 1])) == pytest.approx(2 * (R[:, 1] @ (s3.K @ R[:, 1])),
                                                         rel=1e-12)


def test_mirror_symmetry_of_the_matrices():
    """The lattice is symmetric about x = 0: P M P^T = M and P K P^T = K."""
    s = build_lattice()
    perm, sign = s.dof_map.mirror_permutation()
    P = np.zeros((s.n_dof, s.n_dof))
    P[np.arange(s.n_dof), perm] = sign
    for A in (s.M.toarray(), s.K.toarray()):
        assert np.abs(P @ A @ P.T - A).max() <= 1e-12 * np.abs(A).max()


@pytest.mark.parametrize("bad,name", [
    ({"n_a": 0}, "n_a"), ({"configuration": "floating"}, "configuration"),
    ({"shear_model": "bernoulli"}, "shear_model"), ({"member_length": -1.0}, "member_length"),
    ({"cable": CableParams(attach_nodes=(1, 15))}, "cable.attach_nodes"),
    ({"cable": CableParams(diameter=float("nan"))}, "cable.diameter"),
])
def test_bad_parameters_name_the_input(bad, name):
    with pytest.raises(InputError) as exc:
        build_lattice(LatticeParams(), **bad)
    assert exc.value.name == name


def test_unknown_override_is_reported():
    with pytest.raises(InputError, match="n_c"):
        build_lattice(n_c=3)


def test_large_lattice_builds_sparse():
    s = build_lattice(n_a=57, n_b=57)
    assert s.n_dof >= 10_000
    assert s.K.nnz < 40 * s.n_dof
