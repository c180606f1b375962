"""Moved to :mod:`imsc_opt.optimum.nlp.ipopt`: this old path still serves its names, with a
:class:`DeprecationWarning` naming the new one, until the next release."""

from imsc_opt.deprecation import moved_names

__getattr__ = moved_names(__name__, ("imsc_opt.optimum.nlp.ipopt",))
