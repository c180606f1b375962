"""Solver comparison on the global minimum-fuel problem of a case (``imsc-opt
compare-solvers``).

Every solver solves the same transcription (exact ZOH, ``K`` steps) of the global problem
(5.1-5.4); its result is compared with the certified continuous optimum
(:func:`imsc_opt.optimum.entry.global_optimum`), so the error column is the sum of the
discretisation error (the LP value is an upper bound, ``O(h^2)`` above the optimum) and the
solver's own error.  LP solvers go through :func:`imsc_opt.optimum.lp.solve_fuel_lp`
(HiGHS directly through highspy, the others through cvxpy), IPOPT through the CasADi
multiple-shooting NLP with split controls.  Every solver sees the problem in the units
the certified optimum is computed in (:func:`imsc_opt.optimum.scaling.
transcription_scaling`: the problem itself for Ch. VI, powers of two in time and state for
the Nastran beam); objectives are mapped back exactly (``J = J' / s``).  ``dual`` is the dual path
(:func:`imsc_opt.optimum.dual.dual_optimum`: an LP of ``K`` steps as warm start,
Newton on the switching structure, certified within 1e-9): its objective is the certified
continuous optimum itself, so its error is that of the two certificates, not a grid error.
"""

from __future__ import annotations

import time

import numpy as np

from imsc_opt.errors import InputError, SolverError

KNOWN_SOLVERS = ("clarabel", "highs", "ecos", "scs", "ipopt", "dual")


def available_solvers() -> list[str]:
    """Names from :data:`KNOWN_SOLVERS` usable here."""
    from imsc_opt.optimum.lp import lp_solvers

    installed = {s.lower() for s in lp_solvers()}
    out = [s for s in KNOWN_SOLVERS if s in installed]
    try:
        import casadi  # noqa: F401

        out.append("ipopt")
    except ImportError:  # pragma: no cover - casadi is a dependency
        pass
    if "highs" in installed:
        out.append("dual")
    return out


class _DualRow:
    """A dual-path result in the shape of a row (``fuel``, ``iterations``)."""

    def __init__(self, d):
        self.fuel = d.upper
        self.iterations = d.iterations


def _solve(problem, K: int, solver: str):
    if solver == "dual":
        from imsc_opt.optimum.dual import dual_optimum

        return _DualRow(dual_optimum(problem, lp_steps=K))   # DualFailure: a SolverError
    if solver == "ipopt":
        from imsc_opt.optimum.nlp import solve_fuel_nlp

        return solve_fuel_nlp(problem, K)
    from imsc_opt.optimum.lp import solve_fuel_lp

    return solve_fuel_lp(problem, K, solver=solver.upper(), minimum_time=False)


def compare_solvers(case=None, steps=(500, 2000, 8000), solvers=KNOWN_SOLVERS,
                    repeats: int = 3, bound=None, horizon="case", progress=None) -> dict:
    """Time, iterations, objective and error of each solver at each size.

    Parameters
    ----------
    case : Case, str or path-like, optional
        Any form :func:`~imsc_opt.cases.load_case` accepts (``"ch6"``, a ``Case``, the
        path of a case file).
    steps : sequence of int
        Transcription sizes ``K``.
    solvers : sequence of str
        From :data:`KNOWN_SOLVERS`; unavailable ones are listed with status
        ``"unavailable"``.
    repeats : int
        Solves per (solver, K); the time is the median.
    bound, horizon
        As in :func:`imsc_opt.gap.optimality_gap`.
    progress : callable, optional
        ``progress(done, total, solver, K)``.

    Returns
    -------
    dict
        ``case``, ``horizon``, ``bounds``, ``reference`` (certified optimum and its
        interval, ``certified``, the upper-bound plan's ``terminal_error``),
        ``rows`` (``solver``, ``steps``, ``status``, ``time`` (median s),
        ``times``, ``iterations``, ``objective``, ``error`` (relative to the certified
        optimum), ``message``), ``unavailable``.
    """
    from imsc_opt.control_setup import control_setup
    from imsc_opt.minfuel.synthesis import design_case
    from imsc_opt.optimum import global_optimum, global_problem

    solvers = [s.lower() for s in solvers]
    unknown = [s for s in solvers if s not in KNOWN_SOLVERS]
    if unknown:
        raise InputError("--solvers", f"names from {', '.join(KNOWN_SOLVERS)}", unknown[0])
    steps = [int(k) for k in steps]
    if not steps or min(steps) < 10:
        raise InputError("--steps", "sizes K >= 10", steps)
    if repeats < 1:
        raise InputError("--repeats", "a whole number >= 1", repeats)
    setup = control_setup(case)
    M = np.broadcast_to(np.asarray(setup.case.bounds(setup.c) if bound is None else bound,
                                   float), (setup.c,))
    T = float(design_case(setup=setup, bound=M, horizon=horizon).horizon)
    from imsc_opt.optimum.scaling import transcription_scaling

    ref = global_optimum(setup, M, T)
    # every solver sees the problem in the units the certified optimum is computed in
    # (transcription_scaling: the problem itself for Ch. VI); fuels are mapped back
    sc = transcription_scaling(global_problem(setup, M, T))
    avail = set(available_solvers())
    rows, unavailable = [], [s for s in solvers if s not in avail]
    todo = [(s, k) for s in solvers if s in avail for k in steps]
    for n, (s, k) in enumerate(todo):
        if progress is not None:
            progress(n, len(todo), s, k)
        times, res, msg, status = [], None, "", "optimal"
        for _ in range(repeats):
            t0 = time.perf_counter()
            try:
                res = _solve(sc.problem, k, s)
            except (SolverError, InputError) as exc:
                status, msg = "failed", str(exc)
                break
            times.append(time.perf_counter() - t0)
        row = {"solver": s, "steps": k, "status": status, "message": msg,
               "time": float(np.median(times)) if times and status == "optimal" else None,
               "times": times, "iterations": getattr(res, "iterations", None)
               if status == "optimal" else None,
               "objective": sc.fuel(res.fuel) if status == "optimal" else None,
               "error": float((sc.fuel(res.fuel) - ref.fuel) / ref.fuel)
               if status == "optimal" else None}
        rows.append(row)
    for s in unavailable:
        rows.append({"solver": s, "steps": None, "status": "unavailable", "message":
                     "not installed", "time": None, "times": [], "iterations": None,
                     "objective": None, "error": None})
    return {"case": setup.case.name, "horizon": T, "bounds": [float(m) for m in M],
            "reference": {"fuel": ref.fuel, "lower": ref.lower, "gap": ref.gap,
                          "certified": ref.certified, "terminal_error": ref.terminal_error},
            "rows": rows, "unavailable": unavailable}
