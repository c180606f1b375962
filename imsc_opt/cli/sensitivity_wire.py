"""The coupled, perturbed-structure and Monte Carlo parts of ``imsc-opt sensitivity``.

:mod:`imsc_opt.cli.sensitivity_cmd` runs the closed-form modal sensitivities; this module
adds, for every case, the frozen-plan residual of the certified coupled optimum beside
IMSC's (:func:`~imsc_opt.sensitivity.coupled_residual.coupled_residual`); for a case with
fewer actuators than modes (``two_mass``), the coupled time-optimal plan and its
stiffness sensitivity; for a lattice asked ``--parameter stiffness|mass|tension``, the
physically checked +-5 % perturbations and the Monte Carlo; for a modal (Nastran) case,
the per-mode frequency perturbation.  Progress goes to stderr (silenced by ``--quiet``).
"""

from __future__ import annotations

import sys
import time

from imsc_opt.cli.output import fmt, format_table
from imsc_opt.errors import InputError

#: the ``--parameter`` choices that perturb the lattice itself
STRUCTURE_PARAMETERS = ("stiffness", "mass", "tension")
#: the exit status when a physical-coordinate check fails
CHECK_FAILED = 3

UNITS = {"coupled_residual": "energy fractions of E_ref (dimensionless); errors and "
                             "tolerated errors relative (fraction); horizon s",
         "coupled_time_optimal": "switches, t_f, T_lo, T_up s; d_switches, d_t_f s per "
                                 "unit relative stiffness; residual in units of the move",
         "structure_perturbation": "energies as fractions of the perturbed model's "
                                   "initial energy; frequencies rad/s; perturbations "
                                   "relative (fraction)",
         "monte_carlo": "energies as fractions of the initial energy; spread relative"}


class Progress:
    """Step messages on stderr for steps that take seconds (nothing when ``quiet``)."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.t0 = time.perf_counter()

    def __call__(self, msg: str) -> None:
        if not self.quiet:
            print(f"[{time.perf_counter() - self.t0:6.1f} s] {msg}", file=sys.stderr,
                  flush=True)

    def draws(self, done: int, total: int, failed: int, _row) -> None:
        """:func:`~imsc_opt.sensitivity.monte_carlo.monte_carlo`'s progress callback."""
        step = max(1, total // 10)
        if done == total or done % step == 0:
            self(f"Monte Carlo: {done}/{total} draws ({failed} failed)")


def check_options(args) -> None:
    """The Monte Carlo options, refused by name before any work."""
    if args.draws < 1:
        raise InputError("--draws", "a number of draws >= 1", args.draws)
    if not (0 < args.spread < 1):
        raise InputError("--spread", "a relative half-width in (0, 1) (100 % or more is "
                         "no perturbation)", args.spread)


def coupled_results(case, parameter, progress, coupled_only: bool) -> dict:
    """The coupled results of a case: its frozen-plan residuals and, for a coupled-only
    case, the time-optimal stiffness sensitivities."""
    from imsc_opt.sensitivity.coupled_residual import coupled_residual

    out = {}
    if coupled_only:
        if parameter not in (None, "stiffness"):
            raise InputError("--parameter", f"stiffness or none for case '{case.name}' "
                             "(IMSC does not apply: no modal plans to differentiate)",
                             parameter)
        from imsc_opt.sensitivity.coupled_time_optimal import time_optimal_sensitivity

        progress("coupled time-optimal plan and its stiffness sensitivity")
        out["coupled_time_optimal"] = time_optimal_sensitivity(
            case, stretch=((1, 1), (2, 1)))
    progress("certified coupled optimum and IMSC under frequency errors")
    out["coupled_residual"] = coupled_residual(case)
    return out


def structure_results(case, parameter, args, progress) -> dict:
    """The checked +-5 % perturbations of ``parameter`` and the Monte Carlo."""
    from imsc_opt.sensitivity.monte_carlo import monte_carlo
    from imsc_opt.sensitivity.structure_check import STEPS, checked_steps
    from imsc_opt.sensitivity.structure_perturb import _lattice_case, nominal_forces

    _lattice_case(case, "--parameter")
    progress("nominal IMSC plan and certified global optimum")
    nominal = nominal_forces(case)
    runs = []
    for d in STEPS:
        progress(f"{parameter} {100 * d:+g} %: re-analysed modes, physical simulation")
        runs += checked_steps(case, parameter, nominal=nominal, steps=(d,))
    progress(f"Monte Carlo: {args.draws} draws, +-{100 * args.spread:g} % on Dask")
    mc = monte_carlo(case.name, draws=args.draws, spread=args.spread,
                     progress=progress.draws)
    return {"structure_perturbation": runs, "monte_carlo": mc}


def frequency_results(case, perturbation, progress) -> dict:
    """The nominal plans on the modal case with every frequency scaled by ``1 +- p``."""
    from imsc_opt.sensitivity.structure_frequency import frequency_perturbation
    from imsc_opt.sensitivity.structure_perturb import nominal_forces

    progress("nominal plans; every mode's frequency perturbed")
    nominal = nominal_forces(case)
    return {"frequency_perturbation": [frequency_perturbation(case, d, nominal=nominal)
                                       for d in (-perturbation, perturbation)]}


def failed_checks(extra: dict) -> list:
    """The physical-coordinate checks that failed."""
    return [c for _, checks in extra.get("structure_perturbation", ()) for c in checks
            if not c.passed]


def to_json(extra: dict) -> dict:
    """The extra results as the JSON's top-level keys (schema in :data:`UNITS`)."""
    out = {}
    if "coupled_residual" in extra:
        d = extra["coupled_residual"].to_dict()
        d.pop("arcs", None)
        out["coupled_residual"] = d
    if "coupled_time_optimal" in extra:
        out["coupled_time_optimal"] = extra["coupled_time_optimal"].to_dict()
    if "structure_perturbation" in extra:
        runs = extra["structure_perturbation"]
        out["structure_perturbation"] = [r.to_dict() for r, _ in runs]
        out["checks"] = [[c.to_dict() for c in ch] for _, ch in runs]
        out["monte_carlo"] = extra["monte_carlo"].to_dict()
    if "frequency_perturbation" in extra:
        out["frequency_perturbation"] = [r.to_dict()
                                         for r in extra["frequency_perturbation"]]
    out["extra_units"] = {k: v for k, v in UNITS.items() if k in out}
    return out


def _pct(v) -> str:
    return "not reached within 50 %" if v is None else f"{100 * v:+.3g} %"


def print_results(extra: dict) -> None:
    """The tables of the extra results (every number printed is checked where it is
    computed, or labelled)."""
    t = extra.get("coupled_time_optimal")
    if t is not None:
        _print_time_optimal(t)
    for r, checks in extra.get("structure_perturbation", ()):
        _print_structure(r, checks)
    if "monte_carlo" in extra:
        _print_monte_carlo(extra["monte_carlo"])
    for r in extra.get("frequency_perturbation", ()):
        d = r.perturbation["frequency"][0]
        print(f"\nevery frequency {100 * d:+g} %: controlled residual IMSC "
              f"{fmt(r.imsc.controlled, 4)}, global {fmt(r.global_optimum.controlled, 4)}"
              f"; uncontrolled IMSC {fmt(r.imsc.uncontrolled, 4)} (fractions of the "
              "initial energy; exact modal propagation, not independently checked)")
    c = extra.get("coupled_residual")
    if c is not None:
        _print_coupled_residual(c, "coupled_time_optimal" in extra)


def _print_time_optimal(t) -> None:
    p = t.plan
    lo = "no lower certificate" if t.T_lo is None else fmt(t.T_lo, 7)
    print(f"\ncoupled time-optimal plan: t_f = {p.t_f:.6f} s in the proven bracket "
          f"[{lo}, {fmt(t.T_up, 7)}], terminal error {p.terminal_error:.2e}")
    if not t.valid:
        print(f"no derivatives: {t.message}")
        return
    rows = [[f"t{j + 1}", fmt(s, 6), fmt(d, 5), fmt(f, 5)]
            for j, (s, d, f) in enumerate(zip(p.switches, t.d_switches, t.fd_switches))]
    rows.append(["t_f", fmt(p.t_f, 6), fmt(t.d_t_f, 5), fmt(t.fd_t_f, 5)])
    print(format_table(["switch", "t (s)", "dt/dk (IFT)",
                        f"dt/dk (central difference, h = {t.fd_step:g})"], rows, "<>>>"))
    print(f"largest |IFT - central difference| = {t.fd_error:.2e} s")
    print(f"frozen switches: residual = {t.residual_slope:.4g} |dk| x move (first order; "
          f"{t.residual_measure})")
    rows = [[f"{100 * ds:+g} %", fmt(ex, 4), fmt(fo, 4)] for ds, ex, fo in
            t.residual_points]
    print(format_table(["dk", "exact", "first order"], rows, ">>>"))


def _print_structure(r, checks) -> None:
    (name, d), = [(k, v) for k, v in r.perturbation.items() if v]
    shift = [f / n - 1 for f, n in zip(r.frequencies, r.nominal_frequencies) if n > 0]
    ok = all(c.passed for c in checks)
    err = max(c.error for c in checks)
    print(f"\n{name} {100 * d:+g} %: frequencies {100 * min(shift):+.3g} .. "
          f"{100 * max(shift):+.3g} %; controlled residual IMSC "
          f"{fmt(r.imsc.controlled, 4)}, global {fmt(r.global_optimum.controlled, 4)}; "
          f"uncontrolled IMSC {fmt(r.imsc.uncontrolled, 4)}, global "
          f"{fmt(r.global_optimum.uncontrolled, 4)}; spillover IMSC "
          f"{fmt(r.imsc.spillover, 4)}, global {fmt(r.global_optimum.spillover, 4)}; "
          f"coupling {fmt(r.coupling, 3)}, gain error {fmt(r.gain_error, 3)}")
    print(f"  {'checked' if ok else 'CHECK FAILED'}: physical simulation within "
          f"{checks[0].tolerance:g} (largest difference {err:.1e})")


def _print_monte_carlo(mc) -> None:
    s = mc.summary
    print(f"\nMonte Carlo: {mc.draws} draws, {', '.join(mc.parameters)} uniform +-"
          f"{100 * mc.spread:g} % (seed {mc.seed}), {mc.n_failed} failed; controlled "
          f"residual energy (fraction of the initial energy)")
    rows = []
    for plan in ("imsc", "global"):
        st = s[f"{plan}_controlled"]
        frac = s[f"{plan}_fraction_above"]
        rows.append([plan, fmt(st["median"], 4), fmt(st["p95"], 4), fmt(st["max"], 4),
                     "-" if frac is None else fmt(frac, 3)])
    print(format_table(["plan", "median", "p95", "max",
                        f"fraction above {mc.tolerance:g}"], rows, "<>>>>"))
    print("each draw checked through the same propagation as the checked runs above; "
          "the distribution itself is not checked")


def _print_coupled_residual(c, coupled_only: bool) -> None:
    print(f"\nfrozen-plan residual, certified coupled optimum beside IMSC (horizon "
          f"{fmt(c.horizon)} s; {c.reference}; exact propagation)")
    rows = [[r.plan, r.scenario, _pct(r.tolerated_below), _pct(r.tolerated_above)]
            for r in c.rows]
    print(format_table(["plan", "scenario",
                        f"tolerated below ({100 * c.tolerance:g} %)",
                        f"tolerated above ({100 * c.tolerance:g} %)"], rows, "<<>>"))
    if c.imsc_message and not coupled_only:
        print(c.imsc_message)


def extra_figures(extra: dict, directory) -> list:
    """The Monte Carlo histogram and the coupled residual curves, where computed."""
    from imsc_opt.report.sensitivity_figures import coupled_residual_figure
    from imsc_opt.sensitivity.monte_carlo import plot_monte_carlo

    paths = []
    if "monte_carlo" in extra:
        paths.append(plot_monte_carlo(extra["monte_carlo"], directory))
    if "coupled_residual" in extra:
        paths.append(coupled_residual_figure(extra["coupled_residual"], directory))
    return paths
