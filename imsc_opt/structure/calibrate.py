"""Calibration of the block properties the report does not give (Ch. VI, Table 6.1).

The transcript gives the beam and cable data but not the rigid blocks' mass and
inertias, the cable attachment or the tension distribution (EQUATIONS.md section 1), so
the published frequencies cannot be expected from the data alone.  This module fits the
missing block properties by nonlinear least squares on the logarithms of the frequencies
and reports the residual of every mode, so a user sees how far the FE model is from the
published one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from imsc_opt.errors import InputError, SolverError
from imsc_opt.modal import modal_analysis
from imsc_opt.reference import table
from imsc_opt.structure.lattice import LatticeParams, build_lattice

FIT_FIELDS = ("mass", "inertia_x", "inertia_y")


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`calibrate_blocks`.

    Attributes
    ----------
    params : LatticeParams
        The lattice with the fitted block properties.
    target, model : ndarray
        Published and fitted frequencies (rad/s), mode by mode (ascending order).
    relative_residual : ndarray
        ``model / target - 1`` per mode.
    rms : float
        Root-mean-square of the relative residual.
    symmetry : tuple of str
        Symmetry classes of the fitted model's modes.
    success : bool
        Whether the optimiser reported convergence.
    message : str
        The optimiser's message.
    """

    params: LatticeParams
    target: np.ndarray
    model: np.ndarray
    relative_residual: np.ndarray
    rms: float
    symmetry: tuple
    success: bool
    message: str


def check_fit_options(fit, starts, seed) -> None:
    """Validate the options of :func:`calibrate_blocks` (the CLI calls it before its
    progress line): at least one distinct field of the block, ``starts >= 1`` and a seed
    ``>= 0`` (numpy's seed sequences take non-negative integers)."""
    fields = FIT_FIELDS + ("size",)
    if not fit:
        raise InputError("fit", f"at least one block field from {fields}", fit)
    for f in fit:
        if f not in fields:
            raise InputError("fit", f"fields from {fields}", f)
    if len(set(fit)) != len(fit):
        raise InputError("fit", "each block field at most once", fit)
    for name, v, lo in (("starts", starts, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise InputError(name, f"a whole number >= {lo}", v)


def calibrate_blocks(base: LatticeParams | None = None, target=None, n_modes: int | None = None,
                     fit: tuple = FIT_FIELDS, bounds: tuple = (1e-8, 10.0),
                     starts: int = 4, seed: int = 0) -> CalibrationResult:
    """Fit block mass and inertias so the lattice's frequencies match published ones.

    Parameters
    ----------
    base : LatticeParams, optional
        Starting model (default: the Ch. VI lattice).
    target : array_like, optional
        Target frequencies in rad/s, ascending (default: the twelve of Table 6.1).
    n_modes : int, optional
        How many of the lowest modes to match (default: all targets).
    fit : tuple of str
        Block fields to fit, from ``("mass", "inertia_x", "inertia_y", "size")``.
    bounds : (float, float)
        Bounds on every fitted value (lbf s^2/in, lbf s^2 in, in).
    starts : int
        Number of starting points (the problem is not convex): the block's own values and
        random log-uniform draws.
    seed : int
        Seed of the random starting points.

    Returns
    -------
    CalibrationResult
    """
    base = base or LatticeParams()
    target = np.asarray(table("table_6_1")["frequencies"] if target is None else target, float)
    n = int(n_modes or target.size)
    if n < 1 or n > target.size:
        raise InputError("n_modes", f"a whole number from 1 to {target.size}", n_modes)
    target = target[:n]
    if not np.all(np.diff(target) >= 0) or np.any(target <= 0):
        raise InputError("target", "positive frequencies in ascending order", target)
    check_fit_options(fit, starts, seed)

    def params_of(z):
        vals = dict(zip(fit, np.exp(z)))
        return replace(base, block=replace(base.block, **vals))

    def freqs(z):
        m = modal_analysis(build_lattice(params_of(z)), n)
        return m.frequencies, m.symmetry

    def resid(z):
        w, _ = freqs(z)
        return np.log(np.maximum(w, 1e-12)) - np.log(target)

    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    rng = np.random.default_rng(seed)
    z0 = [np.clip(np.log([max(getattr(base.block, f), bounds[0]) for f in fit]), lo, hi)]
    z0 += [rng.uniform(lo, np.log(1e-1), size=len(fit)) for _ in range(max(starts - 1, 0))]
    best = None
    for z in z0:
        try:
            sol = least_squares(resid, z, bounds=(lo, hi), x_scale=1.0, diff_step=1e-6)
        except np.linalg.LinAlgError as exc:
            raise SolverError(f"least-squares fit of the block properties: {exc}") from exc
        if not np.all(np.isfinite(sol.x)):
            raise SolverError("least-squares fit of the block properties returned non-finite "
                              "parameters")
        if best is None or sol.cost < best.cost:
            best = sol
    w, sym = freqs(best.x)
    rel = w / target - 1.0
    return CalibrationResult(params=params_of(best.x), target=target, model=w,
                             relative_residual=rel, rms=float(np.sqrt(np.mean(rel**2))),
                             symmetry=sym, success=bool(best.success), message=str(best.message))
