"""The control problem of a case: modes, actuators and modal initial state (Ch. II.3).

``ControlSetup`` is the hand-over point between the structure and the control laws: the
computed modes split into the controlled set (the lowest ``c``) and the residual set
(2.70-2.72), the actuator placement ``B`` (4.8), the mode participation matrix
``C = U_C^T B`` (4.9) and the modal initial state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.cases import Case, load_case
from imsc_opt.errors import InputError
from imsc_opt.modal import ModalModel, ModalState, impulse_state, modal_analysis
from imsc_opt.structure.model import Structure


@dataclass(frozen=True)
class ControlSetup:
    """Everything a control law needs about a case.

    Attributes
    ----------
    case : Case
    structure : Structure
    modal : ModalModel
        All computed modes (controlled and residual).
    c : int
        Number of controlled modes (= number of actuators in IMSC).
    B : ndarray, shape (n_dof, c)
        Actuator placement matrix (4.8).
    C : ndarray, shape (c, c)
        Mode participation matrix ``U_C^T B`` (4.9).
    initial : ModalState
        Modal initial state of every computed mode.
    """

    case: Case
    structure: Structure
    modal: ModalModel
    c: int
    B: np.ndarray
    C: np.ndarray
    initial: ModalState

    @property
    def omega_controlled(self) -> np.ndarray:
        return self.modal.frequencies[: self.c]


def control_setup(case: Case | str | None = None, structure: Structure | None = None,
                  modal: ModalModel | None = None) -> ControlSetup:
    """Build the control setup of a case (default: the Ch. VI case).

    ``structure`` and ``modal`` may be passed when already computed for this case.
    """
    from imsc_opt.actuators import analyse_actuators, format_actuators, placement_matrix

    case = case if isinstance(case, Case) else load_case(case)
    structure = structure or case.structure()
    if structure.dof_map is None or not case.actuators:
        raise InputError("CASE", "a case with a DOF map and an actuator set", case.name)
    modal = modal or modal_analysis(structure, min(case.n_modes, structure.n_dof))
    c = case.controlled_modes
    if len(case.actuators) != c:
        raise InputError("actuators", f"{c} actuators, one per controlled mode (IMSC)",
                         len(case.actuators))
    B = placement_matrix(structure.dof_map, case.actuators)
    C = modal.shapes[:, :c].T @ B
    check = analyse_actuators(modal, structure.dof_map, case.actuators, c)
    if check.singular:
        raise InputError("actuators", "a set whose mode participation matrix U_C^T B (4.9) "
                                      "is regular, as IMSC inverts it (2.75)",
                         f"{format_actuators(case.actuators)}: rank {check.rank} of {c}")
    if case.impulse_node is None:
        raise InputError("CASE", "an initial condition (impulse node)", case.name)
    initial = impulse_state(modal, structure, case.impulse_node, case.impulse_dof,
                            case.impulse_magnitude)
    return ControlSetup(case=case, structure=structure, modal=modal, c=c, B=B, C=C,
                        initial=initial)
