"""The nominal plans on modes whose frequencies are off, mode by mode.

A modal case (a Nastran SOL 103 beam, :mod:`imsc_opt.modal_data`) has frequencies and
mode shapes but no mass and stiffness to perturb; its uncertainty is the frequencies'.
Here every computed mode's frequency is scaled, ``w_r' = (1 + d_r) w_r``, the shapes and
so ``U^T B`` and the modal initial state kept (an impulse gives ``xi_r'(0) = I u_r[d]``,
2.66), and the nominal IMSC design and global optimum
(:func:`~imsc_opt.sensitivity.structure_perturb.nominal_forces`) are propagated exactly
on the changed modes: the report of
:func:`~imsc_opt.sensitivity.structure_perturb.structure_perturbation`, residual energy in
the controlled and the uncontrolled modes.  With the shapes unchanged the controlled
modes stay independent (``coupling`` and ``gain_error`` are 0): each plan misses rest
only by its own mode's frequency error.  It applies to a lattice case as well (its
computed modes).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.sensitivity.structure_perturb import (
    NominalForces,
    PerturbationResult,
    check_perturbation,
    nominal_forces,
    residual_result,
)


def frequency_scales(perturbation, n_modes: int) -> np.ndarray:
    """The relative frequency perturbations of ``n_modes`` modes: one number for all or
    one per mode, each :func:`check_perturbation` (named ``frequency`` or
    ``frequency[r]``, ``r`` from 1)."""
    arr = np.asarray(perturbation, dtype=object)
    if arr.ndim == 0:
        return np.full(n_modes, check_perturbation("frequency", perturbation))
    vals = list(arr.reshape(-1))
    if arr.ndim != 1 or len(vals) != n_modes:
        raise InputError("frequency", f"one relative perturbation or {n_modes} (one per "
                         "computed mode)", perturbation)
    return np.array([check_perturbation(f"frequency[{r + 1}]", v)
                     for r, v in enumerate(vals)])


def frequency_perturbation(case=None, perturbation=0.0, *,
                           nominal: NominalForces | None = None, bound=None,
                           horizon="case", method: str = "lp",
                           setup=None) -> PerturbationResult:
    """Residual energy of the nominal plans with every mode's frequency scaled.

    Parameters
    ----------
    case : Case or str, optional
        Any case (default Ch. VI); the one choice for a modal case.
    perturbation : float or sequence of float
        Relative frequency error ``d_r`` of every computed mode (one number for all),
        ``|d_r| < 1``; rigid-body modes stay at 0.
    nominal : NominalForces, optional
        The plans, computed once (default here with ``bound``, ``horizon``, ``method``).
    setup : ControlSetup, optional
        The case's nominal setup, when already built.

    Returns
    -------
    PerturbationResult
        ``kind = "frequency"``, ``perturbation = {"frequency": [d_1, ...]}``.

    Raises
    ------
    InputError
        A perturbation of 100 % or more, or a list of the wrong length.
    """
    from imsc_opt.control_setup import control_setup

    setup = setup or control_setup(case)
    d = frequency_scales(perturbation, setup.modal.n_modes)
    nominal = nominal or nominal_forces(setup.case, bound, horizon, method, setup=setup)
    w = setup.modal.frequencies * (1.0 + d)
    x0 = np.column_stack([setup.initial.displacement, setup.initial.velocity])
    return residual_result(setup.case.name, "frequency", {"frequency": d.tolist()},
                           nominal, w, setup.modal.shapes.T @ setup.B, x0, setup.c)
