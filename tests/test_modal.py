"""Modal analysis (2.62-2.65), symmetry classes (4.3, 4.4) and initial states."""

from __future__ import annotations

import numpy as np
import pytest

from imsc_opt.cases import load_case
from imsc_opt.errors import InputError
from imsc_opt.modal import impulse_state, initial_state, modal_analysis
from imsc_opt.structure.lattice import LatticeParams, build_lattice
from imsc_opt.structure.model import Structure


@pytest.fixture(scope="module")
def ch6():
    s = load_case("ch6").structure()
    return s, modal_analysis(s, 12)


def test_mass_normalised_and_diagonalising(ch6):
    s, m = ch6
    U = m.shapes
    assert np.abs(U.T @ (s.M @ U) - np.eye(12)).max() < 1e-12
    assert np.abs(U.T @ (s.K @ U) - np.diag(m.frequencies**2)).max() < 1e-10 * m.frequencies[-1]**2
    assert m.orthonormality_error < 1e-12 and m.stiffness_error < 1e-12
    assert np.all(np.diff(m.frequencies) > 0)


def test_symmetry_classes_are_exact(ch6):
    """The class of every mode is its mirror parity (4.3, 4.4), measured on modes solved
    here (scipy's dense generalised ``eigh``, no projection): ``u^T M P u`` is +1 for
    "S" and -1 for "A" to solver precision; and the package's projected shapes are those
    modes up to sign (the projection only removes the solver's ~1e-11 of the other class;
    the ch6 frequencies are distinct, so each mode is unique up to sign)."""
    import scipy.linalg as sla

    s, m = ch6
    perm, sign = s.dof_map.mirror_permutation()
    M, K = s.M.toarray(), s.K.toarray()
    lam, V = sla.eigh(K, M, subset_by_index=[0, len(m.symmetry) - 1])
    assert np.sqrt(lam) == pytest.approx(m.frequencies, rel=1e-10)
    for r, cls in enumerate(m.symmetry):
        v = V[:, r]
        parity = v @ (M @ (sign * v[perm]))
        assert parity == pytest.approx(1.0 if cls == "S" else -1.0, abs=1e-9), (r, cls)
        assert abs(v @ (M @ m.shapes[:, r])) == pytest.approx(1.0, abs=1e-9), r
    # the default case reproduces the published order of the six controlled modes
    assert "".join(m.symmetry[:6]) == "SASSAS"


def test_symmetric_mode_definition_entries(ch6):
    """(4.3d): theta_y vanishes on the axis i = 0 in symmetric modes; (4.4d): w, theta_x
    vanish there in antisymmetric modes."""
    s, m = ch6
    dm = s.dof_map
    for j in (-1, 0, 1):
        node = dm.grid_node(0, j)
        dw, dx, dy = (dm.dof_index(node, t) for t in (1, 2, 3))
        for r, cls in enumerate(m.symmetry):
            u = m.shapes[:, r]
            scale = np.abs(u).max()
            if cls == "S":
                assert abs(u[dy]) < 1e-10 * scale
            else:
                assert abs(u[dw]) < 1e-10 * scale and abs(u[dx]) < 1e-10 * scale


def test_free_lattice_rigid_modes():
    s = load_case("free").structure()
    m = modal_analysis(s, 9)
    assert m.n_rigid == 3
    assert np.all(m.frequencies[:3] == 0.0) and m.frequencies[3] > 1.0
    U = m.shapes[:, :3]
    assert np.abs(U.T @ (s.M @ U) - np.eye(3)).max() < 1e-12
    assert np.abs(s.K @ U).max() < 1e-8 * np.abs(s.K).max()
    assert sorted(m.symmetry[:3]) == ["A", "S", "S"]  # w, theta_x rotations S; theta_y A


def test_dense_and_lanczos_agree():
    s = load_case("ch6").structure()
    d = modal_analysis(s, 10, method="dense")
    lz = modal_analysis(s, 10, method="lanczos")
    assert np.allclose(d.frequencies, lz.frequencies, rtol=1e-10)
    # same modes up to sign convention (both normalised largest entry positive)
    assert np.abs(np.abs(d.shapes.T @ (s.M @ lz.shapes)) - np.eye(10)).max() < 1e-8


def test_lanczos_with_rigid_modes_on_a_large_free_lattice():
    s = build_lattice(n_a=20, n_b=16, configuration="free")
    m = modal_analysis(s, 8, method="lanczos")
    assert m.n_rigid == 3
    assert m.orthonormality_error < 1e-10


def test_impulse_at_node_8_excites_only_symmetric_modes(ch6):
    s, m = ch6
    st = impulse_state(m, s, node=8, magnitude=2.5)
    sym = np.array(m.symmetry) == "S"
    assert np.all(st.displacement == 0)
    assert np.abs(st.velocity[~sym]).max() < 1e-12 * np.abs(st.velocity).max()
    assert np.all(np.abs(st.velocity[sym]) > 0)
    assert st.participation.sum() == pytest.approx(1.0)
    # agrees with the general initial-state route: q'(0) = M^-1 f
    f = np.zeros(s.n_dof)
    f[s.dof_map.dof_index(8, 1)] = 2.5
    v0 = np.linalg.solve(s.M.toarray(), f)
    st2 = initial_state(m, s, velocity=v0)
    assert np.allclose(st2.velocity, st.velocity, rtol=1e-10, atol=1e-14)
    w = m.frequencies
    assert np.allclose(st.amplitude, np.abs(st.velocity) / w)


def test_initial_displacement_state(ch6):
    s, m = ch6
    q0 = m.shapes[:, 2] * 0.01 + m.shapes[:, 4] * 0.02
    st = initial_state(m, s, displacement=q0)
    expected = np.zeros(12)
    expected[[2, 4]] = [0.01, 0.02]
    assert np.allclose(st.displacement, expected, atol=1e-14)


def test_bad_inputs(ch6):
    s, m = ch6
    with pytest.raises(InputError, match="node"):
        impulse_state(m, s, node=99)
    with pytest.raises(InputError, match="velocity"):
        initial_state(m, s, velocity=np.ones(3))
    with pytest.raises(InputError, match="n_modes"):
        modal_analysis(s, 0)
    bad = Structure(M=s.M, K=s.K[:10, :10])
    with pytest.raises(InputError, match="K"):
        modal_analysis(bad, 3)
    with pytest.raises(InputError, match="method"):
        modal_analysis(s, 3, method="qr")


def test_symmetry_unknown_without_mirror():
    s = build_lattice(LatticeParams(n_a=2, n_b=2))
    nomap = Structure(M=s.M, K=s.K)
    m = modal_analysis(nomap, 4)
    assert m.symmetry == ("?",) * 4
