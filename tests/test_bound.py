"""The offline optimum (washout.evaluation.bound) and ``washout bound``.

References: the analytic tilt of a sustained surge (theta = asin(f / g)); the exact perception of
the returned motion (washout.perception.simulator.sense_cabin, no small angles) against the
programme's own linearised model; linearity of the programme when no constraint binds; the
envelope's limits as hard bounds (hypothesis); the actuator limits with joint constraints.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from washout.errors import ConfigError
from washout.evaluation.bound import OfflineConfig, load_config, offline_optimum
from washout.perception.vestibular import telban_cardullo
from washout.pipeline import Pipeline
from washout.platform.limits import PlatformLimits, default_limits
from washout.trace import Trace
from washout.units import G_MPS2

VES = telban_cardullo()
WIDE = PlatformLimits(
    pose_min=-np.array([5.0, 5.0, 5.0, 0.6, 0.6, 0.6]),
    pose_max=np.array([5.0, 5.0, 5.0, 0.6, 0.6, 0.6]),
    vel_max=np.full(6, 10.0),
    acc_max=np.full(6, 50.0),
    source="wide (test)",
)


def _u(n, **cols):
    u = np.zeros((n, 6))
    for k, v in cols.items():
        u[:, "fx fy fz p q r".split().index(k)] = v
    return u


def _trace(u, dt):
    n = u.shape[0]
    f = u[:, :3] + np.array([0.0, 0.0, -G_MPS2])
    return Trace(t=np.arange(n) * dt, f=f, w=u[:, 3:].copy(), name="test")


def test_sustained_surge_is_held_by_the_analytic_tilt():
    dt, n, fx = 0.01, 1001, 0.5
    opt = offline_optimum(_u(n, fx=fx), dt, WIDE, VES, OfflineConfig(end="rest"))
    th = opt.cabin.pose[:, 4]
    assert np.max(np.abs(th - math.asin(fx / G_MPS2))) < 2e-3
    assert np.max(np.abs(opt.cabin.pose[:, 0])) < 0.05  # no surge travel needed
    # starts and ends at rest
    for k in (0, -1):
        assert np.max(np.abs(opt.cabin.vel[k])) < 1e-6 and np.max(np.abs(opt.cabin.acc[k])) < 1e-6


def test_ends_at_rest_at_neutral_by_default():
    """A flight that ends in a sustained surge: by default the cabin is back at neutral, at rest,
    when it ends (a washout's end, not a parked cabin); end = "rest" leaves it tilted."""
    dt, n = 0.01, 1501
    t = np.arange(n) * dt
    u = _u(n, fx=np.where(t > 3.0, 1.0, 0.0))
    lim = default_limits()
    c = offline_optimum(u, dt, lim, VES).cabin
    assert np.max(np.abs(c.pose[-1])) < 1e-6 and np.max(np.abs(c.vel[-1])) < 1e-6
    parked = offline_optimum(u, dt, lim, VES, OfflineConfig(end="rest")).cabin
    assert parked.pose[-1, 4] > 0.05  # the sustained tilt, asin(1 / g)
    with pytest.raises(ConfigError, match="end"):
        OfflineConfig(end="home")


def _doublet(n, dt, amp=0.05):
    t = np.arange(n) * dt
    return amp * (np.exp(-(((t - 3.0) / 0.5) ** 2)) - np.exp(-(((t - 5.0) / 0.5) ** 2)))


def test_rate_pulse_is_reproduced_and_judged_like_an_algorithm():
    dt, n = 0.01, 1001
    u = _u(n, q=_doublet(n, dt), r=_doublet(n, dt))
    opt = offline_optimum(u, dt, WIDE, VES, OfflineConfig(end="rest"))  # tracking only
    # yaw is free; the pitch pulse tilts gravity into fx, which surge travel cancels to within
    # what the cost trades
    for j, floor in ((4, 0.995), (5, 0.9999)):
        assert np.corrcoef(opt.sensed[:, j], opt.reference[:, j])[0, 1] > floor
    pipe = Pipeline(dt, None, vestibular=VES, limits=WIDE, scaling=None)
    prep = pipe.prepare(_trace(u, dt))
    res = pipe.judge(prep, opt.cabin)
    assert res.metrics.perception["q"]["correlation"] > 0.99
    assert res.metrics.perception["r"]["correlation"] > 0.99
    with pytest.raises(ConfigError, match="samples"):
        pipe.judge(prep, offline_optimum(u[:500], dt, WIDE, VES).cabin)


def test_model_agrees_with_the_exact_perception_of_its_motion():
    """The linearised gravity and the resampling between steps: the programme's sensed signals
    against sense_cabin of the returned motion (tilts of several degrees)."""
    dt, n = 0.01, 1501
    t = np.arange(n) * dt
    u = _u(n, fx=1.2 * np.tanh(t - 4.0) + 0.4 * np.sin(1.3 * t), fy=0.6 * np.sin(0.7 * t),
           q=_doublet(n, dt, 0.08), p=_doublet(n, dt, -0.06))
    opt = offline_optimum(u, dt, default_limits(), VES)
    pipe = Pipeline(dt, None, vestibular=VES, limits=default_limits())
    _, _, sensed = pipe.sense_cabin(opt.cabin)
    rest = VES.sense(np.tile([0.0, 0.0, -G_MPS2], (n, 1)), np.zeros((n, 3)), dt)
    tb = np.arange(opt.sensed.shape[0]) * opt.step
    exact = np.column_stack([np.interp(tb, t, (sensed - rest)[:, j]) for j in range(6)])
    for j in range(5):  # fx fy fz p q (no yaw)
        scale = np.sqrt(np.mean(opt.sensed[:, j] ** 2))
        assert np.sqrt(np.mean((exact[:, j] - opt.sensed[:, j]) ** 2)) < 0.05 * scale + 1e-6
    assert opt.change < 1e-3  # the linearisation has converged to 0.06 deg


def test_linear_when_no_constraint_binds():
    dt, n = 0.01, 801
    u = _u(n, r=_doublet(n, dt))
    full = offline_optimum(u, dt, WIDE, VES)
    half = offline_optimum(u, dt, WIDE, VES, OfflineConfig(gain={"r": 0.5}))
    assert np.allclose(half.cabin.pose[:, 5], 0.5 * full.cabin.pose[:, 5], atol=1e-3 * np.ptp(full.cabin.pose[:, 5]))  # solver tolerance


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), amp=st.floats(0.5, 6.0))
def test_envelope_is_never_left(seed, amp):
    rng = np.random.default_rng(seed)
    dt, n = 0.02, 301
    k = np.arange(n)
    u = np.zeros((n, 6))
    for j in range(6):
        u[:, j] = sum(rng.normal() * np.sin(2 * np.pi * (i + 1) * k / n + rng.uniform(0, 6)) for i in range(4))
    u[:, :3] *= amp
    u[:, 3:] *= amp * 0.1
    lim = default_limits()
    cfg = OfflineConfig(margin=0.9, iterations=2)
    c = offline_optimum(u, dt, lim, VES, cfg).cabin
    tol = 1e-6
    assert np.all(c.pose <= lim.pose_max + tol) and np.all(c.pose >= lim.pose_min - tol)
    # acceleration is linear between the programme's steps (its bound holds everywhere); the
    # speed is bounded at the steps and halfway, so between them it can exceed by a hair
    assert np.all(np.abs(c.acc) <= 0.9 * lim.acc_max * (1 + 1e-4) + tol)
    assert np.all(np.abs(c.vel) <= 0.9 * lim.vel_max * 1.01 + tol)


def test_joint_constraints_keep_the_actuators_inside_their_limits():
    from washout.platform import get_platform

    plat = get_platform("irb7600")
    dt, n = 0.01, 601
    t = np.arange(n) * dt
    u = _u(n, fx=3.0 * np.sin(1.5 * t), fy=3.0 * np.cos(1.1 * t), fz=2.0 * np.sin(2.0 * t),
           q=0.3 * np.sin(1.7 * t), p=0.3 * np.cos(1.9 * t), r=0.3 * np.sin(1.3 * t))
    env = plat.envelope()
    opt = offline_optimum(u, dt, env, VES, OfflineConfig(joint_constraints=True, iterations=3), platform=plat)
    assert opt.joint_constraints
    q, status = plat.inverse(opt.cabin.pose)
    assert np.all(np.asarray(status) == 0)
    qd = np.gradient(np.asarray(q, float), dt, axis=0)
    assert np.all(np.abs(qd) <= np.asarray(plat.limits.vel) * 1.0 + 1e-6)
    pipe = Pipeline(dt, None, vestibular=VES, platform=plat)
    res = pipe.judge(pipe.prepare(_trace(u, dt)), opt.cabin)
    assert res.platform_run.safety.limited_by.get("speed", 0) == 0


@pytest.mark.parametrize(
    "bad, msg",
    [
        ({"stepp": 0.1}, "unknown offline key"),
        ({"gain": {"fw": 1.0}}, "unknown axis 'fw'"),
        ({"weights": [1, 1, -1, 1, 1, 1]}, "weights fz"),
        ({"weights": [1, 2]}, "6 numbers"),
        ({"margin": 0.0}, "margin"),
        ({"iterations": 0}, "iterations"),
        ({"free_offset": "yes"}, "free_offset"),
    ],
)
def test_bad_options_are_one_line_errors(bad, msg):
    with pytest.raises(ConfigError, match=msg):
        OfflineConfig.from_dict(bad)


def test_bad_input_and_zero_weights():
    with pytest.raises(ConfigError, match="finite"):
        offline_optimum(np.full((10, 6), np.nan), 0.01, WIDE, VES)
    with pytest.raises(ConfigError, match="weight"):
        offline_optimum(np.zeros((10, 6)), 0.01, WIDE, VES, OfflineConfig(weights=0.0))


def test_config_file_errors_name_the_file(tmp_path):
    p = tmp_path / "off.toml"
    p.write_text("[offline]\nstep = 0.05\nweights = {fz = 10}\n")
    assert load_config(p).weights == (1.0, 1.0, 10.0, 1.0, 1.0, 1.0)
    p.write_text("[offline]\nsteps = 0.05\n")
    with pytest.raises(ConfigError, match="off.toml"):
        load_config(p)


def test_cli_bound_writes_a_run_folder(tmp_path, capsys):
    from washout.cli import main

    out = tmp_path / "b"
    assert main(["bound", "--scenario", "surge_step", "--duration", "8", "--no-plots", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["cueing"]["algorithm"] == "offline-optimum"
    assert m["cueing"]["parameters"]["solver_status"].startswith("Solved")
    assert m["perception"]["fx"]["correlation"] > 0.9
    bad = tmp_path / "bad.toml"
    bad.write_text("[offline]\nweigths = 1\n")
    capsys.readouterr()
    assert main(["bound", "--scenario", "surge_step", "--params", str(bad), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.toml" in err[0] and "weigths" in err[0]
