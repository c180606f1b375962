"""Every key of the case schema is used: changing it changes some command's output.

The keys are enumerated from the schema itself (:class:`imsc_opt.case_file.CaseModel`), so a
key added to the schema without a command reading it fails :func:`test_every_key_is_covered`,
and a key a command stops reading fails its row of :func:`test_changing_a_key_changes_output`.
Each row edits one key (plus, where the schema ties keys together, the keys that must agree
with it) of a copy of the ``ch6`` case and compares a command's output with the unedited
case's.  The comparisons are between two runs of the program, so no value is copied from its
output.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import BaseModel

from imsc_opt.case_file import CaseModel

FIVE = "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1"  # five of the six ch6 actuators (regular)


def schema_keys(model: type[BaseModel] = CaseModel, prefix: str = "") -> list[str]:
    """Dotted leaf keys of the schema (sub-tables recursed into)."""
    out = []
    for name, field in model.model_fields.items():
        ann = field.annotation
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += schema_keys(ann, f"{prefix}{name}.")
        else:
            out.append(f"{prefix}{name}")
    return out


def _model_file(tmp_path: Path) -> str:
    from imsc_opt.structure.io import save_model
    from imsc_opt.structure.lattice import LatticeParams, build_lattice

    p = tmp_path / "small.npz"
    save_model(p, build_lattice(LatticeParams(n_a=2, n_b=2)))
    return str(p)


#: key -> (edits of the case, command). Each edit is {dotted key: new value}.
CHANGES = {
    "name": ({"name": "renamed"}, "modes"),
    "description": ({"description": "another description"}, "report-case"),
    "structure.kind": ({"structure.kind": "file", "structure.path": "@model"}, "modes"),
    "structure.path": ({"structure.kind": "file", "structure.path": "@model"}, "modes"),
    "structure.configuration": ({"structure.configuration": "free"}, "modes"),
    "structure.n_a": ({"structure.n_a": 2, "actuators.set": "-1,-1,1;0,-1,1;1,-1,1;-1,1,1;"
                       "0,1,1;1,1,1"}, "modes"),
    "structure.n_b": ({"structure.n_b": 4}, "modes"),
    "structure.elements_per_member": ({"structure.elements_per_member": 2}, "modes"),
    "structure.member_length": ({"structure.member_length": 10.0}, "modes"),
    "structure.shear_model": ({"structure.shear_model": "euler"}, "modes"),
    "structure.rotary_inertia": ({"structure.rotary_inertia": False}, "modes"),
    "structure.torsional_inertia": ({"structure.torsional_inertia": False}, "modes"),
    "structure.density_is_weight": ({"structure.density_is_weight": False}, "modes"),
    "structure.gravity": ({"structure.gravity": 100.0}, "modes"),
    "structure.beam.width": ({"structure.beam.width": 3.0}, "modes"),
    "structure.beam.thickness": ({"structure.beam.thickness": 0.3}, "modes"),
    "structure.beam.E": ({"structure.beam.E": 20.0e6}, "modes"),
    "structure.beam.nu": ({"structure.beam.nu": 0.1}, "modes"),
    "structure.beam.density": ({"structure.beam.density": 0.2}, "modes"),
    "structure.beam.torsion_factor": ({"structure.beam.torsion_factor": 0.6}, "modes"),
    "structure.block.size": ({"structure.block.size": 3.0}, "modes"),
    "structure.block.mass": ({"structure.block.mass": 0.5}, "modes"),
    "structure.block.inertia_x": ({"structure.block.inertia_x": 1.0}, "modes"),
    "structure.block.inertia_y": ({"structure.block.inertia_y": 1.0}, "modes"),
    "structure.cable.length": ({"structure.cable.length": 40.0}, "modes"),
    "structure.cable.diameter": ({"structure.cable.diameter": 0.1}, "modes"),
    "structure.cable.density": ({"structure.cable.density": 1.0}, "modes"),
    "structure.cable.members_per_branch": ({"structure.cable.members_per_branch": 2,
                                            "structure.cable.elements_per_member": 2},
                                           "modes"),
    "structure.cable.elements_per_member": ({"structure.cable.elements_per_member": 3},
                                            "modes"),
    "structure.cable.attach_nodes": ({"structure.cable.attach_nodes": [12, 14]}, "modes"),
    "structure.cable.pretension": ({"structure.cable.pretension": 50.0}, "modes"),
    "modes.computed": ({"modes.computed": 8}, "modes"),
    "modes.controlled": ({"modes.controlled": 5, "actuators.set": FIVE}, "lqr"),
    "actuators.set": ({"actuators.set": "-2,1,1;0,1,1;2,1,1;-2,-1,1;0,-1,1;2,-1,1"},
                      "actuators"),
    "actuators.dofs": ({"actuators.set": "", "actuators.dofs": [[1, 1], [3, 1], [5, 1],
                                                                [11, 1], [13, 1], [14, 1]]},
                       "lqr"),
    "actuators.bounds": ({"actuators.bounds": [150.0]}, "gap"),
    # five actuators for six modes: IMSC does not apply, gap gives the coupled optimum
    "actuators.coupled_only": ({"actuators.set": FIVE, "actuators.coupled_only": True},
                               "gap"),
    # a rigid translation of the free lattice (K q = 0): the modal state shifts to it
    "target": ({"structure.configuration": "free",
                "target": {"dofs": [[n, 1] for n in range(1, 16)],
                           "displacement": [0.5] * 15}}, "modes"),
    "initial_condition.impulse_node": ({"initial_condition.impulse_node": 3}, "modes"),
    "initial_condition.dof": ({"initial_condition.dof": 2}, "modes"),
    "initial_condition.magnitude": ({"initial_condition.magnitude": 2.0}, "modes"),
    "initial_condition.impulse_dof": ({"initial_condition.impulse_dof": [3, 1]}, "lqr"),
    "initial_condition.direction": ({"initial_condition.impulse_dof": [[8, 1], [8, 2]],
                                     "initial_condition.direction": [1.0, 0.5]}, "lqr"),
    "initial_condition.modal_displacement": (
        {"initial_condition.modal_displacement": [1e-3] * 12}, "lqr"),
    "initial_condition.modal_velocity": ({"initial_condition.modal_velocity": [0.1] * 12},
                                         "lqr"),
    "initial_condition.field": ({"initial_condition.field": "@field"}, "lqr"),
    "lqr.dt": ({"lqr.dt": 2e-3}, "lqr"),
    "outputs.dofs": ({"outputs.dofs": [[8, 1]]}, "lqr"),
    "lqr.rho": ({"lqr.rho": 8.0}, "lqr"),
    "lqr.structural_damping": ({"lqr.structural_damping": 0.02}, "lqr"),
    "lqr.horizon": ({"lqr.horizon": 3.0}, "lqr"),
    "minfuel.horizon": ({"minfuel.horizon": 8.0}, "gap"),
    "checks.run": ({"checks.run": ["modal"]}, "verify"),
    "checks.tolerances": ({"checks.tolerances": {"modal.mass_orthonormality": 1e-300}}, "verify"),
}


def test_every_key_is_covered():
    assert sorted(CHANGES) == sorted(schema_keys())


def _toml_value(v) -> str:
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return json.dumps(v)


def _case_file(tmp_path: Path, edits: dict, name: str) -> str:
    tables: dict[str, list[str]] = {}
    top = ['base = "ch6"', f'name = "{edits.get("name", "edited")}"']
    for key, v in edits.items():
        if key == "name":
            continue
        if v == "@model":
            v = _model_file(tmp_path)
        if v == "@field":  # an initial velocity of node 8's w: the impulse's, doubled
            v = str(tmp_path / "field.csv")
            Path(v).write_text("grid,component,displacement,velocity\n8,1,0,2\n")
        table, _, leaf = key.rpartition(".")
        (tables.setdefault(table, []) if table else top).append(f"{leaf} = {_toml_value(v)}")
    text = "\n".join(top) + "\n" + "".join(
        f"\n[{t}]\n" + "\n".join(lines) + "\n" for t, lines in tables.items())
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return str(p)


def _output(command: str, case: str, monkeypatch) -> object:
    if command == "modes":
        from imsc_opt.cli.modes_cmd import modes_report

        return modes_report(case)
    if command == "actuators":
        from imsc_opt.cli.actuators_cmd import actuators_report

        return actuators_report(case)
    if command == "lqr":
        from imsc_opt.cli.lqr_cmd import lqr_case_report

        return lqr_case_report(case)
    if command == "gap":
        from imsc_opt.cli.gap_cmd import gap_report

        return gap_report(case, steps=200, anatomy=False)
    if command == "verify":
        import imsc_opt.verify as verify
        from imsc_opt.cli.verify_cmd import verify_cases

        # the structure checks only: checks.run and checks.tolerances act on any check
        monkeypatch.setattr(verify, "CHECK_MODULES", ["imsc_opt.verify.structure_checks"])
        return verify_cases([case])
    if command == "report-case":
        from imsc_opt.report.render import SECTIONS, build_report, render_markdown

        return render_markdown(build_report(case, sections=[SECTIONS[0]]))
    raise AssertionError(command)


def _comparable(out):
    """The output without the case's name (which the edited copy also changes)."""
    from imsc_opt.cli.output import to_jsonable

    if isinstance(out, str):
        return out.replace("edited", "").replace("ch6", "")
    def strip(v):  # timings differ run to run
        if isinstance(v, dict):
            return {k: strip(x) for k, x in v.items() if k not in ("case", "cases", "seconds")}
        if isinstance(v, list):
            return [strip(x) for x in v]
        return v

    return strip(to_jsonable(out))


@pytest.mark.parametrize("key", sorted(CHANGES))
def test_changing_a_key_changes_output(key, tmp_path, monkeypatch):
    edits, command = CHANGES[key]
    base = _case_file(tmp_path, {}, "base")
    edited = _case_file(tmp_path, edits, "edited")
    before = _output(command, base, monkeypatch)
    after = _output(command, edited, monkeypatch)
    if key == "name":
        assert before["case"] == "edited" and after["case"] == "renamed"
        return
    assert _comparable(before) != _comparable(after), f"{key} changes nothing in {command}"


@pytest.mark.parametrize("command", sorted({c for _e, c in CHANGES.values()}))
def test_an_unchanged_case_gives_the_same_output(command, tmp_path, monkeypatch):
    """The control of the test above: without an edit, two runs compare equal (so an
    inequality there is the key's effect, not noise)."""
    a = _case_file(tmp_path, {}, "a")
    b = _case_file(tmp_path, {}, "b")
    assert _comparable(_output(command, a, monkeypatch)) == \
        _comparable(_output(command, b, monkeypatch))
