"""A sweep's results: rows in one column order, written as CSV or Parquet and read back
(:class:`SweepResult`, :func:`read_results`).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from imsc_opt.errors import InputError
from imsc_opt.formatting import COLUMN_UNITS, check_schema, schema_name
from imsc_opt.results import Result
from imsc_opt.sweep.registry import INDEX_COLUMN, STATUS_COLUMNS


# ----------------------------------------------------------------------- results
@dataclass(frozen=True, repr=False)
class SweepResult(Result):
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
    prerequisites : tuple of dict
        The prerequisite tasks the points shared (``run_sweep(prerequisite=...)``), one
        row each: ``task``, its parameters and outputs, ``status``, ``error``,
        ``seconds``; not rows of the table.
    """

    _summary = (("task", "task", ""), ("rows", "rows", ""), ("n_failed", "n_failed", ""),
                ("seconds", "seconds", "s"), ("scheduler", "scheduler", ""))
    _table = "rows"

    task: str
    parameters: tuple
    outputs: tuple
    rows: tuple
    column_types: dict
    seconds: float = float("nan")
    scheduler: str = ""
    n_workers: int = 0
    prerequisites: tuple = ()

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

    def units(self) -> dict:
        """The unit of each column that has one (:data:`imsc_opt.formatting.COLUMN_UNITS`)."""
        return {c: COLUMN_UNITS[c] for c in self.columns if c in COLUMN_UNITS}

    def to_arrow(self):
        """The rows as a ``pyarrow.Table`` with the declared column types; the file
        metadata names the task, the schema (``imsc_opt.schema``) and the columns' units
        (``imsc_opt.units``, a JSON object)."""
        import pyarrow as pa

        types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(),
                 "str": pa.string()}
        meta = {"imsc_opt.task": self.task, "imsc_opt.schema": schema_name(self.task),
                "imsc_opt.units": json.dumps(self.units())}
        schema = pa.schema([(c, types[self.column_types.get(c, "str")]) for c in self.columns],
                           metadata=meta)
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

        table = pq.read_table(path)
        meta = table.schema.metadata or {}
        if b"imsc_opt.schema" in meta:  # written with a schema: this version can read it
            kind = meta.get(b"imsc_opt.task", b"").decode()
            check_schema({"schema": meta[b"imsc_opt.schema"].decode()}, kind, str(path))
        return table.to_pylist()
    if suffix == ".csv":
        import pyarrow.csv as pc

        opts = pc.ConvertOptions(strings_can_be_null=True, null_values=[""])
        return pc.read_csv(path, convert_options=opts).to_pylist()
    raise InputError("path", "a .csv or .parquet results file", str(path))


def _infer_type(values: Iterable) -> str:
    vals = [v for v in values if v is not None]
    if vals and all(isinstance(v, bool) for v in vals):
        return "bool"
    if vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return "int"
    if vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return "float"
    return "str"
