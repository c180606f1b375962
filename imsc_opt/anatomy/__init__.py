"""The anatomy of the decomposition gap (issue 10, sections 1-2).

The ratio ``J_imsc / J_global`` of :mod:`imsc_opt.gap` is split into its two causes, each
certified (report Ch. V.1, 5.1-5.24):

* :mod:`~imsc_opt.anatomy.box`: ``J_box``, the minimum actuator fuel under the actuator
  bounds (5.4) **and** the modal box ``|(C F)_r| <= Nhat_r`` (5.23) that IMSC imposes,
  with a feasible upper bound and a continuous-time Lagrangian lower bound;
* :mod:`~imsc_opt.anatomy.allocation`: the modal bounds allocated to minimise the
  closed-form design's actuator fuel under ``|C^-1| Nhat <= M``;
* :mod:`~imsc_opt.anatomy.min_time`: the minimum times of IMSC (5.23 and allocated) and
  of the coupled problem, with a Farkas certificate that a shorter horizon is infeasible;
* :mod:`~imsc_opt.anatomy.ladder`: everything for one case and horizon
  (:func:`~imsc_opt.anatomy.ladder.gap_anatomy`).

Every integral of a switching function over time is bounded rigorously by
:mod:`~imsc_opt.optimum.integrals`.
"""
