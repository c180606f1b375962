"""A sweep's specification: the task, the grid and the listed points, completed with the
task's defaults (:class:`SweepSpec`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from imsc_opt.errors import InputError
from imsc_opt.sweep.parameters import _coerce
from imsc_opt.sweep.registry import Task, get_task


# ----------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class SweepSpec:
    """What to sweep.

    Attributes
    ----------
    task : str
        A name in :data:`TASKS`.
    grid : dict, optional
        ``name -> list of values``; the sweep takes their Cartesian product (in the order
        given, the last name varying fastest).
    points : list of dict, optional
        Explicit points.  With a grid as well, every point is combined with every grid
        combination (a name may not be in both).  With neither, one point of defaults.

    Parameters not given take the task's defaults (for case-based tasks, the case's own
    values, e.g. ``rho`` = the case's ``lqr_rho``).
    """

    task: str
    grid: Mapping[str, Sequence] = field(default_factory=dict)
    points: Sequence[Mapping] | None = None

    def expand(self) -> list[dict]:
        """Every point, validated and complete (all task parameters, canonical types)."""
        task = get_task(self.task)
        grid = dict(self.grid or {})
        names = list(grid)
        for n in names:
            task.param(n, "grid")
        values = []
        for n in names:
            v = grid[n]
            v = [v] if isinstance(v, (str, int, float)) else list(v)
            if not v:
                raise InputError(f"grid {n}", "a non-empty list of values", grid[n])
            values.append([_coerce(task.param(n), x, f"grid {n}") for x in v])
        base = [{}] if self.points is None else list(self.points)
        if not base:
            raise InputError("points", "a non-empty list of parameter points", self.points)
        from imsc_opt.budget import check_count

        sizes = [len(v) for v in values] + ([len(base)] if self.points is not None else [])
        check_count("grid" if self.points is None else "grid and points",
                    math.prod(sizes), "sweep points",
                    " x ".join(f"{len(v)} {n}" for n, v in zip(names, values))
                    + (f" x {len(base)} points" if self.points is not None else ""))
        out = []
        for k, pt in enumerate(base):
            if not isinstance(pt, Mapping):
                raise InputError(f"points[{k}]", "a mapping of parameter names to values", pt)
            both = set(pt) & set(names)
            if both:
                raise InputError(f"points[{k}]", "parameters not also in the grid",
                                 sorted(both))
            fixed = {n: _coerce(task.param(n, f"points[{k}]"), v, f"points[{k}] {n}")
                     for n, v in pt.items()}
            for combo in itertools.product(*values):
                out.append(_complete(task, {**fixed, **dict(zip(names, combo))}))
        return out


#: why a case attribute is None, by attribute
_UNUSED = {"impulse_node": "initial condition is another (an impulse at DOFs, a modal "
                           "state or nodal fields)"}


def _complete(task: Task, given: dict) -> dict:
    """All parameters of ``task`` in declaration order, defaults filled in.

    A case parameter given for a case that does not use it (its attribute None, e.g.
    ``impulse_node`` on a case whose initial condition is an impulse at DOFs) is refused:
    the point would run, and be reported 'ok', without it."""
    from imsc_opt.cases import load_case

    case = None
    out = {}
    for p in task.params:
        if p.name in given:
            v = given[p.name]
            if p.case_attr is not None and v is not None:
                case = case or load_case(out.get("case"))
                if getattr(case, p.case_attr) is None:  # the case does not use it
                    raise InputError(p.name, f"a parameter the case uses (case "
                                     f"'{case.name}' has no {p.case_attr}: its "
                                     f"{_UNUSED.get(p.case_attr, 'setting is another')}, "
                                     "so the value would be ignored)", v)
        elif p.case_attr is not None:
            case = case or load_case(out.get("case"))
            raw = getattr(case, p.case_attr)
            if p.kind == "actuators" and not raw and case.is_modal:
                raise InputError("CASE", f"a lattice or model case (task {task.name!r} "
                                 f"analyses (i, j, k) actuator sets; case '{case.name}' is "
                                 "modal: its actuators are DOFs)", case.name)
            v = None if raw is None else _coerce(p, raw, p.name)
        else:
            v = p.default if p.default is None else _coerce(p, p.default, p.name)
        out[p.name] = v
    return out
