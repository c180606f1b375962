"""The points of the gap atlas: which designs it maps (``imsc-opt atlas --plan``).

Families (the ``family`` column):

``placement``
    Every regular set of ``c`` force actuators (DOF type 1, the transverse force) on the
    lattice's nodes: every ``c``-subset of the nodes whose mode participation matrix
    ``C = U_C^T B`` (4.9) has full numerical rank
    (:func:`imsc_opt.actuators.numerical_rank`), at the case's disturbance and bound, at
    the case's horizon (:func:`imsc_opt.atlas.point.case_horizon`, 5 s on Ch. VI: a set
    whose IMSC minimum time exceeds it has no IMSC plan there, a row of the "no plan"
    map), and again at each further horizon and bound of the plan
    (``placement_horizons`` x ``placement_bound_factors``; the default: the case's
    horizon at the case's bound and at half of it, the ranking of the sets where the
    bound binds harder).  On Ch. VI (15 nodes, ``c = 6``): 4,985 of the 5,005 sets on
    the cable-supported lattice, 4,258 on the free one.

    The second pass was at 10 s before; the free lattice at 10 s cost 0.29 s a point,
    a quarter of the default plan's core-seconds, against 0.10 s at half the bound, and
    the horizon axis is the ``grid`` family's (8 horizons to 20 s).
``grid``
    Horizons log-spaced from ``1.01`` times the certified global minimum time to 20 s
    (:func:`imsc_opt.atlas.point.grid_horizon`) times actuator bounds from tight to
    loose, for the report's placement (``tag = "report"``) and, in a second phase, the
    best and the worst placement of the ``placement`` family (smallest and largest ratio
    at the case's horizon; ``tag = "best"`` / ``"worst"``; ratios within the global
    optimum's certification width of the extreme are a tie, mirror images among them,
    broken by the actuator string: :func:`extreme_placement`).
``disturbance``
    The report's placement with the impulse at every node and DOF type.
``modes``
    ``c`` controlled modes with ``c`` actuators, ``c`` from 2 to 8: the regular force sets
    of each size, all of them or an evenly spaced selection of the plan's size (in the
    enumeration order, so the selection is reproducible).

Points with ``anatomy = 1`` also get the columns that need many solves (the box optimum,
the allocated bounds, the minimum times; :mod:`imsc_opt.anatomy`): 10 to 50 s a point
on this 2-core machine against a tenth of a second for the rest, so on a documented
subset.  In the default plan (20 points; the 26 of an earlier stride took 474 of the
run's 5,134 task core-seconds, the grid's 16 about 210 and the placements' 10 about 265):

* the ``grid`` family of the report's placement at the case's bound (``tag = "report"``,
  bound factor 1: the 8 horizons per case).  The minimum times depend on the bound, not
  the horizon (:func:`imsc_opt.anatomy.min_time.minimum_times` remembers them per
  process), so along one bound the anatomy costs the box LP and the allocation only, and
  the ladder ``J_imsc >= J_box >= J_global`` is mapped over the whole horizon range;
* every 5000th ``placement`` point of each case (2 per case: the first set at the
  case's bound and one at half of it): the ladder away from the report's placement.

The other bounds of the report's grid and the best and worst placements' grids (the
second phase) get no anatomy columns: 4 bounds x 8 horizons x 2 cases + 160 points more,
at 10-50 s each, would be several times the whole budget.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from imsc_opt.errors import InputError

#: DOF type of a force actuator in the lattice's ``(i, j, k)`` notation (4.6)
FORCE = 1


@dataclass(frozen=True)
class AtlasPlan:
    """What an atlas maps.

    Attributes
    ----------
    name : str
    cases : tuple of str
        The structures (``ch6``: cable-supported, ``free``: free in space).
    placement_horizons : tuple of str
        Horizons of the ``placement`` family (``"case"`` and times in s).
    placement_bound_factors : tuple of float
        Bounds of the ``placement`` family, as multiples of the case's bound (every
        horizon at every bound; the first pair is the case's own design point).
    placement_limit : int or None
        At most this many placements per case (an even selection), None for all.
    grid_horizons : int
        Horizons of the ``grid`` family (at least 8 in the default plan).
    grid_bound_factors : tuple of float
        Bounds of the ``grid`` family as multiples of the case's bound.
    grid_tags : tuple of str
        Placements of the grid: ``report``, ``best``, ``worst``.
    disturbance_nodes : tuple of int or None
        Nodes of the ``disturbance`` family (None: every node).
    disturbance_dofs : tuple of int
        DOF types of the ``disturbance`` family (1: transverse force, 2, 3: moments).
    modes_counts : tuple of int
        ``c`` of the ``modes`` family.
    modes_limit : int
        At most this many sets per ``c``.
    anatomy_stride : int
        Every this-many-th ``placement`` point gets the anatomy columns (0: none).
    anatomy_families : tuple of str
        Families whose points get the anatomy columns (the ``grid`` family: only those
        of :attr:`anatomy_grid_tags` and :attr:`anatomy_grid_bounds`).
    anatomy_grid_tags : tuple of str or None
        Placements (``grid_tags``) whose grid gets the anatomy columns (None: all).
    anatomy_grid_bounds : tuple of float or None
        Bound factors (``grid_bound_factors``) of the grid with anatomy (None: all).
    """

    name: str
    cases: tuple = ("ch6", "free")
    placement_horizons: tuple = ("case",)
    placement_bound_factors: tuple = (1.0, 0.5)
    placement_limit: int | None = None
    grid_horizons: int = 8
    grid_bound_factors: tuple = (0.25, 0.5, 1.0, 2.0, 4.0)
    grid_tags: tuple = ("report", "best", "worst")
    disturbance_nodes: tuple | None = None
    disturbance_dofs: tuple = (1, 2, 3)
    modes_counts: tuple = (2, 3, 4, 5, 6, 7, 8)
    modes_limit: int = 200
    anatomy_stride: int = 5000
    anatomy_families: tuple = ("grid",)
    anatomy_grid_tags: tuple | None = ("report",)
    anatomy_grid_bounds: tuple | None = (1.0,)


#: the plans ``imsc-opt atlas --plan`` knows
PLANS = {
    "default": AtlasPlan("default"),
    "quick": AtlasPlan("quick", placement_horizons=("case",),
                       placement_bound_factors=(1.0,), placement_limit=4,
                       grid_horizons=8, grid_bound_factors=(1.0,),
                       grid_tags=("report",), disturbance_nodes=(1,),
                       disturbance_dofs=(1,), modes_counts=(2,), modes_limit=1,
                       anatomy_stride=4, anatomy_families=()),
}


def get_plan(name: str) -> AtlasPlan:
    if name not in PLANS:
        raise InputError("plan", f"one of {', '.join(PLANS)}", name)
    return PLANS[name]


#: What a point's parameters mean, hashed into its id: raised whenever the same
#: parameters come to mean another problem, so that a run resumed from an older table
#: or journal recomputes those points instead of taking their rows.  2: placements at
#: the case's horizon (1 raised it to IMSC's minimum time); 3: repeated frequencies in the
#: canonical basis, modes excited at round-off at rest (the free lattice's rows changed).
POINT_VERSION = 3


def point_id(params: dict) -> str:
    """A stable id of a point's parameters and :data:`POINT_VERSION` (how a resumed
    run knows what is done)."""
    text = json.dumps({"point_version": POINT_VERSION,
                       **{k: params[k] for k in sorted(params)}}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@lru_cache(maxsize=16)
def regular_force_sets(case: str, c: int) -> tuple:
    """Every regular set of ``c`` force actuators on the case's lattice, as actuator
    strings, in lexicographic order of the nodes (see the module docstring)."""
    from imsc_opt.actuators import actuator_grid, format_actuators, numerical_rank
    from imsc_opt.sweep.tasks import _case_modes

    structure, modal = _case_modes(case)
    if structure is None or structure.dof_map is None:
        raise InputError("case", "a lattice case (the atlas places force actuators on its "
                         "nodes)", case)
    grid = actuator_grid(structure.dof_map)
    force = [n for n in range(grid.size) if grid.triples[n][2] == FORCE]
    if modal.n_modes < c:
        raise InputError("c", f"at most the {modal.n_modes} computed modes", c)
    from imsc_opt.budget import check_count

    check_count("case", math.comb(len(force), c), "actuator subsets",
                f"C({len(force)}, {c}) sets of force nodes")
    U = modal.shapes[:, :c]
    rows = [int(grid.dofs[n]) for n in force]
    P = U[rows, :].T  # c x nodes: column n = mode shapes at node n's force DOF
    out = []
    for S in itertools.combinations(range(len(force)), c):
        if numerical_rank(P[:, S]) == c:
            out.append(format_actuators([grid.triples[force[n]] for n in S]))
    return tuple(out)


def _even(items, limit):
    items = list(items)
    if limit is None or len(items) <= limit:
        return items
    idx = np.unique(np.linspace(0, len(items) - 1, limit).round().astype(int))
    return [items[i] for i in idx]


def _base(case: str) -> dict:
    from imsc_opt.actuators import format_actuators
    from imsc_opt.cases import load_case

    k = load_case(case)
    if k.is_modal or k.impulse_node is None:
        raise InputError("case", "a lattice case with an impulse at a node (the atlas places "
                         "force actuators on the nodes and moves the impulse over them; "
                         f"case '{k.name}' is {'modal' if k.is_modal else 'without one'})",
                         case)
    return {"case": case, "actuators": format_actuators(k.actuators),
            "controlled": int(k.controlled_modes), "bound": float(k.bounds(1)[0]),
            "impulse_node": int(k.impulse_node), "impulse_dof": int(k.impulse_dof)}


def _point(family: str, tag: str, base: dict, anatomy: int, **over) -> dict:
    p = {"family": family, "tag": tag or "-", **base, "horizon": "case", "anatomy": anatomy}
    p.update(over)
    return p


def grid_points(plan: AtlasPlan, case: str, actuators: str, tag: str) -> list[dict]:
    """The ``grid`` family for one placement."""
    base = {**_base(case), "actuators": actuators}
    tags, bounds = plan.anatomy_grid_tags, plan.anatomy_grid_bounds

    def an(f):
        return int("grid" in plan.anatomy_families and (tags is None or tag in tags)
                   and (bounds is None or f in bounds))

    return [_point("grid", tag, base, an(f), bound=base["bound"] * f,
                   horizon=f"grid:{k}/{plan.grid_horizons}")
            for f in plan.grid_bound_factors for k in range(plan.grid_horizons)]


def first_phase(plan: AtlasPlan) -> list[dict]:
    """Every point that does not depend on other points' results."""
    from imsc_opt.sweep.tasks import _case_modes

    pts: list[dict] = []
    for case in plan.cases:
        base = _base(case)
        sets = _even(regular_force_sets(case, base["controlled"]), plan.placement_limit)
        n = 0
        for T, f in itertools.product(plan.placement_horizons,
                                      plan.placement_bound_factors):
            for a in sets:
                stride = plan.anatomy_stride
                pts.append(_point("placement", "", base,
                                  int(stride > 0 and n % stride == 0), actuators=a,
                                  horizon=T, bound=base["bound"] * f))
                n += 1
        if "report" in plan.grid_tags:
            pts += grid_points(plan, case, base["actuators"], "report")
        structure, _ = _case_modes(case)
        nodes = plan.disturbance_nodes
        if nodes is None:
            nodes = tuple(int(n) for n in structure.dof_map.node_ids)
        for node in nodes:
            for dof in plan.disturbance_dofs:
                pts.append(_point("disturbance", "", base,
                                  int("disturbance" in plan.anatomy_families),
                                  impulse_node=int(node),
                                  impulse_dof=dof))
        for c in plan.modes_counts:
            for a in _even(regular_force_sets(case, c), plan.modes_limit):
                pts.append(_point("modes", "", base, int("modes" in plan.anatomy_families),
                                  actuators=a, controlled=c))
    return pts


@lru_cache(maxsize=16)
def _case_bound(case: str) -> float:
    return _base(case)["bound"]


def second_phase_input(p: dict) -> bool:
    """Whether point (or row) ``p`` is one the second phase chooses from: a
    ``placement`` at the case's horizon and bound."""
    return (p.get("family") == "placement" and p.get("horizon") == "case"
            and p.get("bound") == _case_bound(p["case"]))


def second_phase(plan: AtlasPlan, rows) -> list[dict]:
    """The ``grid`` family of the best and worst placements found in ``rows`` (the
    ``placement`` rows at the case's horizon and bound with a ratio)."""
    pts: list[dict] = []
    tags = [t for t in plan.grid_tags if t in ("best", "worst")]
    if not tags:
        return pts
    for case in plan.cases:
        cand = [r for r in rows if r.get("case") == case and second_phase_input(r)
                and r.get("status") == "ok"
                and r.get("ratio") is not None and np.isfinite(r["ratio"])]
        if not cand:
            continue
        for tag in tags:
            pts += grid_points(plan, case, extreme_placement(cand, tag)["actuators"], tag)
    return pts


def extreme_placement(rows, tag: str) -> dict:
    """The row of ``rows`` with the smallest (``tag = "best"``) or largest (``"worst"``)
    ratio, ties broken by the actuator string, not by rounding.

    A ratio is ``J_imsc / J_global`` with ``J_global`` the upper end of an interval
    certified to a relative width of :data:`~imsc_opt.optimum.certificate.CERT_TOL`:
    two designs whose ratios differ by less than that relative are not told apart (mirror
    images, whose true ratios are equal, differ by ~1e-12), so every row within it of the
    extreme ratio is a tie and the least actuator string among them is taken.

    Parameters
    ----------
    rows : list of dict
        Atlas rows with a finite ``ratio`` and an ``actuators`` string; not empty.
    tag : {"best", "worst"}

    Returns
    -------
    dict
        One of ``rows``.
    """
    from imsc_opt.optimum.certificate import CERT_TOL

    if tag not in ("best", "worst"):
        raise InputError("tag", '"best" or "worst"', tag)
    ratios = [r["ratio"] for r in rows]
    ext = min(ratios) if tag == "best" else max(ratios)
    tied = [r for r in rows if abs(r["ratio"] - ext) <= CERT_TOL * abs(ext)]
    return min(tied, key=lambda r: r["actuators"])
