"""What the gap atlas says: statistics, sentences and figures computed from its rows.

:func:`summarise` reduces the rows (:mod:`imsc_opt.atlas.run`) to numbers and one-line
sentences; :func:`write_report` writes ``reports/gap_atlas.md`` with its figures (the
ratio's histogram, the ratio against ``kappa1(C)``, against ``T / T_min`` and against
``c``, the designs where IMSC has no plan while the coupled problem has one, the ten best
and worst designs, the split of the loss into objective and box, the fraction within 10 %
of the optimum).  Every sentence is computed from the table; nothing is typed in.

The ratio is ``J_imsc / J_global`` with the certified global optimum; a row enters a
statistic only when it has the values the statistic needs (a row without an IMSC plan
has no ratio, a failed row nothing but its error), and every statistic states its count.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError

#: a design is "close to optimal" within this factor of the certified optimum
CLOSE = 1.10


def _num(r, k):
    v = r.get(k)
    return None if v is None or (isinstance(v, float) and not np.isfinite(v)) else float(v)


def _with(rows, *keys):
    return [r for r in rows if r.get("status") == "ok"
            and all(_num(r, k) is not None for k in keys)]


def _spearman(x, y) -> float:
    from scipy.stats import spearmanr

    if len(x) < 3:
        return float("nan")
    return float(spearmanr(x, y).statistic)


def _t_ratio(r):
    """``T / T_min``: against the certified global minimum time where the row has it,
    otherwise against IMSC's minimum time (stated in the key ``basis``)."""
    tg = _num(r, "T_min_global")
    if tg:
        return _num(r, "T") / tg, "global"
    ti = _num(r, "T_min_imsc")
    return (_num(r, "T") / ti, "imsc") if ti else (None, "")


def summarise(rows) -> dict:
    """Numbers and sentences of an atlas table (see the module docstring)."""
    rows = list(rows)
    ok = [r for r in rows if r.get("status") == "ok"]
    cert = _with(rows, "J_global", "J_global_lower")
    rat = _with(rows, "ratio")
    ratio = np.array([r["ratio"] for r in rat])
    out: dict = {"points": len(rows), "ok": len(ok), "failed": len(rows) - len(ok),
                 "certified_global": len(cert), "with_ratio": len(rat)}
    lines = [f"{len(rows)} points: {len(ok)} evaluated, {len(rows) - len(ok)} failed; "
             f"{len(cert)} with a certified global optimum, {len(rat)} with an IMSC plan "
             "as well (the ratio J_imsc / J_global)."]
    if ratio.size:
        q = np.percentile(ratio, [0, 25, 50, 75, 100])
        close = float(np.mean(ratio <= CLOSE))
        out.update(ratio_min=q[0], ratio_q1=q[1], ratio_median=q[2], ratio_q3=q[3],
                   ratio_max=q[4], fraction_within_10pct=close)
        lines.append(f"ratio: min {q[0]:.4g}, quartiles {q[1]:.4g} / {q[2]:.4g} / {q[3]:.4g},"
                     f" max {q[4]:.4g}; {100 * close:.1f} % of the designs are within 10 % of "
                     "the optimum.")
        k = np.array([_num(r, "kappa1") for r in rat])
        rho = _spearman(np.log(k), np.log(ratio))
        out["spearman_ratio_kappa1"] = rho
        lines.append(f"ratio against kappa1(C): Spearman rank correlation {rho:.3f} over "
                     f"{ratio.size} designs.")
    nop = [r for r in cert if _num(r, "J_imsc") is None]
    out["imsc_no_plan"] = len(nop)
    if cert:
        lines.append(f"{len(nop)} of {len(cert)} certified designs have no IMSC plan "
                     "(the horizon is below IMSC's minimum time) while the coupled problem "
                     "has one.")
    an = _with(rows, "ratio", "loss_objective", "loss_box")
    if an:
        lo = np.log([r["loss_objective"] for r in an])
        lb = np.log([r["loss_box"] for r in an])
        tot = lo + lb
        m = np.abs(tot) > 1e-12
        share = float(np.sum(lo[m]) / np.sum(tot[m])) if m.any() else float("nan")
        out.update(anatomy_points=len(an), loss_share_objective=share)
        lines.append(f"loss anatomy over {len(an)} designs: the objective accounts for "
                     f"{100 * share:.1f} % of log(ratio) and the modal box for "
                     f"{100 * (1 - share):.1f} %.")
    basis = _with(rows, "J_imsc", "J_imsc_basis_min", "J_imsc_basis_max")
    if basis:
        lo = np.array([r["J_imsc_basis_min"] / r["J_imsc"] for r in basis])
        hi = np.array([r["J_imsc_basis_max"] / r["J_imsc"] for r in basis])
        out.update(basis_points=len(basis), basis_min_relative=float(lo.min()),
                   basis_max_relative=float(hi.max()))
        lines.append(f"repeated frequencies ({len(basis)} designs, the free lattice's "
                     f"rigid-body modes): over their bases J_imsc ranges from "
                     f"{100 * (lo.min() - 1):+.2f} % to {100 * (hi.max() - 1):+.2f} % of "
                     "its value in the canonical basis (sampled, not certified).")
    by_c = {}
    for r in rat:
        if r.get("family") == "modes" or r.get("family") == "placement":
            by_c.setdefault(int(r["controlled"]), []).append(r["ratio"])
    out["median_ratio_by_c"] = {c: float(np.median(v)) for c, v in sorted(by_c.items())}
    if len(by_c) > 1:
        lines.append("median ratio by c: " + ", ".join(
            f"c={c}: {np.median(v):.3g} ({len(v)})" for c, v in sorted(by_c.items())) + ".")
    out["lines"] = lines
    return out


def _label(r) -> str:
    return (f"{r.get('case')} {r.get('family')} c={r.get('controlled')} "
            f"M={r.get('bound'):g} T={_num(r, 'T'):.4g} "
            f"impulse {r.get('impulse_node')}/{r.get('impulse_dof')}")


#: the figures of an atlas report: key and title, in reading order
FIGURES = (("histogram", "Distribution of the ratio"),
           ("kappa1", "Ratio against kappa1(C)"),
           ("horizon", "Ratio against T / T_min"),
           ("modes", "Ratio against the number of controlled modes"),
           ("no_plan", "Designs where IMSC has no plan"))


def figures(rows) -> dict:
    """The report's matplotlib figures by :data:`FIGURES` key (those the rows allow)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rat = _with(rows, "ratio")
    figs = {}
    if not rat:
        return figs
    ratio = np.array([r["ratio"] for r in rat])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.hist(np.log10(ratio), bins=60, color="tab:blue")
    ax.set_xlabel("log10(J_imsc / J_global)")
    ax.set_ylabel("designs")
    ax.set_title(f"Distribution of the ratio ({ratio.size} designs)")
    figs["histogram"] = fig
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for case, mk in (("ch6", "."), ("free", "x")):
        sub = [r for r in rat if r.get("case") == case]
        if sub:
            ax.loglog([r["kappa1"] for r in sub], [r["ratio"] for r in sub], mk, ms=2,
                      alpha=0.5, label=case)
    ax.set_xlabel("kappa1(C)")
    ax.set_ylabel("J_imsc / J_global")
    ax.legend()
    figs["kappa1"] = fig
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for basis, mk in (("global", "o"), ("imsc", ".")):
        pts = [(t, r["ratio"]) for r in rat for t, b in [_t_ratio(r)] if t and b == basis]
        if pts:
            x, y = zip(*pts)
            ax.loglog(x, y, mk, ms=3, alpha=0.5, label=f"T / T_min,{basis}")
    ax.set_xlabel("T / T_min")
    ax.set_ylabel("J_imsc / J_global")
    ax.legend()
    figs["horizon"] = fig
    by_c = {}
    for r in rat:
        by_c.setdefault(int(r["controlled"]), []).append(r["ratio"])
    if len(by_c) > 1:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        cs = sorted(by_c)
        ax.boxplot([np.log10(by_c[c]) for c in cs])
        # (boxplot's ``labels`` is gone in matplotlib >= 3.11: the ticks are set here)
        ax.set_xticks(range(1, len(cs) + 1), [str(c) for c in cs])
        ax.set_xlabel("c (controlled modes = actuators)")
        ax.set_ylabel("log10 ratio")
        figs["modes"] = fig
    grid = _with(rows, "J_global")
    grid = [r for r in grid if r.get("family") == "grid"]
    if grid:
        fig, ax = plt.subplots(figsize=(6, 3.5))
        for has, mk, lab in ((True, "o", "IMSC has a plan"),
                             (False, "x", "only the coupled problem has a plan")):
            sub = [r for r in grid if (_num(r, "J_imsc") is not None) == has]
            if sub:
                ax.semilogx([r["T"] for r in sub], [r["bound"] for r in sub], mk, label=lab)
        ax.set_xlabel("horizon T (s)")
        ax.set_ylabel("actuator bound M (lbf)")
        ax.legend(fontsize=7)
        ax.set_title("Where IMSC has no plan (grid family)")
        figs["no_plan"] = fig
    return figs


def _save(fig, path: Path) -> str:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def extremes(rows, k: int = 10) -> tuple[list, list]:
    """The ``k`` designs with the smallest and the ``k`` with the largest ratio."""
    rat = sorted(_with(rows, "ratio"), key=lambda r: r["ratio"])
    return rat[:k], rat[-k:][::-1]


#: columns of the best / worst tables: header and cell of a row
EXTREME_COLUMNS = (("ratio", lambda r: f"{r['ratio']:.4f}"),
                   ("J_imsc", lambda r: f"{r['J_imsc']:.6g}"),
                   ("J_global", lambda r: f"{r['J_global']:.6g}"),
                   ("kappa1", lambda r: f"{r['kappa1']:.3g}"),
                   ("actuators", lambda r: f"`{r['actuators']}`"),
                   ("design", _label))


#: the first line of an atlas report (after it, the plan)
TITLE = "# The gap atlas"
_FIGURE_LINK = re.compile(r"\]\(([^()/\\]+\.png)\)")


def figure_names(path) -> list[str]:
    """The names of every figure a report at ``path`` may write beside it
    (``<stem>_<figure>.png``, one per :data:`FIGURES` key)."""
    stem = Path(path).stem
    return [f"{stem}_{key}.png" for key, _ in FIGURES]


def _own_figures(path: Path) -> set[str]:
    """The figures an earlier atlas report at ``path`` wrote: those its markdown links."""
    try:
        md = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return set()
    if not md.startswith(TITLE):
        return set()
    return set(_FIGURE_LINK.findall(md)) & set(figure_names(path))


def check_report_path(path, label: str = "--report") -> Path:
    """Validate a report path before any work; return it as a Path.

    The ``.md`` itself is the user's to name (an existing one is replaced); the figures
    beside it are not: a ``<stem>_<figure>.png`` that exists and that an earlier atlas
    report at this path did not write (it links its own) is refused, never overwritten.

    Raises
    ------
    InputError
        Naming ``label``: a path :func:`imsc_opt.files.check_output_file` refuses, or
        figure names taken by files of someone else.
    """
    from imsc_opt.files import check_output_file

    p = check_output_file(path, label, (".md",))
    own = _own_figures(p)
    foreign = [n for n in figure_names(p) if (p.parent / n).exists() and n not in own]
    if foreign:
        raise InputError(label, "a report name whose figures (<name>_<figure>.png beside "
                         "it) would overwrite no file imsc-opt did not write (move them or "
                         "choose another name)", f"{p.parent}: {', '.join(foreign)}")
    return p


def write_report(rows, path, plan: str = "", command: str = "imsc-opt atlas") -> Path:
    """``reports/gap_atlas.md`` (or ``path``) with its figures beside it; ``command`` is
    the command that made it (recorded in the report).

    Only the figures of an earlier report at ``path`` are replaced (or, when this one no
    longer has them, removed); see :func:`check_report_path`.
    """
    from imsc_opt.files import output_error

    path = check_report_path(path, "path")
    previous = _own_figures(path)
    rows = list(rows)
    try:
        figs = {key: _save(fig, path.parent / f"{path.stem}_{key}.png")
                for key, fig in figures(rows).items()}
        for stale in sorted(previous - set(figs.values())):
            (path.parent / stale).unlink(missing_ok=True)
        path.write_text(report_markdown(rows, figs, plan, command), encoding="utf-8")
    except OSError as exc:
        raise output_error("path", path, exc) from exc
    return path


def report_markdown(rows, figs: dict, plan: str = "", command: str = "imsc-opt atlas") -> str:
    """The text of :func:`write_report`: its sentences and tables from ``rows``, the
    figures by their file names ``figs`` (key of :data:`FIGURES` -> file name).  The same
    rows give the same text, so a committed report can be checked against its table."""
    rows = list(rows)
    s = summarise(rows)
    best, worst = extremes(rows)
    md = [f"# The gap atlas{f' (plan {plan})' if plan else ''}", "",
          f"Generated by `{command}` (imsc_opt/atlas); every number below is computed "
          "from the atlas table. The ratio is `J_imsc / J_global` with the certified global "
          "optimum (interval width <= 1e-6).", ""]
    md += [f"- {line}" for line in s["lines"]] + [""]
    for key, title in FIGURES:
        if key in figs:
            md += [f"## {title}", "", f"![{title}]({figs[key]})", ""]
    for title, sel in (("Ten best designs", best), ("Ten worst designs", worst)):
        md += [f"## {title}", "", "| " + " | ".join(h for h, _ in EXTREME_COLUMNS) + " |",
               "|---:|---:|---:|---:|---|---|"]
        md += ["| " + " | ".join(cell(r) for _, cell in EXTREME_COLUMNS) + " |"
               for r in sel]
        md.append("")
    return "\n".join(md)
