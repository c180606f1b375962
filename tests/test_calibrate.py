"""Calibration of the unpublished block properties (Table 6.1)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from imsc_opt.cases import CH6_BLOCK, load_case
from imsc_opt.errors import InputError
from imsc_opt.modal import modal_analysis
from imsc_opt.reference import table
from imsc_opt.structure.calibrate import calibrate_blocks
from imsc_opt.structure.lattice import LatticeParams, RigidBlock, build_lattice


def test_recovers_known_block_from_synthetic_frequencies():
    """Frequencies of a lattice with known blocks are fitted back to those blocks."""
    truth = RigidBlock(size=2.0, mass=0.05, inertia_x=0.4, inertia_y=0.3)
    target = modal_analysis(build_lattice(LatticeParams(block=truth)), 8).frequencies
    start = LatticeParams(block=RigidBlock(size=2.0, mass=0.08, inertia_x=0.2, inertia_y=0.5))
    res = calibrate_blocks(start, target=target, starts=1)
    assert res.rms < 1e-8
    for f in ("mass", "inertia_x", "inertia_y"):
        assert getattr(res.params.block, f) == pytest.approx(getattr(truth, f), rel=1e-5)


def _log_cost(block, target):
    w = modal_analysis(build_lattice(LatticeParams(block=block)), target.size).frequencies
    return 0.5 * float(np.sum(np.log(w / target) ** 2))


def test_default_case_blocks_are_the_fit():
    """The stored default blocks are a stationary point of the Table 6.1 fit.

    Two independent computations, no copied residual: (1) stationarity measured directly,
    without the optimiser: the fit's cost (half the squared log residuals of the twelve
    frequencies) does not decrease by more than 1e-6 of itself when any fitted field is
    moved by +-1e-3 relative (a first-order slope would change it by ~1e-3 of the cost;
    the second-order change is ~1e-6); (2) the optimiser started at the stored blocks
    stays there: its residual equals the RMS residual of the packaged ch6 model's own
    frequencies against Table 6.1 to 1e-3 (the optimiser's stopping tolerance)."""
    target = np.array(table("table_6_1")["frequencies"])
    c0 = _log_cost(CH6_BLOCK, target)
    for f in ("mass", "inertia_x", "inertia_y", "size"):
        for s in (1 - 1e-3, 1 + 1e-3):
            moved = replace(CH6_BLOCK, **{f: getattr(CH6_BLOCK, f) * s})
            assert _log_cost(moved, target) >= c0 * (1 - 1e-6), (f, s)
    base = LatticeParams(block=CH6_BLOCK)
    res = calibrate_blocks(base, fit=("mass", "inertia_x", "inertia_y", "size"), starts=1)
    w_case = modal_analysis(load_case("ch6").structure(), 12).frequencies
    rms_case = np.sqrt(np.mean((w_case / target - 1) ** 2))
    assert res.rms == pytest.approx(rms_case, rel=1e-3)
    assert 0.05 < rms_case < 0.3  # the documented ~14 %: a poor fit, not a wrong model
    assert "".join(res.symmetry[:6]) == "SASSAS"


def test_bad_inputs():
    with pytest.raises(InputError, match="target"):
        calibrate_blocks(target=[3.0, 2.0])
    with pytest.raises(InputError, match="fit"):
        calibrate_blocks(fit=("colour",))
    with pytest.raises(InputError, match="n_modes"):
        calibrate_blocks(n_modes=40)


def test_residual_reported_per_mode():
    """The reported per-mode residual and RMS are those of the returned blocks: a fresh
    modal analysis of a lattice built from ``res.params`` (not the fit's own frequencies),
    against the first six Table 6.1 frequencies read from the reference table (not
    ``res.target``).  Both are the same deterministic eigen-solve of the same matrices:
    agreement to 1e-12 relative."""
    res = calibrate_blocks(replace(LatticeParams(), block=CH6_BLOCK), starts=1, n_modes=6)
    w = modal_analysis(build_lattice(res.params), 6).frequencies
    target = np.array(table("table_6_1")["frequencies"][:6])
    assert res.relative_residual.shape == (6,)
    assert res.relative_residual == pytest.approx(w / target - 1, rel=1e-12, abs=1e-12)
    assert res.rms == pytest.approx(np.sqrt(np.mean((w / target - 1) ** 2)), rel=1e-12)
