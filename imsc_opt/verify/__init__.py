"""The verification campaign run by ``imsc-opt verify``.

A *check* compares a closed form or a model property with an independent numerical
counterpart and returns a :class:`CheckResult` (measured error, tolerance, status).
Checks never recompute the law they check.  A check has one of three statuses:
``"pass"`` (``error <= tolerance``), ``"fail"`` (otherwise, NaN included, and any check
that raised or returned nothing), and ``"n/a"``, for a check that does not apply to the
case (no actuators, no lattice grid, a table of another case): it is shown and counted
separately, never as a pass.  A campaign *passes* (exit 0) when no check fails; its
summary states how many were not applicable.

``n/a`` cannot hide a check that never measures anything: on the cases of
:data:`ALL_APPLY` (the report's own Ch. VI case, to which every check applies) an ``n/a``
result is a failure, and on any case a group whose every result is ``n/a`` is listed as
*not verified* (:attr:`CampaignResult.not_verified`, printed by ``imsc-opt verify`` and
in its JSON): nothing in that area was checked for the case, which the exit status alone
does not say.  Each area contributes a module listed in
:data:`CHECK_MODULES` that exposes ``CHECKS``, a list of functions ``(ctx) -> CheckResult``
or ``(ctx) -> list[CheckResult]``, and may expose ``PRECHECKS``, functions ``(ctx) ->
None`` that :func:`prepare` runs before any check (a size beyond the resource budget is
refused there, not met minutes into the campaign).
"""

from __future__ import annotations

import importlib
import time
import traceback
from dataclasses import dataclass, field
from functools import cached_property

from imsc_opt.case import ImscNotApplicable
from imsc_opt.cases import Case, ModalCaseError, load_case
from imsc_opt.errors import InputError
from imsc_opt.results import Result
from imsc_opt.verify.result import (  # noqa: F401 -- re-exported
    STATUS_LABEL,
    STATUSES,
    CheckResult,
    check,
    failed,
    not_applicable,
)

CHECK_MODULES = [
    "imsc_opt.verify.structure_checks",
    "imsc_opt.verify.actuator_checks",
    "imsc_opt.verify.lqr_checks",
    "imsc_opt.verify.minfuel_checks",
    "imsc_opt.verify.weights_checks",
    "imsc_opt.verify.gap_checks",
    "imsc_opt.verify.gap_path_checks",
    "imsc_opt.verify.anatomy_checks",
    "imsc_opt.verify.transcription_checks",
    "imsc_opt.sensitivity.checks",
    "imsc_opt.sensitivity.coupled_checks",
    "imsc_opt.robust.checks",
    "imsc_opt.robust.imsc_checks",
    "imsc_opt.robust.coupled_checks",
    "imsc_opt.robust.gap_checks",
]

#: cases to which every check applies: there an ``n/a`` result fails (module docstring)
ALL_APPLY = ("ch6",)
class Context:
    """Lazily computed objects shared by the checks of one case."""

    def __init__(self, case: Case):
        self.case = case

    @cached_property
    def structure(self):
        return self.case.structure()

    @cached_property
    def modal(self):
        if self.case.is_modal:
            return self.setup.modal
        from imsc_opt.modal import modal_analysis

        return modal_analysis(self.structure, self.case.computed_modes(self.structure.n_dof))

    @cached_property
    def setup(self):
        from imsc_opt.control_setup import control_setup

        if self.case.is_modal:  # no M and K: the modes come from the case's modal file
            return control_setup(self.case)
        return control_setup(self.case, structure=self.structure, modal=self.modal)

    @cached_property
    def robust_coupled(self):
        """The case's robust coupled plan at the verify settings (+-5 % frequencies,
        epsilon 0.01, nominal gains, :data:`imsc_opt.robust.coupled_checks.VERIFY_STEPS`
        steps), shared by the coupled and the gap checks; raises as
        :func:`~imsc_opt.robust.coupled.robust_coupled_optimum` does."""
        from imsc_opt.robust.coupled import coupled_problem, robust_coupled_optimum
        from imsc_opt.robust.coupled_checks import VERIFY_STEPS

        return robust_coupled_optimum(coupled_problem(self.case.name, delta=0.05,
                                                      steps=VERIFY_STEPS,
                                                      setup=self.setup))

    @cached_property
    def gap(self):
        from imsc_opt.gap import optimality_gap

        return optimality_gap(setup=self.setup, residual_modes=False, with_lqr=False,
                              anatomy=False)  # the anatomy checks compute their own


@dataclass(frozen=True, repr=False)
class CampaignResult(Result):
    """All check results of a campaign on one case."""

    _summary = (("case", "case", ""), ("checks", "checks", ""), ("counts", "counts", ""),
                ("passed", "passed", ""), ("seconds", "seconds", "s"))
    _table = "checks"

    case: str
    checks: tuple = field(default_factory=tuple)
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        """No check failed (``n/a`` checks are not failures, and not passes either)."""
        return not any(c.status == "fail" for c in self.checks)

    def counts(self) -> dict:
        """``{"pass": n, "fail": n, "n/a": n}``."""
        return {s: sum(c.status == s for c in self.checks) for s in STATUSES}

    @property
    def not_verified(self) -> tuple:
        """The groups (first part of the names) whose every result is ``n/a``."""
        return not_verified_groups(self.checks)


def not_verified_groups(checks) -> tuple:
    """The groups of ``checks`` (results with ``name`` and ``status``, objects or dicts) in
    which no result passed or failed: every one was ``n/a``; in order of appearance."""
    seen: dict = {}
    for c in checks:
        name, status = (c["name"], c["status"]) if isinstance(c, dict) else (c.name, c.status)
        g = name.split(".", 1)[0]
        seen[g] = seen.get(g, True) and status == "n/a"
    return tuple(g for g, all_na in seen.items() if all_na)


def summary_line(counts: dict) -> str:
    """``"40 passed, 0 failed, 1 not applicable"`` from :meth:`CampaignResult.counts`."""
    return (f"{counts['pass']} passed, {counts['fail']} failed, "
            f"{counts['n/a']} not applicable")


def all_checks() -> list:
    fns = []
    for mod in CHECK_MODULES:
        fns.extend(importlib.import_module(mod).CHECKS)
    return fns


def check_groups_of(fn) -> tuple | None:
    """The groups (first part of the names) a check function's results belong to: the
    module's ``GROUPS``, else its name without ``_checks``; None for a function outside
    the registered modules (always run)."""
    mod = importlib.import_module(fn.__module__)
    if fn.__module__ not in CHECK_MODULES:
        return None
    return tuple(getattr(mod, "GROUPS", (fn.__module__.rsplit(".", 1)[-1]
                                          .removesuffix("_checks"),)))


def prepare(case: Case | str | None = None) -> Context:
    """Load a case and validate what every IMSC check needs, before any check runs.

    A case with an actuator set must give a regular participation matrix ``C`` (4.9) on
    the grid (IMSC inverts it, 2.75): an off-grid, duplicated or singular set is bad
    input (:class:`~imsc_opt.errors.InputError`, exit 2), not a campaign of failed checks.
    A bare model (no actuators) is checked for what it has; the IMSC checks say ``n/a``,
    as on a case IMSC does not apply to (``actuators.coupled_only``).  A check module's
    ``PRECHECKS`` (functions ``(ctx) -> None`` raising InputError) run
    here, for the groups the case selects: the largest transcription, the finite-horizon
    LQ check's QP, is sized against the resource budget
    (:func:`~imsc_opt.verify.lqr_checks.check_finite_horizon_size`).
    """
    case = load_case(case)
    ctx = Context(case)
    if (case.actuators or case.actuator_dofs) and not case.coupled_only:
        ctx.setup  # noqa: B018 -- raises InputError for a set IMSC cannot use
        for mod in CHECK_MODULES:  # the modules' sizes and inputs, before any check runs
            for fn in getattr(importlib.import_module(mod), "PRECHECKS", ()):
                groups = check_groups_of(fn)
                if case.check_groups is None or groups is None or \
                        set(groups) & set(case.check_groups):
                    fn(ctx)
    return ctx


def run_campaign(case: Case | str | Context | None = None, progress=None) -> CampaignResult:
    """Run every registered check on a case.

    Parameters
    ----------
    case : Case, str, path-like or Context, optional
        Any form :func:`~imsc_opt.cases.load_case` accepts (``"ch6"``, a :class:`Case`,
        the path of a case file; default the packaged Ch. VI case), or a
        :class:`Context` from :func:`prepare`.
    progress : callable, optional
        Called as ``progress(k, n, name)`` before each check function runs.

    A check that raises, or returns no result, is reported as failed with the reason in
    ``detail`` (named ``group.function``), never silently dropped.  The case's
    ``check_groups`` select checks by the first part of their name (``structure``,
    ``modal``, ``actuators``, ``lqr``, ...; the functions of a deselected group are not
    run), and its ``tolerances`` override a check's tolerance by full name (never for an
    ``n/a`` check: nothing was measured).  On a case of :data:`ALL_APPLY` an ``n/a``
    result is reported as failed, with its reason.
    """
    ctx = case if isinstance(case, Context) else Context(load_case(case))
    case = ctx.case
    fns = all_checks()
    results = []
    produced = set()
    t_start = time.perf_counter()
    for k, fn in enumerate(fns):
        groups = check_groups_of(fn)
        name = f"{groups[0] if groups else fn.__module__.rsplit('.', 1)[-1]}.{fn.__name__}"
        if progress is not None:
            progress(k, len(fns), name)
        if (case.check_groups is not None and groups is not None
                and not set(groups) & set(case.check_groups)):
            continue  # deselected by the case file: not run, not reported
        t0 = time.perf_counter()
        try:
            out = fn(ctx)
        except ModalCaseError as exc:  # needs M and K, which a modal case has not
            out = not_applicable(name, str(exc))
        except ImscNotApplicable as exc:  # needs one actuator per controlled mode
            out = not_applicable(name, exc.short)
        except Exception as exc:  # a crashing check is a failed check, with its reason
            tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
            out = failed(name, f"raised {tb}")
        dt = time.perf_counter() - t0
        out = out if isinstance(out, list) else [out]
        if not out or not all(isinstance(r, CheckResult) for r in out):
            out = [failed(name, f"the check returned {out!r} instead of results")]
        for r in out:
            produced.add(r.name)
            group = r.name.split(".", 1)[0]
            if case.check_groups is not None and group not in case.check_groups:
                continue
            if r.status == "n/a" and case.name in ALL_APPLY:
                r = failed(r.name, f"{r.detail}; but every check applies to case "
                                   f"{case.name}: one that does not verifies nothing")
            if r.name in case.tolerances and r.status != "n/a":  # the case file's override
                tol = float(case.tolerances[r.name])
                r = CheckResult(r.name, bool(r.error <= tol), r.error, tol,
                                r.detail + " (tolerance from the case file)")
            results.append(CheckResult(r.name, r.passed, r.error, r.tolerance, r.detail, dt,
                                       r.status))
    unknown = set(case.tolerances) - produced
    if case.check_groups is not None:  # a deselected group's checks were not run
        unknown = {k for k in unknown if k.split(".", 1)[0] in case.check_groups}
    if unknown:
        raise InputError(f"case {case.name}: checks.tolerances key '{sorted(unknown)[0]}'",
                         f"the name of a check (known: {', '.join(sorted(produced))})")
    return CampaignResult(case=case.name, checks=tuple(results),
                          seconds=time.perf_counter() - t_start)
