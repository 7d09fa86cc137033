"""The one place that wires the stages together, for both drivers.

    trace -> scaling -> cueing -> [platform: IK + safety + FK] -> perception -> metrics

``Pipeline.run(trace)`` is the batch driver (vectorised); ``Pipeline.step(f, w)`` the streaming
driver (one sample, for real time). Both use the same stage objects and agree to 1e-9. The
command line, the tuner and the real-time loop all go through here.

Pieces for the drivers that run their own cueing (the tuner's fast filter bank, comparisons):

- :meth:`Pipeline.prepare` -> :class:`PreparedInput`: the trace at the pipeline's rate, its
  scaled cueing input and the aircraft pilot's sensed signals (the part of a run that does not
  depend on the cueing algorithm);
- :meth:`Pipeline.sense_cabin` (or :func:`washout.perception.sense_cabin` on a bare vestibular
  stage): what the simulator pilot feels for a cabin trajectory;
- :func:`envelope_for`: the one rule for which envelope applies (explicit limits, else the
  platform's own envelope, else the placeholder).

Gravity: one ``g`` per pipeline (:attr:`Pipeline.g`, the cueing algorithm's own, default
9.81 m/s^2) removes gravity from the cueing input, replaces a corrupt live sample (level flight,
(0, 0, -g)) and forms the simulator pilot's specific force.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .cueing import Cueing, cueing_input, make_cueing
from .cueing.base import cueing_gravity
from .errors import ConfigError
from .evaluation import Metrics, evaluate
from .motion import BackwardDifferences, CabinState, CabinTrajectory
from .perception.simulator import head_specific_force, sense_cabin
from .perception.vestibular import VestibularModel, telban_cardullo
from .platform.limits import PlatformLimits, default_limits
from .rotations import body_rates_from_euler_rates
from .scaling import Scaling
from .trace import Trace
from .validation import vector


def envelope_for(platform: Any = None, limits: PlatformLimits | None = None) -> PlatformLimits:
    """The envelope that applies: ``limits`` when given, else the platform's own
    ``envelope()``, else the placeholder :func:`~washout.platform.limits.default_limits`.

    The one rule the pipeline, ``washout run`` and the tuner use.
    """
    if limits is not None:
        return limits
    if platform is not None:
        return platform.envelope()
    return default_limits()


class _NoCueing:
    """The cueing stage of a pipeline built with ``cueing=None`` (for :meth:`Pipeline.prepare`
    and :meth:`Pipeline.sense_cabin` only): running it is a clear error."""

    name = "none"

    def __init__(self, dt: float):
        self.dt = dt

    def _refuse(self, *args: Any, **kwargs: Any) -> Any:
        raise ConfigError(
            "this pipeline has no cueing algorithm (built with cueing=None): it can only "
            "prepare input and sense motion"
        )

    reset = step = run = with_state = _refuse

    @property
    def state(self) -> Any:
        return self._refuse()

    def params(self) -> dict:
        return {"algorithm": None}


@dataclass(frozen=True, eq=False)
class PreparedInput:
    """What a run needs of a trace before any cueing algorithm: see :meth:`Pipeline.prepare`.

    Attributes
    ----------
    trace : Trace
        The aircraft input at the pipeline's sample rate.
    u_scaled : ndarray, shape (n, 6)
        Scaled and limited cueing input (fx, fy, fz + g, p, q, r), m/s^2 and rad/s.
    sensed_aircraft : ndarray, shape (n, 6)
        The aircraft pilot's sensed fx, fy, fz (m/s^2) and p, q, r (rad/s), settled on the first
        sample.
    """

    trace: Trace
    u_scaled: np.ndarray
    sensed_aircraft: np.ndarray


@dataclass(frozen=True, eq=False)
class ChainResult:
    """Everything one batch run produced.

    Attributes
    ----------
    trace : Trace
        The aircraft input.
    u_scaled : ndarray, shape (n, 6)
        Cueing input after scaling and limiting.
    cabin : CabinTrajectory
        Cabin motion commanded by the cueing algorithm.
    achieved : CabinTrajectory
        Cabin motion the platform actually makes (forward kinematics of the filtered
        actuator commands); ``cabin`` itself when no platform model is in the chain.
    platform_run : object or None
        The platform's ``PlatformRun`` (actuators, safety report), if a platform is used.
    f_sim, w_sim : ndarray, shape (n, 3)
        Specific force and angular velocity at the simulator pilot's head.
    sensed_aircraft, sensed_sim : ndarray, shape (n, 6)
        Vestibular outputs for the aircraft and the simulator pilot.
    metrics : Metrics
    """

    trace: Trace
    u_scaled: np.ndarray
    cabin: CabinTrajectory
    achieved: CabinTrajectory
    platform_run: Any
    f_sim: np.ndarray
    w_sim: np.ndarray
    sensed_aircraft: np.ndarray
    sensed_sim: np.ndarray
    metrics: Metrics


@dataclass(frozen=True)
class StepOutput:
    """One streaming sample: commanded cabin state, actuator command (if any), achieved pose,
    and the two pilots' sensed signals (6 each)."""

    cabin: CabinState
    actuators: np.ndarray | None
    achieved_pose: np.ndarray
    sensed_aircraft: np.ndarray
    sensed_sim: np.ndarray
    flags: str = ""


class Pipeline:
    """The motion-cueing chain.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    cueing : Cueing, str or None
        A cueing algorithm, or its name for :func:`washout.cueing.make_cueing` (built for
        ``platform``). None: a pipeline without a cueing stage, for :meth:`prepare` and
        :meth:`sense_cabin` only.
    scaling : Scaling, optional
        Default: the paper's scaling and limiting.
    vestibular : VestibularModel, optional
        Default: Telban & Cardullo.
    platform : Platform, optional
        A platform model (``washout.platform.get_platform``); without it the cabin is taken to
        follow the cueing output exactly.
    limits : PlatformLimits, optional
        Envelope for the metrics (:func:`envelope_for`). Default: the platform's envelope, else
        the placeholder.
    params : path or dict, optional
        Passed to :func:`make_cueing` when ``cueing`` is a name.
    """

    def __init__(
        self,
        dt: float,
        cueing: Cueing | str | None = "classical",
        *,
        scaling: Scaling | None = None,
        vestibular: VestibularModel | None = None,
        platform: Any = None,
        limits: PlatformLimits | None = None,
        params: Any = None,
    ):
        self.dt = float(dt)
        if isinstance(cueing, str):
            cueing = make_cueing(cueing, self.dt, params=params, platform=platform)
        self.cueing: Cueing = cueing if cueing is not None else _NoCueing(self.dt)
        self.scaling = scaling if scaling is not None else Scaling()
        self.vestibular = vestibular if vestibular is not None else telban_cardullo()
        self.platform = platform
        self.limits = envelope_for(platform, limits)
        #: gravity of this chain, m/s^2 (module docstring)
        self.g = cueing_gravity(cueing)
        self._ves_ac = self.vestibular.stage(self.dt)
        self._ves_sim = self.vestibular.stage(self.dt)
        self._streamer = platform.streamer(self.dt) if platform is not None else None
        self._rates = BackwardDifferences(self.dt)
        self._first = True
        self._last_input = self._level_flight()
        self.nonfinite_inputs = 0

    @property
    def cueing_g(self) -> float:
        """Gravity of this chain, m/s^2 (same as :attr:`g`)."""
        return self.g

    @property
    def streamer(self) -> Any:
        """The platform's streamer (``platform.streamer(dt)``), or None without a platform."""
        return self._streamer

    def _level_flight(self) -> np.ndarray:
        return np.array([0.0, 0.0, -self.g, 0.0, 0.0, 0.0])

    # ------------------------------------------------------------------ pieces
    def prepare(self, trace: Trace) -> PreparedInput:
        """The cueing-independent part of a run: the trace at this pipeline's rate (resampled if
        it differs), its scaled cueing input and the aircraft pilot's sensed signals."""
        trace = trace.at_rate(1.0 / self.dt)
        u = self.scaling(cueing_input(trace.f, trace.w, self.g))
        return PreparedInput(trace, u, self.sense_aircraft(trace.f, trace.w))

    def sense_aircraft(self, f: np.ndarray, w: np.ndarray) -> np.ndarray:
        """The aircraft pilot's sensed signals (n, 6) for specific force f (n, 3) m/s^2 and body
        rates w (n, 3) rad/s, settled on the first sample (the streaming state is untouched)."""
        return self._sense(self._ves_ac, np.asarray(f, float), np.asarray(w, float))

    def sense_cabin(self, cabin: CabinTrajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the simulator pilot feels in a cabin trajectory (exact, no small angles).

        Returns
        -------
        f_sim, w_sim : ndarray, shape (n, 3)
            Specific force (m/s^2) and body angular velocity (rad/s) at the head.
        sensed : ndarray, shape (n, 6)
            The simulator pilot's sensed signals, settled on the first sample.
        """
        return sense_cabin(self._ves_sim, cabin.pose, cabin.vel, cabin.acc, self.g)

    # ------------------------------------------------------------------ batch
    def run(self, trace: Trace) -> ChainResult:
        """Push a whole trace through the chain (the cueing starts settled on the first sample)."""
        cueing = self.cueing
        prep = self.prepare(trace)
        u = prep.u_scaled
        cueing.reset(u[0])  # settled start (INTERFACES item 2)
        return self.judge(prep, cueing.run(u, prep.trace.t))

    def judge(self, prep: PreparedInput, cabin: CabinTrajectory) -> ChainResult:
        """The rest of the chain for a commanded cabin motion: the platform, perception, metrics.

        :meth:`run` calls it with its cueing algorithm's motion; an offline analysis (e.g.
        :func:`washout.evaluation.bound.offline_optimum`) passes its own motion, at the samples
        of ``prep.trace``, and is judged exactly as an algorithm is.
        """
        trace, u, sensed_ac = prep.trace, prep.u_scaled, prep.sensed_aircraft
        t = trace.t
        if cabin.n != trace.n:
            raise ConfigError(f"judge: the cabin motion has {cabin.n} samples, the trace {trace.n}")
        prun = None
        achieved = cabin
        if self.platform is not None:
            # a trace that starts mid-flight starts settled (above): the platform starts at rest
            # at that first pose, as a simulator already flying would be, not at neutral
            start = self.platform.start_actuators(cabin.pose[0])
            prun = self.platform.drive(t, cabin.pose, start=start)
            achieved = CabinTrajectory.from_poses(t, prun.achieved_pose, causal=True)
        f_sim, w_sim, sensed_sim = self.sense_cabin(achieved)
        metrics = evaluate(
            t,
            sensed_ac,
            sensed_sim,
            achieved,
            self.limits,
            self.vestibular,
            safety=prun.safety if prun is not None else None,
        )
        return ChainResult(trace, u, cabin, achieved, prun, f_sim, w_sim, sensed_ac, sensed_sim, metrics)

    @staticmethod
    def _sense(stage, f, w) -> np.ndarray:
        """Batch vestibular run on the pipeline's own discretised stage, settled on the first
        sample (as :meth:`VestibularModel.sense`); the stage's streaming state is untouched."""
        U = np.hstack([f, w])
        return stage.run(U, stage.steady_state(U[0]))[0]

    # ------------------------------------------------------------------ streaming
    def reset(self, *, actuators: np.ndarray | None = None, first_input: np.ndarray | None = None) -> None:
        """Back to the start of a streaming run.

        Parameters
        ----------
        actuators : ndarray, shape (6,), optional
            The platform's actuator positions (rad or m): its streamer starts at rest there
            (default: at rest at the neutral ones). Ignored without a platform.
        first_input : ndarray, shape (6,), optional
            The first aircraft sample (f (3) m/s^2, w (3) rad/s): the cueing algorithm starts
            settled on its scaled cueing input (``Cueing.reset(u0)``, as :meth:`run` does), and
            it replaces a corrupt sample until a good one arrives. Default: the cueing algorithm
            at rest at neutral, level flight as the replacement.

        Perception re-settles on the next sample in either case.

        Raises
        ------
        ConfigError
            If ``first_input`` is not 6 finite numbers.
        """
        cueing = self.cueing
        if first_input is None:
            cueing.reset()
            self._last_input = self._level_flight()
        else:
            x = vector(first_input, 6, "pipeline reset: first_input (fx, fy, fz m/s^2, p, q, r rad/s)")
            cueing.reset(self.scaling(cueing_input(x[None, :3], x[None, 3:], self.g))[0])
            self._last_input = x.copy()
        if self._streamer is not None:
            if actuators is None:
                self._streamer.reset()
            else:
                self._streamer.reset(np.asarray(actuators, float))
        self._rates.reset()
        self._first = True
        self.nonfinite_inputs = 0

    def step(self, f: np.ndarray, w: np.ndarray) -> StepOutput:
        """One sample: aircraft specific force f (3,) m/s^2 and rates w (3,) rad/s.

        A sample with a non-finite value (a corrupt live packet) is replaced by the last good
        one and counted in ``nonfinite_inputs``, so no NaN enters a filter state.

        The cycle runs two compiled kernels around the cueing step
        (:func:`washout.kernels.perception.scaled_input` and ``sense_step``: no batch code on
        single rows, no temporaries); the reference code below inside ``washout.kernels.reference()``.
        """
        from .kernels import compiled
        from .kernels import perception as kper

        kp = self.__dict__.get("_kstep", False)
        if kp is False:
            kp = self._kstep = kper.StepPlan.build(self)
        if kp is not None and compiled():
            f = np.asarray(f, float)
            w = np.asarray(w, float)
            if f.shape != (3,) or w.shape != (3,):
                f, w = f.reshape(3), w.reshape(3)
            last = self._last_input
            u = np.empty(6)
            if kper.scaled_input(np.ascontiguousarray(f), np.ascontiguousarray(w), last, kp.tab, self.g, u):
                self.nonfinite_inputs += 1
            cs = self.cueing.step(u)
            actuators, pose, vel, acc, flags = self._drive(cs)
            pose, vel, acc = (
                np.ascontiguousarray(pose, float),
                np.ascontiguousarray(vel, float),
                np.ascontiguousarray(acc, float),
            )
            if self._first:
                us = np.empty(6)
                kper.head_motion(
                    pose.reshape(1, 6), vel.reshape(1, 6), acc.reshape(1, 6), self.g, us.reshape(1, 6)
                )
                self._ves_ac.reset(self._ves_ac.steady_state(last))
                self._ves_sim.reset(self._ves_sim.steady_state(us))
                self._first = False
            out = np.empty((2, 6))
            kper.sense_step(
                kp.meta,
                kp.coef,
                self._ves_ac._x,
                self._ves_sim._x,
                last,
                pose,
                vel,
                acc,
                self.g,
                kp.work,
                out,
            )
            return StepOutput(cs, actuators, pose, out[0], out[1], flags)
        x = np.concatenate([np.asarray(f, float).reshape(3), np.asarray(w, float).reshape(3)])
        if not np.all(np.isfinite(x)):
            self.nonfinite_inputs += 1
            x = self._last_input
        self._last_input = x
        f, w = x[:3], x[3:]
        u = self.scaling(cueing_input(f[None, :], w[None, :], self.g))[0]
        cs = self.cueing.step(u)
        actuators, pose, vel, acc, flags = self._drive(cs)
        f_sim = head_specific_force(pose[3:], acc[:3], self.g)
        w_sim = body_rates_from_euler_rates(pose[3:], vel[3:])
        ua = np.concatenate([f, w])
        us = np.concatenate([f_sim, w_sim])
        if self._first:
            self._ves_ac.reset(self._ves_ac.steady_state(ua))
            self._ves_sim.reset(self._ves_sim.steady_state(us))
            self._first = False
        return StepOutput(cs, actuators, pose, self._ves_ac.step(ua), self._ves_sim.step(us), flags)

    def _drive(self, cs: CabinState) -> tuple:
        """One sample through the platform streamer (if any): actuators, achieved pose, its
        velocity and acceleration (backward differences, as ``CabinTrajectory.from_poses(causal=True)``
        in :meth:`run`), and the streamer's flags; without a platform the commanded cabin state."""
        if self._streamer is None:
            return None, cs.pose, cs.vel, cs.acc, ""
        actuators, pose = self._streamer.step(cs.pose)
        pose = np.asarray(pose, float)
        vel, acc = self._rates.step(pose)
        return actuators, pose, vel, acc, str(getattr(self._streamer, "flags", ""))


def run_chain(trace: Trace, cueing: Cueing | str = "classical", **kwargs) -> ChainResult:
    """Batch-run ``trace`` through a new :class:`Pipeline` (keyword arguments as its)."""
    return Pipeline(trace.dt, cueing, **kwargs).run(trace)
