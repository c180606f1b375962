"""Case files: a documented TOML schema, validated on load (pydantic).

A case file is data, never code: it is parsed with :mod:`tomllib` and validated against the
models below, which forbid unknown keys.  Any problem gives one :class:`InputError` naming
the key (dotted path) and what was expected.  The schema, key by key, with units::

    name = "ch6"                      # short label (required)
    description = "..."               # free text

    [structure]                       # either a packaged lattice ...
    kind = "lattice"                  # "lattice" or "file"
    configuration = "cable"           # "cable" (hung in gravity) or "free" (in space)
    n_a = 4                           # members along side a (x)
    n_b = 2                           # members along side b (y)
    elements_per_member = 1
    member_length = 12.0              # in, flexible length between block faces
    shear_model = "timoshenko"        # "timoshenko", "report" (eq. 2.27a) or "euler"
    rotary_inertia = true
    torsional_inertia = true
    density_is_weight = true          # densities in lb/in^3 are weight densities
    gravity = 386.09                  # in/s^2
    [structure.beam]                  # width, thickness (in), E (psi), nu, density,
                                      # torsion_factor
    [structure.block]                 # size (in), mass (lbf s^2/in), inertia_x, inertia_y
    [structure.cable]                 # length, diameter (in), density, members_per_branch,
                                      # elements_per_member, attach_nodes, pretension (lbf)
    # ... or a user's model:  kind = "file", path = "model.npz" (relative to the case file)
    # ... or modal data only:   kind = "modal", path = "run.op2" (.op2, .npz or .csv; see
    #     imsc_opt/modal_data.py): frequencies and unit-mass shapes, no M and K

    [modes]
    computed = 12                     # modes computed (controlled + residual)
    controlled = 6                    # c, the lowest modes under control

    [actuators]
    set = "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"   # triples (i, j, k), Ch. IV
    bounds = [100.0]                  # |F_i| <= M_i (lbf): one value for all, or one each
    # or by DOF (instead of set): [[grid, component], ...], Nastran's grid ID and component
    # 1-6 (forces T1-T3, moments R1-R3) for kind = "modal", (node, DOF type 1-3) otherwise
    dofs = [[3, 2], [5, 3]]
    coupled_only = false              # true: fewer actuators than controlled modes; IMSC
                                      # does not apply (its commands say so), the coupled
                                      # problem (gap: certified optimum, minimum time) does

    [target]                          # a terminal state other than the origin (default:
    dofs = [[1, 1], [2, 1]]           #   at rest at the origin): displacements at DOFs,
    displacement = [1.0, 1.0]         #   at rest; must be an equilibrium (K q = 0, a
                                      #   rigid-body move); coordinates are shifted to it

    [initial_condition]
    impulse_node = 8                  # report node number
    dof = 1                           # 1 force along z, 2/3 torque about x/y
    magnitude = 1.0                   # lbf s
    # instead of impulse_node (they replace it, also a base case's), one of:
    impulse_dof = [11, 3]             # an impulse at any DOF (grid, component), or at
                                      #   several: [[11, 2], [11, 3]], along
    direction = [1.0, 1.0]            #   these weights (default equal), of length magnitude
    modal_displacement = [...]        # a modal state xi(0), xi'(0): one value per
    modal_velocity = [...]            #   computed mode (either may be omitted: zeros)
    field = "initial.csv"             # nodal fields: CSV grid,component,displacement,velocity
                                      #   (relative to the case file)

    [lqr]
    rho = 4.0                         # rho = R w^2 (3.19) for every controlled mode
    structural_damping = 0.05
    horizon = 5.0                     # s, simulated time (samples of dt: the budget)
    dt = 1e-3                         # s, sample time of the simulation; must resolve
                                      # the fastest controlled closed-loop mode,
                                      # |s| dt <= 0.2 (imsc_opt.simulate.check_step)

    [outputs]
    dofs = [[11, 2], [11, 3]]         # output DOFs: peak displacements in lqr's report, the
                                      # outputs of the python-control plant

    [minfuel]
    horizon = 5.0                     # s, common final time T of the minimum-fuel
                                      # designs (minfuel, gap, compare-solvers, report)
                                      # when no --horizon is given; raised to the largest
                                      # modal minimum time if shorter; 0 (the default) =
                                      # the largest modal minimum time

Every key is used: ``structure``, ``modes`` and ``initial_condition`` by every command
(``modes`` prints them), ``actuators`` by ``actuators``, ``minfuel``, ``gap``,
``compare-solvers``, ``lqr`` and ``report``, ``lqr`` by ``lqr`` and ``sweep lqr_fuel``,
``minfuel.horizon`` by ``minfuel``, ``gap``, ``compare-solvers`` and ``report``, ``checks``
by ``verify``.  A command-line flag overrides a case's value only when it is given.

A case may start from another, ``base = "beam"`` (a packaged case) or ``base =
"other.toml"`` (relative to the file): the file's keys override the base's, table by table,
except ``name`` and ``description``, which every file gives itself; the base's relative
paths stay relative to the base's folder.

The sizes a case asks for are checked against the resource budget (:mod:`imsc_opt.budget`)
when it is loaded: the lattice's DOF count and its modal analysis, and the LQR horizon's
simulation samples.

    [checks]
    run = ["structure", "modal", "actuators", "lqr"]   # check groups; default: all
    [checks.tolerances]               # overrides, by check name
    "lqr.table_6_1" = 1e-5
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import tomllib
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from imsc_opt.errors import InputError
from imsc_opt.files import check_input_file


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class BeamModel(_Strict):
    width: float = Field(2.0, gt=0)
    thickness: float = Field(0.25, gt=0)
    E: float = Field(10.0e6, gt=0)
    nu: float = Field(0.3, gt=-1, lt=0.5)
    density: float = Field(9.93e-2, gt=0)
    torsion_factor: float = Field(0.3, gt=0)


class BlockModel(_Strict):
    size: float = Field(2.0, ge=0)
    mass: float | None = Field(None, ge=0)
    inertia_x: float | None = Field(None, ge=0)
    inertia_y: float | None = Field(None, ge=0)


class CableModel(_Strict):
    length: float = Field(20.0, gt=0)
    diameter: float = Field(0.0442, gt=0)
    density: float = Field(28.75e-2, ge=0)
    members_per_branch: int = Field(1, ge=1)
    elements_per_member: int = Field(1, ge=1)
    attach_nodes: list[int] | None = None
    pretension: float = Field(0.0, ge=0)


class StructureModel(_Strict):
    kind: Literal["lattice", "file", "modal"] = "lattice"
    path: str | None = None
    configuration: Literal["cable", "free"] = "cable"
    n_a: int = Field(4, ge=1)
    n_b: int = Field(2, ge=1)
    elements_per_member: int = Field(1, ge=1)
    member_length: float = Field(12.0, gt=0)
    shear_model: Literal["timoshenko", "report", "euler"] = "timoshenko"
    rotary_inertia: bool = True
    torsional_inertia: bool = True
    density_is_weight: bool = True
    gravity: float = Field(386.09, gt=0)
    beam: BeamModel = BeamModel()
    block: BlockModel = BlockModel()
    cable: CableModel = CableModel()


class ModesModel(_Strict):
    computed: int = Field(12, ge=1)
    controlled: int = Field(6, ge=1)


DofPair = tuple[int, int]


class ActuatorsModel(_Strict):
    set: str = ""
    dofs: list[DofPair] = Field(default_factory=list)
    bounds: list[float] = Field(default_factory=lambda: [100.0])
    coupled_only: bool = False

    @field_validator("bounds")
    @classmethod
    def _positive(cls, v):
        if not v or any(not (b > 0 and b < float("inf")) for b in v):
            raise ValueError("positive finite actuator bounds")
        return v


class TargetModel(_Strict):
    dofs: list[DofPair] = Field(min_length=1)
    displacement: list[float] = Field(min_length=1)


class InitialModel(_Strict):
    impulse_node: int | None = 8
    dof: Literal[1, 2, 3] = 1
    magnitude: float = 1.0
    impulse_dof: DofPair | list[DofPair] | None = None
    direction: list[float] | None = None
    modal_displacement: list[float] | None = None
    modal_velocity: list[float] | None = None
    field: str | None = None


class OutputsModel(_Strict):
    dofs: list[DofPair] = Field(default_factory=list)


class LqrModel(_Strict):
    rho: float = Field(4.0, gt=0)
    structural_damping: float = Field(0.05, ge=0, lt=1)
    horizon: float = Field(5.0, gt=0)
    dt: float = Field(1e-3, gt=0)


class MinfuelModel(_Strict):
    horizon: float = Field(0.0, ge=0)


CHECK_GROUPS = ("structure", "modal", "actuators", "lqr", "minfuel", "transcription", "gap",
                "anatomy", "sensitivity", "robust")


class ChecksModel(_Strict):
    run: list[Literal[CHECK_GROUPS]] | None = None  # type: ignore[valid-type]
    tolerances: dict[str, float] = Field(default_factory=dict)


class CaseModel(_Strict):
    name: str = Field(min_length=1)
    description: str = ""
    structure: StructureModel = StructureModel()
    modes: ModesModel = ModesModel()
    actuators: ActuatorsModel = ActuatorsModel()
    initial_condition: InitialModel = InitialModel()
    target: TargetModel | None = None
    lqr: LqrModel = LqrModel()
    minfuel: MinfuelModel = MinfuelModel()
    outputs: OutputsModel = OutputsModel()
    checks: ChecksModel = ChecksModel()


def _first_error(exc: ValidationError, source: str) -> InputError:
    err = exc.errors()[0]
    key = ".".join(str(p) for p in err["loc"]) or "(top level)"
    kind = err["type"]
    if kind == "extra_forbidden":
        return InputError(f"{source}: key '{key}'", "no such key (see the schema in "
                          "imsc_opt/case_file.py or the user guide's case files page)",
                          err.get("input"))
    if kind == "missing":
        return InputError(f"{source}: key '{key}'", "a value (the key is required)")
    msg = err["msg"].removeprefix("Value error, ")
    return InputError(f"{source}: key '{key}'", f"a valid value ({msg})", err.get("input"))


def parse_case(data: dict, source: str = "case", base_dir: Path | None = None):
    """Validate a case dictionary (as parsed from TOML) and build a :class:`Case`."""
    from dataclasses import replace

    from imsc_opt.actuators import parse_actuators
    from imsc_opt.case import Case
    from imsc_opt.structure.lattice import BeamSection, CableParams, LatticeParams, RigidBlock

    try:
        m = CaseModel.model_validate(data)
    except ValidationError as exc:
        raise _first_error(exc, source) from None
    st = m.structure
    lattice = model_file = modal_file = None
    n_dof = m.modes.computed  # a model file's DOF are checked when it is read
    if st.kind in ("file", "modal"):
        if not st.path:
            raise InputError(f"{source}: key 'structure.path'", f"the {st.kind} file of a "
                             f"structure of kind '{st.kind}'")
        path = _resolve(st.path, base_dir)
        if st.kind == "file":
            model_file = path
        else:
            from imsc_opt.modal_data import SUFFIXES

            if Path(path).suffix.lower() not in SUFFIXES:
                raise InputError(f"{source}: key 'structure.path'", "a modal file (.op2, "
                                 ".npz or .csv)", st.path)
            modal_file = path
    else:
        block = RigidBlock(size=st.block.size)
        block = replace(block, **{k: v for k, v in st.block.model_dump().items()
                                  if v is not None})
        lattice = LatticeParams(
            n_a=st.n_a, n_b=st.n_b, elements_per_member=st.elements_per_member,
            member_length=st.member_length, beam=BeamSection(**st.beam.model_dump()),
            block=block,
            cable=CableParams(**{**st.cable.model_dump(), "attach_nodes": (
                tuple(st.cable.attach_nodes) if st.cable.attach_nodes else None)}),
            configuration=st.configuration, gravity=st.gravity, shear_model=st.shear_model,
            rotary_inertia=st.rotary_inertia, torsional_inertia=st.torsional_inertia,
            density_is_weight=st.density_is_weight)
        try:
            lattice.validate()
        except InputError as exc:
            raise InputError(f"{source}: key 'structure.{exc.name}'", exc.expected,
                             exc.got) from None
        n_dof = _check_lattice_budget(lattice, m.modes.computed, source)
        if m.modes.computed > n_dof:  # a model file's DOF are checked when it is read
            raise InputError(f"{source}: key 'modes.computed'", f"at most the lattice's "
                             f"{n_dof} DOF (one mode per DOF)", m.modes.computed)
    acts = parse_actuators(m.actuators.set, f"{source}: key 'actuators.set'") \
        if m.actuators.set.strip() else ()
    act_dofs = _dof_pairs(m.actuators.dofs, st.kind, f"{source}: key 'actuators.dofs'")
    if acts and act_dofs:
        raise InputError(f"{source}: key 'actuators'", "either set (i, j, k) or dofs "
                         "(grid, component), not both")
    if st.kind == "modal" and acts:
        raise InputError(f"{source}: key 'actuators.set'", "actuators by dofs = [[grid, "
                         "component], ...] for a modal structure (no lattice grid)")
    n_act = len(acts) or len(act_dofs)
    init = _initial_condition(m, source, base_dir)
    outputs = _dof_pairs(m.outputs.dofs, st.kind, f"{source}: key 'outputs.dofs'")
    if m.modes.controlled > m.modes.computed:
        raise InputError(f"{source}: key 'modes.controlled'",
                         f"at most modes.computed = {m.modes.computed}", m.modes.controlled)
    if m.actuators.coupled_only:
        if not 0 < n_act < m.modes.controlled:
            raise InputError(f"{source}: key 'actuators.coupled_only'", "fewer actuators "
                             f"than the {m.modes.controlled} controlled modes (otherwise "
                             "leave it false: IMSC applies)", f"{n_act} actuators")
    elif n_act and n_act != m.modes.controlled:
        raise InputError(f"{source}: key 'actuators.{'set' if acts else 'dofs'}'",
                         f"{m.modes.controlled} actuators, one per controlled mode (IMSC; "
                         "coupled_only = true for fewer)", f"{n_act} actuators")
    target = None
    if m.target is not None:
        tdofs = _dof_pairs(m.target.dofs, st.kind, f"{source}: key 'target.dofs'")
        if len(m.target.displacement) != len(tdofs):
            raise InputError(f"{source}: key 'target.displacement'", f"{len(tdofs)} "
                             "values, one per target DOF", len(m.target.displacement))
        target = (tdofs, tuple(float(v) for v in m.target.displacement))
    _check_simulation_budget(m, min(m.modes.computed, n_dof), source)
    bounds = tuple(m.actuators.bounds)
    if len(bounds) not in (1, max(n_act, 1)):
        raise InputError(f"{source}: key 'actuators.bounds'",
                         f"one bound or one per actuator ({n_act})", len(bounds))
    return Case(
        name=m.name, description=m.description, lattice=lattice, model_file=model_file,
        modal_file=modal_file, n_modes=m.modes.computed, controlled_modes=m.modes.controlled,
        actuators=acts, actuator_dofs=act_dofs, impulse_dof=m.initial_condition.dof,
        impulse_magnitude=m.initial_condition.magnitude, lqr_rho=m.lqr.rho,
        structural_damping=m.lqr.structural_damping, horizon=m.lqr.horizon,
        lqr_dt=m.lqr.dt, output_dofs=outputs, **init,
        actuator_bounds=bounds, coupled_only=m.actuators.coupled_only, target=target,
        minfuel_horizon=m.minfuel.horizon,
        check_groups=tuple(m.checks.run) if m.checks.run else None,
        tolerances=dict(m.checks.tolerances))


def _resolve(path: str, base_dir: Path | None) -> str:
    p = Path(path)
    return str(p if p.is_absolute() or base_dir is None else base_dir / p)


def _dof_pairs(pairs, kind: str, name: str) -> tuple:
    """Validated ``(grid, component)`` pairs: components 1-6 (0 for a scalar point) in a
    modal file, DOF types 1-3 in a lattice or model file; no DOF twice."""
    top = 6 if kind == "modal" else 3
    low = 0 if kind == "modal" else 1
    for g, k in pairs:
        if not low <= k <= top:
            raise InputError(name, f"(grid, component) pairs with component {low}-{top}"
                             + (" (Nastran: 1-3 T1-T3, 4-6 R1-R3)" if kind == "modal"
                                else " (DOF type: 1 w, 2 theta_x, 3 theta_y)"), [g, k])
    out = tuple((int(g), int(k)) for g, k in pairs)
    if len(set(out)) != len(out):
        raise InputError(name, "each DOF once", [list(p) for p in out])
    return out


def _initial_condition(m: CaseModel, source: str, base_dir: Path | None) -> dict:
    """The case's initial condition: exactly one of an impulse at a node, an impulse at a
    DOF, a modal state, or nodal fields."""
    ic = m.initial_condition
    given = [k for k in ("impulse_dof", "field") if getattr(ic, k) is not None]
    if ic.modal_displacement is not None or ic.modal_velocity is not None:
        given.append("modal_displacement/modal_velocity")
    if len(given) > 1:  # any one of them replaces impulse_node (also a base case's)
        raise InputError(f"{source}: key 'initial_condition'", "one initial condition "
                         "(impulse_dof, modal_displacement/modal_velocity or field; any "
                         "of them replaces impulse_node)", ", ".join(given))
    out = {"impulse_node": None, "impulse_at": None, "impulse_direction": None,
           "initial_modal": None, "initial_field": None}
    if ic.direction is not None and ic.impulse_dof is None:
        raise InputError(f"{source}: key 'initial_condition.direction'", "an impulse_dof "
                         "to go with it")
    if ic.impulse_dof is not None:
        pairs = [ic.impulse_dof] if isinstance(ic.impulse_dof, tuple) else ic.impulse_dof
        out["impulse_at"] = _dof_pairs(pairs, m.structure.kind,
                                       f"{source}: key 'initial_condition.impulse_dof'")
        w = np.ones(len(pairs)) if ic.direction is None else np.asarray(ic.direction, float)
        if w.shape != (len(pairs),) or not np.linalg.norm(w) > 0:
            raise InputError(f"{source}: key 'initial_condition.direction'", f"{len(pairs)} "
                             "weights, one per impulse DOF, not all zero", ic.direction)
        out["impulse_direction"] = tuple(float(x) for x in w / np.linalg.norm(w))
    elif ic.field is not None:
        out["initial_field"] = _resolve(ic.field, base_dir)
    elif ic.modal_displacement is not None or ic.modal_velocity is not None:
        n = m.modes.computed
        vecs = []
        for key in ("modal_displacement", "modal_velocity"):
            v = getattr(ic, key)
            v = [0.0] * n if v is None else v
            if len(v) != n:
                raise InputError(f"{source}: key 'initial_condition.{key}'", f"one value "
                                 f"per computed mode (modes.computed = {n})", len(v))
            vecs.append(tuple(v))
        out["initial_modal"] = tuple(vecs)
    elif m.structure.kind == "modal":
        if "impulse_node" in ic.model_fields_set and ic.impulse_node is not None:
            raise InputError(f"{source}: key 'initial_condition.impulse_node'", "an "
                             "impulse_dof = [grid, component] for a modal structure")
    else:
        out["impulse_node"] = ic.impulse_node
    return out


def _check_lattice_budget(lattice, n_modes: int, source: str) -> int:
    """Refuse a lattice too large for the resource budget before it is built; return its
    DOF count."""
    from imsc_opt import budget
    from imsc_opt.modal import DENSE_LIMIT

    n = budget.lattice_dof(lattice)
    what = (f"n_a = {lattice.n_a}, n_b = {lattice.n_b}, elements_per_member = "
            f"{lattice.elements_per_member}")
    name = f"{source}: key 'structure'"
    budget.check_count(name, n, "DOF", what)
    what += f": {n:,} DOF"
    dense = n <= DENSE_LIMIT or n_modes > n // 2  # modal_analysis's choice of eigensolver
    budget.check_size(name, budget.modal_bytes(n, min(n_modes, n), dense),
                      f"{what}, {n_modes} modes")
    return n


def _check_simulation_budget(m: CaseModel, n_modes: int, source: str) -> None:
    """Refuse an LQR horizon whose simulation (step ``lqr.dt``, ``n_modes`` modes) is too
    long."""
    from imsc_opt import budget

    samples = m.lqr.horizon / m.lqr.dt + 1
    budget.check_size(f"{source}: key 'lqr.horizon'",
                      budget.simulation_bytes(samples, n_modes, m.modes.controlled),
                      f"{samples:,.0f} samples of {m.lqr.dt:g} s", m.lqr.horizon)


def packaged_case_path(name: str) -> Path:
    """Path of a packaged case file (``imsc_opt/data/cases/NAME.toml``)."""
    from importlib import resources

    return Path(str(resources.files("imsc_opt.data").joinpath("cases", f"{name}.toml")))


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_toml(path: Path) -> dict:
    """The TOML table of a case file; every file problem is one InputError naming it."""
    check_input_file(path, "case file")  # not a FIFO or a device: the read would block
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(str(path), "a readable case file", exc.strerror or str(exc)) \
            from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(str(path), "a UTF-8 TOML text file",
                         f"byte 0x{raw[exc.start]:02x} at offset {exc.start}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(str(path), f"valid TOML ({exc})") from None


#: keys holding file paths, which a file resolves relative to its own folder
_PATH_KEYS = (("structure", "path"), ("initial_condition", "field"))
#: keys a case does not inherit: they say which case it is (a case without its own
#: ``name`` would run, and be reported, under its base's)
_OWN_KEYS = ("name", "description")


def _anchor_paths(data: dict, folder: Path) -> dict:
    """``data`` with its relative path keys (:data:`_PATH_KEYS`) made relative to
    ``folder``, the folder of the file that wrote them."""
    out = dict(data)
    for table, key in _PATH_KEYS:
        sub = out.get(table)
        if isinstance(sub, dict) and isinstance(sub.get(key), str) and sub[key].strip() \
                and not Path(sub[key]).is_absolute():
            out[table] = {**sub, key: str(folder / sub[key])}
    return out


def read_case_data(path, _seen: tuple = ()) -> dict:
    """Parse a case file into a dict, resolving ``base = "NAME-or-path"`` inheritance
    (the file's keys override its base's, table by table).

    A base's relative paths (``structure.path``, ``initial_condition.field``) stay
    relative to the base's folder; the file's own, to the file's.  ``name`` and
    ``description`` are not inherited: every case file names itself."""
    path = Path(path)
    data = _read_toml(path)
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str) or not base.strip():
        raise InputError(f"{path.name}: key 'base'", "a packaged case name or a path", base)
    bpath = packaged_case_path(base)
    if not bpath.exists():
        bpath = Path(base) if Path(base).is_absolute() else path.parent / base
        if bpath.suffix.lower() != ".toml" or bpath.is_dir():
            from imsc_opt.case import PACKAGED_NAMES

            raise InputError(f"{path.name}: key 'base'", "a packaged case name ("
                             f"{', '.join(PACKAGED_NAMES)}) or the path of a .toml case "
                             "file", base)
        if not bpath.is_file():
            raise InputError(f"{path.name}: key 'base'", "an existing case file "
                             f"(relative to {path.parent})", base)
    if bpath.resolve() in _seen:
        raise InputError(f"{path.name}: key 'base'", "no circular inheritance", base)
    inherited = _anchor_paths(read_case_data(bpath, _seen + (path.resolve(),)),
                              bpath.parent)
    for key in _OWN_KEYS:
        inherited.pop(key, None)
    return _merge(inherited, data)


def load_case_file(path) -> object:
    """Read and validate a TOML case file; returns a :class:`imsc_opt.cases.Case`."""
    path = Path(path)
    return parse_case(read_case_data(path), source=path.name, base_dir=path.parent)
