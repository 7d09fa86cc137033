"""Model-predictive motion cueing (MPC): the platform's limits as hard constraints, the
simulator pilot's vestibular models in the prediction.

Formulation (per channel, :mod:`washout.cueing.mpc.model`). The channels are those of the
optimal washout filter: surge/pitch, sway/roll, heave, yaw. At every MPC sample (``rate_hz``,
default 25 Hz) the controller solves, over a horizon of ``horizon_s`` (default 2 s, N = 50
periods):

    minimise  sum_k  sum_axes w_sensed (e_k / threshold)^2                    sensed error
                   + w_pos (p_k / half range)^2 + w_vel (v_k / v_max)^2        washout to neutral
                   + w_acc (a_k / a_max)^2 + w_jerk (Delta a_k / a_max)^2      small, smooth inputs
                   + w_follow ((p_k - p_owf,k) / half range)^2
                   + w_follow_vel ((v_k - v_owf,k) / v_max)^2                 near the optimal filter
              + w_terminal (the position and velocity terms again at k = N)
    subject to  the prediction model (cabin double integrators per DoF, the tilt's gravity in
                the otolith input, the simulator pilot's otolith and canals);
                position, velocity, acceleration inside the platform envelope (shrunk by
                ``margin`` and by the largest excursion between MPC samples, a_max Ts^2 / 8, so
                the loop-rate motion is inside too);
                the tilt rate bound: the roll and pitch rates lie in
                [min(0, w_ac) - tilt_rate_limit, max(0, w_ac) + tilt_rate_limit], w_ac the scaled
                aircraft rate on that axis: the part of the cabin rotation that is not a cue of
                the aircraft's own rotation stays below the canal threshold (3 deg/s), and with
                no aircraft rotation |rate| <= 3 deg/s.

e_k is the simulator pilot's sensed motion less the aircraft pilot's (the reference);
p_owf,k, v_owf,k the motion the optimal washout filter run beside the MPC is predicted to make
(from its state, under the same input continuation as the reference). The follow terms (default
100 on every DoF, chosen on the training flights: docs/mpc.md) keep the MPC near the filter's
rate cues and tilt coordination, which threshold-weighted error alone gives away, and let it
depart from them where that lowers the sensed error, with the constraints the filter does not
have. Following, each loop sample of a fresh plan also takes the filter's own departure from
its foreseen mean acceleration over the MPC period (the plan holds one acceleration per period;
this carries the filter's shape within the period and what it did not foresee, such as a step
between MPC samples), capped per DoF at the margin's share of the acceleration bound and of
the speed change one period allows, so that the constraints still hold (not with the worker
thread, which plans from the state a period ends in and needs it exactly). The
reference over the horizon comes from the aircraft pilot's vestibular state and the scaled
cueing input: held from the current sample (``reference = "hold"``, the default), decaying
(``"decay"``, time constant ``decay_tau``), or with ``preview = true`` (offline only; CLI
``--preview``) the known future of the trace. ``params()["reference"]`` says which was used.

Decision variables are the DoF accelerations, held over each MPC period and move-blocked
(``blocking``; default 15 blocks over 50 periods), so the condensed QP has 30 variables in a
pair channel, 15 in heave and yaw. The QP is built once (Hessian, constraint matrix); each
solve only updates its linear term and row bounds and warm-starts from the previous active set.

Solver: DAQP (dual active-set, dense), chosen by measurement on this problem
(``python -m bench.bench_mpc --compare-solvers --duration 120``: 120 s of the library's JSBSim
flights at 100 Hz, 25 Hz MPC, horizon 2 s, per solve of one channel, warm-started where the
solver can; the 2-core machine was shared with other jobs at load 10-20, so the tails are noise):

=========  ==========  ============================  =========================================
solver     p50 (ms)    fallbacks in 12,000 solves    remarks
=========  ==========  ============================  =========================================
DAQP       0.015       0                             exact active-set solutions
OSQP       0.17        527 (time limit / max_iter)   eps 1e-5; pose differs from DAQP by 0.12 m
PIQP       0.35        0                             interior point, agrees with DAQP to 4e-5 m
Clarabel   8.2         213 (time limit)              interior point, no warm start (set up per solve)
=========  ==========  ============================  =========================================

DAQP is ten times faster than the next and returns exact solutions, so the plan check below
never has to reject a tolerance-sized constraint violation. OSQP, PIQP and Clarabel stay
selectable (``solver``), installed separately (``pip install osqp piqp clarabel``).

Each accepted plan is checked: the predicted cabin positions and velocities are recomputed
from the clipped solution and compared with the constraint rows (tolerance: half the margin).
When the solver fails (exit flag, iteration cap ``max_iter``, time budget), the plan check
fails, or (with a worker thread) the solve is late, the channel falls back to the shifted
previous plan (feasible by construction: the cabin followed it exactly), for at most
``shift_max_s``; after that to the optimal washout filter (:mod:`washout.cueing.optimal`,
run beside the MPC all along) whose pose a limit-respecting tracker follows (speed and
acceleration within the envelope, roll and pitch rate within the tilt-rate bound), so the
output stays continuous and inside the limits. The MPC resumes from wherever the cabin is at
the next successful solve. Every fallback period is counted (``stats``, ``params()``).

Rates: the motion between MPC samples is the exact double integral of the held acceleration,
given at the loop rate (100 Hz offline, 250 Hz live): position and velocity are continuous and
consistent with the acceleration at every loop sample.

Wall-clock time budget: the solver's own time limit is set to ``time_budget`` times the MPC
period. With ``enforce_time_budget`` (default false, so that offline runs are deterministic) a
solve over the budget is also treated as a failure. For the live loop use the worker thread:
:meth:`MpcCueing.start_worker`; then ``step()`` never solves, it uses the newest plan, and a
plan that is not ready at its MPC sample counts as late and falls back as above.

Reference gain: the reference is the aircraft pilot's sensation of ``reference_gain * u`` (u the
scaled cueing input; default 2 on fx and fy, 1.5 on fz: the default scaling shrinks them for
linear filters, while here the constraints keep the cabin inside). Joint-space constraints
(``joint_constraints``, default on where the platform has inverse kinematics): per-DoF velocity
and acceleration bounds from the actuator limits, linearised about the current configuration
each MPC sample (:mod:`washout.cueing.mpc.joints`), so the joint-space safety filter need not act.

Three forms (``step``, ``run``, ``state``/``with_state``) run the same code and agree to 1e-9;
``reset(u0)`` starts settled at the steady state of a constant input (INTERFACES item 2).
"""

from __future__ import annotations

import math
import threading
import time
from array import array
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import linalg

from ...errors import ConfigError
from ...motion import CabinState, CabinTrajectory
from ...perception.vestibular import get_model
from ...platform.limits import PlatformLimits, default_limits
from ...units import DEG, G_MPS2
from ...validation import integer, number, set_fields, vector
from .controller import ChannelController
from .joints import JointLimiter
from .model import CHANNELS, channel_model, reference_model
from .solvers import SOLVERS

__all__ = ["MPCConfig", "MpcCueing", "MpcStats", "MpcState", "make_mpc", "load_config", "with_preview"]

_VEC6 = (
    "w_sensed",
    "w_pos",
    "w_vel",
    "w_acc",
    "w_jerk",
    "w_int",
    "w_follow",
    "w_follow_vel",
    "reference_gain",
)


@dataclass(frozen=True)
class MPCConfig:
    """Parameters of the model-predictive cueing; frozen and validated (unknown keys refused).

    Attributes
    ----------
    rate_hz : float
        MPC rate, Hz (default 25). The MPC period is a whole number of loop samples: the
        nearest to 1 / rate_hz (reported in ``params()``).
    horizon_s : float
        Prediction horizon, s (default 2).
    blocking : tuple of int
        Move-blocking lengths in MPC periods, summing to the horizon; empty (default): 1, 1,
        1, 1, 2, 2, 2, 2, 4, 4, 4, 4, 8, 8, ... (15 blocks over 50 periods).
    reference : {'hold', 'decay'}
        How the reference input continues over the horizon without preview.
    decay_tau : 6 floats
        Time constants of the decaying reference per input axis (fx fy fz p q r), s; ``inf``
        holds that axis. Default: heave decays in 1 s, sway in 4 s, the rest is held (a held
        heave input makes the MPC first move away to gain room for an acceleration it expects
        to last, which anti-correlates the heave cue; a slowly decaying sway reference lowered
        the turbulence flight's error, and 4 s still washes a sustained side force out and
        tilt-coordinates it; docs/mpc.md).
    preview : bool
        Use the known future of the trace (offline runs; ``step`` then needs ``future``).
    vestibular : str
        Vestibular model of the prediction (``washout.perception.get_model``).
    w_sensed : 6 floats
        Weights of the sensed error in units of its threshold: fx fy fz p q r.
    w_pos, w_vel, w_acc, w_jerk : 6 floats each
        Weights per DoF (x y z roll pitch yaw) of position, velocity, acceleration and
        acceleration change, each in units of its envelope limit (half range, v_max, a_max).
        The roll and pitch position weights are the tilt penalty.
    w_int : 6 floats
        Weight per DoF of the time integral of the position (in half ranges times 1 s): the
        washout that leaves no steady offset under a sustained input (as the optimal washout
        filter's integral states). Zero (default for roll and pitch, whose sustained tilt is the
        cue) leaves the DoF without an integral state.
    w_follow, w_follow_vel : 6 floats each
        Weights per DoF of the cabin's position and velocity deviation from the motion the
        optimal washout filter run beside the MPC is predicted to make over the horizon (from
        its state and the same input continuation as the reference), in units of the half range
        and v_max. Zero leaves the MPC on its own; positive values keep the MPC near the filter's
        cues (its rate cues and tilt coordination) and let it depart where that lowers the
        sensed error, with the constraints the filter does not have (docs/mpc.md).
    w_terminal : float
        Extra weight of the position and velocity terms at the end of the horizon (washout).
    tilt_rate_limit : float
        Tilt rate bound, rad/s (default 3 deg/s).
    margin : float
        Fraction of the envelope kept free (default 0.05).
    solver : str
        QP back-end: daqp (default), osqp, piqp, clarabel.
    max_iter : int
        Iteration cap of the solver.
    time_budget : float
        Solver time limit as a fraction of the MPC period (default 0.5).
    enforce_time_budget : bool
        Treat a solve over the budget as a failure (wall-clock dependent; default false).
    shift_max_s : float
        Longest use of the shifted previous plan before the optimal-filter fallback, s (at
        most the horizon less one period).
    terminal_brake : bool
        Every plan ends in a state from which full braking stays inside the envelope
        (v_N + c p_N within c times the position bounds, c = sqrt(2 a_max / range) per DoF,
        a linear inner bound of v^2 / (2 a_max) <= distance to the bound). Then wherever a
        fallback takes over along a plan, full braking keeps the cabin inside (the rest of the
        plan is a path within the limits, and the tracker brakes at least as hard), so the
        fallback is never handed a state it cannot stop from.
    g : float
        Gravity in the tilt coupling, m/s^2.
    reference_gain : 6 floats
        The reference is the aircraft pilot's sensation of ``reference_gain * u`` (fx fy fz p q
        r), u the scaled cueing input the MPC receives. Default (2, 2, 1.5, 1, 1, 1): the
        default scaling halves fx and fz + g (linear 0.5) and shrinks fy (cubic, slope 0.2 at
        zero) so that linear filters stay inside the envelope; the MPC's constraints do that
        job, and its reference comes back toward what the aircraft pilot feels, which is what
        the error is measured against (docs/mpc.md).
    joint_constraints : bool
        With a platform: bound each DoF's velocity and acceleration so that the platform's
        actuators stay within their speed and acceleration limits, linearised about the current
        configuration (:mod:`washout.cueing.mpc.joints`). Default true; without a platform
        there are no actuators and it does nothing.
    joint_margin : float
        Fraction of each actuator limit kept free with ``joint_constraints`` (default 0.2).
    """

    rate_hz: float = 25.0
    horizon_s: float = 2.0
    blocking: tuple = ()
    reference: str = "decay"
    decay_tau: tuple = (math.inf, 4.0, 1.0, math.inf, math.inf, math.inf)
    preview: bool = False
    vestibular: str = "telban_cardullo"
    w_sensed: tuple = (1.0, 1.0, 1.0, 1.0, 1.0, 10.0)
    w_pos: tuple = (0.5, 0.5, 0.5, 0.02, 0.02, 0.2)
    w_vel: tuple = (0.05, 0.05, 0.05, 0.05, 0.05, 0.05)
    w_acc: tuple = (1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3)
    w_jerk: tuple = (1e-2, 1e-2, 1e-2, 1e-2, 1e-2, 1e-2)
    w_int: tuple = (0.05, 0.05, 0.05, 0.0, 0.0, 0.0)
    w_follow: tuple = (100.0, 100.0, 100.0, 100.0, 100.0, 100.0)
    w_follow_vel: tuple = (100.0, 100.0, 100.0, 100.0, 100.0, 100.0)
    w_terminal: float = 10.0
    reference_gain: tuple = (2.0, 2.0, 1.5, 1.0, 1.0, 1.0)
    tilt_rate_limit: float = 3.0 * DEG
    margin: float = 0.05
    solver: str = "daqp"
    max_iter: int = 500
    time_budget: float = 0.5
    enforce_time_budget: bool = False
    shift_max_s: float = 1.0
    terminal_brake: bool = True
    g: float = G_MPS2
    joint_constraints: bool = True
    joint_margin: float = 0.2

    def __post_init__(self):
        def num(name, **kw):  # > 0 (positive=True) or >= 0 (nonnegative=True), at most hi
            set_fields(self, **{name: number(getattr(self, name), f"mpc.{name}", **kw)})

        num("rate_hz", positive=True, hi=1000.0)
        num("horizon_s", positive=True, hi=20.0)
        try:
            tau = tuple(float(x) for x in self.decay_tau)
        except (TypeError, ValueError):
            raise ConfigError(
                f"mpc.decay_tau must be 6 time constants in s (inf: held), got {self.decay_tau!r}"
            ) from None
        if len(tau) != 6 or not all(x > 0 and not math.isnan(x) for x in tau):
            raise ConfigError(
                f"mpc.decay_tau must be 6 positive time constants in s (inf: held), got {self.decay_tau!r}"
            )
        set_fields(self, decay_tau=tau)
        num("w_terminal", nonnegative=True)
        num("tilt_rate_limit", positive=True, hi=1.0)
        num("margin", nonnegative=True, hi=0.5)
        num("time_budget", positive=True, hi=1.0)
        num("shift_max_s", nonnegative=True)
        num("g", positive=True)
        num("joint_margin", nonnegative=True, hi=0.9)
        for name in _VEC6:
            v = vector(
                getattr(self, name),
                6,
                f"mpc.{name} (fx fy fz p q r / x y z roll pitch yaw)",
                nonnegative=True,
            )
            set_fields(self, **{name: tuple(v.tolist())})
        if any(a <= 0 and j <= 0 for a, j in zip(self.w_acc, self.w_jerk)):
            raise ConfigError(
                "mpc.w_acc or mpc.w_jerk must be positive on every DoF (the QP must be strictly convex)"
            )
        try:
            b = tuple(int(x) for x in self.blocking)
        except (TypeError, ValueError):
            raise ConfigError(
                f"mpc.blocking must be a list of positive integers, got {self.blocking!r}"
            ) from None
        if any(x <= 0 for x in b) or any(isinstance(x, bool) or float(x) != int(x) for x in self.blocking):
            raise ConfigError(f"mpc.blocking must be a list of positive integers, got {self.blocking!r}")
        set_fields(self, blocking=b)
        if self.reference not in ("hold", "decay"):
            raise ConfigError(f"mpc.reference must be 'hold' or 'decay', got {self.reference!r}")
        for name in ("preview", "enforce_time_budget", "terminal_brake", "joint_constraints"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"mpc.{name} must be true or false, got {getattr(self, name)!r}")
        if not isinstance(self.vestibular, str):
            raise ConfigError(f"mpc.vestibular must be a model name, got {self.vestibular!r}")
        get_model(self.vestibular)
        if self.solver not in SOLVERS:
            raise ConfigError(f"mpc.solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        set_fields(self, max_iter=integer(self.max_iter, "mpc.max_iter", lo=1))

    @classmethod
    def from_dict(cls, d: Mapping, base: MPCConfig | None = None) -> MPCConfig:
        """Override ``base`` (default: the defaults) with a mapping; unknown keys are errors.
        ``tilt_rate_limit_degps`` may be given instead of ``tilt_rate_limit`` (rad/s)."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"mpc configuration must be a table, got {d!r}")
        d = dict(d)
        names = [f.name for f in fields(cls)]
        if "tilt_rate_limit_degps" in d:
            if "tilt_rate_limit" in d:
                raise ConfigError("mpc: give tilt_rate_limit (rad/s) or tilt_rate_limit_degps, not both")
            v = d.pop("tilt_rate_limit_degps")
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigError(f"mpc.tilt_rate_limit_degps must be a number, got {v!r}")
            d["tilt_rate_limit"] = float(v) * DEG
        unknown = set(d) - set(names)
        if unknown:
            raise ConfigError(
                f"unknown mpc key(s) {sorted(unknown)}; allowed: {names + ['tilt_rate_limit_degps']}"
            )
        return replace(base if base is not None else cls(), **d)

    def to_dict(self) -> dict:
        """Plain values (an infinite decay time constant as the string "inf", JSON-safe)."""
        out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}
        out["decay_tau"] = [x if math.isfinite(x) else "inf" for x in self.decay_tau]
        return out


def default_blocks(N: int) -> tuple:
    """1, 1, 1, 1, 2, 2, 2, 2, 4, 4, 4, 4, 8, ... cut to sum N."""
    out, total, L = [], 0, 1
    while total < N:
        b = min(L, N - total)
        out.append(b)
        total += b
        if len(out) % 4 == 0:
            L *= 2
    return tuple(out)


def load_config(path: str | Path, base: MPCConfig | None = None) -> MPCConfig:
    """Read an ``[mpc]`` table (or the same keys at top level) from a TOML file."""
    from ...io import read_config

    return read_config(path, "mpc", "MPC parameter file", lambda d: MPCConfig.from_dict(d, base))


def with_preview(params: str | Path | Mapping | None) -> dict:
    """The MPC parameters of ``params`` (None, mapping or TOML path) with ``preview = true``,
    as a mapping for :func:`make_mpc` (the CLI's ``--preview``)."""
    if params is None:
        d = {}
    elif isinstance(params, Mapping):
        d = dict(params.get("mpc", params))
    else:
        d = load_config(params).to_dict()
    d["preview"] = True
    return d


class MpcStats:
    """Counters of one MPC run (all cumulative since construction or :meth:`clear`).

    Attributes
    ----------
    solves : int
        QP solves (one per channel per MPC sample).
    failures : dict
        Rejected solves by reason: 'solver' (exit flag / iteration cap / solver time limit),
        'time' (over the wall-clock budget, when enforced), 'verify' (the plan check), 'late'
        (worker mode: no plan ready at its MPC sample).
    periods : dict
        Channel-periods by source of the motion: 'mpc', 'shifted' (previous plan), 'optimal'
        (the optimal-washout fallback through the tracker).
    solve_times_s : array of float
        Wall time of each solve, s.
    """

    def __init__(self):
        self.clear()

    def clear(self) -> None:
        self.solves = 0
        self.failures = {"solver": 0, "time": 0, "verify": 0, "late": 0}
        self.periods = {"mpc": 0, "shifted": 0, "optimal": 0}
        self.per_channel = {name: {"shifted": 0, "optimal": 0} for name in CHANNELS}
        self.solve_times_s = array("d")
        self.max_iterations = 0

    @property
    def fallbacks(self) -> int:
        """Channel-periods that did not come from a fresh solve."""
        return self.periods["shifted"] + self.periods["optimal"]

    def to_dict(self) -> dict:
        t = np.frombuffer(self.solve_times_s, dtype=float) if len(self.solve_times_s) else np.zeros(0)
        pct = (lambda q: float(np.percentile(t, q))) if t.size else (lambda q: None)
        return {
            "solves": self.solves,
            "failures": dict(self.failures),
            "periods": dict(self.periods),
            "fallbacks": self.fallbacks,
            "per_channel": {k: dict(v) for k, v in self.per_channel.items()},
            "max_iterations": self.max_iterations,
            "solve_time_s": {"p50": pct(50), "p99": pct(99), "max": float(t.max()) if t.size else None},
        }


@dataclass(frozen=True, eq=False)
class MpcState:
    """Explicit state of :class:`MpcCueing` (copies; immutable by convention).

    Attributes
    ----------
    channels : tuple
        Per channel: (x, u_prev, plan or None, plan_idx, shift_budget, peak_v, peak_a).
    xa : ndarray
        Aircraft pilot's vestibular state (all channels).
    sub : int
        Loop sample within the current MPC period.
    interval : tuple or None
        (pose, vel, acc (nsub, 6), next channel states) of the current period.
    owf : ndarray
        State of the optimal washout filter run beside the MPC.
    innovation : tuple or None
        With ``w_follow``, during a period: (the filter's foreseen mean acceleration (6,), the
        innovation's cap per DoF (6,; zero where the period's motion is not a fresh plan), the
        state correction the innovation has made so far, all channels' states in order).
    """

    channels: tuple
    xa: np.ndarray
    sub: int
    interval: Any
    owf: np.ndarray
    innovation: Any = None


_OWF_DESIGN = None


def _fallback_filter(dt: float):
    """The optimal washout filter (default design, cached across instances)."""
    global _OWF_DESIGN
    from ..optimal import OptimalWashout, design_owf

    if _OWF_DESIGN is None:
        _OWF_DESIGN = design_owf(reduce=False)
    return OptimalWashout.from_design(dt, _OWF_DESIGN, "full")


class MpcCueing:
    """Model-predictive motion cueing (see module docstring).

    Parameters
    ----------
    dt : float
        Loop sample interval, s.
    config : MPCConfig, optional
    limits : PlatformLimits, optional
        The envelope of the constraints (default: the placeholder ``default_limits()``).
    platform : Platform, optional
        For ``joint_constraints``: its inverse kinematics and actuator limits.
    owf : OptimalWashout, optional
        The optimal washout filter run beside the MPC (the fallback, and the motion that
        ``w_follow`` follows); default: the default design. :func:`make_mpc` passes the design
        sized for the platform.
    owf_source : str
        Which filter that is, in words (``params()["optimal_filter"]``).

    Examples
    --------
    >>> mpc = MpcCueing(0.01)
    >>> s = mpc.step(np.array([1.0, 0, 0, 0, 0, 0]))    # one sample of 1 m/s^2 surge
    """

    name = "mpc"

    def __init__(
        self,
        dt: float,
        config: MPCConfig | None = None,
        limits: PlatformLimits | None = None,
        platform: Any = None,
        owf: Any = None,
        owf_source: str = "the default design",
    ):
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"sample interval must be positive, got {dt!r}")
        self.dt = float(dt)
        self.config = cfg = config if config is not None else MPCConfig()
        self.limits = limits if limits is not None else default_limits()
        self.nsub = max(1, int(round(1.0 / (cfg.rate_hz * self.dt))))
        self.Ts = self.nsub * self.dt
        self.N = max(2, int(round(cfg.horizon_s / self.Ts)))
        if self.N > 400:
            raise ConfigError(f"mpc: horizon of {self.N} MPC periods is too long (at most 400)")
        blocks = cfg.blocking or default_blocks(self.N)
        if sum(blocks) != self.N:
            raise ConfigError(
                f"mpc.blocking must sum to the horizon in MPC periods ({self.N}), got "
                f"{list(blocks)} (sum {sum(blocks)})"
            )
        self.blocks = blocks
        self.vestibular = get_model(cfg.vestibular)
        self._build()
        self.platform = platform
        self._joints: JointLimiter | None = None
        if cfg.joint_constraints and JointLimiter.applies(platform):
            V, A = np.zeros(6), np.zeros(6)
            for ch in self.channels:
                V[list(ch.model.dofs)] = ch.vel_max
                A[list(ch.model.dofs)] = ch.acc_max
            self._joints = JointLimiter(platform, V, A, cfg.joint_margin)
        if owf is not None and getattr(owf, "dt", self.dt) != self.dt:
            raise ConfigError(f"mpc: the optimal washout filter runs at dt {owf.dt}, the MPC at {self.dt}")
        self._owf = owf if owf is not None else _fallback_filter(self.dt)
        self.owf_source = owf_source if owf is not None else "the default design"
        self._follows = any(ch.follows for ch in self.channels)
        # cap per DoF of the filter's own acceleration within an MPC period (the innovation,
        # below): small enough that the shrunk envelope's margins (acceleration, the speed
        # change over one period, the tilt-rate bound) still hold
        cap = np.zeros(6)
        m = cfg.margin
        for ch in self.channels:
            for j, d in enumerate(ch.model.dofs):
                c = min(ch.acc_max[j] / (1.0 - m), ch.vel_true[j] / self.Ts)
                if j in ch.rot_pair:
                    c = min(c, cfg.tilt_rate_limit / self.Ts)
                cap[d] = m * c
        self._cap = cap
        self._inno: Any = None
        # the innovation's state correction of all channels in one vector: its one-sample map and
        # where each DoF's position and velocity lie in it
        self._dx_slices, off = [], 0
        pos_i, vel_i = np.zeros(6, int), np.zeros(6, int)
        for ch in self.channels:
            self._dx_slices.append(slice(off, off + ch.model.nx))
            for j, d in enumerate(ch.model.dofs):
                pos_i[d], vel_i[d] = off + 2 * j, off + 2 * j + 1
            off += ch.model.nx
        self._dx_A = linalg.block_diag(*[ch.model.Ad_dt for ch in self.channels])
        self._dx_B = np.zeros((off, 6))
        for ch, sl in zip(self.channels, self._dx_slices):
            self._dx_B[sl][:, list(ch.model.dofs)] = ch.model.Bd_dt
        self._dx_pos, self._dx_vel = pos_i, vel_i
        self.stats = MpcStats()
        self._worker: _Worker | None = None
        self._interval: Any = None
        self._last_u: np.ndarray | None = None
        self.reset()

    def _build(self) -> None:
        cfg = self.config
        th = self.vestibular.thresholds
        self.channels = []
        refs = []
        for name in CHANNELS:
            ints = tuple(j for j, d in enumerate(CHANNELS[name][0]) if cfg.w_int[d] > 0)
            m = channel_model(name, self.vestibular, cfg.g, self.Ts, self.dt, ints)
            r = reference_model(name, self.vestibular, self.Ts, self.dt)
            self.channels.append(
                ChannelController(m, r, cfg, self.limits, th, self.N, self.blocks, self.nsub)
            )
            refs.append(r)
        self._xa_slices = []
        off = 0
        for r in refs:
            self._xa_slices.append(slice(off, off + r.nx))
            off += r.nx
        self._Aa = linalg.block_diag(*[r.Ad_dt for r in refs])
        Ba = np.zeros((off, 6))
        for ch, r, sl in zip(self.channels, refs, self._xa_slices):
            Ba[sl][:, list(ch.model.ref_inputs)] = r.Bd_dt
        self._g_ref = np.array(cfg.reference_gain, float)
        self._Ba = Ba * self._g_ref[None, :]  # the reference is the sensation of g_ref * u
        # decay profiles of the reference input
        k = np.arange(self.N, dtype=float)
        tau = np.array(cfg.decay_tau)
        self._decay_int = np.exp(-(k[:, None] + 0.5) * self.Ts / tau[None, :])
        self._decay_in = np.exp(-(k[:, None] + 1.0) * self.Ts / tau[None, :])

    # ------------------------------------------------------------------ protocol: state
    def reset(self, u0: np.ndarray | None = None) -> None:
        """At rest at neutral (no argument), or settled at the steady state of the constant scaled
        input ``u0`` (6,): aircraft reference settled, tilt at its sustained value, no motion.

        A running worker thread keeps running: its pending request and result belong to the old
        run and are dropped (a solve in flight finishes into the void), so ``reset`` never waits
        for the solver; the first MPC sample of the new run is then posted to it."""
        worker = getattr(self, "_worker", None)
        if worker is not None:
            worker.invalidate()
        self._xa = np.zeros(self._Aa.shape[0])
        if u0 is None:
            for ch in self.channels:
                ch.reset_state()
            self._owf.reset()
        else:
            u0 = self._check_u(u0)
            self._owf.reset(u0)
            self._xa = np.linalg.lstsq(np.eye(self._Aa.shape[0]) - self._Aa, self._Ba @ u0, rcond=None)[0]
            Uint, Uin = self._reference_inputs(u0, None, settle=True)
            follow = self._follow_targets(u0, None, settle=True)
            for i, (ch, sl) in enumerate(zip(self.channels, self._xa_slices)):
                cols = list(ch.model.ref_inputs)
                R = ch.reference(self._xa[sl], Uint[:, cols], Uin[:, cols])
                ch.settle(
                    u0 * self._g_ref,
                    R,
                    self.config,
                    self.vestibular.thresholds,
                    self.config.g,
                    None if follow is None else follow[i],
                )
        self._sub = 0
        self._period = 0
        self._inno = None
        self._last_u = None
        self._u0 = None if u0 is None else u0.copy()
        self._interval = None
        if worker is not None:
            self._post_first()

    @property
    def state(self) -> MpcState:
        chans = tuple(
            (
                ch.x.copy(),
                ch.u_prev.copy(),
                None if ch.plan is None else ch.plan.copy(),
                ch.plan_idx,
                ch.shift_budget,
                ch.peak_v.copy(),
                ch.peak_a.copy(),
            )
            for ch in self.channels
        )
        iv = None
        if self._interval is not None:
            pose, vel, acc, xs = self._interval
            iv = (pose.copy(), vel.copy(), acc.copy(), tuple(x.copy() for x in xs))
        inno = None
        if self._inno is not None:
            mean, caps, dx = self._inno
            inno = (mean.copy(), caps.copy(), dx.copy())
        return MpcState(chans, self._xa.copy(), self._sub, iv, self._owf.state, inno)

    def with_state(self, state: MpcState) -> MpcCueing:
        """A new MPC (own solvers and statistics) resumed from ``state``."""
        new = MpcCueing(
            self.dt,
            self.config,
            self.limits,
            self.platform,
            self._owf.with_state(state.owf),
            self.owf_source,
        )
        new._set_state(state)
        return new

    def _set_state(self, state: MpcState) -> None:
        for ch, (x, up, plan, idx, sb, pv, pa) in zip(self.channels, state.channels):
            ch.peak_v, ch.peak_a = pv.copy(), pa.copy()
            ch.x, ch.u_prev = x.copy(), up.copy()
            ch.plan = None if plan is None else plan.copy()
            ch.plan_idx, ch.shift_budget = idx, sb
        self._xa = state.xa.copy()
        self._sub = state.sub
        if state.interval is None:
            self._interval = None
        else:
            pose, vel, acc, xs = state.interval
            self._interval = (pose.copy(), vel.copy(), acc.copy(), tuple(x.copy() for x in xs))
        self._owf = self._owf.with_state(state.owf)
        if state.innovation is None:
            self._inno = None
        else:
            mean, caps, dx = state.innovation
            self._inno = (mean.copy(), caps.copy(), dx.copy())

    def reference_description(self) -> str:
        """Which reference the MPC uses, in words (also in ``params()``)."""
        cfg = self.config
        if cfg.preview:
            return "preview: the trace's known future over the horizon"
        axes = ("fx", "fy", "fz", "p", "q", "r")
        if cfg.reference == "hold" or all(math.isinf(t) for t in cfg.decay_tau):
            return "held from the current sample"
        held = [a for a, t in zip(axes, cfg.decay_tau) if math.isinf(t)]
        dec = [f"{a} ({t:g} s)" for a, t in zip(axes, cfg.decay_tau) if not math.isinf(t)]
        return (
            "decaying from the current sample: "
            + ", ".join(dec)
            + ("; held: " + " ".join(held) if held else "")
        )

    def params(self) -> dict:
        cfg = self.config
        return {
            "algorithm": self.name,
            "reference": "preview" if cfg.preview else cfg.reference,
            "reference_description": self.reference_description(),
            "solver": cfg.solver,
            "mpc_rate_hz": 1.0 / self.Ts,
            "mpc_period_s": self.Ts,
            "horizon_steps": self.N,
            "horizon_s": self.N * self.Ts,
            "blocking": list(self.blocks),
            "limits": self.limits.source,
            "joint_constraints": (
                "off"
                if self._joints is None
                else f"actuator speed and acceleration of {getattr(self.platform, 'name', 'the platform')}, "
                f"linearised (margin {cfg.joint_margin:g}; IK failures {self._joints.ik_failures})"
            ),
            "optimal_filter": (
                ("followed (w_follow) and fallback: " if self._follows else "fallback: ") + self.owf_source
            ),
            "config": cfg.to_dict(),
            "stats": self.stats.to_dict(),
        }

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def _check_u(u) -> np.ndarray:
        u = np.asarray(u, float).reshape(-1)
        if u.size != 6:
            raise ConfigError(f"mpc: a cueing input sample has 6 values (fx fy fz+g p q r), got {u.size}")
        if not np.all(np.isfinite(u)):
            raise ConfigError(f"mpc: non-finite cueing input {u.tolist()}")
        return u

    def _reference_inputs(self, u: np.ndarray, future: np.ndarray | None, settle: bool = False):
        """Per-period (interval) and per-sample-point reference inputs over the horizon, (N, 6) each.

        With preview, a missing future is the input held (``settle``: the settled start's
        constant input)."""
        cfg = self.config
        N, nsub = self.N, self.nsub
        if cfg.preview:
            seq = np.vstack([u[None, :], self._continuation(u, future, N * nsub, settle)]) * self._g_ref
            Uint = seq[: N * nsub].reshape(N, nsub, 6).mean(axis=1)
            Uin = seq[nsub : N * nsub + 1 : nsub]
            return Uint, Uin
        u = u * self._g_ref
        if cfg.reference == "decay":
            return u[None, :] * self._decay_int, u[None, :] * self._decay_in
        U = np.repeat(u[None, :], N, axis=0)
        return U, U

    def _continuation(
        self, u: np.ndarray, future: np.ndarray | None, n: int, settle: bool, hold: bool = False
    ) -> np.ndarray:
        """The cueing input over the next ``n`` loop samples as the reference continues it
        (held, decaying, or with preview the known future; as in :meth:`_reference_inputs`,
        ``settle`` holds a missing future), or with ``hold`` simply held, (n, 6)."""
        cfg = self.config
        if cfg.preview and not hold:
            if settle:
                future = None
            seq = future if future is not None and len(future) else u[None, :]
            seq = np.asarray(seq, float)[:n]
            if seq.shape[0] < n:
                seq = np.vstack([seq, np.repeat(seq[-1:], n - seq.shape[0], axis=0)])
            return seq
        if cfg.reference == "decay" and not hold:
            i = np.arange(1, n + 1, dtype=float)
            return u[None, :] * np.exp(-i[:, None] * self.dt / np.array(cfg.decay_tau)[None, :])
        return np.repeat(u[None, :], n, axis=0)

    def _owf_predict(
        self,
        u: np.ndarray,
        future: np.ndarray | None,
        n: int,
        settle: bool,
        hold: bool = False,
        x0: np.ndarray | None = None,
    ) -> np.ndarray:
        """The optimal washout filter's output (pose, vel, acc) over the next ``n`` loop samples
        under the reference's input continuation (``hold``: the input held), from its current
        state (or ``x0``), (n, 18). Reads the filter only (the worker thread calls it too)."""
        return self._owf.predict(self._continuation(u, future, n, settle, hold), x0)

    def _follow_targets(
        self,
        u: np.ndarray,
        future: np.ndarray | None,
        lead: int = 0,
        settle: bool = False,
        x0: np.ndarray | None = None,
    ) -> list | None:
        """Per channel, the optimal washout filter's predicted (position, velocity) of its DoF at
        the end of each MPC period of the horizon, (N 2 nd,); ``lead`` loop samples before the
        horizon starts (the worker plans the next MPC sample), from the filter's state ``x0``
        (default: its current state). None when nothing follows it."""
        if not self._follows:
            return None
        if self.config.preview and not settle:
            Y = self._owf_predict(u, future, lead + self.N * self.nsub, settle, x0=x0)
            idx = lead + self.nsub * np.arange(1, self.N + 1) - 1
            pose, vel = Y[idx, :6], Y[idx, 6:12]
        else:
            # held or decaying: the prediction is linear in the filter's state and the input
            Mx, Mu = self._follow_map(lead, settle)
            Z = (Mx @ (self._owf.state if x0 is None else x0) + Mu @ u).reshape(self.N, 12)
            pose, vel = Z[:, :6], Z[:, 6:]
        out = []
        for ch in self.channels:
            d = list(ch.model.dofs)
            yc = np.empty((self.N, 2 * ch.nd))
            yc[:, 0::2], yc[:, 1::2] = pose[:, d], vel[:, d]
            out.append(yc.reshape(-1))
        return out

    def _follow_map(self, lead: int, settle: bool) -> tuple[np.ndarray, np.ndarray]:
        """The maps (N 12, nx), (N 12, 6) from the filter's state and the input to its predicted
        pose and velocity at the end of each MPC period (``lead`` loop samples on; held input
        with ``settle``, else the reference's continuation): the filter's prediction is linear,
        so it is built once per (lead, settle) (:meth:`OptimalWashout.prediction_maps`), instead
        of a simulation of the whole horizon at every MPC sample (0.7 ms at 250 Hz)."""
        key = (lead, settle)
        maps = self.__dict__.setdefault("_follow_maps", {})
        if key not in maps:
            n = lead + self.N * self.nsub
            rows = lead + self.nsub * np.arange(1, self.N + 1) - 1
            profile = self._continuation(np.ones(6), None, n, settle)  # linear in u, per axis
            Mx, Mu = self._owf.prediction_maps(rows, profile)
            pv = np.r_[0:12]  # pose, then velocity
            maps[key] = (Mx[:, pv].reshape(-1, Mx.shape[2]), Mu[:, pv].reshape(-1, 6))
        return maps[key]

    def _follow_request(self, u: np.ndarray, lead: int, settle: bool = False):
        """What the worker thread needs to predict the followed motion itself (off the loop):
        the input, the lead in loop samples and the filter's state now; None without following."""
        if not self._follows:
            return None
        return (u.copy(), lead, settle, self._owf.state.copy())

    def _solve_all(self, xs, xa, Uint, Uin, u_prevs, follow=None):
        """Solve every channel's QP; returns per channel (plan or None, reason, solve time s,
        iterations, the acceleration bound of the solve (nd,))."""
        out = []
        t_joint = 0.0
        bounds = None
        if self._joints is not None:
            t0 = time.perf_counter()
            bounds = self._joint_bounds(xs, u_prevs)
            # the linearisation's time is shared out over the channels' solve times, so that a
            # sample's time (their sum) includes it
            t_joint = (time.perf_counter() - t0) / len(self.channels)
        for i, (ch, x, sl, up) in enumerate(zip(self.channels, xs, self._xa_slices, u_prevs)):
            cols = list(ch.model.ref_inputs)
            d = list(ch.model.dofs)
            yf = None if follow is None else follow[i]
            if bounds is None:
                res, plan, why = ch.solve(x, xa[sl], Uint[:, cols], Uin[:, cols], up, follow=yf)
            else:
                res, plan, why = ch.solve(
                    x, xa[sl], Uint[:, cols], Uin[:, cols], up, bounds[0][d], bounds[1][d], follow=yf
                )
            out.append(
                (
                    plan,
                    why,
                    res.time_s + t_joint,
                    res.iterations,
                    ch.amax_of(None if bounds is None else bounds[1][d]),
                )
            )
        return out

    def _joint_bounds(self, xs, u_prevs) -> tuple[np.ndarray, np.ndarray]:
        """Per-DoF velocity and acceleration bounds (6,) each from the actuator limits at the
        pose the channel states ``xs`` are in (:mod:`washout.cueing.mpc.joints`)."""
        pose, vel, dv, da = np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6)
        for ch, x, up in zip(self.channels, xs, u_prevs):
            d = list(ch.model.dofs)
            nd = ch.nd
            pose[d] = x[0 : 2 * nd : 2]
            vel[d] = x[1 : 2 * nd : 2]
            dv[d] = np.maximum(ch.peak_v, np.abs(vel[d]))
            da[d] = np.maximum(ch.peak_a, np.abs(up))
        assert self._joints is not None
        return self._joints.bounds(pose, vel, dv, da)

    def _record(self, results) -> None:
        st = self.stats
        for plan, why, t, it, _ in results:
            st.solves += 1
            st.solve_times_s.append(t)
            st.max_iterations = max(st.max_iterations, it)
            if plan is None:
                st.failures[why] += 1

    def _boundary(self, u: np.ndarray, future, owf_pose: np.ndarray, owf_acc: np.ndarray) -> None:
        """Start of an MPC period at input u: plan (or fall back) and lay out the period's motion."""
        self._last_u = u
        mean = None
        if self._follows and self._worker is None:
            # (not with the worker thread: it plans the next MPC sample from the state this
            # period ends in, which must then be known exactly when the request is posted.)
            # The filter's mean acceleration over this period as foreseen now (sample 0 is
            # known; the input held over the period, or with preview its known future): the
            # plan holds one acceleration per MPC period, and each loop sample of a fresh plan
            # adds the filter's own departure from that mean (its shape within the period and
            # what was not foreseen), capped (``_innovate``)
            pred = np.empty((self.nsub, 6))
            pred[0] = owf_acc
            if self.nsub > 1:
                pred[1:] = self._owf_predict(u, future, self.nsub - 1, False, hold=not self.config.preview)[
                    :, 12:18
                ]
            mean = pred.mean(axis=0)
            caps = np.zeros(6)
        if self._worker is not None:
            results = self._worker.take(self._period)
            if results is None:
                results = [(None, "late", 0.0, 0, None)] * len(self.channels)
                self.stats.failures["late"] += len(self.channels)
            else:
                self._record(results)
        else:
            Uint, Uin = self._reference_inputs(u, future)
            results = self._solve_all(
                [ch.x for ch in self.channels],
                self._xa,
                Uint,
                Uin,
                [ch.u_prev for ch in self.channels],
                self._follow_targets(u, future),
            )
            self._record(results)
        nsub = self.nsub
        pose = np.zeros((nsub, 6))
        vel = np.zeros((nsub, 6))
        acc = np.zeros((nsub, 6))
        xs = []
        for ch, (plan, _, _, _, amax) in zip(self.channels, results):
            a, src = ch.interval(plan, owf_pose[list(ch.model.dofs)])
            if mean is not None and src == "mpc":  # a fresh plan only (not a fallback's motion)
                d = list(ch.model.dofs)
                caps[d] = np.minimum(self._cap[d], self.config.margin * amax)
            self.stats.periods[src] += 1
            if src != "mpc":
                self.stats.per_channel[ch.name][src] += 1
            p, v, x_end = ch.model.interval(ch.x, a)
            d = list(ch.model.dofs)
            pose[:, d], vel[:, d], acc[:, d] = p, v, a
            ch.u_prev = a[-1].copy()
            xs.append(x_end)
        self._interval = (pose, vel, acc, tuple(xs))
        self._inno = None if mean is None else (mean, caps, np.zeros(self._dx_A.shape[0]))
        if self._worker is not None:
            # ask for the plan of the next MPC sample, from the state this period ends in
            self._post_next(u, xs, nsub, nsub)

    def _advance(self, u: np.ndarray) -> None:
        self._xa = self._Aa @ self._xa + self._Ba @ u
        self._sub += 1
        if self._sub == self.nsub:
            dx = self._inno[2] if self._inno is not None else None
            for ch, x, sl in zip(self.channels, self._interval[3], self._dx_slices):
                ch.x = x if dx is None else x + dx[sl]
            self._sub = 0
            self._period += 1

    # ------------------------------------------------------------------ protocol: forms
    def step(self, u: np.ndarray, future: np.ndarray | None = None) -> CabinState:
        """One loop sample of scaled cueing input u (6,) -> cabin state.

        Parameters
        ----------
        u : ndarray, shape (6,)
            fx, fy, fz + g (m/s^2), p, q, r (rad/s), after scaling.
        future : ndarray, shape (m, 6), optional
            With ``preview``: the samples after ``u`` (at least the horizon's worth is used).
        """
        u = self._check_u(u)
        if self.config.preview and future is None:
            raise ConfigError("mpc: preview needs the future of the trace; use run(U) or step(u, future=...)")
        return self._step(u, None if future is None else np.asarray(future, float).reshape(-1, 6))

    def _step(self, u: np.ndarray, future: np.ndarray | None) -> CabinState:
        o = self._owf.step(u)
        if self._sub == 0:
            self._boundary(u, future, o.pose, o.acc)
        pose, vel, acc, _ = self._interval
        j = self._sub
        if self._inno is None:
            out = CabinState(pose[j].copy(), vel[j].copy(), acc[j].copy())
        else:
            out = self._innovate(j, o.acc, pose[j], vel[j], acc[j])
        self._advance(u)
        return out

    def _innovate(self, j: int, owf_acc: np.ndarray, pose, vel, acc) -> CabinState:
        """Loop sample j of a followed period: the plan plus the filter's departure from its
        foreseen mean acceleration (capped per DoF), integrated exactly into the channels' state
        correction (the cabin state is the plan's plus that correction)."""
        mean, caps, dx = self._inno
        e = np.clip(owf_acc - mean, -caps, caps)
        P, V, A = pose + dx[self._dx_pos], vel + dx[self._dx_vel], acc + e
        dx[:] = self._dx_A @ dx + self._dx_B @ e
        if j == self.nsub - 1:
            for ch in self.channels:
                ch.u_prev = A[list(ch.model.dofs)]
        return CabinState(P, V, A)

    def run(self, U: np.ndarray, t: np.ndarray | None = None) -> CabinTrajectory:
        """Whole trace U (n, 6) -> CabinTrajectory: the same steps as :meth:`step` (with preview,
        each MPC sample sees the trace's future); the state is advanced."""
        U = np.asarray(U, float).reshape(-1, 6)
        if not np.all(np.isfinite(U)):
            bad = int(np.argwhere(~np.isfinite(U))[0, 0])
            raise ConfigError(f"mpc: non-finite cueing input at sample {bad}")
        n = U.shape[0]
        pose = np.empty((n, 6))
        vel = np.empty((n, 6))
        acc = np.empty((n, 6))
        L = self.N * self.nsub + 1
        preview = self.config.preview
        if self._follows:
            # the followed motion is predicted from the filter's state at each MPC sample and
            # its innovation enters every loop sample: the same steps as step()
            for k in range(n):
                s = self._step(U[k], U[k + 1 : k + L] if preview else None)
                pose[k], vel[k], acc[k] = s.pose, s.vel, s.acc
            if t is None:
                t = self.dt * np.arange(n)
            return CabinTrajectory(np.asarray(t, float), pose, vel, acc)
        owf = self._owf.run(U)
        for k in range(n):
            if self._sub == 0:
                self._boundary(U[k], U[k + 1 : k + L] if preview else None, owf.pose[k], owf.acc[k])
            P, V, A, _ = self._interval
            j = self._sub
            pose[k], vel[k], acc[k] = P[j], V[j], A[j]
            self._advance(U[k])
        if t is None:
            t = self.dt * np.arange(n)
        return CabinTrajectory(np.asarray(t, float), pose, vel, acc)

    # ------------------------------------------------------------------ worker (live)
    _period = 0

    def start_worker(self) -> None:
        """Solve on a background thread from now on: ``step()`` never solves; at each MPC sample it
        uses the plan the worker made for that sample, or falls back (counted as 'late')."""
        if self.config.preview:
            raise ConfigError(
                "mpc: preview needs the future of the trace; it cannot run with the live worker"
            )
        if self._worker is None:
            if self._follows:
                self._follow_map(self.nsub, False)  # the worker's map, built here (ms), not late
            self._worker = _Worker(self)
            if self._sub == 0 and self._interval is None:
                self._post_first()
            elif self._interval is not None and self._last_u is not None:
                # plan for the next MPC sample from where the current period ends (reference held
                # from the last input; the aircraft state is advanced to then the same way)
                u = self._last_u
                xs = list(self._interval[3])
                if self._inno is not None:
                    # the loop-rate departure stops here (the worker needs the period's end
                    # state exactly): the correction made so far carries on through the dynamics
                    _, caps, dx = self._inno
                    caps[:] = 0.0
                    dxe = np.linalg.matrix_power(self._dx_A, self.nsub - self._sub) @ dx
                    xs = [x + dxe[sl] for x, sl in zip(xs, self._dx_slices)]
                self._post_next(u, xs, self.nsub - self._sub, self.nsub - self._sub + 1)

    def _post_next(self, u: np.ndarray, xs, xa_steps: int, lead: int) -> None:
        """Post the plan of the next MPC sample to the worker: from the channel states ``xs`` the
        current period ends in, the aircraft state ``xa_steps`` loop samples on and the filter's
        prediction ``lead`` samples on (the reference held from the newest input ``u``)."""
        xa_next = self._xa.copy()
        for _ in range(xa_steps):
            xa_next = self._Aa @ xa_next + self._Ba @ u
        Uint, Uin = self._reference_inputs(u, None)
        assert self._worker is not None
        self._worker.post(
            self._period + 1,
            xs,
            xa_next,
            Uint,
            Uin,
            [ch.u_prev.copy() for ch in self.channels],
            self._follow_request(u, lead),
        )

    def _post_first(self) -> None:
        """Ask the worker for the first MPC sample, planned from the reset state (the settled
        start's input, else at rest), so that it is usually ready before the first step."""
        u = self._u0 if self._u0 is not None else np.zeros(6)
        Uint, Uin = self._reference_inputs(u, None, settle=True)
        assert self._worker is not None
        self._worker.post(
            self._period,
            [ch.x.copy() for ch in self.channels],
            self._xa.copy(),
            Uint,
            Uin,
            [ch.u_prev.copy() for ch in self.channels],
            self._follow_request(u, 0, settle=True),
        )

    @property
    def worker_running(self) -> bool:
        """Whether the background solver thread is running (:meth:`start_worker`)."""
        return self._worker is not None

    def stop_worker(self) -> None:
        """Stop the background thread (solves happen in ``step()`` again); waits for a solve
        in flight to finish (well under one MPC period)."""
        worker = getattr(self, "_worker", None)
        if worker is not None:
            worker.stop()
            self._worker = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop_worker()

    def __del__(self):
        try:
            self.stop_worker()
        except Exception:  # interpreter shutdown: nothing left to stop
            pass


class _Worker:
    """Background solver: one request slot, one result slot, newest wins; the loop never waits.

    Every request carries the generation it was posted in; :meth:`invalidate` (``reset``) starts
    a new generation and drops the pending request and result, so that a solve still in flight
    for the old run can never be taken by the new one."""

    def __init__(self, mpc: MpcCueing):
        self._mpc = mpc
        self._cv = threading.Condition()
        self._request: Any = None
        self._result: Any = None
        self._gen = 0
        self._busy = False
        self._stop = False
        self._thread = threading.Thread(target=self._loop, name="washout-mpc-solver", daemon=True)
        self._thread.start()

    def post(self, period: int, xs, xa, Uint, Uin, u_prevs, follow=None) -> None:
        with self._cv:
            self._request = (self._gen, period, [x.copy() for x in xs], xa, Uint, Uin, u_prevs, follow)
            self._cv.notify()

    def invalidate(self) -> None:
        """Drop the pending request and result (a new run starts); never waits."""
        with self._cv:
            self._gen += 1
            self._request = None
            self._result = None

    def take(self, period: int):
        """The results for MPC sample ``period`` of this generation if ready (else None); never
        blocks on a solve."""
        with self._cv:
            r = self._result
            if r is not None and r[0] == self._gen and r[1] == period:
                self._result = None
                return r[2]
            return None

    def wait_idle(self, timeout: float = 1.0) -> bool:
        """Block until the pending request (if any) is solved (tests and offline use only)."""
        t_end = time.monotonic() + timeout
        with self._cv:
            while self._request is not None or self._busy:
                left = t_end - time.monotonic()
                if left <= 0:
                    return False
                self._cv.wait(left)
        return True

    def _loop(self) -> None:
        while True:
            with self._cv:
                while self._request is None and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
                req, self._request = self._request, None
                self._busy = True
            gen, period, xs, xa, Uint, Uin, ups, freq = req
            follow = None
            if freq is not None:
                u, lead, settle, x0 = freq
                follow = self._mpc._follow_targets(u, None, lead, settle, x0)
            results = self._mpc._solve_all(xs, xa, Uint, Uin, ups, follow)
            with self._cv:
                if gen == self._gen:
                    self._result = (gen, period, results)
                self._busy = False
                self._cv.notify_all()

    def stop(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify_all()
        self._thread.join(timeout=2.0)


# ====================================================================== factory
def make_mpc(dt: float, params: str | Path | Mapping | None = None, *, platform: Any = None) -> MpcCueing:
    """The model-predictive cueing for :func:`washout.cueing.make_cueing`.

    Parameters
    ----------
    dt : float
        Loop sample interval, s.
    params : None, mapping or path
        Keys of :class:`MPCConfig` (optionally under ``mpc``), or a TOML file with an ``[mpc]``
        table.
    platform : Platform, optional
        The constraints use its ``envelope()``; without one the placeholder
        :func:`washout.platform.limits.default_limits`.
    """
    if params is None:
        cfg = MPCConfig()
    elif isinstance(params, Mapping):
        cfg = MPCConfig.from_dict(params.get("mpc", params))
    else:
        path = Path(params)
        if path.suffix.lower() != ".toml":
            raise ConfigError(f"{path}: MPC parameters must be a .toml file with an [mpc] table")
        cfg = load_config(path)
    limits = platform.envelope() if platform is not None else default_limits()
    if platform is not None and hasattr(platform, "fingerprint"):  # a platform that can be designed for
        # the optimal washout filter sized for this platform (what `washout run --platform NAME
        # --cueing optimal` runs): the fallback and the motion w_follow follows
        from ..optimal import make_optimal
        from ..platform_design import resolve_params

        design = resolve_params("optimal", None, platform)
        return MpcCueing(
            dt,
            cfg,
            limits,
            platform,
            make_optimal(dt, design),
            f"the optimal washout sized for {getattr(platform, 'name', 'the platform')} ({design})",
        )
    return MpcCueing(dt, cfg, limits, platform)
