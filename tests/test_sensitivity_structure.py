"""The nominal plans on a perturbed lattice and on perturbed modal frequencies.

The modal propagation through the perturbed mode shapes is checked against the
independent physical-coordinate simulation of :mod:`imsc_opt.sensitivity.structure_check`
(its tolerance argued there), with a planted fault that the check must fail; the Nastran
beam's per-mode frequency perturbation against each mode's own 2 x 2 matrix exponential.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg as sla

from imsc_opt.cases import load_case
from imsc_opt.errors import InputError
from imsc_opt.sensitivity.structure_check import (
    PHYSICAL_RTOL,
    check_propagation,
    check_structure_perturbation,
    impulse_velocity,
    physical_state,
)
from imsc_opt.sensitivity.structure_frequency import frequency_perturbation
from imsc_opt.sensitivity.structure_perturb import (
    PiecewiseForces,
    nominal_forces,
    perturbed_residual,
    perturbed_setup,
    perturbed_structure,
    propagate_forces,
    residual_result,
    structure_perturbation,
)
from imsc_opt.structure.lattice import build_lattice


@pytest.fixture(scope="module")
def nominal():
    return nominal_forces("ch6")


@pytest.mark.parametrize("d", [dict(), dict(stiffness=0.05, mass=-0.03, tension=0.04)])
def test_modal_propagation_equals_the_physical_simulation(nominal, d):
    r, checks = check_structure_perturbation("ch6", nominal=nominal, **d)
    assert [c.plan for c in checks] == ["imsc", "global_optimum"]
    for c in checks:
        assert c.passed and c.error <= PHYSICAL_RTOL, c.to_dict()
    assert checks[0].modal["controlled"] == r.imsc.controlled


def test_the_physical_total_energy_equals_the_sum_over_all_modes(nominal):
    """With every mode computed, the physical state's energy (no projection) equals the
    modal total, and the physical initial energy ``I^2 (M^-1)_dd / 2`` the modal one."""
    c = load_case("ch6")
    case = replace(c, n_modes=c.structure().n_dof)
    r, s = perturbed_residual(case, nominal, stiffness=0.02, mass=0.04, tension=-0.05)
    v0 = impulse_velocity(case, s.structure)
    M, K = s.structure.M, s.structure.K
    E0 = 0.5 * v0 @ (M @ v0)
    assert r.initial_energy == pytest.approx(E0, rel=1e-12)
    q, v = physical_state(s.structure, s.B, np.zeros_like(v0), v0, nominal.imsc)
    assert r.imsc.total == pytest.approx((0.5 * v @ (M @ v) + 0.5 * q @ (K @ q)) / E0,
                                         abs=PHYSICAL_RTOL)


def test_the_physical_check_catches_a_propagation_that_ignores_the_shape_change(nominal):
    """Planted fault: the perturbed frequencies with the nominal shapes and initial state
    (no modal coupling: what a frequency-only model predicts); the check fails it."""
    s0 = perturbed_setup("ch6")
    d = dict(stiffness=0.05, mass=-0.03, tension=0.04)
    right, s = perturbed_residual("ch6", nominal, **d)
    wrong = residual_result("ch6", "structure", d, nominal, s.modal.frequencies,
                            s0.modal.shapes.T @ s0.B,
                            np.column_stack([s0.initial.displacement, s0.initial.velocity]),
                            s.c)
    checks = check_propagation(wrong, s, nominal)
    assert not any(c.passed for c in checks)
    assert min(c.error for c in checks) > 1e3 * PHYSICAL_RTOL
    assert all(c.passed for c in check_propagation(right, s, nominal))


def test_zero_perturbation_reproduces_the_nominal_residual(nominal):
    """The plans bring the controlled modes to rest to their own accuracy (terminal
    errors ~1e-10 of the state: energies ~1e-20 of the initial one)."""
    r = structure_perturbation("ch6", nominal=nominal)
    assert r.imsc.controlled < 1e-14 and r.global_optimum.controlled < 1e-14
    assert r.coupling < 1e-12 and r.gain_error < 1e-12
    assert r.frequencies == pytest.approx(r.nominal_frequencies, rel=1e-12)
    assert r.imsc.spillover > 0 and r.uncontrolled_initial > 0
    f = frequency_perturbation("ch6", 0.0, nominal=nominal)
    assert f.imsc.uncontrolled == pytest.approx(r.imsc.uncontrolled, rel=1e-9)
    assert f.imsc.spillover == pytest.approx(r.imsc.spillover, rel=1e-9)
    assert f.imsc.controlled < 1e-14


@pytest.mark.parametrize("name", ["stiffness", "mass", "tension"])
def test_each_parameter_moves_the_residual_and_the_modes(nominal, name):
    r = structure_perturbation("ch6", nominal=nominal, **{name: 0.05})
    assert r.imsc.controlled > 1e-6 and r.global_optimum.controlled > 1e-6
    assert r.coupling > 1e-6
    w, w0 = np.array(r.frequencies), np.array(r.nominal_frequencies)
    assert np.max(np.abs(w / w0 - 1)) > 1e-4
    d = r.to_dict()
    assert d["perturbation"][name] == 0.05 and d["imsc"]["controlled"] == r.imsc.controlled


def test_the_stiffness_scales_the_free_lattice_frequencies_by_its_square_root():
    """On the free lattice (no gravity, no cables) K is the beams' elastic stiffness
    alone, proportional to E (EI, kGA and GJ with nu fixed): E * s scales every elastic
    frequency by sqrt(s) exactly."""
    free = load_case("free")
    s0 = perturbed_setup(free)
    s1 = perturbed_setup(free, stiffness=0.05)
    w0, w1 = s0.modal.frequencies, s1.modal.frequencies
    el = w0 > 0
    assert w1[el] / w0[el] == pytest.approx(np.sqrt(1.05), rel=1e-9)


def test_the_tension_perturbation_equals_a_built_pretension():
    """Above nominal the tension perturbation is a pretension the lattice builder takes
    directly: the same K."""
    case = load_case("ch6")
    st = perturbed_structure(case, tension=0.05)
    T = build_lattice(case.lattice).info["cable_tension"]["bottom"]
    direct = build_lattice(replace(case.lattice, cable=replace(case.lattice.cable,
                                                               pretension=0.05 * T)))
    assert abs(st.K - direct.K).max() <= 1e-12 * abs(direct.K).max()
    assert st.info["cable_tension"]["bottom"] == pytest.approx(1.05 * T, rel=1e-12)


def test_a_random_draw_agrees_with_the_physical_simulation_for_any_seed(nominal):
    """Random combinations (uniform +-5 % each, seed 7): every draw's modal result
    equals the physical simulation within the tolerance argued in
    :mod:`imsc_opt.sensitivity.structure_check`, whatever the seed."""
    rng = np.random.default_rng(7)
    for _ in range(2):
        d = dict(zip(("stiffness", "mass", "tension"), rng.uniform(-0.05, 0.05, 3)))
        _, checks = check_structure_perturbation("ch6", nominal=nominal, **d)
        assert all(c.passed for c in checks), [c.to_dict() for c in checks]


def test_frequency_perturbation_of_the_nastran_beam_against_a_modal_expm():
    """The beam (a modal case): each mode propagated independently by expm of its
    2 x 2 system with the force held (ZOH), against the package's propagation."""
    from imsc_opt.control_setup import control_setup

    setup = control_setup("beam")
    nom = nominal_forces("beam", setup=setup)
    d = np.linspace(-0.02, 0.02, setup.modal.n_modes)
    r = frequency_perturbation("beam", d, nominal=nom, setup=setup)
    assert r.coupling == pytest.approx(0.0, abs=1e-12)
    w = setup.modal.frequencies * (1 + d)
    P = setup.modal.shapes.T @ setup.B
    F = np.asarray(nom.imsc.forces)
    t = np.asarray(nom.imsc.times)
    E = []
    for k in range(w.size):
        x = np.array([setup.initial.displacement[k], setup.initial.velocity[k]])
        for j in range(t.size - 1):
            aug = np.array([[0, 1, 0], [-w[k] ** 2, 0, P[k] @ F[:, j]], [0, 0, 0]])
            Z = sla.expm(aug * (t[j + 1] - t[j]))
            x = Z[:2, :2] @ x + Z[:2, 2]
        E.append(0.5 * (x[1] ** 2 + (w[k] * x[0]) ** 2))
    E = np.array(E) / r.initial_energy
    assert r.imsc.mode_energy == pytest.approx(E, abs=1e-9)
    assert r.imsc.controlled > 1e-8  # a 2 % error leaves the plans off rest
    z = frequency_perturbation("beam", 0.0, nominal=nom, setup=setup)
    assert z.imsc.controlled < 1e-14 and z.global_optimum.controlled < 1e-14


def test_propagation_superposition_against_arc_by_arc():
    """The superposition of arcs against propagating arc after arc (the plan module's
    exact arcs in sequence): a rigid and an elastic mode."""
    from imsc_opt.minfuel.plan import propagate_arc

    rng = np.random.default_rng(3)
    times = np.concatenate([[0], np.sort(rng.uniform(0, 2, 9)), [2.0]])
    F = rng.uniform(-1, 1, (2, times.size - 1))
    f = PiecewiseForces(tuple(times), tuple(map(tuple, F)))
    w = np.array([0.0, 3.7])
    P = rng.normal(size=(2, 2))
    x0 = rng.normal(size=(2, 2))
    out = propagate_forces(w, P, x0, f)
    for r in range(2):
        x = x0[r]
        for k in range(times.size - 1):
            x = propagate_arc(w[r], x[0], x[1], P[r] @ F[:, k], times[k + 1] - times[k])
        assert np.allclose(out[r], np.array(x, float), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("kwargs, name", [
    (dict(stiffness=1.0), "stiffness"), (dict(mass=-1.0), "mass"),
    (dict(tension=-2.5), "tension"), (dict(stiffness=float("nan")), "stiffness"),
    (dict(mass="heavy"), "mass")])
def test_a_perturbation_of_100_percent_or_more_is_refused(kwargs, name):
    with pytest.raises(InputError) as exc:
        perturbed_structure("ch6", **kwargs)
    assert str(exc.value).startswith(f"{name}: expected") and "\n" not in str(exc.value)


def test_a_modal_case_has_no_structure_to_perturb():
    with pytest.raises(InputError, match="no structure to perturb.*frequency perturbation"):
        structure_perturbation("beam", stiffness=0.05)
    with pytest.raises(InputError, match="^mass: "):
        perturbed_structure("beam", mass=0.01)
    with pytest.raises(InputError, match="^tension: .*no cable tension"):
        perturbed_structure("free", tension=0.01)


def test_frequency_perturbation_input():
    with pytest.raises(InputError, match=r"^frequency\[2\]: "):
        frequency_perturbation("ch6", [0.0, 1.5] + [0.0] * 10)
    with pytest.raises(InputError, match="^frequency: .*one per computed mode"):
        frequency_perturbation("ch6", [0.01, 0.02])


def test_verify_checks_each_parameter_at_both_signs_and_each_result_can_fail():
    """``imsc-opt verify``'s structure check: one result per parameter and sign (tension
    only on a lattice hung by cables), each comparing the printed numbers with the
    physical simulation; a fault planted in one run's printed residual fails exactly
    that result."""
    from imsc_opt.sensitivity.coupled_checks import step_name, structure_physical, structure_runs
    from imsc_opt.sensitivity.structure_check import STEPS
    from imsc_opt.verify import prepare

    ctx = prepare("ch6")
    names = [step_name(p, d) for p in ("stiffness", "mass", "tension") for d in STEPS]
    assert names[:2] == ["sensitivity.structure_physical.stiffness_minus_5pct",
                         "sensitivity.structure_physical.stiffness_plus_5pct"]
    got = structure_physical(ctx)
    assert [r.name for r in got] == names and all(r.status == "pass" for r in got), got
    assert all(0 < r.error < PHYSICAL_RTOL for r in got)
    runs = structure_runs(ctx)
    for parameter, steps in list(runs.items()):
        for k, d in enumerate(STEPS):
            r, checks = steps[k]
            for plan, field in (("imsc", "spillover"), ("global_optimum", "controlled")):
                res = getattr(r, plan)
                wrong = replace(r, **{plan: replace(res, **{
                    field: getattr(res, field) + 10 * PHYSICAL_RTOL})})
                runs[parameter] = steps[:k] + ((wrong, checks),) + steps[k + 1:]
                failed = [x.name for x in structure_physical(ctx) if x.status == "fail"]
                assert failed == [step_name(parameter, d)], (parameter, d, plan, failed)
            runs[parameter] = steps
    free = prepare("free")
    assert [r.name for r in structure_physical(free)] == [
        step_name(p, d) for p in ("stiffness", "mass") for d in STEPS]


def test_the_physical_simulation_of_several_initial_states_is_each_alone(nominal):
    s = perturbed_setup("ch6", mass=0.03)
    v0 = impulse_velocity(s.case, s.structure)
    n = s.structure.n_dof
    q0 = np.linspace(-1e-3, 1e-3, n)
    q, v = physical_state(s.structure, s.B, np.column_stack([np.zeros(n), q0]),
                          np.column_stack([v0, np.zeros(n)]), nominal.imsc)
    for j, (a, b) in enumerate(((np.zeros(n), v0), (q0, np.zeros(n)))):
        qa, va = physical_state(s.structure, s.B, a, b, nominal.imsc)
        scale = np.abs(np.concatenate([qa, va])).max()
        assert np.abs(np.concatenate([q[:, j] - qa, v[:, j] - va])).max() <= 1e-13 * scale
