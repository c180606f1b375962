"""The robust decomposition gap of the report's Ch. VI structure: robust IMSC against the
certified robust coupled optimum, its front over ``delta``, both plans on the perturbed
lattices, and the gap on a documented subset of the atlas designs.

Computes, and checks before writing (exit 1 on any failed check):

* :func:`imsc_opt.robust.gap.robust_gap` of ``ch6`` (``+-5 %`` in every controlled
  frequency, ``epsilon = 0.01``, nominal gains, ``--steps`` steps for both plans), with
  every check of :mod:`imsc_opt.robust.gap_checks` (robust IMSC's forces propagated on the
  coupled system, weak duality, the interval) and the nominal gap beside it;
* the front: the same at every ``delta`` of :data:`imsc_opt.robust.gap.FRONT_DELTAS`;
* both ``+-5 %`` plans on the perturbed lattices
  (:func:`imsc_opt.robust.structure.forces_on_structures`: stiffness, mass, tension
  ``+-5 %`` and four random combinations), every run re-checked in physical coordinates
  (:func:`imsc_opt.robust.imsc_checks.check_structure`);
* the atlas column: the robust gap at ``+-5 %`` on the atlas designs of
  ``reports/gap_atlas.parquet`` chosen by :func:`atlas_subset` (the ``placement`` family on
  ``ch6`` at the case's horizon with IMSC within its bounds, ordered by ``kappa_1(C)``, and
  ``--atlas`` of them evenly spaced from the best to the worst conditioned), written also
  as ``reports/robust_gap_atlas.csv``.

Run from the repository root::

    python verification/robust_gap_report.py --out reports/robust_gap_ch6.md
"""

from __future__ import annotations

import argparse
import sys
import time
from types import SimpleNamespace

import numpy as np

COMMAND = "python verification/robust_gap_report.py --out reports/robust_gap_ch6.md"
ATLAS = "reports/gap_atlas.parquet"
ATLAS_CSV = "reports/robust_gap_atlas.csv"


def atlas_subset(table, count: int):
    """The documented subset of the atlas (module docstring): rows in order of
    ``kappa1``, ``count`` of them evenly spaced (ends included)."""
    t = table[(table.family == "placement") & (table.case == "ch6")
              & (table.horizon == "case") & (table.status == "ok")
              & (table.imsc_within_bounds == True)]            # noqa: E712 (a column)
    t = t.sort_values(["kappa1", "point_id"]).reset_index(drop=True)
    if len(t) <= count:
        return t
    idx = np.unique(np.round(np.linspace(0, len(t) - 1, count)).astype(int))
    return t.iloc[idx].reset_index(drop=True)


def _gap_row(g) -> str:
    nom = "-" if g.nominal_ratio is None else f"{g.nominal_ratio:.4g}"
    return (f"| {100 * g.delta:g} | {g.imsc_fuel:.6g} | [{g.global_lower:.6g}, "
            f"{g.global_upper:.6g}] | [{g.ratio_lower:.5g}, {g.ratio_upper:.5g}] | {nom} |")


def _structure_rows(covs) -> list:
    out = ["| stiffness % | mass % | tension % | omega'/omega0 (min-max) | in box | "
           + " | ".join(f"{c.label}: controlled | {c.label}: spillover" for c in covs) + " |",
           "|---|---|---|---|---|" + "---|---|" * len(covs)]
    for i, r in enumerate((covs[0].nominal,) + covs[0].runs):
        p = r.perturbation
        cells = []
        for c in covs:
            q = ((c.nominal,) + c.runs)[i]
            cells += [f"{q.controlled:.4g}", f"{q.spillover:.4g}"]
        out.append(f"| {100 * p['stiffness']:+.2f} | {100 * p['mass']:+.2f} | "
                   f"{100 * p['tension']:+.2f} | {min(r.ratio):.4f}-{max(r.ratio):.4f} | "
                   f"{'yes' if r.all_inside else 'no'} | " + " | ".join(cells) + " |")
    return out


def main(argv=None) -> int:
    from imsc_opt.errors import CertificationError
    from imsc_opt.robust import gap_checks as gc
    from imsc_opt.robust import imsc_checks as ic
    from imsc_opt.robust.coupled import coupled_problem, robust_coupled_optimum
    from imsc_opt.robust.gap import FRONT_DELTAS, robust_gap
    from imsc_opt.robust.imsc import robust_imsc
    from imsc_opt.robust.structure import forces_on_structures

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="reports/robust_gap_ch6.md")
    ap.add_argument("--steps", type=int, default=None, help="grid steps (default the "
                    "coupled problem's)")
    ap.add_argument("--atlas", type=int, default=5, help="atlas designs in the subset")
    ap.add_argument("--csv", default=ATLAS_CSV)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    failures = []

    def checked(g):
        for c in (gc.check_gap_feasible(g), gc.check_gap_duality(g), gc.check_gap_interval(g)):
            if c.status != "pass":
                failures.append(f"{c.name}: {c.detail}")
        return g

    def say(msg):
        print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", file=sys.stderr, flush=True)

    say("the robust gap at +-5 % and its front")
    front = [checked(robust_gap("ch6", delta=d, steps=a.steps)) for d in FRONT_DELTAS]
    main_gap = next(g for g in front if g.delta == 0.05)
    steps = main_gap.steps

    say("both plans on the perturbed lattices")
    plan = robust_coupled_optimum(main_gap.problem)
    imsc = robust_imsc("ch6", delta=0.05, steps=steps)
    coupled_src = SimpleNamespace(case="ch6", forces=plan.forces, dt=plan.problem.dt,
                                  delta=0.05)
    covs = [forces_on_structures("ch6", imsc.piecewise(), delta=0.05, label="robust IMSC"),
            forces_on_structures("ch6", plan.piecewise(), delta=0.05,
                                 label="robust coupled")]
    for cov, src in zip(covs, (imsc, coupled_src)):
        for run in cov.runs:
            c = ic.check_structure(src, run, run.perturbation)
            if c.status != "pass":
                failures.append(f"{cov.label}: {c.name}: {c.detail}")

    say("the atlas subset")
    import pandas as pd

    from imsc_opt.atlas.point import _setup

    subset = atlas_subset(pd.read_parquet(ATLAS), a.atlas)
    atlas_rows = []
    for _, row in subset.iterrows():
        say(f"atlas design {row.point_id} (kappa1 {row.kappa1:.4g})")
        s = _setup(row.to_dict())
        base = {"point_id": row.point_id, "actuators": row.actuators,
                "kappa1": float(row.kappa1), "ratio": float(row.ratio), "steps": steps}
        try:
            g = checked(robust_gap(s, delta=0.05, steps=steps))
        except CertificationError as exc:
            if "infeasible (proven" not in str(exc):
                raise
            # robust IMSC has no plan within the modal bounds (proven): the coupled
            # optimum alone, to show whether the robust problem itself has one
            c = robust_coupled_optimum(coupled_problem("ch6", delta=0.05, steps=steps,
                                                       setup=s))
            if not c.robust:
                failures.append(f"atlas {row.point_id}: coupled plan {c.status}")
            fi = c.fuel_interval
            atlas_rows.append({**base, "robust_gap_lower": float("inf"),
                               "robust_gap_upper": float("inf"),
                               "J_imsc_robust": float("nan"),
                               "J_global_robust_lower": fi.lower,
                               "J_global_robust_upper": fi.upper,
                               "note": "robust IMSC infeasible (proven by a Farkas "
                                       "multiplier of a mode's relaxation)"})
            continue
        atlas_rows.append({**base, "robust_gap_lower": g.ratio_lower,
                           "robust_gap_upper": g.ratio_upper, "J_imsc_robust": g.imsc_fuel,
                           "J_global_robust_lower": g.global_lower,
                           "J_global_robust_upper": g.global_upper, "note": ""})
    if failures:
        print("checks failed, nothing written:\n  " + "\n  ".join(failures), file=sys.stderr)
        return 1
    pd.DataFrame(atlas_rows).to_csv(a.csv, index=False, float_format="%.10g")

    g = main_gap
    L = ["# The robust decomposition gap of the Ch. VI case", "",
         f"Generated by `{COMMAND}`; every number is checked before it is written "
         f"(robust IMSC's forces propagated by `expm` on the coupled system over the box, "
         f"weak duality against its fuel, the interval; each perturbed-lattice run "
         f"re-simulated in physical coordinates).", "",
         f"Both plans on the same grid: T = {g.horizon:g} s, N = {steps} zero-order-hold "
         f"steps, every controlled frequency within +-delta at once, residual energy of the "
         f"controlled modes at T at most {g.epsilon:g} of the initial energy over the whole "
         f"box, nominal actuator gains (robust IMSC refuses gain errors).", "",
         "## The gap and its front over delta", "",
         "| delta % | J_imsc_robust (lbf s) | J*_robust certified (lbf s) | robust gap "
         "(certified) | nominal gap |", "|---:|---:|---|---|---:|"]
    L += [_gap_row(x) for x in front]
    L += ["", f"The nominal gap is `imsc-opt gap ch6` (continuous time, closed-form IMSC "
          f"{g.imsc_closed_form_fuel:.6g} lbf s exactly at rest against the certified "
          f"coupled optimum).  The robust gap is on the grid: robust IMSC there is the "
          f"synthesis of each mode's robust LP plan, whose actuator fuel depends on how the "
          f"modes' pulses line up (see the robust IMSC report), so it is smaller than the "
          f"closed form's even at small delta.", "",
          "## Both robust plans on the perturbed lattices", "",
          "Energies at T relative to the perturbed controlled modes' initial energy; "
          "spillover is the energy the forces put into the uncontrolled modes.  "
          f"{covs[0].covered} of {len(covs[0].runs)} perturbations keep every controlled "
          "frequency inside the +-5 % box.", ""]
    L += _structure_rows(covs)
    L += ["", "## Atlas column: the robust gap on a subset of the atlas designs", "",
          f"The `placement` designs of the atlas on `ch6` at the case's horizon with IMSC "
          f"within its bounds, ordered by kappa_1(C), {len(atlas_rows)} evenly spaced from "
          f"the best to the worst conditioned (`atlas_subset` in the generator; also "
          f"`{ATLAS_CSV}`).  +-5 %, epsilon 0.01, N = {steps}.", "",
          "| point | kappa_1(C) | nominal gap | J*_robust certified (lbf s) | robust gap "
          "(certified) |", "|---|---:|---:|---|---|"]
    L += [f"| {r['point_id']} | {r['kappa1']:.4g} | {r['ratio']:.4g} | "
          f"[{r['J_global_robust_lower']:.6g}, {r['J_global_robust_upper']:.6g}] | "
          + (f"[{r['robust_gap_lower']:.5g}, {r['robust_gap_upper']:.5g}]" if not r["note"]
             else f"unbounded: {r['note']}") + " |" for r in atlas_rows]
    L += ["", f"Computed in {time.perf_counter() - t0:.0f} s."]
    with open(a.out, "w") as fh:
        fh.write("\n".join(L) + "\n")
    print(f"wrote {a.out}: robust gap [{g.ratio_lower:.5g}, {g.ratio_upper:.5g}] at +-5 %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
