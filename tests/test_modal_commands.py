"""Every command that takes a case, on the packaged modal case ``beam`` (the Nastran
cantilever: frequencies and unit-mass shapes from its .op2, no M and K): it works, with
the numbers checked against independent references where one exists (the .f06's
eigenvalue table, the closed forms' own fuel, the certified optimum), or it says which
input it lacks.  One test per command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from f06_reference import F06, eigenvalue_table
from refusal import one_line_error

from imsc_opt.cli import main

ACTS = "6,2;6,3;11,2;11,3"


def _json(capsys, argv) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_modes(capsys):
    """The .f06's eigenvalue table to its printed digits; no symmetry class or
    orthonormality is claimed without M and K; the initial modal velocities are the
    case's (two bending planes excited, the torsion and axial modes at rest)."""
    rep = _json(capsys, ["modes", "beam", "--json"])
    t = eigenvalue_table(F06)
    f = np.asarray(rep["frequencies_hz"])
    assert rep["n_modes"] == 10 and rep["n_dof"] is None and rep["shape_dofs"] == 72
    np.testing.assert_allclose(f, t["cycles"][:10], rtol=5e-7)
    assert set(rep["symmetry"]) == {"?"} and rep["orthonormality_error"] is None
    v = np.abs(rep["modal_velocity"])
    assert np.all(v[:4] > 1e-3) and np.all(v[4:6] < 1e-12)
    assert main(["modes", "beam", "--n-modes", "11"]) == 2
    assert "at most the 10 modes" in capsys.readouterr().err


def test_actuators_says_it_needs_a_lattice(capsys):
    """The (i, j, k) analysis and the Proposition need the lattice and its M and K."""
    one_line_error(capsys, ["actuators", "beam"], "mass and stiffness matrices",
                   "'beam' is modal", seconds=5)


def test_lqr(capsys):
    """The closed-form gains on the .op2's frequencies: zeta of (3.13) is the same for
    every mode with the report's weights (0.329679 at rho = 4, Table 6.1's column)."""
    rep = _json(capsys, ["lqr", "beam", "--json"])
    assert [m["omega"] for m in rep["modes"]] == pytest.approx(
        [2869.2815, 2869.2815, 16804.929, 16804.929], rel=1e-7)
    assert {round(m["zeta_control"], 6) for m in rep["modes"]} == {0.329679}
    assert rep["actuators"] == [[6, 2], [6, 3], [11, 2], [11, 3]]
    assert rep["fuel"] > 0 and len(rep["outputs"]) == 2


def test_minfuel(capsys):
    """The IMSC design (Ch. V) on the beam: audited (exact propagation, forces
    recomputed), every |F_i| <= M_i at T = 4 ms, the actuator fuel above its proven lower
    bound and the modal fuels above their infimum."""
    rep = _json(capsys, ["minfuel", "beam", "--json"])
    assert rep["horizon"] == 0.004 and rep["audit"]["passed"], rep["audit"]
    assert rep["all_within_bounds"] and rep["sum_bound_holds"]
    assert rep["max_sum_force"] <= 4 * 100.0 and rep["max_terminal_error"] <= 1e-10
    assert rep["audit"]["fuel_lower_bound"] <= rep["fuel"]
    assert rep["infimum_modal_fuel"] <= rep["modal_fuel"]


def test_gap(capsys):
    """Certified in the toolkit's scaled units and re-certified in seconds: the interval
    closes below 1e-6, J_global <= J_imsc (the IMSC forces are admissible), the norm-one
    bounds hold; the DOF flags give the case file's numbers for the same DOFs."""
    rep = _json(capsys, ["gap", "beam", "--json"])
    # the interval may close to rounding from either side (the certificate's own margin)
    assert rep["certified"] and -rep["global"]["margin"] <= rep["certificate_gap"] <= 1e-6
    margin = rep["global"]["margin"] * rep["J_global"]
    assert rep["J_global_lower"] <= rep["J_global"] + margin
    assert rep["J_global"] <= rep["J_imsc"]
    assert rep["lower_bound"] <= rep["J_global_lower"] and rep["J_imsc"] <= rep["upper_bound"]
    assert rep["ratio"] == pytest.approx(rep["J_imsc"] / rep["J_global"], rel=1e-15)
    assert rep["terminal_error"] <= 1e-9 and rep["J_global_all_modes"] >= rep["J_global"]
    flags = _json(capsys, ["gap", "beam", "--actuator-dofs", ACTS, "--impulse-dof",
                           "11,2;11,3", "--no-anatomy", "--json"])
    for k in ("J_imsc", "J_global", "J_global_lower"):
        assert flags[k] == pytest.approx(rep[k], rel=1e-12)
    moved = _json(capsys, ["gap", "beam", "--actuator-dofs", "5,2;5,3;10,2;10,3",
                           "--no-anatomy", "--json"])
    assert moved["certified"] and moved["J_global"] > rep["J_global"] * 1.1  # no tip force
    one_line_error(capsys, ["gap", "beam", "--actuator-dofs", "6,2;6,3;11,2;99,3"],
                   "grid ID of", "1-12", seconds=5)


def test_compare_solvers(capsys):
    """Each solver on the same (scaled) LP, its fuel mapped back to lbf s: the LP values
    are above the certified optimum by their O(h^2) grid error, the dual path on it."""
    rep = _json(capsys, ["compare-solvers", "beam", "--steps", "200", "--solvers",
                         "highs,clarabel,dual", "--repeats", "1", "--json"])
    rows = {r["solver"]: r for r in rep["rows"]}
    assert rep["reference"]["certified"]
    for s in ("highs", "clarabel"):
        assert rows[s]["status"] == "optimal"
        assert 1e-4 < rows[s]["error"] < 1e-2
    assert rows["highs"]["objective"] == pytest.approx(rows["clarabel"]["objective"],
                                                       rel=1e-7)
    assert abs(rows["dual"]["error"]) <= 1e-9


@pytest.mark.slow
def test_report(tmp_path):
    """The report's sections on a modal case: the ones that need a lattice say so, the
    others (including the LP and gap sections) are built."""
    from imsc_opt.report.render import SECTIONS, build_report

    keep = ("case", "lqr", "actuators", "minfuel", "state_plane", "switching", "gap")
    rep = build_report("beam", sections=[s for s in SECTIONS if s.key in keep])
    status = {rs.key: rs.section for rs in rep.sections}
    assert not rep.failed, [(s.key, s.section.note) for s in rep.failed]
    for k in ("case", "minfuel", "state_plane", "switching", "gap"):
        assert status[k].status == "ok", (k, status[k].note)
    assert "lattice" in status["lqr"].note and "imsc-opt lqr beam" in status["lqr"].note
    assert "lattice actuator set" in status["actuators"].note
    text = json.dumps([str(b) for b in status["case"].body])
    assert "beam_modes_m1.op2" in text and "6,2; 6,3; 11,2; 11,3" in text


def test_sweep(capsys):
    """The lqr_fuel task on the modal case gives the lqr command's fuel."""
    from imsc_opt.closed_loop import lqr_case

    assert main(["sweep", "lqr_fuel", "beam", "--param", "rho=4", "--workers", "1",
                 "--no-progress", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = out["rows"] if isinstance(out, dict) else out
    assert rows[0]["fuel"] == pytest.approx(lqr_case("beam").fuel, rel=1e-12)


def test_sweep_actuators_says_the_modal_case_has_no_lattice_set(capsys):
    """The actuators task analyses (i, j, k) sets: on the modal case, one line saying so
    (before any cluster starts)."""
    from refusal import one_line_error

    one_line_error(capsys, ["sweep", "actuators", "beam"], "CASE", "modal")


@pytest.mark.slow
def test_verify():
    """No check fails on the beam; the ones that do not apply are exactly those that
    need M and K, a lattice or the Ch. VI tables, each with its reason."""
    from imsc_opt.verify import prepare, run_campaign

    camp = run_campaign(prepare("beam"))
    assert camp.counts()["fail"] == 0, [(c.name, c.detail) for c in camp.checks
                                        if c.status == "fail"]
    na = {c.name: c.detail for c in camp.checks if c.status == "n/a"}
    assert set(na) == {"structure.matrix_symmetry", "structure.mass_orthonormality",
                       "structure.stiffness_diagonalisation", "structure.eigen_residual",
                       "structure.dense_vs_lanczos", "modal.symmetry_purity",
                       "actuators.appendix_a_example_2", "actuators.proposition_exhaustive",
                       "actuators.s_matches_table_4_1", "sensitivity.structure_physical",
                       "robust.imsc_structure", "robust.min_time.plan_scan",
                       "robust.min_time.fuel_certificate.upper",
                       "robust.min_time.fuel_certificate.lower",
                       "robust.min_time.infeasibility", "robust.min_time.bracket"}
    assert all(("mass and stiffness" in d or "Table 4.1" in d or "mass matrix" in d
                or "no structure parameters to perturb" in d or "no lattice to perturb" in d
                # the beam's mode 1 (2,870 rad/s): the bracket on the 60-step grid is two
                # steps wide, which the command refuses (exit 3) rather than print
                or "the robust minimum time is not certified" in d)
               for d in na.values()), na
    passed = {c.name for c in camp.checks if c.status == "pass"}
    assert {"gap.certificate", "transcription.certificate", "lqr.finite_horizon_qp",
            "actuators.case_set_regular"} <= passed
