"""Hostile inputs: every subcommand, case files, model files, API calls, solver faults.

Each bad input must end with the documented exit status (2 bad input, 3 solver or
certification failure), ONE line on stderr that names the input and says what was
expected, and never a traceback.  The CLI runs in-process through
:func:`imsc_opt.cli.main` (fast); :func:`test_real_entry_point` runs a few through the
installed entry point ``python -m imsc_opt`` in a subprocess.

Rows are ``(argv, exit status, substring of the message)``; ``{d}`` in an argument is the
folder of the bad files written by the ``bad`` fixture.  Rows for inputs handled in code
owned by another helper of issue 9 and failing on this branch are in the separate
``*_OTHERS`` tables, marked ``xfail(strict=True)`` with the owner, so that they turn into
errors (and the mark is removed) once the owner's branch is merged.
"""

from __future__ import annotations

import pickle
import subprocess
import sys
import zipfile

import numpy as np
import pytest
import scipy.io as sio

from imsc_opt.cli import main
from imsc_opt.errors import InputError, SolverError

CH6_SET = "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"
APP_A = "-2,0,2;-2,0,3;0,0,2;0,0,3;2,0,2;2,0,3"  # Appendix A example 2: singular

# --------------------------------------------------------------------------------------
# bad files
# --------------------------------------------------------------------------------------

#: case files (TOML text), each a small change to the packaged ch6 case (``base``)
CASE_FILES = {
    "syntax": "name = \n",
    "nocase_name": "description = 'no name'\n",
    "empty_name": "base = 'ch6'\nname = ''\n",
    "unknown_top": "base = 'ch6'\nname = 'x'\ncolour = 'red'\n",
    "unknown_nested": "base = 'ch6'\nname = 'x'\n[structure]\ncolour = 'red'\n",
    "type_na": "base = 'ch6'\nname = 'x'\n[structure]\nn_a = 'four'\n",
    "neg_na": "base = 'ch6'\nname = 'x'\n[structure]\nn_a = -4\n",
    "zero_nb": "base = 'ch6'\nname = 'x'\n[structure]\nn_b = 0\n",
    "float_na": "base = 'ch6'\nname = 'x'\n[structure]\nn_a = 4.5\n",
    "neg_length": "base = 'ch6'\nname = 'x'\n[structure]\nmember_length = -12.0\n",
    "nan_E": "base = 'ch6'\nname = 'x'\n[structure.beam]\nE = nan\n",
    "neg_E": "base = 'ch6'\nname = 'x'\n[structure.beam]\nE = -1.0\n",
    "zero_density": "base = 'ch6'\nname = 'x'\n[structure.beam]\ndensity = 0.0\n",
    "neg_mass": "base = 'ch6'\nname = 'x'\n[structure.block]\nmass = -0.28\n",
    "bad_config": "base = 'ch6'\nname = 'x'\n[structure]\nconfiguration = 'floating'\n",
    "bad_kind": "base = 'ch6'\nname = 'x'\n[structure]\nkind = 'blob'\n",
    "file_nopath": "name = 'x'\n[structure]\nkind = 'file'\n",
    "file_missing": "name = 'x'\n[structure]\nkind = 'file'\npath = 'nowhere.npz'\n",
    "table_as_scalar": "base = 'ch6'\nname = 'x'\nlqr = 5\n",
    "triple_short": "base = 'ch6'\nname = 'x'\n[actuators]\nset = '1,2'\n",
    "triple_text": "base = 'ch6'\nname = 'x'\n[actuators]\nset = 'a,b,c'\n",
    "triple_k4": "base = 'ch6'\nname = 'x'\n[actuators]\n"
                 "set = '-2,-1,4;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1'\n",
    "off_grid": "base = 'ch6'\nname = 'x'\n[actuators]\n"
                "set = '9,9,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1'\n",
    "duplicate": "base = 'ch6'\nname = 'x'\n[actuators]\n"
                 "set = '-2,-1,1;-2,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1'\n",
    "too_few": "base = 'ch6'\nname = 'x'\n[actuators]\nset = '-2,-1,1;0,-1,1'\n",
    "set_type": "base = 'ch6'\nname = 'x'\n[actuators]\nset = 5\n",
    "bound_neg": "base = 'ch6'\nname = 'x'\n[actuators]\nbounds = [-100.0]\n",
    "bound_zero": "base = 'ch6'\nname = 'x'\n[actuators]\nbounds = [0.0]\n",
    "bound_nan": "base = 'ch6'\nname = 'x'\n[actuators]\nbounds = [nan]\n",
    "bound_inf": "base = 'ch6'\nname = 'x'\n[actuators]\nbounds = [inf]\n",
    "bound_empty": "base = 'ch6'\nname = 'x'\n[actuators]\nbounds = []\n",
    "bound_count": "base = 'ch6'\nname = 'x'\n[actuators]\nbounds = [1.0, 2.0]\n",
    "bound_text": "base = 'ch6'\nname = 'x'\n[actuators]\nbounds = ['a']\n",
    "controlled_gt": "base = 'ch6'\nname = 'x'\n[modes]\ncomputed = 4\ncontrolled = 6\n",
    "computed_zero": "base = 'ch6'\nname = 'x'\n[modes]\ncomputed = 0\n",
    "rho_zero": "base = 'ch6'\nname = 'x'\n[lqr]\nrho = 0.0\n",
    "rho_text": "base = 'ch6'\nname = 'x'\n[lqr]\nrho = 'four'\n",
    "damping_big": "base = 'ch6'\nname = 'x'\n[lqr]\nstructural_damping = 1.5\n",
    "lqr_horizon_neg": "base = 'ch6'\nname = 'x'\n[lqr]\nhorizon = -5.0\n",
    "minfuel_horizon_neg": "base = 'ch6'\nname = 'x'\n[minfuel]\nhorizon = -1.0\n",
    "impulse_dof": "base = 'ch6'\nname = 'x'\n[initial_condition]\ndof = 4\n",
    "checks_bogus": "base = 'ch6'\nname = 'x'\n[checks]\nrun = ['bogus']\n",
    "tolerance_text": "base = 'ch6'\nname = 'x'\n[checks.tolerances]\nx = 'a'\n",
    "base_missing": "base = 'no-such-case'\nname = 'x'\n",
    "base_int": "base = 3\nname = 'x'\n",
    "circular_a": "base = 'circular_b.toml'\nname = 'a'\n",
    "circular_b": "base = 'circular_a.toml'\nname = 'b'\n",
    "singular_set": f"base = 'ch6'\nname = 'x'\n[actuators]\nset = '{APP_A}'\n",
    # inputs that exist but are out of the model
    "impulse_off": "base = 'ch6'\nname = 'x'\n[initial_condition]\nimpulse_node = 999\n",
    "impulse_magnitude": "base = 'ch6'\nname = 'x'\n[initial_condition]\nmagnitude = nan\n",
    "computed_huge": "base = 'ch6'\nname = 'x'\n[modes]\ncomputed = 100\n",
    "base_folder": "base = 'sub'\nname = 'x'\n",
    "base_model": "base = 'good.npz'\nname = 'x'\n",
}


def _npz(path, **arrays):
    np.savez(path, **arrays)


@pytest.fixture(scope="module")
def bad(tmp_path_factory):
    """Folder of bad case files and model files."""
    return write_bad_files(tmp_path_factory.mktemp("hostile"))


def write_bad_files(d):
    """Write every bad case file and model file into folder ``d``; returns ``d``."""
    for name, text in CASE_FILES.items():
        (d / f"{name}.toml").write_text(text)
    (d / "nonutf8.toml").write_bytes(b"name = '\xff\xfe'\n")
    (d / "sub").mkdir()
    (d / "folder.toml").mkdir()
    M = np.eye(3)
    K = np.array([[2.0, -1, 0], [-1, 2, -1], [0, -1, 2]])
    _npz(d / "good.npz", M=M, K=K)
    np.savez(d / "pickle.npz", M=np.array([{"a": 1}], dtype=object), K=K)
    with open(d / "pickled.npz", "wb") as f:  # a raw pickle named .npz
        pickle.dump({"M": M, "K": K}, f)
    (d / "notzip.npz").write_text("hello")
    zipfile.ZipFile(d / "emptyzip.npz", "w").close()
    np.save(d / "single.npy", M)
    (d / "single.npy").rename(d / "single.npz")
    _npz(d / "onlyM.npz", M=M)
    _npz(d / "shapes.npz", M=M, K=np.eye(4))
    _npz(d / "nonsquare.npz", M=np.ones((3, 4)), K=K)
    _npz(d / "nanK.npz", M=M, K=np.where(np.eye(3) > 0, np.nan, K))
    _npz(d / "infM.npz", M=np.diag([1.0, np.inf, 1.0]), K=K)
    _npz(d / "asymK.npz", M=M, K=K + np.triu(np.ones((3, 3)), 1))
    _npz(d / "nonpdM.npz", M=np.diag([1.0, -1.0, 1.0]), K=K)
    _npz(d / "singularM.npz", M=np.diag([1.0, 0.0, 1.0]), K=K)
    _npz(d / "indefK.npz", M=M, K=-K)
    _npz(d / "emptyM.npz", M=np.zeros((0, 0)), K=np.zeros((0, 0)))
    _npz(d / "complexM.npz", M=M * (1 + 1j), K=K)
    _npz(d / "stringM.npz", M=np.array([["a", "b"], ["c", "d"]]), K=K)
    _npz(d / "vectorM.npz", M=np.ones(3), K=K)
    _npz(d / "dofnode_only.npz", M=M, K=K, dof_node=np.array([0, 0, 0]))
    _npz(d / "doftype_bad.npz", M=M, K=K, dof_node=np.array([0, 1, 2]),
         dof_type=np.array([7, 1, 1]))
    _npz(d / "csr_broken.npz", M_data=np.ones(3), M_indices=np.array([0, 1, 9]),
         M_indptr=np.array([0, 1, 2, 3]), M_shape=np.array([3, 3]), K=K)
    (d / "corrupt.mat").write_bytes(b"MATLAB 5.0 MAT-file" + bytes(range(256)) * 3)
    (d / "text.mat").write_text("not a mat file")
    sio.savemat(d / "noK.mat", {"M": M})
    sio.savemat(d / "textK.mat", {"M": M, "K": "stiff"})
    sio.mmwrite(d / "lone_M.mtx", M)
    sio.mmwrite(d / "pairless.mtx", M)
    (d / "junk_M.mtx").write_text("%%MatrixMarket matrix coordinate real general\n1 2\n")
    sio.mmwrite(d / "junk_K.mtx", K)
    sio.mmwrite(d / "mism_M.mtx", M)
    sio.mmwrite(d / "mism_K.mtx", np.eye(4))
    (d / "dir.npz").mkdir()
    (d / "model.txt").write_text("1 2 3")
    return d


# --------------------------------------------------------------------------------------
# the CLI tables
# --------------------------------------------------------------------------------------

#: command-line inputs refused by code of this branch's own scope (or already right)
CLI = [
    # top level and argparse
    (["bogus"], 2, "invalid choice: 'bogus'"),
    (["--bogus"], 2, "unrecognized arguments: --bogus"),
    (["modes", "--bogus"], 2, "unrecognized arguments: --bogus"),
    # verify
    (["verify", "nocase"], 2, "CASE"),
    (["verify", "--quiet", "{d}/syntax.toml"], 2, "syntax.toml: expected valid TOML"),
    (["verify", "--quiet", "{d}/missing.toml"], 2, "CASE"),
    (["verify", "--quiet", "{d}/unknown_top.toml"], 2, "key 'colour'"),
    (["verify", "--quiet", "{d}/neg_na.toml"], 2, "key 'structure.n_a'"),
    (["verify", "--quiet", "ch6", "{d}/duplicate.toml"], 2, "actuators"),
    # modes
    (["modes", "--n-modes", "0"], 2, "--n-modes"),
    (["modes", "--n-modes", "-3"], 2, "--n-modes"),
    (["modes", "--n-modes", "abc"], 2, "argument --n-modes: invalid int value"),
    (["modes", "--n-modes", "1.5"], 2, "argument --n-modes: invalid int value"),
    (["modes", "--n-modes", "46"], 2, "n_modes"),
    (["modes", "nocase"], 2, "CASE"),
    (["modes", "{d}/model.txt"], 2, "CASE"),
    (["modes", "{d}/missing.npz"], 2, "missing.npz"),
    (["modes", "{d}/pickle.npz"], 2, "pickle"),
    (["modes", "{d}/pickled.npz"], 2, "pickled.npz"),
    (["modes", "{d}/notzip.npz"], 2, "notzip.npz"),
    (["modes", "{d}/emptyzip.npz"], 2, "emptyzip.npz"),
    (["modes", "{d}/single.npz"], 2, "single.npz"),
    (["modes", "{d}/onlyM.npz"], 2, "'K'"),
    (["modes", "{d}/shapes.npz"], 2, "K"),
    (["modes", "{d}/nonsquare.npz"], 2, "M"),
    (["modes", "{d}/nanK.npz"], 2, "finite"),
    (["modes", "{d}/infM.npz"], 2, "finite"),
    (["modes", "{d}/asymK.npz"], 2, "symmetric"),
    (["modes", "{d}/nonpdM.npz"], 2, "positive definite"),
    (["modes", "{d}/singularM.npz"], 2, "positive definite"),
    (["modes", "{d}/indefK.npz"], 2, "positive semi-definite"),
    (["modes", "{d}/emptyM.npz"], 2, "non-empty"),
    (["modes", "{d}/complexM.npz"], 2, "real"),
    (["modes", "{d}/stringM.npz"], 2, "numeric"),
    (["modes", "{d}/vectorM.npz"], 2, "M"),
    (["modes", "{d}/dofnode_only.npz"], 2, "dof"),
    (["modes", "{d}/doftype_bad.npz"], 2, "dof_type"),
    (["modes", "{d}/csr_broken.npz"], 2, "M"),
    (["modes", "{d}/corrupt.mat"], 2, "corrupt.mat"),
    (["modes", "{d}/text.mat"], 2, "text.mat"),
    (["modes", "{d}/noK.mat"], 2, "'K'"),
    (["modes", "{d}/textK.mat"], 2, "K"),
    (["modes", "{d}/lone_M.mtx"], 2, "lone_K.mtx"),
    (["modes", "{d}/pairless.mtx"], 2, "pairless.mtx"),
    (["modes", "{d}/junk_M.mtx"], 2, "junk_M.mtx"),
    (["modes", "{d}/mism_K.mtx"], 2, "K"),
    (["modes", "{d}/dir.npz"], 2, "dir.npz"),
    (["modes", "{d}/good.npz", "--n-modes", "4"], 2, "n_modes"),
    (["modes", "{d}/syntax.toml"], 2, "valid TOML"),
    (["modes", "{d}/nonutf8.toml"], 2, "nonutf8.toml"),
    (["modes", "{d}/nocase_name.toml"], 2, "key 'name'"),
    (["modes", "{d}/empty_name.toml"], 2, "key 'name'"),
    (["modes", "{d}/unknown_nested.toml"], 2, "key 'structure.colour'"),
    (["modes", "{d}/type_na.toml"], 2, "key 'structure.n_a'"),
    (["modes", "{d}/zero_nb.toml"], 2, "key 'structure.n_b'"),
    (["modes", "{d}/float_na.toml"], 2, "key 'structure.n_a'"),
    (["modes", "{d}/neg_length.toml"], 2, "key 'structure.member_length'"),
    (["modes", "{d}/nan_E.toml"], 2, "structure.beam.E"),
    (["modes", "{d}/neg_E.toml"], 2, "structure.beam.E"),
    (["modes", "{d}/zero_density.toml"], 2, "structure.beam.density"),
    (["modes", "{d}/neg_mass.toml"], 2, "structure.block.mass"),
    (["modes", "{d}/bad_config.toml"], 2, "key 'structure.configuration'"),
    (["modes", "{d}/bad_kind.toml"], 2, "key 'structure.kind'"),
    (["modes", "{d}/file_nopath.toml"], 2, "key 'structure.path'"),
    (["modes", "{d}/file_missing.toml"], 2, "nowhere.npz"),
    (["modes", "{d}/table_as_scalar.toml"], 2, "key 'lqr'"),
    (["modes", "{d}/set_type.toml"], 2, "key 'actuators.set'"),
    (["modes", "{d}/triple_short.toml"], 2, "key 'actuators.set'"),
    (["modes", "{d}/triple_text.toml"], 2, "key 'actuators.set'"),
    (["modes", "{d}/too_few.toml"], 2, "key 'actuators.set'"),
    (["modes", "{d}/bound_neg.toml"], 2, "key 'actuators.bounds'"),
    (["modes", "{d}/bound_zero.toml"], 2, "key 'actuators.bounds'"),
    (["modes", "{d}/bound_nan.toml"], 2, "key 'actuators.bounds'"),
    (["modes", "{d}/bound_inf.toml"], 2, "key 'actuators.bounds'"),
    (["modes", "{d}/bound_empty.toml"], 2, "key 'actuators.bounds'"),
    (["modes", "{d}/bound_count.toml"], 2, "key 'actuators.bounds'"),
    (["modes", "{d}/bound_text.toml"], 2, "key 'actuators.bounds"),
    (["modes", "{d}/controlled_gt.toml"], 2, "key 'modes.controlled'"),
    (["modes", "{d}/computed_zero.toml"], 2, "key 'modes.computed'"),
    (["modes", "{d}/rho_zero.toml"], 2, "key 'lqr.rho'"),
    (["modes", "{d}/rho_text.toml"], 2, "key 'lqr.rho'"),
    (["modes", "{d}/damping_big.toml"], 2, "key 'lqr.structural_damping'"),
    (["modes", "{d}/lqr_horizon_neg.toml"], 2, "key 'lqr.horizon'"),
    (["modes", "{d}/minfuel_horizon_neg.toml"], 2, "key 'minfuel.horizon'"),
    (["modes", "{d}/impulse_dof.toml"], 2, "key 'initial_condition.dof'"),
    (["modes", "{d}/checks_bogus.toml"], 2, "key 'checks.run"),
    (["modes", "{d}/tolerance_text.toml"], 2, "key 'checks.tolerances"),
    (["modes", "{d}/base_missing.toml"], 2, "no-such-case"),
    (["modes", "{d}/base_int.toml"], 2, "key 'base'"),
    (["modes", "{d}/circular_a.toml"], 2, "circular"),
    (["modes", "{d}/impulse_off.toml"], 2, "node"),
    (["modes", "{d}/impulse_magnitude.toml"], 2, "magnitude"),
    (["modes", "{d}/computed_huge.toml"], 2, "n_modes"),
    # lqr (given modes)
    (["lqr", "--omega", "abc", "--rho", "4"], 2, "--omega: expected comma-separated numbers"),
    (["lqr", "--omega", "", "--rho", "4"], 2, "omega: expected at least one"),
    (["lqr", "--omega", ",", "--rho", "4"], 2, "omega: expected at least one"),
    (["lqr", "--omega", "-1", "--rho", "4"], 2, "omega: expected natural frequencies >= 0"),
    (["lqr", "--omega", "nan", "--rho", "4"], 2, "omega: expected finite"),
    (["lqr", "--omega", "inf", "--rho", "4"], 2, "omega: expected finite"),
    (["lqr", "--omega", "2"], 2, "R / rho: expected exactly one"),
    (["lqr", "--omega", "2", "--rho", "4", "--R", "1"], 2, "R / rho: expected exactly one"),
    (["lqr", "--omega", "2", "--rho", "0"], 2, "rho: expected positive"),
    (["lqr", "--omega", "2", "--rho", "-4"], 2, "rho: expected positive"),
    (["lqr", "--omega", "2", "--rho", "x"], 2, "--rho: expected comma-separated numbers"),
    (["lqr", "--omega", "2", "--rho", "nan"], 2, "rho: expected finite"),
    (["lqr", "--omega", "0", "--rho", "4"], 2, "rho: expected elastic modes only"),
    (["lqr", "--omega", "2", "--R", "0"], 2, "R: expected positive control weights"),
    (["lqr", "--omega", "2", "--R", "-1"], 2, "R: expected positive control weights"),
    (["lqr", "--omega", "2", "--R", "inf"], 2, "R: expected finite"),
    (["lqr", "--omega", "2,3", "--R", "1,2,3"], 2, "R: expected one value or 2 values"),
    (["lqr", "--omega", "2", "--R", "1", "--Q11", "-1"], 2, "Q11: expected a non-negative"),
    (["lqr", "--omega", "2", "--R", "1", "--Q22", "-1"], 2, "Q22: expected a non-negative"),
    (["lqr", "--omega", "2", "--R", "1", "--Q22", "nan"], 2, "Q22: expected finite"),
    (["lqr", "--omega", "2", "--R", "1", "--Q11", "0", "--Q22", "0"], 2, "Q11 / Q22"),
    (["lqr", "--omega", "0", "--R", "1"], 2, "Q11: expected Q11 > 0 for a rigid-body mode"),
    (["lqr", "--omega", "0", "--R", "1", "--Q11", "0", "--Q22", "1"], 2, "Q11: expected"),
    (["lqr", "--omega", "2", "--rho", "4", "--structural-damping", "1.5"], 2,
     "structural_damping: expected damping ratios in [0, 1)"),
    (["lqr", "--omega", "2", "--rho", "4", "--structural-damping", "-0.1"], 2,
     "structural_damping"),
    (["lqr", "--omega", "2", "--rho", "4", "--structural-damping", "nan"], 2,
     "structural_damping: expected finite"),
    (["lqr", "--omega", "2", "--rho", "4", "--structural-damping", "abc"], 2,
     "argument --structural-damping: invalid float value"),
    (["lqr", "--omega", "1e200", "--rho", "4"], 2, "rho: expected rho / omega^2"),
    (["lqr", "--omega", "1e-200", "--R", "1", "--Q11", "0", "--Q22", "1"], 2,
     "omega / R / Q11 / Q22: expected a mode whose"),
    (["lqr", "--omega", "2", "--R", "1e-300", "--Q22", "1e300"], 2, "omega / R / Q11 / Q22"),
    (["lqr", "ch6", "--omega", "2", "--rho", "4"], 2, "CASE: expected no case"),
    (["lqr", "--rho", "4"], 2, "--rho: expected to be used with --omega"),
    (["lqr", "--Q11", "4"], 2, "--Q11: expected to be used with --omega"),
    (["lqr", "nocase"], 2, "CASE"),
    (["lqr", "{d}/off_grid.toml"], 2, "actuators"),
    (["lqr", "{d}/triple_k4.toml"], 2, "actuators"),
    (["lqr", "{d}/singular_set.toml"], 2, "singular"),
    (["lqr", "{d}/good.npz"], 2, "actuator"),
    # calibrate
    (["calibrate", "--fit", "bogus"], 2, "fit"),
    (["calibrate", "--fit", ","], 2, "fit"),
    (["calibrate", "--starts", "0"], 2, "starts"),
    (["calibrate", "--starts", "-2"], 2, "starts"),
    (["calibrate", "--starts", "abc"], 2, "argument --starts: invalid int value"),
    (["calibrate", "--seed", "abc"], 2, "argument --seed: invalid int value"),
    (["calibrate", "--seed", "-1"], 2, "seed"),
    (["calibrate", "--configuration", "bogus"], 2, "argument --configuration: invalid choice"),
    # actuators
    (["actuators", "--actuators", "1,2"], 2, "--actuators"),
    (["actuators", "--actuators", "a,b,c"], 2, "--actuators"),
    (["actuators", "--actuators", ""], 2, "--actuators"),
    (["actuators", "--actuators", ";;"], 2, "--actuators"),
    (["actuators", "--actuators", "1.5,0,1"], 2, "--actuators"),
    (["actuators", "--actuators", "9,9,1"], 2, "--actuators"),
    (["actuators", "--actuators", "0,0,4"], 2, "--actuators"),
    (["actuators", "--actuators", "0,0,0"], 2, "--actuators"),
    (["actuators", "--actuators", "0,0,1;0,0,1"], 2, "--actuators"),
    (["actuators", "--actuators=-2,-1,1;-2,-1,1"], 2, "--actuators"),
    (["actuators", "--actuators", "1e9,0,1"], 2, "--actuators"),
    (["actuators", "--actuators", "0,0,1", "--modes", "0"], 2, "--modes"),
    (["actuators", "--actuators", "0,0,1", "--modes", "-1"], 2, "--modes"),
    (["actuators", "--actuators", "0,0,1", "--modes", "2"], 2, "--modes"),
    (["actuators", "--actuators", "0,0,1", "--modes", "abc"], 2,
     "argument --modes: invalid int value"),
    (["actuators", "nocase"], 2, "CASE"),
    (["actuators", "{d}/good.npz"], 2, "--actuators"),
    (["actuators", "{d}/good.npz", "--actuators", "0,0,1"], 2, "actuators"),
    (["actuators", "{d}/off_grid.toml"], 2, "actuators"),
    (["actuators", "{d}/nanK.npz", "--actuators", "0,0,1"], 2, "finite"),
    # sweep
    (["sweep", "nope"], 2, "TASK"),
    (["sweep", "lqr_fuel", "--param", "rho=abc"], 2, "--param rho"),
    (["sweep", "lqr_fuel", "--param", "=1"], 2, "--param"),
    (["sweep", "lqr_fuel", "--points", "{d}/missing.json"], 2, "--points"),
    (["sweep", "lqr_fuel", "--points", "{d}/syntax.toml"], 2, "--points"),
    (["sweep", "lqr_fuel", "--workers", "-1"], 2, "--workers"),
    (["sweep", "lqr_fuel", "{d}/syntax.toml"], 2, "syntax.toml"),
    (["sweep", "lqr_fuel", "--connect-timeout", "abc"], 2,
     "argument --connect-timeout: invalid float value"),
    # minfuel (one mode)
    (["minfuel", "--omega", "abc", "--x0", "1", "0", "--bound", "1"], 2,
     "argument --omega: invalid float value"),
    (["minfuel", "--omega", "-1", "--x0", "1", "0", "--bound", "1"], 2, "omega"),
    (["minfuel", "--omega", "nan", "--x0", "1", "0", "--bound", "1"], 2, "omega"),
    (["minfuel", "--omega", "inf", "--x0", "1", "0", "--bound", "1"], 2, "omega"),
    (["minfuel", "--omega", "2", "--x0", "1", "--bound", "1"], 2,
     "argument --x0: expected 2 arguments"),
    (["minfuel", "--omega", "2", "--x0", "nan", "0", "--bound", "1"], 2, "x0"),
    (["minfuel", "--omega", "2", "--x0", "1", "inf", "--bound", "1"], 2, "x0"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "0"], 2, "bound"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "-1"], 2, "bound"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "abc"], 2, "bound"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "nan"], 2, "bound"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--horizon", "-1"], 2,
     "horizon"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--horizon", "abc"], 2,
     "horizon"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--horizon", "nan"], 2,
     "horizon"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--horizon", "0.01"], 2,
     "horizon"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--strokes", "0"], 2,
     "strokes"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--strokes", "-2"], 2,
     "strokes"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--strokes", "x"], 2,
     "argument --strokes: invalid int value"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "1", "--fuel-margin", "-1"],
     2, "fuel-margin"),
    (["minfuel", "--omega", "0", "--x0", "1", "0", "--bound", "1", "--horizon", "0.5"], 2,
     "horizon"),
    # minfuel (case)
    (["minfuel", "nocase"], 2, "CASE"),
    (["minfuel", "--bound", "0"], 2, "bound"),
    (["minfuel", "--bound", "-100"], 2, "bound"),
    (["minfuel", "--bound", "abc"], 2, "bound"),
    (["minfuel", "--bound", "1,2"], 2, "bound"),
    (["minfuel", "--horizon", "sometime"], 2, "horizon"),
    (["minfuel", "--horizon", "-5"], 2, "horizon"),
    (["minfuel", "{d}/syntax.toml"], 2, "syntax.toml"),
    (["minfuel", "{d}/singular_set.toml"], 2, "singular"),
    (["minfuel", "{d}/good.npz"], 2, "actuator"),
    # report
    (["report"], 2, "the following arguments are required: --out"),
    (["report", "nocase", "--out", "{d}/rep"], 2, "CASE"),
    (["report", "{d}/syntax.toml", "--out", "{d}/rep"], 2, "syntax.toml"),
    # gap
    (["gap", "nocase"], 2, "CASE"),
    (["gap", "--bound", "0"], 2, "bound"),
    (["gap", "--bound", "-1"], 2, "bound"),
    (["gap", "--bound", "abc"], 2, "bound"),
    (["gap", "--bound", "1,2"], 2, "bound"),
    (["gap", "--horizon", "-1"], 2, "horizon"),
    (["gap", "--horizon", "abc"], 2, "horizon"),
    (["gap", "--steps", "0"], 2, "steps"),
    (["gap", "--steps", "-5"], 2, "steps"),
    (["gap", "--steps", "abc"], 2, "argument --steps: invalid int value"),
    (["gap", "--curve", "-1"], 2, "curve"),
    (["gap", "--curve", "abc"], 2, "argument --curve: invalid int value"),
    (["gap", "{d}/singular_set.toml"], 2, "singular"),
    (["gap", "{d}/good.npz"], 2, "actuator"),
    # compare-solvers
    (["compare-solvers", "nocase"], 2, "CASE"),
    (["compare-solvers", "--steps", "abc"], 2, "--steps"),
    (["compare-solvers", "--steps", "0"], 2, "--steps"),
    (["compare-solvers", "--steps", "-10"], 2, "--steps"),
    (["compare-solvers", "--steps", ""], 2, "--steps"),
    (["compare-solvers", "--solvers", "bogus"], 2, "--solvers"),
    (["compare-solvers", "--solvers", ""], 2, "--solvers"),
    (["compare-solvers", "--repeats", "0"], 2, "--repeats"),
    (["compare-solvers", "--repeats", "-1"], 2, "--repeats"),
    (["compare-solvers", "--json", "--csv"], 2, "not allowed with argument"),
    (["compare-solvers", "{d}/singular_set.toml"], 2, "singular"),
]

#: inputs handled in other helpers' files that fail on this branch; each names its owner
CLI_OTHERS: list = [
]


def _format(argv, d):
    return [a.replace("{d}", str(d)) for a in argv]


def run_cli(argv, capsys):
    """Run ``main(argv)`` in-process; returns (exit status, stdout, stderr)."""
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def assert_refused(code, out, err, expected, fragment):
    """Exit status, one line on stderr naming the input, no traceback, nothing half-printed.
    """
    assert "Traceback" not in out + err, err
    lines = err.strip().splitlines()
    assert code == expected, (code, err)
    assert len(lines) == 1, err
    assert fragment in lines[0], lines[0]
    if expected == 2:
        assert " error: " in lines[0], lines[0]
        # says what was expected (InputError) or what was wrong (argparse's own wording)
        assert any(w in lines[0] for w in ("expected", "invalid", "required", "unrecognized",
                                           "not allowed")), lines[0]
    else:
        assert " failure: " in lines[0], lines[0]


def _ids(rows):
    return [" ".join(r[0])[:70] for r in rows]


@pytest.mark.parametrize("argv, expected, fragment", CLI, ids=_ids(CLI))
def test_cli_refuses(argv, expected, fragment, bad, capsys):
    code, out, err = run_cli(_format(argv, bad), capsys)
    assert_refused(code, out, err, expected, fragment)


def _xfail(rows):
    return [pytest.param(argv, exp, frag, marks=pytest.mark.xfail(strict=True, reason=why),
                         id=" ".join(argv)[:70]) for argv, exp, frag, why in rows]


@pytest.mark.parametrize("argv, expected, fragment", _xfail(CLI_OTHERS))
def test_cli_refuses_owned_elsewhere(argv, expected, fragment, bad, capsys):
    code, out, err = run_cli(_format(argv, bad), capsys)
    assert_refused(code, out, err, expected, fragment)
