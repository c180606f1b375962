"""The API reference builds from the docstrings with warnings as errors (``docs/``)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpydoc  # noqa: F401  (the test extra includes the docs extra: missing is an error)
import pytest
import sphinx  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_api_reference_builds_without_warnings(tmp_path):
    src = tmp_path / "docs"
    shutil.copytree(ROOT / "docs", src, ignore=shutil.ignore_patterns("_build", "_autosummary"))
    out = tmp_path / "html"
    # conf.py puts the repository root on sys.path: point it at this checkout
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         str(src), str(out)],
        capture_output=True, text=True, cwd=ROOT,
        env={**os.environ, "IMSC_OPT_ROOT": str(ROOT)})
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert not proc.stderr.strip(), proc.stderr[-4000:]
    page = (out / "_autosummary" / "imsc_opt.gap.html").read_text()
    assert "optimality_gap" in page
    # every module of the package has a page (but __main__, which runs the CLI)
    mods = {p.stem for p in (out / "_autosummary").glob("imsc_opt*.html")}
    for name in ("imsc_opt.verify.transcription_checks", "imsc_opt.cli.gap_cmd",
                 "imsc_opt.structure.io", "imsc_opt.minfuel.audit"):
        assert name in mods
