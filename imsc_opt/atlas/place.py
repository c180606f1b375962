"""The best actuator placement (Ch. VII asks where to put the actuators; ``imsc-opt place``).

For a lattice case, every regular set of ``c`` force actuators
(:func:`imsc_opt.atlas.plan.regular_force_sets`) is a candidate; the objective of a set is

``imsc``
    the fuel of the closed-form IMSC design arriving by the case's horizon (audited; a
    set whose IMSC minimum time exceeds the horizon has no plan and is not a candidate);
``global``
    the certified global minimum fuel of the coupled problem at the case's horizon (the
    value ranked is the certified upper bound; the lower bound is kept, so a tie within
    the certificates is reported as one);
``tmin``
    the certified global minimum time (:func:`imsc_opt.anatomy.min_time.global_minimum_time`): a
    feasible horizon ``T_up`` (a corrected control at rest) and a proven-infeasible
    ``T_lo`` (a Farkas vector).

With several disturbances the objective of a set is their worst case (``worst``) or
their mean (``mean``).  The search is exhaustive whenever the number of sets times
disturbances is at most :data:`EXHAUSTIVE_LIMIT`: every set is evaluated, on dask (one
task per set and disturbance).  ``tmin`` is evaluated in two passes, both proven: a
screening pass on a coarse LP grid bounds every set's minimum time from both sides, and
only the sets whose proven lower bound is below the best proven upper bound (the others
cannot be optimal) are evaluated again on the fine grid.  Beyond the limit the search is
a local search (:func:`_local_search`): from the best-conditioned sets, swap one actuator
for another node while the objective improves; it is compared with the exhaustive optimum
on Ch. VI by ``tests/test_atlas.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError

#: objectives of :func:`best_placement`
OBJECTIVES = ("imsc", "global", "tmin")
#: aggregates over several disturbances
AGGREGATES = ("worst", "mean")
#: at most this many (set, disturbance) evaluations for an exhaustive search
EXHAUSTIVE_LIMIT = 60_000
#: LP steps of the ``tmin`` screening and final passes
TMIN_STEPS = (200, 1000)


def placement_point(params: dict) -> dict:
    """One set's objective for one disturbance (the sweep task ``placement``)."""
    from imsc_opt.atlas.point import _imsc, _setup, imsc_minimum_time
    from imsc_opt.gap import certified_optimum, global_problem

    setup = _setup(params)
    M = np.full(setup.c, float(params["bound"]))
    T = float(params["horizon"])
    obj = params["objective"]
    if obj == "imsc":
        t = imsc_minimum_time(setup, M)
        if T < t * (1 - 1e-12):
            return {"value": None, "lower": None,
                    "note": f"no IMSC plan by T = {T:.6g} s (minimum time {t:.6g} s)"}
        J = float(_imsc(setup, M, T).fuel)
        return {"value": J, "lower": J, "note": ""}
    if obj == "global":
        g = certified_optimum(global_problem(setup, M, T), method="auto")
        return {"value": g.fuel, "lower": g.lower, "note": g.method}
    if obj == "tmin":
        from imsc_opt.anatomy.min_time import global_minimum_time

        up, _, lo, _ = global_minimum_time(global_problem(setup, M, T),
                                           steps=int(params["steps"]))
        return {"value": up, "lower": lo, "note": "" if lo is not None else
                "no Farkas certificate of a shorter horizon"}
    raise InputError("objective", f"one of {', '.join(OBJECTIVES)}", obj)


@dataclass(frozen=True)
class PlacementResult:
    """The best placement of a case.

    Attributes
    ----------
    case, objective, aggregate : str
    actuators : str
        The best set.
    value, lower : float
        Its objective (the ranked value) and the proven lower bound of it.
    report_actuators : str
        The case's own placement (the report's on Ch. VI).
    report_value : float or None
        Its objective (None when it has none, e.g. no IMSC plan).
    saving : float or None
        ``1 - value / report_value``.
    ranking : tuple of (str, float, float)
        The ten best sets ``(actuators, value, lower)``.
    n_sets, n_candidates, n_evaluations : int
        Regular sets, sets with an objective value, evaluations run.
    method : str
        ``"exhaustive"`` or ``"local search"``.
    proven_optimal : bool
        Exhaustive, and no other set's lower bound is below the best value (for
        ``global`` and ``tmin``, whose values are intervals).
    disturbances : tuple of (int, int)
    seconds : float
    """

    case: str
    objective: str
    aggregate: str
    actuators: str
    value: float
    lower: float
    report_actuators: str
    report_value: float | None
    saving: float | None
    ranking: tuple
    n_sets: int
    n_candidates: int
    n_evaluations: int
    method: str
    proven_optimal: bool
    disturbances: tuple
    seconds: float

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return asdict(self)


def _aggregate(vals, how):
    if any(v is None for v in vals):
        return None
    return max(vals) if how == "worst" else float(np.mean(vals))


def _evaluate(sets, base, objective, disturbances, steps, client, progress):
    """``{set: (value, lower)}`` over every disturbance, on dask."""
    from imsc_opt.sweep import SweepSpec, run_sweep

    pts = [{**base, "actuators": a, "impulse_node": n, "impulse_dof": d,
            "objective": objective, "steps": steps}
           for a in sets for (n, d) in disturbances]
    res = run_sweep(SweepSpec("placement", points=pts), scheduler=client, progress=progress)
    by: dict = {}
    failed = []
    for r in res.rows:
        if r["status"] != "ok":
            failed.append(f"{r['actuators']} (impulse {r['impulse_node']}/"
                          f"{r['impulse_dof']}): {r['error']}")
            by.setdefault(r["actuators"], []).append((None, None))
        else:
            by.setdefault(r["actuators"], []).append((r["value"], r["lower"]))
    return by, failed


def best_placement(case: str = "ch6", objective: str = "imsc", disturbances=None,
                   aggregate: str = "worst", scheduler=None, n_workers: int = 2,
                   progress=None, search: str = "auto") -> PlacementResult:
    """The placement minimising ``objective`` (module docstring).

    Parameters
    ----------
    case : str
        A lattice case (packaged name or case file).
    objective : {"imsc", "global", "tmin"}
    disturbances : sequence of (node, dof), optional
        Impulses (default: the case's).
    aggregate : {"worst", "mean"}
    scheduler, n_workers
        As :func:`imsc_opt.sweep.run_sweep`.
    progress : callable, optional
        ``progress(done, total, failed, row)`` per evaluation.
    search : {"auto", "exhaustive", "local"}
        ``auto``: exhaustive up to :data:`EXHAUSTIVE_LIMIT` evaluations.

    Raises
    ------
    InputError
        Unknown objective, aggregate or search, a non-lattice case, a bad disturbance.
    SolverError
        When an evaluation of the best set failed (its value could not be certified).
    """
    import time

    from imsc_opt.atlas.plan import _base, regular_force_sets
    from imsc_opt.atlas.point import case_horizon
    from imsc_opt.errors import SolverError
    from imsc_opt.sweep.engine import _client

    t0 = time.perf_counter()
    if objective not in OBJECTIVES:
        raise InputError("objective", f"one of {', '.join(OBJECTIVES)}", objective)
    if aggregate not in AGGREGATES:
        raise InputError("aggregate", f"one of {', '.join(AGGREGATES)}", aggregate)
    if search not in ("auto", "exhaustive", "local"):
        raise InputError("search", "auto, exhaustive or local", search)
    base = _base(case)
    dist = tuple((int(n), int(d)) for n, d in (disturbances or
                                               [(base["impulse_node"], base["impulse_dof"])]))
    from imsc_opt.cases import load_case

    k = load_case(case)
    for n, d in dist:
        if d not in (1, 2, 3):
            raise InputError("disturbance", "a DOF type 1, 2 or 3", f"{n}/{d}")
    T = case_horizon(k)
    report = base["actuators"]
    params = {k2: v for k2, v in base.items() if k2 not in ("actuators", "impulse_node",
                                                            "impulse_dof")}
    params["horizon"] = T
    sets = regular_force_sets(case, base["controlled"])
    exhaustive = search == "exhaustive" or (search == "auto" and
                                           len(sets) * len(dist) <= EXHAUSTIVE_LIMIT)
    steps = TMIN_STEPS[1]
    n_eval = 0
    with _client(scheduler, n_workers, 5.0) as client:
        if exhaustive:
            if objective == "tmin":
                coarse, _ = _evaluate(sets, params, objective, dist, TMIN_STEPS[0], client,
                                      progress)
                n_eval += len(sets) * len(dist)
                agg = {a: (_aggregate([v for v, _ in vs], aggregate),
                           _aggregate([lo for _, lo in vs], aggregate))
                       for a, vs in coarse.items()}
                best_up = min(v for v, _ in agg.values() if v is not None)
                keep = [a for a, (v, lo) in agg.items() if v is not None
                        and (lo is None or lo <= best_up)]
                if report not in keep:
                    keep.append(report)
                table, failed = _evaluate(keep, params, objective, dist, steps, client,
                                          progress)
                n_eval += len(keep) * len(dist)
            else:
                table, failed = _evaluate(sets, params, objective, dist, steps, client,
                                          progress)
                n_eval += len(sets) * len(dist)
        else:
            table, failed, n_eval = _local_search(sets, params, objective, dist, aggregate,
                                                  steps, client, progress, report)
    agg = {a: (_aggregate([v for v, _ in vs], aggregate),
               _aggregate([lo for _, lo in vs], aggregate)) for a, vs in table.items()}
    cand = sorted(((v, a, lo) for a, (v, lo) in agg.items() if v is not None),
                  key=lambda x: (x[0], x[1]))
    if not cand:
        raise SolverError(f"no set has a {objective} value ({len(failed)} evaluations "
                          f"failed{': ' + failed[0] if failed else ''})")
    v, a, lo = cand[0]
    rv = agg.get(report, (None, None))[0]
    # optimal beyond doubt: every set evaluated, none failed, and (for the interval
    # objectives) no other set's proven lower bound below the best value
    proven = exhaustive and not failed
    if objective != "imsc":
        proven = proven and lo is not None and all(
            x[2] is not None and x[2] >= v * (1 - 1e-12) for x in cand[1:])
    return PlacementResult(
        case=case, objective=objective, aggregate=aggregate, actuators=a, value=float(v),
        lower=float(lo if lo is not None else math.nan), report_actuators=report,
        report_value=rv, saving=None if rv is None else float(1 - v / rv),
        ranking=tuple((x[1], float(x[0]), None if x[2] is None else float(x[2]))
                      for x in cand[:10]),
        n_sets=len(sets), n_candidates=len(cand), n_evaluations=n_eval,
        method="exhaustive" if exhaustive else "local search", proven_optimal=bool(proven),
        disturbances=dist, seconds=time.perf_counter() - t0)


def _local_search(sets, params, objective, dist, aggregate, steps, client, progress,
                  report, starts: int = 4, rounds: int = 20):
    """Swap search: from the ``starts`` best-conditioned sets (and the report's), replace
    one actuator by another node while the objective improves; every neighbour of the
    current set is evaluated at once (one dask task each)."""
    from imsc_opt.actuators import parse_actuators
    from imsc_opt.atlas.point import _setup, kappa1

    regular = {frozenset(parse_actuators(s)): s for s in sets}
    one = {**params, "impulse_node": dist[0][0], "impulse_dof": dist[0][1]}
    kap = sorted(sets, key=lambda s: (kappa1(_setup({**one, "actuators": s}).C), s))
    seeds = list(dict.fromkeys([report, *kap[:starts]]))
    table: dict = {}
    failed: list = []
    n_eval = 0

    def value(s):
        vs = table.get(s)
        return None if vs is None else _aggregate([v for v, _ in vs], aggregate)

    def run(batch):
        nonlocal n_eval
        batch = [s for s in dict.fromkeys(batch) if s not in table]
        if batch:
            t, f = _evaluate(batch, params, objective, dist, steps, client, progress)
            table.update(t)
            failed.extend(f)
            n_eval += len(batch) * len(dist)

    run(seeds)
    for s in seeds:
        cur = s
        for _ in range(rounds):
            nbrs = [regular[n] for n in _neighbours(cur, regular) if n in regular]
            run(nbrs)
            best = min((n for n in [cur, *nbrs] if value(n) is not None),
                       key=lambda n: (value(n), n), default=cur)
            if best == cur:
                break
            cur = best
    return table, failed, n_eval


def _neighbours(actuators: str, regular: dict):
    """Sets (as frozensets of triples) differing from ``actuators`` in one actuator moved
    to another candidate position of the same DOF type (those of the regular sets)."""
    from imsc_opt.actuators import parse_actuators

    acts = parse_actuators(actuators)
    spots = sorted({t for key in regular for t in key})
    for n in range(len(acts)):
        for t in spots:
            if t in acts or t[2] != acts[n][2]:
                continue
            yield frozenset([*acts[:n], t, *acts[n + 1:]])


def _register() -> None:
    from imsc_opt.atlas.point import design_params
    from imsc_opt.sweep import Param, Task, register_task

    register_task(Task(
        "placement", placement_point,
        (*design_params(),
         Param("horizon", "float", 5.0, help="common final time (s)"),
         Param("objective", "str", "imsc", help="imsc, global or tmin"),
         Param("steps", "int", 1000, help="LP steps (tmin)")),
        (("value", "float"), ("lower", "float"), ("note", "str")),
        "one actuator set's placement objective: IMSC fuel, global fuel or minimum time"))


_register()
