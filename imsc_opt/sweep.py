"""Parameter sweeps as independent tasks on dask.distributed (``imsc-opt sweep``).

A sweep maps one named **task** over a set of parameter points: the Cartesian product of
value lists (a grid), an explicit list of points, or both (every listed point combined
with every grid combination).  Each point is one dask task; the tasks run on a local
cluster started for the sweep (processes, one thread each, BLAS single-threaded) or on an
existing ``dask.distributed`` scheduler given by its address, so the same sweep runs on
many machines.  Results come back as they complete (for a progress display); a task that
raises is recorded as a row with ``status = "failed"``, its parameters and the error
message, and never loses the other rows.

Tasks are looked up in :data:`TASKS`, a registry of :class:`Task` entries: a task is a
plain function ``params: dict -> dict`` of flat scalar results, with its parameters
(:class:`Param`: kind, default, help) and its declared output columns.  Adding a sweep over
a new closed form or check (the elastic minimum-fuel law, an optimality gap) is one
:func:`register_task` call.

Every worker must be able to import :mod:`imsc_opt` (the same version): a local cluster
does by construction; on a remote cluster install the package on every worker machine.
A case given as a file path (a case or model file) is resolved to an absolute path, which
must exist on the workers as well.

Rows, CSV and Parquet share one column order: ``index``, every parameter of the task,
every output of the task, ``status`` (``"ok"`` / ``"failed"``), ``error`` (empty when ok)
and ``seconds`` (the task's run time on its worker).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError

#: environment of the local cluster's worker processes: one BLAS/OpenMP thread each, so
#: ``n_workers`` single-threaded processes use ``n_workers`` cores
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: default time (s) to wait for an existing scheduler (and for one of its workers)
CONNECT_TIMEOUT = 5.0

#: column types a task may declare for its outputs and parameters
COLUMN_TYPES = ("float", "int", "bool", "str")

#: the columns every row has besides the parameters and outputs
INDEX_COLUMN = "index"
STATUS_COLUMNS = ("status", "error", "seconds")

#: suffixes of case and model files (resolved to absolute paths for the workers)
CASE_FILE_SUFFIXES = (".toml", ".npz", ".mat", ".mtx")

#: words accepted for "free final time" by parameters that allow it
FREE_WORDS = ("free", "inf", "none")


# ----------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Param:
    """One parameter of a task.

    Attributes
    ----------
    name : str
    kind : str
        ``"float"``, ``"int"``, ``"case"`` (a packaged case name, a ``.toml`` case file or
        a model file),
        ``"actuators"`` (an actuator set ``"i,j,k;i,j,k;..."``, 4.6), ``"str"`` (a
        label or a word such as ``"case"``; the task validates it).
    default : object
        Value when the sweep does not give one.
    case_attr : str or None
        For case-based tasks: when set, the default is this attribute of the point's case
        (e.g. ``"lqr_rho"``), so the table shows the value actually used.
    allow_free : bool
        ``"free"`` / ``"inf"`` / ``"none"`` accepted (free final time, stored as ``inf``).
    help : str
    """

    name: str
    kind: str
    default: object = None
    case_attr: str | None = None
    allow_free: bool = False
    help: str = ""

    @property
    def column_type(self) -> str:
        return {"float": "float", "int": "int"}.get(self.kind, "str")


@dataclass(frozen=True)
class Task:
    """A named sweep task.

    Attributes
    ----------
    name : str
    func : callable
        ``func(params: dict) -> dict``: every parameter of :attr:`params` present in the
        argument; returns flat scalar results (float, int, bool, str or None).  It must be
        importable by the workers (a module-level function).
    params : tuple of Param
    outputs : tuple of (name, type)
        Declared output columns, type one of :data:`COLUMN_TYPES`.
    description : str
        One line for ``imsc-opt sweep --help``.
    """

    name: str
    func: Callable[[dict], dict]
    params: tuple
    outputs: tuple
    description: str = ""

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(o[0] for o in self.outputs)

    def param(self, name: str, label: str = "parameter") -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise InputError(label, f"a parameter of task {self.name!r} "
                                f"({', '.join(self.param_names)})", name)

    @property
    def uses_case(self) -> bool:
        return any(p.kind == "case" for p in self.params)


#: the registry of sweep tasks, by name (see :func:`register_task`)
TASKS: dict[str, Task] = {}


def register_task(task: Task) -> Task:
    """Add (or replace) a task in :data:`TASKS`; returns it."""
    for _, typ in task.outputs:
        if typ not in COLUMN_TYPES:
            raise InputError("outputs", f"column types among {COLUMN_TYPES}", typ)
    clash = set(task.param_names) & (set(task.output_names) | {INDEX_COLUMN, *STATUS_COLUMNS})
    if clash:
        raise InputError("outputs", "output names distinct from the parameter and status "
                                    "columns", sorted(clash))
    TASKS[task.name] = task
    return task


def get_task(name: str, label: str = "task") -> Task:
    """The registered task ``name`` or an :class:`InputError` listing the known ones."""
    if name not in TASKS:
        raise InputError(label, f"one of the sweep tasks {', '.join(TASKS)}", name)
    return TASKS[name]


def _coerce(param: Param, value, label: str):
    """A parameter value in its canonical form (float, int or str), or InputError."""
    kind = param.kind
    if kind in ("float", "int"):
        if isinstance(value, str):
            text = value.strip()
            if param.allow_free and text.lower() in FREE_WORDS:
                return math.inf
            try:
                value = float(text)
            except ValueError as exc:
                raise InputError(label, _number_words(param), value) from exc
        if value is None and param.allow_free:
            return math.inf
        if isinstance(value, (bool, np.bool_)) or not isinstance(
                value, (int, float, np.integer, np.floating)):
            raise InputError(label, _number_words(param), value)
        v = float(value)
        if math.isnan(v) or (math.isinf(v) and not (param.allow_free and v > 0)):
            raise InputError(label, _number_words(param), value)
        if kind == "int":
            if v != round(v):
                raise InputError(label, "integers", value)
            return int(round(v))
        return v
    if kind == "case":
        from imsc_opt.cases import load_case

        if not isinstance(value, str):
            raise InputError(label, "a packaged case name, a case file or a model file",
                             value)
        try:
            load_case(value)
        except InputError as exc:
            raise InputError(label, exc.expected, value) from exc
        path = Path(value)
        return str(path.resolve()) if path.suffix.lower() in CASE_FILE_SUFFIXES else value
    if kind == "actuators":
        from imsc_opt.actuators import format_actuators, parse_actuators

        text = value if isinstance(value, str) else format_actuators(value)
        return format_actuators(parse_actuators(text, label))
    if kind == "str":
        if not isinstance(value, str) or not value.strip():
            raise InputError(label, "a non-empty text value", value)
        return value.strip()
    raise InputError("kind", "float, int, case, actuators or str", kind)  # pragma: no cover


def _number_words(param: Param) -> str:
    what = "integers" if param.kind == "int" else "finite numbers"
    return what + (" (or 'free' for free final time)" if param.allow_free else "")


def parse_values(task: Task | str, name: str, text: str, label: str | None = None) -> list:
    """Parse the value list of one parameter as the CLI writes it.

    Numbers: ``v1,v2,v3``; each item may also be a range ``a:b:n``, ``n`` values from
    ``a`` to ``b`` inclusive (``numpy.linspace``).  Cases: ``ch6,free``.  Actuator sets
    contain commas and semicolons themselves, so several sets are separated by ``|``:
    ``"-2,-1,1;...;2,1,1|-2,0,1;...;2,0,1"``.

    Parameters
    ----------
    task : Task or str
    name : str
        Parameter name.
    text : str
        The values.
    label : str, optional
        Name of the input in error messages (default ``"parameter NAME"``).
    """
    task = task if isinstance(task, Task) else get_task(task)
    label = label or f"parameter {name}"
    param = task.param(name, label)
    if not isinstance(text, str) or not text.strip():
        raise InputError(label, "one or more values", text)
    if param.kind == "actuators":
        items = [s.strip() for s in text.split("|")]
        if not all(items):
            raise InputError(label, "actuator sets separated by '|'", text)
        return [_coerce(param, s, label) for s in items]
    items = [s.strip() for s in text.split(",")]
    if not all(items):
        raise InputError(label, "comma-separated values without empty items", text)
    if param.kind == "case":
        return [_coerce(param, s, label) for s in items]
    out = []
    for item in items:
        if ":" in item:
            out.extend(_coerce(param, v, label) for v in _linspace(item, label))
        else:
            out.append(_coerce(param, item, label))
    return out


def _linspace(item: str, label: str) -> list[float]:
    parts = item.split(":")
    expected = "a range a:b:n (n >= 1 values from a to b inclusive)"
    if len(parts) != 3:
        raise InputError(label, expected, item)
    try:
        a, b = float(parts[0]), float(parts[1])
        n = int(parts[2])
    except ValueError as exc:
        raise InputError(label, expected, item) from exc
    if n < 1 or not (math.isfinite(a) and math.isfinite(b)):
        raise InputError(label, expected, item)
    from imsc_opt.budget import check_count

    check_count(label, n, "sweep points", f"range {item}")
    return [float(v) for v in np.linspace(a, b, n)]


def parse_param(task: Task | str, text: str, label: str = "--param") -> tuple[str, list]:
    """Parse ``NAME=VALUES`` (the CLI's ``--param``) into the name and its value list."""
    task = task if isinstance(task, Task) else get_task(task)
    name, sep, values = (text or "").partition("=")
    name = name.strip()
    if not sep or not name:
        raise InputError(label, "NAME=VALUES, e.g. rho=1,2,4 or rho=1:4:7", text)
    task.param(name, label)
    return name, parse_values(task, name, values, f"{label} {name}")


def load_points(path: str | Path, label: str = "points") -> list[dict]:
    """Explicit parameter points from a JSON file (a list of objects) or a CSV file (a
    header of parameter names, one point per line; values as the CLI writes one value)."""
    p = Path(path)
    if not p.is_file():
        raise InputError(label, "an existing .json or .csv file", str(path))
    suffix = p.suffix.lower()
    from imsc_opt.budget import check_size

    # parsed into Python dicts: measured 6.7 bytes per byte of a JSON points file (200,000
    # points); 20 leaves room for the expanded, completed points
    check_size(label, 20.0 * p.stat().st_size, f"points file of {p.stat().st_size:,} bytes",
               str(path))
    try:
        if suffix == ".json":
            data = json.loads(p.read_text())
        elif suffix == ".csv":
            with p.open(newline="") as fh:
                data = [dict(r) for r in csv.DictReader(fh)]
        else:
            raise InputError(label, "a .json or .csv file", str(path))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, csv.Error) as exc:
        raise InputError(label, f"a readable points file ({exc})", str(path)) from exc
    if not isinstance(data, list) or not all(isinstance(d, dict) for d in data) or not data:
        raise InputError(label, "a non-empty list of parameter objects", str(path))
    return data


# ----------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes
    ----------
    task : str
        A name in :data:`TASKS`.
    grid : dict, optional
        ``name -> list of values``; the sweep takes their Cartesian product (in the order
        given, the last name varying fastest).
    points : list of dict, optional
        Explicit points.  With a grid as well, every point is combined with every grid
        combination (a name may not be in both).  With neither, one point of defaults.

    Parameters not given take the task's defaults (for case-based tasks, the case's own
    values, e.g. ``rho`` = the case's ``lqr_rho``).
    """

    task: str
    grid: Mapping[str, Sequence] = field(default_factory=dict)
    points: Sequence[Mapping] | None = None

    def expand(self) -> list[dict]:
        """Every point, validated and complete (all task parameters, canonical types)."""
        task = get_task(self.task)
        grid = dict(self.grid or {})
        names = list(grid)
        for n in names:
            task.param(n, "grid")
        values = []
        for n in names:
            v = grid[n]
            v = [v] if isinstance(v, (str, int, float)) else list(v)
            if not v:
                raise InputError(f"grid {n}", "a non-empty list of values", grid[n])
            values.append([_coerce(task.param(n), x, f"grid {n}") for x in v])
        base = [{}] if self.points is None else list(self.points)
        if not base:
            raise InputError("points", "a non-empty list of parameter points", self.points)
        from imsc_opt.budget import check_count

        sizes = [len(v) for v in values] + ([len(base)] if self.points is not None else [])
        check_count("grid" if self.points is None else "grid and points",
                    math.prod(sizes), "sweep points",
                    " x ".join(f"{len(v)} {n}" for n, v in zip(names, values))
                    + (f" x {len(base)} points" if self.points is not None else ""))
        out = []
        for k, pt in enumerate(base):
            if not isinstance(pt, Mapping):
                raise InputError(f"points[{k}]", "a mapping of parameter names to values", pt)
            both = set(pt) & set(names)
            if both:
                raise InputError(f"points[{k}]", "parameters not also in the grid",
                                 sorted(both))
            fixed = {n: _coerce(task.param(n, f"points[{k}]"), v, f"points[{k}] {n}")
                     for n, v in pt.items()}
            for combo in itertools.product(*values):
                out.append(_complete(task, {**fixed, **dict(zip(names, combo))}))
        return out


def _complete(task: Task, given: dict) -> dict:
    """All parameters of ``task`` in declaration order, defaults filled in."""
    case = None
    out = {}
    for p in task.params:
        if p.name in given:
            v = given[p.name]
        elif p.case_attr is not None:
            if case is None:
                from imsc_opt.cases import load_case

                case = load_case(out.get("case"))
            raw = getattr(case, p.case_attr)
            v = None if raw is None else _coerce(p, raw, p.name)
        else:
            v = p.default if p.default is None else _coerce(p, p.default, p.name)
        out[p.name] = v
    return out


# ----------------------------------------------------------------------- results
@dataclass(frozen=True)
class SweepResult:
    """The rows of a sweep, in point order.

    Attributes
    ----------
    task : str
    parameters, outputs : tuple of str
        Parameter and output column names.
    rows : tuple of dict
        One per point: ``index``, the parameters, the outputs (None for a failed task),
        ``status``, ``error`` (None when ok), ``seconds``.
    column_types : dict
        Column name -> one of :data:`COLUMN_TYPES` (the Parquet schema).
    seconds : float
        Wall time of the sweep, cluster start included.
    scheduler : str
        Address of the scheduler that ran it.
    n_workers : int
        Workers of that scheduler when the sweep started.
    """

    task: str
    parameters: tuple
    outputs: tuple
    rows: tuple
    column_types: dict
    seconds: float = float("nan")
    scheduler: str = ""
    n_workers: int = 0

    @property
    def columns(self) -> tuple[str, ...]:
        return (INDEX_COLUMN, *self.parameters, *self.outputs, *STATUS_COLUMNS)

    @property
    def n_tasks(self) -> int:
        return len(self.rows)

    @property
    def n_failed(self) -> int:
        return sum(r["status"] != "ok" for r in self.rows)

    @property
    def n_ok(self) -> int:
        return self.n_tasks - self.n_failed

    @property
    def failed(self) -> list[dict]:
        """The rows of the failed tasks."""
        return [r for r in self.rows if r["status"] != "ok"]

    def to_dict(self) -> dict:
        """Plain data (the CLI's ``--json``)."""
        return {"task": self.task, "scheduler": self.scheduler, "workers": self.n_workers,
                "seconds": self.seconds, "n_tasks": self.n_tasks, "n_ok": self.n_ok,
                "n_failed": self.n_failed, "parameters": list(self.parameters),
                "outputs": list(self.outputs), "columns": list(self.columns),
                "rows": [dict(r) for r in self.rows]}

    def to_arrow(self):
        """The rows as a ``pyarrow.Table`` with the declared column types."""
        import pyarrow as pa

        types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(),
                 "str": pa.string()}
        schema = pa.schema([(c, types[self.column_types.get(c, "str")]) for c in self.columns],
                           metadata={"imsc_opt.task": self.task})
        return pa.Table.from_pylist([{c: r.get(c) for c in self.columns} for r in self.rows],
                                    schema=schema)

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV (missing values empty, floats with all their digits)."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(self.columns)
            for r in self.rows:
                w.writerow(["" if r.get(c) is None else _csv_cell(r.get(c))
                            for c in self.columns])
        return path

    def to_parquet(self, path: str | Path) -> Path:
        """Write the table as Parquet (pyarrow), with the declared column types."""
        import pyarrow.parquet as pq

        path = Path(path)
        pq.write_table(self.to_arrow(), path)
        return path

    def write(self, path: str | Path) -> Path:
        """CSV or Parquet by the file's extension."""
        suffix = check_output_path(path)
        return self.to_csv(path) if suffix == ".csv" else self.to_parquet(path)


def _csv_cell(v):
    return repr(v) if isinstance(v, float) else v


def check_output_path(path: str | Path, label: str = "out") -> str:
    """The extension (``.csv`` or ``.parquet``) of a results path, or InputError."""
    from imsc_opt.files import check_output_file

    return check_output_file(path, label, (".csv", ".parquet")).suffix.lower()


def read_results(path: str | Path) -> list[dict]:
    """The rows of a results file written by :meth:`SweepResult.write` (CSV or Parquet)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    if suffix == ".csv":
        import pyarrow.csv as pc

        opts = pc.ConvertOptions(strings_can_be_null=True, null_values=[""])
        return pc.read_csv(path, convert_options=opts).to_pylist()
    raise InputError("path", "a .csv or .parquet results file", str(path))


# ----------------------------------------------------------------------- running
def _scalar(name: str, v, typ: str | None):
    """One output value as a plain Python scalar of its declared type."""
    if v is None:
        return None
    if isinstance(v, np.ndarray) and v.ndim == 0:
        v = v.item()
    if isinstance(v, np.generic):
        v = v.item()
    if not isinstance(v, (bool, int, float, str)):
        raise TypeError(f"task output {name!r} is not a scalar: {type(v).__name__}")
    if typ == "float":
        return float(v)
    if typ == "int":
        return int(v)
    if typ == "bool":
        return bool(v)
    if typ == "str":
        return str(v)
    return v


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def execute_task(func: Callable[[dict], dict], params: dict, outputs: Sequence = ()) -> dict:
    """Run one task function and catch its failure (what each worker does).

    Returns ``{"outputs": dict, "status": "ok"|"failed", "error": str|None,
    "seconds": float}``; an exception of the task becomes ``status = "failed"`` with its
    one-line message.
    """
    types = dict(outputs)
    t0 = time.perf_counter()
    try:
        res = func(dict(params))
        if not isinstance(res, Mapping):
            raise TypeError(f"task returned {type(res).__name__}, not a dict of results")
        out = {str(k): _scalar(str(k), v, types.get(str(k))) for k, v in res.items()}
        status, error = "ok", None
    except Exception as exc:  # the sweep records every task failure in its row
        out, status, error = {}, "failed", _one_line(exc)
    return {"outputs": out, "status": status, "error": error,
            "seconds": time.perf_counter() - t0}


@contextmanager
def _scoped_environ(env: Mapping[str, str]):
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def local_cluster(n_workers: int = 2, **kwargs):
    """A ``distributed.LocalCluster`` of ``n_workers`` single-threaded processes.

    BLAS/OpenMP are limited to one thread in every worker (:data:`WORKER_ENV`); these
    variables must be in the environment when the worker processes are spawned (dask's
    ``env=`` is applied after numpy is loaded), so they are set around the start only.
    The scheduler's HTTP server (dashboard) takes a free local port, not 8787, so several
    clusters can run side by side.  ``kwargs`` go to ``LocalCluster``.
    """
    from distributed import LocalCluster

    n = _check_workers(n_workers)
    opts = dict(n_workers=n, threads_per_worker=1, processes=True,
                dashboard_address="127.0.0.1:0",
                env=dict(WORKER_ENV))
    opts.update(kwargs)
    with _scoped_environ(WORKER_ENV):
        return LocalCluster(**opts)


def _check_workers(n_workers) -> int:
    if isinstance(n_workers, bool) or not isinstance(n_workers, (int, np.integer)) \
            or n_workers < 1:
        raise InputError("n_workers", "an integer >= 1", n_workers)
    from imsc_opt.budget import WORKER_BYTES, check_size

    check_size("n_workers", n_workers * WORKER_BYTES, f"{n_workers} local worker processes",
               n_workers)
    return int(n_workers)


@contextmanager
def _client(scheduler, n_workers: int, timeout: float):
    from distributed import Client

    if isinstance(scheduler, Client):
        yield scheduler
        return
    if scheduler is None:
        cluster = local_cluster(n_workers)
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()
        return
    address = str(scheduler).strip()
    expected = (f"the address tcp://HOST:PORT of a running dask.distributed scheduler, "
                f"reachable within {timeout:g} s")
    if not address or "://" not in address and ":" not in address:
        raise InputError("scheduler", expected, scheduler)
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError("scheduler", expected + f" ({_one_line(exc)})", scheduler) from exc
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise InputError("scheduler", f"a scheduler with at least one worker (none "
                                          f"within {timeout:g} s)", scheduler) from exc
        yield client
    finally:
        client.close()


def run_sweep(spec: SweepSpec, scheduler=None, n_workers: int = 2,
              progress: Callable[[int, int, int, dict], None] | None = None,
              timeout: float = CONNECT_TIMEOUT) -> SweepResult:
    """Run a sweep, one dask task per parameter point.

    Parameters
    ----------
    spec : SweepSpec
    scheduler : str or distributed.Client, optional
        Address ``tcp://HOST:PORT`` of an existing scheduler (its workers must import
        :mod:`imsc_opt`), or a connected client.  Default: a :func:`local_cluster` of
        ``n_workers`` processes, closed afterwards.
    n_workers : int
        Workers of the local cluster (ignored with ``scheduler``).
    progress : callable, optional
        Called as ``progress(done, total, failed, row)`` after each completed task, in
        completion order.
    timeout : float
        Seconds to wait for the scheduler and one of its workers.

    Returns
    -------
    SweepResult
        Rows in point order; a failed task has ``status = "failed"`` and its error.

    Raises
    ------
    InputError
        Unknown task or parameter, malformed values, an unreachable scheduler (named
        ``scheduler``), ``n_workers < 1``.
    """
    from distributed import as_completed

    t0 = time.perf_counter()
    task = get_task(spec.task)
    points = spec.expand()
    if not (isinstance(timeout, (int, float)) and timeout > 0):
        raise InputError("timeout", "a positive number of seconds", timeout)
    if scheduler is None:
        _check_workers(n_workers)
    total = len(points)
    rows: list[dict | None] = [None] * total
    extra: dict[str, None] = {}
    with _client(scheduler, n_workers, timeout) as client:
        info = client.scheduler_info()
        address, workers = info.get("address", ""), len(info.get("workers", {}))
        token = os.urandom(6).hex()
        futures = [client.submit(execute_task, task.func, p, task.outputs, pure=False,
                                 key=f"imsc-sweep-{task.name}-{token}-{i}")
                   for i, p in enumerate(points)]
        where = {f.key: i for i, f in enumerate(futures)}
        done = failed = 0
        for fut in as_completed(futures):
            i = where[fut.key]
            if fut.status == "finished":
                res = fut.result()
            else:  # the task never ran to completion (worker lost, import failure, ...)
                try:
                    exc = fut.exception()
                    msg = _one_line(exc) if exc is not None else f"task {fut.status}"
                except Exception as e:  # cancelled futures raise on exception()
                    msg = _one_line(e)
                res = {"outputs": {}, "status": "failed", "error": msg,
                       "seconds": float("nan")}
            fut.release()
            for k in res["outputs"]:
                if k not in task.output_names:
                    extra.setdefault(k)
            row = {INDEX_COLUMN: i, **points[i], **dict.fromkeys(task.output_names),
                   **res["outputs"], "status": res["status"], "error": res["error"],
                   "seconds": res["seconds"]}
            rows[i] = row
            done += 1
            failed += res["status"] != "ok"
            if progress is not None:
                progress(done, total, failed, row)
    outputs = (*task.output_names, *extra)
    full = tuple({INDEX_COLUMN: r[INDEX_COLUMN], **{p: r[p] for p in task.param_names},
                  **{o: r.get(o) for o in outputs},
                  **{s: r[s] for s in STATUS_COLUMNS}} for r in rows)
    types = {INDEX_COLUMN: "int", "status": "str", "error": "str", "seconds": "float",
             **{p.name: p.column_type for p in task.params}, **dict(task.outputs)}
    for k in extra:
        types[k] = _infer_type([r.get(k) for r in full])
    return SweepResult(task=task.name, parameters=task.param_names, outputs=outputs,
                       rows=full, column_types=types, seconds=time.perf_counter() - t0,
                       scheduler=address, n_workers=workers)


def _infer_type(values: Iterable) -> str:
    vals = [v for v in values if v is not None]
    if vals and all(isinstance(v, bool) for v in vals):
        return "bool"
    if vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return "int"
    if vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return "float"
    return "str"


# ----------------------------------------------------------------------- the tasks
def _case(params: dict):
    """The point's case with the swept case fields replaced."""
    from imsc_opt.cases import load_case

    case = load_case(params.get("case"))
    changes = {"lqr_rho": "rho", "structural_damping": "structural_damping",
               "horizon": "horizon", "impulse_node": "impulse_node"}
    return replace(case, **{f: params[p] for f, p in changes.items() if p in params})


def lqr_fuel_task(params: dict) -> dict:
    """LQR closed loop of a case (Ch. VI.1): fuel and damping for one design.

    Parameters: ``case``, ``rho`` (= R w^2, 3.19, every controlled mode),
    ``structural_damping``, ``horizon`` (s), ``impulse_node``.
    """
    from imsc_opt.closed_loop import lqr_case

    res = lqr_case(_case(params))
    zeta = np.asarray(res.design.zeta, dtype=float)
    return {"fuel": res.fuel, "fuel_undamped": res.controlled_undamped.total_fuel,
            "peak_actuator_force": float(np.abs(res.controlled.actuator_force).max()),
            "zeta_min": float(zeta.min()), "zeta_max": float(zeta.max())}


def _case_modes(case: str):
    """Structure and modes of a case; cached per worker for packaged cases (a file may
    change between sweeps on a long-lived worker)."""
    if Path(case).suffix.lower() in CASE_FILE_SUFFIXES:
        return _compute_modes(case)
    return _packaged_modes(case)


def _compute_modes(case: str):
    from imsc_opt.cases import load_case
    from imsc_opt.modal import modal_analysis

    c = load_case(case)
    structure = c.structure()
    return structure, modal_analysis(structure, min(c.n_modes, structure.n_dof))


_packaged_modes = lru_cache(maxsize=8)(_compute_modes)


def actuators_task(params: dict) -> dict:
    """Regularity of an actuator layout on a case (Ch. IV, 4.9-4.12): ``C = U_C^T B``
    with ``c`` = the number of actuators."""
    from imsc_opt.actuators import analyse_actuators

    structure, modal = _case_modes(params["case"])
    a = analyse_actuators(modal, structure.dof_map, params["actuators"])
    return {"n_actuators": a.c, "rank": a.rank, "singular": a.singular,
            "relative_sigma_min": float(a.relative_singular_values[-1]),
            "condition_number_1": a.condition_number_1,
            "condition_number_2": a.condition_number_2, "symmetric_set": a.symmetric_set,
            "symmetry_forces_singular": a.symmetry_forces_singular}


def _plan_outputs(plan, audit) -> dict:
    return {"exists": plan.exists, "fuel": plan.fuel, "infimum_fuel": plan.infimum_fuel,
            "final_time": plan.final_time, "minimum_time": plan.minimum_time,
            "terminal_error": plan.terminal_error, "strokes": plan.strokes,
            "kind": plan.kind, "terminal_error_relative": audit.terminal_error_relative,
            "fuel_lower_bound": audit.fuel_lower_bound}


def _horizon(params: dict):
    T = params["horizon"]
    return None if T is None or math.isinf(T) else T


def rigid_minfuel_task(params: dict) -> dict:
    """Closed-form minimum-fuel plan of a rigid-body mode (Ch. V.2, App. B, C), audited
    (:func:`imsc_opt.minfuel.audit.certified_plan`): a plan failing its audit is a failed
    row with the reason."""
    from imsc_opt.minfuel.audit import certified_plan

    return _plan_outputs(*certified_plan(0.0, [params["x1"], params["x2"]], params["bound"],
                                         _horizon(params)))


def elastic_minfuel_task(params: dict) -> dict:
    """Closed-form minimum-fuel plan of an elastic mode (Ch. V.3, App. D), audited like
    :func:`rigid_minfuel_task`."""
    from imsc_opt.minfuel.audit import certified_plan
    from imsc_opt.minfuel.plan import check_omega

    w = check_omega(params["omega"])
    if w == 0:
        raise InputError("omega", "a positive frequency (elastic mode; rigid_minfuel for 0)",
                         w)
    return _plan_outputs(*certified_plan(w, [params["x1"], params["x2"]], params["bound"],
                                         _horizon(params)))


_CASE = Param("case", "case", "ch6",
              help="packaged case (ch6, free, ...), a .toml case file or a model file")
_PLAN_OUTPUTS = (("exists", "bool"), ("fuel", "float"), ("infimum_fuel", "float"),
                 ("final_time", "float"), ("minimum_time", "float"),
                 ("terminal_error", "float"), ("strokes", "int"), ("kind", "str"),
                 ("terminal_error_relative", "float"), ("fuel_lower_bound", "float"))
_STATE = (Param("x1", "float", 1.0, help="initial modal displacement xi(0)"),
          Param("x2", "float", 0.0, help="initial modal velocity xi'(0)"))

register_task(Task(
    "lqr_fuel", lqr_fuel_task,
    (_CASE,
     Param("rho", "float", case_attr="lqr_rho", help="rho = R w^2 (3.19), every mode"),
     Param("structural_damping", "float", case_attr="structural_damping",
           help="structural damping ratio"),
     Param("horizon", "float", case_attr="horizon", help="simulated time (s)"),
     Param("impulse_node", "int", case_attr="impulse_node", help="node of the impulse")),
    (("fuel", "float"), ("fuel_undamped", "float"), ("peak_actuator_force", "float"),
     ("zeta_min", "float"), ("zeta_max", "float")),
    "modal LQR closed loop of a case: fuel int sum|F| dt, peak force, damping (Ch. VI)"))

register_task(Task(
    "actuators", actuators_task,
    (_CASE,
     Param("actuators", "actuators", case_attr="actuators",
           help="actuator set i,j,k;... (sets separated by |)")),
    (("n_actuators", "int"), ("rank", "int"), ("singular", "bool"),
     ("relative_sigma_min", "float"), ("condition_number_1", "float"),
     ("condition_number_2", "float"), ("symmetric_set", "bool"),
     ("symmetry_forces_singular", "bool")),
    "actuator layout: rank and condition numbers of C = U_C^T B (Ch. IV)"))

register_task(Task(
    "rigid_minfuel", rigid_minfuel_task,
    (*_STATE, Param("bound", "float", 1.0, help="control bound Nhat"),
     Param("horizon", "float", math.inf, allow_free=True,
           help="final time T (s), or free")),
    _PLAN_OUTPUTS,
    "minimum-fuel plan of a rigid-body mode, closed form (Ch. V.2)"))

register_task(Task(
    "elastic_minfuel", elastic_minfuel_task,
    (*_STATE, Param("omega", "float", 1.0, help="natural frequency w > 0 (rad/s)"),
     Param("bound", "float", 1.0, help="control bound Nhat"),
     Param("horizon", "float", math.inf, allow_free=True,
           help="final time T (s), or free (no minimum, 5.97)")),
    _PLAN_OUTPUTS,
    "minimum-fuel plan of an elastic mode, closed form (Ch. V.3)"))
