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


def test_step_that_does_not_resolve_the_closed_loop_is_refused(tmp_path, capsys):
    """The beam's 2.8e3-1.7e4 rad/s modes at the default 1 ms step: the fuel was 71 % off
    (0.0571 against 0.0333) with exit 0; now the case's lqr.dt is named, at once."""
    from refusal import one_line_error

    case = tmp_path / "beam_1ms.toml"
    case.write_text('base = "beam"\nname = "beam_1ms"\n[lqr]\ndt = 1e-3\n')
    one_line_error(capsys, ["lqr", str(case)], "key 'lqr.dt'", "|s| = 17769 rad/s",
                   "dt <= 1.13e-05 s", seconds=5)
    with pytest.raises(InputError, match="^dt: expected a step resolving"):
        lqr_case("beam", dt=1e-3)


def test_the_step_limit_keeps_the_fuel_accurate():
    """Just inside the limit the fuel agrees with a 100 times finer step to 1e-7 (the
    limit is what the fuel integral needs); just outside it is refused."""
    from imsc_opt.simulate import MAX_PHASE_PER_STEP

    rate = 17769.04879813  # beam: the faster pair's closed-loop |s| = sqrt(w^2 + G_p)
    dt = 0.99 * MAX_PHASE_PER_STEP / rate
    fine = lqr_case("beam", dt=dt / 100).fuel
    assert abs(lqr_case("beam", dt=dt).fuel / fine - 1) < 1e-7
    with pytest.raises(InputError, match="dt <= 1.13e-05 s"):
        lqr_case("beam", dt=1.01 * MAX_PHASE_PER_STEP / rate)


@pytest.mark.parametrize("name", ["ch6", "free", "beam"])
def test_packaged_cases_resolve_their_closed_loops(name):
    assert lqr_case(name).fuel > 0
