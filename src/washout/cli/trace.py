"""``washout trace import``: a recorded flight log into a trace CSV, through a mapping file."""
from __future__ import annotations

import argparse
import sys


def register(sub) -> None:
    p = sub.add_parser("trace", help="import recorded flight logs as traces",
                       description="Work with aircraft motion traces.")
    ts = p.add_subparsers(dest="trace_command", metavar="ACTION")
    ts.required = True
    imp = ts.add_parser("import", help="convert a recorded log (CSV) into a trace CSV",
                        description="Read a log through a mapping (TOML: which column is which "
                                    "signal, in which unit and sign; see docs/scenarios.md) and "
                                    "write a trace CSV in SI units.")
    imp.add_argument("log", metavar="LOG", help="the recorded log (CSV or delimited text)")
    imp.add_argument("--map", required=True, metavar="MAP",
                     help="mapping file, or a shipped mapping: " + _shipped())
    imp.add_argument("--out", required=True, metavar="FILE", help="trace CSV to write")
    imp.add_argument("--rate", type=float, metavar="HZ", help="resample to this rate")
    imp.set_defaults(func=cmd_import)


def _shipped() -> str:
    from ..scenarios.logimport import mappings

    return ", ".join(mappings())


def _notice(msg: str) -> None:
    print(f"washout: {msg}", file=sys.stderr)


def cmd_import(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..scenarios.logimport import import_log

    if args.rate is not None and not args.rate > 0:
        raise ConfigError(f"--rate must be a positive number of Hz, got {args.rate}")
    trace = import_log(args.log, args.map, rate_hz=args.rate, notice=_notice)
    trace.to_csv(args.out)
    _notice(f"wrote {args.out}: {trace.n} samples, {trace.duration:g} s at {trace.rate_hz:g} Hz"
            f"{'' if trace.att is not None else ' (no attitude in the log)'}")
    return 0
