"""Modal cases (frequencies and unit-mass shapes, no M and K) and actuators/disturbances by
DOF.

Independent references: the printed ``.f06`` of the Nastran beam (tests/f06_reference.py),
whose vectors differ from the ``.op2``'s by an orthogonal rotation within each repeated pair
(tests/test_nastran.py), so rotation invariants are compared: ``C^T C`` (the actuators' Gram
matrix in modal space) and the energy of the initial state in each group of equal
frequency.  Tolerance 1e-6 relative: the printed digits and float32 (tests/test_nastran.py).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from f06_reference import F06, eigenvalue_table, eigenvectors

from imsc_opt.case_file import parse_case
from imsc_opt.cases import load_case
from imsc_opt.control_setup import control_setup
from imsc_opt.errors import InputError

TOL = 1e-6
GROUPS = [slice(0, 2), slice(2, 4), slice(4, 5), slice(5, 6), slice(6, 8), slice(8, 10)]
ACTS = [(6, 2), (6, 3), (11, 2), (11, 3)]


@pytest.fixture(scope="module")
def beam():
    return control_setup("beam")


@pytest.fixture(scope="module")
def f06():
    t = eigenvalue_table(F06)
    index, V = eigenvectors(F06)
    return t, index, V / np.sqrt(t["genmass"])


def _row(index, g, k):
    return int(np.flatnonzero((index[:, 0] == g) & (index[:, 1] == k))[0])


def test_packaged_beam_case(beam, f06):
    t, index, Uf = f06
    case = beam.case
    assert case.is_modal and beam.structure is None
    assert case.actuator_dofs == tuple(ACTS) and beam.c == 4
    np.testing.assert_allclose(beam.modal.frequencies, t["radians"], rtol=TOL)
    Cf = Uf[[_row(index, g, k) for g, k in ACTS], :4].T  # the .f06's U_C^T B
    G, Gf = beam.C.T @ beam.C, Cf.T @ Cf
    assert np.abs(G - Gf).max() <= TOL * np.abs(Gf).max()
    # tip impulse along T3: xi'(0) = I u[d], xi(0) = 0; energy per group is invariant
    # tip impulse at 45 degrees between T2 and T3: xi'(0) = |I| (u[T2] + u[T3]) / sqrt(2)
    mag = case.impulse_magnitude
    assert case.impulse_at == ((11, 2), (11, 3)) and mag > 0
    assert np.allclose(case.impulse_direction, [0.5**0.5] * 2, rtol=1e-15)
    vf = mag * (Uf[_row(index, 11, 2)] + Uf[_row(index, 11, 3)]) / np.sqrt(2)
    assert np.all(beam.initial.displacement == 0)
    for sl in GROUPS:  # the energy of each group of equal frequency is rotation invariant
        e, ef = np.sum(beam.initial.velocity[sl] ** 2), np.sum(vf[sl] ** 2)
        assert abs(e - ef) <= TOL * max(ef, np.sum(vf**2) * 1e-3)


@pytest.mark.parametrize("fmt", ["npz", "csv"])
def test_npz_and_csv_modal_files(tmp_path, f06, beam, fmt):
    """The .f06's modes written to .npz / CSV give the same control problem (up to the
    rotation of the repeated pairs) as the .op2."""
    t, index, Uf = f06
    path = tmp_path / f"modes.{fmt}"
    if fmt == "npz":
        np.savez(path, frequencies=t["radians"], shapes=Uf, dofs=index)
    else:
        lines = ["grid,component," + ",".join(f"mode_{r + 1}" for r in range(10)),
                 "omega,," + ",".join(repr(w) for w in t["radians"])]
        lines += [f"{g},{k}," + ",".join(repr(v) for v in u) for (g, k), u in zip(index, Uf)]
        path.write_text("\n".join(lines) + "\n")
    case = parse_case({"name": "b", "structure": {"kind": "modal", "path": str(path)},
                       "modes": {"computed": 10, "controlled": 4},
                       "actuators": {"dofs": [list(a) for a in ACTS]},
                       "initial_condition": {"impulse_dof": [[11, 2], [11, 3]]}})
    s = control_setup(case)
    np.testing.assert_allclose(s.initial.velocity**2 @ np.ones(10),
                               beam.initial.velocity**2 @ np.ones(10) / 1e-4, rtol=TOL)
    np.testing.assert_allclose(s.modal.frequencies, beam.modal.frequencies, rtol=TOL)
    G, G0 = s.C.T @ s.C, beam.C.T @ beam.C
    assert np.abs(G - G0).max() <= TOL * np.abs(G0).max()


def test_modal_state_and_fields(tmp_path, beam):
    xi0 = np.linspace(-1, 1, 10) * 1e-3
    xid0 = np.arange(10.0)
    base = {"name": "b", "structure": {"kind": "modal", "path": beam.case.modal_file},
            "modes": {"computed": 10, "controlled": 4},
            "actuators": {"dofs": [list(a) for a in ACTS]}}
    s = control_setup(parse_case({**base, "initial_condition": {
        "modal_displacement": list(xi0), "modal_velocity": list(xid0)}}))
    np.testing.assert_array_equal(s.initial.displacement, xi0)
    np.testing.assert_array_equal(s.initial.velocity, xid0)
    # nodal fields built from those modal coordinates give them back (least squares)
    U = beam.modal.shapes
    q0, qd0 = U @ xi0, U @ xid0
    rows = np.flatnonzero(np.abs(U).max(axis=1) > 0)  # the clamped grid 1 and grid 12: 0
    data = beam.modal_data
    field = tmp_path / "init.csv"
    field.write_text("grid,component,displacement,velocity\n" + "".join(
        f"{data.grid_ids[r]},{data.components[r]},{q0[r]!r},{qd0[r]!r}\n" for r in rows))
    s = control_setup(parse_case({**base, "initial_condition": {"field": str(field)}}))
    np.testing.assert_allclose(s.initial.displacement, xi0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.initial.velocity, xid0, rtol=0, atol=1e-9)
    # a field that no combination of the modes makes is refused
    field.write_text("grid,component,displacement,velocity\n" + "".join(
        f"{data.grid_ids[r]},{data.components[r]},{float(r == rows[3])},0\n" for r in rows))
    with pytest.raises(InputError, match="combination of the 10 computed modes"):
        control_setup(parse_case({**base, "initial_condition": {"field": str(field)}}))


def test_lattice_actuators_by_node_and_dof_type():
    """Ch. VI's triples (i, j, 1) are nodes 1, 3, 5, 11, 13, 15 with DOF type 1 (w)."""
    ch6 = load_case("ch6")
    ref = control_setup(ch6)
    dofs = tuple((n, 1) for n in (1, 3, 5, 11, 13, 15))
    s = control_setup(replace(ch6, actuators=(), actuator_dofs=dofs))
    np.testing.assert_array_equal(s.B, ref.B)
    np.testing.assert_array_equal(s.C, ref.C)
    # an impulse at node 8, DOF type 1, by DOF is the packaged impulse
    s = control_setup(replace(ch6, impulse_node=None, impulse_at=((8, 1),)))
    np.testing.assert_array_equal(s.initial.velocity, ref.initial.velocity)


def _modal(**over):
    data = {"name": "b", "structure": {"kind": "modal", "path": "x.op2"},
            "modes": {"computed": 10, "controlled": 4},
            "actuators": {"dofs": [list(a) for a in ACTS]},
            "initial_condition": {"impulse_dof": [11, 3]}}
    for k, v in over.items():
        data[k] = {**data.get(k, {}), **v} if isinstance(v, dict) else v
    return data


@pytest.mark.parametrize("over, match", [
    ({"actuators": {"dofs": [[6, 2], [6, 7], [11, 2], [11, 3]]}}, "component 0-6"),
    ({"actuators": {"dofs": [[6, 2], [6, 2], [11, 2], [11, 3]]}}, "each DOF once"),
    ({"actuators": {"dofs": [[6, 2], [11, 3]]}}, "4 actuators, one per controlled mode"),
    ({"actuators": {"set": "0,0,1"}}, "either set .* or dofs"),
    ({"initial_condition": {"field": "f.csv"}}, "one initial condition"),
    ({"initial_condition": {"modal_velocity": [1.0]}}, "one initial condition"),
    ({"initial_condition": {"impulse_dof": None, "modal_velocity": [1.0]}},
     "one value per computed mode"),
    ({"structure": {"path": "x.f06"}}, "a modal file"),
])
def test_case_file_validation(over, match):
    with pytest.raises(InputError, match=match):
        parse_case(_modal(**over), source="b.toml")


def test_unknown_grid_and_singular_set(beam):
    case = beam.case
    with pytest.raises(InputError, match="actuators.dofs: expected a grid ID of .*1-12"):
        control_setup(replace(case, actuator_dofs=((6, 2), (6, 3), (11, 2), (99, 3))))
    with pytest.raises(InputError, match="impulse_dof: expected a grid ID"):
        control_setup(replace(case, impulse_at=((42, 3),), impulse_direction=None))
    # grid 12 is not connected (all zeros): the set cannot control four modes
    with pytest.raises(InputError, match="rank 3 of 4"):
        control_setup(replace(case, actuator_dofs=((6, 2), (6, 3), (11, 2), (12, 3))))


def test_commands_needing_the_structure_say_so():
    from imsc_opt.cli import main

    case = load_case("beam")
    with pytest.raises(InputError, match="mass and stiffness matrices .* is modal"):
        case.structure()
    assert main(["actuators", "beam"]) == 2  # modes works: tests/test_modal_commands.py


def test_lqr_fuel_converged_in_the_case_step():
    """The beam's dt (1e-5 s, 37 samples per period of the fastest controlled mode) gives
    the LQR fuel to 1e-6 relative: halving it changes the Hermite-integrated fuel less."""
    from imsc_opt.closed_loop import lqr_case

    case = load_case("beam")
    a = lqr_case(case).fuel
    b = lqr_case(case, dt=case.lqr_dt / 2).fuel
    assert a > 0 and abs(a - b) <= 1e-6 * b


@pytest.mark.slow
def test_beam_gap_certified_in_millisecond_units(tmp_path):
    """The beam's global minimum-fuel problem, certified in ms and in seconds.

    In seconds, with kHz modes and modal coordinates of 1e-5, HiGHS drops the LP's
    ~1e-9 entries and declares it infeasible; :mod:`imsc_opt.optimum.scaling` solves
    it in powers-of-two units and re-certifies the result in seconds.  Its own choice of
    units differs for the two inputs (time x2048 from seconds, x2 from ms), so the two
    certified intervals are independent computations of the same optimum: they must
    overlap (J_global in lbf ms / 1000 = J_global in lbf s, within the widths).

    The same physical problem in ms: ``w' = w/1000`` (rad/ms), mass unit lbf ms^2/in =
    1e6 lbf s^2/in so unit-mass shapes ``u' = u/1000``, impulse 0.01 lbf s = 10 lbf ms,
    forces unchanged, fuel in lbf ms.  The closed-form IMSC and LQR fuels are invariant
    (to 1e-12 relative: round-off), which checks the conversion; the global optimum in ms
    then carries its own weak-duality certificate (width <= 1e-6, gap.py) and must lie
    below the IMSC design and above the norm-one lower bound (5.11-5.15)."""
    from imsc_opt.closed_loop import lqr_case
    from imsc_opt.gap import optimality_gap
    from imsc_opt.minfuel.synthesis import design_case
    from imsc_opt.modal_data import load_modal_data

    case = load_case("beam")
    d = load_modal_data(case.modal_file)
    path = tmp_path / "beam_ms.npz"
    np.savez(path, frequencies=d.omega / 1e3, shapes=d.shapes / 1e3,
             dofs=np.c_[d.grid_ids, d.components])
    ms = replace(case, modal_file=str(path), impulse_magnitude=case.impulse_magnitude * 1e3,
                 horizon=case.horizon * 1e3, lqr_dt=case.lqr_dt * 1e3,
                 minfuel_horizon=case.minfuel_horizon * 1e3)
    s, sm = control_setup(case), control_setup(ms)
    J_s = design_case(setup=s, horizon=case.minfuel_horizon).fuel
    J_ms = design_case(setup=sm, horizon=ms.minfuel_horizon).fuel
    assert abs(J_ms / 1e3 - J_s) <= 1e-12 * J_s
    L_s, L_ms = lqr_case(case).fuel, lqr_case(ms).fuel
    assert abs(L_ms / 1e3 - L_s) <= 1e-12 * L_s
    g = optimality_gap(ms, with_lqr=False, residual_modes=False, setup=sm, anatomy=False)
    assert g.certified and g.certificate_gap <= 1e-6
    gs = optimality_gap(case, with_lqr=False, residual_modes=False, setup=s, anatomy=False)
    assert gs.certified and gs.certificate_gap <= 1e-6
    assert gs.J_global_lower <= g.J_global / 1e3 * (1 + 1e-12)
    assert g.J_global_lower / 1e3 <= gs.J_global * (1 + 1e-12)
    assert gs.ratio == pytest.approx(g.ratio, rel=1e-9)
    # the bounds agree to the certificate's own rounding margin from either side
    margin = g.global_optimum.margin * g.J_global
    assert g.J_global_lower <= g.J_global + margin and g.J_global <= g.J_imsc
    assert g.lower_bound <= g.J_global_lower * (1 + 1e-9)
    assert g.individual_bounds_hold


def test_command_line_dofs(capsys):
    """--actuator-dofs and --impulse-dof give what the same case file keys give."""
    from imsc_opt.cases import with_dofs
    from imsc_opt.cli import main
    from imsc_opt.cli.lqr_cmd import lqr_case_report
    from imsc_opt.closed_loop import lqr_case

    case = load_case("beam")
    acts = ((6, 3), (6, 2), (11, 3), (11, 2))
    rep = lqr_case_report("beam", actuator_dofs="6,3;6,2;11,3;11,2", impulse_dof="11,3")
    ref = lqr_case(replace(case, actuator_dofs=acts, impulse_at=((11, 3),),
                           impulse_direction=(1.0,)))
    assert rep["actuators"] == [list(a) for a in acts]
    assert rep["fuel"] == ref.fuel
    assert with_dofs(case, impulse_dof="11,2;11,3").impulse_direction == case.impulse_direction
    for bad, msg in (("6,2;6,3", "4 actuators"), ("6,2;6,3;11,2;11,9", "component 0-6"),
                     ("6;2", "grid,component")):
        assert main(["lqr", "beam", "--actuator-dofs", bad]) == 2
        assert msg in capsys.readouterr().err
    assert main(["minfuel", "beam", "--impulse-dof", "99,3"]) == 2
    assert "grid ID of" in capsys.readouterr().err
    assert main(["minfuel", "beam", "--impulse-dof", "11,3", "--json"]) == 0
