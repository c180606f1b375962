"""Robust minimum fuel over a continuous frequency interval, certified.

Modules
-------
modes
    The uncertain plant: one elastic mode (and a rigid mode), the two-mass benchmark
    (:func:`two_mass`), one disturbed mode (:func:`single_mode`), plans as jumps and the
    closed-form terminal state ``W(omega)`` with its derivatives.
proof
    :func:`prove_robustness`: ``residual(omega) <= epsilon`` on the whole interval, by
    ball arithmetic and adaptive subdivision (or "not proven" with the worst cell).
damping
    The damping ratio uncertain in ``[0, zeta_max]``: the damped mode's closed form, the
    LP rows at ``(omega, zeta)`` pairs, the 2-D scan and the 2-D interval proof.
exchange
    :func:`robust_min_fuel`: the semi-infinite LP by exchange (HiGHS), with the fuel
    interval (weak duality on the finite relaxation) and the robustness proof.
front
    :func:`robust_front`: the certified fuel-robustness front ``fuel(delta)``.
baselines
    Input shapers (ZV, ZVD, EI, 2-hump EI), shaped nominal plans, the robust time-optimal
    designs (first and second order) and every design's verified band.
study
    :func:`~imsc_opt.robust.study.robust_study`: one study as ``imsc-opt robust`` runs it
    (the two-mass benchmark or one mode of a lattice case, the certified robust and
    nominal plans, the baselines).
min_time
    :func:`~imsc_opt.robust.min_time.robust_min_time`: the shortest horizon of a
    fixed-step grid with a plan proven robust, bracketed by a proven infeasible horizon
    one step shorter.
imsc
    :func:`~imsc_opt.robust.imsc.robust_imsc`: robust IMSC, every controlled mode of a case
    made robust on its own (modal bounds (5.23)), the actuator forces synthesised by
    ``C^-1`` (2.75), the total residual proven over the frequency box.
structure
    :func:`~imsc_opt.robust.structure.forces_on_structures`: any force history on the
    perturbed lattices of a case (residual, spillover, the frequency box's coverage).
imsc_checks
    Independent checks of robust IMSC (the coupled modal system by ``expm``, the perturbed
    lattice in physical coordinates), in the ``robust`` group of ``imsc-opt verify``.
coupled
    :func:`~imsc_opt.robust.coupled.robust_coupled_optimum`: the coupled problem of a
    case (:func:`~imsc_opt.robust.coupled_model.coupled_problem`: every controlled frequency
    and every actuator gain uncertain at once, residual energy of the controlled modes),
    per-mode energy budgets in one LP, the fuel interval by weak duality.
coupled_model
    The coupled problem's data (its problem class and builder), the relaxation's rows and
    weak duality for a box-bounded LP.
coupled_proof
    The coupled plan's per-mode ball-arithmetic proofs over the frequency interval and the
    gain box, the energy sum bound, the exchange's scan, the infeasibility certificate.
coupled_gap
    :func:`~imsc_opt.robust.gap.robust_gap`: the robust decomposition gap, robust IMSC
    over the certified robust coupled optimum on the same grid, with its front over
    ``delta``.
gap_checks
    Independent checks of the gap (robust IMSC's forces propagated on the coupled
    system, weak duality against its fuel), in the ``robust`` group of ``imsc-opt verify``.
checks
    Independent re-checks of a coupled plan (``expm`` of the whole coupled system at
    random points of the box; the fuel interval from propagated rows), in the ``robust``
    group of ``imsc-opt verify``.
gap
    :func:`~imsc_opt.robust.gap.robust_gap`: the robust decomposition gap, robust IMSC
    over the certified robust coupled optimum on the same grid, with its front over
    ``delta``.
gap_checks
    Independent checks of the gap (robust IMSC's forces propagated on the coupled
    system, weak duality against its fuel), in the ``robust`` group of ``imsc-opt verify``.
checks
    Independent re-checks of a robust plan (exact ``expm`` propagation at frequencies the
    design never used; the fuel certificate re-evaluated), the ``robust`` group of
    ``imsc-opt verify``.
"""

from __future__ import annotations

from imsc_opt.robust.baselines import (
    DerivativeDesign,
    ShapedPlan,
    VerifiedBand,
    insensitivity,
    robust_time_optimal,
    shaped_plan,
    shaper,
    verified_band,
)
from imsc_opt.robust.coupled import CoupledRobustPlan, robust_coupled_optimum
from imsc_opt.robust.coupled_model import CoupledRobustProblem, coupled_problem
from imsc_opt.robust.exchange import (
    FuelInterval,
    RobustInfeasible,
    RobustPlan,
    infeasibility_certificate,
    robust_min_fuel,
    worst_residual,
)
from imsc_opt.robust.front import FrontPoint, RobustFront, robust_front
from imsc_opt.robust.gap import RobustGap, robust_gap, robust_gap_front
from imsc_opt.robust.imsc import RobustImsc, robust_imsc
from imsc_opt.robust.min_time import RobustMinTime, robust_min_time
from imsc_opt.robust.modes import (
    Plan,
    RobustProblem,
    arcs_plan,
    grid_plan,
    residual,
    single_mode,
    two_mass,
)
from imsc_opt.robust.proof import RobustnessProof, prove_robustness

__all__ = ["RobustProblem", "two_mass", "single_mode", "Plan", "grid_plan", "arcs_plan",
           "residual", "RobustnessProof", "prove_robustness", "RobustPlan", "FuelInterval",
           "robust_min_fuel", "worst_residual", "shaper", "insensitivity", "shaped_plan",
           "robust_time_optimal", "DerivativeDesign", "ShapedPlan", "VerifiedBand", "verified_band",
           "robust_front", "RobustFront", "FrontPoint", "infeasibility_certificate",
           "RobustInfeasible", "robust_min_time", "RobustMinTime",
           "robust_imsc", "RobustImsc",
           "robust_gap", "robust_gap_front", "RobustGap",
           "robust_coupled_optimum", "coupled_problem", "CoupledRobustPlan",
           "CoupledRobustProblem"]
