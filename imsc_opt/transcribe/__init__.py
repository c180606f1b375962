"""The numerical side of the LQR verification, and the exact discretisation it shares.

Nothing in this package imports a closed-form law (:mod:`imsc_opt.lqr`,
:mod:`imsc_opt.minfuel`): a verification compares the two, so the numerical side must
never call what it checks.  The certified minimum-fuel optimum is its own package,
:mod:`imsc_opt.optimum`, which builds on :mod:`~imsc_opt.transcribe.discretize` and
:mod:`~imsc_opt.transcribe.blocked` from here.

Modules
-------
discretize
    Exact zero-order-hold maps (:func:`zoh`) and exact LQ step weights by Van Loan's
    method (:func:`zoh_cost`), ZOH trajectories (:func:`zoh_states`).
blocked
    Row-blocked matrix products (bounded memory for the long condensed matrices).
riccati
    CARE by scipy (:func:`care_scipy`), a high-precision mpmath reference
    (:func:`care_mpmath`) and residuals evaluated in double or mpmath
    (:func:`riccati_residual`).
lq
    Finite-horizon LQ with piecewise-constant inputs: cvxpy QP (:func:`solve_lq_qp`),
    CasADi/IPOPT NLP (:func:`solve_lq_nlp`) and the discrete Riccati recursion
    (:func:`discrete_riccati_cost`).

The other module paths of this package (``fuel_problem``, ``lp``, ``dual``, ``nlp``, ...)
are the old homes of :mod:`imsc_opt.optimum`'s modules: they still serve their names,
with a :class:`DeprecationWarning` naming the new path, until the next release.

The names are loaded lazily, so ``import imsc_opt.transcribe.discretize`` does not pull in
cvxpy or CasADi.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "zoh": "discretize",
    "zoh_cost": "discretize",
    "zoh_states": "discretize",
    "CareResult": "riccati",
    "care_scipy": "riccati",
    "care_mpmath": "riccati",
    "riccati_residual": "riccati",
    "LQProblem": "lq",
    "LQResult": "lq",
    "discretize_lq": "lq",
    "solve_lq_qp": "lq",
    "solve_lq_nlp": "lq",
    "discrete_riccati_cost": "lq",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
