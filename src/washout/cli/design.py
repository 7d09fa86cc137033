"""``washout design optimal``: design the LQR optimal washout filter and write its reduced form.

    washout design optimal [--params weights.toml] [--dt S] --out owf.json [--plot DIR]
                           [--fit-input SCENARIO ...] [--platform NAME [--scenarios ...] [--target F]]
    washout design classical --platform NAME [--params classical.toml] --out classical.toml

Solves the Riccati equations of the four channels, forms W(s), reduces every entry to the
paper's 5th-order form and writes the coefficients (the file ``washout run --cueing optimal
--params owf.json`` and the genetic algorithm read). Prints the Riccati residuals and the
reduction errors, and both sides of the tilt trade-off (the tilt rate a sustained surge or sway
step reaches against the canal threshold, and the share of it the sustained tilt lets the pilot
feel). ``--fit-input`` fits the input model's break frequencies to flights first
(:func:`washout.cueing.input_model.fit_input_model`). ``--platform`` sizes the weights (or the
classical washout's high-pass frequencies) to that platform's envelope on training flights
(:mod:`washout.cueing.sizing`).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..platform import platform_help


def register(sub) -> None:
    p = sub.add_parser(
        "design",
        help="design a cueing filter (optimal washout by LQR), or size one to a platform",
        description="Design the optimal washout filter (LQR) and write its reduced "
        "5th-order coefficients as JSON; with --platform, size the optimal or "
        "the classical washout to that platform's envelope.",
    )
    p.add_argument(
        "algorithm",
        choices=("optimal", "classical"),
        help="what to design ('classical' needs --platform: it sizes the classical washout)",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="TOML file of OWF weights ([optimal] table) or of classical "
        "parameters ([classical]); default: the documented defaults",
    )
    p.add_argument(
        "--platform",
        metavar="NAME",
        help=f"size the design to this platform's envelope on the training flights ({platform_help()})",
    )
    p.add_argument(
        "--scenarios",
        nargs="+",
        metavar="SCENARIO",
        default=None,
        help="training flights of --platform sizing: scenario names or .toml, NAME@SEED for "
        "another turbulence seed (default: cruise turn doublet turbulence@11 turbulence@12 "
        "turbulence@13 surge_step coordinated_turn; the library's turbulence flight, takeoff and "
        "landing are held out)",
    )
    p.add_argument(
        "--target",
        type=float,
        default=0.75,
        metavar="FRACTION",
        help="largest envelope use --platform sizing aims at (default 0.75)",
    )
    p.add_argument(
        "--dt",
        type=float,
        default=0.01,
        metavar="S",
        help="sample interval the filter is checked at and recorded for (default 0.01 s)",
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="file to write: owf.json (optimal) or classical.toml (classical)",
    )
    p.add_argument(
        "--scaling",
        metavar="PRESET|FILE",
        default=None,
        help="with --platform: size for this scaling of the cueing input ('default', 'paper', "
        "'none' or a TOML file with a [scaling] table; default 'default'); run the design "
        "with the same --scaling",
    )
    p.add_argument("--plot", metavar="DIR", help="also write Bode figures of every W_ij into DIR")
    p.add_argument(
        "--no-tradeoff",
        action="store_true",
        help="optimal with --platform: keep the pairs' canal weights q_w as given instead of "
        "choosing the tilt trade-off on the training flights (washout.cueing.sizing.choose_tilt_tradeoff)",
    )
    p.add_argument(
        "--fit-input",
        nargs="+",
        metavar="SCENARIO",
        help="fit the input model's break frequencies (gamma_f, gamma_w per channel) to the "
        "spectrum of these flights (scenario names or .toml) before designing",
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..cueing.optimal import OptimalWashout, OWFConfig, design_owf, load_config
    from ..errors import ConfigError

    if not (args.dt > 0):
        raise ConfigError(f"--dt must be a positive number of seconds, got {args.dt}")
    if args.scaling is not None and not args.platform:
        raise ConfigError(
            "--scaling is for --platform sizing (the design without a platform does not depend on it)"
        )
    if args.scaling is not None:
        _scaling(args)  # a bad preset or file: one line before any work
    from ..io import check_output

    files_in = [args.params] + [
        n for n in (args.fit_input or []) + list(args.scenarios or []) if Path(n).is_file()
    ]
    check_output(args.out, "file", inputs=[f for f in files_in if f])
    if args.plot:
        check_output(args.plot, "dir", what="--plot")
    if args.algorithm == "classical":
        return _classical(args)
    cfg = load_config(args.params) if args.params else OWFConfig()
    fit = None
    if args.fit_input:
        from ..cueing.input_model import fit_input_model
        from ..scenarios import make_trace

        fit = fit_input_model([make_trace(n) for n in args.fit_input])
        cfg = OWFConfig.from_dict(fit.as_config(), cfg)
        print(
            "input model fitted to "
            + ", ".join(args.fit_input)
            + ": "
            + ", ".join(
                f"{k} {v:.3g} rad/s" if v is not None else f"{k} (no signal: kept)"
                for k, v in fit.gamma.items()
            )
        )
    sized = None
    steps: dict = {}
    if args.platform:
        sized, steps = _platform_optimal(args, cfg, input_model=not args.fit_input)
        design, cfg = sized.design, sized.config
    else:
        design = design_owf(config=cfg)
    coeffs = design.reduced_coefficients()
    # both discrete forms must build (and be stable) at the requested sample interval
    OptimalWashout.from_design(args.dt, design, "full")
    OptimalWashout.from_reduced(args.dt, coeffs)
    info = dict(coeffs.design)
    info["dt_s"] = args.dt
    info["weights_file"] = str(args.params) if args.params else None
    info["input_model_fit"] = fit.to_dict() if fit is not None else None
    info["tilt_tradeoff"] = {n: t.to_dict() for n, t in design.tilt_tradeoff().items()}
    info["platform_sizing"] = (
        {
            "platform": args.platform,
            "scenarios": list(args.scenarios),
            **sized.to_dict(),
            **steps,
        }
        if sized is not None
        else None
    )
    coeffs = type(coeffs)(coeffs.channels, coeffs.smoothing, info)
    out = Path(args.out)
    coeffs.save(out)
    summary = design.summary()
    print(
        f"optimal washout filter designed in {summary['design_time_s'] * 1e3:.0f} ms "
        f"(reduction band {cfg.band[0]:g}-{cfg.band[1]:g} rad/s)"
    )
    print(f"{'channel':12s} {'order':>5s} {'Riccati res.':>12s}  worst relative reduction error per W_ij")
    for name, c in summary["channels"].items():
        errs = "  ".join(
            f"W{i + 1}{j + 1} {100 * e:.2f}%"
            for i, row in enumerate(c["reduction_error"])
            for j, e in enumerate(row)
        )
        print(f"{name:12s} {c['order']:5d} {c['riccati_residual']:12.2e}  {errs}")
    print("tilt trade-off (sustained specific-force step): tilt rate reached vs sustained cue")
    for name, t in design.tilt_tradeoff().items():
        adj = design.adjustments.get(name)
        note = (
            f"  (q_w raised {adj['q_w_requested']:g} -> {adj['q_w']:.3g} to hold the tilt rate)"
            if adj
            else ""
        )
        print(
            f"  {name:12s} step {t.step:g} m/s^2: tilt rate {math.degrees(t.peak_tilt_rate):.2f} deg/s "
            f"({'below' if t.below_threshold else 'ABOVE'} the {math.degrees(t.threshold):.1f} deg/s threshold), "
            f"sustained tilt {math.degrees(t.sustained_tilt):.2f} deg = {100 * t.sustained_cue:.0f}% of the step "
            f"felt, 63% in {t.time_to_63:.2f} s, q_w {t.q_w:.3g}{note}"
        )
    print(f"wrote {out}")
    if args.plot:
        from ..report.owf import plot_owf_bode

        for pth in plot_owf_bode(design, args.plot):
            print(f"wrote {pth}")
    return 0


def _platform_optimal(args, cfg, *, input_model: bool):
    """The platform design of the optimal washout (:func:`washout.cueing.sizing.platform_optimal`:
    input model, tilt trade-off, sizing with the heave gain), printing what each step chose."""
    from ..cueing.sizing import TRAINING, platform_optimal, training_traces
    from ..errors import ConfigError
    from ..platform import get_platform

    if not (0 < args.target <= 1):
        raise ConfigError(f"--target must be a fraction in (0, 1], got {args.target}")
    if not args.scenarios:
        args.scenarios = list(TRAINING)
    env = get_platform(args.platform).envelope()
    sized, steps = platform_optimal(
        env,
        training_traces(args.scenarios),
        cfg,
        target=args.target,
        input_model=input_model,
        tradeoff=not args.no_tradeoff,
        scaling=_scaling(args),
    )
    im = steps["input_model"]
    if im is not None:
        print(
            "input model fitted to the training flights: "
            + ", ".join(f"{k} {v:.3g}" for k, v in im["gamma"].items() if v is not None)
            + f" rad/s; mean correlation {im['mean_correlation_configured']:.3f} -> "
            f"{im['mean_correlation_fitted']:.3f}: " + ("adopted" if im["adopted"] else "not adopted")
        )
    tt = steps["tilt_tradeoff_choice"]
    if tt is not None:
        print("tilt trade-off on the training flights (mean correlation where both axes are active):")
        for name, rows in tt["table"].items():
            axes = [k for k in rows[0] if k not in ("q_w_multiplier", "score", "flights")]
            cells = ", ".join(
                f"x{r['q_w_multiplier']:g}: " + " ".join(f"{a} {r[a]:.2f}" for a in axes) for r in rows
            )
            print(f"  {name:12s} q_w {cells}; chosen x{tt['q_w_multiplier'][name]:g}")
    print(
        "heave input gain: "
        + ", ".join(f"{r['gain']:g} (mean fz {r['fz']:.2f})" for r in steps["heave_gain_choice"])
        + f"; chosen {sized.config.to_dict()['heave']['gain']:g}"
    )
    _print_use(args, sized)
    return sized, steps


def _scaling(args):
    """The scaling ``--scaling`` names (None: the default scaling)."""
    from ..scaling import Scaling

    return None if args.scaling is None else Scaling.load(args.scaling)


def _print_use(args, sized) -> None:
    """The sizing's factors and each channel's envelope use against the target."""
    print(
        f"sized to {args.platform}'s envelope on {', '.join(args.scenarios)}: factors "
        + ", ".join(f"{g} {k:.3g}" for g, k in sized.factor.items())
        + f"; largest use {max(sized.use.values()):.2f} (target {args.target:g})"
    )
    for name, u in sized.use.items():
        print(f"  {name:12s} use {u:.2f} ({sized.binding[name]})")


def _size(args, algorithm: str, cfg):
    """Size ``cfg`` to ``--platform``'s envelope on ``--scenarios`` and print the envelope use."""
    from ..cueing.sizing import TRAINING, size_classical, size_optimal, training_traces
    from ..errors import ConfigError
    from ..platform import get_platform

    if not (0 < args.target <= 1):
        raise ConfigError(f"--target must be a fraction in (0, 1], got {args.target}")
    env = get_platform(args.platform).envelope()
    if not args.scenarios:
        args.scenarios = list(TRAINING)
    traces = training_traces(args.scenarios)
    fn = size_optimal if algorithm == "optimal" else size_classical
    sized = fn(env, traces, cfg, target=args.target, scaling=_scaling(args))
    _print_use(args, sized)
    return sized


def _classical(args) -> int:
    """``washout design classical --platform NAME --out classical.toml``."""
    from ..cueing.classical import ClassicalConfig, make_classical
    from ..cueing.sizing import classical_toml
    from ..errors import ConfigError
    from ..io import read_toml_table, write_text

    if not args.platform:
        raise ConfigError(
            "washout design classical needs --platform NAME (it sizes the classical washout "
            "to that platform's envelope; the unsized defaults need no design)"
        )
    if args.fit_input or args.plot:
        raise ConfigError("--fit-input and --plot are for 'washout design optimal'")
    cfg = (
        ClassicalConfig.from_dict(read_toml_table(Path(args.params), "classical", "parameter file"))
        if args.params
        else ClassicalConfig()
    )
    sized = _size(args, "classical", cfg)
    make_classical(args.dt, sized.config.to_dict())  # it must build at the sample interval
    header = (
        f"classical washout sized by 'washout design classical --platform {args.platform}' on "
        f"{', '.join(args.scenarios)}: high-pass factors {dict(sized.factor)}, largest envelope use "
        f"{max(sized.use.values()):.2f}"
    )
    write_text(args.out, classical_toml(sized.config, header))
    print(f"wrote {args.out}")
    return 0
