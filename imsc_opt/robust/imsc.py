"""Robust IMSC: every controlled mode made robust on its own, the actuator forces
synthesised as IMSC synthesises them.

Independent modal-space control (Ch. II.6, V.2 of NASA CR-3760) designs one modal control
``N_r(t)`` per controlled mode and applies the actuator forces ``F = C^-1 N`` (2.75),
``C = U_C^T B`` (4.9, 5.8).  Here each mode's design is the certified robust
minimum-fuel plan of :func:`~imsc_opt.robust.exchange.robust_min_fuel` for that mode alone
(:func:`~imsc_opt.robust.study.study_problem`): its frequency anywhere in
``omega_r0 [1 - delta, 1 + delta]``, its own initial state from the case's disturbance,
``|N_r| <= Nhat_r``, the modal bound (5.23) of the case's actuator bounds, and its
residual energy at ``T`` at most ``epsilon`` of its initial energy, proven over the whole
interval in ball arithmetic (:mod:`~imsc_opt.robust.proof`).  A controlled mode the
disturbance leaves at rest gets the zero control: in modal space it stays at rest exactly,
whatever its frequency.

**The split of epsilon.**  The tolerance is the total residual energy of the controlled
modes at ``T`` relative to their initial energy,
``sum_r E_r(T) <= epsilon sum_r E_r(0)``.  Each mode is given the share
``epsilon E_r(0)``, i.e. the same *relative* tolerance ``epsilon`` (a split proportional
to the modes' initial energies; the IMSC philosophy: each mode on its own, none told about
the others).  This needs no assumption on the frequencies, since the per-mode statements
are relative to the energy at the mode's own frequency.

**The total proof.**  In modal space the controlled modes are independent (the synthesised
forces give every mode exactly its own control, ``C F = N``), so for every point of the
box (each frequency independently in its interval) the total residual is the sum of the
per-mode residuals, and its worst case is the sum of the per-mode worsts: with
``b_r`` the proven bound of mode ``r`` (``E_r(T) <= b_r E_r(0)``),
``sum_r E_r(T) <= sum_r b_r E_r(0)``, which is at most ``max_r b_r sum_r E_r(0)``, and,
when every mode starts with zero displacement (an impulse, as in the report's cases, so
that ``E_r(0) = xi_r'(0)^2 / 2`` does not depend on the frequency), exactly
``sum_r b_r E_r(0) / sum_r E_r(0)`` relative (:attr:`RobustImsc.residual_bound`).

**Gain errors are refused.**  With actuator gains ``1 + g_i`` the modal forces become
``C diag(1 + g) C^-1 N``: each mode receives a mixture of the other modes' controls, which
its own robust problem never saw (the single-mode problem's gain error is a modal gain,
not this mixing).  Bounding the mixture would need the coupled problem; ``gamma > 0``
raises :class:`~imsc_opt.robust.study.NotAvailable` with that reason.

**The bounds.**  (5.23) guarantees ``sum_i |F_i| <= sum_i M_i`` at every instant, not
each ``|F_i| <= M_i`` (:mod:`imsc_opt.minfuel.bounds`): the synthesis reports each
actuator's peak ``max |F_i| / M_i`` and says whether it exceeds 1.

**The nominal comparison.**  The same per-mode problems on ``omega_r0`` alone (the
certified nominal plans on the same grid and tolerance), their synthesised fuel, and the
worst residual they leave over the box, *attained* (the largest values a dense scan refined
by local maximisation finds, :func:`~imsc_opt.robust.exchange.worst_residual`: values at
actual frequencies, hence lower bounds of the worst; the price of robustness is real);
and the fuel of the audited closed-form IMSC design, every mode exactly at rest at its
nominal frequency (the ``J_imsc`` of the decomposition gap).  Each mode's *modal* fuel
rises with robustness; the *actuator* fuel need not: IMSC minimises each mode's modal
fuel, and ``sum_i |(C^-1 N)_i|`` depends on how the modes' pulses line up in time (a
single-frequency problem has many optimal plans, and the LP returns one of them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.exchange import RobustPlan, robust_min_fuel, worst_residual
from imsc_opt.robust.modes import _delta
from imsc_opt.robust.study import NotAvailable, study_problem

__all__ = ["ModeDesign", "RobustImsc", "robust_imsc", "synthesise_forces", "GAMMA_REFUSED",
           "SPLIT"]

#: How epsilon is split between the modes (module docstring).
SPLIT = "proportional to the modes' initial energies (each mode: epsilon of its own)"
#: Why ``gamma > 0`` is refused for IMSC (module docstring).
GAMMA_REFUSED = ("per-actuator gain errors mix the modal controls (C diag(1 + g) C^-1 N), "
                 "which no single-mode robust problem bounds; robust IMSC is available for "
                 "gamma = 0 only")


@dataclass(frozen=True)
class ModeDesign:
    """One controlled mode of a :class:`RobustImsc`.

    Attributes
    ----------
    mode : int
        Controlled mode, 1-based.
    omega0 : float
        Nominal frequency (rad/s).
    bound : float
        ``Nhat_r`` (5.23).
    q0, v0 : float
        Initial modal state.
    initial_energy : float
        ``(omega0^2 q0^2 + v0^2) / 2``.
    status : str
        ``"robust"`` (proven over the interval) or ``"at rest"`` (no initial state: zero
        control, residual 0 exactly in modal space).
    robust, nominal : RobustPlan or None
        The certified robust plan and the certified nominal plan (``omega0`` alone); None
        for a mode at rest.
    residual_bound : float
        Proven bound of ``E_r(T) / E_r(0)`` over the interval (0 at rest).
    nominal_worst : float
        The nominal plan's largest residual found over the interval (attained: a lower
        bound of its worst; 0 at rest).
    nominal_worst_omega : float
        Where (rad/s).
    """

    mode: int
    omega0: float
    bound: float
    q0: float
    v0: float
    initial_energy: float
    status: str
    robust: RobustPlan | None
    nominal: RobustPlan | None
    residual_bound: float
    nominal_worst: float
    nominal_worst_omega: float

    @property
    def levels(self) -> np.ndarray | None:
        return None if self.robust is None else self.robust.levels

    def to_dict(self) -> dict:
        def plan(p):
            return None if p is None else {
                "levels": [float(u) for u in p.levels], "fuel": p.fuel,
                "fuel_interval": p.fuel_interval.to_dict(), "proof": p.proof.to_dict(),
                "status": p.status}
        return {"mode": self.mode, "omega0": self.omega0, "bound": self.bound,
                "q0": self.q0, "v0": self.v0, "initial_energy": self.initial_energy,
                "status": self.status, "residual_bound": self.residual_bound,
                "nominal_worst": self.nominal_worst,
                "nominal_worst_omega": self.nominal_worst_omega,
                "robust_plan": plan(self.robust), "nominal_plan": plan(self.nominal)}


@dataclass(frozen=True)
class RobustImsc:
    """Outcome of :func:`robust_imsc` (module docstring).

    Attributes
    ----------
    case : str
    delta, epsilon, gamma : float
    horizon : float
        ``T`` (s).
    steps : int
        ``N`` equal steps of ``[0, T]``.
    split : str
        :data:`SPLIT`.
    modes : tuple of ModeDesign
    C : ndarray, shape (c, c)
        ``U_C^T B`` (4.9) the forces are synthesised with.
    bounds : ndarray, shape (c,)
        Actuator bounds ``M_i``.
    forces, nominal_forces : ndarray, shape (c, N)
        ``F = C^-1 N`` on each step, robust and nominal.
    fuel, nominal_fuel : float
        ``J = sum_i sum_k |F_ik| dt`` (the case's force units times s).
    peak_ratio, nominal_peak_ratio : ndarray, shape (c,)
        ``max_k |F_ik| / M_i``.
    within_bounds, nominal_within_bounds : bool
        Every ratio at most 1 (relative slack 1e-12).
    sum_bound_holds : bool
        ``max_k sum_i |F_ik| <= sum_i M_i`` (what (5.23) guarantees).
    closed_form_fuel : float
        ``J_imsc`` of the audited closed-form IMSC design at the same horizon and modal
        bounds (:func:`imsc_opt.minfuel.audit.certified_design`: every mode exactly at rest
        at its nominal frequency; the nominal ``J_imsc`` of the decomposition gap).
    residual_bound : float
        Proven bound of the total controlled residual energy over the box, relative to the
        controlled modes' initial energy (module docstring).
    nominal_worst : float
        The nominal plans' total residual at the per-mode worst frequencies (attained: a
        lower bound of their worst over the box).
    robust : bool
        Every excited mode proven and ``residual_bound <= epsilon``.
    """

    case: str
    delta: float
    epsilon: float
    gamma: float
    horizon: float
    steps: int
    split: str
    modes: tuple
    C: np.ndarray
    bounds: np.ndarray
    forces: np.ndarray
    nominal_forces: np.ndarray
    fuel: float
    nominal_fuel: float
    peak_ratio: np.ndarray
    nominal_peak_ratio: np.ndarray
    within_bounds: bool
    nominal_within_bounds: bool
    sum_bound_holds: bool
    closed_form_fuel: float
    residual_bound: float
    nominal_worst: float
    robust: bool

    @property
    def dt(self) -> float:
        return self.horizon / self.steps

    @property
    def times(self) -> np.ndarray:
        """The grid ``k T / N``, ``k = 0..N``."""
        return np.arange(self.steps + 1) * self.dt

    @property
    def initial_energy(self) -> float:
        """Initial energy of the controlled modes (nominal frequencies)."""
        return float(sum(m.initial_energy for m in self.modes))

    @property
    def price(self) -> float:
        """``fuel / nominal_fuel - 1``."""
        return self.fuel / self.nominal_fuel - 1 if self.nominal_fuel > 0 else float("nan")

    def piecewise(self, nominal: bool = False):
        """The forces as :class:`~imsc_opt.sensitivity.structure_perturb.PiecewiseForces`."""
        from imsc_opt.sensitivity.structure_perturb import PiecewiseForces

        F = self.nominal_forces if nominal else self.forces
        return PiecewiseForces(tuple(self.times.tolist()), tuple(tuple(f) for f in F.tolist()))

    def to_dict(self) -> dict:
        return {"case": self.case, "delta": self.delta, "epsilon": self.epsilon,
                "gamma": self.gamma, "horizon": self.horizon, "steps": self.steps,
                "split": self.split, "robust": self.robust,
                "J_imsc_robust": self.fuel, "J_imsc_nominal": self.nominal_fuel,
                "price": self.price, "J_imsc_closed_form": self.closed_form_fuel,
                "residual_bound": self.residual_bound,
                "nominal_worst": self.nominal_worst,
                "initial_energy": self.initial_energy,
                "bounds": [float(m) for m in self.bounds],
                "peak_ratio": [float(x) for x in self.peak_ratio],
                "nominal_peak_ratio": [float(x) for x in self.nominal_peak_ratio],
                "within_bounds": self.within_bounds,
                "nominal_within_bounds": self.nominal_within_bounds,
                "sum_bound_holds": self.sum_bound_holds,
                "C": [[float(v) for v in r] for r in self.C],
                "forces": [[float(v) for v in r] for r in self.forces],
                "nominal_forces": [[float(v) for v in r] for r in self.nominal_forces],
                "modes": [m.to_dict() for m in self.modes]}


def synthesise_forces(C, modal_levels) -> np.ndarray:
    """``F = C^-1 N`` (2.75) step by step: ``modal_levels`` of shape ``(c, N)``."""
    return np.linalg.solve(np.asarray(C, dtype=float), np.asarray(modal_levels, dtype=float))


def _peaks(F: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, bool, bool]:
    ratio = np.abs(F).max(axis=1) / M
    return ratio, bool(np.all(ratio <= 1 + 1e-12)), \
        bool(np.abs(F).sum(axis=0).max() <= M.sum() * (1 + 1e-12))


def _total(modes, values) -> float:
    """``sum_r v_r E_r(0) / sum_r E_r(0)`` when no mode has an initial displacement, else
    ``max_r v_r`` (module docstring: a bound over the whole box either way)."""
    E = np.array([m.initial_energy for m in modes])
    v = np.asarray(values, dtype=float)
    if any(m.q0 != 0 for m in modes):
        return float(v[E > 0].max())
    return float(v @ E / E.sum())


def robust_imsc(case_or_setup, *, delta, epsilon: float = 0.01, gamma: float = 0.0,
                steps: int = 200, horizon: float | None = None,
                progress=None) -> RobustImsc:
    """Robust IMSC of a case (module docstring).

    Parameters
    ----------
    case_or_setup : str, Case or ControlSetup
        A case with an actuator set (name, object, or its control setup).
    delta : float
        Relative frequency half-width, in ``[0, 1)``.
    epsilon : float
        Total residual energy of the controlled modes at ``T`` relative to their initial
        energy (each mode gets the same relative share, :data:`SPLIT`).
    gamma : float
        Per-actuator gain error; only 0 (:data:`GAMMA_REFUSED`).
    steps : int
        ``N`` equal steps of ``[0, T]`` (every mode on the same grid).
    horizon : float, optional
        ``T``; default the case's ``[minfuel]`` horizon.
    progress : callable, optional
        Called with one-line messages.

    Returns
    -------
    RobustImsc

    Raises
    ------
    InputError
        Bad ``delta``, ``epsilon``, ``gamma``, ``steps`` or ``horizon``.
    NotAvailable
        ``gamma > 0``, or a controlled rigid-body mode (no relative frequency error).
    CertificationError
        A mode's robust problem is infeasible (proven) or its plan not proven.
    """
    from imsc_opt.control_setup import as_setup

    say = progress or (lambda msg: None)
    d = _delta(delta)
    try:
        g = float(gamma)
    except (TypeError, ValueError) as exc:
        raise InputError("gamma", "a relative gain error in [0, 1)", gamma) from exc
    if not 0 <= g < 1:
        raise InputError("gamma", "a relative gain error in [0, 1)", gamma)
    if g > 0:
        raise NotAvailable(GAMMA_REFUSED)
    s = as_setup(case_or_setup)
    w = np.asarray(s.omega_controlled, dtype=float)
    if np.any(w <= 0):
        r = int(np.flatnonzero(w <= 0)[0]) + 1
        raise NotAvailable(f"controlled mode {r} of {s.case.name} is a rigid-body mode: a "
                           "relative frequency error does not apply to it")
    M = np.broadcast_to(np.asarray(s.case.bounds(s.c), dtype=float), (s.c,)).copy()
    modes, N_rob, N_nom = [], [], []
    T = steps_T = None
    for r in range(s.c):
        q0, v0 = float(s.initial.displacement[r]), float(s.initial.velocity[r])
        E0 = 0.5 * (w[r] ** 2 * q0 ** 2 + v0 ** 2)
        if q0 == 0 and v0 == 0:
            say(f"mode {r + 1}: at rest initially, zero control")
            modes.append(ModeDesign(r + 1, float(w[r]), float("nan"), q0, v0, E0, "at rest",
                                    None, None, 0.0, 0.0, float(w[r])))
            N_rob.append(None)
            N_nom.append(None)
            continue
        p, _ = study_problem(None, delta=d, epsilon=epsilon, mode=r + 1, horizon=horizon,
                             steps=steps, setup=s)
        T, steps_T = float(p.T), int(p.N)
        say(f"mode {r + 1}: robust plan over [{p.omega_lo:.6g}, {p.omega_hi:.6g}] rad/s")
        rp = robust_min_fuel(p)
        if not rp.robust:
            raise CertificationError(f"mode {r + 1}: robust plan not certified "
                                     f"({rp.proof.reason or rp.status})")
        nom = robust_min_fuel(p.with_band(p.omega0, p.omega0))
        if not nom.robust:
            raise CertificationError(f"mode {r + 1}: nominal plan not certified "
                                     f"({nom.proof.reason or nom.status})")
        if p.omega_hi > p.omega_lo:
            om, val = worst_residual(p, nom.plan)
            ww, wv = float(om[0]), float(val[0])
        else:
            ww, wv = p.omega0, float(nom.scan_max)
        modes.append(ModeDesign(r + 1, float(w[r]), float(p.bound), q0, v0, E0, "robust",
                                rp, nom, float(rp.proof.max_bound), wv, ww))
        N_rob.append(rp.levels)
        N_nom.append(nom.levels)
    if T is None:
        raise InputError("CASE", "a case whose initial state excites a controlled mode",
                         s.case.name)
    zero = np.zeros(steps_T)
    Nr = np.array([zero if x is None else x for x in N_rob])
    Nn = np.array([zero if x is None else x for x in N_nom])
    F, Fn = synthesise_forces(s.C, Nr), synthesise_forces(s.C, Nn)
    dt = T / steps_T
    ratio, within, sum_ok = _peaks(F, M)
    nratio, nwithin, _ = _peaks(Fn, M)
    from imsc_opt.minfuel.audit import certified_design

    closed, _ = certified_design(setup=s, bound=M, horizon=T)
    bound = _total(modes, [m.residual_bound for m in modes])
    worst = _total(modes, [m.nominal_worst for m in modes])
    return RobustImsc(case=s.case.name, delta=d, epsilon=float(epsilon), gamma=g,
                      horizon=T, steps=steps_T, split=SPLIT, modes=tuple(modes),
                      C=np.asarray(s.C, dtype=float).copy(), bounds=M, forces=F,
                      nominal_forces=Fn, fuel=float(np.abs(F).sum() * dt),
                      nominal_fuel=float(np.abs(Fn).sum() * dt), peak_ratio=ratio,
                      nominal_peak_ratio=nratio, within_bounds=within,
                      nominal_within_bounds=nwithin, sum_bound_holds=sum_ok,
                      closed_form_fuel=float(closed.fuel),
                      residual_bound=bound, nominal_worst=worst,
                      robust=bool(bound <= float(epsilon)))
