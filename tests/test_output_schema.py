"""JSON and Parquet outputs name their schema and their units; the readers accept them
(and files written before the header), and refuse a newer version or another kind."""

from __future__ import annotations

import json

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from imsc_opt.cli import main
from imsc_opt.errors import InputError
from imsc_opt.formatting import SCHEMA_VERSION, check_schema, schema_name, with_schema
from imsc_opt.sweep import SweepResult, read_results


def unlabelled(doc: dict) -> list[str]:
    """Top-level keys holding numbers (or lists of numbers) without a unit."""
    def numeric(v):
        if isinstance(v, bool) or v is None:
            return False
        if isinstance(v, (int, float)):
            return True
        return isinstance(v, list) and any(numeric(x) for x in v)

    return [k for k, v in doc.items() if k not in ("schema", "units") and numeric(v)
            and k not in doc["units"]]


JSON_COMMANDS = [
    (["modes"], "modes"),
    (["modes", "free"], "modes"),
    (["actuators"], "actuators"),
    (["lqr"], "lqr"),
    (["lqr", "--omega", "2,3", "--rho", "4"], "lqr"),
    (["minfuel"], "minfuel_case"),
    (["minfuel", "--omega", "3", "--x0", "-0.5", "0.2", "--bound", "1"], "minfuel_mode"),
    (["minfuel", "--table-6-2"], "minfuel_table_6_2"),
    (["gap", "--steps", "400", "--no-anatomy"], "gap"),
    (["calibrate", "--starts", "1"], "calibrate"),
    (["minfuel", "--compare-lqr"], "minfuel_compare_lqr"),
    (["compare-solvers", "--steps", "200", "--solvers", "highs", "--repeats", "1"],
     "compare_solvers"),
]


@pytest.mark.parametrize("argv,kind", JSON_COMMANDS, ids=[" ".join(a) for a, _ in
                                                           JSON_COMMANDS])
def test_json_names_its_schema_and_the_unit_of_every_number(capsys, argv, kind):
    assert main([*argv, "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc)[:2] == ["schema", "units"]
    assert doc["schema"] == f"imsc_opt/{kind}/{SCHEMA_VERSION}"
    assert unlabelled(doc) == []
    tops = {k.split(".")[0].split("[")[0] for k in doc["units"]}
    assert tops <= set(doc), tops - set(doc)   # no unit of a key the document lacks
    assert set(check_schema(doc, kind)) == set(doc) - {"schema", "units"}


def test_the_unit_check_catches_an_unlabelled_number():
    doc = with_schema({"fuel": 1.0, "extra": [1.0, 2.0], "flag": True, "name": "x"}, "demo",
                      {"fuel": "lbf s", "missing": "s"})
    assert doc["units"] == {"fuel": "lbf s"}          # units of absent keys are left out
    assert unlabelled(doc) == ["extra"]


def test_check_schema_accepts_this_version_and_headerless_documents():
    doc = with_schema({"a": 1}, "gap", {"a": "s"})
    assert check_schema(doc, "gap") == {"a": 1}
    assert check_schema({"a": 1}, "gap") == {"a": 1}
    for bad in ("imsc_opt/gap/2", "imsc_opt/modes/1", "other/gap/1", "imsc_opt/gap/x"):
        with pytest.raises(InputError, match="schema version at most"):
            check_schema({**doc, "schema": bad}, "gap", "out.json")
    assert schema_name("gap") == "imsc_opt/gap/1"


def _result():
    rows = tuple({"index": k, "x1": 0.5 * k, "fuel": 1.0 + k, "kind": "R1",
                  "status": "ok", "error": None, "seconds": 0.01} for k in range(3))
    return SweepResult(task="rigid_minfuel", parameters=("x1",), outputs=("fuel", "kind"),
                       rows=rows, column_types={"index": "int", "x1": "float",
                                                "fuel": "float", "kind": "str",
                                                "status": "str", "error": "str",
                                                "seconds": "float"})


def test_parquet_metadata_has_the_schema_and_units_and_reads_back(tmp_path):
    res = _result()
    path = res.write(tmp_path / "r.parquet")
    meta = pq.read_schema(path).metadata
    assert meta[b"imsc_opt.schema"] == b"imsc_opt/rigid_minfuel/1"
    units = json.loads(meta[b"imsc_opt.units"])
    assert units["x1"] == "modal displacement" and units["seconds"] == "s"
    assert "kind" not in units and "status" not in units     # labels carry no unit
    assert [r["fuel"] for r in read_results(path)] == [1.0, 2.0, 3.0]


def test_a_parquet_table_of_a_newer_schema_is_refused(tmp_path):
    t = _result().to_arrow()
    meta = {**t.schema.metadata, b"imsc_opt.schema": b"imsc_opt/rigid_minfuel/2"}
    pq.write_table(t.replace_schema_metadata(meta), tmp_path / "new.parquet")
    with pytest.raises(InputError, match="schema version at most 1"):
        read_results(tmp_path / "new.parquet")
    old = t.replace_schema_metadata({b"imsc_opt.task": b"rigid_minfuel"})  # no header
    pq.write_table(old, tmp_path / "old.parquet")
    assert len(read_results(tmp_path / "old.parquet")) == 3
    assert isinstance(t, pa.Table)


def test_the_atlas_reader_accepts_a_table_with_the_schema(tmp_path):
    """``imsc-opt atlas`` (resume) and ``imsc-opt report --atlas`` read tables through
    :func:`imsc_opt.atlas.run.read_rows`: a table written with the header reads back."""
    from imsc_opt.atlas.run import ID_COLUMN, _write, read_rows

    rows = [{ID_COLUMN: "p1", "status": "ok", "error": None, "seconds": 1.0}]
    _write(rows, tmp_path / "a.parquet")
    meta = pq.read_schema(tmp_path / "a.parquet").metadata
    assert meta[b"imsc_opt.schema"] == b"imsc_opt/gap_point/1"
    back = read_rows(tmp_path / "a.parquet")
    assert [r[ID_COLUMN] for r in back] == ["p1"]
