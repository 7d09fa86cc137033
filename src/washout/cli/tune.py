"""``washout tune``: genetic-algorithm tuning of the optimal washout filter.

    washout tune --scenario NAME [NAME ...] [--validate NAME ...] --population N --generations G
                 --seed S [--workers K] [--dask ADDRESS] [--pareto] --out DIR
    washout tune --resume DIR [--workers K] [--dask ADDRESS]

Writes DIR/params.json (run it with ``washout run --cueing tuned --params DIR/params.json``),
DIR/metrics.md (before/after on the training and validation scenarios), the figures, and a
checkpoint every generation (an interrupted run continues with ``--resume DIR``).
"""

from __future__ import annotations

import argparse
import sys
import time

from ..platform import platform_help

DEFAULT_OUT = "out/tune"


def register(sub) -> None:
    p = sub.add_parser(
        "tune",
        help="tune the optimal washout filter with a genetic algorithm",
        description="Genetic-algorithm tuning (pymoo) of the reduced optimal washout filter's "
        "coefficients, seeded with the LQR solution, on one or more training scenarios.",
    )
    p.add_argument(
        "--scenario",
        action="extend",
        nargs="+",
        metavar="NAME",
        default=None,
        help="training scenario(s): built-in names or scenario .toml files (repeatable)",
    )
    p.add_argument(
        "--validate",
        action="extend",
        nargs="+",
        metavar="NAME",
        default=None,
        help="held-out scenario(s), evaluated before and after but not optimised on",
    )
    p.add_argument("--population", type=int, metavar="N", help="population size (default 40)")
    p.add_argument("--generations", type=int, metavar="G", help="largest number of generations (default 30)")
    p.add_argument(
        "--seed", type=int, metavar="S", help="random seed (default 0); the same seed gives the same result"
    )
    p.add_argument(
        "--workers", type=int, metavar="K", help="evaluation processes on this machine (default 1)"
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        help="evaluate on a Dask distributed cluster (scheduler address, e.g. tcp://host:8786)",
    )
    p.add_argument(
        "--pareto",
        action="store_true",
        help="NSGA-II on (perception error, platform usage); writes the front to DIR/pareto/",
    )
    p.add_argument("--stagnation", type=int, metavar="N", help="stop after N generations without improvement")
    p.add_argument("--max-time", type=float, metavar="S", dest="max_time", help="wall-time budget in seconds")
    p.add_argument("--duration", type=float, metavar="S", help="scenario duration override, s")
    p.add_argument("--rate", type=float, metavar="HZ", help="sample rate of the scenarios (default 100 Hz)")
    p.add_argument(
        "--platform",
        metavar="NAME",
        help=f"take the envelope from a platform model ({platform_help()}) and evaluate through it",
    )
    p.add_argument(
        "--config",
        metavar="FILE",
        help="TOML file with a [tune] table (weights, bounds, ...); options given here override it",
    )
    p.add_argument("--resume", metavar="DIR", help="continue the interrupted run in DIR")
    p.add_argument("--out", metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=main)


_RUN_OPTIONS = {
    "scenario": "scenarios",
    "validate": "validate",
    "population": "population",
    "generations": "generations",
    "seed": "seed",
    "pareto": "pareto",
    "stagnation": "stagnation",
    "max_time": "max_time_s",
    "duration": "duration_s",
    "rate": "rate_hz",
    "platform": "platform",
}


#: held-out flights a ``--platform`` tuning is validated on by default: a turbulence encounter
#: with a seed neither the platform design (11-13) nor the library's turbulence flight (6) uses,
#: and two synthetic manoeuvres
PLATFORM_VALIDATION = ("turbulence@14", "pitch_doublet", "roll_sine")


def _say(msg: str) -> None:
    print(f"washout: {msg}", file=sys.stderr, flush=True)


def config_from_args(args: argparse.Namespace):
    """The :class:`~washout.tuning.TuneConfig` the options describe (file first, then options)."""
    from pathlib import Path

    from ..errors import ConfigError
    from ..io import read_toml_table
    from ..tuning import TuneConfig

    # the file's table as it is (a file may leave the scenarios to --scenario); validated once,
    # with the options on top, below
    base = (
        dict(read_toml_table(Path(args.config), "tune", "tuning configuration file")) if args.config else {}
    )
    for opt, key in _RUN_OPTIONS.items():
        v = getattr(args, opt)
        if v is None or v is False:
            continue
        base[key] = list(v) if isinstance(v, list) else v
    for opt in ("workers", "dask"):
        v = getattr(args, opt)
        if v is not None:
            base[opt] = v
    if base.get("platform") and not base.get("validate"):
        # a platform tuning is validated on flights it does not train on (and that the
        # comparison of issue 13 does not judge on): the GA's result is kept only when better
        base["validate"] = list(PLATFORM_VALIDATION)
        _say(f"held-out validation flights (default with --platform): {' '.join(PLATFORM_VALIDATION)}")
    if not base.get("scenarios"):
        raise ConfigError(
            "tune needs at least one training scenario: --scenario NAME (e.g. cruise, surge_step)"
        )
    try:
        return TuneConfig.from_dict(base)
    except ConfigError as exc:
        if args.config:
            raise ConfigError(f"{args.config}: {exc}") from None
        raise


def main(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import ConfigError
    from ..jobs.tune import run_tuning
    from ..scenarios import load_scenario
    from ..scenarios.synthetic import SYNTHETIC
    from ..tuning.results import summary_lines

    t0 = time.perf_counter()
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {args.workers}")
    if args.resume:
        given = [
            f"--{o.replace('_', '-')}"
            for o in list(_RUN_OPTIONS) + ["config"]
            if getattr(args, o) not in (None, False)
        ]
        if given:
            raise ConfigError(f"--resume continues a run with its own configuration; drop {', '.join(given)}")
        if args.out and Path(args.out) != Path(args.resume):
            raise ConfigError("--resume DIR writes into DIR; drop --out or give the same folder")
        out = Path(args.resume)
        config = None
    else:
        config = config_from_args(args)
        out = Path(args.out or DEFAULT_OUT)
        for name in config.scenarios + config.validate:  # unknown names fail before any work
            base_name, sep, seed = name.rpartition("@")
            if sep and seed.isdigit():
                name = base_name
            if name not in SYNTHETIC:
                load_scenario(name)
    from ..jobs.tune import tune_folder

    inputs = [args.config] + (
        [n for n in config.scenarios + config.validate if Path(n).is_file()] if config else []
    )
    folder = tune_folder(out, resume=bool(args.resume), inputs=inputs)  # --out checked before any work
    try:
        rep = run_tuning(
            config,
            folder,
            resume=bool(args.resume),
            progress=not args.quiet,
            plots=not args.no_plots,
            notice=_say,
            workers=args.workers,
            dask=args.dask,
        )
    except KeyboardInterrupt:
        print(f"washout: interrupted; continue with: washout tune --resume {out}", file=sys.stderr)
        return 130
    for line in summary_lines(rep):
        print(line)
    print(f"  wrote {out}/params.json, {out}/metrics.md and figures ({time.perf_counter() - t0:.1f} s)")
    print(
        f"  run it: washout run --cueing tuned --params {out}/params.json --scenario {rep.result.config.scenarios[0]}"
    )
    return 0
