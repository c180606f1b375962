"""The report's document model and its section registry.

A :class:`Section` is a title and a body of paragraphs, :class:`Table` and :class:`Figure`
items; :data:`SECTIONS` is the ordered registry the :func:`section` decorator fills, and
:class:`ReportContext` the objects the sections share.  :func:`num` and :func:`pct` format
the numbers of the tables.

Adding a section
----------------
Write one module under ``imsc_opt/report/sections/`` with one function, and list the
module in :data:`imsc_opt.report.sections.SECTION_MODULES` where it belongs in the order::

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

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from imsc_opt.cases import PACKAGED_NAMES, Case, load_case
from imsc_opt.formatting import fmt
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
    figure it reproduces (``ref``, a string such as Fig. 6.1)."""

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

    def __init__(self, case: Case | str | None = None, atlas_table: Path | None = None,
                 monte_carlo=None):
        super().__init__(case if isinstance(case, Case) else load_case(case))
        self.spec = case if isinstance(case, str) else None
        #: the atlas table of the ``atlas`` section (``imsc-opt report --atlas``)
        self.atlas_table = None if atlas_table is None else Path(atlas_table)
        #: the ``sensitivity`` section's Monte Carlo: a
        #: :class:`~imsc_opt.sensitivity.monte_carlo.MonteCarloResult`, a number of draws
        #: to run (``imsc-opt report --monte-carlo DRAWS``) or None (its command only)
        self.monte_carlo = monte_carlo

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

        return optimality_gap(setup=self.setup, anatomy=False)  # gap_section_items: its own

    @cached_property
    def anatomy(self):
        """The gap's anatomy (:func:`imsc_opt.anatomy.ladder.gap_anatomy`) at
        :attr:`full_gap`'s bounds and horizon, reusing its certified fuels."""
        from imsc_opt.anatomy.ladder import gap_anatomy

        g = self.full_gap
        return gap_anatomy(self.setup, g.bounds, g.horizon, J_imsc=g.J_imsc,
                           imsc_within_bounds=g.individual_bounds_hold, J_global=g.J_global,
                           J_global_lower=g.J_global_lower)

    @cached_property
    def lqr(self):
        from imsc_opt.closed_loop import lqr_case

        return lqr_case(self.case)

    @cached_property
    def campaign(self):
        from imsc_opt.verify import run_campaign

        return run_campaign(self)  # its results cached here are the sections' own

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
