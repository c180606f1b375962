"""Minimum fuel as CasADi/IPOPT nonlinear programs: direct transcription and switch times.

Two transcriptions of a :class:`~imsc_opt.optimum.fuel_problem.FuelProblem`:

* :func:`solve_fuel_nlp` -- multiple shooting on ``K`` equal steps: states at every grid
  point and split controls ``u = u+ - u-`` (``0 <= u+-, <= M``) are the variables, the
  shooting constraints ``x_{k+1} = Ad x_k + Bd (u+_k - u-_k)`` use the exact ZOH maps,
  the objective ``sum_k h w^T (u+_k + u-_k)`` is smooth (no ``|.|``: IPOPT needs
  derivatives).  The same discrete problem as the LP, solved independently.
* :func:`refine_switch_times` -- given an arc structure (per input, a sequence of levels,
  e.g. from :func:`~imsc_opt.optimum.lp.lp_arcs` or any plan), the arc durations are
  the variables and the terminal state is propagated **exactly** in closed form, so the
  optimum is the continuous one for that structure and switch times are resolved to
  IPOPT's tolerance, not to a grid.  Optionally with free final time and the cost
  ``fuel + k T``.

Multipliers (package convention, :mod:`~imsc_opt.optimum.fuel_problem`: Lagrangian
``J + nu^T (x(T) - x_T)``).  CasADi's ``lam_g`` enters its Lagrangian as
``f + lam_g^T g``; with the terminal constraint written ``g = x(T) - x_T`` it is ``nu``
itself (checked by the tests on the double integrator, whose costate is linear in ``t``
with known slope).  In the multiple-shooting NLP the multiplier ``lambda_{k+1}`` of
``x_{k+1} - Ad x_k - Bd u_k = 0`` (and ``lambda_0`` of ``x_0 - x0 = 0``) gives the
costate at the grid points, ``p(t_k) = -lambda_k`` (stationarity in ``x_K``:
``lambda_K + nu = 0``; in ``x_k``: ``lambda_k = Ad^T lambda_{k+1}``).

Exact propagation in the switch-time NLP, by superposition (the inputs' arcs need not
share switch times, so no ordering of switch times across inputs enters):

    x(T) = expm(A T) x0 + sum_i sum_j l_ij [F_i(tau_i,j-1) - F_i(tau_ij)],
    F_i(tau) = int_0^tau expm(A s) ds b_i,   tau_ij = sum_{j' > j} d_ij'

(``tau_ij`` is the time left after arc ``j`` of input ``i``).  CasADi has no symbolic
matrix exponential here (its ``expm`` needs the absent SLICOT plugin), so ``A`` must be
made of uncoupled blocks, detected in any state order (:func:`modal_blocks`): undamped
modes ``[[0, 1], [-w^2, 0]]`` (``expm = [[c, s/w], [-w s, c]]``,
``int expm = [[s/w, (1-c)/w^2], [-(1-c), s/w]]``, ``1 - c = 2 sin^2(w tau / 2)`` without
cancellation), double integrators (``[[1, tau], [0, 1]]``, ``[[tau, tau^2/2], [0, tau]]``)
and scalars ``a`` (``e^(a tau)``, ``expm1(a tau)/a``).  The input matrix ``B`` is
arbitrary (coupled actuators ``B = [0; C]``).

Modules
-------
ipopt
    IPOPT options and status checks.
shooting
    :func:`solve_fuel_nlp`, multiple shooting.
switch_times
    :func:`refine_switch_times`, exact propagation.
certified
    :func:`certified_switch_times`.
"""

from imsc_opt.optimum.nlp.certified import (
    ADAPTIVE_MU,
    FUEL_TIE,
    ROUNDS,
    SEARCH_WIDTH,
    Candidate,
    CertifiedOptimum,
    certified_switch_times,
    enrich,
)
from imsc_opt.optimum.nlp.ipopt import (
    IPOPT_LP_DEFAULTS,
    IPOPT_SWITCH_DEFAULTS,
    RESIDUAL_TOL,
)
from imsc_opt.optimum.nlp.shooting import (
    FuelNLPResult,
    solve_fuel_nlp,
)
from imsc_opt.optimum.nlp.switch_times import (
    SwitchTimeResult,
    arcs_from_lp,
    refine_switch_times,
)

__all__ = [
    "ADAPTIVE_MU",
    "Candidate",
    "CertifiedOptimum",
    "FUEL_TIE",
    "FuelNLPResult",
    "IPOPT_LP_DEFAULTS",
    "IPOPT_SWITCH_DEFAULTS",
    "RESIDUAL_TOL",
    "ROUNDS",
    "SEARCH_WIDTH",
    "SwitchTimeResult",
    "arcs_from_lp",
    "certified_switch_times",
    "enrich",
    "refine_switch_times",
    "solve_fuel_nlp",
]
