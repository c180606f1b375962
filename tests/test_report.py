"""``imsc-opt report``: sections, the self-contained HTML page, the Markdown with PNGs, and
the page rendered in a real headless browser (Debian's chromium)."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
import subprocess
from contextlib import redirect_stdout
from pathlib import Path

import pytest

from imsc_opt.cli import main
from imsc_opt.report import render
from imsc_opt.report.render import (
    SECTIONS,
    Figure,
    Section,
    SectionSpec,
    Table,
    Unavailable,
    build_report,
    case_file_notes,
    render_html,
    render_markdown,
    write_report,
)

try:
    from figure_units import unlabelled_axes
except ImportError:  # tests/ imported as a package
    from tests.figure_units import unlabelled_axes

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: sections whose data exist in this version; the others must say why they are missing
WRITTEN = ("case", "structure", "participation", "table_6_1", "lqr", "verification",
           "actuators", "table_6_2", "minfuel", "state_plane", "switching", "gap", "fuel_vs_tf")


#: each figure the ``rendered`` report drew: (its title, its axes without a unit)
FIGURE_UNITS: list = []


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """The default case's report written by the CLI, with its --json summary; every
    figure is checked for units on the way (:data:`FIGURE_UNITS`)."""
    from imsc_opt.report import figures as fg
    from imsc_opt.report import plots

    out = tmp_path_factory.mktemp("report") / "ch6"
    buf = io.StringIO()
    real = plots.png_bytes

    def png_bytes(fig, *a, **k):
        title = fig.texts[0].get_text() if fig.texts else (fig.axes[0].get_title()
                                                           if fig.axes else "")
        FIGURE_UNITS.append((title, unlabelled_axes(fig)))
        return real(fig, *a, **k)

    saved = fg.save

    def save(fig, path):  # the LQR section's Figs. 6.5-6.8 are written as files first
        FIGURE_UNITS.append((str(path), unlabelled_axes(fig)))
        return saved(fig, path)

    with pytest.MonkeyPatch.context() as mp, redirect_stdout(buf):
        mp.setattr(plots, "png_bytes", png_bytes)
        mp.setattr(fg, "save", save)
        status = main(["report", "ch6", "--out", str(out), "--json", "--quiet"])
    return out, status, json.loads(buf.getvalue())


def test_every_figure_labels_its_axes_with_units(rendered):
    _, _, summary = rendered
    assert len(FIGURE_UNITS) == len(summary["figures"])
    assert [(t, bad) for t, bad in FIGURE_UNITS if bad] == []


def test_the_summary_comes_first_with_the_verdict_ladder_and_fuel_figure(rendered):
    """The verdict carries the gap section's own numbers; the ladder and the figure of
    where the fuel goes follow, before the contents."""
    out, _, summary = rendered
    md = (out / "report.md").read_text(encoding="utf-8")
    assert md.index("## Summary") < md.index("## Contents")
    head = md[md.index("## Summary"):md.index("## Contents")]
    m = re.search(r"\| J_imsc: actuator fuel of F = C\^-1 N \| ([0-9.e+-]+) \|", md)
    g = re.search(r"\| J_global, certified upper bound \| ([0-9.e+-]+) \|", md)
    assert m and g, "the gap section's table"
    J, Jg = float(m.group(1)), float(g.group(1))
    line = head.splitlines()[2]
    assert line.startswith(f"**IMSC spends {J / Jg:.3g}x the certified minimum fuel "
                           f"(J_imsc {J:.4g} vs J_global {Jg:.5g} lbf s, interval "), line
    assert "The gap's ladder" in head and "summary-fuel" in summary["figures"][0]
    html = (out / "report.html").read_text(encoding="utf-8")
    assert html.index('id="summary"') < html.index("<nav>")
    assert "IMSC spends" in html[html.index('id="summary"'):html.index("<nav>")]


def test_the_fuel_figure_has_the_global_optimum():
    from imsc_opt.report.sections.minfuel import global_fuel

    arcs = [[(0.0, 1.0, 2.0), (2.0, 3.0, -1.0)], [(0.5, 1.5, 4.0)]]
    # actuator 1: 2 lbf on [0, 1], 1 lbf on [2, 3]; actuator 2: 4 lbf on [0.5, 1.5]
    assert list(global_fuel(arcs, [0.0, 0.5, 1.0, 2.5, 3.0, 9.0])) == [0.0, 1.0, 4.0, 6.5,
                                                                        7.0, 7.0]


def test_cli_summary_and_sections(rendered):
    out, status, summary = rendered
    assert status == 0
    assert summary["case"] == "ch6" and summary["failed"] == 0
    by_key = {s["key"]: s for s in summary["sections"]}
    assert [s["key"] for s in summary["sections"]] == [s.key for s in SECTIONS]
    for key in WRITTEN:
        assert by_key[key]["status"] == "ok", by_key[key]
    for s in summary["sections"]:
        if s["status"] != "ok":
            assert s["status"] == "unavailable"
            assert s["note"].startswith("not available in this version: "), s
    assert Path(summary["html"]).is_file() and Path(summary["markdown"]).is_file()
    assert len(summary["figures"]) >= 19  # Figs. 6.1 (two), 6.3, 6.5-6.12, switching, gap,
    #                                        sensitivity (three), robust (two)
    for key in ("sensitivity", "robust"):
        assert by_key[key]["status"] == "ok", by_key[key]


def test_html_is_self_contained(rendered):
    out, _, summary = rendered
    html = (out / "report.html").read_text(encoding="utf-8")
    assert not re.search(r"https?://", html), "external reference in the page"
    assert not re.search(r"<(link|script|iframe|object|embed)\b", html, re.I)
    assert "url(" not in html and "@import" not in html
    srcs = re.findall(r"<img\b[^>]*\bsrc=\"([^\"]*)\"", html)
    assert len(srcs) == len(summary["figures"]) == len(re.findall(r"<img\b", html))
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1], validate=True)[:8] == PNG_MAGIC
    # every other attribute that could load something points inside the page
    for ref in re.findall(r"\b(?:href|src)=\"([^\"]*)\"", html):
        assert ref.startswith(("#", "data:image/png;base64,")), ref
    # a table of contents entry and an anchor per section; numbered captions
    for s in SECTIONS:
        assert f'href="#{s.key}"' in html and f'id="{s.key}"' in html
    # the summary's figure comes first, then the sections' in order
    assert "Figure 1. Where the fuel goes" in html
    assert "Figure 2 (report Fig. 6.1)" in html


def test_markdown_references_existing_pngs(rendered):
    out, _, summary = rendered
    md = (out / "report.md").read_text(encoding="utf-8")
    refs = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert refs and len(refs) == len(summary["figures"])
    for ref in refs:
        assert "/" not in ref and not ref.startswith("http")
        assert (out / ref).read_bytes()[:8] == PNG_MAGIC
    assert sorted(refs) == sorted(p.name for p in out.glob("*.png"))
    assert "| lqr.table_6_1 |" in md  # the verification table
    size = sum(p.stat().st_size for p in out.iterdir())
    # a budget for the page, not a tolerance: 3.43 MB without the atlas once the
    # sensitivity and robust sections added their five figures
    assert size < 3.6e6, f"report of {size / 1e6:.1f} MB"


def test_published_numbers_come_from_the_reference_file(rendered):
    from imsc_opt.reference import table

    md = (rendered[0] / "report.md").read_text(encoding="utf-8")
    t = table("table_6_1")
    for v in t["modified_frequency"] + t["damped_frequency"]:
        assert f"{v:.7g}" in md


def test_rewrite_removes_stale_figures_of_its_own_only(tmp_path):
    """A figure an earlier report wrote (its manifest lists it) is removed when the new
    report has no such figure; a user's files are kept (tests/test_files.py: refused)."""
    import json

    from imsc_opt.report.render import MANIFEST

    (tmp_path / "fig99-old.png").write_bytes(PNG_MAGIC)
    (tmp_path / MANIFEST).write_text(json.dumps({"files": ["fig99-old.png"]}))
    (tmp_path / "keep.png").write_bytes(PNG_MAGIC)
    spec = SectionSpec("one", "One", lambda ctx: Section("One", ["text"]))
    write_report(build_report("ch6", sections=[spec]), tmp_path)
    assert not (tmp_path / "fig99-old.png").exists() and (tmp_path / "keep.png").exists()


def _png() -> bytes:
    import matplotlib.pyplot as plt

    from imsc_opt.report.plots import png_bytes

    fig, ax = plt.subplots(figsize=(2, 1))
    ax.plot([0, 1], [0, 1])
    return png_bytes(fig, dpi=50)


def test_missing_modules_and_errors_become_notes(tmp_path):
    def broken(ctx):
        raise RuntimeError("boom")

    def no_data(ctx):
        raise Unavailable("no data for this case")

    def good(ctx):
        return Section("Good", ["A `code` and **bold** paragraph.", "- one\n- two",
                                Table(["a", "b"], [[1, 2.5], ["x|y", None]], caption="T"),
                                Figure("tiny", _png(), "A tiny figure.", ref="Fig. 0")])

    specs = [SectionSpec("missing", "Missing", good, ("imsc_opt.no_such_module",)),
             SectionSpec("nodata", "No data", no_data),
             SectionSpec("broken", "Broken", broken),
             SectionSpec("good", "Good", good)]
    rep = build_report("ch6", sections=specs)
    st = {s.key: s.section for s in rep.sections}
    assert st["missing"].status == "unavailable"
    assert "imsc_opt.no_such_module" in st["missing"].note
    assert st["nodata"].note == "not available in this version: no data for this case"
    assert st["broken"].status == "failed" and "RuntimeError: boom" in st["broken"].note
    assert [s.key for s in rep.failed] == ["broken"]
    html, md = render_html(rep), render_markdown(rep)
    assert "<code>code</code>" in html and "<strong>bold</strong>" in html
    assert "<ul><li>one</li><li>two</li></ul>" in re.sub(r">\s+<", "><", html)
    assert "x\\|y" in md and "![Figure 1 (report Fig. 0). A tiny figure.](fig01-tiny.png)" in md
    assert html.count("<img") == 1


def test_html_escapes_text():
    spec = SectionSpec("x", "X", lambda ctx: Section("X <b>", ["a <script>alert(1)</script>"]))
    html = render_html(build_report("ch6", sections=[spec]))
    assert "<script>" not in html and "&lt;script&gt;" in html


def test_case_file_notes():
    from imsc_opt.case_file import packaged_case_path

    notes = dict(case_file_notes(packaged_case_path("ch6")))
    assert "Fitted to the twelve Table 6.1" in notes["structure.block"]
    assert "actuators" in notes


def test_registry_is_ordered_and_unique():
    keys = [s.key for s in SECTIONS]
    assert len(keys) == len(set(keys))
    assert keys[: len(WRITTEN)] == list(WRITTEN)
    with pytest.raises(ValueError):
        render.section("case", "again")(lambda ctx: None)


def test_cli_help_and_errors(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["report", "--help"])
    assert "imsc-opt report ch6 --out reports/ch6" in capsys.readouterr().out
    assert main(["report", "no-such-case", "--out", str(tmp_path / "x")]) == 2
    assert "CASE" in capsys.readouterr().err


def test_canonical_report_is_present():
    """reports/ch6 holds the default case's report (``imsc-opt report ch6 --out reports/ch6``)."""
    d = ROOT / "reports" / "ch6"
    md = (d / "report.md").read_text(encoding="utf-8")
    assert "imsc-opt report ch6 --out reports/ch6" in md
    for ref in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (d / ref).is_file(), ref
    assert (d / "report.html").is_file()
    # a budget for the repository, not a numerical tolerance: 26 figures stored twice (PNG,
    # and base64 in the self-contained page) measured 3.83 MB once the sensitivity and
    # robust sections added five (3.13 MB before)
    assert sum(p.stat().st_size for p in d.iterdir()) < 4.0e6


# The page is opened in Debian's chromium; a script injected into a copy (the report itself
# has none) records on the body whether every image decoded with a non-zero size.
PROBE = """<script>
window.addEventListener("load", function () {
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  document.body.setAttribute("data-images-total", String(imgs.length));
  document.body.setAttribute("data-images-loaded", String(ok.length));
  document.body.setAttribute("data-page-height", String(document.body.scrollHeight));
  document.body.setAttribute("data-sections", String(document.querySelectorAll("section").length));
});
</script>
"""


@pytest.mark.skipif(not CHROMIUM.exists(),
                    reason="/usr/bin/chromium is absent (Debian: apt-get install chromium)")
def test_page_renders_in_headless_chromium(rendered, tmp_path):
    out, _, summary = rendered
    page = tmp_path / "probe.html"
    html = (out / "report.html").read_text(encoding="utf-8")
    page.write_text(html.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    profile = tmp_path / "profile"
    profile.mkdir()
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--disable-dev-shm-usage", f"--user-data-dir={profile}",
           "--window-size=1200,900", "--virtual-time-budget=10000", "--dump-dom",
           page.as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    m = re.search(r"<body[^>]*>", proc.stdout)
    assert m, "no body in the dumped DOM"
    attrs = dict(re.findall(r'data-([a-z-]+)="([^"]*)"', m.group(0)))
    n = len(summary["figures"])
    assert attrs.get("images-total") == str(n), attrs
    assert attrs.get("images-loaded") == str(n), attrs
    assert attrs.get("sections") == str(len(SECTIONS))
    assert int(attrs["page-height"]) > 5000  # laid out, not an empty page
    shutil.rmtree(profile, ignore_errors=True)
