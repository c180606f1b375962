"""The committed canonical reports under ``reports/`` are not stale (issue 9, section 8).

Every report records the command that made it; it must be the command of
``verification/regenerate_reports.py`` (the one documented way to regenerate them all).
Then each report's cheap numbers are recomputed from the current code and compared with
what the report prints (the expensive parts, LPs over 200 random states or the 8 million
asymmetric actuator sets, are not rerun): a report that was not regenerated after a
change of those numbers fails here.  The verification campaign's check names and
statuses, recorded in ``reports/ch6/report.md``, are compared in
``tests/test_campaign.py`` (it reuses that module's campaign run).

After a change: ``python verification/regenerate_reports.py`` (or a NAME of
``--list``).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "verification"))
import regenerate_reports  # noqa: E402

sys.path.pop(0)
REPORTS = regenerate_reports.REPORTS


def _text(name: str) -> str:
    return (ROOT / REPORTS[name][0]).read_text(encoding="utf-8")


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
    assert REPORTS[name][1] in text, (name, REPORTS[name][1])


def test_gap_report_numbers_are_current():
    """``reports/gap.md``: the closed-form fuels and norm-one bounds (printed to 6 and 4
    digits: compared as printed) and the certified global optimum (printed to 10 digits;
    certified to 1e-6, reproduced to ~1e-12: compared to 1e-9) of every case."""
    from imsc_opt.gap import optimality_gap

    text = _text("gap")
    for case in ("ch6-m100", "ch6-m180", "ch6-m200", "free"):
        [row] = _table_rows(text, case)
        g = optimality_gap(case, residual_modes=False, with_lqr=False)
        assert row[2:4] == [f"{g.J_modal:.6g}", f"{g.J_imsc:.6g}"], (case, row)
        assert float(row[4]) == pytest.approx(g.J_global, rel=1e-9), case
        assert row[6:8] == [f"{g.lower_bound:.4g}", f"{g.upper_bound:.4g}"], (case, row)
        assert row[9] == f"{g.max_force_ratio:.4g}", (case, row)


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
    assert all(f"{n}: {cmd}" in out for n, (_, cmd) in REPORTS.items())
    assert rr.main(["nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "NAME: 'nope'" in err[0]
    assert rr.argv_of("imsc-opt report ch6")[1:] == ["-m", "imsc_opt", "report", "ch6"]
