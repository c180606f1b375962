"""Checks of the closed-form modal LQR (report Ch. III) against independent numerics.

The closed form (:mod:`imsc_opt.lqr`) is compared with: an mpmath Newton-Kleinman Riccati
solution at 50 digits, scipy's ``solve_continuous_are``, the coupled (full-state) Riccati
equation in modal and in actuator coordinates, and finite-horizon LQ problems transcribed
exactly (ZOH) and solved as a QP (cvxpy/Clarabel) and as an NLP (CasADi/IPOPT).  None of
the numerical methods uses the closed form.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.lqr import modal_lqr
from imsc_opt.reference import table
from imsc_opt.verify.result import check


def _mode_system(w: float):
    return np.array([[0.0, 1.0], [-w * w, 0.0]]), np.array([[0.0], [1.0]])


def _sweep():
    """Modes over many decades: (w, R, Q11, Q22), including the ill-scaled mode on which
    scipy's ARE was seen to lose accuracy (ARCHITECTURE.md)."""
    rng = np.random.default_rng(20261214)
    cases = [(22.56, 6.13, 0.0154, 63.6), (0.0, 2.0, 1.0, 1.0), (1e-3, 1e4, 1e-6, 1.0),
             (1e3, 1e-8, 1e6, 1.0), (3.0, 4.0 / 9.0, 9.0, 1.0)]
    for _ in range(10):
        w = 10 ** rng.uniform(-2, 3)
        R = 10 ** rng.uniform(-4, 4)
        cases.append((w, R, 10 ** rng.uniform(-3, 3), 10 ** rng.uniform(-3, 3)))
    return cases


def table_6_1(ctx):
    """Table 6.1 (w_n, zeta, w_d, phase) from its frequencies, rho = 4, zeta_s = 0.05.

    The table prints six decimals (relative rounding up to ~2e-7 on the smallest entry,
    5e-7 on the phases); the report's own arithmetic was seen to differ by ~1e-6 (measured
    7.9e-7); tolerance 1e-5, while a wrong zeta or w_d formula is off by 1e-2 or more."""
    t = table("table_6_1")
    d = modal_lqr(t["frequencies"][:6], rho=t["rho"], structural_damping=t["structural_damping"])
    errs = [np.abs(d.omega_n / np.array(t["modified_frequency"]) - 1).max(),
            np.abs(d.omega_d / np.array(t["damped_frequency"]) - 1).max(),
            np.abs(d.zeta / t["damping_ratio"] - 1).max(),
            np.abs(d.phase / t["phase_angle"] - 1).max()]
    return check("lqr.table_6_1", max(errs), 1e-5, "max relative error over all columns")


def _entrywise(K, Kref):
    return float(np.max(np.abs(K - Kref) / np.maximum(np.abs(Kref), 1e-300)))


def mpmath_reference(ctx):
    """Closed-form K (3.11) against a 50-digit Newton-Kleinman solution, entrywise.

    Over the default case's controlled modes and modes spanning many decades.  The closed
    form evaluates a few square roots without cancellation, so its entries carry a few
    ulps of relative error; 1e-12 leaves room for that and nothing else."""
    from imsc_opt.transcribe.riccati import care_mpmath

    d0 = _modal_design(ctx)[1]
    cases = _sweep() + list(zip(d0.omega, d0.R, d0.Q11, d0.Q22))
    worst = 0.0
    for w, R, q11, q22 in cases:
        d = modal_lqr(w, R=R, Q11=q11, Q22=q22, allow_overdamped=True)
        A, b = _mode_system(w)
        ref = care_mpmath(A, b, np.diag([q11, q22]), np.array([[R]]), dps=50)
        worst = max(worst, _entrywise(d.riccati_matrix(0), ref.K))
    return check("lqr.closed_form_vs_mpmath", worst, 1e-12,
                 f"max entrywise relative error over {len(cases)} modes")


def riccati_residual(ctx):
    """Relative Riccati residual of the closed-form K, evaluated exactly (mpmath, 40
    digits) over the sweep of :func:`_sweep`.

    The residual is normalised by the sum of the term norms, so a K correct to a few
    ulps entrywise (``lqr.closed_form_vs_mpmath``) gives a few 1e-16; tolerance 1e-14
    (a few dozen ulps), while a wrong gain formula leaves O(1)."""
    from imsc_opt.transcribe.riccati import riccati_residual as residual

    worst = 0.0
    for w, R, q11, q22 in _sweep():
        d = modal_lqr(w, R=R, Q11=q11, Q22=q22, allow_overdamped=True)
        A, b = _mode_system(w)
        worst = max(worst, residual(A, b, np.diag([q11, q22]), np.array([[R]]),
                                    d.riccati_matrix(0), dps=40))
    return check("lqr.riccati_residual", worst, 1e-14,
                 "max ||A'K + KA - KbR^-1b'K + Q|| / (sum of term norms), exact evaluation")


def scipy_are(ctx):
    """Closed form against scipy's ``solve_continuous_are``, normwise.

    scipy's solver is backward stable, so it agrees with the closed form to rounding in
    norm (tolerance 1e-10 relative to ``||K||``); it is *not* accurate entrywise on
    ill-scaled modes, where a small ``K12`` sits beside a large ``K11``: the detail line
    reports scipy's worst entrywise error against the 50-digit reference next to the
    closed form's (measured 2.3e-3 against 1.7e-16 at w = 448, R = 714, Q = diag(0.41,
    163); 3.3e-8 on ARCHITECTURE.md's w = 22.56 mode).  Accuracy is judged against
    mpmath, never against scipy.
    """
    from imsc_opt.transcribe.riccati import care_mpmath, care_scipy

    worst_norm, worst_sp, worst_cf, where = 0.0, 0.0, 0.0, None
    for w, R, q11, q22 in _sweep():
        d = modal_lqr(w, R=R, Q11=q11, Q22=q22, allow_overdamped=True)
        A, b = _mode_system(w)
        Q, Rm = np.diag([q11, q22]), np.array([[R]])
        Ks, Kc = care_scipy(A, b, Q, Rm).K, d.riccati_matrix(0)
        worst_norm = max(worst_norm, float(np.linalg.norm(Ks - Kc) / np.linalg.norm(Kc)))
        Km = care_mpmath(A, b, Q, Rm, dps=50).K
        e_sp = _entrywise(Ks, Km)
        if e_sp > worst_sp:
            worst_sp, where = e_sp, (w, R, q11, q22)
        worst_cf = max(worst_cf, _entrywise(Kc, Km))
    return check("lqr.scipy_are_agreement", worst_norm, 1e-10,
                 f"||K_scipy - K_closed|| / ||K||; entrywise vs mpmath: scipy {worst_sp:.1e} "
                 f"(w={where[0]:.4g}, R={where[1]:.4g}), closed form {worst_cf:.1e}")


def _modal_design(ctx):
    from imsc_opt.closed_loop import lqr_design

    w = ctx.setup.omega_controlled
    return w, lqr_design(w, ctx.case.lqr_rho)


def _modal_state_space(w):
    c = w.size
    A = np.zeros((2 * c, 2 * c))
    A[:c, c:] = np.eye(c)
    A[c:, :c] = -np.diag(w**2)
    return A


def coupled_modal_are(ctx):
    """The block-diagonal modal Riccati solution is the full modal-space ARE solution.

    With the modal forces as independent inputs (``B = [0; I]``), a block-diagonal ``Q``
    and diagonal ``R``, the 2c-state ARE decouples; scipy solves it whole.  Tolerance
    1e-9 relative to ``||K||``: scipy's backward error times the problem's conditioning
    (the modes here are well scaled)."""
    import scipy.linalg as sla

    w, d = _modal_design(ctx)
    c = w.size
    A = _modal_state_space(w)
    Bm = np.vstack([np.zeros((c, c)), np.eye(c)])
    Q = np.diag(np.concatenate([d.Q11, d.Q22]))
    P = sla.solve_continuous_are(A, Bm, Q, np.diag(d.R))
    Kblk = np.zeros_like(P)
    idx = np.arange(c)
    Kblk[idx, idx], Kblk[idx, c + idx] = d.K11, d.K12
    Kblk[c + idx, idx], Kblk[c + idx, c + idx] = d.K12, d.K22
    err = np.abs(P - Kblk).max() / np.abs(P).max()
    return check("lqr.coupled_modal_are", float(err), 1e-9,
                 "max |P_full - blockdiag(K_r)| / max |P_full|")


def imsc_equals_full_lqr(ctx):
    """IMSC gains equal the full LQR gains in actuator coordinates for the modal cost.

    With ``N = C F`` the modal cost ``int x'Qx + N'RN`` is ``int x'Qx + F'(C'RC)F``; the full
    LQR on ``(A, [0; C])`` then gives ``F = -(C'RC)^-1 [0; C]' P x = -C^-1 R^-1 [0 I] P x``,
    which is ``C^-1`` times the IMSC modal law (2.75, 3.12): IMSC is optimal for that cost.
    Checked with scipy's ARE on the 2c-state system; tolerance 1e-8 relative (scipy's
    accuracy on a 12-state ARE with the actuator coupling)."""
    import scipy.linalg as sla

    w, d = _modal_design(ctx)
    c = w.size
    C = ctx.setup.C
    A = _modal_state_space(w)
    Ba = np.vstack([np.zeros((c, c)), C])
    Q = np.diag(np.concatenate([d.Q11, d.Q22]))
    RF = C.T @ np.diag(d.R) @ C
    P = sla.solve_continuous_are(A, Ba, Q, RF)
    G_full = np.linalg.solve(RF, Ba.T @ P)
    G_imsc = np.linalg.solve(C, np.hstack([np.diag(d.gain_position), np.diag(d.gain_velocity)]))
    err = np.abs(G_full - G_imsc).max() / np.abs(G_imsc).max()
    return check("lqr.imsc_equals_full_lqr", float(err), 1e-8,
                 "max |G_full - C^-1 G_modal| / max |G|, actuator coordinates")


def _finite_horizon_problem(ctx):
    """The scaled LQ problem of :func:`finite_horizon_transcription` and its steps ``K``
    (built, not solved): ``(design, A, B, Q, R, x0, T, K, s)``."""
    from imsc_opt.optimum.scaling import unit_scales

    w, d = _modal_design(ctx)
    c = w.size
    st = ctx.setup.initial
    x0 = np.concatenate([st.displacement[:c], st.velocity[:c]])
    A = _modal_state_space(w)
    Bm = np.vstack([np.zeros((c, c)), np.eye(c)])
    Q = np.diag(np.concatenate([d.Q11, d.Q22]))
    R = np.diag(d.R)
    rate = float(np.min(d.zeta_control * d.omega_n))  # slowest closed-loop decay
    T = 12.0 / rate  # cost beyond T: exp(-2 rate T) = exp(-24) ~ 4e-11
    s, D = unit_scales(A, x0, T)
    A, Bm, Q = A * D[None, :] / D[:, None] / s, Bm / D[:, None] / s, D[:, None] * Q * D
    x0, T = x0 / D, T * s
    K = int(np.ceil(T / 0.0125))  # h <= 1/80 (scaled): Richardson residual ~2e-8 (measured)
    return d, A, Bm, Q, R, x0, T, K, s


def check_finite_horizon_size(ctx) -> None:
    """Refuse, before any check runs, a case whose finite-horizon LQ check would need a
    QP beyond the memory budget: its ``2 K`` steps follow the slowest closed-loop decay
    over the fastest mode's time scale (a rigid-body mode beside kHz modes asks for
    millions of steps, and ended in ``std::bad_alloc`` without a line of output).

    Raises
    ------
    InputError
        Naming the case, with the estimate (:func:`imsc_opt.budget.lq_bytes`).
    """
    from imsc_opt.budget import check_size, lq_bytes

    d, A, *_rest, K, s = _finite_horizon_problem(ctx)
    n = A.shape[0]
    check_size(f"case '{ctx.case.name}': check lqr.finite_horizon_qp (its QP spans the "
               "slowest closed-loop decay in steps of the fastest mode; checks.run in a case "
               "file deselects the lqr checks)", lq_bytes(2 * K, n),
               f"QP of {2 * K:,} steps x {n} states")


def finite_horizon_transcription(ctx):
    """Finite-horizon LQ, transcribed exactly (ZOH), tends to ``x0' K x0``.

    The controlled modes of the case from its initial condition, horizon ``T = 12 /
    min(zeta w_n)`` (16.6 s on the default case): the cost left beyond it is
    ``exp(-2 zeta w_n T) = exp(-24)`` of the slowest mode's.
    The QP (cvxpy/Clarabel) at K and 2K steps has an O(h^2) sampled-data error (measured
    ratio 4.01 per halving); one Richardson step removes it, leaving O(h^4): measured
    2.3e-8 at h = 1/160 s (ratio 16 per halving).  Tolerance 1e-7 relative.  The CasADi
    NLP at K steps must agree with the QP's cost to 1e-7 (two solvers, same discrete
    problem), and its *control history* with the exact solution of the same discrete
    problem, the backward Riccati recursion (``max |u_nlp - u_dre| / max |u_dre|``,
    measured 1e-15 on ch6 and the beam), not only in the cost, which is quadratic in a
    control error at the optimum and would hide one of 1e-4.  The QP's own controls are
    only as close as Clarabel's termination lets them (a gap of 1e-12 of the cost leaves
    ~1e-7 to 1e-6 in the controls: measured 2.5e-7 on the beam), so they are shown, not
    judged.

    The QP and NLP are solved in the powers-of-two units of
    :func:`~imsc_opt.optimum.scaling.unit_scales` (``t' = s t``, ``x = D z``:
    ``A' = D^-1 A D / s``, ``B' = D^-1 B / s``, ``Q' = D Q D``, cost ``J = J' / s``; the
    step ``1/80`` of scaled time): the identity for Ch. VI (``w <= 15.85 rad/s``), ``s =
    2048`` for the Nastran beam, whose kHz modes would otherwise get one step.
    """
    from imsc_opt.transcribe.lq import discrete_riccati_cost, solve_lq_nlp, solve_lq_qp

    check_finite_horizon_size(ctx)  # also when run without prepare()
    d, A, Bm, Q, R, x0, T, K, s = _finite_horizon_problem(ctx)
    st = ctx.setup.initial
    c = d.n_modes
    qp = solve_lq_qp(A, Bm, Q, R, x0, T, K)
    nlp = solve_lq_nlp(A, Bm, Q, R, x0, T, K)
    j1, jn = qp.cost / s, nlp.cost / s
    j2 = solve_lq_qp(A, Bm, Q, R, x0, T, 2 * K).cost / s
    j_inf = j2 + (j2 - j1) / 3.0
    exact = float(d.cost(st.displacement[:c], st.velocity[:c]).sum())
    err = abs(j_inf / exact - 1)
    dre = discrete_riccati_cost(A, Bm, Q, R, x0, T, K)
    u_scale = np.abs(dre.u).max()
    u_err = float(np.abs(nlp.u - dre.u).max() / u_scale)
    qp_u_err = float(np.abs(qp.u - dre.u).max() / u_scale)
    nlp_err = max(abs(jn / j1 - 1), u_err)
    return [check("lqr.finite_horizon_qp", err, 1e-7,
                  f"Richardson(K={K}, {2 * K}) QP cost vs x0'Kx0 = {exact:.6g}; "
                  f"raw K={2 * K}: {abs(j2 / exact - 1):.1e}"),
            check("lqr.finite_horizon_nlp_vs_qp", nlp_err, 1e-7,
                  f"CasADi/IPOPT at K={K}: controls vs the Riccati recursion "
                  f"{u_err:.1e}, cost vs cvxpy/Clarabel {abs(jn / j1 - 1):.1e} "
                  f"(Clarabel's controls {qp_u_err:.1e}, not judged)")]


#: run by :func:`imsc_opt.verify.prepare` before any check
PRECHECKS = [check_finite_horizon_size]

CHECKS = [table_6_1, mpmath_reference, riccati_residual, scipy_are, coupled_modal_are,
          imsc_equals_full_lqr, finite_horizon_transcription]
