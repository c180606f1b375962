"""The certified robust coupled minimum-fuel plan: many uncertain modes, many actuators.

Problem (:class:`CoupledRobustProblem`, built from a case by :func:`coupled_problem`):
the coupled problem (5.1-5.4) of the case (the one the certified global optimum solves,
:func:`imsc_opt.optimum.entry.global_problem`: the controlled modes
``xi_r'' + omega_r^2 xi_r = sum_i C_ri F_i``, ``|F_i| <= M_i``, the case's initial
modal state and horizon) on a zero-order-hold grid of ``N`` steps, minimising
``sum_i int |F_i| dt``, with **every** controlled frequency uncertain at once and
independently, ``omega_r in I_r = [omega_r0 (1 - delta), omega_r0 (1 + delta)]``, each
actuator's gain uncertain, ``F_i -> (1 + g_i) F_i`` with ``|g_i| <= gamma``, and the
residual energy of the controlled modes at ``T`` at most ``epsilon`` of the initial
energy for every parameter value of the box:

    sum_r E_r(T) <= epsilon E_0,   E_r = (xi_r'^2 + omega_r^2 xi_r^2) / 2

(mass-normalised modes, so ``E_r = omega_r^2 |W_r|^2 / 2`` with the complex terminal
state ``W_r`` of :mod:`imsc_opt.robust.modes`).

Design: an LP, the proofs per mode
----------------------------------
With nominal gains the modes are separable in ``omega``: ``max_box sum_r E_r =
sum_r max_{I_r} E_r``.  With a budget ``b_r >= 0`` per mode the robust constraint is
**exactly** ``sqrt(E_r(omega)) = omega |W_r(omega)| / sqrt 2 <= b_r`` on ``I_r`` and
``sum_r b_r^2 <= epsilon E_0`` (the smallest budgets are the modes' worst energies).
Budgets on the energy amplitude rather than on ``|W_r|`` (with a constant
``omega_hi^2 / 2``) keep this reformulation exact.

* The **relaxation** (lower bound): on a finite set of frequencies per mode, the outer
  polygons of :mod:`~imsc_opt.robust.exchange` (``Re(e^{-i theta_j} W_r) <= sqrt 2
  b_r / omega``), the budgets ``0 <= b_r <= sqrt(epsilon E_0)`` and tangent cuts of the
  ball: for any ``b* >= 0``, Cauchy-Schwarz gives ``sum_r b*_r b_r <= sqrt(epsilon
  E_0) |b*|`` for every feasible ``b``.  Fewer, weaker constraints, at nominal gains (a
  finite subset of the uncertainty set: nominal gains, or with ``gamma > 0`` the two
  uniform gain corners, each with its own budgets and ball, :func:`relaxation_gains`):
  its weak-duality value at the HiGHS
  multipliers (:func:`box_dual_bound`) is a valid lower bound of the robust optimum.
* The **plan** (upper bound): the inner polygons (margin ``eta``) at the same
  frequencies, and budgets inside the ball by construction: ``b`` in the convex hull of
  ``0`` and points on the ball's sphere (the axis points, which alone give the simplex
  ``sum b_r <= sqrt(epsilon E_0)``, and each relaxation's and plan's budgets scaled onto
  the sphere).  Each round adds a cut at the relaxation's budgets and hull points, and
  adds the local maxima of the plan's scan to the frequency sets (the exchange).
* **Gains**: ``W_r(omega, g) = W_r(omega, 0) + sum_i g_i C_ri V_i(omega)`` with ``V_i``
  the response of a unit-gain mode to ``F_i`` alone, so by the triangle inequality

      |W_r(omega, g)| <= |W_r(omega, 0)| + gamma sum_i |C_ri| |V_i(omega)|

  for every gain in the box.  The plan holds this sufficient condition (epigraph
  variables ``t >= |V_i|`` by inner octagons); the ``2^m`` vertices are not enumerated
  (64 gain vertices times six modes of polygons is past the LP's size target).  The
  relaxation holds only two gain points, and the plan the sufficient condition, so with
  ``gamma > 0`` the fuel interval is wider.
* **Proof** (:mod:`~imsc_opt.robust.coupled_proof`): per mode, ball arithmetic over
  the whole of ``I_r`` proves the (sufficient) amplitude bound within ``sqrt 2 b_r /
  omega``, then ``sum_r b_r^2 <= epsilon E_0`` is checked in ball arithmetic.  A plan
  whose proof does not close is returned with ``status = "not proven"``.

The problem's data and the relaxation's rows are in :mod:`~imsc_opt.robust.coupled_model`
(re-exported here), the proofs and the scan in :mod:`~imsc_opt.robust.coupled_proof`.

With an initial displacement the initial energy depends on ``omega``: the plan is held
to ``E_0`` at the box's low end (the smallest), the relaxation to its high end (the
largest), so both remain correct (the Ch. VI impulse has velocities only, where the
two coincide).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from imsc_opt.errors import CertificationError, InputError, ProvenInfeasible
from imsc_opt.optimum.certificate import rounding_margin
from imsc_opt.robust.coupled_model import (  # noqa: F401 -- re-exported
    _HIGHS,
    _SQ2,
    DEFAULT_STEPS,
    GAIN_SIDES,
    CoupledRobustProblem,
    _mode_rows,
    _relaxation_cost,
    _upper_bounds,
    box_dual_bound,
    coupled_problem,
    relaxation_rows,
)
from imsc_opt.robust.coupled_proof import (
    energy_certificate,
    infeasibility_certificate,
    prove_mode,
    scan_modes,
)
from imsc_opt.robust.exchange import ETA, POLYGON_SIDES, FuelInterval

__all__ = ["CoupledRobustPlan", "robust_coupled_optimum"]
#: also importable from here (defined in :mod:`~imsc_opt.robust.coupled_model`):
#: CoupledRobustProblem, coupled_problem, DEFAULT_STEPS, relaxation_rows, box_dual_bound

@dataclass(frozen=True)
class CoupledRobustPlan:
    """The certified robust coupled plan (:func:`robust_coupled_optimum`).

    Attributes
    ----------
    problem : CoupledRobustProblem
    forces : ndarray, shape (m, N)
        Actuator levels ``F_ik`` on the grid (problem's units).
    fuel : float
        ``sum_i sum_k |F_ik| dt``.
    fuel_interval : FuelInterval
        ``lower`` certified by weak duality on the relaxation (multipliers in the order
        of :func:`relaxation_rows`), ``upper`` the plan's fuel.
    budgets : ndarray, shape (c,)
        ``b_r``: each mode's proven worst ``sqrt(E_r)`` allowance.
    proofs : tuple of ModeProof
        Per mode (:mod:`~imsc_opt.robust.coupled_proof`).
    energy_bound : float
        Rigorous upper bound of ``sum_r b_r^2 / E_0`` (the certified worst relative
        residual energy over the box when every mode is proven).
    robust : bool
        Every mode proven, the energy bound at most ``epsilon``, the interval valid.
    status : str
        ``"robust"`` or ``"not proven"`` (``reason`` says why).
    reason : str
    samples : tuple of tuple
        Per mode, the frequencies of the final exchange set.
    cuts : tuple of (int, tuple)
        The relaxation's tangent cuts: the index of the gain of
        :func:`relaxation_gains` and the budget point ``b*``.
    iterations : int
    scan_max : ndarray, shape (c,)
        Largest scanned ``sqrt(E_r)`` bound over ``b_r`` per mode (a search, not a
        bound).
    """

    problem: CoupledRobustProblem
    forces: np.ndarray
    fuel: float
    fuel_interval: FuelInterval
    budgets: np.ndarray
    proofs: tuple
    energy_bound: float
    robust: bool
    status: str
    reason: str
    samples: tuple
    cuts: tuple
    iterations: int
    scan_max: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def piecewise(self):
        """The forces as :class:`~imsc_opt.sensitivity.structure_perturb.PiecewiseForces`
        (for :func:`imsc_opt.robust.structure.forces_on_structures`)."""
        from imsc_opt.sensitivity.structure_perturb import PiecewiseForces

        t = np.arange(self.problem.N + 1) * self.problem.dt
        return PiecewiseForces(tuple(t.tolist()),
                               tuple(tuple(f) for f in np.asarray(self.forces).tolist()))

    def to_dict(self) -> dict:
        return {"problem": self.problem.to_dict(), "fuel": self.fuel,
                "fuel_interval": self.fuel_interval.to_dict(),
                "forces": self.forces.tolist(), "budgets": self.budgets.tolist(),
                "proofs": [p.to_dict() for p in self.proofs],
                "energy_bound": self.energy_bound, "robust": self.robust,
                "status": self.status, "reason": self.reason,
                "samples": [list(s) for s in self.samples],
                "cuts": [[g, list(b)] for g, b in self.cuts], "iterations": self.iterations,
                "scan_max": self.scan_max.tolist()}


def _relaxation(problem, samples, cuts):
    from scipy.optimize import linprog

    A, h = relaxation_rows(problem, samples, cuts)
    ub = _upper_bounds(problem)
    cost = _relaxation_cost(problem)
    res = linprog(cost, A_ub=A, b_ub=h, bounds=list(zip(np.zeros(ub.size), ub)),
                  method="highs", options=_HIGHS)
    if res.status == 2:
        return None
    if res.status != 0:
        raise CertificationError(f"robust coupled relaxation: HiGHS status {res.status} "
                                 f"({res.message})")
    lam = np.maximum(-np.asarray(res.ineqlin.marginals), 0.0)
    mN = problem.m * problem.N
    return dict(b=res.x[2 * mN:].reshape(-1, problem.c), value=float(res.fun), lam=lam,
                bound=box_dual_bound(cost, A, h, ub, lam))


def _plan_lp(problem, samples, points, eta):
    """The inner LP (module docstring) over ``x = [p, n, b, mu (hull weights), t]``."""
    from scipy.optimize import linprog

    c, m, N, K, gam = problem.c, problem.m, problem.N, POLYGON_SIDES, problem.gamma
    rot = np.exp(-2j * np.pi * np.arange(K) / K)
    rot8 = np.exp(-2j * np.pi * np.arange(GAIN_SIDES) / GAIN_SIDES)
    inner, inner8 = np.cos(np.pi / K) * (1 - eta), np.cos(np.pi / GAIN_SIDES)
    P = np.asarray(points, dtype=float)                     # (k, c)
    k = P.shape[0]
    pairs = [(r, s, i) for r in range(c) for s in range(len(samples[r])) for i in range(m)
             if gam > 0 and problem.C[r, i] != 0]
    tix = {key: j for j, key in enumerate(pairs)}
    nx = 2 * m * N + c + k + len(pairs)
    ob, om, ot = 2 * m * N, 2 * m * N + c, 2 * m * N + c + k
    rows, h = [], []
    for r in range(c):
        for s, (w, (z0, R)) in enumerate(zip(samples[r], _mode_rows(problem, r,
                                                                     samples[r]))):
            G = (rot[:, None] * R[None, :]).real
            GF = np.kron(problem.C[r][None, :], G)
            blk = np.zeros((K, nx))
            blk[:, :m * N], blk[:, m * N:2 * m * N] = GF, -GF
            blk[:, ob + r] = -inner * _SQ2 / float(w)
            G8 = (rot8[:, None] * R[None, :]).real               # V_i = R F_i
            for i in range(m):
                if (r, s, i) not in tix:
                    continue
                j = ot + tix[(r, s, i)]
                blk[:, j] = np.cos(np.pi / K) * gam * abs(problem.C[r, i])
                vb = np.zeros((GAIN_SIDES, nx))
                vb[:, i * N:(i + 1) * N], vb[:, m * N + i * N:m * N + (i + 1) * N] = G8, -G8
                vb[:, j] = -inner8
                rows.append(vb)
                h.append(np.zeros(GAIN_SIDES))
            rows.append(blk)
            h.append(-(rot * z0).real)
    hull = np.zeros((c + 1, nx))                    # b <= P^T mu, sum mu <= 1
    hull[:c, ob:ob + c] = np.eye(c)
    hull[:c, om:om + k] = -P.T
    hull[c, om:om + k] = 1.0
    rows.append(hull)
    h.append(np.concatenate([np.zeros(c), [1.0]]))
    cost = np.zeros(nx)
    cost[:2 * m * N] = problem.dt
    M = np.repeat(problem.bounds, N)
    bounds = [(0.0, float(x)) for x in np.concatenate([M, M])] + \
        [(0.0, None)] * (nx - 2 * m * N)
    res = linprog(cost, A_ub=np.vstack(rows), b_ub=np.concatenate(h), bounds=bounds,
                  method="highs", options=_HIGHS)
    if res.status == 2:
        return None
    if res.status != 0:
        raise CertificationError(f"robust coupled plan LP: HiGHS status {res.status} "
                                 f"({res.message})")
    x = res.x
    F = (x[:m * N] - x[m * N:2 * m * N]).reshape(m, N)
    return F, x[ob:ob + c]


def _snap(F, bounds) -> np.ndarray:
    """LP noise removed: levels within 1e-9 M_i of 0 or of +-M_i set to those values
    (the rule of :func:`~imsc_opt.robust.exchange._snap`, per actuator)."""
    from imsc_opt.robust.exchange import _snap as snap1

    return np.vstack([snap1(F[i], float(bounds[i])) for i in range(F.shape[0])])


def _sphere(b, radius: float) -> np.ndarray:
    n = float(np.linalg.norm(b))
    return np.asarray(b, float) * (radius / n) if n > 0 else None


def robust_coupled_optimum(problem: CoupledRobustProblem, *, samples: int = 7,
                           max_iter: int = 40, cut_rounds: int = 12, eta: float = ETA,
                           tol: float = 2e-3, max_cells: int | None = None,
                           progress=None) -> CoupledRobustPlan:
    """The certified robust coupled minimum-fuel plan (module docstring).

    Parameters
    ----------
    problem : CoupledRobustProblem
        From :func:`coupled_problem`.
    samples : int
        Initial equally spaced frequencies per mode (ends included, nominal added).
    max_iter : int
        Rounds (relaxation, plan, scan) before giving up (CertificationError).
    cut_rounds : int
        Rounds after which the budget cuts stop once the frequency sets are complete.
    eta : float
        Design margin of the plan's sample constraints, in (0, 0.1].
    tol : float
        Stop, once the scan is clean, when the relaxation's (uncertified) value is within
        ``tol`` of the plan's fuel (relative) or rose by less than ``tol / 4`` of it in
        the last round.
    max_cells : int, optional
        Cell budget of each mode's proof.
    progress : callable, optional
        Called with one-line messages (progress).

    Returns
    -------
    CoupledRobustPlan
        ``robust`` only with every proof closed.

    Raises
    ------
    InputError
        Bad options.
    CertificationError
        Infeasible (the relaxation itself has no plan: proven by a Farkas certificate of
        :func:`~imsc_opt.robust.coupled_proof.infeasibility_certificate`, else "not
        certified"), or the exchange does not converge.
    """
    if not isinstance(problem, CoupledRobustProblem):
        raise InputError("problem", "a CoupledRobustProblem", type(problem).__name__)
    if not 0 < float(eta) <= 0.1:
        raise InputError("eta", "a design margin in (0, 0.1]", eta)
    if isinstance(samples, bool) or int(samples) < 1:
        raise InputError("samples", "at least 1", samples)
    say = progress or (lambda msg: None)
    c = problem.c
    S = [sorted(set(np.linspace(problem.omega_lo[r], problem.omega_hi[r],
                                int(samples)).tolist()) | {float(problem.omega0[r])})
         for r in range(c)]
    R_plan = float(np.sqrt(problem.epsilon * problem.energy0(problem.omega_lo))) \
        * (1 - 1e-4)
    points = [R_plan * e for e in np.eye(c)]
    # every budget is raised by a floor: a mode the plan leaves (almost) untouched, e.g.
    # an antisymmetric mode under symmetric forces, keeps a budget its proof can close
    # on, and HiGHS's feasibility tolerance (1e-10 on rows of size sqrt 2 b / omega) is
    # covered; with |b| <= R_plan the raised budgets stay in the ball, since
    # (|b| + sqrt(c) floor)^2 <= R^2 for the room 1e-4 R left by R_plan
    floor = 1e-6 * R_plan
    cuts, F, b, rel, it, last = [], None, None, None, 0, -np.inf
    scan_max = np.full(c, np.inf)
    for it in range(1, max_iter + 1):
        rel = _relaxation(problem, S, cuts)
        if rel is None:
            cert = infeasibility_certificate(problem, S, cuts)
            raise (ProvenInfeasible if cert else CertificationError)(
                "robust coupled problem infeasible" + (
                    f" (proven by a Farkas multiplier of the relaxation: dual bound "
                    f"{cert.certified:.3g} above the largest possible fuel)" if cert else
                    " at the sampled frequencies (relaxation infeasible; no Farkas proof "
                    "found, so not certified)"))
        balls = np.sum(rel["b"] ** 2, axis=1) / (problem.epsilon
                                                 * problem.energy0(problem.omega_hi))
        ball = float(balls.max())
        for gi, br in enumerate(rel["b"]):
            if balls[gi] > 1 + 1e-6:
                cuts.append((gi, tuple(float(x) for x in br)))
            if (pt := _sphere(br, R_plan)) is not None:
                points.append(pt)
        sol = _plan_lp(problem, S, points, eta)
        if sol is None:
            raise CertificationError("robust coupled problem not certified: no plan with "
                                     f"the design margin eta = {eta:g} inside the budget "
                                     "hull at the sampled frequencies")
        F, b = _snap(sol[0], problem.bounds), sol[1] + floor
        if (pp := _sphere(b, R_plan)) is not None:
            points.append(pp)
        fuel = float(np.abs(F).sum() * problem.dt)
        new, scan_max = scan_modes(problem, F, b, S, eta)
        say(f"round {it}: {sum(len(s) for s in S)} frequencies, {len(cuts)} cuts, plan "
            f"fuel {fuel:.6g}, relaxation {rel['value']:.6g}, worst scan/budget "
            f"{float(np.max(scan_max)):.4g}")
        gap = (fuel - rel["value"]) / fuel if fuel > 0 else 0.0
        gain = (rel["value"] - last) / fuel if fuel > 0 else 0.0
        last = rel["value"]
        if not any(new):
            # converged, the ball met, the cuts no longer raising the bound (with
            # uncertain gains the plan's sufficient condition keeps a gap), or out of rounds
            if gap <= tol or ball <= 1 + 1e-6 or gain <= tol / 4 or it >= cut_rounds:
                break
        for r in range(c):
            S[r] = sorted(set(S[r]) | set(new[r]))
    else:
        raise CertificationError(f"robust coupled exchange did not converge in {max_iter} "
                                 f"rounds")
    # final relaxation on the final sets, for the certified lower bound
    rel = _relaxation(problem, S, cuts)
    say("proofs per mode (ball arithmetic)")
    proofs = tuple(prove_mode(problem, F, r, float(b[r]), max_cells=max_cells)
                   for r in range(c))
    energy = energy_certificate(problem, b)
    fuel = float(np.abs(F).sum() * problem.dt)
    lb = rel["bound"]
    margin = rounding_margin(lb, fuel)
    lower = lb.certified - margin
    interval = FuelInterval(lower=float(lower), upper=fuel,
                            width=float((fuel - lower) / fuel) if fuel > 0 else 0.0,
                            relaxation_value=rel["value"],
                            error_bound=float(lb.error_bound + margin),
                            samples=sum(len(s) for s in S),
                            valid=bool(fuel - lower >= -2 * margin),
                            multipliers=tuple(float(x) for x in lb.nu),
                            sides=POLYGON_SIDES)
    bad = [p for p in proofs if not p.proven]
    reason = ""
    if bad:
        reason = f"mode {bad[0].mode}: {bad[0].reason}"
    elif energy > problem.epsilon:
        reason = (f"the budgets' energy bound {energy:.6g} exceeds epsilon "
                  f"{problem.epsilon:g}")
    elif not interval.valid:
        reason = "the fuel interval is negative beyond its rounding margin"
    robust = not reason
    return CoupledRobustPlan(problem=problem, forces=F, fuel=fuel, fuel_interval=interval,
                             budgets=np.asarray(b, float), proofs=proofs,
                             energy_bound=float(energy), robust=robust,
                             status="robust" if robust else "not proven", reason=reason,
                             samples=tuple(tuple(s) for s in S), cuts=tuple(cuts),
                             iterations=it, scan_max=np.asarray(scan_max, float))
