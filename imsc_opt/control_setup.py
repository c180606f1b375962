"""The control problem of a case: modes, actuators and modal initial state (Ch. II.3).

``ControlSetup`` is the hand-over point between the structure and the control laws: the
computed modes split into the controlled set (the lowest ``c``) and the residual set
(2.70-2.72), the actuator placement ``B`` (4.8), the mode participation matrix
``C = U_C^T B`` (4.9) and the modal initial state.

A modal case (:attr:`imsc_opt.cases.Case.is_modal`) builds the same setup from its modal
file (:mod:`imsc_opt.modal_data`): ``B`` selects the actuated DOFs among the file's rows and
``C = U_C^T B`` needs only the shapes there, so every control law runs unchanged; its
``structure`` is None.  Actuators and disturbances may sit at any DOF ``(grid,
component)``; the initial condition is an impulse (at a node or any DOF), a modal state, or
nodal displacement and velocity fields.
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

import numpy as np

from imsc_opt.cases import Case, load_case
from imsc_opt.errors import InputError
from imsc_opt.modal import (
    ModalModel,
    ModalState,
    _modal_state,
    impulse_state,
    initial_state,
)
from imsc_opt.modal import modal_analysis as structure_modes
from imsc_opt.structure.model import Structure


@dataclass(frozen=True)
class ControlSetup:
    """Everything a control law needs about a case.

    Attributes
    ----------
    case : Case
    structure : Structure or None
        None for a modal case (no ``M`` and ``K``).
    modal : ModalModel
        All computed modes (controlled and residual); for a modal case, the shapes at the
        modal file's DOFs.
    c : int
        Number of controlled modes (= number of actuators in IMSC).
    B : ndarray, shape (n_dof, m)
        Actuator placement matrix (4.8); ``m = c`` except for a coupled-only case
        (:attr:`~imsc_opt.cases.Case.coupled_only`, ``m < c``).
    C : ndarray, shape (c, m)
        Mode participation matrix ``U_C^T B`` (4.9).
    initial : ModalState
        Modal initial state of every computed mode, relative to the case's target when it
        has one (:attr:`~imsc_opt.cases.Case.target`: the coordinates are shifted so that
        the target is the origin).
    modal_data : NastranModes or None
        The modal file's data (grid IDs and components of the rows) of a modal case.
    """

    case: Case
    structure: Structure | None
    modal: ModalModel
    c: int
    B: np.ndarray
    C: np.ndarray
    initial: ModalState
    modal_data: object = None

    @property
    def omega_controlled(self) -> np.ndarray:
        return self.modal.frequencies[: self.c]

    def dof_row(self, grid: int, component: int, name: str = "DOF") -> int:
        """Row of ``modal.shapes`` of DOF ``(grid, component)``: a Nastran grid ID and
        component 1-6 for a modal case, a node number and DOF type 1-3 otherwise."""
        return _dof_row(self.modal_data, self.structure, grid, component, name)


def _dof_row(data, structure, grid: int, component: int, name: str) -> int:
    if data is not None:
        return data.dof_index(int(grid), int(component), name)
    if structure is None or structure.dof_map is None:
        raise InputError(name, "a structure with a DOF map (this model has none)",
                         (grid, component))
    try:
        return structure.dof_map.dof_index(int(grid), int(component))
    except KeyError as exc:
        raise InputError(name, f"a node of the model with a DOF of type {component}",
                         (grid, component)) from exc


#: relative residual above which nodal fields are not a combination of the computed modes
#: (a modal case): the fields and shapes carry ~7 digits (an .op2 stores float32), so a
#: field built from the modes fits to ~1e-7; 1e-6 leaves a factor 10.
FIELD_FIT_RTOL = 1e-6


def _field_state(case: Case, modal: ModalModel, structure, data) -> ModalState:
    """Modal state of nodal displacement and velocity fields (CSV
    ``grid,component,displacement,velocity``): ``xi = U^T M q`` (2.66) with ``M``; for a
    modal case, the least-squares modal coordinates of the fields at their DOFs, refused
    unless they fit (:data:`FIELD_FIT_RTOL`)."""
    from imsc_opt.modal_data import read_field_csv

    dofs, q0, qd0 = read_field_csv(case.initial_field)
    rows = np.array([_dof_row(data, structure, g, k, f"{case.initial_field}: DOF")
                     for g, k in dofs], dtype=int)
    if data is None:
        n = structure.n_dof
        full = np.zeros((2, n))
        full[0, rows], full[1, rows] = q0, qd0
        return initial_state(modal, structure, full[0], full[1])
    U = modal.shapes[rows, :]
    if rows.size < modal.n_modes or np.linalg.matrix_rank(U) < modal.n_modes:
        raise InputError(case.initial_field, f"fields at DOFs where the {modal.n_modes} "
                         "computed mode shapes are independent (a modal case fits modal "
                         "coordinates to them)", f"{rows.size} DOFs")
    xi = []
    for what, q in (("displacement", q0), ("velocity", qd0)):
        x, *_ = np.linalg.lstsq(U, q, rcond=None)
        res = np.linalg.norm(U @ x - q)
        if res > FIELD_FIT_RTOL * max(np.linalg.norm(q), np.finfo(float).tiny):
            raise InputError(case.initial_field, f"a {what} field that is a combination of "
                             f"the {modal.n_modes} computed modes (relative fit residual "
                             f"<= {FIELD_FIT_RTOL:g})",
                             f"{res / np.linalg.norm(q):.3g}")
        xi.append(x)
    return _modal_state(modal, xi[0], xi[1])


def _initial(case: Case, modal: ModalModel, structure, data) -> ModalState:
    """The case's modal initial state (2.66)."""
    n = modal.n_modes
    if case.initial_modal is not None:
        xi0, xid0 = (np.asarray(v, dtype=float) for v in case.initial_modal)
        if xi0.shape != (n,) or xid0.shape != (n,):
            raise InputError("initial_condition.modal_displacement / modal_velocity",
                             f"one value per computed mode ({n})", (xi0.size, xid0.size))
        return _modal_state(modal, xi0, xid0)
    if case.initial_field is not None:
        return _field_state(case, modal, structure, data)
    if case.impulse_at is not None:
        rows = [_dof_row(data, structure, g, k, "initial_condition.impulse_dof")
                for g, k in case.impulse_at]
        w = np.ones(1) if case.impulse_direction is None else \
            np.asarray(case.impulse_direction, float)
        if w.shape != (len(rows),) or not np.all(np.isfinite(w)):
            raise InputError("initial_condition.direction", f"{len(rows)} finite weights",
                             case.impulse_direction)
        if not np.isfinite(case.impulse_magnitude):
            raise InputError("magnitude", "a finite impulse", case.impulse_magnitude)
        # q'(0+) = M^-1 I, I = |I| sum_d w_d e_d, so xi'(0) = |I| sum_d w_d u[d] and
        # xi(0) = 0 (as impulse_state)
        xid0 = case.impulse_magnitude * (w @ modal.shapes[rows, :])
        return _modal_state(modal, np.zeros(n), xid0)
    if case.impulse_node is None or structure is None:
        raise InputError("CASE", "an initial condition (an impulse, a modal state or "
                         "nodal fields)", case.name)
    return impulse_state(modal, structure, case.impulse_node, case.impulse_dof,
                         case.impulse_magnitude)


def _case_modes(case: Case, structure=None, modal=None, n_modes: int | None = None):
    """``(structure, modal, modal data)`` of a case: the structure's computed modes
    (``n_modes``, default the case's), or a modal case's modes read from its file
    (structure None)."""
    data = None
    if case.is_modal:
        from imsc_opt.modal_data import load_modal_data, modal_model

        data = load_modal_data(case.modal_file)
        structure = None
        modal = modal or modal_model(data, case.n_modes if n_modes is None else n_modes)
    else:
        structure = structure or case.structure()
        if modal is None:
            n = case.computed_modes(structure.n_dof) if n_modes is None else n_modes
            modal = structure_modes(structure, n)
    return structure, modal, data


def modal_analysis(source: Structure | Case | str | PathLike, n_modes: int | None = None,
                   **options) -> ModalModel:
    """The undamped modes (frequencies, mass-normalised shapes; report 2.8-2.12) of a
    structure or of a case.

    Parameters
    ----------
    source : Structure, Case, str or path-like
        A :class:`~imsc_opt.structure.model.Structure`
        (:func:`imsc_opt.modal.modal_analysis`, the eigensolver), or a case in any form
        :func:`~imsc_opt.cases.load_case` accepts (``"ch6"``, a :class:`Case`, the path
        of a case file): its modes as :func:`control_setup` computes them, from its
        structure, or read from its modal file for a modal case (``"beam"``).
    n_modes : int, optional
        Modes to compute: default 12 for a structure, the case's ``modes.computed``
        for a case.
    **options
        ``method``, ``rigid_tol``, ``cluster_tol`` of
        :func:`imsc_opt.modal.modal_analysis` (a structure only).

    Raises
    ------
    InputError
        ``source`` is neither a structure nor a case (one line naming ``CASE``), or
        ``options`` are given for a modal case (its modes are read, not computed).

    Examples
    --------
    >>> import imsc_opt
    >>> imsc_opt.modal_analysis("ch6")  # doctest: +ELLIPSIS
    ModalModel(n_modes=12, frequencies=[2.078, 3.83, 4.922, ... (12)] rad/s, n_rigid=0, ...)
    """
    if isinstance(source, Structure):
        return structure_modes(source, 12 if n_modes is None else n_modes, **options)
    case = load_case(source)
    if options and case.is_modal:
        raise InputError("options", f"none for modal case '{case.name}' (its modes are read "
                         "from its modal file, not computed)", sorted(options))
    if options:
        structure = case.structure()
        n = case.computed_modes(structure.n_dof) if n_modes is None else n_modes
        return structure_modes(structure, n, **options)
    return _case_modes(case, n_modes=n_modes)[1]


def as_setup(setup: ControlSetup | Case | str | PathLike | None) -> ControlSetup:
    """A :class:`ControlSetup` as it is, else the control setup of the case
    (:func:`control_setup`, through :func:`~imsc_opt.cases.load_case`): the resolver of
    the public calls that take a setup (:func:`imsc_opt.export_control.modal_plant`,
    :func:`imsc_opt.anatomy.ladder.gap_anatomy`)."""
    return setup if isinstance(setup, ControlSetup) else control_setup(setup)


def actuator_bounds(setup: ControlSetup, bound=None) -> np.ndarray:
    """The actuator bounds ``M_i`` (5.4) of a setup, shape ``(c,)``: the case's, or
    ``bound`` (one value for every actuator, or one per actuator).

    Raises
    ------
    InputError
        ``bound`` is not one positive finite value or ``c`` of them (naming ``bound``).
    """
    expected = f"one positive bound or {setup.c} (one per actuator)"
    try:
        M = np.asarray(setup.case.bounds(setup.c) if bound is None else bound, float)
    except (TypeError, ValueError):
        raise InputError("bound", expected, bound) from None
    M = np.broadcast_to(M, (setup.c,)).copy() if M.ndim == 0 or M.size == 1 else M
    if M.shape != (setup.c,) or np.any(~np.isfinite(M)) or np.any(M <= 0):
        raise InputError("bound", expected, bound)
    return M


#: relative size of ``K q_T`` (to ``||K|| ||q_T||``) below which a target is an
#: equilibrium: a rigid-body displacement, exact in a model's data up to rounding
EQUILIBRIUM_RTOL = 1e-9


def _target_state(case: Case, modal: ModalModel, structure) -> np.ndarray:
    """Modal displacements ``xi_T = U^T M q_T`` (2.66) of the case's target, after checking
    that it is an equilibrium (``K q_T = 0`` within :data:`EQUILIBRIUM_RTOL`) spanned by
    the computed modes."""
    if structure is None:
        raise InputError("target", "a case with mass and stiffness matrices (a target's "
                         "equilibrium is checked with K)", case.name)
    dofs, values = case.target
    q = np.zeros(structure.n_dof)
    for (g, k), v in zip(dofs, values, strict=True):
        q[_dof_row(None, structure, g, k, "target.dofs")] = v
    nq = np.linalg.norm(q)
    if not nq > 0 or not np.all(np.isfinite(q)):
        raise InputError("target.displacement", "finite displacements, not all zero",
                         list(values))
    K = structure.K
    Kq = np.linalg.norm(K @ q)
    Knorm = abs(K).sum(axis=0).max()
    if Kq > EQUILIBRIUM_RTOL * Knorm * nq:
        raise InputError("target", "an equilibrium at rest (K q = 0: a rigid-body "
                         "displacement of the structure)",
                         f"|K q| / (|K| |q|) = {Kq / (Knorm * nq):.3g}")
    xi = modal.shapes.T @ (structure.M @ q)
    miss = np.linalg.norm(modal.shapes @ xi - q)
    if miss > EQUILIBRIUM_RTOL * 1e3 * nq:
        raise InputError("target", "a displacement spanned by the computed modes "
                         "(modes.computed)", f"relative residual {miss / nq:.3g}")
    return xi


def control_setup(case: Case | str | None = None, structure: Structure | None = None,
                  modal: ModalModel | None = None, imsc: bool = True) -> ControlSetup:
    """Build the control setup of a case (default: the Ch. VI case).

    ``structure`` and ``modal`` may be passed when already computed for this case.
    ``imsc=False`` accepts a coupled-only case (fewer actuators than controlled modes,
    :attr:`~imsc_opt.cases.Case.coupled_only`): its ``C`` is ``c x m`` and only the
    coupled problem (:func:`imsc_opt.optimum.entry.global_problem`) uses it.

    Raises
    ------
    ImscNotApplicable
        A coupled-only case asked for IMSC (``imsc=True``): one line saying so.
    InputError
        Any other inconsistency of the case (actuator count, a singular ``C``, a target
        that is no equilibrium).
    """
    from imsc_opt.actuators import (
        analyse_actuators,
        format_actuators,
        numerical_rank,
        placement_matrix,
    )
    from imsc_opt.case import ImscNotApplicable

    case = load_case(case)
    if not case.is_modal:   # refused before the modal analysis
        structure = structure or case.structure()
        if structure.dof_map is None or not (case.actuators or case.actuator_dofs):
            raise InputError("CASE", "a case with a DOF map and an actuator set", case.name)
    structure, modal, data = _case_modes(case, structure, modal)
    if case.is_modal and not case.actuator_dofs:
        raise InputError("CASE", "a modal case with actuators at DOFs (actuators.dofs)",
                         case.name)
    c = case.controlled_modes
    if c > modal.n_modes:
        raise InputError("modes.controlled", f"at most the {modal.n_modes} computed modes", c)
    coupled = case.coupled_only and case.n_actuators < c
    if coupled and imsc:
        raise ImscNotApplicable(case.name, case.n_actuators, c)
    if case.n_actuators != c and not coupled:
        raise InputError("actuators", f"{c} actuators, one per controlled mode (IMSC)",
                         case.n_actuators)
    if case.actuator_dofs:
        rows = [_dof_row(data, structure, g, k, "actuators.dofs") for g, k in case.actuator_dofs]
        B = np.zeros((modal.shapes.shape[0], len(rows)))
        B[rows, np.arange(len(rows))] = 1.0
        C = modal.shapes[:, :c].T @ B
        rank = numerical_rank(C)
        if rank < c and not coupled:
            raise InputError("actuators", "a set whose mode participation matrix U_C^T B "
                             "(4.9) is regular, as IMSC inverts it (2.75)",
                             f"DOFs {list(case.actuator_dofs)}: rank {rank} of {c}")
    elif coupled:
        B = placement_matrix(structure.dof_map, case.actuators)
        C = modal.shapes[:, :c].T @ B
    else:
        B = placement_matrix(structure.dof_map, case.actuators)
        C = modal.shapes[:, :c].T @ B
        check = analyse_actuators(modal, structure.dof_map, case.actuators, c)
        if check.singular:
            raise InputError("actuators", "a set whose mode participation matrix U_C^T B "
                             "(4.9) is regular, as IMSC inverts it (2.75)",
                             f"{format_actuators(case.actuators)}: rank {check.rank} of {c}")
    initial = _initial(case, modal, structure, data)
    if case.target is not None:
        initial = _modal_state(modal, initial.displacement
                               - _target_state(case, modal, structure), initial.velocity)
    return ControlSetup(case=case, structure=structure, modal=modal, c=c, B=B, C=C,
                        initial=initial, modal_data=data)
