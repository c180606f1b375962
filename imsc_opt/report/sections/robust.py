"""The report section ``robust``: the certified robust minimum-fuel plan of the benchmark.

The study is :func:`imsc_opt.robust.study.robust_study` on the packaged two-mass benchmark
with the settings of ``imsc-opt robust two_mass --delta 0.05 --shaper zv --front``
(:data:`COMMAND`), so its numbers are the ones that command prints: the certified fuel
interval of the robust plan over ``omega in [0.95, 1.05] omega0``, the verified bands of
the robust plan and of every baseline the study returns (nominal, shaped,
derivative-robust), the insensitivity curves, and the certified fuel-robustness front.

The section reads the study generically: every baseline it returns is a row, whatever
its kind; the front is shown when the study has one; any further result of the study's
:meth:`~imsc_opt.robust.study.RobustStudy.to_dict` that the section does not draw is
named at its end, so a result added to the study is never silently missing here.
"""

from __future__ import annotations

from imsc_opt.formatting import fmt
from imsc_opt.report.document import Figure, Section, Table, section

TITLE = "Certified robust minimum fuel (benchmark)"
#: the command whose study the section shows (its settings are :data:`SETTINGS`)
COMMAND = "imsc-opt robust two_mass --delta 0.05 --shaper zv --front"
#: the study's settings, those of :data:`COMMAND`
SETTINGS = dict(delta=0.05, shaper="zv")
#: the study's results the section draws (the keys of ``RobustStudy.to_dict``)
DRAWN = ("case", "mode", "problem", "bound", "robust_plan", "nominal_plan",
         "verified_band", "above_nominal", "baselines", "front")


def _band(vb) -> tuple[str, str, str]:
    return (f"{vb.band.lo:.5g}", f"{vb.band.hi:.5g}", "yes" if vb.proven else "no")


def study_items(study) -> list:
    """The section's body from a :class:`~imsc_opt.robust.study.RobustStudy`."""
    from imsc_opt.report.plots import png_bytes
    from imsc_opt.report.robust_figures import front_figure, insensitivity_figure

    p, rp = study.problem, study.robust
    fi = rp.fuel_interval
    lo, hi = p.omega_lo / p.omega0, p.omega_hi / p.omega0
    a, b = (100 * x for x in study.above_nominal)
    unit = "force units x s"
    items: list = [
        f"`{COMMAND}`: robust over ω in [{lo:.6g}, {hi:.6g}] ω0 (ω0 = {p.omega0:.6g} "
        f"rad/s, T = {p.T:g} s): **fuel in [{fmt(fi.lower)}, {fmt(fi.upper)}] {unit}** "
        f"(certified), residual <= {p.epsilon:g} proven on {rp.proof.cells} cells; "
        f"{a:.4g} to {b:.4g} % above the nominal minimum fuel.  {study.bound_note}."]
    rows = [["certified robust", fmt(rp.fuel), fmt(float(rp.plan.times[-1])),
             *_band(study.band)]]
    rows += [[bl.name, fmt(bl.fuel), fmt(bl.duration), *_band(bl.band)]
             for bl in study.baselines]
    items.append(Table(["design", f"fuel ({unit})", "duration (s)", "band low (ω/ω0)",
                        "band high (ω/ω0)", "proven"], rows,
                       caption=f"Verified bands of residual <= {p.epsilon:g} "
                               f"({p.norm} norm) of the certified robust plan and of the "
                               "study's baselines.", align="<>>>><"))
    items.append(Figure("robust-insensitivity", png_bytes(insensitivity_figure(study)),
                        "Insensitivity curves: the residual of every design against "
                        "ω/ω0, with the tolerance and the proven design interval."))
    if study.front is not None:
        items.append(Table(["δ (fraction of ω0)", "status", f"fuel lower ({unit})",
                            f"fuel upper ({unit})"],
                           [[f"{pt.delta:g}", pt.status, fmt(pt.fuel_lower),
                             fmt(pt.fuel_upper)] for pt in study.front.points],
                           caption="Fuel-robustness front: the certified fuel interval of "
                                   "the robust plan against the frequency error δ it "
                                   "tolerates (infeasible: proven).", align="><>>"))
        if any(pt.status == "robust" for pt in study.front.points):
            items.append(Figure("robust-front", png_bytes(front_figure(study)),
                                "The certified fuel interval against δ."))
    extra = [k for k in study.to_dict() if k not in DRAWN]
    if extra:
        items.append(f"The study also returns {', '.join(extra)}, not drawn in this "
                     f"section (`{COMMAND} --json` prints them).")
    return items


@section("robust", TITLE, requires=("imsc_opt.robust",))
def robust_section(ctx) -> Section:
    from imsc_opt.robust.front import DEFAULT_DELTAS
    from imsc_opt.robust.study import BENCHMARK, robust_study

    study = robust_study(BENCHMARK, **SETTINGS, front=DEFAULT_DELTAS)
    return Section(TITLE, ["The certified robust minimum-fuel plan of the packaged "
                           "two-mass benchmark (the same for every case's report; "
                           f"`imsc-opt robust {ctx.case.name} --mode R` for one mode of "
                           "this case).", *study_items(study)])
