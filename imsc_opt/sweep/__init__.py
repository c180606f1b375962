"""Parameter sweeps as independent tasks on dask.distributed (``imsc-opt sweep``).

A sweep maps one named **task** over a set of parameter points: the Cartesian product of
value lists (a grid), an explicit list of points, or both (every listed point combined
with every grid combination).  Each point is one dask task; the tasks run on a local
cluster started for the sweep (processes, one thread each, BLAS single-threaded) or on an
existing ``dask.distributed`` scheduler given by its address, so the same sweep runs on
many machines.  Results come back as they complete (for a progress display); a task that
raises is recorded as a row with ``status = "failed"``, its parameters and the error
message, and never loses the other rows.

Tasks are looked up in :data:`TASKS`, a registry of :class:`Task` entries: a task is a
plain function ``params: dict -> dict`` of flat scalar results, with its parameters
(:class:`Param`: kind, default, help) and its declared output columns.  Adding a sweep over
a new closed form or check (the elastic minimum-fuel law, an optimality gap) is one
:func:`register_task` call.

Every worker must be able to import :mod:`imsc_opt` (the same version): a local cluster
does by construction; on a remote cluster install the package on every worker machine.
A case given as a file path (a case or model file) is resolved to an absolute path, which
must exist on the workers as well.

Rows, CSV and Parquet share one column order: ``index``, every parameter of the task,
every output of the task, ``status`` (``"ok"`` / ``"failed"``), ``error`` (empty when ok)
and ``seconds`` (the task's run time on its worker).

Modules
-------
registry
    :class:`Task`, :class:`Param` and the :data:`TASKS` registry.
parameters
    Parameter values from the command line and from point files.
spec
    :class:`SweepSpec`: the task, its grid and points.
results
    :class:`SweepResult`, CSV and Parquet.
engine
    :func:`run_sweep` on dask.distributed.
tasks
    The packaged tasks (registered on import).
"""

from imsc_opt.sweep.engine import (
    CONNECT_TIMEOUT,
    WORKER_ENV,
    execute_task,
    local_cluster,
    run_sweep,
)
from imsc_opt.sweep.parameters import (
    CASE_FILE_SUFFIXES,
    load_points,
    parse_param,
    parse_values,
)
from imsc_opt.sweep.registry import (
    COLUMN_TYPES,
    FREE_WORDS,
    INDEX_COLUMN,
    STATUS_COLUMNS,
    TASKS,
    Param,
    Task,
    get_task,
    register_task,
)
from imsc_opt.sweep.results import (
    SweepResult,
    check_output_path,
    read_results,
)
from imsc_opt.sweep.spec import (
    SweepSpec,
)
from imsc_opt.sweep.tasks import (
    actuators_task,
    elastic_minfuel_task,
    lqr_fuel_task,
    rigid_minfuel_task,
)

__all__ = [
    "CASE_FILE_SUFFIXES",
    "COLUMN_TYPES",
    "CONNECT_TIMEOUT",
    "FREE_WORDS",
    "INDEX_COLUMN",
    "Param",
    "STATUS_COLUMNS",
    "SweepResult",
    "SweepSpec",
    "TASKS",
    "Task",
    "WORKER_ENV",
    "actuators_task",
    "check_output_path",
    "elastic_minfuel_task",
    "execute_task",
    "get_task",
    "load_points",
    "local_cluster",
    "lqr_fuel_task",
    "parse_param",
    "parse_values",
    "read_results",
    "register_task",
    "rigid_minfuel_task",
    "run_sweep",
]
