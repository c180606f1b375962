"""IMSC with modal LQR on a whole case: design, closed-loop response, fuel (Ch. VI.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.cases import Case
from imsc_opt.control_setup import ControlSetup, control_setup
from imsc_opt.errors import InputError
from imsc_opt.lqr import ModalLQR, modal_lqr
from imsc_opt.results import Result
from imsc_opt.simulate import Response, simulate_imsc


@dataclass(frozen=True, repr=False)
class LQRCaseResult(Result):
    """The LQR design of a case and its simulated responses.

    Attributes
    ----------
    setup : ControlSetup
    design : ModalLQR
        Modal gains of the controlled modes; ``zeta`` includes the case's structural
        damping in the Table 6.1 reading.
    uncontrolled, controlled : Response
        Responses without and with control, both with the plant's structural damping.
    controlled_undamped : Response
        The controlled response without structural damping.
    """

    _summary = (("case", "setup.case.name", ""), ("fuel", "fuel", "lbf s"),
                ("zeta", "design.zeta", ""), ("design", "design", ""))
    _skip = ("setup",)

    setup: ControlSetup
    design: ModalLQR
    uncontrolled: Response
    controlled: Response
    controlled_undamped: Response

    @property
    def fuel(self) -> float:
        """Total actuator fuel ``int sum |F_i| dt`` over the horizon (Fig. 6.8)."""
        return self.controlled.total_fuel


def lqr_design(omega, rho: float, structural_damping: float = 0.0) -> ModalLQR:
    """The LQR design of a case's controlled modes.

    Elastic modes: ``Q = diag(w^2, 1)`` and ``R = rho / w^2`` (3.7, 3.19).  Rigid-body modes
    (``w = 0``), for which the report leaves ``Q`` free (3.6): ``Q = diag(1, 1)`` and
    ``R = rho``, admissible when ``rho > 1/4`` (3.17a).
    """
    if not (np.isscalar(rho) and np.isfinite(rho) and rho > 0):
        raise InputError("rho", "a positive number (rho = R w^2, eq. 3.19)", rho)
    w = np.asarray(omega, dtype=float)
    rigid = w == 0
    R = np.where(rigid, rho, rho / np.where(rigid, 1.0, w) ** 2)
    Q11 = np.where(rigid, 1.0, w**2)
    return modal_lqr(w, R=R, Q11=Q11, Q22=1.0, structural_damping=structural_damping)


def lqr_case(case: Case | str | None = None, dt: float | None = None) -> LQRCaseResult:
    """Design the modal LQR of a case (``rho`` of the case for every controlled mode) and
    simulate the structure uncontrolled and controlled, with and without structural
    damping, from the case's initial condition; sample time ``dt`` (default: the case's
    ``lqr_dt``, 1 ms for Ch. VI).  ``case`` is any form :func:`~imsc_opt.cases.load_case`
    accepts (``"ch6"``, a :class:`~imsc_opt.cases.Case`, the path of a case file).

    Raises
    ------
    InputError
        A step that does not resolve the fastest controlled closed-loop mode
        (:func:`imsc_opt.simulate.check_step`), naming ``dt`` or the case's ``lqr.dt``.
    """
    setup = control_setup(case)
    cs = setup.case
    dt_name = f"case '{cs.name}': key 'lqr.dt'" if dt is None else "dt"
    dt = cs.lqr_dt if dt is None else dt
    design = lqr_design(setup.omega_controlled, cs.lqr_rho, cs.structural_damping)
    m, st = setup.modal, setup.initial
    common = dict(frequencies=m.frequencies, shapes=m.shapes, B=setup.B,
                  xi0=st.displacement, xi_dot0=st.velocity, t_end=cs.horizon, dt=dt,
                  dt_name=dt_name)
    gains = dict(gain_position=design.gain_position, gain_velocity=design.gain_velocity)
    # the controlled response first: a step too long is refused before any simulation
    controlled = simulate_imsc(**common, **gains, structural_damping=cs.structural_damping)
    return LQRCaseResult(
        setup=setup, design=design, controlled=controlled,
        uncontrolled=simulate_imsc(**common, structural_damping=cs.structural_damping),
        controlled_undamped=simulate_imsc(**common, **gains, structural_damping=0.0))
