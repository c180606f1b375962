"""The report section ``atlas``: the gap atlas (issue "gap atlas", ``imsc-opt atlas``).

Given an atlas table (``imsc-opt report --atlas TABLE``), the section states what the atlas
says, every sentence computed from the table by :func:`imsc_opt.atlas.summary.summarise`
(the same sentences as ``reports/gap_atlas.md``), with its figures and the ten best and
worst designs.  Without a table the section is unavailable, with the command that makes
one.
"""

from __future__ import annotations

from imsc_opt.report.document import Figure, Section, Table, Unavailable, section


@section("atlas", "The gap atlas", requires=("imsc_opt.atlas",))
def atlas_section(ctx):
    from imsc_opt.atlas.run import read_rows
    from imsc_opt.atlas.summary import EXTREME_COLUMNS, FIGURES, extremes, figures, summarise
    from imsc_opt.report.plots import png_bytes

    path = getattr(ctx, "atlas_table", None)
    if path is None:
        raise Unavailable("no atlas table given (imsc-opt atlas --out atlas.parquet, then "
                          "imsc-opt report --atlas atlas.parquet)")
    rows = read_rows(path, "--atlas")
    if not rows:
        raise Unavailable(f"the atlas table {path} has no rows")
    s = summarise(rows)
    figs = figures(rows)
    body: list = [f"From the atlas table `{path.name}` (`imsc-opt atlas`): the ratio is "
                  "J_imsc / J_global with the certified global optimum, one row per "
                  "design; every sentence below is computed from the table."]
    body += list(s["lines"])
    titles = dict(FIGURES)
    body += [Figure(f"atlas-{key}", png_bytes(fig), titles[key]) for key, fig in figs.items()]
    heads = [h for h, _ in EXTREME_COLUMNS]
    best, worst = extremes(rows)
    for caption, sel in (("The ten designs closest to the optimum.", best),
                         ("The ten designs farthest from the optimum.", worst)):
        if sel:
            body.append(Table(heads, [[cell(r).strip("`") for _, cell in EXTREME_COLUMNS]
                                      for r in sel], caption=caption, align=">>>><<"))
    return Section("The gap atlas", body)
