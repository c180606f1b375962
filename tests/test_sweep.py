"""Parameter sweeps on a real dask LocalCluster (2 worker processes, one per core).

One cluster serves the module (fixture); the sweeps connect to it by address, as
``--scheduler`` does.  Results are compared with the same task functions called serially
in this process: the workers run the same code on the same machine, so the only possible
difference is BLAS summation order (workers are single-threaded), hence ``rel=1e-12``.
The LQR fuels are also compared with an independent computation
(``tests/lqr_reference.py``: scipy ARE gains, closed-form modal closed loop,
Gauss-Legendre quadrature split at the zero crossings of ``F_i``).
"""

from __future__ import annotations

import math

import distributed
import pyarrow  # noqa: F401  (a hard dependency: parquet output)
import pytest

from imsc_opt import sweep as sw
from imsc_opt.actuators import format_actuators
from imsc_opt.cli import main
from imsc_opt.errors import InputError
from imsc_opt.reference import table

try:
    from lqr_reference import lqr_fuel as reference_lqr_fuel
except ImportError:  # tests/ imported as a package
    from tests.lqr_reference import lqr_fuel as reference_lqr_fuel

#: relative agreement of the package's LQR fuel with the independent reference: the
#: package integrates |F_i| over cubic Hermite interpolants on a 1 ms grid (fourth order,
#: dt^4 |F^(4)| / |F| ~ 1e-12; measured 3.7e-12 damped, 1.4e-12 undamped) after 5000
#: steps of exp(A dt) (~5000 eps); 1e-9 leaves room for both, a wrong gain or damping
#: term moves the fuel by 1e-3 or more
LQR_FUEL_RTOL = 1e-9

CH6_SET = "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"
APP_A = format_actuators([tuple(t) for t in table("table_4_1")["appendix_a_example_2"]])


@pytest.fixture(scope="module")
def cluster():
    c = sw.local_cluster(2)
    yield c
    c.close()


@pytest.fixture(scope="module")
def address(cluster):
    return cluster.scheduler_address


def same(a, b, rel=1e-12):
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return a == pytest.approx(b, rel=rel, abs=0)
    return a == b


def serial(task_name, points):
    task = sw.get_task(task_name)
    return [task.func(dict(p)) for p in points]


def test_workers_are_single_threaded_processes(cluster):
    with distributed.Client(cluster) as c:
        env = c.run(lambda: __import__("os").environ.get("OPENBLAS_NUM_THREADS"))
        pids = c.run(lambda: __import__("os").getpid())
    assert len(env) == 2 and set(env.values()) == {"1"}
    assert len(set(pids.values())) == 2


def test_lqr_sweep_equals_serial_and_reports_progress(address):
    spec = sw.SweepSpec("lqr_fuel", grid={"rho": [1.0, 4.0], "structural_damping": [0, 0.05]})
    calls = []
    res = sw.run_sweep(spec, scheduler=address, progress=lambda *a: calls.append(a[:3]))
    assert res.n_tasks == 4 and res.n_failed == 0 and res.n_workers == 2
    assert res.scheduler == address
    assert sorted(c[0] for c in calls) == [1, 2, 3, 4] and calls[-1] == (4, 4, 0)
    points = spec.expand()
    assert [(p["rho"], p["structural_damping"]) for p in points] == [
        (1.0, 0.0), (1.0, 0.05), (4.0, 0.0), (4.0, 0.05)]
    # the case's own values fill the parameters not swept
    assert all(p["case"] == "ch6" and p["horizon"] == 5.0 and p["impulse_node"] == 8
               for p in points)
    for row, p, ref in zip(res.rows, points, serial("lqr_fuel", points)):
        assert row["status"] == "ok" and row["error"] is None and row["seconds"] > 0
        assert {k: row[k] for k in p} == p
        assert all(same(row[k], v) for k, v in ref.items())
    # the Ch. VI design (rho = 4, 5 % structural damping) against the independent fuel
    assert res.rows[3]["fuel"] == pytest.approx(
        reference_lqr_fuel("ch6", rho=4.0, structural_damping=0.05), rel=LQR_FUEL_RTOL)
    assert list(res.rows[0]) == list(res.columns)


def test_rigid_grid_equals_serial(address):
    spec = sw.SweepSpec("rigid_minfuel", grid={
        "x1": sw.parse_values("rigid_minfuel", "x1", "-1:1:3"),
        "x2": [-0.5, 0.5], "horizon": sw.parse_values("rigid_minfuel", "horizon", "6,free")})
    res = sw.run_sweep(spec, scheduler=address)
    points = spec.expand()
    assert res.n_tasks == 12 == len(points) and res.n_failed == 0
    for row, ref in zip(res.rows, serial("rigid_minfuel", points)):
        assert all(same(row[k], v) for k, v in ref.items()), (row, ref)
    free = [r for r in res.rows if math.isinf(r["horizon"])]
    # free final time: a minimum exists only in R2/R4 (App. B.1), with fuel |x2(0)|
    assert any(not r["exists"] for r in free)
    assert all(r["fuel"] == pytest.approx(abs(r["x2"])) for r in free if r["exists"])


def test_failed_task_keeps_its_parameters_and_the_other_rows(address):
    # a negative rho (3.19 needs rho > 0) raises in the task
    spec = sw.SweepSpec("lqr_fuel", grid={"rho": [-1.0, 2.0, 4.0], "structural_damping": [0.0]})
    failed = []
    res = sw.run_sweep(spec, scheduler=address,
                       progress=lambda d, t, f, row: failed.append(row) if f and
                       row["status"] != "ok" else None)
    assert res.n_failed == 1 and res.n_ok == 2
    bad = res.rows[0]
    assert bad["status"] == "failed" and bad["rho"] == -1.0 and bad["case"] == "ch6"
    assert bad["error"].startswith("InputError: rho: expected a positive number")
    assert bad["fuel"] is None and failed == [bad] and res.failed == [bad]
    assert [r["status"] for r in res.rows[1:]] == ["ok", "ok"]
    assert res.rows[2]["fuel"] == pytest.approx(
        reference_lqr_fuel("ch6", rho=4.0, structural_damping=0.0), rel=LQR_FUEL_RTOL)


def test_actuator_layouts(address):
    spec = sw.SweepSpec("actuators", grid={"actuators": [CH6_SET, APP_A, "9,9,1;0,0,1"]})
    res = sw.run_sweep(spec, scheduler=address)
    ok, sing, off = res.rows
    assert ok["status"] == "ok" and not ok["singular"] and ok["rank"] == 6
    assert math.isfinite(ok["condition_number_1"])
    assert sing["singular"] and sing["rank"] == 5 and math.isinf(sing["condition_number_1"])
    assert sing["symmetry_forces_singular"] is True
    assert off["status"] == "failed" and "actuators" in off["error"]
    for row, ref in zip(res.rows[:2], serial("actuators", spec.expand()[:2])):
        assert all(same(row[k], v) for k, v in ref.items())


@pytest.mark.parametrize("ext", ["csv", "parquet"])
def test_table_round_trip(address, tmp_path, ext):
    # special values: a failure (horizon below the minimum time), NaN fuel and infinite
    # final time (free final time from R1), strings, booleans, integers
    spec = sw.SweepSpec("rigid_minfuel", points=[
        {"x1": 1.0, "x2": 0.0, "horizon": 0.5}, {"x1": 1.0, "x2": 0.0},
        {"x1": 1.0, "x2": -1.0, "horizon": 5.0}])
    res = sw.run_sweep(spec, scheduler=address)
    assert [r["status"] for r in res.rows] == ["failed", "ok", "ok"]
    assert "minimum time" in res.rows[0]["error"]
    path = res.write(tmp_path / f"r.{ext}")
    back = sw.read_results(path)
    assert len(back) == 3 and list(back[0]) == list(res.columns)
    for a, b in zip(res.rows, back):
        for k in res.columns:
            assert same(a[k], b[k], rel=0), (k, a[k], b[k])
    if ext == "parquet":
        import pyarrow.parquet as pq

        schema = pq.read_schema(path)
        assert str(schema.field("strokes").type) == "int64"
        assert str(schema.field("exists").type) == "bool"
        assert schema.metadata[b"imsc_opt.task"] == b"rigid_minfuel"


def test_cli_with_existing_scheduler(address, tmp_path, capsys):
    import json

    out = tmp_path / "rigid.parquet"
    code = main(["sweep", "rigid_minfuel", "--param", "x1=-1:1:3", "--param", "x2=0.5",
                 "--param", "horizon=4", "--scheduler", address, "--json", "--out", str(out)])
    cap = capsys.readouterr()
    assert code == 0
    d = json.loads(cap.out)
    assert d["scheduler"] == address and d["workers"] == 2 and d["out"] == str(out)
    assert (d["n_tasks"], d["n_ok"], d["n_failed"]) == (3, 3, 0)
    assert d["columns"][:5] == ["index", "x1", "x2", "bound", "horizon"]
    assert d["columns"][-3:] == ["status", "error", "seconds"]
    assert [r["x1"] for r in d["rows"]] == [-1.0, 0.0, 1.0]
    assert "[3/3] done, 0 failed" in cap.err
    assert [r["fuel"] for r in sw.read_results(out)] == [r["fuel"] for r in d["rows"]]


def test_cli_table_and_failures(address, capsys):
    code = main(["sweep", "lqr_fuel", "ch6", "--param", "rho=-1,4",
                 "--param", "structural_damping=0", "--scheduler", address])
    cap = capsys.readouterr()
    assert code == 1  # one task failed; its row is still reported
    assert "fixed: case=ch6" in cap.out and "failed: task 0 (rho=-1.0)" in cap.out
    assert "2 tasks: 1 ok, 1 failed" in cap.out
    assert "task 0 failed (case=ch6, rho=-1" in cap.err


def test_cli_default_local_cluster(tmp_path, capsys):
    out = tmp_path / "r.csv"
    code = main(["sweep", "rigid_minfuel", "--param", "x2=-1,1", "--workers", "1",
                 "--out", str(out), "--no-progress"])
    cap = capsys.readouterr()
    assert code == 0 and cap.err == ""
    assert "on 1 workers" in cap.out
    rows = sw.read_results(out)
    assert [r["x2"] for r in rows] == [-1.0, 1.0] and all(r["status"] == "ok" for r in rows)


@pytest.mark.parametrize("argv,names", [
    (["sweep", "nope"], "TASK"),
    (["sweep", "lqr_fuel", "--param", "rhoo=1"], "--param"),
    (["sweep", "lqr_fuel", "--param", "rho"], "--param"),
    (["sweep", "lqr_fuel", "--param", "rho=1,abc"], "--param rho"),
    (["sweep", "lqr_fuel", "--param", "rho=1:2"], "--param rho"),
    (["sweep", "lqr_fuel", "--param", "rho=1:2:0"], "--param rho"),
    (["sweep", "lqr_fuel", "--param", "rho=nan"], "--param rho"),
    (["sweep", "lqr_fuel", "--param", "impulse_node=1.5"], "--param impulse_node"),
    (["sweep", "lqr_fuel", "--param", "horizon=free"], "--param horizon"),
    (["sweep", "lqr_fuel", "nocase"], "CASE"),
    (["sweep", "rigid_minfuel", "ch6"], "CASE"),
    (["sweep", "actuators", "--param", "actuators=1,2"], "--param actuators"),
    (["sweep", "lqr_fuel", "--out", "r.txt"], "--out"),
    (["sweep", "lqr_fuel", "--out", "/nonexistent-dir/r.csv"], "--out"),
    (["sweep", "lqr_fuel", "--workers", "0"], "--workers"),
    (["sweep", "lqr_fuel", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers"),
    (["sweep", "lqr_fuel", "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "0.5"],
     "--scheduler"),
    (["sweep", "lqr_fuel", "--scheduler", "nonsense", "--connect-timeout", "0.5"],
     "--scheduler"),
])
def test_cli_bad_input_is_one_line_exit_2(capsys, argv, names):
    assert main(argv) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and cap.out == ""
    assert lines[0].startswith(f"imsc-opt sweep: error: {names}:")


def test_help_has_examples_and_tasks(capsys):
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    out = capsys.readouterr().out
    assert "examples:" in out and "imsc-opt sweep lqr_fuel" in out
    for name in sw.TASKS:
        assert name in out


def test_spec_validation():
    with pytest.raises(InputError, match="grid"):
        sw.SweepSpec("lqr_fuel", grid={"bogus": [1]}).expand()
    with pytest.raises(InputError, match="task"):
        sw.SweepSpec("bogus").expand()
    with pytest.raises(InputError, match=r"points\[0\]"):
        sw.SweepSpec("rigid_minfuel", grid={"x1": [1]}, points=[{"x1": 2}]).expand()
    pts = sw.SweepSpec("rigid_minfuel", grid={"x1": [1, 2]},
                       points=[{"x2": 0.5}, {"x2": -0.5, "bound": 2}]).expand()
    assert [(p["x1"], p["x2"], p["bound"]) for p in pts] == [
        (1.0, 0.5, 1.0), (2.0, 0.5, 1.0), (1.0, -0.5, 2.0), (2.0, -0.5, 2.0)]
    assert sw.SweepSpec("rigid_minfuel").expand() == [
        {"x1": 1.0, "x2": 0.0, "bound": 1.0, "horizon": math.inf}]
    assert sw.parse_values("lqr_fuel", "rho", "1,2:4:3") == [1.0, 2.0, 3.0, 4.0]
    assert sw.parse_values("actuators", "actuators", f"{CH6_SET}|{APP_A}") == [CH6_SET, APP_A]


def test_points_file(tmp_path):
    import json

    from imsc_opt.cli.sweep_cmd import build_spec

    f = tmp_path / "p.json"
    f.write_text(json.dumps([{"x1": 1, "x2": 0}, {"x1": 0, "x2": "1", "horizon": "free"}]))
    spec = build_spec("rigid_minfuel", None, ["bound=1,2"], str(f))
    assert len(spec.expand()) == 4 and spec.expand()[3]["horizon"] == math.inf
    g = tmp_path / "p.csv"
    g.write_text("x1,x2\n1,0\n0.5,-0.5\n")
    assert [p["x2"] for p in build_spec("rigid_minfuel", None, [], str(g)).expand()] == [0, -0.5]
    with pytest.raises(InputError, match="--points row 1"):
        build_spec("rigid_minfuel", None, ["x1=1"], str(f))


def test_a_new_task_is_one_registry_entry(address):
    task = sw.register_task(sw.Task(
        "test_square", _square, (sw.Param("a", "float", 1.0),), (("a2", "float"),),
        "a*a, or a failure for a < 0"))
    try:
        res = sw.run_sweep(sw.SweepSpec("test_square", grid={"a": [-1, 3]}),
                           scheduler=address)
    finally:
        sw.TASKS.pop(task.name)
    assert [r["a2"] for r in res.rows] == [None, 9.0]
    assert res.rows[0]["error"] == "ValueError: a < 0"


def _square(p):
    if p["a"] < 0:
        raise ValueError("a < 0")
    return {"a2": p["a"] ** 2}


def test_elastic_task_serially():
    [p] = sw.SweepSpec("elastic_minfuel", grid={"omega": [2.0], "horizon": [10.0]}).expand()
    out = sw.execute_task(sw.TASKS["elastic_minfuel"].func, p,
                          sw.TASKS["elastic_minfuel"].outputs)
    assert out["status"] == "ok", out["error"]
    assert out["outputs"]["exists"] and out["outputs"]["terminal_error"] < 1e-9


@pytest.mark.parametrize("reply", [None, b"HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nhi"],
                         ids=["silent", "http"])
def test_a_server_that_is_not_a_dask_scheduler_is_refused_in_time(capsys, reply):
    """A server that accepts and says nothing made the client wait without end; an HTTP
    server's reply was read as a frame length (MemoryError of 3 EiB).  Both are refused
    within the connect timeout."""
    import socket
    import threading
    import time

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    held = []

    def serve():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            held.append(c)
            if reply is not None:
                try:
                    c.recv(1024)
                    c.sendall(reply)
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    try:
        t0 = time.perf_counter()
        code = main(["sweep", "lqr_fuel", "--scheduler",
                     f"tcp://127.0.0.1:{srv.getsockname()[1]}", "--connect-timeout", "2"])
        dt = time.perf_counter() - t0
        err = capsys.readouterr().err.strip()
        assert code == 2 and "\n" not in err and "--scheduler: expected" in err, err
        assert ("no dask handshake within 2 s" if reply is None else "not a dask server") \
            in err, err
        assert dt < 10
    finally:
        srv.close()
        for c in held:
            c.close()
