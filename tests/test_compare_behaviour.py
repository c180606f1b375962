"""``verification/compare_behaviour.py``: exact comparison of two JSON results, timing
excluded (the script itself runs two versions of the CLI, minutes; here its logic)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "verification" / "compare_behaviour.py"
spec = importlib.util.spec_from_file_location("compare_behaviour", SCRIPT)
cb = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cb)


def test_last_digit_of_a_float_is_a_difference():
    J = 1.0075636318068397
    a = {"J": J, "rows": [{"x": 1, "seconds": 0.5}]}
    b = {"J": math.nextafter(J, 0.0), "rows": [{"x": 1, "seconds": 9.0}]}  # one ulp off
    assert cb.differences(cb.without_timing(a), cb.without_timing(b)) == [
        f"$.J: {J!r} != {math.nextafter(J, 0.0)!r}"]


def test_timing_is_excluded_and_nothing_else():
    a = {"detail": "of 4967 sets (8676 symmetric sets of 6, 0.11 s)", "seconds": 1.0}
    b = {"detail": "of 4967 sets (8676 symmetric sets of 6, 0.13 s)", "seconds": 2.0}
    assert cb.differences(cb.without_timing(a), cb.without_timing(b)) == []
    c = {"detail": "of 4968 sets (8676 symmetric sets of 6, 0.13 s)"}
    assert cb.differences(cb.without_timing(a), cb.without_timing(c))
    # a wall time under a longer name (the gap's anatomy_seconds) is timing too; a key
    # that only contains the word is not
    d = {"anatomy_seconds": 13.4, "seconds_note": 1}
    e = {"anatomy_seconds": 73.4, "seconds_note": 2}
    assert cb.differences(cb.without_timing(d), cb.without_timing(e)) == [
        "$.seconds_note: 1 != 2"]


def test_structure_differences_are_named():
    assert cb.differences({"a": [1, 2]}, {"a": [1]}) == ["$.a: 2 items != 1"]
    assert cb.differences({"a": 1}, {"b": 1}) == ["$.a: only in before", "$.b: only in after"]
    assert cb.differences({"a": 1}, {"a": 1.0}) == ["$.a: 1 != 1.0"]
