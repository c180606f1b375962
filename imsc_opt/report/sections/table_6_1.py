"""The report section ``table_6_1``: Table 6.1 reproduction.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.report.document import Figure, ReportContext, Section, Table, num, pct, section


@section("table_6_1", "Table 6.1 reproduction")
def table_6_1_section(ctx: ReportContext) -> Section:
    from imsc_opt.lqr import modal_lqr
    from imsc_opt.report import plots

    t = ctx.reference("table_6_1")
    w = np.array(t["frequencies"])
    n = len(t["modified_frequency"])
    d = modal_lqr(w[:n], rho=t["rho"], structural_damping=t["structural_damping"])
    rows = []
    for r in range(n):
        rows.append([r + 1, num(w[r], 7), num(t["modified_frequency"][r], 7),
                     num(d.omega_n[r], 7), num(d.omega_n[r] / t["modified_frequency"][r] - 1, 2),
                     num(t["damped_frequency"][r], 7), num(d.omega_d[r], 7),
                     num(d.omega_d[r] / t["damped_frequency"][r] - 1, 2)])
    zeta_err = float(np.max(np.abs(d.zeta / t["damping_ratio"] - 1)))
    phase_err = float(np.max(np.abs(d.phase / t["phase_angle"] - 1)))
    body = [f"The closed-form modal LQR (3.11-3.15) on the published frequencies, with "
            f"rho = R ω^2 = {num(t['rho'])} for every mode and structural damping "
            f"{num(t['structural_damping'])} added to the control damping, as in the report.",
            Table(["mode (#)", "ω published (rad/s)", "ω_n published (rad/s)",
                   "ω_n computed (rad/s)", "rel. error (-)", "ω_d published (rad/s)",
                   "ω_d computed (rad/s)", "rel. error (-)"], rows,
                  caption=f"Table 6.1: modified (closed-loop) and damped frequencies (rad/s); "
                          f"source {t['source']}.", align=">" * 8),
            Table(["quantity", "unit", "published", "computed",
                   "max rel. error over modes (-)"],
                  [["damping ratio ζ", "-", num(t["damping_ratio"], 7), num(d.zeta[0], 7),
                    num(zeta_err, 2)],
                   ["phase angle φ", "rad", num(t["phase_angle"], 7), num(d.phase[0], 7),
                    num(phase_err, 2)]],
                  caption="Table 6.1: damping ratio and phase angle (equal for all modes, "
                          "since rho is).", align="<<>>>"),
            "The table prints six digits, so relative errors up to a few 1e-7 are rounding; "
            "`imsc-opt verify` checks this table to 1e-5 (`lqr.table_6_1`)."]
    if not ctx.ch6_layout:
        body.append(f"Case {ctx.case.name} does not have the Ch. VI layout, so its "
                    "frequencies are not compared with the published ones.")
        return Section("Table 6.1 reproduction", body)
    m = ctx.modal
    k = min(m.n_modes, w.size)
    res = m.frequencies[:k] / w[:k] - 1
    rms = float(np.sqrt(np.mean(res**2)))
    sym_pub = ctx.reference("ch6_modes")["symmetry"]
    c = ctx.case.controlled_modes
    same = tuple(m.symmetry[:len(sym_pub)]) == tuple(sym_pub)
    body += [f"The FE model's own frequencies (case {ctx.case.name}) against the published "
             f"ones: calibration residual **{100 * rms:.1f} % RMS** over {k} modes; symmetry "
             f"order of the controlled modes {' '.join(m.symmetry[:c])} "
             f"({'as' if same else 'unlike'} the report's {' '.join(sym_pub)}).",
             Figure("frequencies", plots.png_bytes(plots.frequency_comparison(
                 m.frequencies, w, m.symmetry, model_label=f"FE model ({ctx.case.name})")),
                 "Natural frequencies of the FE model against Table 6.1, and the relative "
                 "residual per mode (labels: symmetry class of the model's mode).",
                 ref="Table 6.1"),
             Table(["mode (#)", "published (rad/s)", "model (rad/s)", "residual (%)"],
                   [[r + 1, num(w[r], 7), float(m.frequencies[r]), pct(res[r])]
                    for r in range(k)],
                   caption="Natural frequencies (rad/s): Table 6.1 against the FE model.",
                   align=">>>>")]
    return Section("Table 6.1 reproduction", body)
