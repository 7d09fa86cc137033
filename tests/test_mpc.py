"""Model-predictive cueing (washout.cueing.mpc): model, constraints, fallbacks, washout, forms.

The contract every cueing algorithm passes (streaming = batch, explicit state, settled start,
bounded output, washout) is in tests/test_cueing_contract.py; these are the MPC's own checks.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout.cli import main
from washout.cueing import make_cueing
from washout.cueing.mpc import MPCConfig, MpcCueing, load_config, make_mpc, with_preview
from washout.cueing.mpc.model import channel_model, condense
from washout.cueing.mpc.solvers import QPResult
from washout.errors import ConfigError
from washout.perception.simulator import head_specific_force
from washout.perception.vestibular import telban_cardullo
from washout.platform.limits import PlatformLimits, default_limits
from washout.units import DEG, G_MPS2

DT = 0.01
#: a small envelope, so that the constraints bind hard in the tests
SMALL = PlatformLimits(
    pose_min=[-0.15, -0.15, -0.1, -8 * DEG, -8 * DEG, -10 * DEG],
    pose_max=[0.2, 0.15, 0.1, 8 * DEG, 8 * DEG, 10 * DEG],
    vel_max=[0.4, 0.4, 0.3, 20 * DEG, 20 * DEG, 20 * DEG],
    acc_max=[3.0, 3.0, 3.0, 100 * DEG, 100 * DEG, 100 * DEG],
    source="test envelope",
)
SHORT = dict(horizon_s=1.0)  # a shorter horizon keeps the tests fast


def _mpc(limits=None, **kw) -> MpcCueing:
    return MpcCueing(DT, MPCConfig.from_dict({**SHORT, **kw}), limits)


def _random_input(n: int, seed: int, rot: bool = True) -> np.ndarray:
    """Piecewise-constant random input with noise, well beyond what the envelope can cue."""
    rng = np.random.default_rng(seed)
    U = np.repeat(rng.uniform(-1, 1, (n // 40 + 1, 6)), 40, axis=0)[:n] * [5, 5, 5, 0.5, 0.5, 0.5]
    U = U + rng.normal(0, 0.3, (n, 6)) * [1, 1, 1, 0.1, 0.1, 0.1]
    if not rot:
        U[:, 3:] = 0.0
    return U


def _inside(traj, lim: PlatformLimits, tol=1e-9) -> None:
    assert np.all(traj.pose >= lim.pose_min - tol) and np.all(traj.pose <= lim.pose_max + tol), "pose"
    assert np.all(np.abs(traj.vel) <= lim.vel_max + tol), "velocity"
    assert np.all(np.abs(traj.acc) <= lim.acc_max + tol), "acceleration"


# ------------------------------------------------------------------ configuration
def test_config_defaults_validation_and_unknown_keys(tmp_path):
    cfg = MPCConfig()
    assert cfg.rate_hz == 25.0 and cfg.horizon_s == 2.0 and cfg.solver == "daqp"
    assert abs(cfg.tilt_rate_limit - 3 * DEG) < 1e-15
    with pytest.raises(ConfigError, match=r"unknown mpc key\(s\) \['horizon'\]"):
        MPCConfig.from_dict({"horizon": 2})
    for bad, msg in [
        ({"rate_hz": -1}, "rate_hz"),
        ({"w_pos": [1, 2]}, "w_pos"),
        ({"solver": "cplex"}, "solver"),
        ({"reference": "future"}, "reference"),
        ({"preview": "yes"}, "preview"),
        ({"blocking": [10, 0]}, "blocking"),
        ({"w_acc": [0] * 6, "w_jerk": [0] * 6}, "strictly convex"),
        ({"decay_tau": [1, 1, -1, 1, 1, 1]}, "decay_tau"),
    ]:
        with pytest.raises(ConfigError, match=msg):
            MPCConfig.from_dict(bad)
    with pytest.raises(ConfigError, match="blocking must sum to the horizon"):
        MpcCueing(DT, MPCConfig(blocking=(10, 10)))
    assert MPCConfig.from_dict({"tilt_rate_limit_degps": 2.0}).tilt_rate_limit == pytest.approx(2 * DEG)
    # TOML file with an [mpc] table; the round trip of to_dict (inf as "inf") through JSON
    p = tmp_path / "mpc.toml"
    p.write_text(
        "[mpc]\nhorizon_s = 1.5\nw_sensed = [2, 2, 1, 1, 1, 1]\ndecay_tau = [inf, inf, 0.5, inf, inf, inf]\n"
    )
    c = load_config(p)
    assert c.horizon_s == 1.5 and c.w_sensed[0] == 2.0 and c.decay_tau[2] == 0.5
    assert MPCConfig.from_dict(json.loads(json.dumps(c.to_dict(), allow_nan=False))) == c
    (tmp_path / "bad.toml").write_text("[mpc]\nhorizon_s = 1.5\nturbo = true\n")
    with pytest.raises(ConfigError, match="bad.toml.*turbo"):
        make_mpc(DT, tmp_path / "bad.toml")
    assert with_preview(p)["preview"] is True and with_preview(None) == {"preview": True}


def test_factory_uses_the_platform_envelope_and_reports_the_reference():
    m = make_cueing("mpc", DT, {"horizon_s": 1.0})
    p = m.params()
    assert p["algorithm"] == "mpc" and p["reference"] == "decay"
    assert p["limits"] == default_limits().source and p["mpc_period_s"] == pytest.approx(0.04)
    assert make_mpc(DT, {"reference": "hold", "horizon_s": 1.0}).params()["reference"] == "hold"
    assert make_mpc(DT, {"preview": True, "horizon_s": 1.0}).params()["reference"] == "preview"

    class Fake:
        def envelope(self):
            return SMALL

    assert make_mpc(DT, {"horizon_s": 1.0}, platform=Fake()).limits is SMALL


# ------------------------------------------------------------------ prediction model
def test_condensed_prediction_equals_simulation():
    m = channel_model("surge_pitch", telban_cardullo(), G_MPS2, 0.04, DT, (0,))
    rng = np.random.default_rng(0)
    N = 12
    Phi, Gam = condense(m.Ad, m.Bd, m.C_sensed, N)
    x0 = rng.normal(size=m.nx)
    U = rng.normal(size=(N, m.nu))
    x, Z = x0.copy(), []
    for k in range(N):
        x = m.Ad @ x + m.Bd @ U[k]
        Z.append(m.C_sensed @ x)
    np.testing.assert_allclose(Phi @ x0 + Gam @ U.ravel(), np.concatenate(Z), rtol=1e-12, atol=1e-12)
    # four loop samples of exact integration = one MPC period
    p, v, x_end = m.interval(x0, np.repeat(U[:1], 4, axis=0))
    np.testing.assert_allclose(x_end, m.Ad @ x0 + m.Bd @ U[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(p[2, 0], x0[0] + x0[1] * 2 * DT + 0.5 * U[0, 0] * (2 * DT) ** 2, rtol=1e-12)


def test_tilt_coupling_matches_the_exact_specific_force():
    """A held pitch (roll) tilt is sensed, at steady state, as K g theta (-K g phi): the exact
    head specific force R^T (0, 0, -g) of washout.perception to first order in the angle."""
    ves = telban_cardullo()
    for name, dof, axis in (("surge_pitch", 4, 0), ("sway_roll", 3, 1)):
        m = channel_model(name, ves, G_MPS2, 0.04, DT)
        j = m.dofs.index(dof)
        x = np.zeros(m.nx)
        x[2 * j] = th = 0.01
        sl = m.sensors
        x[sl] = np.linalg.solve(m.A[sl, sl], -m.A[sl, : 2 * m.nu] @ x[: 2 * m.nu])
        sensed = m.C_sensed[m.dofs.index(axis)] @ x
        euler = np.zeros(3)
        euler[dof - 3] = th
        f_exact = head_specific_force(euler, np.zeros(3))[axis]
        assert sensed == pytest.approx(ves.otolith[axis].K * f_exact, rel=1e-3)


# ------------------------------------------------------------------ constraints
@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), small=st.booleans())
def test_envelope_and_tilt_rate_hold_for_arbitrary_input(seed, small):
    lim = SMALL if small else default_limits()
    m = _mpc(lim)
    U = _random_input(1000, seed)
    out = m.run(U)
    _inside(out, lim)
    # tilt-rate bound: the roll and pitch rate reached at loop sample k lies in
    # [min(0, w) - 3 deg/s, max(0, w) + 3 deg/s], w the aircraft rate at the MPC sample that
    # planned the acceleration of sample k - 1; where the aircraft's own rate drops faster than
    # the cabin can brake, the cabin rate only ever moves back toward that interval.
    k = np.arange(1, len(U))
    w = U[((k - 1) // m.nsub) * m.nsub]
    lim_r = m.config.tilt_rate_limit
    for dof in (3, 4):
        r, prev = out.vel[1:, dof], out.vel[:-1, dof]
        assert np.all(r <= np.maximum(np.maximum(0, w[:, dof]) + lim_r, prev) + 1e-9)
        assert np.all(r >= np.minimum(np.minimum(0, w[:, dof]) - lim_r, prev) - 1e-9)


def test_without_aircraft_rotation_the_tilt_rate_stays_below_3_degps():
    m = _mpc(SMALL)
    out = m.run(_random_input(1500, 7, rot=False))
    assert np.max(np.abs(out.vel[:, 3:5])) <= 3 * DEG + 1e-12
    assert np.max(np.abs(out.pose[:, 3:5])) > 1 * DEG  # it does tilt


# ------------------------------------------------------------------ fallbacks
class _Failing:
    """Wraps a channel's solver: fails the solves whose (per-channel) count is in ``bad``."""

    def __init__(self, inner, bad):
        self.inner, self.bad, self.n = inner, bad, 0

    def solve(self, f, lo, hi, lb=None, ub=None):
        self.n += 1
        if self.bad(self.n):
            return QPResult(False, None, 0, "injected failure", 0.0)
        return self.inner.solve(f, lo, hi, lb, ub)


def _continuous(traj, lim: PlatformLimits) -> None:
    """Position and velocity change by no more than the limits allow in one loop sample."""
    dp = np.abs(np.diff(traj.pose, axis=0))
    dv = np.abs(np.diff(traj.vel, axis=0))
    assert np.all(dp <= lim.vel_max * DT + 0.5 * lim.acc_max * DT**2 + 1e-12)
    assert np.all(dv <= lim.acc_max * DT + 1e-12)


@pytest.mark.parametrize("pattern", ["window", "always", "alternate"])
def test_failing_solver_falls_back_continuously_inside_the_limits(pattern):
    lim = SMALL
    bad = {"window": lambda n: 40 <= n < 120, "always": lambda n: n > 25, "alternate": lambda n: n % 3 == 0}[
        pattern
    ]
    m = _mpc(lim, shift_max_s=0.4)
    for ch in m.channels:
        ch.solver = _Failing(ch.solver, bad)
    U = _random_input(1200, 11, rot=False)
    U[:, 0] += 2.0  # a sustained surge component on top
    U[-500:] = 0.0  # then quiet
    out = m.run(U)
    _inside(out, lim)
    _continuous(out, lim)
    assert np.max(np.abs(out.vel[:, 3:5])) <= 3 * DEG + 1e-12
    s = m.stats.to_dict()
    assert s["failures"]["solver"] > 0 and s["fallbacks"] > 0
    if pattern == "window":  # 80 failed solves: 10 shifted periods, then the optimal filter, then back
        for ch in s["per_channel"].values():
            assert ch["shifted"] == 10 and ch["optimal"] == 70
        assert s["periods"]["mpc"] > 0
    if pattern == "always":
        # the cabin follows the optimal washout filter (clipped into the envelope), within limits
        owf = make_cueing("optimal", DT).run(U)
        tgt = np.clip(owf.pose[-100:], lim.pose_min * 0.95, lim.pose_max * 0.95)
        assert np.max(np.abs(out.pose[-100:] - tgt)) < 0.01
    if pattern == "alternate":  # a single failure is bridged by the shifted plan alone
        assert s["periods"]["optimal"] == 0 and s["periods"]["shifted"] == s["failures"]["solver"]


def test_plan_check_rejects_a_solution_outside_the_constraints():
    m = _mpc()

    class Wrong:
        def solve(self, f, lo, hi, lb=None, ub=None):
            return QPResult(True, np.full(f.size, 1e3), 1, "lying", 0.0)  # clipped to a_max: leaves

    U = np.zeros((400, 6))
    U[:, 0] = 1.0
    m.channels[0].solver = Wrong()
    out = m.run(U)
    _inside(out, default_limits())
    assert m.stats.failures["verify"] > 0


# ------------------------------------------------------------------ washout
def test_sustained_input_washes_out_to_neutral():
    """A sustained surge, sway and heave: the cabin returns to the neutral position, while the
    tilt holds the part of the surge and sway it can sustain (tilt coordination)."""
    u = np.array([1.0, -0.8, 0.6, 0.0, 0.0, 0.0])
    m = MpcCueing(DT)
    out = m.run(np.tile(u, (9000, 1)))
    assert np.max(np.abs(out.pose[:, :3])) > 0.05  # it did move
    assert np.max(np.abs(out.pose[-500:, :3])) < 0.02  # and came back (m)
    assert np.max(np.abs(out.vel[-500:])) < 1e-3
    pitch, roll = out.pose[-1, 4], out.pose[-1, 3]
    fx, fy = np.array(m.config.reference_gain[:2]) * u[:2]  # the reference's specific force
    assert 0.3 * fx / G_MPS2 < pitch < 1.2 * fx / G_MPS2  # f_x = g theta: nose up
    assert 0.3 * -fy / G_MPS2 < roll < 1.2 * -fy / G_MPS2  # f_y = -g phi


# ------------------------------------------------------------------ forms and determinism
def _close(a, b, tol=1e-9):
    np.testing.assert_allclose(a, b, rtol=0, atol=tol * max(1.0, float(np.max(np.abs(b)))))


@pytest.mark.parametrize("preview", [False, True])
def test_streaming_equals_batch_and_is_deterministic(preview):
    U = _random_input(700, 3)
    a = _mpc(SMALL, preview=preview)
    batch = a.run(U)
    b = _mpc(SMALL, preview=preview)
    if preview:
        steps = [b.step(U[k], future=U[k + 1 :]) for k in range(len(U))]
        with pytest.raises(ConfigError, match="preview needs the future"):
            b.step(U[0])
    else:
        steps = [b.step(u) for u in U]
    _close(np.array([s.pose for s in steps]), batch.pose)
    _close(np.array([s.acc for s in steps]), batch.acc)
    np.testing.assert_array_equal(_mpc(SMALL, preview=preview).run(U).pose, batch.pose)  # deterministic
    assert a.stats.to_dict()["periods"] == b.stats.to_dict()["periods"]


def test_preview_uses_the_future():
    """With preview the cabin starts moving before a step in the input; without, it cannot."""
    U = np.zeros((300, 6))
    U[150:, 0] = 1.0
    ahead = _mpc(preview=True).run(U)
    causal = _mpc().run(U)
    assert np.max(np.abs(causal.pose[:150])) == 0.0
    assert np.max(np.abs(ahead.acc[100:150, 0])) > 0.01


def test_reference_gain_is_the_gain_of_the_reference_input():
    """The MPC with reference_gain g on input u makes exactly the motion of the MPC with gain 1
    on input g u (whose reference is the sensation of g u): the gain acts on the reference only.
    (The MPC on its own: with ``w_follow`` the filter it follows sees u, not g u.)"""
    U = _random_input(400, 11)
    g = np.array([2.0, 0.5, 1.5, 1.0, 1.3, 0.7])
    alone = dict(w_follow=[0.0] * 6, w_follow_vel=[0.0] * 6)
    a = _mpc(SMALL, reference_gain=g.tolist(), **alone).run(U)
    b = _mpc(SMALL, reference_gain=[1.0] * 6, **alone).run(U * g)
    _close(a.pose, b.pose, 1e-12)
    with pytest.raises(ConfigError, match="reference_gain"):
        MPCConfig.from_dict({"reference_gain": [1, 1, -1, 1, 1, 1]})


# ------------------------------------------------------------------ joint-space constraints
def _aggressive(n: int) -> np.ndarray:
    """All six axes at once, well beyond what the envelope can cue (the joints' speed and
    acceleration limits bind before any single DoF's envelope limit)."""
    t = DT * np.arange(n)
    f = [0.7, 0.9, 1.1, 0.8, 0.6, 1.0]
    a = [3.0, 3.0, 3.0, 0.3, 0.3, 0.3]
    return np.stack([a[j] * np.sin(2 * np.pi * f[j] * t + j) for j in range(6)], axis=1)


def test_joint_constraints_keep_the_safety_filter_idle_on_the_irb7600():
    from washout.platform import get_platform

    robot = get_platform("irb7600")
    U = _aggressive(600)
    t = DT * np.arange(len(U))
    report = {}
    for jc in (False, True):
        m = make_mpc(DT, {**SHORT, "joint_constraints": jc}, platform=robot)
        m.reset(U[0])
        traj = m.run(U)
        _inside(traj, robot.envelope())
        run = robot.drive(t, traj.pose, start=robot.start_actuators(traj.pose[0]))
        report[jc] = (run.safety.samples_limited, m.stats.fallbacks, m.params()["joint_constraints"])
    assert report[False][0] > 0  # without them the joint-space filter has to act ...
    assert report[True][0] == 0  # ... with them it never does
    # and the MPC itself rarely falls back: on this input, beyond the envelope on all six axes,
    # the roll rate bound moves with the aircraft's roll rate faster than the cabin can follow,
    # and a few sway/roll QPs in a row are infeasible (the shifted previous plan carries on,
    # inside every limit): 8 of 600 channel-periods following the optimal filter, none without
    assert report[True][1] <= 0.02 * 4 * len(U) / m.nsub
    assert report[False][2] == "off" and "linearised" in report[True][2]


def test_joint_bounds_keep_every_actuator_within_its_limits_to_first_order():
    """Per-DoF bounds b: sum_j |J_ij| b_j <= (1 - margin) limit_i for every actuator, J the
    inverse-kinematics Jacobian; J itself agrees with a finite IK step (and with the
    velocity-product term, with a step along a velocity)."""
    from washout.cueing.mpc.joints import JointLimiter
    from washout.platform import get_platform

    robot = get_platform("irb7600")
    env = robot.envelope()
    lim = JointLimiter(robot, env.vel_max, env.acc_max, 0.2)
    rng = np.random.default_rng(4)
    for _ in range(5):
        pose = rng.uniform(-0.5, 0.5, 6) * env.pose_max
        vel = rng.uniform(-0.5, 0.5, 6) * env.vel_max
        J, c = lim.linearise(pose, vel)
        dt = 0.01  # the IK of a step along the velocity: q(p + v dt) - q(p) = J v dt + c dt^2 / 2
        q = robot.inverse(np.stack([pose, pose + vel * dt]))[0]
        np.testing.assert_allclose(q[1] - q[0], J @ vel * dt + 0.5 * c * dt * dt, atol=1e-6)
        vmax, amax = lim.bounds(
            pose, vel, rng.uniform(0, 1, 6) * env.vel_max, rng.uniform(0, 1, 6) * env.acc_max
        )
        assert np.all(np.abs(J) @ vmax <= 0.8 * robot.limits.vel * (1 + 1e-12))
        assert np.all(
            np.abs(J) @ amax + np.abs(c)
            <= 0.8 * robot.limits.acc * (1 + 1e-12) + 1e-3 * np.abs(J) @ env.acc_max
        )
        assert np.all(vmax <= env.vel_max) and np.all(amax <= env.acc_max)


# ------------------------------------------------------------------ worker thread (live form)
def test_worker_thread_plans_beside_the_loop():
    U = _random_input(600, 5, rot=False)
    m = _mpc(SMALL)
    m.start_worker()
    assert m._worker.wait_idle(5.0)  # the first MPC sample is planned from the reset state
    try:
        out = []
        for k, u in enumerate(U):
            out.append(m.step(u))
            if k % m.nsub == 0:
                assert m._worker.wait_idle(5.0)  # a test-only pause: give the solver its time
    finally:
        m.stop_worker()
    from washout.motion import CabinTrajectory

    traj = CabinTrajectory.from_states(DT * np.arange(len(U)), out)
    _inside(traj, SMALL)
    _continuous(traj, SMALL)
    s = m.stats.to_dict()
    assert s["failures"]["late"] == 0 and s["periods"]["mpc"] == 4 * len(U) // m.nsub
    # never waited on: a loop far faster than the solver stays inside the limits
    fast = _mpc(SMALL)
    with fast:
        fast.start_worker()
        states = [fast.step(u) for u in U]
    _inside(CabinTrajectory.from_states(DT * np.arange(len(U)), states), SMALL)


def test_worker_reset_never_waits_for_a_solve_in_flight():
    import threading

    m = _mpc(SMALL)
    gate, entered = threading.Event(), threading.Event()
    real = m._solve_all

    def held(*args):  # the first solve is held until the gate opens
        entered.set()
        gate.wait(10.0)
        return real(*args)

    m._solve_all = held
    m.start_worker()  # posts the first MPC sample: the worker holds it at the gate
    try:
        assert entered.wait(5.0)
        worker, thread = m._worker, m._worker._thread
        m.reset(np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]))  # returns with that solve still in flight
        assert m._worker is worker and thread.is_alive() and worker._busy and not gate.is_set()
        gate.set()
        assert worker.wait_idle(5.0)
        assert worker._result[0] == worker._gen == 1  # the old run's plan was dropped, the new one made
        m.step(np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]))
        assert m.stats.failures["late"] == 0 and m.worker_running
    finally:
        gate.set()
        m.stop_worker()
    assert not m.worker_running and not thread.is_alive()


# ------------------------------------------------------------------ command line
def test_cli_run_mpc_with_preview(tmp_path, capsys):
    out = tmp_path / "o"
    assert (
        main(
            [
                "run",
                "--scenario",
                "surge_step",
                "--duration",
                "8",
                "--cueing",
                "mpc",
                "--preview",
                "--no-plots",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    metrics = json.loads((out / "metrics.json").read_text())
    p = metrics["cueing"]["parameters"]
    assert p["algorithm"] == "mpc" and p["reference"] == "preview" and p["stats"]["fallbacks"] == 0
    assert metrics["envelope_ok"] is True
    assert (
        main(
            [
                "run",
                "--scenario",
                "surge_step",
                "--cueing",
                "classical",
                "--preview",
                "--no-plots",
                "--out",
                str(tmp_path / "c"),
            ]
        )
        == 2
    )
    assert "--preview is for --cueing mpc only" in capsys.readouterr().err
