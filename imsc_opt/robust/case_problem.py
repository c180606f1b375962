"""The robust problem of a rest-to-rest move case: one rigid and one elastic mode driven
by one actuator, from a case file (the packaged ``two_mass`` benchmark or a user's own).

A **move case** has two controlled modes, one a rigid-body mode (``omega = 0``) and one
elastic, a single actuator, and a ``[target]``: the displacement the structure is moved to
and left at rest (an equilibrium: a rigid-body displacement, checked by
:func:`imsc_opt.control_setup.control_setup`).  From the case's modal analysis (canonical,
mass-normalised shapes ``phi``; modal input gains ``c = phi^T B``, (4.9)) the problem of
:class:`~imsc_opt.robust.modes.RobustProblem` is built in physical units:

* the rigid coordinate ``y`` is the displacement of the target DOF that moves most,
  ``y = phi_r[j] eta_r``, so ``y'' = phi_r[j] c_r u`` (``rigid_gain``) and the ``move`` is
  that DOF's target displacement;
* the elastic coordinate ``q`` is the mode's largest relative displacement between two
  moved (target) DOFs, ``q = s eta_e`` with ``s = max_i phi_e[i] - min_i phi_e[i]`` over
  the target DOFs, signed so that ``q'' = -omega^2 q + b u`` has ``b = s c_e > 0``;
* the bound is the actuator's, the frequency the elastic mode's, the initial elastic
  state the case's (``q0 = s eta_e(0)``, ``v0 = s eta_e'(0)``), the rigid mode from rest;
  the residual is the amplitude ``sqrt(q(T)^2 + (q'(T)/omega)^2)`` relative to the move.

For the two-mass benchmark (``m1 = m2 = 1``, spring ``k``, force on mass 1, move of 1)
this is ``y = (x1 + x2) / 2`` with ``y'' = u / 2`` and ``q = x1 - x2`` with
``q'' = -2 k q + u``: :func:`~imsc_opt.robust.modes.two_mass`, the library's definition
(``tests/test_robust_cli.py`` checks that the two agree).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.robust.modes import RobustProblem, _delta

__all__ = ["MOVE_HORIZON", "is_move_case", "move_problem", "two_mass_form"]

#: Default horizon (s) of a move case's robust problem: the benchmark's (the literature's
#: T = 10 for the two-mass move).
MOVE_HORIZON = 10.0

#: Relative agreement of the rigid mode's initial state with the target (a move from rest
#: at the origin), as the modal analysis gives it.
_REST_RTOL = 1e-9


def is_move_case(case) -> bool:
    """Whether a loaded case can be a move case (a target, one actuator, two controlled
    modes); :func:`move_problem` checks the modes themselves."""
    return (case.target is not None and case.n_actuators == 1
            and case.controlled_modes == 2)


def move_problem(setup, *, delta: float, epsilon: float, horizon: float | None = None,
                 steps: int = 200) -> tuple[RobustProblem, str]:
    """The robust problem of a move case's control setup (module docstring) and the
    one-line note of its bound.

    Parameters
    ----------
    setup : ControlSetup
        Of a move case (``control_setup(case, imsc=False)``).
    delta, epsilon : float
        Relative frequency error and residual amplitude relative to the move.
    horizon : float, optional
        ``T`` (default :data:`MOVE_HORIZON`).
    steps : int

    Raises
    ------
    InputError
        A case that is not a move case (naming ``CASE`` and what is missing), an elastic
        mode the actuator does not move, a rigid mode that does not start at rest at the
        origin.
    """
    case = setup.case
    what = ("a rest-to-rest move case: a [target], one actuator, two controlled modes (one "
            "rigid, one elastic)")
    if not is_move_case(case):
        raise InputError("CASE", what, case.name)
    w = np.asarray(setup.omega_controlled, dtype=float)
    rigid = [k for k in range(2) if w[k] <= 0]
    if len(rigid) != 1:
        raise InputError("CASE", what, f"{case.name}: controlled frequencies "
                         f"{', '.join(f'{x:.6g}' for x in w)} rad/s")
    r, e = rigid[0], 1 - rigid[0]
    dofs, values = case.target
    rows = [setup.dof_row(g, k, "target.dofs") for g, k in dofs]
    phi = setup.modal.shapes
    j = int(np.argmax(np.abs(values)))
    move = float(values[j])
    cr, ce = float(setup.C[r, 0]), float(setup.C[e, 0])
    pe = phi[rows, e]
    s = float(pe.max() - pe.min())
    if not s > 0:
        raise InputError("target.dofs", "at least two DOFs the elastic mode moves "
                         "relative to each other (its deflection is measured between them)",
                         list(dofs))
    if ce == 0:
        raise InputError("actuators", "an actuator that drives the elastic mode (its "
                         "modal gain phi^T B is 0)", case.name)
    s = s if ce > 0 else -s
    y0 = float(phi[rows[j], r] * setup.initial.displacement[r])
    if abs(y0 + move) > _REST_RTOL * abs(move) or setup.initial.velocity[r] != 0:
        raise InputError("initial_condition", "the rigid mode at rest at the origin (the "
                         "move goes from rest to the target)", case.name)
    T = MOVE_HORIZON if horizon is None else float(horizon)
    w0 = float(w[e])
    d = _delta(delta)
    (M,) = case.bounds(1)
    p = RobustProblem(omega_lo=w0 * (1 - d), omega_hi=w0 * (1 + d), omega0=w0, T=T,
                      N=int(steps), bound=float(M), epsilon=float(epsilon), gain=s * ce,
                      q0=s * float(setup.initial.displacement[e]),
                      v0=s * float(setup.initial.velocity[e]), move=move,
                      rigid_gain=float(phi[rows[j], r]) * cr, norm="amplitude")
    at = (f" at DOF ({', '.join(str(x) for x in case.actuator_dofs[0])})"
          if case.actuator_dofs else "")
    return p, f"bound: |u| <= {M:g}{at} (the case's actuator bound)"


def two_mass_form(p: RobustProblem) -> float | None:
    """The benchmark's stiffness ``k = omega0^2 / 2`` when ``p`` is a two-mass move in the
    benchmark's units (``|u| <= 1``, ``y'' = u / 2``, ``q'' = -2 k q + u``, at rest at the
    start), where the robust time-optimal designs
    (:func:`~imsc_opt.robust.baselines.robust_time_optimal`) apply; else None."""
    if p.move is None or p.q0 != 0 or p.v0 != 0:
        return None
    if all(abs(a - b) <= 1e-12 for a, b in ((p.bound, 1.0), (p.gain, 1.0),
                                             (p.rigid_gain, 0.5))):
        return p.omega0 ** 2 / 2
    return None
