"""Per-axis fidelity comparison of issue 13 (item 8; a benchmark-style script, not a test).

For each flight, platform and cueing algorithm: the Pearson correlation of what the simulator
pilot senses with what the aircraft pilot senses (fx fy fz p q r, after the vestibular models,
from the motion the platform actually achieved), the perception RMSE as a fraction of that of a
simulator that does not move (< 1: better than no motion), the largest envelope use of the
commanded cabin motion (position, speed, acceleration against ``platform.envelope()``) and the
number of samples on which the platform's safety filter had to intervene, and the felt-cue
fraction per axis (of the samples on which the aircraft pilot feels a cue on that axis, the
share on which the simulator pilot feels it too, with its sign: cues a pilot can feel; "-"
where the aircraft pilot feels nothing on that axis). A table per flight gives the share of the
flight on which the aircraft pilot feels a cue on each axis (where it is near 0, that axis's
correlation judges motion no pilot feels). Targets (issue 13, on
flights the design never saw): fx >= .90, fy >= .85, fz >= .60, p >= .50, q >= .60, r >= .90,
RMSE below no motion, no safety intervention.

Cueing algorithms: ``none`` (no motion: correlation undefined, RMSE ratio 1 by definition),
``classical`` and ``optimal`` (without --params: the design sized for each platform, as
``washout run --platform NAME`` runs it; ``--design unsized`` for the placeholder-sized
defaults), ``tuned`` (needs ``--tuned PLATFORM=params.json``, the file ``washout tune
--platform PLATFORM`` wrote; platforms without one are skipped) and ``mpc`` (the registry's
model-predictive cueing with its defaults, sized by the platform's envelope itself); ``offline``
adds the offline optimum (``washout bound``, :mod:`washout.evaluation.bound`: the best motion for
the flight known in advance, an upper estimate of what any algorithm can reach; ``--offline
FILE`` for its gains and weights).

Flights: the six library flights (cruise, turn and doublet are among the designs' training
flights: role ``train``; takeoff, landing and turbulence are held out), a held-out synthetic
JSBSim flight of another aircraft (``tools/flights/c172_gusts.toml``) and a held-out recorded
log (``log:tests/data/px4-sample-small.ulg``). Run::

    .venv/bin/python tools/fidelity.py                                     # everything
    .venv/bin/python tools/fidelity.py --flights takeoff landing turbulence --platforms irb7600 \\
        --cueing classical optimal --markdown out.md

The JSBSim flights are flown once and cached (washout.scenarios.cache_dir).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from washout.cueing.platform_design import resolve_params
from washout.cueing.sizing import TRAINING, envelope_use
from washout.errors import WashoutError
from washout.evaluation import perception_metrics
from washout.perception import get_model
from washout.perception.vestibular import AXES
from washout.pipeline import Pipeline
from washout.platform import get_platform
from washout.scaling import Scaling
from washout.scenarios import make_trace

#: the issue's targets (correlation per axis)
TARGETS = {"fx": 0.90, "fy": 0.85, "fz": 0.60, "p": 0.50, "q": 0.60, "r": 0.90}
ROOT = Path(__file__).resolve().parents[1]
FLIGHTS = (
    "cruise",
    "turn",
    "doublet",
    "takeoff",
    "landing",
    "turbulence",
    str(ROOT / "tools" / "flights" / "c172_gusts.toml"),
    "log:" + str(ROOT / "tests" / "data" / "px4-sample-small.ulg"),
)


def load_flight(spec: str):
    """A trace: a scenario name or .toml, ``NAME@SEED``, or ``log:PATH`` (a recorded log)."""
    if spec.startswith("log:"):
        from washout.scenarios.logimport import import_log

        tr = import_log(spec[4:])
        return tr, "log " + Path(spec[4:]).name
    name, sep, seed = spec.rpartition("@")
    if sep and seed.isdigit():
        return make_trace(name, seed=int(seed)), spec
    return make_trace(spec), Path(spec).stem if spec.endswith(".toml") else spec


def role_of(label: str) -> str:
    return "train" if label in TRAINING else "held-out"


def no_motion(trace, ves) -> dict:
    """Per-axis perception metrics of a simulator that does not move."""
    sensed = ves.sense(trace.f, trace.w, trace.dt)
    rest = ves.sense(np.tile([0.0, 0.0, -9.81], (trace.n, 1)), np.zeros((trace.n, 3)), trace.dt)
    return perception_metrics(trace.t, sensed, rest, ves)


def safety_count(res) -> int:
    pr = res.platform_run
    return 0 if pr is None else int(pr.safety.samples_limited)


def run_one(tr, plat, platform, cue, args, scaling, ves, tuned):
    """One row: (correlations, RMSE, envelope use, safety samples, felt-cue fractions) or None
    (skipped); ``none`` is handled by the caller."""
    if cue == "offline":  # the offline optimum: not an algorithm, the flight known in advance
        from washout.evaluation.bound import offline_optimum

        pipe = Pipeline(tr.dt, None, scaling=scaling, vestibular=ves, platform=platform)
        prep = pipe.prepare(tr)
        opt = offline_optimum(prep.u_scaled, prep.trace.dt, pipe.limits, ves, args.offline_config, platform=platform)
        res = pipe.judge(prep, opt.cabin)
    else:
        res = _run_algorithm(tr, plat, platform, cue, args, scaling, ves, tuned)
        if res is None:
            return None
    m = res.metrics.perception
    cor = [m[a]["correlation"] for a in AXES]
    felt = [m[a]["felt_cue_fraction"] for a in AXES]
    use = envelope_use(res.cabin, platform.envelope())[0]
    return cor, [m[a]["rmse"] for a in AXES], use, safety_count(res), felt


def _run_algorithm(tr, plat, platform, cue, args, scaling, ves, tuned):
    """The chain result of a cueing algorithm (None: skipped, no tuned parameters)."""
    params = args.params
    if cue == "tuned":
        params = tuned.get(plat)
        if params is None:
            return None
    params = resolve_params(cue, params, platform, unsized=args.design == "unsized", scaling=scaling)
    pipe = Pipeline(tr.dt, cue, scaling=scaling, vestibular=ves, platform=platform, params=params)
    if args.settled == "no":
        _force_rest(pipe)
    return pipe.run(tr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", "--scenarios", nargs="+", default=list(FLIGHTS), dest="flights",
                    help="scenario names or .toml, NAME@SEED, log:PATH (default: the issue's set)")
    ap.add_argument("--platforms", nargs="+", default=["irb7600", "hexapod"])
    ap.add_argument("--cueing", nargs="+", default=["none", "classical", "optimal", "tuned", "mpc"])
    ap.add_argument("--tuned", nargs="+", default=[], metavar="PLATFORM=FILE",
                    help="params.json of 'washout tune --platform PLATFORM' per platform")
    ap.add_argument("--scaling", default="default",
                    help="scaling preset ('default', 'paper', 'none') or a TOML file with a [scaling] table")
    ap.add_argument("--params", default=None, help="parameters for the classical/optimal/mpc algorithm(s)")
    ap.add_argument("--design", choices=("platform", "unsized"), default="platform",
                    help="without --params: the classical/optimal washout sized for each platform "
                    "(default, as 'washout run --platform NAME' does; cached) or the unsized defaults")
    ap.add_argument("--vestibular", default="telban_cardullo")
    ap.add_argument("--settled", choices=("yes", "no"), default="yes",
                    help="settled start of the cueing (default yes; 'no': from rest at neutral)")
    ap.add_argument("--offline", metavar="FILE", default=None,
                    help="[offline] options of the 'offline' row (washout.evaluation.bound; default: its defaults)")
    ap.add_argument("--markdown", metavar="FILE", help="also write the table as Markdown")
    args = ap.parse_args(argv)
    ves = get_model(args.vestibular)
    try:
        scaling = Scaling.load(args.scaling)
        from washout.evaluation.bound import OfflineConfig, load_config

        args.offline_config = load_config(args.offline) if args.offline else OfflineConfig()
        tuned = {}
        for item in args.tuned:
            plat, sep, path = item.partition("=")
            if not sep or not Path(path).is_file():
                raise WashoutError(f"--tuned {item!r}: give PLATFORM=params.json (an existing file)")
            tuned[plat] = path
    except WashoutError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    head = f"scaling: {args.scaling}; vestibular: {ves.name}; settled start: {args.settled}; design: {args.design}"
    print(head)
    print(f"{'flight':15s} {'role':8s} {'platform':8s} {'cueing':9s} " + " ".join(f"{a:>5s}" for a in AXES)
          + "  | RMSE / no-motion " + " ".join(f"{a:>5s}" for a in AXES) + " |  use | safety"
          + " | felt " + " ".join(f"{a:>4s}" for a in AXES))
    print(f"{'target':43s} " + " ".join(f"{TARGETS[a]:5.2f}" for a in AXES))
    md = [
        "| flight | role | platform | cueing | " + " | ".join(f"corr {a}" for a in AXES) + " | "
        + " | ".join(f"RMSE {a}" for a in AXES) + " | envelope use | safety samples | "
        + " | ".join(f"felt {a}" for a in AXES) + " |",
        "|" + " --- |" * 24,
    ]
    felt_md = ["| flight | " + " | ".join(AXES) + " |", "|" + " --- |" * 7]
    for spec in args.flights:
        tr, label = load_flight(spec)
        nm = no_motion(tr, ves)
        still = {a: nm[a]["rmse"] for a in AXES}
        share = [nm[a]["aircraft_cue_fraction"] for a in AXES]
        print(f"{label}: the aircraft pilot feels a cue on " + ", ".join(
            f"{a} {100 * x:.0f} %" for a, x in zip(AXES, share)) + " of the flight")
        felt_md.append(f"| {label} | " + " | ".join(f"{100 * x:.0f} %" for x in share) + " |")
        for plat in args.platforms:
            platform = get_platform(plat)
            for cue in args.cueing:
                t0 = time.perf_counter()
                if cue == "none":  # correlation undefined, RMSE ratio 1 by definition
                    row = [math.nan] * 6, [1.0] * 6, 0.0, 0, [nm[a]["felt_cue_fraction"] for a in AXES]
                else:
                    row = run_one(tr, plat, platform, cue, args, scaling, ves, tuned)
                if row is None:
                    continue
                cor, rmse, use, saf, felt = row
                rat = [r / still[a] if still[a] > 0 else math.nan for r, a in zip(rmse, AXES)] if cue != "none" else rmse
                print(f"{label:15s} {role_of(label):8s} {plat:8s} {cue:9s} " + " ".join(_f(c) for c in cor)
                      + "  |                  " + " ".join(_f(r) for r in rat)
                      + f" | {use:4.2f} | {saf:6d} | felt " + " ".join(_p(x) for x in felt)
                      + f"  ({time.perf_counter() - t0:.0f} s)", flush=True)
                md.append(f"| {label} | {role_of(label)} | {plat} | {cue} | " + " | ".join(_m(c) for c in cor)
                          + " | " + " | ".join(_m(r) for r in rat) + f" | {use:.2f} | {saf} of {tr.n} | "
                          + " | ".join(_m(x) for x in felt) + " |")
    if args.markdown:
        Path(args.markdown).write_text(
            f"{head}\n\n" + "\n".join(md) + "\n\nShare of each flight on which the aircraft pilot feels a cue:\n\n"
            + "\n".join(felt_md) + "\n"
        )
        print(f"wrote {args.markdown}")
    return 0


def _force_rest(pipe) -> None:
    """Make the pipeline's cueing ignore the first sample (the behaviour before settled start)."""
    cue = pipe.cueing
    orig = cue.reset

    def reset(u0=None):
        orig()

    cue.reset = reset


def _f(x) -> str:
    return "  nan" if x is None or not math.isfinite(x) else f"{x:5.2f}"


def _p(x) -> str:
    return "   -" if x is None or not math.isfinite(x) else f"{x:4.2f}"


def _m(x) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.2f}"


if __name__ == "__main__":
    raise SystemExit(main())
