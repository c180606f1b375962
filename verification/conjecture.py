"""Measure the Ch. IV conjecture of NASA CR-3760 on the packaged lattices.

The report proves (Proposition 4.12) that a symmetric actuator set with ``p + h < s`` makes
the mode participation matrix ``C = U_C^T B`` singular, and conjectures the converse: an
asymmetric set, or a symmetric set with ``p + h >= s``, gives a regular ``C``.  This script
tests both over

* every symmetric set of six actuators on the lattice (8,676 sets), and
* asymmetric sets of six: a random sample (default 200,000), or all of them
  (``--exhaustive``: every 6-subset of the 45 candidate DOFs, 8,145,060 sets),

for the Ch. VI case ("ch6", cable-supported) and the free-in-space lattice ("free").

Each singular set is then explained, or not, by symmetry: a *generic* model of the modes
(random mode shapes projected onto exactly the symmetry classes of the real modes, and
nothing else) is singular precisely for the sets whose singularity symmetry forces.  For
the x-mirror alone this reproduces the counting rule of :mod:`imsc_opt.actuators`
(``p + h + u < s`` or ``p + h > s``); the free lattice is also symmetric about ``y = 0``,
and its generic model uses both mirrors.

Run from the repository root::

    python verification/conjecture.py                    # sample, about 15 s
    python verification/conjecture.py --exhaustive --report reports/conjecture.md
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from imsc_opt.actuators import (
    RANK_RTOL,
    actuator_grid,
    batch_relative_sigma_min,
    format_actuators,
    index_dispositions,
    sets_from_triples,
    survey_symmetric_sets,
    symmetric_index_sets,
)
from imsc_opt.cases import load_case
from imsc_opt.modal import modal_analysis
from imsc_opt.reference import table
from imsc_opt.structure.model import DOF_TX

C_MODES = 6
CHUNK = 400_000
N_EXAMPLES = 5


# ------------------------------------------------------------------ symmetry models


def y_mirror(structure, tol: float = 1e-9):
    """``(perm, sign)`` of the reflection ``y -> -y``, or None if the model is not symmetric.

    Under ``y -> -y``: ``w`` and ``theta_y`` keep their sign, ``theta_x`` changes it.
    The structure is symmetric when ``P M P^T = M`` and ``P K P^T = K``.
    """
    dm = structure.dof_map
    xy = dm.coords
    partner = np.empty(len(xy), dtype=int)
    for n, (x, y) in enumerate(xy):
        hit = np.flatnonzero(np.hypot(xy[:, 0] - x, xy[:, 1] + y) <= tol * (1 + abs(x) + abs(y)))
        if hit.size != 1:
            return None
        partner[n] = hit[0]
    lookup = {(int(nd), int(t)): k for k, (nd, t) in
              enumerate(zip(dm.dof_node, dm.dof_type, strict=True))}
    try:
        perm = np.array([lookup[(int(partner[nd]), int(t))] for nd, t in
                         zip(dm.dof_node, dm.dof_type, strict=True)])
    except KeyError:
        return None
    sign = np.where(dm.dof_type == DOF_TX, -1.0, 1.0)
    P = sp.csr_matrix((sign, (np.arange(perm.size), perm)), shape=(perm.size, perm.size))
    for A in (structure.M, structure.K):
        if sp.linalg.norm(P @ A @ P.T - A) > 1e-12 * sp.linalg.norm(A):
            return None
    return perm, sign


def doubly_pure(modal, structure, mirror_y, c: int):
    """Rotate the controlled modes within clusters so each is also pure about ``y = 0``.

    Returns ``(U_C, classes_y)``.  The rotation is orthogonal inside each cluster of equal
    frequency and equal x-class, so ``U_C^T B`` changes by an orthogonal factor on the left
    and keeps its rank (the cluster must lie inside the controlled set: checked).
    """
    perm, sign = mirror_y
    w = modal.frequencies
    U = modal.shapes[:, :c].copy()
    if c < modal.n_modes and abs(w[c] - w[c - 1]) <= 1e-7 * max(w[c], 1e-3):
        raise SystemExit("the controlled set splits a frequency cluster; no unique basis")
    groups: dict = {}
    for r in range(c):
        key = (round(float(w[r]) / max(float(w[c - 1]), 1.0), 6), modal.symmetry[r])
        groups.setdefault(key, []).append(r)
    cls = np.zeros(c)
    M = structure.M
    for rows in groups.values():
        Ug = U[:, rows]
        G = Ug.T @ (M @ (sign[:, None] * Ug[perm]))
        lam, V = np.linalg.eigh(0.5 * (G + G.T))
        U[:, rows] = Ug @ V
        cls[rows] = lam
    if np.max(np.abs(np.abs(cls) - 1)) > 1e-6:
        raise SystemExit(f"modes not pure about y = 0: scores {cls}")
    return U, np.sign(cls)


def rigid_basis(structure) -> np.ndarray:
    """M-orthonormal basis of the exact rigid-body motions of a lattice free in space.

    ``w = a + b y - c x``, ``theta_x = b``, ``theta_y = c`` (the sign conventions of
    :mod:`imsc_opt.structure.lattice`: ``dw/dy = theta_x``, ``dw/dx = -theta_y``).
    """
    dm = structure.dof_map
    x, y = dm.coords[dm.dof_node, 0], dm.coords[dm.dof_node, 1]
    t = dm.dof_type
    Phi = np.stack([(t == 1) * 1.0, np.where(t == 1, y, 0.0) + (t == 2),
                    np.where(t == 1, -x, 0.0) + (t == 3)], axis=1)
    resid = np.abs(structure.K @ Phi).max() / abs(structure.K).max()
    if resid > 1e-12:
        raise SystemExit(f"rigid-body motions are not in the null space of K ({resid:.1e})")
    lam, V = np.linalg.eigh(Phi.T @ (structure.M @ Phi))
    return Phi @ (V @ np.diag(lam ** -0.5) @ V.T)


def purified_model(modal, structure, U_C, mirrors, classes, rigid):
    """The controlled modes with every known structure made exact.

    Elastic modes are projected onto their class of every mirror (the x-class is exact
    already); the rigid-body modes are replaced by an M-orthonormal basis of the exact
    rigid-body motions (same subspace, so the rank of every ``C`` is unchanged in exact
    arithmetic).  The changes are of the size of the solver's errors (~1e-11).
    """
    P = U_C.copy()
    for r in np.flatnonzero(~rigid):
        u = P[:, r]
        for (perm, sign), chi in zip(mirrors, classes, strict=True):
            u = 0.5 * (u + chi[r] * sign * u[perm])
        P[:, r] = u / np.sqrt(u @ (structure.M @ u))
    if rigid.any():
        P[:, rigid] = rigid_basis(structure)
    shapes = modal.shapes.copy()
    shapes[:, :U_C.shape[1]] = P
    return replace(modal, shapes=shapes)


def generic_model(modal, U_C, mirrors: list, classes: list, rng, keep=None):
    """Random controlled modes with exactly the given symmetry classes.

    Column ``r`` is a Gaussian vector projected onto the class ``classes[m][r]`` of every
    mirror ``m``; columns flagged in ``keep`` (the rigid-body modes) are copied from
    ``U_C`` instead, so that their exact kinematics stay in the model.
    """
    c = U_C.shape[1]
    R = rng.normal(size=(modal.n_dof, c))
    for (perm, sign), chi in zip(mirrors, classes, strict=True):
        R = 0.5 * (R + chi * (sign[:, None] * R[perm]))
    if keep is not None:
        R[:, keep] = U_C[:, keep]
    shapes = modal.shapes.copy()
    shapes[:, :c] = R
    return replace(modal, shapes=shapes)


# ------------------------------------------------------------------ accumulation

#: generic models, from the weakest explanation to the strongest
MODELS = ("x-mirror", "all mirrors", "mirrors + rigid")
BAND = (1e-13, 1e-6)  # relative sigma_min band re-measured with the second eigensolver


@dataclass
class Tally:
    """Counts over one family of sets (internal)."""

    n: int = 0
    singular: int = 0
    forced: dict = field(default_factory=lambda: dict.fromkeys(MODELS, 0))
    forced_regular: dict = field(default_factory=lambda: dict.fromkeys(MODELS, 0))
    rule_mismatch: int = 0      # counting rule vs the x-mirror generic model, set by set
    unexplained: int = 0        # singular but not forced by the strongest model
    max_singular: float = -math.inf
    min_regular: float = math.inf
    band: int = 0               # sets re-measured with the Lanczos modes
    band_singular_stable: int = 0  # judged singular, yet reproducible (=> a real value)
    band_regular_noisy: int = 0    # judged regular, yet not reproducible (=> noise)
    band_max_change_regular: float = 0.0
    rigid_increment: int = 0       # forced only once the rigid-body modes are kept ...
    rigid_rank_deficient: int = 0  # ... of which the rigid-body rows of C have rank < n_rigid
    unexplained_min: float = math.inf        # smallest relative sigma_min not forced
    forced_max: float = -math.inf            # largest relative sigma_min of a forced set
    pure_forced_max: float = -math.inf       # the same with the purified modes
    pure_unforced_min: float = math.inf      # smallest purified value of a set not forced
    unexplained_max_change: float = 0.0      # its change with the second eigensolver (log10)
    by_phs: dict = field(default_factory=dict)  # "<", "=", ">" -> [n, singular]
    examples: dict = field(default_factory=dict)

    def keep(self, key, item):
        lst = self.examples.setdefault(key, [])
        if len(lst) < N_EXAMPLES:
            lst.append(item)


def classify(tally, grid, S, rel, rel_models, rel_other, rel_pure, s, symmetric_family,
             rigid_def=None):
    """Add one chunk of sets.

    ``rel_models``: model name -> relative sigma_min; ``rel_other(S)``, ``rel_pure(S)``:
    the same measured with the second eigensolver's modes and with the purified modes;
    ``rigid_def``: rigid-body rows of ``C`` rank deficient (None without rigid modes).
    """
    pairs, unpaired, h, v = index_dispositions(grid, S)
    sing = rel <= RANK_RTOL
    rule = (pairs + h + unpaired < s) | (pairs + h > s)
    tally.n += S.shape[0]
    tally.singular += int(sing.sum())
    forced = {}
    for name in MODELS:
        forced[name] = rel_models[name] <= RANK_RTOL
        tally.forced[name] += int(forced[name].sum())
        tally.forced_regular[name] += int((forced[name] & ~sing).sum())
    tally.rule_mismatch += int((rule != forced["x-mirror"]).sum())
    unexpl = sing & ~forced[MODELS[-1]]
    tally.unexplained += int(unexpl.sum())
    if forced[MODELS[-1]].any():
        tally.forced_max = max(tally.forced_max, float(rel[forced[MODELS[-1]]].max()))
    low = rel <= BAND[1]  # the purified modes are measured where it can matter
    if low.any():
        pure = rel_pure(S[low])
        f_low = forced[MODELS[-1]][low]
        if f_low.any():
            tally.pure_forced_max = max(tally.pure_forced_max, float(pure[f_low].max()))
        if (~f_low).any():
            tally.pure_unforced_min = min(tally.pure_unforced_min, float(pure[~f_low].min()))
    if unexpl.any():
        tally.unexplained_min = min(tally.unexplained_min, float(rel[unexpl].min()))
        change = np.abs(np.log10(rel_other(S[unexpl]) / rel[unexpl]))
        tally.unexplained_max_change = max(tally.unexplained_max_change, float(change.max()))
    if rigid_def is not None:
        inc = forced["mirrors + rigid"] & ~forced["all mirrors"]
        tally.rigid_increment += int(inc.sum())
        tally.rigid_rank_deficient += int((inc & rigid_def).sum())
    if sing.any():
        tally.max_singular = max(tally.max_singular, float(rel[sing].max()))
    if (~sing).any():
        tally.min_regular = min(tally.min_regular, float(rel[~sing].min()))
    band = (rel >= BAND[0]) & (rel <= BAND[1])
    if band.any():
        change = np.abs(np.log10(rel_other(S[band]) / rel[band]))
        stable = change < 0.01  # reproduced to 2.3 %
        tally.band += int(band.sum())
        tally.band_singular_stable += int((stable & sing[band]).sum())
        tally.band_regular_noisy += int((~stable & ~sing[band]).sum())
        if (~sing[band]).any():
            tally.band_max_change_regular = max(tally.band_max_change_regular,
                                                float(change[~sing[band]].max()))
    ph = pairs + h
    names = {"<": ph < s, "=": ph == s, ">": ph > s}
    for op, m in names.items():
        row = tally.by_phs.setdefault(op, [0, 0])
        row[0] += int(m.sum())
        row[1] += int((m & sing).sum())
    triples = grid.triples

    def ex(key, mask):
        for n in np.flatnonzero(mask)[:N_EXAMPLES]:
            tally.keep(key, (tuple(triples[x] for x in S[n]), float(rel[n]),
                             (int(pairs[n]), int(unpaired[n]), int(h[n]), int(v[n]))))

    if symmetric_family:
        ex("p+h>s, singular", names[">"] & sing)
        ex("p+h=s, singular", names["="] & sing)
    else:
        ex("singular, forced by the x-mirror rule", sing & rule)
    ex("singular, forced by the y-mirror", sing & ~forced["x-mirror"] & forced["all mirrors"])
    ex("singular, forced by rigid-body kinematics",
       sing & ~forced["all mirrors"] & forced["mirrors + rigid"])
    ex("singular, unexplained", unexpl)
    ex("regular, worst conditioned", ~sing & (rel < 1e-7))
    ex("forced but regular", ~sing & (rule | forced[MODELS[-1]]))


def asymmetric_chunks(grid, args, rng):
    """Asymmetric 6-sets of candidate indices, in chunks (all, or a random sample)."""
    n_cand = grid.size

    def drop_symmetric(S):
        _, unpaired, _, _ = index_dispositions(grid, S)
        return S[unpaired > 0]

    if args.exhaustive:
        combos = itertools.combinations(range(n_cand), C_MODES)
        while True:
            flat = np.fromiter(itertools.chain.from_iterable(itertools.islice(combos, CHUNK)),
                               dtype=np.int64)
            if flat.size == 0:
                return
            yield drop_symmetric(flat.reshape(-1, C_MODES))
    else:
        seen = 0
        while seen < args.sample:
            n = min(CHUNK, args.sample - seen)
            S = np.sort(rng.random((n, n_cand)).argsort(axis=1)[:, :C_MODES], axis=1)
            S = drop_symmetric(np.unique(S, axis=0))
            seen += S.shape[0]
            yield S


# ------------------------------------------------------------------ one case


def run_case(name: str, args, rng, log) -> dict:
    t0 = time.perf_counter()
    case = load_case(name)
    structure = case.structure()
    modal = modal_analysis(structure, case.n_modes)
    other = modal_analysis(structure, case.n_modes, method="lanczos")
    grid = actuator_grid(structure.dof_map)
    c = C_MODES
    sym = modal.symmetry[:c]
    s = sum(x == "S" for x in sym)
    chi_x = np.array([1.0 if x == "S" else -1.0 for x in sym])
    mx = structure.dof_map.mirror_permutation()
    my = y_mirror(structure)
    U_C, sym_y = modal.shapes[:, :c], None
    mirrors, classes = [mx], [chi_x]
    if my is not None:
        U_C, chi_y = doubly_pure(modal, structure, my, c)
        mirrors.append(my)
        classes.append(chi_y)
        sym_y = ["S" if x > 0 else "A" for x in chi_y]
    rigid = modal.frequencies[:c] == 0
    models = {"x-mirror": generic_model(modal, U_C, [mx], [chi_x], rng)}
    models["all mirrors"] = (generic_model(modal, U_C, mirrors, classes, rng)
                             if len(mirrors) > 1 else models["x-mirror"])
    pure = purified_model(modal, structure, U_C, mirrors, classes, rigid)
    models["mirrors + rigid"] = (generic_model(pure, pure.shapes[:, :c], mirrors, classes, rng,
                                               keep=rigid)
                                 if rigid.any() else models["all mirrors"])
    log(f"[{name}] {structure.n_dof} DOF, controlled modes {' '.join(sym)} (s = {s})"
        + (f", about y = 0: {' '.join(sym_y)}" if sym_y else ", not symmetric about y = 0")
        + f", {int(rigid.sum())} rigid-body")

    def measure(tally, S, symmetric_family):
        rel = batch_relative_sigma_min(modal, None, S)
        rel_models, done = {}, {}
        for key, mdl in models.items():  # a model shared by two names is measured once
            if id(mdl) not in done:
                done[id(mdl)] = batch_relative_sigma_min(mdl, None, S)
            rel_models[key] = done[id(mdl)]
        rigid_def = None
        if rigid.any():  # can the set produce every resultant of the rigid-body modes?
            R = np.transpose(modal.shapes[:, :c][:, rigid][grid.dofs[S]], (0, 2, 1))
            norms = np.linalg.norm(R, axis=1, keepdims=True)
            sv = np.linalg.svd(R / np.where(norms > 0, norms, 1.0), compute_uv=False)
            rigid_def = sv[:, -1] <= RANK_RTOL * sv[:, 0]
        classify(tally, grid, S, rel, rel_models,
                 lambda sub: batch_relative_sigma_min(other, None, sub),
                 lambda sub: batch_relative_sigma_min(pure, None, sub), s, symmetric_family,
                 rigid_def)

    # symmetric sets: the library survey (exhaustive) and the same sets classified here
    survey = survey_symmetric_sets(modal, structure.dof_map, c)
    sym_t = Tally()
    measure(sym_t, symmetric_index_sets(structure.dof_map, c), True)
    assert sym_t.singular == survey.n_singular_symmetric  # two codes, one answer
    log(f"[{name}] symmetric sets: {sym_t.n}, singular {sym_t.singular} "
        f"({survey.seconds:.3f} s library survey)")

    asym_t = Tally()
    t1 = time.perf_counter()
    for S in asymmetric_chunks(grid, args, rng):
        if S.size:
            measure(asym_t, S, False)
            log(f"[{name}] asymmetric sets so far: {asym_t.n:,} "
                f"({time.perf_counter() - t1:.1f} s)")
    app_a = sets_from_triples(structure.dof_map, [table("table_4_1")["appendix_a_example_2"]])
    return {"name": name, "description": case.description, "n_dof": structure.n_dof,
            "app_a_rel": float(batch_relative_sigma_min(modal, None, app_a)[0]),
            "symmetry": sym, "symmetry_y": sym_y, "s": s, "n_rigid": int(rigid.sum()),
            "survey": survey, "symmetric": sym_t, "asymmetric": asym_t,
            "seconds": time.perf_counter() - t0, "asym_seconds": time.perf_counter() - t1}


# ------------------------------------------------------------------ output


def fmt_set(ex) -> str:
    triples, rel, (p, u, h, v) = ex
    return (f"`{format_actuators(triples)}` (pairs {p}, unpaired {u}, h {h}, v {v}; "
            f"rel. sigma_min {rel:.1e})")


def summary_lines(res) -> list[str]:
    lines = [f"{res['name']}: s = {res['s']} ({' '.join(res['symmetry'])})"]
    for fam in ("symmetric", "asymmetric"):
        t = res[fam]
        rel = ", ".join(f"p+h{op}s {t.by_phs[op][1]:,}/{t.by_phs[op][0]:,}"
                        for op in ("<", "=", ">"))
        forced = ", ".join(f"{k} {t.forced[k]:,}" for k in MODELS)
        lines.append(f"  {fam}: {t.n:,} sets, {t.singular:,} singular ({rel})")
        lines.append(f"    forced singular: {forced}; forced but regular "
                     f"{sum(t.forced_regular.values())}; rule vs x-model mismatches "
                     f"{t.rule_mismatch}; singular unexplained {t.unexplained:,}")
        lines.append(f"    gap: singular <= {t.max_singular:.1e}, regular >= {t.min_regular:.1e}; "
                     f"band re-measured {t.band:,}: singular-but-reproducible "
                     f"{t.band_singular_stable}, regular-but-not-reproducible "
                     f"{t.band_regular_noisy}")
    return lines


def _e(x: float) -> str:
    return f"{x:.1e}" if math.isfinite(x) else "-"


def _pct(k, n) -> str:
    return f"{100 * k / n:.2f} %" if n else "-"


def _of(k: int, n: int, what: str = "") -> str:
    """``"all 4,967"``, ``"none of the 289"`` or ``"12 of 289"``: a count as measured."""
    if n and k == n:
        return f"all {n:,}{what}"
    if k == 0:
        return f"none of the {n:,}{what}"
    return f"{k:,} of {n:,}{what}"


def _decades(hi: float, lo: float) -> float:
    """``log10(lo / hi)``: how many decades separate the largest of one population from
    the smallest of another (negative when they overlap)."""
    if not (hi > 0 and math.isfinite(lo)):
        return math.inf
    return math.log10(lo / hi) if lo > 0 else -math.inf


def report(results, args, seconds) -> str:
    """The markdown report (reports/conjecture.md).

    Every verdict is computed from the measured counts (a theorem "holds" only when no
    set contradicts it; "false" only when a set does)."""
    if args.exhaustive:
        mode = "every 6-subset of the 45 candidate DOFs that is not symmetric (--exhaustive)"
        cmd = "python verification/conjecture.py --exhaustive"
    else:
        mode = f"a random sample of {args.sample:,} distinct asymmetric 6-sets (seed {args.seed})"
        cmd = f"python verification/conjecture.py --sample {args.sample} --seed {args.seed}"
    cmd += f" --report {args.report}"
    by = {r["name"]: r for r in results}
    ch6, free = by["ch6"], by.get("free")
    ref = table("table_4_1")
    app_a = [tuple(x) for x in ref["appendix_a_example_2"]]
    app_a_rel = ch6["app_a_rel"]
    fmax = max(r[f].forced_max for r in results for f in ("symmetric", "asymmetric"))
    out = ["# The Ch. IV conjecture on actuator placement, measured", "",
           "Reproduce with (from the repository root, in the project's virtualenv):", "",
           "```", cmd, "```", "",
           f"Wall time {seconds:.0f} s.  Symmetric sets: all of them (8,676 sets of six).  "
           f"Asymmetric sets: {mode}.  c = {C_MODES} controlled modes, as in Ch. IV and VI.  "
           "A set is *numerically singular* when the smallest singular value of the "
           "column-equilibrated `C = U_C^T B`, relative to the largest, is <= "
           f"{RANK_RTOL:g} (`imsc_opt.actuators.RANK_RTOL`).", "",
           "## What the report claims", "",
           "* **Proposition (4.12)**: a symmetric set (4.11) with p + h < s gives a singular "
           "`C` (p mirrored off-axis pairs, h on-axis actuators of type k = 1, 2, v of type "
           "k = 3, s symmetric modes among the c controlled).",
           "* **Conjecture**: if the set is not symmetric, or is symmetric with p + h >= s, "
           "`C` is regular.",
           f"* **Table 4.1**: s = {ref['symmetric_modes_among_first_six']} symmetric modes "
           f"among the first six; measured here s = {by['ch6']['s']} on ch6 "
           f"({' '.join(by['ch6']['symmetry'])}).  **Appendix A, example 2** "
           f"(`{format_actuators(app_a)}`, p + h = 3 < s = 4): singular; measured relative "
           f"sigma_min {app_a_rel:.1e} on ch6.", "",
           "## Findings", ""]
    sy6, as6 = ch6["symmetric"], ch6["asymmetric"]
    lt, eq, gt = (sy6.by_phs[op] for op in ("<", "=", ">"))
    flt = free["symmetric"].by_phs["<"] if free else (0, 0)
    prop_ok = lt[1] == lt[0] and flt[1] == flt[0]
    out += [
        f"1. **The Proposition {'holds' if prop_ok else 'FAILS'}.**  On ch6 "
        f"{_of(lt[1], lt[0])} symmetric sets with p + h < s are singular"
        + (f", and {_of(flt[1], flt[0])} on the free lattice" if free else "") +
        "; `tests/test_actuators.py` also property-tests it on six other lattices "
        "(6 x 4, 3 x 2 with half-integer indices, free 2 x 2 and 4 x 3, two elements per "
        "member).",
        f"2. **The conjecture is "
        f"{'false' if gt[1] else 'not contradicted'} for symmetric sets with p + h > s**: "
        f"{_of(gt[1], gt[0])} such sets are singular on ch6" +
        (f" (and {free['symmetric'].by_phs['>'][1]} of {free['symmetric'].by_phs['>'][0]} "
         "on the free lattice)" if free else "") + ".  The Proposition has a mirror twin the "
        "report misses.  Replace each pair's two columns by their sum and difference: the "
        "sums and the h on-axis columns vanish in the c - s antisymmetric rows (4.3, 4.4, "
        "4.4d), so p + h columns live in an s-dimensional space and are dependent when "
        "p + h > s (equivalently: the antisymmetric modes get only p + v < c - s "
        "actuators).  For a symmetric set the correct statement is **singular unless "
        "p + h = s**.  Example (ch6): "
        + (fmt_set(sy6.examples["p+h>s, singular"][0]) if sy6.examples.get(
            "p+h>s, singular") else "-") + ".",
        f"3. On ch6 the corrected statement is "
        f"{'exact' if eq[1] == 0 else 'contradicted'} for symmetric sets: {eq[0]:,} sets have "
        f"p + h = s and {eq[1]} of them are singular.",
        f"4. **The conjecture is {'false' if as6.singular else 'not contradicted'} for "
        f"asymmetric sets**: {as6.singular:,} of "
        f"{as6.n:,} asymmetric sets are singular on ch6 ({_pct(as6.singular, as6.n)}).  "
        "The counting extends to any set with u unpaired off-axis actuators: `C` is "
        "singular whenever **p + h + u < s or p + h > s** (p now counts the mirrored pairs "
        "inside the set).  This rule accounts for "
        f"{as6.forced['x-mirror']:,} of the {as6.singular:,}; "
        f"{as6.unexplained} singular sets are left unexplained.  Example: "
        + (fmt_set(as6.examples["singular, forced by the x-mirror rule"][0])
           if as6.examples.get("singular, forced by the x-mirror rule") else "-") + ".",
    ]
    if free is not None:
        fs, fa = free["symmetric"], free["asymmetric"]
        feq = fs.by_phs["="]
        more = feq[1] > eq[1] or fa.singular / max(fa.n, 1) > as6.singular / max(as6.n, 1)
        sep = _decades(max(fs.pure_forced_max, fa.pure_forced_max),
                       min(fs.unexplained_min, fa.unexplained_min))
        change = 100 * (10 ** max(fs.unexplained_max_change, fa.unexplained_max_change) - 1)
        ill = sep >= 3 and change < 1.0  # separated by >= 3 decades, reproduced to < 1 %
        out += [
            f"5. **The free lattice has {'more' if more else 'no more'} singular sets**, "
            f"{feq[1]} of the {feq[0]:,} "
            f"symmetric sets with p + h = s and {fa.singular:,} of {fa.n:,} asymmetric sets "
            f"({_pct(fa.singular, fa.n)}).  Two causes, measured with generic models (below): "
            "the free lattice is also symmetric about y = 0 (ch6's cables break that "
            "mirror), which forces "
            f"{fs.forced['all mirrors'] - fs.forced['x-mirror']} more symmetric and "
            f"{fa.forced['all mirrors'] - fa.forced['x-mirror']:,} more asymmetric sets "
            "singular; and its three rigid-body modes have fixed kinematics (a torque enters "
            "every rigid-body row the same wherever it acts, a force at (x, y) as "
            "(1, y, -x)), which force "
            f"{fs.rigid_increment} more symmetric and {fa.rigid_increment:,} more "
            "asymmetric sets singular.  Of those, "
            f"{fs.rigid_rank_deficient + fa.rigid_rank_deficient:,} simply cannot produce "
            "every resultant (F_z, M_x, M_y): the rigid-body rows of `C` have rank < 3, so "
            "rigid-body motion is not fully controllable; the others fail by the "
            "rigid-body rows and a mirror together.  Examples: "
            + "; ".join(fmt_set(v[0]) for k, v in fa.examples.items()
                        if k.startswith("singular, forced by") and "x-mirror" not in k and v)
            + ".",
            f"6. Left unexplained on the free lattice: {fs.unexplained} symmetric and "
            f"{fa.unexplained} asymmetric sets.  "
            + (f"Their relative sigma_min is >= "
               f"{min(fs.unexplained_min, fa.unexplained_min):.1e}, against at most "
               f"{max(fs.forced_max, fa.forced_max):.1e} for the sets forced singular; with "
               "the purified modes (Numerical margin) the forced sets drop to <= "
               f"{max(fs.pure_forced_max, fa.pure_forced_max):.1e} while these keep their "
               "value, and the second eigensolver reproduces it to "
               f"{change:.3f} %.  "
               + (f"They are regular matrices so ill-conditioned (equilibrated condition "
                  f"number > {1 / RANK_RTOL:.0e}) that the rank threshold calls them "
                  f"singular, not counterexamples of a new kind ({sep:.1f} decades above the "
                  "purified forced sets).  " if ill else
                  f"These numbers do not settle whether they are singular ({sep:.1f} decades "
                  f"above the purified forced sets, {change:.3f} % between solvers).  ")
               + "; ".join(fmt_set(e) for e in fa.examples.get("singular, unexplained", [])
                           + fs.examples.get("singular, unexplained", []))
               + "." if fs.unexplained + fa.unexplained else "None."),
        ]
    out += [
        "",
        "**Corrected statement.**  For a structure whose only symmetry is the mirror "
        "x -> -x, `C = U_C^T B` is singular if and only if p + h + u < s or p + h > s, up to "
        "accidents of the mode shapes ("
        + ("none occurred on ch6" if sy6.unexplained + as6.unexplained == 0 else
           f"{sy6.unexplained + as6.unexplained:,} singular sets on ch6 are not explained by "
           "it") + ").  For a symmetric set this is "
        "p + h != s.  Every further symmetry of the structure (a second mirror) and every "
        "rigid-body mode among the controlled ones adds conditions of the same kind; the "
        "conjecture's 'p + h >= s' and 'asymmetric means regular' are both wrong.", ""]

    out += ["## Counts", "",
            "Forced = singular in a generic model that keeps only the named structure "
            "(see Method); a forced set is singular in exact arithmetic.", "",
            "| case | family | sets | numerically singular | forced by x-mirror rule | "
            "... + y-mirror | ... + rigid-body modes | forced but regular | singular, "
            "not forced |", "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        for fam in ("symmetric", "asymmetric"):
            t = r[fam]
            out.append(f"| {r['name']} | {fam} | {t.n:,} | {t.singular:,} | "
                       f"{t.forced['x-mirror']:,} | {t.forced['all mirrors']:,} | "
                       f"{t.forced['mirrors + rigid']:,} | {sum(t.forced_regular.values())} | "
                       f"{t.unexplained:,} |")
    out += ["", "Symmetric sets by the sign of p + h - s (sets / singular):", "",
            "| case | p + h < s | p + h = s | p + h > s |", "|---|---:|---:|---:|"]
    for r in results:
        t = r["symmetric"]
        out.append(f"| {r['name']} | " + " | ".join(
            f"{t.by_phs[op][0]:,} / {t.by_phs[op][1]:,}" for op in ("<", "=", ">")) + " |")
    out += ["", f"Symmetric sets of ch6 by disposition (s = {ch6['s']}):", "",
            "| p | h | v | p + h vs s | sets | singular |", "|---:|---:|---:|:---:|---:|---:|"]
    for p, u, h, v, n, k in ch6["survey"].by_disposition:
        if u == 0:
            rel = "<" if p + h < ch6["s"] else "=" if p + h == ch6["s"] else ">"
            out.append(f"| {p} | {h} | {v} | {rel} | {n:,} | {k:,} |")
    out += ["", "## Examples", ""]
    for r in results:
        for fam in ("symmetric", "asymmetric"):
            for key, exs in r[fam].examples.items():
                if exs:
                    out.append(f"* {r['name']}, {fam}, {key}:")
                    out += [f"  * {fmt_set(e)}" for e in exs[:3]]
    out += ["", "## Numerical margin", "",
            "Relative smallest singular value of the equilibrated `C`: largest among the sets "
            "judged singular, smallest among those judged regular; sets in "
            f"[{BAND[0]:g}, {BAND[1]:g}] were measured again with modes from the second "
            "eigensolver (ARPACK shift-invert instead of LAPACK).", "",
            "| case | family | singular, max | regular, min | forced, max | not forced, min "
            "| purified: forced, max | purified: not forced, min | re-measured | regular, "
            "largest change | regular, not reproduced |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        for fam in ("symmetric", "asymmetric"):
            t = r[fam]
            not_forced_min = min(t.min_regular, t.unexplained_min)
            out.append(f"| {r['name']} | {fam} | {_e(t.max_singular)} | {_e(t.min_regular)} | "
                       f"{_e(t.forced_max)} | {_e(not_forced_min)} | {_e(t.pure_forced_max)} | "
                       f"{_e(t.pure_unforced_min)} | {t.band:,} | "
                       f"{100 * (10 ** t.band_max_change_regular - 1):.3f} % | "
                       f"{t.band_regular_noisy} |")
    fams = [r[f] for r in results for f in ("symmetric", "asymmetric")]
    pure_sep = _decades(max(t.pure_forced_max for t in fams),
                        min(t.pure_unforced_min for t in fams))
    raw_sep = _decades(max(t.forced_max for t in fams),
                       min(min(t.min_regular, t.unexplained_min) for t in fams))
    noisy = sum(t.band_regular_noisy for t in fams)
    out += ["",
            "* Sets forced singular by the x-mirror measure ~1e-16: `modal_analysis` projects "
            "every mode onto its exact x-class.  Those forced by the y-mirror or the "
            "rigid-body modes of the free lattice measure up to ~1e-11: neither structure is "
            "projected, the eigensolver leaves ~1e-11 of the wrong y-class, and the "
            "assembled `K` has rigid-body null vectors only to rounding (both solvers see "
            "the same rounded `K`, so these values repeat across solvers).",
            "* *Purified* modes make every known structure exact: elastic modes projected "
            "onto their y-class too, rigid-body modes replaced by the exact rigid-body "
            "motions (same subspace).  With them the forced sets measure at most "
            f"{max(t.pure_forced_max for t in fams):.1e} and the others at least "
            f"{min(t.pure_unforced_min for t in fams):.1e}: "
            + (f"the populations separate by {pure_sep:.1f} decades, and the sets called "
               "'singular, not forced' are regular." if pure_sep >= 3 else
               f"a separation of only {pure_sep:.1f} decades, which does not decide the "
               "sets called 'singular, not forced'."),
            ("* Every set judged regular in the band is reproduced by the second eigensolver "
             "(largest change in the table): its relative sigma_min is a property of the "
             "model, not rounding." if noisy == 0 else
             f"* {noisy} sets judged regular in the band are NOT reproduced by the second "
             "eigensolver: their verdict is rounding, not a property of the model."),
            f"* The threshold {RANK_RTOL:g} is {RANK_RTOL / fmax:.0f} times above the largest "
            f"exactly singular value measured with the library's modes ({fmax:.1e}).  "
            "Regular sets are a continuum that reaches down to "
            f"{ch6['asymmetric'].min_regular:.1e} on ch6 "
            f"({ch6['asymmetric'].min_regular / RANK_RTOL:.1f} times the threshold)"
            + (f" and {min(free['asymmetric'].min_regular, free['asymmetric'].unexplained_min):.1e}"
               " on the free lattice"
               + (" (below it: the 'singular, not forced' sets)"
                  if free["asymmetric"].unexplained else "") if free else "")
            + (f".  On the raw modes the forced and the other sets are {raw_sep:.1f} decades "
               "apart" + (" (no wide margin); the purified modes separate them."
                          if raw_sep < 3 else ".")) + "  The "
            "sets below the threshold that are regular have an equilibrated condition "
            f"number above {1 / RANK_RTOL:.0e}: `F = C^-1 N` (2.75) would amplify any error "
            "in `N` by as much, so 'numerically singular' is the useful verdict for them.", "",
            "## Method", "",
            "* `C` for each set is gathered from the rows of `U_C`; singular values by one "
            "batched SVD per chunk (`imsc_opt.actuators.batch_relative_sigma_min`).  The "
            "symmetric sets also go through `imsc_opt.actuators.survey_symmetric_sets`, and "
            "the two counts are asserted equal.",
            "* *Forced singular* is decided on generic models: random mode shapes projected "
            "onto exactly the symmetry classes of the controlled modes and nothing else "
            "(x-mirror; then also the y-mirror for the free lattice, after an orthogonal "
            "rotation inside the rigid-body cluster that makes its modes pure about y = 0 "
            "without changing the rank of any `C`; then also the rigid-body modes kept, as "
            "the exact rigid-body motions).  The real modes belong to each model's family, so "
            "a set "
            "singular in a generic model is singular for the real modes; with probability "
            "one the generic model is singular only when the kept structure forces it.  The "
            "x-mirror model agrees with the counting rule p + h + u < s or p + h > s on every "
            "set (mismatches: "
            + ", ".join(f"{r['name']} "
                        f"{r['symmetric'].rule_mismatch + r['asymmetric'].rule_mismatch}"
                        for r in results) + ").",
            "* Timings: " + "; ".join(f"{r['name']} {r['seconds']:.1f} s (asymmetric part "
                                       f"{r['asym_seconds']:.1f} s)" for r in results)
            + f"; the library's exhaustive symmetric survey takes "
            f"{ch6['survey'].seconds:.3f} s on ch6.", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sample", type=int, default=200_000,
                    help="random asymmetric sets per case (default 200000)")
    ap.add_argument("--exhaustive", action="store_true",
                    help="all 8,145,060 six-subsets instead of a sample (about 2 min)")
    ap.add_argument("--seed", type=int, default=20240, help="random seed")
    ap.add_argument("--cases", default="ch6,free", help="comma-separated packaged cases")
    ap.add_argument("--report", default=None, help="write the markdown report here")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    if args.sample < 1:
        ap.error("--sample must be >= 1")
    rng = np.random.default_rng(args.seed)

    def log(msg):
        if not args.quiet:
            print(msg, file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    results = [run_case(n.strip(), args, rng, log) for n in args.cases.split(",")]
    for r in results:
        print("\n".join(summary_lines(r)))
    seconds = time.perf_counter() - t0
    print(f"total {seconds:.1f} s")
    if args.report:
        if "ch6" not in [r["name"] for r in results]:
            ap.error("--report needs the ch6 case")
        with open(args.report, "w") as f:
            f.write(report(results, args, seconds))
        print(f"report written to {args.report}")
    bad = sum(sum(r[f].forced_regular.values()) + r[f].rule_mismatch
              for r in results for f in ("symmetric", "asymmetric"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
