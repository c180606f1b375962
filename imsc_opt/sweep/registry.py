"""The sweep task registry: a :class:`Task` is a function ``params: dict -> dict`` with its
declared parameters (:class:`Param`) and output columns; :data:`TASKS` maps names to
tasks (:func:`register_task`, :func:`get_task`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from imsc_opt.errors import InputError

#: column types a task may declare for its outputs and parameters
COLUMN_TYPES = ("float", "int", "bool", "str")


#: the columns every row has besides the parameters and outputs
INDEX_COLUMN = "index"


STATUS_COLUMNS = ("status", "error", "seconds")


#: words accepted for "free final time" by parameters that allow it
FREE_WORDS = ("free", "inf", "none")


# ----------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Param:
    """One parameter of a task.

    Attributes
    ----------
    name : str
    kind : str
        ``"float"``, ``"int"``, ``"case"`` (a packaged case name, a ``.toml`` case file or
        a model file),
        ``"actuators"`` (an actuator set ``"i,j,k;i,j,k;..."``, 4.6), ``"str"`` (a
        label or a word such as ``"case"``; the task validates it).
    default : object
        Value when the sweep does not give one.
    case_attr : str or None
        For case-based tasks: when set, the default is this attribute of the point's case
        (e.g. ``"lqr_rho"``), so the table shows the value actually used.
    allow_free : bool
        ``"free"`` / ``"inf"`` / ``"none"`` accepted (free final time, stored as ``inf``).
    help : str
    """

    name: str
    kind: str
    default: object = None
    case_attr: str | None = None
    allow_free: bool = False
    help: str = ""

    @property
    def column_type(self) -> str:
        return {"float": "float", "int": "int"}.get(self.kind, "str")


@dataclass(frozen=True)
class Task:
    """A named sweep task.

    Attributes
    ----------
    name : str
    func : callable
        ``func(params: dict) -> dict``: every parameter of :attr:`params` present in the
        argument; returns flat scalar results (float, int, bool, str or None).  It must be
        importable by the workers (a module-level function).
    params : tuple of Param
    outputs : tuple of (name, type)
        Declared output columns, type one of :data:`COLUMN_TYPES`.
    description : str
        One line for ``imsc-opt sweep --help``.
    """

    name: str
    func: Callable[[dict], dict]
    params: tuple
    outputs: tuple
    description: str = ""

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def output_names(self) -> tuple[str, ...]:
        return tuple(o[0] for o in self.outputs)

    def param(self, name: str, label: str = "parameter") -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise InputError(label, f"a parameter of task {self.name!r} "
                                f"({', '.join(self.param_names)})", name)

    @property
    def uses_case(self) -> bool:
        return any(p.kind == "case" for p in self.params)


#: the registry of sweep tasks, by name (see :func:`register_task`)
TASKS: dict[str, Task] = {}


def register_task(task: Task) -> Task:
    """Add (or replace) a task in :data:`TASKS`; returns it."""
    for _, typ in task.outputs:
        if typ not in COLUMN_TYPES:
            raise InputError("outputs", f"column types among {COLUMN_TYPES}", typ)
    clash = set(task.param_names) & (set(task.output_names) | {INDEX_COLUMN, *STATUS_COLUMNS})
    if clash:
        raise InputError("outputs", "output names distinct from the parameter and status "
                                    "columns", sorted(clash))
    TASKS[task.name] = task
    return task


def get_task(name: str, label: str = "task") -> Task:
    """The registered task ``name`` or an :class:`InputError` listing the known ones."""
    if name not in TASKS:
        raise InputError(label, f"one of the sweep tasks {', '.join(TASKS)}", name)
    return TASKS[name]
