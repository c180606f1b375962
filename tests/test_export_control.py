"""python-control export (imsc_opt.export_control) against imsc_opt's own closed forms.

* ``control.lqr`` (a numerical Riccati solve, SLICOT/scipy) on the exported controlled-mode
  plant with the IMSC weights must give the closed-form gains ``C^-1 [G_p | G_v]`` (3.11,
  3.12) to 1e-10 relative (the issue's bound; the Riccati solve is backward stable, its
  error a few hundred ulps of the condition of the problem).
* The closed loop ``control.feedback(plant, controller, sign=1)`` simulated by
  python-control must equal :func:`imsc_opt.simulate.simulate_imsc`: both propagate the
  same linear system exactly on the same grid (matrix exponentials), so they agree to
  round-off accumulated over the steps: 1e-9 of the largest value.
"""

from __future__ import annotations

import control
import numpy as np
import pytest

from imsc_opt.closed_loop import lqr_design
from imsc_opt.control_setup import control_setup
from imsc_opt.export_control import (
    imsc_controller,
    imsc_gain,
    lqr_weights,
    modal_plant,
)
from imsc_opt.simulate import simulate_imsc

LQR_RTOL = 1e-10
SIM_RTOL = 1e-9


@pytest.fixture(scope="module", params=["beam", "ch6"])
def setup(request):
    return control_setup(request.param)


def _design(s):
    return lqr_design(s.omega_controlled, s.case.lqr_rho, s.case.structural_damping)


def test_control_lqr_gives_the_closed_form_gains(setup):
    design = _design(setup)
    P = modal_plant(setup, output_dofs=(), modes="controlled", structural_damping=0.0)
    Q, R = lqr_weights(setup, design)
    K, _, _ = control.lqr(P, Q, R)
    K_ref = imsc_gain(setup, design, setup.c)
    assert np.abs(K - K_ref).max() <= LQR_RTOL * np.abs(K_ref).max()


def test_plant_structure(setup):
    P = modal_plant(setup, output_dofs=(), structural_damping=0.0)
    n, c = setup.modal.n_modes, setup.c
    assert P.nstates == 2 * n and P.ninputs == c and P.noutputs == 2 * n
    np.testing.assert_array_equal(P.B[n:n + c], setup.C)  # B's controlled rows: C (4.9)
    ev = np.sort(np.abs(np.linalg.eigvals(P.A).imag))[::2]
    np.testing.assert_allclose(ev, np.sort(setup.modal.frequencies), rtol=1e-12)


@pytest.mark.parametrize("zeta", [None, 0.0])
def test_closed_loop_equals_imsc_simulation(setup, zeta):
    case = setup.case
    damping = case.structural_damping if zeta is None else zeta
    design = _design(setup)
    outs = case.output_dofs or ((8, 1),)  # ch6: the impulse node's w
    P = modal_plant(setup, output_dofs=outs, structural_damping=damping)
    Kc = imsc_controller(setup, design, P)
    cl = control.feedback(P, Kc, sign=1)
    m, st = setup.modal, setup.initial
    t_end = min(case.horizon, 200 * case.lqr_dt)
    ref = simulate_imsc(m.frequencies, m.shapes, setup.B, st.displacement, st.velocity,
                        design.gain_position, design.gain_velocity, t_end=t_end,
                        dt=case.lqr_dt, structural_damping=damping)
    x0 = np.concatenate([st.displacement, st.velocity])
    resp = control.initial_response(cl, T=ref.t, X0=x0)
    y = np.asarray(resp.outputs)
    n, k = m.n_modes, len(outs)
    # displacements and velocities each against their largest value (a mode the initial
    # condition leaves at rest, ~1e-18, carries the round-off of the others)
    for got, want in ((y[k:k + n], ref.xi), (y[k + n:], ref.xi_dot)):
        assert np.abs(got - want).max() <= SIM_RTOL * np.abs(want).max()
    rows = [setup.dof_row(g, c) for g, c in outs]
    q = m.shapes[rows] @ ref.xi
    assert np.abs(y[:k] - q).max() <= SIM_RTOL * np.abs(q).max()
    # the actuator forces: F = -K x
    F = -imsc_gain(setup, design) @ np.asarray(resp.states)
    assert np.abs(F - ref.actuator_force).max() <= SIM_RTOL * np.abs(ref.actuator_force).max()


@pytest.mark.parametrize("name", ["ch6", "free", "beam"])
def test_the_documented_call_gives_the_closed_form_gains(name):
    """The documented call, without a damping argument: on ch6 and the free lattice
    (structural damping 0.05) the exported design plant was damped and control.lqr gave
    gains 5.6 % and 6.2 % off; the design plant is the undamped one."""
    s = control_setup(name)
    design = lqr_design(s.omega_controlled, s.case.lqr_rho)
    P = modal_plant(s, output_dofs=(), modes="controlled")
    Q, R = lqr_weights(s, design, P)
    K, _, _ = control.lqr(P, Q, R)
    K_ref = imsc_gain(s, design, s.c)
    assert np.abs(K - K_ref).max() <= LQR_RTOL * np.abs(K_ref).max()


def test_lqr_weights_refuse_a_plant_that_is_not_the_design_plant():
    """A damped controlled-mode plant, or the plant of all modes: control.lqr on it does
    not give the IMSC gains, so the weights are refused with it (the damped one is what
    gave 5.6 % on ch6)."""
    from imsc_opt.errors import InputError

    s = control_setup("ch6")
    design = _design(s)
    damped = modal_plant(s, output_dofs=(), modes="controlled", structural_damping=0.05)
    Q, R = lqr_weights(s, design)
    K, _, _ = control.lqr(damped, Q, R)
    K_ref = imsc_gain(s, design, s.c)
    assert np.abs(K - K_ref).max() > 0.05 * np.abs(K_ref).max()  # what the check guards
    with pytest.raises(InputError, match="^plant: expected the undamped .*a damped plant"):
        lqr_weights(s, design, damped)
    with pytest.raises(InputError, match="a plant of 24 states"):
        lqr_weights(s, design, modal_plant(s, output_dofs=()))
    # the closed-loop plant keeps the case's damping (the simulated structure's)
    A = modal_plant(s, output_dofs=()).A
    n = s.modal.n_modes
    np.testing.assert_allclose(-np.diag(A[n:, n:]), 2 * 0.05 * s.modal.frequencies)
