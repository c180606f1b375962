"""Sphinx configuration of the imsc_opt API reference (numpydoc docstrings).

Build (warnings are errors, as in CI's ``tests/test_docs.py``)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html
"""

import os
import sys
from pathlib import Path

# the checkout being documented (tests/test_docs.py builds a copy of docs/ elsewhere)
ROOT = Path(os.environ.get("IMSC_OPT_ROOT", Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(ROOT))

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
]

autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "undoc-members": False}
autodoc_member_order = "bysource"
# members are listed by autodoc; numpydoc's own class-member tables would repeat them
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = False

templates_path = ["_templates"]
exclude_patterns = ["_build"]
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
