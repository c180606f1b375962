"""The result of one check of ``imsc-opt verify`` (:class:`CheckResult`) and its three
constructors.

Kept apart from the campaign (:mod:`imsc_opt.verify`) so that a check module of any
package (the sensitivity checks included) builds its results without importing the
campaign that imports it (:data:`imsc_opt.verify.CHECK_MODULES`).
"""

from __future__ import annotations

from dataclasses import dataclass

from imsc_opt.results import Result

#: the statuses of a check, in the order the summary counts them
STATUSES = ("pass", "fail", "n/a")
#: how a status is printed in tables (a failure stands out)
STATUS_LABEL = {"pass": "pass", "fail": "FAIL", "n/a": "n/a"}


@dataclass(frozen=True, repr=False)
class CheckResult(Result):
    """One verification result.

    Attributes
    ----------
    name : str
        Dotted name, e.g. ``"modal.orthonormality"``.
    passed : bool
        ``status == "pass"``; kept for compatibility (an ``n/a`` check is not passed).
    error : float
        The measured error (relative unless ``detail`` says otherwise).
    tolerance : float
        The tolerance, argued in the check's docstring.
    detail : str
        One line on what was compared (for ``n/a``: why the check does not apply).
    seconds : float
        Wall time of the check function that produced it.
    status : str
        ``"pass"``, ``"fail"`` or ``"n/a"`` (:data:`STATUSES`).
    """

    _summary = (("name", "name", ""), ("status", "status", ""), ("error", "error", ""),
                ("tolerance", "tolerance", ""))

    name: str
    passed: bool
    error: float
    tolerance: float
    detail: str = ""
    seconds: float = 0.0
    status: str = ""

    def __post_init__(self):
        st = self.status or ("pass" if self.passed else "fail")
        if st not in STATUSES:
            raise ValueError(f"status {st!r}: expected one of {STATUSES}")
        if st == "n/a" and self.passed:
            raise ValueError("an n/a check is never passed")
        if (st == "pass") != bool(self.passed):
            raise ValueError(f"status {st!r} contradicts passed={self.passed}")
        object.__setattr__(self, "status", st)


def check(name: str, error: float, tolerance: float, detail: str = "") -> CheckResult:
    """A :class:`CheckResult` that passes when ``error <= tolerance`` (NaN fails)."""
    error = float(error)
    return CheckResult(name=name, passed=bool(error <= tolerance), error=error,
                       tolerance=float(tolerance), detail=detail)


def not_applicable(name: str, why: str) -> CheckResult:
    """A :class:`CheckResult` with status ``n/a``: the check does not apply to the case.

    Error and tolerance are NaN (nothing was measured); ``why`` says what is missing.
    """
    return CheckResult(name=name, passed=False, error=float("nan"), tolerance=float("nan"),
                       detail=f"not applicable: {why}", status="n/a")


def failed(name: str, why: str) -> CheckResult:
    """A failed :class:`CheckResult` with nothing measured (a crash, an empty result)."""
    return CheckResult(name=name, passed=False, error=float("nan"), tolerance=float("nan"),
                       detail=why, status="fail")
