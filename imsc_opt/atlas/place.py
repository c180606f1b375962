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
    the certified global minimum time of the coupled problem (5.1-5.4)
    (:func:`imsc_opt.anatomy.min_time.global_minimum_time`): a feasible horizon ``T_up``
    (a corrected control at rest) and a proven-infeasible ``T_lo`` (a Farkas vector).

With several disturbances the objective of a set is their worst case (``worst``) or
their mean (``mean``).  The search is exhaustive whenever the number of sets times
disturbances is at most :data:`EXHAUSTIVE_LIMIT`: every set is evaluated, on dask (one
task per set and disturbance), except that ``tmin`` prunes with proofs (below).  Beyond
the limit the search is a local search (:func:`_local_search`): from the
best-conditioned sets, swap one actuator for another node while the objective improves;
it is compared with the exhaustive optimum on Ch. VI by ``tests/test_atlas.py``.

The exhaustive ``tmin`` search (:func:`_tmin_search`) is a branch and bound with one
level:

1. **Incumbent.**  The case's set and the :data:`TMIN_SEEDS` sets of least
   ``kappa1(C)`` (4.9) are evaluated fully (``global_minimum_time`` on
   :data:`TMIN_STEPS` steps); the incumbent ``T*`` is the least proven-feasible ``T_up``.
2. **Pruning.**  Every other set gets one scaled feasibility LP of the coupled problem
   (5.1-5.4) at horizon ``T*`` on :data:`~imsc_opt.anatomy.min_time.FARKAS_STEPS` steps
   and the rigorous ``phi_0`` of its multiplier
   (:func:`~imsc_opt.anatomy.min_time.infeasibility_proof`,
   :func:`~imsc_opt.anatomy.min_time.farkas_certificate`).  ``phi_0 > 0`` proves ``T*``
   infeasible: the set's minimum time exceeds ``T*``, so it cannot beat the incumbent
   (its proof, the horizon and the lower bound of ``phi_0``, is kept).  With several
   disturbances one proven disturbance prunes for ``worst``, all of them for ``mean``.
   A pruning task that raises (solver status, exception) prunes nothing.
3. **Full evaluations.**  The unpruned sets are evaluated fully, most promising first
   (least ``s*`` at ``T*``: the LP's scale is the cheap proxy of the minimum time), in
   batches of :data:`TMIN_BATCH` doubling while the incumbent does not improve.  When one
   improves it, the sets left are pruned again at the new, smaller ``T*``.  Pruning is
   monotone: a set proven infeasible at an older ``T*_old`` has ``T_min > T*_old >=
   T*_new`` and stays excluded.
4. **Proven optimal** when every set is fully evaluated or pruned by a proof, no full
   evaluation failed, and the winner's ``T_up`` is at most every other evaluated set's
   proven ``T_lo`` (a tie within the certificates is reported as not proven unique, as
   for ``global``); :attr:`PlacementResult.not_proven` says why otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from os import PathLike

import numpy as np

from imsc_opt.cases import Case
from imsc_opt.errors import InputError
from imsc_opt.results import Result

#: objectives of :func:`best_placement`
OBJECTIVES = ("imsc", "global", "tmin")
#: aggregates over several disturbances
AGGREGATES = ("worst", "mean")
#: at most this many (set, disturbance) evaluations for an exhaustive search
EXHAUSTIVE_LIMIT = 60_000
#: LP steps of a full ``tmin`` evaluation (the upper bound's fine grid)
TMIN_STEPS = 1000
#: ``tmin``: sets fully evaluated for the first incumbent, besides the case's own (the
#: best by ``kappa1``)
TMIN_SEEDS = 3
#: ``tmin``: first batch of unpruned sets fully evaluated before the incumbent is
#: rechecked (doubled after each batch that does not improve it)
TMIN_BATCH = 8


def placement_point(params: dict) -> dict:
    """One set's objective for one disturbance (the sweep task ``placement``)."""
    from imsc_opt.atlas.point import _imsc, _setup, imsc_minimum_time
    from imsc_opt.optimum import certified_optimum, global_problem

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

        at = float(params.get("prune_at") or 0.0)
        if at > 0:      # the pruning pass: is horizon `at` proven infeasible?
            sc, fk = _pruning_proof(global_problem(setup, M, T), at)
            return {"value": None, "lower": fk.T if fk.proven else None,
                    "note": "" if fk.proven else
                    f"not proven infeasible at {at:.9g} s (s* = {sc:.9g})",
                    "scale": sc, "phi0_lower": fk.phi0_lower, "pruned": fk.proven}
        up, _, lo, _ = global_minimum_time(global_problem(setup, M, T),
                                           steps=int(params["steps"]))
        return {"value": up, "lower": lo, "note": "" if lo is not None else
                "no Farkas certificate of a shorter horizon"}
    raise InputError("objective", f"one of {', '.join(OBJECTIVES)}", obj)


def _pruning_proof(problem, at: float):
    """``(s*, Farkas)`` of one set at the pruning horizon ``at``
    (:func:`imsc_opt.anatomy.min_time.infeasibility_proof`; a function of its own so a
    test can make the pruning pass fail)."""
    from imsc_opt.anatomy.min_time import infeasibility_proof

    return infeasibility_proof(problem, at)


@dataclass(frozen=True, repr=False)
class PlacementResult(Result):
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
        The ten best evaluated sets ``(actuators, value, lower)``.
    n_sets, n_candidates, n_evaluations : int
        Regular sets, sets with an objective value, tasks run (set and disturbance; for
        ``tmin`` the pruning tasks included).
    method : str
        ``"exhaustive"`` or ``"local search"``.
    proven_optimal : bool
        Exhaustive, and no other set's lower bound is below the best value (for
        ``global`` and ``tmin``, whose values are intervals; a ``tmin`` set pruned by a
        Farkas vector is proven worse).
    not_proven : str
        Why ``proven_optimal`` is false ("" when it is true).
    disturbances : tuple of (int, int)
    seconds : float
        Wall time.
    task_seconds : float
        Sum of the tasks' own times (core-seconds on the workers).
    n_fully_evaluated : int
        Sets evaluated fully (every set but the pruned ones; ``tmin``: the certified
        minimum time on :data:`TMIN_STEPS` steps).
    n_pruned : int
        ``tmin``: sets proven worse than an incumbent by a Farkas vector (0 otherwise).
    n_prune_failed : int
        ``tmin``: sets whose pruning LP or certificate raised (they were evaluated fully).
    rounds : tuple of (float, int, int)
        ``tmin``: each pruning pass ``(T*, sets tried, sets pruned)``.
    proofs : tuple of (str, str, float, float)
        ``tmin``: each pruned set's proof ``(actuators, impulse "node/dof", T, phi0_lower)``:
        ``phi_0 >= phi0_lower > 0`` at horizon ``T`` (its minimum time exceeds ``T``).
    """

    _summary = (("case", "case", ""), ("objective", "objective", ""),
                ("actuators", "actuators", ""), ("value", "value", ""),
                ("saving", "saving", ""), ("proven_optimal", "proven_optimal", ""),
                ("n_sets", "n_sets", ""), ("seconds", "seconds", "s"))
    _table = "ranking_rows"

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
    not_proven: str
    disturbances: tuple
    seconds: float
    task_seconds: float = 0.0
    n_fully_evaluated: int = 0
    n_pruned: int = 0
    n_prune_failed: int = 0
    rounds: tuple = ()
    proofs: tuple = ()

    @property
    def ranking_rows(self) -> list[dict]:
        """:attr:`ranking` as rows ``{"actuators", "value", "lower"}`` (``to_frame()``)."""
        return [{"actuators": a, "value": v, "lower": lo} for a, v, lo in self.ranking]


def _aggregate(vals, how):
    if any(v is None for v in vals):
        return None
    return max(vals) if how == "worst" else float(np.mean(vals))


class _Runner:
    """Runs placement tasks on ``client`` (one dask task per set and disturbance) and
    counts them and their seconds."""

    def __init__(self, base, disturbances, client, progress, stage):
        self.base, self.dist, self.client = base, disturbances, client
        self.progress, self.stage = progress, stage or (lambda text: None)
        self.n_tasks, self.seconds = 0, 0.0

    def rows(self, sets, **extra) -> dict:
        """``{set: [row per disturbance]}`` of the sweep rows."""
        from imsc_opt.sweep import SweepSpec, run_sweep

        pts = [{**self.base, "actuators": a, "impulse_node": n, "impulse_dof": d, **extra}
               for a in sets for (n, d) in self.dist]
        if not pts:
            return {}
        res = run_sweep(SweepSpec("placement", points=pts), scheduler=self.client,
                        progress=self.progress)
        self.n_tasks += len(pts)
        by: dict = {}
        for r in res.rows:
            if r["seconds"] == r["seconds"]:        # not NaN (a task that never ran)
                self.seconds += r["seconds"]
            by.setdefault(r["actuators"], []).append(r)
        return by

    def evaluate(self, sets, objective, steps):
        """``({set: [(value, lower) per disturbance]}, failures)``."""
        by, failed = {}, []
        for a, rows in self.rows(sets, objective=objective, steps=steps).items():
            for r in rows:
                if r["status"] != "ok":
                    failed.append(f"{a} (impulse {r['impulse_node']}/{r['impulse_dof']}): "
                                  f"{r['error']}")
                    by.setdefault(a, []).append((None, None))
                else:
                    by.setdefault(a, []).append((r["value"], r["lower"]))
        return by, failed


def _case_spec(case) -> str:
    """The name or path the placement's tasks load the case from (``best_placement``'s
    ``case`` parameter)."""
    from os import fspath

    from imsc_opt.cases import PACKAGED_NAMES, load_case

    if isinstance(case, Case):
        if case.name in PACKAGED_NAMES and load_case(case.name) == case:
            return case.name      # a packaged case as packaged: its name
        raise InputError("case", "a packaged case name or the path of a case file (the "
                         "placement's tasks load the case by name on the workers; a Case "
                         "object cannot be sent to them)", f"Case {case.name!r}")
    return fspath(case) if isinstance(case, PathLike) else case


def best_placement(case: str | PathLike | Case = "ch6", objective: str = "imsc", disturbances=None,
                   aggregate: str = "worst", scheduler=None, n_workers: int = 2,
                   progress=None, search: str = "auto", stage=None) -> PlacementResult:
    """The placement minimising ``objective`` (module docstring).

    Parameters
    ----------
    case : str, path-like or Case
        A lattice case: a packaged name, the path of a case file, or a packaged
        :class:`~imsc_opt.cases.Case` as :func:`~imsc_opt.cases.load_case` returns it.
        The placement's tasks, on Dask workers, load the case from its name or path and
        every point records it, so any other ``Case`` object (built or modified in
        Python) is refused with a one-line :class:`~imsc_opt.errors.InputError`: write it
        to a case file (:mod:`imsc_opt.case_file`) and pass the path.
    objective : {"imsc", "global", "tmin"}
    disturbances : sequence of (node, dof), optional
        Impulses (default: the case's).
    aggregate : {"worst", "mean"}
    scheduler, n_workers
        As :func:`imsc_opt.sweep.run_sweep`.
    progress : callable, optional
        ``progress(done, total, failed, row)`` per task of each pass.
    search : {"auto", "exhaustive", "local"}
        ``auto``: exhaustive up to :data:`EXHAUSTIVE_LIMIT` evaluations.
    stage : callable, optional
        ``stage(text)`` at the start of each pass (``tmin``: seeds, pruning, full
        evaluations).

    Raises
    ------
    InputError
        Unknown objective, aggregate or search, a non-lattice case, a bad disturbance.
    SolverError
        When no set has a value (every evaluation failed).
    """
    import time

    from imsc_opt.atlas.plan import _base, regular_force_sets
    from imsc_opt.atlas.point import case_horizon
    from imsc_opt.errors import SolverError
    from imsc_opt.sweep.engine import _client

    t0 = time.perf_counter()
    case = _case_spec(case)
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
    steps = TMIN_STEPS
    tm = None
    with _client(scheduler, n_workers, 5.0) as client:
        run = _Runner(params, dist, client, progress, stage)
        if exhaustive and objective == "tmin":
            tm = _tmin_search(sets, run, aggregate, report)
            table, failed = tm.table, tm.failed
        elif exhaustive:
            run.stage(f"{objective}: every one of {len(sets)} sets")
            table, failed = run.evaluate(sets, objective, steps)
        else:
            table, failed = _local_search(sets, run, objective, aggregate, steps, report)
    agg = {a: (_aggregate([v for v, _ in vs], aggregate),
               _aggregate([lo for _, lo in vs], aggregate)) for a, vs in table.items()}
    cand = sorted(((v, a, lo) for a, (v, lo) in agg.items() if v is not None),
                  key=lambda x: (x[0], x[1]))
    if not cand:
        raise SolverError(f"no set has a {objective} value ({len(failed)} evaluations "
                          f"failed{': ' + failed[0] if failed else ''})")
    v, a, lo = cand[0]
    rv = agg.get(report, (None, None))[0]
    why = _not_proven(exhaustive, objective, failed, cand, sets, table, tm)
    return PlacementResult(
        case=case, objective=objective, aggregate=aggregate, actuators=a, value=float(v),
        lower=float(lo if lo is not None else math.nan), report_actuators=report,
        report_value=rv, saving=None if rv is None else float(1 - v / rv),
        ranking=tuple((x[1], float(x[0]), None if x[2] is None else float(x[2]))
                      for x in cand[:10]),
        n_sets=len(sets), n_candidates=len(cand), n_evaluations=run.n_tasks,
        method="exhaustive" if exhaustive else "local search", proven_optimal=not why,
        not_proven=why, disturbances=dist, seconds=time.perf_counter() - t0,
        task_seconds=run.seconds, n_fully_evaluated=len(table),
        n_pruned=len(tm.proofs) if tm else 0, n_prune_failed=len(tm.prune_failed) if tm
        else 0, rounds=tuple(tm.rounds) if tm else (),
        proofs=tuple((s, *p) for s, p in sorted(tm.proofs.items())) if tm else ())


def _not_proven(exhaustive, objective, failed, cand, sets, table, tm) -> str:
    """Why the best set is not proven optimal ("" when it is): every set evaluated or
    (``tmin``) pruned by a proof at a horizon at least the best value, none failed, and
    for the interval objectives no other set's proven lower bound below the best value
    (within 1e-12 relative: a tie within the certificates is not a unique optimum)."""
    if not exhaustive:
        return "local search (not every set evaluated)"
    if failed:
        return f"{len(failed)} evaluation(s) failed, e.g. {failed[0]}"
    v, a, lo = cand[0]
    proofs = tm.proofs if tm else {}
    missing = [s for s in sets if s not in table and s not in proofs]
    if missing:
        return f"{len(missing)} set(s) neither evaluated nor pruned, e.g. {missing[0]}"
    weak = [s for s, (_, Tp, _) in proofs.items() if not Tp >= v]
    if weak:    # cannot happen (pruning horizons are incumbents' values, all >= v)
        return f"set {weak[0]} pruned at a horizon below the best value"
    if objective == "imsc":
        return ""
    if lo is None:
        return f"the best set {a} has no proven lower bound"
    for x in cand[1:]:
        if x[2] is None:
            return f"set {x[1]} has no proven lower bound"
        if x[2] < v * (1 - 1e-12):
            return (f"set {x[1]}'s proven lower bound {x[2]:.10g} is below the best value "
                    f"{v:.10g} (not proven unique)")
    return ""


@dataclass
class _TminSearch:
    table: dict = field(default_factory=dict)
    failed: list = field(default_factory=list)
    proofs: dict = field(default_factory=dict)
    prune_failed: set = field(default_factory=set)
    rounds: list = field(default_factory=list)


def _tmin_search(sets, run, aggregate, report) -> _TminSearch:
    """The exhaustive ``tmin`` search with proven pruning (module docstring)."""
    out = _TminSearch()
    n_dist = len(run.dist)

    def evaluate(batch):
        t, f = run.evaluate(batch, "tmin", TMIN_STEPS)
        out.table.update(t)
        out.failed.extend(f)

    def incumbent():
        vals = [_aggregate([v for v, _ in vs], aggregate) for vs in out.table.values()]
        return min((x for x in vals if x is not None), default=None)

    seeds = list(dict.fromkeys([report, *_by_kappa(sets, run)[:TMIN_SEEDS]]))
    run.stage(f"tmin: incumbent from {len(seeds)} seed sets (the case's and the best "
              f"kappa1), full evaluation")
    evaluate(seeds)
    star = incumbent()
    pending = [s for s in sets if s not in out.table]
    while pending:
        if star is None:        # no incumbent to prune against: evaluate everything
            run.stage(f"tmin: no incumbent; full evaluation of {len(pending)} sets")
            evaluate(pending)
            break
        run.stage(f"tmin: pruning {len(pending)} sets at T* = {star:.10g} s (scaled "
                  f"feasibility LP and Farkas vector each)")
        by = run.rows(pending, objective="tmin", steps=TMIN_STEPS, prune_at=star)
        rest, pruned = [], 0
        for s in pending:
            rows = by[s]
            ok = [r for r in rows if r["status"] == "ok"]
            pr = [r for r in ok if r["pruned"]]
            # worst: one disturbance's minimum time above T* suffices; mean: all of them
            if pr and (aggregate == "worst" or len(pr) == n_dist):
                r = max(pr, key=lambda r: r["phi0_lower"])
                out.proofs[s] = (f"{r['impulse_node']}/{r['impulse_dof']}", r["lower"],
                                 r["phi0_lower"])
                pruned += 1
                continue
            if len(ok) < len(rows):
                out.prune_failed.add(s)
            sc = _aggregate([r["scale"] for r in ok], aggregate) if len(ok) == n_dist \
                else None
            rest.append((math.inf if sc is None else sc, s))
        out.rounds.append((float(star), len(pending), pruned))
        queue = [s for _, s in sorted(rest)]     # most promising first (least s*)
        pending, size = [], TMIN_BATCH
        while queue:
            batch, queue = queue[:size], queue[size:]
            run.stage(f"tmin: full evaluation of {len(batch)} unpruned sets "
                      f"({len(queue)} more)")
            evaluate(batch)
            new = incumbent()
            if new is not None and new < star:  # a better incumbent: prune the rest
                star, pending = new, queue
                break
            size *= 2
    return out


def _by_kappa(sets, run):
    """The sets by ``kappa1(C)`` of the first disturbance's setup, best first."""
    from imsc_opt.atlas.point import _setup, kappa1

    one = {**run.base, "impulse_node": run.dist[0][0], "impulse_dof": run.dist[0][1]}
    return sorted(sets, key=lambda s: (kappa1(_setup({**one, "actuators": s}).C), s))


def _local_search(sets, run, objective, aggregate, steps, report, starts: int = 4,
                  rounds: int = 20):
    """Swap search: from the ``starts`` best-conditioned sets (and the report's), replace
    one actuator by another node while the objective improves; every neighbour of the
    current set is evaluated at once (one dask task each)."""
    from imsc_opt.actuators import parse_actuators

    regular = {frozenset(parse_actuators(s)): s for s in sets}
    seeds = list(dict.fromkeys([report, *_by_kappa(sets, run)[:starts]]))
    table: dict = {}
    failed: list = []
    run.stage(f"{objective}: local search from {len(seeds)} sets")

    def value(s):
        vs = table.get(s)
        return None if vs is None else _aggregate([v for v, _ in vs], aggregate)

    def evaluate(batch):
        batch = [s for s in dict.fromkeys(batch) if s not in table]
        if batch:
            t, f = run.evaluate(batch, objective, steps)
            table.update(t)
            failed.extend(f)

    evaluate(seeds)
    for s in seeds:
        cur = s
        for _ in range(rounds):
            nbrs = [regular[n] for n in _neighbours(cur, regular) if n in regular]
            evaluate(nbrs)
            best = min((n for n in [cur, *nbrs] if value(n) is not None),
                       key=lambda n: (value(n), n), default=cur)
            if best == cur:
                break
            cur = best
    return table, failed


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
         Param("steps", "int", 1000, help="LP steps (tmin)"),
         Param("prune_at", "float", 0.0,
               help="tmin: only try to prove this horizon infeasible (s; 0: evaluate)")),
        (("value", "float"), ("lower", "float"), ("note", "str"), ("scale", "float"),
         ("phi0_lower", "float"), ("pruned", "bool")),
        "one actuator set's placement objective: IMSC fuel, global fuel or minimum time"))


_register()
