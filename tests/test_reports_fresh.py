"""The committed reports under ``reports/`` are not stale, and not edited by hand.

Every report records the command that made it; it must be the command of
``verification/regenerate_reports.py``, which regenerates every file under ``reports/``
(but the hand-written errata).  Then:

* ``reports/gap.md`` is compared number by number with a fresh run of its generator
  (the rules of ``tests/report_numbers.py``; the ch6 report likewise, in
  ``tests/test_campaign.py``, which reuses that module's campaign run);
* ``reports/verification_minfuel.md`` and ``reports/conjecture.md`` (7 and 9 minutes to
  regenerate: LPs over 200 random states, 8 million asymmetric actuator sets) by the
  numbers that can be recomputed cheaply (closed-form fuels, the symmetric survey);
* the slow reports against what they were computed from: ``reports/gap_atlas.md`` from
  its Parquet table, the robustness and growth tables from their own counts and times;
* the atlas guide page's remark on the ratios just below 1 against the atlas table (the
  pages include the reports themselves, word for word, at build time).

After a change: ``python verification/regenerate_reports.py`` (``--all`` for the slow
ones, or a NAME of ``--list``).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "verification"))
import regenerate_reports  # noqa: E402

sys.path.pop(0)
REPORTS = regenerate_reports.REPORTS


def _text(name: str) -> str:
    return (ROOT / REPORTS[name].text).read_text(encoding="utf-8")


def _table_rows(text: str, first_cell: str) -> list[list[str]]:
    """Cells of every Markdown table row whose first cell is ``first_cell``."""
    out = []
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if cells and cells[0] == first_cell:
                out.append(cells)
    return out


@pytest.mark.parametrize("name", sorted(REPORTS))
def test_report_records_the_regeneration_command(name):
    """The report exists and names, as its generator, the command of
    ``regenerate_reports.REPORTS`` (whitespace-normalised: a command may wrap)."""
    text = " ".join(_text(name).split())
    assert REPORTS[name].command in text, (name, REPORTS[name].command)


def test_every_file_under_reports_is_regenerated_by_the_one_command():
    """Each file under ``reports/`` is written by exactly one generator of
    ``regenerate_reports.REPORTS`` (its output patterns) or is one of the hand-written
    :data:`~regenerate_reports.HAND_WRITTEN`; every pattern matches a file; the gap atlas
    runs before the ch6 report, whose atlas section reads the atlas's table."""
    files = {p.relative_to(ROOT).as_posix() for p in (ROOT / "reports").rglob("*")
             if p.is_file()}
    owner = {}
    for name in REPORTS:
        got = regenerate_reports.outputs_of(name)
        assert got, name
        for p in got:
            owner.setdefault(p.relative_to(ROOT).as_posix(), []).append(name)
    assert {f: o for f, o in owner.items() if len(o) > 1} == {}
    assert files - set(regenerate_reports.HAND_WRITTEN) == set(owner)
    order = list(REPORTS)
    assert order.index("gap_atlas") < order.index("ch6")
    assert "reports/gap_atlas.parquet" in REPORTS["ch6"].command


def test_gap_report_numbers_are_current():
    """``reports/gap.md``: the closed-form fuels and norm-one bounds (printed to 6 and 4
    digits: compared as printed) and the certified global optimum (printed to 10 digits;
    certified to 1e-6, reproduced to ~1e-12: compared to 1e-9) of every case."""
    from imsc_opt.gap import optimality_gap

    text = _text("gap")
    for case in ("ch6-m100", "ch6-m180", "ch6-m200", "free"):
        [row] = _table_rows(text, case)
        g = optimality_gap(case, residual_modes=False, with_lqr=False, anatomy=False)
        assert row[2:4] == [f"{g.J_modal:.6g}", f"{g.J_imsc:.6g}"], (case, row)
        assert float(row[4]) == pytest.approx(g.J_global, rel=1e-9), case
        assert row[6:8] == [f"{g.lower_bound:.4g}", f"{g.upper_bound:.4g}"], (case, row)
        assert row[9] == f"{g.max_force_ratio:.4g}", (case, row)




def _fresh(name: str, tmp_path) -> str:
    """Run report ``name``'s generator with its output in ``tmp_path``; its text."""
    rep = REPORTS[name]
    out = tmp_path / Path(rep.text).name
    argv = [str(out) if w == rep.text else w
            for w in regenerate_reports.argv_of(rep.command)]
    assert str(out) in argv, argv
    res = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-3000:]
    return out.read_text(encoding="utf-8")


def _interval(cell: str) -> tuple[float, float]:
    lo, hi = re.fullmatch(r"\(([^,]+), ([^\]]+)\]", cell.strip()).groups()
    return float(lo), float(hi)


@pytest.mark.slow
def test_gap_report_is_a_fresh_run(tmp_path):
    """``reports/gap.md`` against ``verification/gap_report.py`` run now (2 minutes):
    the same text, every number the same to the rules of ``tests/report_numbers.py``,
    but for the wall time, the allocated bounds (a minimiser of a flat objective, not
    unique: only its fuel
    ``J_imsc_allocated`` is compared) and the coupled minimum time's proven interval (a
    bisection's bracket, whose ends move with the solver's rounding: the committed and
    the fresh interval must overlap, both containing the minimum time)."""
    from report_numbers import number_mismatches

    committed, fresh = _text("gap"), _fresh("gap", tmp_path)
    bad = number_mismatches(committed, fresh, ignore=(
        r"^Wall time ", r"^\| allocated Nhat", r"^\| T_min coupled, proven bracket"))
    assert not bad, "\n".join(bad[:20])
    [old], [new] = (_table_rows(t, "T_min coupled, proven bracket (s)")
                    for t in (committed, fresh))
    for a, b in zip(old[1:], new[1:]):
        (l1, u1), (l2, u2) = _interval(a), _interval(b)
        assert l1 < u2 and l2 < u1, (a, b)


def test_conjecture_report_symmetric_counts_are_current():
    """``reports/conjecture.md``: the symmetric six-actuator sets of ch6 and of the free
    lattice by the sign of ``p + h - s`` (sets / singular), recomputed by the library's
    exhaustive survey (8,676 sets, a batched SVD: well under a second)."""
    from imsc_opt.actuators import survey_symmetric_sets
    from imsc_opt.cases import load_case
    from imsc_opt.verify import Context

    text = _text("conjecture")
    for case in ("ch6", "free"):
        ctx = Context(load_case(case))
        sv = survey_symmetric_sets(ctx.modal, ctx.structure.dof_map, 6)
        want = [f"{n:,} / {k:,}" for n, k in (sv.by_relation[r]
                                              for r in ("p+h<s", "p+h=s", "p+h>s"))]
        rows = [r for r in _table_rows(text, case) if len(r) == 4]
        assert rows and rows[0][1:] == want, (case, rows, want)


def test_minfuel_report_fixed_states_are_current():
    """``reports/verification_minfuel.md``: the closed-form fuel ``J*`` (10 digits) of
    every fixed state of ``imsc-opt verify`` (closed forms only, milliseconds), and the
    fixed set itself (same labels, same order)."""
    from imsc_opt.minfuel.synthesis import modal_minimum_time, modal_plan
    from imsc_opt.verify import transcription_comparison as tcmp

    text = _text("verification_minfuel")
    section = text.split("## The fixed states", 1)[1].split("\n## ", 1)[0]
    labels = []
    for label, w, x0, N, f, *_ in tcmp._fixed_cases():
        T = f * modal_minimum_time(w, x0, N)
        rows = _table_rows(section, label)
        assert len(rows) == 1, (label, "missing from the report's fixed-state table")
        assert rows[0][3] == f"{modal_plan(w, x0, N, T).fuel:.10g}", (label, rows[0])
        labels.append(label)
    listed = [ln.split("|")[1].strip() for ln in section.splitlines()
              if ln.startswith("| ") and not ln.startswith("| case")]
    assert listed == labels


#: the free lattice's bounds in the packaged-case table of ``verification_minfuel.md``
FREE_BOUNDS = (100.0,)


def test_minfuel_report_case_rows_are_current():
    """``reports/verification_minfuel.md``, its packaged-case table: the ch6 rows are the
    excited controlled modes of the case design at M = 100, 180, 200 (same labels, same
    order) and their closed-form fuel ``J*`` (10 digits) is the design's now (closed forms
    only); the free lattice's rows likewise (its rigid modes in the canonical basis)."""
    from imsc_opt.cases import load_case
    from imsc_opt.minfuel.synthesis import design_case
    from imsc_opt.verify import Context
    from imsc_opt.verify.transcription_comparison import MODE_FLOOR

    text = _text("verification_minfuel")
    section = text.split("## The packaged cases", 1)[1].split("\n## ", 1)[0]
    for case, bounds in (("ch6", (100.0, 180.0, 200.0)), ("free", FREE_BOUNDS)):
        listed = [r for r in (_md_tables(section)[0][1:]) if r[0].startswith(f"{case} M=")]
        ctx = Context(load_case(case))
        want = []
        for M in bounds:
            d = design_case(setup=ctx.setup, bound=M, horizon="case")
            scale = max(p.infimum_fuel for p in d.plans)
            want += [[f"{case} M={M:g} mode {r + 1}", f"{p.fuel:.10g}"]
                     for r, p in enumerate(d.plans) if p.infimum_fuel > MODE_FLOOR * scale]
        assert [[r[0], r[3]] for r in listed] == want, case


def test_ch6_report_command_and_counts_line():
    """``reports/ch6/report.md`` states the campaign's counts in the form the current code
    writes (``N passed, N failed, N not applicable``) and carries its fingerprint line."""
    text = _text("ch6")
    assert re.search(r"\*\*\d+ passed, \d+ failed, \d+ not applicable\*\*", text)
    assert "Campaign fingerprint: `" in text


def test_regeneration_script_lists_and_refuses(capsys):
    """``--list`` prints every generator without running it; an unknown name is one line,
    exit 2."""
    rr = regenerate_reports
    assert rr.main(["--list"]) == 0
    out = capsys.readouterr().out
    assert all(f"{n}: {r.command}" in out for n, r in REPORTS.items())
    assert rr.main(["nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "NAME: 'nope'" in err[0]
    assert rr.argv_of("imsc-opt report ch6")[1:] == ["-m", "imsc_opt", "report", "ch6"]


# ------------------------------------------------------------------ the slow reports
def test_gap_atlas_report_is_its_table():
    """``reports/gap_atlas.md`` (25 minutes to regenerate) is, word for word and number
    for number, what the atlas summary writes from the committed table
    ``reports/gap_atlas.parquet`` (the same rows give the same text): a hand edit, or a
    table regenerated without its report, fails.  The figures named are those beside it."""
    from imsc_opt.atlas.run import read_rows
    from imsc_opt.atlas.summary import FIGURES, report_markdown

    rep = REPORTS["gap_atlas"]
    text = _text("gap_atlas")
    [plan] = re.findall(r"^# The gap atlas \(plan (\w+)\)", text, flags=re.M)
    rows = read_rows(ROOT / "reports/gap_atlas.parquet", "gap_atlas.parquet")
    figs = {k: f"gap_atlas_{k}.png" for k, _ in FIGURES
            if (ROOT / "reports" / f"gap_atlas_{k}.png").is_file()}
    assert figs
    assert text == report_markdown(rows, figs, plan, rep.command)


def _md_tables(text: str) -> list[list[list[str]]]:
    """Every Markdown table of ``text``: its rows (header first, the rule left out)."""
    tables, cur = [], []
    for line in [ln.strip() for ln in text.splitlines()] + [""]:
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not all(set(c) <= set("-:") for c in cells):
                cur.append(cells)
        elif cur:
            tables.append(cur)
            cur = []
    return tables


def test_dual_robustness_report_counts_add_up():
    """``reports/dual_robustness.md`` (35 minutes to regenerate): the class counts add up
    to the ``--count`` of its command; the problems solved (all but the skipped) are the
    total of each histogram; and the per-seed table lists exactly the problems of the
    classes other than "dual" (its seeds within the command's range, each once, the class
    counts those of the count table).  A hand edit of a count fails."""
    text = _text("dual_robustness")
    count = int(re.search(r"--count (\d+)", REPORTS["dual_robustness"].command)[1])
    seed0 = int(re.search(r"--seed (\d+)", REPORTS["dual_robustness"].command)[1])
    classes, kappa, horizon, seeds = _md_tables(text)
    n = {row[0]: int(row[1]) for row in classes[1:]}
    assert sum(n.values()) == count
    assert n["failed: dual and LP intervals disjoint (must be 0)"] == 0
    solved = count - n["skipped (no minimum time found / horizon refused)"]
    for hist in (kappa, horizon):
        assert sum(int(v) for v in hist[1]) == solved, hist
    assert seeds[0][:2] == ["seed", "class"]
    listed = [int(r[0]) for r in seeds[1:]]
    assert listed == sorted(set(listed)) and seed0 <= listed[0] and listed[-1] < seed0 + count
    by_class = {}
    for r in seeds[1:]:
        by_class[r[1]] = by_class.get(r[1], 0) + 1
    assert by_class == {k: v for k, v in (
        ("dual only", n["certified by the dual path only (LP path not certified)"]),
        ("fell back", n["dual fell back, LP path certified"]),
        ("neither", n["neither path certified (auto refuses, exit 3)"])) if v}


def test_dual_growth_report_is_consistent_with_its_table():
    """``reports/dual_growth.md`` (timings: regenerated on a quiet machine): every
    ``LP / dual`` is the quotient of the two printed times, and the fitted exponent the
    log-log least-squares slope of the printed dual times, within what the printing's
    rounding (0.005 s on a time) allows; the certified intervals overlap wherever both
    paths ran.  A hand edit of a time, a ratio or the exponent fails."""
    import numpy as np

    text = _text("dual_growth")
    [table] = _md_tables(text)
    head, rows = table[0], table[1:]
    col = {h: k for k, h in enumerate(head)}
    half = 0.005
    modes, dual = [], []
    for r in rows:
        d = r[col["dual (s)"]]
        if d != "fell back":
            modes.append(int(r[col["modes"]]))
            dual.append(float(d))
        lp = r[col["LP path (s)"]]
        if lp != "-":
            lo = (float(lp) - half) / (float(d) + half)
            hi = (float(lp) + half) / max(float(d) - half, 1e-12)
            ratio = float(r[col["LP / dual"]])
            assert lo - 0.05 <= ratio <= hi + 0.05, r
            assert r[col["intervals overlap"]] == "True", r
    [k] = re.findall(r"time ~ modes\^(\d+\.\d+)", text)
    x = np.log(modes)
    w = (x - x.mean()) / ((x - x.mean()) ** 2).sum()   # slope = w @ log(t): monotone in t
    t = np.array(dual)
    lo = w @ np.log(np.where(w > 0, t - half, t + half))
    hi = w @ np.log(np.where(w > 0, t + half, t - half))
    assert lo - 0.005 <= float(k) <= hi + 0.005, (k, lo, hi)


def test_atlas_guide_remark_is_the_tables():
    """The atlas guide page's remarks are the table's: most designs within 10 % of the
    optimum control two or three modes; four ``c = 2`` rows at 0.9999997 (rounded), all
    with IMSC forces beyond the bounds, none within them below the certified lower bound;
    more placements without an IMSC plan at half the bound than at the bound.  (The page
    includes the report's summary itself at build time.)"""
    from imsc_opt.atlas.run import read_rows

    page = " ".join((ROOT / "docs/guide/atlas.rst").read_text(encoding="utf-8").split())
    assert "Four ``c = 2`` designs have a ratio just below 1 (0.9999997)" in page
    assert ".. include:: ../reports/gap_atlas.md" in page
    rows = read_rows(ROOT / "reports/gap_atlas.parquet", "gap_atlas.parquet")
    below = [r for r in rows if r["ratio"] is not None and r["ratio"] < 1]
    assert len(below) == 4 and {r["controlled"] for r in below} == {2}
    assert all(f"{r['ratio']:.7f}" == "0.9999997" and r["imsc_within_bounds"] is False
               for r in below)
    assert not [r for r in rows if r["ratio"] is not None and r["imsc_within_bounds"]
                and r["J_imsc"] < r["J_global_lower"]]
    assert "within 10 % of the optimum mostly control two or three modes" in page
    near = [r["controlled"] for r in rows if r["ratio"] is not None and r["ratio"] <= 1.1]
    assert 2 * sum(c in (2, 3) for c in near) > len(near)
    assert "Placements without an IMSC plan by the horizon are more numerous at half" in page
    no_plan = [r["bound"] for r in rows if r["family"] == "placement" and r["ratio"] is None
               and r["status"] != "failed"]
    assert no_plan.count(50.0) > no_plan.count(100.0) > 0


def test_regeneration_runs_the_fast_reports_by_default_and_every_one_with_all(
        monkeypatch, capsys):
    """Without a NAME the fast generators run, in :data:`REPORTS` order, and the slow ones
    are named as not run; ``--all`` runs every one (the atlas first); a NAME runs that
    one even when slow; ``--all`` with a NAME is refused.  (The commands are recorded,
    not run.)"""
    from types import SimpleNamespace

    rr = regenerate_reports
    ran = []
    monkeypatch.setattr(rr.subprocess, "run", lambda argv, **kw: (
        ran.append(" ".join(argv[1:])), SimpleNamespace(returncode=0))[1])

    def run(*argv):
        ran.clear()
        assert rr.main(list(argv)) == 0
        return [n for n, r in REPORTS.items() for a in ran
                if a == " ".join(rr.argv_of(r.command)[1:])]

    fast = [n for n, r in REPORTS.items() if not r.slow]
    assert run() == fast and {"gap_atlas", "dual_robustness", "dual_growth"} <= (
        set(REPORTS) - set(fast))
    assert ("not run (slow; --all or by name): gap_atlas, bench_sensitivity, "
            "bench_monte_carlo, dual_robustness, dual_growth, robust_gap, "
            "bench_robust_coupled, bench_robust, robust_campaign") \
        in capsys.readouterr().err
    assert run("--all") == list(REPORTS)
    assert run("dual_growth") == ["dual_growth"]
    assert rr.main(["--all", "gap"]) == 2
    assert "--all" in capsys.readouterr().err


def test_robust_benchmark_baselines_are_current():
    """``reports/robust_benchmark.md``: the shapers' widths and bands and the bang-bang
    designs' final times and bands (printed to 4 digits) are what the code computes now."""
    from imsc_opt.robust import insensitivity, robust_time_optimal, shaper

    text = _text("robust_benchmark")
    for kind in ("zv", "zvd", "ei", "ei2"):
        [row] = _table_rows(text, kind)
        b = insensitivity(shaper(kind, 1.0))
        assert [row[1], row[3]] == [f"{b.width:.4f}", f"[{b.lo:.4f}, {b.hi:.4f}]"], row
    for order, name in ((0, "time-optimal"), (1, "robust, first order"),
                        (2, "robust, second order")):
        [row] = _table_rows(text, name)
        d = robust_time_optimal(1.0, order)
        bb = d.band.band
        assert [row[1], row[3], row[5]] == [f"{d.tf:.4f}", f"[{bb.lo:.4f}, {bb.hi:.4f}]",
                                            "yes" if d.band.proven else "no"], row
    assert "Failures: 0." in text


def test_robust_benchmark_point_is_current():
    """The certified robust fuel interval of the benchmark point (printed to 5 digits,
    certified by the code's own proof) is this tree's."""
    from imsc_opt.robust import robust_min_fuel, two_mass

    [row] = _table_rows(_text("robust_benchmark"), "certified robust minimum fuel")
    r = robust_min_fuel(two_mass(1.0, k_band=(0.681, 1.413), T=10.0, N=1000,
                                 epsilon=0.01))
    fi = r.fuel_interval
    assert r.robust and row[1] == f"[{fi.lower:.5f}, {fi.upper:.5f}]", row


@pytest.mark.slow
def test_robust_benchmark_is_a_fresh_run(tmp_path):
    """Every table row of ``reports/robust_benchmark.md`` is a fresh run's (~3 min; the
    rows hold no timing)."""
    fresh = _fresh("robust_benchmark", tmp_path)

    def rows(t):
        return [line for line in t.splitlines() if line.startswith("|")]

    assert rows(fresh) == rows(_text("robust_benchmark"))


def test_robust_coupled_report_nominal_row_is_current():
    """The nominal-gain row of ``reports/robust_coupled_ch6.md`` (status, fuel interval to
    5 digits, energy bound, rounds, frequencies, proof cells) is this tree's."""
    from imsc_opt.robust.coupled import (
        DEFAULT_STEPS,
        coupled_problem,
        robust_coupled_optimum,
    )

    [row] = _table_rows(_text("robust_coupled"), "+-0 %")[:1]
    r = robust_coupled_optimum(coupled_problem("ch6", delta=0.05, steps=DEFAULT_STEPS))
    fi = r.fuel_interval
    assert r.robust and row[1:] == [
        "robust", f"[{fi.lower:.5f}, {fi.upper:.5f}]", f"{100 * fi.width:.2f} %",
        f"{r.energy_bound:.6f}", str(r.iterations), str(fi.samples),
        str(sum(q.cells for q in r.proofs))], row


@pytest.mark.slow
def test_robust_coupled_report_is_a_fresh_run(tmp_path):
    """Every table row of ``reports/robust_coupled_ch6.md`` is a fresh run's (~3 min; the
    rows hold no timing)."""
    fresh = _fresh("robust_coupled", tmp_path)

    def rows(t):
        return [line for line in t.splitlines() if line.startswith("|")]

    assert rows(fresh) == rows(_text("robust_coupled"))


def test_sensitivity_report_is_a_fresh_run():
    """``reports/sensitivity_ch6.md`` is what its generator prints now (closed forms and
    exact propagation, seconds): every line but the one with the date."""
    sys.path.insert(0, str(ROOT / "verification"))
    try:
        import sensitivity_report
    finally:
        sys.path.pop(0)
    fresh = sensitivity_report.markdown("ch6", REPORTS["sensitivity"].command)

    def body(t):
        return [ln for ln in t.splitlines() if not ln.startswith("Generated by")]

    assert body(_text("sensitivity")) == body(fresh)


def test_robust_gap_report_main_row_is_current():
    """The +-5 % row of ``reports/robust_gap_ch6.md`` (both fuels, the certified gap, the
    nominal gap) is what this tree computes (the generator's own row format)."""
    import importlib.util

    from imsc_opt.robust.gap import robust_gap

    spec = importlib.util.spec_from_file_location("robust_gap_report",
                                                  ROOT / "verification/robust_gap_report.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    [row] = [line for line in _text("robust_gap").splitlines() if line.startswith("| 5 |")]
    assert gen._gap_row(robust_gap("ch6", delta=0.05)) == row
