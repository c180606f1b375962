"""Reproduction of Table 6.2 from the published modal data, and minimum fuel against LQR.

Table 6.2 lists, for three actuator bounds ``M = 100, 180, 200`` (every actuator), the
modal initial states ``(r0, psi)`` of the four excited modes, the number of strokes ``n_c``
and the modal final time ``t_f``.  The modal bounds ``Nhat_r`` are not printed (they
depend on the report's unpublished ``C``), so each row is inverted: which ``Nhat_r``
makes a plan of ``n_c`` strokes come to rest at ``t_f``?  Two readings are inverted:

* the **exact** one: the closed-form ``n_c``-stroke plan of :mod:`imsc_opt.minfuel.elastic`;
  the bound is the root of a scalar equation (``scipy.optimize.brentq`` on the closed-form
  arrival time, bracketed by a scan; no closed form of the inverse exists);
* the **report's** formula (5.107) with its small-``delta`` assumption (5.105):
  ``w t_f = eps + (n_c - 1) pi + arcsin rho2``, ``rho2 = r0 w^2 / (2 sqrt(n_c (n_c - 1)) Nhat)``
  for the on-axis initial points of Ch. VI (``eps = 0``, Fig. 5.10's case); explicit.

By (5.23) every row then implies ``||C^-1||_1 = a_r sum_i M_i / Nhat_r`` (six actuators,
``sum M_i = 6 M``) with the weights (5.19) of the Table 6.1 frequencies; a consistent table
implies one value for all rows.  ``t_f`` is printed to 0.01 s, so each implied value is an
interval (``t_f +- 0.005``).  Consistency by exact propagation: the exact plan with the
implied bound rests at ``t_f`` (terminal error ~1e-13); the report-formula plan (strokes
centred on the sector axis, ``delta = 0``) is propagated exactly to show how far from rest
it ends.  Assumption (documented in ``reports/minfuel_errata.md``): ``psi`` is the angle of
the initial point from the ``+x2/w`` axis, ``xi0 = r0 sin psi``, ``xi0' = w r0 cos psi``;
the impulsive excitation of Ch. VI gives pure velocities, and ``psi = 0`` from the ``x1``
axis would make the printed times shorter than ``(n_c - 1/2) pi / w``, impossible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from imsc_opt.minfuel.bounds import modal_weights
from imsc_opt.minfuel.elastic import elastic_plan, elastic_strokes
from imsc_opt.minfuel.plan import make_plan
from imsc_opt.reference import table

#: half the last printed digit of Table 6.2's final times (s)
TF_ROUNDING = 0.005
#: actuators in Ch. VI (nodes 1, 3, 5, 11, 13, 15)
N_ACTUATORS = 6


def _interval(lo, hi):
    a, b = sorted([lo, hi])
    return (float(a), float(b))


@dataclass(frozen=True)
class Table62Row:
    """One excited-mode row of Table 6.2 and what it implies.

    Attributes
    ----------
    case, mode : int
        Bound case (1-3) and mode (1-6) as printed.
    actuator_bound : float
        ``M`` of the case.
    omega, r0, psi : float
        Table 6.1 frequency and Table 6.2 initial condition.
    x0 : tuple
        ``(xi0, xi0')`` in the reading ``psi`` from the ``+x2/w`` axis.
    strokes, final_time : int, float
        Printed ``n_c`` and ``t_f``.
    weight : float
        ``a_r`` (5.19) from the six Table 6.1 frequencies.
    feasible_times : tuple of float
        Range of rest times of ``n_c``-stroke plans over all bounds (scan; the lower end
        is approached as ``Nhat -> inf``).
    exact_bound : float
        ``Nhat_r`` for which the exact ``n_c``-stroke plan rests at ``t_f`` (NaN if none).
    exact_bound_interval, exact_cinv_norm : tuple of float
        Its range for ``t_f +- 0.005`` and the implied ``||C^-1||_1`` range.
    exact_terminal_error : float
        Exact propagation of that plan (relative to ``r0``): it is at rest at ``t_f``.
    report_bound, report_bound_interval, report_cinv_norm
        The same from the report's formula (5.107) with ``delta = 0``.
    report_plan_residual : float
        ``|z(t_f)| / r0`` of the report-formula plan (``delta = 0``) propagated exactly.
    report_bound_arrival : float
        Rest time of the exact ``n_c``-stroke plan at the report-formula bound.
    exact_fuel, fuel_ratio : float
        Fuel of the exact plan and its ratio to the infimum ``r0 w`` (5.97).
    predicted_final_time : float
        ``t_f`` the report's formula gives with the bound of the common ``||C^-1||_1`` of
        :class:`Table62Reproduction` (what a consistent table would print).
    predicted_exact_final_time : float
        Rest time of the exact ``n_c``-stroke plan at that bound.
    """

    case: int
    mode: int
    actuator_bound: float
    omega: float
    r0: float
    psi: float
    x0: tuple
    strokes: int
    final_time: float
    weight: float
    feasible_times: tuple
    exact_bound: float
    exact_bound_interval: tuple
    exact_cinv_norm: tuple
    exact_terminal_error: float
    report_bound: float
    report_bound_interval: tuple
    report_cinv_norm: tuple
    report_plan_residual: float
    report_bound_arrival: float
    exact_fuel: float
    fuel_ratio: float
    predicted_final_time: float = float("nan")
    predicted_exact_final_time: float = float("nan")


@dataclass(frozen=True)
class Table62Reproduction:
    """Table 6.2 inverted row by row, with the inconsistencies found.

    Attributes
    ----------
    rows : tuple of Table62Row
    report_common_cinv_norm : tuple of float
        Intersection of the report-formula ``||C^-1||_1`` intervals of the rows that have
        one, leaving out the rows listed in ``outliers`` (empty: NaN, NaN).
    exact_common_cinv_norm : tuple of float
        The same for the exact reading.
    outliers : tuple of (case, mode)
        Rows whose interval misses the intersection of the others.
    findings : tuple of str
        Every inconsistency, with numbers.
    """

    rows: tuple
    report_common_cinv_norm: tuple
    exact_common_cinv_norm: tuple
    outliers: tuple
    findings: tuple

    def to_dict(self) -> dict:
        from dataclasses import asdict

        return {"rows": [asdict(r) for r in self.rows],
                "report_common_cinv_norm": self.report_common_cinv_norm,
                "exact_common_cinv_norm": self.exact_common_cinv_norm,
                "outliers": [list(o) for o in self.outliers], "findings": list(self.findings)}


def implied_exact_bound(x0, omega, strokes: int, final_time: float,
                        n_scan: int = 1500) -> tuple[float, tuple]:
    """``Nhat`` whose exact ``strokes``-stroke plan rests at ``final_time``, and the range
    of rest times over all bounds.  Scalar root finding (brentq) on the closed-form rest
    time, bracketed by a log scan of ``Nhat``; NaN when no bound fits."""
    w = float(omega)
    r0 = float(np.hypot(x0[0], x0[1] / w))
    top = r0 * w * w
    Ns = np.geomspace(top / (2.0 * strokes + 2.0), top * 1e5, n_scan)
    sol = elastic_strokes(x0[0], x0[1], w, Ns, strokes)
    ok = (sol.violation <= 1.0) & np.isfinite(sol.final_time)
    if not ok.any():
        return float("nan"), (float("nan"), float("nan"))
    tf = sol.final_time
    window = (float(tf[ok].min()), float(tf[ok].max()))
    f = tf - final_time
    idx = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(f[:-1]) != np.sign(f[1:])))
    if not idx.size:
        return float("nan"), window

    def g(N):
        return float(elastic_strokes(x0[0], x0[1], w, N, strokes).final_time) - final_time

    i = int(idx[0])
    return float(brentq(g, Ns[i], Ns[i + 1], xtol=1e-15, rtol=1e-14)), window


def report_formula_bound(r0, omega, strokes: int, final_time: float, eps: float = 0.0) -> float:
    """Bound from the report's time formula (5.107) with ``delta = 0``:
    ``w t_f = eps + (n - 1) pi + arcsin(rho2)``, ``rho2 = r0 w^2 / (2 sqrt(n (n-1)) Nhat)``
    (5.102 for a point on the sector axis); NaN when ``arcsin`` has no solution."""
    n = int(strokes)
    x = omega * final_time - (n - 1) * np.pi - eps
    if n < 2 or not 0.0 < x <= np.pi / 2:
        return float("nan")
    return float(r0 * omega**2 / (2.0 * np.sqrt(n * (n - 1.0)) * np.sin(x)))


def report_formula_plan(x0, omega, bound, strokes: int):
    """The stroke pattern the report's formulas describe for a point on the sector axis
    (``delta = 0``): a half stroke from ``t = 0``, then ``n - 1`` full strokes centred on
    the axis crossings ``k pi / w``, half-width ``arcsin(rho2) / w``."""
    w, n = float(omega), int(strokes)
    h = bound / w**2
    z0 = x0[0] + 1j * x0[1] / w
    rho2 = abs(z0) / h / (2.0 * np.sqrt(n * (n - 1.0)))
    beta = np.arcsin(min(rho2, 1.0))
    G = 1j * z0 / h
    sigma = 1.0 if G.real >= 0 else -1.0
    k = np.arange(n)
    lo = np.maximum(k * np.pi - beta, 0.0) / w
    hi = (k * np.pi + beta) / w
    lv = sigma * bound * np.where(k % 2 == 0, 1.0, -1.0)
    return make_plan(w, x0, lo, hi, lv, bound=bound, kind="report formula, delta = 0")


def reproduce_table_6_2() -> Table62Reproduction:
    """Invert every excited row of Table 6.2 (see module docs)."""
    from imsc_opt.minfuel.audit import certified_plan

    t1, t2 = table("table_6_1"), table("table_6_2")
    w6 = np.asarray(t1["frequencies"][:6], dtype=float)
    a = modal_weights(w6)
    rows = []
    for ci, M in enumerate(t2["bounds"]):
        total = N_ACTUATORS * M
        for r in range(6):
            r0, psi = float(t2["r0"][r]), float(t2["psi"][r])
            n, tf = t2["strokes"][ci][r], t2["final_time"][ci][r]
            if r0 == 0 or not np.isfinite(tf):
                continue
            w = float(w6[r])
            x0 = (r0 * np.sin(psi), w * r0 * np.cos(psi))
            Nx, window = implied_exact_bound(x0, w, n, tf)
            Nx_lo, _ = implied_exact_bound(x0, w, n, tf - TF_ROUNDING)
            Nx_hi, _ = implied_exact_bound(x0, w, n, tf + TF_ROUNDING)
            if np.isfinite(Nx):
                # printed: audited first (CertificationError if it fails)
                p, audit = certified_plan(w, x0, Nx, strokes=n)
                term, fuel = audit.terminal_error_relative, p.fuel
            else:
                term = fuel = float("nan")
            Nr = report_formula_bound(r0, w, n, tf)
            Nr_lo = report_formula_bound(r0, w, n, tf - TF_ROUNDING)
            Nr_hi = report_formula_bound(r0, w, n, tf + TF_ROUNDING)
            if np.isfinite(Nr):
                rp = report_formula_plan(x0, w, Nr, n)
                fs = rp.final_state
                resid = float(np.hypot(fs[0], fs[1] / w) / r0)
                arr = float(elastic_plan(x0, w, Nr, strokes=n).final_time)
            else:
                resid = arr = float("nan")
            rows.append(Table62Row(
                case=ci + 1, mode=r + 1, actuator_bound=float(M), omega=w, r0=r0, psi=psi,
                x0=x0, strokes=int(n), final_time=float(tf), weight=float(a[r]),
                feasible_times=window, exact_bound=Nx,
                exact_bound_interval=_interval(Nx_lo, Nx_hi),
                exact_cinv_norm=_interval(a[r] * total / Nx_lo, a[r] * total / Nx_hi),
                exact_terminal_error=term, report_bound=Nr,
                report_bound_interval=_interval(Nr_lo, Nr_hi),
                report_cinv_norm=_interval(a[r] * total / Nr_lo, a[r] * total / Nr_hi),
                report_plan_residual=resid, report_bound_arrival=arr, exact_fuel=fuel,
                fuel_ratio=fuel / (r0 * w) if np.isfinite(fuel) else float("nan")))
    return _assess(tuple(rows), w6)


def _common(intervals):
    lo = max(i[0] for i in intervals)
    hi = min(i[1] for i in intervals)
    return (lo, hi) if lo <= hi else (float("nan"), float("nan"))


def _consistent_subset(rows, key):
    """Largest subset of rows whose intervals intersect (leave-one-out, greedy)."""
    have = [r for r in rows if np.all(np.isfinite(getattr(r, key)))]
    keep = list(have)
    while keep and not np.isfinite(_common([getattr(r, key) for r in keep])[0]):
        # drop the row whose removal widens the intersection most
        best = None
        for i in range(len(keep)):
            rest = keep[:i] + keep[i + 1:]
            lo = max(getattr(r, key)[0] for r in rest)
            hi = min(getattr(r, key)[1] for r in rest)
            if best is None or hi - lo > best[0]:
                best = (hi - lo, i)
        keep.pop(best[1])
    return keep, [r for r in have if r not in keep]


def _predict(r: Table62Row, kappa: float) -> Table62Row:
    """The row's times under the bound ``Nhat = a_r 6 M / kappa`` of a common ``kappa``."""
    from dataclasses import replace

    N = r.weight * N_ACTUATORS * r.actuator_bound / kappa
    w, n = r.omega, r.strokes
    rho2 = r.r0 * w * w / N / (2.0 * np.sqrt(n * (n - 1.0)))
    t_rep = ((n - 1) * np.pi + np.arcsin(rho2)) / w if rho2 <= 1 else float("nan")
    p = elastic_plan(r.x0, w, N, strokes=n) if rho2 <= 1 else None
    return replace(r, predicted_final_time=float(t_rep),
                   predicted_exact_final_time=p.final_time if p else float("nan"))


def _assess(rows, w6) -> Table62Reproduction:
    f = []
    keep_r, out_r = _consistent_subset(rows, "report_cinv_norm")
    common_r = _common([r.report_cinv_norm for r in keep_r]) if keep_r else (np.nan, np.nan)
    if np.isfinite(common_r[0]):
        kappa = 0.5 * (common_r[0] + common_r[1])
        rows = tuple(_predict(r, kappa) for r in rows)
        out_r = [r for r in rows if (r.case, r.mode) in {(o.case, o.mode) for o in out_r}]
    keep_x, _ = _consistent_subset(rows, "exact_cinv_norm")
    common_x = _common([r.exact_cinv_norm for r in keep_x]) if keep_x else (np.nan, np.nan)
    nrow = len([r for r in rows if np.all(np.isfinite(r.exact_cinv_norm))])
    f.append(f"report formula (5.107, delta = 0): {len(keep_r)} of "
             f"{len([r for r in rows if np.isfinite(r.report_bound)])} rows are explained by one "
             f"||C^-1||_1 in [{common_r[0]:.1f}, {common_r[1]:.1f}] (t_f rounding +-0.005 s)")
    f.append(f"exact closed form: the largest consistent subset found has {len(keep_x)} of "
             f"{nrow} rows sharing one ||C^-1||_1 "
             f"([{common_x[0]:.1f}, {common_x[1]:.1f}]); per row "
             + ", ".join(f"c{r.case}m{r.mode} {r.exact_cinv_norm[0]:.0f}-"
                         f"{r.exact_cinv_norm[1]:.0f}" for r in rows
                         if np.all(np.isfinite(r.exact_cinv_norm)))
             + ": the table was computed with the approximate formula, not the exact plan")
    for r in rows:
        if not np.isfinite(r.exact_bound):
            f.append(f"case {r.case} mode {r.mode}: no bound gives {r.strokes} strokes at rest by "
                     f"t_f = {r.final_time} s; {r.strokes}-stroke plans rest between "
                     f"{r.feasible_times[0]:.4f} and {r.feasible_times[1]:.4f} s (their strokes "
                     f"are pi/w = {np.pi / r.omega:.4f} s apart); t_f + pi/w = "
                     f"{r.final_time + np.pi / r.omega:.4f} s would fit")
    for r in out_r:
        f.append(f"case {r.case} mode {r.mode}: report-formula ||C^-1||_1 "
                 f"{r.report_cinv_norm[0]:.1f}-{r.report_cinv_norm[1]:.1f} misses the common "
                 f"[{common_r[0]:.1f}, {common_r[1]:.1f}]; with the common value the formula "
                 f"gives t_f = {r.predicted_final_time:.3f} s for n_c = {r.strokes} "
                 f"(printed {r.final_time})")
    for r in rows:
        if not np.isfinite(r.report_bound) and np.isfinite(r.psi) and r.psi != 0:
            Ne = report_formula_bound(r.r0, r.omega, r.strokes, r.final_time, eps=r.psi)
            if np.isfinite(Ne):
                k = r.weight * N_ACTUATORS * r.actuator_bound / Ne
                f.append(f"case {r.case} mode {r.mode}: only with eps = psi = {r.psi} (the phase "
                         f"read as a time offset, which moves the strokes half a period "
                         f"earlier than possible) does (5.107) give a bound, {Ne:.4g}, i.e. "
                         f"||C^-1||_1 = {k:.0f}: still not the common value")
    res = [r.report_plan_residual for r in rows if np.isfinite(r.report_plan_residual)]
    arr = [(r.report_bound_arrival - r.final_time) for r in rows
           if np.isfinite(r.report_bound_arrival)]
    if res:
        f.append(f"the report-formula plans (delta = 0) do not reach rest at t_f: residual "
                 f"|z(t_f)|/r0 from {min(res):.3g} to {max(res):.3g} by exact propagation; the "
                 f"exact n_c-stroke plan at the same bound rests "
                 f"{min(arr):+.4f} to {max(arr):+.4f} s from t_f")
    # identical rows for different bounds
    by = {}
    for r in rows:
        by.setdefault(r.mode, []).append(r)
    for mode, rs in by.items():
        for i in range(len(rs)):
            for j in range(i + 1, len(rs)):
                if (rs[i].strokes, rs[i].final_time) == (rs[j].strokes, rs[j].final_time):
                    f.append(f"mode {mode}: cases {rs[i].case} and {rs[j].case} (M = "
                             f"{rs[i].actuator_bound:g}, {rs[j].actuator_bound:g}) print the same "
                             f"n_c = {rs[i].strokes}, t_f = {rs[i].final_time}; with Nhat "
                             f"proportional to M (5.23) the same n_c gives different t_f")
    for c in sorted({r.case for r in rows}):
        tfs = [r.final_time for r in rows if r.case == c]
        f.append(f"case {c}: the modal final times {tfs} differ (spread "
                 f"{max(tfs) - min(tfs):.2f} s), against the simultaneous-arrival premise of "
                 "Ch. V.2 (5.55)")
    return Table62Reproduction(rows=rows, report_common_cinv_norm=tuple(map(float, common_r)),
                               exact_common_cinv_norm=tuple(map(float, common_x)),
                               outliers=tuple((r.case, r.mode) for r in out_r),
                               findings=tuple(f))


@dataclass(frozen=True)
class LQRComparison:
    """Actuator fuel of the minimum-fuel design against the LQR design of a case.

    Attributes
    ----------
    case : str
    lqr_fuel, lqr_fuel_undamped : float
        ``int sum |F_i| dt`` of the LQR design over the case horizon, with and without the
        structural damping of the plant (Fig. 6.8).
    lqr_modal_fuel, lqr_modal_fuel_undamped : float
        ``int sum |N_r| dt`` of the LQR design (trapezoid on the simulation grid).
    lqr_horizon : float
    rows : tuple of dict
        Per actuator bound and horizon: ``bound``, ``horizon``, ``fuel`` (actuator),
        ``modal_fuel``, ``infimum_modal_fuel``, ``saving`` and ``saving_undamped``
        (``1 - fuel / lqr_fuel``), ``modal_saving``, ``peak_ratio``,
        ``all_within_bounds``, ``max_terminal_error``.
    """

    case: str
    lqr_fuel: float
    lqr_fuel_undamped: float
    lqr_modal_fuel: float
    lqr_modal_fuel_undamped: float
    lqr_horizon: float
    rows: tuple

    def to_dict(self) -> dict:
        return {"case": self.case, "lqr_fuel": self.lqr_fuel,
                "lqr_fuel_undamped": self.lqr_fuel_undamped,
                "lqr_modal_fuel": self.lqr_modal_fuel,
                "lqr_modal_fuel_undamped": self.lqr_modal_fuel_undamped,
                "lqr_horizon": self.lqr_horizon, "rows": list(self.rows)}


def compare_with_lqr(case=None, bounds=(100.0, 180.0, 200.0), horizons=("case", None),
                     setup=None) -> LQRComparison:
    """Minimum-fuel designs (synthesised actuator fuel) against ``lqr_case(case).fuel``.

    ``horizons`` are the common final times to try: ``"case"`` (the LQR horizon, 5 s for
    Ch. VI), ``None`` (the largest modal minimum time) or numbers.
    """
    from imsc_opt.closed_loop import lqr_case
    from imsc_opt.control_setup import control_setup
    from imsc_opt.minfuel.audit import audit_design, require
    from imsc_opt.minfuel.synthesis import design_case

    s = setup if setup is not None else control_setup(case)
    lq = lqr_case(s.case)

    def modal(res):
        return float(np.trapezoid(np.abs(res.modal_force), res.t, axis=1).sum())

    rows = []
    for M in bounds:
        for T in horizons:
            d = design_case(setup=s, bound=M, horizon=T)
            require(audit_design(d), f"case {s.case.name}, M = {M:g}")
            rows.append({
                "bound": float(M), "horizon": d.horizon, "fuel": d.fuel,
                "modal_fuel": d.modal_fuel, "infimum_modal_fuel": d.infimum_fuel,
                "saving": 1.0 - d.fuel / lq.fuel,
                "saving_undamped": 1.0 - d.fuel / lq.controlled_undamped.total_fuel,
                "modal_saving": 1.0 - d.modal_fuel / modal(lq.controlled),
                "modal_saving_undamped": 1.0 - d.modal_fuel / modal(lq.controlled_undamped),
                "peak_ratio": [float(v) for v in d.synthesis.peak_ratio],
                "all_within_bounds": d.synthesis.all_within_bounds,
                "max_terminal_error": d.max_terminal_error})
    return LQRComparison(case=s.case.name, lqr_fuel=lq.fuel,
                         lqr_fuel_undamped=lq.controlled_undamped.total_fuel,
                         lqr_modal_fuel=modal(lq.controlled),
                         lqr_modal_fuel_undamped=modal(lq.controlled_undamped),
                         lqr_horizon=float(s.case.horizon), rows=tuple(rows))


def report_data_modal_comparison(horizon: float = 5.0, steps: int = 20_000) -> dict:
    """Modal fuel of minimum-fuel control against the LQR design on the *published* modal
    data (Table 6.1 frequencies, Table 6.2 initial states; no ``C`` is published, so only
    modal fuel ``int sum |N_r| dt`` can be compared).

    LQR: ``rho = 4`` (Ch. VI), closed loop propagated exactly by the matrix exponential of
    one step, ``|N|`` integrated by the trapezoid rule on ``steps`` steps over ``horizon``
    (the closed-loop force is smooth; 2e4 steps give ~1e-8 relative), with and without the
    structural damping 0.05.  Minimum fuel: the exact plans of the Table 6.2 rows at their
    implied bounds; a row without a bound (mode 6) is counted at its infimum ``r0 w``, so
    the minimum-fuel totals are lower bounds for those cases.
    """
    from scipy.linalg import expm

    from imsc_opt.lqr import modal_lqr

    t1, t2 = table("table_6_1"), table("table_6_2")
    w = np.asarray(t1["frequencies"][:6], dtype=float)
    d = modal_lqr(w, rho=float(t1["rho"]))
    h = horizon / steps
    lqr = {}
    for label, zs in (("undamped", 0.0), ("damped", float(t1["structural_damping"]))):
        total = 0.0
        for r in range(6):
            r0, psi = float(t2["r0"][r]), float(t2["psi"][r])
            if r0 == 0:
                continue
            A = np.array([[0.0, 1.0], [-w[r] ** 2 - d.gain_position[r],
                                       -d.gain_velocity[r] - 2 * zs * w[r]]])
            Phi = expm(A * h)
            x = np.array([r0 * np.sin(psi), w[r] * r0 * np.cos(psi)])
            X = np.empty((steps + 1, 2))
            X[0] = x
            for k in range(steps):
                X[k + 1] = Phi @ X[k]
            N = -(d.gain_position[r] * X[:, 0] + d.gain_velocity[r] * X[:, 1])
            total += float(np.trapezoid(np.abs(N), dx=h))
        lqr[label] = total
    rep = reproduce_table_6_2()
    cases = []
    for c in sorted({r.case for r in rep.rows}):
        rs = [r for r in rep.rows if r.case == c]
        mf = sum(r.exact_fuel if np.isfinite(r.exact_fuel) else r.r0 * r.omega for r in rs)
        cases.append({"case": c, "actuator_bound": rs[0].actuator_bound, "modal_fuel": mf,
                      "saving_vs_undamped": 1 - mf / lqr["undamped"],
                      "saving_vs_damped": 1 - mf / lqr["damped"]})
    infimum = float(sum(float(t2["r0"][r]) * w[r] for r in range(6)))
    return {"lqr_modal_fuel": lqr, "horizon": horizon, "infimum_modal_fuel": infimum,
            "cases": cases}
