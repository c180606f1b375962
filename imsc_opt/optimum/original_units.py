"""Results in the problem's own units: a scaled solve mapped back and certified again.

The solvers run on the problem in the powers-of-two units of
:func:`~imsc_opt.optimum.scaling.transcription_scaling`; this module maps their answers
back and recomputes the certificate on the *original* problem (:func:`recertify`), and
solves the LP in scaled units with the result in original ones (:func:`solve_lp`).
"""

from __future__ import annotations

from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.optimum.scaling import Scaling, transcription_scaling


def recertify(scaling: Scaling, cert, **kw):
    """The certificate of a scaled solution, recomputed on the original problem.

    Parameters
    ----------
    scaling : Scaling
    cert : Certificate
        Of ``scaling.problem`` (:func:`~imsc_opt.optimum.certificate.certify`).
    **kw
        Passed to :func:`~imsc_opt.optimum.certificate.certify` (``width_tol``, ...).

    Returns
    -------
    Certificate
        ``certify(original, mapped arcs, mapped nu)`` with the same number of cells: the
        upper bound by exact propagation and correction in original units, the lower
        bound the dual function of the original problem.  ``cert`` itself when the
        scaling is the identity.
    """
    from imsc_opt.optimum.certificate import certify

    if scaling.identity:
        return cert
    return certify(scaling.original, scaling.arcs(cert.upper.arcs), scaling.nu(cert.nu),
                   cells=int(cert.lower.cells), **kw)


def solve_lp(problem: FuelProblem, K: int, **kw):
    """:func:`~imsc_opt.optimum.lp.solve_fuel_lp` on the scaled problem, in original
    units (:meth:`Scaling.lp_result`; an infeasible horizon restated by
    :meth:`Scaling.infeasible`).  ``**kw`` are passed on (solver, minimum_time, ...)."""
    from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError
    from imsc_opt.optimum.lp import solve_fuel_lp

    sc = transcription_scaling(problem)
    try:
        return sc.lp_result(solve_fuel_lp(sc.problem, K, **kw))
    except InfeasibleHorizonError as exc:
        raise sc.infeasible(exc) from exc
