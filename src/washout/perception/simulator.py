"""What the simulator pilot's head experiences, from the cabin trajectory (no small angles).

f_sim = R^T (a_head - g_lab) with R the cabin orientation (body to lab), a_head the lab-frame
acceleration of the head point and g_lab = (0, 0, g) (lab z down). The angular velocity is the
cabin's body rate from its Euler angles and their rates (reference sheet, section 2).
"""
from __future__ import annotations

import numpy as np

from ..motion import CabinTrajectory
from ..rotations import euler_rates_to_body, euler_to_matrix
from ..units import G_MPS2


def head_specific_force(euler: np.ndarray, acc_lab: np.ndarray, g: float = G_MPS2) -> np.ndarray:
    """Specific force at the head in cabin body axes.

    Parameters
    ----------
    euler : ndarray, shape (..., 3)
        Cabin roll, pitch, yaw, rad.
    acc_lab : ndarray, shape (..., 3)
        Lab-frame acceleration of the head point, m/s^2.
    g : float
        Gravity, m/s^2.

    Returns
    -------
    ndarray, shape (..., 3)
        f = R^T (a - (0, 0, g)), m/s^2.
    """
    R = euler_to_matrix(euler)
    v = np.asarray(acc_lab, float) - np.array([0.0, 0.0, g])
    return np.einsum("...ji,...j->...i", R, v)


def simulator_motion(traj: CabinTrajectory, g: float = G_MPS2) -> tuple[np.ndarray, np.ndarray]:
    """Specific force (n, 3) in m/s^2 and body angular velocity (n, 3) in rad/s at the head."""
    f = head_specific_force(traj.euler, traj.acc[:, :3], g)
    w = euler_rates_to_body(traj.euler, traj.vel[:, 3:])
    return f, w
