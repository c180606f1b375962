"""Surveys of many actuator sets: batched singular values of ``C`` and the Proposition
checked against the numerical rank of every set (``verification/conjecture.py``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from imsc_opt.actuators.participation import RANK_RTOL, _check_c, _relative_singular_values
from imsc_opt.actuators.placement import ActuatorGrid, actuator_grid
from imsc_opt.actuators.proposition import controlled_symmetry
from imsc_opt.actuators.symmetric_sets import (
    _check_index_array,
    _index_dispositions,
    symmetric_index_sets,
)
from imsc_opt.errors import InputError
from imsc_opt.modal import ModalModel
from imsc_opt.structure.model import DofMap


def batch_relative_sigma_min(modal: ModalModel, dof_map: DofMap | None, S: np.ndarray,
                             chunk: int = 200_000) -> np.ndarray:
    """Relative smallest singular value of the equilibrated ``C`` of many sets at once.

    Parameters
    ----------
    modal : ModalModel
    dof_map : DofMap, optional
        Default ``modal.dof_map``.
    S : int array, shape (n_sets, c)
        Sets as indices into ``actuator_grid(dof_map).triples``; ``c`` controlled modes.

    Returns
    -------
    ndarray, shape (n_sets,)
        ``sigma_min / sigma_max`` of ``U_C^T B D^-1`` for each set (the quantity
        :func:`numerical_rank` thresholds; ``<= RANK_RTOL`` means singular).
    """
    grid = actuator_grid(dof_map if dof_map is not None else modal.dof_map)
    S = _check_index_array(grid, S)
    c = _check_c(modal, int(S.shape[1]))
    Uc = modal.shapes[:, :c]
    out = np.empty(S.shape[0])
    for lo in range(0, S.shape[0], chunk):
        part = S[lo:lo + chunk]
        out[lo:lo + chunk] = _relative_singular_values(
            np.transpose(Uc[grid.dofs[part], :], (0, 2, 1)))[:, -1]
    return out


@dataclass(frozen=True)
class SetSurvey:
    """The Proposition (4.12), the report's conjecture and the generalised test over sets.

    Attributes
    ----------
    c : int
        Set size = controlled modes.
    s : int or None
        Symmetric modes among the controlled ones.
    symmetry : tuple of str
        Classes of the controlled modes.
    n_sets, n_symmetric, n_asymmetric : int
        Sets examined, split by (4.11).
    n_singular_symmetric, n_singular_asymmetric : int
        Of those, singular by the numerical rank.
    by_relation : dict
        For the symmetric sets, ``{"p+h<s": (sets, singular), "p+h=s": ..., "p+h>s": ...}``.
    n_proposition_violations : int
        Symmetric sets with ``p + h < s`` found regular (the Proposition says none).
    n_conjecture_counterexamples : int
        Sets the conjecture calls regular (asymmetric, or symmetric with ``p + h >= s``)
        that are singular; split in ``n_counter_gt`` (symmetric, ``p + h > s``),
        ``n_counter_eq`` (symmetric, ``p + h = s``) and ``n_counter_asymmetric``.
    n_forced, n_forced_regular : int
        Sets for which :func:`symmetry_forces_singular` holds, and those of them found
        regular (should be 0).
    n_accidental : int
        Singular sets that symmetry does not force (singular by another cause).
    examples : dict
        Up to ``max_examples`` sets (tuples of triples) for each of the keys
        ``"proposition_violation"``, ``"counter_gt"``, ``"counter_eq"``,
        ``"counter_asymmetric"``, ``"forced_regular"``, ``"accidental"``; each entry is
        ``(triples, relative sigma_min)``.
    by_disposition : tuple of tuple
        Rows ``(pairs, unpaired, h, v, n_sets, n_singular)``.
    max_singular_ratio, min_regular_ratio : float
        Largest relative ``sigma_min`` judged singular and smallest judged regular: the gap
        the rank threshold sits in (NaN when there is no such set).
    rank_tolerance : float
    seconds : float
        Wall time of the survey.
    """

    c: int
    s: int | None
    symmetry: tuple
    n_sets: int
    n_symmetric: int
    n_asymmetric: int
    n_singular_symmetric: int
    n_singular_asymmetric: int
    by_relation: dict
    n_proposition_violations: int
    n_conjecture_counterexamples: int
    n_counter_gt: int
    n_counter_eq: int
    n_counter_asymmetric: int
    n_forced: int
    n_forced_regular: int
    n_accidental: int
    examples: dict
    by_disposition: tuple
    max_singular_ratio: float
    min_regular_ratio: float
    rank_tolerance: float
    seconds: float


_EXAMPLE_KEYS = ("proposition_violation", "counter_gt", "counter_eq", "counter_asymmetric",
                 "forced_regular", "accidental")


def survey_sets(modal: ModalModel, dof_map: DofMap | None, sets, c: int | None = None,
                rtol: float = RANK_RTOL, max_examples: int = 10,
                chunk: int = 200_000) -> SetSurvey:
    """Test the Proposition (4.12), the conjecture and the generalised test over many sets.

    The participation matrices of all sets are formed by gathering rows of ``U_C`` and
    their ranks decided by one batched SVD per chunk (about 5 microseconds a 6 x 6 set).

    Parameters
    ----------
    modal : ModalModel
    dof_map : DofMap, optional
        Default ``modal.dof_map``.
    sets : array of int (n_sets, c), iterable of such arrays, or iterable of triple sets
        Sets as indices into ``actuator_grid(dof_map).triples`` (chunks allowed, for
        exhaustive surveys that do not fit in memory), or as sequences of triples.
    c : int, optional
        Set size; inferred from the sets when omitted.
    rtol : float
        Rank threshold (module doc).
    max_examples : int
        Examples kept per category.
    chunk : int
        Sets per batched SVD.

    Returns
    -------
    SetSurvey
    """
    t0 = time.perf_counter()
    dof_map = dof_map if dof_map is not None else modal.dof_map
    grid = actuator_grid(dof_map)
    chunks = _as_chunks(grid, sets, chunk)
    acc = None
    for S in chunks:
        if S.size == 0:
            continue
        if c is None:
            c = S.shape[1]
        if S.shape[1] != c:
            raise InputError("sets", f"sets of {c} actuators", f"a set of {S.shape[1]}")
        if acc is None:
            c = _check_c(modal, int(c))
            sym, s = controlled_symmetry(modal, c)
            Uc = modal.shapes[:, :c]
            acc = _Accumulator(c, s, sym, max_examples, grid)
        if np.any(np.diff(np.sort(S, axis=1), axis=1) == 0):
            raise InputError("sets", "sets of distinct actuators", "a set with a repeat")
        for lo in range(0, S.shape[0], chunk):
            part = S[lo:lo + chunk]
            C = np.transpose(Uc[grid.dofs[part], :], (0, 2, 1))
            rel = _relative_singular_values(C)[:, -1]
            acc.add(part, rel, rtol)
    if acc is None:
        raise InputError("sets", "at least one actuator set", sets)
    return acc.result(rtol, time.perf_counter() - t0)


def _as_chunks(grid: ActuatorGrid, sets, chunk: int) -> Iterator[np.ndarray]:
    if isinstance(sets, np.ndarray):
        yield _check_index_array(grid, sets)
        return
    buf = []
    for item in sets:
        if isinstance(item, np.ndarray) and item.ndim == 2:
            yield _check_index_array(grid, item)
            continue
        try:
            buf.append([grid.index(t) for t in item])
        except (KeyError, TypeError, IndexError) as exc:
            raise InputError("sets", "sets of triples (i, j, k) on the lattice", item) from exc
        if len(buf) >= chunk:
            yield np.array(buf, dtype=np.int64)
            buf = []
    if buf:
        if len({len(b) for b in buf}) != 1:
            raise InputError("sets", "sets of equal size", "sets of several sizes")
        yield np.array(buf, dtype=np.int64)


class _Accumulator:
    """Running counts of :func:`survey_sets` (internal)."""

    def __init__(self, c, s, sym, max_examples, grid):
        self.c, self.s, self.sym, self.max_examples, self.grid = c, s, sym, max_examples, grid
        self.counts = dict.fromkeys(("n", "n_sym", "sing_sym", "sing_asym", "prop_viol",
                                     "gt", "eq", "asym", "forced", "forced_reg",
                                     "accidental"), 0)
        self.rel = {"<": [0, 0], "=": [0, 0], ">": [0, 0]}
        self.examples = {k: [] for k in _EXAMPLE_KEYS}
        self.disp = {}
        self.max_sing = -np.inf
        self.min_reg = np.inf

    def _keep(self, key, S, rel, mask):
        room = self.max_examples - len(self.examples[key])
        if room <= 0:
            return
        for n in np.flatnonzero(mask)[:room]:
            self.examples[key].append((tuple(self.grid.triples[x] for x in S[n]),
                                       float(rel[n])))

    def add(self, S, rel, rtol):
        pairs, unpaired, h, v = _index_dispositions(self.grid, S)
        sing = rel <= rtol
        symm = unpaired == 0
        k = self.counts
        k["n"] += S.shape[0]
        k["n_sym"] += int(symm.sum())
        k["sing_sym"] += int((sing & symm).sum())
        k["sing_asym"] += int((sing & ~symm).sum())
        if np.any(sing):
            self.max_sing = max(self.max_sing, float(rel[sing].max()))
        if np.any(~sing):
            self.min_reg = min(self.min_reg, float(rel[~sing].min()))
        table = np.stack([pairs, unpaired, h, v, sing.astype(int)], axis=1)
        rows, cnt = np.unique(table, axis=0, return_counts=True)
        for row, n in zip(rows, cnt, strict=True):
            key = tuple(int(x) for x in row[:4])
            tot = self.disp.setdefault(key, [0, 0])
            tot[0] += int(n)
            tot[1] += int(n) * int(row[4])
        if self.s is None:
            return
        ph = pairs + h
        for sym_key, m in (("<", ph < self.s), ("=", ph == self.s), (">", ph > self.s)):
            mm = m & symm
            self.rel[sym_key][0] += int(mm.sum())
            self.rel[sym_key][1] += int((mm & sing).sum())
        viol = symm & (ph < self.s) & ~sing
        gt = symm & (ph > self.s) & sing
        eq = symm & (ph == self.s) & sing
        asym = ~symm & sing
        forced = (ph + unpaired < self.s) | (ph > self.s)
        k["prop_viol"] += int(viol.sum())
        k["gt"] += int(gt.sum())
        k["eq"] += int(eq.sum())
        k["asym"] += int(asym.sum())
        k["forced"] += int(forced.sum())
        k["forced_reg"] += int((forced & ~sing).sum())
        k["accidental"] += int((~forced & sing).sum())
        for key, mask in (("proposition_violation", viol), ("counter_gt", gt),
                          ("counter_eq", eq), ("counter_asymmetric", asym),
                          ("forced_regular", forced & ~sing), ("accidental", ~forced & sing)):
            self._keep(key, S, rel, mask)

    def result(self, rtol, seconds):
        k = self.counts
        known = self.s is not None
        rel = {f"p+h{op}s": tuple(v) for op, v in self.rel.items()} if known else {}
        disp = tuple(key + tuple(val) for key, val in sorted(self.disp.items()))
        return SetSurvey(
            c=self.c, s=self.s, symmetry=self.sym, n_sets=k["n"], n_symmetric=k["n_sym"],
            n_asymmetric=k["n"] - k["n_sym"], n_singular_symmetric=k["sing_sym"],
            n_singular_asymmetric=k["sing_asym"], by_relation=rel,
            n_proposition_violations=k["prop_viol"],
            n_conjecture_counterexamples=k["gt"] + k["eq"] + k["asym"],
            n_counter_gt=k["gt"], n_counter_eq=k["eq"], n_counter_asymmetric=k["asym"],
            n_forced=k["forced"], n_forced_regular=k["forced_reg"],
            n_accidental=k["accidental"],
            examples={key: tuple(v) for key, v in self.examples.items()},
            by_disposition=disp,
            max_singular_ratio=self.max_sing if np.isfinite(self.max_sing) else math.nan,
            min_regular_ratio=self.min_reg if np.isfinite(self.min_reg) else math.nan,
            rank_tolerance=float(rtol), seconds=float(seconds))


def survey_symmetric_sets(modal: ModalModel, dof_map: DofMap | None = None, c: int = 6,
                          rtol: float = RANK_RTOL, max_examples: int = 10) -> SetSurvey:
    """Test the Proposition (4.12) and the conjecture on every symmetric set of size ``c``.

    Exhaustive over :func:`enumerate_symmetric_sets`; on the Ch. VI lattice (8,676 sets of
    six) it takes a few hundredths of a second.
    """
    dof_map = dof_map if dof_map is not None else modal.dof_map
    S = symmetric_index_sets(dof_map, c)
    if S.size == 0:
        raise InputError("c", f"a size for which the lattice has symmetric sets (none of "
                              f"size {c})", c)
    return survey_sets(modal, dof_map, S, c, rtol, max_examples)
