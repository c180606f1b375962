"""An independent check of the perturbed-lattice residuals: physical coordinates.

:func:`~imsc_opt.sensitivity.structure_perturb.structure_perturbation` propagates the
nominal forces in the perturbed modal coordinates.  Here the same forces drive the full
``M q'' + K q = B F`` of the perturbed lattice (2.59), written as the first-order system
``z' = A z + b``, ``A = [[0, I], [-M^-1 K, 0]]``, propagated interval by interval by the
matrix exponential of the system augmented with the constant force (an exact zero-order
hold, ``scipy.linalg.expm``), from the case's impulse ``q(0) = 0``,
``q'(0) = M^-1 I sum_d w_d e_d`` (no modal initial state used).  The final state is then
projected on the perturbed modes (``xi = U^T M q``, 2.66) to split its energy into the
controlled and uncontrolled modes; the spillover is the same simulation from rest.

Tolerance: both sides are exact up to rounding.  ``expm`` (scaling and squaring, Pade 13)
of ``A dt`` carries a relative error of a few ``eps * ||A dt||``, with ``||A dt||`` up to
the lattice's ``w_max dt`` of ~10^3 (2,590 rad/s over arcs of up to ~1 s) and beyond
through ``M^-1 K``'s norm, the modal side ~1e-15 per arc; over the ~100 intervals of the
plans the two agree to 5e-13 to 4e-11 of the initial energy (measured on Ch. VI and the
free lattice, nominal and perturbed by up to 5 %).  :data:`PHYSICAL_RTOL` = 1e-8 of the
initial energy leaves more than two orders for that, while a modal model that ignores the change
of the mode shapes under a 5 % perturbation misses by ~1e-3 (the planted fault of the
tests).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.threads import single_thread_blas

#: agreement required of the modal and the physical energies, as a fraction of the
#: initial energy (module docstring)
PHYSICAL_RTOL = 1e-8

#: the relative perturbations of the checked single-parameter runs (``imsc-opt
#: sensitivity --parameter``, the report's sensitivity section, ``imsc-opt verify``)
STEPS = (-0.05, 0.05)


def physical_state(structure, B, q0, v0, forces):
    """``(q(T), q'(T))`` of ``M q'' + K q = B F(t)`` under piecewise-constant forces.

    Parameters
    ----------
    structure : Structure
        ``M`` (positive definite) and ``K``.
    B : ndarray, shape (n_dof, c)
        Actuator placement (4.8).
    q0, v0 : ndarray, shape (n_dof,) or (n_dof, m)
        Initial displacement and velocity; with ``m`` columns, ``m`` initial states
        propagated under the same forces at once (one matrix exponential per interval).
    forces : PiecewiseForces
    """
    import scipy.linalg as sla

    M, K = structure.M.toarray(), structure.K.toarray()
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.zeros((2 * n + 1, 2 * n + 1))
    A[:n, n:2 * n] = np.eye(n)
    A[n:2 * n, :n] = -Minv @ K
    z = np.concatenate([np.asarray(q0, float), np.asarray(v0, float)])
    times = np.asarray(forces.times, float)
    F = np.asarray(forces.forces, float).reshape(B.shape[1], times.size - 1)
    G = Minv @ B
    with single_thread_blas():   # ~100 small expm: threads only contend (and reround)
        for k in range(times.size - 1):
            A[n:2 * n, 2 * n] = G @ F[:, k]
            Z = sla.expm(A * (times[k + 1] - times[k]))
            drive = Z[:2 * n, 2 * n]
            z = Z[:2 * n, :2 * n] @ z + (drive if z.ndim == 1 else drive[:, None])
    return z[:n], z[n:]


def impulse_velocity(case, structure) -> np.ndarray:
    """``q'(0+) = M^-1 I`` of the case's impulse (at a node or at DOFs, with its
    direction), from the DOF map alone."""
    dm = structure.dof_map
    if case.impulse_at is not None:
        dofs = [dm.dof_index(int(g), int(k)) for g, k in case.impulse_at]
        w = np.ones(1) if case.impulse_direction is None else \
            np.asarray(case.impulse_direction, float)
    elif case.impulse_node is not None and case.initial_modal is None \
            and case.initial_field is None:
        dofs, w = [dm.dof_index(case.impulse_node, case.impulse_dof)], np.ones(1)
    else:
        raise InputError("CASE", "a case whose initial condition is an impulse (the "
                         "physical check starts from q'(0) = M^-1 I)", case.name)
    e = np.zeros(structure.n_dof)
    np.add.at(e, dofs, case.impulse_magnitude * w)
    return np.linalg.solve(structure.M.toarray(), e)


@dataclass(frozen=True)
class PropagationCheck:
    """The modal residual energies of one plan against the physical simulation.

    Attributes
    ----------
    plan : str
        ``"imsc"`` or ``"global_optimum"``.
    modal, physical : dict
        ``controlled``, ``uncontrolled``, ``spillover``: fractions of the initial energy,
        from the modal propagation and from the physical simulation.
    error : float
        The largest difference of the three.
    tolerance : float
    passed : bool
    """

    plan: str
    modal: dict
    physical: dict
    error: float
    tolerance: float
    passed: bool

    def to_dict(self) -> dict:
        return {"plan": self.plan, "modal": dict(self.modal), "physical": dict(self.physical),
                "error": self.error, "tolerance": self.tolerance, "passed": self.passed}


def _split(setup, q, v, E0) -> tuple[float, float]:
    U, w, c = setup.modal.shapes, setup.modal.frequencies, setup.c
    M = setup.structure.M
    xi, xid = U.T @ (M @ q), U.T @ (M @ v)
    E = 0.5 * (xid**2 + (w * xi) ** 2) / E0
    return float(E[:c].sum()), float(E[c:].sum())


def check_propagation(result, setup, nominal, tolerance: float = PHYSICAL_RTOL
                      ) -> tuple[PropagationCheck, ...]:
    """Check a perturbed-lattice result against the physical simulation, both plans.

    ``result`` is a :class:`~imsc_opt.sensitivity.structure_perturb.PerturbationResult`
    of the perturbed lattice ``setup``
    (:func:`~imsc_opt.sensitivity.structure_perturb.perturbed_setup`); both plans of
    ``nominal`` are simulated.

    Returns
    -------
    tuple of PropagationCheck
        IMSC, then the global optimum.
    """
    st = setup.structure
    v0 = impulse_velocity(setup.case, st)
    z0 = np.zeros(st.n_dof)
    out = []
    for name, res, forces in (("imsc", result.imsc, nominal.imsc),
                              ("global_optimum", result.global_optimum,
                               nominal.global_optimum)):
        q, v = physical_state(st, setup.B, np.zeros((st.n_dof, 2)),
                              np.column_stack([v0, z0]), forces)   # impulse, rest
        c, u = _split(setup, q[:, 0], v[:, 0], result.initial_energy)
        _, s = _split(setup, q[:, 1], v[:, 1], result.initial_energy)
        phys = {"controlled": c, "uncontrolled": u, "spillover": s}
        modal = {"controlled": res.controlled, "uncontrolled": res.uncontrolled,
                 "spillover": res.spillover}
        err = max(abs(modal[k] - phys[k]) for k in phys)
        out.append(PropagationCheck(plan=name, modal=modal, physical=phys, error=float(err),
                                    tolerance=float(tolerance),
                                    passed=bool(err <= tolerance)))
    return tuple(out)


def check_structure_perturbation(case=None, stiffness: float = 0.0, mass: float = 0.0,
                                 tension: float = 0.0, *, nominal=None,
                                 tolerance: float = PHYSICAL_RTOL):
    """:func:`~imsc_opt.sensitivity.structure_perturb.structure_perturbation` and its
    :func:`check_propagation` (what ``imsc-opt verify`` can run): ``(result, checks)``."""
    from imsc_opt.cases import Case, load_case
    from imsc_opt.sensitivity.structure_perturb import nominal_forces, perturbed_residual

    case = case if isinstance(case, Case) else load_case(case)
    nominal = nominal or nominal_forces(case)
    r, s = perturbed_residual(case, nominal, stiffness, mass, tension)
    return r, check_propagation(r, s, nominal, tolerance)


def checked_steps(case, parameter: str, *, nominal=None, steps=STEPS,
                  tolerance: float = PHYSICAL_RTOL) -> tuple:
    """:func:`check_structure_perturbation` of one lattice parameter (``stiffness``,
    ``mass`` or ``tension``) at each relative perturbation of ``steps`` (default
    :data:`STEPS`, +-5 %): a tuple of ``(result, checks)``, one per step, in order.

    The nominal plans are computed once (or taken from ``nominal``).  What ``imsc-opt
    sensitivity --parameter`` prints, the report's sensitivity section shows and
    ``imsc-opt verify`` checks.
    """
    from imsc_opt.cases import Case, load_case
    from imsc_opt.sensitivity.structure_perturb import nominal_forces

    case = case if isinstance(case, Case) else load_case(case)
    nominal = nominal or nominal_forces(case)
    return tuple(check_structure_perturbation(case, **{parameter: float(d)}, nominal=nominal,
                                              tolerance=tolerance) for d in steps)
