"""The verification campaign run by ``imsc-opt verify``.

A *check* compares a closed form or a model property with an independent numerical
counterpart and returns a :class:`CheckResult` (measured error, tolerance, pass/fail).
Checks never recompute the law they check.  Each area contributes a module listed in
:data:`CHECK_MODULES` that exposes ``CHECKS``, a list of functions ``(ctx) -> CheckResult``
or ``(ctx) -> list[CheckResult]``.
"""

from __future__ import annotations

import importlib
import time
import traceback
from dataclasses import dataclass, field
from functools import cached_property

from imsc_opt.cases import Case, load_case
from imsc_opt.errors import InputError

CHECK_MODULES = [
    "imsc_opt.verify.structure_checks",
    "imsc_opt.verify.actuator_checks",
    "imsc_opt.verify.lqr_checks",
    "imsc_opt.verify.minfuel_checks",
    "imsc_opt.verify.gap_checks",
    "imsc_opt.verify.transcription_checks",
]


@dataclass(frozen=True)
class CheckResult:
    """One verification result.

    Attributes
    ----------
    name : str
        Dotted name, e.g. ``"modal.orthonormality"``.
    passed : bool
        ``error <= tolerance`` (or the check's own verdict where it is qualitative).
    error : float
        The measured error (relative unless ``detail`` says otherwise).
    tolerance : float
        The tolerance, argued in the check's docstring.
    detail : str
        One line on what was compared.
    """

    name: str
    passed: bool
    error: float
    tolerance: float
    detail: str = ""
    seconds: float = 0.0


def check(name: str, error: float, tolerance: float, detail: str = "") -> CheckResult:
    """A :class:`CheckResult` that passes when ``error <= tolerance`` (NaN fails)."""
    error = float(error)
    return CheckResult(name=name, passed=bool(error <= tolerance), error=error,
                       tolerance=float(tolerance), detail=detail)


class Context:
    """Lazily computed objects shared by the checks of one case."""

    def __init__(self, case: Case):
        self.case = case

    @cached_property
    def structure(self):
        return self.case.structure()

    @cached_property
    def modal(self):
        from imsc_opt.modal import modal_analysis

        return modal_analysis(self.structure, min(self.case.n_modes, self.structure.n_dof))

    @cached_property
    def setup(self):
        from imsc_opt.control_setup import control_setup

        return control_setup(self.case, structure=self.structure, modal=self.modal)

    @cached_property
    def gap(self):
        from imsc_opt.gap import optimality_gap

        return optimality_gap(setup=self.setup, residual_modes=False, with_lqr=False)


@dataclass(frozen=True)
class CampaignResult:
    """All check results of a campaign on one case."""

    case: str
    checks: tuple = field(default_factory=tuple)
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)


def all_checks() -> list:
    fns = []
    for mod in CHECK_MODULES:
        fns.extend(importlib.import_module(mod).CHECKS)
    return fns


def run_campaign(case: Case | str | None = None, progress=None) -> CampaignResult:
    """Run every registered check on a case.

    Parameters
    ----------
    case : Case or str, optional
        Default: the packaged Ch. VI case.
    progress : callable, optional
        Called as ``progress(k, n, name)`` before each check function runs.

    A check that raises is reported as failed with the exception in ``detail``, never
    silently dropped.  The case's ``check_groups`` select checks by the first part of
    their name (``structure``, ``modal``, ``actuators``, ``lqr``, ...), and its
    ``tolerances`` override a check's tolerance by full name.
    """
    case = case if isinstance(case, Case) else load_case(case)
    ctx = Context(case)
    fns = all_checks()
    results = []
    produced = set()
    t_start = time.perf_counter()
    for k, fn in enumerate(fns):
        name = f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__name__}"
        if progress is not None:
            progress(k, len(fns), name)
        t0 = time.perf_counter()
        try:
            out = fn(ctx)
        except Exception as exc:  # a crashing check is a failed check, with its reason
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            out = CheckResult(name=name, passed=False, error=float("nan"),
                              tolerance=float("nan"), detail=f"raised {tb}")
        dt = time.perf_counter() - t0
        for r in out if isinstance(out, list) else [out]:
            produced.add(r.name)
            group = r.name.split(".", 1)[0]
            if case.check_groups is not None and group not in case.check_groups:
                continue
            if r.name in case.tolerances:  # the case file's override
                tol = float(case.tolerances[r.name])
                r = CheckResult(r.name, bool(r.error <= tol), r.error, tol,
                                r.detail + " (tolerance from the case file)")
            results.append(CheckResult(r.name, r.passed, r.error, r.tolerance, r.detail, dt))
    unknown = set(case.tolerances) - produced
    if unknown:
        raise InputError(f"case {case.name}: checks.tolerances key '{sorted(unknown)[0]}'",
                         f"the name of a check (known: {', '.join(sorted(produced))})")
    return CampaignResult(case=case.name, checks=tuple(results),
                          seconds=time.perf_counter() - t_start)
