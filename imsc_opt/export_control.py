"""python-control export: the modal plant and the IMSC LQR controller as ``StateSpace``.

The plant of a case (:class:`~imsc_opt.control_setup.ControlSetup`) in modal coordinates
(2.69-2.72): the state ``x = [xi_1..xi_n, xi_1'..xi_n']`` of the controlled and residual
modes, the actuator forces ``F`` as inputs,

    xi'' + 2 zeta_s W xi' + W^2 xi = U^T B F,

so ``A = [[0, I], [-W^2, -2 zeta_s W]]`` and ``B = [[0], [U^T B]]`` (its first ``c`` rows
are ``C = U_C^T B``, 4.9).  Outputs: the displacements ``q_d = U[d, :] xi`` at the chosen
DOFs, then the modal state ``x`` itself (which the controller reads).

The IMSC controller (3.12, 2.75): ``N_C = -(G_p xi_C + G_v xi_C')`` on each controlled
mode, ``F = C^-1 N_C``, i.e. the static gain ``F = -K x`` with
``K = C^-1 [diag(G_p) 0 | diag(G_v) 0]``; exported as a ``StateSpace`` with no states and
``D = -K`` from the plant's outputs, so that ``control.feedback(plant, controller, sign=1)``
is the closed loop.  :func:`lqr_weights` gives the weights under which ``control.lqr`` on the
controlled-mode plant returns that ``K``: ``Q = blkdiag(diag(Q11), diag(Q22))`` and, since
``N_C = C F``, ``R_F = C^T diag(R) C``.

The gains (3.11) are the LQR of the *undamped* controlled modes: structural damping is the
plant's own (Table 6.1 adds it to the control damping afterwards).  The controlled-mode
plant, the plant the LQR is designed on, is therefore undamped by default whatever the
case's damping; on a damped one the Riccati solution has another velocity gain (5.6 % off
on ch6 and 6.2 % on the free lattice, ``zeta_s = 0.05``), and :func:`lqr_weights` given
that plant refuses it.  The plant of all modes (``modes="all"``, the closed loop) carries
the case's damping, as :func:`imsc_opt.simulate.simulate_imsc` does.
"""

from __future__ import annotations

from os import PathLike

import numpy as np

from imsc_opt.cases import Case
from imsc_opt.control_setup import ControlSetup, as_setup
from imsc_opt.errors import InputError
from imsc_opt.lqr import ModalLQR
from imsc_opt.nastran import COMPONENT_NAMES


def _dof_label(setup: ControlSetup, g: int, k: int) -> str:
    comp = COMPONENT_NAMES.get(k, str(k)) if setup.modal_data is not None else f"dof{k}"
    return f"{g}{comp}"


def _modal_matrices(setup: ControlSetup, n: int, structural_damping: float):
    w = setup.modal.frequencies[:n]
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -np.diag(w**2)
    A[n:, n:] = -np.diag(2 * structural_damping * w)
    Bm = np.zeros((2 * n, setup.c))
    Bm[n:] = setup.modal.shapes[:, :n].T @ setup.B
    return A, Bm


def modal_plant(setup: ControlSetup | Case | str | PathLike, output_dofs=None, modes: str = "all",
                structural_damping: float | None = None):
    """The modal plant as a ``control.StateSpace`` (module docstring).

    Parameters
    ----------
    setup : ControlSetup, Case, str or path-like
        A control setup, or a case in any form :func:`~imsc_opt.cases.load_case` accepts
        (``modal_plant("ch6")``; :func:`~imsc_opt.control_setup.as_setup`).
    output_dofs : sequence of (grid, component), optional
        Displacement outputs; default the case's ``output_dofs``.
    modes : {"all", "controlled"}
        Controlled and residual modes (the structure IMSC acts on), or the controlled
        modes only (the plant the modal LQR is designed on).
    structural_damping : float, optional
        Damping ratio of every mode; default the case's for ``"all"``, 0 for
        ``"controlled"`` (the design plant: see the module docstring).
    """
    import control

    setup = as_setup(setup)
    if modes not in ("all", "controlled"):
        raise InputError("modes", "'all' or 'controlled'", modes)
    n = setup.modal.n_modes if modes == "all" else setup.c
    if structural_damping is not None:
        zeta = structural_damping
    else:
        zeta = setup.case.structural_damping if modes == "all" else 0.0
    if not 0 <= zeta < 1:
        raise InputError("structural_damping", "a damping ratio in [0, 1)", zeta)
    dofs = tuple(setup.case.output_dofs if output_dofs is None else output_dofs)
    rows = [setup.dof_row(g, k, "outputs.dofs") for g, k in dofs]
    A, Bm = _modal_matrices(setup, n, zeta)
    Cy = np.zeros((len(rows), 2 * n))
    Cy[:, :n] = setup.modal.shapes[rows, :n]
    Cm = np.vstack([Cy, np.eye(2 * n)])
    states = [f"xi{r + 1}" for r in range(n)] + [f"xi{r + 1}_dot" for r in range(n)]
    acts = setup.case.actuator_dofs or [(i, j, k) for i, j, k in setup.case.actuators]
    inputs = [f"F{a}".replace(" ", "") for a in acts]
    outputs = [f"q_{_dof_label(setup, g, k)}" for g, k in dofs] + states
    return control.ss(A, Bm, Cm, np.zeros((Cm.shape[0], setup.c)), states=states,
                      inputs=inputs, outputs=outputs, name=f"{setup.case.name}_plant")


def imsc_gain(setup: ControlSetup, design: ModalLQR, n: int | None = None) -> np.ndarray:
    """``K`` of ``F = -K x`` (shape ``(c, 2 n)``) for the modal state of ``n`` modes (default
    all computed): ``C^-1`` times the modal gains (3.12) on the controlled modes."""
    n = setup.modal.n_modes if n is None else n
    c = setup.c
    if design.n_modes != c:
        raise InputError("design", f"a modal LQR of the {c} controlled modes", design.n_modes)
    G = np.zeros((c, 2 * n))
    G[np.arange(c), np.arange(c)] = design.gain_position
    G[np.arange(c), n + np.arange(c)] = design.gain_velocity
    return np.linalg.solve(setup.C, G)


def imsc_controller(setup: ControlSetup, design: ModalLQR, plant):
    """The IMSC LQR controller as a static ``control.StateSpace`` from the outputs of
    ``plant`` (:func:`modal_plant`) to the actuator forces: ``D = [0, -K]``."""
    import control

    n = plant.nstates // 2
    K = imsc_gain(setup, design, n)
    n_y = plant.noutputs - 2 * n
    D = np.hstack([np.zeros((setup.c, n_y)), -K])
    return control.ss(np.zeros((0, 0)), np.zeros((0, plant.noutputs)),
                      np.zeros((setup.c, 0)), D, inputs=plant.output_labels,
                      outputs=plant.input_labels, name=f"{setup.case.name}_imsc")


def lqr_weights(setup: ControlSetup, design: ModalLQR,
                plant=None) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, R_F)`` on the controlled-mode plant's state and the actuator forces: the IMSC
    modal weights (3.5-3.7) with ``N_C = C F``.

    Parameters
    ----------
    setup : ControlSetup
    design : ModalLQR
    plant : control.StateSpace, optional
        The plant ``control.lqr`` will be given: checked to be the design plant, the
        undamped controlled modes (``modal_plant(setup, modes="controlled")``).

    Raises
    ------
    InputError
        ``plant`` is not the design plant (e.g. damped): ``control.lqr`` on it would not
        return the IMSC gains.
    """
    if plant is not None:
        A, Bm = _modal_matrices(setup, setup.c, 0.0)
        pa, pb = np.asarray(plant.A), np.asarray(plant.B)
        if pa.shape != A.shape or pb.shape != Bm.shape or \
                np.abs(pa - A).max() > 1e-12 * np.abs(A).max() or \
                np.abs(pb - Bm).max() > 1e-12 * np.abs(Bm).max():
            damped = pa.shape == A.shape and np.any(np.diag(pa[setup.c:, setup.c:]) != 0)
            raise InputError("plant", "the undamped controlled-mode plant "
                             "(modal_plant(setup, modes='controlled')), on which control.lqr "
                             "gives the IMSC gains (3.11)", "a damped plant" if damped else
                             f"a plant of {pa.shape[0]} states")
    Q = np.diag(np.concatenate([design.Q11, design.Q22]))
    R = setup.C.T @ np.diag(design.R) @ setup.C
    return Q, 0.5 * (R + R.T)
