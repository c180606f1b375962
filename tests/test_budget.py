"""The resource budget: sizes are refused before they are spent, quickly, in one line.

Each refusal runs the real command (``main``) on an input far beyond the budget and
asserts exit status 2, a one-line message naming the input and the estimate, and that it
took under a second of work (the second run, after the modules are imported; the input is
refused before allocation: the commands would otherwise need tens of GiB or days).
The estimates themselves are checked against independent counts (the lattice's DOF
against the built model).
"""

from __future__ import annotations

import inspect

import pytest
from refusal import one_line_error

from imsc_opt import budget
from imsc_opt.cli import main
from imsc_opt.errors import InputError


def refused(capsys, argv, *names, seconds=1.0):
    main(argv)  # once for the imports: the time measured is the command's own work
    capsys.readouterr()
    return one_line_error(capsys, argv, "resource budget", budget.BUDGET_ENV, *names,
                          seconds=seconds)


def test_default_and_override(monkeypatch):
    monkeypatch.delenv(budget.BUDGET_ENV, raising=False)
    assert budget.budget_mb() == budget.DEFAULT_BUDGET_MB == 4096
    assert budget.work_limit("DOF") == budget.WORK_LIMITS["DOF"]
    monkeypatch.setenv(budget.BUDGET_ENV, "8192")
    assert budget.budget_bytes() == 8192 * 2**20
    assert budget.work_limit("DOF") == 2 * budget.WORK_LIMITS["DOF"]
    for bad in ("abc", "-1", "0", "inf", "nan"):
        monkeypatch.setenv(budget.BUDGET_ENV, bad)
        with pytest.raises(InputError, match=budget.BUDGET_ENV):
            budget.budget_mb()


def test_check_size_names_input_and_estimate(monkeypatch):
    monkeypatch.delenv(budget.BUDGET_ENV, raising=False)
    budget.check_size("--x", 2**32)  # exactly the budget: accepted
    with pytest.raises(InputError) as exc:
        budget.check_size("--x", 2**32 + 1, "some array", 7)
    msg = str(exc.value)
    assert msg.startswith("--x: expected") and "some array" in msg and "4 GiB" in msg
    with pytest.raises(InputError, match="unbounded"):
        budget.check_size("--x", float("inf"))
    with pytest.raises(InputError, match="at most 1,000 curve horizons"):
        budget.check_count("--curve", 1001, "curve horizons")


def test_lattice_dof_matches_the_built_lattice():
    from imsc_opt.structure.lattice import CableParams, LatticeParams, build_lattice

    for kw in ({}, {"n_a": 2, "n_b": 3, "elements_per_member": 3},
               {"configuration": "free", "n_a": 5, "n_b": 1, "elements_per_member": 2},
               {"cable": CableParams(members_per_branch=2, elements_per_member=3)},
               {"cable": CableParams(elements_per_member=2, attach_nodes=(11, 13, 15))}):
        p = LatticeParams(**kw)
        assert budget.lattice_dof(p) == build_lattice(p).n_dof, kw


def test_simulation_step_is_the_one_lqr_case_uses():
    from imsc_opt.case_file import LqrModel
    from imsc_opt.cases import Case
    from imsc_opt.closed_loop import lqr_case

    # lqr_case steps by the case's lqr_dt (dt=None), whose default is the budget's step
    assert inspect.signature(lqr_case).parameters["dt"].default is None
    assert Case.__dataclass_fields__["lqr_dt"].default == budget.LQR_DT
    assert LqrModel.model_fields["dt"].default == budget.LQR_DT


def test_lp_estimate_bounds_the_lp_size():
    # the condensed matrix alone is n x K m doubles; the estimate must cover it
    assert budget.lp_bytes(1000, 12, 6) >= 8 * 12 * 1000 * 6 * 3
    assert budget.lp_bytes(1000, 12, 6, "sparse") >= 8 * 1000 * (12 * 12 + 2 * 12 * 6)


def test_working_set_lp_is_budgeted_as_such_and_its_fallback_as_the_full_lp(monkeypatch):
    """At K = 20000 on ch6 the full LP's estimate (415 MiB) is over a 100 MiB budget,
    the working set's (55 MiB) is not: the LP is solved; when the working set fails, the
    full LP it would fall back to is refused by name before it is built."""
    from imsc_opt.control_setup import control_setup
    from imsc_opt.optimum import global_problem
    from imsc_opt.optimum.lp import solve_fuel_lp

    p = global_problem(control_setup("ch6"), [100.0] * 6, 5.0)
    monkeypatch.setenv(budget.BUDGET_ENV, "100")
    assert budget.lp_bytes(20000, 12, 6) > budget.budget_bytes()
    assert budget.lp_bytes(20000, 12, 6, "working-set") < budget.budget_bytes()
    r = solve_fuel_lp(p, 20000)
    assert r.K == 20000 and r.terminal_residual <= 1e-9
    monkeypatch.setattr("imsc_opt.optimum.lp_working_set.solve_working_set",
                        lambda *a, **k: None)
    with pytest.raises(InputError, match="K: .*resource budget"):
        solve_fuel_lp(p, 20000)


def test_gap_steps_refused(capsys):
    err = refused(capsys, ["gap", "--steps", "2000000"], "--steps", "GiB estimated")
    assert "2,000,000 steps" in err


def test_gap_curve_refused(capsys):
    refused(capsys, ["gap", "--curve", "100000"], "--curve", "100,000 curve horizons")


def test_compare_solvers_steps_refused(capsys):
    refused(capsys, ["compare-solvers", "--steps", "500,3000000"], "--steps")


def test_sweep_points_refused(capsys):
    refused(capsys, ["sweep", "lqr_fuel", "--param", "rho=1:2:1000000000"], "--param rho")
    refused(capsys, ["sweep", "lqr_fuel", "--param", "rho=1:2:1000", "--param",
                     "structural_damping=0:0.5:1000"], "--param", "1,000,000 sweep points")


def test_calibrate_starts_refused(capsys):
    refused(capsys, ["calibrate", "--starts", "1000000000"], "--starts")
    assert main(["calibrate", "--starts", "0"]) == 2


def test_huge_lattice_refused(tmp_path, capsys):
    p = tmp_path / "big.toml"
    p.write_text('base = "ch6"\nname = "big"\n[structure]\nn_a = 3000\nn_b = 3000\n')
    refused(capsys, ["modes", str(p)], "big.toml: key 'structure'", "27,018,003 DOF")


def test_long_lqr_horizon_refused(tmp_path, capsys):
    p = tmp_path / "long.toml"
    p.write_text('base = "ch6"\nname = "long"\n[lqr]\nhorizon = 1e7\n')
    refused(capsys, ["lqr", str(p)], "key 'lqr.horizon'", "TiB estimated")


def test_raised_budget_admits_what_the_default_refuses(tmp_path, monkeypatch):
    p = tmp_path / "mid.toml"
    # 150,000 DOF: over the default DOF limit, within twice the budget's
    p.write_text('base = "ch6"\nname = "mid"\n[structure]\nn_a = 100\nn_b = 100\n'
                 'elements_per_member = 3\n')
    from imsc_opt.cases import load_case

    monkeypatch.delenv(budget.BUDGET_ENV, raising=False)
    with pytest.raises(InputError, match="DOF"):
        load_case(str(p))
    monkeypatch.setenv(budget.BUDGET_ENV, str(2 * budget.DEFAULT_BUDGET_MB))
    assert load_case(str(p)).lattice.n_a == 100  # loaded, not built


def test_model_file_sizes_checked_from_headers(tmp_path, capsys):
    import io
    import zipfile

    import numpy as np

    n = 60000  # a 60000 x 60000 dense M: 27 GiB, declared in a 1 KiB archive
    p = tmp_path / "bomb.npz"
    with zipfile.ZipFile(p, "w") as z:
        hdr = io.BytesIO()
        np.lib.format.write_array_header_1_0(
            hdr, {"descr": "<f8", "fortran_order": False, "shape": (n, n)})
        z.writestr("M.npy", hdr.getvalue())  # the header alone (magic included)
    refused(capsys, ["modes", str(p)], "bomb.npz", "GiB estimated")
    m = tmp_path / "big_M.mtx"
    m.write_text("%%MatrixMarket matrix coordinate real general\n3 3 100000000000\n1 1 1\n")
    (tmp_path / "big_K.mtx").write_text(
        "%%MatrixMarket matrix coordinate real general\n3 3 1\n1 1 1\n")
    refused(capsys, ["modes", str(m)], "big_M.mtx", "TiB estimated")


def test_dense_modal_analysis_of_a_large_model_refused(tmp_path, capsys):
    p = tmp_path / "large.toml"  # 33,123 DOF: Lanczos is fine, dense eigh is 24 GiB
    p.write_text('base = "ch6"\nname = "large"\n[structure]\nn_a = 60\nn_b = 60\n'
                 'elements_per_member = 2\n')
    refused(capsys, ["modes", str(p), "--n-modes", "20000"], "--n-modes", "dense eigh")


def test_sweep_workers_refused(capsys):
    refused(capsys, ["sweep", "lqr_fuel", "--workers", "100000"], "--workers",
            "100000 local worker processes")


def test_points_file_size_checked_before_reading(tmp_path, monkeypatch, capsys):
    import json

    p = tmp_path / "pts.json"
    p.write_text(json.dumps([{"rho": 1.0 + k * 1e-6} for k in range(10_000)]))  # ~190 KB
    monkeypatch.setenv(budget.BUDGET_ENV, "1")  # 1 MiB: below 20 x the file's size
    refused(capsys, ["sweep", "lqr_fuel", "--points", str(p)], "--points", "points file")


def test_budget_above_the_machine_memory_is_refused(monkeypatch, capsys):
    """A budget the machine cannot give admits sizes that end in a MemoryError; it is
    refused, and the default is at most the machine's memory."""
    mem = budget.machine_memory_bytes()
    assert mem is not None and mem > 0
    monkeypatch.setenv(budget.BUDGET_ENV, str(2 * mem / 2**20))
    with pytest.raises(InputError, match="at most the machine's memory"):
        budget.budget_mb()
    one_line_error(capsys, ["modes"], budget.BUDGET_ENV, "at most the machine's memory")
    monkeypatch.setenv(budget.BUDGET_ENV, str(0.5 * mem / 2**20))
    assert budget.budget_mb() == 0.5 * mem / 2**20
    monkeypatch.delenv(budget.BUDGET_ENV)
    monkeypatch.setattr(budget, "machine_memory_bytes", lambda: 1024 * 2.0**20)
    assert budget.budget_mb() == 1024.0


def test_verify_sizes_its_lq_transcription_before_any_check(tmp_path, capsys):
    """A rigid-body mode beside a 3000 rad/s mode: the finite-horizon LQ check's QP spans
    the rigid mode's slow decay in steps of the fast one (879,258 steps, 22.9 GiB); it
    ended in std::bad_alloc with no output, and is now refused before any check runs."""
    import numpy as np

    np.savez(tmp_path / "rk.npz", frequencies=np.array([0.0, 3000.0]),
             shapes=np.array([[0.7, 0.7], [0.7, -0.7]]), dofs=np.array([[1, 1], [2, 1]]))
    case = tmp_path / "rk.toml"
    case.write_text('name = "rigid_khz"\n[structure]\nkind = "modal"\npath = "rk.npz"\n'
                    '[modes]\ncomputed = 2\ncontrolled = 2\n[actuators]\n'
                    'dofs = [[1, 1], [2, 1]]\n[initial_condition]\nimpulse_dof = [1, 1]\n'
                    '[lqr]\ndt = 1e-5\nhorizon = 0.01\n')
    refused(capsys, ["verify", str(case)], "check lqr.finite_horizon_qp",
            "QP of 879,258 steps x 4 states", seconds=5)
    # the packaged cases' QPs are within the default budget (240-354 MiB estimated)
    from imsc_opt.verify import prepare

    for name in ("ch6", "beam", "free"):
        prepare(name)
