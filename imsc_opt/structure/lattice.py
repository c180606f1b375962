"""The plate-like beam lattice of NASA CR-3760 Ch. II (Fig. 2.1), assembled sparsely.

A rectangular grid of ``(n_a+1) x (n_b+1)`` rigid blocks joined by short Timoshenko beams,
moving out of its plane: three DOF per node, ``w, theta_x, theta_y`` (eq. 2.61).  Two
configurations:

* ``"free"``: free in space, three rigid-body modes;
* ``"cable"``: hung in gravity (``-y``) by cables from fixed supports above the top row;
  vertical members and cables then carry the weight below them and gain geometric
  stiffness (2.10-2.12, 2.31-2.36).

Units: inch, lbf, second; masses in lbf s^2/in.  Rotations follow the right-hand rule, so
along a member in ``x`` the bending slope is ``dw/dx = -theta_y`` and the twist is
``theta_x``; along ``y`` the slope is ``dw/dy = theta_x`` and the twist ``theta_y``.

Modelling assumptions the report leaves open (each a parameter, never a hidden constant):

* the member length ``h`` is the flexible beam between block faces; block centres are
  ``h + a`` apart (Fig. 2.3b);
* gravity loads follow a tributary column model: a vertical member carries the weight of the
  blocks, half-members and vertical members below it in its own column; the cables share
  the whole weight equally; horizontal members carry no axial load ("load contributors
  only", p. 33);
* a cable attaches to the top face of its block (offset ``a/2`` above the block centre).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import scipy.sparse as sp

from imsc_opt.errors import InputError
from imsc_opt.structure import elements as el
from imsc_opt.structure.model import DOF_TX, DOF_TY, DOF_W, DofMap, Structure

GRAVITY = 386.09  # in/s^2


@dataclass(frozen=True)
class BeamSection:
    """Rectangular beam section and material (Ch. VI data by default: aluminium).

    Attributes
    ----------
    width : float
        In-plane width (in); 2 in.
    thickness : float
        Out-of-plane thickness (in); 0.25 in.  Out-of-plane bending uses
        ``I = width thickness^3 / 12``.
    E, nu : float
        Young's modulus (psi) and Poisson ratio.
    density : float
        Density (lb/in^3), a weight density unless ``LatticeParams.density_is_weight`` is
        False.  The report prints 9.93e-2 "mass density", a weight density for aluminium.
    torsion_factor : float
        ``J = torsion_factor * width * thickness^3`` (report: 0.3).
    """

    width: float = 2.0
    thickness: float = 0.25
    E: float = 10.0e6
    nu: float = 0.3
    density: float = 9.93e-2
    torsion_factor: float = 0.3

    @property
    def area(self) -> float:
        return self.width * self.thickness

    @property
    def inertia(self) -> float:
        """Second moment of area for out-of-plane bending (in^4)."""
        return self.width * self.thickness**3 / 12.0

    @property
    def polar_inertia(self) -> float:
        """Polar second moment of area ``I_y + I_z`` (in^4), for the torsional mass."""
        return (self.width * self.thickness**3 + self.thickness * self.width**3) / 12.0

    @property
    def torsion_constant(self) -> float:
        return self.torsion_factor * self.width * self.thickness**3

    @property
    def G(self) -> float:
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def shear_factor(self) -> float:
        """``k = 10(1+nu)/(12+11 nu)`` (2.3)."""
        return el.shear_factor_rectangle(self.nu)


@dataclass(frozen=True)
class RigidBlock:
    """The rigid block at every grid node (Fig. 2.1c); not given in the report.

    Attributes
    ----------
    size : float
        Block width ``a`` (in): beams attach ``a/2`` from the block centre (2.20, 2.22).
    mass : float
        Block mass (lbf s^2/in), added to the ``w`` diagonal (2.13b).
    inertia_x, inertia_y : float
        Mass moments of inertia about the block's x and y axes (lbf s^2 in).

    The defaults are a solid aluminium plate of ``2 x 2 x 0.25`` in (the beam section's
    width and thickness, density 9.93e-2 lb/in^3 / g): the smallest block a 2 in wide beam
    can attach to.  See :func:`imsc_opt.structure.calibrate.calibrate_blocks` for values
    fitted to Table 6.1.
    """

    size: float = 2.0
    mass: float = 2.0 * 2.0 * 0.25 * 9.93e-2 / GRAVITY
    inertia_x: float = 2.0 * 2.0 * 0.25 * 9.93e-2 / GRAVITY * (2.0**2 + 0.25**2) / 12.0
    inertia_y: float = 2.0 * 2.0 * 0.25 * 9.93e-2 / GRAVITY * (2.0**2 + 0.25**2) / 12.0


@dataclass(frozen=True)
class CableParams:
    """Suspension cables (Ch. VI data by default: steel).

    Only the transverse (string) behaviour enters the out-of-plane model (2.28-2.30,
    2.34-2.36, 2.40-2.41), so the cable's axial modulus plays no part.

    Attributes
    ----------
    length : float
        Length of one cable member (in); 20 in.
    diameter : float
        Equivalent diameter (in); 0.0442 in.
    density : float
        Weight density (lb/in^3); the OCR is garbled, reading 28.75e-2.
    members_per_branch : int
        ``n_c``, cable members in each branch (2.52b).
    elements_per_member : int
        ``m_2``, string elements per cable member.
    attach_nodes : tuple of int, optional
        Grid nodes the branches hang from; default the two top corners.
    pretension : float
        Extra cable tension ``T_c`` (lbf) beyond the weight carried (2.9b, 2.30).
    """

    length: float = 20.0
    diameter: float = 0.0442
    density: float = 28.75e-2
    members_per_branch: int = 1
    elements_per_member: int = 1
    attach_nodes: tuple[int, ...] | None = None
    pretension: float = 0.0


@dataclass(frozen=True)
class LatticeParams:
    """All the data of a lattice model; defaults give the report's 45-DOF Ch. VI model.

    Attributes
    ----------
    n_a, n_b : int
        Beam members along sides a (``x``) and b (``y``); 4 and 2.
    elements_per_member : int
        ``m_4``, beam elements per member (2.52a-2.57).
    member_length : float
        Flexible length of a member between block faces (in); 12 in.
    beam, block, cable : BeamSection, RigidBlock, CableParams
        Section and material, rigid block, suspension cables.
    configuration : {"cable", "free"}
        Cable-supported in gravity (Ch. VI) or free in space.
    gravity : float
        ``g`` (in/s^2), for masses from weight densities and for the gravity stiffness.
    shear_model : {"timoshenko", "report", "euler"}
        Bending element, see :func:`imsc_opt.structure.elements.bending_stiffness`.
    rotary_inertia, torsional_inertia : bool
        Include the rotary (``rho I``) and torsional (``rho I_p``) inertia of the beams.
    density_is_weight : bool
        Divide densities by ``g`` to get mass densities (True: the physical reading).
    """

    n_a: int = 4
    n_b: int = 2
    elements_per_member: int = 1
    member_length: float = 12.0
    beam: BeamSection = field(default_factory=BeamSection)
    block: RigidBlock = field(default_factory=RigidBlock)
    cable: CableParams = field(default_factory=CableParams)
    configuration: str = "cable"
    gravity: float = GRAVITY
    shear_model: str = "timoshenko"
    rotary_inertia: bool = True
    torsional_inertia: bool = True
    density_is_weight: bool = True

    def validate(self) -> None:
        """Raise :class:`InputError` naming the first impossible parameter."""
        for name in ("n_a", "n_b", "elements_per_member"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise InputError(name, "a whole number >= 1", v)
        if self.configuration not in ("cable", "free"):
            raise InputError("configuration", "'cable' or 'free'", self.configuration)
        if self.shear_model not in el.SHEAR_MODELS:
            raise InputError("shear_model", f"one of {el.SHEAR_MODELS}", self.shear_model)
        positive = {"member_length": self.member_length, "gravity": self.gravity,
                    "beam.width": self.beam.width, "beam.thickness": self.beam.thickness,
                    "beam.E": self.beam.E, "beam.density": self.beam.density,
                    "beam.torsion_factor": self.beam.torsion_factor}
        if self.configuration == "cable":
            positive.update({"cable.length": self.cable.length,
                             "cable.diameter": self.cable.diameter})
        for name, v in positive.items():
            if not (np.isfinite(v) and v > 0):
                raise InputError(name, "a finite positive number", v)
        nonneg = {"block.size": self.block.size, "block.mass": self.block.mass,
                  "block.inertia_x": self.block.inertia_x,
                  "block.inertia_y": self.block.inertia_y,
                  "cable.density": self.cable.density, "cable.pretension": self.cable.pretension}
        for name, v in nonneg.items():
            if not (np.isfinite(v) and v >= 0):
                raise InputError(name, "a finite number >= 0", v)
        if not -1.0 < self.beam.nu < 0.5:
            raise InputError("beam.nu", "a Poisson ratio in (-1, 0.5)", self.beam.nu)
        for name in ("members_per_branch", "elements_per_member"):
            v = getattr(self.cable, name)
            if not isinstance(v, (int, np.integer)) or v < 1:
                raise InputError(f"cable.{name}", "a whole number >= 1", v)
        if self.configuration == "cable" and self.cable.attach_nodes is not None:
            top = top_row_nodes(self.n_a, self.n_b)
            bad = [n for n in self.cable.attach_nodes if n not in top]
            if bad or len(set(self.cable.attach_nodes)) != len(self.cable.attach_nodes):
                raise InputError("cable.attach_nodes",
                                 f"distinct top-row grid nodes (from {top[0]} to {top[-1]})",
                                 self.cable.attach_nodes)

    def to_dict(self) -> dict:
        return asdict(self)


def grid_node_id(col: int, row: int, n_a: int) -> int:
    """Report node number of grid column ``col`` (0..n_a) and row ``row`` (0..n_b)."""
    return row * (n_a + 1) + col + 1


def top_row_nodes(n_a: int, n_b: int) -> list[int]:
    return [grid_node_id(c, n_b, n_a) for c in range(n_a + 1)]


def _mass_density(p: LatticeParams, density: float) -> float:
    return density / p.gravity if p.density_is_weight else density


class _Mesh:
    """Nodes, DOF numbering and element lists of a lattice (internal)."""

    def __init__(self, p: LatticeParams):
        self.p = p
        na, nb, m4 = p.n_a, p.n_b, p.elements_per_member
        a = p.block.size
        self.pitch = p.member_length + a
        coords, grid = [], []
        for row in range(nb + 1):
            for col in range(na + 1):
                i, j = col - na / 2.0, row - nb / 2.0
                coords.append((i * self.pitch, j * self.pitch))
                grid.append((i, j))
        self.n_grid = len(coords)
        # beam members in the report's order (Fig. 2.1b): each row of x-members, then the
        # vertical members above it
        self.members = []  # (grid node index 1, grid node index 2, axis)
        for row in range(nb + 1):
            for col in range(na):
                self.members.append((row * (na + 1) + col, row * (na + 1) + col + 1, "x"))
            if row < nb:
                for col in range(na + 1):
                    self.members.append((row * (na + 1) + col, (row + 1) * (na + 1) + col, "y"))
        # interior member nodes and beam elements: (n1, n2, axis, off1, off2, member, k)
        self.beam_elements = []
        h = p.member_length / m4
        for mi, (g1, g2, axis) in enumerate(self.members):
            x1, y1 = coords[g1]
            ux, uy = (1.0, 0.0) if axis == "x" else (0.0, 1.0)
            chain = [g1]
            for k in range(1, m4):
                s = a / 2 + k * h
                coords.append((x1 + s * ux, y1 + s * uy))
                grid.append((np.nan, np.nan))
                chain.append(len(coords) - 1)
            chain.append(g2)
            for k in range(m4):
                off1 = a / 2 if k == 0 else 0.0
                off2 = a / 2 if k == m4 - 1 else 0.0
                self.beam_elements.append((chain[k], chain[k + 1], axis, off1, off2, mi, k))
        self.n_beam_nodes = len(coords)
        # cable nodes: one DOF (w) each; the top support is fixed (index -1)
        self.cable_elements = []  # (node or -1 below, node or -1 above, attach grid index|-1)
        if p.configuration == "cable":
            attach = p.cable.attach_nodes or (top_row_nodes(na, nb)[0], top_row_nodes(na, nb)[-1])
            n_el = p.cable.members_per_branch * p.cable.elements_per_member
            hc = p.cable.length / p.cable.elements_per_member
            self.cable_attach = [n - 1 for n in attach]
            for g in self.cable_attach:
                x, y = coords[g]
                below = -2  # -2 marks "the attach node's block face"
                for k in range(1, n_el + 1):
                    if k < n_el:
                        coords.append((x, y + a / 2 + k * hc))
                        grid.append((np.nan, np.nan))
                        above = len(coords) - 1
                    else:
                        above = -1
                    self.cable_elements.append((below, above, g))
                    below = above
            self.cable_h = hc
        else:
            self.cable_attach = []
        self.coords = np.array(coords, dtype=float)
        self.grid = np.array(grid, dtype=float)
        n_nodes = len(coords)
        # DOF numbering (2.61): 3 per beam node, then 1 per cable node
        dof_node, dof_type = [], []
        for n in range(self.n_beam_nodes):
            dof_node += [n, n, n]
            dof_type += [DOF_W, DOF_TX, DOF_TY]
        for n in range(self.n_beam_nodes, n_nodes):
            dof_node.append(n)
            dof_type.append(DOF_W)
        self.dof_map = DofMap(node_ids=np.arange(1, n_nodes + 1), coords=self.coords,
                              grid=self.grid, dof_node=np.array(dof_node),
                              dof_type=np.array(dof_type))
        self.n_dof = len(dof_node)

    def beam_dofs(self, n: int) -> list[int]:
        return [3 * n, 3 * n + 1, 3 * n + 2]

    def cable_dof(self, n: int) -> int:
        return 3 * self.n_beam_nodes + (n - self.n_beam_nodes)


def _beam_transform(axis: str, off1: float, off2: float) -> np.ndarray:
    """Map ``[w, tx, ty]`` of both nodes to the element coordinates ``[w1,s1,w2,s2,t1,t2]``."""
    T = np.zeros((6, 6))
    s_col, s_sign, t_col = (2, -1.0, 1) if axis == "x" else (1, 1.0, 2)
    # bending part in block-centre coordinates [w1, s1, w2, s2]
    Tb = np.zeros((4, 6))
    Tb[0, 0] = 1.0
    Tb[1, s_col] = s_sign
    Tb[2, 3] = 1.0
    Tb[3, 3 + s_col] = s_sign
    T[:4] = el.rigid_offset(off1, off2) @ Tb
    T[4, t_col] = 1.0
    T[5, 3 + t_col] = 1.0
    return T


def _column_tensions(mesh: _Mesh) -> dict[int, tuple[float, float]]:
    """Axial tension (t_bottom, t_top) of every vertical beam element (tributary model)."""
    p = mesh.p
    na, nb = p.n_a, p.n_b
    rho = _mass_density(p, p.beam.density)
    w_len = rho * p.beam.area * p.gravity  # weight per unit length
    member_w = w_len * p.member_length
    node_w = np.full((nb + 1, na + 1), p.block.mass * p.gravity)
    for row in range(nb + 1):  # half of each horizontal member to its end nodes
        node_w[row, :-1] += member_w / 2
        node_w[row, 1:] += member_w / 2
    h = p.member_length / p.elements_per_member
    tensions = {}
    for e, (_n1, _n2, axis, _o1, _o2, mi, k) in enumerate(mesh.beam_elements):
        if axis != "y":
            continue
        g1 = mesh.members[mi][0]
        row, col = divmod(g1, na + 1)
        below = node_w[: row + 1, col].sum() + row * member_w
        t0 = below + k * h * w_len
        tensions[e] = (t0, t0 + h * w_len)
    return tensions


def _assemble(n: int, dofs: np.ndarray, T: np.ndarray, Ke: np.ndarray) -> sp.csr_matrix:
    """Sum ``T_e^T K_e T_e`` into an ``n x n`` sparse matrix; DOF index < 0 means fixed."""
    Kg = np.einsum("eli,elm,emj->eij", T, Ke, T)
    rows = np.repeat(dofs[:, :, None], dofs.shape[1], axis=2)
    cols = np.repeat(dofs[:, None, :], dofs.shape[1], axis=1)
    keep = (rows >= 0) & (cols >= 0)
    return sp.coo_matrix((Kg[keep], (rows[keep], cols[keep])), shape=(n, n)).tocsr()


def build_lattice(params: LatticeParams | None = None, **overrides) -> Structure:
    """Assemble ``M`` and ``K`` of the beam lattice (2.45-2.61).

    Parameters
    ----------
    params : LatticeParams, optional
        Model data; default the report's Ch. VI 45-DOF cable-supported lattice.
    **overrides
        Top-level fields of :class:`LatticeParams` to replace (e.g. ``configuration="free"``).

    Returns
    -------
    Structure
        Sparse ``M``, ``K`` with the DOF map; ``info`` holds the parameters and the weights
        carried by the cables.
    """
    from dataclasses import replace

    p = params or LatticeParams()
    if overrides:
        unknown = set(overrides) - set(LatticeParams.__dataclass_fields__)
        if unknown:
            raise InputError(f"lattice parameter {sorted(unknown)[0]!r}",
                             f"one of {sorted(LatticeParams.__dataclass_fields__)}")
        p = replace(p, **overrides)
    p.validate()
    mesh = _Mesh(p)
    b = p.beam
    rho = _mass_density(p, b.density)
    EI, kGA, GJ = b.E * b.inertia, b.shear_factor * b.G * b.area, b.G * b.torsion_constant
    h = p.member_length / p.elements_per_member
    Kb = el.bending_stiffness(EI, h, kGA, p.shear_model)
    phi = 12.0 * EI / (kGA * h**2) if p.shear_model == "timoshenko" else 0.0
    Mb = el.bending_mass(rho * b.area, rho * b.inertia if p.rotary_inertia else 0.0, h, phi)
    Kt = el.torsion_stiffness(GJ, h)
    Mt = el.torsion_mass(rho * b.polar_inertia if p.torsional_inertia else 0.0, h)
    zeros = np.zeros((6, 6))
    Ke_base = zeros.copy()
    Ke_base[:4, :4], Ke_base[4:, 4:] = Kb, Kt
    Me_base = zeros.copy()
    Me_base[:4, :4], Me_base[4:, 4:] = Mb, Mt

    ne = len(mesh.beam_elements)
    dofs = np.empty((ne, 6), dtype=int)
    T = np.empty((ne, 6, 6))
    Ke = np.repeat(Ke_base[None], ne, axis=0)
    Me = np.repeat(Me_base[None], ne, axis=0)
    cache = {}
    for e, (n1, n2, axis, o1, o2, _mi, _k) in enumerate(mesh.beam_elements):
        dofs[e] = mesh.beam_dofs(n1) + mesh.beam_dofs(n2)
        key = (axis, o1, o2)
        if key not in cache:
            cache[key] = _beam_transform(axis, o1, o2)
        T[e] = cache[key]
    info = {"params": p.to_dict(), "configuration": p.configuration}
    if p.configuration == "cable":
        G0 = el.geometric_stiffness(1.0, 0.0, h)
        G1 = el.geometric_stiffness(0.0, 1.0, h)
        for e, (t0, t1) in _column_tensions(mesh).items():
            Ke[e, :4, :4] += t0 * G0 + t1 * G1
    K = _assemble(mesh.n_dof, dofs, T, Ke)
    M = _assemble(mesh.n_dof, dofs, T, Me)

    # rigid blocks (2.13b): mass and inertias on the diagonal of the grid nodes
    blk = np.zeros(mesh.n_dof)
    for g in range(mesh.n_grid):
        blk[mesh.beam_dofs(g)] = (p.block.mass, p.block.inertia_x, p.block.inertia_y)
    M = M + sp.diags(blk)

    if p.configuration == "cable":
        M, K, info["cable_tension"] = _add_cables(mesh, M, K)
    M = ((M + M.T) * 0.5).tocsr()
    K = ((K + K.T) * 0.5).tocsr()
    name = f"lattice {p.n_a}x{p.n_b} ({p.configuration})"
    return Structure(M=M, K=K, dof_map=mesh.dof_map, name=name, info=info)


def _add_cables(mesh: _Mesh, M, K):
    """Add the string elements of the cables (2.30, 2.36, 2.41)."""
    p = mesh.p
    rho_c = _mass_density(p, p.cable.density)
    area_c = np.pi * p.cable.diameter**2 / 4
    m_c = rho_c * area_c
    # total weight of the lattice, shared equally by the branches
    rho = _mass_density(p, p.beam.density)
    n_members = len(mesh.members)
    lattice_weight = p.gravity * (mesh.n_grid * p.block.mass
                                  + n_members * rho * p.beam.area * p.member_length)
    t_bottom = lattice_weight / len(mesh.cable_attach) + p.cable.pretension
    hc = mesh.cable_h
    n_el_branch = p.cable.members_per_branch * p.cable.elements_per_member
    dofs, Ts, Ks, Ms = [], [], [], []
    a2 = p.block.size / 2
    for k, (below, above, g) in enumerate(mesh.cable_elements):
        pos = k % n_el_branch
        t0 = t_bottom + pos * hc * m_c * p.gravity
        t1 = t0 + hc * m_c * p.gravity
        gd = mesh.beam_dofs(g)
        # local [w_below, w_above] from global [w_g, tx_g, cable_below, cable_above]
        d = [gd[0], gd[1], -1, -1]
        Tm = np.zeros((2, 4))
        if below == -2:
            Tm[0, 0], Tm[0, 1] = 1.0, a2  # block top face: w + (a/2) theta_x
        else:
            d[2] = mesh.cable_dof(below)
            Tm[0, 2] = 1.0
        if above >= 0:
            d[3] = mesh.cable_dof(above)
            Tm[1, 3] = 1.0
        dofs.append(d)
        Ts.append(Tm)
        Ks.append(el.string_stiffness(t0, t1, hc))
        Ms.append(el.string_mass(m_c, hc))
    dofs, Ts = np.array(dofs), np.array(Ts)
    K = K + _assemble(mesh.n_dof, dofs, Ts, np.array(Ks))
    M = M + _assemble(mesh.n_dof, dofs, Ts, np.array(Ms))
    return M, K, {"bottom": t_bottom, "top": t_bottom + n_el_branch * hc * m_c * p.gravity}
