"""The coupled robust problem's data and its relaxation rows (shared by
:mod:`~imsc_opt.robust.coupled`, its proofs :mod:`~imsc_opt.robust.coupled_proof` and
the infeasibility certificate): :class:`CoupledRobustProblem` and its builder
:func:`coupled_problem`, the single-mode carrier of each mode's closed form
(:func:`mode_carrier`), the relaxation's rows (:func:`relaxation_rows`, the gains it holds
:func:`relaxation_gains`) and weak duality for a box-bounded LP (:func:`box_dual_bound`).
The problem and the design are stated in :mod:`~imsc_opt.robust.coupled`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.optimum.dual_bound import LowerBound
from imsc_opt.robust.exchange import POLYGON_SIDES, _elastic_rows
from imsc_opt.robust.modes import RobustProblem

__all__ = ["CoupledRobustProblem", "coupled_problem", "mode_carrier", "relaxation_gains",
           "relaxation_rows", "box_dual_bound", "DEFAULT_STEPS"]

#: Grid steps of the coupled plan: 60 over the Ch. VI horizon of 5 s, five a period of
#: its fastest controlled mode (the LP's columns; its rows grow with the samples).
DEFAULT_STEPS = 60
#: Sides of the inner polygons bounding ``|V_i|`` in the gain term (module docstring).
GAIN_SIDES = 8
_SQ2 = float(np.sqrt(2.0))
#: HiGHS options: presolve off (dense rows, as in :mod:`~imsc_opt.robust.exchange`) and
#: feasibility tolerances far below the default 1e-7 absolute, which is about 0.3 % of
#: the smallest budgets of the Ch. VI case (a mode the impulse leaves at rest).
_HIGHS = {"presolve": False, "primal_feasibility_tolerance": 1e-10,
          "dual_feasibility_tolerance": 1e-10}


@dataclass(frozen=True)
class CoupledRobustProblem:
    """The coupled robust minimum-fuel problem (module docstring).

    Attributes
    ----------
    case : str
    omega0 : ndarray, shape (c,)
        Nominal controlled frequencies (rad/s), all positive.
    C : ndarray, shape (c, m)
        Participation matrix (4.9) of the controlled modes.
    q0, v0 : ndarray, shape (c,)
        Initial modal displacements and velocities.
    bounds : ndarray, shape (m,)
        ``M_i``.
    T : float
    N : int
    delta, epsilon, gamma : float
    """

    case: str
    omega0: np.ndarray
    C: np.ndarray
    q0: np.ndarray
    v0: np.ndarray
    bounds: np.ndarray
    T: float
    N: int
    delta: float
    epsilon: float
    gamma: float = 0.0

    @property
    def c(self) -> int:
        return int(self.omega0.size)

    @property
    def m(self) -> int:
        return int(self.C.shape[1])

    @property
    def dt(self) -> float:
        return float(self.T) / int(self.N)

    @property
    def omega_lo(self) -> np.ndarray:
        """Low ends of the intervals (floats: the proof covers exactly these)."""
        return self.omega0 * (1 - self.delta)

    @property
    def omega_hi(self) -> np.ndarray:
        return self.omega0 * (1 + self.delta)

    def energy0(self, omega) -> float:
        """``E_0 = sum_r (omega_r^2 q0_r^2 + v0_r^2) / 2``."""
        w = np.asarray(omega, dtype=float)
        return float(np.sum(w ** 2 * self.q0 ** 2 + self.v0 ** 2) / 2)

    def to_dict(self) -> dict:
        return {"case": self.case, "omega0": self.omega0.tolist(), "C": self.C.tolist(),
                "q0": self.q0.tolist(), "v0": self.v0.tolist(),
                "bounds": self.bounds.tolist(), "T": self.T, "N": self.N,
                "delta": self.delta, "epsilon": self.epsilon, "gamma": self.gamma,
                "omega_lo": self.omega_lo.tolist(), "omega_hi": self.omega_hi.tolist(),
                "energy0": self.energy0(self.omega0)}


def _check_parameters(delta, epsilon, gamma) -> tuple[float, float, float]:
    vals = []
    for name, v, ok, what in (
            ("delta", delta, lambda x: 0 < x < 1, "a relative frequency error in (0, 1)"),
            ("epsilon", epsilon, lambda x: x > 0, "a positive relative energy"),
            ("gamma", gamma, lambda x: 0 <= x < 1, "a relative gain error in [0, 1)")):
        try:
            x = float(v)
        except (TypeError, ValueError) as exc:
            raise InputError(name, what, v) from exc
        if not np.isfinite(x) or not ok(x):
            raise InputError(name, what, v)
        vals.append(x)
    return tuple(vals)


def coupled_problem(case, *, delta: float, epsilon: float = 0.01, gamma: float = 0.0,
                    steps: int = DEFAULT_STEPS, horizon: float | None = None,
                    setup=None) -> CoupledRobustProblem:
    """The coupled robust problem of a case: the controlled modes, actuators, bounds
    ``M_i`` (``case.bounds``), initial modal state and ``[minfuel]`` horizon of the
    coupled problem (:func:`imsc_opt.sensitivity.coupled_problem.coupled_setup`, as the
    global optimum uses them).

    Raises
    ------
    InputError
        Bad ``delta`` (not in (0, 1)), ``epsilon`` (not positive), ``gamma`` (not in
        [0, 1)), ``steps``, ``horizon``, or a case with a rigid controlled mode or no
        initial energy.
    """
    d, eps, g = _check_parameters(delta, epsilon, gamma)
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 2:
        raise InputError("steps", "an integer of at least 2", steps)
    from imsc_opt.sensitivity.coupled_problem import coupled_setup

    s = setup if setup is not None else coupled_setup(case)
    c = s.c
    w = np.asarray(s.omega_controlled, dtype=float)[:c].copy()
    if np.any(w <= 0):
        raise InputError("case", "controlled modes that are all elastic (a rigid-body "
                         "mode has no frequency to be uncertain)", s.case.name)
    T = float(s.case.minfuel_horizon) if horizon is None else horizon
    try:
        T = float(T)
    except (TypeError, ValueError) as exc:
        raise InputError("horizon", "a positive finite time (s)", horizon) from exc
    if not np.isfinite(T) or T <= 0:
        raise InputError("horizon", "a positive finite time (s)", horizon)
    Cc = np.asarray(s.modal.shapes[:, :c].T @ s.B, dtype=float)
    q0 = np.asarray(s.initial.displacement[:c], dtype=float).copy()
    v0 = np.asarray(s.initial.velocity[:c], dtype=float).copy()
    if not np.any(q0) and not np.any(v0):
        raise InputError("case", "an initial state that excites a controlled mode",
                         s.case.name)
    return CoupledRobustProblem(case=s.case.name, omega0=w, C=Cc, q0=q0, v0=v0,
                                bounds=np.asarray(s.case.bounds(Cc.shape[1]), float),
                                T=T, N=int(steps), delta=d, epsilon=eps, gamma=g)


def mode_carrier(problem: CoupledRobustProblem, r: int | None, free: bool = True):
    """A :class:`~imsc_opt.robust.modes.RobustProblem` carrying mode ``r``'s closed form
    ``W`` (unit input gain, the mode's initial state when ``free``, else at rest) for
    the single-mode helpers (:func:`~imsc_opt.robust.exchange._elastic_rows`, the ball
    arithmetic of :mod:`~imsc_opt.robust.proof`).  Its norm, move and tolerance are
    placeholders that nothing here reads.  ``r = None``: the unit mode at rest."""
    if r is None:
        lo = hi = w0 = 1.0
        q0 = v0 = 0.0
    else:
        lo, hi, w0 = (float(x[r]) for x in (problem.omega_lo, problem.omega_hi,
                                            problem.omega0))
        q0, v0 = (float(problem.q0[r]), float(problem.v0[r])) if free else (0.0, 0.0)
    return RobustProblem(omega_lo=lo, omega_hi=hi, omega0=w0, T=float(problem.T),
                         N=int(problem.N), bound=1.0, epsilon=1.0, gain=1.0, q0=q0,
                         v0=v0, move=1.0, norm="amplitude")


# ------------------------------------------------------------------------ the LP rows
def _mode_rows(problem, r: int, omegas):
    """Per sample of mode ``r``: ``(z0, R)`` with ``W_r(0) = z0 + R u_r``, ``u_r = C_r F``
    (``R`` per step, :func:`~imsc_opt.robust.exchange._elastic_rows`)."""
    car = mode_carrier(problem, r)
    return [_elastic_rows(car, float(w)) for w in omegas]


def relaxation_gains(problem: CoupledRobustProblem) -> np.ndarray:
    """The gain errors the relaxation holds, shape ``(k, m)``: none (nominal gains) when
    ``gamma = 0``, else the two uniform corners ``g = -gamma 1`` and ``g = +gamma 1`` of
    the gain box (any finite subset of the box gives a valid relaxation; these two are
    the worst when the actuators act on a mode in phase)."""
    if problem.gamma == 0:
        return np.zeros((1, problem.m))
    return np.vstack([np.full(problem.m, -problem.gamma), np.full(problem.m, problem.gamma)])


def relaxation_rows(problem: CoupledRobustProblem, samples, cuts):
    """``A x <= h`` of the relaxation over ``x = [p, n, b^1, b^2]`` (``F = p - n``, each
    ``m N`` long; one budget vector ``b^g`` of ``c`` entries per gain of
    :func:`relaxation_gains`, one or two): for
    each gain ``g``, each mode ``r``, each sample, each side ``j`` (outer polygon)
    ``Re(e^{-i theta_j} W_r(omega, g)) - sqrt 2 b^g_r / omega <= 0``; then one row per
    cut ``(g, b*)``: ``sum_r b*_r b^g_r <= sqrt(epsilon E_0) |b*|``."""
    c, m, N = problem.c, problem.m, problem.N
    gains = relaxation_gains(problem)
    nb = c * len(gains)
    th = 2 * np.pi * np.arange(POLYGON_SIDES) / POLYGON_SIDES
    rot = np.exp(-1j * th)
    A, h = [], []
    rows = [_mode_rows(problem, r, samples[r]) for r in range(c)]
    for gi, g in enumerate(gains):
        for r in range(c):
            for w, (z0, R) in zip(samples[r], rows[r]):
                G = (rot[:, None] * R[None, :]).real               # (K, N) per unit u_r
                GF = np.kron((problem.C[r] * (1 + g))[None, :], G)  # (K, m N)
                Bc = np.zeros((POLYGON_SIDES, nb))
                Bc[:, gi * c + r] = -_SQ2 / float(w)
                A.append(np.hstack([GF, -GF, Bc]))
                h.append(-(rot * z0).real)
    e0 = problem.energy0(problem.omega_hi)
    for gi, bs in cuts:
        bs = np.asarray(bs, dtype=float)
        row = np.zeros(2 * m * N + nb)
        row[2 * m * N + gi * c:2 * m * N + (gi + 1) * c] = bs
        A.append(row[None, :])
        h.append(np.array([np.sqrt(problem.epsilon * e0) * float(np.linalg.norm(bs))]))
    return np.vstack(A), np.concatenate(h)


def _upper_bounds(problem) -> np.ndarray:
    M = np.repeat(problem.bounds, problem.N)
    bmax = np.sqrt(problem.epsilon * problem.energy0(problem.omega_hi))
    nb = problem.c * len(relaxation_gains(problem))
    return np.concatenate([M, M, np.full(nb, bmax)])


def _relaxation_cost(problem) -> np.ndarray:
    nb = problem.c * len(relaxation_gains(problem))
    return np.concatenate([np.full(2 * problem.m * problem.N, problem.dt), np.zeros(nb)])


def box_dual_bound(cost, A, h, upper, lam) -> LowerBound:
    """Weak duality for ``min cost^T x`` s.t. ``A x <= h``, ``0 <= x <= upper``: for any
    ``lam >= 0``, ``L = -lam^T h + sum_k upper_k min(0, cost_k + (A^T lam)_k)`` is at
    most the optimum (the Lagrangian minimised over the box coordinate by coordinate;
    the form of :func:`~imsc_opt.robust.exchange._dual_bound` with general bounded
    variables).  ``error_bound`` allows ``8 eps`` relative on every row entry (float
    cosines and sines): ``8 eps |lam|_1 max|A| (sum upper + max|h| + 1)``."""
    lam = np.maximum(np.asarray(lam, dtype=float), 0.0)
    red = cost + A.T @ lam
    linear = -float(lam @ h)
    penalty = -float(np.sum(upper * np.minimum(red, 0.0)))
    eps = float(np.finfo(float).eps)
    err = 8 * eps * float(lam.sum() * np.abs(A).max()) * (
        float(upper.sum()) + float(np.abs(h).max()) + 1.0)
    return LowerBound(value=linear - penalty, linear_term=linear, penalty=penalty,
                      error_bound=err, cells=int(cost.size), crossings=0, nu=lam)
