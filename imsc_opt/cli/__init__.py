"""The ``imsc-opt`` command line.

Each subcommand lives in its own module exposing ``register(subparsers)``; the module
adds its parser and sets ``func`` to a callable ``(args) -> exit status``.  User mistakes
raise :class:`imsc_opt.errors.InputError`; they are printed as one line, exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from imsc_opt import __version__
from imsc_opt.errors import InputError, SolverError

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
]

EPILOG = """examples:
  imsc-opt verify                 run every check on the default case (report Ch. VI)
  imsc-opt modes --json           frequencies, symmetry and participation of the modes
  imsc-opt actuators --actuators "-2,-1,1;0,-1,1;2,-1,1;-2,1,1;0,1,1;2,1,1"
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="imsc-opt",
        description="Verify the closed-form IMSC controls of NASA CR-3760 against numerical "
                    "optimal control.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"imsc-opt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"imsc_opt.cli.{name}_cmd").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"imsc-opt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"imsc-opt {args.command}: solver failure: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
