"""Nastran import (imsc_opt.nastran) against the printed .f06 of the same model.

The reference is the Simcenter Nastran ``.f06`` of the cantilever (tests/data/nastran,
SOURCE.md), parsed independently by tests/f06_reference.py.  Tolerances:

* the ``.f06`` prints seven significant digits: half a unit in the last digit,
  :func:`printed_tolerance`; the ``.op2`` stores single precision, whose rounding adds at
  most ``2**-24`` relative (half an ulp of float32);
* mode shapes at unit modal mass combine the printed vector (5e-7 relative), the printed
  generalised mass (5e-7 relative, halved by the square root) and float32 (6e-8): below
  8.1e-7 of the largest entry, so 1e-6 of it is asserted.

The ``.op2`` run and the ``.f06`` run chose different bases within the four repeated pairs
(the rod's two bending planes have equal frequencies): there the ``.f06``'s unit-mass
vectors must be the ``.op2``'s times an orthogonal 2x2 matrix (which also checks the
generalised masses of the pair, since a wrong scale breaks orthogonality); simple modes
(5 and 6) must agree entry by entry, and so must their generalised masses.
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from f06_reference import F06, OP2, eigenvalue_table, eigenvectors, printed_tolerance

from imsc_opt.errors import InputError
from imsc_opt.nastran import read_op2_modes, read_op4

F32 = 2.0**-24  # float32 rounding, relative
SHAPE_TOL = 1e-6  # of the largest entry, see the module docstring
#: mode groups of equal frequency in the .f06 (1-based modes 1-2, 3-4, 5, 6, 7-8, 9-10)
GROUPS = [slice(0, 2), slice(2, 4), slice(4, 5), slice(5, 6), slice(6, 8), slice(8, 10)]


@pytest.fixture(scope="module")
def modes():
    return read_op2_modes(OP2)


@pytest.fixture(scope="module")
def table():
    return eigenvalue_table(F06)


def test_frequencies_match_the_f06_table(modes, table):
    assert modes.n_modes == 10
    np.testing.assert_array_equal(modes.mode_ids, table["mode"])
    for col, got in (("cycles", modes.frequencies_hz), ("radians", modes.omega),
                     ("eigenvalue", modes.eigenvalues)):
        ref = table[col]
        tol = printed_tolerance(ref) + F32 * np.abs(ref)
        assert np.all(np.abs(got - ref) <= tol), col
    # the numbers: 456.6603 Hz twice, 2674.588 Hz twice
    assert table["text"]["cycles"][:4] == ["4.566603E+02"] * 2 + ["2.674588E+03"] * 2
    assert np.allclose(modes.frequencies_hz[:4], [456.6603] * 2 + [2674.588] * 2,
                       rtol=0, atol=1e-3)


def test_generalised_masses_of_simple_modes_match_the_f06(modes, table):
    for r in (4, 5):  # modes 5 and 6: the only modes of multiplicity one
        ref = table["genmass"][r]
        assert abs(modes.generalized_mass[r] - ref) <= printed_tolerance(ref) + F32 * ref
        ref = table["genstiff"][r]
        assert abs(modes.generalized_stiffness[r] - ref) <= (printed_tolerance(ref)
                                                             + F32 * ref)


def test_unit_mass_shapes_match_the_f06_eigenvectors(modes, table):
    index, V = eigenvectors(F06)
    np.testing.assert_array_equal(np.c_[modes.grid_ids, modes.components], index)
    Uf = V / np.sqrt(table["genmass"])  # the .f06's vectors at unit modal mass
    U = modes.shapes
    for sl in GROUPS:
        R, *_ = np.linalg.lstsq(U[:, sl], Uf[:, sl], rcond=None)
        scale = np.abs(Uf[:, sl]).max()
        assert np.abs(U[:, sl] @ R - Uf[:, sl]).max() <= SHAPE_TOL * scale, sl
        # orthogonal: both are unit-mass bases of the same eigenspace
        assert np.abs(R.T @ R - np.eye(R.shape[0])).max() <= 2 * SHAPE_TOL, sl
        if R.shape == (1, 1):
            assert abs(abs(R[0, 0]) - 1) <= 2 * SHAPE_TOL


def test_shapes_are_vectors_over_root_generalised_mass(modes):
    # EIGRL MAX: the largest component of every written vector is 1
    assert np.allclose(np.abs(modes.vectors).max(axis=0), 1.0, rtol=0, atol=F32)
    u = modes.shapes
    assert np.allclose(u * np.sqrt(modes.generalized_mass), modes.vectors, rtol=1e-15)


def test_dof_lookup_and_unknown_grid(modes):
    r = modes.dof_index(11, 3)
    assert (modes.grid_ids[r], modes.components[r]) == (11, 3)
    with pytest.raises(InputError, match="grid ID of .*beam_modes_m1.op2 \\(1-12\\)"):
        modes.dof_index(99, 3)
    with pytest.raises(InputError, match="a component of grid 11"):
        modes.dof_index(11, 7)


def _one_line(exc) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_wrong_file_type(tmp_path):
    with pytest.raises(InputError) as exc:
        read_op2_modes(F06)
    assert "beam_modes.f06: expected a Nastran .op2 binary" in _one_line(exc)
    with pytest.raises(InputError, match="no such file"):
        read_op2_modes(tmp_path / "missing.op2")
    with pytest.raises(InputError, match="a directory"):
        read_op2_modes(tmp_path)


@pytest.mark.parametrize("n_bytes", [100, 5000, 11000, 15000, 30000])
def test_truncated_file(tmp_path, n_bytes):
    path = tmp_path / "cut.op2"
    path.write_bytes(OP2.read_bytes()[:n_bytes])
    with pytest.raises(InputError) as exc:
        read_op2_modes(path)
    msg = _one_line(exc)
    assert msg.startswith(f"{path}: expected ")
    assert "LAMA" in msg or "OUGV1" in msg or "complete" in msg


def test_missing_eigenvector_table(tmp_path):
    # the first 11376 bytes hold every table before OUGV1 (a run without DISP = ALL ends
    # after LAMA); an OP2 closes with an end-of-file marker, which the cut file lacks, so
    # either message is a correct account of the file
    path = tmp_path / "no_oug.op2"
    path.write_bytes(OP2.read_bytes()[:11376])
    with pytest.raises(InputError, match="OUGV1|complete"):
        read_op2_modes(path)


def test_generalised_mass_that_cannot_normalise(tmp_path, monkeypatch):
    """A LAMA whose generalised mass is not positive: the vectors cannot be brought to
    unit modal mass."""
    from pyyeti.nastran import op2

    real = op2.OP2._rdop2lama

    def zero_mass(self):
        lama = real(self).copy()
        lama[2, 5] = 0.0
        return lama

    monkeypatch.setattr(op2.OP2, "_rdop2lama", zero_mass)
    with pytest.raises(InputError, match="positive finite generalised masses.*mode 3"):
        read_op2_modes(OP2)


def test_op4_round_trip_and_errors(tmp_path):
    from pyyeti.nastran import op4

    rng = np.random.default_rng(0)
    A = rng.standard_normal((6, 6))
    K = A @ A.T + 6 * np.eye(6)
    M = np.diag(np.arange(1.0, 7.0))
    path = tmp_path / "kaa.op4"
    op4.write(str(path), {"KAA": K, "MAA": M})
    mats = read_op4(path, ("kaa", "MAA"))
    np.testing.assert_array_equal(mats["MAA"], M)
    assert np.allclose(mats["KAA"], K, rtol=1e-15, atol=0)  # pyyeti writes doubles
    with pytest.raises(InputError, match="matrix KGG"):
        read_op4(path, ("KGG",))
    with pytest.raises(InputError, match="no such file"):
        read_op4(tmp_path / "none.op4")
    bad = tmp_path / "bad.op4"
    shutil.copy(F06, bad)
    with pytest.raises(InputError, match="bad.op4: expected a Nastran OUTPUT4"):
        read_op4(bad)


def _case_with(tmp_path, op2_path) -> str:
    """The packaged beam case file pointing at another .op2."""
    from importlib.resources import files

    text = files("imsc_opt").joinpath("data/cases/beam.toml").read_text()
    case = tmp_path / "beam_bad.toml"
    case.write_text(text.replace('path = "beam_modes_m1.op2"', f'path = "{op2_path}"'))
    return str(case)


@pytest.mark.parametrize("what, content, needles", [
    ("text renamed", F06.read_bytes(), ("expected a Nastran .op2 binary",
                                        "a file starting b'1")),
    ("empty", b"", ("expected a Nastran .op2 binary", "an empty file")),
    ("truncated", OP2.read_bytes()[:11376], ("expected the eigenvector table OUGV1",)),
    ("cut mid-table", OP2.read_bytes()[:15000], ("expected",)),
])
def test_bad_op2_through_the_command_line(tmp_path, capsys, what, content, needles):
    """A case whose .op2 is a text file, empty, or truncated: every command that loads it
    refuses in one line naming the file and what it expected (exit 2)."""
    from refusal import one_line_error

    bad = tmp_path / "model.op2"
    bad.write_bytes(content)
    case = _case_with(tmp_path, bad)
    for cmd in ("minfuel", "gap", "modes"):
        one_line_error(capsys, [cmd, case], str(bad), *needles, seconds=5)


def test_unknown_grid_through_the_command_line(capsys):
    """A grid ID the .op2 does not have, as an actuator or an impulse DOF."""
    from refusal import one_line_error

    one_line_error(capsys, ["gap", "beam", "--actuator-dofs", "6,2;6,3;11,2;42,3"],
                   "beam_modes_m1.op2 (1-12)", "(42, 3)", seconds=5)
    one_line_error(capsys, ["lqr", "beam", "--impulse-dof", "42,3"], "grid ID of",
                   "beam_modes_m1.op2", seconds=5)


def test_empty_op4(tmp_path):
    path = tmp_path / "empty.op4"
    path.write_bytes(b"")
    with pytest.raises(InputError) as exc:
        read_op4(path)
    assert f"{path}: expected a Nastran OUTPUT4 (.op4) file" in _one_line(exc)
    assert "empty" in _one_line(exc)


# --------------------------------------------------------------------------------------
# hostile .op2 files: small modified copies of the reference file
# --------------------------------------------------------------------------------------


def _table_words(name: str) -> tuple[np.ndarray, int, int]:
    """The reference file as writable little-endian words, and the word range of table
    ``name`` (positions from pyyeti's directory, not from the code under test)."""
    from pyyeti.nastran import op2

    o = op2.OP2(str(OP2))
    start, stop = o.dbdct[name][0].start, o.dbdct[name][0].stop
    o._fileh.close()
    return np.frombuffer(bytearray(OP2.read_bytes()), "<i4"), start // 4, stop // 4


def _with_eigenvalue(tmp_path, mode: int, value: float):
    """A copy whose LAMA eigenvalue of ``mode`` (1-based) is ``value``."""
    w, a, b = _table_words("LAMA")
    f = w.view("<f4")
    lam = read_op2_modes(OP2).eigenvalues
    hits = np.flatnonzero(f[a:b] == np.float32(lam[mode - 1])) + a
    assert hits.size >= 1
    # the eigenvalue is the third of seven words in LAMA's row of mode ``mode``
    row = next(h for h in hits if w[h - 2] == mode)
    f[row] = value
    path = tmp_path / f"lama_{mode}.op2"
    path.write_bytes(w.tobytes())
    return path


def test_negative_eigenvalue_is_refused(tmp_path, capsys):
    """A negative eigenvalue far beyond round-off is not a rigid-body mode: reading it as
    ``w = 0`` would control another structure (it ran with exit 0)."""
    from refusal import one_line_error

    path = _with_eigenvalue(tmp_path, 5, -4.98907616e8)
    with pytest.raises(InputError, match=r"eigenvalues >= 0 .*mode 5: -4\.989"):
        read_op2_modes(path)
    one_line_error(capsys, ["modes", _case_with(tmp_path, path)], str(path), "mode 5",
                   "eigenvalues >= 0", seconds=5)


def test_negative_round_off_of_a_rigid_mode_is_accepted(tmp_path):
    """-1e-7 rad^2/s^2 (sqrt 3.2e-4 rad/s beside w_max = 7e4 rad/s: below RIGID_TOL
    w_max, so a positive eigenvalue of its size would be a rigid-body mode) is the
    round-off of a rigid-body mode, as a run of a free structure writes it."""
    modes = read_op2_modes(_with_eigenvalue(tmp_path, 1, -1e-7))
    assert modes.omega[0] == 0.0 and modes.eigenvalues[0] == np.float32(-1e-7)
    # just beyond the rule sqrt(-lambda) < RIGID_TOL w_max: refused
    from imsc_opt.nastran import RIGID_TOL

    lim = (RIGID_TOL * modes.omega.max()) ** 2
    with pytest.raises(InputError, match="mode 1"):
        read_op2_modes(_with_eigenvalue(tmp_path, 1, -1.01 * lim))


def test_rigid_tolerance_is_the_modal_models():
    import inspect

    from imsc_opt.modal_data import modal_model
    from imsc_opt.nastran import RIGID_TOL

    assert inspect.signature(modal_model).parameters["rigid_tol"].default == RIGID_TOL


def test_unsorted_modes_are_refused(tmp_path, capsys):
    """Mode 1 above mode 3: the lowest modes would no longer be the controlled ones."""
    from refusal import one_line_error

    path = _with_eigenvalue(tmp_path, 1, 4e8)
    with pytest.raises(InputError, match=r"ascending order.*mode 2 \(2869.* after mode 1"):
        read_op2_modes(path)
    one_line_error(capsys, ["gap", _case_with(tmp_path, path)], "ascending order",
                   seconds=5)


def _with_grid_twice(tmp_path):
    """A copy whose grid 7 is labelled grid 6 in OUGV1 (every mode's record)."""
    w, a, b = _table_words("OUGV1")
    # a grid's entry in a mode record: 10 * grid + device code, type 1, six values
    hits = [h for h in range(a + 8, b) if w[h] == 71 and w[h - 8] == 61 and w[h + 1] == 1]
    assert len(hits) == 10  # one per mode
    w[hits] = 61
    path = tmp_path / "grid_twice.op2"
    path.write_bytes(w.tobytes())
    return path


def test_grid_listed_twice_is_refused(tmp_path, capsys):
    """A DOF lookup took the first of two rows of grid 6: the fuel of the beam case was
    0.20388 instead of 0.0321318 with exit 0."""
    from refusal import one_line_error

    path = _with_grid_twice(tmp_path)
    with pytest.raises(InputError, match=r"each \(grid, component\) on one row.*grid 6 "
                                         r"component 1 on 2 rows"):
        read_op2_modes(path)
    one_line_error(capsys, ["minfuel", _case_with(tmp_path, path)], str(path),
                   "grid 6 component 1 on 2 rows", seconds=5)


def test_npz_applies_the_same_checks(tmp_path):
    """The .npz loader refuses through the same check (one rule for every source)."""
    from imsc_opt.modal_data import load_modal_data

    good = dict(frequencies=np.array([1.0, 2.0]), shapes=np.eye(3)[:, :2],
                dofs=np.array([[1, 1], [1, 2], [2, 1]]))
    np.savez(tmp_path / "ok.npz", **good)
    assert load_modal_data(tmp_path / "ok.npz").n_modes == 2
    np.savez(tmp_path / "twice.npz", **{**good, "dofs": np.array([[1, 1], [2, 1], [2, 1]])})
    with pytest.raises(InputError, match="grid 2 component 1 on 2 rows"):
        load_modal_data(tmp_path / "twice.npz")
    np.savez(tmp_path / "order.npz", **{**good, "frequencies": np.array([2.0, 1.0])})
    with pytest.raises(InputError, match="ascending order.*mode 2"):
        load_modal_data(tmp_path / "order.npz")


def test_op2_without_label_header_is_read(tmp_path):
    """An .op2 whose first table is PVT0 (no label header, as some Nastran versions and
    settings write it) is read like the file with the header (pyyeti reads both)."""
    from pyyeti.nastran import op2

    o = op2.OP2(str(OP2))
    first = o.dbdct["PVT0"][0].start  # the header ends where the first table starts
    o._fileh.close()
    path = tmp_path / "no_header.op2"
    path.write_bytes(OP2.read_bytes()[first:])
    assert path.read_bytes()[:8] != OP2.read_bytes()[:8]
    a, b = read_op2_modes(OP2), read_op2_modes(path)
    for f in ("eigenvalues", "generalized_mass", "vectors", "grid_ids", "components"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


@pytest.mark.parametrize("kind", ["fifo", "char device", "sparse 12 GiB"])
def test_special_and_huge_files_are_refused_at_once(tmp_path, capsys, kind):
    """A FIFO would block the read and /dev/zero never ends: refused from their type,
    unopened; a 12 GiB sparse file with a valid head is refused from its tables, without
    being read (it was read whole: MemoryError)."""
    import os

    from refusal import one_line_error

    path = tmp_path / "model.op2"
    if kind == "fifo":
        os.mkfifo(path)
        needles = ("a regular file", "a FIFO")
    elif kind == "char device":
        os.symlink("/dev/zero", path)
        needles = ("a regular file", "a character device")
    else:
        head = OP2.read_bytes()[:132]  # the label header, then nothing written
        with open(path, "wb") as f:
            f.write(head)
            f.truncate(12 * 2**30)
        needles = ("LAMA", "no tables")
    with pytest.raises(InputError) as exc:
        read_op2_modes(path)
    assert all(n in _one_line(exc) for n in needles)
    one_line_error(capsys, ["modes", _case_with(tmp_path, path)], str(path), *needles,
                   seconds=5)


def test_eigenvector_table_beyond_the_budget_is_refused(monkeypatch):
    """OUGV1 is read into memory: beyond the memory budget it is refused before."""
    monkeypatch.setenv("IMSC_OPT_BUDGET_MB", "0.01")
    with pytest.raises(InputError, match="OUGV1 .11,020 bytes. in memory"):
        read_op2_modes(OP2)
    monkeypatch.setenv("IMSC_OPT_BUDGET_MB", "1")
    assert read_op2_modes(OP2).n_modes == 10


@pytest.mark.parametrize("suffix", [".npz", ".csv", ".op4", ".toml"])
def test_other_inputs_refuse_a_fifo(tmp_path, suffix):
    """The same type check guards every file the toolkit reads."""
    import os

    from imsc_opt.case_file import load_case_file
    from imsc_opt.modal_data import load_modal_data

    path = tmp_path / f"pipe{suffix}"
    os.mkfifo(path)
    read = {".op4": read_op4, ".toml": load_case_file}.get(suffix, load_modal_data)
    with pytest.raises(InputError, match="a regular file.*a FIFO"):
        read(path)
