"""Independent checks of a robust coupled plan (:mod:`~imsc_opt.robust.coupled`), part of
the ``robust`` group of ``imsc-opt verify``.

Nothing here evaluates the closed form ``W_r`` or the ball-arithmetic proofs:

* :func:`check_coupled_scan` propagates the plan's forces exactly through the **full**
  coupled modal system (:func:`~imsc_opt.optimum.fuel_problem.modal_system`, all
  controlled modes at once, input matrix ``C diag(1 + g)``), one zero-order-hold
  ``expm`` per parameter point (:meth:`~imsc_opt.optimum.fuel_problem.FuelProblem.
  discretize`), at random points of the box (frequencies **and** gains, a seeded
  generator independent of the design's samples) and at its two extreme corners, and
  fails on any relative residual energy ``sum_r (xi_r'^2 + omega_r^2 xi_r^2) / (2 E_0)``
  above ``epsilon``;
* :func:`check_coupled_fuel` re-evaluates the fuel: ``upper`` is ``sum |F_ik| dt`` with
  ``|F_ik| <= M_i``, and ``lower`` is the weak-duality value of the relaxation rebuilt
  from propagated unit responses (each mode's step map by ``expm``) at the multipliers
  the plan carries (the relaxation's gains restated here: nominal, or the two uniform
  corners ``+-gamma``); the reported lower bound must not exceed it.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.checks import ROW_ACCURACY, SCAN_SLACK, _step_maps, lower_bound_check
from imsc_opt.verify.result import CheckResult, check, not_applicable

__all__ = ["GROUPS", "CHECKS", "SCAN_BOX_POINTS", "VERIFY_STEPS", "box_points",
           "terminal_energy", "check_coupled_scan", "check_coupled_fuel",
           "coupled_plan_checks"]

GROUPS = ("robust",)
#: Random parameter points of the verify scan (one ``expm`` of the coupled system each).
SCAN_BOX_POINTS = 400
#: Grid steps of the coupled plan that ``imsc-opt verify`` solves (fewer than the
#: command's default, to keep the campaign's time: the check is the same).
VERIFY_STEPS = 40
#: Controlled modes beyond which ``imsc-opt verify`` does not solve the coupled robust
#: problem (n/a with the reason: the LP grows with modes times samples).
VERIFY_MAX_MODES = 6


def box_points(problem, points: int = SCAN_BOX_POINTS, seed: int = 20261224):
    """``(omegas (n, c), gains (n, m))``: the box's two extreme corners (all
    frequencies low with all gains low, all high with all high) and ``points`` uniform
    random points (a fixed seed: the same points on every machine)."""
    rng = np.random.default_rng(seed)
    lo, hi, gam = problem.omega_lo, problem.omega_hi, problem.gamma
    W = np.vstack([lo, hi, lo + (hi - lo) * rng.random((points, problem.c))])
    G = np.vstack([np.full(problem.m, -gam), np.full(problem.m, gam),
                   gam * (2 * rng.random((points, problem.m)) - 1)])
    return W, G


def terminal_energy(problem, forces, omega, gains) -> float:
    """Residual energy of the controlled modes at ``T`` relative to ``E_0(omega)``, by
    exact ``expm`` propagation of the coupled system (module docstring)."""
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system

    w = np.asarray(omega, dtype=float)
    A, B = modal_system(w, problem.C * (1 + np.asarray(gains, dtype=float))[None, :])
    x0 = np.ravel(np.column_stack([problem.q0, problem.v0]))
    fp = fuel_problem(A, B, x0, problem.T, problem.bounds)
    Ad, Bd, _ = fp.discretize(problem.N)
    x = x0.copy()
    for k in range(problem.N):
        x = Ad @ x + Bd @ forces[:, k]
    e = float(np.sum(x[1::2] ** 2 + w ** 2 * x[0::2] ** 2) / 2)
    return e / problem.energy0(w)


def check_coupled_scan(plan, points: int = SCAN_BOX_POINTS,
                       name: str = "robust.coupled_scan") -> CheckResult:
    """The plan's relative residual energy at the box points of :func:`box_points`;
    ``error`` is the largest over ``epsilon``, the tolerance ``1 + SCAN_SLACK``."""
    p = plan.problem
    W, G = box_points(p, points)
    e = np.array([terminal_energy(p, plan.forces, w, g) for w, g in zip(W, G)])
    k = int(np.argmax(e))
    return check(name, float(e[k] / p.epsilon), 1 + SCAN_SLACK,
                 f"{len(e)} points of the box (+-{100 * p.delta:g} % frequencies, "
                 f"+-{100 * p.gamma:g} % gains), expm of the coupled system: max relative "
                 f"residual energy {e[k]:.6g} (epsilon {p.epsilon:g}) at omega/omega0 = "
                 + ", ".join(f"{x:.4f}" for x in W[k] / p.omega0))


def _unit_rows(problem, r: int, omega: float):
    """``(W_free, W_k)`` of mode ``r`` at ``omega`` from propagated responses: the
    terminal state ``Z = Z_free + sum_k u_k Z_k`` of a unit-gain mode, ``W = e^{i w T}
    Z`` (the row convention of :func:`imsc_opt.robust.coupled_model.relaxation_rows`)."""
    N = problem.N
    E = _step_maps(omega, problem.dt, 1.0)[0]
    F, col = E[:2, :2], E[:2, 2]
    resp = np.zeros((N, 2))
    acc = col.copy()
    for k in range(N - 1, -1, -1):
        resp[k] = acc
        acc = F @ acc
    free = np.linalg.matrix_power(F, N) @ np.array([problem.q0[r], problem.v0[r]])
    ph = np.exp(1j * omega * problem.T)
    return ph * (free[0] + 1j * free[1] / omega), ph * (resp[:, 0] + 1j * resp[:, 1] / omega)


def check_coupled_fuel(plan, name: str = "robust.coupled_fuel_certificate") -> list:
    """``<name>.upper`` and ``<name>.lower`` (module docstring)."""
    from imsc_opt.robust.exchange import POLYGON_SIDES

    p, fi = plan.problem, plan.fuel_interval
    F = np.asarray(plan.forces, dtype=float)
    fuel = float(np.abs(F).sum() * p.dt)
    over = float(max(np.max(np.abs(F) - p.bounds[:, None]), 0.0))
    up = check(f"{name}.upper", (abs(fi.upper - fuel) + over) / max(fuel, 1e-300), 1e-12,
               f"reported fuel {fi.upper:.12g} against sum |F_ik| dt = {fuel:.12g}, "
               f"max |F_ik| - M_i = {over:.2e}")
    K, c, m, N = POLYGON_SIDES, p.c, p.m, p.N
    gains = [np.zeros(m)] if p.gamma == 0 else [np.full(m, -p.gamma), np.full(m, p.gamma)]
    nb = c * len(gains)
    rot = np.exp(-2j * np.pi * np.arange(K) / K)
    A, h = [], []
    units = [[_unit_rows(p, r, float(w)) for w in plan.samples[r]] for r in range(c)]
    for gi, g in enumerate(gains):
        for r in range(c):
            for w, (zf, zk) in zip(plan.samples[r], units[r]):
                G = np.kron((p.C[r] * (1 + g))[None, :], (rot[:, None] * zk[None, :]).real)
                Bc = np.zeros((K, nb))
                Bc[:, gi * c + r] = -np.sqrt(2.0) / float(w)
                A.append(np.hstack([G, -G, Bc]))
                h.append(-(rot * zf).real)
    e0 = p.energy0(p.omega_hi)
    for gi, bs in plan.cuts:
        row = np.zeros(2 * m * N + nb)
        row[2 * m * N + gi * c:2 * m * N + (gi + 1) * c] = bs
        A.append(row[None, :])
        h.append([np.sqrt(p.epsilon * e0) * float(np.linalg.norm(bs))])
    A, h = np.vstack(A), np.concatenate(h)
    lam = np.maximum(np.asarray(fi.multipliers, dtype=float), 0.0)
    if lam.size != A.shape[0]:
        return [up, check(f"{name}.lower", float("nan"), 0.0,
                          f"{lam.size} multipliers for {A.shape[0]} rows: not re-evaluable")]
    Mv = np.repeat(p.bounds, N)
    ub = np.concatenate([Mv, Mv, np.full(nb, np.sqrt(p.epsilon * e0))])
    cost = np.concatenate([np.full(2 * m * N, p.dt), np.zeros(nb)])
    value = -float(lam @ h) + float(np.sum(ub * np.minimum(cost + A.T @ lam, 0.0)))
    allow = ROW_ACCURACY * float(np.abs(A).max()) * float(lam.sum()) * (float(ub.sum()) + 1)
    return [up, lower_bound_check(f"{name}.lower", fi.lower, value, allow, fuel)]


def coupled_plan_checks(ctx) -> list:
    """The coupled robust plan of the case (+-5 % frequencies, epsilon 0.01, nominal
    gains, :data:`VERIFY_STEPS` steps), checked by :func:`check_coupled_scan` and
    :func:`check_coupled_fuel`; ``n/a`` with the reason for a case without actuators,
    with a rigid or unexcited set of controlled modes, or beyond
    :data:`VERIFY_MAX_MODES`."""
    names = ("robust.coupled_scan", "robust.coupled_fuel_certificate.upper",
             "robust.coupled_fuel_certificate.lower", "robust.coupled_proof")
    case = ctx.case
    if not (case.actuators or case.actuator_dofs):
        return [not_applicable(n, "no actuator set: no coupled problem") for n in names]
    if ctx.setup.c > VERIFY_MAX_MODES:
        return [not_applicable(n, f"{ctx.setup.c} controlled modes, beyond the verify "
                                  f"budget of {VERIFY_MAX_MODES}") for n in names]
    try:
        plan = ctx.robust_coupled
    except InputError as exc:
        return [not_applicable(n, f"no coupled robust problem: {exc}") for n in names]
    except CertificationError as exc:
        if "infeasible (proven" not in str(exc):
            raise                               # not certified: the check fails
        return [not_applicable(n, f"the coupled robust problem has no plan (proven): "
                                  f"{exc}") for n in names]
    p = plan.problem
    out = [check_coupled_scan(plan)] + check_coupled_fuel(plan)
    out.append(check("robust.coupled_proof", 0.0 if plan.robust else float("nan"), 0.0,
                     f"{plan.status}: energy bound {plan.energy_bound:.6g} (epsilon "
                     f"{p.epsilon:g}) from {sum(q.cells for q in plan.proofs)} proven cells"
                     + (f"; {plan.reason}" if plan.reason else "")))
    tag = f" [{p.c} modes, {p.m} actuators, +-5 %, N = {p.N}]"
    return [CheckResult(name=c.name, passed=c.passed, error=c.error, tolerance=c.tolerance,
                        detail=c.detail + tag, status=c.status) for c in out]


CHECKS = [coupled_plan_checks]
