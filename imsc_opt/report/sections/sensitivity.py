"""The report section ``sensitivity``: how fragile the minimum-fuel plans are (Ch. VII).

The numbers are the ones ``imsc-opt sensitivity CASE`` prints, from the same library calls
with the command's default settings (:data:`~imsc_opt.sensitivity.LEVEL`,
:data:`~imsc_opt.sensitivity.PERTURBATION`, :data:`~imsc_opt.sensitivity.NEAR`), formatted
by the same :func:`~imsc_opt.formatting.fmt`:

* the tolerated relative frequency error of every excited elastic controlled mode (the
  plan applied with its switch times frozen leaves 1 % of the mode's initial energy) and
  the range over which the first and second order offset predictor is proven accurate;
* the timing-jitter budget (the tightest switch of every mode);
* the residual energy against ``d omega / omega`` of every controlled mode's IMSC plan,
  and of the certified coupled optimum beside IMSC
  (:func:`~imsc_opt.sensitivity.coupled_residual.coupled_residual`), as figures with the
  coupled table;
* the switch-time derivatives with respect to the frequency, as a figure;
* on a lattice, the nominal plans on the structure with its beam stiffness, block mass
  and cable tension each perturbed by -5 % and +5 % (what ``--parameter stiffness|mass|
  tension`` prints, every run checked against the physical simulation); on a modal
  case, every frequency perturbed;
* the Monte Carlo summary and histogram when the report run has one
  (``imsc-opt report --monte-carlo DRAWS``), otherwise the command that makes it.
"""

from __future__ import annotations

from imsc_opt.formatting import fmt
from imsc_opt.report.document import Figure, Section, Table, Unavailable, section

TITLE = "Sensitivity of the minimum-fuel plans (Ch. VII)"


def _pct(v) -> str:
    """A relative error as the command prints it (``None``: not reached)."""
    return "not reached within 50 %" if v is None else f"{100 * v:+.3g}"


def case_sensitivity(ctx):
    """``(design, CaseSensitivity)`` of the report's case: the results ``imsc-opt
    verify`` checks (:func:`imsc_opt.sensitivity.checks.case_results`, the command's
    defaults); raises :class:`Unavailable` where IMSC does not apply."""
    from imsc_opt.case import ImscNotApplicable
    from imsc_opt.sensitivity.checks import case_results

    try:
        return case_results(ctx)
    except ImscNotApplicable as e:
        raise Unavailable(f"{e.short} (`imsc-opt sensitivity {ctx.case.name}` gives the "
                          "coupled results)") from e


def tolerance_table(res) -> Table:
    """The tolerated-error table of ``imsc-opt sensitivity``, with units."""
    rows = [[m.sensitivity.mode, fmt(m.sensitivity.omega), fmt(100 * m.tolerance.minus, 4),
             fmt(100 * m.tolerance.plus, 4), fmt(100 * m.validity[0], 3),
             fmt(100 * m.validity[1], 3)] for m in res.modes if m.tolerance is not None]
    return Table(["mode (#)", "ω (rad/s)", "ε- (%)", "ε+ (%)", "1st order ok to (%)",
                  "2nd order ok to (%)"], rows,
                 caption=f"Tolerated relative frequency error: the plan, switches frozen, "
                         f"leaves {100 * res.level:g} % of the mode's initial energy at "
                         f"ε- and ε+ (horizon {fmt(res.horizon)} s; exact propagation, "
                         "bracketed).  The last two columns: the largest error up to "
                         f"{100 * res.perturbation:g} % for which the first / second order "
                         "offset predictor is within 2 % / 0.1 % of exact propagation.",
                 align=">" * 6)


def jitter_table(res) -> Table:
    """The timing-jitter budget: every mode's tightest switch."""
    rows = []
    for m in res.modes:
        j = m.tightest_jitter
        if j is not None:
            rows.append([m.sensitivity.mode, len(m.jitter), fmt(j.time), fmt(j.rate, 4),
                         fmt(min(j.late, j.early), 4)])
    return Table(["mode (#)", "switches (count)", "switch (s)", "E/E0 per s² (1/s²)",
                  "dt for level (s)"], rows,
                 caption=f"Timing jitter: one switch moved, the others frozen; the switch "
                         f"whose delay or advance first leaves {100 * res.level:g} % of the "
                         "mode's energy (E/E0 ≈ c dt² for small dt).", align=">" * 5)


def coupled_table(c) -> Table:
    return Table(["plan", "scenario", f"tolerated below, {100 * c.tolerance:g} % (%)",
                  f"tolerated above, {100 * c.tolerance:g} % (%)"],
                 [[r.plan, r.scenario, _pct(r.tolerated_below), _pct(r.tolerated_above)]
                  for r in c.rows],
                 caption=f"Frozen-plan residual of the certified coupled optimum beside "
                         f"IMSC (horizon {fmt(c.horizon)} s; energies relative to "
                         f"{c.reference}; exact propagation): the relative frequency error "
                         "at which the residual first reaches the tolerance.", align="<<>>")


def structure_table(runs) -> Table:
    """The perturbed-structure runs: ``(PerturbationResult, checks)`` pairs."""
    rows = []
    for r, checks in runs:
        (name, d), = [(k, v) for k, v in r.perturbation.items() if v]
        shift = [f / n - 1 for f, n in zip(r.frequencies, r.nominal_frequencies) if n > 0]
        rows.append([f"{name} {100 * d:+g}", f"{100 * min(shift):+.3g} .. "
                     f"{100 * max(shift):+.3g}", fmt(r.imsc.controlled, 4),
                     fmt(r.global_optimum.controlled, 4), fmt(r.imsc.spillover, 4),
                     fmt(r.global_optimum.spillover, 4), fmt(r.coupling, 3),
                     "pass" if all(c.passed for c in checks) else "FAIL",
                     f"{max(c.error for c in checks):.1e}"])
    return Table(["perturbation (%)", "frequency shift (%)", "controlled, IMSC (E/E0)",
                  "controlled, global (E/E0)", "spillover, IMSC (E/E0)",
                  "spillover, global (E/E0)", "coupling (-)", "physical check",
                  "largest difference (E/E0)"], rows,
                 caption="The nominal IMSC plan and the nominal certified global optimum "
                         "on the perturbed lattice (modes re-analysed): residual energy of "
                         "the controlled modes and spillover into the uncontrolled ones, "
                         "fractions of the perturbed model's initial energy; coupling: the "
                         "largest off-diagonal entry of the controlled modes' participation "
                         "(the modes are no longer independent).  Every run is checked "
                         "against a simulation of the perturbed structure in physical "
                         "coordinates.", align="<>>>>>>><")


def frequency_table(runs) -> Table:
    rows = [[f"{100 * r.perturbation['frequency'][0]:+g}", fmt(r.imsc.controlled, 4),
             fmt(r.global_optimum.controlled, 4), fmt(r.imsc.uncontrolled, 4)]
            for r in runs]
    return Table(["every frequency (%)", "controlled, IMSC (E/E0)",
                  "controlled, global (E/E0)", "uncontrolled, IMSC (E/E0)"], rows,
                 caption="The nominal plans on the modal case with every frequency scaled "
                         "(exact modal propagation, not independently checked).",
                 align=">>>>")


def monte_carlo_items(ctx) -> list:
    """The Monte Carlo summary and histogram of the run's result, or its command."""
    from imsc_opt.sensitivity.monte_carlo import monte_carlo, monte_carlo_figure

    mc = getattr(ctx, "monte_carlo", None)
    cmd = f"imsc-opt sensitivity {ctx.case.name} --parameter stiffness --draws 1000"
    if mc is None:
        return [f"The Monte Carlo of the perturbed lattice is not part of this report run "
                f"(minutes on Dask): `{cmd}` prints it, `imsc-opt report "
                f"{ctx.case.name} --monte-carlo 1000 --out DIR` puts it here."]
    if isinstance(mc, int):
        mc = ctx.monte_carlo = monte_carlo(ctx.case.name, draws=mc)
    from imsc_opt.report.plots import png_bytes

    s = mc.summary
    rows = []
    for plan, label in (("imsc", "IMSC"), ("global", "global optimum")):
        st = s[f"{plan}_controlled"]
        frac = s[f"{plan}_fraction_above"]
        rows.append([label, fmt(st["median"], 4), fmt(st["p95"], 4), fmt(st["max"], 4),
                     fmt(s[f"{plan}_spillover"]["median"], 4),
                     "-" if frac is None else fmt(frac, 3)])
    items = [f"Monte Carlo: {mc.draws} draws, {', '.join(mc.parameters)} uniform "
             f"+-{100 * mc.spread:g} % (seed {mc.seed}), {mc.n_failed} failed "
             f"(`{cmd.replace('1000', str(mc.draws))}`).",
             Table(["plan", "median (E/E0)", "95th percentile (E/E0)", "max (E/E0)",
                    "median spillover (E/E0)",
                    f"fraction above {mc.tolerance:g} (-)"], rows,
                   caption="Residual energy of the controlled modes over the draws, "
                           "fractions of the initial energy; each draw is propagated as the "
                           "checked runs above, the distribution itself is not checked.",
                   align="<>>>>>")]
    if mc.n_failed < len(mc.rows):
        items.append(Figure("sensitivity-monte-carlo", png_bytes(monte_carlo_figure(mc)),
                            "Monte Carlo histograms: controlled residual energy and "
                            "spillover, IMSC and the global optimum."))
    return items


@section("sensitivity", TITLE, requires=("imsc_opt.sensitivity",))
def sensitivity_section(ctx) -> Section:
    from imsc_opt.report.plots import png_bytes
    from imsc_opt.report.sensitivity_figures import (
        coupled_figure,
        residual_energy_figure,
        switch_derivatives_figure,
    )
    from imsc_opt.sensitivity.coupled_checks import case_residual, structure_runs

    design, res = case_sensitivity(ctx)
    name = ctx.case.name
    body: list = [f"`imsc-opt sensitivity {name}`: {res.verdict()}.  The report's closing "
                  "recommendation (Ch. VII) asks how wrong switch times, from a wrong "
                  "model, leave the final state; here every plan is applied unchanged "
                  "(switch times frozen) to a perturbed mode or structure.",
                  tolerance_table(res), jitter_table(res),
                  Figure("sensitivity-residual", png_bytes(residual_energy_figure(res, design)),
                         "Residual energy of every excited elastic controlled mode's IMSC "
                         "plan against the relative frequency error, switch times frozen.",
                         ref="Ch. VII"),
                  Figure("sensitivity-switch-derivatives",
                         png_bytes(switch_derivatives_figure(res)),
                         "ω dt_i/dω of every switch (implicit-function theorem on the "
                         "terminal conditions; derivatives flagged near a change of "
                         "structure are not drawn).")]
    c = case_residual(ctx)
    body += [coupled_table(c),
             Figure("sensitivity-coupled", png_bytes(coupled_figure(c)),
                    "Frozen-plan residual of the certified coupled optimum (solid) and of "
                    "IMSC (dashed) against the relative frequency error, each controlled "
                    "mode perturbed alone and all together.")]
    if c.imsc_message:
        body.append(c.imsc_message)
    if ctx.case.is_modal:
        from imsc_opt.sensitivity import PERTURBATION
        from imsc_opt.sensitivity.structure_frequency import frequency_perturbation
        from imsc_opt.sensitivity.structure_perturb import nominal_forces

        nominal = nominal_forces(ctx.case)
        body.append(frequency_table([frequency_perturbation(ctx.case, d, nominal=nominal)
                                     for d in (-PERTURBATION, PERTURBATION)]))
    elif ctx.case.lattice is not None:
        runs = [r for steps in structure_runs(ctx).values() for r in steps]
        body += [f"`imsc-opt sensitivity {name} --parameter stiffness|mass|tension` prints "
                 "each row below.", structure_table(runs)]
        body += monte_carlo_items(ctx)
    return Section(TITLE, body)
