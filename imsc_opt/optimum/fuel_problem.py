"""A minimum-fuel problem, described once for every transcription (LP and NLP).

The continuous problem (the global problem (5.1-5.4) of NASA CR-3760, or one modal
problem (5.24), or several modes at once):

    minimise   J(u) = sum_i w_i int_0^T |u_i(t)| dt
    s.t.       x' = A x + B u,   x(0) = x0,   x(T) = x_T,   |u_i(t)| <= M_i.

Nothing here is specialised: one mode (``n = 2``), several modes stacked block-diagonally,
or the coupled problem in actuator coordinates (``B = [0; C]``, :func:`modal_system`) are
all a :class:`FuelProblem`.  Conventions: time from 0, state units as the caller's, fuel in
input units times seconds (times the weights ``w_i``).

Sign convention of the terminal multiplier (used by every module of this package): the
Lagrangian is ``J + nu^T (x(T) - x_T)``, so the costate is ``p(t) = expm(A^T (T - t)) nu``
(``p' = -A^T p``, ``p(T) = nu``), the Hamiltonian ``w |u| + p^T (A x + B u)`` is minimised
by ``u_i = M_i sign(sigma_i)`` where ``|sigma_i| > w_i`` and ``u_i = 0`` where
``|sigma_i| < w_i``, with the switching function ``sigma_i(t) = -b_i^T p(t)``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from numbers import Real

import numpy as np
import scipy.linalg as sla

from imsc_opt.errors import InputError
from imsc_opt.transcribe.discretize import check_system, zoh

__all__ = ["FuelProblem", "InfeasibleHorizonError", "fuel_problem", "modal_system",
           "modal_blocks", "arcs_terminal_state", "arcs_fuel", "check_arcs"]


class InfeasibleHorizonError(InputError):
    """The horizon is below the minimum time: no admissible control reaches the target.

    Not a solver failure (the solver proved infeasibility).  A subclass of
    :class:`~imsc_opt.errors.InputError` (the horizon is the bad input).

    Attributes
    ----------
    T : float
        The horizon asked for (s).
    minimum_time : float or None
        Numerical estimate of the minimum time (s) where it was computed
        (:func:`imsc_opt.optimum.lp.minimum_time_lp`: LP feasibility bisection on the
        same grid, an upper estimate of the continuous minimum time), else None.
    status : str
        The solver's own status (e.g. ``"infeasible"``, ``"kInfeasible"``).
    solver : str
        The solver that proved infeasibility.
    """

    def __init__(self, T: float, status: str, solver: str,
                 minimum_time: float | None = None):
        self.T = float(T)
        self.minimum_time = minimum_time
        self.status = status
        self.solver = solver
        what = "a horizon at least the minimum time"
        if minimum_time is not None:
            what += f" T_min ~ {minimum_time:.6g} s (numerical, LP bisection)"
        super().__init__("T", what, f"T = {T:.6g} s ({solver}: {status})")


#: ``free_response`` by (A, T, x0), per process
_FREE: dict = {}


@dataclass(frozen=True)
class FuelProblem:
    """A validated minimum-fuel problem (module docstring).

    Attributes
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n, m)
        Input matrix (column ``b_i`` per input).
    x0 : ndarray, shape (n,)
        Initial state.
    T : float
        Horizon (s), positive (the initial guess when the final time is free).
    bounds : ndarray, shape (m,)
        Input bounds ``M_i > 0``.
    weights : ndarray, shape (m,)
        Fuel weights ``w_i > 0`` (default ones).
    target : ndarray, shape (n,)
        Terminal state ``x_T`` (default zero: at rest).
    """

    A: np.ndarray
    B: np.ndarray
    x0: np.ndarray
    T: float
    bounds: np.ndarray
    weights: np.ndarray
    target: np.ndarray

    @property
    def n(self) -> int:
        return int(self.A.shape[0])

    @property
    def m(self) -> int:
        return int(self.B.shape[1])

    def with_horizon(self, T) -> FuelProblem:
        """The same problem with horizon ``T``."""
        return replace(self, T=_horizon(T))

    def discretize(self, K: int) -> tuple[np.ndarray, np.ndarray, float]:
        """Exact ZOH maps ``(Ad, Bd, h)`` of ``K`` equal steps ``h = T / K``."""
        K = _steps(K)
        h = self.T / K
        Ad, Bd = zoh(self.A, self.B, h)
        return Ad, Bd, h

    def free_response(self, T: float | None = None) -> np.ndarray:
        """``expm(A T) x0`` (the terminal state with no control)."""
        T = self.T if T is None else float(T)
        key = (self.A.shape, self.A.dtype.str, self.A.tobytes(), T, self.x0.dtype.str,
               self.x0.tobytes())
        x = _FREE.get(key)
        if x is None:
            # remembered: the solvers ask for it several times a problem (an expm each)
            if len(_FREE) > 256:
                _FREE.clear()
            x = _FREE[key] = sla.expm(self.A * T) @ self.x0
        return x.copy()

    def state_scale(self) -> float:
        """A size of the states involved, for relative terminal residuals:
        ``max(|x0|, |x_T|, |expm(A T) x0|, 1e-6 reach)`` (inf-norms).

        ``reach = max M_i * max |B| * max(T, T^2/2)`` is the order of the state change a
        full-bound control makes over the horizon; its 1e-6 keeps a problem that starts
        (almost) at rest — a mode the initial condition does not excite, ``x0`` zero or at
        round-off — from judging the solver's round-off against a vanishing scale.
        """
        s = max(np.abs(self.x0).max(), np.abs(self.target).max(),
                np.abs(self.free_response()).max())
        reach = float(self.bounds.max() * np.abs(self.B).max() * max(self.T, self.T**2 / 2))
        return float(max(s, 1e-6 * reach, np.finfo(float).tiny))


def _horizon(T) -> float:
    if not isinstance(T, Real) or isinstance(T, bool) or not np.isfinite(T) or T <= 0:
        raise InputError("T", "a positive finite horizon (s)", T)
    return float(T)


def _steps(K) -> int:
    if isinstance(K, bool) or not isinstance(K, (int, np.integer)) or K < 1:
        raise InputError("K", "a positive integer number of steps", K)
    return int(K)


def _vector(name: str, value, size: int, *, positive: bool = False) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(name, f"a real vector of length {size}", value) from exc
    if v.ndim == 0:
        v = np.full(size, float(v))
    v = v.reshape(-1) if v.ndim == 1 else v
    if v.shape != (size,) or not np.all(np.isfinite(v)):
        raise InputError(name, f"a finite vector of length {size}", value)
    if positive and np.any(v <= 0):
        raise InputError(name, "positive entries", value)
    v = v.copy()
    v.setflags(write=False)
    return v


def fuel_problem(A, B, x0, T, bounds, weights=None, target=None) -> FuelProblem:
    """Validate the data of a minimum-fuel problem.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m) or (n,)
    x0 : array_like, shape (n,)
        Initial state.
    T : float
        Horizon (s), positive.
    bounds : float or array_like, shape (m,)
        Input bounds ``M_i > 0`` (a scalar applies to every input).
    weights : float or array_like, shape (m,), optional
        Fuel weights ``w_i > 0``; default 1.
    target : array_like, shape (n,), optional
        Terminal state; default 0 (at rest).

    Returns
    -------
    FuelProblem

    Raises
    ------
    InputError
        Naming the offending input.
    """
    A, B = check_system(A, B)
    A, B = A.copy(), B.copy()
    A.setflags(write=False)
    B.setflags(write=False)
    n, m = B.shape
    return FuelProblem(A=A, B=B, x0=_vector("x0", x0, n), T=_horizon(T),
                       bounds=_vector("bounds", bounds, m, positive=True),
                       weights=_vector("weights", 1.0 if weights is None else weights, m,
                                       positive=True),
                       target=_vector("target", 0.0 if target is None else target, n))


def modal_system(omegas, C, layout: str = "interleaved") -> tuple[np.ndarray, np.ndarray]:
    """State-space pair of undamped modes ``xi_r'' + w_r^2 xi_r = sum_i C_ri F_i``.

    Parameters
    ----------
    omegas : array_like, shape (c,)
        Natural frequencies ``w_r >= 0`` (rad/s); 0 is a rigid-body mode.
    C : array_like, shape (c, m)
        Mode participation matrix (4.9) (identity: each input drives one mode).
    layout : {"interleaved", "stacked"}
        ``"interleaved"``: ``x = [xi_1, xi_1', xi_2, xi_2', ...]`` (one 2x2 block per
        mode); ``"stacked"``: ``x = [xi; xi']``, ``A = [[0, I], [-Omega^2, 0]]``,
        ``B = [0; C]``.

    Returns
    -------
    A : ndarray, shape (2c, 2c)
    B : ndarray, shape (2c, m)
    """
    w = np.atleast_1d(np.asarray(omegas, dtype=float))
    if w.ndim != 1 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InputError("omegas", "a 1-D array of finite frequencies >= 0", omegas)
    C = np.asarray(C, dtype=float)
    if C.ndim == 1:
        C = C.reshape(-1, 1)
    if C.ndim != 2 or C.shape[0] != w.size or not np.all(np.isfinite(C)):
        raise InputError("C", f"a finite ({w.size}, m) matrix", C)
    c, m = C.shape
    A = np.zeros((2 * c, 2 * c))
    B = np.zeros((2 * c, m))
    if layout == "interleaved":
        pos, vel = np.arange(0, 2 * c, 2), np.arange(1, 2 * c, 2)
    elif layout == "stacked":
        pos, vel = np.arange(c), np.arange(c, 2 * c)
    else:
        raise InputError("layout", "'interleaved' or 'stacked'", layout)
    A[pos, vel] = 1.0
    A[vel, pos] = -(w**2)
    B[vel] = C
    return A, B


def modal_blocks(A) -> list[tuple] | None:
    """Decompose ``A`` into uncoupled 1x1 and undamped 2x2 modal blocks, if it is one.

    Returns
    -------
    list of tuple or None
        ``("scalar", i, a)`` for a state ``i`` with ``x_i' = a x_i``;
        ``("mode", p, v, w)`` for a pair with ``x_p' = x_v``, ``x_v' = -w^2 x_p``
        (oscillator for ``w > 0``, double integrator for ``w = 0``), in any order of the
        state; None when ``A`` has any other structure.
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    rows = [set(np.flatnonzero(A[i]).tolist()) for i in range(n)]
    cols = [set(np.flatnonzero(A[:, i]).tolist()) for i in range(n)]

    def is_pair(p: int, v: int) -> bool:
        return (p != v and rows[p] == {v} and A[p, v] == 1.0 and rows[v] <= {p}
                and (not rows[v] or A[v, p] < 0) and cols[p] <= {v} and cols[v] == {p})

    used = np.zeros(n, dtype=bool)
    blocks: list[tuple] = []
    for i in range(n):
        if used[i]:
            continue
        if rows[i] <= {i} and cols[i] <= {i}:
            blocks.append(("scalar", i, float(A[i, i])))
            used[i] = True
            continue
        pair = None
        if len(rows[i]) == 1 and is_pair(i, next(iter(rows[i]))):
            pair = (i, next(iter(rows[i])))
        elif len(cols[i]) == 1 and is_pair(next(iter(cols[i])), i):
            pair = (next(iter(cols[i])), i)
        if pair is None or used[pair[0]] or used[pair[1]]:
            return None
        p, v = pair
        blocks.append(("mode", p, v, float(np.sqrt(-A[v, p])) if rows[v] else 0.0))
        used[p] = used[v] = True
    return blocks


# --------------------------------------------------------------------------- arcs
def check_arcs(problem: FuelProblem, arcs) -> list[np.ndarray]:
    """Validate per-input arcs and return them as arrays of shape (J_i, 3).

    Parameters
    ----------
    problem : FuelProblem
    arcs : sequence of length m
        For input ``i``, a sequence of ``(start, end, level)``: level ``u_i`` on
        ``[start, end)``; gaps and times after the last arc mean ``u_i = 0``.

    Returns
    -------
    list of ndarray
    """
    if len(arcs) != problem.m:
        raise InputError("arcs", f"one sequence of (start, end, level) per input "
                         f"({problem.m})", f"{len(arcs)} sequences")
    out = []
    for i, seq in enumerate(arcs):
        a = np.asarray(seq, dtype=float).reshape(-1, 3) if len(seq) else np.zeros((0, 3))
        if not np.all(np.isfinite(a)) or np.any(a[:, 1] < a[:, 0]) or \
                np.any(a[1:, 0] < a[:-1, 1] - 1e-15 * max(1.0, problem.T)) or \
                (a.size and a[0, 0] < 0):
            raise InputError(f"arcs[{i}]", "ordered, non-overlapping finite (start, end, "
                             "level) with 0 <= start <= end", seq)
        out.append(a)
    return out


def arcs_fuel(problem: FuelProblem, arcs) -> float:
    """``sum_i w_i int |u_i| dt`` of per-input arcs (see :func:`check_arcs`)."""
    arcs = check_arcs(problem, arcs)
    return float(sum(problem.weights[i] * np.sum(np.abs(a[:, 2]) * (a[:, 1] - a[:, 0]))
                     for i, a in enumerate(arcs)))


def arcs_terminal_state(problem: FuelProblem, arcs, T: float | None = None) -> np.ndarray:
    """State at ``T`` under per-input arcs, by exact zero-order-hold propagation.

    All inputs' arc boundaries are merged into one grid; on each piece every input is
    constant and the state is propagated with :func:`~imsc_opt.transcribe.discretize.zoh`
    (matrix exponential of the augmented matrix: exact to rounding, no integrator).

    Parameters
    ----------
    problem : FuelProblem
    arcs : sequence of length m
        See :func:`check_arcs`.
    T : float, optional
        Final time (default ``problem.T``).

    Returns
    -------
    ndarray, shape (n,)
    """
    arcs = check_arcs(problem, arcs)
    T = problem.T if T is None else float(T)
    pts = [0.0, T]
    for a in arcs:
        pts.extend(a[:, 0].tolist())
        pts.extend(a[:, 1].tolist())
    grid = np.unique(np.clip(np.asarray(pts), 0.0, T))
    steps = np.diff(grid)
    keep = steps > 0
    lo, steps = grid[:-1][keep], steps[keep]
    if steps.size == 0:
        return problem.x0.copy()
    mid = lo + 0.5 * steps
    U = np.zeros((steps.size, problem.m))
    for i, a in enumerate(arcs):
        for s, e, lv in a:
            U[(mid >= s) & (mid < e), i] = lv
    Ad, Bd = zoh(problem.A, problem.B, steps)
    x = problem.x0.copy()
    for k in range(steps.size):
        x = Ad[k] @ x + Bd[k] @ U[k]
    return x
