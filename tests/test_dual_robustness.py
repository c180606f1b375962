"""The robustness harness of the dual path (verification/dual_robustness.py, issue 11):
its classification of a draw, and the hard kill of a draw stuck where SIGALRM cannot
reach (a C extension)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "verification"))
import dual_robustness as rob  # noqa: E402

sys.path.pop(0)


def _row(dual, lp, dm=0.0, lm=0.0):
    return {"dual": dual, "lp": lp, "dual_margin": dm, "lp_margin": lm,
            "dual_reason": "", "lp_reason": ""}


@pytest.mark.parametrize("row, cls", [
    (_row((1.0, 1.0 + 1e-12), (1.0 - 1e-10, 1.0 + 1e-7)), "dual"),
    # disjoint beyond both rounding margins: one bound would be wrong
    (_row((1.0, 1.0 + 1e-12), (1.0 + 1e-6, 1.0 + 2e-6)), "failed"),
    # disjoint by less than the sum of the margins: consistent
    (_row((1.0, 1.0), (1.0 + 3e-10, 1.0 + 4e-10), dm=2e-10, lm=2e-10), "dual"),
    (_row((1.0, 1.0), None), "dual only"),
    (_row(None, (1.0, 1.0)), "fell back"),
    (_row(None, None), "neither"),
])
def test_a_draw_is_classified_by_its_two_intervals(row, cls):
    assert rob.judge(dict(row))["class"] == cls


def _stuck(seed):
    time.sleep(30)          # stands for a C call SIGALRM cannot interrupt


def test_a_stuck_draw_is_killed_and_says_so(monkeypatch):
    monkeypatch.setattr(rob, "GRACE", 0)
    monkeypatch.setattr(rob, "random_problem", _stuck)
    t0 = time.monotonic()
    out = list(rob.run_draws([7, 8], 1, 2))
    assert time.monotonic() - t0 < 15
    assert sorted(s for s, _ in out) == [7, 8]
    for _, why in out:
        assert isinstance(why, str) and "killed after" in why
