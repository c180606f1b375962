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
