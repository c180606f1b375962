"""Enumeration of the symmetric actuator sets (4.11) of a lattice, as triples or as index
arrays into the actuator grid, and their dispositions in bulk.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator

import numpy as np

from imsc_opt.actuators.placement import ActuatorGrid, actuator_grid, validate_actuators
from imsc_opt.errors import InputError
from imsc_opt.structure.model import DofMap

# ---------------------------------------------------------------------------- surveys


def _symmetric_index_sets(grid: ActuatorGrid, c: int) -> Iterator[tuple]:
    """Candidate-index tuples of every symmetric set of size ``c`` (4.11)."""
    off = [n for n in range(grid.size) if grid.i[n] > 0 and grid.mirror[n] >= 0]
    on = [n for n in range(grid.size) if grid.i[n] == 0]
    for p in range(c // 2 + 1):
        rest = c - 2 * p
        if rest > len(on):
            continue
        for P in itertools.combinations(off, p):
            paired = tuple(x for n in P for x in (n, int(grid.mirror[n])))
            for axis_set in itertools.combinations(on, rest):
                yield paired + axis_set


def enumerate_symmetric_sets(dof_map: DofMap, c: int) -> Iterator[tuple]:
    """Every symmetric actuator set (4.11) of size ``c`` on a lattice, lazily.

    A symmetric set is ``p`` mirrored off-axis pairs plus ``c - 2p`` on-axis actuators; the
    generator runs over ``p = 0, 1, ...`` and, for each, over every choice of pairs and
    on-axis actuators (each set once; pair members adjacent, ``(i, j, k)`` with ``i > 0``
    first).  On the Ch. VI lattice there are 8,676 sets of size 6.

    Yields
    ------
    tuple of (i, j, k)
    """
    if not (isinstance(c, (int, np.integer)) and c >= 1):
        raise InputError("c", "a set size >= 1", c)
    grid = actuator_grid(dof_map)
    for idx in _symmetric_index_sets(grid, int(c)):
        yield tuple(grid.triples[n] for n in idx)


def symmetric_index_sets(dof_map: DofMap, c: int) -> np.ndarray:
    """:func:`enumerate_symmetric_sets` as an int array of candidate indices (n_sets, c)."""
    grid = actuator_grid(dof_map)
    flat = np.fromiter(itertools.chain.from_iterable(_symmetric_index_sets(grid, int(c))),
                       dtype=np.int64)
    return flat.reshape(-1, int(c))


def index_dispositions(dof_map: DofMap | ActuatorGrid, S: np.ndarray) -> tuple[np.ndarray, ...]:
    """Vectorised :func:`disposition`: ``(pairs, unpaired, h, v)`` arrays for index sets ``S``."""
    grid = dof_map if isinstance(dof_map, ActuatorGrid) else actuator_grid(dof_map)
    return _index_dispositions(grid, _check_index_array(grid, S))


def _index_dispositions(grid: ActuatorGrid, S: np.ndarray) -> tuple[np.ndarray, ...]:
    """Vectorised :func:`disposition` over candidate-index sets ``S`` (n_sets, c)."""
    n_sets = S.shape[0]
    member = np.zeros((n_sets, grid.size), dtype=bool)
    member[np.arange(n_sets)[:, None], S] = True
    on = grid.i[S] == 0
    mirror = grid.mirror[S]
    has_mirror = (mirror >= 0) & member[np.arange(n_sets)[:, None], np.maximum(mirror, 0)]
    paired = ~on & has_mirror
    h = np.sum(on & (grid.k[S] != 3), axis=1)
    v = np.sum(on & (grid.k[S] == 3), axis=1)
    pairs = np.sum(paired, axis=1) // 2
    unpaired = np.sum(~on & ~has_mirror, axis=1)
    return pairs, unpaired, h, v


def _check_index_array(grid: ActuatorGrid, S: np.ndarray) -> np.ndarray:
    S = np.asarray(S)
    if S.ndim != 2 or not np.issubdtype(S.dtype, np.integer):
        raise InputError("sets", "an int array of candidate indices (n_sets, c)",
                         f"{S.dtype} array of shape {S.shape}")
    if S.size and (S.min() < 0 or S.max() >= grid.size):
        raise InputError("sets", f"candidate indices from 0 to {grid.size - 1}",
                         f"range [{S.min()}, {S.max()}]")
    return S


def sets_from_triples(dof_map: DofMap, sets: Iterable) -> np.ndarray:
    """Candidate-index array (n_sets, c) of sets given as triples (for :func:`survey_sets`)."""
    grid = actuator_grid(dof_map)
    return np.array([[grid.index(t) for t in validate_actuators(dof_map, E)] for E in sets],
                    dtype=np.int64)
