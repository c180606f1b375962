"""Modal analysis (report Ch. II.2, eqs. 2.62-2.69, and the symmetry of Ch. IV, 4.3-4.4).

Solves ``K q = w^2 M q`` for the lowest modes, mass-normalised so that ``U^T M U = I`` and
``U^T K U = Lambda`` (2.63-2.65).  Rigid-body modes (zero frequencies) are detected,
their frequencies set to exactly 0 and their subspace M-orthonormalised.  Within every
cluster of equal frequencies the modes are rotated to diagonalise the mirror operator, so
that each mode is purely symmetric ("S") or antisymmetric ("A") about the centre line
``x = 0`` whenever the structure is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from imsc_opt.errors import InputError, SolverError
from imsc_opt.structure.model import DOF_W, DofMap, Structure

#: size above which the sparse shift-invert Lanczos solver is used by default
DENSE_LIMIT = 1500

#: Largest ``|U^T M U - I|`` and ``|U^T K U - Lambda| / max(w_max^2, 1)`` accepted from the
#: eigensolver before anything is printed (otherwise SolverError, exit 3).  LAPACK and
#: ARPACK deliver ~1e-15 and ~1e-12 here (the verification campaign checks 1e-10); this
#: guard only catches a solver that returned garbage (NaN, non-converged or wrong
#: vectors), six orders above what a converged solver gives and far below the O(1) of a
#: wrong vector; the precision statement is the campaign's 1e-10 check, not this guard.
EIGEN_GUARD = 1e-6


@dataclass(frozen=True)
class ModalModel:
    """The lowest modes of a structure.

    Attributes
    ----------
    frequencies : ndarray, shape (n_modes,)
        Natural frequencies ``w_r`` (rad/s), ascending; exactly 0 for rigid-body modes.
    shapes : ndarray, shape (n_dof, n_modes)
        Mass-normalised mode shapes ``U`` (2.63); each scaled so its largest entry is > 0.
    symmetry : tuple of str
        "S" (4.3), "A" (4.4), or "?" where a mode is neither (no mirror map, or an
        unsymmetric structure).
    symmetry_score : ndarray, shape (n_modes,)
        ``u^T M P u`` with ``P`` the mirror operator: +1 symmetric, -1 antisymmetric,
        measured on the solver's modes before they are projected onto their class.
    orthonormality_error : float
        ``max |U^T M U - I|``, measured.
    stiffness_error : float
        ``max |U^T K U - Lambda| / max(w_max^2, 1)``, measured.
    n_rigid : int
        Number of rigid-body modes among those computed.
    n_dof : int
        Size of the structural model.
    method : str
        "dense" (LAPACK ``eigh``) or "lanczos" (ARPACK shift-invert ``eigsh``).
    dof_map : DofMap or None
        The structure's DOF map (for node lookups).
    """

    frequencies: np.ndarray
    shapes: np.ndarray
    symmetry: tuple
    symmetry_score: np.ndarray
    orthonormality_error: float
    stiffness_error: float
    n_rigid: int
    n_dof: int
    method: str
    dof_map: DofMap | None = None

    @property
    def n_modes(self) -> int:
        return int(self.frequencies.size)


def _check_matrices(M, K, n_modes: int) -> None:
    for name, A in (("M", M), ("K", K)):
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise InputError(name, "a square matrix", f"shape {A.shape}")
    if M.shape != K.shape:
        raise InputError("K", f"the shape of M {M.shape}", f"shape {K.shape}")
    n = M.shape[0]
    if not (isinstance(n_modes, (int, np.integer)) and 1 <= n_modes <= n):
        raise InputError("n_modes", f"a whole number from 1 to n_dof = {n}", n_modes)


def _cluster_slices(lam: np.ndarray, rtol: float) -> list[slice]:
    scale = max(float(np.max(np.abs(lam))), 1.0)
    out, start = [], 0
    for k in range(1, lam.size + 1):
        if k == lam.size or lam[k] - lam[k - 1] > rtol * max(abs(lam[k]), 1e-3 * scale):
            out.append(slice(start, k))
            start = k
    return out


def modal_analysis(structure: Structure, n_modes: int = 12, method: str = "auto",
                   rigid_tol: float = 1e-8, cluster_tol: float = 1e-7) -> ModalModel:
    """Lowest modes of ``K q = w^2 M q`` (2.62), mass-normalised (2.63-2.65).

    Parameters
    ----------
    structure : Structure
        ``M`` symmetric positive definite, ``K`` symmetric positive semi-definite.
    n_modes : int
        How many of the lowest modes to compute.
    method : {"auto", "dense", "lanczos"}
        ``"auto"``: dense below :data:`DENSE_LIMIT` DOF, shift-invert Lanczos above.
    rigid_tol : float
        An eigenvalue below ``rigid_tol * trace(K)/trace(M)`` is a rigid-body mode.
    cluster_tol : float
        Relative gap below which eigenvalues count as repeated (for the symmetry rotation
        and the M-orthonormalisation of the cluster).

    Returns
    -------
    ModalModel
    """
    M, K = structure.M, structure.K
    _check_matrices(M, K, n_modes)
    n = M.shape[0]
    if method == "auto":
        method = "dense" if n <= DENSE_LIMIT or n_modes > n // 2 else "lanczos"
    if method not in ("dense", "lanczos"):
        raise InputError("method", "'auto', 'dense' or 'lanczos'", method)
    Ms = sp.csr_matrix(M)
    Ks = sp.csr_matrix(K)
    scale = float(Ks.diagonal().sum() / Ms.diagonal().sum())
    try:
        if method == "dense":
            lam, U = sla.eigh(Ks.toarray(), Ms.toarray(), subset_by_index=[0, n_modes - 1])
        else:
            sigma = -1e-6 * scale
            # a fixed start vector makes the result reproducible run to run
            lam, U = spla.eigsh(Ks.tocsc(), k=n_modes, M=Ms.tocsc(), sigma=sigma,
                                which="LM", v0=np.ones(n))
    except (np.linalg.LinAlgError, spla.ArpackError, RuntimeError) as exc:
        # ArpackNoConvergence is an ArpackError; SuperLU's factorisation raises RuntimeError
        raise SolverError(f"eigensolver ({method}) failed on K q = w^2 M q: "
                          f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                          ) from exc
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(U))):
        raise SolverError(f"eigensolver ({method}) returned non-finite eigenpairs")
    order = np.argsort(lam)
    lam, U = lam[order], U[:, order]
    rigid = lam < rigid_tol * scale
    if np.any(lam < -rigid_tol * scale):
        raise InputError("K", "a positive semi-definite stiffness matrix",
                         f"eigenvalue {lam.min():.3e}")
    lam = np.where(rigid, 0.0, lam)

    mirror = structure.dof_map.mirror_permutation() if structure.dof_map is not None else None
    scores = np.full(n_modes, np.nan)
    for sl in _cluster_slices(lam, cluster_tol):
        Uc = U[:, sl]
        G = Uc.T @ (Ms @ Uc)
        Uc = Uc @ _inv_sqrt(G)  # M-orthonormalise the cluster (Loewdin)
        if mirror is not None:
            perm, sign = mirror
            S = Uc.T @ (Ms @ (sign[:, None] * Uc[perm]))
            s, V = np.linalg.eigh(0.5 * (S + S.T))
            idx = np.argsort(-s)
            Uc, s = Uc @ V[:, idx], s[idx]
            scores[sl] = s
        U[:, sl] = Uc
    # deterministic sign: largest-magnitude entry positive
    piv = np.argmax(np.abs(U), axis=0)
    U = U * np.sign(U[piv, np.arange(n_modes)])
    if mirror is not None:
        perm, sign = mirror
        scores = np.einsum("ir,ir->r", U, Ms @ (sign[:, None] * U[perm]))
    symmetry = tuple("S" if s > 1 - 1e-6 else "A" if s < -1 + 1e-6 else "?" for s in scores)
    if mirror is not None:
        # project each pure mode onto its exact class (the solver leaves ~1e-11 of the other
        # class) and re-normalise; symmetry_score keeps the unprojected, measured purity
        for r, cls in enumerate(symmetry):
            if cls != "?":
                u = 0.5 * (U[:, r] + (1.0 if cls == "S" else -1.0) * sign * U[perm, r])
                U[:, r] = u / np.sqrt(u @ (Ms @ u))
    orth = float(np.max(np.abs(U.T @ (Ms @ U) - np.eye(n_modes))))
    stiff = float(np.max(np.abs(U.T @ (Ks @ U) - np.diag(lam))) / max(lam.max(), 1.0))
    if not (orth <= EIGEN_GUARD and stiff <= EIGEN_GUARD):  # also catches NaN
        raise SolverError(f"eigensolver ({method}) returned modes that are not eigenpairs: "
                          f"|U^T M U - I| = {orth:.2e}, |U^T K U - Lambda|/w_max^2 = "
                          f"{stiff:.2e} (guard {EIGEN_GUARD:g})")
    return ModalModel(frequencies=np.sqrt(lam), shapes=U, symmetry=symmetry,
                      symmetry_score=scores, orthonormality_error=orth,
                      stiffness_error=stiff, n_rigid=int(rigid.sum()), n_dof=n,
                      method=method, dof_map=structure.dof_map)


def _inv_sqrt(G: np.ndarray) -> np.ndarray:
    s, V = np.linalg.eigh(0.5 * (G + G.T))
    return V @ np.diag(1.0 / np.sqrt(s)) @ V.T


@dataclass(frozen=True)
class ModalState:
    """Modal initial state ``xi(0), xi'(0)`` of every computed mode (2.66).

    Attributes
    ----------
    displacement, velocity : ndarray, shape (n_modes,)
        ``xi_r(0) = u_r^T M q(0)`` and ``xi_r'(0) = u_r^T M q'(0)``.
    amplitude : ndarray, shape (n_modes,)
        ``r0 = sqrt(xi0^2 + (xi0'/w)^2)`` (the r0 of Table 6.2, eq. 5.97); NaN for
        rigid-body modes, whose free motion is unbounded.
    participation : ndarray, shape (n_modes,)
        Share of the initial energy ``(xi0'^2 + w^2 xi0^2)/2`` carried by each mode
        (sums to 1 over the computed modes): the mode participation factors of Fig. 6.3.
    """

    displacement: np.ndarray
    velocity: np.ndarray
    amplitude: np.ndarray
    participation: np.ndarray


def _modal_state(modal: ModalModel, xi0: np.ndarray, xid0: np.ndarray) -> ModalState:
    w = modal.frequencies
    with np.errstate(divide="ignore", invalid="ignore"):
        amp = np.where(w > 0, np.hypot(xi0, xid0 / np.where(w > 0, w, 1.0)), np.nan)
    energy = 0.5 * (xid0**2 + (w * xi0) ** 2)
    total = energy.sum()
    part = energy / total if total > 0 else np.zeros_like(energy)
    return ModalState(displacement=xi0, velocity=xid0, amplitude=amp, participation=part)


def initial_state(modal: ModalModel, structure: Structure, displacement=None,
                  velocity=None) -> ModalState:
    """Modal initial state from nodal initial displacement and velocity vectors (2.66)."""
    n = structure.n_dof
    vecs = []
    for name, v in (("displacement", displacement), ("velocity", velocity)):
        v = np.zeros(n) if v is None else np.asarray(v, dtype=float)
        if v.shape != (n,):
            raise InputError(name, f"a vector of length n_dof = {n}", f"shape {v.shape}")
        if not np.all(np.isfinite(v)):
            raise InputError(name, "finite values", "NaN or inf")
        vecs.append(modal.shapes.T @ (structure.M @ v))
    return _modal_state(modal, *vecs)


def impulse_state(modal: ModalModel, structure: Structure, node: int, dof_type: int = DOF_W,
                  magnitude: float = 1.0) -> ModalState:
    """Modal initial state after an impulse at a node (Ch. VI: a force impulse at node 8).

    An impulse ``I`` on DOF ``d`` gives ``q'(0+) = M^-1 I e_d``, hence
    ``xi_r'(0) = u_r^T M q'(0) = I u_r[d]`` and ``xi_r(0) = 0``.

    Parameters
    ----------
    node : int
        Node number (the report's numbering).
    dof_type : int
        1 = force along z (default), 2 or 3 = torque impulse about x or y.
    magnitude : float
        Impulse (lbf s, or lbf in s for a torque).
    """
    if structure.dof_map is None:
        raise InputError("node", "a structure with a DOF map (this model has none)", node)
    try:
        d = structure.dof_map.dof_index(node, dof_type)
    except KeyError as exc:
        raise InputError("node", f"a node of the model with a DOF of type {dof_type}",
                         node) from exc
    if not np.isfinite(magnitude):
        raise InputError("magnitude", "a finite impulse", magnitude)
    xid0 = magnitude * modal.shapes[d, :]
    return _modal_state(modal, np.zeros(modal.n_modes), xid0)
