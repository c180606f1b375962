"""Moved to :mod:`imsc_opt.optimum.costate`, :mod:`imsc_opt.optimum.dual_bound` and
:mod:`imsc_opt.optimum.transition`: this old path still serves its names, with a
:class:`DeprecationWarning` naming the new one, until the next release."""

from imsc_opt.deprecation import moved_names

__getattr__ = moved_names(__name__, ("imsc_opt.optimum.costate",
                                     "imsc_opt.optimum.dual_bound",
                                     "imsc_opt.optimum.transition"))
