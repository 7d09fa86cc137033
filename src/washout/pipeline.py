"""The one place that wires the stages together, for both drivers.

    trace -> scaling -> cueing -> [platform: IK + safety + FK] -> perception -> metrics

``Pipeline.run(trace)`` is the batch driver (vectorised); ``Pipeline.step(f, w)`` the streaming
driver (one sample, for real time). Both use the same stage objects and agree to 1e-9. The
command line, the tuner and the real-time loop all go through here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .cueing import Cueing, cueing_input, make_cueing
from .evaluation import Metrics, evaluate
from .motion import CabinState, CabinTrajectory
from .perception.simulator import head_specific_force, simulator_motion
from .perception.vestibular import VestibularModel, telban_cardullo
from .platform.limits import PlatformLimits, default_limits
from .rotations import euler_rates_to_body
from .scaling import Scaling
from .trace import Trace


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


class Pipeline:
    """The motion-cueing chain.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    cueing : Cueing or str
        A cueing algorithm, or its name for :func:`washout.cueing.make_cueing`.
    scaling : Scaling, optional
        Default: the paper's scaling and limiting.
    vestibular : VestibularModel, optional
        Default: Telban & Cardullo.
    platform : Platform, optional
        A platform model (``washout.platform.get_platform``); without it the cabin is taken to
        follow the cueing output exactly.
    limits : PlatformLimits, optional
        Envelope for the metrics. Default: the platform's envelope, else the placeholder.
    params : path or dict, optional
        Passed to :func:`make_cueing` when ``cueing`` is a name.
    """

    def __init__(self, dt: float, cueing: Cueing | str = "classical", *, scaling: Scaling | None = None,
                 vestibular: VestibularModel | None = None, platform: Any = None,
                 limits: PlatformLimits | None = None, params: Any = None):
        self.dt = float(dt)
        self.cueing = make_cueing(cueing, self.dt, params=params) if isinstance(cueing, str) else cueing
        self.scaling = scaling if scaling is not None else Scaling()
        self.vestibular = vestibular if vestibular is not None else telban_cardullo()
        self.platform = platform
        if limits is None:
            limits = platform.envelope() if platform is not None else default_limits()
        self.limits = limits
        self._ves_ac = self.vestibular.stage(self.dt)
        self._ves_sim = self.vestibular.stage(self.dt)
        self._streamer = platform.streamer(self.dt) if platform is not None else None
        self._first = True
        self._prev_pose = None
        self._prev_vel = None
        self._last_input = np.concatenate([[0.0, 0.0, -self.cueing_g], np.zeros(3)])
        self.nonfinite_inputs = 0

    @property
    def cueing_g(self) -> float:
        return float(getattr(getattr(self.cueing, "config", None), "g", 9.81))

    # ------------------------------------------------------------------ batch
    def run(self, trace: Trace) -> ChainResult:
        """Push a whole trace through the chain (the cueing state starts from reset)."""
        if abs(trace.dt - self.dt) > 1e-9 * self.dt:
            trace = trace.resampled(1.0 / self.dt)
        self.cueing.reset()
        t = trace.t
        u = self.scaling(cueing_input(trace.f, trace.w))
        cabin = self.cueing.run(u, t)
        prun = None
        achieved = cabin
        if self.platform is not None:
            prun = self.platform.drive(t, cabin.pose)
            achieved = CabinTrajectory.from_poses(t, prun.achieved_pose, causal=True)
        f_sim, w_sim = simulator_motion(achieved)
        sensed_ac = self._sense(self._ves_ac, trace.f, trace.w)
        sensed_sim = self._sense(self._ves_sim, f_sim, w_sim)
        metrics = evaluate(t, sensed_ac, sensed_sim, achieved, self.limits, self.vestibular)
        return ChainResult(trace, u, cabin, achieved, prun, f_sim, w_sim, sensed_ac, sensed_sim, metrics)

    @staticmethod
    def _sense(stage, f, w) -> np.ndarray:
        """Batch vestibular run on the pipeline's own discretised stage, settled on the first
        sample (as :meth:`VestibularModel.sense`); the stage's streaming state is untouched."""
        U = np.hstack([f, w])
        return stage.run(U, stage.steady_state(U[0]))[0]

    # ------------------------------------------------------------------ streaming
    def reset(self) -> None:
        """Back to the start: cueing at rest, perception re-settles on the next sample."""
        self.cueing.reset()
        if self._streamer is not None:
            self._streamer.reset()
        self._first = True
        self._prev_pose = None
        self._prev_vel = None
        self._last_input = np.concatenate([[0.0, 0.0, -self.cueing_g], np.zeros(3)])
        self.nonfinite_inputs = 0

    def step(self, f: np.ndarray, w: np.ndarray) -> StepOutput:
        """One sample: aircraft specific force f (3,) m/s^2 and rates w (3,) rad/s.

        A sample with a non-finite value (a corrupt live packet) is replaced by the last good
        one and counted in ``nonfinite_inputs``, so no NaN enters a filter state.
        """
        x = np.concatenate([np.asarray(f, float).reshape(3), np.asarray(w, float).reshape(3)])
        if not np.all(np.isfinite(x)):
            self.nonfinite_inputs += 1
            x = self._last_input
        self._last_input = x
        f, w = x[:3], x[3:]
        u = self.scaling(cueing_input(f[None, :], w[None, :]))[0]
        cs = self.cueing.step(u)
        actuators = None
        if self._streamer is not None:
            actuators, pose = self._streamer.step(cs.pose)
            pose = np.asarray(pose, float)
            if self._prev_pose is None:
                vel = np.zeros(6)
                acc = np.zeros(6)
            else:
                vel = (pose - self._prev_pose) / self.dt
                acc = (vel - self._prev_vel) / self.dt
            self._prev_pose, self._prev_vel = pose, vel
        else:
            pose, vel, acc = cs.pose, cs.vel, cs.acc
        f_sim = head_specific_force(pose[3:], acc[:3])
        w_sim = euler_rates_to_body(pose[3:], vel[3:])
        ua = np.concatenate([f, w])
        us = np.concatenate([f_sim, w_sim])
        if self._first:
            self._ves_ac.reset(self._ves_ac.steady_state(ua))
            self._ves_sim.reset(self._ves_sim.steady_state(us))
            self._first = False
        return StepOutput(cs, actuators, pose, self._ves_ac.step(ua), self._ves_sim.step(us))


def run_chain(trace: Trace, cueing: Cueing | str = "classical", **kwargs) -> ChainResult:
    """Batch-run ``trace`` through a new :class:`Pipeline` (keyword arguments as its)."""
    return Pipeline(trace.dt, cueing, **kwargs).run(trace)
