"""Cases: what a verification, an LQR design or a gap report runs on.

A case names a structure (a packaged lattice, or a user's M/K file), the controlled
modes, the actuators (triple-index notation, Ch. IV) with their bounds, the initial
condition, the LQR design and the checks to run.  Cases are TOML files
(:mod:`imsc_opt.case_file` documents the schema); the packaged ones live in
``imsc_opt/data/cases``: ``ch6`` (the default, the report's Ch. VI example), its three
bound cases ``ch6-m100``, ``ch6-m180``, ``ch6-m200`` (Table 6.2), and ``free`` (the same
lattice free in space, with rigid-body modes), and ``beam`` (a Nastran SOL 103 cantilever
given by its modes: a modal case, :mod:`imsc_opt.modal_data`).

A modal case (``modal_file``) has frequencies and unit-mass mode shapes but no ``M`` and
``K``: the control laws (LQR, minimum fuel, gap) run on it unchanged; what needs the full
structure (FE checks, mode plots) says so (:meth:`Case.structure` raises InputError).
Actuators and disturbances may be given at any DOF as ``(grid ID, component)`` pairs
(Nastran's convention, component 1-6), besides the report's ``(i, j, k)`` for lattices.
"""

from __future__ import annotations

from functools import cache
from os import PathLike, fspath
from pathlib import Path

from imsc_opt.case import DEFAULT_CASE, PACKAGED_NAMES, Case, ModalCaseError
from imsc_opt.errors import InputError

__all__ = ["DEFAULT_CASE", "PACKAGED_NAMES", "Case", "ModalCaseError", "load_case",
           "parse_dofs", "with_dofs"]

#: what a case argument may be (the resolver's error message)
_FORMS = (f"a packaged case ({', '.join(PACKAGED_NAMES)}), a Case, a .toml case file or "
          "a .npz/.mat/.mtx model file")


@cache
def _packaged(name: str) -> Case:
    from imsc_opt.case_file import load_case_file, packaged_case_path

    return load_case_file(packaged_case_path(name))


def load_case(spec: Case | str | PathLike | None = None) -> Case:
    """Return a case: a packaged name, a TOML case file, a model file, or a :class:`Case`.

    This is the one resolver behind every public call that takes a case
    (:func:`imsc_opt.control_setup.as_setup` builds on it): ``optimality_gap('ch6')``,
    ``optimality_gap(load_case('free'))`` and ``optimality_gap('my_case.toml')`` are the
    same call.

    Parameters
    ----------
    spec : Case, str or path-like, optional
        A packaged name (``ch6``, ``ch6-m100``, ``ch6-m180``, ``ch6-m200``, ``free``,
        ``beam``), the path of a ``.toml`` case file, the path of a ``.npz``, ``.mat`` or
        ``.mtx`` model (a bare structure: no actuators, no initial condition), or a
        :class:`Case` (returned as it is); default ``ch6``.

    Raises
    ------
    InputError
        Anything else, in one line naming ``CASE`` and what was expected.

    Examples
    --------
    >>> from imsc_opt.cases import load_case
    >>> load_case("ch6").name
    'ch6'
    >>> load_case(load_case("ch6")) is load_case("ch6")
    True
    """
    if spec is None:
        spec = DEFAULT_CASE
    if isinstance(spec, Case):
        return spec
    if isinstance(spec, str) and not spec.strip():  # not the default case: a name was given
        raise InputError("CASE", "a case name or the path of a case or model file (not "
                         "empty; omit CASE for the default case, ch6)", spec)
    if isinstance(spec, PathLike):
        spec = fspath(spec)
    if not isinstance(spec, str):
        raise InputError("CASE", f"a case: {_FORMS}", spec)
    if spec in PACKAGED_NAMES:
        return _packaged(spec)
    path = Path(spec)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        from imsc_opt.case_file import load_case_file

        return load_case_file(path)
    if suffix in (".npz", ".mat", ".mtx"):
        if not path.exists():
            raise InputError("CASE", "an existing model file", spec)
        return Case(name=path.stem, description=f"user model {path}", model_file=str(path),
                    impulse_node=None, actuators=(), n_modes_default=True)
    raise InputError("CASE", _FORMS, spec)


def __getattr__(name: str):
    # the default case's fitted blocks and actuators, read from its case file
    if name == "CH6_BLOCK":
        return _packaged("ch6").lattice.block
    if name == "CH6_ACTUATORS":
        return _packaged("ch6").actuators
    raise AttributeError(name)


def parse_dofs(text: str, name: str) -> tuple:
    """``"g,k;g,k"`` -> ``((g, k), ...)``: DOFs on the command line (InputError naming
    ``name``)."""
    out = []
    for part in str(text).split(";"):
        if not part.strip():
            continue
        bits = part.split(",")
        try:
            if len(bits) != 2:
                raise ValueError
            out.append((int(bits[0]), int(bits[1])))
        except ValueError:
            raise InputError(name, "DOFs 'grid,component' separated by ';' (e.g. "
                             "'6,2;6,3;11,2;11,3')", text) from None
    if not out:
        raise InputError(name, "at least one DOF 'grid,component'", text)
    return tuple(out)


def with_dofs(case: Case, actuator_dofs: str | None = None,
              impulse_dof: str | None = None) -> Case:
    """The case with actuators and/or an impulse at DOFs given on the command line
    (``--actuator-dofs``, ``--impulse-dof``), validated as in a case file: components 1-6
    (0: scalar point) for a modal case, DOF types 1-3 otherwise; one actuator per
    controlled mode; an impulse at several DOFs is split equally among them, of length the
    case's magnitude."""
    from dataclasses import replace

    from imsc_opt.case_file import _dof_pairs

    kind = "modal" if case.is_modal else "lattice"
    changes = {}
    if actuator_dofs is not None:
        acts = _dof_pairs(parse_dofs(actuator_dofs, "--actuator-dofs"), kind,
                          "--actuator-dofs")
        if len(acts) != case.controlled_modes:
            raise InputError("--actuator-dofs", f"{case.controlled_modes} actuators, one per "
                             "controlled mode (IMSC)", len(acts))
        changes.update(actuators=(), actuator_dofs=acts)
    if impulse_dof is not None:
        dofs = _dof_pairs(parse_dofs(impulse_dof, "--impulse-dof"), kind, "--impulse-dof")
        w = 1.0 / len(dofs) ** 0.5
        changes.update(impulse_node=None, initial_modal=None, initial_field=None,
                       impulse_at=dofs, impulse_direction=(w,) * len(dofs))
    return replace(case, **changes) if changes else case
