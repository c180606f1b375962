"""Rigorous upper bounds of ``int (|f(t)| - w)_+ dt`` for sums of modal sinusoids.

The Lagrangian lower bounds of :mod:`imsc_opt.anatomy.box` (the box LP's dual) and the
Farkas certificates of :mod:`imsc_opt.anatomy.min_time` need an **upper** bound of
``int psi(f(t)) dt`` with ``psi(x) = (|x| - w)_+`` (``w = 1``: fuel; ``w = 0``: ``|x|``)
and ``f`` a switching function ``g_i(t) = b_i^T expm(A^T (T - t)) nu`` plus a constant on
each cell.  ``psi`` is convex and 1-Lipschitz, so on a sub-cell of length ``dt`` with
``f_lin`` the chord of ``f`` between its end values,

    int psi(f) <= int psi(f_lin) + dt * max |f - f_lin| <= int psi(f_lin) + dt^3 / 8 * G2,

``G2 >= max |f''|`` (the interpolation error of a chord).  ``int psi(f_lin)`` is exact in
closed form (the average of ``(x)_+`` over a chord from ``p`` to ``q`` is ``(p + q) / 2``
when both are non-negative, ``max(p, q)^2 / (2 |p - q|)`` when they straddle 0: no
cancellation).  For undamped modes (:func:`~imsc_opt.optimum.fuel_problem.
modal_system`, interleaved layout) ``p_(2r+1)(s) = nu_(2r+1) cos(w_r s) + (nu_(2r) / w_r)
sin(w_r s)``, so ``|g_i''| <= sum_r |C_ri| w_r^2 R_r`` with ``R_r`` that amplitude
(rigid modes: ``g`` is linear in ``t``, no contribution) (:func:`curvature_bound`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError

__all__ = ["ExcessBound", "curvature_bound", "switching_values", "excess_upper",
           "free_terminal_offset"]

#: Safety factor of the rounding allowance ``factor * eps * P * sum`` of a sum of ``P``
#: non-negative terms (as :data:`imsc_opt.optimum.certificate.MARGIN_FACTOR`).
ROUNDING_FACTOR = 16.0


@dataclass(frozen=True)
class ExcessBound:
    """An upper bound ``value + error`` of ``int psi(f) dt`` per input.

    Attributes
    ----------
    chord : ndarray, shape (m,)
        ``int psi(f_lin) dt`` (exact for the chords).
    error : ndarray, shape (m,)
        ``sum dt^3 / 8 * G2_i`` plus the rounding allowance.
    upper : ndarray, shape (m,)
        ``chord + error`` (a proven upper bound).
    cells : int
        Number of sub-cells.
    """

    chord: np.ndarray
    error: np.ndarray
    upper: np.ndarray
    cells: int


def _modal_frequencies(problem) -> np.ndarray:
    """Frequencies of an undamped interleaved modal ``A`` (else an InputError)."""
    A = np.asarray(problem.A, float)
    n = A.shape[0]
    if n % 2:
        raise InputError("problem", "undamped modes x = [xi_1, xi_1', ...] (modal_system)",
                         f"n = {n}")
    w2 = -np.diag(A, -1)[::2]
    ref = np.zeros_like(A)
    for r in range(n // 2):
        ref[2 * r, 2 * r + 1] = 1.0
        ref[2 * r + 1, 2 * r] = -w2[r]
    if not np.array_equal(A, ref) or np.any(w2 < 0):
        raise InputError("problem", "undamped modes x = [xi_1, xi_1', ...] (modal_system): "
                         "the curvature bound of the certificates assumes them", "other A")
    return np.sqrt(w2)


def curvature_bound(problem, nu) -> np.ndarray:
    """``G2_i >= max_t |g_i''(t)|`` for ``g_i = b_i^T expm(A^T (T - t)) nu`` (module
    docstring); shape (m,)."""
    w = _modal_frequencies(problem)
    v = np.asarray(nu, float).reshape(-1)
    R = np.zeros(w.size)
    el = w > 0
    R[el] = np.hypot(v[1::2][el], v[0::2][el] / w[el])
    Bv = np.abs(np.asarray(problem.B, float)[1::2, :])          # |C_ri|, shape (c, m)
    G2 = (w**2 * R) @ Bv
    return G2 * (1 + 1e-12) + 1e-300


def switching_values(problem, nu, t) -> np.ndarray:
    """``g_i(t) = b_i^T expm(A^T (T - t)) nu`` at times ``t`` (closed-form maps), shape
    ``(len(t), m)`` (``g = -sigma``, package convention)."""
    from imsc_opt.optimum.transition import transition_maps

    t = np.asarray(t, float).reshape(-1)
    E, _ = transition_maps(problem, problem.T - t)
    p = np.einsum("kji,j->ki", E, np.asarray(nu, float).reshape(-1))   # E^T nu
    return p @ problem.B


def free_terminal_offset(problem) -> np.ndarray:
    """``d = expm(A T) x0 - x_T`` (closed-form maps), the linear term's vector."""
    from imsc_opt.optimum.transition import transition_maps

    return transition_maps(problem, [problem.T])[0][0] @ problem.x0 - problem.target


def _chord_mean_pos(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Mean of ``(x)_+`` over the chord from ``p`` to ``q`` (elementwise, stable)."""
    p, q = np.broadcast_arrays(np.asarray(p, float), np.asarray(q, float))
    out = np.zeros(p.shape)
    both = (p >= 0) & (q >= 0)
    out[both] = 0.5 * (p + q)[both]
    mix = ((p > 0) & (q < 0)) | ((p < 0) & (q > 0))
    hi = np.maximum(p, q)
    out[mix] = hi[mix] ** 2 / (2 * np.abs(p - q)[mix])
    return out


def excess_upper(f0: np.ndarray, f1: np.ndarray, dt: np.ndarray, G2: np.ndarray,
                 w: float) -> ExcessBound:
    """Upper bound of ``int psi(f) dt``, ``psi(x) = (|x| - w)_+``, from sub-cell end values.

    Parameters
    ----------
    f0, f1 : ndarray, shape (P, m)
        ``f`` at the left and right ends of each sub-cell (``f`` smooth inside).
    dt : ndarray, shape (P,)
        Sub-cell lengths.
    G2 : ndarray, shape (m,)
        Bounds of ``|f''|`` (:func:`curvature_bound`; a constant shift does not change it).
    w : float
        Threshold ``>= 0``.
    """
    f0, f1 = np.asarray(f0, float), np.asarray(f1, float)
    dt = np.asarray(dt, float).reshape(-1, 1)
    mean = _chord_mean_pos(f0 - w, f1 - w) + _chord_mean_pos(-f0 - w, -f1 - w)
    chord = (mean * dt).sum(axis=0)
    P = int(dt.size)
    interp = (dt[:, 0] ** 3).sum() / 8.0 * np.asarray(G2, float)
    eps = float(np.finfo(float).eps)
    rounding = ROUNDING_FACTOR * eps * max(P, 1) * (chord + interp)
    error = interp + rounding
    return ExcessBound(chord=chord, error=error, upper=chord + error, cells=P)
