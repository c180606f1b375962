"""Resource budget: every size that grows memory or time is estimated before it is spent.

A command refuses an input whose estimated cost exceeds the budget, at once (before any
allocation), with an :class:`~imsc_opt.errors.InputError` naming the input and the
estimate (exit status 2), instead of growing until the kernel kills it or running for days.

The budget
----------
One knob: the memory budget in MiB, default :data:`DEFAULT_BUDGET_MB` = 4096 (4 GiB, or
the machine's memory when less), overridden by the environment variable
``IMSC_OPT_BUDGET_MB`` (at most the machine's memory) (e.g.
``IMSC_OPT_BUDGET_MB=16384 imsc-opt gap --steps 400000``).  Sizes that cost memory are
compared with it through the estimates below (:func:`check_size`).  Sizes that cost time
rather than memory (sweep points, curve horizons, calibration starts, DOF of the modal
analysis) have the limits of :data:`WORK_LIMITS` at the default budget, scaled in
proportion to it (:func:`check_count`): doubling the budget doubles every limit.

Estimates
---------
Measured with ``ru_maxrss`` on the Ch. VI case, 2 cores; each constant is the
measurement rounded up, so the estimate is an upper bound of the measured peak.

* LP transcription (:mod:`imsc_opt.optimum.lp`), condensed form: the ``n x K m``
  matrix ``G`` of doubles is built by doubling, stacked as ``[G, -G]``, copied into CSC
  and into HiGHS: measured 236-275 bytes per entry of ``G`` (``K`` = 20000 and 80000,
  ``n = 12``, ``m = 6``); :data:`LP_BYTES_PER_ENTRY` = 300.  Sparse form: measured 237
  bytes per non-zero of the equality matrix; :data:`LP_BYTES_PER_NONZERO` = 300.
  The condensed LP on its working set (:mod:`imsc_opt.optimum.lp_working_set`, HiGHS
  through highspy on a large LP) holds ``G`` once plus the restricted LPs: measured 21.5
  bytes per entry (``K`` = 20000, ``n = 12``, ``m = 6``) and 20.7 (``K`` = 3200,
  ``n = 120``, ``m = 60``); :data:`LP_BYTES_PER_ENTRY_WORKING_SET` = 40.  When the
  working set fails, the full LP is checked against the budget before it is built.
* Simulation (:func:`imsc_opt.simulate.simulate_imsc`): state, forces, their derivatives
  and per-step fuel, for three simulations of ``lqr_case``: measured 1416-1489 bytes per
  sample for 12 modes and 6 actuators, i.e. about ``8 (4 n + 4 c)`` bytes per sample
  and simulation; :func:`simulation_bytes` uses that with the factor 3.
* Finite-horizon LQ transcription (``verify``'s ``lqr.finite_horizon_*`` checks):
  :func:`lq_bytes`, from measured 20.9-96 KB per step (:data:`LQ_BYTES_PER_STATE_STEP`).
* Sweep workers: :data:`WORKER_BYTES` = 256 MiB per local worker process.
* Lattice and modal analysis: measured 2.3-3.4 KiB per DOF (33,123 and 212,403 DOF,
  shift-invert Lanczos); :data:`BYTES_PER_DOF` = 4096, plus three dense ``n x n``
  matrices when the dense eigensolver is used.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from imsc_opt.errors import InputError

#: default memory budget (MiB)
DEFAULT_BUDGET_MB = 4096
#: environment variable overriding the budget (MiB)
BUDGET_ENV = "IMSC_OPT_BUDGET_MB"

#: limits on sizes that cost time, at the default budget (scaled with the budget)
WORK_LIMITS = {
    # shift-invert Lanczos: measured 5.8 s at 33,123 DOF, 163 s at 212,403 DOF
    "DOF": 100_000,
    # sweep tasks: ~10 KiB of scheduler state each, and hours of work at ~0.1 s a task
    "sweep points": 100_000,
    # gap --curve: one LP of up to 1000 steps (~0.5 s) per horizon
    "curve horizons": 1_000,
    # calibrate --starts: one least-squares fit (seconds) per start
    "calibration starts": 1_000,
    # strokes of one minimum-fuel plan: two arcs each, held in memory and printed (~250
    # bytes with the JSON, so 1e5 strokes are ~25 MB); the plan audit still guards the
    # accuracy of longer plans (float64 times lose ~eps n^1.5)
    "plan strokes": 100_000,
    # a certified global optimum (imsc_opt.optimum.entry.certified_optimum): its LP grid (8 steps
    # a period) and the arcs to refine grow with the periods of the fastest mode over
    # the horizon; measured on the free lattice (12.7 rad/s, LP path, CPU time on a
    # loaded 2-core machine): 637 periods (315 s) certified in 10 s, 951 (470 s) in
    # 14 s, 1274 (630 s) not certified (interval 0.66) after 10 s
    "periods of the fastest mode": 1_000,
    # the actuator sets of the atlas and of ``place`` (imsc_opt.atlas.plan.
    # regular_force_sets): every subset of c force nodes gets a rank test, measured 91 us
    # each (Ch. VI, c = 6, 2-core machine under load), so 200,000 take about 18 s; each
    # regular one is then a candidate evaluated by LPs (a 45-node lattice at c = 6 has
    # 8.1e6 subsets: 12 minutes of rank tests before a search over millions of sets)
    "actuator subsets": 200_000,
}

#: bytes per entry of the condensed LP matrix (see the module docstring)
LP_BYTES_PER_ENTRY = 300
#: bytes per entry of ``G`` on the working-set route (see the module docstring)
LP_BYTES_PER_ENTRY_WORKING_SET = 40
#: bytes per non-zero of the sparse LP's equality matrix
LP_BYTES_PER_NONZERO = 300
#: bytes per step of the finite-horizon LQ transcription (cvxpy/Clarabel QP, sparse
#: dynamics) per state ``n`` and per ``n^2``: measured 20.9, 55 and 96 KB per step at
#: ``n`` = 4, 8, 12 (``m = n / 2``, K = 2000-8000, ``ru_maxrss``); the CasADi NLP of the
#: same problem takes less (41-83 KB).  :func:`lq_bytes` = ``6000 n + 250 n^2`` bounds
#: the measurements
LQ_BYTES_PER_STATE_STEP = 6000
LQ_BYTES_PER_STATE2_STEP = 250
#: bytes per DOF of a lattice and its Lanczos modal analysis
BYTES_PER_DOF = 4096
#: memory of one local dask worker process of ``imsc-opt sweep`` (measured 118 MiB
#: resident with numpy, scipy, distributed and imsc_opt imported after one ``lqr_case``;
#: rounded up for the worker's own state): ``--workers`` beyond the budget is refused
WORKER_BYTES = 256 * 2**20
#: time step of the case simulations (:func:`imsc_opt.closed_loop.lqr_case`'s ``dt``)
LQR_DT = 1e-3


def machine_memory_bytes() -> float | None:
    """The memory this process may use: the physical memory, or the cgroup's limit (a
    container's) when lower; None when neither can be read."""
    sizes = []
    try:
        sizes.append(float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")))
    except (ValueError, OSError, AttributeError):
        pass
    for f in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(f).read_text(encoding="ascii").strip()
        except (OSError, UnicodeDecodeError):
            continue
        if text.isdigit() and 0 < int(text) < 2**60:  # "max" / a huge value: no limit
            sizes.append(float(text))
    return min(sizes) if sizes else None


def budget_mb() -> float:
    """The memory budget in MiB: ``IMSC_OPT_BUDGET_MB`` if set, else 4096 (or the
    machine's memory, :func:`machine_memory_bytes`, when that is less).

    Raises
    ------
    InputError
        ``IMSC_OPT_BUDGET_MB`` not a positive number, or above the machine's memory (a
        size the budget admits would end in a MemoryError instead of a refusal).
    """
    text = os.environ.get(BUDGET_ENV)
    mem = machine_memory_bytes()
    if text is None or not text.strip():
        return float(DEFAULT_BUDGET_MB) if mem is None else \
            min(float(DEFAULT_BUDGET_MB), mem / 2.0**20)
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (v > 0 and math.isfinite(v)):
        raise InputError(f"environment variable {BUDGET_ENV}",
                         "a positive number of MiB (the resource budget)", text)
    if mem is not None and v * 2.0**20 > mem:
        raise InputError(f"environment variable {BUDGET_ENV}", f"at most the machine's "
                         f"memory, {mem / 2.0**20:,.0f} MiB (beyond it a size within the "
                         "budget ends in a MemoryError)", text)
    return v


def budget_bytes() -> float:
    """The memory budget in bytes."""
    return budget_mb() * 2.0**20


def human(n_bytes: float) -> str:
    """``1.5 GiB``-style size."""
    for unit, size in (("TiB", 2.0**40), ("GiB", 2.0**30), ("MiB", 2.0**20),
                       ("KiB", 2.0**10)):
        if n_bytes >= size:
            return f"{n_bytes / size:.3g} {unit}"
    return f"{n_bytes:.0f} B"


def _refusal(name: str, what: str, value) -> InputError:
    return InputError(name, f"{what} within the resource budget of {human(budget_bytes())} "
                            f"(set {BUDGET_ENV} in MiB to change it)", value)


def check_size(name: str, estimate_bytes: float, detail: str = "", value=None) -> None:
    """Refuse an input whose estimated memory exceeds the budget.

    Parameters
    ----------
    name : str
        The input, as the user wrote it (``--steps``, ``case.toml: key 'structure.n_a'``).
    estimate_bytes : float
        Estimated peak memory of what the input asks for.
    detail : str
        What the estimate is of (``"LP of 12 x 6,000,000 entries"``).
    value : object, optional
        The input's value, shown first.

    Raises
    ------
    InputError
        When ``estimate_bytes`` exceeds :func:`budget_bytes` (or is not finite).
    """
    est = float(estimate_bytes)
    if est <= budget_bytes():
        return
    shown = f"{human(est) if math.isfinite(est) else 'unbounded'} estimated"
    if detail:
        shown = f"{detail}: {shown}"
    if value is not None:
        shown = f"{value} ({shown})"
    raise _refusal(name, "a size", shown)


def work_limit(kind: str) -> int:
    """The limit of ``kind`` (a key of :data:`WORK_LIMITS`) at the current budget."""
    return max(1, int(WORK_LIMITS[kind] * budget_mb() / DEFAULT_BUDGET_MB))


def check_count(name: str, count: float, kind: str, detail: str = "") -> None:
    """Refuse ``count`` items of ``kind`` beyond :func:`work_limit` (sizes costing time).

    Raises
    ------
    InputError
        Naming ``name``, the count and the limit.
    """
    limit = work_limit(kind)
    if count <= limit:
        return
    shown = f"{count:,.0f} {kind}" + (f" ({detail})" if detail else "")
    raise _refusal(name, f"at most {limit:,} {kind}", shown)


# --------------------------------------------------------------------------- estimates

def lp_bytes(K: int, n: int, m: int, formulation: str = "condensed") -> float:
    """Estimated peak memory of the fuel LP on ``K`` steps, ``n`` states, ``m`` inputs
    (``formulation``: "condensed", "sparse" or "working-set")."""
    K, n, m = float(K), float(n), float(m)
    if formulation == "sparse":
        return LP_BYTES_PER_NONZERO * K * (n + n * n + 2 * n * m)
    if formulation == "working-set":
        return LP_BYTES_PER_ENTRY_WORKING_SET * n * K * m
    return LP_BYTES_PER_ENTRY * n * K * m


def check_lp(name: str, K: int, n: int, m: int, formulation: str = "condensed") -> None:
    """:func:`check_size` of the LP transcription on ``K`` steps (``n`` states, ``m``
    inputs)."""
    what = (f"LP of {int(K):,} steps x {int(m)} inputs x {int(n)} states"
            + (f" ({formulation})" if formulation in ("sparse", "working-set") else ""))
    check_size(name, lp_bytes(K, n, m, formulation), what, K)


def lq_bytes(K: float, n: int) -> float:
    """Estimated peak memory of the LQ transcription of ``K`` steps and ``n`` states."""
    return float(K) * (LQ_BYTES_PER_STATE_STEP * n + LQ_BYTES_PER_STATE2_STEP * n * n)


def simulation_bytes(n_samples: float, n_modes: int, n_actuators: int,
                     simulations: int = 3) -> float:
    """Estimated memory of ``simulations`` modal simulations of ``n_samples`` samples."""
    return 8.0 * simulations * n_samples * (4 * n_modes + 4 * n_actuators)


def lattice_dof(params) -> int:
    """Number of DOF of the lattice :func:`imsc_opt.structure.lattice.build_lattice`
    builds from ``params`` (a ``LatticeParams``), counted without building it: 3 per
    beam node (grid nodes and member-interior nodes) plus 1 per interior cable node."""
    na, nb, m4 = int(params.n_a), int(params.n_b), int(params.elements_per_member)
    grid = (na + 1) * (nb + 1)
    members = na * (nb + 1) + nb * (na + 1)
    n = 3 * (grid + members * (m4 - 1))
    if params.configuration == "cable":
        c = params.cable
        n_attach = len(c.attach_nodes) if c.attach_nodes else 2
        n += n_attach * (c.members_per_branch * c.elements_per_member - 1)
    return n


def modal_bytes(n_dof: int, n_modes: int, dense: bool) -> float:
    """Estimated memory of a structure and its modal analysis."""
    n = float(n_dof)
    out = BYTES_PER_DOF * n + 8.0 * n * n_modes
    if dense:
        out += 3 * 8.0 * n * n
    return out
