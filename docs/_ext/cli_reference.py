"""``.. imsc-argparse::``: sphinx-argparse's ``argparse`` directive, texts shown as typed.

The parsers of :mod:`imsc_opt.cli` write their descriptions, epilogs and help strings for
the terminal (``RawDescriptionHelpFormatter``: line breaks and indented example commands
matter, and ``|x|``, ``*`` or ``C^-1`` are plain text).  sphinx-argparse parses them as
reStructuredText, which misreads them; here a text with line breaks is a literal block,
exactly as ``--help`` prints it, and a one-line text a plain paragraph (``conf.py`` keeps
Sphinx from turning ``--`` into a dash).  Everything else
(usage, arguments, subcommands, their order) is sphinx-argparse's.
"""

from __future__ import annotations

import re

from docutils import nodes
from sphinxarg import ext as sphinxarg_ext

_DEFAULT = re.compile(r"^Default: ``(.*)``$", re.DOTALL)


def _as_typed(text: str):
    default = _DEFAULT.match(text)
    if default:  # sphinx-argparse's own line, written as reST
        value = default.group(1).replace("\\`", "`")
        return nodes.paragraph("", "", nodes.Text("Default: "), nodes.literal(value, value))
    if "\n" in text.strip("\n"):
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return block
    return nodes.paragraph(text, text)


def render_list(items, markdown_help, settings=None):
    """sphinx-argparse's ``render_list`` with every text left unparsed (see the module)."""
    out = []
    for item in items:
        if isinstance(item, str):
            out.append(_as_typed(item))
        elif isinstance(item, nodes.definition):
            out += item
        else:
            out.append(item)
    return out


class ImscArgParse(sphinxarg_ext.ArgParseDirective):
    """The ``argparse`` directive with its texts shown as typed."""

    def _nested_parse_paragraph(self, text):
        return _as_typed(text)

    def run(self):
        saved = sphinxarg_ext.render_list
        sphinxarg_ext.render_list = render_list
        try:
            return super().run()
        finally:
            sphinxarg_ext.render_list = saved


def setup(app):
    """Register the directive (``sphinxarg.ext`` is loaded for its domain)."""
    app.setup_extension("sphinxarg.ext")
    app.add_directive("imsc-argparse", ImscArgParse)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
