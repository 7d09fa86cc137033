"""The offline optimum: the best cabin motion for a whole flight known in advance.

Every causal cueing algorithm answers "what should the cabin do now?" without knowing the
flight's future. This module answers the question a researcher asks before comparing them:
**how well could any motion of this platform reproduce this flight, knowing all of it?** It
solves one quadratic programme over the whole flight:

    minimise   sum_k sum_c  w_c / thr_c^2 * (y_kc - gain_c * r_kc - b_c)^2   (+ a tiny acceleration term)
    over       the cabin pose, rate and acceleration of every DoF at every step k
    subject to pose, rate and acceleration inside the platform's envelope (times ``margin``),
               the cabin starting and ending at rest, the vestibular models' dynamics,

where ``r`` is what the aircraft pilot senses of the scaled cueing input (what the algorithms
are asked to reproduce), ``y`` what the simulator pilot senses of the cabin's motion, ``thr``
the perception thresholds, ``w`` per-axis weights and ``gain`` per-axis cue gains (1: the
scaled input itself; below 1: a deliberately weaker cue). With ``free_offset`` each axis also
gets a free constant ``b_c``: a sustained offset then costs nothing, which is what the
correlation ignores too.

The head's motion is modelled as :func:`washout.perception.simulator.sense_cabin` computes it:
specific force f = R^T (a - g) with R the cabin's orientation, and body rates from the Euler
angles and their rates. Neither is linear in the angles (the tilt's g (1 - cos theta) loss of
|f_z|, which decides the heave axis of a tilt-coordinated flight; the rotation of the linear
acceleration into the cabin's axes); both are linearised about the previous solution and the
programme solved again (``iterations`` times: sequential convex programming, with a proximal
term on the change of the angles so that the sequence settles). The accelerations are piecewise
linear between the steps (``step``, default 0.05 s), so position, rate and acceleration at the
trace's own samples follow exactly; a small cost on the change of acceleration between steps
keeps the programme from a two-step zig-zag the canal models would feel between the steps it
sees (with it, the programme's sensed signals and the exact perception of the returned motion
agree to better than 1 % of the signal; test). The result is then judged like any algorithm's
output, by the exact perception of the achieved motion.

The result is an *upper estimate* of fidelity, not a proof: every programme is convex, but the
whole problem is not (a local optimum); it has the envelope's per-DoF box and, unless
``joint_constraints``, not the actuator limits of the platform (the safety filter then counts
what the platform could not follow); and it optimises the threshold-normalised squared error,
not the correlation itself (``gain`` and ``weights`` trace the trade-off).

Solver: Clarabel (sparse interior point). The programme has about 40 variables per step (60
thousand for the 75 s takeoff at the default 0.05 s step) and a banded structure; Clarabel
solves it in about 20 interior-point iterations: 3 s per programme for 30 s of flight, 25-70 s
for the 75-120 s library flights (one core of a 2-core machine; six programmes, 140-440 s, per
flight; the programme building is 1 % of it, measured with cProfile). Measured
alternatives: OSQP (sparse ADMM) stopped at its 200,000-iteration limit at 1e-7 on the takeoff
(the many dynamics equalities make ADMM slow); the dense active-set solver the MPC uses (DAQP)
would factor a 60,000-square Hessian. A step of 0.1 s is too coarse for the canal model's
fast lead (its sensed pitch rate then differs from the exact one by 4 times the signal on the
landing); 0.05 s keeps that below a fifth.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy import sparse

from ..errors import ConfigError
from ..motion import CabinTrajectory
from ..perception.vestibular import AXES, VestibularModel
from ..platform.limits import PlatformLimits
from ..units import G_MPS2
from ..validation import boolean, check, check_keys, int_, num, one_of, validated


def _per_axis(value: Any, where: str) -> tuple:
    """Six non-negative numbers: a list of 6, one number for all, or a table {axis: number}
    (axes not named keep 1)."""
    if isinstance(value, Mapping):
        out = [1.0] * 6
        for k, v in value.items():
            if k not in AXES:
                raise ConfigError(f"{where}: unknown axis {k!r}; axes are {', '.join(AXES)}")
            out[AXES.index(k)] = v
        value = out
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value] * 6
    if not isinstance(value, (list, tuple)) or len(value) != 6:
        raise ConfigError(
            f"{where} must be 6 numbers (fx fy fz p q r), one number or a table by axis, got {value!r}"
        )
    vals = []
    for ax, v in zip(AXES, value):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
            raise ConfigError(f"{where} {ax} must be a finite number >= 0, got {v!r}")
        vals.append(float(v))
    return tuple(vals)


@dataclass(frozen=True)
@validated(where="offline.{name}")
class OfflineConfig:
    """Options of :func:`offline_optimum`; frozen and validated (unknown keys refused).

    Parameters
    ----------
    step : float
        The programme's step, s (default 0.05).
    gain : tuple of 6 float
        Per-axis cue gain on the reference (fx fy fz p q r; default 1: the scaled input itself).
    weights : tuple of 6 float
        Per-axis weight of the threshold-normalised squared error (default 1).
    margin : float
        Fraction of the envelope the motion may use, in (0, 1] (default 0.95).
    free_offset : bool
        A free constant per axis in the error (what the correlation ignores). Default false:
        with it, the optimum may hold a tilt for the whole flight to make the tilt's
        g (1 - cos) loss of |f_z| first-order in the pitch angle (a sustained false f_x that
        the correlation does not see; docs/fidelity.md).
    iterations : int
        Convex programmes, each linearising gravity (and the actuators) about the previous
        solution (default 6; they stop early once no Euler angle changes by 1e-6 rad).
    joint_constraints : bool
        With a platform that has inverse kinematics: the actuator speed and acceleration limits
        as constraints too (default false: each programme then takes about 20 times longer,
        measured 0.5 s -> 11 s on 20 s of the turbulence flight; without them the safety filter
        counts what the actuators could not follow).
    joint_margin : float
        Fraction of each actuator limit kept free (default 0.1).
    end : {"neutral", "rest"}
        Where the motion ends: at rest at neutral (default: a replayed or recorded result leaves
        the cabin where a washout leaves it), or at rest anywhere in the envelope ("rest": the
        bound without that demand; docs/fidelity.md's table was computed so).
    """

    step: float = field(default=0.05, metadata=num(positive=True, hi=1.0))
    gain: tuple = field(default=(1.0,) * 6, metadata=check(_per_axis))
    weights: tuple = field(default=(1.0,) * 6, metadata=check(_per_axis))
    margin: float = field(default=0.95, metadata=num(positive=True, hi=1.0))
    free_offset: bool = field(default=False, metadata=check(boolean))
    iterations: int = field(default=6, metadata=int_(lo=1, hi=50))
    joint_constraints: bool = field(default=False, metadata=check(boolean))
    joint_margin: float = field(default=0.1, metadata=num(nonnegative=True, hi=0.9))
    end: str = field(
        default="neutral", metadata=check(lambda v, where: one_of(v, ("neutral", "rest"), where))
    )

    @classmethod
    def from_dict(cls, d: Mapping, base: OfflineConfig | None = None) -> OfflineConfig:
        """Override ``base`` (default: the defaults) with a mapping; unknown keys are errors."""
        keys = check_keys(d, [f.name for f in fields(cls)], "offline")
        return replace(base if base is not None else cls(), **keys)

    def to_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


def load_config(path: str | Path) -> OfflineConfig:
    """Read an ``[offline]`` table (or the same keys at top level) from a TOML file."""
    from ..io import read_config

    return read_config(path, "offline", "offline-optimum parameter file", OfflineConfig.from_dict)


#: weight of the acceleration-difference (jerk) term, relative to the fx error weight
JERK_WEIGHT = 1e-3
#: weight of the proximal term on the Euler angles in the later programmes, relative to the
#: fx error weight times g^2
PROX_WEIGHT = 0.3


@dataclass(frozen=True)
class OfflineOptimum:
    """Result of :func:`offline_optimum`.

    Attributes
    ----------
    cabin : CabinTrajectory
        The optimal cabin motion at the input's samples (pose m, rad; rates; accelerations).
    sensed : ndarray, shape (m, 6)
        What the simulator pilot senses of it in the programme's model (deviation from rest), at
        the programme's steps.
    reference : ndarray, shape (m, 6)
        The scaled aircraft input's sensed deviation at the same steps (before ``gain``).
    step : float
        The programme's step, s.
    iterations : int
        Convex programmes solved (linearisations of the gravity term).
    change : float
        Largest change of a tilt angle (rad) in the last iteration: how far from converged.
    status : str
        The solver's status of the last programme.
    config : OfflineConfig
        The options it was solved with.
    joint_constraints : bool
        Whether the actuator limits were constraints (``config.joint_constraints`` and a
        platform with inverse kinematics).
    """

    cabin: CabinTrajectory
    sensed: np.ndarray
    reference: np.ndarray
    step: float
    iterations: int
    change: float
    status: str
    config: OfflineConfig
    joint_constraints: bool


def _head_linear(pose: np.ndarray, vel: np.ndarray, acc: np.ndarray, g: float):
    """First-order model of the head's specific-force deviation and body rates about a motion.

    For each step, U = [f - f_rest, w] (6,) as a function of the linear acceleration a (3), the
    Euler angles e (3) and their rates de (3), linearised at (acc[:, :3], pose[:, 3:],
    vel[:, 3:]): U ~ U0 + Ja a + Je e + Jd de, using the exact functions of
    :mod:`washout.perception.simulator` and :mod:`washout.rotations` (central differences).

    Returns U0 (m, 6) (the constant, with the linear parts at the point removed) and Ja, Je, Jd
    (m, 6, 3) each.
    """
    from ..perception.simulator import head_specific_force
    from ..rotations import body_rates_from_euler_rates

    e0, de0, a0 = pose[:, 3:], vel[:, 3:], acc[:, :3]
    rest = np.array([0.0, 0.0, -g])

    def U(e, de, a):
        return np.hstack([head_specific_force(e, a, g) - rest, body_rates_from_euler_rates(e, de)])

    base = U(e0, de0, a0)
    m = pose.shape[0]
    Ja, Je, Jd = (np.zeros((m, 6, 3)) for _ in range(3))
    h = 1e-6
    for j in range(3):
        d = np.zeros(3)
        d[j] = h
        Ja[:, :, j] = (U(e0, de0, a0 + d) - U(e0, de0, a0 - d)) / (2 * h)
        Je[:, :, j] = (U(e0 + d, de0, a0) - U(e0 - d, de0, a0)) / (2 * h)
        Jd[:, :, j] = (U(e0, de0 + d, a0) - U(e0, de0 - d, a0)) / (2 * h)
    U0 = (
        base
        - np.einsum("kij,kj->ki", Ja, a0)
        - np.einsum("kij,kj->ki", Je, e0)
        - np.einsum("kij,kj->ki", Jd, de0)
    )
    return U0, Ja, Je, Jd


def offline_optimum(
    u_scaled: np.ndarray,
    dt: float,
    limits: PlatformLimits,
    vestibular: VestibularModel,
    config: OfflineConfig | None = None,
    *,
    platform: Any = None,
    g: float = G_MPS2,
    solver_options: dict | None = None,
) -> OfflineOptimum:
    """The best cabin motion for a whole flight known in advance (see the module docstring).

    Parameters
    ----------
    u_scaled : ndarray, shape (n, 6)
        Scaled cueing input (fx, fy, fz + g in m/s^2; p, q, r in rad/s), as
        :meth:`washout.pipeline.Pipeline.prepare` gives it; the flight's first sample is taken as
        settled (the reference starts at its steady state, like every algorithm's settled start).
    dt : float
        Its sample interval, s.
    limits : PlatformLimits
        The envelope (``Platform.envelope()``).
    vestibular : VestibularModel
        The perception model for both pilots.
    config : OfflineConfig, optional
        Step, per-axis gains and weights, margins, iterations (default: ``OfflineConfig()``).
    platform : Platform, optional
        With inverse kinematics and actuator limits (``irb7600``, ``hexapod``) and
        ``config.joint_constraints``: the actuators' speed and acceleration limits, less
        ``joint_margin``, are constraints too, linearised about the previous solution
        (:func:`washout.cueing.mpc.joints.linearise_many`; the first programme about neutral
        at rest).
    g : float
        Gravity, m/s^2.
    solver_options : dict, optional
        Extra Clarabel settings (attribute names of ``clarabel.DefaultSettings``).

    Returns
    -------
    OfflineOptimum

    Raises
    ------
    ConfigError
        On a bad input, or when the solver finds no solution.
    """
    import clarabel  # imported here: only this analysis needs it

    cfg = config if config is not None else OfflineConfig()
    u = np.asarray(u_scaled, float)
    if u.ndim != 2 or u.shape[1] != 6 or u.shape[0] < 2 or not np.all(np.isfinite(u)):
        raise ConfigError(f"offline optimum needs a finite (n >= 2, 6) cueing input, got shape {u.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"offline optimum dt must be a positive number of seconds, got {dt!r}")
    step, margin, free_offset = cfg.step, cfg.margin, cfg.free_offset
    kap = np.asarray(cfg.gain, float)
    wts = np.asarray(cfg.weights, float)
    if not np.any(wts > 0):
        raise ConfigError("offline optimum: at least one axis weight must be positive")
    joint_margin = cfg.joint_margin
    if not cfg.joint_constraints:
        platform = None

    n = u.shape[0]
    t_in = np.arange(n) * dt
    m = int(np.ceil(t_in[-1] / step - 1e-9)) + 1
    tb = np.arange(m) * step
    ub = np.column_stack([np.interp(tb, t_in, u[:, j]) for j in range(6)])

    # the vestibular model at the programme's step: x+ = A x + B U, y = C x + D U (block diagonal)
    stage = vestibular.stage(step)
    A, B, C, D = stage.sys.A, stage.sys.B, stage.sys.C, stage.sys.D
    ns = A.shape[0]
    x0_gain = np.linalg.solve(np.eye(ns) - A, B)  # settled state per unit constant input
    # the reference: the scaled input's sensed deviation, settled on its first sample
    ref = stage.run(ub, stage.steady_state(ub[0]))[0]

    # variable layout: P (m, 6), V (m, 6), Acc (m, 6), S (m, ns), Y (m, 6), b (6)
    nP = nV = nA = nY = 6 * m
    nS = ns * m
    oP, oV, oA = 0, nP, nP + nV
    oS = oA + nA
    oY = oS + nS
    ob = oY + nY
    nv = ob + 6

    def idx(off, width, k, j):
        return off + width * k + j

    hmax = np.asarray(limits.pose_max, float) * margin
    hmin = np.asarray(limits.pose_min, float) * margin
    vmax = np.asarray(limits.vel_max, float) * margin
    amax = np.asarray(limits.acc_max, float) * margin

    # cost: sum w/thr^2 (Y - kap r - b)^2 / m + eps |Acc|^2 / m
    thr = np.asarray(vestibular.thresholds, float)
    wc = wts / thr**2 / m
    eps = 1e-6 * float(np.min(wc[wc > 0]))
    Pdiag = np.zeros(nv)
    q = np.zeros(nv)
    rows_y = oY + np.arange(nY)
    Pdiag[rows_y] = np.tile(wc, m)
    Pdiag[oA : oA + nA] = eps
    q[rows_y] = -np.tile(wc, m) * (kap * ref).ravel()
    if free_offset:  # + b_j^2 sum_k w_j - 2 b_j sum_k w_j (Y_kj - kap r_kj)
        cross_r = rows_y
        cross_c = ob + np.tile(np.arange(6), m)
        cross_v = -np.tile(wc, m)
        bb = wc * m
        q[ob : ob + 6] = wc * (kap * ref).sum(axis=0)
    else:  # no offset: b is held at zero by a unit cost
        cross_r = cross_c = np.zeros(0, int)
        cross_v = np.zeros(0)
        bb = np.ones(6)
    diag = np.arange(nv)
    Pdiag[ob : ob + 6] = bb
    Pfull = sparse.coo_matrix(
        (
            np.concatenate([Pdiag, cross_v, cross_v]),
            (np.concatenate([diag, cross_r, cross_c]), np.concatenate([diag, cross_c, cross_r])),
        ),
        shape=(nv, nv),
    )
    # jerk: JERK_WEIGHT x the fx weight on (A_k+1 - A_k) / step; the programme only sees the
    # steps, and without it may add a two-step zig-zag of acceleration that the canal models
    # would feel between them
    wj = JERK_WEIGHT * float(np.max(wc[:3])) / step**2
    Dk = sparse.diags([np.ones(m - 1), -np.ones(m - 1)], [1, 0], shape=(m - 1, m))
    Djerk = sparse.kron(Dk, sparse.eye(6))
    Pjerk = wj * (Djerk.T @ Djerk)
    Pfull = Pfull + sparse.block_diag(
        [sparse.csc_matrix((oA, oA)), Pjerk, sparse.csc_matrix((nv - oA - nA, nv - oA - nA))], format="csc"
    )
    Pmat = 2.0 * sparse.triu(Pfull, format="csc")
    q = 2.0 * q
    # proximal term of the later programmes: PROX_WEIGHT x the fx weight x g^2 on the change of
    # the Euler angles from the previous solution (damps the sequential linearisation; zero at
    # its fixed point, so the converged motion is the same)
    rho = PROX_WEIGHT * float(np.max(wc[:3])) * g * g
    ang_cols = (oP + 6 * np.arange(m)[:, None] + np.arange(3, 6)).ravel()
    Pprox = sparse.csc_matrix((np.full(ang_cols.size, 2.0 * rho), (ang_cols, ang_cols)), shape=(nv, nv))

    def constraints(lin: tuple) -> tuple[Any, np.ndarray]:
        """(Aeq, beq): the equalities with the head motion linearised as ``lin``
        (:func:`_head_linear`)."""
        rr: list[np.ndarray] = []
        cc: list[np.ndarray] = []
        vv: list[np.ndarray] = []
        lo: list[np.ndarray] = []
        row = [0]

        def add(r, c, v):
            r, c, v = np.broadcast_arrays(np.asarray(r, int), np.asarray(c, int), np.asarray(v, float))
            rr.append(r.ravel())
            cc.append(c.ravel())
            vv.append(v.ravel())

        def eq_rows(count, rhs):
            r0 = row[0]
            row[0] += count
            lo.append(np.asarray(rhs, float).ravel())
            return np.arange(r0, r0 + count)

        K = np.arange(m - 1)
        J = np.arange(6)
        kk, jj = np.meshgrid(K, J, indexing="ij")
        h = step
        # P+ = P + h V + h^2/3 A + h^2/6 A+ ;  V+ = V + h/2 (A + A+)
        r = eq_rows((m - 1) * 6, np.zeros((m - 1) * 6)).reshape(m - 1, 6)
        add(r, idx(oP, 6, kk + 1, jj), 1.0)
        add(r, idx(oP, 6, kk, jj), -1.0)
        add(r, idx(oV, 6, kk, jj), -h)
        add(r, idx(oA, 6, kk, jj), -h * h / 3)
        add(r, idx(oA, 6, kk + 1, jj), -h * h / 6)
        r = eq_rows((m - 1) * 6, np.zeros((m - 1) * 6)).reshape(m - 1, 6)
        add(r, idx(oV, 6, kk + 1, jj), 1.0)
        add(r, idx(oV, 6, kk, jj), -1.0)
        add(r, idx(oA, 6, kk, jj), -h / 2)
        add(r, idx(oA, 6, kk + 1, jj), -h / 2)
        # starts at rest (speed and acceleration zero, the pose free: a settled start) and ends
        # at rest, at neutral unless end = "rest"
        r = eq_rows(24, np.zeros(24))
        add(r[:6], idx(oV, 6, 0, J), 1.0)
        add(r[6:12], idx(oA, 6, 0, J), 1.0)
        add(r[12:18], idx(oV, 6, m - 1, J), 1.0)
        add(r[18:], idx(oA, 6, m - 1, J), 1.0)
        if cfg.end == "neutral":
            add(eq_rows(6, np.zeros(6)), idx(oP, 6, m - 1, J), 1.0)

        # the vestibular input U_k = U0 + Ja a + Je e + Jd de, as (cols, coefs) per component
        const, Ja, Je, Jd = lin

        def u_terms(k):
            """[(col array, coef array)] for U_k's 6 components (k an array of steps)."""
            terms = []
            for j in range(6):
                cols, coefs = [], []
                for i in range(3):
                    for off, Jm, c0 in ((oA, Ja, 0), (oP, Je, 3), (oV, Jd, 3)):
                        if np.any(Jm[k, j, i] != 0.0):
                            cols.append(idx(off, 6, k, c0 + i))
                            coefs.append(Jm[k, j, i])
                terms.append((cols, coefs))
            return terms

        def add_input(r, k, coef):
            """Add -coef . U_k to rows r (coef (6,): a row of B, G or D)."""
            for j, (cols, coefs) in enumerate(u_terms(k)):
                if coef[j] != 0.0:
                    for c_, v_ in zip(cols, coefs):
                        add(r, c_, -coef[j] * v_)

        # S+ = A S + B U ; the first state settled on U_0: S_0 = G U_0
        Ks = np.arange(m - 1)
        for i in range(ns):
            rhs = const[Ks] @ B[i]
            r = eq_rows(m - 1, rhs)
            add(r, idx(oS, ns, Ks + 1, i), 1.0)
            for j in range(ns):
                if A[i, j] != 0.0:
                    add(r, idx(oS, ns, Ks, j), -A[i, j])
            add_input(r, Ks, B[i])
        k0 = np.array([0])
        for i in range(ns):
            r = eq_rows(1, [const[0] @ x0_gain[i]])
            add(r, [idx(oS, ns, 0, i)], [1.0])
            add_input(r, k0, x0_gain[i])
        # Y = C S + D U
        Ky = np.arange(m)
        for i in range(6):
            r = eq_rows(m, const @ D[i])
            add(r, idx(oY, 6, Ky, i), 1.0)
            for j in range(ns):
                if C[i, j] != 0.0:
                    add(r, idx(oS, ns, Ky, j), -C[i, j])
            add_input(r, Ky, D[i])
        Aeq = sparse.csc_matrix(
            (np.concatenate(vv), (np.concatenate(rr), np.concatenate(cc))), shape=(row[0], nv)
        )
        return Aeq, np.concatenate(lo)

    # envelope boxes on P, V, Acc: E x <= hi, -E x <= -lo
    # and the speed halfway between steps, v_k + step (3 A_k + A_k+1) / 8 (the speed is
    # quadratic between the steps and may peak there)
    nmid = 6 * (m - 1)
    kk = np.repeat(np.arange(m - 1), 6)
    jj = np.tile(np.arange(6), m - 1)
    rr = np.arange(nmid)
    Emid = sparse.csc_matrix(
        (
            np.concatenate([np.ones(nmid), np.full(nmid, 3 * step / 8), np.full(nmid, step / 8)]),
            (np.tile(rr, 3), np.concatenate([oV + 6 * kk + jj, oA + 6 * kk + jj, oA + 6 * (kk + 1) + jj])),
        ),
        shape=(nmid, nv),
    )
    nbox = nP + nV + nA + nmid
    E = sparse.vstack([sparse.eye(nP + nV + nA, nv, format="csc"), Emid], format="csc")
    box_hi = np.concatenate([np.tile(hmax, m), np.tile(vmax, m), np.tile(amax, m), np.tile(vmax, m - 1)])
    box_lo = np.concatenate([np.tile(hmin, m), np.tile(-vmax, m), np.tile(-amax, m), np.tile(-vmax, m - 1)])

    settings = clarabel.DefaultSettings()
    settings.verbose = False
    for key, val in (solver_options or {}).items():
        if not hasattr(settings, key):
            raise ConfigError(f"offline optimum: unknown solver setting {key!r}")
        setattr(settings, key, val)
    ang = np.zeros((m, 3))
    sol = None
    status = ""
    change = np.inf
    done = 0
    joints = None
    if platform is not None:
        from ..cueing.mpc.joints import JointLimiter, linearise_many

        if not JointLimiter.applies(platform):
            raise ConfigError("offline optimum: the platform has no inverse kinematics and actuator limits")
        qd = np.asarray(platform.limits.vel, float) * (1.0 - joint_margin)
        qdd = np.asarray(platform.limits.acc, float) * (1.0 - joint_margin)
        nq = qd.size
        J0, c0, ok0 = linearise_many(platform, np.zeros((1, 6)), np.zeros((1, 6)))
        if not ok0[0]:
            raise ConfigError("offline optimum: the platform's inverse kinematics fails at neutral")
        kq = np.repeat(np.arange(m), nq * 6)
        iq = np.tile(np.repeat(np.arange(nq), 6), m)
        jq = np.tile(np.arange(6), m * nq)
        r_j = nq * kq + iq
        joints = (qd, qdd, nq, J0[0], kq, r_j, 6 * kq + jq)
    pose_prev = np.zeros((m, 6))
    vel_prev = np.zeros((m, 6))
    acc_prev = np.zeros((m, 6))
    for it in range(cfg.iterations):
        Aeq, beq = constraints(_head_linear(pose_prev, vel_prev, acc_prev, g))
        P_use, q_use = Pmat, q
        if it > 0:
            P_use = Pmat + Pprox
            q_use = q.copy()
            q_use[ang_cols] -= 2.0 * rho * ang.ravel()
        if joints is not None:
            # actuator rates as variables: QV = J V, QA = J A + c (equalities, sparse), then
            # plain bounds on QV and QA (the solver's KKT system stays banded)
            qd, qdd, nq, Jn, kq, r_j, c_j = joints
            Jk, ck, okk = linearise_many(platform, pose_prev, vel_prev)
            Jk[~okk] = Jn
            ck[~okk] = 0.0
            vals = Jk.reshape(m, -1).ravel()
            nj = nq * m
            ntot = nv + 2 * nj
            Gv = sparse.csc_matrix((-vals, (r_j, oV + c_j)), shape=(nj, ntot))
            Ga = sparse.csc_matrix((-vals, (r_j, oA + c_j)), shape=(nj, ntot))
            Iv = sparse.csc_matrix((np.ones(nj), (np.arange(nj), nv + np.arange(nj))), shape=(nj, ntot))
            Ia = sparse.csc_matrix((np.ones(nj), (np.arange(nj), nv + nj + np.arange(nj))), shape=(nj, ntot))
            pad = sparse.csc_matrix((Aeq.shape[0], 2 * nj))
            Aeq_j = sparse.vstack([sparse.hstack([Aeq, pad]), Gv + Iv, Ga + Ia], format="csc")
            beq_j = np.concatenate([beq, np.zeros(nj), ck.ravel()])
            Eb = sparse.hstack([E, sparse.csc_matrix((nbox, 2 * nj))])
            Ej = sparse.hstack([sparse.csc_matrix((2 * nj, nv)), sparse.eye(2 * nj)])
            Eall = sparse.vstack([Eb, Ej], format="csc")
            hi_all = np.concatenate([box_hi, np.tile(qd, m), np.tile(qdd, m)])
            lo_all = np.concatenate([box_lo, -np.tile(qd, m), -np.tile(qdd, m)])
            Amat = sparse.vstack([Aeq_j, Eall, -Eall], format="csc")
            bvec = np.concatenate([beq_j, hi_all, -lo_all])
            neq = Aeq_j.shape[0]
            P_use = sparse.block_diag([P_use, sparse.csc_matrix((2 * nj, 2 * nj))], format="csc")
            q_use = np.concatenate([q_use, np.zeros(2 * nj)])
        else:
            Amat = sparse.vstack([Aeq, E, -E], format="csc")
            bvec = np.concatenate([beq, box_hi, -box_lo])
            neq = Aeq.shape[0]
        cones = [clarabel.ZeroConeT(neq), clarabel.NonnegativeConeT(Amat.shape[0] - neq)]
        res = clarabel.DefaultSolver(P_use, q_use, Amat, bvec, cones, settings).solve()
        status = str(res.status)
        done = it + 1
        x_ = np.asarray(res.x, float)[:nv]
        if x_.shape != (nv,) or not np.all(np.isfinite(x_)) or "Solved" not in status:
            raise ConfigError(f"offline optimum: the solver found no solution ({status})")
        sol = x_
        pose_prev = sol[oP : oP + nP].reshape(m, 6)
        vel_prev = sol[oV : oV + nV].reshape(m, 6)
        acc_prev = sol[oA : oA + nA].reshape(m, 6)
        change = float(np.max(np.abs(pose_prev[:, 3:] - ang)))
        ang = pose_prev[:, 3:]
        if change < 1e-6:
            break
    assert sol is not None
    return OfflineOptimum(
        cabin=_resample(pose_prev, vel_prev, acc_prev, step, t_in, hmin / margin, hmax / margin),
        sensed=sol[oY : oY + nY].reshape(m, 6),
        reference=ref,
        step=float(step),
        iterations=done,
        change=change,
        status=status,
        config=cfg,
        joint_constraints=joints is not None,
    )


def _resample(P, V, A, h, t, lo, hi) -> CabinTrajectory:
    """The piecewise-linear-acceleration motion at times t (exact between the steps)."""
    m = P.shape[0]
    k = np.minimum((t / h).astype(int), m - 2)
    tau = (t - k * h)[:, None]
    a0, a1 = A[k], A[k + 1]
    da = (a1 - a0) / h
    acc = a0 + da * tau
    vel = V[k] + a0 * tau + da * tau**2 / 2
    pose = P[k] + V[k] * tau + a0 * tau**2 / 2 + da * tau**3 / 6
    # the solver meets the boxes to its tolerance: never hand the platform a pose outside them
    pose = np.clip(pose, lo, hi)
    return CabinTrajectory(t=t.copy(), pose=pose, vel=vel, acc=acc)
