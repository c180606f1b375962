"""The zero-violation campaign of the certified robust plan over random instances.

Instance ``seed`` (:func:`random_instance`, ``numpy.random.default_rng(seed)``: the same
instance on any machine, in any order) is a two-mass rest-to-rest move for an even seed,
one disturbed elastic mode for an odd one; nominal frequency in [0.5, 3] rad/s
(log-uniform), relative band ``delta`` uniform in [0, 0.25] (0 one time in ten), horizon
of 1.5 to 6 periods, 20 to 80 grid steps, tolerance in [1e-3, 5e-2] (log-uniform), bound,
gain and initial state at random.  :func:`campaign_instance` runs
:func:`~imsc_opt.robust.exchange.robust_min_fuel` on it and classifies the outcome:
**robust** (a plan and its proof), **infeasible** (proven by a Farkas multiplier), **not
certified** (an honest refusal, with its reason).

Every plan called robust is then scanned **independently** at ``scan`` frequencies
spread evenly over its band (default 100,000): nothing of the closed-form terminal state
:func:`~imsc_opt.robust.modes.w_values` or of the proof is used.  The elastic mode
``q'' = -omega^2 q + b u`` is propagated exactly, step by step, by the matrix exponential
of its zero-order-hold system

    d/dt [q, q', u] = [[0, 1, 0], [-omega^2, 0, b], [0, 0, 0]] [q, q', u],

computed for all frequencies at once (:func:`step_maps`: the vectorised Pade-13 scaling
and squaring of :mod:`imsc_opt.transcribe.discretize`, Higham 2005, the method of
``scipy.linalg.expm``, which loops over a stack in Python).  The vectorised exponential
is itself re-checked on every scan: at :data:`CROSS_CHECK_POINTS` frequencies (both ends,
the scan's maximum and evenly spread ones) the residual is recomputed with
``scipy.linalg.expm`` and must agree within :data:`CROSS_CHECK_TOL` (relative), else the
instance is a violation.  The rigid mode of a two-mass move (``y'' = u / 2``) is stepped
the same way (:func:`rigid_miss`).

A **violation** is a robust plan whose scanned residual exceeds its tolerance, whose
rigid move misses by more than 1e-9 of the move, whose fuel interval is inverted, or whose
scan disagrees with ``scipy.linalg.expm``.

The instances run as the sweep task ``robust_campaign_instance`` on the sweep engine
(:func:`imsc_opt.sweep.run_sweep`, a local cluster of single-threaded processes, or a
running scheduler); an instance that raises anything else than a certification refusal is
a ``failed`` row with its error.  :func:`run_campaign` appends every finished row to a
journal when given one, so a killed campaign started again with the same journal runs only
the instances not there.  The script ``verification/robust_campaign.py`` is its command.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.exchange import robust_min_fuel
from imsc_opt.robust.modes import RobustProblem
from imsc_opt.sweep.registry import Param, Task, register_task

__all__ = ["SCAN_POINTS", "CROSS_CHECK_POINTS", "CROSS_CHECK_TOL", "OUTCOMES",
           "random_instance", "step_maps", "independent_residual", "rigid_miss",
           "campaign_instance", "CampaignResult", "run_campaign", "TASK_NAME"]

#: Default frequencies of the independent scan of a robust plan.
SCAN_POINTS = 100_000
#: Frequencies at which the scan's vectorised exponential is re-checked against
#: ``scipy.linalg.expm`` (besides both ends and the scan's maximum).
CROSS_CHECK_POINTS = 200
#: Relative agreement required of the two exponentials' residuals: both are the exact
#: zero-order hold to rounding (entries within about 1e-13 of each other for the
#: campaign's steps, ``omega h <= 2.4``; ``N <= 80`` steps), with three orders of margin.
CROSS_CHECK_TOL = 1e-10
#: Largest miss of the rigid move (relative to the move) of a plan called robust.
RIGID_TOL = 1e-9
#: The outcome of an instance, in the order of the summary.
OUTCOMES = ("robust", "infeasible", "not certified")
#: The sweep task's name.
TASK_NAME = "robust_campaign_instance"


def random_instance(seed: int) -> RobustProblem:
    """The campaign's random instance ``seed`` (module docstring)."""
    rng = np.random.default_rng(seed)
    w0 = float(np.exp(rng.uniform(np.log(0.5), np.log(3.0))))
    delta = float(rng.uniform(0.0, 0.25)) if rng.random() > 0.1 else 0.0
    T = float(rng.uniform(1.5, 6.0) * 2 * np.pi / w0)
    N = int(rng.integers(20, 81))
    eps = float(np.exp(rng.uniform(np.log(1e-3), np.log(5e-2))))
    lo, hi = w0 * (1 - delta), w0 * (1 + delta)
    if seed % 2 == 0:
        bound = float(rng.uniform(0.5, 4.0))
        return RobustProblem(omega_lo=lo, omega_hi=hi, omega0=w0, T=T, N=N, bound=bound,
                             epsilon=eps, gain=1.0, move=1.0, rigid_gain=0.5,
                             norm="amplitude")
    q0, v0 = rng.normal(0, 1, 2)
    return RobustProblem(omega_lo=lo, omega_hi=hi, omega0=w0, T=T, N=N,
                         bound=float(rng.uniform(0.2, 2.0)), epsilon=eps,
                         gain=float(rng.uniform(0.5, 2.0)), q0=float(q0), v0=float(v0 * w0),
                         move=None, norm="energy")


def step_maps(omega, h: float, gain: float, exact_expm: bool = False) -> np.ndarray:
    """``expm(F(omega) h)`` of the augmented elastic system (module docstring), one
    ``3 x 3`` matrix per frequency: vectorised, or by ``scipy.linalg.expm`` with
    ``exact_expm`` (the reference the vectorised one is checked against)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    F = np.zeros((w.size, 3, 3))
    F[:, 0, 1] = 1.0
    F[:, 1, 0] = -w * w
    F[:, 1, 2] = gain
    if exact_expm:
        from scipy.linalg import expm

        return expm(F * h)
    from imsc_opt.transcribe.discretize import _expm_batch

    return _expm_batch(F * h)


def independent_residual(p: RobustProblem, levels, omegas, chunk: int = 20000,
                         exact_expm: bool = False) -> np.ndarray:
    """The residual in the problem's norm at every ``omega``, by exact propagation of
    the elastic mode (:func:`step_maps`; amplitude over the move, or energy over the
    initial energy); the rigid mode is :func:`rigid_miss`'s."""
    u = np.asarray(levels, dtype=float)
    h = p.T / u.size
    out = []
    for s in range(0, len(omegas), chunk):
        w = np.asarray(omegas[s:s + chunk], dtype=float)
        E = step_maps(w, h, p.gain, exact_expm)
        A, b = E[:, :2, :2], E[:, :2, 2]
        x = np.tile([p.q0, p.v0], (w.size, 1))
        for uk in u:
            x = np.einsum("kab,kb->ka", A, x) + b * uk
        amp2 = x[:, 0] ** 2 + (x[:, 1] / w) ** 2
        if p.norm == "amplitude":
            out.append(np.sqrt(amp2) / abs(p.move))
        else:
            out.append(amp2 / (p.q0 ** 2 + (p.v0 / w) ** 2))
    return np.concatenate(out)


def rigid_miss(p: RobustProblem, levels) -> float:
    """``max(|y(T) - move|, |y'(T)|) / |move|`` by stepping ``y'' = g u`` with ``expm``
    (0 without a move)."""
    from scipy.linalg import expm

    if p.move is None:
        return 0.0
    F = np.zeros((3, 3))
    F[0, 1] = 1.0
    F[1, 2] = p.rigid_gain
    E = expm(F * (p.T / len(levels)))
    x = np.zeros(2)
    for uk in levels:
        x = E[:2, :2] @ x + E[:2, 2] * uk
    return max(abs(x[0] - p.move), abs(x[1])) / abs(p.move)


def _cross_check(p: RobustProblem, levels, w: np.ndarray, res: np.ndarray) -> float:
    """Largest relative difference of the scan's residuals from ``scipy.linalg.expm``'s
    at both ends, the maximum and :data:`CROSS_CHECK_POINTS` spread frequencies."""
    idx = np.unique(np.concatenate([
        np.linspace(0, w.size - 1, CROSS_CHECK_POINTS).round().astype(int),
        [0, w.size - 1, int(np.argmax(res))]]))
    ref = independent_residual(p, levels, w[idx], exact_expm=True)
    return float(np.max(np.abs(res[idx] - ref) / np.maximum(np.abs(ref), p.epsilon)))


def campaign_instance(seed: int, scan: int = SCAN_POINTS) -> dict:
    """Instance ``seed``: its outcome and, for a robust plan, the independent scan.

    Returns
    -------
    dict
        ``problem`` (JSON of the problem), ``outcome`` (one of :data:`OUTCOMES`),
        ``reason`` (a refusal's), and for a robust plan ``fuel_lower``, ``fuel_upper``,
        ``scan_max_over_eps`` (the scanned maximum over the tolerance),
        ``rigid_miss``, ``expm_disagreement`` (:func:`_cross_check`) and
        ``violation`` (module docstring); None where not applicable.  ``cpu_seconds``:
        the instance's CPU time in its process (what a loaded machine does not inflate
        as it does the wall time).
    """
    c0 = time.process_time()
    p = random_instance(int(seed))
    row = {"problem": json.dumps(p.to_dict()), "outcome": None, "reason": None,
           "fuel_lower": None, "fuel_upper": None, "scan_max_over_eps": None,
           "rigid_miss": None, "expm_disagreement": None, "violation": False,
           "cpu_seconds": None}
    try:
        r = robust_min_fuel(p)
    except CertificationError as exc:
        kind = "infeasible" if "infeasible (proven" in str(exc) else "not certified"
        return {**row, "outcome": kind, "reason": str(exc),
                "cpu_seconds": time.process_time() - c0}
    if not r.robust:
        return {**row, "outcome": "not certified", "reason": r.proof.reason,
                "cpu_seconds": time.process_time() - c0}
    w = np.linspace(p.omega_lo, p.omega_hi, int(scan))
    res = independent_residual(p, r.levels, w)
    ratio = float(res.max() / p.epsilon)
    miss = rigid_miss(p, r.levels)
    fi = r.fuel_interval
    dis = _cross_check(p, r.levels, w, res)
    bad = (ratio > 1 or miss > RIGID_TOL or not fi.lower <= fi.upper
           or not dis <= CROSS_CHECK_TOL)
    return {**row, "outcome": "robust", "fuel_lower": fi.lower, "fuel_upper": fi.upper,
            "scan_max_over_eps": ratio, "rigid_miss": miss, "expm_disagreement": dis,
            "violation": bool(bad), "cpu_seconds": time.process_time() - c0}


def _instance_task(params: dict) -> dict:
    return campaign_instance(params["seed"], params["scan"])


_OUTPUTS = (("problem", "str"), ("outcome", "str"), ("reason", "str"),
            ("fuel_lower", "float"), ("fuel_upper", "float"),
            ("scan_max_over_eps", "float"), ("rigid_miss", "float"),
            ("expm_disagreement", "float"), ("violation", "bool"), ("cpu_seconds", "float"))

register_task(Task(
    TASK_NAME, _instance_task,
    (Param("seed", "int", 0, help="the instance's seed"),
     Param("scan", "int", SCAN_POINTS, help="frequencies of the independent scan")),
    _OUTPUTS, "one random robust instance: the certified plan and its independent scan"))


@dataclass(frozen=True)
class CampaignResult:
    """Outcome of :func:`run_campaign`.

    Attributes
    ----------
    count, seed, scan : int
        Instances ``seed`` to ``seed + count - 1``, each robust plan scanned at ``scan``
        frequencies.
    counts : dict
        ``robust``, ``infeasible``, ``not certified``, ``failed`` (an instance that
        raised: no outcome) and ``violations``.
    rows : tuple of dict
        One per instance in seed order: ``seed``, the outputs of
        :func:`campaign_instance`, ``status``, ``error``, ``seconds`` (on its worker).
    max_scan_over_eps, max_fuel_width, max_expm_disagreement : float
        Over the robust plans (0 without one).
    wall_seconds : float
    workers : int
        Worker processes (0: in this process).
    resumed : int
        Rows taken from the journal.
    """

    count: int
    seed: int
    scan: int
    counts: dict
    rows: tuple
    max_scan_over_eps: float
    max_fuel_width: float
    max_expm_disagreement: float
    wall_seconds: float
    workers: int
    resumed: int

    @property
    def passed(self) -> bool:
        """No violation and no failed instance."""
        return self.counts["violations"] == 0 and self.counts["failed"] == 0

    @property
    def cpu_seconds(self) -> tuple[float, float]:
        """``(total, median)`` CPU time of the instances (``cpu_seconds`` of the rows that
        ran to the end; resumed rows included)."""
        c = [r["cpu_seconds"] for r in self.rows if r.get("cpu_seconds") is not None]
        return (float(np.sum(c)), float(np.median(c))) if c else (0.0, 0.0)

    def summary(self) -> dict:
        cpu, med = self.cpu_seconds
        return {"count": self.count, "seed": self.seed, "scan_points": self.scan,
                **self.counts, "max_scanned_residual_over_epsilon": self.max_scan_over_eps,
                "max_fuel_interval_width": self.max_fuel_width,
                "max_expm_disagreement": self.max_expm_disagreement,
                "wall_seconds": round(self.wall_seconds, 1), "cpu_seconds": round(cpu, 1),
                "median_cpu_seconds": round(med, 3), "workers": self.workers,
                "resumed": self.resumed}


def _read_journal(path: Path, scan: int) -> dict:
    """Rows of an earlier run (by seed); a last line cut by a kill is ignored."""
    if not path.exists():
        return {}
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    rows = {}
    for k, line in enumerate(lines, 1):
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            if k == len(lines) and not text.endswith("\n"):
                continue
            r = None
        if not (isinstance(r, dict) and isinstance(r.get("seed"), int)):
            raise InputError(str(path), "a journal of campaign rows, one JSON object with "
                             "a seed per line", f"line {k}: {line[:60]}")
        if r.get("scan") != scan:
            raise InputError(str(path), f"a journal of a campaign scanned at {scan} "
                             "points (choose another journal for another run)",
                             f"line {k}: scan {r.get('scan')}")
        rows[r["seed"]] = r
    return rows


def _clean(v):
    return None if isinstance(v, float) and math.isnan(v) else v


def run_campaign(count: int = 1000, seed: int = 0, scan: int = SCAN_POINTS,
                 workers: int = 2, scheduler=None, journal: str | Path | None = None,
                 progress: Callable[[int, int, dict], None] | None = None
                 ) -> CampaignResult:
    """Run (or resume) the campaign over instances ``seed`` ... ``seed + count - 1``.

    Parameters
    ----------
    count, seed : int
    scan : int
        Frequencies of each robust plan's independent scan (at least 100,000 for the
        campaign's claim; fewer only for quick checks).
    workers : int
        Local worker processes of the sweep engine; 0 runs the instances in this
        process, one after the other (the same rows).
    scheduler : str or distributed.Client, optional
        A running scheduler instead of a local cluster.
    journal : path, optional
        A JSON-lines file every finished row is appended to; the rows already there are
        not run again.
    progress : callable, optional
        ``progress(done, count, counts)`` after each instance.
    """
    from imsc_opt.sweep import SweepSpec, run_sweep
    from imsc_opt.sweep.engine import execute_task

    for name, v, lo in (("count", count, 1), ("seed", seed, 0), ("scan", scan, 2),
                        ("workers", workers, 0)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise InputError(name, f"an integer >= {lo}", v)
    t0 = time.perf_counter()
    path = Path(journal) if journal is not None else None
    done = _read_journal(path, scan) if path is not None else {}
    seeds = list(range(seed, seed + count))
    rows = {s: done[s] for s in seeds if s in done}
    resumed = len(rows)
    fh = open(path, "a", encoding="utf-8") if path is not None else None  # noqa: SIM115
    counts = dict.fromkeys((*OUTCOMES, "failed", "violations"), 0)

    def tally(r):
        if r["status"] != "ok":
            counts["failed"] += 1
        else:
            counts[r["outcome"]] += 1
            counts["violations"] += bool(r["violation"])

    for r in rows.values():
        tally(r)

    def on_row(r):
        r = {k: _clean(v) for k, v in r.items() if k != "index"}
        rows[r["seed"]] = r
        tally(r)
        if fh is not None:
            fh.write(json.dumps(r) + "\n")
            fh.flush()
        if progress is not None:
            progress(len(rows), count, dict(counts))

    todo = [s for s in seeds if s not in rows]
    n_workers = 0
    try:
        if todo and workers == 0 and scheduler is None:
            for s in todo:
                res = execute_task(_instance_task, {"seed": s, "scan": scan}, _OUTPUTS)
                on_row({"seed": s, "scan": scan, **dict.fromkeys(n for n, _ in _OUTPUTS),
                        **res["outputs"], "status": res["status"], "error": res["error"],
                        "seconds": res["seconds"]})
        elif todo:
            out = run_sweep(SweepSpec(TASK_NAME, points=[{"seed": s, "scan": scan}
                                                         for s in todo]),
                            scheduler=scheduler, n_workers=max(1, workers),
                            progress=lambda _d, _t, _f, row: on_row(row))
            n_workers = out.n_workers
    finally:
        if fh is not None:
            fh.close()
    ordered = tuple(rows[s] for s in seeds)
    ok = [r for r in ordered if r["status"] == "ok" and r["outcome"] == "robust"]
    return CampaignResult(
        count=count, seed=seed, scan=scan, counts=counts, rows=ordered,
        max_scan_over_eps=max((r["scan_max_over_eps"] for r in ok), default=0.0),
        max_fuel_width=max((r["fuel_upper"] - r["fuel_lower"] for r in ok), default=0.0),
        max_expm_disagreement=max((r["expm_disagreement"] for r in ok), default=0.0),
        wall_seconds=time.perf_counter() - t0, workers=n_workers, resumed=resumed)
