"""``washout live``: fly a robot or a hexapod from a live flight simulator, over real sockets.

    washout live --source SOURCE --sink SINK [--cueing NAME] [--params F] [--platform P]
                 [--duration S] [--record DIR] ...

SOURCE: ``flightgear:HOST:PORT``, ``xplane:HOST:PORT``, ``jsbsim:SCENARIO``, ``replay:FILE``.
SINK: ``egm:HOST:PORT`` (ABB EGM; washout is the UDP server), ``udp:HOST:PORT``, ``null``.
Exit status: 0 after a normal end (duration, end of a replay, SIGINT/SIGTERM) with the cabin
parked at neutral; 2 with one line for a configuration mistake; 3 with one line for a runtime
fault (robot silent, motors off, EGM session stopped). The library does the work
(:mod:`washout.live`); this module parses, prints and handles signals.
"""

from __future__ import annotations

import signal
import sys

from ..cueing.registry import CUEING
from ..errors import ConfigError
from ..platform import platform_help


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "live",
        help="fly a robot (ABB EGM) or a rig (UDP) from a live simulator",
        description="Real-time motion cueing: telemetry from a flight simulator through the "
        "cueing chain and the safety filter to an ABB robot (EGM) or a rig (UDP). "
        "Engages from the robot's pose to neutral, parks on any fault or on "
        "SIGINT/SIGTERM. Exit 0 after parking, 2 for a configuration mistake, 3 "
        "for a runtime fault.",
    )
    p.add_argument(
        "--source",
        required=True,
        metavar="SOURCE",
        help="flightgear:HOST:PORT | xplane:HOST:PORT | jsbsim:SCENARIO | replay:FILE",
    )
    p.add_argument(
        "--sink", default="null", metavar="SINK", help="egm:HOST:PORT | udp:HOST:PORT | null (default)"
    )
    p.add_argument(
        "--cueing",
        default="classical",
        choices=CUEING.names(),
        metavar="NAME",
        help="cueing algorithm: " + ", ".join(CUEING.names()) + " (default classical)",
    )
    p.add_argument(
        "--params",
        metavar="FILE",
        help="parameters of the cueing algorithm (default for classical and optimal: the design sized for --platform)",
    )
    p.add_argument(
        "--platform",
        default="irb7600",
        metavar="NAME",
        help=f"platform model: {platform_help()} (default irb7600)",
    )
    p.add_argument("--duration", type=float, metavar="S", help="park and end after S seconds")
    p.add_argument("--record", metavar="DIR", help="write every cycle (cycles.csv) and summary.json")
    t = p.add_argument_group("timing")
    t.add_argument(
        "--rate",
        type=float,
        default=250.0,
        metavar="HZ",
        help="cycle rate of the udp and null sinks (default 250)",
    )
    t.add_argument(
        "--cycle-ms",
        type=float,
        default=4.0,
        metavar="MS",
        help="the controller's EGM cycle (egm sink; default 4)",
    )
    t.add_argument(
        "--deadline-ms", type=float, default=1.0, metavar="MS", help="answer deadline per cycle (default 1)"
    )
    t.add_argument(
        "--no-compute-ahead",
        action="store_true",
        help="compute each command on receipt of the robot's message instead of in the slack "
        "after the previous answer (the answer then includes the chain's step)",
    )
    t.add_argument("--rt-priority", type=int, metavar="N", help="try SCHED_FIFO priority N (Linux)")
    t.add_argument("--cpu", type=int, nargs="+", metavar="CPU", help="pin to these CPUs")
    s = p.add_argument_group("safety")
    s.add_argument(
        "--silence-ms",
        type=float,
        default=200.0,
        metavar="MS",
        help="source silent this long -> fade out and park (default 200)",
    )
    s.add_argument("--fade-s", type=float, default=1.0, metavar="S", help="fade length (default 1)")
    s.add_argument(
        "--max-extrapolation-ms",
        type=float,
        default=20.0,
        metavar="MS",
        help="largest extrapolation beyond the newest sample (0: hold; default 20)",
    )
    s.add_argument(
        "--robot-timeout",
        type=float,
        default=0.5,
        metavar="S",
        help="robot silent this long -> fault (default 0.5)",
    )
    s.add_argument(
        "--robot-wait",
        type=float,
        default=30.0,
        metavar="S",
        help="wait this long for the robot's first message (default 30)",
    )
    s.add_argument(
        "--ramp-in-degps",
        type=float,
        default=2.0,
        metavar="DEG_S",
        help="after a settled start, bring the sustained tilt in at most this fast "
        "(default 2 deg/s, below the 3 deg/s rotation threshold; 0: no ramp)",
    )
    s.add_argument("--no-speed-ref", action="store_true", help="do not send EGM speed references")
    o = p.add_argument_group("sources")
    o.add_argument("--speed", type=float, default=1.0, help="replay/jsbsim playback speed (default 1)")
    o.add_argument("--loop", action="store_true", help="replay/jsbsim: start again at the end")
    o.add_argument("--seed", type=int, help="jsbsim scenario turbulence seed")
    o.add_argument(
        "--lever-arm",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="xplane: pilot's head relative to the CG, body axes, m",
    )
    o.add_argument(
        "--xplane-at",
        default="127.0.0.1:49000",
        metavar="HOST:PORT",
        help="xplane: where X-Plane listens for the RREF requests (default 127.0.0.1:49000)",
    )
    o.add_argument("--xplane-rate", type=int, default=60, metavar="HZ", help="xplane: RREF rate (default 60)")
    p.add_argument("--quiet", action="store_true", help="no status line, only the final summary")
    p.set_defaults(func=_live)


def _live(args) -> int:
    from ..io import RunFolder
    from ..live import build_live
    from ..live.sinks import LiveFault

    tty = sys.stderr.isatty()

    def log(msg: str) -> None:
        if tty and not args.quiet:
            sys.stderr.write("\r\033[K")
        print(msg, file=sys.stderr, flush=True)

    status_calls = 0  # status lines seen while not quiet (every 5th printed off a terminal)

    def status(line: str, final: bool) -> None:
        nonlocal status_calls
        if args.quiet:
            return
        if tty:
            sys.stderr.write("\r\033[K" + line + ("\n" if final else ""))
            sys.stderr.flush()
        elif final or status_calls % 5 == 0:
            print(line, file=sys.stderr, flush=True)
        status_calls += 1

    inputs = []
    kind = args.source.partition(":")[0].lower()
    if kind == "replay":
        inputs.append(args.source.partition(":")[2])
    if args.params:
        inputs.append(args.params)
    folder = RunFolder(args.record, inputs=inputs, command="live", what="--record") if args.record else None
    live = build_live(args, folder=folder, log=log, status=None if args.quiet else status)
    previous = {}

    def on_signal(signum, frame):
        live.loop.request_stop(signal.Signals(signum).name)

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, on_signal)
    try:
        summary = live.run()
    except LiveFault as exc:
        log(f"washout: fault: {exc}")
        return 3
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)
    a = summary["answer_latency"]
    pk = summary["packets"]
    print(
        f"washout live: {summary['cycles']} cycles in {summary['duration_s']:.1f} s, answer p50 "
        f"{a['p50_ms']:.3f} ms p99 {a['p99_ms']:.3f} ms max {a['max_ms']:.3f} ms, deadline misses "
        f"{summary['deadline_misses']}, packets {pk['accepted']} in / {pk['rejected_total']} rejected, "
        f"safety interventions {summary['safety_interventions']}, ended {summary['final_state']} "
        f"({summary['stop_reason']})"
    )
    return 0


__all__ = ["ConfigError", "register"]
