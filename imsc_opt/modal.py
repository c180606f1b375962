"""Modal analysis (report Ch. II.2, eqs. 2.62-2.69, and the symmetry of Ch. IV, 4.3-4.4).

Solves ``K q = w^2 M q`` for the lowest modes, mass-normalised so that ``U^T M U = I`` and
``U^T K U = Lambda`` (2.63-2.65).  Rigid-body modes (zero frequencies) are detected,
their frequencies set to exactly 0 and their subspace M-orthonormalised.  Within every
cluster of equal frequencies the modes are rotated to diagonalise the mirror operator, so
that each mode is purely symmetric ("S") or antisymmetric ("A") about the centre line
``x = 0`` whenever the structure is.

The canonical basis
-------------------
Inside a degenerate eigenspace (the rigid-body modes of a free structure, the two bending
planes of a symmetric beam) any orthonormal basis is as good as another to the
eigenproblem, and LAPACK's choice changes with the thread count and the order of the
DOFs.  IMSC's modal problems (``C = U_C^T B``, the bounds 5.23, ``J_imsc``) depend on it.
So every cluster (after the mirror split, inside each symmetry class) is given the basis
of :func:`canonical_basis`, which depends on the eigenspace only: the first mode is the
one with the largest amplitude at the DOF where the eigenspace moves most, the next is the
mode of the rest of the eigenspace with the largest amplitude at the DOF where the rest
moves most (it is zero at the first DOF), and so on, each with a positive entry at its
DOF.  Translations are preferred to rotations (a rotation's amplitude is in other units),
and DOFs whose amplitudes tie within :data:`BASIS_TIE_RTOL` are taken in the order of their
(node, DOF type).  A single mode is the same rule's special case: its sign makes its
largest translation (the first such node on a tie) positive.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from imsc_opt.errors import InputError, SolverError
from imsc_opt.results import Result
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

#: Relative tolerance within which two DOFs' amplitudes in an eigenspace count as equal
#: (:func:`canonical_basis`): the DOF first in (node, DOF type) order is then taken.  The
#: amplitudes of a computed eigenspace carry ~1e-13 of round-off and those of a modal file
#: (an ``.op2`` stores float32) ~1e-7; 1e-6 is above both, so round-off never decides a
#: tie, and far below the differences between DOFs that do not tie by symmetry.
BASIS_TIE_RTOL = 1e-6

#: A DOF kind whose amplitude left in the eigenspace is below this fraction of the kind's
#: largest amplitude over all computed modes does not move in it (:func:`canonical_basis`).
BASIS_FLOOR = 1e-6


@dataclass(frozen=True, repr=False)
class ModalModel(Result):
    """The lowest modes of a structure.

    Attributes
    ----------
    frequencies : ndarray, shape (n_modes,)
        Natural frequencies ``w_r`` (rad/s), ascending; exactly 0 for rigid-body modes.
    shapes : ndarray, shape (n_dof, n_modes)
        Mass-normalised mode shapes ``U`` (2.63), in the canonical basis of every
        degenerate eigenspace and with the canonical sign (module docstring).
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

    _summary = (("n_modes", "n_modes", ""), ("frequencies", "frequencies", "rad/s"),
                ("n_rigid", "n_rigid", ""), ("n_dof", "n_dof", ""), ("method", "method", ""))
    _table = "columns"
    _skip = ("dof_map",)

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
    order, kind = dof_kinds(structure.dof_map, n)
    scales = kind_scales(U, kind)
    scores = np.full(n_modes, np.nan)
    for sl in _cluster_slices(lam, cluster_tol):
        Uc = U[:, sl]
        if Uc.shape[1] > 1:
            G = Uc.T @ (Ms @ Uc)
            Uc = Uc @ _inv_sqrt(G)  # M-orthonormalise the cluster (Loewdin)
            lam[sl] = lam[sl].mean()  # one frequency: the solver's order means nothing here
        groups = [np.arange(Uc.shape[1])]
        if mirror is not None:
            perm, sign = mirror
            S = Uc.T @ (Ms @ (sign[:, None] * Uc[perm]))
            s, V = np.linalg.eigh(0.5 * (S + S.T))
            idx = np.argsort(-s)
            Uc, s = Uc @ V[:, idx], s[idx]
            scores[sl] = s
            groups = [np.flatnonzero(s > 0), np.flatnonzero(s <= 0)]
        for g in groups:  # each symmetry class of the cluster in its canonical basis
            if g.size:
                Uc[:, g] = canonical_basis(Uc[:, g], order, kind, scales)
        U[:, sl] = Uc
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


def canonical_basis(shapes: np.ndarray, order: np.ndarray, kind: np.ndarray,
                    kind_scale: np.ndarray) -> np.ndarray:
    """The canonical orthonormal basis of the eigenspace spanned by ``shapes``.

    A pivoted Gram-Schmidt on the rows of the shapes (module docstring): step ``i`` picks
    the DOF ``d_i`` whose row, with the directions already chosen removed, is longest
    (translations before rotations; ties within :data:`BASIS_TIE_RTOL` to the smallest
    ``order``), and the new mode is the eigenspace's motion that is largest there.  The
    result ``V = shapes @ Q`` (``Q`` orthogonal) has ``V[d_i, i] > 0`` and
    ``V[d_i, j] = 0`` for ``j > i``, and depends on the span of ``shapes`` only, not on
    the basis given, so every eigensolver, thread count and DOF order gives the same modes.

    Parameters
    ----------
    shapes : ndarray, shape (n_dof, k)
        An orthonormal basis (in the mass metric, 2.63) of one eigenspace.
    order : ndarray of int, shape (n_dof,)
        Rank of each DOF in the canonical DOF order (by node, then DOF type).
    kind : ndarray of int, shape (n_dof,)
        0 for a translation, 1 for a rotation, 2 for a scalar point: lower kinds are
        pivoted first.
    kind_scale : ndarray, shape (3,)
        Largest row norm of each kind over all computed modes (:data:`BASIS_FLOOR`).

    Returns
    -------
    ndarray, shape (n_dof, k)
    """
    R = np.array(shapes, dtype=float)
    k = R.shape[1]
    Q = np.zeros((k, k))
    for i in range(k):
        norm = np.linalg.norm(R, axis=1)
        moves = norm > BASIS_FLOOR * kind_scale[kind]
        if not moves.any():
            raise SolverError(f"an eigenspace of {k} modes has rank {i}: its mode shapes are "
                              "not independent")
        cand = moves & (kind == kind[moves].min())
        top = norm[cand].max()
        ties = np.flatnonzero(cand & (norm >= (1.0 - BASIS_TIE_RTOL) * top))
        d = ties[np.argmin(order[ties])]
        v = R[d] / norm[d]
        Q[:, i] = v
        R -= np.outer(R @ v, v)
    return np.asarray(shapes, dtype=float) @ Q


def dof_kinds(dof_map: DofMap | None, n_dof: int) -> tuple[np.ndarray, np.ndarray]:
    """``(order, kind)`` of :func:`canonical_basis` for a structure's DOFs: ranked by
    (node number, DOF type), ``w`` a translation, ``theta_x``, ``theta_y`` rotations; by
    index, all translations, without a DOF map."""
    if dof_map is None:
        return np.arange(n_dof), np.zeros(n_dof, dtype=int)
    nodes = np.asarray(dof_map.node_ids)[dof_map.dof_node]
    order = np.empty(n_dof, dtype=int)
    order[np.lexsort((dof_map.dof_type, nodes))] = np.arange(n_dof)
    return order, np.where(dof_map.dof_type == DOF_W, 0, 1)


def kind_scales(shapes: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """Largest row norm of each DOF kind over ``shapes`` (:func:`canonical_basis`)."""
    norm = np.linalg.norm(shapes, axis=1)
    return np.array([norm[kind == t].max() if np.any(kind == t) else 0.0 for t in range(3)])


def _inv_sqrt(G: np.ndarray) -> np.ndarray:
    s, V = np.linalg.eigh(0.5 * (G + G.T))
    return V @ np.diag(1.0 / np.sqrt(s)) @ V.T


@dataclass(frozen=True)
class ModalState:
    """Modal initial state ``xi(0), xi'(0)`` of every computed mode (2.66).

    Attributes
    ----------
    displacement, velocity : ndarray, shape (n_modes,)
        ``xi_r(0) = u_r^T M q(0)`` and ``xi_r'(0) = u_r^T M q'(0)``; an entry of at most
        :data:`ROUNDOFF_RTOL` of the largest is round-off of a mode at rest, set to 0.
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


#: A modal initial displacement (or velocity) at most this fraction of the largest among
#: the computed modes is round-off of a mode at rest and is set to exactly 0
#: (:func:`at_rest_below_roundoff`).  An impulse on a nodal line of a mode gives
#: ``xi'(0) = I u_r[d]`` of ~1e-12 of the others (the eigenvector's round-off); left in,
#: such a mode is a real modal problem to IMSC and its bound (5.23) can set the printed peak
#: force, or not, by the sign of the round-off.  A mode excited at 1e-9 of the largest
#: changes no fuel by more than ~1e-9 of the total.
ROUNDOFF_RTOL = 1e-9


def at_rest_below_roundoff(values: np.ndarray) -> np.ndarray:
    """``values`` with every entry of at most :data:`ROUNDOFF_RTOL` times the largest
    magnitude set to 0 (all of them kept when the largest is 0)."""
    v = np.array(values, dtype=float)
    top = float(np.max(np.abs(v))) if v.size else 0.0
    v[np.abs(v) <= ROUNDOFF_RTOL * top] = 0.0
    return v


def _modal_state(modal: ModalModel, xi0: np.ndarray, xid0: np.ndarray) -> ModalState:
    """The modal state of 2.66, round-off excitations at rest (:data:`ROUNDOFF_RTOL`)."""
    w = modal.frequencies
    xi0, xid0 = at_rest_below_roundoff(xi0), at_rest_below_roundoff(xid0)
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
