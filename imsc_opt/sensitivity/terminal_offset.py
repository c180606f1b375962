"""The terminal offset of a modal plan applied, switch times frozen, to a perturbed mode.

A plan of :mod:`imsc_opt.minfuel` drives its nominal mode to rest; applied unchanged to a
mode whose frequency, control gain or initial state differ, it leaves a terminal state
``dx(t_f)``.  The plan's control is piecewise constant, so the terminal state is the
exact propagation (5.78-5.81) written as one sum over its arcs ``[s_k, e_k]`` of level
``u_k`` (centre ``c_k``, duration ``d_k``):

``x1(t_f) = x1 cos(w t_f) + x2 sin(w t_f)/w + sum_k 2 u_k sin(w (t_f - c_k)) sin(w d_k/2)/w^2``,
``x2(t_f) = -x1 w sin(w t_f) + x2 cos(w t_f) + sum_k 2 u_k cos(w (t_f - c_k)) sin(w d_k/2)/w``

(the differences of cosines and sines of the arcs' ends in product form, free of
cancellation).  A frequency error ``w' = w (1 + eps)`` enters it nonlinearly: its first
and second derivatives in ``eps`` are those of this expression, carried exactly by
second-order forward differentiation (:class:`Jet`); a gain ``u' = (1 + g) u`` and an
initial state ``x0 + dx0`` enter linearly, so their first-order offset is exact and the
second order is zero.  Energies are the perturbed mode's, ``(x2^2 + w'^2 x1^2) / 2``, as a
fraction of the initial state's.  A rigid-body mode (``w = 0``) has no frequency to
perturb.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class Jet:
    """Second-order forward-mode value ``(f, f', f'')`` of a function of one variable
    (numpy arrays; exact derivatives of the operations below)."""

    __slots__ = ("v", "d", "dd")

    def __init__(self, v, d=0.0, dd=0.0):
        self.v, self.d, self.dd = v, d, dd

    @staticmethod
    def _j(x):
        return x if isinstance(x, Jet) else Jet(x)

    def __add__(self, o):
        o = Jet._j(o)
        return Jet(self.v + o.v, self.d + o.d, self.dd + o.dd)

    __radd__ = __add__

    def __neg__(self):
        return Jet(-self.v, -self.d, -self.dd)

    def __sub__(self, o):
        return self + (-Jet._j(o))

    def __rsub__(self, o):
        return Jet._j(o) - self

    def __mul__(self, o):
        o = Jet._j(o)
        return Jet(self.v * o.v, self.d * o.v + self.v * o.d,
                   self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd)

    __rmul__ = __mul__

    def reciprocal(self):
        r = 1.0 / self.v
        return Jet(r, -self.d * r * r, (2.0 * self.d * self.d * r - self.dd) * r * r)

    def __truediv__(self, o):
        return self * Jet._j(o).reciprocal()

    def __rtruediv__(self, o):
        return Jet._j(o) * self.reciprocal()

    def sin(self):
        s, c = np.sin(self.v), np.cos(self.v)
        return Jet(s, c * self.d, c * self.dd - s * self.d * self.d)

    def cos(self):
        s, c = np.sin(self.v), np.cos(self.v)
        return Jet(c, -s * self.d, -s * self.dd - c * self.d * self.d)


def _arcs(plan):
    s, e, u = (np.asarray(v, dtype=float) for v in (plan.starts, plan.ends, plan.levels))
    on = u != 0
    return s[on], e[on], u[on]


def terminal_state(plan, omega=None, gain=1.0, x0=None, t_final=None, starts=None,
                   ends=None, levels=None):
    """Exact terminal state of ``plan``'s control applied to the mode ``(omega, x0)`` with
    the control scaled by ``gain`` (module formula), vectorised over ``omega``.

    ``omega`` may be a :class:`Jet` (derivatives in a parameter of it); default the plan's.
    ``starts, ends, levels`` replace the plan's control arcs (a plan with moved switches).
    Returns ``(x1, x2)`` at ``t_final`` (default the plan's final time).
    """
    w = plan.omega if omega is None else omega
    X = np.asarray(plan.x0 if x0 is None else x0, dtype=float)
    if starts is None:
        s, e, u = _arcs(plan)
    else:
        s, e, u = (np.asarray(v, dtype=float) for v in (starts, ends, levels))
    tf = float(plan.final_time if t_final is None else t_final)
    u = gain * u
    if not isinstance(w, Jet) and np.all(np.asarray(w) == 0.0):
        d = e - s
        x2 = X[1] + np.sum(u * d)
        x1 = X[0] + X[1] * tf + np.sum(u * d * (tf - 0.5 * (s + e)))
        return x1, x2
    W = w if isinstance(w, Jet) else Jet(np.asarray(w, dtype=float))
    shape = np.shape(W.v)
    Wc = Jet(*(np.asarray(np.broadcast_to(q, shape), dtype=float)[..., None]
               for q in (W.v, W.d, W.dd)))
    c = 0.5 * (s + e)
    h = (Wc * (0.5 * (e - s))).sin()
    ph = Wc * (tf - c)
    inv = Wc.reciprocal()
    t1 = (ph.sin() * h) * (2.0 * u) * inv * inv
    t2 = (ph.cos() * h) * (2.0 * u) * inv
    wt = W * tf
    sw, cw = wt.sin(), wt.cos()
    x1 = cw * X[0] + sw * W.reciprocal() * X[1] + Jet(t1.v.sum(-1), t1.d.sum(-1), t1.dd.sum(-1))
    x2 = -(W * sw) * X[0] + cw * X[1] + Jet(t2.v.sum(-1), t2.d.sum(-1), t2.dd.sum(-1))
    if isinstance(w, Jet):
        return x1, x2
    return x1.v, x2.v


def energy(x1, x2, omega):
    """Modal energy ``(x2^2 + w^2 x1^2) / 2`` (per unit modal mass)."""
    return 0.5 * (np.asarray(x2) ** 2 + (np.asarray(omega) * np.asarray(x1)) ** 2)


def residual_energy(plan, rel_freq=0.0, gain=1.0, dx0=(0.0, 0.0)):
    """Exact residual energy of ``plan`` applied to a mode with frequency
    ``w (1 + rel_freq)`` (vectorised over ``rel_freq``), control gain ``gain`` and initial
    state ``x0 + dx0``, as a fraction of that mode's initial energy."""
    eps = np.asarray(rel_freq, dtype=float)
    wp = plan.omega * (1.0 + eps)
    X = np.asarray(plan.x0, dtype=float) + np.asarray(dx0, dtype=float)
    x1, x2 = terminal_state(plan, wp, gain, X)
    return energy(x1, x2, wp) / energy(X[0], X[1], wp)


@dataclass(frozen=True)
class Offset:
    """Terminal offset of a plan under one perturbation, to first and second order.

    Attributes
    ----------
    parameter : str
        ``"omega"`` (relative frequency error ``eps``), ``"bound"`` (relative gain error of
        the control, ``g``) or ``"x1"``, ``"x2"`` (initial-state error, modal units).
    first, second : tuple of float
        ``d x(t_f) / dp`` and ``d^2 x(t_f) / dp^2`` (``[xi, xi']``); exact propagation
        differentiated (:func:`terminal_state`); ``second`` is 0 for the linear ones.
    """

    parameter: str
    first: tuple
    second: tuple

    def predict(self, delta: float, order: int = 2) -> np.ndarray:
        """Predicted ``dx(t_f)`` for a perturbation ``delta`` (first or second order)."""
        f, s = np.asarray(self.first), np.asarray(self.second)
        return delta * f + (0.5 * delta * delta * s if order >= 2 else 0.0)

    def to_dict(self) -> dict:
        return {"parameter": self.parameter, "first": list(self.first),
                "second": list(self.second)}


def terminal_offsets(plan) -> tuple:
    """The :class:`Offset` of a plan for every perturbation that applies to it
    (``omega`` for elastic modes only).  The nominal terminal state (~0) is the plan's."""
    out = []
    if plan.omega > 0:
        x1, x2 = terminal_state(plan, Jet(plan.omega, plan.omega, 0.0))
        out.append(Offset("omega", (float(x1.d), float(x2.d)), (float(x1.dd), float(x2.dd))))
    f1, f2 = terminal_state(plan, None, 1.0, np.zeros(2))   # forced response: d/dg
    out.append(Offset("bound", (float(f1), float(f2)), (0.0, 0.0)))
    for k, name in enumerate(("x1", "x2")):
        e = np.zeros(2)
        e[k] = 1.0
        p1, p2 = terminal_state(plan, None, 0.0, e)          # free response of e_k
        out.append(Offset(name, (float(p1), float(p2)), (0.0, 0.0)))
    return tuple(out)
