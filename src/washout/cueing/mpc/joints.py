"""Joint-space constraints of the model-predictive cueing, linearised about the current configuration.

With ``joint_constraints = true`` (and a platform) every MPC sample bounds each DoF's velocity
and acceleration so that the platform's actuators stay inside their speed and acceleration
limits (``platform.limits``, the limits its safety filter enforces), to first order about the
configuration the cabin is in:

    q' = J v,        q'' = J a + c,        J = dq / dpose,   c = (d^2 q / dpose^2)[v, v]

J (6 x 6, actuators per pose coordinate: x y z in m, roll pitch yaw in rad) and the
velocity-product term c come from the platform's inverse kinematics (the public
``inverse(pose)`` of :class:`washout.platform.protocol.Platform`) by central differences at the
current pose and along the current velocity: 15 poses in one batch call, about 0.1 ms.

The four channels keep their own small QPs, so the coupled bound |sum_j J_ij v_j| <= qd_i is
imposed through the sufficient, separable one sum_j |J_ij| b_j <= qd_i with per-DoF bounds b_j
handed to each channel. The bounds follow demand: b_j is proportional to what the DoF used or
planned last (the peak of its last accepted plan over the horizon, or its current speed), at
least ``FLOOR`` of its envelope limit, scaled by the largest common factor the actuators allow,
and never above the envelope limit. A DoF that needs more gets it at the next MPC sample when
there is room (the factor is then above one), so the allocation grows to where the actuators
are the limit, and no actuator is ever asked for more than ``1 - joint_margin`` of its limit by
the linearised model. The acceleration bound is the same with c taken off each actuator's limit.

Joint positions are not re-imposed: the combined-motion envelope the MPC already keeps to
(``platform.envelope()``, :mod:`washout.platform.workspace`) is a box of poses every one of
which is reachable within the joint ranges less their margin.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import ConfigError

#: smallest bound a DoF is given, as a fraction of its envelope limit
FLOOR = 0.05
#: pose step of the central differences (m and rad)
H_POSE = 1e-4
#: time step along the current velocity for the velocity-product term, s
H_TIME = 0.02


def linearise_many(
    platform: Any, poses: np.ndarray, vels: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Actuator Jacobians and velocity-product terms at many poses, in one inverse-kinematics call.

    Parameters
    ----------
    platform : Platform
        Provides ``inverse(pose) -> (q, status)`` for poses (n, 6).
    poses, vels : ndarray, shape (m, 6)
        Cabin poses (m, rad) and their rates (m/s, rad/s).

    Returns
    -------
    J : ndarray, shape (m, 6, 6)
        dq/dpose by central differences (step ``H_POSE``).
    c : ndarray, shape (m, 6)
        (d^2 q / dpose^2)[v, v] by the second difference along the rate (step ``H_TIME``).
    ok : ndarray of bool, shape (m,)
        False where the inverse kinematics has no solution near the pose (J, c then zero).
    """
    h, tau = H_POSE, H_TIME
    m = poses.shape[0]
    P = np.repeat(poses[:, None, :], 15, axis=1)
    for j in range(6):
        P[:, 1 + j, j] += h
        P[:, 7 + j, j] -= h
    P[:, 13] += vels * tau
    P[:, 14] -= vels * tau
    q, status = platform.inverse(P.reshape(-1, 6))
    q = np.asarray(q, float).reshape(m, 15, -1)
    ok = np.all(np.asarray(status).reshape(m, 15) == 0, axis=1) & np.all(np.isfinite(q), axis=(1, 2))
    q = np.where(ok[:, None, None], q, 0.0)
    J = np.transpose(q[:, 1:7] - q[:, 7:13], (0, 2, 1)) / (2.0 * h)
    c = (q[:, 13] + q[:, 14] - 2.0 * q[:, 0]) / (tau * tau)
    return J, c, ok


class JointLimiter:
    """Per-DoF velocity and acceleration bounds from the actuator limits (module docstring).

    Parameters
    ----------
    platform : Platform
        Provides ``inverse(pose) -> (q, status)`` and ``limits`` (``vel``, ``acc``: actuator
        speed and acceleration limits).
    vel_max, acc_max : ndarray, shape (6,)
        The envelope's per-DoF bounds the MPC already uses (after its margin).
    joint_margin : float
        Fraction of each actuator limit kept free for what the linearisation leaves out.
    """

    @staticmethod
    def applies(platform: Any) -> bool:
        """Whether ``platform`` has what the joint-space constraints need (inverse kinematics
        and actuator speed and acceleration limits); without it they are off."""
        lim = getattr(platform, "limits", None)
        return hasattr(platform, "inverse") and hasattr(lim, "vel") and hasattr(lim, "acc")

    def __init__(self, platform: Any, vel_max: np.ndarray, acc_max: np.ndarray, joint_margin: float):
        lim: Any = getattr(platform, "limits", None)
        if not self.applies(platform):
            raise ConfigError(
                "mpc.joint_constraints needs a platform with inverse kinematics and actuator "
                "limits (--platform irb7600 or hexapod)"
            )
        self.platform = platform
        self.qd = np.asarray(lim.vel, dtype=np.float64) * (1.0 - joint_margin)
        self.qdd = np.asarray(lim.acc, dtype=np.float64) * (1.0 - joint_margin)
        self.V = np.asarray(vel_max, dtype=np.float64)
        self.A = np.asarray(acc_max, dtype=np.float64)
        #: bounds handed out last (for diagnostics), and how often the IK failed
        self.last: tuple[np.ndarray, np.ndarray] = (self.V.copy(), self.A.copy())
        self.ik_failures = 0

    def linearise(self, pose: np.ndarray, vel: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """J = dq/dpose (6, 6) and the velocity-product term c (6,) at ``pose`` moving at ``vel``;
        None where the inverse kinematics has no solution near the pose."""
        J, c, ok = linearise_many(self.platform, np.asarray(pose, float)[None], np.asarray(vel, float)[None])
        return (J[0], c[0]) if ok[0] else None

    def bounds(
        self, pose: np.ndarray, vel: np.ndarray, demand_v: np.ndarray, demand_a: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per-DoF velocity and acceleration bounds (6,) each for the next plan.

        ``demand_v``, ``demand_a``: what each DoF used or planned last (absolute values)."""
        lin = self.linearise(pose, vel)
        if lin is None:
            # no Jacobian: the bounds that hold whatever the configuration's coupling, from the
            # last ones handed out, halved (the next MPC sample tries again)
            self.ik_failures += 1
            v, a = self.last
            self.last = (0.5 * v, 0.5 * a)
            return self.last
        J, c = lin
        Jabs = np.abs(J)
        dv = np.maximum(np.abs(demand_v), FLOOR * self.V)
        da = np.maximum(np.abs(demand_a), FLOOR * self.A)
        use_v = Jabs @ dv
        use_a = Jabs @ da
        room_a = np.maximum(self.qdd - np.abs(c), 0.0)
        with np.errstate(divide="ignore"):
            s_v = float(np.min(np.where(use_v > 0, self.qd / use_v, np.inf)))
            s_a = float(np.min(np.where(use_a > 0, room_a / use_a, np.inf)))
        vmax = np.minimum(self.V, s_v * dv)
        amax = np.maximum(np.minimum(self.A, s_a * da), 1e-3 * self.A)
        self.last = (vmax, amax)
        return vmax, amax
