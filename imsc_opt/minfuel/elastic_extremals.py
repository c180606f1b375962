"""The Pontryagin extremals of one elastic mode in the rotating frame (report Ch. V.3, App. D).

The candidates of :mod:`~imsc_opt.minfuel.elastic` (its docstring derives them): over the
stroke count ``m``, the first stroke's sign and the four patterns (full strokes, first
cut by ``t = 0``, last cut by the final time, both cut), the closed-form stroke
half-width ``beta`` and first centre ``a`` (D2.6, D3.5, 5.88), each candidate's
violation of its own assumptions (windows fitting the horizon), the choice of the one
valid candidate (:func:`_candidates`, :func:`_pick`), and the minimum time as the limit
``beta = pi/2`` of the *both cut* pattern (:func:`_min_time_norm`).  All in normalised
time ``s = w t`` and units of ``h = Nhat / w^2``; the public functions are in
:mod:`~imsc_opt.minfuel.elastic`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["EPS", "PI", "TIME_TOL", "VALID_TOL"]


PI = np.pi
EPS = float(np.finfo(float).eps)


#: validity tolerance of a candidate's stroke windows (radians of normalised time), scaled
#: by ``min(1, |G|)`` so that it stays below the size of the strokes of a tiny state
VALID_TOL = 1e-9


def _tols(rho, span):
    """Acceptance tolerances for targets of size ``rho = |G| = r0 w^2 / Nhat``: one for the
    terms computed to relative precision (which side of a circle the target is on; near
    the origin a circle through it departs from its tangent by ``~rho^2``, hence the
    square), one for angles, which carry absolute rounding ``~eps max(1, span)``."""
    tc = VALID_TOL * np.minimum(1.0, rho) ** 2 + 1e-300
    return tc, VALID_TOL * np.minimum(1.0, rho) + 1e-15 * np.maximum(1.0, span)


def _viol(chord, angle, tc, ta):
    """Normalised violation ``max(chord / tc, angle / ta)`` (<= 1: valid); NaN -> inf."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        v = np.maximum.reduce(np.broadcast_arrays(*angle)) / ta
        if chord:
            v = np.maximum(v, np.maximum.reduce(np.broadcast_arrays(*chord)) / tc)
    return np.where(np.isnan(v), np.inf, np.maximum(v, 0.0))


#: relative slack under which a horizon counts as the minimum time itself
TIME_TOL = 1e-12


def _wrap(x):
    """Angle in ``(-pi, pi]``."""
    return x - 2 * PI * np.ceil((x - PI) / (2 * PI))


def _min_time_norm(G):
    """Normalised minimum time ``w T_min`` for moment targets ``G`` (1-D complex array)."""
    n = G.size
    tc, ta = _tols(np.abs(G), np.abs(G) + PI)
    best = np.full(n, np.inf)
    bestv = np.full(n, np.inf)
    fallback = np.full(n, np.inf)
    for sg in (1.0, -1.0):
        W = sg * G - 1j
        R = np.abs(W)
        # |W| - 1 and the single-arc length arg(i W) without cancellation for small |G|
        R1 = (np.abs(G) ** 2 - 2.0 * sg * G.imag) / (R + 1.0)
        L1 = np.angle(1.0 + 1j * sg * G)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            mlo = np.maximum(1.0, np.ceil((R - 1.0) / 2.0 + 1.0 - 1e-12))
            for dm in (0.0, 1.0):
                m = mlo + dm
                # cos(angle) = q = (4 (m-1)^2 - 1 - R^2) / (2R); 1 -+ q factorised with
                # R - 1 = R1 so that arccos keeps its digits near q = +-1 (small states)
                k = 2.0 * (m - 1.0)
                omq = (R1 + (2.0 - k)) * (R + 1.0 + k) / (2.0 * R)
                opq = (k - R1) * (k + R1) / (2.0 * R)
                ang = 2.0 * np.arctan2(np.sqrt(np.maximum(omq, 0.0)),
                                       np.sqrt(np.maximum(opq, 0.0)))
                for pm in (1.0, -1.0):
                    # Omega = wrap(arg W - pi/2 +- ang) in (-pi, pi]; with arg W + pi/2 = L1
                    # (mod 2 pi), Omega + pi = (L1 +- ang) mod 2 pi in (0, 2 pi]: computed
                    # that way the time keeps its digits when it is tiny (small states)
                    Op = np.mod(L1 + pm * ang, 2 * PI)
                    Op = np.where(Op == 0, 2 * PI, Op)
                    Th = np.where(m == 1, L1, Op + (m - 2.0) * PI)
                    Om = Th - (m - 1.0) * PI
                    # first arc length l1 = a + pi/2 = arg(i Z), Z = W + i e^{i Omega}, with
                    # e^{i Omega} = (-1)^(m-1) e^{i Th} (no rounding of pi); last arc l2
                    sgn = np.where(np.mod(m - 1.0, 2.0) == 0, 1.0, -1.0)
                    l1 = np.angle(1j * sg * G + 1.0 - sgn * np.exp(1j * Th))
                    l2 = Th - (m - 2.0) * PI - l1
                    # arc lengths are computed to relative precision: judge them so
                    tl = 1e-12 * np.maximum(Th, 1e-300)
                    v_regular = np.maximum(_viol([-omq], [-opq, l1 - PI, l2 - PI], tc, ta),
                                           _viol([], [-l1, -l2, -Th], tl, tl))
                    # a single arc (the point is on a last circle) must have length > 0
                    v_single = _viol([np.abs(R1)], [Om - PI, np.where(Om > 0, 0.0, np.inf)],
                                     tc, ta)
                    viol = np.where(m == 1, v_single, v_regular)
                    ok = viol <= 1.0
                    take = ok & (Th < best)
                    best = np.where(take, Th, best)
                    # the least-violating candidate, for rows without a valid one
                    closer = viol < bestv
                    fallback = np.where(closer, Th, fallback)
                    bestv = np.where(closer, viol, bestv)
    best = np.where(np.isfinite(best), best, fallback)
    return np.where(np.abs(G) == 0, 0.0, best)


@dataclass(frozen=True)
class _Cand:
    pattern: np.ndarray
    m: np.ndarray
    sigma: np.ndarray
    a: np.ndarray
    beta: np.ndarray
    arrival: np.ndarray
    width: np.ndarray
    l1: np.ndarray
    l2: np.ndarray
    viol: np.ndarray


def _pick(cands: list[dict]) -> _Cand:
    keys = ("pattern", "m", "sigma", "a", "beta", "arrival", "width", "l1", "l2", "viol")
    stack = {k: np.stack([np.broadcast_to(c[k], c["viol"].shape) for c in cands], axis=-1)
             for k in keys}
    n = stack["viol"].shape[0]
    flat = {k: v.reshape(n, -1) for k, v in stack.items()}
    viol = np.where(np.isfinite(flat["viol"]), flat["viol"], np.inf)
    # valid candidates describe the same control (the optimum is unique); a candidate
    # valid on the boundary of its pattern may carry an empty stroke and lose digits, so
    # take the valid one with the fewest strokes, else the least invalid one
    score = np.where(viol <= 1.0, flat["m"], 1e6 + viol)
    j = np.argmin(score, axis=1)
    r = np.arange(n)
    return _Cand(**{k: flat[k][r, j] for k in keys})


def _regular(m, s2):
    """``sin beta, cos beta, beta`` from ``sin^2 beta`` (clipped to [0, 1])."""
    s2c = np.clip(s2, 0.0, 1.0)
    sb = np.sqrt(s2c)
    cb = np.sqrt(1.0 - s2c)
    return sb, cb, np.arctan2(sb, cb)


def _two_cut_lengths(H, S, ref):
    """Lengths ``(l1, l2)`` of the two strokes of the *both cut* pattern with ``m = 2``
    (first stroke ``[0, l1]`` of sign ``sigma``, last ``[S - l2, S]`` of sign
    ``-sigma``), for ``H = sigma G``, computed without cancellation.

    The moment condition ``-i (e^{i l1} - 1) + i e^{iS} (1 - e^{-i l2}) = H`` reads
    ``e^{i l1} + e^{i phi} = V``, ``phi = S - l2``, ``V = 2 cos(S/2) e^{iS/2} + i H``: two
    unit vectors with a known sum, so ``l1, phi = psi -+ gamma``, ``psi = arg V``,
    ``cos gamma = |V| / 2`` (the window form: ``a = psi - pi/2``, ``beta = pi/2 - gamma``).
    ``4 - |V|^2 = 4 sin^2(S/2) + 4 cos(S/2) Im(e^{-iS/2} H) - |H|^2`` is formed without
    cancellation, so ``gamma`` keeps its digits at the minimum time (``gamma -> 0``, where
    the two roots meet).  Where ``l1 = psi - gamma`` cancels (``gamma > psi / 2``: a
    stroke small against the horizon, e.g. a small state far above its minimum time) it
    comes instead from ``Re(conj(V) (e^{i l1} - 1)) = c``, ``c = |H|^2/2 - Im(H e^{-iS})``:
    with ``t = tan(l1/2)``, ``(c + 2 Re V) t^2 - 2 Im V t + c = 0``, whose roots
    ``tan(l1/2)``, ``tan(phi/2)`` are well apart there (stable form; the root nearer
    ``ref``, the window form's ``a + beta``, is ``l1``).  A last stroke small against
    the horizon comes from ``e^{-i l2} - 1 = e^{-iS} (i H - (e^{i l1} - 1))``.  For a
    small state the window form ``a +- beta`` keeps only the absolute digits ``eps`` of
    the strokes, and the plan would miss rest by ``eps / |G|`` of its initial state.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ch = np.cos(S / 2.0)
        V = 2.0 * ch * np.exp(0.5j * S) + 1j * H
        psi = np.angle(V)
        g2 = (4.0 * np.sin(S / 2.0) ** 2 + 4.0 * ch * (H * np.exp(-0.5j * S)).imag
              - np.abs(H) ** 2) / 4.0                           # sin^2 gamma
        gam = np.arcsin(np.sqrt(np.clip(g2, 0.0, 1.0)))
        c = 0.5 * np.abs(H) ** 2 - (H * np.exp(-1j * S)).imag
        p, q = c + 2.0 * V.real, V.imag
        r = np.sqrt(np.maximum(q * q - c * p, 0.0))
        big = q + np.where(q >= 0, r, -r)
        roots = [_wrap(2.0 * np.arctan2(big, p)), _wrap(2.0 * np.arctan2(c, big))]
        dist = [np.abs(_wrap(x - ref)) for x in roots]
        quad = np.where(dist[0] < dist[1], roots[0], roots[1])
        apart = 2.0 * gam > np.abs(psi)
        l1 = np.where(apart, quad, psi - gam)
        E1 = 2j * np.sin(l1 / 2.0) * np.exp(0.5j * l1)         # e^{i l1} - 1
        E2 = np.exp(-1j * S) * (1j * H - E1)                   # e^{-i l2} - 1
        l2s = S - psi - gam
        l2 = np.where(apart | (4.0 * l2s < S), -np.arctan2(E2.imag, 1.0 + E2.real), l2s)
        l2 = np.minimum(l2, S - l1)                            # the strokes never overlap
    return l1, l2


def _candidates(G, Th, grid_m=None):
    """All closed-form candidates for targets ``G`` and normalised horizons ``Th`` (1-D),
    or, with ``grid_m``, the coast-ending plans with exactly ``grid_m`` strokes."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if grid_m is None:
            base = np.floor(Th / PI)
            ms = np.maximum(base[:, None] + np.arange(-1.0, 3.0)[None, :], 1.0)
        else:
            ms = np.asarray(grid_m, dtype=float).reshape(-1, 1) * np.ones((G.size, 1))
            Th = np.full(G.size, np.inf)
        Gc = G[:, None]
        T = Th[:, None]
        rho = np.abs(Gc)
        tc, ta = _tols(rho, np.where(np.isfinite(T), T, ms * PI))
        cands = []
        for sg in (1.0, -1.0):
            m = ms
            mm = m * (m - 1.0)
            two = m >= 2
            # ---- full strokes with coasts (D.2) -------------------------------------
            sb = rho / (2.0 * m)
            beta = np.arcsin(np.minimum(sb, 1.0))
            a = np.angle(sg * Gc)
            d = T - a - (m - 1.0) * PI
            ang = [sb - 1.0, beta - a, a - (PI - beta)]
            if grid_m is None:
                ang += [beta - d, d - (PI - beta)]
            v = _viol([], ang, tc, ta)
            cands.append(dict(pattern=4, m=m, sigma=sg, a=a, beta=beta,
                              arrival=a + (m - 1.0) * PI + beta, width=2.0 * m * beta,
                              l1=2.0 * beta, l2=2.0 * beta, viol=v))
            # ---- first stroke cut by t = 0 (D.3) ------------------------------------
            W = sg * Gc - 1j
            W2 = rho**2 - 2.0 * sg * Gc.imag          # |W|^2 - 1, cancellation-free
            s2 = W2 / (4.0 * mm)
            sb, cb, beta = _regular(m, s2)
            a = np.angle(W * ((2.0 * m - 1.0) * sb + 1j * cb))
            d = T - a - (m - 1.0) * PI
            ang = [s2 - 1.0, np.abs(a) - beta]
            if grid_m is None:
                ang += [beta - d, d - (PI - beta)]
            v = _viol([-s2], ang, tc, ta)
            # single stroke from a point on the last circle (|W| = 1): an arc of length L
            L = np.mod(np.angle(1.0 + 1j * sg * Gc), 2 * PI)
            ang = [L - PI, np.where(L > 0, 0.0, np.inf)]
            if grid_m is None:
                ang += [L - T, T - PI]
            v1 = _viol([np.abs(W2) / (np.abs(W) + 1.0)], ang, tc, ta)
            cands.append(dict(
                pattern=2, m=m, sigma=sg, a=np.where(two, a, L / 2),
                beta=np.where(two, beta, L / 2),
                arrival=np.where(two, a + (m - 1.0) * PI + beta, L),
                width=np.where(two, a + (2.0 * m - 1.0) * beta, L),
                l1=np.where(two, np.minimum(a + beta, 2.0 * beta), L),
                l2=np.where(two, 2.0 * beta, L), viol=np.where(two, v, v1)))
            if grid_m is not None:
                continue
            # ---- last stroke cut by the final time ----------------------------------
            B = sg * Gc * np.exp(-1j * T)
            W = B + 1j
            W2 = rho**2 + 2.0 * B.imag                 # |W|^2 - 1, cancellation-free
            s2 = W2 / (4.0 * mm)
            sb, cb, beta = _regular(m, s2)
            d = np.angle(((2.0 * m - 1.0) * sb + 1j * cb) * np.conj(W))
            a = T - d - (m - 1.0) * PI
            v = _viol([-s2], [s2 - 1.0, np.abs(d) - beta, beta - a, a - (PI - beta)], tc, ta)
            L = np.mod(-np.angle(1.0 - 1j * B), 2 * PI)
            v1 = _viol([np.abs(W2) / (np.abs(W) + 1.0)],
                       [L - PI, L - T, T - PI, np.where(L > 0, 0.0, np.inf)], tc, ta)
            sig0 = sg * np.where(np.mod(m - 1.0, 2.0) == 0, 1.0, -1.0)
            cands.append(dict(
                pattern=3, m=m, sigma=sig0, a=np.where(two, a, T - L / 2),
                beta=np.where(two, beta, L / 2), arrival=T,
                width=np.where(two, 2.0 * (m - 1.0) * beta + d + beta, L),
                l1=np.where(two, 2.0 * beta, L),
                l2=np.where(two, np.minimum(d + beta, 2 * beta), L),
                viol=np.where(two, v, v1)))
            # ---- both cut ------------------------------------------------------------
            Om = T - (m - 1.0) * PI
            K = 2.0 * np.sin(Om / 2.0) * np.exp(0.5j * Om)   # = i (1 - e^{i Omega})
            Z = sg * Gc - K
            sb = np.abs(Z) / (2.0 * (m - 1.0))
            beta = np.arcsin(np.minimum(sb, 1.0))
            a = np.angle(Z)
            d = Om - a
            v = _viol([], [sb - 1.0, np.abs(a) - beta, np.abs(d) - beta], tc, ta)
            v1 = _viol([np.abs(Z)], [T - PI], tc, ta)
            # the cut strokes' lengths a + beta and d + beta cancel when the windows are
            # wide against the strokes (m = 2, a small state at a short horizon): there
            # they come from their own closed form (:func:`_two_cut_lengths`)
            l1 = np.minimum(a + beta, 2.0 * beta)
            l2 = np.minimum(d + beta, 2.0 * beta)
            e1, e2 = _two_cut_lengths(sg * Gc, T, l1)
            l1 = np.where(m == 2, e1, np.where(two, l1, T))
            l2 = np.where(m == 2, e2, np.where(two, l2, T))
            cands.append(dict(
                pattern=1, m=m, sigma=sg, a=np.where(two, a, T / 2),
                beta=np.where(two, beta, T / 2), arrival=T,
                width=np.where(two, 2.0 * (m - 2.0) * beta + l1 + l2, T), l1=l1, l2=l2,
                viol=np.where(two, v, v1)))
        return _pick(cands)


def _canonical(c: _Cand) -> _Cand:
    """Drop empty end strokes (a candidate valid on a boundary of its pattern can carry a
    stroke of zero width) and label the pattern from the stroke windows themselves.

    The end strokes are judged by their own lengths ``l1``, ``l2`` (kept to relative
    precision where the window form cancels, :func:`_two_cut_lengths`); the fuel is
    recomputed from them, ``l1 + l2 + 2 (m - 2) beta`` (``l1`` for one stroke)."""
    m, a, sg, b, arr = c.m.copy(), c.a.copy(), c.sigma.copy(), c.beta, c.arrival
    l1, l2 = c.l1.copy(), c.l2.copy()
    # "empty": a width at the rounding of the angles (1e-14 arr) that is also negligible
    # against a full stroke (1e-9 of 2 beta) and against the target (1e-14 |G|, the
    # moment a dropped stroke takes with it, ~ the total width w.r.t. the fuel): strokes
    # of a tiny state are thin, not empty
    tot = np.abs(l1) + np.abs(l2) + 2.0 * np.maximum(m - 2.0, 0.0) * b
    tol = np.minimum(np.minimum(1e-14 * np.maximum(1.0, np.abs(arr)), 2e-9 * b), 1e-14 * tot)
    empty_first = (m >= 2) & (l1 <= tol)
    a = np.where(empty_first, a + PI, a)
    sg = np.where(empty_first, -sg, sg)
    m = np.where(empty_first, m - 1, m)
    l1 = np.where(empty_first, np.where(m == 1, l2, 2.0 * b), l1)
    last = a + (m - 1) * PI
    empty_last = (m >= 2) & (l2 <= tol)
    one_cut = empty_last & (m == 2) & (a - b < -tol)   # one stroke left, cut by t = 0
    m = np.where(empty_last, m - 1, m)
    l2 = np.where(empty_last, np.where(m == 1, l1, 2.0 * b), l2)
    last = a + (m - 1) * PI
    # at rest once the (new) last stroke ends; a lone stroke cut by 0 ends at l1
    arr = np.where(one_cut, l1, np.minimum(arr, last + b))
    width = np.where(m == 1, l1, l1 + l2 + 2.0 * (m - 2.0) * b)
    first_cut = a - b < -tol
    last_cut = (arr < last + b - tol) & ~one_cut
    pattern = np.where(first_cut, np.where(last_cut, 1, 2), np.where(last_cut, 3, 4))
    return _Cand(pattern=pattern, m=m, sigma=sg, a=a, beta=b, arrival=arr, width=width,
                 l1=l1, l2=l2, viol=c.viol)
