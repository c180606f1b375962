"""User models: validation (make_structure), file round trips (load_model/save_model), CLI."""

from __future__ import annotations

import json
import pickle
import re
import time

import numpy as np
import pytest
import scipy.io as sio
import scipy.linalg as sla
import scipy.sparse as sp

from imsc_opt.cli import main
from imsc_opt.errors import InputError
from imsc_opt.modal import modal_analysis
from imsc_opt.structure import io
from imsc_opt.structure.io import load_model, make_dof_map, make_structure, save_model
from imsc_opt.structure.lattice import build_lattice
from imsc_opt.structure.model import DofMap, Structure


@pytest.fixture(scope="module")
def lattice() -> Structure:
    return build_lattice()


@pytest.fixture(scope="module")
def lattice_modes(lattice):
    return modal_analysis(lattice, 12)


@pytest.fixture(params=["dense", "sparse"])
def check_path(request, monkeypatch):
    """Run a validation test through the dense and the sparse (LDL^T inertia) tests."""
    if request.param == "sparse":
        monkeypatch.setattr(io, "DENSE_LIMIT", 0)
    return request.param


def chain(n: int = 6, k: float = 100.0, fixed: bool = True):
    """Spring-mass chain: M = diag(1..n), K tridiagonal (fixed-free or free-free)."""
    M = np.diag(np.arange(1.0, n + 1))
    K = np.zeros((n, n))
    for e in range(n - 1):
        K[e:e + 2, e:e + 2] += k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    if fixed:
        K[0, 0] += k
    return M, K


def same_matrix(A, B) -> bool:
    return A.shape == B.shape and np.array_equal(A.toarray(), B.toarray())


def raises_input(name_part: str, match: str | None = None):
    """Context manager: an InputError whose ``name`` contains ``name_part``."""
    class _Ctx:
        def __enter__(self):
            self._cm = pytest.raises(InputError, match=match)
            self.info = self._cm.__enter__()
            return self.info

        def __exit__(self, *exc):
            out = self._cm.__exit__(*exc)
            assert name_part in self.info.value.name, self.info.value.name
            return out
    return _Ctx()


# ------------------------------------------------------------------ round trips

@pytest.mark.parametrize("filename", ["model.npz", "model.mat", "model_M.mtx", "model_K.mtx"])
def test_round_trip_lattice(tmp_path, lattice, lattice_modes, filename):
    written = save_model(tmp_path / filename, lattice)
    assert all(p.exists() for p in written)
    loaded = load_model(written[0] if filename.endswith(".mtx") else tmp_path / filename)
    assert isinstance(loaded.M, sp.csr_matrix) and isinstance(loaded.K, sp.csr_matrix)
    assert same_matrix(loaded.M, lattice.M)
    assert same_matrix(loaded.K, lattice.K)
    dm, ref = loaded.dof_map, lattice.dof_map
    for attr in ("node_ids", "dof_node", "dof_type"):
        np.testing.assert_array_equal(getattr(dm, attr), getattr(ref, attr))
    for attr in ("coords", "grid"):
        np.testing.assert_array_equal(getattr(dm, attr), getattr(ref, attr))  # NaN == NaN
    modes = modal_analysis(loaded, 12)
    np.testing.assert_array_equal(modes.frequencies, lattice_modes.frequencies)
    assert modes.symmetry == lattice_modes.symmetry
    assert "?" not in modes.symmetry  # the mirror map survived the trip
    assert loaded.info["format"] == filename.rsplit(".", 1)[1]


def test_npz_keeps_name_and_info(tmp_path, lattice):
    save_model(tmp_path / "m.npz", lattice)
    loaded = load_model(tmp_path / "m.npz")
    assert loaded.name == lattice.name
    assert loaded.info["configuration"] == lattice.info["configuration"]
    assert load_model(tmp_path / "m.npz", name="other").name == "other"


def test_mtx_bare_name_writes_pair(tmp_path, lattice):
    written = save_model(tmp_path / "plate.mtx", lattice)
    assert [p.name for p in written] == ["plate_M.mtx", "plate_K.mtx", "plate_dofs.csv"]
    assert same_matrix(load_model(tmp_path / "plate_K.mtx").K, lattice.K)


def test_free_lattice_rigid_modes_accepted(tmp_path):
    free = build_lattice(configuration="free")
    save_model(tmp_path / "free.npz", free)
    modes = modal_analysis(load_model(tmp_path / "free.npz"), 6)
    assert modes.n_rigid == 3


# ------------------------------------------------------------------ user models

def test_user_model_dense_without_dof_map(tmp_path):
    M, K = chain()
    s = make_structure(M, K)
    assert isinstance(s.M, sp.csr_matrix) and s.dof_map is None and s.name == "user model"
    w = modal_analysis(s, 3).frequencies
    ref = np.sqrt(sla.eigh(K, M, eigvals_only=True)[:3])
    np.testing.assert_allclose(w, ref, rtol=1e-12)
    np.savez(tmp_path / "chain.npz", M=M, K=K)  # the dense layout
    loaded = load_model(tmp_path / "chain.npz")
    assert loaded.dof_map is None and loaded.name == "chain"
    np.testing.assert_array_equal(loaded.M.toarray(), M)
    sio.savemat(tmp_path / "chain.mat", {"M": M, "K": sp.csc_matrix(K)})  # dense and sparse
    np.testing.assert_array_equal(load_model(tmp_path / "chain.mat").K.toarray(), K)


def test_user_model_with_partial_dof_map(tmp_path):
    M, K = chain()
    dof_node = np.arange(6) // 2
    dof_type = np.tile([1, 2], 3)
    s = make_structure(M, K, {"dof_node": dof_node, "dof_type": dof_type})
    np.testing.assert_array_equal(s.dof_map.node_ids, [1, 2, 3])
    assert np.all(np.isnan(s.dof_map.coords)) and np.all(np.isnan(s.dof_map.grid))
    assert s.dof_map.mirror_permutation() is None  # NaN coordinates: simply no mirror
    assert s.dof_map.dof_index(2, 2) == 3
    assert set(modal_analysis(s, 3).symmetry) == {"?"}
    np.savez(tmp_path / "c.npz", M=M, K=K, dof_node=dof_node, dof_type=dof_type)
    loaded = load_model(tmp_path / "c.npz")
    np.testing.assert_array_equal(loaded.dof_map.dof_node, dof_node)
    sio.savemat(tmp_path / "c.mat", {"M": M, "K": K, "dof_node": dof_node.astype(float),
                                     "dof_type": dof_type.astype(float)})
    np.testing.assert_array_equal(load_model(tmp_path / "c.mat").dof_map.dof_type, dof_type)


def test_mtx_user_files_with_csv(tmp_path):
    M, K = chain(4)
    sio.mmwrite(tmp_path / "c_M.mtx", sp.coo_matrix(M))
    sio.mmwrite(tmp_path / "c_K.mtx", K)  # array (dense) MatrixMarket format
    (tmp_path / "c_dofs.csv").write_text("node,type,x,y\n10,1,-1,0\n10,3,-1,0\n"
                                         "20,1,1,0\n20,3,1,0\n")
    s = load_model(tmp_path / "c_M.mtx")
    np.testing.assert_array_equal(s.dof_map.node_ids, [10, 20])
    np.testing.assert_array_equal(s.dof_map.coords, [[-1, 0], [1, 0]])
    perm, sign = s.dof_map.mirror_permutation()
    np.testing.assert_array_equal(perm, [2, 3, 0, 1])
    np.testing.assert_array_equal(sign, [1, -1, 1, -1])


def test_roundoff_asymmetry_is_symmetrized():
    M, K = chain()
    K[0, 1] *= 1 + 1e-14
    s = make_structure(M, K)
    assert (s.K - s.K.T).nnz == 0


# ------------------------------------------------------------------ bad matrices

def test_non_symmetric_mass(check_path):
    M, K = chain()
    M[0, 1] = 0.5
    with raises_input("M", match=r"symmetric.*max \|M - M\^T\| / max \|M\| = 8\.3"):
        make_structure(M, K)


def test_non_symmetric_stiffness_sparse_input():
    M, K = chain()
    K[2, 3] += 1.0
    with raises_input("K", match="symmetric"):
        make_structure(sp.csr_matrix(M), sp.csc_matrix(K))


def _eig_in_message(msg: str) -> float:
    return float(re.search(r"smallest eigenvalue (?:of K q = lambda M q )?([-+0-9.e]+)", msg)[1])


def test_indefinite_stiffness(check_path):
    M, K = chain()
    K[3, 3] -= 150.0
    lam = sla.eigh(K, M, eigvals_only=True)[0]
    assert lam < 0
    with raises_input("K", match="positive semi-definite stiffness") as err:
        make_structure(M, K)
    assert err.value.name == "K"
    assert _eig_in_message(str(err.value)) == pytest.approx(lam, rel=1e-3)


def test_stiffness_with_rigid_modes_accepted(check_path):
    M, K = chain(fixed=False)  # free-free chain: one rigid-body mode
    s = make_structure(M, K)
    assert modal_analysis(s, 2).n_rigid == 1


def test_slightly_negative_stiffness_beyond_roundoff(check_path):
    M, K = chain(fixed=False)
    scale = np.trace(K) / np.trace(M)
    with raises_input("K"):
        make_structure(M, K - 1e-6 * scale * M)  # eigenvalue -1e-6 scale < -1e-8 scale
    make_structure(M, K - 1e-10 * scale * M)     # round-off sized: accepted


def test_singular_mass(check_path):
    M, K = chain()
    M[5, 5] = 0.0
    with raises_input("M", match="symmetric positive definite mass matrix, got "
                                 "'smallest eigenvalue") as err:
        make_structure(M, K)
    assert abs(_eig_in_message(str(err.value))) < 1e-10


def test_nearly_singular_mass(check_path):
    M, K = chain()
    v = np.ones(6)
    Ms = np.outer(v, v) + 1e-15 * np.eye(6)  # PD in exact arithmetic, cond 6e15
    with raises_input("M", match="singular"):
        make_structure(Ms, K)
    make_structure(M + np.outer(v, v), K)  # well conditioned: accepted


def test_indefinite_mass(check_path):
    M, K = chain()
    M[2, 2] = -1.0
    with raises_input("M", match="positive definite") as err:
        make_structure(M, K)
    assert _eig_in_message(str(err.value)) == pytest.approx(-1.0)


@pytest.mark.parametrize("M, K, name, match", [
    (np.ones(3), np.eye(3), "M", "2-D"),
    (np.ones((2, 3)), np.eye(3), "M", "square"),
    (np.eye(3), np.ones((3, 2)), "K", "square"),
    (np.eye(3), np.eye(4), "K", r"the shape of M \(3, 3\)"),
    (np.zeros((0, 0)), np.zeros((0, 0)), "M", "non-empty"),
    (np.eye(2), np.array([[1.0, np.nan], [np.nan, 1.0]]), "K", "finite"),
    (np.eye(2) * (1 + 1j), np.eye(2), "M", "real"),
    (np.array([["a", "b"], ["c", "d"]]), np.eye(2), "M", "numeric"),
    (None, np.eye(2), "M", "square"),
])
def test_bad_shapes_and_entries(M, K, name, match):
    with raises_input(name, match=match) as err:
        make_structure(M, K)
    assert err.value.name == name


# ------------------------------------------------------------------ bad DOF maps

@pytest.mark.parametrize("arrays, name, match", [
    ({"dof_node": np.arange(5), "dof_type": np.ones(5)}, "dof_node", "length 6"),
    ({"dof_node": np.arange(6), "dof_type": np.ones(5)}, "dof_type", "length 6"),
    ({"dof_node": np.arange(6), "dof_type": [1, 2, 3, 4, 1, 1]}, "dof_type", "DOF types"),
    ({"dof_node": np.arange(6), "dof_type": np.ones(6), "node_ids": [1, 2, 3]},
     "dof_node", "0 to n_nodes - 1 = 2"),
    ({"dof_node": np.arange(6) - 1, "dof_type": np.ones(6)}, "dof_node", "0-based"),
    ({"dof_node": np.arange(6) / 2, "dof_type": np.ones(6)}, "dof_node", "whole numbers"),
    ({"dof_node": [0, 0, 1, 1, 2, 2], "dof_type": [1, 1, 1, 2, 1, 2]}, "dof_map", "once"),
    ({"dof_node": np.arange(6), "dof_type": np.ones(6), "coords": np.zeros((5, 2))},
     "coords", r"\(6, 2\)"),
    ({"dof_node": np.arange(6), "dof_type": np.ones(6), "node_ids": np.ones(6)},
     "node_ids", "distinct"),
    ({"dof_type": np.ones(6)}, "dof_map", "dof_node"),
])
def test_bad_dof_map(arrays, name, match):
    M, K = chain()
    with raises_input(name, match=match):
        make_structure(M, K, arrays)


def test_lattice_dof_map_on_wrong_model(lattice):
    M, K = chain()
    with raises_input("dof_map.dof_node", match="length 6"):
        make_structure(M, K, lattice.dof_map)
    with raises_input("dof_map", match="DofMap"):
        make_structure(M, K, [1, 2, 3])


def test_dof_map_instance_accepted(lattice):
    s = make_structure(lattice.M, lattice.K, lattice.dof_map, name="copy")
    assert isinstance(s.dof_map, DofMap) and s.dof_map.mirror_permutation() is not None


def test_make_dof_map_defaults():
    dm = make_dof_map([0, 0, 2], [1, 3, 1])
    np.testing.assert_array_equal(dm.node_ids, [1, 2, 3])
    assert dm.coords.shape == (3, 2) and dm.mirror_permutation() is None


# ------------------------------------------------------------------ bad files

def test_pickled_npz_refused(tmp_path):
    p = tmp_path / "evil.npz"
    p.write_bytes(pickle.dumps({"M": np.eye(2), "K": np.eye(2)}))
    with raises_input("evil.npz", match="pickled data is refused"):
        load_model(p)


def test_object_array_in_npz_refused(tmp_path):
    p = tmp_path / "obj.npz"
    np.savez(p, M=np.array([np.eye(2), None], dtype=object), K=np.eye(2))
    with raises_input("obj.npz: array 'M'", match="object arrays are refused"):
        load_model(p)


def test_npz_missing_array(tmp_path):
    np.savez(tmp_path / "m.npz", M=np.eye(2), stiffness=np.eye(2))
    with raises_input("m.npz: array 'K'", match=r"arrays \['M', 'stiffness'\]"):
        load_model(tmp_path / "m.npz")


def test_npz_incomplete_csr(tmp_path, lattice):
    A = lattice.M
    np.savez(tmp_path / "m.npz", M_data=A.data, M_indices=A.indices, M_indptr=A.indptr,
             K=lattice.K.toarray())
    with raises_input("m.npz: array 'M_shape'", match="CSR"):
        load_model(tmp_path / "m.npz")


def test_npz_save_npz_single_matrix_hint(tmp_path, lattice):
    sp.save_npz(tmp_path / "one.npz", lattice.M)
    with raises_input("one.npz: array 'M'", match="save_npz"):
        load_model(tmp_path / "one.npz")


def test_npz_half_dof_map(tmp_path):
    M, K = chain()
    np.savez(tmp_path / "m.npz", M=M, K=K, dof_node=np.arange(6))
    with raises_input("m.npz: array 'dof_type'"):
        load_model(tmp_path / "m.npz")


def test_npz_validation_error_names_file(tmp_path):
    M, K = chain()
    M[0, 1] = 1.0
    np.savez(tmp_path / "m.npz", M=M, K=K)
    with raises_input("m.npz: M", match="symmetric"):
        load_model(tmp_path / "m.npz")


def test_npz_not_an_archive(tmp_path):
    (tmp_path / "t.npz").write_text("M = eye(3)")
    with raises_input("t.npz", match="np.savez"):
        load_model(tmp_path / "t.npz")
    np.save(tmp_path / "a.npy", np.eye(2))
    (tmp_path / "a.npy").rename(tmp_path / "a.npz")
    with raises_input("a.npz", match="single .npy"):
        load_model(tmp_path / "a.npz")


def test_mat_missing_variable(tmp_path):
    sio.savemat(tmp_path / "m.mat", {"M": np.eye(3), "Kmat": np.eye(3)})
    with raises_input("m.mat: variable 'K'", match="Kmat"):
        load_model(tmp_path / "m.mat")


def test_mat_unreadable(tmp_path):
    (tmp_path / "m.mat").write_bytes(b"\x00" * 10)
    with raises_input("m.mat", match="MATLAB"):
        load_model(tmp_path / "m.mat")


def test_mtx_missing_partner_and_bad_name(tmp_path):
    M, K = chain()
    sio.mmwrite(tmp_path / "c_M.mtx", M)
    with raises_input("c_K.mtx", match="stiffness matrix file"):
        load_model(tmp_path / "c_M.mtx")
    sio.mmwrite(tmp_path / "mass.mtx", M)
    with raises_input("mass.mtx", match="_M.mtx"):
        load_model(tmp_path / "mass.mtx")


def test_mtx_bad_csv(tmp_path):
    M, K = chain(2)
    sio.mmwrite(tmp_path / "c_M.mtx", M)
    sio.mmwrite(tmp_path / "c_K.mtx", K)
    (tmp_path / "c_dofs.csv").write_text("node,kind\n1,1\n1,3\n")
    with raises_input("c_dofs.csv: column 'type'"):
        load_model(tmp_path / "c_K.mtx")
    (tmp_path / "c_dofs.csv").write_text("node,type,x,y\n1,1,0,0\n1,3,0,5\n")
    with raises_input("c_dofs.csv: line 3", match="same x, y"):
        load_model(tmp_path / "c_K.mtx")
    (tmp_path / "c_dofs.csv").write_text("node,type\n1,1\n1,7\n")
    with raises_input("c_dofs.csv: dof_map.dof_type"):
        load_model(tmp_path / "c_K.mtx")


def test_wrong_extension_and_missing_file(tmp_path, lattice):
    with raises_input("model.txt", match=r"\.npz, \.mat or \.mtx"):
        load_model(tmp_path / "model.txt")
    with raises_input("nothing.npz", match="existing"):
        load_model(tmp_path / "nothing.npz")
    with raises_input("model.h5"):
        save_model(tmp_path / "model.h5", lattice)
    with raises_input("structure"):
        save_model(tmp_path / "m.npz", {"M": 1})


# ------------------------------------------------------------------ scale

def test_10k_dof_sparse_model_validates_quickly():
    big = build_lattice(n_a=57, n_b=57)
    assert big.n_dof > 10_000
    t0 = time.perf_counter()
    s = make_structure(big.M, big.K, big.dof_map, name="big")
    elapsed = time.perf_counter() - t0
    assert s.n_dof == big.n_dof and (s.K != big.K).nnz == 0 and (s.M != big.M).nnz == 0
    assert elapsed < 2.0, f"validation took {elapsed:.2f} s"  # measured 0.12-0.2 s


def test_sparse_path_failure_reports_smallest_eigenvalue():
    mid = build_lattice(n_a=20, n_b=20)  # 1323 DOF: above DENSE_LIMIT, sparse tests
    assert mid.n_dof > io.DENSE_LIMIT
    scale = float(mid.K.diagonal().sum() / mid.M.diagonal().sum())
    lam1 = modal_analysis(mid, 1).frequencies[0] ** 2
    with raises_input("K", match="positive semi-definite") as err:
        make_structure(mid.M, mid.K - 1e-3 * scale * mid.M)
    assert _eig_in_message(str(err.value)) == pytest.approx(lam1 - 1e-3 * scale, rel=1e-3)


# ------------------------------------------------------------------ CLI

def test_cli_modes_on_saved_npz(tmp_path, capsys, lattice, lattice_modes):
    path = tmp_path / "lattice.npz"
    save_model(path, lattice)
    assert main(["modes", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["case"] == "lattice" and out["n_dof"] == 45 and out["n_modes"] == 12
    np.testing.assert_allclose(out["frequencies"], lattice_modes.frequencies, rtol=1e-15)
    assert out["symmetry"] == list(lattice_modes.symmetry)


def test_cli_bad_model_file_is_one_line_error(tmp_path, capsys):
    M, K = chain()
    K[0, 0] = -1e4
    np.savez(tmp_path / "bad.npz", M=M, K=K)
    assert main(["modes", str(tmp_path / "bad.npz"), "--json"]) == 2
    err = capsys.readouterr().err
    assert "bad.npz: K: expected a positive semi-definite" in err
    assert "Traceback" not in err
