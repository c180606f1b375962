"""Switch-time sensitivities of a bang-bang plan of an LTI system (the coupled problem).

A plan of ``x' = A x + B u`` is a fixed switch structure: levels ``u_0, ..., u_N`` (one
input vector per arc, e.g. ``+-M`` for a time-optimal bang-bang plan, or ``0`` on a coast
arc of a bang-off-bang one) held on ``[t_j, t_{j+1})`` with ``t_0 = 0`` and
``t_{N+1} = t_f``.  Its unknowns ``tau = (t_1, ..., t_N, t_f)`` (``t_f`` only when the final
time is free) solve the terminal conditions

    F(tau, p) = x(t_f; tau, p) - x_T = 0,

``n`` equations.  Where the plan has a fixed number of switches that do not coalesce and
``dF/dtau`` is regular (the setting of Kim and Maurer's sensitivity result for bang-bang
controls, under their second-order sufficient conditions), the implicit-function theorem
gives the derivatives of the switch times with respect to a parameter ``p`` of the model:

    d tau / d p = -(dF/dtau)^-1 dF/dp.

With ``z = [x; 1]`` and ``Z_j = [[A, B u_j], [0, 0]]`` every arc is the exact map
``z -> expm(Z_j h_j) z`` (zero-order hold; rigid-body modes, singular ``A``, are fine), so

* ``dF/dt_j = Phi(t_f, t_j) B (u_{j-1} - u_j)`` (the jump of the field at the switch,
  carried to ``t_f``), ``dF/dt_f = A x(t_f) + B u_N``;
* ``dF/dp = sum_j Phi(t_f, t_{j+1}) L(Z_j h_j, dZ_j h_j) z(t_j)`` with ``L`` the Frechet
  derivative of the matrix exponential (:func:`scipy.linalg.expm_frechet`) and
  ``dZ_j = [[dA, dB u_j], [0, 0]]``, plus ``Phi(t_f, 0) dx_0`` for a parameter-dependent
  initial state.

The nominal switch times are found by Newton's method on ``F(tau) = 0`` from a starting
structure (:func:`solve_switch_times`); the two-mass benchmark
(:mod:`imsc_opt.sensitivity.coupled_two_mass`) starts it from the toolkit's certified
minimum-time LP solution.  A square ``dF/dtau`` needs ``N + 1 = n`` switches and final time
(free final time) or ``N = n`` (fixed): a time-optimal bang-bang plan of an
``n``-state system with real eigenvalues has at most ``n - 1`` switches; a minimum-fuel
plan with more arcs than that is not determined by its terminal conditions alone (its
costate conditions are needed too) and is refused.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.linalg import expm, expm_frechet

from imsc_opt.errors import InputError, SolverError

__all__ = ["BangBangPlan", "SwitchSensitivity", "COALESCE_RTOL", "terminal_state",
           "terminal_jacobian", "solve_switch_times", "switch_time_sensitivity"]

#: Shortest arc, relative to ``t_f``, below which two switches count as coalescing: the
#: switch structure is about to change and the derivatives do not exist.
COALESCE_RTOL = 1e-6
#: Condition number of ``dF/dtau`` above which it counts as singular.
COND_LIMIT = 1e12
#: Newton's stopping test: ``|F| <= NEWTON_RTOL * |x_0 - x_T|``.
NEWTON_RTOL = 1e-13


@dataclass(frozen=True)
class BangBangPlan:
    """A plan with a fixed switch structure and its terminal error.

    Attributes
    ----------
    switches : tuple of float
        Interior switch times ``t_1 < ... < t_N`` (s).
    t_f : float
        Final time (s).
    levels : tuple of tuple of float
        The input vector on each of the ``N + 1`` arcs.
    terminal_error : float
        ``|x(t_f) - x_T| / |x_0 - x_T|`` by exact propagation (:func:`terminal_state`).
    iterations : int
        Newton iterations that found the switch times (0 when given).
    """

    switches: tuple
    t_f: float
    levels: tuple
    terminal_error: float
    iterations: int = 0

    @property
    def times(self) -> np.ndarray:
        """``[0, t_1, ..., t_N, t_f]``."""
        return np.array([0.0, *self.switches, self.t_f])

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class SwitchSensitivity:
    """Derivatives of a plan's switch times and final time with respect to a parameter.

    Attributes
    ----------
    plan : BangBangPlan
    d_switches : tuple of float
        ``d t_j / d p`` for each interior switch.
    d_t_f : float
        ``d t_f / d p`` (0 for a fixed final time).
    d_terminal : tuple of float
        ``dF/dp``: the first-order change of the terminal state per unit ``p`` with the
        switch times frozen (the plan's terminal offset).
    condition : float
        Condition number of ``dF/dtau``.
    shortest_arc : float
        The shortest arc (s): the distance of the structure from two switches coalescing.
    valid : bool
        The derivatives exist: no arc shorter than ``COALESCE_RTOL * t_f`` and ``dF/dtau``
        regular (``condition <= COND_LIMIT``).  When False the derivatives are NaN and
        ``message`` says why; nothing derived from them may be printed.
    message : str
    """

    plan: BangBangPlan
    d_switches: tuple
    d_t_f: float
    d_terminal: tuple
    condition: float
    shortest_arc: float
    valid: bool
    message: str = ""

    def to_dict(self) -> dict:
        return asdict(self)


def _augmented(A, B, u) -> np.ndarray:
    n = A.shape[0]
    Z = np.zeros((n + 1, n + 1))
    Z[:n, :n] = A
    Z[:n, n] = B @ u
    return Z


def _check(A, B, x0, levels):
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    n = A.shape[0] if A.ndim == 2 else -1
    if A.shape != (n, n) or B.shape[0] != n or not (np.all(np.isfinite(A))
                                                     and np.all(np.isfinite(B))):
        raise InputError("A, B", "a finite square A (n x n) and B (n x m)",
                         (np.shape(A), np.shape(B)))
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise InputError("x0", f"a finite state of {n} values", np.shape(x0))
    U = np.asarray(levels, dtype=float)
    if U.ndim == 1:
        U = U.reshape(-1, 1)
    if U.ndim != 2 or U.shape[1] != B.shape[1] or U.shape[0] < 1 or \
            not np.all(np.isfinite(U)):
        raise InputError("levels", f"one input vector of {B.shape[1]} values per arc",
                         np.shape(levels))
    return A, B, x0, U


def _times(times) -> np.ndarray:
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or t[0] != 0.0 or \
            np.any(np.diff(t) < 0):
        raise InputError("times", "non-decreasing finite [0, t_1, ..., t_f]", times)
    return t


def _sweep(A, B, x0, U, t):
    """Arc exponentials and the augmented states ``z(t_j)``."""
    n = A.shape[0]
    Zs = [_augmented(A, B, u) for u in U]
    Es = [expm(Z * h) for Z, h in zip(Zs, np.diff(t), strict=True)]
    z = [np.append(x0, 1.0)]
    for E in Es:
        z.append(E @ z[-1])
    return Zs, Es, z, n


def terminal_state(A, B, x0, levels, times) -> np.ndarray:
    """``x(t_f)`` of the plan (levels ``levels[j]`` on ``[times[j], times[j+1])``), by one
    augmented matrix exponential per arc (exact zero-order hold)."""
    A, B, x0, U = _check(A, B, x0, levels)
    t = _times(times)
    if t.size != U.shape[0] + 1:
        raise InputError("times", f"{U.shape[0] + 1} times for {U.shape[0]} arcs", t.size)
    return _sweep(A, B, x0, U, t)[2][-1][:-1]


def terminal_jacobian(A, B, x0, levels, times, free_final_time: bool = True):
    """``(x(t_f), dF/dtau)``: the terminal state and its derivatives with respect to the
    interior switch times (and ``t_f`` when ``free_final_time``), module docstring."""
    A, B, x0, U = _check(A, B, x0, levels)
    t = _times(times)
    Zs, Es, z, n = _sweep(A, B, x0, U, t)
    cols = []
    after = np.eye(n + 1)              # Phi(t_f, t_j), built backwards
    back = []
    for E in reversed(Es):
        back.append(after)
        after = after @ E
    back.reverse()                     # back[j] = Phi(t_f, t_{j+1})
    for j in range(1, len(Es)):        # switch t_j between arcs j-1 and j
        jump = (Zs[j - 1] - Zs[j]) @ z[j]
        cols.append((back[j] @ Es[j] @ jump)[:n])
    if free_final_time:
        cols.append((Zs[-1] @ z[-1])[:n])
    J = np.column_stack(cols) if cols else np.zeros((n, 0))
    return z[-1][:n], J


def _as_plan(A, B, x0, target, U, t, iterations=0) -> BangBangPlan:
    scale = max(np.linalg.norm(x0 - target), np.finfo(float).tiny)
    err = np.linalg.norm(terminal_state(A, B, x0, U, t) - target) / scale
    return BangBangPlan(switches=tuple(float(v) for v in t[1:-1]), t_f=float(t[-1]),
                        levels=tuple(tuple(float(v) for v in u) for u in U),
                        terminal_error=float(err), iterations=iterations)


def solve_switch_times(A, B, x0, target, levels, guess, free_final_time: bool = True,
                       max_iter: int = 50) -> BangBangPlan:
    """Switch times of a fixed structure that meet the terminal conditions exactly.

    Newton's method on ``F(tau) = x(t_f; tau) - x_T`` with the exact Jacobian of
    :func:`terminal_jacobian`, damped so that the times stay ordered.

    Parameters
    ----------
    A, B : array_like
        The system (``n x n``, ``n x m``).
    x0, target : array_like, shape (n,)
        Initial and terminal state.
    levels : array_like, shape (N + 1, m)
        The input on each arc.
    guess : array_like
        ``[0, t_1, ..., t_N, t_f]``: the starting times (e.g. a transcription's).
    free_final_time : bool
        ``t_f`` is an unknown (a minimum-time plan) or fixed at ``guess[-1]``.

    Returns
    -------
    BangBangPlan

    Raises
    ------
    InputError
        The structure does not give as many unknowns as terminal conditions.
    SolverError
        Newton did not reach ``|F| <= NEWTON_RTOL |x_0 - x_T|`` (one line with the
        residual), or a step would make two switches coalesce.
    """
    A, B, x0, U = _check(A, B, x0, levels)
    target = np.asarray(target, dtype=float)
    t = _times(guess).copy()
    n = A.shape[0]
    unknowns = (t.size - 2) + (1 if free_final_time else 0)
    if t.size != U.shape[0] + 1 or unknowns != n:
        raise InputError("levels", f"a structure with as many unknown switch times as the "
                         f"{n} terminal conditions (N + 1 = n arcs with a free final time,"
                         f" N + 1 = n + 1 with a fixed one)", f"{U.shape[0]} arcs")
    scale = max(np.linalg.norm(x0 - target), np.finfo(float).tiny)
    for it in range(1, max_iter + 1):
        xf, J = terminal_jacobian(A, B, x0, U, t, free_final_time)
        F = xf - target
        if np.linalg.norm(F) <= NEWTON_RTOL * scale:
            return _as_plan(A, B, x0, target, U, t, it - 1)
        step = np.linalg.solve(J, -F)
        full = np.concatenate([[0.0], step if free_final_time else np.append(step, 0.0)])
        lam = 1.0
        while lam > 1e-8:
            trial = t + lam * full
            if np.all(np.diff(trial) > 0):
                break
            lam *= 0.5
        else:
            raise SolverError("switch times: a Newton step makes two switches coalesce "
                              f"(times {t.tolist()})")
        t = trial
    xf = terminal_state(A, B, x0, U, t)
    raise SolverError("switch times: Newton did not meet the terminal conditions in "
                      f"{max_iter} iterations (relative residual "
                      f"{np.linalg.norm(xf - target) / scale:.3g})")


def switch_time_sensitivity(A, B, x0, target, plan: BangBangPlan, dA, dB=None, dx0=None,
                            dtarget=None, free_final_time: bool = True) -> SwitchSensitivity:
    """Derivatives of the switch times and ``t_f`` of ``plan`` with respect to a parameter
    ``p`` of the model (implicit-function theorem, module docstring).

    Parameters
    ----------
    A, B, x0, target
        The nominal system, initial and terminal state (as :func:`solve_switch_times`).
    plan : BangBangPlan
        The nominal plan (its terminal conditions met, :func:`solve_switch_times`).
    dA : array_like, shape (n, n)
        ``dA/dp``.
    dB : array_like, shape (n, m), optional
        ``dB/dp`` (default 0).
    dx0, dtarget : array_like, shape (n,), optional
        ``dx_0/dp`` and ``dx_T/dp`` (default 0).
    free_final_time : bool
        ``t_f`` is an unknown (as in :func:`solve_switch_times`).

    Returns
    -------
    SwitchSensitivity
        ``valid`` False (NaN derivatives and the reason) where switches coalesce or
        ``dF/dtau`` is singular.
    """
    A, B, x0, U = _check(A, B, x0, plan.levels)
    n, m = B.shape
    dA = np.asarray(dA, dtype=float)
    dB = np.zeros((n, m)) if dB is None else np.asarray(dB, dtype=float).reshape(n, m)
    dx0 = np.zeros(n) if dx0 is None else np.asarray(dx0, dtype=float)
    dxT = np.zeros(n) if dtarget is None else np.asarray(dtarget, dtype=float)
    if dA.shape != (n, n) or dx0.shape != (n,) or dxT.shape != (n,):
        raise InputError("dA, dx0, dtarget", f"shapes ({n}, {n}), ({n},), ({n},)",
                         (dA.shape, dx0.shape, dxT.shape))
    t = plan.times
    Zs, Es, z, _ = _sweep(A, B, x0, U, t)
    dz = np.append(dx0, 0.0)           # d z(t_j) / dp, forward
    for Z, E, h, u, zj in zip(Zs, Es, np.diff(t), U, z[:-1], strict=True):
        dZ = np.zeros_like(Z)
        dZ[:n, :n] = dA
        dZ[:n, n] = dB @ u
        dz = E @ dz + expm_frechet(Z * h, dZ * h, compute_expm=False) @ zj
    dFdp = dz[:n] - dxT
    _, J = terminal_jacobian(A, B, x0, U, t, free_final_time)
    shortest = float(np.min(np.diff(t)))
    cond = float(np.linalg.cond(J))
    nan = float("nan")
    n_sw = len(plan.switches)
    if shortest <= COALESCE_RTOL * plan.t_f:
        return SwitchSensitivity(plan, (nan,) * n_sw, nan, tuple(dFdp.tolist()), cond,
                                 shortest, False, f"two switches coalesce (shortest arc "
                                 f"{shortest:.3g} s): the switch structure changes here")
    if not cond <= COND_LIMIT:
        return SwitchSensitivity(plan, (nan,) * n_sw, nan, tuple(dFdp.tolist()), cond,
                                 shortest, False, f"the terminal conditions' Jacobian is "
                                 f"singular (condition {cond:.3g})")
    d = np.linalg.solve(J, -dFdp)
    d_sw = d[:n_sw] if free_final_time else d
    return SwitchSensitivity(plan, tuple(float(v) for v in d_sw),
                             float(d[-1]) if free_final_time else 0.0,
                             tuple(float(v) for v in dFdp), cond, shortest, True)
