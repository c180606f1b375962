"""Units for the transcriptions: an exact change of time and state scale by powers of two.

A :class:`~imsc_opt.optimum.fuel_problem.FuelProblem` in the units a model comes in
(a Nastran model: kHz modes, a horizon of milliseconds, modal coordinates of 1e-5) can
be far from the sizes the solvers' **absolute** thresholds assume.  What actually goes
wrong is measured (``imsc-opt gap beam``; the user guide's "Your own model"): HiGHS drops
matrix entries below its
``small_matrix_value`` (1e-9) and judges rows to an absolute 1e-9, and the condensed
LP's columns ``Ad^j Bd`` of the beam case at ``K = 2000`` are ~1e-9 (displacement rows)
for a right-hand side of ~3e-5: the LP is declared infeasible at a horizon twice its
minimum time.  Time alone cannot fix that: under ``t' = s t`` the zero-order-hold maps
``expm(A h)`` and ``int_0^h expm(A r) dr B`` are *invariant* (``A h = (A/s)(s h)``), so
the LP's matrix is the same; only its cost changes.  What conditions it is the size of
the states, i.e. the unit of the modal coordinates.  (A state scale cannot bring every
entry of a row up: a condensed displacement row spans ``~2 K`` from ``T h b`` down to
``h^2 b / 2``, which on a millisecond horizon near the minimum time is below the
threshold in any units; those LPs are equilibrated per row and column where HiGHS would
lose them, :func:`~imsc_opt.optimum.lp_model.dropped_mass`.)  Hence two scales:

* time ``t' = s t`` (switch times, IPOPT's duration variables and the grids' relative
  thresholds are then O(1..10), and the LP's cost ``h' w`` is O(1e-3) as for Ch. VI);
* state ``x = D z`` with ``D = c diag(d)``: ``d = s`` on the velocity of each undamped
  modal pair (:func:`~imsc_opt.optimum.fuel_problem.modal_blocks`), so that the
  scaled velocity is ``dxi/dt'``, and 1 elsewhere; ``c`` brings the initial (or target)
  state to O(1).

With ``dz/dt' = D^-1 (A/s) D z + D^-1 (B/s) u``:

    A' = D^-1 A D / s,   B' = D^-1 B / s,   z0 = D^-1 x0,   z_T = D^-1 x_T,   T' = s T,

bounds and weights unchanged, and an admissible ``u(t)`` of the original problem is
``u'(t') = u(t'/s)`` of the scaled one (a bijection), with

    J = J' / s,   t = t' / s,   x(t) = D z(t'),   nu = D^-1 nu' / s

(the Lagrangian ``J' + nu'^T (z(T') - z_T) = s [J + (D^-T nu' / s)^T (x(T) - x_T)]``).
A modal pair ``[[0, 1], [-w^2, 0]]`` becomes ``[[0, 1], [-(w/s)^2, 0]]``: still a modal
pair (the closed-form maps of :mod:`~imsc_opt.optimum.nlp` apply), frequency ``w/s``.

``s`` and ``c`` are **powers of two**, so every scaled datum is the exact image of the
original one (no rounding, barring overflow), and mapping back (``/ s``, ``* D``) is
exact too.  Even so, nothing is trusted to the mapping: the certificate of a scaled
solution is recomputed on the *original* problem
(:func:`~imsc_opt.optimum.original_units.recertify`): the mapped plan is
propagated exactly in original units (:func:`~imsc_opt.optimum.certificate.
feasible_upper_bound`) and the dual function is evaluated at the mapped ``nu`` on the
original problem (:func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`); both are
floating-point scale-covariant (relative tolerances only), so the interval is that of
the original problem, to its own rounding.

The scales (:func:`transcription_scaling`): no scaling (``s = c = 1``, the problem
itself, bit for bit) when the rate ``r = max(rho(A), 1/T)`` (``rho`` the spectral
radius: the fastest modal frequency) and the state size ``sigma`` (inf-norm of ``z0``,
else ``z_T``) lie in :data:`WINDOW`; otherwise the power of two that brings each into
it.  The Ch. VI case (``rho = 15.0 rad/s``, ``|x0| = 0.586``) is inside: unscaled.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from imsc_opt.optimum.fuel_problem import FuelProblem, fuel_problem, modal_blocks

__all__ = ["WINDOW", "Scaling", "unit_scales", "transcription_scaling"]

#: the range of rate (rad per unit time) and state size left alone; outside it the
#: scale is the power of two that brings the value just inside
WINDOW = (1.0 / 16.0, 16.0)


def _power_of_two(value: float, lo: float = WINDOW[0], hi: float = WINDOW[1]) -> float:
    """1 if ``lo <= value <= hi`` (or value is 0/inf), else the power of two ``p`` with
    ``value / p`` in ``(hi/2, hi]`` (value above) or ``[lo, 2 lo)`` (value below)."""
    if not np.isfinite(value) or value <= 0 or lo <= value <= hi:
        return 1.0
    if value > hi:
        return float(2.0 ** np.ceil(np.log2(value / hi)))
    return float(2.0 ** np.floor(np.log2(value / lo)))


@dataclass(frozen=True)
class Scaling:
    """An exact change of units of a fuel problem (module docstring).

    Attributes
    ----------
    original : FuelProblem
    problem : FuelProblem
        The scaled problem (``original`` itself when :attr:`identity`).
    s : float
        Time scale ``t' = s t`` (a power of two).
    D : ndarray, shape (n,)
        State scale ``x = D z`` (powers of two).
    """

    original: FuelProblem
    problem: FuelProblem
    s: float
    D: np.ndarray

    @property
    def identity(self) -> bool:
        return self.s == 1.0 and bool(np.all(self.D == 1.0))

    def fuel(self, scaled_fuel: float) -> float:
        """Original-units fuel of a scaled fuel: ``J = J' / s``."""
        return float(scaled_fuel) / self.s

    def time(self, scaled_time):
        """Original time of a scaled time: ``t = t' / s``."""
        return np.asarray(scaled_time, dtype=float) / self.s

    def nu(self, scaled_nu) -> np.ndarray:
        """Original multiplier: ``nu = D^-1 nu' / s``."""
        return np.asarray(scaled_nu, dtype=float).reshape(-1) / self.D / self.s

    def arcs(self, scaled_arcs) -> list:
        """Per-input ``(start, end, level)`` in original time (levels unchanged)."""
        return [[(float(a) / self.s, float(b) / self.s, float(lv)) for a, b, lv in seq]
                for seq in scaled_arcs]

    def lp_result(self, r):
        """A :class:`~imsc_opt.optimum.lp.FuelLPResult` of the scaled problem in
        original units (fuel, objective, states, grid, step, multiplier; the switching
        function ``sigma = -b^T p`` is invariant; the residual is re-measured against the
        original problem's state scale)."""
        if self.identity:
            return r
        x = np.asarray(r.x) * self.D
        resid = float(np.abs(x[-1] - self.original.target).max()
                      / self.original.state_scale())
        return replace(r, fuel=self.fuel(r.fuel), objective=self.fuel(r.objective), x=x,
                       t=self.time(r.t), h=float(r.h) / self.s, nu=self.nu(r.nu),
                       terminal_residual=resid)

    def infeasible(self, exc):
        """An :class:`~imsc_opt.optimum.fuel_problem.InfeasibleHorizonError` of the
        scaled problem, restated in original time."""
        from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError

        if self.identity:
            return exc
        tmin = None if exc.minimum_time is None else float(exc.minimum_time) / self.s
        return InfeasibleHorizonError(self.original.T, exc.status, exc.solver, tmin)


def unit_scales(A, x0, T: float, target=None) -> tuple[float, np.ndarray]:
    """The time scale ``s`` and state scale ``D`` (``x = D z``) of the module docstring
    for a system ``x' = A x`` from ``x0`` (to ``target``) over ``T``: powers of two, 1
    where the rate ``max(rho(A), 1/T)`` and the state size are within :data:`WINDOW`."""
    A = np.asarray(A, dtype=float)
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    target = np.zeros_like(x0) if target is None else np.asarray(target, float).reshape(-1)
    rho = float(np.abs(np.linalg.eigvals(A)).max()) if A.size else 0.0
    s = _power_of_two(max(rho, 1.0 / float(T)))
    d = np.ones(x0.size)
    for b in modal_blocks(A) or ():
        if b[0] == "mode":
            d[b[2]] = s
    size = max(float(np.abs(x0 / d).max()), float(np.abs(target / d).max()))
    return s, d * _power_of_two(size)


def transcription_scaling(problem: FuelProblem) -> Scaling:
    """The powers-of-two time and state scales for the transcriptions (module docstring).

    Parameters
    ----------
    problem : FuelProblem

    Returns
    -------
    Scaling
        With ``problem`` itself as :attr:`Scaling.problem` when no scaling is needed.
    """
    A = problem.A
    s, D = unit_scales(A, problem.x0, problem.T, problem.target)
    if s == 1.0 and np.all(D == 1.0):
        return Scaling(problem, problem, 1.0, D)
    scaled = fuel_problem((A * D[None, :] / D[:, None]) / s, problem.B / D[:, None] / s,
                          problem.x0 / D, problem.T * s, problem.bounds, problem.weights,
                          problem.target / D)
    return Scaling(problem, scaled, s, D)
