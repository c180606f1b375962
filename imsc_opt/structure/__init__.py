"""Structural models: the beam lattice of Ch. II, and user models loaded from files."""

from imsc_opt.structure.lattice import (
    BeamSection,
    CableParams,
    LatticeParams,
    RigidBlock,
    build_lattice,
)
from imsc_opt.structure.model import DOF_TX, DOF_TY, DOF_W, DofMap, Structure

__all__ = ["BeamSection", "CableParams", "LatticeParams", "RigidBlock", "build_lattice",
           "DOF_TX", "DOF_TY", "DOF_W", "DofMap", "Structure"]
