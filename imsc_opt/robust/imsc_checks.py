"""Independent checks of robust IMSC (:mod:`imsc_opt.robust.imsc`), in the ``robust`` group
of ``imsc-opt verify``.

Nothing here uses the closed-form terminal state of :mod:`imsc_opt.robust.modes`, the
interval proof, or the per-mode independence the design relies on: the synthesised
actuator forces drive the **full coupled** system of the controlled modes,

    xi'' = -diag(omega)^2 xi + C F(t),     C = U_C^T B (4.9),

with every frequency drawn independently in its interval, propagated exactly step by step
by the matrix exponential of the system augmented with the (constant on a step) forces
(``scipy.linalg.expm``, all frequency points at once).  So a synthesis that does not give
each mode its own control (a wrong ``C^-1``), a mode plan that leaks, or a reported number
that is not the plan's own, fails:

* :func:`check_scan` (``robust.imsc_scan``): the total controlled residual energy at ``T``
  relative to the initial energy (at the same frequencies) on ``points`` seeded random
  frequency vectors of the box and its ``2^c`` corners, at most ``epsilon``;
* :func:`check_modes` (``robust.imsc_mode_bounds``): the same propagation per mode, the
  largest value over the points at most the mode's reported proven bound;
* :func:`check_fuel` (``robust.imsc_fuel``): ``sum_i sum_k |F_ik| dt`` of the forces, robust
  and nominal, against the reported ``J``, and the reported peak ratios ``|F_i| / M_i``;
* :func:`check_nominal_worst` (``robust.imsc_nominal_worst``): the nominal forces propagated
  at the per-mode worst frequencies the result reports, against its ``nominal_worst``;
* :func:`check_structure` (``robust.imsc_structure``): the robust forces on a perturbed
  lattice (stiffness +5 %) in **physical** coordinates, ``M q'' + K q = B F`` (2.59) from the
  case's impulse, one ``expm`` of the first-order system augmented with the forces over the
  uniform step, the final state projected on the perturbed modes (``xi = U^T M q``, 2.66),
  against the controlled, uncontrolled and spillover energies of
  :func:`~imsc_opt.robust.structure.forces_on_structures` (modal propagation), to
  :data:`~imsc_opt.sensitivity.structure_check.PHYSICAL_RTOL` of the initial energy.

Tolerance :data:`~imsc_opt.robust.checks.SCAN_SLACK` (relative) for the residuals, as the
single-mode checks; ``1e-12`` relative for the fuels.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.robust.checks import SCAN_SLACK
from imsc_opt.verify.result import CheckResult, check, not_applicable

__all__ = ["GROUPS", "CHECKS", "POINTS", "box_points", "coupled_terminal",
           "coupled_residuals", "check_scan", "check_modes", "check_fuel",
           "check_nominal_worst", "physical_uniform", "check_structure",
           "robust_imsc_checks"]

GROUPS = ("robust",)
#: Random frequency vectors of a scan (the corners are added).
POINTS = 200
#: Energy a mode at rest may show at ``T`` (relative to the initial energy): the rounding of
#: ``C C^-1 N`` (a few ``eps cond(C) |N|``) integrated over the horizon, squared, is far
#: below it; one per cent of epsilon's energy leaking into it is far above.
AT_REST_TOL = 1e-12
#: The perturbed lattice of :func:`check_structure`.
STRUCTURE_PERTURBATION = {"stiffness": 0.05, "mass": 0.0, "tension": 0.0}


def box_points(omega0, delta: float, points: int = POINTS, seed: int = 1) -> np.ndarray:
    """``points`` frequency vectors, each ``omega_r0 (1 + delta u_r)`` with ``u_r``
    uniform in ``[-1, 1]`` from a seeded generator (the same on every machine), then the
    ``2^c`` corners (``c <= 10``); shape ``(P, c)``."""
    w0 = np.asarray(omega0, dtype=float)
    u = np.random.default_rng(seed).uniform(-1.0, 1.0, (int(points), w0.size))
    if w0.size <= 10:
        corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * w0.size, indexing="ij"))
        u = np.vstack([u, corners.reshape(w0.size, -1).T])
    return w0 * (1 + delta * u)


def coupled_terminal(C, forces, dt: float, omegas, x0) -> np.ndarray:
    """``[xi(T), xi'(T)]`` of the coupled controlled modes (module docstring) at every
    frequency vector of ``omegas`` (shape ``(P, c)``) from ``x0`` (shape ``(c, 2)``) under
    ``forces`` (shape ``(c_act, N)``, constant on steps of ``dt``); shape ``(P, c, 2)``."""
    from scipy.linalg import expm

    C = np.asarray(C, dtype=float)
    F = np.asarray(forces, dtype=float)
    W = np.atleast_2d(np.asarray(omegas, dtype=float))
    P, c = W.shape
    m = F.shape[0]
    A = np.zeros((P, 2 * c + m, 2 * c + m))
    A[:, :c, c:2 * c] = np.eye(c)
    A[:, c:2 * c, :c] = -np.einsum("pi,ij->pij", W ** 2, np.eye(c))
    A[:, c:2 * c, 2 * c:] = C
    E = expm(A * dt)
    Phi, Gam = E[:, :2 * c, :2 * c], E[:, :2 * c, 2 * c:]
    x0 = np.asarray(x0, dtype=float)
    z = np.tile(np.concatenate([x0[:, 0], x0[:, 1]]), (P, 1))
    for k in range(F.shape[1]):
        z = np.einsum("pij,pj->pi", Phi, z) + Gam @ F[:, k]
    return np.stack([z[:, :c], z[:, c:]], axis=-1)


def coupled_residuals(result, omegas, nominal: bool = False):
    """``(total, per_mode)``: residual energies at ``T`` from :func:`coupled_terminal`,
    ``total`` relative to the controlled modes' initial energy at the same frequencies
    (shape ``(P,)``), ``per_mode`` each relative to its own (NaN for a mode at rest;
    shape ``(P, c)``)."""
    W = np.atleast_2d(np.asarray(omegas, dtype=float))
    x0 = np.array([[m.q0, m.v0] for m in result.modes])
    F = result.nominal_forces if nominal else result.forces
    zT = coupled_terminal(result.C, F, result.dt, W, x0)
    ET = 0.5 * (zT[:, :, 1] ** 2 + (W * zT[:, :, 0]) ** 2)
    E0 = 0.5 * (x0[None, :, 1] ** 2 + (W * x0[None, :, 0]) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        per = np.where(E0 > 0, ET / np.where(E0 > 0, E0, 1.0), np.nan)
    return ET.sum(axis=1) / E0.sum(axis=1), per


def check_scan(result, points: int = POINTS, seed: int = 1) -> CheckResult:
    """``robust.imsc_scan`` (module docstring)."""
    W = box_points([m.omega0 for m in result.modes], result.delta, points, seed)
    tot, _ = coupled_residuals(result, W)
    k = int(np.argmax(tot))
    return check("robust.imsc_scan", float(tot[k] / result.epsilon), 1 + SCAN_SLACK,
                 f"{W.shape[0]} frequency vectors of the box (+-{100 * result.delta:g} %, "
                 f"random and corners), coupled expm propagation of the synthesised forces: "
                 f"max total residual {tot[k]:.6g} (epsilon {result.epsilon:g}; proven "
                 f"bound {result.residual_bound:.6g})")


def check_modes(result, points: int = POINTS, seed: int = 2) -> CheckResult:
    """``robust.imsc_mode_bounds`` (module docstring): ``error`` is the largest ratio of a
    mode's propagated residual to its reported bound (a mode at rest: of its energy at
    ``T``, relative to the total initial energy, to :data:`AT_REST_TOL`)."""
    W = box_points([m.omega0 for m in result.modes], result.delta, points, seed)
    _, per = coupled_residuals(result, W)
    err, parts = 0.0, []
    x0 = np.array([[m.q0, m.v0] for m in result.modes])
    zT = coupled_terminal(result.C, result.forces, result.dt, W, x0)
    ET = 0.5 * (zT[:, :, 1] ** 2 + (W * zT[:, :, 0]) ** 2)
    E0 = (0.5 * (x0[None, :, 1] ** 2 + (W * x0[None, :, 0]) ** 2)).sum(axis=1)
    for r, m in enumerate(result.modes):
        if m.status == "at rest":                 # must stay at rest, up to rounding
            v = float((ET[:, r] / E0).max())
            e = v / AT_REST_TOL
            parts.append(f"mode {m.mode} at rest: energy {v:.2e} of the initial")
        else:
            v = float(np.nanmax(per[:, r]))
            e = v / m.residual_bound if m.residual_bound > 0 else float("inf")
            parts.append(f"mode {m.mode}: {v:.6g} <= {m.residual_bound:.6g}")
        err = max(err, e)
    return check("robust.imsc_mode_bounds", err, 1 + SCAN_SLACK,
                 f"{W.shape[0]} frequency vectors, coupled propagation, per mode against "
                 f"its proven bound: " + "; ".join(parts))


def check_fuel(result) -> CheckResult:
    """``robust.imsc_fuel`` (module docstring)."""
    errs, parts = [], []
    for name, F, J, ratio in (("robust", result.forces, result.fuel, result.peak_ratio),
                              ("nominal", result.nominal_forces, result.nominal_fuel,
                               result.nominal_peak_ratio)):
        F = np.asarray(F, dtype=float)
        fuel = float(np.abs(F).sum() * result.dt)
        peak = np.abs(F).max(axis=1) / np.asarray(result.bounds, dtype=float)
        errs.append(abs(fuel - J) / max(fuel, 1e-300))
        errs.append(float(np.abs(peak - np.asarray(ratio)).max()))
        parts.append(f"{name}: J {J:.10g} against sum |F| dt = {fuel:.10g}, peak "
                     f"|F_i|/M_i {peak.max():.4g}")
    return check("robust.imsc_fuel", max(errs), 1e-12, "; ".join(parts))


def check_nominal_worst(result) -> CheckResult:
    """``robust.imsc_nominal_worst`` (module docstring): the total and every mode's value
    (each relative to its own initial energy)."""
    W = np.array([[m.nominal_worst_omega for m in result.modes]])
    tot, per = coupled_residuals(result, W, nominal=True)
    v = float(tot[0])
    err = abs(v - result.nominal_worst) / max(abs(v), 1e-300)
    for r, m in enumerate(result.modes):
        if m.status == "robust":
            err = max(err, abs(per[0, r] - m.nominal_worst) / max(abs(per[0, r]), 1e-300))
    return check("robust.imsc_nominal_worst", err, 1e-9,
                 f"nominal forces at the reported worst frequencies, coupled propagation: "
                 f"total residual {v:.8g} against the reported {result.nominal_worst:.8g}; "
                 f"per mode " + ", ".join(f"{per[0, r]:.6g}" for r, m in
                                          enumerate(result.modes) if m.status == "robust"))


def physical_uniform(structure, B, q0, v0, forces, dt: float):
    """``(q(T), q'(T))`` of ``M q'' + K q = B F`` under forces constant on equal steps
    ``dt`` (shape ``(c, N)``): one ``expm`` of ``[[0, I, 0], [-M^-1 K, 0, M^-1 B],
    [0, 0, 0]] dt``, then ``N`` products (exact zero-order hold)."""
    from scipy.linalg import expm

    M, K = structure.M.toarray(), structure.K.toarray()
    n, c = M.shape[0], B.shape[1]
    Minv = np.linalg.inv(M)
    A = np.zeros((2 * n + c, 2 * n + c))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -Minv @ K
    A[n:2 * n, 2 * n:] = Minv @ B
    E = expm(A * dt)
    Phi, Gam = E[:2 * n, :2 * n], E[:2 * n, 2 * n:]
    z = np.concatenate([np.asarray(q0, float), np.asarray(v0, float)])
    for Fk in np.asarray(forces, dtype=float).T:
        z = Phi @ z + Gam @ Fk
    return z[:n], z[n:]


def check_structure(result, run=None, perturbation=None, case=None) -> CheckResult:
    """``robust.imsc_structure`` (module docstring); ``run`` is the
    :class:`~imsc_opt.robust.structure.PerturbedRun` to check (default computed here),
    ``case`` the case object (default loaded by the result's name)."""
    from imsc_opt.robust.structure import forces_on_structures
    from imsc_opt.sensitivity.structure_check import PHYSICAL_RTOL, impulse_velocity
    from imsc_opt.sensitivity.structure_perturb import perturbed_setup

    pert = dict(perturbation or STRUCTURE_PERTURBATION)
    case = result.case if case is None else case
    if run is None:
        run = forces_on_structures(case, result.piecewise(), delta=result.delta,
                                   perturbations=[pert]).runs[0]
    s = perturbed_setup(case, **pert)
    st = s.structure
    z0 = np.zeros(st.n_dof)
    U, w, c = s.modal.shapes, np.asarray(s.modal.frequencies, float), s.c
    x0 = np.column_stack([s.initial.displacement, s.initial.velocity])
    E0 = float(0.5 * (x0[:c, 1] ** 2 + (w[:c] * x0[:c, 0]) ** 2).sum())

    def split(q, v):
        xi, xid = U.T @ (st.M @ q), U.T @ (st.M @ v)
        E = 0.5 * (xid ** 2 + (w * xi) ** 2) / E0
        return float(E[:c].sum()), float(E[c:].sum())

    ctrl, unc = split(*physical_uniform(st, s.B, z0, impulse_velocity(s.case, st),
                                        result.forces, result.dt))
    _, spill = split(*physical_uniform(st, s.B, z0, z0, result.forces, result.dt))
    err = max(abs(ctrl - run.controlled), abs(unc - run.uncontrolled),
              abs(spill - run.spillover))
    return check("robust.imsc_structure", err, PHYSICAL_RTOL,
                 "robust IMSC forces on the lattice perturbed "
                 + ", ".join(f"{k} {100 * v:+g} %" for k, v in pert.items())
                 + f", physical expm against modal: controlled {ctrl:.8g} / "
                   f"{run.controlled:.8g}, uncontrolled {unc:.8g} / {run.uncontrolled:.8g}, "
                   f"spillover {spill:.8g} / {run.spillover:.8g}")


def robust_imsc_checks(ctx) -> list:
    """Robust IMSC of the case (+-5 %, epsilon 0.01, 60 steps) and its checks; ``n/a``
    without an actuator set, without an excited controlled mode, with a controlled rigid
    mode, or with a robust mode problem proven infeasible at the case's horizon."""
    from imsc_opt.errors import CertificationError
    from imsc_opt.robust.imsc import robust_imsc

    names = ("robust.imsc_scan", "robust.imsc_mode_bounds", "robust.imsc_fuel",
             "robust.imsc_nominal_worst", "robust.imsc_structure")
    case = ctx.case
    if not (case.actuators or case.actuator_dofs):
        return [not_applicable(n, "no actuator set: no IMSC to make robust") for n in names]
    s = ctx.setup
    w = np.asarray(s.omega_controlled, dtype=float)
    if np.any(w <= 0):
        return [not_applicable(n, "a controlled rigid-body mode (no relative frequency "
                                  "error)") for n in names]
    if not any(s.initial.displacement[r] or s.initial.velocity[r] for r in range(s.c)):
        return [not_applicable(n, "no controlled mode is excited by the case's initial "
                                  "state") for n in names]
    try:
        res = robust_imsc(s, delta=0.05, epsilon=0.01, steps=60)
    except CertificationError as exc:
        if "infeasible (proven" not in str(exc):
            raise
        return [not_applicable(n, f"a mode's robust problem has no plan at the case's "
                                  f"horizon (proven): {exc}") for n in names]
    out = [check_scan(res), check_modes(res), check_fuel(res), check_nominal_worst(res)]
    if case.is_modal or case.lattice is None:
        out.append(not_applicable("robust.imsc_structure", "no lattice to perturb (a modal "
                                  "case or a model file)"))
    else:
        out.append(check_structure(res, case=case))
    tag = " [robust IMSC, +-5 %, 60 steps]"
    return [CheckResult(name=c.name, passed=c.passed, error=c.error, tolerance=c.tolerance,
                        detail=c.detail + tag, status=c.status) for c in out]


CHECKS = [robust_imsc_checks]
