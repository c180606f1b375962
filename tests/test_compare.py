"""``imsc-opt compare-solvers``: every backend on the same global problem."""

from __future__ import annotations

import csv
import io
import json

from imsc_opt.cli import main
from imsc_opt.compare import compare_solvers


def test_backends_agree_on_the_same_transcription():
    """Same LP at K steps: every optimal backend gives the same objective (to its own
    tolerance, 1e-6 relative: the loosest of the tightened defaults is SCS's 1e-9 on
    scaled rows), above the certified continuous optimum by the O(h^2) grid error."""
    rep = compare_solvers("ch6", steps=[300], solvers=["highs", "clarabel", "ipopt"],
                          repeats=1)
    ok = [r for r in rep["rows"] if r["status"] == "optimal"]
    assert {r["solver"] for r in ok} == {"highs", "clarabel", "ipopt"}
    objs = [r["objective"] for r in ok]
    assert max(objs) - min(objs) <= 1e-6 * min(objs)
    assert all(r["error"] > 0 for r in ok)  # the grid can only cost more
    assert rep["reference"]["gap"] < 1e-6


def test_cli_csv_and_unavailable(capsys, monkeypatch):
    import imsc_opt.compare as cmp

    monkeypatch.setattr(cmp, "available_solvers", lambda: ["highs"])
    assert main(["compare-solvers", "--steps", "200", "--solvers", "highs,scs",
                 "--repeats", "1", "--csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    status = {r["solver"]: r["status"] for r in rows}
    assert status == {"highs": "optimal", "scs": "unavailable"}


def test_cli_bad_solver(capsys):
    assert main(["compare-solvers", "--solvers", "gurobi"]) == 2
    assert "--solvers" in capsys.readouterr().err


def test_json(capsys):
    assert main(["compare-solvers", "--steps", "200", "--solvers", "highs", "--repeats", "2",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    r = d["rows"][0]
    assert len(r["times"]) == 2 and r["iterations"] is not None
    assert d["reference"]["certified"] is True
    assert d["reference"]["terminal_error"] <= 1e-9


def test_uncertified_reference_exits_3_with_one_line(capsys, monkeypatch):
    """If the reference optimum cannot be certified (forced: a width tolerance no interval
    meets), the command prints no table: exit 3, one line naming the reason."""
    import imsc_opt.optimum.nlp as nlp

    real = nlp.certified_switch_times
    monkeypatch.setattr(nlp, "certified_switch_times",
                        lambda p, lp, **kw: real(p, lp, **{**kw, "width_tol": 1e-300,
                                                           "rounds": 0}))
    assert main(["compare-solvers", "--steps", "200", "--solvers", "highs",
                 "--repeats", "1"]) == 3
    cap = capsys.readouterr()
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert lines[-1].startswith("imsc-opt compare-solvers: solver failure: minimum fuel "
                                "not certified") and "wider than" in lines[-1]
    assert all(ln.startswith("[") for ln in lines[:-1])       # progress lines only
