"""IMSC with modal LQR on the packaged case (Ch. VI.1)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from imsc_opt.cases import load_case
from imsc_opt.closed_loop import lqr_case
from imsc_opt.control_setup import control_setup
from imsc_opt.errors import InputError


@pytest.fixture(scope="module")
def res():
    return lqr_case("ch6")


def test_controlled_modes_follow_their_closed_loop(res):
    """Each controlled mode obeys xi'' + (K22/R + 2 zeta_s w) xi' + w_n^2 xi = 0 exactly
    (3.12, 3.13 with the plant's structural damping): the simulated history matches the
    analytic damped solution to round-off (relative to the largest modal amplitude: the
    unexcited modes pick up ~1e-18 from the round-off of C^-1 C = I)."""
    d, r = res.design, res.controlled
    zs = res.setup.case.structural_damping
    t = r.t
    scale = np.abs(r.xi[: res.setup.c]).max()
    for k in range(res.setup.c):
        sigma = 0.5 * (d.gain_velocity[k] + 2 * zs * d.omega[k])
        wd = np.sqrt(d.omega_n[k] ** 2 - sigma**2)
        x0, v0 = r.xi[k, 0], r.xi_dot[k, 0]
        exact = np.exp(-sigma * t) * (x0 * np.cos(wd * t) + (v0 + sigma * x0) / wd * np.sin(wd * t))
        assert np.abs(r.xi[k] - exact).max() <= 1e-10 * scale


def test_residual_modes_get_spillover_only(res):
    """Residual modes are driven by N_R = U_R^T B F (2.76): without control they keep
    their free response; the antisymmetric ones, not excited by the impulse at node 8
    and not driven by the symmetric actuator set's symmetric forces, stay at rest."""
    r = res.controlled
    sym = np.array(res.setup.modal.symmetry)
    c = res.setup.c
    anti_residual = np.flatnonzero(sym[c:] == "A") + c
    assert np.abs(r.xi[anti_residual]).max() < 1e-12


def test_structural_damping_saves_fuel(res):
    assert 0 < res.fuel < res.controlled_undamped.total_fuel
    assert res.uncontrolled.total_fuel == 0


def test_singular_actuator_set_is_rejected():
    case = replace(load_case("ch6"), actuators=((-2, 0, 2), (-2, 0, 3), (0, 0, 2), (0, 0, 3),
                                                (2, 0, 2), (2, 0, 3)))
    with pytest.raises(InputError, match="regular"):
        control_setup(case)
    with pytest.raises(InputError, match="actuators"):
        control_setup(replace(load_case("ch6"), actuators=((0, 0, 1),)))
