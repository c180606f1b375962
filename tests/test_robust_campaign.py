"""The robust zero-violation campaign (verification/robust_campaign.py): its independent
check agrees with the closed form, catches a planted leak, and a short run has no
violation."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "verification"))

import robust_campaign  # noqa: E402

sys.path.pop(0)

from imsc_opt.robust import grid_plan, residual, two_mass  # noqa: E402
from imsc_opt.robust.exchange import _solve_lp  # noqa: E402


def test_independent_residual_is_the_closed_form():
    for seed in (1, 2):                    # one disturbance, one rest-to-rest instance
        p = robust_campaign.random_instance(seed)
        u = np.random.default_rng(seed).uniform(-p.bound, p.bound, p.N)
        w = np.linspace(p.omega_lo, p.omega_hi, 7)
        got = robust_campaign.independent_residual(p, u, w)
        assert np.allclose(got, residual(p, grid_plan(u, p.T), w), rtol=1e-9, atol=1e-14)


def test_the_campaign_check_catches_a_leak():
    p = two_mass(1.0, delta=0.2, T=10.0, N=80, epsilon=0.01)
    u = _solve_lp(p, [p.omega_lo, p.omega_hi], 64, 0.99)[0]      # tuned on two points
    res = robust_campaign.independent_residual(p, u, np.linspace(p.omega_lo, p.omega_hi,
                                                                 2001))
    assert res.max() > p.epsilon
    assert robust_campaign.rigid_miss(p, u) < 1e-9


def test_short_campaign_has_no_violation(capsys):
    assert robust_campaign.main(["--count", "4", "--scan", "2000"]) == 0
    out = capsys.readouterr().out
    assert '"violations": 0' in out and '"count": 4' in out


# ----------------------------------------------------------------------- the fast scan
import json  # noqa: E402

import pytest  # noqa: E402

from imsc_opt.robust import campaign  # noqa: E402

ROWS = json.loads((ROOT / "tests" / "data" / "robust_campaign_rows.json").read_text())


@pytest.mark.parametrize("seed", [0, 1, 2, 4, 7, 9])
def test_instances_are_what_they_were_with_one_expm_per_frequency(seed):
    """The committed rows were computed with ``scipy.linalg.expm`` one matrix at a time;
    the vectorised scan gives the same outcome, reason, fuel interval (the same LPs:
    equal to the last bit) and scanned maximum (within rounding: another evaluation
    order of the same exponential)."""
    old = next(r for r in ROWS["instances"] if r["seed"] == seed)
    new = campaign.campaign_instance(seed, ROWS["scan"])
    # the committed rows predate the damping field; they are undamped problems
    assert json.loads(new["problem"]) == {"zeta_max": 0.0, **old["problem"]}
    assert (new["outcome"], new["reason"]) == (old["outcome"], old["reason"])
    if old["outcome"] == "robust":
        assert [new["fuel_lower"], new["fuel_upper"]] == old["fuel"]
        assert new["scan_max_over_eps"] == pytest.approx(old["scan_max_over_eps"],
                                                         rel=1e-12)
        assert new["rigid_miss"] == pytest.approx(old["rigid_miss"], abs=1e-12)
        assert new["expm_disagreement"] <= campaign.CROSS_CHECK_TOL
        assert not new["violation"]
    else:
        assert new["scan_max_over_eps"] is None


def test_vectorised_exponential_agrees_with_scipy():
    w = np.linspace(0.3, 4.0, 301)
    for h in (0.01, 0.5, 0.6):
        assert np.allclose(campaign.step_maps(w, h, 1.3),
                           campaign.step_maps(w, h, 1.3, exact_expm=True),
                           rtol=0, atol=1e-13)


def test_a_wrong_vectorised_exponential_is_a_violation(monkeypatch):
    """The cross-check against ``scipy.linalg.expm`` catches a scan whose exponential is
    off by 1e-8 (far below the tolerance: the scan alone would pass)."""
    from imsc_opt.transcribe import discretize

    good = discretize._expm_batch
    monkeypatch.setattr(discretize, "_expm_batch", lambda X: good(X) * (1 + 1e-8))
    row = campaign.campaign_instance(0, 2000)
    assert row["outcome"] == "robust" and row["scan_max_over_eps"] <= 1
    assert row["expm_disagreement"] > campaign.CROSS_CHECK_TOL
    assert row["violation"]


def test_a_raising_instance_is_a_failed_row_and_the_campaign_fails(monkeypatch):
    def boom(p, **kw):
        raise RuntimeError("planted")

    monkeypatch.setattr(campaign, "robust_min_fuel", boom)
    res = campaign.run_campaign(2, 0, 2000, workers=0)
    assert res.counts["failed"] == 2 and not res.passed
    assert all(r["status"] == "failed" and "planted" in r["error"] for r in res.rows)


def test_a_journal_resumes_and_refuses_another_scan(tmp_path):
    j = tmp_path / "camp.jsonl"
    first = campaign.run_campaign(2, 4, 2000, workers=0, journal=j)
    again = campaign.run_campaign(3, 4, 2000, workers=0, journal=j)
    assert again.resumed == 2 and first.rows == again.rows[:2]
    assert again.counts == {k: sum(r["status"] == "ok" and r["outcome"] == k
                                   for r in again.rows) for k in campaign.OUTCOMES} | \
        {"failed": 0, "violations": 0}
    from imsc_opt.errors import InputError

    with pytest.raises(InputError, match="scanned at 3000"):
        campaign.run_campaign(2, 4, 3000, workers=0, journal=j)


def test_the_campaign_on_the_sweep_engine_gives_the_same_rows():
    """Two local worker processes (127.0.0.1): the rows of the in-process run."""
    strip = ("seconds", "cpu_seconds")
    a = campaign.run_campaign(3, 10, 2000, workers=0)
    b = campaign.run_campaign(3, 10, 2000, workers=2)
    assert b.workers == 2
    assert [{k: v for k, v in r.items() if k not in strip} for r in a.rows] == \
        [{k: v for k, v in r.items() if k not in strip} for r in b.rows]


# ----------------------------------------------------------------------- the committed run
import re  # noqa: E402

REPORT = ROOT / "reports" / "robust_campaign.md"


def _report_table(text: str, head: str) -> list[list[str]]:
    part = text.split(head, 1)[1].split("\n## ", 1)[0]
    return [[c.strip() for c in line.strip().strip("|").split("|")]
            for line in part.splitlines()
            if line.startswith("|") and not set(line) <= set("|-: ")][1:]


def test_committed_campaign_counts_add_up_with_no_violation():
    """``reports/robust_campaign.md`` (its command's ``--count`` instances): the outcomes
    add up to the count and to the total row, no violation, no failed instance; a hand
    edit of a count fails."""
    text = REPORT.read_text(encoding="utf-8")
    count = int(re.search(r"--count (\d+)", text)[1])
    rows = dict(_report_table(text, "## Counts"))
    n = {k: int(v) for k, v in rows.items()}
    assert n.pop("total") == count == sum(n.values())
    assert n["failed (raised: no outcome)"] == 0
    assert "Violations among the robust plans: 0." in text
    assert "--scan" not in text.split("`")[1]           # the default, 100,000-point scan
    assert "scanned at 100,000 frequencies" in text


def test_committed_campaign_times_are_consistent():
    """The per-instance wall time and the idle-machine projection are what the printed
    wall and CPU times give (to their rounding)."""
    text = REPORT.read_text(encoding="utf-8")
    count = int(re.search(r"--count (\d+)", text)[1])
    wall, per = (float(x) for x in re.search(r"Wall time (\d+) s \(([\d.]+) s per", text)
                 .groups())
    assert abs(per - wall / count) <= 0.5 / count + 0.005
    cpu = float(re.search(r"CPU time of the instances (\d+) s", text)[1])
    cores = int(re.search(r"idle machine with (\d+) free core", text)[1])
    proj = float(re.search(r"instances take about (\d+) s", text)[1])
    assert abs(proj - cpu / cores) <= 0.5 + 0.5 / cores


def test_committed_campaign_closest_instance_is_reproduced():
    """The instance closest to its tolerance, run again with the full scan: the same
    printed ratio (to its 7 digits)."""
    text = REPORT.read_text(encoding="utf-8")
    seed, *_, ratio = _report_table(text, "## Closest to their tolerance")[0]
    row = campaign.campaign_instance(int(seed))
    assert row["outcome"] == "robust" and f"{row['scan_max_over_eps']:.7f}" == ratio
