"""Monte Carlo of the perturbed lattice on dask: the distribution of residual energy.

Each draw scales the lattice's beam stiffness, block mass and cable tension
(:func:`~imsc_opt.sensitivity.structure_perturb.perturbed_structure`) by independent
relative perturbations, **uniform on [-spread, spread]** (default 5 %), and applies the
nominal IMSC design and the nominal certified global optimum to it
(:func:`~imsc_opt.sensitivity.structure_perturb.residual_result`): residual energy of
the controlled and the uncontrolled modes, relative to the initial energy.  Draw ``k`` of
seed ``s`` uses ``numpy.random.default_rng((s, k))``, so a draw's values depend on
``(s, k)`` only: any number of draws, in any order, on any machine, the same draws.  A
lattice without cables (the free lattice) draws stiffness and mass only.

The draws are the sweep task ``structure_draw`` on the sweep engine
(:func:`imsc_opt.sweep.run_sweep`: a local cluster of single-threaded processes by
default, a running ``dask scheduler`` when given); a draw that fails is a row with its
error.  The nominal plans are computed once, as the draws' prerequisite task
``structure_nominal`` (one dask task, its result sent to the workers), so a draw is one
assembly, one eigen-analysis and two exact propagations.  With an output table, every
finished draw is appended at once to ``OUT.journal.jsonl``: a killed run started again
with the same output runs only the draws not there (by their ``point_id``); the table
(CSV or Parquet) is written at the end and the journal removed.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.sensitivity.structure_perturb import (
    PARAMETERS,
    NominalForces,
    check_perturbation,
    nominal_forces,
    perturbed_residual,
)
from imsc_opt.sweep.registry import Param, Task, register_task

#: the id column of a draw's row (what a resumed run matches)
ID_COLUMN = "point_id"

#: default tolerance on the controlled modes' residual energy (fraction of the initial
#: energy) for the fraction of draws above it
DEFAULT_TOLERANCE = 0.01

#: the per-draw outputs (columns) and their types
OUTPUTS = (("imsc_controlled", "float"), ("imsc_uncontrolled", "float"),
           ("imsc_spillover", "float"), ("global_controlled", "float"),
           ("global_uncontrolled", "float"), ("global_spillover", "float"),
           ("uncontrolled_initial", "float"), ("coupling", "float"),
           ("gain_error", "float"), ("frequency_shift", "float"))

#: the distributions the summary reports, by output column
SUMMARISED = ("imsc_controlled", "global_controlled", "imsc_uncontrolled",
              "global_uncontrolled", "imsc_spillover", "global_spillover")


# ----------------------------------------------------------------------- the tasks
@lru_cache(maxsize=8)
def _case(name: str):
    from imsc_opt.cases import load_case

    return load_case(name)


@lru_cache(maxsize=4)
def _nominal(text: str) -> NominalForces:
    return NominalForces.from_dict(json.loads(text))


def structure_nominal_task(params: dict) -> dict:
    """The nominal plans of ``params["case"]`` (:func:`nominal_forces`, the certified
    optimum by ``params["method"]``), as one JSON string ``nominal`` and the fuels."""
    nom = nominal_forces(_case(params["case"]), method=params["method"])
    return {"nominal": json.dumps(nom.to_dict()), "imsc_fuel": nom.imsc_fuel,
            "global_fuel": nom.global_fuel, "horizon": nom.horizon}


def structure_draw_task(params: dict, given: dict | None = None) -> dict:
    """One draw: the perturbed lattice's residual energies under the nominal plans
    (``given``: the result of the ``structure_nominal`` prerequisite)."""
    if given is None:
        nom = nominal_forces(_case(params["case"]), method=params.get("method", "lp"))
    elif given.get("status") != "ok":
        raise RuntimeError(f"the nominal plans (structure_nominal task) failed: "
                           f"{given.get('error')}")
    else:
        nom = _nominal(given["outputs"]["nominal"])
    case = _case(params["case"])
    r, _ = perturbed_residual(case, nom, **{n: params[n] for n in PARAMETERS})
    w, w0 = np.array(r.frequencies), np.array(r.nominal_frequencies)
    el = w0 > 0
    return {"imsc_controlled": r.imsc.controlled,
            "imsc_uncontrolled": r.imsc.uncontrolled, "imsc_spillover": r.imsc.spillover,
            "global_controlled": r.global_optimum.controlled,
            "global_uncontrolled": r.global_optimum.uncontrolled,
            "global_spillover": r.global_optimum.spillover,
            "uncontrolled_initial": r.uncontrolled_initial, "coupling": r.coupling,
            "gain_error": r.gain_error,
            "frequency_shift": float(np.max(np.abs(w[el] / w0[el] - 1.0))) if el.any()
            else 0.0}


_CASE = Param("case", "case", "ch6", help="a lattice case (ch6, free, ...)")
_METHOD = Param("method", "str", "lp", help="path to the certified optimum: lp, dual, auto")

register_task(Task(
    "structure_nominal", structure_nominal_task, (_CASE, _METHOD),
    (("nominal", "str"), ("imsc_fuel", "float"), ("global_fuel", "float"),
     ("horizon", "float")),
    "the nominal IMSC design and certified global optimum of a case, as forces"))

register_task(Task(
    "structure_draw", structure_draw_task,
    (_CASE, _METHOD, Param("seed", "int", 0, help="the Monte Carlo's seed"),
     Param("draw", "int", 0, help="the draw's number"),
     Param("spread", "float", 0.05, help="half-width of the uniform distribution"),
     *(Param(n, "float", 0.0, help=f"relative {n} perturbation") for n in PARAMETERS)),
    OUTPUTS,
    "one Monte Carlo draw: the nominal plans on a perturbed lattice, residual energy"))


# ----------------------------------------------------------------------- the draws
def drawn_parameters(case) -> tuple[str, ...]:
    """The parameters a case's draws perturb: all three on a lattice hung by cables,
    stiffness and mass on one without (no tension)."""
    return PARAMETERS if case.lattice.configuration == "cable" else PARAMETERS[:2]


def draw(seed: int, k: int, spread: float, parameters=PARAMETERS) -> dict:
    """Draw ``k`` of ``seed``: ``parameters`` uniform on ``[-spread, spread]``
    (``default_rng((seed, k))``), the others 0."""
    u = np.random.default_rng((int(seed), int(k))).uniform(-spread, spread, len(PARAMETERS))
    return {n: (float(v) if n in parameters else 0.0) for n, v in zip(PARAMETERS, u)}


def point_id(case: str, seed: int, spread: float, k: int, method: str) -> str:
    return f"{case}|seed={seed}|spread={spread!r}|method={method}|draw={k}"


def journal_path(out: str | Path) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".journal.jsonl")


def _read_done(path: Path | None) -> list[dict]:
    """Rows of an earlier run: the written table and its journal (a last line cut by a
    kill is ignored)."""
    from imsc_opt.sweep import read_results

    if path is None:
        return []
    rows = []
    if path.exists():
        try:
            rows = [{k: v for k, v in r.items() if k != "index"} for r in read_results(path)]
        except Exception as exc:
            raise InputError("out", f"a Monte Carlo table ({exc})", str(path)) from exc
    j = journal_path(path)
    if j.exists():
        text = j.read_text(encoding="utf-8")
        lines = text.splitlines()
        for n, line in enumerate(lines, 1):
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                if n == len(lines) and not text.endswith("\n"):
                    continue   # the line being written when the run was killed
                raise InputError(str(j), "a journal of Monte Carlo rows, one JSON object a "
                                 "line", f"line {n}: {line[:60]}") from None
    bad = [r for r in rows if not isinstance(r, dict) or not isinstance(r.get(ID_COLUMN), str)]
    if bad:
        raise InputError("out", "a Monte Carlo table (rows with a point_id)", str(path))
    return rows


# ----------------------------------------------------------------------- the result
def _stats(v: np.ndarray) -> dict:
    if v.size == 0:
        return {"min": None, "median": None, "mean": None, "p95": None, "max": None}
    return {"min": float(v.min()), "median": float(np.median(v)), "mean": float(v.mean()),
            "p95": float(np.quantile(v, 0.95)), "max": float(v.max())}


def summarise(rows, tolerance: float = DEFAULT_TOLERANCE) -> dict:
    """The distributions of the ok rows' residual energies (min, median, mean, 95th
    percentile, max of each :data:`SUMMARISED` column) and the fraction of the ok draws
    whose controlled residual energy is above ``tolerance``, IMSC and global optimum."""
    ok = [r for r in rows if r.get("status") == "ok"]
    out = {"draws": len(rows), "ok": len(ok), "failed": len(rows) - len(ok),
           "tolerance": float(tolerance)}
    for col in SUMMARISED:
        out[col] = _stats(np.array([r[col] for r in ok], float))
    for plan in ("imsc", "global"):
        v = np.array([r[f"{plan}_controlled"] for r in ok], float)
        out[f"{plan}_fraction_above"] = float(np.mean(v > tolerance)) if v.size else None
    return out


@dataclass(frozen=True)
class MonteCarloResult:
    """A Monte Carlo of the perturbed lattice.

    Attributes
    ----------
    case : str
    draws : int
    spread : float
        Half-width of the uniform distribution of every drawn parameter.
    seed : int
    parameters : tuple of str
        The drawn parameters (module docstring).
    method : str
        Path to the certified global optimum.
    tolerance : float
        On the controlled residual energy (fraction of the initial energy).
    rows : tuple of dict
        One per draw in draw order: ``point_id``, the task's parameters (the drawn
        perturbations) and :data:`OUTPUTS`, ``status``, ``error``, ``seconds``.
    summary : dict
        :func:`summarise` of the rows.
    nominal : dict
        The nominal plans' ``imsc_fuel``, ``global_fuel`` and ``horizon`` (empty when
        every draw was resumed: no plan was computed).
    resumed, computed : int
        Draws read back from an earlier run, draws computed by this one.
    seconds : float
        Wall time (cluster start included).
    scheduler : str
    n_workers : int
    path : str or None
        Where the table was written.
    """

    case: str
    draws: int
    spread: float
    seed: int
    parameters: tuple
    method: str
    tolerance: float
    rows: tuple
    summary: dict
    nominal: dict = field(default_factory=dict)
    resumed: int = 0
    computed: int = 0
    seconds: float = float("nan")
    scheduler: str = ""
    n_workers: int = 0
    path: str | None = None

    @property
    def n_failed(self) -> int:
        return sum(r.get("status") != "ok" for r in self.rows)

    def to_dict(self, rows: bool = False) -> dict:
        """Plain data (the CLI's JSON); the rows only when asked."""
        d = {"case": self.case, "draws": self.draws, "spread": self.spread,
             "seed": self.seed, "distribution": f"uniform on [-{self.spread:g}, "
             f"{self.spread:g}], independent, for each of {', '.join(self.parameters)}",
             "parameters": list(self.parameters), "method": self.method,
             "tolerance": self.tolerance, "summary": self.summary,
             "nominal": dict(self.nominal), "resumed": self.resumed,
             "computed": self.computed, "failed": self.n_failed, "seconds": self.seconds,
             "scheduler": self.scheduler, "workers": self.n_workers, "path": self.path}
        if rows:
            d["rows"] = [dict(r) for r in self.rows]
        return d


def _check_int(name: str, v, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
        raise InputError(name, f"a whole number >= {lo}", v)
    return int(v)


def _write(rows: list[dict], out: Path) -> None:
    from imsc_opt.sweep import INDEX_COLUMN, STATUS_COLUMNS, SweepResult, get_task

    task = get_task("structure_draw")
    params = (ID_COLUMN, *task.param_names)
    full = tuple({INDEX_COLUMN: n, **{k: r.get(k) for k in (*params, *task.output_names,
                                                             *STATUS_COLUMNS)}}
                 for n, r in enumerate(rows))
    types = {INDEX_COLUMN: "int", ID_COLUMN: "str", "status": "str", "error": "str",
             "seconds": "float", **{p.name: p.column_type for p in task.params},
             **dict(task.outputs)}
    res = SweepResult(task=task.name, parameters=params, outputs=task.output_names,
                      rows=full, column_types=types)
    tmp = out.with_name(out.name + ".tmp" + out.suffix)
    res.write(tmp)
    os.replace(tmp, out)


def _clean(v):
    return None if isinstance(v, float) and math.isnan(v) else v


def monte_carlo(case="ch6", draws: int = 1000, spread: float = 0.05, seed: int = 0,
                tolerance: float = DEFAULT_TOLERANCE, method: str = "lp",
                scheduler=None, n_workers: int = 2, out: str | Path | None = None,
                progress: Callable[[int, int, int, dict], None] | None = None
                ) -> MonteCarloResult:
    """Run (or resume) a Monte Carlo of the case's perturbed lattice (module docstring).

    Parameters
    ----------
    case : str
        A packaged lattice case or a lattice case file (the workers load it by name).
    draws : int
        Number of draws (>= 1).
    spread : float
        Half-width of the uniform distribution, ``0 <= spread < 1`` (0.05: +-5 %).
    seed : int
        Seed (>= 0); draw ``k`` is :func:`draw` ``(seed, k)``.
    tolerance : float
        On the controlled residual energy, a fraction of the initial energy (> 0).
    method : {"lp", "dual", "auto"}
        Path to the certified global optimum (:func:`imsc_opt.optimum.entry.global_optimum`).
    scheduler : str or distributed.Client, optional
        ``tcp://HOST:PORT`` of a running scheduler; default a local cluster of
        ``n_workers`` single-threaded processes.
    out : path, optional
        Output table (``.csv``, ``.parquet``); an existing one (and its journal) is
        resumed.
    progress : callable, optional
        ``progress(done, total, failed, row)`` after each draw (resumed draws count as
        done from the start).

    Raises
    ------
    InputError
        A case with no lattice to perturb, bad numbers, an output with another run's
        draws, an unreachable scheduler.
    """
    from imsc_opt.optimum import METHODS
    from imsc_opt.sensitivity.structure_perturb import _lattice_case
    from imsc_opt.sweep import SweepSpec, check_output_path, run_sweep

    t0 = time.perf_counter()
    draws = _check_int("draws", draws, 1)
    seed = _check_int("seed", seed, 0)
    spread = check_perturbation("spread", spread)
    if spread < 0:
        raise InputError("spread", "a half-width >= 0 (and below 1)", spread)
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance)
            and tolerance > 0):
        raise InputError("tolerance", "a positive fraction of the initial energy", tolerance)
    if method not in METHODS:
        raise InputError("method", f"one of {', '.join(METHODS)}", method)
    if not isinstance(case, str):
        raise InputError("case", "a case name or case file path (the workers load it)", case)
    c = _lattice_case(case, "case")
    name = str(Path(case).resolve()) if Path(case).suffix.lower() == ".toml" else case
    params = drawn_parameters(c)
    path = None
    if out is not None:
        check_output_path(out, "out")
        path = Path(out)
    ids = [point_id(name, seed, spread, k, method) for k in range(draws)]
    old = _read_done(path)
    wanted = set(ids)
    foreign = [r for r in old if r[ID_COLUMN] not in wanted]
    if foreign:
        raise InputError("out", "a table of this Monte Carlo's draws to resume (choose "
                         "another output for another run)",
                         f"{path}: {len(foreign)} rows of another run, e.g. "
                         f"{foreign[0][ID_COLUMN]}")
    done = {r[ID_COLUMN]: r for r in old}
    todo = [k for k in range(draws) if ids[k] not in done]
    points = [{"case": name, "method": method, "seed": seed, "draw": k, "spread": spread,
               **draw(seed, k, spread, params)} for k in todo]
    rows = dict(done)
    lock = threading.Lock()
    counts = {"done": len(done), "failed": sum(r.get("status") != "ok"
                                               for r in done.values())}
    journal = open(journal_path(path), "a", encoding="utf-8") if path else None  # noqa: SIM115

    def on_row(_n, _total, _f, row):
        k = row["draw"]
        r = {ID_COLUMN: ids[k], **{x: _clean(v) for x, v in row.items() if x != "index"}}
        with lock:
            rows[ids[k]] = r
            if journal is not None:
                journal.write(json.dumps(r) + "\n")
                journal.flush()
            counts["done"] += 1
            counts["failed"] += r["status"] != "ok"
        if progress is not None:
            progress(counts["done"], draws, counts["failed"], r)

    nominal, sched, workers = {}, "", 0
    try:
        if points:
            res = run_sweep(SweepSpec("structure_draw", points=points), scheduler=scheduler,
                            n_workers=n_workers, progress=on_row,
                            prerequisite=lambda p: ("structure_nominal",
                                                    {"case": name, "method": method}))
            sched, workers = res.scheduler, res.n_workers
            for pre in res.prerequisites:
                if pre.get("status") == "ok":
                    nominal = {k: pre[k] for k in ("imsc_fuel", "global_fuel", "horizon")}
    finally:
        if journal is not None:
            journal.close()
    ordered = [rows[i] for i in ids]
    if path is not None:
        _write(ordered, path)
        journal_path(path).unlink(missing_ok=True)
    return MonteCarloResult(case=c.name, draws=draws, spread=spread, seed=seed,
                            parameters=params, method=method, tolerance=float(tolerance),
                            rows=tuple(ordered), summary=summarise(ordered, tolerance),
                            nominal=nominal, resumed=len(done), computed=len(points),
                            seconds=time.perf_counter() - t0, scheduler=sched,
                            n_workers=workers, path=str(path) if path else None)


# ----------------------------------------------------------------------- the figure
def monte_carlo_figure(result: MonteCarloResult):
    """The Monte Carlo histograms as a Matplotlib figure.

    Two panels, IMSC and the global optimum overlaid in each: the controlled modes'
    residual energy and the spillover (the uncontrolled modes' energy from the forces)
    at the horizon, each a fraction of the initial energy (dimensionless, log scale),
    against the number of draws; the tolerance is marked on the first.

    Raises
    ------
    InputError
        No draw succeeded (nothing to draw).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    ok = [r for r in result.rows if r.get("status") == "ok"]
    if not ok:
        raise InputError("result", "a Monte Carlo with at least one draw that succeeded",
                         f"{result.n_failed} failed")
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    panels = (("controlled", "residual energy of the controlled modes at T"),
              ("spillover", "spillover energy in the uncontrolled modes at T"))
    for ax, (what, title) in zip(axes, panels):
        vals = {lab: np.array([r[f"{key}_{what}"] for r in ok], float)
                for lab, key in (("IMSC", "imsc"), ("global optimum", "global"))}
        pos = np.concatenate([v[v > 0] for v in vals.values()])
        lo, hi = (pos.min(), pos.max()) if pos.size else (1e-16, 1.0)
        bins = np.logspace(np.log10(lo), np.log10(hi) + 1e-9, 40)
        for lab, v in vals.items():
            ax.hist(np.clip(v, lo, None), bins=bins, alpha=0.55, label=lab)
        ax.set_xscale("log")
        ax.set_xlabel(f"{title}\n(fraction of the initial energy, dimensionless)")
        ax.set_ylabel("draws (count)")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        if what == "controlled":
            ax.axvline(result.tolerance, color="k", ls="--", lw=1,
                       label=f"tolerance {result.tolerance:g}")
        ax.legend()
    fig.suptitle(f"{result.case}: {len(ok)} draws, stiffness, mass"
                 f"{', tension' if 'tension' in result.parameters else ''} uniform "
                 f"+-{100 * result.spread:g} % (seed {result.seed})")
    fig.tight_layout()
    return fig


def plot_monte_carlo(result: MonteCarloResult, directory: str | Path) -> Path:
    """:func:`monte_carlo_figure` written as ``DIR/monte_carlo_<case>.png`` (``DIR``
    created if missing; its parent must exist); returns the file's path."""
    import matplotlib.pyplot as plt

    from imsc_opt.files import check_output_dir

    folder = check_output_dir(directory, "DIR")
    fig = monte_carlo_figure(result)
    folder.mkdir(exist_ok=True)
    path = folder / f"monte_carlo_{result.case}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
