"""Any actuator force history applied to the perturbed lattices of a case: how much of the
structural uncertainty a frequency interval covers, and what the forces leave there.

A robust plan is proven for frequency errors only: each controlled frequency anywhere in
``omega_r0 [1 - delta, 1 + delta]``, the mode shapes (hence ``C = U_C^T B``, 4.9) those of
the nominal structure.  The structure flown differs in its physical parameters
(:mod:`imsc_opt.sensitivity.structure_perturb`: the beams' stiffness, the blocks' mass,
the cables' tension), which moves the frequencies *and* the shapes.  For each perturbed
lattice (re-analysed in the canonical basis, :func:`~imsc_opt.sensitivity.structure_perturb.
perturbed_setup`) this module reports

* the perturbed controlled frequencies relative to the nominal ones, per mode, and whether
  each lies inside ``[1 - delta, 1 + delta]`` (the part of the structural uncertainty the
  interval covers);
* the residual energy the given forces leave at ``T`` in the controlled modes and in the
  uncontrolled computed modes, and the spillover alone (2.76), by the exact propagation of
  :func:`~imsc_opt.sensitivity.structure_perturb.plan_residual` through the perturbed
  ``U'^T B`` (the changed shapes couple the modal controls, :func:`~imsc_opt.sensitivity.
  structure_perturb.coupling`).

The energies are relative to the initial energy of the perturbed lattice's **controlled**
modes, the normalisation of the robust problems' ``epsilon``; so a perturbation inside the
box whose controlled residual exceeds ``epsilon`` is one that the change of the mode shapes,
not of the frequencies, defeats.

The perturbations (:func:`perturbation_set`): each parameter alone at ``+-size`` and
``random`` combinations of all three, each uniform in ``[-size, size]`` from a seeded
generator (the same on every machine).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError

__all__ = ["PerturbedRun", "StructureCoverage", "perturbation_set", "forces_on_structures"]


def perturbation_set(size: float = 0.05, random: int = 4, seed: int = 0) -> tuple:
    """``({"stiffness": d, "mass": d, "tension": d}, ...)``: each parameter alone at
    ``-size`` and ``+size``, then ``random`` seeded combinations (module docstring)."""
    from imsc_opt.sensitivity.structure_perturb import PARAMETERS, check_perturbation

    s = abs(check_perturbation("size", size))
    if not isinstance(random, (int, np.integer)) or random < 0:
        raise InputError("random", "a non-negative integer", random)
    out = [{**dict.fromkeys(PARAMETERS, 0.0), name: sign * s}
           for name in PARAMETERS for sign in (-1.0, 1.0)]
    rng = np.random.default_rng(seed)
    for _ in range(int(random)):
        out.append(dict(zip(PARAMETERS, (float(x) for x in rng.uniform(-s, s, 3)))))
    return tuple(out)


@dataclass(frozen=True)
class PerturbedRun:
    """One perturbed lattice under the given forces.

    Attributes
    ----------
    perturbation : dict
        ``stiffness``, ``mass``, ``tension`` (relative).
    ratio : tuple of float
        ``omega_r' / omega_r0`` of every controlled mode.
    inside : tuple of bool
        Each ratio within ``[1 - delta, 1 + delta]``.
    all_inside : bool
    controlled, uncontrolled, spillover : float
        Residual energies at ``T`` relative to the perturbed controlled modes' initial
        energy (module docstring).
    mode_energy : tuple of float
        Every computed mode's, likewise.
    coupling, gain_error : float
        :func:`~imsc_opt.sensitivity.structure_perturb.coupling` of ``C`` and ``C'``.
    """

    perturbation: dict
    ratio: tuple
    inside: tuple
    all_inside: bool
    controlled: float
    uncontrolled: float
    spillover: float
    mode_energy: tuple
    coupling: float
    gain_error: float

    def to_dict(self) -> dict:
        return {"perturbation": dict(self.perturbation), "ratio": list(self.ratio),
                "inside": list(self.inside), "all_inside": self.all_inside,
                "controlled": self.controlled, "uncontrolled": self.uncontrolled,
                "spillover": self.spillover, "mode_energy": list(self.mode_energy),
                "coupling": self.coupling, "gain_error": self.gain_error}


@dataclass(frozen=True)
class StructureCoverage:
    """Outcome of :func:`forces_on_structures`.

    Attributes
    ----------
    case : str
    label : str
        Which forces (``"robust IMSC"``, ``"nominal IMSC"``, ...).
    delta : float
        Half-width of the frequency box the coverage is measured against.
    nominal : PerturbedRun
        The unperturbed lattice (the forces' own residual on the nominal structure).
    runs : tuple of PerturbedRun
    ratio_range : tuple of (float, float)
        Per controlled mode, the smallest and largest ``omega' / omega0`` over the runs.
    covered : int
        Runs whose every controlled frequency is inside the box.
    """

    case: str
    label: str
    delta: float
    nominal: PerturbedRun
    runs: tuple
    ratio_range: tuple
    covered: int

    def to_dict(self) -> dict:
        return {"case": self.case, "label": self.label, "delta": self.delta,
                "nominal": self.nominal.to_dict(), "runs": [r.to_dict() for r in self.runs],
                "ratio_range": [list(x) for x in self.ratio_range], "covered": self.covered,
                "of": len(self.runs)}


def _run(setup, C0, w0, forces, delta, perturbation) -> PerturbedRun:
    from imsc_opt.sensitivity.structure_perturb import coupling, modal_energy, plan_residual

    c = setup.c
    w = np.asarray(setup.modal.frequencies, dtype=float)
    P = setup.modal.shapes.T @ setup.B
    x0 = np.column_stack([setup.initial.displacement, setup.initial.velocity])
    E0 = float(modal_energy(w[:c], x0[:c]).sum())
    if not E0 > 0:
        raise InputError("CASE", "an initial condition that excites the controlled modes",
                         setup.case.name)
    res = plan_residual(w, P, x0, forces, c, E0)
    ratio = w[:c] / w0
    inside = tuple(bool(abs(x - 1) <= delta * (1 + 1e-12)) for x in ratio)
    k, g = coupling(C0, P[:c])
    return PerturbedRun(perturbation=dict(perturbation), ratio=tuple(ratio.tolist()),
                        inside=inside, all_inside=all(inside), controlled=res.controlled,
                        uncontrolled=res.uncontrolled, spillover=res.spillover,
                        mode_energy=res.mode_energy, coupling=k, gain_error=g)


def forces_on_structures(case, forces, *, delta: float, perturbations=None,
                         label: str = "forces", progress=None) -> StructureCoverage:
    """Apply ``forces`` to the case's perturbed lattices (module docstring).

    Parameters
    ----------
    case : str or Case
        A lattice case with an actuator set.
    forces : PiecewiseForces
        Any actuator force history from 0 (one row per actuator), e.g.
        :meth:`~imsc_opt.robust.imsc.RobustImsc.piecewise` or the coupled robust
        optimum's.
    delta : float
        The frequency box's half-width, in ``[0, 1)``.
    perturbations : sequence of dict, optional
        Default :func:`perturbation_set` (``+-5 %`` each, four random combinations).
    label : str
        Names the forces in the result.
    progress : callable, optional

    Raises
    ------
    InputError
        Forces of the wrong shape or not from 0; a case without a lattice or actuators; a
        perturbation of 100 % or more.
    """
    from imsc_opt.cases import Case, load_case
    from imsc_opt.robust.modes import _delta
    from imsc_opt.sensitivity.structure_perturb import (
        PiecewiseForces,
        _lattice_case,
        perturbed_setup,
    )

    say = progress or (lambda msg: None)
    d = _delta(delta)
    case = case if isinstance(case, Case) else load_case(case)
    _lattice_case(case, "stiffness")
    if not isinstance(forces, PiecewiseForces):
        raise InputError("forces", "a PiecewiseForces", type(forces).__name__)
    times = np.asarray(forces.times, dtype=float)
    F = np.asarray(forces.forces, dtype=float)
    nominal = perturbed_setup(case)
    if F.ndim != 2 or F.shape != (nominal.c, times.size - 1) or times[0] != 0 \
            or np.any(np.diff(times) <= 0):
        raise InputError("forces", f"{nominal.c} actuator rows on increasing breakpoints "
                         "from 0", f"shape {F.shape}, {times.size} breakpoints")
    w0 = np.asarray(nominal.modal.frequencies[:nominal.c], dtype=float)
    C0 = nominal.modal.shapes[:, :nominal.c].T @ nominal.B
    base = _run(nominal, C0, w0, forces, d, {"stiffness": 0.0, "mass": 0.0, "tension": 0.0})
    runs = []
    for pert in (perturbation_set() if perturbations is None else perturbations):
        say(f"{label}: " + ", ".join(f"{k} {100 * v:+.3g} %" for k, v in pert.items()))
        s = perturbed_setup(case, **pert)
        runs.append(_run(s, C0, w0, forces, d, pert))
    R = np.array([r.ratio for r in runs])
    rng = tuple((float(a), float(b)) for a, b in zip(R.min(axis=0), R.max(axis=0))) \
        if runs else ()
    return StructureCoverage(case=case.name, label=label, delta=d, nominal=base,
                             runs=tuple(runs), ratio_range=rng,
                             covered=sum(r.all_inside for r in runs))
