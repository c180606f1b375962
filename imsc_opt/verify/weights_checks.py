"""Check of the default modal weights (5.18, 5.19) on their own (report Ch. V.1).

:func:`~imsc_opt.verify.minfuel_checks.modal_bounds_5_23` checks the total the weights
split (5.22), which any permutation of the weights leaves unchanged: reversing their
order moves ``J_imsc`` of Ch. VI by 0.36 % and IMSC's minimum time by 43 % with that check
passing.  This one recomputes each mode's weight from the definition and compares it with
the weight, and the bound, each modal plan was built with.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.verify.result import check


def weights_by_definition(omega) -> list[float]:
    """``a_r`` of (5.18, 5.19), one mode at a time from its frequency ``w_r``: ``1/c`` for a
    rigid-body mode (``w_r = 0``); for an elastic one ``(c - n_r)(S - w_r) / (c (c - n_r
    - 1) S)``, ``S`` the sum of the controlled elastic frequencies, ``n_r`` the number of
    rigid-body modes (``(c - n_r) / c`` when a single mode is elastic)."""
    w = [float(x) for x in omega]
    c = len(w)
    elastic = [x for x in w if x != 0.0]
    nr, S = c - len(elastic), sum(elastic)
    out = []
    for x in w:
        if x == 0.0:
            out.append(1.0 / c)
        elif len(elastic) == 1:
            out.append((c - nr) / c)
        else:
            out.append((c - nr) * (S - x) / (c * (c - nr - 1) * S))
    return out


def weights_5_18_5_19(ctx):
    """Each modal plan's bound is ``a_r sum M_i / ||C^-1||_1`` with ``a_r`` of (5.18, 5.19)
    for *its own* frequency.

    For every design of the minfuel checks (M = 100, 180, 200 lbf; the case horizon and
    the shortest common one): the design's weights against :func:`weights_by_definition`
    of the design's frequencies, and each plan's bound divided by the total
    ``sum M_i / ||C^-1||_1`` (``C^-1`` by LU solves) against the same.  Also the
    properties the report asks of them: they sum to 1 (5.17) and the elastic modes' do
    not increase with frequency ("inversely proportional in some manner to the
    eigenvalues", 5.19; 1 if a pair is out of order).  Error: the largest absolute
    difference; tolerance ``max(1e-12, 10 c cond_1(C) eps)`` (the LU solve's forward
    error; a permutation of the weights is off by their spread, 0.057 on Ch. VI)."""
    from imsc_opt.verify.minfuel_checks import _designs, _inverse_columns

    C = np.asarray(ctx.setup.C, float)
    c = C.shape[0]
    _, X, _ = _inverse_columns(C)
    inv1 = float(np.abs(X).sum(axis=0).max())
    tol = max(1e-12, 10.0 * c * float(np.abs(C).sum(axis=0).max()) * inv1
              * np.finfo(float).eps)
    errs = {}
    for (M, _T), d in _designs(ctx).items():
        want = np.array(weights_by_definition(d.omega))
        total = float(np.sum(np.broadcast_to(M, (c,)))) / inv1
        used = np.array([p.bound for p in d.plans], float) / total
        errs[f"weights (M={M:g})"] = float(np.abs(np.asarray(d.bounds.weights) - want).max())
        errs[f"plan bounds (M={M:g})"] = float(np.abs(used - want).max())
        errs["sum (5.17)"] = abs(float(np.sum(d.bounds.weights)) - 1.0)
        w = np.asarray(d.omega, float)
        order = np.argsort(w, kind="stable")
        order = order[w[order] > 0]                  # the elastic modes (5.19)
        a = np.asarray(d.bounds.weights, float)[order]
        errs["order"] = max(errs.get("order", 0.0),
                            1.0 if np.any(np.diff(a) > tol) else 0.0)
    worst = max(errs, key=errs.get)
    a = weights_by_definition(ctx.setup.omega_controlled)
    return check("minfuel.weights_5_18_5_19", errs[worst], tol,
                 f"a_r = {', '.join(f'{x:.4f}' for x in a)} by definition; worst: {worst}")


#: the name groups of these checks (``[checks] run`` of a case file selects by group)
GROUPS = ("minfuel",)
CHECKS = [weights_5_18_5_19]
