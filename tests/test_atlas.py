"""The gap atlas (imsc_opt.atlas): its plan, one point, resumable runs on dask, the report,
the best placement, and the refusals."""

from __future__ import annotations

import itertools
import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from refusal import one_line_error

from imsc_opt.atlas.plan import (
    AtlasPlan,
    first_phase,
    point_id,
    regular_force_sets,
    second_phase,
)
from imsc_opt.atlas.point import gap_point, grid_horizon
from imsc_opt.atlas.run import journal_path, read_rows, run_atlas
from imsc_opt.errors import InputError

ROOT = Path(__file__).resolve().parents[1]

#: a small plan for the tests that run points (a few seconds on a local cluster)
TINY = AtlasPlan("tiny", cases=("ch6",), placement_horizons=("case",), placement_limit=4,
                 grid_horizons=2, grid_bound_factors=(1.0,), grid_tags=("report", "best"),
                 disturbance_nodes=(3,), disturbance_dofs=(1,), modes_counts=(),
                 anatomy_stride=0)
#: the tiny plan without anatomy columns (cheapest)
TINY_NO_ANATOMY = replace(TINY, grid_tags=(), anatomy_families=())

NUMBERS = ("T", "kappa1", "T_min_imsc", "J_imsc", "J_global", "J_global_lower", "ratio")


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


# --------------------------------------------------------------------- the plan
@pytest.mark.parametrize("case", ["ch6", "free"])
def test_regular_force_sets_are_every_full_rank_subset(case):
    """Every c-subset of force DOFs is enumerated once; the regular ones are those of full
    rank by an independent rank test: numpy's ``matrix_rank`` of the column-equilibrated
    ``C`` at the documented threshold 1e-9 of its largest singular value (Ch. IV; numpy's
    default threshold, ~1e-15, would count sets that are singular by symmetry and are
    regular only through rounding)."""
    from imsc_opt.actuators import actuator_grid, parse_actuators
    from imsc_opt.sweep.tasks import _case_modes

    structure, modal = _case_modes(case)
    grid = actuator_grid(structure.dof_map)
    force = [n for n in range(grid.size) if grid.triples[n][2] == 1]
    U = modal.shapes[:, :6]
    expect = set()
    for S in itertools.combinations(force, 6):
        C = U[[grid.dofs[n] for n in S], :].T
        C = C / np.linalg.norm(C, axis=0)
        if np.linalg.matrix_rank(C, tol=1e-9 * np.linalg.norm(C, 2)) == 6:
            expect.add(frozenset(grid.triples[n] for n in S))
    got = [frozenset(parse_actuators(a)) for a in regular_force_sets(case, 6)]
    assert len(got) == len(set(got))
    assert set(got) == expect
    assert len(expect) < math.comb(len(force), 6)  # some sets are singular (4.12)


def test_default_plan_meets_the_issue_counts():
    from imsc_opt.atlas.plan import PLANS

    pts = first_phase(PLANS["default"])
    fam = {f: [p for p in pts if p["family"] == f]
           for f in ("placement", "grid", "disturbance", "modes")}
    assert len(pts) + 2 * 5 * 8 * 2 >= 20_000  # with the second phase's best/worst grids
    assert {p["case"] for p in pts} == {"ch6", "free"}
    n6 = len(regular_force_sets("ch6", 6)) + len(regular_force_sets("free", 6))
    assert len(fam["placement"]) == 2 * n6  # every regular set at two bounds
    for case in ("ch6", "free"):
        M = _base_bound(case)
        pl = [p for p in fam["placement"] if p["case"] == case]
        assert {(p["horizon"], p["bound"]) for p in pl} == {("case", M), ("case", M / 2)}
    g = fam["grid"]
    assert len({p["horizon"] for p in g}) >= 8 and len({p["bound"] for p in g}) >= 4
    assert len(fam["disturbance"]) == 2 * 15 * 3
    assert {p["controlled"] for p in fam["modes"]} == set(range(2, 9))
    ids = [point_id(p) for p in pts]
    assert len(set(ids)) == len(ids)


def test_default_plan_anatomy_subset_is_the_documented_one():
    """The anatomy columns (10-50 s a point) run on the subset plan.py documents: the
    report placement's grid at the case's bound and every 5000th placement point."""
    from imsc_opt.atlas.plan import PLANS

    plan = PLANS["default"]
    pts = first_phase(plan)
    an = [p for p in pts if p["anatomy"]]
    grid = [p for p in an if p["family"] == "grid"]
    assert {p["tag"] for p in grid} == {"report"}
    assert len(grid) == 2 * plan.grid_horizons
    for p in grid:
        assert p["bound"] == _base_bound(p["case"])
    for case in plan.cases:
        pl = [p for p in pts if p["family"] == "placement" and p["case"] == case]
        assert [p["anatomy"] for p in pl] == [int(n % 5000 == 0) for n in range(len(pl))]
        assert sorted(p["bound"] for p in pl if p["anatomy"]) == [
            _base_bound(case) / 2, _base_bound(case)]
    assert {p["family"] for p in an} == {"grid", "placement"}
    rows = [{"family": "placement", "case": c, "horizon": "case", "status": "ok",
             "ratio": 1.0 + k, "actuators": a, "bound": _base_bound(c)}
            for c in plan.cases for k, a in enumerate(regular_force_sets(c, 6)[:2])]
    second = second_phase(plan, rows)
    assert second and not any(p["anatomy"] for p in second)


def _base_bound(case):
    from imsc_opt.cases import load_case

    return float(load_case(case).bounds(1)[0])


def test_point_id_is_stable_and_sensitive():
    p = first_phase(TINY)[0]
    assert point_id(dict(reversed(list(p.items())))) == point_id(p)
    assert point_id({**p, "bound": p["bound"] * (1 + 1e-15)}) != point_id(p)


def test_grid_horizons_are_log_spaced_from_the_minimum_time_to_20_s():
    T = [grid_horizon(f"grid:{k}/8", 0.5) for k in range(8)]
    assert T[0] == pytest.approx(1.01 * 0.5, rel=1e-14) and T[-1] == pytest.approx(20.0)
    r = np.diff(np.log(T))
    assert np.allclose(r, r[0])
    for bad in ("grid:8/8", "grid:x", "grid:1/1"):
        with pytest.raises(InputError):
            grid_horizon(bad, 0.5)
    with pytest.raises(InputError, match="first horizon"):
        grid_horizon("grid:0/8", 30.0)


def test_second_phase_picks_the_best_and_worst_ratio():
    """... among the placements at the case's horizon and bound (a better ratio at
    another bound is another design point)."""
    M = _base_bound("ch6")
    sets = regular_force_sets("ch6", 6)
    rows = [{"family": "placement", "case": "ch6", "horizon": "case", "status": "ok",
             "actuators": a, "ratio": r, "bound": M}
            for a, r in zip(sets[:3], (3.0, 1.5, 9.0))]
    rows.append({**rows[0], "actuators": sets[3], "ratio": 1.1, "bound": M / 2})
    pts = second_phase(TINY, rows)
    assert {p["tag"] for p in pts} == {"best"}
    assert {p["actuators"] for p in pts} == {rows[1]["actuators"]}
    worst = second_phase(replace(TINY, grid_tags=("worst",)), rows)
    assert {p["actuators"] for p in worst} == {rows[2]["actuators"]}


def test_second_phase_breaks_a_tie_of_mirror_images_by_name_not_by_rounding():
    """Mirror-image placements have the same ratio up to rounding (~1e-12 in the atlas);
    a tie within the certification width (1e-6 relative) goes to the least actuator
    string whichever of the two rounding favours; 3e-6 apart is not a tie."""
    # the worst ch6 placement of the committed atlas and its mirror image (x -> -x)
    a = "-1,-1,1;-2,0,1;0,0,1;-1,1,1;0,1,1;1,1,1"
    b = "1,-1,1;0,0,1;2,0,1;-1,1,1;0,1,1;1,1,1"
    other = regular_force_sets("ch6", 6)[5]
    row = {"family": "placement", "case": "ch6", "horizon": "case", "status": "ok",
           "bound": _base_bound("ch6")}

    def pick(tag, rows):
        pts = second_phase(replace(TINY, grid_tags=(tag,)), rows)
        [got] = {p["actuators"] for p in pts}
        return got

    for base in (2.0, 365.0):          # the tied pair best, then worst
        for eps in (1e-12, -1e-12, 5e-7, -5e-7):
            rows = [{**row, "actuators": b, "ratio": base},
                    {**row, "actuators": a, "ratio": base * (1 + eps)},
                    {**row, "actuators": other, "ratio": 100.0}]
            assert pick("best" if base < 100 else "worst", rows) == a, (base, eps)
        rows = [{**row, "actuators": b, "ratio": base},
                {**row, "actuators": a, "ratio": base * (1 + 3e-6)},
                {**row, "actuators": other, "ratio": 100.0}]
        assert pick("best" if base < 100 else "worst", rows) == (b if base < 100 else a)
    with pytest.raises(InputError, match="tag"):
        from imsc_opt.atlas.plan import extreme_placement

        extreme_placement(rows, "median")


# --------------------------------------------------------------------- one point
def test_gap_point_of_the_report_placement_is_the_gap_command():
    from imsc_opt.gap import optimality_gap

    p = next(p for p in first_phase(TINY_NO_ANATOMY) if p["family"] == "disturbance")
    p = {**p, "impulse_node": 8}
    out = gap_point(p)
    g = optimality_gap("ch6", with_lqr=False, residual_modes=False, method="lp", anatomy=False)
    assert out["T"] == g.horizon
    assert out["J_imsc"] == pytest.approx(g.J_imsc, rel=1e-12)
    # both certified: the intervals overlap
    assert out["J_global_lower"] <= g.J_global * (1 + 1e-12)
    assert g.J_global_lower <= out["J_global"] * (1 + 1e-12)
    from imsc_opt.control_setup import control_setup

    C = control_setup("ch6").C
    assert out["kappa1"] == pytest.approx(np.linalg.cond(C, 1), rel=1e-10)
    # the ratio is the gap command's price of the decomposition: both global optima are
    # certified to a relative width of 1e-6, so the two ratios agree to 2e-6
    assert out["ratio"] == pytest.approx(g.J_imsc / g.J_global, rel=2e-6)
    assert out["ratio"] >= 1 - 1e-6     # IMSC's plan is feasible for the coupled problem


def test_gap_point_without_an_imsc_plan_keeps_the_global_optimum():
    p = {**first_phase(TINY_NO_ANATOMY)[0]}
    from imsc_opt.atlas.point import _setup, imsc_minimum_time

    t = imsc_minimum_time(_setup(p), np.full(6, p["bound"]))
    p["horizon"] = repr(0.9 * t)
    try:
        out = gap_point(p)
    except InputError as exc:  # below the global minimum time as well
        assert "horizon" in str(exc) or "infeasible" in str(exc)
        return
    assert out["J_imsc"] is None and out["ratio"] is None
    assert "below IMSC's minimum time" in out["imsc_note"]
    assert out["J_global_lower"] <= out["J_global"]


def test_placement_at_the_case_horizon_is_not_raised_to_imsc_minimum_time():
    """A placement whose IMSC minimum time is ~800 s (five actuators on the ch6 middle
    row) is evaluated at the case's 5 s: no IMSC plan there, while the coupled problem
    has a certified optimum (the "no plan" map).  Before, the horizon was raised to
    IMSC's minimum time and the point failed (over 1,000 periods of the fastest mode)."""
    p = {**first_phase(TINY_NO_ANATOMY)[0],
         "actuators": "-2,-1,1;2,-1,1;-2,0,1;-1,0,1;0,0,1;1,0,1", "horizon": "case"}
    out = gap_point(p)
    assert out["T"] == 5.0
    assert out["T_min_imsc"] > 100.0
    assert out["J_imsc"] is None and out["ratio"] is None
    assert "below IMSC's minimum time" in out["imsc_note"]
    assert 0 < out["J_global_lower"] <= out["J_global"] <= out["J_global_lower"] * (1 + 1e-6)


#: the free lattice with the report's placement, M = 100, impulse at node 8 DOF 1: its
#: elastic mode 6 is excited only by rounding (4.6e-13 of the control's length)
FREE_REPORT = {"case": "free", "family": "grid", "tag": "report",
               "actuators": "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1", "controlled": 6,
               "bound": 100.0, "impulse_node": 8, "impulse_dof": 1, "anatomy": 0}


def test_free_lattice_short_horizons_give_audited_imsc_plans():
    """The grid horizons 1/8 and 2/8 of this point (log-spaced from 1.01 times the
    certified global minimum time 0.01207 s; 0/8, 0.0122 s, is below IMSC's own minimum
    time 0.0212 s, a row without an IMSC plan): the IMSC design passes its audit.  Mode
    6's cut strokes once missed rest by 1.9e-3 (1/8) and 5e-4 (2/8) of its amplitude and
    the audit refused the design.  At 2/8 the point is complete: IMSC spends at least the
    certified global optimum."""
    from imsc_opt.atlas.point import _imsc, _setup, imsc_minimum_time
    from imsc_opt.minfuel.audit import TERMINAL_TOL, audit_design

    setup = _setup(FREE_REPORT)
    M = np.full(6, 100.0)
    assert 0.0122 < imsc_minimum_time(setup, M) < 0.0351
    for T in (0.035101074291108085, 0.10106606102436073):   # grid:1/8, grid:2/8
        d = _imsc(setup, M, T)                               # audited, or raises
        a = audit_design(d)
        assert a.modes[5].terminal_error_relative <= 1e-3 * TERMINAL_TOL
        assert d.fuel >= a.fuel_lower_bound > 0
    out = gap_point({**FREE_REPORT, "horizon": repr(0.10106606102436073)})
    assert out["imsc_note"] == "" and out["J_imsc"] is not None
    assert out["J_global_lower"] <= out["J_global"] <= out["J_imsc"]


# --------------------------------------------------------------------- runs
@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("atlas") / "tiny.parquet"
    seen = []
    res = run_atlas(TINY_NO_ANATOMY, out, progress=lambda d, n, f, r: seen.append((d, n)))
    return out, res, seen


def test_run_writes_every_point_and_shows_progress(tiny_run):
    out, res, seen = tiny_run
    assert out.exists() and not journal_path(out).exists()
    assert len(res.rows) == len(first_phase(TINY_NO_ANATOMY)) and res.computed == len(res.rows)
    assert seen[-1][0] == seen[-1][1] == len(res.rows)
    for r in res.rows:
        assert r["status"] == "ok", r["error"]
        assert r["J_global_lower"] <= r["J_global"] * (1 + 1e-12)
    back = read_rows(out)
    assert _strip(back) == _strip(res.rows)


def test_a_killed_run_resumes_without_redoing_finished_points(tiny_run, tmp_path):
    _, full, _ = tiny_run
    out = tmp_path / "resumed.parquet"
    done = list(full.rows[: len(full.rows) // 2])
    # what a kill leaves: the journal of the finished points and a half-written line
    journal_path(out).write_text("".join(json.dumps(r) + "\n" for r in done) + '{"point_',
                                 encoding="utf-8")
    res = run_atlas(TINY_NO_ANATOMY, out)
    assert res.resumed == len(done) and res.computed == len(full.rows) - len(done)
    assert _strip(res.rows) == _strip(full.rows)
    again = run_atlas(TINY_NO_ANATOMY, out)  # finished: nothing recomputed
    assert again.computed == 0 and again.resumed == len(full.rows)


def test_rows_of_an_older_point_version_are_recomputed(tiny_run, tmp_path, monkeypatch):
    """A table whose ids were made under another :data:`POINT_VERSION` (the same
    parameters meaning another problem, e.g. the placements' horizon raised to IMSC's
    minimum time) resumes nothing: every point is computed again."""
    import imsc_opt.atlas.plan as plan_mod

    _, full, _ = tiny_run
    out = tmp_path / "old.parquet"
    monkeypatch.setattr(plan_mod, "POINT_VERSION", plan_mod.POINT_VERSION - 1)
    old_ids = {point_id(p) for p in first_phase(TINY_NO_ANATOMY)}
    journal_path(out).write_text("".join(
        json.dumps({**r, "point_id": point_id({k: r[k] for k in first_phase(
            TINY_NO_ANATOMY)[0]})}) + "\n" for r in full.rows), encoding="utf-8")
    monkeypatch.undo()
    assert not old_ids & {point_id(p) for p in first_phase(TINY_NO_ANATOMY)}
    res = run_atlas(TINY_NO_ANATOMY, out)
    assert res.resumed == 0 and res.computed == len(full.rows)


def test_a_failed_point_is_a_row_with_its_error(tmp_path):
    plan = replace(TINY_NO_ANATOMY, placement_horizons=("1e-9",), placement_limit=2,
                   disturbance_nodes=())
    res = run_atlas(plan, tmp_path / "f.csv")
    assert res.n_failed == len(res.rows) > 0
    for r in res.rows:
        assert r["status"] == "failed" and r["error"] and r["J_global"] is None


@pytest.mark.slow
def test_separate_scheduler_and_worker_processes_give_identical_numbers(tiny_run,
                                                                         dask_processes):
    """A 2-worker cluster started as ``dask scheduler`` / ``dask worker`` processes (the
    ``dask_processes`` fixture of ``conftest.py``)."""
    _, local, _ = tiny_run
    res = run_atlas(TINY_NO_ANATOMY, None, scheduler=dask_processes)
    assert _strip(res.rows) == _strip(local.rows)


# --------------------------------------------------------------------- report
def test_report_states_what_the_table_says(tiny_run, tmp_path):
    from imsc_opt.atlas.summary import summarise, write_report

    _, res, _ = tiny_run
    s = summarise(res.rows)
    ratios = [r["ratio"] for r in res.rows if r["ratio"] is not None]
    assert s["with_ratio"] == len(ratios)
    assert s["ratio_median"] == pytest.approx(float(np.median(ratios)))
    assert s["fraction_within_10pct"] == pytest.approx(np.mean(np.array(ratios) <= 1.1))
    md = write_report(res.rows, tmp_path / "gap_atlas.md", plan="tiny").read_text()
    assert f"{len(res.rows)} points" in md and "Ten worst designs" in md
    for name in ("histogram", "kappa1", "horizon"):
        assert (tmp_path / f"gap_atlas_{name}.png").stat().st_size > 1000
    worst = max(res.rows, key=lambda r: r["ratio"] or 0)
    assert f"{worst['ratio']:.4f}" in md


def test_html_report_section_says_the_same_as_the_markdown(tiny_run, tmp_path):
    """The ``atlas`` section of ``imsc-opt report``: the summary's sentences, the figures
    and the best / worst tables, from the table given; unavailable, with the command
    that makes a table, without one."""
    from types import SimpleNamespace

    from imsc_opt.atlas.summary import summarise
    from imsc_opt.report.document import Figure, Table, Unavailable
    from imsc_opt.report.sections.atlas import atlas_section

    out, res, _ = tiny_run
    sec = atlas_section(SimpleNamespace(atlas_table=out))
    text = [b for b in sec.body if isinstance(b, str)]
    for line in summarise(res.rows)["lines"]:
        assert line in text
    assert {b.slug for b in sec.body if isinstance(b, Figure)} >= {
        "atlas-histogram", "atlas-kappa1", "atlas-horizon"}
    tables = [b for b in sec.body if isinstance(b, Table)]
    worst = max(res.rows, key=lambda r: r["ratio"] or 0)
    assert tables[-1].rows[0][0] == f"{worst['ratio']:.4f}"
    with pytest.raises(Unavailable, match="imsc-opt report --atlas"):
        atlas_section(SimpleNamespace(atlas_table=None))


@pytest.mark.parametrize("make", [lambda p: None, lambda p: p.write_text("a,b\n1,2\n")])
def test_report_refuses_a_missing_or_foreign_atlas_table(make, capsys, tmp_path):
    table = tmp_path / "atlas.csv"
    make(table)
    one_line_error(capsys, ["report", "--out", str(tmp_path / "r"), "--atlas", str(table)],
                   "--atlas", seconds=10)


# --------------------------------------------------------------------- refusals
@pytest.mark.parametrize("argv, name", [
    (["atlas", "--plan", "huge"], "--plan"),
    (["atlas", "--out", "atlas.txt"], "--out"),
    (["atlas", "--report", "r.html"], "--report"),
    (["atlas", "beam", "--plan", "quick"], "CASE"),
    (["atlas", "nope", "--plan", "quick"], "CASE"),
    (["place", "--objective", "speed"], "--objective"),
    (["place", "--disturbance", "8-1"], "--disturbance"),
    (["place", "--disturbance", "8/7"], "--disturbance"),
    (["place", "beam"], "CASE"),
])
def test_bad_atlas_and_place_inputs_are_one_line_refusals(argv, name, capsys, tmp_path,
                                                         monkeypatch):
    monkeypatch.chdir(tmp_path)
    one_line_error(capsys, argv, name, seconds=10)


def test_resuming_a_foreign_table_is_refused(tmp_path):
    out = tmp_path / "other.csv"
    out.write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(InputError, match="point_id"):
        run_atlas(TINY_NO_ANATOMY, out)


# --------------------------------------------------------------------- placement
def _ch6_with(tmp_path_factory, c: int, actuators: str) -> str:
    """A case file: Ch. VI with ``c`` controlled modes and ``actuators``."""
    path = tmp_path_factory.mktemp("case") / f"ch6c{c}.toml"
    path.write_text(f'base = "ch6"\nname = "ch6c{c}"\n[modes]\ncontrolled = {c}\n'
                    f'[actuators]\nset = "{actuators}"\n', encoding="utf-8")
    return str(path)


@pytest.fixture(scope="module")
def small_case(tmp_path_factory):
    """Ch. VI with two controlled modes and two actuators (105 candidate sets)."""
    return _ch6_with(tmp_path_factory, 2, "-2,-1,1;2,1,1")


def test_place_exhaustive_imsc_is_the_minimum_over_every_set(small_case):
    from imsc_opt.atlas.place import best_placement, placement_point
    from imsc_opt.atlas.plan import _base

    r = best_placement(small_case, "imsc")
    assert r.method == "exhaustive" and r.proven_optimal
    assert r.n_sets == len(regular_force_sets(small_case, 2))
    base = {**_base(small_case), "horizon": 5.0, "objective": "imsc", "steps": 1000}
    # spot-check: the best and the report's values are the closed forms of those sets
    for a, v in ((r.actuators, r.value), (r.report_actuators, r.report_value)):
        assert placement_point({**base, "actuators": a})["value"] == pytest.approx(v)
    assert r.value <= r.report_value and r.saving == pytest.approx(1 - r.value /
                                                                   r.report_value)
    vals = [v for _, v, _ in r.ranking]
    assert vals == sorted(vals) and vals[0] == r.value
    # the local search finds the exhaustive optimum here
    loc = best_placement(small_case, "imsc", search="local")
    assert loc.method == "local search" and not loc.proven_optimal
    assert loc.value == pytest.approx(r.value, rel=1e-12)
    assert loc.n_evaluations < r.n_evaluations


def test_place_tmin_objective_is_a_certified_minimum_time_interval(small_case):
    """One set's ``tmin`` objective: a feasible horizon (a corrected control at rest) and
    a Farkas-proven infeasible one below it, tight to the LP grid.  (An import error made
    every ``tmin`` evaluation a failed row before.)"""
    from imsc_opt.atlas.place import placement_point
    from imsc_opt.atlas.plan import _base

    base = {**_base(small_case), "horizon": 5.0, "objective": "tmin", "steps": 200}
    r = placement_point(base)
    assert r["note"] == ""
    assert 0 < r["lower"] <= r["value"] <= r["lower"] * 1.01


def test_place_tmin_survives_the_simplex_numerical_trouble_near_impulsive_times():
    """A ch6 set whose minimum time is ~0.013 s (near-impulsive at 100 lbf): HiGHS'
    dual simplex ended the scaled feasibility LP with status 4 and the
    evaluation failed; the interior-point retry solves it, and the interval is still
    proven (corrected control above, Farkas vector below)."""
    from imsc_opt.atlas.place import placement_point
    from imsc_opt.atlas.plan import _base

    base = {**_base("ch6"), "actuators": "-2,-1,1;0,-1,1;2,-1,1;-2,0,1;0,1,1;2,1,1",
            "horizon": 5.0, "objective": "tmin", "steps": 200}
    r = placement_point(base)
    assert r["note"] == ""
    assert 0.0125 < r["lower"] <= r["value"] <= r["lower"] * 1.001


# the exhaustive tmin search with proven pruning: on Ch. VI with one controlled mode and
# one actuator (15 sets, ~0.3 s a full evaluation), in this process (monkeypatches reach
# the tasks) on a one-thread dask client
@pytest.fixture(scope="module")
def one_mode_case(tmp_path_factory):
    return _ch6_with(tmp_path_factory, 1, "-2,-1,1")


@pytest.fixture(scope="module")
def inprocess_client():
    from distributed import Client

    with Client(processes=False, n_workers=1, threads_per_worker=1,
                dashboard_address=None) as client:
        yield client


@pytest.fixture(scope="module")
def tmin_search(one_mode_case, inprocess_client):
    from imsc_opt.atlas.place import best_placement

    return best_placement(one_mode_case, "tmin", scheduler=inprocess_client)


def _tmin_base(case):
    from imsc_opt.atlas.place import TMIN_STEPS
    from imsc_opt.atlas.plan import _base

    return {**_base(case), "horizon": 5.0, "objective": "tmin", "steps": TMIN_STEPS}


def test_place_tmin_pruned_search_equals_every_set_fully_evaluated(one_mode_case,
                                                                   tmin_search):
    from imsc_opt.atlas.place import placement_point

    r = tmin_search
    sets = regular_force_sets(one_mode_case, 1)
    base = _tmin_base(one_mode_case)
    full = {s: placement_point({**base, "actuators": s}) for s in sets}
    best = min(sets, key=lambda s: (full[s]["value"], s))
    assert r.method == "exhaustive" and r.proven_optimal and r.not_proven == ""
    assert r.actuators == best
    assert r.value == full[best]["value"] and r.lower == full[best]["lower"]
    # it pruned (fewer full evaluations) and accounted for every set
    assert r.n_pruned > 0 and r.n_fully_evaluated < len(sets)
    assert r.n_pruned + r.n_fully_evaluated == r.n_sets == len(sets)
    # a pruned set's minimum time is above its proof's horizon, itself >= the best value
    for s, _, T, phi in r.proofs:
        assert full[s]["lower"] > T >= r.value and phi > 0
    # the winner is proven: every other set's proven lower bound is >= its value
    assert all(full[s]["lower"] >= r.value for s in sets if s != best)


def test_place_tmin_pruned_sets_have_a_farkas_certificate_at_the_incumbent(one_mode_case,
                                                                           tmin_search):
    """Each proof rechecked without the search: the scaled feasibility LP's multiplier
    at the recorded horizon, evaluated by farkas_certificate."""
    from imsc_opt.anatomy.min_time import FARKAS_STEPS, farkas_certificate
    from imsc_opt.atlas.point import _setup
    from imsc_opt.optimum import global_problem
    from imsc_opt.optimum.box_lp import scaled_feasibility_lp

    r = tmin_search
    stars = {t for t, _, _ in r.rounds}
    assert r.proofs
    for s, imp, T, phi in r.proofs:
        assert T in stars               # pruned at an incumbent's proven-feasible time
        n, d = (int(x) for x in imp.split("/"))
        setup = _setup({**_tmin_base(one_mode_case), "actuators": s, "impulse_node": n,
                        "impulse_dof": d})
        p = global_problem(setup, np.full(setup.c, 100.0), 5.0).with_horizon(T)
        _, nu = scaled_feasibility_lp(p, FARKAS_STEPS)
        fk = farkas_certificate(p, nu)
        assert fk.proven and fk.T == T
        assert fk.phi0_lower == pytest.approx(phi, rel=1e-9)


def test_place_tmin_pruning_failure_falls_back_to_full_evaluation(one_mode_case,
                                                                  inprocess_client,
                                                                  tmin_search,
                                                                  monkeypatch):
    from imsc_opt.atlas import place
    from imsc_opt.errors import SolverError

    def fail(problem, at):
        raise SolverError("scipy/highs-ds status 4: numerical trouble (test)")

    monkeypatch.setattr(place, "_pruning_proof", fail)
    r = place.best_placement(one_mode_case, "tmin", scheduler=inprocess_client)
    assert r.n_pruned == 0 and r.proofs == ()
    assert r.n_fully_evaluated == r.n_sets
    assert 0 < r.n_prune_failed < r.n_sets          # every set but the seeds
    assert r.actuators == tmin_search.actuators and r.value == tmin_search.value
    assert r.proven_optimal                         # a failed pruning LP costs time only


def test_place_tmin_failed_full_evaluation_is_not_proven_optimal(one_mode_case,
                                                                 inprocess_client,
                                                                 monkeypatch):
    from imsc_opt.anatomy import min_time
    from imsc_opt.atlas import place
    from imsc_opt.errors import SolverError

    calls = []
    real = min_time.global_minimum_time

    def second_fails(*args, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise SolverError("no exactly corrected control (test)")
        return real(*args, **kw)

    monkeypatch.setattr(min_time, "global_minimum_time", second_fails)
    r = place.best_placement(one_mode_case, "tmin", scheduler=inprocess_client)
    assert not r.proven_optimal
    assert "1 evaluation(s) failed" in r.not_proven and "no exactly corrected" in r.not_proven


def test_report_draws_the_ratio_against_c_when_the_rows_have_several_c(tmp_path):
    """The box plot by ``c`` (the default plan's ``modes`` family); matplotlib >= 3.11 has
    no ``labels`` keyword there, and the figure raised before."""
    from imsc_opt.atlas.summary import write_report

    rows = [{"status": "ok", "family": "modes", "case": "ch6", "controlled": c,
             "bound": 100.0, "T": 5.0, "impulse_node": 8, "impulse_dof": 1,
             "actuators": "a", "kappa1": 2.0 + k, "J_imsc": 1.5 * c + k, "J_global": 1.0,
             "J_global_lower": 1.0, "ratio": 1.5 * c + k, "T_min_imsc": 0.1}
            for c in (2, 3) for k in range(3)]
    path = write_report(rows, tmp_path / "atlas.md")
    assert (tmp_path / "atlas_modes.png").stat().st_size > 0
    text = path.read_text()
    assert "c=2: 4 (3)" in text and "c=3: 5.5 (3)" in text


# ------------------------------------------------- the grids' shared minimum times
def _grid_plan(case):
    return AtlasPlan("grid-prereq", cases=(case,), placement_horizons=("case",),
                     placement_limit=1, grid_horizons=3, grid_bound_factors=(1.0, 2.0),
                     grid_tags=("report",), disturbance_nodes=(), modes_counts=(),
                     anatomy_stride=0, anatomy_families=())


def test_each_grid_design_minimum_time_is_one_task_its_points_share(one_mode_case,
                                                                     inprocess_client):
    """One ``grid_minimum_time`` task per (design, bound), not one per worker: every grid
    row's horizons are the log grid from 1.01 times that task's certified minimum time."""
    res = run_atlas(_grid_plan(one_mode_case), None, scheduler=inprocess_client)
    assert res.n_failed == 0
    grid = [r for r in res.rows if r["family"] == "grid"]
    assert len(grid) == 6 and len(res.prerequisites) == 2
    by_bound = {}
    for pre in res.prerequisites:
        assert pre["task"] == "grid_minimum_time" and pre["status"] == "ok"
        assert 0 < pre["T_min_global_lower"] <= pre["T_min_global"]
        assert pre["seconds"] > 0
        by_bound[pre["bound"]] = pre["T_min_global"]
    assert sorted(by_bound) == sorted({r["bound"] for r in grid})
    for r in grid:
        assert r["T"] == grid_horizon(r["horizon"], by_bound[r["bound"]])
    # the same value a point computes for itself without the prerequisite
    alone = gap_point({k: grid[0][k] for k in first_phase(_grid_plan(one_mode_case))[0]})
    assert alone["T"] == grid[0]["T"]


def test_a_failed_grid_minimum_time_fails_its_points_with_the_reason(
        one_mode_case, inprocess_client, monkeypatch):
    from imsc_opt.sweep import TASKS

    def broken(params):
        raise InputError("bound", "a bound the test accepts", params["bound"])

    monkeypatch.setitem(TASKS, "grid_minimum_time",
                        replace(TASKS["grid_minimum_time"], func=broken))
    res = run_atlas(_grid_plan(one_mode_case), None, scheduler=inprocess_client)
    grid = [r for r in res.rows if r["family"] == "grid"]
    assert grid and all(r["status"] == "failed" for r in grid)
    for r in grid:
        assert "global minimum time" in r["error"] and "a bound the test accepts" in r[
            "error"]
    assert all(r["status"] == "ok" for r in res.rows if r["family"] != "grid")
    assert [p["status"] for p in res.prerequisites] == ["failed", "failed"]


def test_the_second_phase_starts_once_its_placements_are_in(one_mode_case,
                                                             inprocess_client, monkeypatch):
    """The best placement's grid is planned as soon as every placement at the case's
    horizon and bound has a row, beside the rest of the first phase (not after it), and
    the run's rows are the same as a plan-ordered run's: every point once, plan order."""
    import imsc_opt.atlas.run as run_mod

    plan = replace(_grid_plan(one_mode_case), placement_limit=4, grid_horizons=2,
                   grid_bound_factors=(1.0,), grid_tags=("report", "best"),
                   disturbance_nodes=(3,))
    planned_with = []
    real = run_mod.second_phase

    def spy(p, rows):
        planned_with.append(len(rows))
        return real(p, rows)

    monkeypatch.setattr(run_mod, "second_phase", spy)
    seen = []
    res = run_atlas(plan, None, scheduler=inprocess_client,
                    progress=lambda d, n, f, r: seen.append((d, n)))
    first = first_phase(plan)
    assert res.n_failed == 0
    assert 4 <= planned_with[0] < len(first)        # before the first phase ended
    best = [r for r in res.rows if r["tag"] == "best"]
    assert len(best) == 2 and len(res.rows) == len(first) + 2
    placements = [r for r in res.rows if r["family"] == "placement"]
    # the best ratio up to the certification width; among placements that close to it
    # (mirror images), the least actuator string
    low = min(r["ratio"] for r in placements)
    pick = next(r for r in placements if r["actuators"] == best[0]["actuators"])
    assert pick["ratio"] <= low * (1 + 1e-6)
    assert not [r for r in placements if r["ratio"] <= low * (1 + 1e-6)
                and r["actuators"] < pick["actuators"]]
    assert [r["point_id"] for r in res.rows[:len(first)]] == [point_id(p) for p in first]
    assert seen[-1][0] == seen[-1][1] == len(res.rows)
    assert [d for d, _ in seen] == list(range(1, len(res.rows) + 1))


def test_an_impulse_the_controlled_modes_do_not_feel_has_no_ratio(one_mode_case):
    """A moment at node 3 does not excite the one controlled mode: both fuels are 0, the
    row has no ratio (0 / 0) and says why, instead of a ZeroDivisionError."""
    p = {**first_phase(_grid_plan(one_mode_case))[0], "family": "disturbance",
         "impulse_node": 3, "impulse_dof": 3}
    out = gap_point(p)
    assert out["J_global"] == 0.0 and out["J_imsc"] == 0.0 and out["ratio"] is None
    assert "no ratio" in out["imsc_note"] and "does not excite" in out["imsc_note"]


def test_a_point_posing_another_points_problem_is_computed_once(one_mode_case,
                                                                 inprocess_client,
                                                                 monkeypatch):
    """The ``modes`` family's sets at the case's ``c`` are ``placement`` points: one
    task, and the twin's row a copy with its own labels and ``seconds`` 0."""
    import imsc_opt.sweep as sweep_mod

    plan = replace(_grid_plan(one_mode_case), placement_limit=4, grid_tags=(),
                   modes_counts=(1,), modes_limit=2)
    sizes = []
    real = sweep_mod.run_sweep

    def spy(spec, **kw):
        sizes.append(len(spec.points))
        return real(spec, **kw)

    monkeypatch.setattr(sweep_mod, "run_sweep", spy)
    res = run_atlas(plan, None, scheduler=inprocess_client)
    modes = [r for r in res.rows if r["family"] == "modes"]
    place = {r["actuators"]: r for r in res.rows if r["family"] == "placement"}
    assert len(modes) == 2 and len(res.rows) == len(first_phase(plan)) == 4 * 2 + 2
    assert sizes == [8]                     # the placements, at two bounds
    place = {r["actuators"]: r for r in res.rows if r["family"] == "placement"
             and r["bound"] == modes[0]["bound"]}
    for r in modes:
        twin = place[r["actuators"]]
        assert r["seconds"] == 0.0 and twin["seconds"] > 0 and r["status"] == "ok"
        assert {k: v for k, v in r.items() if k not in ("family", "point_id", "seconds")} \
            == {k: v for k, v in twin.items() if k not in ("family", "point_id", "seconds")}
        assert r["point_id"] != twin["point_id"]


# --------------------------------------------------------------------- files
def _committed_rows(n=40):
    """Rows of the committed default-plan table (another run than the tiny plan's)."""
    return read_rows(ROOT / "reports" / "gap_atlas.parquet")[:n]


def test_report_does_not_overwrite_figures_it_did_not_write(tmp_path, capsys):
    """``--report rep/notes.md`` writes ``notes_<figure>.png`` beside it: a file of that
    name that an earlier atlas report there did not write is refused before any work
    (it was overwritten); the report's own figures are replaced, stale ones removed."""
    from imsc_opt.atlas.summary import figure_names, write_report

    rep = tmp_path / "rep"
    rep.mkdir()
    mine = rep / "notes_histogram.png"
    mine.write_bytes(b"the user's own figure")
    one_line_error(capsys, ["atlas", "--plan", "quick", "--out", str(tmp_path / "a.csv"),
                            "--report", str(rep / "notes.md")],
                   "--report: expected a report name whose figures", "notes_histogram.png",
                   seconds=5)
    with pytest.raises(InputError, match="notes_histogram.png"):
        write_report(_committed_rows(), rep / "notes.md")
    assert mine.read_bytes() == b"the user's own figure"
    assert not (rep / "notes.md").exists()
    # its own figures: written, then replaced by the next report at the same path
    rows = _committed_rows()
    write_report(rows, rep / "own.md")
    written = {n for n in figure_names(rep / "own.md") if (rep / n).exists()}
    assert written and "own_histogram.png" in written
    stale = rep / "own_no_plan.png"  # as if an earlier report had this figure too
    stale.write_bytes(b"x")
    md = (rep / "own.md").read_text()
    (rep / "own.md").write_text(md + "\n![old](own_no_plan.png)\n")
    write_report(rows, rep / "own.md")
    if "](own_no_plan.png)" in (rep / "own.md").read_text():  # drawn again: replaced
        assert stale.read_bytes().startswith(b"\x89PNG")
    else:  # no longer drawn: removed
        assert not stale.exists()


def test_resume_refuses_a_table_of_another_run(tmp_path, capsys):
    """Rows of another plan in the output were dropped from the table written at the end
    without a word; now the output is refused before a cluster starts."""
    out = tmp_path / "mixed.parquet"
    journal_path(out).write_text("".join(json.dumps(r) + "\n" for r in _committed_rows(3)),
                                 encoding="utf-8")
    t0 = time.perf_counter()
    with pytest.raises(InputError, match=r"^out: expected a table of this plan's points.*"
                                         r"3 rows of another run"):
        run_atlas(TINY_NO_ANATOMY, out)
    assert time.perf_counter() - t0 < 30  # no cluster, no point computed
    assert len(journal_path(out).read_text().splitlines()) == 3  # nothing dropped
    one_line_error(capsys, ["atlas", "--plan", "quick", "--out", str(out)],
                   "--out: expected a table of this plan's points", seconds=30)


@pytest.mark.parametrize("bad", ["garbage", "5", '{"status": "ok"}', "\udcff"])
def test_a_corrupt_journal_line_is_refused(tmp_path, bad):
    """Only a last line cut by a kill is ignored; a line that is not a row (in the
    middle, or complete) is refused naming the journal and the line (it was a
    traceback: AttributeError on a JSON number, UnicodeDecodeError on bytes)."""
    out = tmp_path / "t.parquet"
    row = json.dumps(_committed_rows(1)[0])
    data = (row + "\n" + bad + "\n" + row + "\n").encode("utf-8", "surrogateescape")
    journal_path(out).write_bytes(data)
    with pytest.raises(InputError) as exc:
        read_rows(out)
    msg = str(exc.value)
    assert msg.startswith(str(journal_path(out))) and "one JSON object with a point_id" \
        in msg and "\n" not in msg
    if bad != "\udcff":
        assert "line 2" in msg
    # the cut last line of a kill: ignored
    journal_path(out).write_text(row + "\n" + row[:30], encoding="utf-8")
    assert len(read_rows(out)) == 1


@pytest.mark.parametrize("cmd", ["place", "atlas"])
def test_a_45_node_lattice_is_refused_before_its_subsets(tmp_path, capsys, cmd):
    """C(45, 6) = 8,145,060 subsets to test (and then to search) started without an
    estimate; now the count is refused against the work limit, at once."""
    case = tmp_path / "l45.toml"
    case.write_text('base = "ch6"\nname = "l45"\n[structure]\nn_a = 8\nn_b = 4\n')
    argv = [cmd, str(case)] + (["--out", str(tmp_path / "a.csv")] if cmd == "atlas" else [])
    one_line_error(capsys, argv, "CASE: expected at most 200,000 actuator subsets",
                   "8,145,060 actuator subsets (C(45, 6) sets of force nodes)", seconds=15)
