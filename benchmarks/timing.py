"""Timing helper shared by the benchmark scripts (run them as ``python benchmarks/X.py``)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np


def median_time(fn, repeat: int) -> float:
    """Median wall time of ``repeat`` calls of ``fn()`` (s)."""
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def start_in_tree(tree: str, script: str, args: list[str], stdout) -> subprocess.Popen:
    """Start ``python script args`` with ``tree``'s package first on the path (``cwd`` and
    ``PYTHONPATH`` set to ``tree``): the side-by-side benchmarks run one process per
    tree at once, so both see the same machine load.  ``stdout``: a file or
    ``subprocess.PIPE``; stderr is discarded."""
    return subprocess.Popen([sys.executable, script, *args],
                            env={**os.environ, "PYTHONPATH": tree}, cwd=tree,
                            stdout=stdout, stderr=subprocess.DEVNULL, text=True)


def json_rows(text: str) -> list[dict]:
    """The JSON objects printed one per line (other lines skipped)."""
    return [json.loads(line) for line in text.splitlines() if line.startswith("{")]


def write_output(path, command: str, lines) -> None:
    """Write a benchmark's printed ``lines`` to ``path`` (its folder created), headed by
    the command, the UTC date and the load average, for the documentation to include."""
    from pathlib import Path

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    head = [f"$ {command}", f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
            f"{os.cpu_count()} cores, load average {load} (1, 5, 15 min)"]
    p.write_text("\n".join([*head, *lines]) + "\n", encoding="utf-8")
