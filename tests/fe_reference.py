"""The free-in-space beam lattice rebuilt in OpenSeesPy, an independent FE reference.

Only the *data* (:class:`imsc_opt.structure.LatticeParams`) is shared with imsc_opt: the
geometry, connectivity, rigid blocks, element choice and constraints are written here from
the physical description (report Ch. II, Fig. 2.1-2.3), so that agreement tests the
assembly, the rigid-offset transformation (2.20-2.22), the sign conventions and the element
matrices of imsc_opt against a code that shares none of them.

How the plate-like lattice maps onto a 3D OpenSees frame (``ndm=3, ndf=6``):

* every block centre is a node; each flexible member runs between two *beam-end* nodes
  placed ``a/2`` from the block centres, tied to them by ``rigidLink('beam', ...)``
  (``ElasticTimoshenkoBeam`` ignores ``-jntOffset``); members with several elements get
  interior nodes;
* only out-of-plane motion is modelled in imsc_opt, so the in-plane DOFs ``ux, uy, rz`` of
  every retained node are fixed (beam-end nodes follow their block through the rigid link);
* ``geomTransf('Linear', t, 0, 0, 1)``: local ``z`` is global ``Z`` for x- and y-members
  alike, so the out-of-plane deflection ``w`` is the local-``z`` deflection, which bends the
  member about its local ``y`` axis: ``Iy = width thickness^3 / 12`` and the shear area
  ``Avz = k A`` (OpenSees: ``phiY = 12 E Iy / (L^2 G Avz)``);
* block masses and inertias are nodal masses ``mass(node, 0, 0, m, I_x, I_y, 0)``.

Aligning the inertia models (both OpenSees elements, ``-cMass``, checked in their sources
``ElasticBeam3d::getMass`` and ``ElasticTimoshenkoBeam3d::setUp``):

* torsional mass: OpenSees uses ``(rho_l / A) Jx L/6 [[2,1],[1,2]]`` with the *torsion
  constant* ``Jx``; imsc_opt uses the polar moment ``I_p = I_y + I_z`` (2.39b).  Every use
  of ``G`` in both elements is a product ``G Jx``, ``G Avy`` or ``G Avz``, so passing
  ``Jx' = I_p``, ``G' = G J / I_p`` and ``Av' = k A G / G'`` keeps every stiffness and makes
  the torsional mass ``rho I_p``: the same physics, exactly;
* ``elasticBeamColumn`` has no rotary inertia: compare with ``rotary_inertia=False``;
* ``ElasticTimoshenkoBeam`` has rotary inertia ``rho Iy`` (as 2.39a), but both its
  translational and rotary mass use the shear-dependent ("interdependent") interpolation,
  which differs from imsc_opt's cubic Hermite mass by terms of order ``phi``; that
  difference cannot be removed by parameters and is measured in the tests instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from imsc_opt.structure import DOF_TX, DOF_TY, DOF_W, LatticeParams, Structure

#: OpenSees DOF (1-based) of each imsc_opt DOF type
OS_DOF = {DOF_W: 3, DOF_TX: 4, DOF_TY: 5}

_TRANSF = 1


@dataclass
class OpenSeesLattice:
    """An OpenSees model of the lattice, left in the ``openseespy`` domain.

    Attributes
    ----------
    retained : dict
        ``(x, y) -> node tag`` of the block-centre and interior nodes (the DOFs that both
        codes keep).
    grid_tag : dict
        ``(col, row) -> node tag`` of the block centres.
    n_elements : int
        Beam elements created.
    """

    retained: dict = field(default_factory=dict)
    grid_tag: dict = field(default_factory=dict)
    n_elements: int = 0

    def node_at(self, x: float, y: float, tol: float = 1e-9) -> int:
        for (xn, yn), tag in self.retained.items():
            if abs(xn - x) <= tol * (1 + abs(x)) and abs(yn - y) <= tol * (1 + abs(y)):
                return tag
        raise KeyError(f"no OpenSees node at ({x:g}, {y:g})")

    def dof_pairs(self, structure: Structure) -> list[tuple[int, int, int]]:
        """``(imsc_opt DOF index, OpenSees node tag, OpenSees DOF)`` for every DOF."""
        dm = structure.dof_map
        out = []
        for d in range(dm.n_dof):
            x, y = dm.coords[dm.dof_node[d]]
            out.append((d, self.node_at(x, y), OS_DOF[int(dm.dof_type[d])]))
        return out


def build_opensees_lattice(ops, p: LatticeParams, element: str = "timoshenko",
                           clamp: tuple[int, int] | None = None,
                           align_torsional_mass: bool = True,
                           rotary_scale: float = 1.0) -> OpenSeesLattice:
    """Wipe the OpenSees domain and build the free-in-space lattice of ``p`` in it.

    Parameters
    ----------
    ops : module
        ``openseespy.opensees``.
    p : LatticeParams
        Data of the lattice (only its data; ``configuration`` is ignored: always free).
    element : {"timoshenko", "euler"}
        ``ElasticTimoshenkoBeam`` or ``elasticBeamColumn``, both with consistent mass.
    clamp : (col, row), optional
        Grid node whose ``w, theta_x, theta_y`` are fixed as well (for static analysis).
    align_torsional_mass : bool
        Pass ``Jx' = I_p, G' = G J / I_p`` so that OpenSees' torsional mass is imsc_opt's
        ``rho I_p`` (default); False gives OpenSees' own ``rho J`` (a negative control).
    rotary_scale : float
        Multiply the rotary inertia ``rho Iy`` of the Timoshenko element by this factor
        without changing any stiffness (``Iy' = s Iy``, ``E' = E/s``: ``E`` enters only
        ``E Iy`` and the constrained axial and in-plane terms ``E A``, ``E Iz``), so that
        differencing two models isolates OpenSees' rotary-inertia mass.
    """
    if element not in ("timoshenko", "euler"):
        raise ValueError(f"element: expected 'timoshenko' or 'euler', got {element!r}")
    b, blk = p.beam, p.block
    g = p.gravity if p.density_is_weight else 1.0
    rho = b.density / g  # mass density
    width, t = b.width, b.thickness
    A = width * t
    Iy = width * t**3 / 12.0  # out-of-plane bending (local y axis)
    Iz = t * width**3 / 12.0  # in-plane bending (constrained)
    Ip = Iy + Iz  # polar moment, for the torsional mass
    J = b.torsion_factor * width * t**3
    G = b.E / (2.0 * (1.0 + b.nu))
    k = 10.0 * (1.0 + b.nu) / (12.0 + 11.0 * b.nu)
    # G' J' = G J with J' = Ip, so that the torsional mass (rho_l/A) J' is rho Ip
    Jx_os = Ip if align_torsional_mass else J
    G_os = G * J / Jx_os
    Av_os = k * A * G / G_os  # G' Av' = k G A
    m_len = rho * A
    E_os, Iy_os = b.E / rotary_scale, Iy * rotary_scale

    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    ops.geomTransf("Linear", _TRANSF, 0.0, 0.0, 1.0)
    na, nb, m4 = p.n_a, p.n_b, p.elements_per_member
    a, h = blk.size, p.member_length
    pitch = h + a
    he = h / m4
    model = OpenSeesLattice()

    def centre(col, row):
        return ((col - na / 2.0) * pitch, (row - nb / 2.0) * pitch)

    for row in range(nb + 1):
        for col in range(na + 1):
            tag = row * (na + 1) + col + 1
            x, y = centre(col, row)
            ops.node(tag, x, y, 0.0)
            ops.mass(tag, 0.0, 0.0, blk.mass, blk.inertia_x, blk.inertia_y, 0.0)
            if clamp == (col, row):
                ops.fix(tag, 1, 1, 1, 1, 1, 1)
            else:
                ops.fix(tag, 1, 1, 0, 0, 0, 1)
            model.retained[(x, y)] = tag
            model.grid_tag[(col, row)] = tag
    if clamp is not None and clamp not in model.grid_tag:
        raise ValueError(f"clamp: no grid node {clamp}")

    next_tag = 10_000
    members = [((c, r), (c + 1, r), (1.0, 0.0)) for r in range(nb + 1) for c in range(na)]
    members += [((c, r), (c, r + 1), (0.0, 1.0)) for r in range(nb) for c in range(na + 1)]
    ele = 0
    for g1, g2, (ux, uy) in members:
        x1, y1 = centre(*g1)
        chain = []
        for s in [a / 2 + i * he for i in range(m4 + 1)]:
            next_tag += 1
            ops.node(next_tag, x1 + s * ux, y1 + s * uy, 0.0)
            chain.append(next_tag)
        for interior in chain[1:-1]:
            ops.fix(interior, 1, 1, 0, 0, 0, 1)
            xi, yi = ops.nodeCoord(interior)[:2]
            model.retained[(xi, yi)] = interior
        ops.rigidLink("beam", model.grid_tag[g1], chain[0])
        ops.rigidLink("beam", model.grid_tag[g2], chain[-1])
        for n1, n2 in zip(chain[:-1], chain[1:], strict=True):
            ele += 1
            if element == "timoshenko":
                ops.element("ElasticTimoshenkoBeam", ele, n1, n2, E_os, G_os, A, Jx_os, Iy_os,
                            Iz, Av_os, Av_os, _TRANSF, "-mass", m_len, "-cMass")
            else:
                ops.element("elasticBeamColumn", ele, n1, n2, A, b.E, G_os, Jx_os, Iy, Iz,
                            _TRANSF, "-mass", m_len, "-cMass")
    model.n_elements = ele
    return model


def static_solve(ops, model: OpenSeesLattice, loads: dict) -> dict:
    """Linear static analysis under nodal ``loads``: ``{tag: (Fz, Mx, My)}``.

    Returns ``{tag: (w, theta_x, theta_y)}`` for every retained node.
    """
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    for tag, (fz, mx, my) in loads.items():
        ops.load(tag, 0.0, 0.0, fz, mx, my, 0.0)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.algorithm("Linear")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    if ops.analyze(1) != 0:
        raise RuntimeError("OpenSees static analysis failed")
    return {tag: tuple(ops.nodeDisp(tag)[2:5]) for tag in model.retained.values()}


def eigen_solve(ops, model: OpenSeesLattice, n_modes: int):
    """All-``n_modes`` lowest eigenpairs by dense generalised LAPACK (handles singular K).

    Returns ``(omega2, shapes)`` with ``shapes[tag]`` an ``(n_modes, 3)`` array of
    ``(w, theta_x, theta_y)`` per mode, *not* normalised.
    """
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    lam = np.array(ops.eigen("-fullGenLapack", n_modes))
    shapes = {tag: np.array([ops.nodeEigenvector(tag, r + 1)[2:5] for r in range(n_modes)])
              for tag in model.retained.values()}
    return lam, shapes


def mass_stiffness(ops, model: OpenSeesLattice, pairs) -> tuple[np.ndarray, np.ndarray]:
    """OpenSees' assembled ``M`` and ``K`` on the DOFs of ``pairs`` (in that order).

    Uses ``integrator('GimmeMCK', ...)`` and ``printA``; every listed DOF must be free and
    retained (an equation of its own).
    """
    out = []
    for coef in ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)):
        ops.wipeAnalysis()
        ops.constraints("Transformation")
        ops.numberer("Plain")
        ops.system("FullGeneral")
        ops.algorithm("Linear")
        ops.integrator("GimmeMCK", *coef)
        ops.analysis("Transient")
        ops.analyze(1, 0.0)
        eq = []
        for _d, tag, dof in pairs:
            e = ops.nodeDOFs(tag)[dof - 1]
            if e < 0:
                raise ValueError(f"node {tag} DOF {dof} is not an equation")
            eq.append(e)
        n = ops.systemSize()
        A = np.array(ops.printA("-ret")).reshape(n, n)
        out.append(A[np.ix_(eq, eq)])
    ops.wipeAnalysis()
    return out[0], out[1]
