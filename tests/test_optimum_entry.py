"""The optimum's entry point: its public path, and the BLAS threads it owns."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import imsc_opt.optimum as optimum
import imsc_opt.optimum.entry as entry
from imsc_opt.errors import InputError
from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system
from imsc_opt.threads import blas_threads


def small_problem():
    A, B = modal_system(np.array([1.0, 1.7]), np.array([[1.0, 0.3], [0.4, 1.0]]))
    return fuel_problem(A, B, np.array([0.0, 1.0, 0.0, 0.5]), 20.0, np.array([0.1, 0.1]))


def test_the_entry_point_is_served_by_the_package():
    for name in ("certified_optimum", "global_optimum", "global_problem", "GlobalOptimum",
                 "METHODS", "DEFAULT_STEPS", "check_horizon", "lp_path_steps"):
        assert getattr(optimum, name) is getattr(entry, name)
    assert optimum.solve_lp is optimum.original_units.solve_lp
    with pytest.raises(AttributeError, match="no_such_name"):
        optimum.no_such_name  # noqa: B018


def test_the_thread_rule_follows_the_problem_size():
    assert entry.blas_threads_for(SimpleNamespace(n=12)) == 1
    assert entry.blas_threads_for(SimpleNamespace(n=entry.ONE_THREAD_STATES)) == 1
    assert entry.blas_threads_for(SimpleNamespace(n=entry.ONE_THREAD_STATES + 1)) is None


@pytest.mark.skipif(not blas_threads(), reason="no BLAS loaded to limit")
@pytest.mark.parametrize(("arg", "expect"), [("auto", 1), (1, 1), (None, "outside")])
def test_the_solve_runs_under_the_chosen_blas_threads(monkeypatch, arg, expect):
    outside = blas_threads()
    seen = []

    def spy(prob, steps, method, progress):
        seen.append(blas_threads())
        return "result"

    monkeypatch.setattr(entry, "_certified_optimum", spy)
    assert entry.certified_optimum(small_problem(), blas_threads=arg) == "result"
    want = outside if expect == "outside" else [expect] * len(outside)
    assert seen == [want]
    assert blas_threads() == outside          # restored on leaving


def test_bad_blas_threads_is_one_clear_error():
    for bad in (0, -1, "two", True, 1.5):
        with pytest.raises(InputError, match="blas_threads"):
            entry.certified_optimum(small_problem(), blas_threads=bad)


@pytest.mark.parametrize("method", ["dual", "lp"])
def test_one_thread_and_the_default_give_the_same_optimum(method):
    """On a problem this small (4 states) the thread count changes nothing: the same
    path, the same certified interval to the last digit."""
    p = small_problem()
    one = entry.certified_optimum(p, steps=400, method=method, blas_threads=1)
    default = entry.certified_optimum(p, steps=400, method=method, blas_threads=None)
    assert one.certified and default.certified
    assert (one.fuel, one.lower, one.arcs) == (default.fuel, default.lower, default.arcs)
