"""Element matrices of the beam lattice (report Ch. II.1.4).

All matrices are in physical nodal coordinates (inch, lbf, second):

* bending: ``[w1, s1, w2, s2]``, ``w`` the transverse displacement and ``s`` the rotation of
  the cross-section about the bending axis (the slope ``dw/dx`` in Euler-Bernoulli theory);
* torsion and strings: ``[t1, t2]`` (twist angles, or string displacements).

The report writes the bending matrices in the scaled coordinates ``[w1, h s1, w2, h s2]``
(eq. 2.17a) and the local coordinate ``xi = (jh - x)/h`` (eq. 2.24); here ``x`` runs from
node 1 to node 2 and the scaling is undone, which changes no physics.  Every matrix is
obtained by Gauss-Legendre integration of the interpolation functions (2.18), exact for the
polynomial integrands, so the printed closed forms (2.27, 2.30, 2.33, 2.36, 2.39, 2.41) are
*derived* here and checked in the tests rather than transcribed.
"""

from __future__ import annotations

import numpy as np

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(6)  # exact to degree 11
XI = 0.5 * (_GAUSS_X + 1.0)  # quadrature points on [0, 1]
WEIGHTS = 0.5 * _GAUSS_W

SHEAR_MODELS = ("timoshenko", "report", "euler")


def shear_factor_rectangle(nu: float) -> float:
    """Shear correction factor of a rectangular section, ``k = 10(1+nu)/(12+11 nu)`` (2.3)."""
    return 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)


def hermite(xi: np.ndarray, length: float) -> tuple[np.ndarray, ...]:
    """Cubic Hermite functions (2.18a) and their x-derivatives at ``xi = x/length``.

    Returns
    -------
    n, dn, d2n, d3n : ndarray, shape (len(xi), 4)
        Values and first to third derivatives with respect to ``x`` for the coordinates
        ``[w1, s1, w2, s2]``.
    """
    xi = np.asarray(xi, dtype=float)
    L = length
    n = np.stack([1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, L * (-(xi**2) + xi**3)], axis=-1)
    dn = np.stack([(-6 * xi + 6 * xi**2) / L, 1 - 4 * xi + 3 * xi**2,
                   (6 * xi - 6 * xi**2) / L, -2 * xi + 3 * xi**2], axis=-1)
    d2n = np.stack([(-6 + 12 * xi) / L**2, (-4 + 6 * xi) / L,
                    (6 - 12 * xi) / L**2, (-2 + 6 * xi) / L], axis=-1)
    one = np.ones_like(xi)
    d3n = np.stack([12 * one / L**3, 6 * one / L**2, -12 * one / L**3, 6 * one / L**2], axis=-1)
    return n, dn, d2n, d3n


def _integrate(f_a: np.ndarray, f_b: np.ndarray, length: float, weight=None) -> np.ndarray:
    """``int_0^L w(x) f_a(x) f_b(x)^T dx`` by Gauss-Legendre quadrature."""
    w = WEIGHTS * length
    if weight is not None:
        w = w * weight
    return np.einsum("q,qi,qj->ij", w, f_a, f_b)


def bending_stiffness(EI: float, length: float, kGA: float | None = None,
                      model: str = "timoshenko") -> np.ndarray:
    """Bending stiffness of a two-node beam element, coordinates ``[w1, s1, w2, s2]``.

    Parameters
    ----------
    EI : float
        Bending stiffness (lbf in^2).
    length : float
        Element length ``h`` (in).
    kGA : float, optional
        Shear stiffness ``k G A`` (lbf); required for the shear models.
    model : {"timoshenko", "report", "euler"}
        ``"timoshenko"``: the exact two-node Timoshenko element with the cross-section
        rotation ``s = psi`` as nodal rotation, ``EI/((1+phi) h^3) [...]`` with
        ``phi = 12 EI/(kGA h^2)``; it reproduces a Timoshenko beam under end loads exactly and
        is more flexible than Euler-Bernoulli, as shear must make a beam.
        ``"report"``: eq. (2.27a) as the report derives it, ``int EI w''^2 + (EI)^2/(kGA)
        w'''^2`` over the cubic field with the *total slope* as nodal rotation.  That
        element is *stiffer* than Euler-Bernoulli (it adds a positive term), which contradicts
        Timoshenko theory: documented as an erratum, kept for reproduction.
        ``"euler"``: ``int EI w''^2`` only.
    """
    if model not in SHEAR_MODELS:
        raise ValueError(f"model: expected one of {SHEAR_MODELS}, got {model!r}")
    L = length
    if model == "timoshenko":
        if kGA is None:
            raise ValueError("kGA: required for the Timoshenko element")
        phi = 12.0 * EI / (kGA * L**2)
        return EI / ((1.0 + phi) * L**3) * np.array([
            [12.0, 6 * L, -12.0, 6 * L],
            [6 * L, (4 + phi) * L**2, -6 * L, (2 - phi) * L**2],
            [-12.0, -6 * L, 12.0, -6 * L],
            [6 * L, (2 - phi) * L**2, -6 * L, (4 + phi) * L**2]])
    _, _, d2n, d3n = hermite(XI, L)
    k = EI * _integrate(d2n, d2n, L)
    if model == "report":
        if kGA is None:
            raise ValueError("kGA: required for the report's shear term")
        k = k + EI**2 / kGA * _integrate(d3n, d3n, L)
    return k


def timoshenko_shape(xi: np.ndarray, length: float, phi: float) -> tuple[np.ndarray, ...]:
    """Interdependent (shear-dependent) interpolation of a Timoshenko element.

    The exact static solutions for unit end displacements of a Timoshenko beam, with
    ``phi = 12 EI/(kGA h^2)`` (Friedman and Kosmatka, Comput. Struct. 47, 1993):
    the deflection ``N_w`` and the cross-section rotation ``N_psi`` for the coordinates
    ``[w1, psi1, w2, psi2]``.  With ``phi = 0`` they are the cubic Hermite functions and
    their slopes.
    """
    xi = np.asarray(xi, dtype=float)
    L, f = length, 1.0 / (1.0 + phi)
    nw = f * np.stack([2 * xi**3 - 3 * xi**2 - phi * xi + 1 + phi,
                       L * (xi**3 - (2 + phi / 2) * xi**2 + (1 + phi / 2) * xi),
                       -2 * xi**3 + 3 * xi**2 + phi * xi,
                       L * (xi**3 - (1 - phi / 2) * xi**2 - (phi / 2) * xi)], axis=-1)
    npsi = f * np.stack([6 * (xi**2 - xi) / L, 3 * xi**2 - (4 + phi) * xi + 1 + phi,
                         -6 * (xi**2 - xi) / L, 3 * xi**2 - (2 - phi) * xi], axis=-1)
    return nw, npsi


def bending_mass(mass_per_length: float, rotary_inertia: float, length: float,
                 phi: float = 0.0) -> np.ndarray:
    """Consistent bending mass with rotary inertia (2.38a, 2.39a), ``[w1, s1, w2, s2]``.

    ``int m N_w N_w^T + J N_psi N_psi^T dx``, ``J`` the mass moment of inertia per unit
    length about the bending axis (``rho I``; 0 omits rotary inertia).  With ``phi = 0``
    the functions are the cubic Hermite ones and ``N_psi = N_w'``: the report's (2.39a).
    The Timoshenko element must pass its ``phi = 12 EI/(kGA h^2)``: the rotary inertia then
    acts on the cross-section rotation ``psi``, not on the slope of the cubic, which
    otherwise converges to ``rho I (psi^2 + 2 psi gamma + 6/5 gamma^2)`` instead of
    ``rho I psi^2`` (found by the OpenSees cross-check; up to 17 % on stubby beams).
    """
    nw, npsi = timoshenko_shape(XI, length, phi)
    return (mass_per_length * _integrate(nw, nw, length)
            + rotary_inertia * _integrate(npsi, npsi, length))


def linear(xi: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation functions (2.18b) and their x-derivatives."""
    xi = np.asarray(xi, dtype=float)
    n = np.stack([1 - xi, xi], axis=-1)
    dn = np.stack([-np.ones_like(xi), np.ones_like(xi)], axis=-1) / length
    return n, dn


def torsion_stiffness(GJ: float, length: float) -> np.ndarray:
    """Torsion stiffness ``GJ/h [[1, -1], [-1, 1]]`` (2.26b, 2.27b).

    The report prints the factor as ``E J*/(4(1+nu) h)``: with ``G = E/(2(1+nu))`` that is
    ``GJ/(2h)``, i.e. the 1/2 of the energy kept in the matrix.  The derivation from
    ``V = 1/2 int GJ theta'^2`` gives ``GJ/h``, used here.
    """
    _, dn = linear(XI, length)
    return GJ * _integrate(dn, dn, length)


def torsion_mass(polar_inertia: float, length: float) -> np.ndarray:
    """Torsional consistent mass ``J0 h/6 [[2, 1], [1, 2]]`` (2.38b, 2.39b)."""
    n, _ = linear(XI, length)
    return polar_inertia * _integrate(n, n, length)


def string_stiffness(t0: float, t1: float, length: float) -> np.ndarray:
    """Stiffness of a string with tension varying linearly from ``t0`` to ``t1``.

    ``int T(x) N' N'^T dx`` with linear ``N``: the cable stiffness (2.29, 2.30) plus its
    gravity stiffness (2.35, 2.36), which together equal ``(t0+t1)/(2h) [[1,-1],[-1,1]]``.
    """
    n, dn = linear(XI, length)
    tension = n @ np.array([t0, t1])
    return _integrate(dn, dn, length, weight=tension)


def string_mass(mass_per_length: float, length: float) -> np.ndarray:
    """Cable consistent mass ``m_c h/6 [[2, 1], [1, 2]]`` (2.40, 2.41)."""
    n, _ = linear(XI, length)
    return mass_per_length * _integrate(n, n, length)


def geometric_stiffness(t0: float, t1: float, length: float) -> np.ndarray:
    """Gravity (geometric) stiffness of a beam under axial tension (2.31-2.33).

    ``int T(x) N' N'^T dx`` with the cubic Hermite functions and the tension varying
    linearly from ``t0`` at node 1 to ``t1`` at node 2 (the weight of the element itself,
    ``m g h``, makes the two differ; eq. 2.32's two terms).
    """
    n1, _ = linear(XI, length)
    tension = n1 @ np.array([t0, t1])
    _, dn, _, _ = hermite(XI, length)
    return _integrate(dn, dn, length, weight=tension)


def rigid_offset(offset_1: float, offset_2: float) -> np.ndarray:
    """Rigid-block constraint matrix ``C_R`` (2.20, 2.22), coordinates ``[w1, s1, w2, s2]``.

    Maps the rotations and displacements of the block centres to the beam-end coordinates:
    the flexible beam starts ``offset_1`` after the centre of block 1 and ends ``offset_2``
    before the centre of block 2 (``a/2`` each for blocks of width ``a``), so
    ``w_end1 = w1 + offset_1 s1`` and ``w_end2 = w2 - offset_2 s2``.
    """
    return np.array([[1.0, offset_1, 0.0, 0.0],
                     [0.0, 1.0, 0.0, 0.0],
                     [0.0, 0.0, 1.0, -offset_2],
                     [0.0, 0.0, 0.0, 1.0]])
