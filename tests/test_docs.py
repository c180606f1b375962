"""The documentation site builds with warnings as errors, outside the source tree.

``docs/build.py`` assembles the site's sources (``docs/``, the committed reports, the
examples, the packaged case files) in a build folder and runs Sphinx with ``-W`` there; the
whole site is built once per session (module fixture) and its pages are inspected.
"""

from __future__ import annotations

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
GUIDE = ("tutorial", "case_files", "own_model", "gap", "atlas", "solvers", "verification",
         "sensitivity")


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
                 "imsc_opt.structure.io", "imsc_opt.minfuel.audit"):
        assert name in mods


@pytest.mark.slow
def test_guide_and_sections_exist(site):
    for name in GUIDE:
        assert (site / "guide" / f"{name}.html").is_file(), name
    for name in ("cli", "theory", "findings", "performance", "modal_basis",
                 "examples/index", "results/index", "results/gap", "results/ch6_report"):
        assert (site / f"{name}.html").is_file(), name
    index = (site / "index.html").read_text()
    for name in GUIDE:
        assert f'href="guide/{name}.html"' in index, name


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
