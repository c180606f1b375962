"""``imsc-opt sweep``: a parameter sweep of one task on dask.distributed.

The work is :func:`imsc_opt.sweep.run_sweep`; this module parses ``--param``, shows the
progress on stderr and prints the table.  Exit status 0 when every task succeeded, 1 when
some failed (their rows, parameters and errors are still in the table and the output
file), 2 for a bad input.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
import time

from imsc_opt.cli.output import fmt, format_table, print_json
from imsc_opt.errors import InputError
from imsc_opt.sweep import (
    CONNECT_TIMEOUT,
    TASKS,
    SweepSpec,
    check_output_path,
    get_task,
    load_points,
    parse_param,
    parse_values,
    run_sweep,
)


def _task_list() -> str:
    pad = " " * 18
    lines = []
    for t in TASKS.values():
        lines.append(f"  {t.name:16s}{t.description}")
        for label, names in (("parameters", [p.name for p in t.params]),
                             ("outputs", t.output_names)):
            lines += textwrap.wrap(f"{label}: {', '.join(names)}", 92,
                                   initial_indent=pad, subsequent_indent=pad + "  ")
    return "\n".join(lines)


def register(sub) -> None:
    p = sub.add_parser(
        "sweep", help="parameter sweep of a task on dask (local cluster or a scheduler)",
        description="Run one task over a grid of parameter values (the Cartesian product of "
                    "the --param lists,\nand/or the points of --points), each point an "
                    "independent task on dask.distributed:\na local cluster of --workers "
                    "processes by default, or the workers of an existing scheduler\n"
                    "(--scheduler tcp://HOST:PORT; the workers must have imsc_opt installed). "
                    "Progress goes to\nstderr, a table to stdout, the full table to --out "
                    "(.csv or .parquet).  A failed task is\nreported with its parameters "
                    "and its error; the other results are kept (exit status 1).\n\n"
                    "tasks:\n" + _task_list(),
        epilog="values:\n"
               "  --param rho=1,2,4           a list\n"
               "  --param rho=0.5:8:16        16 values from 0.5 to 8 (linspace); items "
               "can be mixed: 1,2:4:3\n"
               "  --param horizon=free        free final time (minimum-fuel tasks)\n"
               "  --param 'actuators=-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1|-2,0,1;...'"
               "  sets separated by |\n"
               "  parameters not given take the task's default (a case's own values)\n\n"
               "examples:\n"
               "  imsc-opt sweep lqr_fuel --param rho=0.5:8:16 --param structural_damping=0,"
               "0.05 --out lqr.csv\n"
               "  imsc-opt sweep rigid_minfuel --param x1=-1:1:21 --param x2=-1:1:21 "
               "--param horizon=4,8 --out rigid.parquet\n"
               "  imsc-opt sweep actuators free --param 'actuators=-2,-1,1;0,-1,1;2,-1,1;"
               "-2,1,1;0,1,1;2,1,1' --json\n"
               "  imsc-opt sweep lqr_fuel --param rho=1:8:64 --scheduler tcp://10.0.0.5:8786",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", metavar="TASK", help="one of: " + ", ".join(TASKS))
    p.add_argument("case", metavar="CASE", nargs="?", default=None,
                   help="case of a case-based task: a packaged name, a .toml case file or a "
                        "model file (default ch6); same as --param case=CASE")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUES",
                   help="values of one parameter (repeatable; a repeated NAME adds values)")
    p.add_argument("--points", metavar="FILE",
                   help="explicit points: a JSON list of objects or a CSV with a header of "
                        "parameter names; combined with every --param combination")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="address of a running dask.distributed scheduler (default: start a "
                        "local cluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster (default 2)")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT, metavar="S",
                   help=f"seconds to wait for --scheduler (default {CONNECT_TIMEOUT:g})")
    p.add_argument("--out", metavar="FILE", help="write every row to FILE.csv or FILE.parquet")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def build_spec(task_name: str, case: str | None, params: list[str],
               points_file: str | None = None) -> SweepSpec:
    """The :class:`SweepSpec` of the command line's TASK, CASE, --param and --points."""
    task = get_task(task_name, "TASK")
    grid: dict[str, list] = {}
    for text in params:
        name, values = parse_param(task, text, "--param")
        grid.setdefault(name, []).extend(values)
    if case is not None:
        if not task.uses_case:
            raise InputError("CASE", f"no case for task {task.name!r} (it does not use one)",
                             case)
        if "case" in grid:
            raise InputError("CASE", "either CASE or --param case=..., not both", case)
        grid = {"case": parse_values(task, "case", case, "CASE"), **grid}
    points = None
    if points_file is not None:
        points = load_points(points_file, "--points")
        for k, pt in enumerate(points):
            for n in pt:
                task.param(n, f"--points row {k + 1}")
                if n in grid:
                    raise InputError(f"--points row {k + 1}",
                                     f"parameters not also given by --param or CASE ({n})",
                                     points_file)
    return SweepSpec(task=task.name, grid=grid, points=points)


class _Progress:
    """``[k/n] done, f failed`` on stderr: rewritten in place on a terminal, otherwise a
    line per 10 % and per failure."""

    def __init__(self, param_names=(), stream=None, enabled: bool = True):
        self.param_names = tuple(param_names)
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.step = 1

    def __call__(self, done: int, total: int, failed: int, row: dict) -> None:
        if not self.enabled:
            return
        if row["status"] != "ok":
            params = ", ".join(f"{k}={row[k]}" for k in self.param_names)
            self._clear()
            print(f"task {row['index']} failed ({params}): {row['error']}", file=self.stream)
        line = (f"[{done}/{total}] done, {failed} failed, "
                f"{time.perf_counter() - self.t0:.1f} s")
        if self.tty:
            self.stream.write("\r" + line + ("\n" if done == total else ""))
            self.stream.flush()
        elif done == total or done % max(1, total // 10) == 0:
            print(line, file=self.stream)

    def stage(self, text: str) -> None:
        """A line naming the pass that starts (its tasks are counted anew)."""
        if self.enabled:
            self._clear()
            print(text, file=self.stream)

    def _clear(self) -> None:
        if self.tty:
            self.stream.write("\r\033[K")


def run(args) -> int:
    spec = build_spec(args.task, args.case, args.param, args.points)
    task = get_task(spec.task)
    if args.out is not None:
        check_output_path(args.out, "--out")
    if args.workers is not None:
        if args.scheduler is not None:
            raise InputError("--workers", "no --workers with --scheduler (the scheduler has "
                                          "its own workers)", args.workers)
        if args.workers < 1:
            raise InputError("--workers", "an integer >= 1", args.workers)
        from imsc_opt.budget import WORKER_BYTES, check_size

        check_size("--workers", args.workers * WORKER_BYTES,
                   f"{args.workers} local worker processes", args.workers)
    if not args.connect_timeout > 0:
        raise InputError("--connect-timeout", "a positive number of seconds",
                         args.connect_timeout)
    try:
        spec.expand()  # validate every point (and their number) before starting a cluster
    except InputError as exc:
        if exc.name.startswith("grid"):  # the grid is the command line's --param lists
            raise InputError("--param" + exc.name[4:], exc.expected, exc.got) from None
        raise
    progress = _Progress(task.param_names, enabled=not args.quiet)
    try:
        res = run_sweep(spec, scheduler=args.scheduler, n_workers=args.workers or 2,
                        progress=progress, timeout=args.connect_timeout)
    except InputError as exc:
        if exc.name == "scheduler":
            raise InputError("--scheduler", exc.expected, exc.got) from exc
        raise
    written = None
    if args.out is not None:
        try:
            written = str(res.write(args.out))
        except OSError as exc:
            raise InputError("--out", f"a writable file ({exc.strerror})", args.out) from exc
    if args.json:
        print_json({**res.to_dict(), "out": written}, kind="sweep",
                   units={"seconds": "s", "n_tasks": "count", "n_ok": "count",
                          "n_failed": "count",
                          **{f"rows[].{c}": u for c, u in res.units().items()}})
    else:
        print(verdict(res))
        print(summary_table(res))
        for r in res.failed:
            params = ", ".join(f"{k}={r[k]}" for k in _varying(res) or res.parameters)
            print(f"failed: task {r['index']} ({params}): {r['error']}")
        print(f"\n{res.n_tasks} tasks: {res.n_ok} ok, {res.n_failed} failed, "
              f"{res.seconds:.1f} s on {res.n_workers} workers ({res.scheduler})")
        if written:
            print(f"wrote {written}")
    return 0 if res.n_failed == 0 else 1


def verdict(res) -> str:
    """The one-line answer of ``imsc-opt sweep``: how many tasks succeeded."""
    word = "sweep done" if res.n_failed == 0 else "sweep with FAILED tasks"
    return (f"{word}: {res.task}, {res.n_tasks} tasks, {res.n_ok} ok, {res.n_failed} "
            f"failed, {res.seconds:.1f} s on {res.n_workers} workers")


def _varying(res) -> list[str]:
    """The parameters that take more than one value in the sweep."""
    return [p for p in res.parameters if len({repr(r[p]) for r in res.rows}) > 1]


def summary_table(res) -> str:
    """The table on stdout: varying parameters, outputs, status; fixed values above it."""
    vary = _varying(res)
    fixed = [p for p in res.parameters if p not in vary]
    head = ""
    if fixed and res.rows:
        r0 = res.rows[0]
        head = "fixed: " + ", ".join(f"{p}={fmt(r0[p])}" for p in fixed) + "\n"
    cols = ["index", *vary, *res.outputs, "status"]
    rows = [[fmt(r.get(c)) for c in cols] for r in res.rows]
    align = "".join(">" if res.column_types.get(c) in ("float", "int") else "<" for c in cols)
    return head + format_table(cols, rows, align)
