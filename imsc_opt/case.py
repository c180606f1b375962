"""The :class:`Case` record: what a verification, an LQR design or a gap report runs on.

:mod:`imsc_opt.case_file` builds it from a TOML case file and :mod:`imsc_opt.cases` loads
it by name or path (and re-exports it); this module holds only the record, below both.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from imsc_opt.errors import InputError
from imsc_opt.structure.lattice import LatticeParams, build_lattice
from imsc_opt.structure.model import Structure

PACKAGED_NAMES = ("ch6", "ch6-m100", "ch6-m180", "ch6-m200", "free", "beam", "two_mass")
DEFAULT_CASE = "ch6"


class ModalCaseError(InputError):
    """What needs ``M`` and ``K`` was asked of a modal case (``verify`` reports its checks
    as not applicable)."""


class ImscNotApplicable(InputError):
    """IMSC was asked of a case with fewer actuators than controlled modes
    (``actuators.coupled_only``): the modal decomposition needs one actuator per mode
    (2.75), the coupled problem (5.1-5.4) does not.  One line naming the case, its
    actuator and mode counts, and the commands that still apply."""

    def __init__(self, case: str, n_actuators: int, c: int, hint: str | None = None):
        super().__init__("CASE", "a case with one actuator per controlled mode")
        hint = hint or (f"its coupled results: imsc-opt gap {case} (the certified optimum "
                        "and the minimum time)")
        self.short = (f"IMSC does not apply ({n_actuators} actuator"
                      f"{'s' if n_actuators != 1 else ''} for {c} controlled modes)")
        self.args = (f"IMSC does not apply to case '{case}': {n_actuators} actuator"
                     f"{'s' if n_actuators != 1 else ''} for {c} controlled modes (IMSC "
                     f"needs one per mode); {hint}",)


@dataclass(frozen=True)
class Case:
    """Everything needed to set up a control problem.

    Attributes
    ----------
    name, description : str
    lattice : LatticeParams or None
        Packaged lattice parameters (None for a loaded model).
    model_file : str or None
        Path of a user model (``.npz``, ``.mat``, ``.mtx``).
    modal_file : str or None
        Path of modal data (``.op2``, ``.npz``, ``.csv``; :mod:`imsc_opt.modal_data`): a
        modal case, without ``M`` and ``K``.
    n_modes : int
        Modes computed; those beyond the controlled ones are the residual modes that the
        simulation drives by spillover (2.76).
    n_modes_default : bool
        True when ``n_modes`` is the toolkit's default rather than asked (a bare model
        file given as ``CASE``): a model with fewer DOF computes all of its modes.  A case
        that asks for more modes than its structure has is refused
        (:meth:`computed_modes`).
    controlled_modes : int
        ``c``, the lowest modes under control (Ch. VI: 6).
    actuators : tuple of (i, j, k)
        Actuator set E (4.6) in triple-index notation.
    actuator_dofs : tuple of (grid, component)
        Actuator set by DOF: Nastran grid ID and component (1-3 forces, 4-6 moments) for a
        modal case, ``(node, DOF type)`` for a lattice or model file; used instead of
        ``actuators`` when given.
    actuator_bounds : tuple of float
        ``M_i`` (lbf), one for all actuators or one each (Table 6.2: 100, 180, 200).
    coupled_only : bool
        Fewer actuators than controlled modes (``actuators.coupled_only``): IMSC does not
        apply (:class:`ImscNotApplicable`); the coupled problem does.
    impulse_node, impulse_dof, impulse_magnitude
        Initial condition: an impulse at a node (Ch. VI: a force impulse at node 8).
    impulse_at : tuple of (grid, component), or None
        Initial condition: an impulse of ``impulse_magnitude`` at any DOFs (instead of
        ``impulse_node``), along ``impulse_direction``.
    impulse_direction : tuple of float or None
        Unit weights of the impulse on the ``impulse_at`` DOFs (None: all on one DOF).
    initial_modal : (tuple, tuple) or None
        Initial condition: the modal state ``(xi(0), xi'(0))``, one value per computed mode.
    initial_field : str or None
        Initial condition: a CSV of nodal fields ``grid,component,displacement,velocity``.
    target : ((grid, component), ...), (float, ...)) or None
        The terminal state, when not the origin: displacements at DOFs, at rest.  It must
        be an equilibrium (``K q_T = 0``: a rigid-body displacement), checked by
        :func:`imsc_opt.control_setup.control_setup`, which shifts the coordinates so that
        the target is the origin.
    lqr_rho, structural_damping
        LQR design ``rho = R w^2`` of every controlled mode and the structural damping
        ratio (Ch. VI: 4 and 0.05).
    horizon : float
        Simulated time of the LQR design (s); Figs. 6.5-6.8 show 5 s.
    lqr_dt : float
        Sample time of the LQR simulation (s; 1 ms for Ch. VI).  The propagation is exact
        (matrix exponential); the fuel integral's Hermite error is O(dt^4 w^4), so a step
        that does not resolve the fastest controlled closed-loop mode (``|s| dt > 0.2``)
        is refused (:func:`imsc_opt.simulate.check_step`).
    minfuel_horizon : float
        Common final time ``T`` of the case's minimum-fuel designs (s), used when no
        horizon is given (``design_case(horizon="case")``: ``minfuel``, ``gap``,
        ``compare-solvers``, ``report``); raised to the largest modal minimum time if
        shorter, 0 = the largest modal minimum time.
    response_nodes : tuple of int
        Nodes whose displacement is shown (Fig. 6.5: 1, 3, 8, 14).
    output_dofs : tuple of (grid, component)
        DOFs whose displacements are the outputs of the exported plant
        (:mod:`imsc_opt.export_control`).
    check_groups : tuple of str or None
        Groups of checks ``imsc-opt verify`` runs (None: all).
    tolerances : dict
        Tolerance overrides by check name.
    """

    name: str
    description: str
    lattice: LatticeParams | None = None
    model_file: str | None = None
    modal_file: str | None = None
    n_modes: int = 12
    n_modes_default: bool = False
    controlled_modes: int = 6
    actuators: tuple = ()
    actuator_dofs: tuple = ()
    actuator_bounds: tuple = (100.0,)
    impulse_node: int | None = 8
    impulse_dof: int = 1
    impulse_magnitude: float = 1.0
    impulse_at: tuple | None = None
    impulse_direction: tuple | None = None
    initial_modal: tuple | None = None
    initial_field: str | None = None
    target: tuple | None = None
    coupled_only: bool = False
    lqr_rho: float = 4.0
    structural_damping: float = 0.05
    horizon: float = 5.0
    lqr_dt: float = 1e-3
    minfuel_horizon: float = 0.0
    response_nodes: tuple = (1, 3, 8, 14)
    output_dofs: tuple = ()
    check_groups: tuple | None = None
    tolerances: dict = field(default_factory=dict)

    @property
    def is_modal(self) -> bool:
        """True for a modal case (frequencies and mode shapes, no ``M`` and ``K``)."""
        return self.modal_file is not None

    @property
    def n_actuators(self) -> int:
        return len(self.actuator_dofs) or len(self.actuators)

    def structure(self) -> Structure:
        """Build (or load) the structural model of the case."""
        if self.is_modal:
            raise ModalCaseError("CASE", "a structure with mass and stiffness matrices (case "
                             f"'{self.name}' is modal: frequencies and mode shapes from "
                             f"{self.modal_file})", self.name)
        if self.lattice is not None:
            return build_lattice(self.lattice)
        from imsc_opt.structure.io import load_model

        return load_model(self.model_file)

    def computed_modes(self, n_dof: int) -> int:
        """The number of modes to compute on this case's structure of ``n_dof`` DOF.

        Raises
        ------
        InputError
            The case asks for more modes (``modes.computed``) than the structure has DOF
            (they used to be cut to ``n_dof`` without a word).
        """
        if self.n_modes <= n_dof:
            return self.n_modes
        if self.n_modes_default:
            return n_dof
        raise InputError("modes.computed", f"at most the {n_dof} DOF of case "
                         f"'{self.name}''s structure (one mode per DOF)", self.n_modes)

    def bounds(self, n: int | None = None) -> tuple:
        """The actuator bounds broadcast to ``n`` actuators (default: the case's)."""
        n = self.n_actuators if n is None else n
        b = self.actuator_bounds
        return tuple(b) * n if len(b) == 1 else tuple(b)
