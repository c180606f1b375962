"""The report's ``sensitivity`` and ``robust`` sections: they render, and their numbers are
the ones ``imsc-opt sensitivity`` and ``imsc-opt robust`` print (the commands run here, their
tables parsed, every printed cell found in the section's table)."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stdout
from dataclasses import dataclass, replace

import pytest

from imsc_opt.cli import main
from imsc_opt.report.render import SECTIONS, Table, build_report, render_markdown

SPECS = [s for s in SECTIONS if s.key in ("sensitivity", "robust")]


def _run(argv) -> str:
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(argv) == 0
    return buf.getvalue()


def _printed_rows(text: str, head: str) -> list[list[str]]:
    """The data rows of the plain-text table following the line that starts with
    ``head`` (a header line, a dashed rule, then rows up to a blank line)."""
    lines = text.splitlines()
    k = next(i for i, line in enumerate(lines) if line.startswith(head))
    rows = []
    for line in lines[k + 2:]:
        if not line.strip():
            break
        rows.append(line.split())
    return rows


def _tables(section) -> list[Table]:
    return [b for b in section.body if isinstance(b, Table)]


@pytest.fixture(scope="module")
def report():
    """The two sections of the ch6 report, built as ``imsc-opt report`` builds them."""
    rep = build_report("ch6", sections=SPECS)
    return {s.key: s for s in rep.sections}, rep


def test_both_sections_render_with_their_figures(report):
    by_key, rep = report
    assert [by_key[k].status for k in ("sensitivity", "robust")] == ["ok", "ok"], \
        [(s.key, s.section.note) for s in rep.sections]
    md = render_markdown(rep)
    md = md[0] if isinstance(md, tuple) else md
    for slug in ("sensitivity-residual", "sensitivity-switch-derivatives",
                 "sensitivity-coupled", "robust-insensitivity", "robust-front"):
        assert f"-{slug}.png" in md, slug
    for table in _tables(by_key["sensitivity"].section) + _tables(by_key["robust"].section):
        for h in table.headers:   # every column names its unit (or is a label column)
            assert "(" in h or h in ("plan", "scenario", "design", "status", "proven",
                                     "physical check"), h


def test_the_tolerance_and_jitter_tables_are_what_the_command_prints(report):
    out = _run(["sensitivity", "ch6"])
    tol, jit, coupled = _tables(report[0]["sensitivity"].section)[:3]
    printed = _printed_rows(out, "mode  omega (rad/s)")
    assert printed and [list(map(str, r)) for r in tol.rows] == printed
    printed = _printed_rows(out, "mode  switches")
    assert printed and [list(map(str, r)) for r in jit.rows] == printed
    assert report[0]["sensitivity"].section.body[0].startswith(
        "`imsc-opt sensitivity ch6`: " + out.splitlines()[0])
    # the coupled table: the same rows, the command's signed percentages
    printed = [line for line in out.splitlines() if line.startswith(("global ", "imsc "))]
    assert len(printed) == len(coupled.rows)
    for line, row in zip(printed, coupled.rows):
        assert line.startswith(f"{row[0]} ") and f" {row[1]} " in line, (line, row)
        for cell in row[2:]:
            assert (cell + " %" in line) or cell.startswith("not reached"), (line, row)


def test_the_structure_table_is_the_checked_runs(report):
    from imsc_opt.formatting import fmt
    from imsc_opt.sensitivity.structure_check import checked_steps

    table = _tables(report[0]["sensitivity"].section)[3]
    assert [r[0] for r in table.rows] == [f"{p} {s}" for p in ("stiffness", "mass", "tension")
                                          for s in ("-5", "+5")]
    runs = checked_steps("ch6", "mass")   # recomputed: the same numbers
    for row, (r, checks) in zip(table.rows[2:4], runs):
        assert row[2:6] == [fmt(r.imsc.controlled, 4), fmt(r.global_optimum.controlled, 4),
                            fmt(r.imsc.spillover, 4), fmt(r.global_optimum.spillover, 4)]
        assert row[7] == "pass" and all(c.passed for c in checks)
    text = " ".join(b for b in report[0]["sensitivity"].section.body if isinstance(b, str))
    assert "imsc-opt report ch6 --monte-carlo 1000" in text   # no Monte Carlo in this run


def test_a_monte_carlo_of_the_run_is_summarised_with_its_histogram():
    """A Monte Carlo given to the report (here three draws computed serially by the draw
    task, as a worker computes them) gives the summary table and the histogram."""
    from imsc_opt.report.document import Figure, ReportContext
    from imsc_opt.report.sections.sensitivity import monte_carlo_items
    from imsc_opt.sensitivity import monte_carlo as mc
    from imsc_opt.sensitivity.structure_perturb import nominal_forces

    given = {"status": "ok", "outputs": {"nominal": json.dumps(
        nominal_forces("ch6").to_dict())}}
    rows = []
    for k in range(3):
        d = mc.draw(4, k, 0.05)
        rows.append({"draw": k, "status": "ok", **d,
                     **mc.structure_draw_task({"case": "ch6", **d}, given)})
    res = mc.MonteCarloResult(case="ch6", draws=3, spread=0.05, seed=4,
                              parameters=mc.PARAMETERS, method="lp",
                              tolerance=mc.DEFAULT_TOLERANCE, rows=tuple(rows),
                              summary=mc.summarise(rows))
    ctx = ReportContext("ch6", monte_carlo=res)
    items = monte_carlo_items(ctx)
    head, table, fig = items
    assert "3 draws" in head and "seed 4" in head and "0 failed" in head
    from imsc_opt.formatting import fmt

    assert table.rows[0][1] == fmt(res.summary["imsc_controlled"]["median"], 4)
    assert table.rows[1][3] == fmt(res.summary["global_controlled"]["max"], 4)
    assert isinstance(fig, Figure) and fig.size[0] > 500
    # a run whose draws all failed: the summary, no histogram
    failed = replace(res, rows=tuple({**r, "status": "failed"} for r in rows))
    assert len(monte_carlo_items(ReportContext("ch6", monte_carlo=failed))) == 2


def test_a_case_imsc_does_not_apply_to_says_so():
    rep = build_report("two_mass", sections=[s for s in SPECS if s.key == "sensitivity"])
    (s,) = rep.sections
    assert s.status == "unavailable" and "imsc-opt sensitivity two_mass" in s.section.note


def test_the_robust_section_is_what_the_command_prints(report):
    out = _run(["robust", "two_mass", "--delta", "0.05", "--shaper", "zv", "--front"])
    body = report[0]["robust"].section.body
    first = out.splitlines()[0]      # robust over omega in [..] omega0: fuel in [a, b] ...
    lo, hi = first.split("fuel in [")[1].split("]")[0].split(", ")
    assert f"fuel in [{lo}, {hi}]" in body[1]
    bands, front = _tables(report[0]["robust"].section)
    for row in bands.rows:           # design, fuel, duration, band low/high
        line = next(x for x in out.splitlines() if x.startswith(row[0] + "  "))
        assert f"{row[1]}" in line and f"[{row[3]}, {row[4]}]" in line, (row, line)
    assert len(bands.rows) == 5 and {r[0] for r in bands.rows} >= {"nominal", "ZV shaped"}
    printed = _printed_rows(out, "delta  status")
    assert [[r[0], r[1], r[2], r[3]] for r in front.rows] == printed


def test_the_robust_section_reads_any_study():
    """Generic over the study: no front, no baselines and a result the section does not
    know are shown as what they are (the unknown one named, never dropped silently)."""
    from imsc_opt.report.sections.robust import study_items
    from imsc_opt.robust.study import RobustStudy, robust_study

    study = robust_study("two_mass", delta=0.05, steps=80)

    @dataclass(frozen=True)
    class WithCoupled(RobustStudy):
        coupled: tuple = ()

        def to_dict(self):
            return {**super().to_dict(), "coupled": list(self.coupled)}

    fields = {k: getattr(study, k) for k in study.__dataclass_fields__}
    items = study_items(WithCoupled(**{**fields, "baselines": ()}, coupled=(1,)))
    tables = [b for b in items if isinstance(b, Table)]
    assert len(tables) == 1 and len(tables[0].rows) == 1        # no front, no baselines
    assert "also returns coupled" in items[-1]
    assert "also returns" not in " ".join(b for b in study_items(study)
                                         if isinstance(b, str))


def test_a_monte_carlo_of_no_draws_is_refused_in_one_line(tmp_path, capsys):
    assert main(["report", "ch6", "--out", str(tmp_path / "r"), "--monte-carlo", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--monte-carlo" in err and "draws >= 1" in err, err
