"""``.. imsc-output::``: run an ``imsc-opt`` command while the site builds, show its output.

A page that shows what a command prints runs it instead of quoting it, so the number on
the page is the one the code gives today::

    .. imsc-output:: minfuel --omega 2 --x0 0.1 0.3 --bound 1 --horizon 5
       :returncode: 0

The command runs in the build's process through :func:`imsc_opt.cli.main`; the block shows
``$ imsc-opt ARGS`` and what it printed on stdout (progress lines on stderr are left out),
or on stderr for a command expected to fail (its one-line message).  An exit status
other than ``:returncode:`` (default 0) is a build error, so a command that starts failing
fails the ``-W`` build.  ``:cwd:`` runs it in a folder relative to the page (for the case
files a page shows).  Only quick commands belong here (a few seconds at most): slow
results are included from the committed reports instead.
"""

from __future__ import annotations

import contextlib
import io
import shlex
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive, directives


class ImscOutput(Directive):
    """Run ``imsc-opt ARGS`` in process and insert a literal block of its output."""

    required_arguments = 1
    final_argument_whitespace = True
    has_content = False
    option_spec = {"returncode": directives.nonnegative_int,
                   "cwd": directives.unchanged}

    def run(self):
        from imsc_opt.cli import main

        argv = shlex.split(self.arguments[0])
        expected = self.options.get("returncode", 0)
        out, err = io.StringIO(), io.StringIO()
        page = Path(self.state.document.current_source).parent
        cwd = (page / self.options["cwd"]) if "cwd" in self.options else Path.cwd()
        if not cwd.is_dir():
            raise self.error(f":cwd: expected a folder relative to the page, got {cwd}")
        with contextlib.chdir(cwd), contextlib.redirect_stdout(out), \
                contextlib.redirect_stderr(err):
            try:
                status = main(argv)
            except SystemExit as exc:  # argparse's own errors
                status = exc.code if isinstance(exc.code, int) else 1
        if status != expected:
            raise self.error(f"imsc-opt {self.arguments[0]}: exit status {status}, expected "
                             f"{expected}; stderr: {err.getvalue().strip()[-500:]}")
        shown = err.getvalue() if expected else out.getvalue()
        text = f"$ imsc-opt {self.arguments[0]}\n{shown.rstrip()}"
        if expected:
            text += f"\n(exit status {status})"
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def setup(app):
    """Register the directive."""
    app.add_directive("imsc-output", ImscOutput)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
