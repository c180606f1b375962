"""The ``imsc-opt report`` document: an ordered list of sections, rendered twice.

A report is built from :data:`SECTIONS`, an ordered registry of section functions
``(ctx) -> Section``.  A :class:`Section` is a title and a body: paragraphs (a small
Markdown subset: ``code``, ``**bold**``, bullet lists of lines starting ``-``), :class:`Table` and
:class:`Figure` items, in reading order.  The same sections are written as

* ``report.html``: one self-contained page, figures embedded as base64 ``data:`` URIs,
  a small inline style sheet, no script and no external reference (readable offline);
* ``report.md``: the same text and tables as Markdown, figures as PNG files next to it.

This module builds a report (:func:`build_report`), renders it (:func:`render_markdown`,
:func:`render_html`) and writes it (:func:`write_report`).  The document model and the
registry are in :mod:`imsc_opt.report.document`, the sections one module each in
:mod:`imsc_opt.report.sections` (which registers them in reading order); their names are
re-exported here.
"""

from __future__ import annotations

import base64
import functools
import importlib
import re
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from imsc_opt.case import ImscNotApplicable
from imsc_opt.cases import Case
from imsc_opt.errors import InputError
from imsc_opt.report.document import (
    SECTIONS,
    Figure,
    ReportContext,
    Section,
    SectionSpec,
    Table,
    Unavailable,
    num,
    section,
)
from imsc_opt.report.sections import SECTION_MODULES
from imsc_opt.report.sections.case import case_file_notes
from imsc_opt.report.sections.verification import campaign_fingerprint
from imsc_opt.version import __version__

# --- building ------------------------------------------------------------------------------


@dataclass(frozen=True)
class RenderedSection:
    """A section as built: number, anchor key, the :class:`Section`, time taken (s)."""

    number: int
    key: str
    section: Section
    seconds: float

    @property
    def title(self) -> str:
        return self.section.title

    @property
    def status(self) -> str:
        return self.section.status


@dataclass(frozen=True)
class Report:
    """A built report: the case, its rendered sections, the command that regenerates it."""

    case: str
    description: str
    sections: tuple
    seconds: float
    command: str = ""
    #: the summary at the top (:mod:`imsc_opt.report.summary`), and why it is missing
    summary: tuple = ()
    summary_note: str = ""

    def figures(self) -> list[tuple[int, str, Figure]]:
        """Every figure as ``(number, file name, Figure)``, numbered through the report
        (the summary's first)."""
        out = []
        for body in (self.summary, *(rs.section.body for rs in self.sections)):
            for item in body:
                if isinstance(item, Figure):
                    k = len(out) + 1
                    out.append((k, f"fig{k:02d}-{_slug(item.slug)}.png", item))
        return out

    @property
    def failed(self) -> list[RenderedSection]:
        return [s for s in self.sections if s.status == "failed"]


def _requirement_missing(requires) -> str | None:
    for mod in requires:
        try:
            importlib.import_module(mod)
        except Exception as exc:
            why = traceback.format_exception_only(type(exc), exc)[-1].strip()
            return f"`{mod}` cannot be imported ({why})"
    return None


def run_section(spec: SectionSpec, ctx: ReportContext) -> Section:
    """Build one section; unavailable data and errors become notes, never exceptions."""
    missing = _requirement_missing(spec.requires)
    if missing:
        return Section(spec.title, (), "unavailable", f"not available in this version: {missing}")
    try:
        sec = spec.fn(ctx)
    except Unavailable as exc:
        return Section(spec.title, (), "unavailable", f"not available in this version: {exc}")
    except ImscNotApplicable as exc:  # a coupled-only case: the IMSC sections do not apply
        return Section(spec.title, (), "unavailable", str(exc))
    except ImportError as exc:
        return Section(spec.title, (), "unavailable",
                       f"not available in this version: {exc}")
    except Exception as exc:  # a crashing section is reported, not hidden
        why = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return Section(spec.title, (), "failed", f"this section failed: {why}")
    if not isinstance(sec, Section):
        return Section(spec.title, (), "failed",
                       f"this section failed: {spec.fn.__name__} returned {type(sec).__name__}")
    return replace(sec, title=sec.title or spec.title)


def build_report(case: Case | str | None = None, sections: Sequence[SectionSpec] | None = None,
                 progress: Callable | None = None, command: str = "",
                 atlas: str | Path | None = None, monte_carlo=None) -> Report:
    """Build every section of the report of a case (default: the Ch. VI case).

    Parameters
    ----------
    case : Case or str, optional
        Anything :func:`imsc_opt.cases.load_case` accepts.
    sections : sequence of SectionSpec, optional
        Default :data:`SECTIONS`.
    progress : callable, optional
        ``progress(k, n, title, done)``: called before each section with ``done=None`` and
        after it with the :class:`RenderedSection`.
    command : str
        The command that regenerates the report, printed in it.
    atlas : str or Path, optional
        An atlas table (``imsc-opt atlas --out``) for the ``atlas`` section.
    monte_carlo : MonteCarloResult or int, optional
        The ``sensitivity`` section's Monte Carlo, or its number of draws to run there
        (default: none, the section gives the command).
    """
    ctx = ReportContext(case, atlas_table=atlas, monte_carlo=monte_carlo)
    specs = list(SECTIONS if sections is None else sections)
    t_start = time.perf_counter()
    out = []
    for k, spec in enumerate(specs):
        if progress is not None:
            progress(k, len(specs), spec.title, None)
        t0 = time.perf_counter()
        rs = RenderedSection(k + 1, spec.key, run_section(spec, ctx), time.perf_counter() - t0)
        out.append(rs)
        if progress is not None:
            progress(k, len(specs), spec.title, rs)
    summary, note = _summary(ctx, specs)
    return Report(case=ctx.case.name, description=ctx.case.description, sections=tuple(out),
                  seconds=time.perf_counter() - t_start, command=command,
                  summary=tuple(summary), summary_note=note)


def _summary(ctx, specs) -> tuple[list, str]:
    """The summary's items and, when it has none, why (a report of chosen sections
    without the gap has no summary)."""
    from imsc_opt.report.summary import summary_items

    if not any(s.key == "gap" for s in specs):
        return [], ""
    try:
        return summary_items(ctx), ""
    except (Unavailable, ImportError) as exc:
        return [], f"No summary: {exc}"
    except Exception as exc:  # reported on the page, as a failed section is
        why = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return [], f"The summary failed: {why}"


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "figure"


def _gh_anchor(text: str) -> str:
    """The anchor GitHub-flavoured Markdown gives a heading."""
    return re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", text.strip().lower()))


def _cells(t: Table) -> tuple[list[list[str]], str]:
    rows = [[c if isinstance(c, str) else num(c) for c in r] for r in t.rows]
    if t.align:
        return rows, t.align
    align = ""
    for k in range(len(t.headers)):
        col = [r[k] for r in t.rows if k < len(r) and r[k] is not None]
        numeric = bool(col) and all(isinstance(c, (int, float, np.number))
                                    and not isinstance(c, (bool, np.bool_)) for c in col)
        align += ">" if numeric else "<"
    return rows, align


# --- Markdown ----------------------------------------------------------------------------


def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def markdown_table(t: Table, number: int | None = None) -> str:
    rows, align = _cells(t)
    lines = []
    if t.caption:
        lines += [f"*Table {number}. {t.caption}*" if number else f"*{t.caption}*", ""]
    lines.append("| " + " | ".join(_md_cell(h) for h in t.headers) + " |")
    lines.append("|" + "|".join("---:" if a == ">" else ":---" for a in align) + "|")
    lines += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def render_markdown(report: Report) -> str:
    """The report as Markdown; figures referenced by the file names of :meth:`Report.figures`."""
    names = {id(f): (k, name) for k, name, f in report.figures()}
    title = f"imsc-opt report: case {report.case}"
    out = [f"# {title}", "", report.description, ""]
    if report.command:
        out += [f"Regenerate with `{report.command}` (imsc_opt {__version__}).", ""]
    n_table = 0
    if report.summary or report.summary_note:
        out += ["## Summary", ""]
        if report.summary_note:
            out += [f"> **{report.summary_note}**", ""]
        lines, n_table = _markdown_items(report.summary, names, n_table)
        out += lines
    out += ["## Contents", ""]
    for rs in report.sections:
        head = f"{rs.number}. {rs.title}"
        mark = "" if rs.status == "ok" else f" *({_status_label(rs.status)})*"
        out.append(f"{rs.number}. [{rs.title}](#{_gh_anchor(head)}){mark}")
    out.append("")
    for rs in report.sections:
        out += [f"## {rs.number}. {rs.title}", ""]
        if rs.status != "ok":
            out += [f"> **{rs.section.note}**", ""]
        lines, n_table = _markdown_items(rs.section.body, names, n_table)
        out += lines
    return "\n".join(out).rstrip() + "\n"


def _markdown_items(body, names: dict, n_table: int) -> tuple[list[str], int]:
    """Markdown lines of body items, and the tables' running number after them."""
    out = []
    for item in body:
        if isinstance(item, Table):
            n_table += 1
            out += [markdown_table(item, n_table), ""]
        elif isinstance(item, Figure):
            k, name = names[id(item)]
            cap = _figure_caption(k, item)
            out += [f"![{_md_alt(cap)}]({name})", "", f"*{cap}*", ""]
        else:
            out += [str(item).strip(), ""]
    return out, n_table


def _md_alt(text: str) -> str:
    return re.sub(r"[\[\]*`]", "", text)


def _figure_caption(k: int, f: Figure) -> str:
    ref = f" (report {f.ref})" if f.ref else ""
    return f"Figure {k}{ref}. {f.caption}"


def _status_label(status: str) -> str:
    return {"unavailable": "not available", "failed": "failed"}.get(status, status)


# --- HTML --------------------------------------------------------------------------------


@functools.cache
def _markdown():
    """The CommonMark parser of the report's text (markdown-it-py); raw HTML in the text
    is escaped, never passed through."""
    from markdown_it import MarkdownIt

    return MarkdownIt("commonmark", {"html": False})


def _inline_html(text: str):
    """One line of Markdown (code spans, emphasis) as HTML."""
    from markupsafe import Markup

    return Markup(_markdown().renderInline(str(text)))


def paragraph_html(text: str):
    """A text item (Markdown: a paragraph or a bullet list) as HTML."""
    from markupsafe import Markup

    return Markup(_markdown().render(str(text).strip()))


def _template():
    import jinja2

    env = jinja2.Environment(loader=jinja2.PackageLoader("imsc_opt.report", "templates"),
                             autoescape=True, trim_blocks=True, lstrip_blocks=True,
                             undefined=jinja2.StrictUndefined)
    return env.get_template("report.html.j2")


def render_html(report: Report) -> str:
    """The report as one self-contained HTML page (figures as base64 data URIs)."""
    names = {id(f): k for k, _name, f in report.figures()}
    sections = []
    summary, n_table = _html_items(report.summary, names, 0)
    for rs in report.sections:
        items, n_table = _html_items(rs.section.body, names, n_table)
        sections.append({"number": rs.number, "key": rs.key, "title": rs.title,
                         "status": rs.status, "label": _status_label(rs.status),
                         "note": _inline_html(rs.section.note), "body": items})
    return _template().render(title=f"imsc-opt report: case {report.case}",
                              description=report.description, command=report.command,
                              version=__version__, sections=sections,
                              summary=summary, summary_note=_inline_html(report.summary_note),
                              n_figures=len(names))


def _html_items(body, names: dict, n_table: int) -> tuple[list[dict], int]:
    """The template's items of body items, and the tables' running number after them."""
    items = []
    for item in body:
        if isinstance(item, Table):
            n_table += 1
            rows, align = _cells(item)
            items.append({"kind": "table", "number": n_table,
                          "caption": _inline_html(item.caption),
                          "headers": list(item.headers), "rows": rows,
                          "align": ["num" if a == ">" else "" for a in align]})
        elif isinstance(item, Figure):
            k = names[id(item)]
            w, h = item.size
            items.append({"kind": "figure", "number": k, "width": w, "height": h,
                          "caption": _inline_html(_figure_caption(k, item)),
                          "alt": _md_alt(_figure_caption(k, item)),
                          "src": "data:image/png;base64,"
                                 + base64.b64encode(item.png).decode("ascii")})
        else:
            items.append({"kind": "text", "html": paragraph_html(item)})
    return items, n_table


#: the list of files ``write_report`` wrote into a folder (JSON), read by the next run
MANIFEST = ".imsc-opt-report.json"


#: names a report writes (the figures are ``figNN-<slug>.png``)
_OWN_PATTERNS = ("report.html", "report.md", "fig[0-9][0-9]-*.png")


def previous_outputs(out_dir) -> set[str]:
    """Names of the files an earlier ``imsc-opt report`` wrote in ``out_dir``.

    From its manifest (:data:`MANIFEST`); for a folder written before manifests existed,
    a ``report.md`` of ours (its first line is ``# imsc-opt report: case ...``), the
    figures it links and a ``report.html`` whose generator is imsc_opt.
    """
    out = Path(out_dir)
    man = out / MANIFEST
    if man.is_file():
        import json

        try:
            names = json.loads(man.read_text(encoding="utf-8"))["files"]
            return {str(n) for n in names if isinstance(n, str) and "/" not in n}
        except (OSError, ValueError, KeyError, TypeError):
            return set()
    own: set[str] = set()
    try:
        md = (out / "report.md").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        md = ""
    if md.startswith("# imsc-opt report: case "):
        own.add("report.md")
        own.update(re.findall(r"\]\((fig[0-9][0-9]-[A-Za-z0-9_.-]*\.png)\)", md))
    try:
        html = (out / "report.html").read_text(encoding="utf-8")[:2000]
    except (OSError, UnicodeDecodeError):
        html = ""
    if '<meta name="generator" content="imsc_opt' in html:
        own.add("report.html")
    return own


def foreign_outputs(out_dir) -> list[str]:
    """Files in ``out_dir`` with a name a report may write that no earlier report wrote."""
    out = Path(out_dir)
    if not out.is_dir():
        return []
    own = previous_outputs(out)
    names = {p.name for pat in _OWN_PATTERNS for p in out.glob(pat)}
    return sorted(names - own)


def check_report_dir(out_dir, label: str = "--out") -> Path:
    """Validate a report folder before any work: writable, and holding no ``report.html``,
    ``report.md`` or ``figNN-*.png`` that an earlier report did not write (the report
    never overwrites or deletes a file it did not write)."""
    from imsc_opt.files import check_output_dir

    out = check_output_dir(out_dir, label)
    foreign = foreign_outputs(out)
    if foreign:
        raise InputError(label, "a folder without report files that imsc-opt did not "
                                "write (remove them or choose another folder)",
                         f"{out}: {', '.join(foreign[:5])}"
                         + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else ""))
    return out


def write_report(report: Report, out_dir) -> dict:
    """Write ``report.html``, ``report.md`` and the figure PNGs into ``out_dir``.

    Only files of an earlier report (listed in its manifest :data:`MANIFEST`, see
    :func:`previous_outputs`) are replaced or, when this report no longer has them,
    removed; a folder holding report-named files it did not write is refused
    (:func:`check_report_dir`).  The manifest of the files written is left in the folder.
    Returns the paths written.
    """
    import json

    from imsc_opt.files import output_error

    out = check_report_dir(out_dir)
    previous = previous_outputs(out)
    files = {name: f.png for _k, name, f in report.figures()}
    files["report.html"] = render_html(report).encode("utf-8")
    files["report.md"] = render_markdown(report).encode("utf-8")
    clash = sorted(n for n in files if (out / n).exists() and n not in previous)
    if clash:
        raise InputError("--out", "a folder without files of these names that imsc-opt "
                                  "did not write", f"{out}: {', '.join(clash)}")
    try:
        out.mkdir(exist_ok=True)
        for old in sorted(previous - set(files)):
            p = out / old
            if p.is_file() and not p.is_symlink():
                p.unlink()
        for name, data in files.items():
            (out / name).write_bytes(data)
        (out / MANIFEST).write_text(json.dumps(
            {"generator": f"imsc_opt {__version__}", "files": sorted(files)}, indent=1)
            + "\n", encoding="utf-8")
    except OSError as exc:
        raise output_error("--out", out, exc) from exc
    figures = [out / name for _k, name, _f in report.figures()]
    return {"html": out / "report.html", "markdown": out / "report.md", "figures": figures}


__all__ = ["MANIFEST", "SECTIONS", "SECTION_MODULES", "Figure", "Report", "ReportContext",
           "RenderedSection", "Section", "SectionSpec", "Table", "Unavailable", "build_report",
           "campaign_fingerprint", "case_file_notes", "check_report_dir", "num",
           "previous_outputs", "render_html", "render_markdown", "run_section", "section",
           "write_report"]
