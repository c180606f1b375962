"""Hostile inputs: every subcommand, case files, model files, API calls, solver faults.

Each bad input must end with the documented exit status (2 bad input, 3 solver or
certification failure), ONE line on stderr that names the input and says what was
expected, and never a traceback.  The CLI runs in-process through
:func:`imsc_opt.cli.main` (fast); :func:`test_real_entry_point` runs a few through the
installed entry point ``python -m imsc_opt`` in a subprocess.

Rows are ``(argv, exit status, substring of the message)``; ``{d}`` in an argument is the
folder of the bad files written by the ``bad`` fixture.  The ``*_OTHERS`` tables hold the
rows that were found failing while the suite was written (each with the reason it failed
then, kept as documentation); they must all hold now, like every other row.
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

SINGULAR = "actuators: expected a set whose mode participation matrix U_C^T B (4.9) is regular"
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
    "base_folder": "base = 'sub'\nname = 'x'\n",
    "base_model": "base = 'good.npz'\nname = 'x'\n",
    # parameters that were ignored or cut without a word
    "base_no_name": "base = 'ch6'\n[lqr]\nrho = 2.0\n",
    "modes_beyond_lattice": "base = 'ch6'\nname = 'x'\n[modes]\ncomputed = 50\n",
    "modes_beyond_model": "name = 'x'\n[structure]\nkind = 'file'\npath = 'good.npz'\n"
                          "[modes]\ncomputed = 4\ncontrolled = 1\n",
    # a step of 1 ms on the beam's kHz modes (and a packaged base with a relative .op2)
    "beam_1ms": "base = 'beam'\nname = 'x'\n[lqr]\ndt = 1e-3\n",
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
    (["verify", "--quiet", "{d}/missing.toml"], 2, "missing.toml: expected an existing"),
    (["verify", "--quiet", "{d}/unknown_top.toml"], 2, "key 'colour'"),
    (["verify", "--quiet", "{d}/neg_na.toml"], 2, "key 'structure.n_a'"),
    (["verify", "--quiet", "{d}/duplicate.toml"], 2, "key 'actuators.set'"),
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
    (["modes", "{d}/bound_neg.toml"], 2, "key 'actuators.bounds"),
    (["modes", "{d}/bound_zero.toml"], 2, "key 'actuators.bounds"),
    (["modes", "{d}/bound_nan.toml"], 2, "key 'actuators.bounds"),
    (["modes", "{d}/bound_inf.toml"], 2, "key 'actuators.bounds"),
    (["modes", "{d}/bound_empty.toml"], 2, "key 'actuators.bounds"),
    (["modes", "{d}/bound_count.toml"], 2, "key 'actuators.bounds"),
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
    (["lqr", "ch6", "--omega", "2", "--rho", "4"], 2, "CASE: expected no case"),
    (["lqr", "--rho", "1,2"], 2, "--rho: expected one positive"),
    (["lqr", "ch6", "--rho", "-1"], 2, "--rho: expected one positive"),
    (["lqr", "ch6", "--rho", "nan"], 2, "--rho: expected one positive"),
    (["lqr", "--Q11", "4"], 2, "--Q11: expected to be used with --omega"),
    (["lqr", "nocase"], 2, "CASE"),
    (["lqr", "ch6", "--structural-damping", "1.5"], 2, "--structural-damping: expected"),
    (["lqr", "ch6", "--structural-damping", "-1"], 2, "--structural-damping: expected"),
    (["lqr", "ch6", "--plot", "{d}/good.npz"], 2, "--plot: expected a folder"),
    (["lqr", "ch6", "--plot", "{d}/good.npz/sub"], 2, "--plot: expected a path in a folder"),
    (["lqr", "ch6", "--plot", ""], 2, "--plot: expected a folder"),
    (["lqr", "--omega", "2", "--rho", "4", "--plot", "{d}/figs"], 2, "--plot: expected a case"),
    (["lqr", "{d}/off_grid.toml"], 2, "actuators"),
    (["lqr", "{d}/triple_k4.toml"], 2, "actuators"),
    (["lqr", "{d}/singular_set.toml"], 2, SINGULAR),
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
    (["minfuel", "{d}/singular_set.toml"], 2, SINGULAR),
    (["minfuel", "{d}/good.npz"], 2, "actuator"),
    # report
    (["report"], 2, "the following arguments are required: --out"),
    (["report", "nocase", "--out", "{d}/rep"], 2, "CASE"),
    (["report", "{d}/syntax.toml", "--out", "{d}/rep"], 2, "syntax.toml"),
    # compare-solvers
    (["compare-solvers", "nocase"], 2, "CASE"),
    (["compare-solvers", "--steps", "abc"], 2, "--steps"),
    (["compare-solvers", "--steps", "0"], 2, "--steps"),
    (["compare-solvers", "--steps", "-10"], 2, "--steps"),
    (["compare-solvers", "--steps", ""], 2, "--steps"),
    (["compare-solvers", "--solvers", "bogus"], 2, "--solvers"),
    (["compare-solvers", "--repeats", "0"], 2, "--repeats"),
    (["compare-solvers", "--repeats", "-1"], 2, "--repeats"),
    (["compare-solvers", "--json", "--csv"], 2, "not allowed with argument"),
    (["compare-solvers", "{d}/singular_set.toml"], 2, SINGULAR),
    # parameters that were ignored: one row per class
    (["verify", ""], 2, "CASE: expected a case name or the path of a case or model file"),
    (["modes", " "], 2, "CASE: expected a case name"),
    (["lqr", "{d}/base_no_name.toml"], 2, "key 'name'"),
    (["modes", "{d}/modes_beyond_lattice.toml"], 2, "key 'modes.computed': expected at most "
                                                    "the lattice's 45 DOF"),
    (["modes", "{d}/modes_beyond_model.toml"], 2, "modes.computed: expected at most the 3 DOF"),
    (["sweep", "lqr_fuel", "beam", "--param", "impulse_node=3"], 2,
     "impulse_node: expected a parameter the case uses"),
    (["lqr", "{d}/beam_1ms.toml"], 2, "key 'lqr.dt': expected a step resolving"),
    # output folders where nothing can be created (permission bits pass /proc for root):
    # refused before the work
    (["lqr", "ch6", "--plot", "/proc/imsc-figs"], 2, "--plot: expected a path in a"),
    (["report", "ch6", "--out", "/proc/imsc-report", "--quiet"], 2,
     "--out: expected a path in a"),
    (["sweep", "lqr_fuel", "--out", "/proc/imsc.csv"], 2, "--out: expected a path in a"),
    (["atlas", "--plan", "quick", "--out", "/proc/imsc.parquet"], 2,
     "--out: expected a path in a"),
]

#: inputs handled in other helpers' files that fail on this branch; each names its owner
GAP_PROGRESS = "owned by cert: gap_cmd prints its progress line before validating its inputs"
CASE_IO = "owned by cli: case_file.py lets this file error escape as a traceback"
OUT_PATH = "owned by cli: --out is not validated before the work (section 5)"
VERIFY_INPUT = ("owned by cli (verify_cmd): verify reports a case's bad input as failed checks "
                "(exit 1) instead of refusing the case (exit 2)")
CLI_OTHERS: list = [
    (["gap", "nocase"], 2, "CASE",
     GAP_PROGRESS),
    (["gap", "--bound", "0"], 2, "bound",
     GAP_PROGRESS),
    (["gap", "--bound", "-1"], 2, "bound",
     GAP_PROGRESS),
    (["gap", "--bound", "abc"], 2, "bound",
     GAP_PROGRESS),
    (["gap", "--bound", "1,2"], 2, "bound",
     GAP_PROGRESS),
    (["gap", "--horizon", "-1"], 2, "horizon",
     GAP_PROGRESS),
    (["gap", "--horizon", "abc"], 2, "horizon",
     GAP_PROGRESS),
    (["gap", "--steps", "0"], 2, "steps",
     GAP_PROGRESS),
    (["gap", "--steps", "-5"], 2, "steps",
     GAP_PROGRESS),
    (["gap", "--curve", "-1"], 2, "curve",
     GAP_PROGRESS),
    (["gap", "{d}/good.npz"], 2, "actuator",
     GAP_PROGRESS),
    (["gap", "{d}/singular_set.toml"], 2,
     SINGULAR,
     GAP_PROGRESS),
    (["compare-solvers", "--solvers", ""], 2, "--solvers",
     "owned by cert: an empty solver list prints an empty table with exit 0"),
    (["compare-solvers", "--steps", "100", "--solvers", "highs", "--repeats", "1", "--plot",
      "{d}/sub"], 2, "--plot",
     "owned by cert: --plot DIR (an existing folder) writes DIR.png instead of refusing"),
    (["modes", "{d}/nonutf8.toml"], 2, "nonutf8.toml", CASE_IO),
    (["modes", "{d}/folder.toml"], 2, "folder.toml", CASE_IO),
    (["verify", "--quiet", "{d}/folder.toml"], 2, "folder.toml", CASE_IO),
    (["modes", "{d}/base_folder.toml"], 2, "base", CASE_IO),
    (["modes", "{d}/base_model.toml"], 2, "base", CASE_IO),
    (["verify", "--quiet", "{d}/off_grid.toml"], 2, "actuators", VERIFY_INPUT),
    (["verify", "--quiet", "{d}/singular_set.toml"], 2, SINGULAR, VERIFY_INPUT),
    (["report", "ch6", "--out", "", "--quiet"], 2, "--out", OUT_PATH),
    (["report", "ch6", "--out", "{d}/good.npz", "--quiet"], 2, "--out", OUT_PATH),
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
    assert lines, "no message"
    msg = lines[-1]
    assert fragment in msg, msg
    if expected == 2:
        # bad input is refused before any work: the message is all there is
        assert len(lines) == 1, err
        assert " error: " in msg, msg
        # says what was expected (InputError) or what was wrong (argparse's own wording)
        assert any(w in msg for w in ("expected", "invalid", "required", "unrecognized",
                                      "not allowed")), msg
    else:
        # a failure during the work may follow the command's progress lines
        assert msg.startswith("imsc-opt ") and " failure: " in msg, msg
        assert not any(ln.startswith("imsc-opt ") for ln in lines[:-1]), err


def _ids(rows):
    return [" ".join(r[0])[:70] for r in rows]


@pytest.mark.parametrize("argv, expected, fragment", CLI, ids=_ids(CLI))
def test_cli_refuses(argv, expected, fragment, bad, capsys, monkeypatch):
    monkeypatch.chdir(bad)  # whatever a command writes by mistake lands in the tmp folder
    code, out, err = run_cli(_format(argv, bad), capsys)
    assert_refused(code, out, err, expected, fragment)


def _xfail(rows):
    """Rows with a historical reason: run like the others (no mark)."""
    return [pytest.param(argv, exp, frag,
                         id=" ".join(argv)[:70]) for argv, exp, frag, why in rows]


@pytest.mark.parametrize("argv, expected, fragment", _xfail(CLI_OTHERS))
def test_cli_refuses_owned_elsewhere(argv, expected, fragment, bad, capsys, monkeypatch):
    monkeypatch.chdir(bad)  # 'report --out ""' writes into the working folder on this branch
    code, out, err = run_cli(_format(argv, bad), capsys)
    assert_refused(code, out, err, expected, fragment)


# --------------------------------------------------------------------------------------
# the Python API: InputError (the CLI's exit 2) naming the argument
# --------------------------------------------------------------------------------------


def _api_rows():
    from imsc_opt import actuators as act
    from imsc_opt import lqr, minfuel
    from imsc_opt.cases import load_case
    from imsc_opt.modal import impulse_state, initial_state, modal_analysis
    from imsc_opt.structure.io import make_structure
    from imsc_opt.structure.lattice import LatticeParams, build_lattice

    s3 = make_structure(np.eye(3), np.diag([1.0, 2.0, 3.0]))
    m3 = modal_analysis(s3, 2)
    ch6 = build_lattice()
    x0 = [0.1, 0.3]
    return [
        # modal LQR (Ch. III)
        (lambda: lqr.modal_lqr(2.0), "R / rho"),
        (lambda: lqr.modal_lqr("two", rho=4), "omega"),
        (lambda: lqr.modal_lqr([[1.0, 2.0]], rho=4), "omega"),
        (lambda: lqr.modal_lqr(None, rho=4), "omega"),
        (lambda: lqr.modal_lqr(2.0, rho=[1, 2]), "rho"),
        (lambda: lqr.modal_lqr(2.0, rho=np.inf), "rho"),
        (lambda: lqr.modal_lqr(2.0, R=1.0, Q11=[1.0, 2.0]), "Q11"),
        (lambda: lqr.modal_lqr(2.0, R=1.0, Q22="x"), "Q22"),
        (lambda: lqr.modal_lqr(2.0, R=1.0, structural_damping=1.0), "structural_damping"),
        (lambda: lqr.modal_lqr(2.0, rho=0.05, allow_overdamped=False), "R"),
        (lambda: lqr.damping_ratio(0.0), "rho"),
        (lambda: lqr.damping_ratio(np.nan), "rho"),
        (lambda: lqr.rho_for_damping(0.0), "zeta"),
        (lambda: lqr.rho_for_damping(np.nan), "zeta"),
        (lambda: lqr.rho_for_settling_time(0.0, 3.0), "omega"),
        (lambda: lqr.rho_for_settling_time(3.0, -1.0), "settling_time"),
        (lambda: lqr.rho_for_settling_time(3.0, 3.0, fraction=1.5), "fraction"),
        # minimum fuel (Ch. V)
        (lambda: minfuel.elastic_plan([1.0], 2.0, 1.0, 5.0), "x0"),
        (lambda: minfuel.elastic_plan([np.nan, 0.0], 2.0, 1.0, 5.0), "x0"),
        (lambda: minfuel.elastic_plan("ab", 2.0, 1.0, 5.0), "x0"),
        (lambda: minfuel.elastic_plan(x0, 0.0, 1.0, 5.0), "omega"),
        (lambda: minfuel.elastic_plan(x0, -2.0, 1.0, 5.0), "omega"),
        (lambda: minfuel.elastic_plan(x0, "fast", 1.0, 5.0), "omega"),
        (lambda: minfuel.elastic_plan(x0, 2.0, 0.0, 5.0), "bound"),
        (lambda: minfuel.elastic_plan(x0, 2.0, -1.0, 5.0), "bound"),
        (lambda: minfuel.elastic_plan(x0, 2.0, np.inf, 5.0), "bound"),
        (lambda: minfuel.elastic_plan(x0, 2.0, 1.0, -5.0), "horizon"),
        (lambda: minfuel.elastic_plan(x0, 2.0, 1.0, np.nan), "horizon"),
        (lambda: minfuel.elastic_plan(x0, 2.0, 1.0, 1e-3), "horizon"),
        (lambda: minfuel.elastic_plan(x0, 2.0, 1.0, 5.0, strokes=3), "strokes"),
        (lambda: minfuel.elastic_plan(x0, 2.0, 1.0, strokes=0), "strokes"),
        (lambda: minfuel.elastic_plan(x0, 2.0, 1.0, strokes="many"), "strokes"),
        (lambda: minfuel.rigid_plan([1.0, 0.0, 0.0], 1.0, 5.0), "x0"),
        (lambda: minfuel.rigid_plan([1.0, 0.0], 0.0, 5.0), "bound"),
        (lambda: minfuel.rigid_plan([1.0, 0.0], 1.0, -1.0), "horizon"),
        # actuators (Ch. IV)
        (lambda: act.parse_actuators(None), "actuators"),
        (lambda: act.parse_actuators("1,2,3,4"), "actuators"),
        (lambda: act.parse_actuators("0,0,1;0,0,1"), "actuators"),
        (lambda: act.parse_actuators("inf,0,1"), "actuators"),
        (lambda: act.validate_actuators(ch6.dof_map, [(0, 0)]), "actuators"),
        (lambda: act.validate_actuators(ch6.dof_map, [(0, 0, 1), (0.0, 0.0, 1.0)]),
         "actuators"),
        (lambda: act.validate_actuators(ch6.dof_map, [(np.nan, 0, 1)]), "actuators"),
        (lambda: act.validate_actuators(ch6.dof_map, []), "actuators"),
        (lambda: act.validate_actuators(ch6.dof_map, 5), "actuators"),
        (lambda: act.validate_actuators(s3.dof_map, "0,0,1"), "actuators"),
        (lambda: act.placement_matrix(ch6.dof_map, "7,0,1"), "actuators"),
        # modal analysis and models (Ch. II)
        (lambda: modal_analysis(s3, 0), "n_modes"),
        (lambda: modal_analysis(s3, 4), "n_modes"),
        (lambda: modal_analysis(s3, 2.5), "n_modes"),
        (lambda: modal_analysis(s3, 2, method="qr"), "method"),
        (lambda: initial_state(m3, s3, displacement=[1.0, 2.0]), "displacement"),
        (lambda: initial_state(m3, s3, velocity=[np.nan, 0.0, 0.0]), "velocity"),
        (lambda: impulse_state(m3, s3, 1), "node"),
        (lambda: impulse_state(modal_analysis(ch6, 6), ch6, 999), "node"),
        (lambda: impulse_state(modal_analysis(ch6, 6), ch6, 8, magnitude=np.inf),
         "magnitude"),
        (lambda: make_structure(np.eye(2), np.eye(3)), "K"),
        (lambda: make_structure([[1.0, 2.0], [3.0, 4.0]], np.eye(2)), "M"),
        (lambda: make_structure(np.eye(2), -np.eye(2)), "K"),
        (lambda: make_structure("M", np.eye(2)), "M"),
        (lambda: build_lattice(LatticeParams(n_a=0)), "n_a"),
        (lambda: build_lattice(LatticeParams(n_b=-1)), "n_b"),
        (lambda: build_lattice(LatticeParams(member_length=0.0)), "member_length"),
        (lambda: build_lattice(LatticeParams(elements_per_member=0)), "elements_per_member"),
        (lambda: build_lattice(LatticeParams(configuration="floating")), "configuration"),
        (lambda: build_lattice(LatticeParams(gravity=np.nan)), "gravity"),
        (lambda: build_lattice(n_a=2.5), "n_a"),
        (lambda: load_case("no-such-case"), "CASE"),
        (lambda: load_case(42), "CASE", "owned by cli: load_case(42) raises TypeError"),
    ]


API = _api_rows()


def _api_params():
    out = []
    for k, row in enumerate(API):
        out.append(pytest.param(k, id=f"api-{k}-{row[1]}"))
    return out


@pytest.mark.parametrize("k", _api_params())
def test_api_refuses(k):
    call, name = API[k][:2]
    with pytest.raises(InputError) as exc:
        call()
    msg = str(exc.value)
    assert len(msg.splitlines()) == 1 and msg.startswith(name) and ": expected " in msg, msg


# --------------------------------------------------------------------------------------
# solver faults: a solver that fails or returns garbage -> exit 3, one line
# --------------------------------------------------------------------------------------


def _raise(exc):
    def f(*args, **kwargs):
        raise exc
    return f


def _eigh_garbage(kind):
    import scipy.linalg as sla

    real = sla.eigh

    def f(*args, **kwargs):
        lam, U = real(*args, **kwargs)
        if kind == "nan":
            return lam * np.nan, U
        rng = np.random.default_rng(0)  # vectors that are not eigenvectors
        return lam, rng.standard_normal(U.shape)
    return f


def _lp_garbage(mp):
    """solve_fuel_lp returning a control that does nothing and a NaN multiplier."""
    import dataclasses

    import imsc_opt.optimum.lp as lp

    real = lp.solve_fuel_lp

    def f(*args, **kwargs):
        r = real(*args, **kwargs)
        return dataclasses.replace(r, u=np.zeros_like(r.u), fuel=0.0, objective=0.0,
                                   nu=np.full_like(r.nu, np.nan))
    mp.setattr(lp, "solve_fuel_lp", f)


def _patch(target, value):
    return lambda mp: mp.setattr(target, value)


FAULTS = [
    ("modes: LAPACK fails", ["modes"],
     _patch("imsc_opt.modal.sla.eigh", _raise(np.linalg.LinAlgError("eig did not converge"))),
     "eigensolver (dense) failed"),
    ("modes: NaN eigenvalues", ["modes"], _patch("imsc_opt.modal.sla.eigh", _eigh_garbage("nan")),
     "non-finite eigenpairs"),
    ("modes: wrong eigenvectors", ["modes"],
     _patch("imsc_opt.modal.sla.eigh", _eigh_garbage("vectors")), "not eigenpairs"),
    ("actuators: SVD fails", ["actuators"],
     _patch("numpy.linalg.svd", _raise(np.linalg.LinAlgError("SVD did not converge"))),
     "singular values of C"),
    ("lqr: wrong square root", ["lqr", "--omega", "2,3", "--rho", "4"],
     _patch("numpy.hypot", lambda a, b: a + b), "fails its residual check"),
    ("lqr case: wrong square root", ["lqr", "ch6"], _patch("numpy.hypot", lambda a, b: a + b),
     "fails its residual check"),
    ("calibrate: least squares fails", ["calibrate", "--starts", "1"],
     _patch("imsc_opt.structure.calibrate.least_squares",
            _raise(np.linalg.LinAlgError("SVD did not converge"))), "least-squares fit"),
    ("gap: LP solver fails", ["gap", "--steps", "200"],
     _patch("imsc_opt.optimum.lp.solve_fuel_lp", _raise(SolverError("HiGHS: Infeasible"))),
     "HiGHS: Infeasible"),
    ("compare-solvers: reference LP fails", ["compare-solvers", "--steps", "100", "--solvers",
                                             "highs", "--repeats", "1"],
     _patch("imsc_opt.optimum.lp.solve_fuel_lp", _raise(SolverError("HiGHS: Infeasible"))),
     "HiGHS: Infeasible"),
    ("gap: LP returns garbage", ["gap", "--steps", "200"], _lp_garbage,
     "returned garbage"),
]


def _solve_doubled(mp):
    """np.linalg.solve returning twice the solution: F = C^-1 N (2.75) is wrong."""
    real = np.linalg.solve
    mp.setattr("numpy.linalg.solve", lambda a, b: 2 * real(a, b))


#: faults handled in other helpers' code, failing on this branch
FAULTS_OTHERS: list = [
    ("minfuel case: wrong actuator forces", ["minfuel", "ch6"], _solve_doubled, "minfuel",
     "owned by plan: the case design's actuator forces are not checked against the modal "
     "plans (or their bounds) before exit 0; doubled forces print fuel 4.78 and 'every "
     "|F_i| <= M_i: NO' with exit 0 (section 2)"),
]


def _fault_params(rows, owner_marks=False):
    out = []
    for row in rows:
        label, argv, patch, fragment = row[:4]
        out.append(pytest.param(argv, patch, fragment, id=label))
    return out


@pytest.mark.parametrize("argv, patch, fragment",
                         _fault_params(FAULTS) + _fault_params(FAULTS_OTHERS, True))
def test_solver_fault_is_exit_3(argv, patch, fragment, monkeypatch, capsys):
    patch(monkeypatch)
    code, out, err = run_cli(argv, capsys)
    assert_refused(code, out, err, 3, fragment)


def test_lanczos_failure_is_a_solver_error(monkeypatch):
    """The sparse path (shift-invert ARPACK) too: no convergence is a SolverError."""
    import scipy.sparse.linalg as spla

    from imsc_opt.modal import modal_analysis
    from imsc_opt.structure.lattice import build_lattice

    monkeypatch.setattr("imsc_opt.modal.spla.eigsh",
                        _raise(spla.ArpackNoConvergence("no convergence", [], [])))
    with pytest.raises(SolverError, match="eigensolver .lanczos. failed"):
        modal_analysis(build_lattice(), 6, method="lanczos")


def test_unexpected_exception_is_not_reported_as_bad_input(monkeypatch, capsys):
    """A bug (here a TypeError inside a command) is not turned into exit 2: it propagates
    with its traceback, so that it is seen and fixed."""
    monkeypatch.setattr("imsc_opt.cli.modes_cmd.modal_analysis", _raise(TypeError("bug")))
    with pytest.raises(TypeError, match="bug"):
        main(["modes"])


# --------------------------------------------------------------------------------------
# the real entry point
# --------------------------------------------------------------------------------------

SUBPROCESS = [
    (["lqr", "--omega", "2", "--R", "0"], 2, "imsc-opt lqr: error: R: expected positive"),
    (["modes", "--n-modes", "x"], 2, "imsc-opt modes: error: argument --n-modes"),
    (["actuators", "--actuators", "9,9,1"], 2, "imsc-opt actuators: error: --actuators"),
    (["minfuel", "--omega", "2", "--x0", "1", "0", "--bound", "-1"], 2, "bound"),
    ([], 2, "imsc-opt: error: expected a COMMAND"),
]


@pytest.mark.parametrize("argv, expected, fragment", SUBPROCESS, ids=_ids(SUBPROCESS))
def test_real_entry_point(argv, expected, fragment):
    p = subprocess.run([sys.executable, "-m", "imsc_opt", *argv], capture_output=True,
                       text=True, timeout=120)
    assert_refused(p.returncode, p.stdout, p.stderr, expected, fragment)


#: run in a subprocess because on this branch they crash the interpreter
SUBPROCESS_OTHERS = [
    (["modes", "{d}/csr_broken.npz"], 2, "arrays M_*",
     "owned by cli: a .npz with CSR components whose indices exceed the shape reads out of "
     "bounds: run to run it crashes the interpreter (segmentation fault in "
     "io._symmetrized), raises a ValueError traceback, or is refused as 'not symmetric'; "
     "indices and indptr must be validated before the sparse matrix is built"),
]


@pytest.mark.parametrize("argv, expected, fragment", _xfail(SUBPROCESS_OTHERS))
def test_real_entry_point_owned_elsewhere(argv, expected, fragment, bad):
    p = subprocess.run([sys.executable, "-m", "imsc_opt", *_format(argv, bad)],
                       capture_output=True, text=True, timeout=120)
    assert_refused(p.returncode, p.stdout, p.stderr, expected, fragment)


def test_the_suite_is_large_enough():
    """Section 10 asks for at least 150 bad inputs across the subcommands."""
    n = len(CLI) + len(CLI_OTHERS) + len(API) + len(FAULTS) + len(FAULTS_OTHERS) + \
        len(SUBPROCESS) + len(SUBPROCESS_OTHERS) + 1  # + the Lanczos fault
    assert n >= 150
    commands = {a[0] for a, *_ in CLI + CLI_OTHERS if a and not a[0].startswith("-")}
    assert {"verify", "modes", "lqr", "calibrate", "actuators", "sweep", "minfuel", "report",
            "gap", "compare-solvers"} <= commands
