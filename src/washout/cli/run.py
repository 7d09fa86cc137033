"""``washout run``: a trace or scenario through the whole chain, with files and figures out."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .. import __version__
from ..cueing.registry import CUEING
from ..errors import ConfigError
from ..perception.registry import VESTIBULAR
from ..platform import platform_help

DEFAULT_OUT = "out/run"


def default_scenario() -> str:
    """The built-in default: JSBSim ``cruise`` (the paper's case) where available."""
    from ..scenarios import available

    names = {i.name for i in available()}
    return "cruise" if "cruise" in names else "surge_step"


def register(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run a trace or scenario through the cueing chain",
        description="Run aircraft motion through scaling, cueing, the platform and "
        "perception; write platform.csv, perception.csv, metrics.json and figures.",
    )
    add_input_args(p)
    p.add_argument(
        "--cueing",
        default="classical",
        choices=CUEING.names(),
        metavar="NAME",
        help=CUEING.help(default="classical"),
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="parameters of the cueing algorithm (TOML or JSON); default with --platform: the "
        "classical or optimal washout sized for that platform (computed once, cached)",
    )
    p.add_argument(
        "--unsized",
        action="store_true",
        help="with --platform and no --params: run the defaults sized for the placeholder "
        "envelope, not the platform's design",
    )
    p.add_argument(
        "--preview",
        action="store_true",
        help="mpc only: the reference over the horizon is the "
        "trace's known future (offline), not the held input",
    )
    add_chain_args(p)
    p.set_defaults(func=main)


def add_input_args(p) -> None:
    """--trace / --scenario: the aircraft motion (shared by ``run`` and ``bound``)."""
    src = p.add_mutually_exclusive_group()
    src.add_argument("--trace", metavar="FILE", help="aircraft motion CSV (time_s, fx_mps2, ...)")
    src.add_argument(
        "--scenario",
        metavar="NAME",
        help="built-in scenario name or scenario .toml (default: cruise, else surge_step)",
    )


def add_chain_args(p, out_default: str = DEFAULT_OUT) -> None:
    """Platform, perception, scaling and output options (shared by ``run`` and ``bound``)."""
    p.add_argument(
        "--platform",
        metavar="NAME",
        help=f"platform model: {platform_help()} (default: ideal cabin in the placeholder envelope)",
    )
    p.add_argument(
        "--limits",
        metavar="FILE",
        help="platform envelope for the metrics (JSON from "
        "'washout robot envelope --json', or TOML); default: "
        "the platform's own envelope, else the placeholder",
    )
    p.add_argument(
        "--vestibular",
        default="telban_cardullo",
        choices=VESTIBULAR.names(),
        metavar="NAME",
        help=VESTIBULAR.help(default="telban_cardullo"),
    )
    p.add_argument("--rate", type=float, metavar="HZ", help="resample the input to this rate")
    p.add_argument("--seed", type=int, help="scenario seed (turbulence)")
    p.add_argument("--duration", type=float, metavar="S", help="scenario duration override")
    p.add_argument("--no-scaling", action="store_true", help="disable scaling and limiting")
    p.add_argument(
        "--scaling",
        metavar="PRESET|FILE",
        default="default",
        help="scaling per axis: 'default' (never amplifies), 'paper' (the paper's cubics), 'none', "
        "or a TOML file with a [scaling] table, e.g. cue_gain = 0.5 (docs/fidelity.md); washout run with --platform "
        "and no --params, the classical or optimal washout is the design sized for this scaling "
        "(computed once and cached)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--out", default=out_default, metavar="DIR", help=f"output folder (default {out_default})")


def _progress(msg: str) -> None:
    print(f"washout: {msg}", file=sys.stderr, flush=True)


def load_input(args) -> tuple:
    """The trace named by --trace or --scenario, and a label for it."""
    from ..scenarios import make_trace
    from ..trace import read_csv

    if args.trace:
        tr = read_csv(args.trace, rate_hz=args.rate, notice=_progress)
        return tr, str(args.trace)
    name = args.scenario or default_scenario()
    tr = make_trace(name, seed=args.seed, rate_hz=args.rate, duration=args.duration)
    if args.rate is not None:
        tr = tr.at_rate(args.rate)
    return tr, name


def check_args(args) -> None:
    """One-line errors for out-of-range numeric options, before any work."""
    if args.rate is not None and not (args.rate > 0):
        raise ConfigError(f"--rate must be a positive number of Hz, got {args.rate}")
    if args.rate is not None and args.rate > 10_000:
        raise ConfigError(f"--rate {args.rate:g} Hz is beyond 10 kHz; motion cueing runs at 50-1000 Hz")
    if args.duration is not None and not (args.duration > 0):
        raise ConfigError(f"--duration must be a positive number of seconds, got {args.duration}")


def chain_setup(args, params_file: str | None):
    """The run folder (checked before any work), the trace and its label, the platform, the
    scaling and the envelope override of ``run`` and ``bound``."""
    from ..io import RunFolder
    from ..scaling import Scaling

    check_args(args)
    scenario_file = args.scenario if args.scenario and Path(args.scenario).is_file() else None
    folder = RunFolder(
        args.out,
        inputs=[args.trace, scenario_file, params_file, args.limits],
        command=getattr(args, "command", "run"),
    )
    _progress("[1/4] loading aircraft motion")
    trace, label = load_input(args)
    _progress(f"      {label}: {trace.n} samples, {trace.duration:.1f} s at {trace.rate_hz:g} Hz")
    platform = None
    if args.platform:
        from ..platform import get_platform

        platform = get_platform(args.platform)
    scaling = Scaling.load(args.scaling)
    if args.no_scaling:
        scaling = Scaling(scaling.axes, enabled=False)
    limits = None
    if args.limits:
        from ..platform.limits import load_limits

        limits = load_limits(args.limits)
    return folder, trace, label, platform, scaling, limits


def write_results(
    args, folder, res, pipe, label: str, algorithm: str, parameters: dict, scaling, t0: float
) -> None:
    """platform.csv, perception.csv, joints.csv, metrics.json and the figures of one chain
    result, then the summary on stdout (``run`` and ``bound``)."""
    from ..io import write_columns, write_json
    from ..perception.vestibular import AXES

    trace = res.trace
    platform = pipe.platform
    out = folder.open()  # removes the previous run's files; manifest.json says "writing"
    _progress(f"[3/4] writing results to {out}")
    pcols = res.achieved.columns()
    if res.platform_run is not None:  # the commanded pose and the active limits (issue 10)
        pcols.update(res.platform_run.command_columns())
    write_columns(out / "platform.csv", pcols)
    cols = {"time_s": trace.t}
    for i, ax in enumerate(AXES):
        cols[f"aircraft_{ax}"] = res.sensed_aircraft[:, i]
        cols[f"sim_{ax}"] = res.sensed_sim[:, i]
    write_columns(out / "perception.csv", cols)
    metrics = res.metrics.to_dict()
    metrics.update(
        {
            "scenario": label,
            "cueing": {"algorithm": algorithm, "parameters": parameters},
            "scaling": scaling.to_dict(),
            "vestibular": args.vestibular,
            "limits": pipe.limits.to_dict(),
            "samples": trace.n,
            "rate_hz": trace.rate_hz,
            "version": __version__,
        }
    )
    if res.platform_run is not None and platform is not None:
        write_columns(out / "joints.csv", res.platform_run.columns())
        metrics["platform_model"] = platform.name
        metrics["safety"] = res.platform_run.safety.to_dict()
    write_json(out / "metrics.json", metrics)
    if not args.no_plots:
        _progress("[4/4] drawing figures")
        from ..report.figures import plot_cabin, plot_perception, plot_scaling, plot_vestibular

        plot_perception(res, out / "perception.png", title=f"{label}: {algorithm}")
        plot_cabin(res, pipe.limits, out / "cabin.png")
        plot_scaling(scaling, out / "scaling.png")
        plot_vestibular(pipe.vestibular, out / "vestibular.png")
        if res.platform_run is not None:
            from ..report.joints import plot_actuators

            plot_actuators(res.platform_run, out / "joints.png")
    folder.close()  # manifest.json: every file, status "complete"
    m = res.metrics
    print(f"{label}: cueing={algorithm} envelope_ok={m.envelope_ok} objective={m.objective:.4g}")
    if res.platform_run is not None:
        print(f"  {res.platform_run.safety.summary()}")
        from ..platform.limits import limited_windows

        for span in limited_windows(res.platform_run.t, res.platform_run.flags, res.cabin, pipe.limits):
            print(f"    limited {span}")
    print("  axis  rmse        corr    false-cue  felt (of the aircraft's cues)")
    for ax in AXES:
        d = m.perception[ax]
        c, felt = d["correlation"], d["felt_cue_fraction"]
        print(
            f"  {ax:<4}  {d['rmse']:<10.4g}  {'  n/a ' if c != c else f'{c:+.3f}'}  {d['false_cue_fraction']:.3f}"
            f"      {'n/a (none felt)' if felt != felt else f'{felt:.3f}'}"
        )
    print(f"  wrote {out}/ ({time.perf_counter() - t0:.1f} s)")


def main(args: argparse.Namespace) -> int:
    from ..perception.vestibular import get_model
    from ..pipeline import Pipeline

    t0 = time.perf_counter()
    folder, trace, label, platform, scaling, limits = chain_setup(args, args.params)
    _progress(f"[2/4] cueing ({args.cueing})" + (f" and platform ({args.platform})" if platform else ""))
    from ..cueing.platform_design import resolve_params

    params = resolve_params(
        args.cueing,
        args.params,
        platform,
        notice=_progress,
        unsized=getattr(args, "unsized", False),
        scaling=scaling,
    )
    if getattr(args, "preview", False):
        if args.cueing != "mpc":
            raise ConfigError(f"--preview is for --cueing mpc only (got --cueing {args.cueing})")
        from ..cueing.mpc import with_preview

        params = with_preview(args.params)
    pipe = Pipeline(
        trace.dt,
        args.cueing,
        scaling=scaling,
        vestibular=get_model(args.vestibular),
        platform=platform,
        limits=limits,
        params=params,
    )
    res = pipe.run(trace)
    write_results(args, folder, res, pipe, label, args.cueing, pipe.cueing.params(), scaling, t0)
    return 0
