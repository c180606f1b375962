"""Shared pytest configuration."""

from __future__ import annotations

import atexit
import os
import sys

from hypothesis_profiles import register

# deterministic property tests in CI ("ci", the default); IMSC_HYPOTHESIS_PROFILE=deep for
# the deep run with 10 times the examples (tests/hypothesis_profiles.py)
register()


def _silence_stderr_at_exit():
    if "openseespy.opensees" in sys.modules:
        sys.stderr.flush()
        os.dup2(os.open(os.devnull, os.O_WRONLY), 2)


# OpenSees' C++ library writes "Process 0 Terminating" to stderr when the process ends,
# after pytest's summary; Python's atexit handlers run before that, so the banner is
# dropped and pytest's summary stays the last line of the run.
atexit.register(_silence_stderr_at_exit)
