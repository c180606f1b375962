"""Compare the numbers of a committed report with those of a fresh run of its generator.

The text around the numbers must be the same word for word; each number is compared by
what it is:

* an integer (counts, sizes, seeds; ``8,676`` with thousands separators) exactly;
* a decimal or scientific number of magnitude at least :data:`ROUNDING_LEVEL` to one unit
  in its last printed digit or :data:`REPRODUCIBLE` relative, whichever is larger: a
  closed form is reproduced to ~1e-15 relative, so only a value next to a rounding
  boundary can flip its last printed digit; an optimum from a solver (LP, NLP,
  bisection) moves between runs with the rounding of a multi-threaded BLAS (measured
  ~1e-11 relative on the certified fuels of the ch6 report, printed to 12 digits), far
  below its certification tolerance;
* a number below :data:`ROUNDING_LEVEL` in magnitude (the measured errors of checks at
  machine precision, ``2.2e-16``, whose digits are rounding noise) only by that level:
  both sides must be below it.

Lines that hold what a run cannot reproduce (the date, the interpreter's version, wall
times) are left out by the caller's patterns.
"""

from __future__ import annotations

import re
from decimal import Decimal

#: magnitudes below this are rounding residuals (every check's tolerance is >= 1e-14 and
#: every error it compares that is meaningful is far above 1e-9)
ROUNDING_LEVEL = 1e-9
#: relative run-to-run reproducibility of a solver's optimum (see the module docstring)
REPRODUCIBLE = 1e-9

NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d{1,3}(?:,\d{3})+(?!\d)|\d+)(?:\.\d*)?"
                    r"(?:[eE][-+]?\d+)?")


def _unit(token: str) -> float:
    """One unit in the last printed digit of ``token``."""
    return float(Decimal(1).scaleb(Decimal(token.replace(",", "")).as_tuple().exponent))


def _is_integer(token: str) -> bool:
    return not re.search(r"[.eE]", token)


def number_mismatches(committed: str, fresh: str, ignore=(), normalise=None) -> list[str]:
    """Every difference between the two texts, as one line each (empty: they agree).

    Parameters
    ----------
    committed, fresh : str
        The report as committed and as a fresh run wrote it.
    ignore : iterable of str
        Regular expressions; a line matching one is left out of both texts.
    normalise : callable, optional
        ``line -> line`` applied to both texts' lines before the comparison (to mask what
        a run does not reproduce inside a line, a wall time or a pick among ties).
    """
    pats = [re.compile(p) for p in ignore]

    def lines(text):
        out = [ln for ln in text.splitlines() if not any(p.search(ln) for p in pats)]
        return [normalise(ln) for ln in out] if normalise else out

    a, b = lines(committed), lines(fresh)
    out = []
    if len(a) != len(b):
        out.append(f"{len(a)} lines committed, {len(b)} in a fresh run")
    for k, (la, lb) in enumerate(zip(a, b)):
        if NUMBER.sub("#", la) != NUMBER.sub("#", lb):
            out.append(f"line {k + 1}: text differs:\n  committed: {la}\n  fresh:     {lb}")
            continue
        for ta, tb in zip(NUMBER.findall(la), NUMBER.findall(lb)):
            if _is_integer(ta) and _is_integer(tb):
                ok = ta == tb
            else:
                x, y = float(ta.replace(",", "")), float(tb.replace(",", ""))
                if abs(x) < ROUNDING_LEVEL and abs(y) < ROUNDING_LEVEL:
                    ok = True
                else:
                    ok = abs(x - y) <= max(_unit(ta), _unit(tb), REPRODUCIBLE * abs(x)) * (
                        1 + 1e-9)
            if not ok:
                out.append(f"line {k + 1}: {ta} committed, {tb} in a fresh run: {la[:160]}")
    return out
