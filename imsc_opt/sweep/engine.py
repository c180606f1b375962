"""The sweep engine: each point one task on dask.distributed, on a local cluster of
single-threaded worker processes or on an existing scheduler (:func:`run_sweep`); a task
that raises becomes a ``failed`` row.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.sweep.registry import INDEX_COLUMN, STATUS_COLUMNS, get_task
from imsc_opt.sweep.results import SweepResult, _infer_type
from imsc_opt.sweep.spec import SweepSpec

#: environment of the local cluster's worker processes: one BLAS/OpenMP thread each, so
#: ``n_workers`` single-threaded processes use ``n_workers`` cores
WORKER_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


#: default time (s) to wait for an existing scheduler (and for one of its workers)
CONNECT_TIMEOUT = 5.0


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


def execute_task(func: Callable[[dict], dict], params: dict, outputs: Sequence = (),
                 given: Mapping | None = None) -> dict:
    """Run one task function and catch its failure (what each worker does).

    ``given``: the result (this function's own return value) of the point's prerequisite
    task (:func:`run_sweep`'s ``prerequisite``), passed on as ``func(params, given=...)``.

    Returns ``{"outputs": dict, "status": "ok"|"failed", "error": str|None,
    "seconds": float}``; an exception of the task becomes ``status = "failed"`` with its
    one-line message.
    """
    types = dict(outputs)
    t0 = time.perf_counter()
    try:
        res = func(dict(params)) if given is None else func(dict(params), given=given)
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

    The scheduler sends tasks to the workers ahead of time (``worker-saturation`` inf):
    with dask's default queuing (1.1 tasks a thread) a worker waits a scheduler round
    trip after every task, and on the atlas' 0.1-0.2 s tasks the two workers were busy
    ~67 % of the time, the in-process scheduler taking a quarter of a core.
    """
    import dask
    from distributed import LocalCluster

    n = _check_workers(n_workers)
    opts = dict(n_workers=n, threads_per_worker=1, processes=True,
                dashboard_address="127.0.0.1:0",
                env=dict(WORKER_ENV))
    opts.update(kwargs)
    with _scoped_environ(WORKER_ENV), dask.config.set(
            {"distributed.scheduler.worker-saturation": float("inf")}):
        return LocalCluster(**opts)


def _check_workers(n_workers) -> int:
    if isinstance(n_workers, bool) or not isinstance(n_workers, (int, np.integer)) \
            or n_workers < 1:
        raise InputError("n_workers", "an integer >= 1", n_workers)
    from imsc_opt.budget import WORKER_BYTES, check_size

    check_size("n_workers", n_workers * WORKER_BYTES, f"{n_workers} local worker processes",
               n_workers)
    return int(n_workers)


def _probe_scheduler(address: str, timeout: float) -> str | None:
    """Ask ``address`` who it is before a ``Client`` connects; None if a dask scheduler
    answered, else what went wrong.

    ``distributed.Client`` waits without end for a server that accepts the connection
    and says nothing, and reads the first bytes of another protocol's reply (an HTTP
    server's) as a frame length (a MemoryError of exbibytes).  Here the handshake and an
    ``identity`` request run in a thread of their own (its own event loop, so a caller's
    running loop is untouched) under a hard deadline of ``timeout`` seconds.
    """
    import asyncio
    import threading

    out: dict = {}

    async def ask():
        from distributed.comm import connect

        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def run():
        try:
            out["reply"] = asyncio.run(asyncio.wait_for(ask(), timeout))
        except BaseException as exc:  # noqa: BLE001  (reported to the caller as text)
            out["error"] = exc

    t = threading.Thread(target=run, daemon=True)
    t.start()
    t.join(timeout + 1.0)
    if t.is_alive() or isinstance(out.get("error"), (TimeoutError, asyncio.TimeoutError)):
        return f"no dask handshake within {timeout:g} s"
    if "error" in out:
        exc = out["error"]
        return (f"not a dask server: its reply is not a dask message ({type(exc).__name__})"
                if isinstance(exc, MemoryError) else _one_line(exc))
    reply = out.get("reply")
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        return f"a dask server that is not a scheduler ({str(reply)[:60]})"
    return None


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
    problem = _probe_scheduler(address if "://" in address else f"tcp://{address}", timeout)
    if problem is not None:
        raise InputError("scheduler", expected + f" ({problem})", scheduler)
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
              timeout: float = CONNECT_TIMEOUT,
              prerequisite: Callable[[dict], tuple[str, dict] | None] | None = None,
              priority: int = 0) -> SweepResult:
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
    prerequisite : callable, optional
        ``prerequisite(point)``: ``(task name, parameters)`` of a task whose result the
        point's task needs (it is called with ``given=`` that result, see
        :func:`execute_task`), or None.  Each distinct prerequisite runs once, as its own
        dask task, before the points that need it (a value many points share, computed
        once instead of once per worker); its failure is passed on, for the dependent
        task to report.  Their results are the result's :attr:`~SweepResult.prerequisites`.
    priority : int
        Dask priority of the sweep's tasks: a sweep started beside another on the same
        client runs ahead of it with a higher one (dask otherwise runs earlier
        submissions first).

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
        pre, needs = _submit_prerequisites(client, points, prerequisite, token, priority)
        # needs[i]: the point's prerequisite future (dask passes its result) or None
        futures = [client.submit(execute_task, task.func, p, task.outputs, needs[i],
                                 pure=False, key=f"imsc-sweep-{task.name}-{token}-{i}",
                                 priority=priority)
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
        pre_rows = _gather_prerequisites(client, pre)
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
                       scheduler=address, n_workers=workers, prerequisites=pre_rows)


def _submit_prerequisites(client, points, prerequisite, token, priority=0):
    """Submit each distinct prerequisite of the points once (before the points, so they
    run first); returns ``[(task name, params, future)]`` and each point's future (or
    None)."""
    import json

    if prerequisite is None:
        return [], [None] * len(points)
    by_key: dict[str, int] = {}
    pre: list[tuple[str, dict, object]] = []
    needs: list = []
    for p in points:
        req = prerequisite(p)
        if req is None:
            needs.append(None)
            continue
        name, params = req
        key = json.dumps([name, params], sort_keys=True, default=str)
        if key not in by_key:
            t = get_task(name)
            by_key[key] = len(pre)
            pre.append((name, dict(params), client.submit(
                execute_task, t.func, dict(params), t.outputs, pure=False,
                key=f"imsc-sweep-pre-{name}-{token}-{len(pre)}", priority=priority)))
        needs.append(pre[by_key[key]][2])
    return pre, needs


def _gather_prerequisites(client, pre) -> tuple:
    """The prerequisites' results as rows (task, parameters, outputs, status, error,
    seconds); their futures released."""
    rows = []
    for name, params, fut in pre:
        try:
            res = fut.result()
        except Exception as exc:  # the task never ran to completion
            res = {"outputs": {}, "status": "failed", "error": _one_line(exc),
                   "seconds": float("nan")}
        fut.release()
        rows.append({"task": name, **params, **res["outputs"], "status": res["status"],
                     "error": res["error"], "seconds": res["seconds"]})
    return tuple(rows)
