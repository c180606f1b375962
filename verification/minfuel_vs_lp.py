"""Closed-form modal minimum-fuel controls against direct transcription: the numbers.

Runs :func:`imsc_opt.verify.transcription_checks.compare_mode` (closed forms of
:mod:`imsc_opt.minfuel` against the ZOH LP, its dual, the switch-time NLP and the
weak-duality bound of :mod:`imsc_opt.transcribe`; the quantities (a)-(d) are defined in
that module's docstring) on

* the excited controlled modes of the Ch. VI case at M = 100, 180, 200 and of the
  free-in-space cases (packaged, and ``verification/cases/free_fine.toml``) at M = 100
  (each at its case horizon, 5 s, K = 2000);
* the fixed states of ``imsc-opt verify`` (every rigid region, the elastic patterns, near
  the minimum time, long horizons);
* a seeded random sample of rigid and elastic states, bounds and horizons (the
  distributions of ``tests/test_closed_form_vs_transcription.py``), summarised by region
  and pattern;

then measures the order of ``J_h - J*`` in ``h`` and shows the App. B.2 non-uniqueness
with two LP solvers, and writes everything as Markdown.

Run from the repository root::

    python verification/minfuel_vs_lp.py                       # Markdown to stdout
    python verification/minfuel_vs_lp.py --out reports/verification_minfuel.md
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections import defaultdict

import numpy as np

from imsc_opt.minfuel.rigid import REGION_NAMES, rigid_free_time, rigid_region
from imsc_opt.minfuel.synthesis import modal_minimum_time, modal_plan
from imsc_opt.verify import Context
from imsc_opt.verify import transcription_checks as tc

CASES = [("ch6", 100.0), ("ch6", 180.0), ("ch6", 200.0), ("free", 100.0),
         ("verification/cases/free_fine.toml", 100.0)]
ORDER_CASES = [
    ("rigid R1", 0.0, (1.0, 0.5), 1.0, 2.0),
    ("rigid R4 T<T4", 0.0, (1.0, -0.5), 1.0, 1.15),
    ("elastic outside sector", 2.0, (1.0, 0.0), 1.0, 3.0),
    ("elastic near T_min", 3.0, (0.3, -1.1), 2.0, 1.04),
    ("elastic long", 1.2, (-0.4, 0.7), 0.5, 15.0),
]
ORDER_K = (250, 500, 1000, 2000, 4000)


def e(x, d=1) -> str:
    """Compact scientific notation ('-' for NaN)."""
    if x is None or (isinstance(x, float) and np.isnan(x)):
        return "-"
    if x == np.inf:
        return "inf"
    return f"{x:.{d}e}"


def table(head, rows) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(str(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def comparison_rows(items):
    rows = []
    for c in items:
        rows.append([
            c.label, c.kind.replace("elastic: ", "").replace("rigid ", ""), c.K,
            f"{c.fuel:.10g}", e(c.lp_gap), e(c.lp_bound),
            f"{c.lp_gap / c.h2_bound:.3f}" if c.h2_bound > 0 else "-",
            e((c.lp_fuel - c.lp_lower) / c.fuel),
            f"{c.min_arc_steps:.2f}" if np.isfinite(c.min_arc_steps) else "-",
            e(c.nlp_fuel_error), f"{c.n_switches}/{c.n_switches_nlp}", e(c.switch_error),
            e(c.nu_error), f"{c.sigma_ratio:.3f}" if np.isfinite(c.sigma_ratio) else "-",
            e(c.interval), e(c.interval_nlp)])
    return rows


COMP_HEAD = ["case", "closed form", "K", "J*", "(J_h-J*)/J*", "bound (a)",
             "of h^2/8 bound", "LP interval", "min arc [steps]", "NLP fuel err",
             "switches cf/nlp", "switch err /T", "nu err", "sigma err/tol",
             "certificate (cf costate)", "certificate (NLP nu)"]


def sample_rigid(rng, n):
    out = []
    while len(out) < n:
        region = int(rng.integers(1, 5))
        N = rng.uniform(0.3, 3.0)
        V = rng.uniform(0.2, 2.0)
        a, b, f = rng.uniform(0, 1), rng.uniform(0, 3), rng.uniform(1.02, 8.0)
        L = V * V / N
        if region in (1, 3):
            x2 = V * a
            x1 = -x2 * x2 / (2 * N) + L * (0.05 + b)
        else:
            x2 = -V * max(a, 0.1)
            x1 = x2 * x2 / (2 * N) + L * (0.02 + b)
        s = 1.0 if region in (1, 4) else -1.0
        x0 = (s * x1, s * x2)
        assert int(rigid_region(*x0, N)) == region
        Tmin = modal_minimum_time(0.0, x0, N)
        T = f * Tmin
        b2 = T >= float(rigid_free_time(*x0, N))
        K = 40 if b2 and T - Tmin >= 0.25 * T else 600
        group = f"rigid {REGION_NAMES[region]}" + (" T>=T4 (B.2)" if b2 else "")
        out.append((group, 0.0, x0, N, T, K))
    return out


def sample_elastic(rng, n):
    out = []
    for _ in range(n):
        w, N = rng.uniform(0.5, 4.0), rng.uniform(0.3, 3.0)
        lrho, ph, f = rng.uniform(-1.3, 0.9), rng.uniform(-np.pi, np.pi), rng.uniform(1.02, 5)
        r0 = 10.0**lrho * N / w**2
        x0 = (r0 * np.cos(ph), r0 * w * np.sin(ph))
        T = f * modal_minimum_time(w, x0, N)
        K = int(np.clip(np.ceil(40 * w * T / np.pi), 400, 3000))
        out.append(("elastic", w, x0, N, T, K))
    return out


def summarise(items):
    groups = defaultdict(list)
    for c in items:
        key = c.label if c.omega == 0 else "elastic: " + c.kind.split(": ")[1].split(",")[0]
        groups[key].append(c)
    rows = []
    for key in sorted(groups):
        g = groups[key]

        def mx(f, g=g):
            v = [f(c) for c in g if np.isfinite(f(c))]
            return max(v) if v else float("nan")

        def frac(c):
            ok = c.h2_bound > 0 and c.min_arc_steps >= 2 and np.isfinite(c.sigma_tol)
            return c.lp_gap / c.h2_bound if ok else np.nan

        rows.append([key, len(g), e(mx(lambda c: c.lp_gap)), f"{mx(frac):.3f}",
                     e(mx(lambda c: c.lp_gap - c.lp_bound - c.lp_residual)),
                     e(mx(lambda c: c.nlp_fuel_error)), e(mx(lambda c: c.switch_error)),
                     e(mx(lambda c: c.nu_error)), f"{mx(lambda c: c.sigma_ratio):.3f}",
                     sum(c.class_mismatch for c in g),
                     e(mx(lambda c: max(c.interval, c.interval_nlp)))])
    return rows


SUMMARY_HEAD = ["region / pattern", "n", "max (J_h-J*)/J*",
                "max of h^2/8 bound (arcs >= 2 steps)", "max (J_h-J*)/J* - bound (a)",
                "max NLP fuel err", "max switch err /T",
                "max nu err", "max sigma err/tol", "control mismatches",
                "widest certificate"]


def order_rows():
    rows = []
    for label, w, x0, N, f in ORDER_CASES:
        T = f * modal_minimum_time(w, x0, N)
        J = modal_plan(w, x0, N, T).fuel
        prob = tc.mode_problem(w, x0, N, T)
        from imsc_opt.optimum.lp import solve_fuel_lp

        gaps = np.array([(solve_fuel_lp(prob, K).fuel - J) / J for K in ORDER_K])
        h = T / np.asarray(ORDER_K, dtype=float)
        p = float(np.polyfit(np.log(h), np.log(gaps), 1)[0])
        local = np.log2(gaps[:-1] / gaps[1:])
        rows.append([label] + [e(g, 2) for g in gaps] + [f"{p:.3f}",
                                                         ", ".join(f"{v:.2f}" for v in local)])
    return rows


def nonunique_rows():
    from imsc_opt.optimum.lp import solve_fuel_lp

    x0, N = (1.0, -0.5), 1.0
    T = 3.0 * modal_minimum_time(0.0, x0, N)
    plan = modal_plan(0.0, x0, N, T)
    prob = tc.mode_problem(0.0, x0, N, T)
    rows, us = [], {}
    for solver in ("HIGHS", "CLARABEL"):
        r = solve_fuel_lp(prob, 200, solver=solver)
        us[solver] = r.u[:, 0]
        rows.append([solver, f"{r.fuel:.15f}", e(abs(r.fuel - plan.fuel) / plan.fuel),
                     int(np.sum(np.abs(r.u[:, 0]) > 1e-6)),
                     e(float(np.max(np.abs(r.sigma[:, 0] - 1.0))))])
    h = T / 200
    zoh = tc.step_average(plan, np.linspace(0, T, 201))[0]
    diff = {"HiGHS-Clarabel": h * np.sum(np.abs(us["HIGHS"] - us["CLARABEL"])),
            "HiGHS-closed form": h * np.sum(np.abs(us["HIGHS"] - zoh)),
            "Clarabel-closed form": h * np.sum(np.abs(us["CLARABEL"] - zoh))}
    return plan, T, rows, diff


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=100,
                    help="random states per family (rigid, elastic); default 100")
    ap.add_argument("--seed", type=int, default=20261214)
    ap.add_argument("--out", help="write the Markdown report here (default: stdout)")
    args = ap.parse_args(argv)
    t_all = time.perf_counter()
    from imsc_opt.cases import load_case

    parts = []
    stamp = time.strftime("%Y-%m-%d")
    parts.append(f"""# Closed-form modal minimum fuel against direct transcription

Generated by `python verification/minfuel_vs_lp.py --samples {args.samples} --seed {args.seed}
--out reports/verification_minfuel.md` ({stamp}, Python {platform.python_version()},
{platform.machine()}); the same comparisons are the `transcription.*` checks of
`imsc-opt verify` and the property tests `tests/test_closed_form_vs_transcription.py`.
Definitions and tolerance arguments: the docstring of
`imsc_opt/verify/transcription_checks.py`.  In short, for one mode with closed-form fuel
`J*` (`imsc_opt.minfuel`), on a ZOH grid of `K` steps `h = T/K`:

* **(a)** `J_h`, the LP value (HiGHS simplex, exact ZOH maps), lies in `[L(nu_h), J_h]`
  with its own dual bound, and `J_h - J* <= J(u_bar) - J* + nu_h.dx` ("bound (a)": the
  closed form's control averaged over the steps, its exact terminal miss `dx`, the LP's
  multiplier; rigorous), whose leading order is `sum_s M |sigma'(t_s)| h^2 theta(1-theta)/2
  <= sum_s M |sigma'(t_s)| h^2/8` ("of h^2/8 bound": the measured fraction of the latter).
  The order in `h` is 2.
* **(b)** the LP's arc structure refined with the switch times as variables and exact
  propagation (CasADi/IPOPT): fuel and, where the optimum is unique, switch times
  (relative to `T`); "switches cf/nlp" counts the level changes of both.
* **(c)** the closed-form switching function `-p2` against the LP's (step averages),
  as a fraction of its O(h) tolerance ("sigma err/tol"), and the NLP's multiplier against
  the closed-form costate mapped to `nu = p(T)` ("nu err").
* **(d)** the certificate: upper bound the fuel of the closed-form plan after the exact
  correction of its terminal residual (a feasible control: `transcribe.certificate`),
  lower bound the exact dual function at the closed-form costate and at the NLP's
  multiplier; the relative interval (a negative one is a failure, never clipped).
""")

    # ------------------------------------------------------------------ cases
    t0 = time.perf_counter()
    case_items = []
    for name, M in CASES:
        ctx = Context(load_case(name))
        for c in tc.case_comparisons(ctx, bound=M, lp_interval=True):
            c.label = f"{ctx.case.name} M={M:g} {c.label.rsplit(' ', 2)[-2]} " \
                      f"{c.label.rsplit(' ', 1)[-1]}"
            case_items.append(c)
    t_cases = time.perf_counter() - t0
    parts.append("## The packaged cases (case horizon 5 s, K = 2000, h = 2.5 ms)\n")
    parts.append("Excited controlled modes (modes at rest, or excited only by rounding of "
                 "the modal projection, are left out).  The strokes are shorter than one "
                 "step (\"min arc\" in steps): the LP represents each by one partial step.\n")
    parts.append(table(COMP_HEAD, comparison_rows(case_items)))
    iv = [f"{c.label}: [{c.lower:.13g}, {c.upper:.13g}]" for c in case_items]
    parts.append("\nCertified intervals `[L(nu*), U]` of the modal optima (`U`: the corrected "
                 "closed-form plan's fuel):\n\n"
                 + "\n".join(f"* {s}" for s in iv) + "\n")

    # ------------------------------------------------------------------ fixed
    t0 = time.perf_counter()
    fixed = tc.fixed_comparisons(lp_interval=True)
    t_fixed = time.perf_counter() - t0
    parts.append("## The fixed states of `imsc-opt verify`\n")
    parts.append(table(COMP_HEAD, comparison_rows(fixed)))

    # ------------------------------------------------------------------ random
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    rand = []
    for group, w, x0, N, T, K in sample_rigid(rng, args.samples) + sample_elastic(
            rng, args.samples):
        rand.append(tc.compare_mode(w, x0, N, T, K, label=group, lp_interval=True))
    t_rand = time.perf_counter() - t0
    parts.append(f"\n## Random states ({args.samples} rigid, {args.samples} elastic; "
                 f"seed {args.seed})\n")
    parts.append("Rigid: region R1-R4 uniformly, `Nhat` in [0.3, 3], speed scale in "
                 "[0.2, 2], distance from the switch curve up to 3 lengths, horizon 1.02-8 "
                 "`T_min` (R2/R4 beyond (5.57) are App. B.2: K = 40, fuel compared only); "
                 "K = 600 otherwise.  Elastic: `w` in [0.5, 4], `Nhat` in [0.3, 3], "
                 "`rho = r0 w^2/Nhat` in [0.05, 8] log-uniform, every direction, horizon "
                 "1.02-5 `T_min`, `w h <= pi/40`.\n")
    parts.append(table(SUMMARY_HEAD, summarise(rand)))

    # ------------------------------------------------------------------ order
    t0 = time.perf_counter()
    orows = order_rows()
    t_order = time.perf_counter() - t0
    parts.append("\n## Order of the LP's excess in h\n")
    parts.append("`(J_h - J*)/J*` at K = " + ", ".join(map(str, ORDER_K)) + "; the fitted "
                 "slope of log gap against log h, and the local orders log2 of successive "
                 "ratios (the constant of each switch moves with its position in its step, "
                 "`theta(1 - theta)`; with two switches that shows, with twelve it averages "
                 "out).\n")
    parts.append(table(["case"] + [f"K={k}" for k in ORDER_K] + ["fitted order",
                                                                 "local orders"], orows))

    # ------------------------------------------------------------------ B.2
    allc_pre = case_items + fixed + rand
    plan, T, nrows, diff = nonunique_rows()
    parts.append("\n## App. B.2: one fuel, many controls\n")
    x0s = [float(v) for v in plan.x0]
    parts.append(f"Rigid R4, `x0 = {x0s}`, `Nhat = 1`, `T = {T:.6g}` s (3 `T_min`, "
                 f"beyond (5.57) `T4 = {float(rigid_free_time(*plan.x0, 1.0)):.6g}`): "
                 f"closed form `{plan.kind}`, fuel `|x2(0)| = {plan.fuel}`.  K = 200:\n")
    parts.append(table(["LP solver", "fuel", "rel. err", "steps with u != 0",
                        "max |sigma_h - 1|"], nrows))
    parts.append("\nL1 distances `int |u_a - u_b| dt` between the optimal controls: "
                 + "; ".join(f"{k} {v:.3f}" for k, v in diff.items())
                 + f" (fuel {plan.fuel}).  The multiplier is unique (`sigma = -p2 = 1`, "
                 "the closed form's `eta1 = 0, eta2 = -1`), the control is not: fuel is "
                 "compared, never control histories.\n")

    # ------------------------------------------------------------------ findings
    thin = [c for c in case_items if c.h2_bound > 0]
    worst_thin = max(thin, key=lambda c: c.lp_gap / c.h2_bound)
    verdicts, disagreements = findings(allc_pre, case_items, orows, worst_thin)
    parts.append("\n## Findings\n\nComputed from the measurements above (tolerances of "
                 "`imsc_opt/verify/transcription_checks.py`):\n")
    parts.append("\n".join(verdicts) + "\n")
    parts.append("""
## Notes from the development of these comparisons

Not measured by this run; kept because they explain what the comparisons handle.

* **Found and fixed (transcription):** `refine_switch_times` wrote the terminal rows
  unscaled, with IPOPT's absolute tolerance 1e-13; for a large state (rigid mode 18
  lengths from rest, `T` = 103 s, terms of ~1e3 in `x(T)`) the rounding floor is above
  it and IPOPT ended `Maximum_Iterations_Exceeded` even from the closed form's own arcs.
  The rows are now in units of the state scale (`imsc_opt/optimum/nlp.py`, test
  `test_switch_times_of_a_large_state`).
* **What the refinement needs besides the LP's structure** (handled in
  `transcribe.nlp.certified_switch_times`, no closed form involved): an arc shorter than a
  step at either end is invisible to the grid (a final coast of 0.04 steps: the step
  average of `sigma` is above the threshold, the LP puts the whole step at the bound);
  its refined structure then ends on a different KKT point, 4e-8 above the optimum, which
  its own certificate exposes, and the structure with sub-step coasts added is refined
  too.  Two refinements of one optimum can differ by a spurious arc of ~1e-9 s that
  survives the polishing (free-fine mode 2: a final coast of 7e-10 s after a 6e-7 s
  brake, fuel equal to 6e-13): within 1e-10 of fuel the structure with fewer switches
  is taken.  On App. B.2's face of optima IPOPT's monotone barrier update can stall at
  `Solved_To_Acceptable_Level` (terminal miss 8.5e-9 > 1e-9); the adaptive update does
  not.
* **The switch curve itself** (a rigid state on `gamma`, measure zero, excluded from the
  random states; `test_state_on_gamma`): the optimum is unique (the single arc `{{+-N}}`:
  the control mass `|x2|` must have its centroid at the earliest possible time) although
  the closed form labels it with the App. B.2 costate `eta1 = 0` (or, rounded to the
  R1/R3 side, a `{{-+N, 0, +-N}}` plan whose last arc has zero length); its multipliers
  form a family (slope
  `0..2/(T - t1)`), so the LP's switching function may differ from the closed form's
  by O(1) (not compared), and the switch-time NLP of the two-arc structure is
  over-determined (3 equations, 2 durations: IPOPT `Not_Enough_Degrees_Of_Freedom`).
  The fuel comparison and the certificate with the closed-form costate hold there.
* Not errors, noted: `elastic_solve` broadcasts the horizon to the states' shape, not
  against it (an array of horizons with scalar states raises); `_min_time_norm` emits
  `RuntimeWarning: overflow encountered in divide` (elastic.py, `omq`) for a state at the
  centre of a control circle, `x0 = (+-Nhat/w^2, x2)` with `|x2|` denormal (`R = |W|`
  ~ 5e-324; its `errstate` omits `over`); the plan is still right.
""")

    # ------------------------------------------------------------------ timings
    allc = case_items + fixed + rand
    tt = defaultdict(list)
    for c in allc:
        for k, v in c.seconds.items():
            tt[k].append(v)
    parts.append("\n## Timings\n")
    parts.append(table(["stage", "n", "mean [s]", "max [s]"],
                       [[k, len(v), f"{np.mean(v):.3f}", f"{np.max(v):.3f}"]
                        for k, v in tt.items()]))
    parts.append(f"\nWall time: cases {t_cases:.1f} s, fixed states {t_fixed:.1f} s, "
                 f"random states {t_rand:.1f} s, order {t_order:.1f} s; total "
                 f"{time.perf_counter() - t_all:.1f} s (`lp`: LP solve; `nlp`: switch-time "
                 "refinement with its own certificate; `lower`: dual bound at the "
                 "closed-form costate).\n")
    text = "\n".join(parts) + "\n"
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
    if disagreements:
        print(f"minfuel_vs_lp: {len(disagreements)} disagreement(s): "
              + "; ".join(disagreements), file=sys.stderr)
    return 1 if disagreements else 0


def findings(items, case_items, orows, worst_thin) -> tuple[list, list]:
    """The verdict bullets of the report, each computed from the measured numbers, and
    the list of disagreements found (empty: the closed forms and the transcriptions
    agree within the tolerances of :mod:`imsc_opt.verify.transcription_checks`)."""
    def worst(key, pool=items):
        vals = [(key(c), c) for c in pool]
        vals = [(v, c) for v, c in vals if np.isfinite(v) or v == np.inf]
        return max(vals, key=lambda vc: vc[0]) if vals else (float("nan"), None)

    tests = [
        ("certificate", lambda c: max(c.interval, c.interval_nlp), tc.CERT_TOL, items,
         "relative certified interval"),
        ("switch times", lambda c: c.switch_error, tc.SWITCH_TOL,
         [c for c in items if c.unique], "switch-time error / T (unique optima)"),
        ("NLP fuel", lambda c: c.nlp_fuel_error, tc.SWITCH_TOL, items,
         "|J_nlp - J*| / J*"),
        ("multiplier", lambda c: c.nu_error, 1e-6, items, "|nu_nlp - nu*| / |nu*|"),
        ("LP bracket", lambda c: max((c.lp_lower - c.fuel) / c.fuel,
                                     (c.fuel - c.lp_fuel) / c.fuel - c.lp_residual),
         tc.LP_SLACK, [c for c in items if np.isfinite(c.lp_lower)],
         "violation of L(nu_h) <= J* <= J_h + |nu.r_h|"),
        ("bound (a)", lambda c: c.lp_gap - c.lp_bound - c.lp_residual, tc.LP_SLACK, items,
         "excess of J_h - J* over bound (a)"),
        ("switching function", lambda c: c.sigma_ratio + c.class_mismatch, 1.0,
         [c for c in items if np.isfinite(c.sigma_tol)],
         "|sigma_h - sigma*| / tol + control mismatches"),
    ]
    rows, bad = [], []
    for name, key, tol, pool, what in tests:
        v, c = worst(key, pool)
        ok = bool(v <= tol)
        where = f" ({c.label})" if c is not None else ""
        rows.append(f"  * {name}: worst {e(v)}{where} against {tol:g}, {what}: "
                    f"{'within' if ok else '**EXCEEDED**'}")
        if not ok:
            bad.append(f"{name} {e(v)} > {tol:g}{where}")
    n = len(items)
    head = (f"* **No disagreement between the closed forms and the transcriptions** on "
            f"{n} modal optima:" if not bad else
            f"* **{len(bad)} disagreement(s) between the closed forms and the "
            f"transcriptions** on {n} modal optima:")
    orders = [float(r[len(ORDER_K) + 1]) for r in orows]
    o_ok = all(abs(p - 2.0) <= 0.25 for p in orders)
    order = (f"* **The LP's excess is {'O(h^2)' if o_ok else 'not uniformly O(h^2)'}**: "
             f"fitted orders {', '.join(f'{p:.3f}' for p in orders)} over K = "
             f"{', '.join(map(str, ORDER_K))} (2 +- 0.25 expected, `transcription.lp_order`).")
    if not o_ok:
        bad.append(f"fitted orders {orders} not within 2 +- 0.25")
    frac = worst_thin.lp_gap / worst_thin.h2_bound
    a_ok = not any(b.startswith("bound (a)") for b in bad)
    thin = (f"* In the packaged cases the shortest arc is "
            f"{min(c.min_arc_steps for c in case_items):.1e} steps: where arcs are shorter "
            "than a step the leading-order `h^2/8` analysis does not apply; the measured "
            f"fraction of it reaches {frac:.3f} ({worst_thin.label}), and the rigorous "
            f"bound (a) is {'respected' if a_ok else 'EXCEEDED'}.")
    return [head] + rows + [order, thin], bad


if __name__ == "__main__":
    sys.exit(main())
