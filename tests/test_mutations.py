"""Mutation harness: planted faults that the verification must catch.

Each entry of :data:`MUTATIONS` names a file of the package, a snippet of it and the
snippet that replaces it (the fault), and the catcher: the check of ``imsc-opt verify``
that must FAIL, or the test of this suite that must fail.  The fault is applied to a
copy of the package in ``tmp_path`` (the tree copied, the file's text edited), and the
catcher runs in a subprocess with ``PYTHONPATH`` at the copy: the package under test is
never touched.

``imsc-opt verify`` runs on :func:`small_case`, the Ch. VI lattice with three controlled
modes (every check applies; ~10 s for the gap and anatomy groups), or on ch6 itself where
the fault is about the report's own case.  The table (fault -> catcher) is printed by
``python tests/test_mutations.py``.

A guard that decides what counts as certified is caught by its test in
``tests/test_guards.py``, run against the mutated copy.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutation:
    """One planted fault.

    Attributes
    ----------
    name : str
        What the fault does.
    path : str
        File under ``imsc_opt/``.
    original, mutated : str
        The snippet (it must occur exactly once) and its replacement.
    catcher : str
        A check name (``group.check``: ``imsc-opt verify`` must report it FAIL) or a test
        (``tests/test_x.py::test_y``: it must fail on the mutated copy).
    case : str
        ``"small"`` (:func:`small_case`) or a packaged case, for a check catcher.
    groups : tuple
        The check groups run (``[checks] run`` of the case file).
    """

    name: str
    path: str
    original: str
    mutated: str
    catcher: str
    case: str = "small"
    groups: tuple = ()


MUTATIONS = (
    Mutation("default weights (5.18, 5.19) in reverse order", "minfuel/bounds.py",
             "    return a\n\n\n@dataclass(frozen=True)\nclass ModalBounds",
             "    return a[::-1]\n\n\n@dataclass(frozen=True)\nclass ModalBounds",
             "minfuel.weights_5_18_5_19", groups=("minfuel",)),
    Mutation("J_box reported 1e-6 below its control's fuel", "anatomy/box.py",
             "fuel=float(h * np.abs(u2).sum())", "fuel=float(h * np.abs(u2).sum()) * (1 - 1e-6)",
             "anatomy.box_upper_feasible", groups=("anatomy",)),
    Mutation("J_box's lower bound with half the penalty", "anatomy/box.py",
             "penalty = boxterm + float(M @ (chord + err))",
             "penalty = boxterm + 0.5 * float(M @ (chord + err))",
             "anatomy.box_lower_bound", groups=("anatomy",)),
    Mutation("loss_box inverted (J_global / J_box)", "anatomy/rungs.py",
             "lo, lb = J_imsc / J_box, J_box / J_global",
             "lo, lb = J_imsc / J_box, J_global / J_box",
             "anatomy.ladder_and_losses", groups=("anatomy",)),
    Mutation("allocated bounds 1 % outside the polytope", "anatomy/allocation.py",
             "return Allocation(bounds=tuple(float(v) for v in N)",
             "return Allocation(bounds=tuple(1.01 * float(v) for v in N)",
             "anatomy.allocated_bounds", groups=("anatomy",)),
    Mutation("Farkas proof with half the penalty", "anatomy/min_time.py",
             "best = max(lin, -lin) - pen - margin",
             "best = max(lin, -lin) - 0.5 * pen - margin",
             "anatomy.minimum_time_farkas", groups=("anatomy",)),
    Mutation("coupled minimum time reported 10 % short", "anatomy/min_time.py",
             "    T_up = b\n", "    T_up = 0.9 * b\n",
             "anatomy.minimum_time_reachable", groups=("anatomy",)),
    Mutation("dual path solves the problem from 1.01 x0", "optimum/entry.py",
             "d = dual_optimum(sc.problem, minimum_time=method == \"dual\")",
             "d = dual_optimum(__import__('dataclasses').replace(sc.problem, x0=1.01 * "
             "sc.problem.x0), minimum_time=method == \"dual\")",
             "gap.dual_path_agrees", groups=("gap",)),
    Mutation("J_global_all_modes with the controlled modes only", "gap.py",
             "global_problem(setup, M, T, residual=True)",
             "global_problem(setup, M, T, residual=False)",
             "gap.all_modes_optimum", groups=("gap",)),
    Mutation("norm-one upper bound with ||C||_1 for ||C^-1||_1", "gap.py",
             "return float(sum(L)) / norm1, inv_norm1 * J_modal",
             "return float(sum(L)) / norm1, norm1 * J_modal",
             "gap.norm_one_upper_side", groups=("gap",)),
    Mutation("an actuator column nearly duplicating another (cond 1e7)", "control_setup.py",
             "        C = modal.shapes[:, :c].T @ B\n        check = analyse_actuators(",
             "        B[:, -1] = B[:, 0] + 1e-7 * B[:, -1]\n"
             "        C = modal.shapes[:, :c].T @ B\n        check = analyse_actuators(",
             "actuators.case_set_regular", groups=("actuators",)),
    Mutation("a check that always says n/a", "verify/weights_checks.py",
             "    from imsc_opt.verify.minfuel_checks import _designs, _inverse_columns\n",
             "    from imsc_opt.verify.result import not_applicable\n"
             "    return not_applicable('minfuel.weights_5_18_5_19', 'planted')\n",
             "minfuel.weights_5_18_5_19", case="ch6", groups=("minfuel",)),
    Mutation("refinement keeps a lower bound above its upper bound",
             "optimum/nlp/certified.py", "        if excess > allow:",
             "        if False and excess > allow:",
             "tests/test_guards.py::test_refinement_refuses_a_lower_bound_above_the_kept_upper"),
    Mutation("minimum time's upper end without its exact correction", "anatomy/min_time.py",
             "        return up if up.feasible else None", "        return up",
             "tests/test_guards.py::test_minimum_time_upper_end_needs_a_feasible_correction"),
    Mutation("atlas summary counts every row as certified", "atlas/summary.py",
             '    cert = _with(rows, "J_global", "J_global_lower")', "    cert = rows",
             "tests/test_guards.py::test_atlas_summary_counts_only_certified_rows"),
    Mutation("fuel derivative 0.1 % off", "sensitivity/switch_times.py",
             "    d_fuel = (dN[None, :] / w[:, None]",
             "    d_fuel = 1.001 * (dN[None, :] / w[:, None]",
             "sensitivity.derivative_vs_difference", groups=("sensitivity",)),
    Mutation("second derivative of sin with the wrong curvature sign",
             "sensitivity/terminal_offset.py",
             "return Jet(s, c * self.d, c * self.dd - s * self.d * self.d)",
             "return Jet(s, c * self.d, c * self.dd + s * self.d * self.d)",
             "sensitivity.offset_predictor", groups=("sensitivity",)),
    Mutation("tolerance bracket's inner end reported past the root", "sensitivity/tolerance.py",
             "    return float(root), (lo, hi, float(vals[k - 1]), float(vals[k]))",
             "    return float(root), (hi, hi, float(vals[k - 1]), float(vals[k]))",
             "sensitivity.tolerance_bracket", groups=("sensitivity",)),
    Mutation("jitter rate without the factor 1/2", "sensitivity/tolerance.py",
             "        rate = du * du / (2.0 * E0)", "        rate = du * du / E0",
             "sensitivity.jitter_rate", groups=("sensitivity",)),
    Mutation("time-optimal bracket's upper end reported as its lower",
             "sensitivity/coupled_time_optimal.py",
             "        T_up=float(T_up), seed_switches=", "        T_up=float(T_lo), "
             "seed_switches=", "sensitivity.time_optimal_bracket", groups=("sensitivity",)),
    Mutation("switch-time derivative's Frechet term without the arc length",
             "sensitivity/coupled_switch_times.py",
             "expm_frechet(Z * h, dZ * h, compute_expm=False)",
             "expm_frechet(Z * h, dZ, compute_expm=False)",
             "sensitivity.time_optimal_derivatives", groups=("sensitivity",)),
    Mutation("coupled residual energy weighed with the nominal frequencies",
             "sensitivity/coupled_residual.py",
             "return modal_energy(x, w * f, w_ref) / E_ref",
             "return modal_energy(x, w, w_ref) / E_ref",
             "sensitivity.coupled_residual_propagation", groups=("sensitivity",)),
    Mutation("spillover propagated from the uncontrolled modes' initial state",
             "sensitivity/structure_perturb.py",
             "forced = propagate_forces(w[c:], P[c:], np.zeros((w.size - c, 2)), forces)",
             "forced = propagate_forces(w[c:], P[c:], np.asarray(x0, float)[c:], forces)",
             "sensitivity.structure_physical.stiffness_plus_5pct", groups=("sensitivity",)),
)


def small_case(groups: tuple = ()) -> str:
    """The Ch. VI lattice with three controlled modes (four computed), actuators at
    grid ``(-2,-1) (0,1) (2,-1)``, impulse at node 7 (every controlled mode excited):
    the TOML text, with ``[checks] run = groups``."""
    text = (ROOT / "imsc_opt/data/cases/ch6.toml").read_text(encoding="utf-8")
    for a, b in (('name = "ch6"', 'name = "small"'), ("computed = 12", "computed = 4"),
                 ("controlled = 6", "controlled = 3"),
                 ('set = "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"',
                  'set = "-2,-1,1;0,1,1;2,-1,1"'),
                 ("impulse_node = 8", "impulse_node = 7")):
        assert text.count(a) == 1, a
        text = text.replace(a, b)
    if groups:
        text += "\n[checks]\nrun = [" + ", ".join(f'"{g}"' for g in groups) + "]\n"
    return text


def _copy_package(dest: Path) -> Path:
    shutil.copytree(ROOT / "imsc_opt", dest / "imsc_opt",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dest


def apply(m: Mutation, dest: Path) -> Path:
    """A copy of the package under ``dest`` with the fault ``m`` applied."""
    pkg = _copy_package(dest)
    f = pkg / "imsc_opt" / m.path
    text = f.read_text(encoding="utf-8")
    assert text.count(m.original) == 1, f"{m.path}: the snippet of {m.name!r} is not unique"
    f.write_text(text.replace(m.original, m.mutated), encoding="utf-8")
    return pkg


def _env(pkg: Path) -> dict:
    return {**os.environ, "PYTHONPATH": str(pkg), "PYTHONDONTWRITEBYTECODE": "1"}


def run_verify(pkg: Path, m: Mutation, work: Path) -> subprocess.CompletedProcess:
    if m.case == "small":
        case = work / "small.toml"
        case.write_text(small_case(m.groups), encoding="utf-8")
        args = [str(case)]
    else:
        text = (ROOT / f"imsc_opt/data/cases/{m.case}.toml").read_text(encoding="utf-8")
        case = work / f"{m.case}.toml"
        case.write_text(text.replace("beam_modes_m1.op2", str(ROOT / "imsc_opt/data/cases/"
                                                               "beam_modes_m1.op2"))
                        + "\n[checks]\nrun = [" + ", ".join(f'"{g}"' for g in m.groups)
                        + "]\n", encoding="utf-8")
        args = [str(case)]
    return subprocess.run([sys.executable, "-m", "imsc_opt", "verify", "--quiet", "--json",
                           *args], capture_output=True, text=True, cwd=work, env=_env(pkg),
                          timeout=600)


def run_test(pkg: Path, m: Mutation, work: Path) -> subprocess.CompletedProcess:
    tests = work / "tests"
    tests.mkdir()
    for name in ("conftest.py", "hypothesis_profiles.py", m.catcher.split("::")[0]
                 .removeprefix("tests/")):
        shutil.copy(ROOT / "tests" / name, tests / name)
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p",
                           "no:cacheprovider", m.catcher], capture_output=True, text=True,
                          cwd=work, env=_env(pkg), timeout=600)


def test_the_copy_is_what_runs(tmp_path):
    """The subprocess imports the copy, not this checkout (else no fault would take)."""
    pkg = _copy_package(tmp_path / "pkg")
    out = subprocess.run([sys.executable, "-c", "import imsc_opt; print(imsc_opt.__file__)"],
                         capture_output=True, text=True, cwd=tmp_path, env=_env(pkg),
                         timeout=60).stdout
    assert Path(out.strip()).resolve().is_relative_to(pkg.resolve())


def test_unmutated_small_case_passes(tmp_path):
    """Without a fault every check the harness relies on passes on the small case (so a
    FAIL under a mutation is the fault's doing)."""
    case = tmp_path / "small.toml"
    case.write_text(small_case(("minfuel", "gap", "anatomy", "actuators", "sensitivity")),
                    encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "imsc_opt", "verify", "--quiet", "--json",
                           str(case)], capture_output=True, text=True, cwd=tmp_path,
                          env=_env(ROOT), timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    d = json.loads(proc.stdout)
    st = {c["name"]: c["status"] for c in d["checks"]}
    wanted = {m.catcher for m in MUTATIONS if m.case == "small" and "::" not in m.catcher}
    assert {st.get(n) for n in wanted} == {"pass"}, {n: st.get(n) for n in wanted}


@pytest.mark.parametrize("m", MUTATIONS, ids=[m.catcher.rsplit(":", 1)[-1] + "|" + m.path
                                              for m in MUTATIONS])
def test_planted_fault_is_caught(m, tmp_path):
    pkg = apply(m, tmp_path / "pkg")
    work = tmp_path / "work"
    work.mkdir()
    if "::" in m.catcher:
        proc = run_test(pkg, m, work)
        assert proc.returncode == 1, (m.name, proc.stdout[-3000:], proc.stderr[-2000:])
        assert "1 failed" in proc.stdout, proc.stdout[-2000:]
        return
    proc = run_verify(pkg, m, work)
    assert proc.returncode == 1, (m.name, proc.returncode, proc.stdout[-3000:],
                                  proc.stderr[-2000:])
    d = json.loads(proc.stdout)
    st = {c["name"]: c for c in d["checks"]}
    assert m.catcher in st, (m.name, sorted(st))
    assert st[m.catcher]["status"] == "fail", (m.name, st[m.catcher])
    # the check measured the fault (it did not merely crash on it)
    assert not st[m.catcher]["detail"].startswith("raised"), (m.name, st[m.catcher])


def table() -> str:
    """The harness' table (fault -> catcher), as Markdown."""
    rows = ["| planted fault | file | caught by |", "|---|---|---|"]
    rows += [f"| {m.name} | `imsc_opt/{m.path}` | `{m.catcher}` |" for m in MUTATIONS]
    return "\n".join(rows)


if __name__ == "__main__":
    print(table())
