"""The mode participation matrix ``C = U_C^T B`` (4.9), its numerical rank, the actuator
forces ``F = C^-1 N`` (2.75) and the spillover into the residual modes (2.76).

The rank is judged on the column-equilibrated ``C`` with ``RANK_RTOL``; the argument for
the threshold is in :mod:`imsc_opt.actuators`.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.actuators.parsing import format_actuators
from imsc_opt.errors import InputError, SolverError
from imsc_opt.modal import ModalModel

#: relative threshold on the singular values of the column-equilibrated ``C`` (module doc)
RANK_RTOL = 1e-9


def _check_c(modal: ModalModel, c, name: str = "c") -> int:
    if not (isinstance(c, (int, np.integer)) and not isinstance(c, bool)
            and 1 <= c <= modal.n_modes):
        raise InputError(name, f"a number of controlled modes from 1 to the {modal.n_modes} "
                               "modes computed", c)
    return int(c)


def participation_matrix(modal: ModalModel, B: np.ndarray, c: int) -> np.ndarray:
    """Mode participation matrix ``C = U_C^T B`` (4.9).

    Parameters
    ----------
    modal : ModalModel
        Mass-normalised modes ``U`` (2.63).
    B : ndarray, shape (n_dof, m)
        Placement matrix (4.8).
    c : int
        Number of controlled modes (the lowest ``c``).

    Returns
    -------
    ndarray, shape (c, m)
        Row ``r`` is mode ``r`` sampled at the actuated DOFs.
    """
    c = _check_c(modal, c)
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != modal.n_dof:
        raise InputError("B", f"a placement matrix with {modal.n_dof} rows (n_dof)",
                         f"shape {B.shape}")
    return modal.shapes[:, :c].T @ B


def _singular_values(C: np.ndarray) -> np.ndarray:
    """Singular values (batched); LAPACK's non-convergence is a :class:`SolverError`."""
    try:
        sv = np.linalg.svd(C, compute_uv=False)
    except np.linalg.LinAlgError as exc:
        raise SolverError(f"singular values of C = U_C^T B: {exc}") from exc
    if not np.all(np.isfinite(sv)):
        raise SolverError("singular values of C = U_C^T B are not finite")
    return sv


def _relative_singular_values(C: np.ndarray) -> np.ndarray:
    """Singular values of the column-equilibrated ``C``, over the largest (batched)."""
    norms = np.linalg.norm(C, axis=-2, keepdims=True)
    Cn = C / np.where(norms > 0, norms, 1.0)
    sv = _singular_values(Cn)
    top = sv[..., :1]
    return sv / np.where(top > 0, top, 1.0)


def numerical_rank(C: np.ndarray, rtol: float = RANK_RTOL) -> int:
    """Numerical rank of ``C`` judged on its column-equilibrated form (module doc)."""
    C = np.asarray(C, dtype=float)
    if C.size == 0:
        return 0
    if not np.any(C):
        return 0
    return int(np.sum(_relative_singular_values(C) > rtol))


def actuator_forces(C: np.ndarray, N: np.ndarray, actuators=None,
                    rtol: float = RANK_RTOL) -> np.ndarray:
    """Actuator forces from modal controls, ``F = C^-1 N_C`` (2.75).

    Parameters
    ----------
    C : ndarray, shape (c, c)
        Mode participation matrix ``U_C^T B`` (4.9).
    N : ndarray, shape (c,) or (c, n_t)
        Modal controls of the controlled modes, one column per time sample.
    actuators : sequence of (i, j, k), optional
        The set behind ``C``, named in the error when ``C`` is singular.
    rtol : float
        Rank threshold (module doc).

    Returns
    -------
    ndarray, shape of ``N``
        Forces (lbf) or torques (lbf in) of the actuators; computed by one LU solve for
        all samples.

    Raises
    ------
    InputError
        If ``C`` is singular (the set cannot realise independent modal controls) or the
        shapes do not match.
    """
    C = np.asarray(C, dtype=float)
    N = np.asarray(N, dtype=float)
    if C.ndim != 2 or C.shape[0] != C.shape[1]:
        raise InputError("C", "a square mode participation matrix (c x c)", f"shape {C.shape}")
    c = C.shape[0]
    if N.ndim not in (1, 2) or N.shape[0] != c:
        raise InputError("N", f"modal controls of shape ({c},) or ({c}, n_t)", f"shape {N.shape}")
    if numerical_rank(C, rtol) < c:
        what = format_actuators(actuators) if actuators is not None else "the actuator set"
        raise InputError("actuators", "a set whose mode participation matrix C = U_C^T B "
                                      "(4.9) is regular, so that F = C^-1 N (2.75) exists; "
                                      "C is singular for", what)
    return np.linalg.solve(C, N)


def residual_shapes(modal: ModalModel, c: int) -> np.ndarray:
    """``U_R``: the computed modes beyond the ``c`` controlled ones (2.70-2.72)."""
    c = _check_c(modal, c)
    return modal.shapes[:, c:]


def spillover(U_R: np.ndarray, B: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Control spillover into the residual modes, ``N_R = U_R^T B F`` (2.76).

    Parameters
    ----------
    U_R : ndarray, shape (n_dof, n_r)
        Residual (uncontrolled) mode shapes, e.g. :func:`residual_shapes`.
    B : ndarray, shape (n_dof, m)
        Placement matrix (4.8).
    F : ndarray, shape (m,) or (m, n_t)
        Actuator forces, e.g. from :func:`actuator_forces`.

    Returns
    -------
    ndarray, shape (n_r,) or (n_r, n_t)
        Modal forces the actuators exert on the residual modes.
    """
    U_R, B, F = (np.asarray(a, dtype=float) for a in (U_R, B, F))
    if U_R.ndim != 2 or B.ndim != 2 or U_R.shape[0] != B.shape[0]:
        raise InputError("U_R", f"residual shapes with {B.shape[0] if B.ndim == 2 else '?'} "
                                "rows (n_dof, as B)", f"shape {U_R.shape}")
    if F.ndim not in (1, 2) or F.shape[0] != B.shape[1]:
        raise InputError("F", f"actuator forces of shape ({B.shape[1]},) or "
                              f"({B.shape[1]}, n_t)", f"shape {F.shape}")
    return (U_R.T @ B) @ F
