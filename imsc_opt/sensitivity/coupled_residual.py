"""How fragile is the coupled optimum: its frozen-plan residual under frequency errors.

The certified global minimum-fuel optimum (:func:`imsc_opt.optimum.entry.global_optimum`) has
fewer, larger pulses than IMSC's synthesised forces ``F = C^-1 N`` (2.75): does it leave
more or less of the initial energy when the modes it was planned on are wrong?  Both plans'
actuator forces are applied unchanged to a mode set whose controlled frequencies are
``w_r (1 + d_r)`` (shapes, participation matrix ``C`` and initial state unchanged), one
mode at a time and all modes at once, and the terminal state is propagated exactly
(:func:`~imsc_opt.optimum.fuel_problem.arcs_terminal_state`: one matrix exponential per
piece of constant force).  The residual is the modal energy left at ``T``,

    E(T) = 1/2 sum_r (xi_r'(T)^2 + w~_r^2 xi_r(T)^2)

(``w~_r`` the perturbed frequencies), relative to the same energy of the initial state,
``E_ref = E(0)``.  A rigid mode (``w_r = 0``) has no strain energy; its displacement is
weighed by the lowest elastic frequency ``w_e`` in both (:func:`modal_energy`), so that a
rest-to-rest move (the two-mass benchmark, initial energy otherwise 0) has the reference
``E_ref = 1/2 w_e^2 sum_rigid xi_r(0)^2``.

Per plan and scenario the result lists ``E(T) / E_ref`` at each relative error and the
relative frequency errors (below and above 0) at which the plan first leaves
:data:`TOLERANCE` (1 %) of the reference energy (Brent's method on the exact residual,
bracketed by doubling from the smallest error of the grid).  A case IMSC does not apply to
(fewer actuators than modes) has the global optimum's rows only, and says why.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.sensitivity.coupled_problem import (
    check_factors,
    coupled_setup,
    perturbed_problem,
)

__all__ = ["PlanResidual", "CoupledResidual", "coupled_residual", "modal_energy",
           "tolerated_error", "TOLERANCE", "DEFAULT_ERRORS", "SEARCH_LIMIT"]

#: Residual energy fraction whose relative frequency error is reported.
TOLERANCE = 0.01
#: Relative frequency errors of the table.
DEFAULT_ERRORS = (-0.05, -0.02, -0.01, -0.005, 0.0, 0.005, 0.01, 0.02, 0.05)
#: Largest relative error searched for the tolerance (None beyond).
SEARCH_LIMIT = 0.5


@dataclass(frozen=True)
class PlanResidual:
    """One plan under one perturbation scenario.

    Attributes
    ----------
    plan : str
        ``"global"`` (the certified optimum) or ``"imsc"``.
    scenario : str
        ``"mode r"`` (only controlled mode ``r``, 1-based, perturbed) or ``"all"``.
    errors : tuple of float
        Relative frequency errors ``d omega / omega``.
    energy_fraction : tuple of float
        ``E(T) / E_ref`` at each error (exact propagation).
    tolerated_below, tolerated_above : float or None
        The negative and positive relative errors at which the residual first reaches
        :data:`TOLERANCE`; None when not reached within :data:`SEARCH_LIMIT`.
    """

    plan: str
    scenario: str
    errors: tuple
    energy_fraction: tuple
    tolerated_below: float | None
    tolerated_above: float | None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class CoupledResidual:
    """The frozen-plan residuals of a case's certified optimum and IMSC plan.

    Attributes
    ----------
    case : str
    horizon : float
        The plans' common final time ``T`` (s): the IMSC design's horizon, or the case's
        minimum-fuel horizon where IMSC does not apply.
    bounds : tuple of float
    reference_energy : float
        ``E_ref`` (module docstring).
    reference : str
        What ``E_ref`` is.
    tolerance : float
    global_fuel : float
        The certified optimum's fuel (upper bound of its certificate).
    imsc_fuel : float or None
    imsc_message : str
        Why there are no IMSC rows ("" when there are).
    rows : tuple of PlanResidual
        Global rows first, then IMSC's, each scenario in turn (modes, then ``"all"``).
    arcs : dict
        Per plan (``"global"``, ``"imsc"``), the actuator forces applied: per actuator a
        list of ``(start, end, level)``.
    """

    case: str
    horizon: float
    bounds: tuple
    reference_energy: float
    reference: str
    tolerance: float
    global_fuel: float
    imsc_fuel: float | None
    imsc_message: str
    rows: tuple
    arcs: dict

    def to_dict(self) -> dict:
        return asdict(self)


def modal_energy(x, omega, w_ref: float) -> float:
    """``1/2 sum_r (xi_r'^2 + w_r^2 xi_r^2)`` of an interleaved modal state
    ``[xi_1, xi_1', ...]``, a rigid mode (``w_r = 0``) weighed by ``w_ref``."""
    x = np.asarray(x, dtype=float)
    w = np.where(np.asarray(omega, dtype=float) > 0, omega, w_ref)
    return float(0.5 * np.sum(x[1::2] ** 2 + (w * x[0::2]) ** 2))


def _arcs_of(times, forces) -> list:
    """Per actuator ``(start, end, level)`` of forces constant on ``[times[k],
    times[k+1])``."""
    return [[(float(a), float(b), float(f)) for a, b, f in zip(times[:-1], times[1:], row,
                                                             strict=True)]
            for row in np.asarray(forces)]


def tolerated_error(fraction, sign: float, start: float, tol: float = TOLERANCE,
                    limit: float = SEARCH_LIMIT) -> float | None:
    """The relative error of sign ``sign`` at which ``fraction(d)`` first reaches ``tol``:
    doubling from ``start`` to bracket it, then Brent's method (None within ``limit``)."""
    from scipy.optimize import brentq

    lo, hi = 0.0, sign * abs(start)
    while fraction(hi) < tol:
        lo, hi = hi, 2.0 * hi
        if abs(hi) > limit:
            hi = sign * limit
            if fraction(hi) < tol:
                return None
            break
    return float(brentq(lambda d: fraction(d) - tol, lo, hi, xtol=1e-10, rtol=1e-10))


def coupled_residual(case="ch6", errors=DEFAULT_ERRORS, bound=None,
                     tolerance: float = TOLERANCE, steps: int | None = None,
                     method: str = "lp") -> CoupledResidual:
    """The certified optimum's and IMSC's frozen-plan residuals under frequency errors
    (module docstring).

    Parameters
    ----------
    case : str or Case
        Default ``ch6``; ``two_mass`` (IMSC does not apply) has global rows only.
    errors : sequence of float
        Relative frequency errors ``d omega / omega`` of the table, each in (-1, 1).
    bound : float or array_like, optional
        Actuator bounds; default the case's.
    tolerance : float
        The residual energy fraction whose tolerated error is reported (default 1 %).
    steps : int, optional
        LP steps of the certified optimum (default :data:`imsc_opt.gap.DEFAULT_STEPS`).
    method : {"lp", "dual", "auto"}
        Path to the certified optimum (:func:`imsc_opt.optimum.entry.certified_optimum`).

    Returns
    -------
    CoupledResidual

    Raises
    ------
    InputError
        A relative error of 100 % or more, a tolerance outside (0, 1), a case without an
        elastic controlled mode.
    """
    from imsc_opt.case import ImscNotApplicable
    from imsc_opt.control_setup import control_setup
    from imsc_opt.minfuel.audit import certified_design
    from imsc_opt.optimum import DEFAULT_STEPS, global_optimum
    from imsc_opt.optimum.fuel_problem import arcs_terminal_state

    setup = coupled_setup(case)
    c = setup.c
    errs = np.asarray(errors, dtype=float)
    if errs.ndim != 1 or errs.size == 0:
        raise InputError("errors", "a list of relative frequency errors", errors)
    for e in errs:
        check_factors(e, c)
    if not 0 < tolerance < 1:
        raise InputError("tolerance", "a residual energy fraction in (0, 1)", tolerance)
    w = setup.modal.frequencies[:c]
    elastic = np.flatnonzero(w > 0)
    if elastic.size == 0:
        raise InputError("CASE", "a case with an elastic controlled mode (a frequency to "
                         "perturb)", setup.case.name)
    m = setup.B.shape[1]
    M = np.broadcast_to(np.asarray(setup.case.bounds(m) if bound is None else bound,
                                   dtype=float), (m,)).copy()
    plans, imsc_fuel, why = {}, None, ""
    try:
        s_imsc = control_setup(setup.case)
    except ImscNotApplicable as exc:
        why = str(exc)
        T = float(setup.case.minfuel_horizon) or None
        if T is None:
            raise InputError("minfuel.horizon", "a horizon for the coupled optimum of a "
                             "case IMSC does not apply to", setup.case.name) from None
    else:
        design, _ = certified_design(setup=s_imsc, bound=M, horizon="case")
        T = float(design.horizon)
        syn = design.synthesis
        plans["imsc"] = _arcs_of(syn.times, syn.actuator_force)
        imsc_fuel = float(design.fuel)
    glob = global_optimum(setup, M, T, steps or DEFAULT_STEPS, method)
    plans = {"global": [list(a) for a in glob.arcs], **plans}
    x0 = perturbed_problem(setup, M, T).x0
    w_ref = float(w[elastic].min())
    # numerator and reference weigh a rigid mode's displacement alike (by w_ref)
    E_ref = modal_energy(x0, w, w_ref)
    if modal_energy(x0, w, 0.0) > 0:
        ref = "the initial modal energy of the controlled modes" + (
            f" (a rigid mode's displacement weighed by the lowest elastic frequency, "
            f"{w_ref:.6g} rad/s)" if np.any(w == 0) else "")
    else:
        ref = (f"a rest-to-rest move: the energy of the initial rigid-body displacement at "
               f"the lowest elastic frequency ({w_ref:.6g} rad/s)")
    scenarios = [(f"mode {r + 1}", np.eye(c)[r]) for r in elastic] + \
        [("all", (w > 0).astype(float))]
    rows = []
    for name, arcs in plans.items():
        for label, mask in scenarios:
            def fraction(d, arcs=arcs, mask=mask):
                f = 1.0 + d * mask
                x = arcs_terminal_state(perturbed_problem(setup, M, T, f), arcs, T)
                return modal_energy(x, w * f, w_ref) / E_ref

            fr = tuple(fraction(float(e)) for e in errs)
            nz = np.abs(errs[errs != 0])
            start = float(nz.min()) if nz.size else 1e-3
            rows.append(PlanResidual(name, label, tuple(float(e) for e in errs), fr,
                                     tolerated_error(fraction, -1.0, start, tolerance),
                                     tolerated_error(fraction, 1.0, start, tolerance)))
    return CoupledResidual(case=setup.case.name, horizon=T, bounds=tuple(float(v) for v in M),
                           reference_energy=float(E_ref), reference=ref,
                           tolerance=float(tolerance), global_fuel=float(glob.fuel),
                           imsc_fuel=imsc_fuel, imsc_message=why, rows=tuple(rows),
                           arcs=plans)
