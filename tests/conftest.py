"""Shared pytest configuration."""

from __future__ import annotations

import atexit
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis_profiles import register

# deterministic property tests in CI ("ci", the default); IMSC_HYPOTHESIS_PROFILE=deep for
# the deep run with 10 times the examples (tests/hypothesis_profiles.py)
register()


def _silence_stderr_at_exit():
    if "openseespy.opensees" in sys.modules:
        sys.stderr.flush()
        os.dup2(os.open(os.devnull, os.O_WRONLY), 2)


# OpenSees' C++ library writes "Process 0 Terminating" to stderr when the process ends,
# after pytest's summary; Python's atexit handlers run before that, so the banner is
# dropped and pytest's summary stays the last line of the run.
atexit.register(_silence_stderr_at_exit)


@pytest.fixture
def dask_processes(tmp_path):
    """The address of a 2-worker cluster started as separate ``dask scheduler`` and
    ``dask worker`` processes on 127.0.0.1 (single-threaded BLAS, this checkout on their
    path), both workers connected; the processes are stopped after the test."""
    from distributed import Client

    root = Path(__file__).resolve().parents[1]
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1", "PYTHONPATH": str(root)}
    quiet = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                              "--host", "127.0.0.1", "--port", "0",
                              "--dashboard-address", "127.0.0.1:0",
                              "--scheduler-file", str(sched_file)], **quiet)
    worker = None
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                   address, "--nworkers", "2", "--nthreads", "1",
                                   "--host", "127.0.0.1", "--no-dashboard"], **quiet)
        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
            assert len(client.scheduler_info()["workers"]) == 2
        yield address
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                p.wait(timeout=30)
