"""Proofs of the robust coupled plan (:mod:`~imsc_opt.robust.coupled`): per mode over its
whole frequency interval and the gain box, then the energy sum; the exchange's scan; the
infeasibility certificate.

Per mode ``r`` the quantity bounded is the sufficient amplitude of the module docstring
of :mod:`~imsc_opt.robust.coupled`,

    B_r(omega) = |W_r(omega, 0)| + gamma sum_i |C_ri| |V_i(omega)|
               >= |W_r(omega, g)|   for every |g_i| <= gamma,

and the claim proven is ``B_r(omega) <= sqrt 2 b_r / omega`` for every ``omega`` of
``I_r`` (so ``E_r <= b_r^2`` on the whole box).  On a cell ``[a, b]`` each modulus is
bounded by the Taylor bound of :mod:`~imsc_opt.robust.proof` (``_cell_bound``: ball
arithmetic, the value and derivative at the centre and a ball enclosure of the second
derivative over the cell), the terms added in ball arithmetic, against the allowance's
lower bound ``sqrt 2 b_r / b`` at the cell's right end; unproven cells are split until
proven, a leak is found (``gamma = 0``: the exact ``omega |W_r| / sqrt 2 > b_r`` at a
cell centre; with gains the sufficient bound is not the residual, so a failing centre
only stops the proof as "not proven"), or the budget runs out.

The levels ``u_r = sum_i C_ri F_ik`` that drive mode ``r`` are enclosed from the floats
``C_ri`` and ``F_ik`` in ball arithmetic (not from their float products), every grid
time ``j T / N`` kept.  :func:`energy_certificate` then bounds ``sum_r b_r^2 / E_0`` in
ball arithmetic with ``E_0`` at the box's low end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from flint import arb

from imsc_opt.robust.coupled_model import (
    CoupledRobustProblem,
    _relaxation_cost,
    _upper_bounds,
    box_dual_bound,
    mode_carrier,
    relaxation_rows,
)
from imsc_opt.robust.exchange import _elastic_rows
from imsc_opt.robust.modes import Plan
from imsc_opt.robust.proof import MAX_CELLS, _cell_bound, _Terms, _upper

__all__ = ["ModeProof", "prove_mode", "energy_certificate", "scan_modes",
           "sufficient_amplitude", "infeasibility_certificate"]

_EPS = float(np.finfo(float).eps)
_SQ2 = float(np.sqrt(2.0))


@dataclass(frozen=True)
class ModeProof:
    """Outcome of :func:`prove_mode` for one mode.

    Attributes
    ----------
    mode : int
        1-based controlled mode.
    proven, refuted : bool
    omega_lo, omega_hi : float
    budget : float
        ``b_r`` (``sqrt`` of energy, problem's units).
    max_bound : float
        Largest proven bound of ``omega B_r / sqrt 2`` over the cells (at most
        ``budget`` when proven).
    cells : int
    worst_cell : (float, float)
    worst_point, worst_value : float
        Largest ``omega B_r(omega) / sqrt 2`` evaluated at a cell centre, and where.
    reason : str
    """

    mode: int
    proven: bool
    refuted: bool
    omega_lo: float
    omega_hi: float
    budget: float
    max_bound: float
    cells: int
    worst_cell: tuple
    worst_point: float
    worst_value: float
    reason: str

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v)
                for k, v in self.__dict__.items()}


def _full_plan(levels, T: float) -> Plan:
    """A grid plan with every grid time kept (also zero jumps): the ball enclosure then
    replaces the jumps without dropping any."""
    u = np.asarray(levels, dtype=float)
    N = u.size
    c = np.concatenate([[0.0], u]) - np.concatenate([u, [0.0]])
    return Plan(times=np.arange(N + 1) * (float(T) / N), jumps=c, levels=u.copy())


def _mode_terms(problem: CoupledRobustProblem, F, r: int):
    """``(terms_0, [(weight, terms_i)])``: ball data of ``W_r(., 0)`` and of the gain
    terms (module docstring)."""
    F = np.asarray(F, dtype=float)
    C = problem.C
    u = C[r] @ F
    t0 = _Terms(mode_carrier(problem, r), _full_plan(u, problem.T))
    lev = [arb(0)] + [sum((arb(float(C[r, i])) * arb(float(F[i, k]))
                           for i in range(problem.m)), arb(0))
                      for k in range(problem.N)] + [arb(0)]
    t0.c = [lev[j] - lev[j + 1] for j in range(problem.N + 1)]
    gains = []
    if problem.gamma > 0:
        rest = mode_carrier(problem, r, free=False)
        for i in range(problem.m):
            if C[r, i] != 0:
                w = arb(float(problem.gamma)) * abs(arb(float(C[r, i])))
                gains.append((w, _Terms(rest, _full_plan(F[i], problem.T))))
    return t0, gains


def _responses(problem, omegas, r: int):
    """``R`` rows (per step, unit gain) and ``z0`` of mode ``r`` at each frequency."""
    car = mode_carrier(problem, r)
    rows = [_elastic_rows(car, float(w)) for w in omegas]
    return np.array([z for z, _ in rows]), np.vstack([R for _, R in rows])


def sufficient_amplitude(problem: CoupledRobustProblem, F, r: int, omegas) -> np.ndarray:
    """``omega B_r(omega) / sqrt 2`` (module docstring) at each frequency (floats: a
    search, not a bound)."""
    w = np.atleast_1d(np.asarray(omegas, dtype=float))
    z0, R = _responses(problem, w, r)
    F = np.asarray(F, dtype=float)
    amp = np.abs(z0 + R @ (problem.C[r] @ F))
    if problem.gamma > 0:
        amp = amp + problem.gamma * np.abs(R @ F.T) @ np.abs(problem.C[r])
    return w * amp / _SQ2


def scan_modes(problem: CoupledRobustProblem, F, b, samples, eta: float,
               points: int = 2000):
    """The exchange's scan: per mode, ``omega B_r / sqrt 2`` over a dense grid of ``I_r``;
    returns (new samples per mode: the grid's local maxima above ``(1 - eta) b_r``, at
    most 12, not already sampled; the largest ratio to ``b_r`` per mode)."""
    new, worst = [], []
    for r in range(problem.c):
        lo, hi = float(problem.omega_lo[r]), float(problem.omega_hi[r])
        n = int(max(points, 50 * (hi - lo) * problem.T / (2 * np.pi)))
        w = np.linspace(lo, hi, n)
        v = sufficient_amplitude(problem, F, r, w) / max(float(b[r]), 1e-300)
        worst.append(float(v.max()))
        idx = [i for i in range(n) if (i == 0 or v[i] >= v[i - 1])
               and (i == n - 1 or v[i] >= v[i + 1]) and v[i] > 1 - eta / 2]
        idx = sorted(idx, key=lambda i: -v[i])[:12]
        cand = [float(w[i]) for i in idx if min(abs(w[i] - s) for s in samples[r])
                > 1e-12 * hi]
        new.append(cand)
    return new, np.asarray(worst)


def prove_mode(problem: CoupledRobustProblem, F, r: int, budget: float, *,
               cells: int = 64, max_cells: int | None = None) -> ModeProof:
    """Prove ``omega B_r(omega) / sqrt 2 <= budget`` on the whole ``I_r`` (module
    docstring), or say why not."""
    max_cells = max_cells or MAX_CELLS
    lo, hi = float(problem.omega_lo[r]), float(problem.omega_hi[r])
    t0, gains = _mode_terms(problem, F, r)
    bud = arb(float(budget)) * arb(2).sqrt()
    edges = np.linspace(lo, hi, cells + 1)
    stack = [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:])][::-1]
    count, max_bound, worst_bound = 0, 0.0, -1.0
    worst_cell, worst_point, worst_value = (lo, hi), lo, -1.0
    reason, refuted = "", False
    while stack:
        a, b = stack.pop()
        count += 1
        m = 0.5 * (a + b)
        val = float(sufficient_amplitude(problem, F, r, m)[0])
        if val > worst_value:
            worst_point, worst_value = m, val
        if val > budget:
            worst_cell = (a, b)
            if problem.gamma == 0:
                refuted = True
                reason = (f"sqrt(E_{r + 1}) = {val:.6g} > its budget {budget:.6g} at omega "
                          f"= {m:.10g}: the plan leaks")
            else:
                reason = (f"the gain-box bound {val:.6g} exceeds the budget {budget:.6g} "
                          f"at omega = {m:.10g}")
            break
        ub = arb(_cell_bound(t0, a, b))
        for wgt, ti in gains:
            ub = ub + wgt * arb(_cell_bound(ti, a, b))
        ubf = _upper(ub)
        thr = float((bud / arb(b)).lower()) * (1 - 2 * _EPS)
        bound = ubf * b / _SQ2
        if ubf <= thr:
            max_bound = max(max_bound, bound)
            continue
        if bound > worst_bound:
            worst_cell, worst_bound = (a, b), bound
        if count + len(stack) >= max_cells or not b - a > 1e-14 * max(1.0, b):
            reason = (f"not proven: the cell [{a:.12g}, {b:.12g}] has a bound {bound:.6g} "
                      f"> the budget {budget:.6g} after {count} cells")
            break
        stack.extend([(m, b), (a, m)])
    proven = not reason
    return ModeProof(mode=r + 1, proven=proven, refuted=refuted, omega_lo=lo, omega_hi=hi,
                     budget=float(budget),
                     max_bound=float(max_bound if proven else max(max_bound, worst_bound)),
                     cells=count, worst_cell=(lo, hi) if proven else
                     (float(worst_cell[0]), float(worst_cell[1])),
                     worst_point=float(worst_point), worst_value=float(worst_value),
                     reason=reason)


def energy_certificate(problem: CoupledRobustProblem, budgets) -> float:
    """A rigorous upper bound of ``sum_r b_r^2 / E_0`` (``E_0`` at the box's low end,
    the smallest), in ball arithmetic."""
    num = sum((arb(float(x)) ** 2 for x in budgets), arb(0))
    e0 = sum((arb(float(w)) ** 2 * arb(float(q)) ** 2 + arb(float(v)) ** 2
              for w, q, v in zip(problem.omega_lo, problem.q0, problem.v0)), arb(0)) / 2
    return _upper(num / e0)


def infeasibility_certificate(problem: CoupledRobustProblem, samples, cuts):
    """A proof that the relaxation on ``samples`` (hence the robust problem) has no plan,
    or None: the Farkas LP ``max -lam^T h - sum_k upper_k s_k``, ``s >= -(A^T lam)``,
    ``sum lam = 1``; a positive value, the multipliers scaled past the largest possible
    cost over the box ``2 sum_i M_i T`` and evaluated by
    :func:`~imsc_opt.robust.coupled_model.box_dual_bound`, certifies it (weak duality)."""
    from scipy.optimize import linprog

    A, h = relaxation_rows(problem, samples, cuts)
    ub = _upper_bounds(problem)
    nr, nx = A.shape
    c = np.concatenate([h, ub])
    A_ub = np.hstack([-A.T, -np.eye(nx)])
    A_eq = np.concatenate([np.ones(nr), np.zeros(nx)])[None, :]
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(nx), A_eq=A_eq, b_eq=[1.0],
                  bounds=[(0, None)] * (nr + nx), method="highs")
    if res.status != 0 or not -res.fun > 0:
        return None
    top = 2 * float(problem.bounds.sum() * problem.T)   # cost of x = upper (p = n = M)
    lam = res.x[:nr] * (2 * (top + 1) / (-res.fun))
    cost = _relaxation_cost(problem)
    lb = box_dual_bound(cost, A, h, ub, lam)
    return lb if lb.certified > top else None
