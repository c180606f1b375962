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


def test_default_case_blocks_are_the_fit():
    """The stored default blocks are a stationary point of the Table 6.1 fit, with the
    13.6 % RMS residual the case documents."""
    base = LatticeParams(block=CH6_BLOCK)
    res = calibrate_blocks(base, fit=("mass", "inertia_x", "inertia_y", "size"), starts=1)
    assert res.rms == pytest.approx(0.1358, abs=5e-4)
    w_case = modal_analysis(load_case("ch6").structure(), 12).frequencies
    target = np.array(table("table_6_1")["frequencies"])
    assert np.sqrt(np.mean((w_case / target - 1) ** 2)) == pytest.approx(0.1358, abs=1e-3)
    assert "".join(res.symmetry[:6]) == "SASSAS"


def test_bad_inputs():
    with pytest.raises(InputError, match="target"):
        calibrate_blocks(target=[3.0, 2.0])
    with pytest.raises(InputError, match="fit"):
        calibrate_blocks(fit=("colour",))
    with pytest.raises(InputError, match="n_modes"):
        calibrate_blocks(n_modes=40)


def test_residual_reported_per_mode():
    res = calibrate_blocks(replace(LatticeParams(), block=CH6_BLOCK), starts=1, n_modes=6)
    assert res.relative_residual.shape == (6,)
    assert np.allclose(res.model / res.target - 1, res.relative_residual)
