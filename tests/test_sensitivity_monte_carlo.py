"""The Monte Carlo of the perturbed lattice on a real dask cluster.

The workers' rows are compared with the draw task called serially in this process (the
same code on the same machine, single-threaded BLAS: only summation order may differ,
hence ``rel=1e-12``, as the sweep tests).  The physics of one draw is checked in
``test_sensitivity_structure.py`` (against a physical-coordinate simulation); here the
draws, their distribution, the resumption, the failures and the summary.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from imsc_opt import sweep as sw
from imsc_opt.errors import InputError
from imsc_opt.sensitivity import monte_carlo as mc
from imsc_opt.sensitivity.structure_perturb import nominal_forces


@pytest.fixture(scope="module")
def address():
    c = sw.local_cluster(2)
    yield c.scheduler_address
    c.close()


@pytest.fixture(scope="module")
def given():
    nom = nominal_forces("ch6")
    return {"status": "ok", "outputs": {"nominal": json.dumps(nom.to_dict())}}


@pytest.fixture(scope="module")
def run(address):
    return mc.monte_carlo("ch6", draws=16, seed=11, scheduler=address)


def test_draws_are_uniform_within_the_spread_and_depend_on_seed_and_number_only():
    a = [mc.draw(5, k, 0.05) for k in range(200)]
    v = np.array([[d[n] for n in mc.PARAMETERS] for d in a])
    assert np.all(np.abs(v) <= 0.05) and np.all(v != 0)
    # uniform on [-0.05, 0.05]: mean 0 and sd 0.05/sqrt(3); 600 values put the sample
    # mean within 4 sigma = 4 * 0.0289 / sqrt(600) = 0.0047 of 0 for all but 6e-5 of seeds
    assert abs(v.mean()) < 0.0047 and v.std() == pytest.approx(0.05 / np.sqrt(3), rel=0.15)
    assert mc.draw(5, 17, 0.05) == a[17] and mc.draw(6, 17, 0.05) != a[17]
    assert mc.draw(5, 3, 0.05, ("stiffness", "mass"))["tension"] == 0.0


def test_the_workers_rows_equal_the_serial_draws(run, given):
    assert run.n_failed == 0 and len(run.rows) == 16 and run.n_workers == 2
    for k, r in enumerate(run.rows):
        assert r["draw"] == k and r["status"] == "ok"
        d = mc.draw(11, k, 0.05)
        assert {n: r[n] for n in mc.PARAMETERS} == d
        ser = mc.structure_draw_task({"case": "ch6", **d}, given)
        for col, v in ser.items():
            assert r[col] == pytest.approx(v, rel=1e-12, abs=1e-300), col
    assert run.nominal["imsc_fuel"] > run.nominal["global_fuel"] > 0


def test_the_summary_says_what_the_rows_say(run):
    s = run.summary
    v = np.array([r["imsc_controlled"] for r in run.rows])
    assert s["imsc_controlled"]["median"] == pytest.approx(np.median(v))
    assert s["imsc_controlled"]["max"] == v.max()
    assert s["imsc_fraction_above"] == np.mean(v > run.tolerance)
    # planted: one draw pushed above the tolerance moves the fraction by 1/16
    rows = [dict(r) for r in run.rows]
    below = next(r for r in rows if r["imsc_controlled"] <= run.tolerance)
    below["imsc_controlled"] = 2 * run.tolerance
    assert mc.summarise(rows, run.tolerance)["imsc_fraction_above"] == pytest.approx(
        s["imsc_fraction_above"] + 1 / 16)
    d = run.to_dict()
    assert "uniform on [-0.05, 0.05]" in d["distribution"] and "rows" not in d
    assert json.loads(json.dumps(run.to_dict(rows=True)))["rows"][0]["draw"] == 0


def test_a_failed_draw_is_a_row_with_its_error(address, given):
    pts = [{"case": "ch6", "stiffness": 0.01}, {"case": "ch6", "stiffness": -1.5}]
    res = sw.run_sweep(sw.SweepSpec("structure_draw", points=pts), scheduler=address)
    ok, bad = res.rows
    assert ok["status"] == "ok" and bad["status"] == "failed"
    assert "stiffness: expected" in bad["error"] and bad["stiffness"] == -1.5


def test_a_killed_run_resumes_from_its_journal(address, tmp_path, run):
    out = tmp_path / "mc.csv"
    first = mc.monte_carlo("ch6", draws=6, seed=11, scheduler=address, out=out)
    assert first.computed == 6 and out.exists()
    assert not mc.journal_path(out).exists()
    # a kill mid-run: two more rows in the journal, the last line cut short
    j = mc.journal_path(out)
    j.write_text(json.dumps(dict(run.rows[6])) + "\n" + json.dumps(dict(run.rows[7]))
                 + "\n" + '{"point_id": "ch6|se')
    res = mc.monte_carlo("ch6", draws=16, seed=11, scheduler=address, out=out)
    assert res.resumed == 8 and res.computed == 8
    strip = [{k: v for k, v in r.items() if k != "seconds"} for r in res.rows]
    assert strip == [{k: v for k, v in r.items() if k != "seconds"} for r in run.rows]
    again = mc.monte_carlo("ch6", draws=16, seed=11, scheduler=address, out=out)
    assert again.computed == 0 and again.summary == res.summary
    with pytest.raises(InputError, match="^out: expected a table of this Monte Carlo"):
        mc.monte_carlo("ch6", draws=16, seed=12, scheduler=address, out=out)


def test_the_histogram_figure(run, tmp_path):
    path = mc.plot_monte_carlo(run, tmp_path / "figs")
    assert path.name == "monte_carlo_ch6.png" and path.stat().st_size > 5000
    from dataclasses import replace

    failed = replace(run, rows=tuple({**r, "status": "failed"} for r in run.rows))
    with pytest.raises(InputError, match="^result: "):
        mc.plot_monte_carlo(failed, tmp_path)


@pytest.mark.parametrize("kwargs, name", [
    (dict(draws=0), "draws"), (dict(spread=1.0), "spread"), (dict(spread=-0.1), "spread"),
    (dict(tolerance=0.0), "tolerance"), (dict(method="simplex"), "method"),
    (dict(case="beam"), "case"), (dict(seed=-1), "seed")])
def test_bad_input_is_one_line_before_any_cluster(kwargs, name):
    with pytest.raises(InputError) as exc:
        mc.monte_carlo(**{"case": "ch6", **kwargs}, scheduler="tcp://127.0.0.1:1")
    assert str(exc.value).startswith(f"{name}: expected") and "\n" not in str(exc.value)


@pytest.mark.slow
def test_a_separate_scheduler_and_workers_give_the_same_result(run, dask_processes):
    """A 2-worker cluster started as ``dask scheduler`` / ``dask worker`` processes on
    127.0.0.1 (the ``dask_processes`` fixture of ``conftest.py``)."""
    address = dask_processes
    res = mc.monte_carlo("ch6", draws=16, seed=11, scheduler=address)
    assert res.scheduler == address and res.n_failed == 0
    assert res.summary == run.summary
    for a, b in zip(res.rows, run.rows):
        assert {k: v for k, v in a.items() if k != "seconds"} == \
            {k: v for k, v in b.items() if k != "seconds"}
