"""Actuator placement and the mode participation matrix (report Ch. IV and eqs. 2.75-2.76).

An actuator set ``E`` (4.6) is a tuple of triples ``(i, j, k)``: grid position ``(i, j)``
of a lattice node (Fig. 4.1: ``i`` from ``-n_a/2`` to ``n_a/2`` along ``x``, ``j`` from
``-n_b/2`` to ``n_b/2`` along ``y``) and actuator type ``k`` (1 force along ``z`` on DOF
``w``, 2 torque about ``x`` on ``theta_x``, 3 torque about ``y`` on ``theta_y``).  The set
gives the placement matrix ``B`` (4.8), whose columns are unit vectors of the actuated
DOFs, and the mode participation matrix ``C = U_C^T B`` (4.9), which IMSC must invert to
turn modal controls into actuator forces (2.75).

Symmetry (Ch. IV).  With the modes purely symmetric (4.3) or antisymmetric (4.4) about
``x = 0``, a set that is symmetric (4.11) has ``2p`` off-axis actuators (``p`` mirrored
pairs), ``h`` on-axis actuators of type 1 or 2 and ``v`` on-axis actuators of type 3;
``c = 2p + h + v``.  The Proposition (4.12) states that ``p + h < s`` (``s`` symmetric
modes among the ``c`` controlled ones) makes ``C`` singular.

A sharper statement, derived here (not in the report), covers every set.  Let a set have
``p`` mirrored pairs, ``u`` unpaired off-axis actuators, ``h`` and ``v`` on-axis actuators
as above (``c = 2p + u + h + v``).  Replace each pair's two columns by their sum and
difference: by (4.3, 4.4) the sum column vanishes in the antisymmetric rows and the
difference column in the symmetric rows (for ``k = 3`` the roles swap, which changes
nothing in the count); on-axis columns of type 1, 2 vanish in the antisymmetric rows
(4.4d), of type 3 in the symmetric rows (4.3d).  So ``p + h`` columns live in the
``s``-dimensional space of the symmetric rows and ``p + v`` columns in the
``(c - s)``-dimensional space of the antisymmetric rows, and only the ``u`` unpaired columns
touch both.  Hence ``C`` is singular whenever

* ``p + h + u < s``: too few columns reach the symmetric rows (the Proposition, ``u = 0``), or
* ``p + h > s``: the ``p + h`` symmetric-only columns are linearly dependent
  (equivalently ``p + v + u < c - s``: the antisymmetric modes are short of actuators).

For a symmetric set (``u = 0``) this reads: *singular unless* ``p + h = s``.  By König's
theorem on the bipartite row/column pattern, ``p + h <= s <= p + h + u`` is also sufficient
for regularity when the mode entries are otherwise generic; an actual structure can still
be singular by another symmetry (the free lattice is also symmetric about ``y = 0``), by
rigid-body kinematics (a set that cannot produce every resultant force and moment on a
free structure) or by accident.  The report's conjecture (``p + h >= s`` implies
regular) is therefore false for every symmetric set with ``p + h > s``;
``verification/conjecture.py`` measures it.

Numerical rank.  Singularity does not depend on the units of each actuator (a column
scale) nor on the normalisation of each mode (a row scale), but the singular values of
``C`` do, and force and torque columns differ by an order of magnitude on the Ch. VI
lattice.  The rank is therefore judged on the column-equilibrated matrix
``C D^-1`` (``D`` the column 2-norms): a singular value counts when it exceeds
``RANK_RTOL`` times the largest one.  ``RANK_RTOL = 1e-9`` is argued from measurement
(``verification/conjecture.py``, every set of six actuators on the packaged lattices,
``reports/conjecture.md``):

* a ``C`` that is singular in exact arithmetic measures ~1e-16 when the x-mirror forces
  it (:func:`imsc_opt.modal.modal_analysis` projects each mode onto its exact x-class) and
  at most 1e-11 when structure the modes are not projected onto forces it (the free
  lattice's second mirror line, its rigid-body kinematics): the solver leaves ~1e-11 of
  the wrong class in a mode.  The threshold leaves a factor 100 above that;
* on the Ch. VI lattice every regular set measures at least 1.4e-9 (8.1 million sets);
  on the free lattice 24 regular sets measure between 3e-11 and 1e-9 and are reported
  singular: with an equilibrated condition number above 1e9, ``F = C^-1 N`` (2.75) would
  amplify any error in ``N`` as much, so the verdict "numerically singular" is the useful
  one for them.

Modules
-------
parsing
    Actuator sets as text (:func:`parse_actuators`, :func:`format_actuators`).
placement
    The actuator grid of a lattice and the placement matrix ``B`` (4.8).
participation
    ``C = U_C^T B`` (4.9), its numerical rank, forces (2.75) and spillover (2.76).
proposition
    Dispositions, the Proposition (4.12) and :func:`analyse_actuators`.
symmetric_sets
    Enumeration of the symmetric sets (4.11).
survey
    Batched surveys of many sets (:func:`survey_symmetric_sets`).
"""

from imsc_opt.actuators.parsing import (
    ACTUATOR_SYNTAX,
    format_actuators,
    parse_actuators,
)
from imsc_opt.actuators.participation import (
    RANK_RTOL,
    actuator_forces,
    numerical_rank,
    participation_matrix,
    residual_shapes,
    spillover,
)
from imsc_opt.actuators.placement import (
    ActuatorGrid,
    actuator_dofs,
    actuator_grid,
    placement_matrix,
    validate_actuators,
)
from imsc_opt.actuators.proposition import (
    ActuatorAnalysis,
    Disposition,
    analyse_actuators,
    controlled_symmetry,
    disposition,
    symmetry_forces_singular,
)
from imsc_opt.actuators.survey import (
    SetSurvey,
    batch_relative_sigma_min,
    survey_sets,
    survey_symmetric_sets,
)
from imsc_opt.actuators.symmetric_sets import (
    enumerate_symmetric_sets,
    index_dispositions,
    sets_from_triples,
    symmetric_index_sets,
)

__all__ = [
    "ACTUATOR_SYNTAX",
    "ActuatorAnalysis",
    "ActuatorGrid",
    "Disposition",
    "RANK_RTOL",
    "SetSurvey",
    "actuator_dofs",
    "actuator_forces",
    "actuator_grid",
    "analyse_actuators",
    "batch_relative_sigma_min",
    "controlled_symmetry",
    "disposition",
    "enumerate_symmetric_sets",
    "format_actuators",
    "index_dispositions",
    "numerical_rank",
    "parse_actuators",
    "participation_matrix",
    "placement_matrix",
    "residual_shapes",
    "sets_from_triples",
    "spillover",
    "survey_sets",
    "survey_symmetric_sets",
    "symmetric_index_sets",
    "symmetry_forces_singular",
    "validate_actuators",
]
