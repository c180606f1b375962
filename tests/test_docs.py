"""The documentation site builds with warnings as errors, outside the source tree.

``docs/build.py`` assembles the site's sources (``docs/``, the committed reports, the
examples, the packaged case files) in a build folder and runs Sphinx with ``-W`` there; the
whole site is built once per session (module fixture) and its pages are inspected.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import numpydoc  # noqa: F401  (the test extra includes the docs extra: missing is an error)
import pytest
import sphinx  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
GUIDE = ("tutorial", "structure", "case_files", "own_model", "lqr", "minfuel", "gap", "atlas",
         "sensitivity", "robust", "solvers", "verification", "reports", "output", "python")
#: the guide page that documents each subcommand of ``imsc-opt`` (a section with its
#: ``imsc-opt NAME`` commands); a command's page must exist and be in the guide's toctree
SUBCOMMAND_PAGES = {
    "verify": "verification", "modes": "structure", "calibrate": "structure",
    "actuators": "tutorial", "lqr": "lqr", "minfuel": "minfuel", "gap": "gap",
    "compare-solvers": "solvers", "sweep": "atlas", "atlas": "atlas", "place": "atlas",
    "report": "reports", "sensitivity": "sensitivity", "robust": "robust",
}


def _load_build():
    spec = importlib.util.spec_from_file_location("imsc_docs_build", ROOT / "docs" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build = _load_build()


def _tree(folder: Path) -> dict[str, float]:
    return {str(p.relative_to(folder)): p.stat().st_mtime for p in folder.rglob("*")
            if "__pycache__" not in p.parts}


def _text(page: Path) -> str:
    html = re.sub(r"<script.*?</script>", "", page.read_text(), flags=re.DOTALL)
    return re.sub(r"<[^>]+>", "", html)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    before = _tree(ROOT / "docs")
    out = tmp_path_factory.mktemp("site")
    proc = build.build(out)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert not proc.stderr.strip(), proc.stderr[-4000:]
    # the build wrote nothing into the source tree
    assert _tree(ROOT / "docs") == before
    return out / "html"


@pytest.mark.slow
def test_api_reference(site):
    page = (site / "_autosummary" / "imsc_opt.gap.html").read_text()
    assert "optimality_gap" in page
    # every module of the package has a page (but __main__, which runs the CLI)
    mods = {p.stem for p in (site / "_autosummary").glob("imsc_opt*.html")}
    for name in ("imsc_opt.verify.transcription_checks", "imsc_opt.cli.gap_cmd",
                 "imsc_opt.structure.io", "imsc_opt.minfuel.audit", "imsc_opt.optimum.entry",
                 "imsc_opt.optimum.dual_newton", "imsc_opt.optimum.nlp.certified"):
        assert name in mods


@pytest.mark.slow
def test_guide_and_sections_exist(site):
    for name in GUIDE:
        assert (site / "guide" / f"{name}.html").is_file(), name
    for name in ("cli", "theory", "findings", "performance", "modal_basis", "developer",
                 "examples/index", "results/index", "results/gap", "results/ch6_report"):
        assert (site / f"{name}.html").is_file(), name
    index = (site / "index.html").read_text()
    for name in GUIDE:
        assert f'href="guide/{name}.html"' in index, name


def _subcommands() -> dict:
    from imsc_opt.cli import build_parser

    parser = build_parser()
    return next(a for a in parser._actions
                if a.__class__.__name__ == "_SubParsersAction").choices


def guide_problems(subcommands, pages=SUBCOMMAND_PAGES, guide=ROOT / "docs" / "guide",
                   index=ROOT / "docs" / "index.rst") -> list[str]:
    """Why the guide does not cover ``subcommands`` (empty: it does): each has a page in
    ``pages`` that exists, is in the toctree of ``index`` and shows ``imsc-opt NAME`` (a
    command or an ``imsc-output`` run at build time); every page of ``guide`` is in
    :data:`GUIDE` and in the toctree."""
    out = []
    toc = index.read_text()
    found = {p.stem for p in guide.glob("*.rst")}
    if found != set(GUIDE):
        out.append(f"guide pages not in GUIDE or GUIDE pages missing: {sorted(found ^ set(GUIDE))}")
    out += [f"{n}: not in the toctree" for n in GUIDE if f"   guide/{n}\n" not in toc]
    for name in subcommands:
        if name not in pages:
            out.append(f"{name}: no guide page in SUBCOMMAND_PAGES")
            continue
        page = guide / f"{pages[name]}.rst"
        if not page.is_file():
            out.append(f"{name}: no guide page {page.name}")
        elif not re.search(rf"imsc-opt {re.escape(name)}\b|imsc-output:: {re.escape(name)}\b",
                           page.read_text()):
            out.append(f"{name}: not shown on {page.name}")
    return out


def test_every_subcommand_has_its_guide_page():
    """Each subcommand of :func:`imsc_opt.cli.build_parser` has its guide page (mapped in
    :data:`SUBCOMMAND_PAGES`, in the toctree, showing the command)."""
    sub = _subcommands()
    assert set(sub) >= {"verify", "gap", "atlas", "place", "compare-solvers"}
    assert guide_problems(sub) == []


def test_the_guide_check_can_fail():
    """A subcommand without a page, one whose page is missing (the ``sensitivity`` slot
    before its page exists) and one its page does not show are each reported."""
    problems = guide_problems(["no-such-command", "sensitivity"],
                              {**SUBCOMMAND_PAGES, "sensitivity": "no_such_page"})
    assert "no-such-command: no guide page in SUBCOMMAND_PAGES" in problems
    assert "sensitivity: no guide page no_such_page.rst" in problems
    assert guide_problems(["gap"], {"gap": "tutorial"}) == []
    assert guide_problems(["place"], {"place": "tutorial"}) == [
        "place: not shown on tutorial.rst"]


@pytest.mark.slow
def test_cli_reference_lists_every_subcommand_and_option(site):
    from imsc_opt.cli import build_parser

    text = _text(site / "cli.html")
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    assert set(sub.choices) >= {"verify", "gap", "atlas", "place", "compare-solvers"}
    # the parsers' texts are shown as typed: no "--opt" made a dash, no reST markup left
    assert "\u2013" not in text and "``" not in text
    for name, child in sub.choices.items():
        assert f"imsc-opt {name}" in text, name
        for action in child._actions:
            if action.help == argparse.SUPPRESS:  # hidden: the deprecated --no-progress
                continue
            for option in action.option_strings:
                assert option in text, (name, option)


@pytest.mark.slow
def test_numbers_come_from_runs_and_reports(site):
    tutorial = _text(site / "guide" / "tutorial.html")
    # a command run at build time: its output, not a quotation
    assert "$ imsc-opt modes" in tutorial and "orthonormality" in tutorial
    # the committed gap report's table, included
    gap_md = (ROOT / "reports" / "gap.md").read_text()
    row = next(line for line in gap_md.splitlines() if line.startswith("| ch6-m100 |"))
    for cell in row.strip("|").split("|")[:5]:
        assert cell.strip() in tutorial
    cases = _text(site / "guide" / "case_files.html")
    assert "key 'lqr.roh'" in cases and "(exit status 2)" in cases


@pytest.mark.slow
def test_gallery_runs_only_the_quick_examples(site):
    assert list((site / "_images").glob("sphx_glr_plot_elastic_plan_*.png"))
    plot = _text(site / "examples" / "plot_elastic_plan.html")
    assert "3 strokes, fuel" in plot  # its printed output
    shown = _text(site / "examples" / "gap_report.html")
    assert "optimality_gap" in shown and "certificate gap" in shown
    assert "ratio J_imsc / J_global =" not in shown.split("import imsc_opt")[0]


def _mini_site(tmp_path: Path, page: str) -> subprocess.CompletedProcess:
    src = tmp_path / "src"
    src.mkdir(parents=True)
    (src / "conf.py").write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(ROOT / 'docs' / '_ext')!r})\n"
        "extensions = ['imsc_output']\n")
    (src / "index.rst").write_text(page)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-E", "-q", "-b", "html", str(src),
         str(tmp_path / "html")], capture_output=True, text=True, cwd=ROOT, env=env)


def test_imsc_output_fails_the_build_on_an_unexpected_exit_status(tmp_path):
    proc = _mini_site(tmp_path, "T\n=\n\n.. imsc-output:: modes --n-modes 0\n")
    assert proc.returncode != 0
    assert "exit status 2, expected 0" in proc.stderr
    ok = _mini_site(tmp_path / "ok", "T\n=\n\n.. imsc-output:: modes --n-modes 0\n"
                    "   :returncode: 2\n")
    assert ok.returncode == 0, ok.stderr[-2000:]


def test_conf_refuses_to_build_from_docs_itself(tmp_path):
    before = _tree(ROOT / "docs")
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-q", "-b", "html", str(ROOT / "docs"),
         str(tmp_path / "html")], capture_output=True, text=True, cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode != 0
    assert "docs/build.py" in proc.stderr
    assert _tree(ROOT / "docs") == before
    with pytest.raises(ValueError, match="outside"):
        build.build(ROOT / "docs" / "_build")


@pytest.mark.slow
def test_verification_page_lists_every_registered_check(site):
    """The page generated from the registry shows every check function and every result
    name of the committed ch6 campaign, with that run's error and tolerance."""
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    from imsc_checks import registry, report_rows, result_names

    text = _text(site / "guide" / "verification.html")
    rows = report_rows((ROOT / "reports" / "ch6" / "report.md").read_text())
    names = [n for _, funcs in registry() for _, ns in funcs for n in result_names(ns, rows)]
    assert sorted(names) == sorted(rows)  # the registry and the committed campaign agree
    for module, funcs in registry():
        for func, ns in funcs:
            assert f"{module.__name__}.{func.__name__}" in text
            for n in result_names(ns, rows):
                err, tol, res = rows[n]
                assert re.search(rf"{re.escape(n)}\s+{re.escape(err)}\s+{re.escape(tol)}\s+"
                                 rf"{re.escape(res)}", text), n


def test_the_check_listing_refuses_a_name_the_report_lacks(tmp_path):
    """A check name that the committed report does not list is a build error (a stale
    report), planted here by a report without one row."""
    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    from imsc_checks import report_rows

    text = (ROOT / "reports" / "ch6" / "report.md").read_text()
    assert "modal.mass_orthonormality" in report_rows(text)
    cut = "\n".join(ln for ln in text.splitlines() if "| modal.mass_orthonormality |" not in ln)
    assert "modal.mass_orthonormality" not in report_rows(cut)
    src = tmp_path / "src"
    (src / "reports" / "ch6").mkdir(parents=True)
    (src / "reports" / "ch6" / "report.md").write_text(cut)
    (src / "conf.py").write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(ROOT / 'docs' / '_ext')!r})\n"
        "extensions = ['sphinx.ext.autodoc', 'imsc_checks']\n"
        "exclude_patterns = ['reports']\n")
    (src / "index.rst").write_text("T\n=\n\n.. imsc-checks::\n")
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "-E", "-q", "-b", "html", str(src),
         str(tmp_path / "html")], capture_output=True, text=True, cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode != 0
    assert "modal.mass_orthonormality: not in the committed report.md" in proc.stderr


@pytest.mark.slow
def test_output_page_budget_table_is_the_codes(site):
    from imsc_opt.budget import WORK_LIMITS

    text = _text(site / "guide" / "output.html")
    for name, limit in WORK_LIMITS.items():
        assert re.search(rf"{re.escape(name)}\s+{limit:,}", text), name
