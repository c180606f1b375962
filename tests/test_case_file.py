"""TOML case files: the packaged cases, inheritance, validation messages."""

from __future__ import annotations

import pytest

from imsc_opt.cases import PACKAGED_NAMES, load_case
from imsc_opt.errors import InputError
from imsc_opt.reference import table


def test_packaged_cases_load():
    for name in PACKAGED_NAMES:
        c = load_case(name)
        assert c.name == name
        assert c.n_actuators == c.controlled_modes or (c.coupled_only and name == "two_mass")
        if name not in ("beam", "two_mass"):  # the lattice cases of Ch. VI
            assert len(c.actuators) == c.controlled_modes == 6
    assert load_case("beam").is_modal and load_case("beam").controlled_modes == 4
    assert load_case().name == "ch6"
    bounds = [load_case(f"ch6-m{m:g}").actuator_bounds[0] for m in table("table_6_2")["bounds"]]
    assert bounds == table("table_6_2")["bounds"]
    assert load_case("free").lattice.configuration == "free"
    assert load_case("ch6").bounds() == (100.0,) * 6


def test_default_case_reproduces_its_documented_model():
    s = load_case("ch6").structure()
    assert s.n_dof == 45


def write(tmp_path, text, name="case.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_user_case_file_with_base_and_model_file(tmp_path):
    from imsc_opt.structure.io import save_model
    from imsc_opt.structure.lattice import build_lattice

    save_model(tmp_path / "m.npz", build_lattice())
    p = write(tmp_path, 'name = "mine"\n[structure]\nkind = "file"\npath = "m.npz"\n'
                        '[actuators]\nset = ""\n')
    c = load_case(str(p))
    assert c.model_file == str(tmp_path / "m.npz") and c.structure().n_dof == 45
    p2 = write(tmp_path, 'base = "ch6"\nname = "heavier"\n[structure.block]\nmass = 0.5\n',
               "b.toml")
    c2 = load_case(str(p2))
    assert c2.lattice.block.mass == 0.5 and c2.lattice.block.size == 4.748


@pytest.mark.parametrize("text,key", [
    ('name = "x"\ncolour = 3\n', "colour"),
    ('name = "x"\n[structure]\nn_a = "four"\n', "structure.n_a"),
    ('name = "x"\n[structure]\nn_a = 0\n', "structure.n_a"),
    ('description = "no name"\n', "name"),
    ('name = "x"\n[lqr]\nrho = 0\n', "lqr.rho"),
    ('name = "x"\n[lqr]\nhorizon = inf\n', "lqr.horizon"),
    ('name = "x"\n[actuators]\nset = "0,0,1"\n', "actuators.set"),
    ('name = "x"\n[actuators]\nset = "0,0,1;0,0,9"\n', "actuators.set"),
    ('name = "x"\n[actuators]\nbounds = [-1.0]\n', "actuators.bounds"),
    ('name = "x"\n[structure]\nkind = "file"\n', "structure.path"),
    ('name = "x"\n[structure.beam]\nnu = 0.7\n', "structure.beam.nu"),
    ('name = "x"\n[checks]\nrun = ["lqr", "astrology"]\n', "checks.run"),
    ('name = "x"\n[structure.cable]\nattach_nodes = [1, 2]\n', "structure.cable.attach_nodes"),
])
def test_bad_case_files_name_the_key(tmp_path, text, key):
    p = write(tmp_path, text)
    with pytest.raises(InputError) as exc:
        load_case(str(p))
    assert f"'{key}" in str(exc.value), str(exc.value)


def test_invalid_toml_and_missing_file(tmp_path):
    with pytest.raises(InputError, match="valid TOML"):
        load_case(str(write(tmp_path, "name = \n")))
    with pytest.raises(InputError, match="existing case file"):
        load_case(str(tmp_path / "nope.toml"))


def test_check_selection_and_tolerance_override(tmp_path):
    from imsc_opt.verify import run_campaign

    p = write(tmp_path, 'base = "ch6"\nname = "sel"\n[checks]\nrun = ["structure"]\n'
                        '[checks.tolerances]\n"structure.symmetric_matrices" = -1.0\n')
    res = run_campaign(load_case(str(p)))
    assert {c.name.split(".")[0] for c in res.checks} == {"structure"}
    sym = [c for c in res.checks if c.name == "structure.symmetric_matrices"][0]
    assert sym.tolerance == -1.0 and not sym.passed and not res.passed


def test_inherited_relative_paths_stay_with_the_base(tmp_path):
    """``base = "beam"`` elsewhere: the beam's ``beam_modes_m1.op2`` is the packaged one
    (it was looked for beside the new file); a path of the file itself stays its own."""
    from pathlib import Path

    child = load_case(str(write(tmp_path, 'base = "beam"\nname = "beam2"\n')))
    assert Path(child.modal_file) == Path(load_case("beam").modal_file)
    assert Path(child.modal_file).is_file()
    # two levels: a user base in another folder, with its own relative .op2
    import shutil

    (tmp_path / "sub").mkdir()
    shutil.copy(child.modal_file, tmp_path / "sub" / "copy.op2")
    shutil.copy(child.modal_file, tmp_path / "own.op2")
    write(tmp_path / "sub", 'base = "beam"\nname = "mid"\n[structure]\npath = "copy.op2"\n',
          "mid.toml")
    leaf = load_case(str(write(tmp_path, 'base = "sub/mid.toml"\nname = "leaf"\n')))
    assert Path(leaf.modal_file) == tmp_path / "sub" / "copy.op2"
    own = load_case(str(write(tmp_path, 'base = "sub/mid.toml"\nname = "own"\n'
                                        '[structure]\npath = "own.op2"\n')))
    assert Path(own.modal_file) == tmp_path / "own.op2"


def test_a_case_names_itself(tmp_path):
    """A case without ``name`` ran under its base's name; ``description`` is its own too."""
    with pytest.raises(InputError, match="key 'name'"):
        load_case(str(write(tmp_path, 'base = "ch6"\n[lqr]\nrho = 2.0\n')))
    c = load_case(str(write(tmp_path, 'base = "ch6"\nname = "rho2"\n[lqr]\nrho = 2.0\n')))
    assert c.name == "rho2" and c.description == ""
