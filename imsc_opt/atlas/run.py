"""Run the gap atlas on dask, resumably (``imsc-opt atlas``).

The points (:mod:`imsc_opt.atlas.plan`) run as the sweep task ``gap_point``
(:func:`imsc_opt.atlas.point.gap_point`) through the sweep engine
(:func:`imsc_opt.sweep.run_sweep`): a local cluster by default, a running scheduler when
given.  The global minimum time of each ``grid`` design (10-60 s on the free lattice at
loose bounds) is one task of its own (``grid_minimum_time``), a prerequisite of that
design's grid points: computed once, not once per worker.  Every finished point is
appended at once to a journal next to the output (``OUT.journal.jsonl``, one JSON row per
line), so a killed run loses nothing finished: started again with the same output, it
reads the output and the journal, skips every point already there (by
:func:`~imsc_opt.atlas.plan.point_id`, failed points included: a failure is a result, its
row keeps the error) and runs only the rest.  At the end the
rows are written to the output (Parquet or CSV, by suffix) and the journal is removed.
An output holding rows of another run (another plan or case) is refused before any work
(they would be dropped from the table written), and so is a journal line that is not a
row (only a last line cut by a kill is ignored).
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from imsc_opt.atlas import point as _point  # noqa: F401  (registers the sweep task)
from imsc_opt.atlas.plan import (
    AtlasPlan,
    first_phase,
    get_plan,
    point_id,
    second_phase,
    second_phase_input,
)
from imsc_opt.errors import InputError
from imsc_opt.results import Result

#: the columns of an atlas row besides the task's parameters and outputs
ID_COLUMN = "point_id"


@dataclass(frozen=True, repr=False)
class AtlasResult(Result):
    """The rows of an atlas run.

    Attributes
    ----------
    plan : str
    rows : tuple of dict
        One per point, in plan order: parameters, outputs, ``status``, ``error``,
        ``seconds`` and ``point_id``.
    resumed : int
        Points read back from an earlier run (not recomputed).
    computed : int
        Points computed by this run.
    seconds : float
        Wall time of this run.
    path : str or None
        Where the table was written.
    prerequisites : tuple of dict
        The ``grid`` designs' global minimum times this run computed (one task each,
        shared by the grid's horizons; not rows of the table, nor resumed: a killed
        run computes them again for the grid points left), with their ``seconds``.
    """

    _summary = (("plan", "plan", ""), ("rows", "rows", ""), ("n_failed", "n_failed", ""),
                ("computed", "computed", ""), ("resumed", "resumed", ""),
                ("seconds", "seconds", "s"), ("path", "path", ""))
    _table = "rows"

    plan: str
    rows: tuple
    resumed: int
    computed: int
    seconds: float
    path: str | None = None
    prerequisites: tuple = ()

    @property
    def n_failed(self) -> int:
        return sum(r.get("status") != "ok" for r in self.rows)


def journal_path(out: str | Path) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".journal.jsonl")


def _clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else v
    return v


def read_rows(out: str | Path, name: str = "out") -> list[dict]:
    """Rows of an earlier run of ``out``: the written table and the journal (a truncated
    last journal line, from a kill mid-write, is ignored); ``name`` is the input named in
    an error."""
    from imsc_opt.sweep import read_results

    out = Path(out)
    rows = []
    if out.exists():
        try:
            rows = [{k: v for k, v in r.items() if k != "index"} for r in read_results(out)]
        except Exception as exc:
            raise InputError(name, f"an atlas table ({exc})", str(out)) from exc
        if rows and ID_COLUMN not in rows[0]:
            raise InputError(name, "an atlas table (it has no point_id column: not "
                             "written by imsc-opt atlas)", str(out))
    j = journal_path(out)
    if j.exists():
        expected = ("a journal of atlas rows, one JSON object with a point_id per line "
                    "(only a last line cut by a kill is ignored; remove the journal to "
                    "compute its points again)")
        try:
            text = j.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(str(j), expected, str(exc)) from None
        lines = text.splitlines()
        for k, line in enumerate(lines, 1):
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                if k == len(lines) and not text.endswith("\n"):
                    continue  # the line being written when the run was killed
                r = None
            if not (isinstance(r, dict) and isinstance(r.get(ID_COLUMN), str)):
                raise InputError(str(j), expected, f"line {k}: {line[:60]}")
            rows.append(r)
    return rows


def _foreign_rows(plan: AtlasPlan, old: list[dict]) -> list[dict]:
    """Rows of ``old`` that are not points of ``plan``: neither one of its points nor an
    older :data:`~imsc_opt.atlas.plan.POINT_VERSION` of one (whose id, made again from
    the row's parameters, is a point of the plan; such a row is computed again)."""
    if not old:
        return []
    pts = first_phase(plan)
    ids = {point_id(p) for p in pts} | {point_id(p) for p in second_phase(plan, old)}
    keys = list(pts[0]) if pts else []
    out = []
    for r in old:
        if r.get(ID_COLUMN) in ids:
            continue
        try:
            again = point_id({k: r[k] for k in keys})
        except (KeyError, TypeError):
            again = None
        if again not in ids:
            out.append(r)
    return out


def _write(rows: list[dict], out: Path) -> None:
    """The rows as Parquet or CSV (by suffix), atomically (a temporary file renamed), with
    the column types the ``gap_point`` task declares (inferred for the anatomy columns)."""
    from imsc_opt.sweep import INDEX_COLUMN, STATUS_COLUMNS, SweepResult, get_task
    from imsc_opt.sweep.results import _infer_type

    task = get_task("gap_point")
    params = (ID_COLUMN, *task.param_names)
    outputs: dict[str, None] = dict.fromkeys(task.output_names)
    for r in rows:
        for k in r:
            if k not in params and k not in STATUS_COLUMNS and k != INDEX_COLUMN:
                outputs.setdefault(k)
    full = tuple({INDEX_COLUMN: n, **{k: r.get(k) for k in (*params, *outputs,
                                                             *STATUS_COLUMNS)}}
                 for n, r in enumerate(rows))
    types = {INDEX_COLUMN: "int", ID_COLUMN: "str", "status": "str", "error": "str",
             "seconds": "float", **{p.name: p.column_type for p in task.params},
             **dict(task.outputs)}
    for k in outputs:
        types.setdefault(k, _infer_type([r[k] for r in full]))
    res = SweepResult(task="gap_point", parameters=params, outputs=tuple(outputs),
                      rows=full, column_types=types)
    tmp = out.with_name(out.name + ".tmp" + out.suffix)
    res.write(tmp)
    os.replace(tmp, out)


def run_atlas(plan: AtlasPlan | str = "default", out: str | Path | None = None,
              scheduler=None, n_workers: int = 2,
              progress: Callable[[int, int, int, dict], None] | None = None,
              cases: tuple | None = None) -> AtlasResult:
    """Run (or resume) an atlas.

    Parameters
    ----------
    plan : AtlasPlan or str
        A plan or its name in :data:`imsc_opt.atlas.plan.PLANS`.
    out : path, optional
        Output table (``.parquet`` or ``.csv``); an existing one (and its journal) is
        resumed.  None: nothing is written and nothing resumed.
    scheduler : str or distributed.Client, optional
        ``tcp://HOST:PORT`` of a running scheduler; default a local cluster of
        ``n_workers`` processes.
    progress : callable, optional
        ``progress(done, total, failed, row)`` after each point (resumed points count as
        done from the start).
    cases : tuple of str, optional
        Map these cases instead of the plan's (lattice cases: the atlas places force
        actuators on their nodes).
    """
    from imsc_opt.sweep import SweepSpec, check_output_path, run_sweep
    from imsc_opt.sweep.engine import _client

    plan = get_plan(plan) if isinstance(plan, str) else plan
    if cases is not None:
        plan = replace(plan, cases=tuple(cases))
    first_phase(plan)  # every input validated (cases, sets) before a cluster starts
    t0 = time.perf_counter()
    path = None
    if out is not None:
        check_output_path(out, "out")
        path = Path(out)
    old = read_rows(path) if path is not None else []
    foreign = _foreign_rows(plan, old)
    if foreign:  # they would be dropped from the table written at the end
        r = foreign[0]
        raise InputError("out", f"a table of this plan's points to resume (plan "
                         f"{plan.name!r}, cases {', '.join(plan.cases)}; choose another "
                         "output for another run)", f"{path}: {len(foreign)} rows of "
                         f"another run, e.g. case {r.get('case')!r}, family "
                         f"{r.get('family')!r}, actuators {r.get('actuators')!r}")
    done = {r[ID_COLUMN]: r for r in old if r.get(ID_COLUMN)}
    state = _Progress(progress)
    prerequisites: list[dict] = []
    journal = None
    if path is not None:
        journal = open(journal_path(path), "a", encoding="utf-8")  # noqa: SIM115

    def record(pid, row):
        r = {ID_COLUMN: pid, **{x: _clean(v) for x, v in row.items() if x != "index"}}
        with state.lock:
            state.rows[pid] = r
            if journal is not None:
                journal.write(json.dumps(r) + "\n")
                journal.flush()
        state.done(r)

    def run(pts, client, priority, on_row=None, on_start=None):
        """Run the points not done yet; the resumed ones are counted at once (then
        ``on_start()``)."""
        ids = [point_id(p) for p in pts]
        todo = [(i, p) for i, p in zip(ids, pts) if i not in done]
        state.add([done[i] for i in ids if i in done], len(todo))
        if on_start is not None:
            on_start()
        if not todo:
            return
        unique, twins = _twins(todo)

        def _on_row(k, n, f, row):
            pid = unique[row["index"]][0]
            record(pid, row)
            if on_row is not None:
                on_row(pid)
            for tid, tp in twins.get(pid, ()):
                record(tid, {**row, "family": tp["family"], "tag": tp["tag"],
                             "seconds": 0.0})
                if on_row is not None:
                    on_row(tid)

        res = run_sweep(SweepSpec("gap_point", points=[p for _, p in unique]),
                        scheduler=client, progress=_on_row,
                        prerequisite=_minimum_time_task, priority=priority)
        with state.lock:
            prerequisites.extend(res.prerequisites)
            state.computed += len(todo)

    try:
        with _client(scheduler, n_workers, 5.0) as client:
            first = _submission_order(first_phase(plan))
            # the second phase (the best and worst placements' grids) starts as soon as
            # the rows it is chosen from are in, at a higher priority, beside the rest of
            # the first phase: no tail of its minimum times at the end of the run
            needed = {point_id(p) for p in first if second_phase_input(p)} - set(done)
            second = _Background(lambda: run(second_phase(plan, state.snapshot()),
                                             client, priority=1))

            def on_row(pid):
                with state.lock:
                    needed.discard(pid)
                    ready = not needed
                if ready:
                    second.start()

            run(first, client, priority=0, on_row=on_row,
                on_start=lambda: None if needed else second.start())
            second.start()
            second.join()
    finally:
        if journal is not None:
            journal.close()
    rows_by_id = state.rows
    resumed, computed = state.resumed, state.computed
    order = [point_id(p) for p in first_phase(plan)]
    order += [point_id(p) for p in second_phase(plan, list(rows_by_id.values()))]
    rows = tuple(rows_by_id[i] for i in dict.fromkeys(order) if i in rows_by_id)
    if path is not None:
        _write(list(rows), path)
        journal_path(path).unlink(missing_ok=True)
    return AtlasResult(plan=plan.name, rows=rows, resumed=resumed, computed=computed,
                       seconds=time.perf_counter() - t0,
                       path=None if path is None else str(path),
                       prerequisites=tuple(prerequisites))


class _Progress:
    """The rows of a run so far and its counts, shared by the two phases' threads."""

    def __init__(self, progress):
        self.lock = threading.Lock()
        self.rows: dict[str, dict] = {}
        self.progress = progress
        self.total = self.n_done = self.failed = self.resumed = self.computed = 0

    def add(self, resumed_rows, n_todo):
        with self.lock:
            for r in resumed_rows:
                self.rows[r[ID_COLUMN]] = r
            self.resumed += len(resumed_rows)
            self.n_done += len(resumed_rows)
            self.failed += sum(r.get("status") != "ok" for r in resumed_rows)
            self.total += len(resumed_rows) + n_todo
            if self.progress is not None and resumed_rows:
                self.progress(self.n_done, self.total, self.failed, {"status": "ok"})

    def done(self, row):
        with self.lock:
            self.n_done += 1
            self.failed += row.get("status") != "ok"
            if self.progress is not None:
                self.progress(self.n_done, self.total, self.failed,
                              {**row, "index": row[ID_COLUMN]})

    def snapshot(self) -> list[dict]:
        with self.lock:
            return list(self.rows.values())


class _Background:
    """A function run once in a thread (:meth:`start` again is a no-op); :meth:`join`
    re-raises its exception."""

    def __init__(self, fn):
        self.fn, self.thread, self.error = fn, None, None
        self.lock = threading.Lock()

    def start(self):
        with self.lock:
            if self.thread is not None:
                return
            self.thread = threading.Thread(target=self._run, daemon=True)
            self.thread.start()

    def _run(self):
        try:
            self.fn()
        except BaseException as exc:  # re-raised by join() in the caller's thread
            self.error = exc

    def join(self):
        if self.thread is not None:
            self.thread.join()
        if self.error is not None:
            raise self.error


def _twins(todo: list[tuple[str, dict]]):
    """The points to compute, and for each the later points that pose the same problem
    (the same parameters but the ``family`` and ``tag`` labels: the ``modes`` family's
    ``c = 6`` sets are ``placement`` points), which get a copy of its row (``seconds``
    0: not computed again)."""
    first: dict[str, str] = {}
    unique, twins = [], {}
    for pid, p in todo:
        key = json.dumps({k: v for k, v in p.items() if k not in ("family", "tag")},
                         sort_keys=True, default=str)
        if key in first:
            twins.setdefault(first[key], []).append((pid, p))
        else:
            first[key] = pid
            unique.append((pid, p))
    return unique, twins


def _submission_order(pts: list[dict]) -> list[dict]:
    """The points in the order they are submitted (dask runs them roughly so): the
    anatomy points first (10-50 s each: none left as a tail at the end), then the rows
    the second phase is chosen from (:func:`second_phase_input`), then the rest, each
    group in plan order."""
    def rank(p):
        return 0 if int(p.get("anatomy", 0)) else 1 if second_phase_input(p) else 2

    return sorted(pts, key=rank)


def _minimum_time_task(p: dict):
    """A ``grid`` point's prerequisite: its design's global minimum time (the task
    ``grid_minimum_time``), once for the grid's horizons instead of once per worker."""
    if str(p.get("horizon", "")).startswith("grid:"):
        return "grid_minimum_time", {k: p[k] for k in _point.DESIGN_KEYS}
    return None
