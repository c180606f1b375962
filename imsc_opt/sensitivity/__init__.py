"""How fragile a minimum-fuel plan is: its sensitivities to the model (report Ch. VII).

The report's closing recommendation asks how the switch times of the fuel-optimal plans
depend on the parameters and what a wrong switch time does to the final state.  For the
closed-form modal plans of a case (:mod:`imsc_opt.minfuel`) this package gives

* the derivatives of every switch time, the fuel and the final time with respect to the
  frequency, the bound ``Nhat``, the initial state and the horizon, by the
  implicit-function theorem on the plans' terminal conditions, flagged (never printed
  two-sided) near a change of structure (:mod:`~imsc_opt.sensitivity.switch_times`);
* the terminal offset of a plan applied, switches frozen, to a perturbed mode, to first
  and second order (:mod:`~imsc_opt.sensitivity.terminal_offset`);
* the tolerated frequency error of every controlled mode and the timing-jitter budget of
  every switch (:mod:`~imsc_opt.sensitivity.tolerance`).

:func:`plan_sensitivity` runs it all on a case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.formatting import schema_name
from imsc_opt.sensitivity.switch_times import (
    NEAR,
    PARAMETERS,
    ModeSensitivity,
    ParameterDerivative,
    batch_derivatives,
    mode_sensitivity,
)
from imsc_opt.sensitivity.terminal_offset import Offset, terminal_offsets
from imsc_opt.sensitivity.tolerance import (
    LEVEL,
    SwitchJitter,
    Tolerance,
    frequency_tolerance,
    jitter_budget,
    offset_validity,
)

#: default largest relative frequency error of the offset-validity scan (the CLI's
#: ``--perturbation``; the report's sensitivity section uses the same)
PERTURBATION = 0.02

#: the CLI's ``--parameter`` choices and the derivatives each selects
PARAMETER_GROUPS = {"omega": ("omega",), "bound": ("bound",), "x0": ("x1", "x2"),
                    "T": ("T",)}

__all__ = ["CaseSensitivity", "ModeSensitivity", "ParameterDerivative", "Offset",
           "Tolerance", "SwitchJitter", "plan_sensitivity", "mode_sensitivity",
           "PARAMETERS", "PARAMETER_GROUPS", "PERTURBATION", "LEVEL", "NEAR"]


@dataclass(frozen=True)
class ModeReport:
    """Everything known about one controlled mode's plan.

    Attributes
    ----------
    sensitivity : ModeSensitivity
    offsets : tuple of Offset
        First and second order terminal offsets (empty for a mode at rest).
    validity : tuple
        ``(eps1, eps2)``: largest relative frequency error (<= the requested
        perturbation) up to which the first / second order offset is within 2 % / 0.1 %
        of exact propagation (elastic modes; NaN otherwise).
    tolerance : Tolerance or None
        Tolerated frequency error (elastic modes not at rest).
    jitter : tuple of SwitchJitter
    """

    sensitivity: ModeSensitivity
    offsets: tuple
    validity: tuple
    tolerance: Tolerance | None
    jitter: tuple

    @property
    def tightest_jitter(self) -> SwitchJitter | None:
        """The switch whose smaller of delay and advance leaving the level is the least
        (the timing-jitter budget's binding switch; None without a jitter budget)."""
        if not self.jitter:
            return None
        return self.jitter[int(np.argmin([min(j.late, j.early) for j in self.jitter]))]

    def to_dict(self) -> dict:
        return {"sensitivity": self.sensitivity.to_dict(),
                "offsets": [o.to_dict() for o in self.offsets],
                "offset_validity": {"first_order_2pct": self.validity[0],
                                    "second_order_0.1pct": self.validity[1]},
                "tolerance": self.tolerance.to_dict() if self.tolerance else None,
                "jitter": [j.to_dict() for j in self.jitter]}


@dataclass(frozen=True)
class CaseSensitivity:
    """Sensitivities of the minimum-fuel IMSC design of a case.

    Attributes
    ----------
    case : str
    horizon : float
        The design's common final time (s).
    level : float
        Residual energy fraction of the tolerance tables.
    perturbation : float
        Largest relative frequency error of the offset-validity scan.
    parameters : tuple of str
    modes : tuple of ModeReport
        One per controlled mode.
    """

    case: str
    horizon: float
    level: float
    perturbation: float
    parameters: tuple
    modes: tuple

    @property
    def most_fragile(self) -> ModeReport | None:
        """The controlled mode with the smallest tolerated frequency error."""
        rows = [m for m in self.modes if m.tolerance is not None
                and np.isfinite(m.tolerance.tolerated)]
        return min(rows, key=lambda m: m.tolerance.tolerated) if rows else None

    def verdict(self) -> str:
        """One line: the most fragile controlled mode and its tolerated error."""
        m = self.most_fragile
        if m is None:
            return (f"case {self.case}: no excited elastic controlled mode; frequency "
                    "tolerances do not apply")
        return (f"the most fragile controlled mode, {m.sensitivity.mode}, leaves "
                f"{100 * self.level:g} % of its energy at a "
                f"{100 * m.tolerance.tolerated:.3g} % frequency error")

    def to_dict(self) -> dict:
        return {"schema": schema_name("sensitivity"), "case": self.case,
                "horizon": self.horizon, "level": self.level,
                "perturbation": self.perturbation, "parameters": list(self.parameters),
                "verdict": self.verdict(),
                "units": {"time": "s", "omega": "rad/s", "bound": "modal force (Nhat)",
                          "x1": "modal displacement", "x2": "modal velocity",
                          "fuel": "modal impulse (int |N| dt)",
                          "tolerance": "relative frequency error (fraction)",
                          "jitter_rate": "fraction of initial energy per s^2",
                          "jitter_dt": "s"},
                "modes": [m.to_dict() for m in self.modes]}


def plan_sensitivity(case=None, parameters=PARAMETERS, near: float = NEAR,
                     level: float = LEVEL, perturbation: float = PERTURBATION, design=None,
                     tables: bool = True) -> CaseSensitivity:
    """Sensitivities of a case's minimum-fuel IMSC plans (its ``[minfuel]`` design).

    Parameters
    ----------
    case : str, Case or path, optional
        Default the report's Ch. VI case.
    parameters : sequence of str
        Subset of :data:`PARAMETERS` to differentiate.
    near : float
        Relative distance to a structure boundary below which a derivative is flagged.
    level : float
        Residual energy fraction of the tolerance and jitter tables (0 < level < 1).
    perturbation : float
        Largest relative frequency error of the offset-validity scan (0 < p < 1).
    design : CaseDesign, optional
        A precomputed :func:`~imsc_opt.minfuel.synthesis.design_case` result.
    tables : bool
        Also compute offsets, tolerances and the jitter budget (False: derivatives only).
    """
    from imsc_opt.minfuel.synthesis import design_case

    if not (np.isfinite(perturbation) and 0 < perturbation < 1):
        raise InputError("perturbation", "a relative perturbation in (0, 1) (100 % or more "
                         "is no perturbation)", perturbation)
    if not (np.isfinite(level) and 0 < level < 1):
        raise InputError("level", "a residual energy fraction in (0, 1)", level)
    d = design if design is not None else design_case(case)
    out = []
    rows = batch_derivatives(d.plans)
    for r, p in enumerate(d.plans):
        s = mode_sensitivity(p, r + 1, parameters, near, derivatives=rows[r])
        live = p.exists and bool(np.any(np.asarray(p.x0) != 0))
        offs, val, tol, jit = (), (float("nan"), float("nan")), None, ()
        if tables and live:
            offs = terminal_offsets(p)
            if p.omega > 0:
                val = offset_validity(p, offs[0], limit=perturbation)
                tol = frequency_tolerance(p, r + 1, level)
                jit = jitter_budget(p, level)
        out.append(ModeReport(s, offs, val, tol, jit))
    return CaseSensitivity(case=d.case, horizon=float(d.horizon), level=level,
                           perturbation=perturbation, parameters=tuple(parameters),
                           modes=tuple(out))
