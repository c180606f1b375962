"""Closed-form minimum-fuel modal controls of the IMSC method (report Ch. V, App. B-D).

Every function is pure: inputs in, a :class:`Plan` (or an array-valued solution) out; no
optimisation or transcription solver is used.  State ``x = [xi, xi']``, dynamics
``xi'' + w^2 xi = N``, ``|N| <= Nhat``, fuel ``int |N| dt`` (5.24), time from 0.

Modules
-------
plan
    :class:`Plan` (arcs ``(start, end, level)``, fuel, final time, switch times) and its
    exact arc-by-arc propagation; plans from other sources (:func:`plan_from_arcs`,
    :func:`plan_from_zoh`) are propagated the same way.
rigid
    Double integrator (5.36-5.65, App. B, C): regions, switch curve, minimum time, free,
    fixed and bounded final time, vectorised (:func:`rigid_solve`).
elastic
    Oscillator (5.66-5.111, App. D): fixed-final-time optimum for any horizon at or above
    the minimum time, the time-optimal minimum time, the report's stroke-count plans,
    vectorised (:func:`elastic_solve`, :func:`elastic_strokes`).
audit
    Every printed plan checks itself: exact propagation in scaled variables, terminal
    error against the initial state, fuel against the proven lower bound (``r0 w``,
    ``|xi0'|``), bound and time claims (:func:`audit_plan`, :func:`certified_plan`,
    :func:`audit_design`); a failure raises ``CertificationError`` (exit 3).
bounds
    Weights (5.17-5.19), norm-one and condition numbers of ``C``, modal bounds (5.23).
synthesis
    ``F = C^-1 N`` (2.75) on the exact common grid, actuator fuel, peak ratios, whole-case
    simultaneous-arrival design (:func:`design_case`).
reproduce
    Table 6.2 inverted row by row, and minimum fuel against the LQR design.

Derivations, assumptions and errata: ``reports/minfuel_errata.md``.
"""

from imsc_opt.minfuel.bounds import ModalBounds, modal_bounds, modal_weights
from imsc_opt.minfuel.elastic import (
    ElasticSolution,
    elastic_minimum_time,
    elastic_plan,
    elastic_solve,
    elastic_strokes,
    minimum_strokes,
    stroke_options,
    strokes_for_fuel,
)
from imsc_opt.minfuel.plan import (
    Plan,
    make_plan,
    plan_from_arcs,
    plan_from_zoh,
    propagate_arc,
)
from imsc_opt.minfuel.rigid import (
    RigidSolution,
    rigid_minimum_time,
    rigid_plan,
    rigid_region,
    rigid_solve,
    switch_curve,
)
from imsc_opt.minfuel.synthesis import (
    CaseDesign,
    Synthesis,
    design_case,
    design_modes,
    modal_minimum_time,
    modal_plan,
    synthesise,
)

__all__ = [
    "CaseDesign", "ElasticSolution", "ModalBounds", "Plan", "RigidSolution", "Synthesis",
    "design_case", "design_modes", "elastic_minimum_time", "elastic_plan", "elastic_solve",
    "elastic_strokes", "make_plan", "minimum_strokes", "modal_bounds", "modal_minimum_time",
    "modal_plan", "modal_weights", "plan_from_arcs", "plan_from_zoh", "propagate_arc",
    "rigid_minimum_time", "rigid_plan", "rigid_region", "rigid_solve", "stroke_options",
    "strokes_for_fuel", "switch_curve", "synthesise",
]
