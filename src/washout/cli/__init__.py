"""The ``washout`` command line: a thin layer over the library.

Each sub-command lives in its own module of this package, listed once in
:data:`COMMAND_MODULES`, and exposes ``register(subparsers)``, which adds its parser and sets
``func`` to a handler taking the parsed arguments and returning an exit status. ``register``
imports only what the help needs (the registries), so ``washout --help`` starts fast; the
handlers import the library. User mistakes (:class:`washout.errors.WashoutError`)
become a one-line message on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from ..errors import WashoutError

#: sub-command modules, in the order ``washout --help`` lists them
COMMAND_MODULES = (
    "run",
    "bound",
    "compare",
    "scenario",
    "trace",
    "design",
    "tune",
    "experiment",
    "robot",
    "omct",
    "report",
    "live",
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2 (argparse's own convention)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="washout", description="Motion cueing for flight simulators.")
    parser.add_argument("--version", action="version", version=f"washout {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMAND_MODULES:  # each must exist: a listed command is never silently skipped
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``washout`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except WashoutError as exc:
        print(f"washout: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into e.g. `head`: not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print("washout: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
