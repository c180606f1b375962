"""Packaged cases: the report's Ch. VI example (the default) and a free-in-space lattice.

A case names a structure (a packaged lattice, or a user's M/K file), the controlled modes,
the actuators (triple-index notation, Ch. IV) and the initial condition.  Case files in
TOML come with the product layer; until then a case is one of the packaged names below or
the path of a model file (``.npz``, ``.mat``, ``.mtx``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from imsc_opt.errors import InputError
from imsc_opt.structure.lattice import LatticeParams, RigidBlock, build_lattice
from imsc_opt.structure.model import Structure

#: Ch. VI actuators at nodes 1, 3, 5, 11, 13, 15 (p. 138, Fig. 6.4).  Their types are lost
#: in the transcript; forces along z (k = 1) everywhere give p = 2 pairs and h = 2 on-axis
#: force actuators, p + h = 4 = s.  A symmetric set is regular only if p + h = s exactly:
#: p + h < s is the Proposition (4.12), and p + h > s is singular too (reports/conjecture.md).
CH6_ACTUATORS = ((-2, -1, 1), (0, -1, 1), (2, -1, 1), (-2, 1, 1), (0, 1, 1), (2, 1, 1))

#: Block properties of the default case, fitted to the twelve Table 6.1 frequencies by
#: ``imsc_opt.structure.calibrate.calibrate_blocks(fit=("mass", "inertia_x", "inertia_y",
#: "size"), starts=10, seed=1)`` (``imsc-opt calibrate``), rounded to 4 digits.  The
#: report does not give them; with the physical block (a 2 x 2 x 0.25 in aluminium plate)
#: the lattice's lowest elastic mode is at 70 rad/s against 8.37 published.  The fit
#: leaves 13.6 % RMS on the frequencies but gives the published symmetry order of the
#: six controlled modes (S A S S A S, so s = 4 as in Table 4.1); the calibrated blocks
#: are heavy (108 lb each), which says the report's model differs from its stated data.
CH6_BLOCK = RigidBlock(size=4.748, mass=0.2800, inertia_x=3.403, inertia_y=7.410e-7)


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
    n_modes : int
        Modes computed (the report shows twelve, Table 6.1).
    controlled_modes : int
        ``c``, the lowest modes under control (Ch. VI: 6).
    actuators : tuple of (i, j, k)
        Actuator set E (4.6) in triple-index notation.
    impulse_node, impulse_dof, impulse_magnitude
        Initial condition: an impulse at a node (Ch. VI: a force impulse at node 8).
    lqr_rho, structural_damping
        LQR design ``rho = R w^2`` of every controlled mode and the structural damping
        ratio (Ch. VI: 4 and 0.05).
    horizon : float
        Simulated time (s); Figs. 6.5-6.8 show 5 s.
    response_nodes : tuple of int
        Nodes whose displacement is shown (Fig. 6.5: 1, 3, 8, 14).
    """

    name: str
    description: str
    lattice: LatticeParams | None = None
    model_file: str | None = None
    n_modes: int = 12
    controlled_modes: int = 6
    actuators: tuple = CH6_ACTUATORS
    impulse_node: int | None = 8
    impulse_dof: int = 1
    impulse_magnitude: float = 1.0
    lqr_rho: float = 4.0
    structural_damping: float = 0.05
    horizon: float = 5.0
    response_nodes: tuple = (1, 3, 8, 14)
    extra: dict = field(default_factory=dict)

    def structure(self) -> Structure:
        """Build (or load) the structural model of the case."""
        if self.lattice is not None:
            return build_lattice(self.lattice)
        from imsc_opt.structure.io import load_model

        return load_model(self.model_file)


PACKAGED = {
    "ch6": Case(
        name="ch6",
        description="NASA CR-3760 Ch. VI: 4x2 cable-supported lattice, 45 DOF, six modes "
                    "controlled by six force actuators, impulse at node 8",
        lattice=LatticeParams(block=CH6_BLOCK),
    ),
    "free": Case(
        name="free",
        description="The Ch. VI lattice free in space (three rigid-body modes)",
        lattice=LatticeParams(block=CH6_BLOCK, configuration="free"),
    ),
}
DEFAULT_CASE = "ch6"


def load_case(spec: str | None = None) -> Case:
    """Return a packaged case by name, or a case around a model file.

    Parameters
    ----------
    spec : str, optional
        A packaged name (``"ch6"``, ``"free"``) or the path of a ``.npz``, ``.mat`` or
        ``.mtx`` model file; default the Ch. VI case.
    """
    spec = spec or DEFAULT_CASE
    if spec in PACKAGED:
        return PACKAGED[spec]
    path = Path(spec)
    if path.suffix.lower() in (".npz", ".mat", ".mtx"):
        if not path.exists():
            raise InputError("CASE", "an existing model file", spec)
        return Case(name=path.stem, description=f"user model {path}", model_file=str(path),
                    impulse_node=None, actuators=())
    raise InputError("CASE", f"a packaged case ({', '.join(PACKAGED)}) or a .npz/.mat/.mtx "
                             "model file", spec)
