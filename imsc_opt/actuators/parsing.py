"""Actuator sets as text: ``"i,j,k;i,j,k"`` triples (report Ch. IV, the set ``E`` of 4.6) parsed
and written back.
"""

from __future__ import annotations

import re

from imsc_opt.errors import InputError

#: the syntax accepted by :func:`parse_actuators`
ACTUATOR_SYNTAX = ("triples 'i,j,k' separated by ';' (e.g. '-2,0,2;2,0,2'), i and j grid "
                   "indices, k = 1 (force z), 2 (torque x) or 3 (torque y)")


_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)$")


def _as_index(x: float):
    """An integer-valued grid index as ``int`` (half-integers stay ``float``)."""
    return int(round(x)) if abs(x - round(x)) < 1e-9 else float(x)


def parse_actuators(text: str, name: str = "actuators") -> tuple:
    """Parse an actuator set written as ``"i,j,k;i,j,k;..."`` (the triples of 4.6).

    Whitespace and parentheses around a triple are ignored, so ``"(-2,0,2); (2,0,2)"`` is
    accepted.  ``i`` and ``j`` may be half-integers (lattices with an odd number of
    members), ``k`` must be 1, 2 or 3.

    Parameters
    ----------
    text : str
        The set.
    name : str
        Name of the input in error messages (the CLI passes ``"--actuators"``).

    Returns
    -------
    tuple of (i, j, k)
        ``i, j`` as ``int`` where integer-valued, ``k`` as ``int``.  Not yet checked
        against a lattice: see :func:`validate_actuators`.

    Raises
    ------
    InputError
        Naming the malformed triple.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(name, ACTUATOR_SYNTAX, text)
    pieces = text.split(";")
    if len(pieces) > 1 and not pieces[-1].strip():  # tolerate one trailing ';'
        pieces = pieces[:-1]
    out = []
    for piece in pieces:
        item = piece.strip()
        if not item:
            raise InputError(name, ACTUATOR_SYNTAX + "; found an empty triple", text)
        inner = item[1:-1] if item.startswith("(") and item.endswith(")") else item
        fields = [f.strip() for f in inner.split(",")]
        if len(fields) != 3 or not all(_NUMBER.match(f) for f in fields):
            raise InputError(name, ACTUATOR_SYNTAX, item)
        i, j, k = (float(f) for f in fields)
        if k not in (1.0, 2.0, 3.0):
            raise InputError(name, "actuator type k = 1 (force z), 2 (torque x) or 3 "
                                   "(torque y) in every triple", item)
        out.append((_as_index(i), _as_index(j), int(k)))
    _check_distinct(out, name)
    return tuple(out)


def _check_distinct(triples, name: str) -> None:
    """Refuse a set in which a triple repeats (``B`` would lose rank, 4.8)."""
    seen = set()
    for t in triples:
        if _key(t) in seen:
            raise InputError(name, "distinct actuators (B has full rank only if no triple "
                                   "repeats, 4.8); this triple appears twice", tuple(t))
        seen.add(_key(t))


def format_actuators(actuators) -> str:
    """The inverse of :func:`parse_actuators`: ``"i,j,k;i,j,k;..."``."""
    return ";".join(",".join(f"{x:g}" for x in t) for t in actuators)


def _key(t) -> tuple:
    return (round(float(t[0]) * 2), round(float(t[1]) * 2), int(t[2]))
