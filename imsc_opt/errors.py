"""Exceptions raised for bad user input.

Every error raised for a user's mistake is an :class:`InputError` whose message names the
input and says what was expected.  The CLI prints the message (no traceback) and exits 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """A user-supplied input is invalid.

    Parameters
    ----------
    name : str
        Name of the offending input (argument, file, key).
    expected : str
        What was expected, in words.
    got : object, optional
        What was received (shown abbreviated).
    """

    def __init__(self, name: str, expected: str, got: object = None):
        self.name = name
        self.expected = expected
        self.got = got
        msg = f"{name}: expected {expected}"
        if got is not None:
            text = repr(got)
            if len(text) > 120:
                text = text[:117] + "..."
            msg += f", got {text}"
        super().__init__(msg)


class SolverError(RuntimeError):
    """A numerical solver failed or returned an inaccurate solution."""


class CertificationError(SolverError):
    """A result failed its own audit (e.g. an exactly propagated plan misses rest, spends
    less than a proven lower bound, or breaks a bound it claims); the CLI exits 3 with
    the reason instead of printing it."""


class ProvenInfeasible(CertificationError):
    """The problem has no plan, and that is proven (a Farkas certificate re-evaluated
    rigorously), not a solver's verdict; the CLI exits 3 naming it so (:attr:`label`)."""

    #: how the command line names the outcome
    label = "no plan (proven infeasible)"
