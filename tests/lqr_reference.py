"""An independent reference for the LQR closed loop's fuel (tests only).

The fuel ``int_0^T sum_i |F_i| dt`` of the IMSC modal LQR (Ch. III, VI.1) is computed
here without :mod:`imsc_opt.lqr`, :mod:`imsc_opt.closed_loop` or :mod:`imsc_opt.simulate`:

* gains from scipy's ``solve_continuous_are`` on each controlled mode ``xi'' + w^2 xi =
  N`` with the case's weights ``Q = diag(w^2, 1)``, ``R = rho / w^2`` (3.7, 3.19; rigid
  modes ``Q = I``, ``R = rho``), not the closed form (3.11);
* the closed loop of each controlled mode, which decouples exactly under IMSC
  (``U_C^T B C^-1 = I``), with the plant's damping ``2 zeta_s w xi'``, solved by the
  eigen-decomposition of its 2x2 matrix (a closed form in ``t``, no time stepping);
* ``F = C^-1 N`` and ``int |F_i|`` by 8-point Gauss-Legendre on every interval between
  the points of a 1 ms grid and the zero crossings of ``F_i`` (found by ``brentq`` on the
  exact ``F_i(t)``): ``F_i`` is analytic there, so each piece is exact to ~1e-15.

Only the model (frequencies, ``C``, the modal initial state) is taken from the package.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq


def modal_gains(omega, rho: float) -> np.ndarray:
    """``(g_position, g_velocity)`` per mode from scipy's ARE (shape ``(c, 2)``)."""
    out = []
    for w in np.asarray(omega, dtype=float):
        A = np.array([[0.0, 1.0], [-w * w, 0.0]])
        b = np.array([[0.0], [1.0]])
        Q = np.diag([1.0, 1.0]) if w == 0 else np.diag([w * w, 1.0])
        R = rho if w == 0 else rho / (w * w)
        P = sla.solve_continuous_are(A, b, Q, np.array([[R]]))
        out.append((b.T @ P / R).ravel())
    return np.array(out)


def lqr_fuel(case: str = "ch6", rho: float | None = None, structural_damping=None,
             horizon: float | None = None) -> float:
    """The LQR design's actuator fuel on a case (defaults: the case's own values)."""
    from imsc_opt.cases import load_case
    from imsc_opt.control_setup import control_setup

    s = control_setup(load_case(case))
    cs = s.case
    rho = cs.lqr_rho if rho is None else rho
    zs = cs.structural_damping if structural_damping is None else structural_damping
    T = cs.horizon if horizon is None else horizon
    w = s.omega_controlled
    c = w.size
    g = modal_gains(w, rho)
    x0 = np.column_stack([s.initial.displacement[:c], s.initial.velocity[:c]])
    # mode r: x' = A_r x, A_r = [[0, 1], [-w^2 - g1, -2 zs w - g2]]; N_r = -g . x
    lam, coef = [], []
    for r in range(c):
        Ar = np.array([[0.0, 1.0], [-w[r] ** 2 - g[r, 0], -2 * zs * w[r] - g[r, 1]]])
        ev, V = np.linalg.eig(Ar)
        a = np.linalg.solve(V, x0[r].astype(complex))
        lam.append(ev)
        coef.append(-(g[r] @ V) * a)  # N_r(t) = sum_k coef_k exp(ev_k t)
    lam, coef = np.array(lam), np.array(coef)
    Cinv = np.linalg.inv(s.C)

    def F(t):
        t = np.asarray(t, dtype=float)
        N = np.real(np.sum(coef[:, :, None] * np.exp(lam[:, :, None] * t.ravel()), axis=1))
        return (Cinv @ N).reshape((c,) + t.shape)

    grid = np.linspace(0.0, T, int(round(T / 1e-3)) + 1)
    Fg = F(grid)
    xg, wg = np.polynomial.legendre.leggauss(8)
    total = 0.0
    for i in range(c):
        pts = list(grid)
        for k in np.flatnonzero(np.sign(Fg[i, :-1]) * np.sign(Fg[i, 1:]) < 0):
            pts.append(brentq(lambda t, i=i: float(F(t)[i]), grid[k], grid[k + 1],
                              xtol=1e-15, rtol=1e-15))
        e = np.unique(pts)
        a, b = e[:-1], e[1:]
        tq = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * xg[None, :]
        total += float(np.sum(0.5 * (b - a)[:, None] * wg[None, :] * np.abs(F(tq)[i])))
    return total
