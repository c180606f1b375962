"""Exact transition maps of ``x' = A x``: ``expm(A tau)``, ``int_0^tau expm(A s) ds``,
and costates on a grid.

Closed forms block by block where ``A`` is made of uncoupled modal blocks
(:func:`~imsc_opt.optimum.fuel_problem.modal_blocks`: no scaling and squaring of a long
``A tau``), exact zero-order-hold maps otherwise (:func:`~imsc_opt.transcribe.discretize.
zoh`).  Used by the switching functions (:mod:`~imsc_opt.optimum.costate`), the dual
bound (:mod:`~imsc_opt.optimum.dual_bound`), the rigorous integrals
(:mod:`~imsc_opt.optimum.integrals`), the refined LP and the dual path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from imsc_opt.optimum.fuel_problem import FuelProblem, modal_blocks
from imsc_opt.transcribe.discretize import zoh

__all__ = ["transition_maps"]


def _powers_applied(M: np.ndarray, v: np.ndarray, count: int) -> np.ndarray:
    """Rows ``M^j v`` for ``j = 0..count-1`` by doubling (log2(count) matrix products)."""
    V = v.reshape(1, -1)
    P = M.copy()
    while V.shape[0] < count:
        V = np.vstack([V, V @ P.T])
        P = P @ P
    return V[:count]


def _integral_map(A: np.ndarray, tau) -> np.ndarray:
    """``S(tau) = int_0^tau expm(-A s) ds`` (shape (n, n), or (N, n, n) for an array)."""
    n = A.shape[0]
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    out = np.zeros((tau.size, n, n))
    pos = tau > 0
    if pos.any():
        out[pos] = zoh(-A, np.eye(n), tau[pos])[1]
    return out


_BLOCKS: dict = {}


def _blocks(A: np.ndarray):
    """:func:`~imsc_opt.optimum.fuel_problem.modal_blocks` of ``A``, remembered per
    matrix (by its bytes; the dual solver asks for the same ``A`` hundreds of times)."""
    key = (A.shape, A.tobytes())
    if key not in _BLOCKS:
        if len(_BLOCKS) > 64:
            _BLOCKS.clear()
        _BLOCKS[key] = modal_blocks(A)
    return _BLOCKS[key]


@dataclass(frozen=True)
class _Grouped:
    """:func:`_blocks` grouped by kind, as index arrays (for vectorised closed forms)."""

    scalar_i: np.ndarray
    scalar_a: np.ndarray
    integ_p: np.ndarray
    integ_q: np.ndarray
    osc_p: np.ndarray
    osc_q: np.ndarray
    osc_w: np.ndarray


_GROUPED: dict = {}


def _grouped_blocks(A: np.ndarray) -> _Grouped | None:
    """The blocks of :func:`_blocks` by kind (scalars, double integrators, oscillators),
    remembered per matrix; None when ``A`` is not block diagonal."""
    key = (A.shape, A.tobytes())
    if key not in _GROUPED:
        if len(_GROUPED) > 64:
            _GROUPED.clear()
        blocks = _blocks(A)
        if blocks is None:
            _GROUPED[key] = None
        else:
            sc = [b for b in blocks if b[0] == "scalar"]
            di = [b for b in blocks if b[0] != "scalar" and b[3] == 0.0]
            osc = [b for b in blocks if b[0] != "scalar" and b[3] != 0.0]
            ia = np.array([b[1] for b in sc], dtype=int)
            _GROUPED[key] = _Grouped(
                ia, np.array([b[2] for b in sc], dtype=float),
                np.array([b[1] for b in di], dtype=int),
                np.array([b[2] for b in di], dtype=int),
                np.array([b[1] for b in osc], dtype=int),
                np.array([b[2] for b in osc], dtype=int),
                np.array([b[3] for b in osc], dtype=float))
    return _GROUPED[key]


def transition_maps(problem: FuelProblem, tau) -> tuple[np.ndarray, np.ndarray]:
    """``E(tau) = expm(A tau)`` and ``S(tau) = int_0^tau expm(A s) ds`` for each ``tau``.

    Closed forms where ``A`` is made of uncoupled blocks
    (:func:`~imsc_opt.optimum.fuel_problem.modal_blocks`, the same maps as
    :func:`imsc_opt.optimum.nlp.switch_times._block_maps` evaluates symbolically): an
    undamped mode
    ``[[0, 1], [-w^2, 0]]`` gives ``E = [[c, s/w], [-w s, c]]``,
    ``S = [[s/w, (1-c)/w^2], [-(1-c), s/w]]`` (``1 - c = 2 sin^2(w tau / 2)``, no
    cancellation), a double integrator ``[[1, tau], [0, 1]]``, ``[[tau, tau^2/2], [0, tau]]``,
    a scalar ``a`` gives ``e^(a tau)``, ``expm1(a tau)/a``.  Otherwise the exact ZOH maps
    (:func:`~imsc_opt.transcribe.discretize.zoh`, augmented matrix exponential).

    Parameters
    ----------
    problem : FuelProblem
    tau : array_like, shape (N,)
        Durations ``>= 0`` (s).

    Returns
    -------
    E, S : ndarray, shape (N, n, n)
    """
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    n = problem.n
    E = np.zeros((tau.size, n, n))
    S = np.zeros((tau.size, n, n))
    g = _grouped_blocks(problem.A)
    if g is None:
        pos = tau > 0
        E[~pos] = np.eye(n)
        if pos.any():
            E[pos], S[pos] = zoh(problem.A, np.eye(n), tau[pos])
        return E, S
    # the same closed forms for every block of a kind at once (one array operation per
    # entry instead of one per block: the dual solver calls this ~10^5 times a problem)
    i, a = g.scalar_i, g.scalar_a
    if i.size:
        at = a[None, :] * tau[:, None]
        E[:, i, i] = np.exp(at)
        S[:, i, i] = np.where(a == 0.0, tau[:, None],
                              np.expm1(at) / np.where(a == 0.0, 1.0, a))
    p, q = g.integ_p, g.integ_q
    if p.size:
        tt = np.broadcast_to(tau[:, None], (tau.size, p.size))
        E[:, p, p] = E[:, q, q] = 1.0
        E[:, p, q] = tt
        S[:, p, p] = S[:, q, q] = tt
        S[:, p, q] = tt**2 / 2
    p, q, w = g.osc_p, g.osc_q, g.osc_w
    if p.size:
        wt = w[None, :] * tau[:, None]
        c, s = np.cos(wt), np.sin(wt)
        omc = 2 * np.sin(wt / 2) ** 2
        E[:, p, p] = E[:, q, q] = c
        E[:, p, q], E[:, q, p] = s / w, -w * s
        S[:, p, p] = S[:, q, q] = s / w
        S[:, p, q], S[:, q, p] = omc / w**2, -omc
    return E, S


def _grid_costates(problem: FuelProblem, v: np.ndarray, t: np.ndarray,
                   delta: float) -> np.ndarray:
    """Rows ``q_j = expm(A^T (T - t_j)) nu`` on the grid ``t`` (step ``delta``).

    Uncoupled modal blocks (:func:`~imsc_opt.optimum.fuel_problem.modal_blocks`): the
    closed form of ``expm(A^T tau)`` block by block (each row exact to rounding, no
    matrix exponential; linear in the grid size).  Otherwise exact ``expm`` at anchors
    every 64 cells and the one-step map in between.
    """
    A, T = problem.A, problem.T
    tau = T - t
    blocks = _blocks(A)
    Q = np.empty((t.size, problem.n))
    if blocks is not None:
        for kind in blocks:
            if kind[0] == "scalar":
                Q[:, kind[1]] = np.exp(kind[2] * tau) * v[kind[1]]
                continue
            _, p, q, w = kind
            if w == 0.0:
                Q[:, p] = v[p]
                Q[:, q] = tau * v[p] + v[q]
                continue
            c, s = np.cos(w * tau), np.sin(w * tau)
            Q[:, p] = c * v[p] - w * s * v[q]
            Q[:, q] = (s / w) * v[p] + c * v[q]
        return Q
    E1 = sla.expm(-A.T * delta)
    anchors = np.arange(0, t.size, 64)
    Qa = sla.expm(tau[anchors][:, None, None] * A.T[None]) @ v
    for a_idx, j0 in enumerate(anchors):
        j1 = min(j0 + 64, t.size)
        Q[j0:j1] = _powers_applied(E1, Qa[a_idx], j1 - j0)
    return Q
