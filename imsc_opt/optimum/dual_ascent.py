"""The dual function of the coupled minimum-fuel problem, its derivatives, and an ascent.

``phi(nu) = nu . d - sum_i M_i int_0^T (|g_i(t)| - w_i)_+ dt`` with its exact gradient
(the terminal miss ``x(T) - x_T`` of the control ``nu`` induces) and generalised Hessian
``H = -sum_crossings M_i e_i(t_c) e_i(t_c)^T / |g_i'(t_c)|`` (:func:`dual_function`; the
derivation is in :mod:`~imsc_opt.optimum.dual`), evaluated on the pieces of
:mod:`~imsc_opt.optimum.dual_bound`, so ``phi`` here *is* the certified lower bound; and
a trust-region Newton ascent of ``phi`` (:func:`maximise_dual`).  :class:`DualFailure` is
the dual path's error.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import SolverError
from imsc_opt.optimum.costate import _nu
from imsc_opt.optimum.dual_bound import LowerBound, _excess_pieces
from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.optimum.transition import transition_maps

__all__ = ["DualEvaluation", "DualFailure", "GRAD_TOL", "MAX_ITER", "dual_function",
           "maximise_dual"]


#: Newton stops when the terminal miss (the gradient) is at most this fraction of
#: :func:`~imsc_opt.optimum.certificate.initial_scale`: the rounding floor of the
#: exact evaluation is ~1e-16 per piece times the growth of the state (~1e2), so 1e-13
#: is reachable and leaves the certificate's correction (accepted at 1e-9) nothing to do.
GRAD_TOL = 1e-13


#: Newton iterations before giving up (measured 3..12 from a coarse LP on the tests and
#: the robustness run; 40 means a structure Newton cannot resolve).
MAX_ITER = 40


def _free(problem: FuelProblem) -> np.ndarray:
    """``expm(A T) x0`` by :func:`~imsc_opt.optimum.transition.transition_maps` (closed
    form for modal blocks: no scaling and squaring of ``A T``)."""
    return transition_maps(problem, [problem.T])[0][0] @ problem.x0


class DualFailure(SolverError):
    """The dual path could not certify this problem (the reason says why); the caller
    falls back to the LP and refinement path."""


@dataclass(frozen=True)
class DualEvaluation:
    """``phi``, its gradient and generalised Hessian at one ``nu`` (module docstring).

    Attributes
    ----------
    nu : ndarray, shape (n,)
    value : float
        ``phi(nu)`` (before the truncation allowance; :attr:`lower` has it).
    gradient : ndarray, shape (n,)
        ``x(T) - x_T`` of the induced control.
    hessian : ndarray, shape (n, n)
        Generalised Hessian (negative semidefinite).
    pieces : list
        Per input, ``(a, b, sign g_i)`` where ``|g_i| > w_i``.
    min_slope : float
        Smallest ``|g_i'(t_c)| T / w_i`` over the crossings (inf without crossings).
    singular : int
        Largest number, over the inputs, of grid nodes where ``|g_i|`` is within 1e-9
        of ``w_i`` (:data:`~imsc_opt.optimum.dual.SINGULAR_NODES` or more: a singular arc).
    lower : LowerBound
        The same evaluation as :func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`.
    """

    nu: np.ndarray
    value: float
    gradient: np.ndarray
    hessian: np.ndarray
    pieces: list
    min_slope: float
    singular: int
    lower: LowerBound


def dual_function(problem: FuelProblem, nu, cells: int | None = None) -> DualEvaluation:
    """Evaluate ``phi``, its gradient and its generalised Hessian exactly at ``nu``.

    Parameters
    ----------
    problem : FuelProblem
    nu : array_like, shape (n,)
        Terminal multiplier (package convention).
    cells : int, optional
        Grid of the crossing search (:func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`).

    Returns
    -------
    DualEvaluation
    """
    v = _nu(problem, nu)
    pc = _excess_pieces(problem, v, cells)
    T, B = problem.T, problem.B
    d = _free(problem) - problem.target
    linear = float(v @ d)
    penalty = float(sum(problem.bounds[i] * sum(pc.integrals[i]) for i in range(problem.m)))
    lower = LowerBound(value=linear - penalty, linear_term=linear, penalty=penalty,
                       error_bound=pc.error_bound, cells=pc.cells, crossings=pc.crossings,
                       nu=v.copy())
    grad = d.astype(float).copy()
    H = np.zeros((problem.n, problem.n))
    items = [(i, a, b, s) for i in range(problem.m) for a, b, s in pc.pieces[i]]
    min_slope = np.inf
    if items:
        idx = np.array([it[0] for it in items])
        a = np.array([it[1] for it in items])
        b = np.array([it[2] for it in items])
        s = np.array([it[3] for it in items])
        Eb, _ = transition_maps(problem, T - b)
        _, Sab = transition_maps(problem, b - a)
        cols = B[:, idx].T                                          # (P, n)
        integ = np.einsum("pij,pj->pi", Eb, np.einsum("pij,pj->pi", Sab, cols))
        grad -= ((problem.bounds[idx] * s)[:, None] * integ).sum(axis=0)
        # crossings: the interior ends of the pieces
        tc = np.concatenate([a[a > 0], b[b < T]])
        ic = np.concatenate([idx[a > 0], idx[b < T]])
        if tc.size:
            Ec, _ = transition_maps(problem, T - tc)
            e = np.einsum("pij,pj->pi", Ec, B[:, ic].T)              # e_i(t_c)
            eA = np.einsum("pij,pj->pi", Ec, (problem.A @ B)[:, ic].T)
            slope = np.abs(eA @ v)                                    # |g_i'(t_c)|
            rel = slope * T / problem.weights[ic]
            min_slope = float(rel.min())
            wgt = problem.bounds[ic] / np.maximum(slope, np.finfo(float).tiny)
            H = -(e * wgt[:, None]).T @ e
    return DualEvaluation(nu=v.copy(), value=lower.value, gradient=grad, hessian=H,
                          pieces=pc.pieces, min_slope=min_slope,
                          singular=max(pc.near, default=0), lower=lower)


@dataclass(frozen=True)
class _Ascent:
    ev: DualEvaluation
    iterations: int
    evaluations: int
    miss: float
    converged: bool
    reason: str


def _tr_step(Hs: np.ndarray, gs: np.ndarray, radius: float) -> np.ndarray:
    """Maximiser of ``gs.dy - dy^T Hs dy / 2`` (``Hs`` PSD) with ``|dy| <= radius``:
    ``dy = (Hs + lam I)^-1 gs`` with the least ``lam >= 0`` that keeps it inside
    (eigendecomposition, bisection on ``log lam``)."""
    lam_, Q = np.linalg.eigh(Hs)
    lam_ = np.maximum(lam_, 0.0)
    c = Q.T @ gs

    def dy(mu):
        return Q @ (c / (lam_ + mu))

    top = float(lam_.max()) if lam_.size else 0.0
    floor = 1e-12 * max(top, 1.0)
    d = dy(floor)
    if np.linalg.norm(d) <= radius:
        return d
    lo, hi = np.log(floor), np.log(max(top, 1.0) + np.linalg.norm(gs) / radius)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.linalg.norm(dy(np.exp(mid))) > radius:
            lo = mid
        else:
            hi = mid
    return dy(np.exp(hi))


def maximise_dual(problem: FuelProblem, nu0, *, cells: int | None = None,
                  max_iter: int = MAX_ITER, grad_tol: float = GRAD_TOL) -> _Ascent:
    """Trust-region Newton ascent of ``phi`` from ``nu0`` (module docstring).

    Variables ``y = nu / s`` with ``s_j = |H_jj|^(-1/2)`` from the Hessian at ``nu0``
    (unit diagonal: ``y`` is dimensionless; a state no crossing sees takes the mean).
    Each step maximises the quadratic model ``g.dy - dy^T (-H) dy / 2`` within the
    radius (:func:`_tr_step`; ``phi`` is only piecewise quadratic: a full Newton step
    can leave every crossing behind, where ``H = 0``).  It is accepted when the
    increase of ``phi`` is at least 1/10 of the model's, or, where ``phi`` is flat to
    rounding near the maximiser, when ``phi`` does not decrease beyond rounding (1e-14
    relative) and the terminal miss shrinks; the radius doubles after a good step
    (ratio > 3/4) at the boundary and shrinks by 4 after a poor one (< 1/4).  Stops at a
    terminal miss of ``grad_tol`` of the initial state, or fails (``converged`` False)
    after ``max_iter`` iterations or when the radius collapses (1e-12 of ``|y|``).
    """
    from imsc_opt.optimum.certificate import initial_scale

    scale = initial_scale(problem)
    ev = dual_function(problem, nu0, cells)
    nev = 1

    def miss(e):
        return float(np.abs(e.gradient).max()) / scale

    dg = np.diag(-ev.hessian).copy()
    pos = dg > 0
    sc = 1.0 / np.sqrt(np.where(pos, dg, float(dg[pos].mean()) if pos.any() else 1.0))
    radius = max(0.1 * float(np.linalg.norm(ev.nu / sc)), 1.0)
    it = 0
    while True:
        m0 = miss(ev)
        if m0 <= grad_tol:
            return _Ascent(ev, it, nev, m0, True, "")
        if it >= max_iter:
            break
        it += 1
        Hs = -ev.hessian * sc[:, None] * sc[None, :]
        gs = ev.gradient * sc
        dy = _tr_step(Hs, gs, radius)
        pred = float(gs @ dy - 0.5 * dy @ Hs @ dy)
        new = dual_function(problem, ev.nu + sc * dy, cells)
        nev += 1
        gain = new.value - ev.value
        rho = gain / pred if pred > 0 else -np.inf
        tolv = 1e-14 * max(abs(ev.value), abs(ev.lower.linear_term), 1e-300)
        ndy = float(np.linalg.norm(dy))
        if rho >= 0.1 or (gain >= -tolv and miss(new) < m0):
            ev = new
            if rho > 0.75 and ndy >= 0.99 * radius:
                radius *= 2
        if rho < 0.25:
            radius = 0.25 * min(radius, ndy)
        if radius <= 1e-12 * max(float(np.linalg.norm(ev.nu / sc)), 1e-300):
            return _Ascent(ev, it, nev, m0, False,
                           f"trust region collapsed at iteration {it} (terminal miss "
                           f"{m0:.2e} of the initial state)")
    return _Ascent(ev, max_iter, nev, miss(ev), False,
                   f"Newton did not converge in {max_iter} iterations (terminal miss "
                   f"{miss(ev):.2e} of the initial state, accepted <= {grad_tol:.0e})")
