"""The verification campaign cannot pass by construction (issue 9, section 6).

* every check of ``imsc-opt verify ch6`` passes, and none is ``n/a`` (each applies to the
  report's own case);
* ``n/a`` is a status of its own: shown, counted apart, never a pass; a check that
  returns nothing or raises is a failure, never dropped; on ch6, where every check
  applies, ``n/a`` fails, and elsewhere a group of only ``n/a`` is listed as not verified;
* a design built with ``||C||_1`` in place of ``||C^-1||_1`` in (5.23) fails the campaign.
"""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

import imsc_opt.verify as v
from imsc_opt.cases import load_case
from imsc_opt.cli import main


@pytest.fixture(scope="module")
def ch6_campaign():
    return v.run_campaign("ch6")


def test_every_check_of_ch6_passes(ch6_campaign):
    bad = [(c.name, c.status, c.error, c.tolerance, c.detail) for c in ch6_campaign.checks
           if c.status != "pass"]
    assert not bad
    assert ch6_campaign.passed
    counts = ch6_campaign.counts()
    assert counts["fail"] == 0 and counts["n/a"] == 0
    assert counts["pass"] == len(ch6_campaign.checks)
    # one result per name: a check cannot shadow another
    names = [c.name for c in ch6_campaign.checks]
    assert len(set(names)) == len(names)
    # every area contributed (none vanished from the table)
    assert {n.split(".", 1)[0] for n in names} == {
        "structure", "modal", "actuators", "lqr", "minfuel", "gap", "anatomy",
        "transcription", "sensitivity", "robust"}
    # and a case file can select each of them ([checks] run)
    from imsc_opt.case_file import CHECK_GROUPS

    assert {n.split(".", 1)[0] for n in names} == set(CHECK_GROUPS)


def _run(capsys, checks, monkeypatch, argv=("verify", "--quiet")):
    monkeypatch.setattr(v, "all_checks", lambda: checks)
    code = main(list(argv))
    return code, capsys.readouterr().out


#: a packaged case that is not in ``ALL_APPLY`` (its n/a checks stay n/a)
OTHER = "ch6-m100"


def test_not_applicable_is_shown_and_never_a_pass(capsys, monkeypatch):
    def good(ctx):
        return v.check("demo.good", 0.0, 1.0)

    def absent(ctx):
        return v.not_applicable("demo.absent", "the case has no such thing")

    assert OTHER not in v.ALL_APPLY
    code, out = _run(capsys, [good, absent], monkeypatch, ("verify", "--quiet", OTHER))
    assert code == 0  # no check failed
    assert "1 passed, 0 failed, 1 not applicable" in out
    row = [ln for ln in out.splitlines() if ln.startswith("demo.absent")][0]
    assert row.split()[-1] == "n/a" and "pass" not in row
    assert "n/a: demo.absent: not applicable: the case has no such thing" in out
    assert "not verified" not in out  # the group "demo" has a pass
    code, out = _run(capsys, [good, absent], monkeypatch,
                     ("verify", "--quiet", "--json", OTHER))
    d = json.loads(out)
    st = {c["name"]: (c["status"], c["passed"]) for c in d["checks"]}
    assert st == {"demo.good": ("pass", True), "demo.absent": ("n/a", False)}
    assert d["counts"] == {"pass": 1, "fail": 0, "n/a": 1} and d["passed"] is True
    assert d["not_verified"] == {}
    r = v.not_applicable("x.y", "why")
    assert r.status == "n/a" and not r.passed and np.isnan(r.error)
    with pytest.raises(ValueError):
        v.CheckResult("x.y", True, 0.0, 0.0, status="n/a")


def test_a_check_that_is_always_n_a_is_caught(capsys, monkeypatch):
    """A check that never measures anything: on ch6 (every check applies) its ``n/a`` is
    a failure, exit 1; on another case its group, all ``n/a``, is listed as not
    verified (exit 0: nothing failed)."""
    def good(ctx):
        return v.check("demo.good", 0.0, 1.0)

    def never(ctx):
        return [v.not_applicable("other.a", "planted"), v.not_applicable("other.b", "x")]

    code, out = _run(capsys, [good, never], monkeypatch, ("verify", "--quiet", "--json"))
    d = json.loads(out)
    assert code == 1 and d["passed"] is False
    assert d["counts"] == {"pass": 1, "fail": 2, "n/a": 0}
    bad = [c for c in d["checks"] if c["status"] == "fail"]
    assert all("every check applies to case ch6" in c["detail"] for c in bad)
    code, out = _run(capsys, [good, never], monkeypatch, ("verify", "--quiet", OTHER))
    assert code == 0
    assert f"not verified on {OTHER} (every check n/a): other" in out
    code, out = _run(capsys, [good, never], monkeypatch,
                     ("verify", "--quiet", "--json", OTHER))
    assert json.loads(out)["not_verified"] == {OTHER: ["other"]}


def test_a_check_that_returns_nothing_fails(capsys, monkeypatch):
    def empty(ctx):
        return []

    code, out = _run(capsys, [empty], monkeypatch, ("verify", "--quiet", "--json"))
    d = json.loads(out)
    assert code == 1 and d["counts"] == {"pass": 0, "fail": 1, "n/a": 0}
    assert d["checks"][0]["name"] == "test_campaign.empty"
    assert "instead of results" in d["checks"][0]["detail"]


def test_case_file_tolerance_does_not_turn_n_a_into_pass(monkeypatch):
    def absent(ctx):
        return v.not_applicable("demo.absent", "nothing")

    monkeypatch.setattr(v, "all_checks", lambda: [absent])
    case = dataclasses.replace(load_case(OTHER), tolerances={"demo.absent": 1.0})
    res = v.run_campaign(case)
    assert [c.status for c in res.checks] == ["n/a"]


def _swapped_norm_bounds(monkeypatch):
    """Make every design use ``||C||_1`` where (5.23) has ``||C^-1||_1``."""
    import imsc_opt.minfuel.bounds as mb
    import imsc_opt.minfuel.synthesis as ms

    real = mb.modal_bounds

    def swapped(C, M, weights=None, omega=None):
        b = real(C, M, weights=weights, omega=omega)
        total = b.sum_bound / b.norm1_C
        return dataclasses.replace(b, total=total, Nhat=b.weights * total)

    monkeypatch.setattr(ms, "modal_bounds", swapped)
    return real


def test_swapped_norm_design_fails_the_campaign(monkeypatch):
    """On Ch. VI ``||C||_1 = 3.80 > ||C^-1||_1 = 2.10``: the swapped bounds are 45 %
    smaller, so every force stays within its bound and every plan rests: only a check of
    the bounds themselves can see it."""
    real = _swapped_norm_bounds(monkeypatch)
    from imsc_opt.minfuel.synthesis import design_case

    d = design_case(bound=100.0)
    b = real(d.bounds.C, 100.0, omega=d.omega)
    assert np.allclose(d.bounds.Nhat / b.Nhat, b.norm1_Cinv / b.norm1_C)  # it took effect
    case = dataclasses.replace(load_case("ch6"), check_groups=("minfuel",))
    res = v.run_campaign(case)
    status = {c.name: c for c in res.checks}
    assert not res.passed
    mb = status["minfuel.modal_bounds_5_23"]
    assert mb.status == "fail"
    assert mb.error == pytest.approx(1 - b.norm1_Cinv / b.norm1_C, rel=1e-9)
    # the other minfuel checks cannot see it (which is why the bounds check exists)
    assert status["minfuel.case_sum_bound"].status == "pass"


def test_inflated_bounds_fail_the_guarantee(monkeypatch):
    """Bounds larger than (5.23) allows break ``sum |F_i| <= sum M_i`` for some modal
    control within them: the check sees both the tightness and the guarantee."""
    import imsc_opt.minfuel.bounds as mb
    import imsc_opt.minfuel.synthesis as ms

    real = mb.modal_bounds

    def inflated(C, M, weights=None, omega=None):
        b = real(C, M, weights=weights, omega=omega)
        return dataclasses.replace(b, total=2 * b.total, Nhat=2 * b.Nhat)

    monkeypatch.setattr(ms, "modal_bounds", inflated)
    case = dataclasses.replace(load_case("ch6"), check_groups=("minfuel",))
    r = {c.name: c for c in v.run_campaign(case).checks}["minfuel.modal_bounds_5_23"]
    assert r.status == "fail" and r.error > 0.5


def test_reversed_weights_fail_only_the_weights_check(monkeypatch):
    """The weights (5.18, 5.19) in reverse order keep their sum, so the bounds' total
    (5.22) and the plans are consistent and only the weights check sees them."""
    import imsc_opt.minfuel.bounds as mb
    import imsc_opt.minfuel.synthesis as ms

    real = mb.modal_bounds

    def reversed_weights(C, M, weights=None, omega=None):
        b = real(C, M, weights=weights, omega=omega)
        return dataclasses.replace(b, weights=b.weights[::-1], Nhat=b.Nhat[::-1])

    monkeypatch.setattr(ms, "modal_bounds", reversed_weights)
    case = dataclasses.replace(load_case("ch6"), check_groups=("minfuel",))
    r = {c.name: c for c in v.run_campaign(case).checks}
    w = r["minfuel.weights_5_18_5_19"]
    # the largest error is the order (1: a weight grows with frequency), above the
    # weights' mismatch with their definition (their spread, 0.057 on Ch. VI)
    assert w.status == "fail" and w.error == 1.0 and w.detail.endswith("worst: order")
    assert r["minfuel.modal_bounds_5_23"].status == "pass"
    assert [n for n, c in r.items() if c.status != "pass"] == ["minfuel.weights_5_18_5_19"]


def test_committed_ch6_report_is_not_stale(ch6_campaign):
    """``reports/ch6/report.md`` records the campaign it was made with (check names and
    statuses, in order: :func:`imsc_opt.report.render.campaign_fingerprint`); the current
    campaign must give the same.  Stale: ``python verification/regenerate_reports.py ch6``."""
    from pathlib import Path

    from imsc_opt.report.render import campaign_fingerprint

    text = (Path(__file__).resolve().parent.parent / "reports/ch6/report.md").read_text(
        encoding="utf-8")
    found = re.findall(r"Campaign fingerprint: `([^`]*)`", text)
    assert found, "reports/ch6/report.md has no campaign fingerprint: regenerate it"
    recorded = found[0].split(";")
    current = campaign_fingerprint(ch6_campaign).split(";")
    assert recorded == current, {"only in the report": sorted(set(recorded) - set(current)),
                                 "only in the code": sorted(set(current) - set(recorded))}
    assert f"**{v.summary_line(ch6_campaign.counts())}**" in text


def _noise_masked(line: str) -> str:
    """A line of the ch6 report with what a run does not reproduce masked: the time of
    the exhaustive survey, and, in a check whose error is at rounding level, which case
    it names as the worst or widest (a pick among errors that are all rounding)."""
    from report_numbers import ROUNDING_LEVEL

    line = re.sub(r"(symmetric sets of \d+), [\d.]+ s\)", r"\1, ... s)", line)
    cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
    if len(cells) == 5 and re.fullmatch(r"[a-z]+\.[a-z0-9_]+", cells[0]):
        try:
            small = abs(float(cells[1])) < ROUNDING_LEVEL
        except ValueError:
            small = False
        if small:
            line = re.sub(r"worst:? [^;|]*", "worst ...", line)
            line = re.sub(r"widest interval \S+ \([^)]*\)", "widest interval ...", line)
    return line


def test_committed_ch6_report_numbers_are_a_fresh_runs(ch6_campaign, monkeypatch, tmp_path):
    """``reports/ch6/report.md`` against the report built now (the campaign of this
    module, the other sections computed afresh; 1 to 2 minutes): the same text, every
    number the same to the rules of ``tests/report_numbers.py`` (integers exactly,
    rounding-level errors only as such, the rest to the printed digit or 1e-9 relative).
    The check counts, intervals and sizes the campaign prints are compared too, so a
    report that was not regenerated after they changed fails.  Stale:
    ``python verification/regenerate_reports.py ch6``."""
    from pathlib import Path

    from report_numbers import number_mismatches

    from imsc_opt.report.render import build_report, render_markdown

    root = Path(__file__).resolve().parent.parent
    monkeypatch.setattr(v, "run_campaign", lambda case: ch6_campaign)
    rep = build_report("ch6", atlas=root / "reports/gap_atlas.parquet",
                       command="imsc-opt report ch6 --out reports/ch6 --atlas "
                               "reports/gap_atlas.parquet")
    assert not rep.failed
    fresh = render_markdown(rep)
    committed = (root / "reports/ch6/report.md").read_text(encoding="utf-8")
    bad = number_mismatches(committed, fresh, normalise=_noise_masked)
    assert not bad, "\n".join(bad[:20])


def test_weights_check_passes_with_rigid_modes():
    """The free lattice: its rigid modes' 1/c (5.18) lies below an elastic weight (5.19),
    which is the report's rule, not an order fault (the check judged it one)."""
    case = dataclasses.replace(load_case("free"), check_groups=("minfuel",))
    r = {c.name: c for c in v.run_campaign(case).checks}["minfuel.weights_5_18_5_19"]
    assert r.status == "pass", r.detail


def test_weights_by_definition_with_rigid_modes():
    """The weights check's own reading of (5.18, 5.19): ``1/c`` per rigid-body mode, the
    elastic ones decreasing with frequency, all summing to 1 (5.17); a rigid mode's
    weight may be below an elastic one's (the order rule is among the elastic modes)."""
    from imsc_opt.verify.weights_checks import weights_by_definition

    w = [0.0, 0.0, 1.0, 2.0, 4.0]
    a = weights_by_definition(w)
    assert a[:2] == [0.2, 0.2]
    assert a[2] > a[3] > a[4] > 0 and a[2] > a[0]
    assert sum(a) == pytest.approx(1.0, abs=1e-15)
    # (c - n_r)(S - w_r) / (c (c - n_r - 1) S) with c = 5, n_r = 2, S = 7
    assert a[2] == pytest.approx(3 * 6 / (5 * 2 * 7), rel=1e-15)
    assert weights_by_definition([0.0, 3.0]) == [0.5, 0.5]
