"""How much IMSC's fuel depends on the basis of a repeated frequency.

Inside a degenerate eigenspace (the rigid-body modes of a free structure, the two bending
planes of a symmetric beam) any orthonormal basis is a valid set of modes, and IMSC treats
each mode on its own: the mode participation matrix ``C = U_C^T B`` (4.9), the modal
bounds ``Nhat_r`` (5.23) with their weights (5.18)-(5.19), the modal plans and so
``J_imsc`` all change with the basis, while the coupled optimum does not.  The toolkit
fixes one basis by a stated rule (:func:`imsc_opt.modal.canonical_basis`); this module
measures what the choice is worth.

A rotation ``Q`` of the modes of one eigenspace (``U' = U Q``) rotates their rows of ``C``
and of the modal initial state: ``C' = Q^T C``, ``x0' = Q^T x0`` (2.66).  For each
degenerate eigenspace of the controlled modes, ``J_imsc`` of the closed-form design at the
case's horizon is evaluated on a grid of rotations (one angle for a pair, three Givens
angles for a triple) and refined locally from the best and the worst grid points.  The
minimum and maximum found are fuels of real designs (each one a full closed-form IMSC
design in that basis, with its own checks), so the true range over all bases contains
them; a sampled search does not prove that no basis does better, and the result says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize as so

from imsc_opt.errors import InputError
from imsc_opt.minfuel.synthesis import design_modes

#: largest eigenspace searched (its rotations have k (k - 1) / 2 angles)
MAX_DIMENSION = 3

#: grid points per angle: 90 for a pair (2 degrees apart over [0, pi)), 8 per angle for
#: a triple (512 rotations; a design takes ~6 ms on the lattice, ~80 ms on the beam)
GRID = {2: 90, 3: 8}


@dataclass(frozen=True)
class BasisRange:
    """``J_imsc`` over the bases of one degenerate eigenspace of the controlled modes.

    Attributes
    ----------
    modes : tuple of int
        The eigenspace's modes (1-based, as printed).
    frequency : float
        Their common frequency (rad/s).
    J_canonical : float
        ``J_imsc`` in the canonical basis (the toolkit's answer).
    J_min, J_max : float or None
        Smallest and largest ``J_imsc`` found over the rotations tried (None when not
        computed, see ``message``).
    rotation_min : ndarray, shape (k, k), or None
        ``Q`` attaining ``J_min``: the modes ``U_C Q`` relative to the canonical basis.
    angles_min : tuple of float
        Its angles (rad): one for a pair, three Givens angles for a triple.
    evaluated : int
        Rotations evaluated.
    infeasible : int
        Rotations whose IMSC design cannot arrive at the horizon (a basis changes IMSC's
        minimum time too); left out of the range.
    certified : bool
        Always False: the range is sampled, the values in it are attained.
    message : str
    """

    modes: tuple
    frequency: float
    J_canonical: float
    J_min: float | None
    J_max: float | None
    rotation_min: np.ndarray | None
    angles_min: tuple
    evaluated: int
    infeasible: int
    certified: bool
    message: str

    def to_dict(self) -> dict:
        return {"modes": list(self.modes), "frequency": self.frequency,
                "J_canonical": self.J_canonical, "J_min": self.J_min, "J_max": self.J_max,
                "rotation_min": None if self.rotation_min is None
                else self.rotation_min.tolist(),
                "angles_min": list(self.angles_min), "evaluated": self.evaluated,
                "infeasible": self.infeasible, "certified": self.certified,
                "message": self.message}


def degenerate_eigenspaces(frequencies, c: int) -> list[tuple[np.ndarray, bool]]:
    """Runs of equal frequencies (the canonical basis gives a repeated frequency one
    value) that hold a controlled mode: ``(indices, inside)``, ``inside`` False where the
    eigenspace also holds residual modes."""
    w = np.asarray(frequencies, dtype=float)
    out, start = [], 0
    for k in range(1, w.size + 1):
        if k == w.size or w[k] != w[start]:
            if k - start > 1 and start < c:
                out.append((np.arange(start, k), k <= c))
            start = k
    return out


def rotation(angles, k: int) -> np.ndarray:
    """``Q`` of a pair (one angle) or a triple (Givens rotations 12, 13, 23)."""
    def givens(i, j, a):
        G = np.eye(k)
        G[[i, j], [i, j]] = np.cos(a)
        G[i, j], G[j, i] = -np.sin(a), np.sin(a)
        return G

    if k == 2:
        return givens(0, 1, angles[0])
    return givens(0, 1, angles[0]) @ givens(0, 2, angles[1]) @ givens(1, 2, angles[2])


def basis_range(omega, x0, C, bounds, horizon: float, modes: np.ndarray,
                progress=None) -> BasisRange:
    """``J_imsc`` over rotations of the modes ``modes`` (one degenerate eigenspace).

    Parameters
    ----------
    omega, x0, C, bounds, horizon
        The controlled modes' data in the canonical basis, as
        :func:`imsc_opt.minfuel.synthesis.design_modes` takes them.
    modes : ndarray of int
        Indices (0-based) of the eigenspace among the controlled modes.
    progress : callable, optional
        ``progress(line)`` once before the search.
    """
    X, Cm = np.asarray(x0, float), np.asarray(C, float)
    k = int(modes.size)
    w = float(np.asarray(omega)[modes[0]])
    J0 = float(design_modes(omega, X, Cm, bounds, horizon).fuel)
    label = tuple(int(m) + 1 for m in modes)
    if k > MAX_DIMENSION:
        return BasisRange(label, w, J0, None, None, None, (), 0, 0, False,
                          f"not computed: an eigenspace of {k} modes (searched up to "
                          f"{MAX_DIMENSION})")
    if progress is not None:
        progress(f"J_imsc over the bases of modes {', '.join(map(str, label))} "
                 f"(w = {w:.6g} rad/s)...")
    counts = {"evaluated": 0, "infeasible": 0}

    def fuel(angles) -> float:
        Q = np.eye(X.shape[0])
        Q[np.ix_(modes, modes)] = rotation(angles, k)
        counts["evaluated"] += 1
        try:
            return float(design_modes(omega, Q.T @ X, Q.T @ Cm, bounds, horizon).fuel)
        except InputError:  # the horizon is below this basis's IMSC minimum time
            counts["infeasible"] += 1
            return np.nan

    n = GRID[k]
    axes = [np.arange(n) * np.pi / n] * (k * (k - 1) // 2)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    values = np.array([fuel(a) for a in grid])
    ok = np.isfinite(values)
    if not ok.any():
        return BasisRange(label, w, J0, None, None, None, (), counts["evaluated"],
                          counts["infeasible"], False,
                          "no rotation tried has an IMSC design at this horizon")
    found = []
    for sign in (1.0, -1.0):   # refine the smallest and the largest grid value
        start = grid[np.nanargmin(sign * values)]
        step = np.pi / n

        def f(a, sign=sign):
            v = fuel(a)
            return sign * v if np.isfinite(v) else np.inf

        if k == 2:
            r = so.minimize_scalar(lambda t, f=f: f([t]), bounds=(start[0] - step,
                                   start[0] + step), method="bounded",
                                   options={"xatol": 1e-6})
            a, v = np.array([r.x]), r.fun
        else:
            r = so.minimize(f, start, method="Nelder-Mead",
                            options={"xatol": 1e-5, "fatol": 1e-10, "maxfev": 200,
                                     "initial_simplex": start + step * np.vstack(
                                         [np.zeros(3), np.eye(3)])})
            a, v = r.x, r.fun
        g = sign * np.nanmin(sign * values)
        found.append((a, sign * v) if sign * v <= sign * g else (start, g))
    (a_min, J_min), (_, J_max) = found
    J_min, J_max = min(J_min, J0), max(J_max, J0)
    return BasisRange(label, w, J0, float(J_min), float(J_max), rotation(a_min, k),
                      tuple(float(x) for x in a_min), counts["evaluated"],
                      counts["infeasible"], False,
                      f"sampled on {grid.shape[0]} rotations and refined; the fuels are "
                      "attained, a lower one elsewhere is not excluded")


def basis_ranges(setup, bounds, horizon: float, progress=None) -> list[BasisRange]:
    """:func:`basis_range` for every degenerate eigenspace of a case's controlled modes.

    Parameters
    ----------
    setup : ControlSetup
    bounds : array_like, shape (c,)
        Actuator bounds ``M_i``.
    horizon : float
        The design's common final time.

    An eigenspace shared with residual modes is reported as not computed: rotating it
    changes which motions are controlled.
    """
    c = setup.c
    X = np.column_stack([setup.initial.displacement[:c], setup.initial.velocity[:c]])
    out = []
    for modes, inside in degenerate_eigenspaces(setup.modal.frequencies, c):
        if inside:
            out.append(basis_range(setup.omega_controlled, X, setup.C, bounds, horizon,
                                   modes, progress))
        else:
            w = float(setup.modal.frequencies[modes[0]])
            label = tuple(int(m) + 1 for m in modes)
            out.append(BasisRange(label, w, float("nan"), None, None, None, (), 0, 0, False,
                                  f"not computed: the eigenspace of modes {label} holds "
                                  f"controlled and residual modes"))
    return out
