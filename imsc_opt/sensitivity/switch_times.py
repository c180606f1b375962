"""Switch-time sensitivities of the closed-form modal minimum-fuel plans.

A minimum-fuel plan of one mode (report Ch. V, App. B-D; :mod:`imsc_opt.minfuel`) is fixed
by a few unknowns that satisfy its terminal conditions ``x(t_f) = 0``; the other switches
follow from the costate's structure.  Where the plan keeps its structure (same region or
stroke pattern, same stroke count, no two switches meeting), the unknowns are smooth
functions of the parameters and the implicit-function theorem on the terminal conditions
gives their derivatives (the bang-bang second-order conditions of Kim and Maurer hold
there: the Jacobian below is regular).

* **Elastic mode** (Ch. V.3, App. D), normalised time ``s = w t``, moment target
  ``G = i z0 / h``, ``z0 = x1 + i x2 / w``, ``h = Nhat / w^2``, ``S = w T``.  ``m`` strokes
  of sign ``sigma (-1)^k`` on the windows ``[a + k pi - beta, a + k pi + beta]``, the first
  cut at 0 (``fc``) and the last at ``S`` (``lc``) where the pattern says so.  The
  moment condition (rest at the final time) is the complex equation

  ``F(a, beta) = sigma [n 2 sin(beta) e^{ia} + fc (e^{i(a+beta)} - 1)/i
  + lc ((-1)^(m-1) e^{iS} - e^{i(a-beta)})/i] - G = 0``,  ``n = m - fc - lc``

  (every full stroke adds the same vector, the equal radial steps of D2.3; the four
  patterns' closed forms D2.6, D3.5 and those of :mod:`imsc_opt.minfuel.elastic` are its
  solutions).  Two real equations in ``(a, beta)``: ``d(a, beta)/dp = -J^-1 dF/dp``.
* **Rigid mode** (Ch. V.2, App. B, C), on the ``R1 u R4`` side (``(a, v) = sigma (x1,
  x2)``): the ``{-N, 0, +N}`` plan's switches ``t_z, t_w`` (5.56) solve
  ``x2(T) = v - N t_z + N (T - t_w) = 0`` and
  ``x1(T) = a + v T - N t_z (T - t_z/2) + N (T - t_w)^2 / 2 = 0``; the ``{0, +N}`` plan
  (R4 with ``T >= T4``, 5.57) has coast ``c1`` and brake ``c3`` with
  ``v + N c3 = 0`` and ``a + v (c1 + c3) + N c3^2 / 2 = 0``.  ``omega`` has no meaning
  for a rigid mode.

Structure changes.  Each pattern holds while a few *margins* (affine in ``a, beta, S``
or in the rigid switch times) stay positive: a cut first stroke keeps ``|a| <= beta``,
an uncut one ``beta <= a <= pi - beta`` (no window of the costate before it), and the
same for the last stroke with ``d = S - a - (m-1) pi``; ``beta < pi/2`` (neighbouring
strokes do not touch: at ``beta = pi/2``, the minimum time, switches coalesce and ``J``
is singular); for a rigid plan ``t_z >= 0`` (the ``T = T4`` boundary to ``{0, +N}``),
``t_w - t_z > 0`` (coalescence at the minimum time), ``T - t_w >= 0`` and the side of the
switch curve (5.53).  The distance to a boundary along a parameter is the margin over its
derivative (first order).  Near a boundary (relative distance below ``near``, or a margin
below :data:`MARGIN_TOL`) the two-sided derivative is withheld: the result is flagged
and gives this side's derivative (exact at the point) and the derivative of the plan
found beyond the boundary, at the parameter value where it was evaluated.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PI = np.pi
#: parameters a plan's derivatives are taken with respect to
PARAMETERS = ("omega", "bound", "x1", "x2", "T")
#: a margin (normalised angle, or rigid time over the horizon) below which a plan counts
#: as on a structure boundary whatever its derivative
MARGIN_TOL = 1e-9
#: default relative distance (in the parameter) below which a derivative is flagged
NEAR = 1e-3


def _solve2(J, F):
    """``-J^-1 F`` for stacks of real 2x2 ``J`` (..., 2, 2) and right sides (..., 2, P)."""
    a, b, c, d = J[..., 0, 0, None], J[..., 0, 1, None], J[..., 1, 0, None], J[..., 1, 1, None]
    det = a[..., 0] * d[..., 0] - b[..., 0] * c[..., 0]
    f, g = F[..., 0, :], F[..., 1, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = 1.0 / det[..., None]
        return -np.stack([(d * f - b * g) * r, (a * g - c * f) * r], -2), det


@dataclass(frozen=True)
class EdgeDerivatives:
    """Vectorised derivatives of a family of plans (arrays over rows; ``P`` parameters in
    the order of :data:`PARAMETERS`).

    Attributes
    ----------
    edges : ndarray, shape (n, K)
        The stroke edges ``[on_0, off_0, on_1, off_1, ...]`` (s), NaN-padded to ``K``;
        an edge fixed at 0 or at the horizon is included (derivative 0 or ``dT``).
    d_edges : ndarray, shape (n, K, P)
    fuel, final_time : ndarray, shape (n,)
    d_fuel, d_final_time : ndarray, shape (n, P)
    margins : ndarray, shape (n, Q)
        The structure margins (>= 0 while the structure holds; NaN where not used).
    d_margins : ndarray, shape (n, Q, P)
    margin_names : tuple of str
    structure : ndarray of int, shape (n,)
        A code of the structure (pattern and stroke count, or rigid region and sequence).
    degenerate : ndarray of bool
        Rows with no derivative (no minimum, a single cut stroke on its last circle, the
        minimum time, at rest): flagged, never differentiated.
    """

    edges: np.ndarray
    d_edges: np.ndarray
    fuel: np.ndarray
    final_time: np.ndarray
    d_fuel: np.ndarray
    d_final_time: np.ndarray
    margins: np.ndarray
    d_margins: np.ndarray
    margin_names: tuple
    structure: np.ndarray
    degenerate: np.ndarray

    def distance(self) -> np.ndarray:
        """First-order distance, in each parameter, to the nearest structure boundary:
        ``min_q margin_q / |d margin_q / dp|`` (shape (n, P); ``inf`` if none moves)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.abs(self.margins[..., None]) / np.abs(self.d_margins)
        d = np.where(np.isnan(d), np.inf, d)
        return d.min(axis=1)


ELASTIC_MARGINS = ("first stroke cut by t = 0 (|a| <= beta)",
                   "first stroke length a + beta >= 0 (a stroke vanishes)",
                   "first stroke inside [0, T] (a >= beta)",
                   "no costate window before the first stroke (a <= pi - beta)",
                   "last stroke cut by the horizon (|d| <= beta)",
                   "last stroke length d + beta >= 0 (a stroke vanishes)",
                   "last stroke ends before the horizon (d >= beta)",
                   "no costate window before the horizon (d <= pi - beta)",
                   "strokes do not touch (beta < pi/2; switches coalesce)")


def elastic_derivatives(sol) -> EdgeDerivatives:
    """Derivatives of elastic plans (an :class:`~imsc_opt.minfuel.elastic.ElasticSolution`,
    flattened) with respect to ``omega, Nhat, x1, x2, T``, by the implicit-function theorem
    on the moment condition (module docstring).

    Stroke-count plans (no horizon) have no ``T`` dependence and no horizon margins.
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return _elastic_derivatives(sol)


def _elastic_derivatives(sol) -> EdgeDerivatives:
    x1, x2 = sol.x1.ravel(), sol.x2.ravel()
    w, N = sol.omega.ravel(), sol.bound.ravel()
    T = sol.horizon.ravel()
    pat, m = sol.pattern.ravel(), sol.strokes.ravel().astype(float)
    sg, a, b = sol.sigma.ravel(), sol.centre.ravel(), sol.half_width.ravel()
    n = x1.size
    fc = np.isin(pat, (1, 2)).astype(float)
    lc = np.isin(pat, (1, 3)).astype(float)
    finite = np.isfinite(T)
    S = np.where(finite, w * T, 0.0)
    Tz = np.where(finite, T, 0.0)
    nf = m - fc - lc
    ea = np.exp(1j * a)
    eap, eam = np.exp(1j * (a + b)), np.exp(1j * (a - b))
    par = np.where(np.mod(m - 1.0, 2.0) == 0, 1.0, -1.0)
    Fa = sg * (nf * 2j * np.sin(b) * ea + fc * eap - lc * eam)
    Fb = sg * (nf * 2.0 * np.cos(b) * ea + fc * eap + lc * eam)
    FS = sg * lc * par * np.exp(1j * S)
    J = np.stack([np.stack([Fa.real, Fb.real], -1), np.stack([Fa.imag, Fb.imag], -1)], -2)
    # dG/dp and dS/dp for p = omega, Nhat, x1, x2, T;  G = (i x1 w^2 - x2 w) / N
    G = (1j * x1 * w * w - x2 * w) / N
    dG = np.stack([(2j * w * x1 - x2) / N, -G / N, 1j * w * w / N, -w / N,
                   np.zeros(n, complex)], -1)
    dS = np.stack([Tz, np.zeros(n), np.zeros(n), np.zeros(n), np.where(finite, w, 0.0)], -1)
    dw = np.array([1.0, 0, 0, 0, 0])
    dN = np.array([0, 1.0, 0, 0, 0])
    Fp = -dG + FS[:, None] * dS
    X, det = _solve2(J, np.stack([Fp.real, Fp.imag], -2))
    da, db = X[:, 0, :], X[:, 1, :]
    # edges in normalised time and their derivatives
    K = 2 * int(max(m.max(initial=1.0), 1.0))
    k = np.arange(K // 2, dtype=float)
    on = a[:, None] + k * PI - b[:, None]
    off = a[:, None] + k * PI + b[:, None]
    live = k[None, :] < m[:, None]
    d_on = np.repeat((da - db)[:, None, :], K // 2, 1)
    d_off = np.repeat((da + db)[:, None, :], K // 2, 1)
    first = fc > 0
    on[first, 0] = 0.0
    d_on[first, 0, :] = 0.0
    last = (lc > 0)
    idx = np.flatnonzero(last)
    j = (m[idx] - 1).astype(int)
    off[idx, j] = S[idx]
    d_off[idx, j, :] = dS[idx]
    s_edges = np.stack([on, off], -1).reshape(n, K)
    ds_edges = np.stack([d_on, d_off], 2).reshape(n, K, 5)
    live2 = np.repeat(live, 2, 1)
    s_edges = np.where(live2, s_edges, np.nan)
    ds_edges = np.where(live2[..., None], ds_edges, np.nan)
    # physical times t = s / w:  dt = ds / w - s dw / w^2
    edges = s_edges / w[:, None]
    d_edges = ds_edges / w[:, None, None] - (s_edges / w[:, None] ** 2)[..., None] * dw
    # width W (normalised), fuel N W / w
    W = nf * 2.0 * b + fc * (a + b) + lc * (S - a - (m - 1.0) * PI + b)
    dW = nf[:, None] * 2.0 * db + fc[:, None] * (da + db) + lc[:, None] * (dS - da + db)
    fuel = N * W / w
    d_fuel = (dN[None, :] / w[:, None] - (N / w**2)[:, None] * dw[None, :]) * W[:, None] \
        + (N / w)[:, None] * dW
    sf = np.where(lc > 0, S, a + (m - 1.0) * PI + b)
    dsf = np.where(lc[:, None] > 0, dS, da + db)
    final = sf / w
    d_final = dsf / w[:, None] - (sf / w**2)[:, None] * dw[None, :]
    # margins (>= 0 while the structure holds); NaN where a margin does not apply
    d = S - a - (m - 1.0) * PI
    dd = dS - da
    nan = np.full(n, np.nan)
    has_h = finite
    marg = np.stack([
        np.where(first, b - np.abs(a), nan), np.where(first, a + b, nan),
        np.where(~first, a - b, nan), np.where(~first, PI - b - a, nan),
        np.where(last & has_h, b - np.abs(d), nan), np.where(last & has_h, d + b, nan),
        np.where(~last & has_h, d - b, nan), np.where(~last & has_h, PI - b - d, nan),
        PI / 2 - b], -1)
    sa = np.sign(a)[:, None]
    sd = np.sign(d)[:, None]
    dmarg = np.stack([db - sa * da, da + db, da - db, -db - da,
                      db - sd * dd, dd + db, dd - db, -db - dd, -db], 1)
    # single cut strokes (on the last circle, or the whole horizon), rest, no minimum
    viol = getattr(sol, "violation", np.zeros(n)).ravel()
    degenerate = ((m < 2) & ((fc + lc) > 0)) | (pat == 0) | ~sol.exists.ravel() \
        | ~np.isfinite(det) | (det == 0) | (viol > 1.0) | ~np.isfinite(a + b)
    struct = (pat * 1_000_000 + m).astype(int)
    return EdgeDerivatives(edges=edges, d_edges=d_edges, fuel=fuel, final_time=final,
                           d_fuel=d_fuel, d_final_time=d_final, margins=marg,
                           d_margins=dmarg, margin_names=ELASTIC_MARGINS,
                           structure=struct, degenerate=degenerate)


RIGID_MARGINS = ("first brake before the coast (t_z >= 0; T = T4 boundary to {0, +N})",
                 "coast of positive length (t_w - t_z > 0; switches coalesce at T_min)",
                 "last arc of non-negative length (T - t_w >= 0)",
                 "side of the switch curve (5.53)",
                 "coast before the brake (c1 >= 0; on the switch curve)",
                 "arrival before the horizon (T >= T4; boundary to {-N, 0, +N})")


def rigid_derivatives(sol) -> EdgeDerivatives:
    """Derivatives of rigid plans (a :class:`~imsc_opt.minfuel.rigid.RigidSolution`,
    flattened) with respect to ``(omega, Nhat, x1, x2, T)`` (``omega``: NaN, no meaning),
    by the implicit-function theorem on ``x(t_f) = 0`` (module docstring)."""
    x1, x2 = sol.x1.ravel(), sol.x2.ravel()
    N, T = sol.bound.ravel(), sol.horizon.ravel()
    n = x1.size
    s = x1 + x2 * np.abs(x2) / (2.0 * N)
    sg = np.where((s > 0) | ((s == 0) & (x2 < 0)), 1.0, -1.0)
    a, v = sg * x1, sg * x2
    dur = sol.durations.reshape(n, 3)
    bang = np.isfinite(sol.switch_z.ravel())
    coast = ~bang & (dur[:, 0] + dur[:, 2] > 0)
    finite = np.isfinite(T)
    Tz = np.where(finite, T, 0.0)
    tz, tw = sol.switch_z.ravel(), sol.switch_w.ravel()
    c1, c3 = dur[:, 0], dur[:, 2]
    z = np.zeros(n)
    # parameters (omega, Nhat, a, v, T); F = (x2(T), x1(T))
    Jb = np.stack([np.stack([-N, -N], -1), np.stack([-N * (Tz - tz), -N * (Tz - tw)], -1)], -2)
    Fb = np.stack([np.stack([z, Tz - tz - tw, z, np.ones(n), N], -1),
                   np.stack([z, -tz * (Tz - tz / 2) + (Tz - tw) ** 2 / 2, np.ones(n), Tz, z],
                            -1)], -2)
    Jc = np.stack([np.stack([z, N], -1), np.stack([v, v + N * c3], -1)], -2)
    Fc = np.stack([np.stack([z, c3, z, np.ones(n), z], -1),
                   np.stack([z, c3 * c3 / 2, np.ones(n), c1 + c3, z], -1)], -2)
    Xb, detb = _solve2(Jb, Fb)
    Xc, detc = _solve2(Jc, Fc)
    # back to (x1, x2): d/dx = sigma d/d(a, v)
    scale = np.stack([np.ones(n), np.ones(n), sg, sg, np.ones(n)], -1)
    Xb, Xc = Xb * scale[:, None, :], Xc * scale[:, None, :]
    dT = np.array([0, 0, 0, 0, 1.0])
    dN = np.array([0, 1.0, 0, 0, 0])
    with np.errstate(invalid="ignore"):
        e_b = np.stack([z, tz, tw, Tz], -1)
        de_b = np.stack([np.zeros((n, 5)), Xb[:, 0], Xb[:, 1], np.broadcast_to(dT, (n, 5))], 1)
        e_c = np.stack([c1, c1 + c3, np.full(n, np.nan), np.full(n, np.nan)], -1)
        de_c = np.stack([Xc[:, 0], Xc[:, 0] + Xc[:, 1], np.full((n, 5), np.nan),
                         np.full((n, 5), np.nan)], 1)
    edges = np.where(bang[:, None], e_b, e_c)
    d_edges = np.where(bang[:, None, None], de_b, de_c)
    fuel = np.where(bang, N * (tz + Tz - tw), np.abs(v))
    d_fuel_b = (tz + Tz - tw)[:, None] * dN + N[:, None] * (Xb[:, 0] + dT - Xb[:, 1])
    d_fuel_c = np.zeros((n, 5))
    d_fuel_c[:, 3] = np.sign(x2)                      # fuel |x2(0)|
    d_fuel = np.where(bang[:, None], d_fuel_b, d_fuel_c)
    final = np.where(bang, Tz, c1 + c3)
    d_final = np.where(bang[:, None], np.broadcast_to(dT, (n, 5)), Xc[:, 0] + Xc[:, 1])
    d_edges[:, :, 0] = np.nan
    d_fuel[:, 0] = np.nan
    d_final[:, 0] = np.nan
    # margins, as times (or lengths for the side), with their derivatives
    nan = np.full(n, np.nan)
    side = a + v * np.abs(v) / (2.0 * N)
    dside = np.stack([z, -v * np.abs(v) / (2.0 * N * N), sg, sg * np.abs(v) / N, z], -1)
    arrival_slack = Tz - (c1 + c3)
    marg = np.stack([np.where(bang, tz, nan), np.where(bang, tw - tz, nan),
                     np.where(bang, Tz - tw, nan), np.where(bang | coast, side, nan),
                     np.where(coast, c1, nan), np.where(coast & finite, arrival_slack, nan)],
                    -1)
    dmarg = np.stack([Xb[:, 0], Xb[:, 1] - Xb[:, 0], dT - Xb[:, 1], dside, Xc[:, 0],
                      dT - Xc[:, 0] - Xc[:, 1]], 1)
    dmarg[:, :, 0] = np.nan
    # dimensionless: times over the minimum time, the side over the state's length V^2/N
    V = np.maximum(np.abs(x2), np.sqrt(N * np.abs(x1)))
    with np.errstate(divide="ignore", invalid="ignore"):
        sc = np.stack([sol.minimum_time.ravel()] * 3 + [V * V / N]
                      + [sol.minimum_time.ravel()] * 2, -1)
        marg, dmarg = marg / sc, dmarg / sc[..., None]
    region = sol.region.ravel()
    degenerate = (region == 0) | ~sol.exists.ravel() | ~(bang | coast) \
        | np.where(bang, ~np.isfinite(detb) | (detb == 0), ~np.isfinite(detc) | (detc == 0))
    # the side of the switch curve (R1 u R4 or R2 u R3) and the sequence: R1 and R4 share
    # the {-N, 0, +N} closed form, smooth across x2 = 0
    struct = (np.where(sg > 0, 10, 20) * (region > 0)
              + np.where(bang, 1, np.where(coast, 2, 0))).astype(int)
    return EdgeDerivatives(edges=edges, d_edges=d_edges, fuel=fuel, final_time=final,
                           d_fuel=d_fuel, d_final_time=d_final, margins=marg,
                           d_margins=dmarg, margin_names=RIGID_MARGINS,
                           structure=struct, degenerate=degenerate)


# ---------------------------------------------------------------- one plan, with its flags
def flagged(D: EdgeDerivatives, scale, near: float = NEAR) -> np.ndarray:
    """Which derivatives are withheld (shape (n, P)): a plan without a derivative, a
    margin at a boundary (:data:`MARGIN_TOL`), or a first-order distance to a boundary
    at most ``near`` times the parameter's ``scale`` (shape (n, P))."""
    on = np.nanmin(np.abs(D.margins), axis=1) <= MARGIN_TOL
    return D.degenerate[:, None] | on[:, None] | (D.distance() <= near * np.asarray(scale))


def _solve_one(omega: float, x1: float, x2: float, bound: float, horizon: float,
               strokes: int = 0):
    """The closed form of one plan re-solved and differentiated: a stroke-count plan
    (elastic, no horizon, ``strokes > 0``) by :func:`~imsc_opt.minfuel.elastic.
    elastic_strokes`, any other by ``elastic_solve`` or ``rigid_solve``."""
    from imsc_opt.minfuel.elastic import elastic_solve, elastic_strokes
    from imsc_opt.minfuel.rigid import rigid_solve

    if omega > 0 and not np.isfinite(horizon) and strokes > 0:
        sol = elastic_strokes(np.array([x1]), np.array([x2]), np.array([omega]),
                              np.array([bound]), np.array([strokes]))
        return sol, elastic_derivatives(sol)

    if omega == 0.0:
        sol = rigid_solve(np.array([x1]), np.array([x2]), np.array([bound]),
                          np.array([horizon]))
        return sol, rigid_derivatives(sol)
    sol = elastic_solve(np.array([x1]), np.array([x2]), np.array([omega]),
                        np.array([bound]), np.array([horizon]))
    return sol, elastic_derivatives(sol)


def _row(D: EdgeDerivatives, j: int) -> dict:
    live = np.isfinite(D.edges[0])
    return {"edges": tuple(float(v) for v in D.d_edges[0, live, j]),
            "fuel": float(D.d_fuel[0, j]), "final_time": float(D.d_final_time[0, j])}


@dataclass(frozen=True)
class ParameterDerivative:
    """Derivatives of one plan with respect to one parameter.

    Attributes
    ----------
    parameter : str
        One of :data:`PARAMETERS`.
    value, scale : float
        The parameter's value and the scale of relative distances (``omega``, ``Nhat``,
        ``T``; the plan's state scale for ``x1``, ``x2``).
    edges : tuple of float or None
        ``d edge / dp`` for every stroke edge (s per unit of ``p``); None when withheld.
    fuel, final_time : float or None
        ``d fuel / dp``, ``d t_f / dp``; None when withheld.
    flagged : bool
        Within ``near`` (relative) of a structure boundary, on one, or a plan without a
        derivative: the two-sided derivative is withheld.
    boundary : str
        The nearest boundary's margin (a name from the module's margin lists), or why
        the plan has no derivative.
    distance : float
        First-order distance to it in the parameter's own units (``inf``: none moves).
    this_side, other_side : dict or None
        ``{"edges", "fuel", "final_time"}``: this side's derivative (exact here), and
        the derivative of the plan found beyond the boundary, evaluated at
        ``other_at`` (None where there is none: below the minimum time, no plan).
    other_at : float
        The parameter value at which ``other_side`` was evaluated (NaN if none).
    """

    parameter: str
    value: float
    scale: float
    edges: tuple | None
    fuel: float | None
    final_time: float | None
    flagged: bool
    boundary: str
    distance: float
    this_side: dict | None = None
    other_side: dict | None = None
    other_at: float = float("nan")

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class ModeSensitivity:
    """Switch-time and fuel sensitivities of one modal plan.

    Attributes
    ----------
    mode : int
        1-based index of the controlled mode.
    omega, bound, horizon : float
    x0 : tuple of float
    kind : str
        The plan's closed form (:attr:`~imsc_opt.minfuel.plan.Plan.kind`).
    edges : tuple of float
        The stroke edges (s): on, off, on, off, ... (0 and the horizon where cut).
    fuel, final_time : float
    degenerate : str
        Why the plan has no derivative at all ("" if it has).
    derivatives : tuple of ParameterDerivative
    """

    mode: int
    omega: float
    bound: float
    horizon: float
    x0: tuple
    kind: str
    edges: tuple
    fuel: float
    final_time: float
    degenerate: str
    derivatives: tuple

    def derivative(self, parameter: str) -> ParameterDerivative:
        for d in self.derivatives:
            if d.parameter == parameter:
                return d
        raise KeyError(parameter)

    def to_dict(self) -> dict:
        out = dict(self.__dict__)
        out["derivatives"] = {d.parameter: d.to_dict() for d in self.derivatives}
        return out


def _values(omega, x1, x2, bound, horizon):
    return {"omega": omega, "bound": bound, "x1": x1, "x2": x2, "T": horizon}


def _other_side(p: str, vals: dict, D: EdgeDerivatives, j: int, q: int, dist: float,
                struct: int):
    """The derivative of the plan beyond boundary ``q`` along ``p``: re-solved a little
    past the first-order crossing (1 %, 10 %, 100 % further), where the structure
    differs; None if no plan of another structure is found there."""
    from imsc_opt.errors import InputError

    direction = -np.sign(D.d_margins[0, q, j]) * np.sign(D.margins[0, q])
    if not np.isfinite(dist) or direction == 0:
        return None, float("nan")
    for f in (1.01, 1.1, 2.0):
        v = dict(vals)
        v[p] = vals[p] + direction * dist * f
        if p in ("omega", "bound") and v[p] <= 0:
            return None, float("nan")
        try:
            _, D2 = _solve_one(v["omega"], v["x1"], v["x2"], v["bound"], v["T"],
                               v.get("strokes", 0))
        except InputError:   # e.g. below the minimum time: no plan beyond
            return None, float("nan")
        if D2.degenerate[0]:
            return None, float("nan")
        if int(D2.structure[0]) != struct:
            return _row(D2, j), float(v[p])
    return None, float("nan")


def _take(D: EdgeDerivatives, i: int) -> EdgeDerivatives:
    """Row ``i`` of ``D`` as a one-row :class:`EdgeDerivatives`."""
    return EdgeDerivatives(**{k: (v if k == "margin_names" else v[i:i + 1])
                              for k, v in D.__dict__.items()})


#: smallest ``P - 1 = 1/cos(beta) - 1`` from which ``beta`` is taken from a plan's
#: costate (relative error ``~eps / (P - 1) <= 1e-10``); below it the plan is re-solved
COSTATE_P_MIN = 1e-6


def _elastic_from_plans(plans):
    """The stroke parameters ``(pattern, m, sigma, a, beta)`` of elastic plans of
    :meth:`~imsc_opt.minfuel.elastic.ElasticSolution.plan`, read from the plans
    themselves (``kind``, first level, costate ``P = 1/cos beta``,
    ``theta = -sigma pi/2 - a``), which saves re-solving their closed forms; None when
    one of them does not carry them to full precision (``P - 1`` below
    :data:`COSTATE_P_MIN`, or another kind), then the caller re-solves."""
    from types import SimpleNamespace

    from imsc_opt.minfuel.elastic import PATTERNS

    rows = []
    for p in plans:
        P, th = p.costate.get("P", np.nan), p.costate.get("theta", np.nan)
        head, _, tail = p.kind.partition(", ")
        name = head.removeprefix("elastic: ")
        if not (np.isfinite(P) and name in PATTERNS and tail.endswith(" strokes")):
            return None
        on = p.levels != 0
        lv, width = p.levels[on], (p.ends - p.starts)[on]
        sg = float(np.sign(lv[0]))
        pat, m = PATTERNS.index(name), int(tail.split()[0])
        # beta from an uncut stroke's impulse |u| d = 2 beta Nhat / w (kept exactly by
        # resolve_strokes), else from the costate
        inner = list(range(1 if pat in (1, 2) else 0, m - 1 if pat in (1, 3) else m))
        if inner and lv.size == m:
            k = inner[len(inner) // 2]
            b = abs(lv[k]) * width[k] * p.omega / (2.0 * p.bound)
        elif P - 1.0 >= COSTATE_P_MIN:
            b = float(np.arccos(1.0 / P))
        else:
            return None
        rows.append((pat, m, sg, b, float(np.mod(-sg * PI / 2 - th + PI, 2 * PI) - PI)))
    pat, m, sg, b, a = (np.array(c) for c in zip(*rows))
    arr = {k: np.array([getattr(p, k) for p in plans], dtype=float)
           for k in ("omega", "bound", "horizon")}
    X = np.array([p.x0 for p in plans], dtype=float)
    return SimpleNamespace(x1=X[:, 0], x2=X[:, 1], pattern=pat, strokes=m, sigma=sg,
                           centre=a, half_width=b, exists=np.ones(len(plans), bool), **arr)


def batch_derivatives(plans) -> list:
    """:class:`EdgeDerivatives` (one row each, None for a plan at rest or without a
    minimum) of many plans, their closed forms re-solved in one vectorised call per kind
    (elastic, rigid)."""
    from imsc_opt.minfuel.elastic import elastic_solve
    from imsc_opt.minfuel.rigid import rigid_solve

    out = [None] * len(plans)
    live = [k for k, p in enumerate(plans) if p.exists and np.any(np.asarray(p.x0) != 0)]
    for rigid in (False, True):
        ks = [k for k in live if (plans[k].omega == 0.0) == rigid]
        if not ks:
            continue
        x1 = np.array([plans[k].x0[0] for k in ks], dtype=float)
        x2 = np.array([plans[k].x0[1] for k in ks], dtype=float)
        N = np.array([plans[k].bound for k in ks], dtype=float)
        T = np.array([plans[k].horizon for k in ks], dtype=float)
        if rigid:
            D = rigid_derivatives(rigid_solve(x1, x2, N, T))
        else:
            w = np.array([plans[k].omega for k in ks], dtype=float)
            sol = _elastic_from_plans([plans[k] for k in ks])
            D = elastic_derivatives(sol if sol is not None
                                    else elastic_solve(x1, x2, w, N, T))
        for i, k in enumerate(ks):
            out[k] = _take(D, i)
    return out


def mode_sensitivity(plan, mode: int = 1, parameters=PARAMETERS, near: float = NEAR,
                     other_side: bool = True, derivatives=None) -> ModeSensitivity:
    """Sensitivities of one closed-form modal plan (a :class:`~imsc_opt.minfuel.plan.Plan`
    of :func:`~imsc_opt.minfuel.synthesis.modal_plan`).

    Parameters
    ----------
    plan : Plan
        A closed-form plan (rigid or elastic, fixed or free final time).
    mode : int
        Its 1-based mode number (for the result only).
    parameters : sequence of str
        Subset of :data:`PARAMETERS` (``omega`` is skipped for rigid modes).
    near : float
        Relative distance (in each parameter) below which a derivative is flagged and
        withheld (:data:`NEAR`).
    other_side : bool
        Also evaluate the derivative beyond a nearby boundary (a re-solve per flag).
    derivatives : EdgeDerivatives, optional
        The plan's row of :func:`batch_derivatives` (else its closed form is re-solved).
    """
    from imsc_opt.errors import InputError

    unknown = set(parameters) - set(PARAMETERS)
    if unknown:
        raise InputError("parameter", f"one of {', '.join(PARAMETERS)}", sorted(unknown)[0])
    if not (np.isfinite(near) and 0 < near < 1):
        raise InputError("near", "a relative distance in (0, 1)", near)
    w, (x1, x2) = float(plan.omega), (float(v) for v in plan.x0)
    N, T = float(plan.bound), float(plan.horizon)
    vals = _values(w, x1, x2, N, T)
    base = dict(mode=mode, omega=w, bound=N, horizon=T, x0=(x1, x2), kind=plan.kind)
    if not plan.exists or not np.any(np.asarray(plan.x0) != 0):
        why = "at rest: nothing to differentiate" if plan.exists else \
            "no minimum exists (free final time): nothing to differentiate"
        return ModeSensitivity(**base, edges=(), fuel=float(plan.fuel),
                               final_time=float(plan.final_time), degenerate=why,
                               derivatives=())
    vals["strokes"] = plan.strokes
    D = derivatives if derivatives is not None else _solve_one(w, x1, x2, N, T,
                                                               plan.strokes)[1]
    live = np.isfinite(D.edges[0])
    edges = tuple(float(v) for v in D.edges[0, live])
    degenerate = ""
    if D.degenerate[0]:
        degenerate = ("a single stroke cut by the horizon or by t = 0, or the minimum time: "
                      "the plan has fewer unknowns than terminal conditions, no derivative")
    s1, s2 = plan.state_scale
    scales = {"omega": w, "bound": N, "x1": s1, "x2": s2, "T": T}
    flags = flagged(D, np.array([[scales[q] for q in PARAMETERS]]), near)[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        dq_all = np.abs(D.margins[0])[:, None] / np.abs(D.d_margins[0])     # (Q, P)
    dq_all = np.where(np.isnan(dq_all), np.inf, dq_all)
    am = np.abs(D.margins[0])
    on_boundary = bool(np.nanmin(am) <= MARGIN_TOL)
    q_near = int(np.nanargmin(am)) if on_boundary else -1
    d_edges = D.d_edges[0, live, :].T.tolist()
    d_fuel, d_final = D.d_fuel[0].tolist(), D.d_final_time[0].tolist()
    out = []
    for p in parameters:
        if p == "omega" and w == 0.0:
            continue
        if p == "T" and not np.isfinite(T):
            continue
        j = PARAMETERS.index(p)
        if degenerate:
            out.append(ParameterDerivative(p, vals[p], scales[p], None, None, None, True,
                                           degenerate, 0.0))
            continue
        dq = dq_all[:, j]
        q = q_near if on_boundary else int(np.argmin(dq))
        row = {"edges": tuple(d_edges[j]), "fuel": d_fuel[j], "final_time": d_final[j]}
        if not flags[j]:
            out.append(ParameterDerivative(p, vals[p], scales[p], row["edges"], row["fuel"],
                                           row["final_time"], False, D.margin_names[q],
                                           float(dq.min())))
            continue
        other, at = (_other_side(p, vals, D, j, q, float(dq[q]), int(D.structure[0]))
                     if other_side else (None, float("nan")))
        out.append(ParameterDerivative(p, vals[p], scales[p], None, None, None, True,
                                       D.margin_names[q], float(dq[q]), this_side=row,
                                       other_side=other, other_at=at))
    return ModeSensitivity(**base, edges=edges, fuel=float(D.fuel[0]),
                           final_time=float(D.final_time[0]), degenerate=degenerate,
                           derivatives=tuple(out))
