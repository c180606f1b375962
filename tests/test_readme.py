"""The README is the front door: short, no history, and every number on it checked.

* its ``imsc-opt gap`` excerpt is a fresh run's output (each quoted line, in order, with
  the numbers compared by the rules of ``tests/report_numbers.py``), and the numbers of the
  sentence after it are the excerpt's;
* its figure is a file the report generator wrote (listed in the manifest of its folder);
* its quick-start commands parse with the installed argument parser;
* the version it cites is the package's.

The set-up commands are checked against ``.ci/run`` by ``tests/test_ci.py``.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
#: at most about 150 lines (a front page, not a manual)
MAX_LINES = 150
#: history has no place in user text: issue numbers, run names, commit hashes, the load
#: (a hash: 7 to 40 hex digits with a letter and a digit among them)
HISTORY = re.compile(r"(?i:\bissue \d+|\brun\d+\b|load average)"
                     r"|\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b")


def _text() -> str:
    return README.read_text(encoding="utf-8")


def _section(text: str, title: str) -> str:
    return text.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def _output_block(text: str) -> tuple[list[str], list[str]]:
    """The ``What you get`` block: the command's argv and the quoted lines."""
    [block] = re.findall(r"```text\n(.*?)```", _section(text, "What you get"), flags=re.S)
    first, *lines = block.rstrip("\n").splitlines()
    assert first.startswith("$ imsc-opt "), first
    return shlex.split(first[len("$ imsc-opt "):]), lines


def quoted_mismatches(quoted: list[str], fresh: str) -> list[str]:
    """Why ``quoted`` (``...`` for omitted lines) is not an excerpt of ``fresh`` (empty:
    it is): each quoted line must match a later line of ``fresh`` word for word, its
    numbers to the rules of :func:`report_numbers.number_mismatches`."""
    from report_numbers import NUMBER, number_mismatches

    out, rest = [], fresh.splitlines()
    for line in quoted:
        if line.strip() == "...":
            continue
        skeleton = NUMBER.sub("#", line)
        hit = next((k for k, ln in enumerate(rest) if NUMBER.sub("#", ln) == skeleton), None)
        if hit is None:
            out.append(f"not in the fresh output (in this order): {line}")
            continue
        out += number_mismatches(line, rest[hit])
        rest = rest[hit + 1:]
    return out


def test_readme_is_short_and_has_no_history():
    text = _text()
    assert len(text.splitlines()) <= MAX_LINES
    assert not HISTORY.findall(text), HISTORY.findall(text)
    assert "|---" not in text  # no tables (benchmarks, results): the site has them
    for title in ("What you get", "Set-up (fresh machine)", "Quick start", "Documentation",
                  "Licence and citation"):
        assert f"\n## {title}\n" in text, title
    assert "python docs/build.py" in _section(text, "Documentation")


def test_the_history_check_can_fail():
    for planted in ("fixed in issue 26", "as in run7", "since 8a38083", "load average 8.5"):
        assert HISTORY.search(planted), planted


def test_the_excerpt_check_can_fail():
    fresh = "a 1\nratio 2.37\nwidth 1.8e-12\n"
    assert quoted_mismatches(["a 1", "...", "width 1.8e-12"], fresh) == []
    assert quoted_mismatches(["ratio 2.35"], fresh)  # another number (beyond a last-digit unit)
    assert quoted_mismatches(["width 1.8e-12", "ratio 2.37"], fresh)  # another order
    assert quoted_mismatches(["ratio J 2.37"], fresh)          # another text


@pytest.mark.slow
def test_the_readme_output_is_a_fresh_run():
    """The excerpt of ``imsc-opt gap`` is what the command prints today (about 30 s), and
    the sentence after it cites the excerpt's ratio and certificate width."""
    from imsc_opt.cli import main

    text = _text()
    argv, quoted = _output_block(text)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        assert main(argv) == 0, err.getvalue()[-2000:]
    bad = quoted_mismatches(quoted, out.getvalue())
    assert not bad, "\n".join(bad)
    # the value column: the last number of the row (the unit column follows it)
    def value(prefix):
        row = next(ln for ln in quoted if ln.startswith(prefix))
        return next(w for w in reversed(row.split()) if w[0].isdigit())

    ratio, width = value("ratio J_imsc / J_global"), value("certificate width")
    prose = " ".join(_section(text, "What you get").split("```text", 1)[1]
                     .split("```", 1)[1].split())
    assert f"IMSC spends {ratio} times the minimum fuel" in prose
    assert f"is {width} wide" in prose


def test_the_readme_figure_is_generated():
    """The figure is a PNG that the report generator wrote: its folder's manifest (written
    by ``imsc-opt report``, regenerated by ``verification/regenerate_reports.py``) lists
    it."""
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", _text())
    assert len(figures) == 1
    path = ROOT / figures[0]
    assert path.suffix == ".png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    manifest = json.loads((path.parent / ".imsc-opt-report.json").read_text())
    assert path.name in manifest["files"]


def test_the_quick_start_commands_parse():
    """Each quick-start command is a valid ``imsc-opt`` command line (parsed, not run: the
    fresh-clone run follows them)."""
    from imsc_opt.cli import build_parser

    [block] = re.findall(r"```bash\n(.*?)```", _section(_text(), "Quick start"), flags=re.S)
    commands = [ln.split("#", 1)[0].strip() for ln in block.strip().splitlines()]
    assert len(commands) == 5
    parser = build_parser()
    for cmd in commands:
        argv = shlex.split(cmd)
        assert argv[0] == ".venv/bin/imsc-opt", cmd
        parser.parse_args(argv[1:])
    assert any(shlex.split(c)[1] == "gap" for c in commands)


def test_the_cited_version_is_the_packages():
    from imsc_opt.version import __version__

    cites = re.findall(r"version (\d+\.\d+\.\d+)", _section(_text(), "Licence and citation"))
    assert cites == [__version__]


def test_the_guide_and_the_changelog_have_no_history():
    """User text describes the toolkit as it is: the user-guide pages and the changelog
    carry no issue numbers, run names, commit hashes or machine loads either."""
    pages = [ROOT / "CHANGELOG.md", *sorted((ROOT / "docs" / "guide").glob("*.rst"))]
    found = {p.name: HISTORY.findall(p.read_text(encoding="utf-8")) for p in pages}
    assert not {k: v for k, v in found.items() if v}, found
