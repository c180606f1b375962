"""The canonical basis of repeated frequencies: one answer whatever the eigensolver returns.

A degenerate eigenspace (the free lattice's three rigid-body modes, the Nastran beam's two
bending planes) has no preferred basis, and IMSC's answers depend on the basis.  The rule
of :func:`imsc_opt.modal.canonical_basis` depends only on the eigenspace; these tests give
the modal analysis other bases of the same eigenspaces (a rotated eigensolver output,
another BLAS thread count, another DOF order, a modal file whose pairs are rotated) and
require the same modes and the same IMSC fuels.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import scipy.linalg as sla

import imsc_opt.modal as modal_mod
from imsc_opt.cases import load_case
from imsc_opt.control_setup import control_setup
from imsc_opt.minfuel.synthesis import design_case
from imsc_opt.modal import canonical_basis, kind_scales, modal_analysis
from imsc_opt.modal_data import load_modal_data, modal_model
from imsc_opt.structure.model import DofMap, Structure


def _rotation(k: int, seed: int) -> np.ndarray:
    """A fixed orthogonal k x k matrix with det +1 (QR of a seeded Gaussian matrix)."""
    Q, R = np.linalg.qr(np.random.default_rng(seed).standard_normal((k, k)))
    Q = Q * np.sign(np.diag(R))
    return Q if np.linalg.det(Q) > 0 else Q[:, ::-1] * np.r_[1.0, np.ones(k - 1)]


def _answers(setup) -> dict:
    d = design_case(setup=setup)
    return {"J_imsc": d.fuel, "mode_fuel": [p.fuel for p in d.plans],
            "horizon": d.horizon, "peak": float(np.max(d.synthesis.peak_ratio))}


def _assert_same(a: dict, b: dict, rtol: float) -> None:
    for key in a:
        np.testing.assert_allclose(b[key], a[key], rtol=rtol, atol=rtol * 1e-3, err_msg=key)


# ---------------------------------------------------------------------------------------
# the rule itself


@pytest.mark.parametrize("seed", range(6))
def test_canonical_basis_depends_on_the_span_only(seed):
    """Any orthonormal basis of the same span gives the same modes, with the stated
    pivot structure: V[d_i, i] > 0 and V[d_i, j] = 0 for j > i."""
    rng = np.random.default_rng(100 + seed)
    n, k = 40, 1 + seed % 3
    U, _ = np.linalg.qr(rng.standard_normal((n, k)))
    kind = (np.arange(n) % 3 != 0).astype(int)          # every third DOF a translation
    order = rng.permutation(n)
    scales = kind_scales(U, kind)
    V = canonical_basis(U, order, kind, scales)
    W = canonical_basis(U @ _rotation(k, seed), order, kind, scales)
    assert np.abs(V - W).max() < 1e-12
    np.testing.assert_allclose(V.T @ V, np.eye(k), atol=1e-13)
    # the pivots: the DOF where the remaining eigenspace moves most, translations first
    R = U.copy()
    for i in range(k):
        norm = np.linalg.norm(R, axis=1)
        d = int(np.argmax(np.where(kind == 0, norm, -1.0)))
        assert V[d, i] > 0 and np.abs(V[d, i + 1:]).max(initial=0.0) < 1e-13
        v = R[d] / norm[d]
        R -= np.outer(R @ v, v)


def test_ties_go_to_the_first_dof_in_node_order():
    """Two DOFs that move equally (a mirror pair): the pivot is the one ranked first,
    whatever their positions in the arrays."""
    u = np.array([0.0, 0.5, -0.5, 0.1])[:, None] / np.sqrt(0.51)
    kind = np.zeros(4, dtype=int)
    scales = kind_scales(u, kind)
    first = canonical_basis(u, np.array([0, 1, 2, 3]), kind, scales)
    second = canonical_basis(u, np.array([0, 2, 1, 3]), kind, scales)
    assert first[1, 0] > 0 and second[2, 0] > 0      # the sign follows the ranking


# ---------------------------------------------------------------------------------------
# the modal analysis


@pytest.fixture(scope="module")
def free():
    case = load_case("free")
    return case, case.structure()


def test_a_rotated_eigensolver_basis_changes_nothing(free, monkeypatch):
    """The eigensolver returns another basis of the rigid-body eigenspace (rotated by a
    fixed 3 x 3 rotation): the modes and IMSC's answers stay the same."""
    case, structure = free
    reference = modal_analysis(structure, case.n_modes)
    eigh = sla.eigh

    def rotated(*args, **kwargs):
        lam, U = eigh(*args, **kwargs)
        U = U.copy()
        U[:, :3] = U[:, :3] @ _rotation(3, 7)       # the three rigid-body modes
        return lam, U

    monkeypatch.setattr(modal_mod.sla, "eigh", rotated)
    raw = rotated(structure.K.toarray(), structure.M.toarray(), subset_by_index=[0, 2])[1]
    assert np.abs(raw - eigh(structure.K.toarray(), structure.M.toarray(),
                             subset_by_index=[0, 2])[1]).max() > 1e-3   # another basis
    other = modal_analysis(structure, case.n_modes)
    assert np.abs(other.shapes - reference.shapes).max() < 1e-9 * np.abs(reference.shapes).max()
    monkeypatch.undo()
    _assert_same(_answers(control_setup(case, structure, reference)),
                 _answers(control_setup(case, structure, other)), 1e-9)


def _permuted(structure: Structure, perm: np.ndarray) -> Structure:
    dm = structure.dof_map
    dof_map = DofMap(node_ids=dm.node_ids, coords=dm.coords, grid=dm.grid,
                     dof_node=dm.dof_node[perm], dof_type=dm.dof_type[perm])
    M = structure.M[perm][:, perm]
    K = structure.K[perm][:, perm]
    return dataclasses.replace(structure, M=M.tocsr(), K=K.tocsr(), dof_map=dof_map)


@pytest.mark.parametrize("name", ["free", "ch6"])
def test_permuted_dofs_give_the_same_modes_and_answers(name):
    case = load_case(name)
    structure = case.structure()
    perm = np.random.default_rng(3).permutation(structure.n_dof)
    other = _permuted(structure, perm)
    a = modal_analysis(structure, case.n_modes)
    b = modal_analysis(other, case.n_modes)
    assert a.symmetry == b.symmetry
    assert np.abs(b.shapes - a.shapes[perm]).max() < 1e-9 * np.abs(a.shapes).max()
    sa, sb = control_setup(case, structure, a), control_setup(case, other, b)
    np.testing.assert_allclose(sb.C, sa.C, atol=1e-9 * np.abs(sa.C).max())
    _assert_same(_answers(sa), _answers(sb), 1e-9)


_THREAD_SCRIPT = """
import json, sys
from imsc_opt.control_setup import control_setup
from imsc_opt.minfuel.synthesis import design_case
from threadpoolctl import threadpool_info
out = {"threads": [p["num_threads"] for p in threadpool_info()]}
for spec in sys.argv[1:]:
    d = design_case(setup=control_setup(spec))
    out[spec] = {"J_imsc": d.fuel, "mode_fuel": [p.fuel for p in d.plans],
                 "horizon": d.horizon}
print(json.dumps(out))
"""


@pytest.mark.slow
def test_one_and_two_blas_threads_agree(tmp_path):
    """The free lattice (three rigid modes) and its fine mesh, where LAPACK's basis of
    the rigid eigenspace differs between one and two threads, give the same fuels."""
    from pathlib import Path

    fine = str(Path(__file__).resolve().parents[1] / "verification" / "cases" /
               "free_fine.toml")
    results = []
    for threads in ("1", "2"):
        env = dict(os.environ, OMP_NUM_THREADS=threads, OPENBLAS_NUM_THREADS=threads,
                   MKL_NUM_THREADS=threads)
        run = subprocess.run([sys.executable, "-c", _THREAD_SCRIPT, "free", fine],
                             capture_output=True, text=True, env=env, timeout=600)
        assert run.returncode == 0, run.stderr
        results.append(json.loads(run.stdout))
    assert set(results[0]["threads"]) == {1} and 2 in results[1]["threads"]
    # the dense solver (free) agrees to the last bit here; the fine mesh's modes come from
    # shift-invert Lanczos, whose vectors differ by ~3e-9 relative between thread counts
    # (measured): 1e-7 keeps the 7 printed digits and fails on another basis (O(1))
    _assert_same(results[0]["free"], results[1]["free"], 1e-9)
    _assert_same(results[0][fine], results[1][fine], 1e-7)


# ---------------------------------------------------------------------------------------
# modal files: two runs whose repeated pairs come out in different bases


def _rotate_pairs(data, angles):
    """The same modal file with each repeated pair of modes rotated within its plane."""
    V = data.vectors.copy()
    lam = data.eigenvalues
    pairs = [k for k in range(data.n_modes - 1) if lam[k + 1] == lam[k]]
    assert len(pairs) >= 2
    for k, a in zip(pairs, angles):
        c, s = np.cos(a), np.sin(a)
        V[:, [k, k + 1]] = V[:, [k, k + 1]] @ np.array([[c, -s], [s, c]])
    return dataclasses.replace(data, vectors=V)


def test_a_modal_file_with_rotated_pairs_gives_the_same_answers():
    case = load_case("beam")
    data = load_modal_data(case.modal_file)
    other = _rotate_pairs(data, [0.7, 1.9, 2.5, 0.3])
    assert np.abs(other.vectors - data.vectors).max() > 1e-2 * np.abs(data.vectors).max()
    a, b = modal_model(data, case.n_modes), modal_model(other, case.n_modes)
    assert np.abs(b.shapes - a.shapes).max() < 1e-9 * np.abs(a.shapes).max()
    np.testing.assert_array_equal(a.frequencies, b.frequencies)
    _assert_same(_answers(control_setup(case, modal=a)),
                 _answers(control_setup(case, modal=b)), 1e-9)


def test_a_mode_excited_by_round_off_is_at_rest():
    """The free lattice's mode 6 has a nodal line through the impulse node: its
    velocity, ~1e-12 of the others from the eigenvectors' round-off, is exactly 0."""
    s = control_setup("free")
    v = s.initial.velocity
    assert v[5] == 0.0 and np.abs(v[:5]).max() > 0.1
    assert np.all((v == 0) | (np.abs(v) > modal_mod.ROUNDOFF_RTOL * np.abs(v).max()))


# ---------------------------------------------------------------------------------------
# what the basis is worth: J_imsc over the bases of a repeated frequency


def test_basis_range_values_are_designs_in_a_rotated_basis():
    """The free lattice's rigid eigenspace: the canonical value is the case design's, and
    the basis said to attain J_min gives J_min when the modes themselves are rotated and
    the whole case set up again (C = U_C^T B and the impulse's modal state recomputed
    from the rotated shapes, not by the rotation formula the search uses)."""
    from imsc_opt.anatomy.basis_range import basis_ranges

    setup = control_setup("free")
    design = design_case(setup=setup)
    M = np.asarray(setup.case.bounds(setup.c), float)
    (r,) = basis_ranges(setup, M, design.horizon)
    assert r.modes == (1, 2, 3) and r.frequency == 0.0 and not r.certified
    assert r.J_canonical == pytest.approx(design.fuel, rel=1e-12)
    assert r.J_min <= r.J_canonical <= r.J_max and r.J_max > 1.01 * r.J_min
    U = setup.modal.shapes.copy()
    U[:, :3] = U[:, :3] @ r.rotation_min
    rotated = dataclasses.replace(setup.modal, shapes=U)
    again = design_case(setup=control_setup(setup.case, setup.structure, rotated),
                        horizon=design.horizon)
    assert again.fuel == pytest.approx(r.J_min, rel=1e-9)


def test_no_basis_range_without_a_repeated_frequency():
    from imsc_opt.anatomy.basis_range import basis_ranges

    setup = control_setup("ch6")
    assert basis_ranges(setup, np.asarray(setup.case.bounds(setup.c), float), 5.0) == []


def test_an_eigenspace_shared_with_residual_modes_is_not_searched():
    from imsc_opt.anatomy.basis_range import degenerate_eigenspaces

    spaces = degenerate_eigenspaces([0.0, 0.0, 0.0, 5.0, 7.0, 7.0], 5)
    assert [(list(m), inside) for m, inside in spaces] == [([0, 1, 2], True),
                                                           ([4, 5], False)]


def test_rigid_modes_of_a_modal_file_do_not_depend_on_the_time_unit():
    """The same beam in a time unit 1e12 times longer (frequencies 1e-12 of the file's,
    its first pair ~2.9e-9 rad/s): the same modes are rigid (none), as the threshold is
    relative to the file's own highest frequency."""
    case = load_case("beam")
    data = load_modal_data(case.modal_file)
    slow = dataclasses.replace(data, eigenvalues=data.eigenvalues * 1e-24,
                               generalized_stiffness=data.generalized_stiffness * 1e-24)
    a, b = modal_model(data, case.n_modes), modal_model(slow, case.n_modes)
    assert a.n_rigid == b.n_rigid == 0 and 2e-9 < b.frequencies[0] < 4e-9
    np.testing.assert_allclose(b.frequencies, a.frequencies * 1e-12, rtol=1e-12)


def test_atlas_rows_carry_the_free_lattice_basis_range():
    """An atlas design on the free lattice gets the range of J_imsc over its rigid
    modes' bases (with J_imsc inside it); a ch6 design, which repeats no frequency, gets
    none; the summary states the range relative to the canonical value."""
    from imsc_opt.atlas.point import basis_columns
    from imsc_opt.atlas.summary import summarise

    free = control_setup("free")
    M = np.asarray(free.case.bounds(free.c), float)
    cols = basis_columns(free, M, 5.0)
    J = design_case(setup=free).fuel
    assert cols["J_imsc_basis_min"] <= J <= cols["J_imsc_basis_max"]
    assert cols["basis_note"].startswith("modes 1-2-3: ") and "sampled" in cols["basis_note"]
    ch6 = control_setup("ch6")
    assert basis_columns(ch6, M, 5.0) == dict.fromkeys(cols)
    row = {"status": "ok", "J_imsc": 2.0, "J_imsc_basis_min": 1.9, "J_imsc_basis_max": 2.1}
    s = summarise([row, {**row, "J_imsc_basis_max": 2.2}])
    assert s["basis_points"] == 2
    assert s["basis_min_relative"] == pytest.approx(0.95)
    assert s["basis_max_relative"] == pytest.approx(1.1)
    assert any("-5.00 % to +10.00 %" in line for line in s["lines"])
