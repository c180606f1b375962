"""Larger coupled minimum-fuel problems from a finer lattice (issue 11: 30 x 30 and growth).

The Ch. VI lattice (:func:`~imsc_opt.structure.lattice.build_lattice` with the ``ch6``
case's section, blocks and cables) refined to ``n_a x n_b`` bays, its lowest ``c`` modes
(:func:`~imsc_opt.modal.modal_analysis`), ``c`` force/torque actuators at grid-node DOFs
chosen so that the mode participation matrix ``C = U_C^T B`` (4.9,
:func:`~imsc_opt.actuators.participation_matrix`) is well conditioned
(:func:`choose_actuators`: greedy on the smallest singular value, then swaps that lower
``kappa1(C) = ||C||_1 ||C^-1||_1``), and the Ch. VI impulse initial state (unit impulse
along ``z`` at the grid node nearest ``(n_a / 4, n_b / 4)``, off both mirror axes,
:func:`~imsc_opt.modal.impulse_state`)
controlled to rest at ``T`` with ``|F_i| <= M``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.optimum.fuel_problem import FuelProblem, fuel_problem, modal_system

__all__ = ["LatticeProblem", "choose_actuators", "kappa1", "lattice_problem"]


def kappa1(C: np.ndarray) -> float:
    """``||C||_1 ||C^-1||_1`` (inf for a singular ``C``)."""
    try:
        return float(np.linalg.norm(C, 1) * np.linalg.norm(np.linalg.inv(C), 1))
    except np.linalg.LinAlgError:
        return float("inf")


def choose_actuators(U: np.ndarray, candidates: np.ndarray, c: int,
                     sweeps: int = 3) -> np.ndarray:
    """``c`` rows of ``U`` (mode shapes at candidate DOFs, shape ``(n_dof, >= c)``) whose
    participation matrix ``U[rows, :c].T`` is well conditioned.

    Greedy: each step adds the candidate that maximises the smallest singular value of
    the columns chosen so far (scaled by each row's norm, so that rotations and
    translations compete fairly); then up to ``sweeps`` passes of single swaps that lower
    :func:`kappa1`.  Deterministic: a gain must exceed 1e-9 relative (mirror candidates
    tie exactly, and rounding differs between BLAS builds and thread counts).

    Returns
    -------
    ndarray of int, shape (c,)
        Indices into ``candidates``.
    """
    P = U[candidates, :c]                              # (n_cand, c): rows are C columns
    norms = np.linalg.norm(P, axis=1)
    usable = np.flatnonzero(norms > 1e-12 * norms.max())
    if usable.size < c:
        raise InputError("c", f"at most {usable.size} modes (candidate DOFs that move)", c)
    chosen: list[int] = []
    for _ in range(c):
        best, best_s = -1, -1.0
        for j in usable:
            if j in chosen:
                continue
            S = P[chosen + [j]] / norms[chosen + [j], None]
            s = np.linalg.svd(S, compute_uv=False)[-1]
            # mirror candidates tie exactly: a rounding-level win (which depends on the
            # BLAS) must not decide, the first candidate does
            if s > best_s * (1 + 1e-9):
                best, best_s = int(j), float(s)
        chosen.append(best)
    cur = kappa1(P[chosen].T)
    for _ in range(sweeps):
        improved = False
        for pos in range(c):
            for j in usable:
                if j in chosen:
                    continue
                trial = chosen.copy()
                trial[pos] = int(j)
                k = kappa1(P[trial].T)
                if k < cur * (1 - 1e-9):
                    chosen, cur, improved = trial, k, True
        if not improved:
            break
    return np.array(chosen, dtype=int)


@dataclass(frozen=True)
class LatticeProblem:
    """A lattice minimum-fuel problem (module docstring).

    Attributes
    ----------
    problem : FuelProblem
    C : ndarray, shape (c, c)
        Mode participation matrix (4.9).
    kappa1 : float
    omegas : ndarray, shape (c,)
        Controlled modal frequencies (rad/s).
    actuators : tuple of (i, j, k)
        The chosen actuator triples (Fig. 4.1).
    n_dof : int
    """

    problem: FuelProblem
    C: np.ndarray
    kappa1: float
    omegas: np.ndarray
    actuators: tuple
    n_dof: int


def lattice_problem(c: int, n_a: int = 8, n_b: int = 4, T: float = 5.0,
                    M: float = 100.0) -> LatticeProblem:
    """The ``c``-mode, ``c``-actuator problem on an ``n_a x n_b`` Ch. VI lattice.

    Parameters
    ----------
    c : int
        Controlled modes = actuators.
    n_a, n_b : int
        Bays of the lattice (Ch. VI: 4 x 2, 45 DOF; 8 x 4: 135 DOF).
    T : float
        Horizon (s).
    M : float
        Actuator bound (lbf, lbf in for a torque).
    """
    from imsc_opt.actuators import actuator_grid
    from imsc_opt.cases import load_case
    from imsc_opt.modal import impulse_state, modal_analysis
    from imsc_opt.structure.lattice import build_lattice

    base = load_case("ch6").lattice
    structure = build_lattice(replace(base, n_a=n_a, n_b=n_b))
    if not (isinstance(c, (int, np.integer)) and 1 <= c <= structure.n_dof // 2):
        raise InputError("c", f"a number of modes from 1 to {structure.n_dof // 2}", c)
    modal = modal_analysis(structure, int(c))
    grid = actuator_grid(structure.dof_map)
    rows = choose_actuators(modal.shapes, grid.dofs, int(c))
    dofs = grid.dofs[rows]
    C = modal.shapes[dofs, :c].T
    # off both mirror axes, so that the initial state excites every mode (at the centre,
    # as in Ch. VI, the antisymmetric modes stay at rest and mirrored actuators share
    # one switching function)
    at = int(np.argmin(np.hypot(grid.i - n_a / 4 - 0.3, grid.j - n_b / 4 - 0.3)))
    state = impulse_state(modal, structure, int(grid.nodes[at]), 1, 1.0)
    A, B = modal_system(modal.frequencies[:c], C)
    x0 = np.zeros(2 * c)
    x0[0::2] = state.displacement[:c]
    x0[1::2] = state.velocity[:c]
    return LatticeProblem(problem=fuel_problem(A, B, x0, T, M), C=C, kappa1=kappa1(C),
                          omegas=np.asarray(modal.frequencies[:c]),
                          actuators=tuple(grid.triples[r] for r in rows),
                          n_dof=structure.n_dof)
