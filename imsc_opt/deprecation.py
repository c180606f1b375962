"""Old import paths kept for one release: a module-level ``__getattr__`` that warns.

A module whose names moved keeps a short file at its old path::

    from imsc_opt.deprecation import moved_names
    __getattr__ = moved_names(__name__, ("imsc_opt.optimum.dual", ...))

Reading a name from it imports the new module(s), returns the very object defined there
and issues a :class:`DeprecationWarning` naming the new path.  Nothing inside the package
imports an old path (``tests/test_deprecated_paths.py``).
"""

from __future__ import annotations

import importlib
import types
import warnings

#: the release after which the old paths are removed
REMOVED_IN = "the next release"


def moved_names(old: str, targets, names=None):
    """A module ``__getattr__`` for ``old`` whose public names now live in ``targets``.

    Parameters
    ----------
    old : str
        The old module's dotted path (its ``__name__``).
    targets : sequence of str
        The new modules, searched in order; the first that defines the name wins.
    names : collection of str, optional
        The names served; default every public (no leading underscore), non-module
        attribute of the targets.

    Returns
    -------
    callable
        ``__getattr__(name)``: the object at the new path, after a
        :class:`DeprecationWarning` ``"<old>.<name> has moved to <new>.<name>"``;
        ``AttributeError`` for a name no target has.
    """
    targets = tuple(targets)

    def __getattr__(name: str):
        if not name.startswith("_") and (names is None or name in names):
            for new in targets:
                mod = importlib.import_module(new)
                if hasattr(mod, name):
                    value = getattr(mod, name)
                    if isinstance(value, types.ModuleType):
                        continue
                    warnings.warn(f"{old}.{name} has moved to {new}.{name}; import it "
                                  f"from there (the old path is removed in {REMOVED_IN})",
                                  DeprecationWarning, stacklevel=2)
                    return value
        raise AttributeError(f"module {old!r} has no attribute {name!r}")

    return __getattr__
