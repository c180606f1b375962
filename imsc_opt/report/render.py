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

    def figures(self) -> list[tuple[int, str, Figure]]:
        """Every figure as ``(number, file name, Figure)``, numbered through the report."""
        out = []
        for rs in self.sections:
            for item in rs.section.body:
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
                 atlas: str | Path | None = None) -> Report:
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
    """
    ctx = ReportContext(case, atlas_table=atlas)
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
    return Report(case=ctx.case.name, description=ctx.case.description, sections=tuple(out),
                  seconds=time.perf_counter() - t_start, command=command)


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
    out += ["## Contents", ""]
    for rs in report.sections:
        head = f"{rs.number}. {rs.title}"
        mark = "" if rs.status == "ok" else f" *({_status_label(rs.status)})*"
        out.append(f"{rs.number}. [{rs.title}](#{_gh_anchor(head)}){mark}")
    out.append("")
    n_table = 0
    for rs in report.sections:
        out += [f"## {rs.number}. {rs.title}", ""]
        if rs.status != "ok":
            out += [f"> **{rs.section.note}**", ""]
        for item in rs.section.body:
            if isinstance(item, Table):
                n_table += 1
                out += [markdown_table(item, n_table), ""]
            elif isinstance(item, Figure):
                k, name = names[id(item)]
                cap = _figure_caption(k, item)
                out += [f"![{_md_alt(cap)}]({name})", "", f"*{cap}*", ""]
            else:
                out += [str(item).strip(), ""]
    return "\n".join(out).rstrip() + "\n"


def _md_alt(text: str) -> str:
    return re.sub(r"[\[\]*`]", "", text)


def _figure_caption(k: int, f: Figure) -> str:
    ref = f" (report {f.ref})" if f.ref else ""
    return f"Figure {k}{ref}. {f.caption}"


def _status_label(status: str) -> str:
    return {"unavailable": "not available", "failed": "failed"}.get(status, status)


# --- HTML --------------------------------------------------------------------------------


def _inline_html(text: str):
    from markupsafe import Markup, escape

    s = str(escape(text))
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", s)
    return Markup(s)


def paragraph_html(text: str):
    """A paragraph of the Markdown subset as HTML: bullets (``- ``) or one ``<p>``."""
    from markupsafe import Markup

    lines = [ln.rstrip() for ln in str(text).strip().splitlines()]
    if lines and all(ln.startswith("- ") or ln.startswith("  ") for ln in lines) \
            and lines[0].startswith("- "):
        items, cur = [], []
        for ln in lines:
            if ln.startswith("- ") and cur:
                items.append(" ".join(cur))
                cur = []
            cur.append(ln[2:].strip() if ln.startswith("- ") else ln.strip())
        items.append(" ".join(cur))
        return Markup("<ul>" + "".join(f"<li>{_inline_html(i)}</li>" for i in items) + "</ul>")
    return Markup(f"<p>{_inline_html(' '.join(ln.strip() for ln in lines))}</p>")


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
    n_table = 0
    for rs in report.sections:
        items = []
        for item in rs.section.body:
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
        sections.append({"number": rs.number, "key": rs.key, "title": rs.title,
                         "status": rs.status, "label": _status_label(rs.status),
                         "note": _inline_html(rs.section.note), "body": items})
    return _template().render(title=f"imsc-opt report: case {report.case}",
                              description=report.description, command=report.command,
                              version=__version__, sections=sections,
                              n_figures=len(names))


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
