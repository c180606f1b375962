"""Modal control bounds from actuator bounds (report Ch. V.1, eqs. 5.7-5.23).

The actuators obey ``|F_i| <= M_i`` (5.4); the modal controls are ``N = C F`` (5.7), with
the mode participation matrix ``C = U_C^T B`` (5.8), so ``F = C^-1 N`` (2.75).  IMSC needs
one bound per mode.  With the norm-one ``||F||_1 = sum |F_i|`` (5.9) and its induced
matrix norm, the largest column sum (5.10):

* ``||F(t)||_1 = ||C^-1 N(t)||_1 <= ||C^-1||_1 ||N(t)||_1``; so if
  ``||N(t)||_1 <= sum_i M_i / ||C^-1||_1`` (5.22) then ``sum_i |F_i(t)| <= sum_i M_i``;
* the total is split among the modes by weights ``a_r >= 0``, ``sum a_r = 1`` (5.16, 5.17):
  ``Nhat_r = a_r sum_i M_i / ||C^-1||_1`` (5.23).

What this guarantees is the **sum** bound ``sum |F_i| <= sum M_i``; it does not give the
individual bounds ``|F_i| <= M_i`` (5.4), which is why the synthesis reports each actuator's
peak ``|F_i| / M_i``.  The report's route to (5.22) goes through (5.21),
``||F||_1 <= sum M_i / (||C||_1 ||C^-1||_1)``, and ``||N||_1 <= ||C||_1 ||F||_1``: that
chain bounds ``N`` given ``F``, the wrong direction for a design; (5.22) itself is right,
but (5.21) is not what it implies (see ``reports/minfuel_errata.md``).
:class:`ModalBounds` carries both numbers.

Default weights (5.18, 5.19), a reading of the garbled OCR checked by (5.17): ``a_r = 1/c``
for each of the ``n_r`` rigid-body modes and, for the elastic modes,
``a_r = (c - n_r)(S - w_r) / (c (c - n_r - 1) S)``, ``S`` the sum of the controlled elastic
frequencies: they decrease with frequency ("inversely proportional in some manner to the
eigenvalues") and sum to ``(c - n_r)/c``, so all weights sum to 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError


def modal_weights(omega) -> np.ndarray:
    """Default weights ``a_r`` (5.18, 5.19) for controlled modes of frequencies ``omega``
    (0 marks a rigid-body mode).  They are non-negative and sum to 1 (5.17)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InputError("omega", "a non-empty 1-D sequence of frequencies >= 0", omega)
    c = w.size
    rigid = w == 0
    nr = int(rigid.sum())
    ne = c - nr
    a = np.zeros(c)
    a[rigid] = 1.0 / c
    if ne == 1:
        a[~rigid] = ne / c
    elif ne > 1:
        S = w[~rigid].sum()
        a[~rigid] = (c - nr) * (S - w[~rigid]) / (c * (c - nr - 1) * S)
    return a


@dataclass(frozen=True)
class ModalBounds:
    """Modal bounds of an actuator set (5.17-5.23).

    Attributes
    ----------
    C : ndarray, shape (c, c)
        Mode participation matrix ``U_C^T B`` (5.8).
    M : ndarray, shape (c,)
        Actuator bounds ``M_i`` (5.4).
    weights : ndarray, shape (c,)
        ``a_r`` (5.16-5.19).
    norm1_C, norm1_Cinv : float
        ``||C||_1`` and ``||C^-1||_1`` (largest column sums, 5.10).
    cond1 : float
        ``||C||_1 ||C^-1||_1``, the condition number of (5.20, 5.21).
    total : float
        ``sum M_i / ||C^-1||_1``, the bound on ``||N||_1`` (5.22).
    Nhat : ndarray, shape (c,)
        Modal bounds ``a_r * total`` (5.23).
    sum_bound : float
        ``sum M_i``: what (5.22) guarantees for ``sum_i |F_i(t)|``.
    report_sum_bound : float
        ``sum M_i / cond1``, the right side of (5.21) as printed (not implied by 5.22).
    """

    C: np.ndarray
    M: np.ndarray
    weights: np.ndarray
    norm1_C: float
    norm1_Cinv: float
    cond1: float
    total: float
    Nhat: np.ndarray
    sum_bound: float
    report_sum_bound: float

    @property
    def C_inv(self) -> np.ndarray:
        return np.linalg.inv(self.C)


def modal_bounds(C, M, weights=None, omega=None) -> ModalBounds:
    """Modal bounds ``Nhat_r = a_r sum M_i / ||C^-1||_1`` (5.23).

    Parameters
    ----------
    C : array_like, shape (c, c)
        Mode participation matrix (non-singular).
    M : float or array_like, shape (c,)
        Actuator bounds ``M_i > 0`` (one value for all actuators, or one per actuator).
    weights : array_like, optional
        ``a_r >= 0`` with ``sum a_r = 1`` (5.17).  Default: (5.18, 5.19) from ``omega``.
    omega : array_like, optional
        Frequencies of the controlled modes, for the default weights.

    Raises
    ------
    InputError
        A non-square, non-finite or singular ``C``; non-positive bounds; weights of the
        wrong length, negative, or not summing to 1; no frequencies for default weights.
    """
    C = np.asarray(C, dtype=float)
    if C.ndim != 2 or C.shape[0] != C.shape[1] or C.size == 0 or not np.all(np.isfinite(C)):
        raise InputError("C", "a finite square mode participation matrix", C.shape)
    c = C.shape[0]
    cond = np.linalg.cond(C, 1)
    if not np.isfinite(cond) or cond > 1e14:
        raise InputError("C", "a non-singular mode participation matrix (IMSC needs C^-1; "
                         "see the actuator placement rule 4.12)", f"cond_1 = {cond:.3g}")
    Mv = np.broadcast_to(np.asarray(M, dtype=float), (c,)).copy() if np.ndim(M) == 0 else \
        np.asarray(M, dtype=float).reshape(-1)
    if Mv.size != c or not np.all(np.isfinite(Mv)) or np.any(Mv <= 0):
        raise InputError("M", f"{c} positive finite actuator bounds (or one for all)", M)
    if weights is None:
        if omega is None:
            raise InputError("weights", "weights a_r, or the frequencies for (5.18, 5.19)")
        a = modal_weights(omega)
        if a.size != c:
            raise InputError("omega", f"{c} frequencies (one per controlled mode)", a.size)
    else:
        a = np.asarray(weights, dtype=float).reshape(-1)
        if a.size != c or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise InputError("weights", f"{c} non-negative weights a_r (5.17)", weights)
        if abs(a.sum() - 1.0) > 1e-12:
            raise InputError("weights", "weights that sum to 1 (5.17)", float(a.sum()))
    Cinv = np.linalg.inv(C)
    n1 = float(np.abs(C).sum(axis=0).max())
    n1i = float(np.abs(Cinv).sum(axis=0).max())
    total = float(Mv.sum() / n1i)
    return ModalBounds(C=C.copy(), M=Mv, weights=a, norm1_C=n1, norm1_Cinv=n1i,
                       cond1=n1 * n1i, total=total, Nhat=a * total,
                       sum_bound=float(Mv.sum()), report_sum_bound=float(Mv.sum() / (n1 * n1i)))
