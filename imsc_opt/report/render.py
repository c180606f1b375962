"""The ``imsc-opt report`` document: an ordered list of sections, rendered twice.

A report is built from :data:`SECTIONS`, an ordered registry of section functions
``(ctx) -> Section``.  A :class:`Section` is a title and a body: paragraphs (a small
Markdown subset: ``code``, ``**bold**``, ``- `` bullet lists), :class:`Table` and
:class:`Figure` items, in reading order.  The same sections are written as

* ``report.html``: one self-contained page, figures embedded as base64 ``data:`` URIs,
  a small inline style sheet, no script and no external reference (readable offline);
* ``report.md``: the same text and tables as Markdown, figures as PNG files next to it.

Adding a section
----------------
Write one function and register it where it belongs in the order::

    @section("gap", "Optimality gaps with certificates", requires=("imsc_opt.gap",))
    def gap_section(ctx: ReportContext) -> Section:
        g = ctx.case ...                     # compute, or take from ctx (cached objects)
        return Section("Optimality gaps with certificates",
                       ["One paragraph.", Table(headers, rows, caption="..."),
                        Figure("gap", plots.png_bytes(fig), "caption", ref="Fig. 6.9")])

A module in ``requires`` that cannot be imported, or a function that raises
:class:`Unavailable` (data missing for this case), gives the section a "not available in
this version: <reason>" note instead of a body; any other exception gives a "failed" note
with the error, and ``imsc-opt report`` then exits with status 1.  Report numbers come
from the computations and, for the published values, only from
:func:`imsc_opt.reference.table`.
"""

from __future__ import annotations

import base64
import importlib
import re
import struct
import tempfile
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from imsc_opt import __version__
from imsc_opt.cases import PACKAGED_NAMES, Case, load_case
from imsc_opt.cli.output import fmt
from imsc_opt.errors import InputError
from imsc_opt.reference import table as reference_table
from imsc_opt.verify import Context

# --- the document model ------------------------------------------------------------------


@dataclass(frozen=True)
class Table:
    """A table: ``headers``, ``rows`` of cells (numbers are formatted by :func:`num`),
    a caption, and an alignment string of ``<``/``>`` per column (default: numbers right)."""

    headers: Sequence[str]
    rows: Sequence[Sequence]
    caption: str = ""
    align: str | None = None


@dataclass(frozen=True)
class Figure:
    """A PNG figure: ``slug`` (file-name stem), the PNG bytes, its caption and the report
    figure it reproduces (``ref``, e.g. ``"Fig. 6.1"``)."""

    slug: str
    png: bytes
    caption: str
    ref: str = ""

    @property
    def size(self) -> tuple[int, int]:
        """Pixel width and height, read from the PNG header."""
        if self.png[:8] != b"\x89PNG\r\n\x1a\n":
            raise ValueError(f"figure {self.slug}: not a PNG")
        return struct.unpack(">II", self.png[16:24])


@dataclass(frozen=True)
class Section:
    """One section of the report.

    Attributes
    ----------
    title : str
    body : sequence of str, Table or Figure
        Reading order; a string is a paragraph in the Markdown subset of the module doc.
    status : {"ok", "unavailable", "failed"}
        Set by :func:`build_report`.
    note : str
        Why a section is unavailable or failed.
    """

    title: str
    body: Sequence = ()
    status: str = "ok"
    note: str = ""


class Unavailable(Exception):
    """Raised by a section function whose data do not exist for this case or version."""


@dataclass(frozen=True)
class SectionSpec:
    """A registered section: anchor ``key``, ``title``, function, modules it needs."""

    key: str
    title: str
    fn: Callable
    requires: tuple = ()


#: the report's sections, in order (filled by :func:`section`)
SECTIONS: list[SectionSpec] = []


def section(key: str, title: str, requires: Sequence[str] = ()):
    """Register a section function ``(ctx) -> Section`` at the end of :data:`SECTIONS`."""

    def deco(fn):
        if any(s.key == key for s in SECTIONS):
            raise ValueError(f"section key {key!r} registered twice")
        SECTIONS.append(SectionSpec(key, title, fn, tuple(requires)))
        return fn

    return deco


class ReportContext(Context):
    """The case of a report and the objects its sections share, computed once, lazily
    (structure, modes and control setup as in the verification campaign's context)."""

    def __init__(self, case: Case | str | None = None):
        super().__init__(case if isinstance(case, Case) else load_case(case))
        self.spec = case if isinstance(case, str) else None

    @cached_property
    def case_file(self) -> Path | None:
        """The TOML file the case was read from (None for a model file or a Case object)."""
        from imsc_opt.case_file import packaged_case_path

        name = self.spec or (self.case.name if self.case.name in PACKAGED_NAMES else None)
        if name in PACKAGED_NAMES:
            return packaged_case_path(name)
        if name and name.lower().endswith(".toml"):
            return Path(name)
        return None

    @cached_property
    def minfuel_design(self):
        """The case's minimum-fuel design at its bounds."""
        from imsc_opt.minfuel.synthesis import design_case

        return design_case(setup=self.setup, bound=self.case.bounds(self.setup.c))

    @cached_property
    def full_gap(self):
        """The optimality gap with the LQR fuel and the residual modes at rest."""
        from imsc_opt.gap import optimality_gap

        return optimality_gap(setup=self.setup)

    @cached_property
    def lqr(self):
        from imsc_opt.closed_loop import lqr_case

        return lqr_case(self.case)

    @cached_property
    def campaign(self):
        from imsc_opt.verify import run_campaign

        return run_campaign(self.case)

    def reference(self, name: str) -> dict:
        """A published table from ``imsc_opt/data/cr3760.toml``."""
        return reference_table(name)

    @property
    def ch6_layout(self) -> bool:
        """The case's lattice has the layout of the report's Ch. VI example, so the
        published Ch. VI tables (frequencies, symmetry, r0) describe the same structure."""
        lat = self.case.lattice
        ref = self.reference("ch6_structure")
        return lat is not None and (lat.n_a, lat.n_b, lat.configuration) == (
            ref["n_a"], ref["n_b"], "cable")

    def need_lattice(self):
        if self.case.lattice is None or self.structure.dof_map is None:
            raise Unavailable("the case is a loaded model without lattice geometry")
        return self.case.lattice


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
                 progress: Callable | None = None, command: str = "") -> Report:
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
    """
    ctx = ReportContext(case)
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


# --- formatting helpers -------------------------------------------------------------------


def num(x, digits: int = 6) -> str:
    """Compact number formatting for report tables (``-`` for None)."""
    if x is None:
        return "-"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return fmt(float(x) if isinstance(x, np.floating) else x, digits)


def pct(x, digits: int = 1) -> str:
    """A relative value as a signed percentage."""
    return "-" if x is None or not np.isfinite(x) else f"{100 * x:+.{digits}f} %"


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


# --- the sections --------------------------------------------------------------------------

_UNITS = {"member_length": "in", "width": "in", "thickness": "in", "E": "psi",
          "density": "lb/in^3", "size": "in", "mass": "lbf s^2/in", "inertia_x": "lbf s^2 in",
          "inertia_y": "lbf s^2 in", "length": "in", "diameter": "in", "pretension": "lbf",
          "gravity": "in/s^2"}


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    out = []
    for k, v in d.items():
        if isinstance(v, dict):
            out += _flatten(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def case_file_notes(path: Path) -> list[tuple[str, str]]:
    """The comments of a TOML case file as ``(table it belongs to, text)`` blocks.

    A comment block belongs to the table header that follows it, or else to the table it
    sits in.  The case files carry their provenance this way (e.g. the calibration of the
    unpublished block properties in ``ch6.toml``).
    """
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except OSError:
        return []
    out, block, current = [], [], "file header"
    for ln in lines + [""]:
        s = ln.strip()
        if s.startswith("#"):
            block.append(s.lstrip("#").strip())
            continue
        if block:
            m = re.match(r"\[([^\]]+)\]", s)
            owner = m.group(1) if m else current
            out.append((owner, " ".join(b for b in block if b)))
            block = []
        m = re.match(r"\[([^\]]+)\]", s)
        if m:
            current = m.group(1)
    return [(o, t) for o, t in out if t]


@section("case", "The case and the model")
def case_section(ctx: ReportContext) -> Section:
    c = ctx.case
    st = ctx.structure
    body = [f"**{c.name}**: {c.description}."]
    rows = []
    if c.lattice is not None:
        for k, v in _flatten(c.lattice.to_dict()):
            if k == "block.mass" or k == "block.inertia_x" or k == "block.inertia_y" \
                    or isinstance(v, float):
                v = num(float(v), 5)
            rows.append([f"structure.{k}", "-" if v is None else str(v),
                         _UNITS.get(k.rsplit(".", 1)[-1], "")])
    elif c.model_file:
        rows.append(["structure.path", c.model_file, ""])
    dofs = str(st.n_dof)
    if ctx.ch6_layout:
        dofs += f" (report Ch. VI: {ctx.reference('ch6_structure')['n_dof']})"
    rows += [["degrees of freedom", dofs, ""],
             ["modes computed / controlled", f"{c.n_modes} / {c.controlled_modes}", ""]]
    if c.actuators:
        from imsc_opt.actuators import format_actuators

        nodes = ""
        if st.dof_map is not None:
            nodes = ", ".join(str(st.dof_map.grid_node(i, j)) for i, j, _ in c.actuators)
        rows += [["actuators (i, j, k)", format_actuators(c.actuators), ""],
                 ["actuator nodes", nodes, ""],
                 ["actuator bounds M", ", ".join(num(b) for b in c.actuator_bounds), "lbf"]]
    if c.impulse_node is not None:
        rows.append(["initial condition",
                     f"impulse {num(c.impulse_magnitude)} at node {c.impulse_node} "
                     f"(DOF type {c.impulse_dof})", "lbf s"])
    rows += [["LQR rho = R w^2", num(c.lqr_rho), ""],
             ["structural damping ratio", num(c.structural_damping), ""],
             ["LQR horizon", num(c.horizon), "s"],
             ["minimum-fuel horizon", num(c.minfuel_horizon)
              + (" (the largest modal minimum time)" if not c.minfuel_horizon else ""), "s"]]
    body.append(Table(["parameter", "value", "unit"], rows,
                      caption=f"Parameters of case {c.name} (units: inch, lbf, second).",
                      align="<<<"))
    notes = case_file_notes(ctx.case_file) if ctx.case_file else []
    if notes:
        body.append(f"Notes in the case file `{ctx.case_file.name}`, by the table they "
                    "annotate:")
        body.append("\n".join(f"- `[{o}]` {t}" if o != "file header" else f"- {t}"
                              for o, t in notes))
    if c.lattice is not None:
        body.append("The block mass and inertias are not in the report; the default case "
                    "uses values fitted to the twelve Table 6.1 frequencies "
                    "(`imsc-opt calibrate`, README section \"The default case and its "
                    "calibration\").  Section 4 gives the residual mode by mode.")
    return Section("The case and the model", body)


@section("structure", "The structure and its lowest modes")
def structure_section(ctx: ReportContext) -> Section:
    from imsc_opt.report import plots

    lat = ctx.need_lattice()
    dm, m, c = ctx.structure.dof_map, ctx.modal, ctx.case
    acts = [(dm.grid_node(i, j), k) for i, j, k in c.actuators]
    same = ctx.ch6_layout
    pub = ctx.reference("table_6_1")["frequencies"] if same else []
    pub_sym = ctx.reference("ch6_modes")["symmetry"] if same else []
    n_members = len(plots.lattice_members(dm))
    n_cables = len(plots.cable_lines(dm, lat))
    body = [f"{lat.n_a} x {lat.n_b} lattice: {int(np.isfinite(dm.grid[:, 0]).sum())} rigid "
            f"blocks joined by {n_members} beam members, {lat.configuration} configuration"
            + (f" with {n_cables} suspension cables" if n_cables else "")
            + f"; {ctx.structure.n_dof} degrees of freedom (w, theta_x, theta_y per node).",
            Figure("structure", plots.png_bytes(plots.structure_plan(
                dm, lat, acts, c.impulse_node, c.response_nodes)),
                "Plan view of the lattice: node numbers (bold: the response nodes of Fig. 6.5) "
                "and triple-index grid positions (i, j), beam members, rigid blocks drawn to "
                "scale, the suspension cables and their supports, the actuators and the "
                "impulse node.", ref="Fig. 6.1"),
            f"The {m.n_modes} lowest modes ({m.method} eigensolver, max |U^T M U - I| = "
            f"{num(m.orthonormality_error, 2)}).  Each panel shows w over the lattice; "
            "members are drawn by cubic interpolation of the nodal deflections and slopes, "
            "rigid blocks move rigidly, cables run straight to their fixed supports.",
            Figure("modes", plots.png_bytes(plots.mode_shapes(
                dm, lat, m.frequencies, m.shapes, m.symmetry, pub or None,
                controlled=c.controlled_modes)),
                f"The {min(12, m.n_modes)} lowest mode shapes with their frequencies and "
                "symmetry class about x = 0 (S/A)"
                + (", and the published Table 6.1 frequency of the same mode number." if same
                   else "."), ref="Fig. 6.1")]
    rows = []
    for r in range(m.n_modes):
        rows.append([r + 1, float(m.frequencies[r]), num(pub[r], 7) if r < len(pub) else "-",
                     m.symmetry[r], pub_sym[r] if r < len(pub_sym) else "-",
                     "controlled" if r < c.controlled_modes else "residual"])
    if same:
        body.append(Table(["mode", "ω model (rad/s)", "ω Table 6.1", "class",
                           "class (report)", "role"], rows,
                          caption="Modes of the model against the report.", align=">>><<<"))
    else:
        body.append(Table(["mode", "ω (rad/s)", "class", "role"],
                          [[r[0], r[1], r[3], r[5]] for r in rows],
                          caption="Modes of the model (the report publishes modes of the Ch. "
                                  "VI layout only).", align=">><<"))
    return Section("The structure and its lowest modes", body)


@section("participation", "Mode participation")
def participation_section(ctx: ReportContext) -> Section:
    from imsc_opt.report import plots

    s = ctx.setup
    m, st, c = s.modal, s.initial, s.c
    r0_pub = ctx.reference("table_6_2")["r0"] if ctx.ch6_layout else []
    fig = plots.participation_bars(m.frequencies, st.participation, m.symmetry, c)
    rows = [[r + 1, float(m.frequencies[r]), m.symmetry[r], float(st.velocity[r]),
             float(st.amplitude[r])] + ([float(r0_pub[r]) if r < len(r0_pub) else None]
                                        if r0_pub else []) + [float(st.participation[r])]
            for r in range(m.n_modes)]
    body = [f"Initial condition: an impulse of {num(ctx.case.impulse_magnitude)} lbf s at node "
            f"{ctx.case.impulse_node}, so xi_r(0) = 0 and xi_r'(0) = u_r[node] (the modal "
            "velocities).  The participation factor of a mode is its share of the initial "
            f"energy among the {m.n_modes} computed modes.  An impulse on the mirror line "
            "excites no antisymmetric mode."
            + ("  The model's r0 differ from the published ones because its modes do "
               "(Section 4: frequencies; the published mode shapes are not available)."
               if r0_pub else ""),
            Figure("participation", plots.png_bytes(fig),
                   "Mode participation factors against natural frequency; controlled modes "
                   "dark, residual modes light, each bar labelled with the mode number and "
                   "symmetry class.", ref="Fig. 6.3"),
            Table(["mode", "ω (rad/s)", "class", "xi'(0)", "r0 model"]
                  + (["r0 Table 6.2"] if r0_pub else []) + ["participation"], rows,
                  caption="Modal initial state: r0 = sqrt(xi0^2 + (xi0'/ω)^2) (5.97)"
                          + (" of the model against the published r0 of Table 6.2."
                             if r0_pub else "; NaN for rigid-body modes."))]
    return Section("Mode participation", body)


@section("table_6_1", "Table 6.1 reproduction")
def table_6_1_section(ctx: ReportContext) -> Section:
    from imsc_opt.lqr import modal_lqr
    from imsc_opt.report import plots

    t = ctx.reference("table_6_1")
    w = np.array(t["frequencies"])
    n = len(t["modified_frequency"])
    d = modal_lqr(w[:n], rho=t["rho"], structural_damping=t["structural_damping"])
    rows = []
    for r in range(n):
        rows.append([r + 1, num(w[r], 7), num(t["modified_frequency"][r], 7),
                     num(d.omega_n[r], 7), num(d.omega_n[r] / t["modified_frequency"][r] - 1, 2),
                     num(t["damped_frequency"][r], 7), num(d.omega_d[r], 7),
                     num(d.omega_d[r] / t["damped_frequency"][r] - 1, 2)])
    zeta_err = float(np.max(np.abs(d.zeta / t["damping_ratio"] - 1)))
    phase_err = float(np.max(np.abs(d.phase / t["phase_angle"] - 1)))
    body = [f"The closed-form modal LQR (3.11-3.15) on the published frequencies, with "
            f"rho = R ω^2 = {num(t['rho'])} for every mode and structural damping "
            f"{num(t['structural_damping'])} added to the control damping, as in the report.",
            Table(["mode", "ω (published)", "ω_n published", "ω_n computed", "rel. error",
                   "ω_d published", "ω_d computed", "rel. error"], rows,
                  caption=f"Table 6.1: modified (closed-loop) and damped frequencies (rad/s); "
                          f"source {t['source']}.", align=">" * 8),
            Table(["quantity", "published", "computed", "max rel. error over modes"],
                  [["damping ratio ζ", num(t["damping_ratio"], 7), num(d.zeta[0], 7),
                    num(zeta_err, 2)],
                   ["phase angle (rad)", num(t["phase_angle"], 7), num(d.phase[0], 7),
                    num(phase_err, 2)]],
                  caption="Table 6.1: damping ratio and phase angle (equal for all modes, "
                          "since rho is).", align="<>>>"),
            "The table prints six digits, so relative errors up to a few 1e-7 are rounding; "
            "`imsc-opt verify` checks this table to 1e-5 (`lqr.table_6_1`)."]
    if not ctx.ch6_layout:
        body.append(f"Case {ctx.case.name} does not have the Ch. VI layout, so its "
                    "frequencies are not compared with the published ones.")
        return Section("Table 6.1 reproduction", body)
    m = ctx.modal
    k = min(m.n_modes, w.size)
    res = m.frequencies[:k] / w[:k] - 1
    rms = float(np.sqrt(np.mean(res**2)))
    sym_pub = ctx.reference("ch6_modes")["symmetry"]
    c = ctx.case.controlled_modes
    same = tuple(m.symmetry[:len(sym_pub)]) == tuple(sym_pub)
    body += [f"The FE model's own frequencies (case {ctx.case.name}) against the published "
             f"ones: calibration residual **{100 * rms:.1f} % RMS** over {k} modes; symmetry "
             f"order of the controlled modes {' '.join(m.symmetry[:c])} "
             f"({'as' if same else 'unlike'} the report's {' '.join(sym_pub)}).",
             Figure("frequencies", plots.png_bytes(plots.frequency_comparison(
                 m.frequencies, w, m.symmetry, model_label=f"FE model ({ctx.case.name})")),
                 "Natural frequencies of the FE model against Table 6.1, and the relative "
                 "residual per mode (labels: symmetry class of the model's mode).",
                 ref="Table 6.1"),
             Table(["mode", "published", "model", "residual"],
                   [[r + 1, num(w[r], 7), float(m.frequencies[r]), pct(res[r])]
                    for r in range(k)],
                   caption="Natural frequencies (rad/s): Table 6.1 against the FE model.",
                   align=">>>>")]
    return Section("Table 6.1 reproduction", body)


@section("lqr", "LQR closed loop")
def lqr_section(ctx: ReportContext) -> Section:
    from imsc_opt.cli.lqr_cmd import design_table, lqr_figures

    res = ctx.lqr
    s, c = res.setup, res.setup.case
    modes = design_table(res.design)
    rows = [[r + 1, m["omega"], m["R"], m["gain_position"], m["gain_velocity"], m["zeta"],
             m["omega_n"], m["omega_d"]] for r, m in enumerate(modes)]
    dm = s.structure.dof_map
    peak = np.abs(res.controlled.actuator_force).max(axis=1)
    bounds = c.bounds()
    act_rows = [[f"({i:g}, {j:g}, {k})", dm.grid_node(i, j), float(p), float(b)]
                for (i, j, k), p, b in zip(c.actuators, peak, bounds)]
    with tempfile.TemporaryDirectory() as tmp:
        paths = lqr_figures(res, tmp)
        pngs = [Path(p).read_bytes() for p in paths]
    nodes = ", ".join(str(n) for n in c.response_nodes)
    N = np.abs(res.controlled.modal_force).max(axis=1)
    quiet = [r + 1 for r in range(s.c) if N[r] <= 1e-12 * N.max()]
    quiet_note = (f"  Mode{'s' if len(quiet) > 1 else ''} "
                  f"{', '.join(map(str, quiet))} {'are' if len(quiet) > 1 else 'is'} not "
                  "excited by the impulse: those panels show rounding noise (below "
                  f"{max(N[q - 1] for q in quiet):.0e} lbf)." if quiet else "")
    caps = [(f"Displacement w at nodes {nodes}, uncontrolled (structural damping "
             f"{num(c.structural_damping)} only) and under the modal LQR; the two columns "
             "have their own vertical scales.", "Fig. 6.5"),
            ("Modal control forces N_r(t) of the controlled modes." + quiet_note, "Fig. 6.6"),
            ("Actuator forces F(t) = C^-1 N_C(t) (2.75), by actuator node.", "Fig. 6.7"),
            ("Consumed fuel, the integral of sum |F_i| over time.", "Fig. 6.8")]
    body = [f"IMSC with the closed-form modal LQR on the model's own frequencies: rho = "
            f"{num(c.lqr_rho)} for every controlled mode, structural damping "
            f"{num(c.structural_damping)}, the {s.modal.n_modes - s.c} residual modes driven "
            f"by spillover only (2.76); simulated for {num(c.horizon)} s by exact "
            "zero-order-hold propagation.  Section 4 runs the same design on the published "
            "frequencies.",
            Table(["mode", "ω", "R", "position gain", "velocity gain", "ζ", "ω_n", "ω_d"],
                  rows, caption="Modal LQR design (3.11-3.15); frequencies in rad/s."),
            Table(["actuator (i, j, k)", "node", "peak |F| (lbf)", "bound M (lbf)"],
                  act_rows, caption="Peak actuator forces of the LQR design against the "
                                    "bounds of the minimum-fuel design.", align="<>>>"),
            f"Fuel over {num(c.horizon)} s: **{num(res.fuel)} lbf s** "
            f"({num(res.controlled_undamped.total_fuel)} lbf s without structural damping)."]
    for (cap, ref), png, path in zip(caps, pngs, paths):
        body.append(Figure(Path(path).stem.split("_", 2)[-1], png, cap, ref=ref))
    return Section("LQR closed loop", body)


@section("verification", "Verification summary")
def verification_section(ctx: ReportContext) -> Section:
    from imsc_opt.cli.verify_cmd import STATUS_LABEL
    from imsc_opt.verify import summary_line

    camp = ctx.campaign
    rows = [[ch.name, "-" if ch.status == "n/a" else num(ch.error, 3),
             "-" if ch.status == "n/a" else num(ch.tolerance, 3),
             STATUS_LABEL[ch.status], ch.detail] for ch in camp.checks]
    counts = camp.counts()
    body = [f"Every check of `imsc-opt verify {ctx.case.name}`: a closed form or a model "
            "property against an independent numerical counterpart, with its measured error "
            f"and argued tolerance ({len(rows)} checks).  **{summary_line(counts)}**; "
            f"`n/a` marks a check that does not apply to this case, never counted as a pass.",
            Table(["check", "error", "tolerance", "result", "what was compared"], rows,
                  caption=f"Verification campaign on case {camp.case}.", align="<>><<"),
            f"Campaign fingerprint: `{campaign_fingerprint(camp)}`"]
    return Section("Verification summary", body)


def campaign_fingerprint(camp) -> str:
    """The names and statuses of a campaign's checks, in order, as one line.

    A committed report embeds it so that a test can rerun the campaign and tell whether
    the report is stale (``tests/test_reports_fresh.py``): ``name=status`` joined by ``;``.
    """
    return ";".join(f"{c.name}={c.status}" for c in camp.checks)


@section("actuators", "Actuator placement (Ch. IV)")
def actuator_section(ctx: ReportContext) -> Section:
    from imsc_opt.actuators import analyse_actuators, format_actuators

    c = ctx.case
    if not c.actuators:
        raise Unavailable("the case has no actuator set")
    a = analyse_actuators(ctx.modal, ctx.structure.dof_map, c.actuators, c.controlled_modes)
    rows = [["actuator set E (4.6)", format_actuators(a.actuators)],
            ["nodes", ", ".join(str(n) for n in a.nodes)],
            ["symmetry of the controlled modes", " ".join(a.symmetry)],
            ["s (symmetric controlled modes)", num(a.s)],
            ["symmetric set (4.11)", num(a.symmetric_set)],
            ["p, h, v (4.14)", ", ".join(num(x) for x in (a.p, a.h, a.v))],
            ["pairs, unpaired, on-axis h, on-axis v",
             ", ".join(num(x) for x in (a.pairs, a.unpaired, a.on_axis_h, a.on_axis_v))],
            ["Proposition (4.12) predicts singular", num(a.proposition_predicts_singular)],
            ["generalised symmetry test predicts singular", num(a.symmetry_forces_singular)],
            ["numerical rank of C = U_C^T B (4.9)", f"{a.rank} of {a.c}"],
            ["smallest relative singular value", num(float(a.relative_singular_values[-1]), 3)],
            ["rank threshold", num(a.rank_tolerance, 3)],
            ["condition numbers (1-norm, 2-norm)",
             f"{num(a.condition_number_1, 4)}, {num(a.condition_number_2, 4)}"],
            ["det C", num(a.determinant, 4)]]
    rows += [["note", n] for n in a.notes]
    mat = [[f"mode {r + 1} ({a.symmetry[r]})"] + [float(x) for x in a.C[r]]
           for r in range(a.c)]
    body = [("The actuator set is **regular**: IMSC can invert C to turn modal controls "
             "into actuator forces (2.75)." if not a.singular else
             "The actuator set is **singular**: IMSC cannot invert C (2.75)."),
            Table(["quantity", "value"], rows,
                  caption="Analysis of the case's actuator set (`imsc-opt actuators`).",
                  align="<<"),
            Table(["C = U_C^T B"] + [f"node {n}" for n in a.nodes], mat,
                  caption="Mode participation matrix (4.9)."),
            _conjecture_sentence(ctx, c.controlled_modes)]
    return Section("Actuator placement (Ch. IV)", body)


def _conjecture_sentence(ctx: ReportContext, c: int) -> str:
    """The report's conjecture judged on this model from the exhaustive survey of its
    symmetric sets (a batched SVD, well under a second): false if a symmetric set with
    ``p + h > s`` is singular."""
    from imsc_opt.actuators import survey_symmetric_sets

    where = ("The exhaustive measurement over every six-actuator set, the corrected "
             "statement (singular if p + h + u < s or p + h > s) and its proof are in "
             "`reports/conjecture.md` (`python verification/conjecture.py --exhaustive "
             "--report reports/conjecture.md`).")
    sv = survey_symmetric_sets(ctx.modal, ctx.structure.dof_map, c)
    if sv.s is None:
        return ("The report's conjecture cannot be judged by symmetry counting here: a "
                "controlled mode has no pure symmetry class.  " + where)
    n, k = sv.by_relation["p+h>s"]
    verdict = "false" if k else "not contradicted"
    return (f"The report's conjecture (a set with p + h >= s, or any asymmetric set, is "
            f"regular) is {verdict} on this model: {k:,} of the {n:,} symmetric sets of "
            f"{c} actuators with p + h > s are singular (exhaustive survey, "
            f"{sv.n_sets:,} symmetric sets).  " + where)


# --- minimum fuel, transcription and gap sections --------------------------------------


@section("table_6_2", "Table 6.2 reproduction (minimum fuel)",
         requires=("imsc_opt.minfuel.reproduce",))
def table_6_2_section(ctx):
    from imsc_opt.minfuel.reproduce import reproduce_table_6_2

    rep = reproduce_table_6_2()
    rows = [[r.case, r.mode, r.actuator_bound, r.strokes, r.final_time, r.exact_bound,
             r.report_bound, r.report_plan_residual, r.predicted_final_time]
            for r in rep.rows]
    body = ["Each row of Table 6.2 inverted from the published modal data (Table 6.1 "
            "frequencies, r0 and psi): the modal bound its strokes and final time imply, "
            "exactly and by the report's approximate formula (5.107), and the residual of "
            "the report's stroke plan at its final time (exact propagation, relative to "
            "r0).  Derivations: `reports/minfuel_errata.md`.",
            Table(["case", "mode", "M", "n_c", "t_f", "Nhat exact", "Nhat (5.107)",
                   "residual", "t_f predicted"], rows,
                  caption="Table 6.2, row by row (`imsc-opt minfuel --table-6-2`)."),
            "Findings:"] + [f"- {f}" for f in rep.findings]
    return Section("Table 6.2 reproduction (minimum fuel)", body)


@section("minfuel", "Minimum-fuel closed loop (Figs. 6.10-6.12)",
         requires=("imsc_opt.minfuel.synthesis",))
def minfuel_section(ctx):
    from imsc_opt.report import figures as fg
    from imsc_opt.report import plots  # noqa: F401

    d = ctx.minfuel_design
    syn = d.synthesis
    t = np.linspace(0.0, d.horizon, 2001)
    F = syn.force_at(t)
    N = np.array([p.control(t) for p in d.plans])
    # F is piecewise constant on syn.times: the cumulative fuel is exact at the breakpoints
    # and linear in between
    cum = np.concatenate([[0.0], np.cumsum(np.abs(syn.actuator_force).sum(axis=0)
                                           * np.diff(syn.times))])
    fuel = np.interp(t, syn.times, cum)
    lqr = ctx.lqr
    figs = [
        Figure("mf-modal-forces", plots.png_bytes(fg.force_grid(
            t, N, [f"mode {r + 1}" for r in range(ctx.setup.c)], "N (lbf)",
            "Modal on-off control forces (Fig. 6.10)")), "Modal bang-off-bang forces of the "
            "simultaneous-arrival design.", ref="Fig. 6.10"),
        Figure("mf-actuator-forces", plots.png_bytes(fg.force_grid(
            t, F, [f"actuator {k + 1}" for k in range(ctx.setup.c)], "F (lbf)",
            "Actuator forces F = C^-1 N (Fig. 6.11)")), "Synthesised actuator forces "
            "(2.75), piecewise constant between the union of the modal switch times.",
            ref="Fig. 6.11"),
        Figure("mf-fuel", plots.png_bytes(_fuel_both(t, fuel, lqr)), "Actuator fuel against "
               "time: minimum-fuel design and LQR design.", ref="Fig. 6.12")]
    rows = [[r + 1, w, p.fuel, p.final_time, nb]
            for r, (w, p, nb) in enumerate(zip(d.omega, d.plans, d.bounds.Nhat))]
    verdict = ("every actuator bound holds" if np.all(syn.within_bounds)
               else "an actuator bound is broken")
    body = [f"Simultaneous-arrival design at T = {d.horizon:g} s with the modal bounds "
            f"(5.23); actuator fuel {syn.fuel:.6g} lbf s against {lqr.fuel:.6g} for LQR; "
            f"largest |F_i|/M_i = {float(np.max(syn.peak_ratio)):.4g} "
            f"({verdict}).",
            Table(["mode", "omega", "modal fuel", "at rest at", "Nhat"], rows,
                  caption="Modal plans (closed form, exact propagation).")] + figs
    return Section("Minimum-fuel closed loop (Figs. 6.10-6.12)", body)


def _fuel_both(t, fuel, lqr):
    from imsc_opt.report import figures as fg
    from imsc_opt.report import plots  # noqa: F401

    fig = fg.fuel_curve(t, {"minimum fuel (IMSC)": fuel}, "Consumed fuel (Figs. 6.8, 6.12)")
    ax = fig.axes[0]
    ax.plot(lqr.controlled.t, lqr.controlled.fuel, lw=1.3, label="LQR")
    ax.legend()
    return fig


@section("state_plane", "Modal state-plane trajectories: closed form and LP (Fig. 6.9)",
         requires=("imsc_opt.minfuel.synthesis", "imsc_opt.transcribe.lp"))
def state_plane_section(ctx):
    from imsc_opt.report import plots  # noqa: F401
    from imsc_opt.report.figures import plt
    from imsc_opt.transcribe.fuel_problem import fuel_problem, modal_system
    from imsc_opt.transcribe.lp import solve_fuel_lp

    d = ctx.minfuel_design
    amp = np.abs(d.x0).max(axis=1)
    excited = [r for r in range(len(d.plans)) if amp[r] > 1e-9 * amp.max()]
    fig, axes = plt.subplots(1, len(excited), figsize=(3.2 * len(excited), 3.2),
                             squeeze=False)
    errs = []
    for ax, r in zip(axes[0], excited):
        p, w = d.plans[r], d.omega[r]
        nb = float(d.bounds.Nhat[r])
        t = np.linspace(0, d.horizon, 800)
        X = p.state(t)
        scale = w if w > 0 else 1.0
        ax.plot(X[:, 0], X[:, 1] / scale, lw=1.6, label="closed form")
        A, B = modal_system([w], [[1.0]])
        lp = solve_fuel_lp(fuel_problem(A, B, d.x0[r], d.horizon, nb), 1000,
                           minimum_time=False)
        ax.plot(lp.x[:, 0], lp.x[:, 1] / scale, "--", lw=1.0, label="LP (K = 1000)")
        errs.append((r + 1, p.fuel, lp.fuel, lp.fuel / p.fuel - 1))
        ax.set(title=f"mode {r + 1}", xlabel="x1", ylabel="x2 / w" if w > 0 else "x2")
        ax.axhline(0, color="0.7", lw=0.5)
        ax.axvline(0, color="0.7", lw=0.5)
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Modal state-plane trajectories (Fig. 6.9)")
    fig.tight_layout()
    return Section("Modal state-plane trajectories: closed form and LP (Fig. 6.9)", [
        "Each excited mode's trajectory from the closed-form plan (exact propagation) and "
        "from an independent LP transcription of the same modal problem (exact ZOH, "
        "1000 steps, HiGHS).",
        Figure("state-plane", plots.png_bytes(fig), "State-plane trajectories, closed "
               "form against LP.", ref="Fig. 6.9"),
        Table(["mode", "closed-form fuel", "LP fuel", "LP / closed form - 1"], errs,
              caption=_lp_caption([e[3] for e in errs]))])


def _lp_caption(excess) -> str:
    """Caption of the LP-against-closed-form table, from the measured excesses: the LP
    value must be an upper bound (ZOH controls are admissible), up to its solver's
    tolerance (``transcription_checks.LP_SLACK``)."""
    from imsc_opt.verify.transcription_checks import LP_SLACK

    lo, hi = min(excess), max(excess)
    if lo >= -LP_SLACK:
        return (f"The LP value is an upper bound, {lo:.1e} to {hi:.1e} above the closed "
                "form (O(h^2)).")
    return (f"The LP value is BELOW the closed form by {-lo:.1e} (more than the LP's "
            f"tolerance {LP_SLACK:g}): one of the two is wrong.")


@section("switching", "Switching functions against costates",
         requires=("imsc_opt.transcribe.lp",))
def switching_section(ctx):
    from imsc_opt.report import plots  # noqa: F401
    from imsc_opt.report.figures import plt
    from imsc_opt.transcribe.costate import switching_function

    g = ctx.full_gap
    from imsc_opt.gap import global_problem
    from imsc_opt.transcribe.lp import solve_fuel_lp

    prob = global_problem(ctx.setup, g.bounds, g.horizon)
    lp = solve_fuel_lp(prob, 1000, minimum_time=False)
    t = np.linspace(0, g.horizon, 1500)
    sig = switching_function(prob, lp.nu, t)
    sig = sig if sig.shape[0] == len(t) else sig.T
    fig, axes = plt.subplots(2, 3, figsize=(10, 4.6), sharex=True)
    tk = lp.t[:-1] + lp.h / 2
    for i, ax in enumerate(axes.flat[: prob.m]):
        ax.plot(t, sig[:, i], lw=1.2, label="costate: -b_i^T p(t)")
        ax.plot(tk, lp.sigma[:, i], ".", ms=1.5, label="LP dual (step averages)")
        ax.axhline(1, color="0.6", lw=0.6, ls=":")
        ax.axhline(-1, color="0.6", lw=0.6, ls=":")
        ax.set_title(f"actuator {i + 1}", fontsize=9)
    axes.flat[0].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Switching functions of the global problem: |sigma| = 1 on thrust arcs")
    fig.tight_layout()
    return Section("Switching functions against costates", [
        "The global problem's switching function of every actuator, from the LP's dual "
        "(step averages) and from the continuous costate p(t) = expm(-A^T (t - T)) nu "
        "propagated from the recovered terminal multiplier: the actuator thrusts where "
        "|sigma| reaches its weight 1.",
        Figure("switching", plots.png_bytes(fig), "Switching functions, LP dual against "
               "costate.")])


@section("gap", "Optimality gaps with certificates", requires=("imsc_opt.gap",))
def gap_section(ctx):
    from imsc_opt.report.gap_anatomy import gap_section_items

    g = ctx.full_gap
    rows = [["J_modal: sum of the modal closed-form fuels", g.J_modal],
            ["J_imsc: actuator fuel of F = C^-1 N", g.J_imsc],
            ["J_global, certified upper bound", g.J_global],
            ["J_global_lower, weak duality", g.J_global_lower],
            ["certificate width (relative)", g.certificate_gap],
            ["norm-one lower bound sum L_r / ||C||_1", g.lower_bound],
            ["norm-one upper bound ||C^-1||_1 J_modal", g.upper_bound],
            ["ratio J_imsc / J_global", g.ratio],
            ["max |F_i| / M_i of IMSC", g.max_force_ratio],
            ["LQR design's fuel", g.J_lqr],
            ["global, residual modes also at rest", g.J_global_all_modes]]
    return Section("Optimality gaps with certificates", [
        f"Case {g.case}, T = {g.horizon:g} s, bounds "
        f"{', '.join(f'{b:g}' for b in sorted(set(g.bounds)))} lbf (`imsc-opt gap`).  "
        "The global optimum is the LP transcription refined by switch-time optimisation; "
        "its interval is certified by weak duality.",
        Table(["quantity", "value (lbf s)"], rows, caption="Modal decomposition against "
              "the global optimum.", align="<>"),
        *gap_section_items(ctx.setup, g)])


@section("fuel_vs_tf", "Fuel against final time", requires=("imsc_opt.gap",))
def fuel_vs_final_time_section(ctx):
    from imsc_opt.gap import fuel_versus_time
    from imsc_opt.report import plots  # noqa: F401
    from imsc_opt.report.figures import plt

    g = ctx.full_gap
    Ts = np.array([0.25, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0]) * g.horizon / 5.0
    c = fuel_versus_time(setup=ctx.setup, bound=g.bounds, horizons=Ts, steps=1000)
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    rows = c["rows"]
    ax.plot([r["horizon"] for r in rows], [r["J_imsc"] for r in rows], "o-", label="IMSC")
    ok = [r for r in rows if r["J_global_lp"] is not None]
    ax.plot([r["horizon"] for r in ok], [r["J_global_lp"] for r in ok], "s-",
            label="global optimum (LP)")
    ax.set(xlabel="final time T (s)", ylabel="actuator fuel (lbf s)",
           title="Fuel against final time")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    table = [[r["horizon"], r["J_imsc"], r["J_global_lp"], r["note"][:60]] for r in rows]
    return Section("Fuel against final time", [
        Figure("fuel-vs-tf", plots.png_bytes(fig), "Fuel of the IMSC design and of the "
               "global optimum against the common final time."),
        Table(["T (s)", "J_imsc", "J_global (LP, K = 1000)", "note"], table)])


__all__ = ["SECTIONS", "Figure", "Report", "ReportContext", "RenderedSection", "Section",
           "SectionSpec", "Table", "Unavailable", "build_report", "render_html",
           "render_markdown", "run_section", "section", "write_report"]
