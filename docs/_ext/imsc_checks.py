"""Tables generated from the code while the site builds, so a page cannot drift from it.

``.. imsc-checks::``: every check of ``imsc-opt verify``, from the campaign's registry.
``.. imsc-budget::``: the count limits of the resource budget at the default budget
(:data:`imsc_opt.budget.WORK_LIMITS`).

The campaign's checks are the functions of :data:`imsc_opt.verify.CHECK_MODULES`'s
``CHECKS`` lists; each check's docstring argues its tolerance.  This directive lists them
all while the site builds, so the page cannot drift from the code: per module (its group
and its docstring's summary), per check function the names of the results it returns
(found in its source), the error and tolerance of each on ``ch6`` from the committed case
report (``reports/ch6/report.md``, which ``tests/test_campaign.py`` keeps equal to a fresh
campaign), and the function's docstring through autodoc (the argued tolerance).

A check name that the committed report does not list, or a check function whose source
names no result, is a build error: the report is stale, or the page would show a check
without its numbers.
"""

from __future__ import annotations

import importlib
import inspect
import re
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

#: the groups of the check names (``group.name``): the case files' check groups, one list
from imsc_opt.case_file import CHECK_GROUPS as GROUPS  # noqa: E402

_GROUP = "(?:" + "|".join(GROUPS) + ")"
_NAME = re.compile(r"[\"'](" + _GROUP + r"(?:\.[a-z0-9_]+)+)[\"']")


def check_names(func) -> list[str]:
    """The result names a check function returns, in the order its source gives them."""
    seen: list[str] = []
    for name in _NAME.findall(inspect.getsource(func)):
        if name not in seen:
            seen.append(name)
    return seen


def report_rows(text: str) -> dict[str, tuple[str, str, str]]:
    """``name -> (error, tolerance, result)`` of the verification table of a case report."""
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 4 and re.fullmatch(_GROUP + r"(?:\.[a-z0-9_]+)+", cells[0]):
            rows[cells[0]] = (cells[1], cells[2], cells[3])
    return rows


def result_names(names, rows) -> list[str]:
    """``names`` of a check's source as rows of the report: a name that the source
    completes (``name + ".upper"``) stands for the rows it begins; any other stays as it
    is (and is missing when the report lacks it)."""
    out: list[str] = []
    for n in names:
        for m in [n] if n in rows else [r for r in rows if r.startswith(n + ".")] or [n]:
            if m not in out:
                out.append(m)
    return out


def registry():
    """``[(module, [(function, names), ...]), ...]`` of the campaign, in its order."""
    from imsc_opt.verify import CHECK_MODULES

    out = []
    for dotted in CHECK_MODULES:
        module = importlib.import_module(dotted)
        out.append((module, [(f, check_names(f)) for f in module.CHECKS]))
    return out


class ImscChecks(SphinxDirective):
    """List every registered check with its ch6 numbers and its docstring."""

    has_content = False
    option_spec = {}

    def run(self):
        report = Path(self.env.srcdir) / "reports" / "ch6" / "report.md"
        self.env.note_dependency(str(report))
        rows = report_rows(report.read_text(encoding="utf-8"))
        lines: list[str] = []
        for module, funcs in registry():
            summary = (inspect.getdoc(module) or "").split("\n\n", 1)[0].replace("\n", " ")
            groups = ", ".join(f"``{g}``" for g in getattr(module, "GROUPS", ()))
            lines += [f".. rubric:: :mod:`{module.__name__}`", "",
                      summary + (f"  Groups: {groups}." if groups else ""), ""]
            for func, names in funcs:
                if not names:
                    raise self.error(f"{module.__name__}.{func.__name__}: no check name "
                                     "found in its source")
                names = result_names(names, rows)
                missing = [n for n in names if n not in rows]
                if missing:
                    raise self.error(f"{', '.join(missing)}: not in the committed "
                                     f"{report.name}'s verification table (stale report?)")
                lines += [f".. list-table:: ``{func.__name__}``", "   :header-rows: 1",
                          "   :widths: 50 17 17 16", "",
                          "   * - check", "     - error on ch6", "     - tolerance",
                          "     - result"]
                for n in names:
                    err, tol, res = rows[n]
                    lines += [f"   * - ``{n}``", f"     - {err}", f"     - {tol}",
                              f"     - {res}"]
                lines += ["", f".. autofunction:: {module.__name__}.{func.__name__}",
                          "   :no-index:", ""]
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source="imsc-checks"), self.content_offset,
                                container)
        return container.children


class ImscBudget(SphinxDirective):
    """The limits of :data:`imsc_opt.budget.WORK_LIMITS` as a table."""

    has_content = False
    option_spec = {}

    def run(self):
        from imsc_opt.budget import WORK_LIMITS

        lines = [".. list-table::", "   :header-rows: 1", "", "   * - size",
                 "     - limit at the default budget"]
        for name, limit in WORK_LIMITS.items():
            lines += [f"   * - {name}", f"     - {limit:,}"]
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source="imsc-budget"), self.content_offset,
                                container)
        return container.children


def setup(app):
    """Register the directives."""
    app.add_directive("imsc-checks", ImscChecks)
    app.add_directive("imsc-budget", ImscBudget)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
