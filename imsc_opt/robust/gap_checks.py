"""Independent checks of the robust decomposition gap (:mod:`~imsc_opt.robust.gap`), part
of the ``robust`` group of ``imsc-opt verify``.

Nothing here calls robust IMSC, the coupled exchange or their proofs:

* :func:`check_gap_feasible` propagates the robust IMSC forces exactly through the full
  coupled modal system (:func:`~imsc_opt.robust.coupled_checks.terminal_energy`, one
  ``expm`` per point) at the random points and corners of the frequency box, and checks
  ``|F_i| <= M_i``: the IMSC plan must be a plan of the coupled robust problem, which is
  what makes the gap's lower end meaningful;
* :func:`check_gap_duality`: its fuel ``sum |F_ik| dt``, recomputed from the forces, is
  not below the coupled optimum's certified lower bound (weak duality: a lower bound
  above a feasible plan's fuel proves a wrong certificate);
* :func:`check_gap_interval`: the printed ratio interval holds ``J_imsc_robust / upper``
  and ``J_imsc_robust / lower`` recomputed from the recomputed fuel.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.checks import SCAN_SLACK
from imsc_opt.robust.coupled_checks import SCAN_BOX_POINTS, box_points, terminal_energy
from imsc_opt.verify.result import CheckResult, check, not_applicable

__all__ = ["GROUPS", "CHECKS", "check_gap_feasible", "check_gap_duality",
           "check_gap_interval", "robust_gap_checks", "NAMES"]

GROUPS = ("robust",)
NAMES = ("robust.gap_imsc_feasible", "robust.gap_weak_duality", "robust.gap_interval")


def _fuel(gap) -> float:
    F = np.asarray(gap.imsc_forces, dtype=float)
    return float(np.sum(np.abs(F)) * gap.problem.dt)


def check_gap_feasible(gap, points: int = SCAN_BOX_POINTS) -> CheckResult:
    """Robust IMSC's forces on the coupled problem: the largest relative residual energy
    over ``epsilon`` at the box points (gains nominal), and the bounds ``|F_i| <= M_i``
    (a force above its bound fails whatever the residual)."""
    p = gap.problem
    F = np.asarray(gap.imsc_forces, dtype=float)
    W, _ = box_points(p, points)
    zero = np.zeros(p.m)
    e = np.array([terminal_energy(p, F, w, zero) for w in W])
    k = int(np.argmax(e))
    peak = float(np.max(np.abs(F) / np.asarray(p.bounds, dtype=float)[:, None]))
    err = float(e[k] / p.epsilon) if peak <= 1 + 1e-12 else float("inf")
    return check(NAMES[0], err, 1 + SCAN_SLACK,
                 f"robust IMSC forces on the coupled system, {len(e)} points of the box "
                 f"(+-{100 * p.delta:g} %): max relative residual energy {e[k]:.6g} "
                 f"(epsilon {p.epsilon:g}); peak |F_i| / M_i {peak:.4g}")


def check_gap_duality(gap, rtol: float = 1e-9) -> CheckResult:
    """``lower <= J_imsc_robust`` with the fuel recomputed from the forces; ``error`` is
    ``max(0, lower - J) / J``."""
    J = _fuel(gap)
    err = max(0.0, gap.global_lower - J) / J
    return check(NAMES[1], err, rtol,
                 f"J_imsc_robust = {J:.8g} (recomputed) >= certified lower bound "
                 f"{gap.global_lower:.8g} of the coupled optimum")


def check_gap_interval(gap, rtol: float = 1e-12) -> CheckResult:
    """The printed ``[ratio_lower, ratio_upper]`` against ``J / upper`` and ``J / lower``
    from the recomputed fuel, and the printed fuel against the recomputed one."""
    J = _fuel(gap)
    lo, hi = J / gap.global_upper, J / gap.global_lower
    err = max(abs(gap.ratio_lower - lo) / lo, abs(gap.ratio_upper - hi) / hi,
              abs(gap.imsc_fuel - J) / J)
    return check(NAMES[2], err, rtol,
                 f"gap in [{gap.ratio_lower:.6g}, {gap.ratio_upper:.6g}] = J_imsc_robust / "
                 f"[{gap.global_upper:.6g}, {gap.global_lower:.6g}]")


def robust_gap_checks(ctx) -> list:
    """The robust gap of the case at the verify settings (+-5 %, epsilon 0.01, the
    coupled plan of ``ctx.robust_coupled``, robust IMSC on the same grid); ``n/a`` with
    the reason where either plan does not exist."""
    from imsc_opt.robust.gap import robust_gap

    names = ("robust.gap_imsc_feasible", "robust.gap_weak_duality", "robust.gap_interval")
    case = ctx.case
    if not (case.actuators or case.actuator_dofs):
        return [not_applicable(n, "no actuator set: no decomposition") for n in names]
    if case.coupled_only:
        return [not_applicable(n, "fewer actuators than modes: IMSC does not apply")
                for n in names]
    try:
        plan = ctx.robust_coupled
        gap = robust_gap(ctx.setup, delta=plan.problem.delta, epsilon=plan.problem.epsilon,
                         steps=plan.problem.N, coupled=plan)
    except InputError as exc:
        return [not_applicable(n, f"no robust gap: {exc}") for n in names]
    except CertificationError as exc:
        if "infeasible (proven" not in str(exc):
            raise                               # not certified: the check fails
        return [not_applicable(n, f"a robust problem has no plan (proven): {exc}")
                for n in names]
    out = [check_gap_feasible(gap), check_gap_duality(gap), check_gap_interval(gap)]
    tag = f" [robust gap, +-{100 * gap.delta:g} %, N = {gap.steps}]"
    return [CheckResult(name=c.name, passed=c.passed, error=c.error, tolerance=c.tolerance,
                        detail=c.detail + tag, status=c.status) for c in out]


CHECKS = [robust_gap_checks]
