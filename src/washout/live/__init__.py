"""The live runtime: a flight simulator's telemetry through the cueing chain to a robot, in real time.

    Source (flightgear | xplane | jsbsim | replay)   decode, validate, timestamp (sources/)
      -> LiveLoop (clock: the robot's EGM messages or a fixed rate; engage, run, fade, park;
                   faults)                                                      (loop.py)
      -> washout.pipeline.Pipeline.step()   the same stage objects as the batch driver
      -> Sink (egm | udp | null)            encode, last limit check, send       (sinks/)
      -> Recorder (every cycle) and a status line                                (record.py)

:func:`open_session` wires them; :class:`LiveSession.run` runs to the end. A robot stand-in for
tests and demos is :class:`washout.live.emulator.RobotEmulator` (``washout robot emulate``).
See ``docs/live.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .loop import STATES, LiveLoop, LiveOptions
from .sinks import LiveFault, make_sink
from .sources import make_source

__all__ = [
    "STATES",
    "LiveFault",
    "LiveLoop",
    "LiveOptions",
    "LiveSession",
    "build_live",
    "open_session",
]


@dataclass
class LiveSession:
    """A wired live run: call :meth:`run` once."""

    loop: LiveLoop
    source: Any
    sink: Any
    recorder: Any = None
    notes: tuple = ()

    def run(self) -> dict:
        """Open the sockets, run the loop, close everything; returns the summary.

        A :class:`LiveFault` is re-raised after the sockets are closed and the record (with the
        fault in ``summary.json``) is written.
        """
        loop = self.loop
        fault = None
        summary = None
        try:
            loop.warm_up()
            self.sink.open()
            self.source.open()
            for n in self.notes:
                loop.log(n)
            loop.log(f"source {self.source.describe()}; sink {self.sink.describe()}")
            if self.recorder is not None:
                self.recorder.open()
            try:
                summary = loop.run()
            except LiveFault as exc:
                fault = exc
                summary = loop.summary()
        except BaseException as exc:
            if self.recorder is not None and self.recorder._fh is not None:
                self.recorder.fail(exc)
            raise
        finally:
            self.source.close()
            self.sink.close()
        if self.recorder is not None:
            summary = dict(summary)
            summary["realtime"] = list(self.notes)
            self.recorder.close(summary)
        if fault is not None:
            raise fault
        return summary


def open_session(
    source: str,
    sink: str = "null",
    *,
    cueing: str = "classical",
    params=None,
    platform: str = "irb7600",
    options: LiveOptions | None = None,
    rate_hz: float = 250.0,
    cycle_s: float = 0.004,
    speed_ref: bool = True,
    source_options: dict | None = None,
    folder=None,
    log=None,
    status=None,
    rt_priority: int | None = None,
    cpus=None,
) -> LiveSession:
    """Wire a live run.

    Parameters
    ----------
    source, sink : str
        ``KIND:ARGUMENT`` specifications (see :mod:`washout.live.sources`, :mod:`.sinks`).
    cueing, params : str, path or dict
        Cueing algorithm name and parameters (:func:`washout.cueing.make_cueing`). Without
        ``params`` the classical and optimal washout are the design sized for ``platform``
        (:func:`washout.cueing.platform_design.resolve_params`, cached; ``log`` names the file).
    platform : str
        ``"irb7600"`` or ``"hexapod"``.
    options : LiveOptions
    rate_hz : float
        Cycle rate of the fixed-rate sinks (udp, null).
    cycle_s : float
        The controller's cycle for the egm sink.
    source_options : dict
        Keyword options for the source factory (speed, loop, seed, lever_arm, xplane_at, ...).
    folder : washout.io.RunFolder, optional
        Record every cycle there.
    rt_priority, cpus
        Optional real-time priority and CPU affinity (see :mod:`washout.live.realtime`).

    Raises
    ------
    ConfigError
        Any configuration mistake, before a socket is opened.
    """
    import math

    from ..errors import ConfigError
    from ..pipeline import Pipeline
    from ..platform import get_platform
    from .realtime import set_affinity, set_realtime
    from .record import Recorder

    kind = str(sink).partition(":")[0].strip().lower()
    if kind == "egm":
        period = float(cycle_s)
        if not (period > 0 and math.isfinite(period)) or abs(round(period / 0.004) * 0.004 - period) > 1e-9:
            raise ConfigError(
                f"--cycle-ms must be a multiple of 4 ms (the EGM sample rate), got {cycle_s * 1e3:g}"
            )
    else:
        if not (rate_hz > 0 and math.isfinite(rate_hz) and rate_hz <= 2000):
            raise ConfigError(f"--rate must be within (0, 2000] Hz, got {rate_hz!r}")
        period = 1.0 / float(rate_hz)
    plat = get_platform(platform)
    snk = make_sink(sink, period, platform=plat, speed_ref=speed_ref)
    src = make_source(source, **(source_options or {}))
    # without --params, the classical or optimal washout sized for this platform (as `washout
    # run --platform NAME`), not the defaults sized for the placeholder envelope; after the
    # source and sink, so that their mistakes are reported before a design is looked up
    from ..cueing.platform_design import resolve_params

    params = resolve_params(cueing, params, plat, notice=log)
    pipe = Pipeline(period, cueing, params=params, platform=plat)
    opts = options or LiveOptions()
    rec = Recorder(folder, plat.limits.names, period, snk.robot_clock) if folder is not None else None
    loop = LiveLoop(pipe, src, snk, opts, recorder=rec, log=log, status=status)
    notes = (set_realtime(rt_priority), set_affinity(cpus))
    return LiveSession(loop, src, snk, rec, notes)


def build_live(args, *, folder=None, log=None, status=None) -> LiveSession:
    """:func:`open_session` from the parsed ``washout live`` arguments."""
    import math

    from ..errors import ConfigError

    if not (math.isfinite(args.ramp_in_degps) and args.ramp_in_degps >= 0):
        raise ConfigError(
            f"--ramp-in-degps must be a non-negative number of deg/s, got {args.ramp_in_degps:g}"
        )
    opts = LiveOptions(
        duration_s=args.duration,
        silence_s=args.silence_ms / 1e3,
        fade_s=args.fade_s,
        max_extrapolation_s=args.max_extrapolation_ms / 1e3,
        deadline_s=args.deadline_ms / 1e3,
        robot_timeout_s=args.robot_timeout,
        robot_wait_s=args.robot_wait,
        compute_ahead=not args.no_compute_ahead,
        ramp_in_rate=math.radians(args.ramp_in_degps),
    )
    so = {
        "speed": args.speed,
        "loop": args.loop or None,
        "seed": args.seed,
        "lever_arm": tuple(args.lever_arm) if args.lever_arm else None,
        "xplane_at": args.xplane_at,
        "rate_hz": args.xplane_rate,
    }
    kind = args.source.partition(":")[0].lower()
    if kind != "xplane":
        so.pop("xplane_at")
        so.pop("rate_hz")
    return open_session(
        args.source,
        args.sink,
        cueing=args.cueing,
        params=args.params,
        platform=args.platform,
        options=opts,
        rate_hz=args.rate,
        cycle_s=args.cycle_ms / 1e3,
        speed_ref=not args.no_speed_ref,
        source_options=so,
        folder=folder,
        log=log,
        status=status,
        rt_priority=args.rt_priority,
        cpus=args.cpu,
    )
