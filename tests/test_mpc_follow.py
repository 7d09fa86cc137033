"""Model-predictive cueing following the optimal washout filter (``w_follow``, ``w_follow_vel``).

With the follow weights the MPC's cost also penalises the cabin's deviation from the motion the
optimal washout filter run beside it is predicted to make over the horizon, and every loop
sample carries the filter's acceleration that the prediction did not foresee (capped by the
envelope's margins). These tests check that the constraints still hold, that a large weight
reproduces the filter, that zero weight leaves the MPC exactly as it was, and the three forms.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from test_mpc import DT, SHORT, SMALL, _close, _continuous, _inside, _random_input
from washout.cueing.mpc import MPCConfig, MpcCueing
from washout.cueing.optimal import OptimalWashout, design_owf
from washout.motion import CabinTrajectory
from washout.platform.limits import default_limits
from washout.units import DEG

FOLLOW = dict(w_follow=[300.0] * 6, w_follow_vel=[300.0] * 6)


def _mpc(limits=None, **kw) -> MpcCueing:
    return MpcCueing(DT, MPCConfig.from_dict({**SHORT, **kw}), limits)


@settings(max_examples=3, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), small=st.booleans())
def test_following_keeps_the_envelope_and_the_tilt_rate_bound(seed, small):
    lim = SMALL if small else default_limits()
    m = _mpc(lim, **FOLLOW)
    U = _random_input(1000, seed)
    out = m.run(U)
    _inside(out, lim)
    _continuous(out, lim)
    k = np.arange(1, len(U))
    w = U[((k - 1) // m.nsub) * m.nsub]
    lim_r = m.config.tilt_rate_limit
    for dof in (3, 4):  # as in test_mpc: within the bound, or moving back toward it
        r, prev = out.vel[1:, dof], out.vel[:-1, dof]
        assert np.all(r <= np.maximum(np.maximum(0, w[:, dof]) + lim_r, prev) + 1e-9)
        assert np.all(r >= np.minimum(np.minimum(0, w[:, dof]) - lim_r, prev) - 1e-9)


def _gentle(n: int, seed: int) -> np.ndarray:
    """Smooth, small input: the optimal filter's motion stays well inside the default envelope
    and its roll and pitch rates below the MPC's tilt-rate bound."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(n)
    U = np.zeros((n, 6))
    for i, amp in enumerate([0.15, 0.3, 0.3, 0.02, 0.01, 0.02]):
        f = rng.uniform(0.1, 0.6, 3)
        U[:, i] = amp * np.sin(2 * np.pi * f[:, None] * t[None, :] + rng.uniform(0, 6, (3, 1))).sum(axis=0)
    return U


def test_a_large_follow_weight_reproduces_the_optimal_filter():
    U = _gentle(1500, 4)
    owf = OptimalWashout.from_design(DT, design_owf(reduce=False), "full")
    ref = owf.run(U)
    big = _mpc(w_follow=[1e6] * 6, w_follow_vel=[1e6] * 6).run(U)
    alone = _mpc(w_follow=[0.0] * 6, w_follow_vel=[0.0] * 6).run(U)
    for d in range(6):
        span = np.ptp(ref.pose[:, d])
        assert span > 0
        err = np.max(np.abs(big.pose[:, d] - ref.pose[:, d]))
        assert err < 0.03 * span, (d, err, span)
    # the MPC on its own does something else
    assert np.max(np.abs(alone.pose - ref.pose)) > 10 * np.max(np.abs(big.pose - ref.pose))
    # the filter's shape within each MPC period: after the start (0.5 s) the acceleration
    # follows the filter's at every loop sample, not only its period means
    for d in range(6):
        err = np.max(np.abs(big.acc[50:, d] - ref.acc[50:, d]))
        assert err < 0.1 * np.ptp(ref.acc[:, d]), (d, err)


def test_zero_follow_weight_leaves_the_mpc_on_its_own():
    """With zero follow weights the motion does not depend on the filter beside the MPC (it is
    only the fallback); with the default weights it does."""
    U = _gentle(600, 2)
    other = OptimalWashout.from_design(DT, design_owf(heave={"gain": 0.25}, reduce=False), "full")
    zero = dict(w_follow=[0.0] * 6, w_follow_vel=[0.0] * 6)
    cfg = MPCConfig.from_dict({**SHORT, **zero})
    a = MpcCueing(DT, cfg).run(U)
    b = MpcCueing(DT, cfg, owf=other).run(U)
    np.testing.assert_array_equal(a.pose, b.pose)
    assert not MpcCueing(DT, cfg)._follows and MpcCueing(DT)._follows
    c = MpcCueing(DT, MPCConfig.from_dict(SHORT)).run(U)
    d = MpcCueing(DT, MPCConfig.from_dict(SHORT), owf=other).run(U)
    assert np.max(np.abs(c.pose[:, 2] - d.pose[:, 2])) > 1e-4


@pytest.mark.parametrize("preview", [False, True])
def test_following_streaming_equals_batch_and_explicit_state(preview):
    U = _random_input(600, 9)
    a = _mpc(SMALL, preview=preview, **FOLLOW)
    batch = a.run(U)
    b = _mpc(SMALL, preview=preview, **FOLLOW)
    fut = (lambda k: U[k + 1 :]) if preview else (lambda k: None)
    half = 263  # inside an MPC period: the innovation's state travels with it
    first = [b.step(U[k], future=fut(k)) for k in range(half)]
    c = b.with_state(b.state)
    rest = [c.step(U[k], future=fut(k)) for k in range(half, len(U))]
    steps = first + rest
    _close(np.array([s.pose for s in steps]), batch.pose)
    _close(np.array([s.acc for s in steps]), batch.acc)
    np.testing.assert_array_equal(_mpc(SMALL, preview=preview, **FOLLOW).run(U).acc, batch.acc)


def test_following_starts_settled():
    u0 = np.array([1.0, -0.5, 0.2, 0.0, 0.0, 0.0])
    m = _mpc(**FOLLOW)
    m.reset(u0)
    out = m.run(np.repeat(u0[None, :], 300, axis=0))
    assert np.max(np.abs(out.vel)) < 1e-9 and np.max(np.abs(out.acc)) < 1e-9
    assert out.pose[0, 4] > 1 * DEG  # tilted for the sustained surge from the first sample


def _inside_continuous_never_late(states, m) -> None:
    traj = CabinTrajectory.from_states(DT * np.arange(len(states)), states)
    _inside(traj, SMALL)
    _continuous(traj, SMALL)
    assert m.stats.to_dict()["failures"]["late"] == 0


def test_following_with_the_worker_thread():
    U = _random_input(400, 5, rot=False)
    m = _mpc(SMALL, **FOLLOW)
    with m:
        m.start_worker()
        assert m._worker.wait_idle(5.0)
        out = []
        for k, u in enumerate(U):
            out.append(m.step(u))
            if k % m.nsub == 0:
                assert m._worker.wait_idle(5.0)
    _inside_continuous_never_late(out, m)


def test_starting_the_worker_mid_period_hands_over_the_exact_state(monkeypatch):
    """Offline (inline solves, loop-rate departure on) and then the worker thread from a sample
    inside an MPC period: the worker's first plan is for the state that period really ends in."""
    import washout.cueing.mpc as mpc_mod

    posted = []
    post = mpc_mod._Worker.post

    def spy(self, period, xs, *a):
        posted.append([x.copy() for x in xs])
        return post(self, period, xs, *a)

    monkeypatch.setattr(mpc_mod._Worker, "post", spy)
    U = _random_input(300, 8, rot=False)
    m = _mpc(SMALL, **FOLLOW)
    out = [m.step(u) for u in U[:102]]  # 102: inside the 26th MPC period
    assert m._sub != 0 and m._inno is not None and np.any(m._inno[2] != 0)
    with m:
        m.start_worker()
        assert m._worker.wait_idle(5.0)
        k = 102
        while m._sub != 0:  # to the end of that period
            out.append(m.step(U[k]))
            k += 1
        for x, ch in zip(posted[0], m.channels):
            np.testing.assert_allclose(x, ch.x, rtol=0, atol=1e-12)
        for j in range(k, len(U)):
            out.append(m.step(U[j]))
            if j % m.nsub == 0:
                assert m._worker.wait_idle(5.0)
    _inside_continuous_never_late(out, m)


@pytest.mark.parametrize("lead, settle", [(0, False), (4, False), (0, True)])
def test_followed_motion_maps_equal_the_filter_simulated(lead, settle):
    """The followed motion comes from linear maps of the filter's state and input
    (``OptimalWashout.prediction_maps``); they equal simulating the filter over the horizon."""
    m = _mpc(**FOLLOW)
    rng = np.random.default_rng(3)
    m._owf.run(_random_input(400, 1))  # some state
    u = rng.normal(size=6) * [1, 1, 1, 0.1, 0.1, 0.1]
    got = m._follow_targets(u, None, lead, settle)
    n = lead + m.N * m.nsub
    Y = m._owf.predict(m._continuation(u, None, n, settle))
    idx = lead + m.nsub * np.arange(1, m.N + 1) - 1
    for ch, yc in zip(m.channels, got):
        d = list(ch.model.dofs)
        z = np.empty((m.N, 2 * ch.nd))
        z[:, 0::2], z[:, 1::2] = Y[idx][:, d], Y[idx][:, [6 + k for k in d]]
        np.testing.assert_allclose(yc, z.reshape(-1), rtol=0, atol=1e-12 * max(1.0, np.abs(z).max()))
