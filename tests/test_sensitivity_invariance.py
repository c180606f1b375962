"""Same inputs, same printed answer: the sensitivity and robust commands under one and two
BLAS threads, and the perturbed structure under another DOF order and another eigensolver
basis of a repeated eigenspace (as ``tests/test_canonical_basis.py`` does for the modes).

The thread runs compare the whole ``--json`` output byte for byte: every number the
commands print is the same to the last bit (measured; the modal problems are small, the
canonical basis fixes the modes, and the physical simulation runs on one BLAS thread).
The structure runs compare the printed cells exactly (``fmt`` at the printed precision)
and the underlying floats to 1e-9 (:func:`_same`): another DOF order sums the assembled
matrices' products in another order, so the last bits of a float may legitimately move.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

import imsc_opt.modal as modal_mod
from imsc_opt.formatting import fmt
from imsc_opt.sensitivity import structure_perturb as sp
from imsc_opt.structure.model import DofMap

ROOT = Path(__file__).resolve().parents[1]
THREADS = "from threadpoolctl import threadpool_info; print([p['num_threads'] for p in " \
          "threadpool_info() if p.get('user_api') == 'blas'])"


def _env(n: str) -> dict:
    return {**os.environ, "OMP_NUM_THREADS": n, "OPENBLAS_NUM_THREADS": n,
            "MKL_NUM_THREADS": n, "PYTHONPATH": str(ROOT)}


def _cli(args, n: str) -> str:
    run = subprocess.run([sys.executable, "-m", "imsc_opt", *args, "--json", "--quiet"],
                         capture_output=True, text=True, env=_env(n), timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    return run.stdout


def test_the_thread_counts_are_what_the_environment_sets():
    got = [subprocess.run([sys.executable, "-c", "import numpy; " + THREADS],
                          capture_output=True, text=True, env=_env(n), timeout=60).stdout
           for n in ("1", "2")]
    assert set(json.loads(got[0])) == {1} and 2 in json.loads(got[1]), got


@pytest.mark.parametrize("args", [["sensitivity", "ch6"],
                                  ["robust", "two_mass", "--delta", "0.05"]],
                         ids=["sensitivity", "robust"])
def test_one_and_two_blas_threads_print_the_same(args):
    one, two = _cli(args, "1"), _cli(args, "2")
    assert json.loads(one)["case"] in ("ch6", "two_mass")
    assert one == two


# --------------------------------------------------------------------- the structure

def _printed(r) -> list[str]:
    """The cells ``sensitivity --parameter`` prints of a perturbed-structure result."""
    shift = [f / n - 1 for f, n in zip(r.frequencies, r.nominal_frequencies) if n > 0]
    vals = [r.imsc.controlled, r.global_optimum.controlled, r.imsc.uncontrolled,
            r.global_optimum.uncontrolled, r.imsc.spillover, r.global_optimum.spillover]
    return ([f"{100 * min(shift):+.3g}", f"{100 * max(shift):+.3g}"]
            + [fmt(v, 4) for v in vals] + [fmt(r.coupling, 3), fmt(r.gain_error, 3)])


def _energies(r) -> np.ndarray:
    return np.array([r.imsc.controlled, r.global_optimum.controlled, r.imsc.uncontrolled,
                     r.global_optimum.uncontrolled, r.imsc.spillover,
                     r.global_optimum.spillover, *r.imsc.mode_energy,
                     *r.global_optimum.mode_energy])


def _same(a, b) -> None:
    """The printed cells exactly; the energies (fractions of the initial energy) to 1e-9
    of the initial energy, the coupling and gain error (entries of ``C' C^-1``, whose
    diagonal is ~1) to 1e-9, the frequencies to 1e-9 of the highest.  Measured on ch6
    +5 % tension and the free lattice: at most 3e-11 (the reordered eigen-analysis moves
    the modes' last bits; a residual of 7e-4 of the initial energy is the difference of
    numbers of order 1, so its own relative change reaches 1e-8, below the printed
    digits)."""
    assert _printed(a) == _printed(b)
    assert np.abs(_energies(a) - _energies(b)).max() < 1e-9
    assert abs(a.coupling - b.coupling) < 1e-9 and abs(a.gain_error - b.gain_error) < 1e-9
    fa, fb = np.array(a.frequencies), np.array(b.frequencies)
    assert np.abs(fa - fb).max() < 1e-9 * fa.max()


def _permuted(structure, perm):
    dm = structure.dof_map
    dof_map = DofMap(node_ids=dm.node_ids, coords=dm.coords, grid=dm.grid,
                     dof_node=dm.dof_node[perm], dof_type=dm.dof_type[perm])
    return dataclasses.replace(structure, M=structure.M[perm][:, perm].tocsr(),
                               K=structure.K[perm][:, perm].tocsr(), dof_map=dof_map)


@pytest.mark.parametrize("name, given", [("ch6", dict(tension=0.05)),
                                         ("free", dict(stiffness=-0.05, mass=0.03))])
def test_another_dof_order_gives_the_same_perturbed_structure(name, given, monkeypatch):
    """The perturbed lattice assembled in another DOF order (a fixed permutation): the
    modes come out in the canonical basis, so the residuals, spillover and coupling are
    the same, and so are the physical checks."""
    from imsc_opt.sensitivity.structure_check import check_structure_perturbation

    nominal = sp.nominal_forces(name)
    ref, ref_checks = check_structure_perturbation(name, **given, nominal=nominal)
    build = sp.perturbed_structure

    def reordered(*args, **kwargs):
        st = build(*args, **kwargs)
        return _permuted(st, np.random.default_rng(5).permutation(st.n_dof))

    monkeypatch.setattr(sp, "perturbed_structure", reordered)
    other, checks = check_structure_perturbation(name, **given, nominal=nominal)
    _same(ref, other)
    assert all(c.passed for c in checks + ref_checks)


def test_another_eigensolver_basis_gives_the_same_perturbed_structure(monkeypatch):
    """The free lattice keeps its three rigid-body modes under a stiffness change: an
    eigensolver returning another basis of that eigenspace (rotated by a fixed rotation)
    changes no printed number."""
    nominal = sp.nominal_forces("free")
    ref = sp.structure_perturbation("free", stiffness=0.05, nominal=nominal)
    eigh = sla.eigh
    Q, R = np.linalg.qr(np.random.default_rng(7).standard_normal((3, 3)))
    Q = Q * np.sign(np.diag(R))
    rotated_any = []

    def rotated(*args, **kwargs):
        lam, U = eigh(*args, **kwargs)
        if U.ndim == 2 and U.shape[1] >= 3 and np.all(np.abs(lam[:3]) < 1e-6 * max(
                1.0, abs(lam[-1]))):
            U = U.copy()
            U[:, :3] = U[:, :3] @ Q
            rotated_any.append(True)
        return lam, U

    monkeypatch.setattr(modal_mod.sla, "eigh", rotated)
    other = sp.structure_perturbation("free", stiffness=0.05, nominal=nominal)
    assert rotated_any, "the modal analysis did not go through the rotated eigensolver"
    _same(ref, other)
