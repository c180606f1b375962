"""Exact closed-loop propagation (2.75, 2.76, 3.12-3.15)."""

from __future__ import annotations

import numpy as np
import pytest

from imsc_opt.lqr import modal_lqr
from imsc_opt.simulate import simulate_imsc


def toy_modes(n=5, c=2, seed=1):
    rng = np.random.default_rng(seed)
    w = np.sort(rng.uniform(1.0, 10.0, n))
    U, _ = np.linalg.qr(rng.normal(size=(8, n)))
    B = np.zeros((8, c))
    B[[1, 5], [0, 1]] = 1.0
    return w, U, B


def test_controlled_modes_follow_the_closed_form_free_response():
    """With IMSC the controlled modes decouple: xi(t) = e^{-zeta w_n t}(a cos w_d t + b sin)."""
    w, U, B = toy_modes()
    d = modal_lqr(w[:2], rho=4.0)
    xi0, v0 = np.array([0.3, -0.1, 0.2, 0.0, 0.1]), np.array([0.5, 0.2, 0.0, 0.1, 0.0])
    res = simulate_imsc(w, U, B, xi0, v0, d.gain_position, d.gain_velocity, t_end=4.0, dt=0.01)
    t = res.t
    for r in range(2):
        s, wd = d.zeta_control[r] * d.omega_n[r], d.omega_d[r]
        exact = np.exp(-s * t) * (xi0[r] * np.cos(wd * t) + (v0[r] + s * xi0[r]) / wd
                                  * np.sin(wd * t))
        assert np.abs(res.xi[r] - exact).max() < 1e-12
    # actuator forces reproduce the modal forces, and spillover is U_R^T B F (2.75, 2.76)
    C = U[:, :2].T @ B
    assert np.allclose(C @ res.actuator_force, res.modal_force, atol=1e-13)
    assert np.allclose(U[:, 2:].T @ B @ res.actuator_force, res.spillover, atol=1e-13)


def test_uncontrolled_response_is_free_vibration_with_damping():
    w, U, B = toy_modes()
    zs = 0.05
    xi0, v0 = np.zeros(5), np.ones(5)
    res = simulate_imsc(w, U, B, xi0, v0, t_end=3.0, dt=0.01, structural_damping=zs)
    wd = w * np.sqrt(1 - zs**2)
    exact = np.exp(-zs * w[:, None] * res.t) * np.sin(wd[:, None] * res.t) / wd[:, None]
    assert np.abs(res.xi - exact).max() < 1e-12
    assert res.total_fuel == 0.0


def test_fuel_converges_fourth_order_in_dt():
    """The Hermite quadrature of |F| (kinks split at the roots) is O(dt^4): halving dt
    divides successive differences by ~16; a trapezoid rule would give ~4 (or erratic
    ratios, because of the kinks)."""
    w, U, B = toy_modes()
    d = modal_lqr(w[:2], rho=4.0)
    args = (w, U, B, np.zeros(5), np.ones(5), d.gain_position, d.gain_velocity)
    f = [simulate_imsc(*args, t_end=4.0, dt=dt).total_fuel for dt in (1.6e-2, 8e-3, 4e-3)]
    ratio = (f[0] - f[1]) / (f[1] - f[2])
    assert 12.0 < ratio < 20.0


def test_singular_actuators_rejected():
    w, U, _ = toy_modes()
    B = np.zeros((8, 2))
    B[1, 0] = B[1, 1] = 1.0
    with pytest.raises(Exception, match="regular"):
        simulate_imsc(w, U, B, np.zeros(5), np.ones(5), [1.0, 1.0], [1.0, 1.0])
