"""Classical washout filter (Reid & Nahon structure), the baseline cueing algorithm.

Channels, per the reference sheet section 12:

- translational: third-order high-pass s^3 / ((s^2 + 2 zeta w s + w^2)(s + w_b)) on the scaled
  specific force (fz with gravity removed), integrated twice to cabin position; a sustained
  input washes back to neutral;
- tilt coordination: second-order low-pass of f_x and f_y, turned into a tilt angle
  (pitch = asin(f_x / g), roll = -asin(f_y / g)) that a rate- and acceleration-limited tracker
  follows (3 deg/s by default, below the canal threshold, so the tilt is not felt as rotation);
- rotational: second-order high-pass on the scaled body rates, integrated to cabin angles,
  through a short first-order smoothing lag so angular acceleration is a proper output.

The high-passed rates are used directly as Euler-angle rates (small cabin angles); what the
pilot then feels is computed exactly, without small angles, in :mod:`washout.perception`.

The filter starts at rest at the neutral pose.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..errors import ConfigError
from ..lti import DiscreteSS, LinearStage, block_diag_ss, derivative_chain, discretize
from ..motion import CabinState, CabinTrajectory
from ..units import DEG, G_MPS2

_TRIPLE = ("hp_omega", "hp_zeta", "hp_break", "rot_omega", "rot_zeta")


@dataclass(frozen=True)
class ClassicalConfig:
    """Parameters of the classical washout; frozen and validated.

    Attributes
    ----------
    hp_omega, hp_zeta, hp_break : tuple of 3 float
        Translational high-pass natural frequency (rad/s), damping, and third-order break
        frequency (rad/s) for x, y, z.
    tilt_omega, tilt_zeta : float
        Tilt-coordination low-pass natural frequency (rad/s) and damping.
    tilt_rate_limit : float
        Largest tilt rate, rad/s (default 3 deg/s).
    tilt_acc_limit : float
        Largest tilt acceleration, rad/s^2.
    tilt_max : float
        Largest tilt angle, rad.
    rot_omega, rot_zeta : tuple of 3 float
        Rotational high-pass natural frequency (rad/s) and damping for roll, pitch, yaw.
    rot_smoothing : float
        Time constant of the rotational smoothing lag, s.
    g : float
        Gravity, m/s^2.
    """

    hp_omega: tuple = (2.5, 2.5, 4.0)
    hp_zeta: tuple = (1.0, 1.0, 1.0)
    hp_break: tuple = (0.3, 0.3, 0.5)
    tilt_omega: float = 3.0
    tilt_zeta: float = 1.0
    tilt_rate_limit: float = 3.0 * DEG
    tilt_acc_limit: float = 10.0 * DEG
    tilt_max: float = 20.0 * DEG
    rot_omega: tuple = (1.0, 1.0, 1.0)
    rot_zeta: tuple = (1.0, 1.0, 1.0)
    rot_smoothing: float = 0.02
    g: float = G_MPS2

    def __post_init__(self):
        for name in _TRIPLE:
            v = getattr(self, name)
            try:
                v = tuple(float(x) for x in v)
            except TypeError:
                raise ConfigError(f"classical.{name} must be a list of 3 numbers, got {v!r}") from None
            if len(v) != 3 or not all(math.isfinite(x) and x > 0 for x in v):
                raise ConfigError(f"classical.{name} must be 3 positive numbers, got {v!r}")
            object.__setattr__(self, name, v)
        for f in fields(self):
            if f.name in _TRIPLE:
                continue
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ConfigError(f"classical.{f.name} must be a positive number, got {v!r}")
        if self.tilt_max >= math.pi / 2:
            raise ConfigError(f"classical.tilt_max must be below 90 deg, got {self.tilt_max / DEG:.1f} deg")

    @classmethod
    def from_dict(cls, d: dict) -> ClassicalConfig:
        """From a mapping (e.g. a TOML table); unknown keys are errors."""
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ConfigError(f"unknown classical-washout key(s) {sorted(unknown)}; allowed: {sorted(names)}")
        return cls(**d)

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class ClassicalState:
    """Explicit state: the linear filters' state and the tilt tracker (angle, rate) for roll, pitch."""

    x: np.ndarray
    tilt: tuple
    tilt_rate: tuple


def _design(cfg: ClassicalConfig, dt: float) -> DiscreteSS:
    """Discrete linear part: inputs (ux, uy, uz, p, q, r); outputs
    [pos, vel, acc] x 3, tilt low-pass (fx, fy), [angle, rate, acc] x 3 (20 outputs)."""
    parts = []
    for i in range(3):
        w, z, wb = cfg.hp_omega[i], cfg.hp_zeta[i], cfg.hp_break[i]
        den = np.polymul([1.0, 2 * z * w, w * w], [1.0, wb])
        parts.append(discretize(derivative_chain(den, (1, 2, 3)), dt))
    w, z = cfg.tilt_omega, cfg.tilt_zeta
    for _ in range(2):
        parts.append(discretize(derivative_chain([1.0, 2 * z * w, w * w], (0,), gain=w * w), dt))
    for i in range(3):
        w, z = cfg.rot_omega[i], cfg.rot_zeta[i]
        den = np.polymul([1.0, 2 * z * w, w * w], [cfg.rot_smoothing, 1.0])
        parts.append(discretize(derivative_chain(den, (1, 2, 3), gain=1.0 / cfg.rot_smoothing), dt))
    sys = block_diag_ss(parts)
    # the 8 block inputs are (ux, uy, uz, ux, uy, p, q, r): map them from the 6 cueing inputs
    M = np.zeros((8, 6))
    for r, c in enumerate((0, 1, 2, 0, 1, 3, 4, 5)):
        M[r, c] = 1.0
    return DiscreteSS(sys.A, sys.B @ M, sys.C, sys.D @ M, dt)


class ClassicalWashout:
    """Classical washout filter.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    config : ClassicalConfig, optional
        Parameters (defaults documented on :class:`ClassicalConfig`).

    Examples
    --------
    >>> cw = ClassicalWashout(0.01)
    >>> s = cw.step(np.array([1.0, 0, 0, 0, 0, 0]))   # one sample of 1 m/s^2 surge
    """

    name = "classical"

    def __init__(self, dt: float, config: ClassicalConfig | None = None):
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigError(f"sample interval must be positive, got {dt!r}")
        self.dt = float(dt)
        self.config = config or ClassicalConfig()
        self._lin = LinearStage(_design(self.config, self.dt))
        self._tilt = [0.0, 0.0]  # roll, pitch
        self._rate = [0.0, 0.0]

    # ------------------------------------------------------------- state
    def reset(self) -> None:
        self._lin.reset()
        self._tilt = [0.0, 0.0]
        self._rate = [0.0, 0.0]

    @property
    def state(self) -> ClassicalState:
        return ClassicalState(self._lin.state, tuple(self._tilt), tuple(self._rate))

    def with_state(self, state: ClassicalState) -> ClassicalWashout:
        new = object.__new__(ClassicalWashout)
        new.dt, new.config = self.dt, self.config
        new._lin = self._lin.with_state(state.x)
        new._tilt = list(state.tilt)
        new._rate = list(state.tilt_rate)
        return new

    def params(self) -> dict:
        return {"algorithm": self.name, **self.config.to_dict()}

    # ------------------------------------------------------------- tilt tracker
    def _tilt_commands(self, lp_fx, lp_fy):
        cfg = self.config
        smax = math.sin(cfg.tilt_max)
        pitch = np.arcsin(np.clip(np.asarray(lp_fx) / cfg.g, -smax, smax))
        roll = -np.arcsin(np.clip(np.asarray(lp_fy) / cfg.g, -smax, smax))
        return roll, pitch

    @staticmethod
    def _track(cmd: list, th: float, v: float, rmax: float, amax: float, dt: float):
        """Rate- and acceleration-limited tracking of ``cmd`` (pure Python floats, in place)."""
        n = len(cmd)
        out_th = [0.0] * n
        out_v = [0.0] * n
        out_a = [0.0] * n
        adt = amax * dt
        two_a = 2.0 * amax
        sqrt = math.sqrt
        for k in range(n):
            e = cmd[k] - th
            ae = e if e >= 0 else -e
            vd = min(rmax, sqrt(two_a * ae), ae / dt)
            if e < 0:
                vd = -vd
            dv = vd - v
            if dv > adt:
                dv = adt
            elif dv < -adt:
                dv = -adt
            v = v + dv
            th = th + v * dt
            out_th[k] = th
            out_v[k] = v
            out_a[k] = dv / dt
        return out_th, out_v, out_a, th, v

    # ------------------------------------------------------------- forms
    def step(self, u: np.ndarray) -> CabinState:
        """One sample of scaled cueing input u (6,) -> cabin state."""
        y = self._lin.step(np.asarray(u, float))
        return self._assemble(y[None, :], *self._tilt_step(y[9], y[10]))[0]

    def _tilt_step(self, lpx, lpy):
        cfg = self.config
        roll_cmd, pitch_cmd = self._tilt_commands(lpx, lpy)
        res = []
        for j, cmd in enumerate((float(roll_cmd), float(pitch_cmd))):
            th, v, a, self._tilt[j], self._rate[j] = self._track(
                [cmd], self._tilt[j], self._rate[j], cfg.tilt_rate_limit, cfg.tilt_acc_limit, self.dt)
            res.append((np.array(th), np.array(v), np.array(a)))
        return res

    def run(self, U: np.ndarray, t: np.ndarray | None = None) -> CabinTrajectory:
        """Whole trace: U (n, 6) scaled cueing input -> CabinTrajectory (state is advanced)."""
        U = np.asarray(U, float)
        Y, xend = self._lin.run(U)
        self._lin.reset(xend)
        cfg = self.config
        roll_cmd, pitch_cmd = self._tilt_commands(Y[:, 9], Y[:, 10])
        res = []
        for j, cmd in enumerate((roll_cmd, pitch_cmd)):
            th, v, a, self._tilt[j], self._rate[j] = self._track(
                cmd.tolist(), self._tilt[j], self._rate[j], cfg.tilt_rate_limit, cfg.tilt_acc_limit, self.dt)
            res.append((np.array(th), np.array(v), np.array(a)))
        pose, vel, acc = self._assemble_arrays(Y, res)
        if t is None:
            t = self.dt * np.arange(U.shape[0])
        return CabinTrajectory(np.asarray(t, float), pose, vel, acc)

    def _assemble_arrays(self, Y, tilt):
        n = Y.shape[0]
        pose = np.empty((n, 6))
        vel = np.empty((n, 6))
        acc = np.empty((n, 6))
        for i in range(3):
            pose[:, i], vel[:, i], acc[:, i] = Y[:, 3 * i], Y[:, 3 * i + 1], Y[:, 3 * i + 2]
            pose[:, 3 + i], vel[:, 3 + i], acc[:, 3 + i] = Y[:, 11 + 3 * i], Y[:, 12 + 3 * i], Y[:, 13 + 3 * i]
        for j in range(2):  # roll (dof 3), pitch (dof 4)
            th, v, a = tilt[j]
            pose[:, 3 + j] += th
            vel[:, 3 + j] += v
            acc[:, 3 + j] += a
        return pose, vel, acc

    def _assemble(self, Y, *tilt):
        pose, vel, acc = self._assemble_arrays(Y, tilt)
        return [CabinState(pose[0], vel[0], acc[0])]
