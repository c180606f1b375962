"""The nominal plans applied to a perturbed lattice: residual energy and spillover.

A plan is designed on the nominal structure's modes; the structure flown differs.  Here
the lattice of a case is rebuilt with three physical parameters scaled
(:func:`perturbed_structure`):

``stiffness``
    the beams' Young's modulus ``E`` (Poisson ratio fixed, so the bending ``EI``, shear
    ``kGA`` and torsion ``GJ`` stiffness of every member scale together, 2.3-2.8);
``mass``
    every rigid block's mass and both its moments of inertia (2.13b), so a heavier block
    of the same shape; its weight loads the vertical members and the cables (2.10-2.12);
``tension``
    the cable tension (2.30, 2.36): a uniform tension ``(s - 1) T_bottom`` added along
    every cable, which scales the tension at the cable's lower end ``T_bottom`` (the
    weight the branch carries) by ``s``; the string stiffness is linear in the tension
    (``(t0 + t1)/(2h) [[1, -1], [-1, 1]]``), so the added stiffness is
    ``(s - 1) T_bottom`` times the unit-tension stiffness of the cables.

Each is given as a relative perturbation ``d`` (scale ``s = 1 + d``), ``|d| < 1``.

The perturbed structure's modes are analysed again (:func:`imsc_opt.modal.modal_analysis`,
the canonical basis), its modal initial state made from the case's initial condition
(the same impulse on the changed structure), and the nominal actuator forces ``F(t)`` —
of the closed-form IMSC design (2.75) and of the certified global optimum (5.1-5.4) —
are applied through the perturbed mode shapes: ``N'(t) = U'^T B F(t)`` drives every
computed mode (2.67-2.72).  With the shapes changed, ``U'_C^T B`` is no longer the
``C`` the forces were synthesised for, so each actuator's force reaches every controlled
mode (modal coupling) and the residual modes (spillover, 2.76).  The forces are
piecewise constant, so the propagation is exact (5.47, 5.48, 5.78-5.81 arc by arc).

Residual energy at the horizon ``T``: ``E_r = (xi_r'^2 + w_r^2 xi_r^2)/2`` per mode,
summed over the controlled modes (the lowest ``c`` of the perturbed structure) and over
the uncontrolled computed modes, relative to the initial energy of all computed modes;
the spillover alone is the uncontrolled modes' energy under the forces from rest.
A rigid-body mode's energy is its kinetic energy; a residual rigid displacement at rest
holds none and is reported apart (``rigid_offset``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from imsc_opt.errors import InputError

#: the physical parameters of the lattice a perturbation may scale
PARAMETERS = ("stiffness", "mass", "tension")


def check_perturbation(name: str, value) -> float:
    """A relative perturbation ``d`` (scale ``1 + d``), finite with ``|d| < 1``.

    Raises
    ------
    InputError
        Naming ``name``: a perturbation of 100 % or more (a scale ``<= 0`` leaves no
        structure, a scale ``>= 2`` is no perturbation), or a non-number.
    """
    try:
        d = float(value)
    except (TypeError, ValueError):
        raise InputError(name, "a relative perturbation, a number in (-1, 1)",
                         value) from None
    if not (math.isfinite(d) and -1.0 < d < 1.0):
        raise InputError(name, "a relative perturbation in (-1, 1): below 100 % (scale "
                         f"1 + d = {1.0 + d:g}; a scale <= 0 leaves no structure)"
                         if math.isfinite(d) else "a finite relative perturbation in "
                         "(-1, 1)", value)
    return d


def _lattice_case(case, parameter: str):
    """The case object, refused unless it is a lattice (the parameters are its own)."""
    from imsc_opt.cases import Case, load_case

    case = case if isinstance(case, Case) else load_case(case)
    if case.is_modal:
        raise InputError(parameter, f"a lattice case (case '{case.name}' is modal: "
                         "frequencies and mode shapes, no structure to perturb; use the "
                         "per-mode frequency perturbation)", case.name)
    if case.lattice is None:
        raise InputError(parameter, f"a lattice case (case '{case.name}' is a model "
                         "file: M and K without the lattice's parameters, no stiffness, "
                         "mass or tension to scale; use the per-mode frequency "
                         "perturbation)", case.name)
    return case


def perturbed_structure(case=None, stiffness: float = 0.0, mass: float = 0.0,
                        tension: float = 0.0):
    """The case's lattice with its stiffness, block mass and cable tension scaled.

    Parameters
    ----------
    case : Case or str, optional
        A lattice case (default Ch. VI).
    stiffness, mass, tension : float
        Relative perturbations ``d`` (scale ``1 + d``, ``|d| < 1``), module docstring.

    Returns
    -------
    Structure
        ``info["perturbation"]`` holds the three relative perturbations and
        ``info["cable_tension"]`` the perturbed tensions.

    Raises
    ------
    InputError
        A perturbation of 100 % or more (:func:`check_perturbation`), a modal or model
        file case (no lattice to perturb), a tension perturbation of a lattice without
        cables, a perturbed stiffness that is not positive semi-definite (at the modal
        analysis).
    """
    d = {"stiffness": check_perturbation("stiffness", stiffness),
         "mass": check_perturbation("mass", mass),
         "tension": check_perturbation("tension", tension)}
    first = next((n for n in PARAMETERS if d[n] != 0.0), "stiffness")
    case = _lattice_case(case, first)
    from imsc_opt.structure.lattice import build_lattice

    p = case.lattice
    if d["tension"] != 0.0 and p.configuration != "cable":
        raise InputError("tension", f"a lattice hung by cables (case '{case.name}' is "
                         f"'{p.configuration}': no cable tension to perturb)", tension)
    s_k, s_m = 1.0 + d["stiffness"], 1.0 + d["mass"]
    p = replace(p, beam=replace(p.beam, E=p.beam.E * s_k),
                block=replace(p.block, mass=p.block.mass * s_m,
                              inertia_x=p.block.inertia_x * s_m,
                              inertia_y=p.block.inertia_y * s_m))
    st = build_lattice(p)
    info = {**st.info, "perturbation": dict(d)}
    K = st.K
    if p.configuration == "cable" and d["tension"] != 0.0:
        added = d["tension"] * st.info["cable_tension"]["bottom"]
        K = (K + added * unit_tension_stiffness(case.lattice)).tocsr()
        info["cable_tension"] = {k: v + added for k, v in st.info["cable_tension"].items()}
    return replace(st, K=K, info=info,
                   name=f"{st.name}, perturbed " + ", ".join(
                       f"{n} {100 * d[n]:+.3g} %" for n in PARAMETERS))


@lru_cache(maxsize=8)
def unit_tension_stiffness(params):
    """The stiffness one lbf more tension along every cable adds (2.30, 2.36):
    ``K(pretension + 1) - K(pretension)``, exact since the string stiffness is linear in
    the tension.  It depends on the cables' geometry and attachment only (not on the
    beams' modulus nor the blocks' mass), so it is built once per lattice."""
    from imsc_opt.structure.lattice import build_lattice

    base = build_lattice(params)
    more = build_lattice(replace(params, cable=replace(params.cable,
                                                       pretension=params.cable.pretension
                                                       + 1.0)))
    return (more.K - base.K).tocsr()


# ----------------------------------------------------------------------- the forces
@dataclass(frozen=True)
class PiecewiseForces:
    """Actuator forces constant between breakpoints.

    Attributes
    ----------
    times : tuple of float, length K+1
        Breakpoints from 0 to the horizon.
    forces : tuple of tuple, shape (c, K)
        ``F_i`` on ``[times[k], times[k+1])`` (lbf).
    """

    times: tuple
    forces: tuple

    def to_dict(self) -> dict:
        return {"times": list(self.times), "forces": [list(f) for f in self.forces]}

    @classmethod
    def from_dict(cls, d: dict) -> PiecewiseForces:
        return cls(times=tuple(float(t) for t in d["times"]),
                   forces=tuple(tuple(float(v) for v in f) for f in d["forces"]))


def forces_from_arcs(arcs, horizon: float) -> PiecewiseForces:
    """The forces of per-actuator arcs ``(start, end, level)`` (the certified optimum's
    :attr:`~imsc_opt.gap.GlobalOptimum.arcs`) on the union of their ends."""
    edges = [0.0, float(horizon)] + [float(t) for a in arcs for s, e, _ in a for t in (s, e)]
    times = np.unique(np.clip(edges, 0.0, float(horizon)))
    mid = 0.5 * (times[:-1] + times[1:])
    F = np.zeros((len(arcs), mid.size))
    for i, a in enumerate(arcs):
        for s, e, level in a:
            F[i, (mid > s) & (mid < e)] += float(level)
    return PiecewiseForces(tuple(times.tolist()), tuple(tuple(f) for f in F.tolist()))


@dataclass(frozen=True)
class NominalForces:
    """The two nominal plans of a case, designed once on its nominal modes.

    Attributes
    ----------
    case : str
    horizon : float
        Common final time ``T`` (s) of both plans.
    bounds : tuple of float
        Actuator bounds ``M_i`` (lbf).
    imsc, global_optimum : PiecewiseForces
        The audited closed-form IMSC design's forces ``C^-1 N`` (2.75) and the certified
        global optimum's (the upper-bound plan's arcs).
    imsc_fuel, global_fuel : float
        Their fuels ``int sum |F_i| dt`` (lbf s).
    frequencies : tuple of float
        The nominal frequencies of every computed mode (rad/s).
    C : tuple of tuple, shape (c, c)
        The nominal mode participation matrix ``U_C^T B`` (4.9) the IMSC forces were
        synthesised with.
    """

    case: str
    horizon: float
    bounds: tuple
    imsc: PiecewiseForces
    global_optimum: PiecewiseForces
    imsc_fuel: float
    global_fuel: float
    frequencies: tuple = ()
    C: tuple = ()

    def to_dict(self) -> dict:
        return {"case": self.case, "horizon": self.horizon, "bounds": list(self.bounds),
                "imsc": self.imsc.to_dict(), "global_optimum": self.global_optimum.to_dict(),
                "imsc_fuel": self.imsc_fuel, "global_fuel": self.global_fuel,
                "frequencies": list(self.frequencies), "C": [list(r) for r in self.C]}

    @classmethod
    def from_dict(cls, d: dict) -> NominalForces:
        return cls(case=d["case"], horizon=float(d["horizon"]),
                   bounds=tuple(float(b) for b in d["bounds"]),
                   imsc=PiecewiseForces.from_dict(d["imsc"]),
                   global_optimum=PiecewiseForces.from_dict(d["global_optimum"]),
                   imsc_fuel=float(d["imsc_fuel"]), global_fuel=float(d["global_fuel"]),
                   frequencies=tuple(float(w) for w in d["frequencies"]),
                   C=tuple(tuple(float(v) for v in r) for r in d["C"]))


def nominal_forces(case=None, bound=None, horizon="case", method: str = "lp",
                   setup=None) -> NominalForces:
    """The case's audited IMSC design and certified global optimum, as forces.

    Parameters
    ----------
    case : Case or str, optional
    bound : float or array_like, optional
        Actuator bounds; default the case's.
    horizon : float, "case" or None
        As :func:`imsc_opt.minfuel.synthesis.design_case`; the global optimum is solved
        at the design's horizon.
    method : {"lp", "dual", "auto"}
        Path to the certified global optimum (:func:`imsc_opt.optimum.entry.global_optimum`).
    setup : ControlSetup, optional
        The case's nominal setup, when already built.
    """
    from imsc_opt.control_setup import control_setup
    from imsc_opt.minfuel.audit import certified_design
    from imsc_opt.optimum import global_optimum

    setup = setup or control_setup(case)
    M = np.broadcast_to(np.asarray(setup.case.bounds(setup.c) if bound is None else bound,
                                   float), (setup.c,)).copy()
    design, _ = certified_design(setup=setup, bound=M, horizon=horizon)
    T = float(design.horizon)
    syn = design.synthesis
    imsc = PiecewiseForces(tuple(syn.times.tolist()),
                           tuple(tuple(f) for f in syn.actuator_force.tolist()))
    glob = global_optimum(setup, M, T, method=method)
    return NominalForces(case=setup.case.name, horizon=T, bounds=tuple(M.tolist()),
                         imsc=imsc, global_optimum=forces_from_arcs(glob.arcs, T),
                         imsc_fuel=float(design.fuel), global_fuel=float(glob.fuel),
                         frequencies=tuple(setup.modal.frequencies.tolist()),
                         C=tuple(tuple(r) for r in np.asarray(setup.C).tolist()))


def propagate_forces(frequencies, participation, x0, forces: PiecewiseForces):
    """Exact modal state at the last breakpoint under piecewise-constant forces.

    Parameters
    ----------
    frequencies : array_like, shape (n,)
        ``w_r`` (0 for a rigid-body mode).
    participation : array_like, shape (n, c)
        ``U^T B``: the modal force of mode ``r`` is ``(U^T B F)_r`` (2.67).
    x0 : array_like, shape (n, 2)
        Modal initial states ``[xi, xi']``.
    forces : PiecewiseForces

    Returns
    -------
    ndarray, shape (n, 2)
        ``[xi(T), xi'(T)]``: exact, by superposition of the arcs' exact responses
        (:func:`imsc_opt.minfuel.plan.propagate_arc`, 5.47, 5.48, 5.78-5.81).
    """
    from imsc_opt.minfuel.plan import propagate_arc

    w = np.asarray(frequencies, float)
    P = np.asarray(participation, float)
    X = np.array(x0, dtype=float).reshape(-1, 2)
    times = np.asarray(forces.times, float)
    N = P @ np.asarray(forces.forces, float).reshape(P.shape[1], times.size - 1)
    dt, T = np.diff(times), float(times[-1])
    out = np.empty_like(X)
    for r in range(w.size):
        # linearity: the free motion of x0 over [0, T] plus, for every arc k, the state
        # its force leaves at times[k+1] from rest, moved freely to T
        g1, g2 = propagate_arc(float(w[r]), 0.0, 0.0, N[r], dt)
        a1, a2 = propagate_arc(float(w[r]), g1, g2, 0.0, T - times[1:])
        f1, f2 = propagate_arc(float(w[r]), X[r, 0], X[r, 1], 0.0, T)
        out[r] = f1 + a1.sum(), f2 + a2.sum()
    return out


def modal_energy(frequencies, state) -> np.ndarray:
    """``(xi'^2 + w^2 xi^2) / 2`` of every mode (a rigid mode's: kinetic only)."""
    w = np.asarray(frequencies, float)
    X = np.asarray(state, float).reshape(-1, 2)
    return 0.5 * (X[:, 1] ** 2 + (w * X[:, 0]) ** 2)


# ----------------------------------------------------------------------- the residual
@dataclass(frozen=True)
class PlanResidual:
    """What one nominal plan leaves at the horizon on the perturbed modes.

    Attributes
    ----------
    controlled : float
        Residual energy of the controlled modes / initial energy.
    uncontrolled : float
        Energy of the uncontrolled computed modes at ``T`` / initial energy: their own
        initial motion (the plans do not aim at it) and the spillover, together.
    spillover : float
        The spillover alone (2.76): the energy the forces leave in the uncontrolled modes
        when those start at rest (by linearity, the forced part of their motion) /
        initial energy.
    mode_energy : tuple of float
        Every computed mode's residual energy / initial energy.
    rigid_offset : float or None
        Largest ``|xi_r(T)|`` of the controlled rigid-body modes (a displacement at rest
        holds no energy), None without rigid modes.
    """

    controlled: float
    uncontrolled: float
    spillover: float
    mode_energy: tuple
    rigid_offset: float | None

    @property
    def total(self) -> float:
        """Energy of every computed mode at ``T`` / initial energy."""
        return self.controlled + self.uncontrolled

    def to_dict(self) -> dict:
        return {"controlled": self.controlled, "uncontrolled": self.uncontrolled,
                "spillover": self.spillover, "total": self.total,
                "mode_energy": list(self.mode_energy), "rigid_offset": self.rigid_offset}


def plan_residual(frequencies, participation, x0, forces: PiecewiseForces, c: int,
                  initial_energy: float) -> PlanResidual:
    """Residual energies of ``forces`` applied to modes ``(frequencies, U^T B, x0)``
    (:func:`propagate_forces`), the lowest ``c`` controlled, relative to
    ``initial_energy``."""
    w = np.asarray(frequencies, float)
    P = np.asarray(participation, float)
    xT = propagate_forces(w, P, x0, forces)
    E = modal_energy(w, xT) / initial_energy
    forced = propagate_forces(w[c:], P[c:], np.zeros((w.size - c, 2)), forces)
    rigid = np.flatnonzero(w[:c] == 0.0)
    return PlanResidual(controlled=float(E[:c].sum()), uncontrolled=float(E[c:].sum()),
                        spillover=float(modal_energy(w[c:], forced).sum() / initial_energy),
                        mode_energy=tuple(E.tolist()),
                        rigid_offset=float(np.abs(xT[rigid, 0]).max()) if rigid.size
                        else None)


def coupling(C_nominal, C_perturbed) -> tuple[float, float]:
    """``(largest |K_rs|, r != s; largest |K_rr - 1|)`` of ``K = C' C^-1``.

    The IMSC forces ``F = C^-1 N`` (2.75) reach the perturbed controlled modes as
    ``C' F = K N``: ``K = I`` nominally, off-diagonal terms couple the modal plans, the
    diagonal's departure from 1 is each mode's gain error.  Each row is signed so that
    its diagonal is positive (a mode shape's sign is a convention).
    """
    K = np.linalg.solve(np.asarray(C_nominal, float).T,
                        np.asarray(C_perturbed, float).T).T
    K = K * np.where(np.diag(K) < 0, -1.0, 1.0)[:, None]
    off = K - np.diag(np.diag(K))
    return float(np.abs(off).max()) if K.size > 1 else 0.0, \
        float(np.abs(np.diag(K) - 1.0).max())


@dataclass(frozen=True)
class PerturbationResult:
    """The nominal IMSC design and global optimum on a perturbed model.

    Attributes
    ----------
    case : str
    kind : str
        ``"structure"`` (:func:`structure_perturbation`) or ``"frequency"``
        (:func:`~imsc_opt.sensitivity.structure_frequency.frequency_perturbation`).
    perturbation : dict
        The relative perturbations: ``stiffness``, ``mass``, ``tension``; or
        ``frequency``, one per computed mode.
    horizon : float
        ``T`` (s), where the residual is measured.
    controlled_modes : int
    nominal_frequencies, frequencies : tuple of float
        Every computed mode's frequency, nominal and perturbed (rad/s).
    initial_energy : float
        Initial energy of the computed modes of the perturbed model (lbf in).
    uncontrolled_initial : float
        The uncontrolled modes' share of it: what they would keep with no spillover (the
        plans do not aim at them).
    coupling, gain_error : float
        :func:`coupling` of the nominal and perturbed ``U_C^T B``.
    imsc, global_optimum : PlanResidual
    """

    case: str
    kind: str
    perturbation: dict
    horizon: float
    controlled_modes: int
    nominal_frequencies: tuple
    frequencies: tuple
    initial_energy: float
    uncontrolled_initial: float
    coupling: float
    gain_error: float
    imsc: PlanResidual
    global_optimum: PlanResidual

    def to_dict(self) -> dict:
        return {"case": self.case, "kind": self.kind, "perturbation": dict(self.perturbation),
                "horizon": self.horizon, "controlled_modes": self.controlled_modes,
                "nominal_frequencies": list(self.nominal_frequencies),
                "frequencies": list(self.frequencies),
                "initial_energy": self.initial_energy,
                "uncontrolled_initial": self.uncontrolled_initial, "coupling": self.coupling,
                "gain_error": self.gain_error, "imsc": self.imsc.to_dict(),
                "global_optimum": self.global_optimum.to_dict()}


def residual_result(case: str, kind: str, perturbation: dict, nominal: NominalForces,
                    frequencies, participation, x0, c: int) -> PerturbationResult:
    """Both plans' residuals on a perturbed modal model (``frequencies``, ``U'^T B`` of
    every computed mode, modal initial state ``x0``)."""
    w = np.asarray(frequencies, float)
    P = np.asarray(participation, float)
    E = modal_energy(w, x0)
    E0 = float(E.sum())
    if not E0 > 0:
        raise InputError("CASE", "an initial condition that excites the computed modes "
                         "(the residual is relative to the initial energy)", case)
    k, g = coupling(nominal.C, P[:c]) if len(nominal.C) else (float("nan"),) * 2
    return PerturbationResult(
        case=case, kind=kind, perturbation=perturbation, horizon=nominal.horizon,
        controlled_modes=c, nominal_frequencies=tuple(nominal.frequencies),
        frequencies=tuple(w.tolist()), initial_energy=E0,
        uncontrolled_initial=float(E[c:].sum()) / E0, coupling=k, gain_error=g,
        imsc=plan_residual(w, P, x0, nominal.imsc, c, E0),
        global_optimum=plan_residual(w, P, x0, nominal.global_optimum, c, E0))


def perturbed_setup(case, stiffness: float = 0.0, mass: float = 0.0, tension: float = 0.0):
    """The control setup (:func:`imsc_opt.control_setup.control_setup`) of the perturbed
    lattice: its modes in the canonical basis, ``B``, and the case's initial condition
    on it."""
    from imsc_opt.control_setup import control_setup

    given = {"stiffness": stiffness, "mass": mass, "tension": tension}
    case = _lattice_case(case, next((n for n in PARAMETERS if given[n]), "stiffness"))
    return control_setup(case, structure=perturbed_structure(case, stiffness, mass, tension))


def structure_perturbation(case=None, stiffness: float = 0.0, mass: float = 0.0,
                           tension: float = 0.0, *, nominal: NominalForces | None = None,
                           bound=None, horizon="case", method: str = "lp"
                           ) -> PerturbationResult:
    """Residual energy of the nominal plans on the perturbed lattice (module docstring).

    Parameters
    ----------
    case : Case or str, optional
        A lattice case (default Ch. VI).
    stiffness, mass, tension : float
        Relative perturbations (:func:`perturbed_structure`).
    nominal : NominalForces, optional
        The plans (:func:`nominal_forces`), computed once for many perturbations; default
        computed here with ``bound``, ``horizon`` and ``method``.

    Returns
    -------
    PerturbationResult
        ``kind = "structure"``.

    Raises
    ------
    InputError
        A perturbation of 100 % or more, a case with no lattice to perturb (a modal case:
        use :func:`~imsc_opt.sensitivity.structure_frequency.frequency_perturbation`).
    """
    from imsc_opt.cases import Case, load_case

    d = {"stiffness": check_perturbation("stiffness", stiffness),
         "mass": check_perturbation("mass", mass),
         "tension": check_perturbation("tension", tension)}
    case = case if isinstance(case, Case) else load_case(case)
    _lattice_case(case, next((n for n in PARAMETERS if d[n]), "stiffness"))
    nominal = nominal or nominal_forces(case, bound, horizon, method)
    return perturbed_residual(case, nominal, **d)[0]


def perturbed_residual(case, nominal: NominalForces, stiffness: float = 0.0,
                       mass: float = 0.0, tension: float = 0.0):
    """``(result, setup)``: :func:`structure_perturbation` with the plans given, and the
    perturbed lattice's setup it ran on (:func:`perturbed_setup`)."""
    s = perturbed_setup(case, stiffness, mass, tension)   # validates them
    d = dict(s.structure.info["perturbation"])
    x0 = np.column_stack([s.initial.displacement, s.initial.velocity])
    return residual_result(s.case.name, "structure", d, nominal, s.modal.frequencies,
                           s.modal.shapes.T @ s.B, x0, s.c), s
