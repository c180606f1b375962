"""Sphinx configuration of the imsc_opt documentation site.

The site is built from a copy of ``docs/`` that also holds the committed reports and the
examples, never from ``docs/`` itself (Sphinx writes generated sources beside the pages)::

    python docs/build.py [OUT]      # OUT/html/index.html; warnings are errors, as in CI

``docs/build.py`` assembles the copy and runs Sphinx with ``-W``; ``tests/test_docs.py``
calls it.
"""

import os
import sys
from pathlib import Path

# the checkout being documented (docs/build.py builds a copy of docs/ elsewhere)
ROOT = Path(os.environ.get("IMSC_OPT_ROOT", Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent / "_ext"))
HERE = Path(__file__).resolve().parent
if not all((HERE / d).is_dir() for d in ("reports", "_examples", "_cases")):
    raise RuntimeError(f"{HERE}: expected the source tree assembled by docs/build.py "
                       "(with reports/, _examples/, _cases/); build with: "
                       "python docs/build.py")

from imsc_opt.version import __version__  # noqa: E402

project = "imsc_opt"
author = "imsc_opt authors"
copyright = "the imsc_opt authors"  # noqa: A001
release = version = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx.ext.mathjax",
    "myst_parser",
    "sphinxarg.ext",
    "sphinx_gallery.gen_gallery",
    "imsc_output",
    "imsc_checks",
    "cli_reference",
]

# quotes and ellipses only: "--option" in running text and in the CLI reference's help
# strings stays two hyphens
smartquotes_action = "qe"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_member_order = "bysource"
# members are listed by autodoc; numpydoc's own class-member tables would repeat them
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = False

# the committed reports are included by the pages (myst's include), not pages themselves
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

# examples gallery: only plot_*.py run at build time (a few seconds); the others are
# shown with their source (each solves certified problems and takes longer)
sphinx_gallery_conf = {
    "examples_dirs": "_examples",
    "gallery_dirs": "examples",
    "filename_pattern": r"/plot_",
    "plot_gallery": "True",
    "download_all_examples": False,
    "line_numbers": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "show_memory": False,
    "show_signature": False,
}

templates_path = ["_templates"]
exclude_patterns = ["_build", "reports", "_examples", "_cases"]
html_theme = "alabaster"
nitpicky = False


# --- absolute values in docstrings ------------------------------------------------------
# The docstrings write absolute values and norms as plain text, ``|x|`` (as the report
# does), also outside inline literals; reST would read ``|x|`` there as a substitution
# reference.  The package defines no substitutions, so every bare ``|`` in running text is
# escaped before parsing; inline literals, roles and literal blocks are left as written.
import re  # noqa: E402

_LITERAL = re.compile(r"``.+?``|:[a-z:]+:`[^`]+`|`[^`]+`_?", re.DOTALL)


def _escape_pipes(text: str) -> str:
    out, pos = [], 0
    for m in _LITERAL.finditer(text):
        out.append(re.sub(r"(?<!\\)\|", r"\\|", text[pos:m.start()]))
        out.append(m.group(0))
        pos = m.end()
    out.append(re.sub(r"(?<!\\)\|", r"\\|", text[pos:]))
    return "".join(out)


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def escape_absolute_values(app, what, name, obj, options, lines):
    """``autodoc-process-docstring``: escape bare ``|`` outside literals, in place."""
    block, para = None, []  # block: indent of the ``::`` line opening a literal block

    def flush():
        if para:
            start = len(done)
            done.extend(_escape_pipes("\n".join(para)).split("\n"))
            assert len(done) - start == len(para)
            para.clear()

    done = []
    for line in lines:
        if block is not None:
            if line.strip() and _indent(line) <= block:
                block = None
            else:
                done.append(line)
                continue
        if not line.strip():
            flush()
            done.append(line)
            continue
        para.append(line)
        if line.rstrip().endswith("::"):
            flush()
            block = _indent(line)
    flush()
    lines[:] = done


def setup(app):
    app.connect("autodoc-process-docstring", escape_absolute_values, priority=600)
