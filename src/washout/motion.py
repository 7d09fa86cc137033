"""Cabin motion: one sample (:class:`CabinState`) and a trajectory (:class:`CabinTrajectory`).

The cabin pose is the pose of the simulator pilot's head reference frame in the lab frame
(fixed to the floor, centred on the cabin's neutral pose, x forward, y right, z down):
position (x, y, z) in m and Z-Y-X Euler angles (roll, pitch, yaw) in rad, with their first
and second time derivatives.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DOF_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")
DOF_UNITS = ("m", "m", "m", "rad", "rad", "rad")


@dataclass(frozen=True)
class CabinState:
    """Cabin pose, velocity and acceleration at one instant; each an array of shape (6,).

    Order: x, y, z (m), roll, pitch, yaw (rad); velocities in m/s and rad/s (Euler-angle
    rates), accelerations in m/s^2 and rad/s^2.
    """

    pose: np.ndarray
    vel: np.ndarray
    acc: np.ndarray


@dataclass(frozen=True, eq=False)
class CabinTrajectory:
    """Cabin motion over time.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time, s.
    pose : ndarray, shape (n, 6)
        x, y, z (m), roll, pitch, yaw (rad).
    vel : ndarray, shape (n, 6)
        Time derivative of ``pose``.
    acc : ndarray, shape (n, 6)
        Second time derivative of ``pose``.
    """

    t: np.ndarray
    pose: np.ndarray
    vel: np.ndarray
    acc: np.ndarray

    @property
    def n(self) -> int:
        return self.t.size

    @property
    def position(self) -> np.ndarray:
        """(n, 3) position of the head point in the lab, m."""
        return self.pose[:, :3]

    @property
    def euler(self) -> np.ndarray:
        """(n, 3) roll, pitch, yaw, rad."""
        return self.pose[:, 3:]

    def state(self, k: int) -> CabinState:
        return CabinState(self.pose[k].copy(), self.vel[k].copy(), self.acc[k].copy())

    @classmethod
    def from_states(cls, t: np.ndarray, states: list[CabinState]) -> CabinTrajectory:
        return cls(np.asarray(t, float), np.array([s.pose for s in states]),
                   np.array([s.vel for s in states]), np.array([s.acc for s in states]))

    @classmethod
    def from_poses(cls, t: np.ndarray, pose: np.ndarray, causal: bool = True) -> CabinTrajectory:
        """Build a trajectory from sampled poses, differentiating numerically.

        Parameters
        ----------
        t : ndarray, shape (n,)
        pose : ndarray, shape (n, 6)
        causal : bool
            Backward differences (v[k] = (p[k] - p[k-1]) / dt, the same for acceleration, at
            rest before the first sample), which a streaming loop reproduces sample by sample;
            otherwise second-order central differences.
        """
        t = np.asarray(t, float)
        pose = np.asarray(pose, float)
        if causal:
            dt = float(t[1] - t[0])
            vel = np.diff(pose, axis=0, prepend=pose[:1]) / dt
            acc = np.diff(vel, axis=0, prepend=np.zeros((1, pose.shape[1]))) / dt
            return cls(t, pose, vel, acc)
        edge = 2 if t.size > 2 else 1
        vel = np.gradient(pose, t, axis=0, edge_order=edge)
        acc = np.gradient(vel, t, axis=0, edge_order=edge)
        return cls(t, pose, vel, acc)

    def columns(self) -> dict[str, np.ndarray]:
        """Named columns with units, as written to ``platform.csv``."""
        out = {"time_s": self.t}
        units_v = ("mps", "mps", "mps", "radps", "radps", "radps")
        units_a = ("mps2", "mps2", "mps2", "radps2", "radps2", "radps2")
        for j, (name, unit) in enumerate(zip(DOF_NAMES, DOF_UNITS)):
            out[f"{name}_{unit}"] = self.pose[:, j]
        for j, (name, unit) in enumerate(zip(DOF_NAMES, units_v)):
            out[f"v{name}_{unit}"] = self.vel[:, j]
        for j, (name, unit) in enumerate(zip(DOF_NAMES, units_a)):
            out[f"a{name}_{unit}"] = self.acc[:, j]
        return out
