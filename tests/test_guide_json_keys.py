"""The JSON keys the output page of the user guide lists are the keys the commands write.

``docs/guide/output.rst`` lists, per command, the top-level keys of its ``--json``
output.  For the commands that run in seconds, each key the page lists at the top level
(outside parentheses, before the first ``;``, which starts the keys of another form of the
command) must be a key of a fresh run's JSON (``verify`` on a case file that runs the
``structure`` group only, ``compare-solvers`` on one small LP); the keys listed for
``gap``, ``report`` and ``calibrate`` (minutes of work each) are not checked here.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "guide" / "output.rst"
#: page bullet -> a quick command line of that form
QUICK = {
    "modes --json": ["modes", "ch6", "--json"],
    "actuators --json": ["actuators", "ch6", "--json"],
    "lqr --json": ["lqr", "--omega", "2,5", "--rho", "4", "--json"],
    "minfuel --omega ... --json": ["minfuel", "--omega", "2", "--x0", "0.1", "0.3",
                                   "--bound", "1", "--horizon", "5", "--json"],
    "minfuel [CASE] --json": ["minfuel", "ch6", "--json"],
    "verify --json": ["verify", "{structure_only}", "--json"],
    "compare-solvers --json": ["compare-solvers", "--steps", "100", "--solvers", "highs",
                               "--repeats", "1", "--json"],
}
#: a case file whose campaign is quick (the structure checks only)
STRUCTURE_ONLY = 'base = "ch6"\nname = "structure-only"\n[checks]\nrun = ["structure"]\n'


def listed_keys(bullet: str) -> list[str]:
    """The top-level keys of one bullet: ````key```` at parenthesis depth 0, before the
    first ``;`` at depth 0."""
    body = bullet.split(":", 1)[1]
    depth, top = 0, []
    for tok in re.finditer(r"``([^`]+)``|[();]", body):
        s = tok.group(0)
        if s == "(":
            depth += 1
        elif s == ")":
            depth -= 1
        elif s == ";" and depth == 0:
            break
        elif depth == 0 and tok.group(1) and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", tok.group(1)):
            top.append(tok.group(1))
    return top


def bullets() -> dict[str, str]:
    text = PAGE.read_text().split("JSON keys\n---------", 1)[1]
    out = {}
    for item in re.split(r"\n(?=\* ``)", text.strip()):
        m = re.match(r"\* ``([^`]+)``", item)
        if m:
            out[m.group(1)] = " ".join(item.split())
    return out


def test_listed_keys_reads_the_top_level():
    assert listed_keys("* ``x --json``: ``a`` (``b``, ``c``), ``d``; for a case ``e``") == [
        "a", "d"]


@pytest.mark.parametrize("form", sorted(QUICK))
def test_the_listed_keys_are_written(form, tmp_path):
    from imsc_opt.cli import main

    page = bullets()
    assert form in page, sorted(page)
    keys = listed_keys(page[form])
    assert len(keys) >= 3, keys
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        case = tmp_path / "structure_only.toml"
        case.write_text(STRUCTURE_ONLY)
        assert main([a.format(structure_only=case) for a in QUICK[form]]) == 0
    data = json.loads(out.getvalue())
    if ", a list with " in page[form].split(";", 1)[0]:  # "``modes``, a list with ``omega``..."
        data = {keys[0]: data[keys[0]], **data[keys[0]][0]}
    missing = [k for k in keys if k not in data]
    assert not missing, f"{form}: listed on the page, not in the JSON: {missing}"
