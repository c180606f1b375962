"""The plan type: exact propagation of any piecewise-constant control, normalisation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples
from scipy.linalg import expm

from imsc_opt.errors import InputError
from imsc_opt.minfuel.plan import plan_from_arcs, plan_from_zoh


def expm_propagate(w, x0, starts, ends, levels):
    """Independent reference: the augmented matrix exponential of each arc."""
    x = np.array(x0, dtype=float)
    A = np.array([[0.0, 1.0], [-w * w, 0.0]])
    for a, b, u in zip(starts, ends, levels):
        M = np.zeros((3, 3))
        M[:2, :2] = A
        M[1, 2] = u
        x = (expm(M * (b - a)) @ np.array([x[0], x[1], 1.0]))[:2]
    return x


@given(st.sampled_from([0.0, 0.7, 3.0, 12.0]), st.integers(1, 12), st.integers(0, 10_000))
@settings(max_examples=examples(60), deadline=None)
def test_arbitrary_plan_matches_matrix_exponential(w, n, seed):
    rng = np.random.default_rng(seed)
    dur = rng.uniform(0.0, 0.5, n)
    t = np.concatenate([[0.0], np.cumsum(dur)])
    lv = rng.normal(size=n) * 2
    x0 = rng.normal(size=2)
    p = plan_from_arcs(w, x0, list(zip(t[:-1], t[1:], lv)))
    ref = expm_propagate(w, x0, t[:-1], t[1:], lv)
    assert np.allclose(p.final_state, ref, rtol=1e-11, atol=1e-12)
    tt = rng.uniform(0, t[-1] * 1.2, 7)
    for ti, s in zip(tt, p.state(tt)):
        k = np.searchsorted(t, ti, side="right") - 1
        if k >= n:
            sref = expm_propagate(w, ref, [t[-1]], [ti], [0.0])
        else:
            sref = expm_propagate(w, x0, np.r_[t[:k], t[k]], np.r_[t[1:k + 1], ti],
                                  np.r_[lv[:k], lv[k]])
        assert np.allclose(s, sref, rtol=1e-10, atol=1e-11)
    assert p.fuel == pytest.approx(float(np.sum(np.abs(lv) * dur)), rel=1e-12)


def test_normalisation_and_zoh():
    p = plan_from_arcs(2.0, [0.1, 0.0], [(0.5, 1.0, 1.0), (1.0, 1.0, 5.0), (1.0, 2.0, 1.0),
                                         (2.5, 3.0, -1.0)])
    assert p.arcs == [(0.0, 0.5, 0.0), (0.5, 2.0, 1.0), (2.0, 2.5, 0.0), (2.5, 3.0, -1.0)]
    assert list(p.switch_times) == [0.5, 2.0, 2.5] and p.strokes == 2
    q = plan_from_zoh(2.0, [0.1, 0.0], 0.25, [0, 0, 1, 1, 1, 1, 1, 1, 0, 0, -1, -1])
    assert q.arcs == p.arcs and q.fuel == pytest.approx(p.fuel)
    d = q.to_dict()
    for key in ("fuel", "final_time", "arcs", "switch_times", "terminal_error", "exists"):
        assert key in d
    for bad in ([(0.0, 1.0, 1.0), (0.5, 2.0, 1.0)], [(-1.0, 1.0, 1.0)], [(0.0, np.nan, 1.0)]):
        with pytest.raises(InputError, match="arcs"):
            plan_from_arcs(2.0, [0.0, 0.0], bad)
    with pytest.raises(InputError, match="x0"):
        plan_from_arcs(2.0, [0.0, np.inf], [])
    with pytest.raises(InputError, match="dt"):
        plan_from_zoh(2.0, [0.0, 0.0], 0.0, [1.0])


def test_resolve_strokes_is_bounded_and_leaves_a_wrong_duration_alone():
    """An arc whose duration is off by 1e-6 relative (a closed form in error, not
    rounding) used to be widened one float spacing per iteration: ~2e10 iterations here
    (the start 10 s moved back by 4e-5 s in steps of 1.8e-15).  It is now left as it is,
    at once; a duration off by rounding only is still widened to hold it."""
    import signal

    from imsc_opt.minfuel.plan import RESOLVE_MAX_ULPS, resolve_strokes

    def hang(*_):
        raise TimeoutError("resolve_strokes did not return within 5 s")

    old = signal.signal(signal.SIGALRM, hang)
    signal.alarm(5)
    try:
        s, e, u = resolve_strokes([10.0, 50.0], [50.0, 60.0], [40.0 * (1 + 1e-6), 10.0],
                                  [1.0, -1.0])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert list(s) == [10.0, 50.0] and list(e) == [50.0, 60.0] and list(u) == [1.0, -1.0]
    # rounding: a thin stroke late in a long plan, stored 2 spacings short
    t0 = 1e6
    d = 3 * np.spacing(t0) * (1 - 1e-3)
    s, e, u = resolve_strokes([t0], [t0 + 2 * np.spacing(t0)], [d], [1.0])
    assert e[0] - s[0] >= d and 0 < e[0] - (t0 + 2 * np.spacing(t0)) \
        <= RESOLVE_MAX_ULPS * np.spacing(t0)
    assert u[0] * (e[0] - s[0]) == pytest.approx(d, rel=1e-15)
