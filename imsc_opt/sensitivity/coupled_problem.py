"""The coupled problem (5.1-5.4) of a case with perturbed modal frequencies.

Shared by the coupled sensitivities (:mod:`~imsc_opt.sensitivity.coupled_time_optimal`,
:mod:`~imsc_opt.sensitivity.coupled_residual`): the case's modal problem from
:func:`imsc_opt.optimum.entry.global_problem` on a setup whose frequencies are scaled, the mode
shapes, participation matrix and initial state unchanged (a perturbation of the
frequencies alone, e.g. a uniform stiffness scale ``K -> s K``: ``w_r -> sqrt(s) w_r``
with the same mass-normalised shapes).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from imsc_opt.errors import InputError

__all__ = ["coupled_setup", "perturbed_problem", "check_factors", "MAX_RELATIVE"]

#: Relative frequency errors at or beyond this size are refused (a frequency of 0 or
#: below has no meaning for an elastic mode).
MAX_RELATIVE = 1.0


def coupled_setup(case):
    """The control setup of ``case`` (a name, path or :class:`~imsc_opt.cases.Case`) for
    the coupled problem: a coupled-only case (fewer actuators than modes) is accepted."""
    from imsc_opt.control_setup import control_setup

    return control_setup(case, imsc=False)


def check_factors(rel, c: int, name: str = "domega/omega") -> np.ndarray:
    """``1 + rel`` as a vector over the ``c`` controlled modes (a scalar applies to all),
    refusing relative errors of 100 % or more."""
    r = np.broadcast_to(np.asarray(rel, dtype=float), (c,)) if np.ndim(rel) == 0 \
        else np.asarray(rel, dtype=float)
    if r.shape != (c,) or not np.all(np.isfinite(r)):
        raise InputError(name, f"a finite relative error or one per controlled mode ({c})",
                         rel)
    if np.any(np.abs(r) >= MAX_RELATIVE):
        raise InputError(name, "relative frequency errors below 100 % in size", rel)
    return 1.0 + r


def perturbed_problem(setup, bounds, horizon: float, factors=None):
    """The coupled problem of ``setup`` with the controlled frequencies multiplied by
    ``factors`` (one per controlled mode; None: nominal), same initial state."""
    from imsc_opt.optimum import global_problem

    if factors is None:
        return global_problem(setup, bounds, horizon)
    f = np.asarray(factors, dtype=float)
    w = setup.modal.frequencies.copy()
    w[: setup.c] = w[: setup.c] * f
    return global_problem(replace(setup, modal=replace(setup.modal, frequencies=w)),
                          bounds, horizon)
