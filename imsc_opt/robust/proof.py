"""A rigorous proof that a plan's residual stays within its tolerance over a whole
frequency interval (ball arithmetic, python-flint's ``arb``).

``arb`` rather than :mod:`mpmath.iv`: the same guarantee (an enclosure of every exact
value) at about a hundredth of the cost, which is what makes an adaptive proof of a few
thousand cells of a hundred terms take a fraction of a second.

The residual amplitude is ``|W(omega)|`` with ``W`` a finite sum of ``exp(i omega t_j)``
terms (:mod:`imsc_opt.robust.modes`).  On a cell ``[a, b]`` of centre ``m`` and width
``h``, Taylor's theorem with the integral remainder (valid for complex-valued ``W``) gives
for every ``omega`` in the cell

    |W(omega)| <= max_{s = +-h/2} |W(m) + s W'(m)| + (h^2 / 8) sup_[a,b] |W''|

(``|W(m) + s W'(m)|`` is convex in ``s``, so its maximum over ``[-h/2, h/2]`` is at an
end).  ``W(m)`` and ``W'(m)`` are evaluated in ball arithmetic at the point ``m``,
``sup |W''|`` by the ball extension of its closed form over the whole cell (every jump
time ``t_j = j T / N`` and every jump ``c_j`` enclosed as well), so the right side is an
upper bound of the true residual, rounding included.  The cell is **proven** when this
bound is at most the tolerance (``epsilon |move|`` for the amplitude norm; for the energy
norm ``sqrt(epsilon) A_0(b)``, ``A_0 = |q0 + i v0 / omega|`` being smallest at the cell's
right end).  Otherwise it is split in two, until every cell is proven, a point where the
residual exceeds the tolerance is found (**refuted**: a leak), or the cell budget runs out
(**not proven**, with the worst cell).  With an uncertain actuator gain the proof is run
at both end gains (``RobustProblem.gain_error``: the residual is convex in the gain).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from flint import acb, arb

from imsc_opt.errors import InputError
from imsc_opt.robust.modes import Plan, RobustProblem, residual

__all__ = ["RobustnessProof", "prove_robustness", "MAX_CELLS"]

#: Cell budget of one proof (a plan whose margin needs more is reported "not proven").
MAX_CELLS = 200_000
_EPS = float(np.finfo(float).eps)
_TINY = 1e-300


@dataclass(frozen=True)
class RobustnessProof:
    """Outcome of :func:`prove_robustness`.

    Attributes
    ----------
    proven : bool
        Every cell's rigorous bound is within the tolerance.
    refuted : bool
        A point of the interval has a residual above the tolerance (exact closed form).
    omega_lo, omega_hi : float
        The interval examined.
    tolerance : float
        ``epsilon`` (the residual's norm is the problem's).
    max_bound : float
        Largest proven upper bound of the residual over the cells (in the problem's norm):
        the certified ``max residual`` when ``proven``.
    cells : int
        Cells examined (initial and subdivided).
    worst_cell : (float, float)
        The cell with the largest bound (the refuting cell when refuted).
    worst_point, worst_value : float
        The largest residual evaluated at a cell centre, and where.
    reason : str
        Why not proven ("" when proven).
    """

    proven: bool
    refuted: bool
    omega_lo: float
    omega_hi: float
    tolerance: float
    max_bound: float
    cells: int
    worst_cell: tuple
    worst_point: float
    worst_value: float
    reason: str

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in self.__dict__.items()}


def _ball(a: float, b: float):
    """An arb ball containing ``[a, b]`` (float end points, enlarged by rounding)."""
    m = 0.5 * (a + b)
    r = max(m - a, b - m)
    r = r * (1 + 8 * _EPS) + 4 * _EPS * abs(m)
    return arb(m, r)


class _Terms:
    """The plan's jumps as balls: ``t_j`` (exactly ``j T / N`` for a grid plan) and
    ``c_j`` (``u_{j-1} - u_j`` from the levels for a grid plan)."""

    def __init__(self, problem: RobustProblem, plan: Plan):
        T, N = arb(float(problem.T)), int(problem.N)
        if plan.levels is not None:
            idx = [int(round(float(t) * N / float(problem.T))) for t in plan.times]
            u = [0.0] + [float(x) for x in plan.levels] + [0.0]
            self.t = [arb(j) * T / N for j in idx]
            self.c = [arb(u[j]) - arb(u[j + 1]) for j in idx]
        else:
            self.t = [arb(float(t)) for t in plan.times]
            self.c = [arb(float(c)) for c in plan.jumps]
        self.b = arb(float(problem.gain))
        self.q0 = arb(float(problem.q0))
        self.v0 = arb(float(problem.v0))

    def w_parts(self, w, order: int) -> list:
        """``W^(j)`` for ``j = 0..order`` as acb balls at the arb ``w`` (the closed forms
        of :func:`~imsc_opt.robust.modes.w_derivatives`, in ball arithmetic)."""
        S = [acb(0) for _ in range(order + 1)]
        for t, c in zip(self.t, self.c):
            p = acb(0, w * t).exp() * c
            for lv in range(order + 1):
                S[lv] += p
                p = p * acb(0, t)
        b, v0, q0 = self.b, self.v0, self.q0
        out = [q0 + acb(0, v0 / w) + b * S[0] / w ** 2]
        if order >= 1:
            out.append(acb(0, -v0 / w ** 2) - 2 * b * S[0] / w ** 3 + b * S[1] / w ** 2)
        if order >= 2:
            out.append(acb(0, 2 * v0 / w ** 3) + 6 * b * S[0] / w ** 4
                       - 4 * b * S[1] / w ** 3 + b * S[2] / w ** 2)
        return out


def _upper(x) -> float:
    """A float at least every value of the arb ball ``x``."""
    return float(x.upper()) * (1 + 2 * _EPS) + _TINY


def _cell_bound(terms: _Terms, a: float, b: float) -> float:
    """Rigorous upper bound of ``|W|`` on ``[a, b]`` (module docstring)."""
    m = 0.5 * (a + b)
    mb = arb(m)
    # |omega - m| <= r on the cell, the float subtractions' rounding included
    r = arb(max(m - a, b - m) * (1 + 4 * _EPS) + 4 * _EPS * abs(m))
    w0, w1 = terms.w_parts(mb, 1)
    ends = max(_upper(abs(w0 + s * r * w1)) for s in (-1, 1))
    (w2,) = terms.w_parts(_ball(a, b), 2)[2:]
    rem = r ** 2 / 2 * abs(w2)
    return _upper(arb(ends) + rem)


def _threshold(problem: RobustProblem, b: float) -> float:
    """A lower bound of the amplitude allowed on a cell ending at ``b``."""
    eps = arb(float(problem.epsilon))
    if problem.norm == "amplitude":
        t = eps * abs(arb(float(problem.move)))
    else:
        a0 = (arb(float(problem.q0)) ** 2 + (arb(float(problem.v0)) / arb(b)) ** 2).sqrt()
        t = eps.sqrt() * a0
    return float(t.lower()) * (1 - 2 * _EPS)


def _to_norm(problem: RobustProblem, amp: float, omega: float) -> float:
    if problem.norm == "amplitude":
        return amp / abs(float(problem.move))
    return amp ** 2 / (problem.q0 ** 2 + (problem.v0 / omega) ** 2)


def prove_robustness(problem: RobustProblem, plan: Plan, *, cells: int = 64,
                     max_cells: int = MAX_CELLS,
                     omega_lo: float | None = None,
                     omega_hi: float | None = None) -> RobustnessProof:
    """Prove (or refute) ``residual(omega) <= epsilon`` on the whole frequency interval
    of an undamped problem (``zeta_max = 0``; the ``(omega, zeta)`` rectangle of a damped
    one is :func:`~imsc_opt.robust.damping.prove_damped`'s).

    Parameters
    ----------
    problem : RobustProblem
    plan : Plan
        A grid plan's jumps are enclosed from its levels and the exact grid ``j T / N``.
    cells : int
        Initial equal cells (subdivided adaptively).
    max_cells : int
        Budget; beyond it the result is "not proven" with the worst cell.
    omega_lo, omega_hi : float, optional
        Another interval than the problem's.

    Returns
    -------
    RobustnessProof
    """
    if problem.zeta_max:                  # the (omega, zeta) rectangle: 2-D cells
        raise InputError("problem", "an undamped problem (zeta_max = 0; a damped one is "
                         "proven by imsc_opt.robust.damping.prove_damped)", problem.zeta_max)
    if problem.gain_error:                # the end gains suffice (RobustProblem)
        parts = [prove_robustness(problem.at_gain(g), plan, cells=cells,
                                  max_cells=max_cells, omega_lo=omega_lo,
                                  omega_hi=omega_hi) for g in problem.gains]
        bad = next((q for q in parts if not q.proven), None)
        worst = max(parts, key=lambda q: q.worst_value)
        return RobustnessProof(
            proven=bad is None, refuted=any(q.refuted for q in parts),
            omega_lo=parts[0].omega_lo, omega_hi=parts[0].omega_hi,
            tolerance=parts[0].tolerance, max_bound=max(q.max_bound for q in parts),
            cells=sum(q.cells for q in parts),
            worst_cell=(bad or worst).worst_cell, worst_point=worst.worst_point,
            worst_value=worst.worst_value,
            reason="" if bad is None else f"at the end gain of the interval: {bad.reason}")
    lo = float(problem.omega_lo if omega_lo is None else omega_lo)
    hi = float(problem.omega_hi if omega_hi is None else omega_hi)
    if not 0 < lo <= hi:
        raise InputError("omega_lo, omega_hi", "0 < omega_lo <= omega_hi", (lo, hi))
    if cells < 1:
        raise InputError("cells", "at least 1", cells)
    terms = _Terms(problem, plan)
    edges = np.linspace(lo, hi, cells + 1) if hi > lo else np.array([lo, lo])
    stack = [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:])][::-1]
    count, max_bound = 0, 0.0
    worst_cell, worst_bound = (lo, hi), -1.0
    worst_point, worst_value = lo, -1.0
    reason, refuted = "", False
    while stack:
        a, b = stack.pop()
        count += 1
        m = 0.5 * (a + b)
        val = float(residual(problem, plan, m)[0])
        if val > worst_value:
            worst_point, worst_value = m, val
        if val > problem.epsilon:
            refuted, worst_cell = True, (a, b)
            reason = (f"residual {val:.6g} > epsilon {problem.epsilon:.6g} at omega = "
                      f"{m:.10g}: the plan leaks")
            break
        ub = _cell_bound(terms, a, b)
        thr = _threshold(problem, b)
        bound = _to_norm(problem, ub, b)
        if ub <= thr:
            max_bound = max(max_bound, bound)
            continue
        if bound > worst_bound:
            worst_cell, worst_bound = (a, b), bound
        if count + len(stack) >= max_cells or not b - a > 1e-14 * max(1.0, b):
            reason = (f"not proven: the cell [{a:.12g}, {b:.12g}] has a residual bound "
                      f"{bound:.6g} > epsilon {problem.epsilon:.6g} after {count} cells")
            break
        stack.extend([(m, b), (a, m)])
    proven = not reason
    if proven:
        worst_cell = (lo, hi)
    return RobustnessProof(proven=proven, refuted=refuted, omega_lo=lo, omega_hi=hi,
                           tolerance=float(problem.epsilon),
                           max_bound=float(max_bound if proven else max(max_bound,
                                                                         worst_bound)),
                           cells=count, worst_cell=(float(worst_cell[0]),
                                                    float(worst_cell[1])),
                           worst_point=float(worst_point), worst_value=float(worst_value),
                           reason=reason)
