"""Damping uncertainty: the elastic mode's damping ratio ``zeta`` anywhere in
``[0, zeta_max]`` beside its frequency ``omega`` in ``[omega_lo, omega_hi]``
(:attr:`~imsc_opt.robust.modes.RobustProblem.zeta_max`; one mode or the two-mass
benchmark).

The damped mode ``q'' + 2 zeta omega q' + omega^2 q = b u`` (the modal equation (5.24) of
NASA CR-3760 with modal damping) has the roots ``lambda = -zeta omega + i omega_d`` and
its conjugate, ``omega_d = omega sqrt(1 - zeta^2)``.  The variable ``eta = q' -
conj(lambda) q`` obeys ``eta' = lambda eta + b u`` (``lambda + conj(lambda) = -2 zeta
omega``, ``lambda conj(lambda) = omega^2``), so a plan of jumps ``c_j`` at ``t_j``
(:class:`~imsc_opt.robust.modes.Plan`, ``sum_j c_j = 0``) gives exactly

    eta(T) = exp(lambda T) eta0 - (b / lambda) sum_j c_j exp(lambda (T - t_j)),

    q(T) = Im(eta(T)) / omega_d,    q'(T) = Re(eta(T)) - zeta omega q(T)

(:func:`damped_state`; at ``zeta = 0`` this is the undamped closed form of
:mod:`~imsc_opt.robust.modes`).  The residual keeps the problem's norm, on the physical
terminal state: the amplitude ``A = |q(T) + i q'(T) / omega|`` (so that ``omega^2 A^2 /
2`` is the mode's potential plus kinetic energy), relative to the move, or ``A^2 /
A_0^2`` with ``A_0 = |q0 + i v0 / omega|`` (the energy left over the initial energy, the
initial energy not depending on ``zeta``).  The robust constraint holds for every pair
``(omega, zeta)`` of the rectangle.

* The exchange's LP rows at a pair are linear in the levels as before
  (:func:`damped_rows`: the response of the level ``u_k`` on ``[t_k, t_{k+1}]`` is
  ``eta_k = (b / lambda) (exp(lambda (T - t_k)) - exp(lambda (T - t_{k+1})))``, mapped to
  ``q + i q' / omega`` by the real-linear map above).
* The scan is 2-D (:func:`worst_residual_2d`): a grid in ``omega`` times a few values of
  ``zeta`` (both ends included), then a bounded local maximisation in both variables
  around the grid's local maxima.
* The proof (:func:`prove_damped`) covers the rectangle by cells ``[a, b] x [z1, z2]``:
  on a cell of centre ``m`` and half-widths ``(r_w, r_z)``, Taylor's theorem with the
  integral remainder along the segment from ``m`` gives

      |Z(x)| <= max_corners |Z(m) + Z_w(m) d_w + Z_z(m) d_z|
                + sup|C_ww| r_w^2 + sup|C_wz| r_w r_z + sup|C_zz| r_z^2

  (``C`` the second-order Taylor coefficients, their suprema over the cell; the first
  term is convex in ``(d_w, d_z)``, so its maximum over the rectangle is at a corner).
  Every coefficient comes from second-order bivariate jets evaluated in ``arb`` ball
  arithmetic (at the point ``m`` for ``Z`` and its gradient, over the whole cell for the
  remainder), so the bound encloses every exact value, rounding included.  Cells are
  split in the direction whose first- and second-order spread is larger until all are
  proven, a centre or corner leaks (**refuted**), or the budget runs out (**not proven**, with the
  worst cell).
"""

from __future__ import annotations

import numpy as np
from flint import acb, arb

from imsc_opt.errors import InputError
from imsc_opt.robust.proof import (
    _EPS,
    RobustnessProof,
    _ball,
    _Terms,
    _threshold,
    _to_norm,
    _upper,
)

__all__ = ["damped_state", "damped_residual", "damped_rows", "zeta_values",
           "worst_residual_2d", "prove_damped", "ZETA_POINTS"]

#: Values of ``zeta`` of the 2-D scan (equally spaced, both ends included).
ZETA_POINTS = 5


def _lambda(omega, zeta):
    w = np.asarray(omega, dtype=float)
    z = np.asarray(zeta, dtype=float)
    wd = w * np.sqrt(1.0 - z ** 2)
    return -z * w + 1j * wd, wd


def _to_state(eta, omega, zeta, wd):
    """``q + i q' / omega`` from ``eta`` (module docstring): real-linear in ``eta``."""
    q = eta.imag / wd
    qd = eta.real - zeta * omega * q
    return q + 1j * qd / omega


def damped_state(problem, plan, omega, zeta) -> np.ndarray:
    """``q(T) + i q'(T) / omega`` of ``plan`` for the damped mode at every pair
    ``(omega[i], zeta[i])`` (broadcast), by the closed form of the module docstring."""
    w, z = np.broadcast_arrays(np.atleast_1d(np.asarray(omega, dtype=float)),
                               np.atleast_1d(np.asarray(zeta, dtype=float)))
    lam, wd = _lambda(w, z)
    T, b = float(problem.T), float(problem.gain)
    eta0 = float(problem.v0) - np.conj(lam) * float(problem.q0)
    tau = T - np.asarray(plan.times, dtype=float)
    S = np.exp(lam[:, None] * tau[None, :]) @ np.asarray(plan.jumps, dtype=float)
    eta = np.exp(lam * T) * eta0 - b / lam * S
    return _to_state(eta, w, z, wd)


def _norm(problem, amp, omega):
    if problem.norm == "amplitude":
        return amp / abs(float(problem.move))
    return amp ** 2 / (problem.q0 ** 2 + (problem.v0 / omega) ** 2)


def damped_residual(problem, plan, omega, zeta) -> np.ndarray:
    """The residual in the problem's norm at the pairs ``(omega, zeta)`` (module
    docstring)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    return _norm(problem, np.abs(damped_state(problem, plan, omega, zeta)),
                 np.broadcast_to(w, np.broadcast(w, np.atleast_1d(zeta)).shape))


def damped_rows(problem, omega: float, zeta: float):
    """``Z(omega, zeta) = z0 + R u`` for grid levels ``u`` (complex ``z0``, ``R``; module
    docstring), the rows of the exchange LP at one pair."""
    lam, wd = _lambda(float(omega), float(zeta))
    lam, wd = complex(lam), float(wd)
    T, b = float(problem.T), float(problem.gain)
    t = np.arange(problem.N + 1) * problem.dt
    e = np.exp(lam * (T - t))
    eta_k = b / lam * (e[:-1] - e[1:])
    eta_f = np.exp(lam * T) * (float(problem.v0) - np.conj(lam) * float(problem.q0))
    return (complex(_to_state(np.asarray(eta_f), omega, zeta, wd)),
            _to_state(eta_k, omega, zeta, wd))


def zeta_values(problem, points: int = ZETA_POINTS) -> np.ndarray:
    """The scan's damping ratios: ``points`` equal steps of ``[0, zeta_max]``."""
    return np.linspace(0.0, float(problem.zeta_max), int(points))


def worst_residual_2d(problem, plan, omegas: np.ndarray, refine: int = 24):
    """Local maxima of the residual over the rectangle: the grid ``omegas`` times
    :func:`zeta_values`, then bounded L-BFGS-B maximisation in both variables from the
    ``refine`` largest grid local maxima.  Returns ``(pairs, values)`` sorted by value,
    largest first (a search, not a bound: :func:`prove_damped` is the bound)."""
    from scipy.optimize import minimize

    zs = zeta_values(problem)
    W, Zt = np.meshgrid(omegas, zs, indexing="ij")
    r = damped_residual(problem, plan, W.ravel(), Zt.ravel()).reshape(W.shape)
    pad = np.pad(r, 1, constant_values=-np.inf)
    core = pad[1:-1, 1:-1]
    is_max = np.ones_like(r, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                is_max &= core >= pad[1 + di:pad.shape[0] - 1 + di,
                                      1 + dj:pad.shape[1] - 1 + dj]
    idx = np.argwhere(is_max)
    idx = idx[np.argsort(r[is_max])[::-1]][:int(refine)]
    dw = (omegas[-1] - omegas[0]) / max(omegas.size - 1, 1)
    dz = zs[1] - zs[0] if zs.size > 1 else 0.0
    pairs, vals = [], []
    for i, j in idx:
        w0, z0 = float(omegas[i]), float(zs[j])
        best = (w0, z0, float(r[i, j]))
        bw = (max(w0 - dw, omegas[0]), min(w0 + dw, omegas[-1]))
        bz = (max(z0 - dz, 0.0), min(z0 + dz, float(problem.zeta_max)))
        sol = minimize(lambda x: -damped_residual(problem, plan, x[0], x[1])[0],
                       [w0, z0], method="L-BFGS-B", bounds=[bw, bz],
                       options={"ftol": 1e-15, "gtol": 1e-12})
        if -sol.fun > best[2]:
            best = (float(sol.x[0]), float(sol.x[1]), float(-sol.fun))
        pairs.append(best[:2])
        vals.append(best[2])
    order = np.argsort(vals)[::-1]
    return [pairs[k] for k in order], np.asarray(vals)[order]


# ------------------------------------------------------------------ the 2-D proof
class _Jet:
    """A second-order bivariate Taylor jet ``c0 + cx dx + cy dy + cxx dx^2 + cxy dx dy +
    cyy dy^2`` with ``acb`` coefficients (``x = omega``, ``y = zeta``, both real)."""

    __slots__ = ("c",)

    def __init__(self, c):
        self.c = c

    @staticmethod
    def const(v):
        return _Jet([acb(v), acb(0), acb(0), acb(0), acb(0), acb(0)])

    def __add__(self, o):
        o = o if isinstance(o, _Jet) else _Jet.const(o)
        return _Jet([a + b for a, b in zip(self.c, o.c)])

    __radd__ = __add__

    def __neg__(self):
        return _Jet([-a for a in self.c])

    def __sub__(self, o):
        return self + (-(o if isinstance(o, _Jet) else _Jet.const(o)))

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if not isinstance(o, _Jet):
            o = acb(o)
            return _Jet([a * o for a in self.c])
        a0, ax, ay, axx, axy, ayy = self.c
        b0, bx, by, bxx, bxy, byy = o.c
        return _Jet([a0 * b0, a0 * bx + ax * b0, a0 * by + ay * b0,
                     a0 * bxx + ax * bx + axx * b0,
                     a0 * bxy + ax * by + ay * bx + axy * b0,
                     a0 * byy + ay * by + ayy * b0])

    __rmul__ = __mul__

    def compose(self, g0, g1, g2):
        """``g(self)`` from ``g(c0)``, ``g'(c0)`` and ``g''(c0) / 2``."""
        _, dx, dy, dxx, dxy, dyy = self.c
        return _Jet([g0, g1 * dx, g1 * dy, g1 * dxx + g2 * dx * dx,
                     g1 * dxy + 2 * g2 * dx * dy, g1 * dyy + g2 * dy * dy])

    def inv(self):
        a = self.c[0]
        return self.compose(1 / a, -1 / a ** 2, 1 / a ** 3)

    def map(self, f):
        return _Jet([acb(f(a)) for a in self.c])


class _DampedTerms:
    """The plan's jumps as balls (those of :class:`~imsc_opt.robust.proof._Terms`) with
    ``tau_j = T - t_j``, and the jet of ``Z = q + i q' / omega`` at a (ball) pair."""

    def __init__(self, problem, plan):
        base = _Terms(problem, plan)
        T = arb(float(problem.T))
        self.T, self.c, self.b = T, base.c, base.b
        self.tau = [T - t for t in base.t]
        self.q0, self.v0 = base.q0, base.v0

    def z_jet(self, w, z) -> _Jet:
        """The jet of ``Z`` at ``omega = w``, ``zeta = z`` (arb points or balls)."""
        W = _Jet([acb(w), acb(1), acb(0), acb(0), acb(0), acb(0)])
        Zt = _Jet([acb(z), acb(0), acb(1), acb(0), acb(0), acb(0)])
        a = (1 - Zt * Zt).c[0]
        s = (1 - Zt * Zt).compose(a.sqrt(), 1 / (2 * a.sqrt()), -1 / (8 * a * a.sqrt()))
        wd = W * s
        lam = -(Zt * W) + wd * acb(0, 1)
        l0 = lam.c[0]
        P = [acb(0), acb(0), acb(0)]
        for tau, c in zip(self.tau, self.c):
            p = (l0 * tau).exp() * c
            P[0] += p
            p = p * tau
            P[1] += p
            P[2] += p * tau / 2
        Pj = lam.compose(*P)
        eT = (l0 * self.T).exp()
        ej = lam.compose(eT, eT * self.T, eT * self.T * self.T / 2)
        eta0 = lam.map(lambda v: v.conjugate()) * (-acb(self.q0)) + acb(self.v0)
        eta = ej * eta0 - Pj * lam.inv() * acb(self.b)
        im = eta.map(lambda v: acb(v.imag))
        re = eta.map(lambda v: acb(v.real))
        q = im * wd.inv()
        qd = re - Zt * W * q
        return q + qd * W.inv() * acb(0, 1)


def _up(x) -> float:
    return _upper(x)


def _cell(terms: _DampedTerms, a, b, z1, z2):
    """``(bound, spread_w, spread_z)``: the rigorous bound of ``|Z|`` on the cell (module
    docstring) and each direction's share of its excess over ``|Z(m)|``."""
    mw, mz = 0.5 * (a + b), 0.5 * (z1 + z2)
    rw = arb(max(mw - a, b - mw) * (1 + 4 * _EPS) + 4 * _EPS * abs(mw))
    rz = arb(max(mz - z1, z2 - mz) * (1 + 4 * _EPS) + 4 * _EPS * abs(mz))
    c = terms.z_jet(arb(mw), arb(mz)).c
    ends = max(_up(abs(c[0] + sw * rw * c[1] + sz * rz * c[2]))
               for sw in (-1, 1) for sz in (-1, 1))
    C = terms.z_jet(_ball(a, b), _ball(z1, z2)).c
    rem = abs(C[3]) * rw ** 2 + abs(C[4]) * rw * rz + abs(C[5]) * rz ** 2
    spread_w = _up(rw * abs(c[1]) + abs(C[3]) * rw ** 2)
    spread_z = _up(rz * abs(c[2]) + abs(C[5]) * rz ** 2)
    return _up(arb(ends) + rem), spread_w, spread_z


def prove_damped(problem, plan, *, cells: int = 64, zeta_cells: int = 2,
                 max_cells: int = 200_000):
    """Prove (or refute) ``residual(omega, zeta) <= epsilon`` on the whole rectangle
    ``[omega_lo, omega_hi] x [0, zeta_max]`` (module docstring).

    Returns
    -------
    RobustnessProof
        As for the undamped proof; ``worst_cell`` is ``(a, b, zeta_1, zeta_2)`` and
        ``worst_point`` the ``omega`` of the largest residual at a cell centre or corner.
    """
    if cells < 1 or zeta_cells < 1:
        raise InputError("cells, zeta_cells", "at least 1", (cells, zeta_cells))
    lo, hi, zmax = float(problem.omega_lo), float(problem.omega_hi), float(problem.zeta_max)
    terms = _DampedTerms(problem, plan)
    we = np.linspace(lo, hi, cells + 1) if hi > lo else np.array([lo, lo])
    ze = np.linspace(0.0, zmax, zeta_cells + 1)
    stack = [(float(a), float(b), float(z1), float(z2))
             for a, b in zip(we[:-1], we[1:]) for z1, z2 in zip(ze[:-1], ze[1:])][::-1]
    count, max_bound = 0, 0.0
    worst_cell, worst_bound = (lo, hi, 0.0, zmax), -1.0
    worst_point, worst_value = lo, -1.0
    reason, refuted = "", False
    while stack:
        a, b, z1, z2 = stack.pop()
        count += 1
        mw, mz = 0.5 * (a + b), 0.5 * (z1 + z2)
        # the centre and the corners (a leak across a cell's corner is found there
        # rather than by splitting towards the edge of the leaking region)
        pw, pz = np.array([mw, a, a, b, b]), np.array([mz, z1, z2, z1, z2])
        vals = damped_residual(problem, plan, pw, pz)
        k = int(np.argmax(vals))
        val = float(vals[k])
        if val > worst_value:
            worst_point, worst_value = float(pw[k]), val
        if val > problem.epsilon:
            refuted, worst_cell = True, (a, b, z1, z2)
            reason = (f"residual {val:.6g} > epsilon {problem.epsilon:.6g} at omega = "
                      f"{pw[k]:.10g}, zeta = {pz[k]:.6g}: the plan leaks")
            break
        ub, sw, sz = _cell(terms, a, b, z1, z2)
        thr = _threshold(problem, b)
        bound = _to_norm(problem, ub, b)
        if ub <= thr:
            max_bound = max(max_bound, bound)
            continue
        if bound > worst_bound:
            worst_cell, worst_bound = (a, b, z1, z2), bound
        small = not (b - a > 1e-14 * max(1.0, b) or z2 - z1 > 1e-14)
        if count + len(stack) >= max_cells or small:
            reason = (f"not proven: the cell [{a:.12g}, {b:.12g}] x zeta [{z1:.6g}, "
                      f"{z2:.6g}] has a residual bound {bound:.6g} > epsilon "
                      f"{problem.epsilon:.6g} after {count} cells")
            break
        if (sw >= sz and b - a > 1e-14 * max(1.0, b)) or not z2 - z1 > 1e-14:
            stack.extend([(mw, b, z1, z2), (a, mw, z1, z2)])
        else:
            stack.extend([(a, b, mz, z2), (a, b, z1, mz)])
    proven = not reason
    if proven:
        worst_cell = (lo, hi, 0.0, zmax)
    return RobustnessProof(proven=proven, refuted=refuted, omega_lo=lo, omega_hi=hi,
                           tolerance=float(problem.epsilon),
                           max_bound=float(max_bound if proven else max(max_bound,
                                                                         worst_bound)),
                           cells=count, worst_cell=tuple(float(x) for x in worst_cell),
                           worst_point=float(worst_point), worst_value=float(worst_value),
                           reason=reason)
