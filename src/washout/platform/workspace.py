"""The real envelope of the cabin around neutral, from a platform's kinematics and limits.

For each DoF alone (the other five held at neutral), the reachable range is the largest
displacement from neutral, each way, along which

* the inverse kinematics has a solution (the branch continued from neutral, without a jump),
* every actuator stays inside its range less the safety margin, and
* the keep-out zones are clear at rest (robot: the cabin corners),

found on a fine ray from neutral and refined by bisection. The speed (acceleration) limit of a
DoF is the largest rate at which that DoF alone can move with no actuator beyond its speed
(acceleration) limit, ``min_i limit_i / |d act_i / d dof|``, taken as the worst case over the
central half of the DoF's range (the acceleration figure neglects the velocity-product terms,
exact at rest). The result is a :class:`washout.platform.limits.PlatformLimits`, which the
cueing algorithms and the metrics use as the platform limits.
"""
from __future__ import annotations

import numpy as np

from ..motion import DOF_NAMES
from ..units import DEG
from .base import IK_OK
from .limits import PlatformLimits

#: how far each DoF is searched (m for x y z, rad for roll pitch yaw)
SEARCH_CAP = (3.0, 3.0, 3.0, 175 * DEG, 85 * DEG, 175 * DEG)
#: samples on each search ray
RAY_SAMPLES = 351
#: bisection tolerance, m or rad
TOLERANCE = 1e-5
#: largest actuator change between neighbouring ray samples accepted as continuous, in
#: multiples of the largest change seen on the ray's first steps
JUMP_FACTOR = 20.0


def _ray(platform, j: int, sign: float, cap: float, n: int):
    s = np.linspace(0.0, cap, n)
    pose = np.zeros((n, 6))
    pose[:, j] = sign * s
    q, status = platform.inverse(pose)
    ok = (status == IK_OK) & platform.feasible(q)
    dq = np.max(np.abs(np.diff(q, axis=0)) / platform.limits.vel, axis=1)
    rate = max(float(np.max(dq[: max(3, n // 50)])), 1e-12) / (s[1] - s[0])
    jump = np.concatenate([[False], dq > JUMP_FACTOR * rate * (s[1] - s[0])])
    good = ok & ~jump
    bad = np.flatnonzero(~good)
    last = (int(bad[0]) - 1) if bad.size else n - 1
    return s, q, last, rate


def dof_range(platform, j: int, sign: float, cap: float | None = None, n: int = RAY_SAMPLES,
              tol: float = TOLERANCE) -> tuple[float, np.ndarray, np.ndarray]:
    """Reachable displacement of DoF ``j`` in direction ``sign`` from neutral.

    Returns
    -------
    bound : float
        Largest feasible displacement (>= 0), m or rad.
    s : ndarray, shape (k,)
        Feasible ray samples (displacements) up to ``bound``.
    q : ndarray, shape (k, 6)
        Actuators along them.
    """
    cap = SEARCH_CAP[j] if cap is None else cap
    s, q, last, rate = _ray(platform, j, sign, cap, n)
    if last <= 0:
        return 0.0, s[:1], q[:1]
    if last == n - 1:
        return float(s[-1]), s, q
    a, b = s[last], s[last + 1]
    qa = q[last]
    V = platform.limits.vel
    while b - a > tol:
        mid = 0.5 * (a + b)
        pose = np.zeros((1, 6))
        pose[0, j] = sign * mid
        qm, st = platform.inverse(pose, prev=qa)
        cont = np.max(np.abs(qm[0] - qa) / V) <= JUMP_FACTOR * rate * (mid - a) + 1e-12
        if st[0] == IK_OK and bool(platform.feasible(qm)[0]) and cont:
            a, qa = mid, qm[0]
        else:
            b = mid
    return float(a), s[: last + 1], q[: last + 1]


def compute_envelope(platform, source: str | None = None) -> PlatformLimits:
    """The per-DoF envelope of ``platform`` around neutral (see the module docstring)."""
    lo = np.zeros(6)
    hi = np.zeros(6)
    vel = np.full(6, np.inf)
    acc = np.full(6, np.inf)
    V = platform.limits.vel
    A = platform.limits.acc
    for j in range(6):
        for sign in (-1.0, 1.0):
            bound, s, q = dof_range(platform, j, sign)
            if sign < 0:
                lo[j] = -bound
            else:
                hi[j] = bound
            if s.size >= 3:
                dqds = np.gradient(q, s, axis=0, edge_order=2)
                central = s <= 0.5 * bound
                sens = np.abs(dqds[central])
                with np.errstate(divide="ignore"):
                    vel[j] = min(vel[j], float(np.min(np.min(V / sens, axis=1))))
                    acc[j] = min(acc[j], float(np.min(np.min(A / sens, axis=1))))
    if not np.all(lo < 0) or not np.all(hi > 0):
        from ..errors import PlatformError

        bad = [DOF_NAMES[j] for j in range(6) if not (lo[j] < 0 < hi[j])]
        raise PlatformError(f"platform {platform.name}: no travel from neutral in {bad}; "
                            "the neutral pose sits on a limit")
    src = source or (f"{platform.name}: computed from kinematics, actuator limits (with margin) and "
                     "keep-out zones, each DoF alone from neutral (washout.platform.workspace)")
    return PlatformLimits(lo, hi, vel, acc, source=src)


def envelope_table(env: PlatformLimits) -> dict:
    """JSON-ready per-DoF envelope: SI values and, for angles, degrees."""
    out = {}
    for j, name in enumerate(DOF_NAMES):
        row = {"min": float(env.pose_min[j]), "max": float(env.pose_max[j]),
               "vel_max": float(env.vel_max[j]), "acc_max": float(env.acc_max[j]),
               "unit": "m" if j < 3 else "rad"}
        if j >= 3:
            row.update({"min_deg": float(env.pose_min[j] / DEG), "max_deg": float(env.pose_max[j] / DEG),
                        "vel_max_degps": float(env.vel_max[j] / DEG),
                        "acc_max_degps2": float(env.acc_max[j] / DEG)})
        out[name] = row
    return {"dof": out, "source": env.source}


def binding_constraint(platform, j: int, sign: float, step: float = 1e-3) -> tuple[float, str]:
    """Reachable displacement of DoF ``j`` in direction ``sign`` and what stops it just beyond
    (``"joint limit q5 lower"``, ``"keep-out floor"``, ``"no IK solution"``, ...), for reports."""
    from .base import IK_OUT_OF_RANGE

    bound, s, q = dof_range(platform, j, sign)
    if bound >= SEARCH_CAP[j] - 1e-12:
        return bound, "search limit"
    pose = np.zeros((1, 6))
    pose[0, j] = sign * (bound + step)
    qn, st = platform.inverse(pose, prev=q[-1] if bound > 0 else None)
    if st[0] > IK_OUT_OF_RANGE:
        return bound, "no IK solution (reach)"
    names = platform.limits.names
    lo, hi = platform.limits.lower_safe, platform.limits.upper_safe
    over = [names[i].split("_")[0] + (" upper" if qn[0, i] > hi[i] else " lower")
            for i in range(6) if qn[0, i] > hi[i] or qn[0, i] < lo[i]]
    if over:
        return bound, "joint limit " + ", ".join(over)
    clear = getattr(platform, "keepout", None)
    if clear is not None:
        c = clear.clearance_table(qn)
        hit = [k for k, v in c.items() if v[0] < 0]
        if hit:
            return bound, "keep-out " + ", ".join(hit)
    sols = getattr(platform, "solutions", None)
    if sols is not None:
        # two IK branches about to merge: a singularity (arm stretched, wrist aligned)
        S, _ = sols(pose, reference=q[-1])
        d = np.max(np.abs(S[0] - qn[0]), axis=1)
        d = d[np.isfinite(d) & (d > 1e-9)]
        if d.size and float(np.min(d)) < 0.3:
            return bound, "singularity (IK branches merge: arm stretched)"
    return bound, "branch discontinuity"
