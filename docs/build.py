"""Build the imsc_opt documentation site outside the source tree.

Sphinx writes generated sources next to the pages it builds (the API reference's
autosummary stubs, the examples gallery), so the site is never built from ``docs/``
itself: :func:`build` assembles a source tree in ``OUT/src`` from

* ``docs/`` (the pages, ``conf.py``, the extensions in ``docs/_ext``),
* ``reports/`` (the committed generated reports, which the pages include verbatim, so a
  number on a page is the number of a report that ``tests/test_reports_fresh.py`` keeps
  fresh),
* ``examples/`` (the scripts of the examples gallery, as ``_examples/``),
* ``imsc_opt/data/cases/`` (the packaged case files the pages show, as ``_cases/``),

and runs ``sphinx -W --keep-going -b html OUT/src OUT/html``: a warning is an error, as in
CI (``tests/test_docs.py`` calls this function).  Usage::

    python docs/build.py [OUT]        # default OUT: build/docs; open OUT/html/index.html
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The folders of the repository copied into the build's source tree (repository folder,
#: folder in the tree, what is left out); ``docs`` is the tree's top.
SOURCES = (
    ("docs", ".", shutil.ignore_patterns("_build", "_autosummary", "examples",
                                         "__pycache__")),
    ("reports", "reports", shutil.ignore_patterns("*.html", "*.parquet")),
    ("examples", "_examples", shutil.ignore_patterns("__pycache__")),
    ("imsc_opt/data/cases", "_cases", shutil.ignore_patterns("*.op2", "*.md")),
)


def assemble(src: Path, root: Path = ROOT) -> Path:
    """Copy the documentation sources of ``root`` into the fresh folder ``src``.

    Parameters
    ----------
    src : Path
        The source tree to create (removed first if it exists).
    root : Path
        The checkout documented.

    Returns
    -------
    Path
        ``src``: ``docs/`` at its top, the other :data:`SOURCES` inside it.
    """
    if src.exists():
        shutil.rmtree(src)
    for origin, target, ignore in SOURCES:
        shutil.copytree(root / origin, src / target, ignore=ignore)
    return src


def build(out: Path, root: Path = ROOT) -> subprocess.CompletedProcess:
    """Assemble ``out/src`` and build the HTML site into ``out/html`` with ``-W``.

    Parameters
    ----------
    out : Path
        The build folder (outside ``docs/``); ``out/src`` is recreated.
    root : Path
        The checkout documented (its package is the one imported by ``conf.py``).

    Returns
    -------
    subprocess.CompletedProcess
        Sphinx's run (``returncode`` 0 and an empty ``stderr``: no warning).
    """
    out = Path(out).resolve()
    if out == (root / "docs").resolve() or (root / "docs").resolve() in out.parents:
        raise ValueError(f"out: expected a folder outside {root / 'docs'}, got {out}")
    src = assemble(out / "src", root)
    env = {**os.environ, "IMSC_OPT_ROOT": str(root),
           "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         str(src), str(out / "html")],
        capture_output=True, text=True, cwd=root, env=env)


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "build" / "docs"
    proc = build(target)
    sys.stdout.write(proc.stdout)
    sys.stderr.write(proc.stderr)
    if proc.returncode == 0:
        print(f"built {target / 'html' / 'index.html'}")
    sys.exit(proc.returncode)
