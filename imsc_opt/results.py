"""What the public result classes share: a short ``repr``, ``to_dict()`` and ``to_frame()``.

The results (:class:`~imsc_opt.gap.GapResult`, :class:`~imsc_opt.anatomy.ladder.
GapAnatomy`, :class:`~imsc_opt.lqr.ModalLQR`, :class:`~imsc_opt.minfuel.synthesis.
CaseDesign`, :class:`~imsc_opt.verify.CampaignResult`, ...) are frozen dataclasses that
also derive from :class:`Result`.  In a notebook:

>>> import imsc_opt
>>> imsc_opt.modal_lqr([2.0], rho=4)  # doctest: +ELLIPSIS
ModalLQR(modes=1, omega=[2] rad/s, zeta_control=[0.3297], omega_n=[2.115] rad/s, ...)
>>> imsc_opt.modal_lqr([2.0], rho=4).to_frame().columns[:3].tolist()
['omega', 'R', 'Q11']

* ``repr`` shows the key numbers with their units (:attr:`Result._summary`), never a dump
  of arrays: an array shows its first values and its length;
* ``to_dict()`` is plain Python data (dicts, lists, floats, str, bool, None): nested
  results and dataclasses become dicts, arrays lists, NumPy scalars Python numbers, so it
  goes to JSON as it is (``json.dumps(r.to_dict())``; NaN stays a float);
* ``to_frame()`` is a ``pandas.DataFrame``: the result's rows where it is tabular
  (:attr:`Result._table`: the checks of a campaign, the rows of an atlas, one row per
  mode of an LQR design), else one row of its scalar fields, so that results of several
  calls stack with ``pandas.concat``.

This module is plain bookkeeping: it computes nothing, and prints nothing.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["Result", "plain"]


def plain(value):
    """``value`` as plain Python data (see the module docstring); a :class:`Result` by
    its ``to_dict()``, other objects (a solver handle, a setup) by their ``repr``."""
    if isinstance(value, Result):
        return value.to_dict()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, complex):
        return {"real": value.real, "imag": value.imag}
    return repr(value)


def _scalar(v) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def _number(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    v = float(v)
    return f"{v:.4g}" if math.isfinite(v) else str(v)


def _short(v, items: int = 3) -> str:
    """A value in a few characters: numbers to 4 digits, arrays by their first values."""
    if v is None or isinstance(v, str):
        return repr(v)
    if isinstance(v, Result):
        return type(v).__name__
    if isinstance(v, dict) and len(v) <= 6 and all(_scalar(x) for x in v.values()):
        return "{" + ", ".join(f"{k}: {_short(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple, np.ndarray)):
        a = np.asarray(v, dtype=object).ravel() if not isinstance(v, np.ndarray) else v.ravel()
        try:
            shown = [_number(x) for x in a[:items]]
        except (TypeError, ValueError):
            return f"<{len(a)} item{'' if len(a) == 1 else 's'}>"
        more = f", ... ({len(a)})" if len(a) > items else ""
        return "[" + ", ".join(shown) + more + "]"
    if isinstance(v, (bool, int, float, np.generic)):
        return _number(v)
    return type(v).__name__


def _get(obj, path: str):
    for part in path.split("."):
        obj = getattr(obj, part)
        if callable(obj):
            obj = obj()
    return obj


class Result:
    """Mixin of the public result classes (module docstring).

    A subclass sets

    * ``_summary``: ``(label, attribute, unit)`` triples shown by ``repr``, in order; the
      attribute may be dotted (``"setup.case.name"``) or a property; unit "" for none;
    * ``_table``: ``None`` (one row of scalar fields), ``"columns"`` (every 1-D array
      field of the common length is a column: one row per mode) or the name of an
      attribute holding the rows (dicts or dataclasses);
    * ``_skip``: fields ``to_dict()`` leaves out (large objects given back elsewhere,
      e.g. an LQR result's control setup).

    The dataclasses derive from it with ``@dataclass(frozen=True, repr=False)`` so that
    the dataclass ``repr`` (every field, whole arrays) does not replace this one.
    """

    _summary: tuple = ()
    _table: str | None = None
    _skip: tuple = ()

    def __repr__(self) -> str:
        parts = []
        for label, attr, unit in self._summary:
            try:
                v = _get(self, attr)
            except Exception as exc:  # a property that cannot be evaluated: say so
                parts.append(f"{label}=<{type(exc).__name__}>")
                continue
            parts.append(f"{label}={_short(v)}" + (f" {unit}" if unit and v is not None
                                                    else ""))
        return f"{type(self).__name__}({', '.join(parts)}{', ...' if parts else ''})"

    def to_dict(self) -> dict:
        """Every field as plain Python data (module docstring)."""
        return {f.name: plain(getattr(self, f.name)) for f in dataclasses.fields(self)
                if f.name not in self._skip}

    def _rows(self) -> list[dict]:
        if self._table is None:   # the scalar fields, then the summary's scalar properties
            row = {k: v for k, v in self.to_dict().items() if _scalar(v)}
            for label, attr, _ in self._summary:
                v = plain(_get(self, attr))
                if label not in row and _scalar(v):
                    row[label] = v
            return [row]
        if self._table == "columns":
            arrays = {f.name: np.asarray(getattr(self, f.name))
                      for f in dataclasses.fields(self) if f.name not in self._skip}
            arrays = {k: a for k, a in arrays.items() if a.ndim == 1}
            n = max((len(a) for a in arrays.values()), default=0)
            cols = {k: plain(a) for k, a in arrays.items() if len(a) == n}
            return [{k: col[i] for k, col in cols.items()} for i in range(n)]
        return [plain(r) for r in _get(self, self._table)]

    def to_frame(self):
        """A ``pandas.DataFrame`` of the result (module docstring)."""
        import pandas as pd

        return pd.DataFrame(self._rows())
