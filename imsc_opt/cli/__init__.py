"""The ``imsc-opt`` command line.

Each subcommand lives in its own module exposing ``register(subparsers)``; the module
adds its parser and sets ``func`` to a callable ``(args) -> exit status``.

Exit status: 0 ok, 1 checks failed (a command's own verdict, e.g. ``verify``), 2 bad input,
3 solver or certification failure.  User mistakes raise
:class:`imsc_opt.errors.InputError` where they are detected and numerical failures
:class:`imsc_opt.errors.SolverError`; each is printed as one line naming the input (or the
failure) without a traceback.  Argument errors found by argparse are one line too.  Any
other exception is a bug and propagates with its traceback: it is never reported as bad
input.

Output piped into a reader that stops early (``imsc-opt gap | head -1``) ends quietly with
exit status 141 (128 + SIGPIPE, what a shell reports for a Unix tool killed by the broken
pipe, so ``set -o pipefail`` still sees that the output was cut short): the
``BrokenPipeError`` is caught once, here, and stdout is pointed at ``os.devnull`` so that
Python's final flush does not raise again (the idiom of the Python documentation,
"Note on SIGPIPE" in :mod:`signal`).  Every command accepts ``--quiet`` (no progress on
stderr); ``--no-progress``, which some commands had, is still accepted as a deprecated
alias of ``--quiet`` for one release and is no longer listed in ``--help``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from imsc_opt.cli.output import add_quiet
from imsc_opt.errors import InputError, SolverError
from imsc_opt.version import __version__

#: subcommand modules, in the order ``--help`` lists them
COMMANDS = [
    "verify",
    "modes",
    "lqr",
    "calibrate",
    "actuators",
    "sweep",
    "minfuel",
    "report",
    "gap",
    "compare_solvers",
    "atlas",
    "place",
    "sensitivity",
    "robust",
]

EPILOG = """examples:
  imsc-opt verify                 run every check on the default case (report Ch. VI)
  imsc-opt modes --json           frequencies, symmetry and participation of the modes
  imsc-opt actuators --actuators "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"
"""


#: exit status when stdout's reader closed the pipe early (128 + SIGPIPE, as a shell reports)
BROKEN_PIPE = 141


class Parser(argparse.ArgumentParser):
    """An argparse parser whose errors are one line on stderr (exit status 2).

    argparse's default prints the usage block before the message; here the message names
    the argument and what was wrong, and points at ``--help``.  Subparsers inherit the
    class (``add_subparsers`` uses ``type(self)``).
    """

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="imsc-opt",
        description="Verify the closed-form IMSC controls of NASA CR-3760 against numerical "
                    "optimal control.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"imsc-opt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"imsc_opt.cli.{name}_cmd").register(sub)
    for p in sub.choices.values():  # one --quiet on every command
        if "--quiet" not in p._option_string_actions:
            add_quiet(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.error("expected a COMMAND, one of " + ", ".join(
            c.replace("_", "-") for c in COMMANDS))
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a broken pipe shows here, inside the handler, not at exit
        return code
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return BROKEN_PIPE
    except InputError as exc:
        print(f"imsc-opt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:          # a proven infeasibility names itself (``label``)
        label = getattr(exc, "label", "solver failure")
        print(f"imsc-opt {args.command}: {label}: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
