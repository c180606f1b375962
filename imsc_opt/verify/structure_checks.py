"""Checks of the structural model and its modal analysis (report Ch. II).

Tolerances: the 45-DOF problems are solved by LAPACK in double precision, so identities
that hold exactly in exact arithmetic (symmetry, mass-orthonormality) are met to a few
hundred ulps; 1e-10 leaves room for larger models without hiding a real defect, which
would show as O(1) errors.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from imsc_opt.verify.result import check, not_applicable


def mass_orthonormality(ctx):
    """``U^T M U = I`` (2.65), measured max-abs error, recomputed here from the
    structure's ``M`` and the returned shapes (not the modal solver's own figure).

    Tolerance 1e-10: LAPACK's ``eigh`` on the 45-DOF pencil plus the Loewdin
    re-orthonormalisation leave a few hundred ulps (measured 7e-16)."""
    s, m = ctx.structure, ctx.modal
    U = m.shapes
    err = float(np.max(np.abs(U.T @ (s.M @ U) - np.eye(U.shape[1]))))
    return check("modal.mass_orthonormality", err, 1e-10,
                 f"max |U^T M U - I| over the {U.shape[1]} computed modes")


def stiffness_diagonalisation(ctx):
    """``U^T K U = Lambda`` (2.65), relative to the largest eigenvalue, recomputed here
    from the structure's ``K`` and the returned shapes and frequencies.

    Tolerance 1e-10 relative to ``w_max^2``: a backward-stable solver gives
    ``~n eps ||K||`` (measured 8e-13 with ``||K|| / w_max^2 ~ 1e2``)."""
    s, m = ctx.structure, ctx.modal
    U, lam = m.shapes, m.frequencies**2
    err = float(np.max(np.abs(U.T @ (s.K @ U) - np.diag(lam))) / max(lam.max(), 1.0))
    return check("modal.stiffness_diagonal", err, 1e-10,
                 "max |U^T K U - Lambda| / w_max^2")


def eigen_residual(ctx):
    """Normwise backward error of every eigenpair of (2.62).

    ``||K u - w^2 M u|| / ((||K|| + w^2 ||M||) ||u||)`` (1-norms of the matrices): the
    relative perturbation of the matrices for which the pair is exact.  A backward-stable
    solver gives a few ulps; 1e-12 allows for ARPACK on large models.
    """
    s, m = ctx.structure, ctx.modal
    U, w2 = m.shapes, m.frequencies**2
    R = s.K @ U - (s.M @ U) * w2
    nK, nM = spla.norm(s.K, 1), spla.norm(s.M, 1)
    err = np.linalg.norm(R, 1, axis=0) / ((nK + w2 * nM) * np.linalg.norm(U, 1, axis=0))
    return check("modal.eigen_backward_error", float(err.max()), 1e-12,
                 "max ||K u - w^2 M u|| / ((||K|| + w^2 ||M||) ||u||)")


def dense_vs_lanczos(ctx):
    """Eigenvalues from the dense solver and from shift-invert Lanczos agree.

    Two different algorithms (LAPACK ``eigh`` and ARPACK ``eigsh``) on the same matrices;
    compared on ``w^2`` relative to the largest computed one, so that rigid-body modes
    (``w^2`` at round-off, ~1e-12 of the scale) are judged on the same footing.  The
    shift-invert solves with ``K - sigma M`` (``sigma`` = -1e-6 of ``trace K/trace M``)
    are conditioned like ``w^2_max(K)/|sigma|`` ~ 1e8 on a free lattice, which bounds the
    attainable agreement near 1e-8 (measured 1e-10 with the default start vector, up to
    3e-9 with random ones); tolerance 1e-8.
    """
    s = ctx.structure
    k = min(ctx.case.n_modes, s.n_dof - 2)
    if k < 1:  # ARPACK computes at most n - 2 eigenpairs of an n-DOF problem
        return not_applicable("modal.dense_vs_lanczos", f"a model of {s.n_dof} DOF (the "
                              "Lanczos solver needs at least 3)")
    sigma = -1e-6 * float(s.K.diagonal().sum() / s.M.diagonal().sum())
    lam = np.sort(spla.eigsh(s.K.tocsc(), k=k, M=s.M.tocsc(), sigma=sigma, which="LM",
                             tol=1e-14, v0=np.ones(s.n_dof))[0])
    lam_d = ctx.modal.frequencies[:k] ** 2
    ref = max(float(lam_d.max()), 1.0)
    err = float(np.max(np.abs(lam - lam_d)) / ref)
    return check("modal.dense_vs_lanczos", err, 1e-8,
                 f"max |w^2_lanczos - w^2_dense| / w^2_max over {k} modes")


def symmetry_purity(ctx):
    """Every mode is purely symmetric or antisymmetric (4.3, 4.4) about ``x = 0``.

    Measured on the solver's modes *before* :func:`~imsc_opt.modal.modal_analysis`
    projects them onto their class (``symmetry_score``), so the projection cannot make it
    pass.  ``1 - |u^T M P u| = |d|^2 / 2`` for an M-normalised mode with a part ``d`` of
    the other class, so the tolerance 1e-8 admits ``|d| <= 1.4e-4``: the eigensolver
    leaves ~1e-11 (a cluster of near-equal frequencies more), a model that is not
    mirror-symmetric gives ``|d| = O(1e-1)``, i.e. an error of O(1e-2)."""
    if ctx.case.is_modal:  # modes given at a few DOFs: no M, no node map to mirror
        return not_applicable("modal.symmetry_purity", "a modal case gives mode shapes at "
                              "its DOFs only, without the mass matrix and node coordinates "
                              "the mirror x -> -x needs")
    dm = ctx.structure.dof_map
    if dm is None or not np.any(np.isfinite(dm.coords)):
        return not_applicable("modal.symmetry_purity", "the model has no node coordinates "
                              "to mirror")
    sc = ctx.modal.symmetry_score
    err = float(np.max(1.0 - np.abs(sc))) if np.all(np.isfinite(sc)) else float("nan")
    return check("modal.symmetry_purity", err, 1e-8,
                 "max (1 - |u^T M P u|), P the mirror x -> -x")


def matrix_symmetry(ctx):
    """``M`` and ``K`` are symmetric (2.60).

    Tolerance 1e-14 relative (Frobenius): the assembly adds each element matrix and its
    transpose entries in different orders, a few ulps; an unsymmetric element term is an
    O(1e-3) or larger difference."""
    s = ctx.structure
    err = max(spla.norm(s.M - s.M.T) / spla.norm(s.M), spla.norm(s.K - s.K.T) / spla.norm(s.K))
    return check("structure.symmetric_matrices", float(err), 1e-14, "||A - A^T|| / ||A||")


#: the name groups of these checks (``[checks] run`` of a case file selects by group)
GROUPS = ("structure", "modal")
CHECKS = [matrix_symmetry, mass_orthonormality, stiffness_diagonalisation, eigen_residual,
          dense_vs_lanczos, symmetry_purity]
