"""``washout omct``: the Objective Motion Cueing Test of one or more algorithms on a platform.

    washout omct --cueing NAME [--params F] [--cueing NAME2 [--params F2]] [--platform irb7600|hexapod]
                 [--rate HZ] [--frequencies W1,W2,..] [--tests T1,T2,..] [--amplitude KEY=VALUE]
                 [--settle S] [--workers K] [--no-scaling] [--no-plots] --out DIR

Writes DIR/omct.csv (one algorithm) or DIR/omct_<name>.csv (several), DIR/omct.json (all of
them, with the configuration, the amplitudes and what the sources confirmed) and the Bode-style
figure DIR/omct.png (every test; with --per-test-plots also DIR/omct_<test>.png).
"""

from __future__ import annotations

import argparse
import re
import sys
import time

from ..platform import platform_help

DEFAULT_OUT = "out/omct"


def register(sub) -> None:
    from ..cueing.registry import CUEING

    p = sub.add_parser(
        "omct",
        help="Objective Motion Cueing Test (frequency response of the whole motion system)",
        description="Run the ten OMCT tests (pitch, roll, yaw, surge, sway, heave and the four "
        "cross-couplings) at twelve frequencies from 0.1 to 15.85 rad/s through "
        "scaling, cueing, platform IK, safety filter and FK; write omct.csv, "
        "omct.json and Bode-style figures.",
    )
    p.add_argument(
        "--cueing",
        action="append",
        metavar="NAME",
        choices=CUEING.names(),
        help="cueing algorithm (repeat to overlay several); " + CUEING.help(default="classical"),
    )
    p.add_argument(
        "--params",
        action="append",
        metavar="FILE",
        help="parameters of the matching --cueing (repeat in the same order)",
    )
    p.add_argument(
        "--platform", metavar="NAME", help=f"platform model: {platform_help()} (default: ideal cabin)"
    )
    p.add_argument(
        "--rate", type=float, default=100.0, metavar="HZ", help="sample rate of the chain (default 100)"
    )
    p.add_argument(
        "--frequencies",
        metavar="LIST",
        help="comma-separated frequencies in rad/s (default: the standard's twelve, 0.1 to 15.85)",
    )
    p.add_argument("--tests", metavar="LIST", help="comma-separated test names (default: all ten)")
    p.add_argument(
        "--amplitude",
        action="append",
        metavar="KEY=VALUE",
        help="input amplitude in SI units, e.g. fx_mps2=0.3 or theta_rad=0.01 (repeatable)",
    )
    p.add_argument(
        "--settle", type=float, metavar="S", help="settling time after the fade-in, s (default 30)"
    )
    p.add_argument("--workers", type=int, metavar="K", help="processes (default: the CPU count)")
    p.add_argument("--no-scaling", action="store_true", help="disable scaling and limiting")
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument(
        "--per-test-plots",
        action="store_true",
        help="also one figure per test (omct_<test>.png) beside omct.png",
    )
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"output folder (default {DEFAULT_OUT})")
    p.set_defaults(func=main)


def _floats(text: str, what: str) -> tuple:
    from ..errors import ConfigError

    try:
        vals = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"{what} must be comma-separated numbers, got {text!r}") from None
    if not vals:
        raise ConfigError(f"{what} is empty")
    return vals


def _label(name: str, i: int, names: list[str]) -> str:
    lab = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
    return f"{lab}{i + 1}" if names.count(name) > 1 else lab


def main(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..evaluation.omct import OmctConfig, run_omct, summary_lines
    from ..io import RunFolder
    from ..scaling import Scaling

    t0 = time.perf_counter()
    names = args.cueing or ["classical"]
    params = args.params or []
    if len(params) > len(names):
        raise ConfigError(
            f"{len(params)} --params for {len(names)} --cueing; give one --params per --cueing, in order"
        )
    params = params + [None] * (len(names) - len(params))
    kw = {"rate_hz": args.rate}
    if args.frequencies:
        kw["frequencies"] = _floats(args.frequencies, "--frequencies")
    if args.tests:
        kw["tests"] = tuple(x.strip() for x in args.tests.split(",") if x.strip())
    if args.settle is not None:
        kw["settle_s"] = args.settle
    if args.amplitude:
        amps = {}
        for item in args.amplitude:
            key, sep, val = item.partition("=")
            if not sep:
                raise ConfigError(f"--amplitude needs KEY=VALUE (e.g. fx_mps2=0.3), got {item!r}")
            amps[key.strip()] = _floats(val, f"--amplitude {key.strip()}")[0]
        kw["amplitudes"] = amps
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {args.workers}")
    cfg = OmctConfig(**kw)
    scaling = Scaling(enabled=False) if args.no_scaling else None
    if args.platform:
        from ..cueing.platform_design import resolve_params
        from ..platform import get_platform

        plat = get_platform(args.platform)  # a bad name fails here, before the work
        # without --params, the classical or optimal washout sized for the platform (as
        # `washout run --platform NAME`); the design file is recorded as an input
        from .run import _progress

        params = [
            resolve_params(n, p, plat, notice=_progress, scaling=scaling) for n, p in zip(names, params)
        ]
    folder = RunFolder(
        args.out,
        inputs=[str(p) for p in params if p],
        command="omct",
        info={"cueing": names, "platform": args.platform or "ideal"},
    )
    results = []
    for name, par in zip(names, params):

        def progress(done, total, name=name):
            if sys.stderr.isatty() or done == total:
                print(
                    f"\rwashout: omct {name}: {done}/{total} points",
                    end="\n" if done == total else "",
                    file=sys.stderr,
                    flush=True,
                )

        results.append(
            run_omct(
                name, par, args.platform, scaling=scaling, config=cfg, workers=args.workers, progress=progress
            )
        )
    with folder:
        labels = [_label(n, i, names) for i, n in enumerate(names)]
        for lab, res in zip(labels, results):
            csv_name = "omct.csv" if len(results) == 1 else f"omct_{lab}.csv"
            _write_csv(folder, csv_name, res)
        folder.write_json(
            "omct.json",
            {
                "format": "washout-omct",
                "algorithms": [dict(res.to_dict(), label=lab) for lab, res in zip(labels, results)],
            },
        )
        if not args.no_plots:
            from ..report.omct_figures import plot_omct, plot_omct_test

            with folder.atomic("omct.png") as tmp:
                plot_omct(results, tmp)
            for test in cfg.tests if args.per_test_plots else ():
                with folder.atomic(f"omct_{test}.png") as tmp:
                    plot_omct_test(results, test, tmp)
    for res in results:
        for line in summary_lines(res):
            print(line)
    print(
        "  amplitudes: project choice (the standard's amplitudes and boundaries could not be confirmed; "
        "see omct.json 'sources')"
    )
    print(f"  wrote {folder.path}/ ({time.perf_counter() - t0:.1f} s)")
    return 0


def _write_csv(folder, name: str, res) -> None:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    cols = res.columns()
    keys = list(cols)
    w.writerow(keys)
    for i in range(len(res.points)):
        row = []
        for k in keys:
            v = cols[k][i]
            if isinstance(v, bool):
                row.append("true" if v else "false")
            elif isinstance(v, float):
                row.append(f"{v:.10g}")
            else:
                row.append(v)
        w.writerow(row)
    with folder.atomic(name) as tmp:
        tmp.write_text(buf.getvalue(), encoding="utf-8")
