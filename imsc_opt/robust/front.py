"""The fuel-robustness front: the certified robust minimum fuel against the width of the
frequency interval.

Each point is an independent :func:`~imsc_opt.robust.exchange.robust_min_fuel` on the
interval ``omega0 [1 - delta, 1 + delta]``: either a robust plan with its fuel interval and
its proof, or a proof of infeasibility (a Farkas multiplier,
:func:`~imsc_opt.robust.exchange.infeasibility_certificate`), or "not proven" with the
reason.  Nothing on the front is interpolated.
"""

from __future__ import annotations

from dataclasses import dataclass

from imsc_opt.errors import CertificationError, InputError
from imsc_opt.robust.exchange import robust_min_fuel
from imsc_opt.robust.modes import RobustProblem

__all__ = ["FrontPoint", "RobustFront", "robust_front", "DEFAULT_DELTAS"]

#: The front's default relative frequency errors.
DEFAULT_DELTAS = (0.0, 0.02, 0.05, 0.10, 0.20, 0.30)


@dataclass(frozen=True)
class FrontPoint:
    """One ``delta`` of the front.

    Attributes
    ----------
    delta : float
    status : str
        ``"robust"`` (plan proven, fuel interval certified), ``"infeasible"`` (proven) or
        ``"not proven"``.
    fuel_lower, fuel_upper : float or None
        The certified fuel interval (robust points only).
    max_residual_bound : float or None
        The proof's bound of the residual over the interval (robust points only).
    proof_cells : int
    reason : str
    """

    delta: float
    status: str
    fuel_lower: float | None
    fuel_upper: float | None
    max_residual_bound: float | None
    proof_cells: int
    reason: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class RobustFront:
    """The front (:func:`robust_front`): ``points`` in the order of ``deltas``."""

    problem: RobustProblem
    points: tuple

    def to_dict(self) -> dict:
        return {"problem": self.problem.to_dict(),
                "points": [p.to_dict() for p in self.points]}


def robust_front(problem: RobustProblem, deltas=DEFAULT_DELTAS, *, on_point=None,
                 **options) -> RobustFront:
    """``fuel(delta)`` for the problem on ``omega0 [1 - delta, 1 + delta]``.

    Parameters
    ----------
    problem : RobustProblem
        Everything but the interval (its ``omega0``, horizon, grid, tolerance).
    deltas : sequence of float
        Relative frequency errors, each in ``[0, 1)``.
    on_point : callable, optional
        Called with each :class:`FrontPoint` as it is done (progress).
    **options
        Passed to :func:`~imsc_opt.robust.exchange.robust_min_fuel`.
    """
    w0 = problem.omega0
    out = []
    for d in deltas:
        d = float(d)
        if not 0 <= d < 1:
            raise InputError("delta", "relative frequency errors in [0, 1)", d)
        p = problem.with_band(w0 * (1 - d), w0 * (1 + d))
        try:
            r = robust_min_fuel(p, **options)
        except CertificationError as exc:
            msg = str(exc)
            status = "infeasible" if "infeasible (proven" in msg else "not proven"
            pt = FrontPoint(d, status, None, None, None, 0, msg)
        else:
            fi = r.fuel_interval
            pt = FrontPoint(d, r.status, fi.lower if r.robust else None,
                            fi.upper if r.robust else None,
                            r.proof.max_bound if r.robust else None, r.proof.cells,
                            r.proof.reason)
        out.append(pt)
        if on_point is not None:
            on_point(pt)
    return RobustFront(problem=problem, points=tuple(out))
