"""The chain end to end: batch and streaming agree, metrics are sane and JSON-safe."""
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from washout.evaluation import false_cue_mask, felt_cue_fraction, felt_cue_mask, perception_metrics
from washout.motion import CabinTrajectory
from washout.perception import telban_cardullo
from washout.pipeline import Pipeline, run_chain
from washout.scenarios import available, make_trace

SYNTH = ["surge_step", "pitch_doublet", "roll_sine", "coordinated_turn"]


@pytest.mark.parametrize("name", SYNTH)
def test_classical_inside_envelope(name):
    assert run_chain(make_trace(name)).metrics.envelope_ok


@pytest.mark.parametrize("name", ["surge_step", "pitch_doublet"])
def test_classical_better_than_no_motion(name):
    # (not on the roll scenarios: a cabin roll leaks gravity into a false sway cue that a
    # coordinated aircraft roll does not have; docs/classical.md gives the numbers)
    tr = make_trace(name)
    res = run_chain(tr)
    # with no motion at all the simulator pilot senses only 1 g at rest
    ves = telban_cardullo()
    still = ves.sense(np.tile([0, 0, -9.81], (tr.n, 1)), np.zeros((tr.n, 3)), tr.dt)
    base = perception_metrics(tr.t, res.sensed_aircraft, still, ves)
    err = sum(res.metrics.perception[a]["rmse"] / ves.threshold(a) for a in res.metrics.perception)
    err0 = sum(base[a]["rmse"] / ves.threshold(a) for a in base)
    assert err < err0


def test_streaming_equals_batch():
    tr = make_trace("coordinated_turn", duration=10.0)
    res = run_chain(tr)
    p = Pipeline(tr.dt)
    outs = [p.step(f, w) for f, w in zip(tr.f, tr.w)]
    assert np.max(np.abs(np.array([o.sensed_sim for o in outs]) - res.sensed_sim)) < 1e-9
    assert np.max(np.abs(np.array([o.sensed_aircraft for o in outs]) - res.sensed_aircraft)) < 1e-9
    assert np.max(np.abs(np.array([o.cabin.pose for o in outs]) - res.cabin.pose)) < 1e-9
    p.reset()
    again = p.step(tr.f[0], tr.w[0])
    np.testing.assert_allclose(again.sensed_sim, outs[0].sensed_sim, atol=1e-12)


def test_metrics_json_safe_and_complete():
    res = run_chain(make_trace("surge_step"))
    d = json.loads(json.dumps(res.metrics.to_dict(), allow_nan=False))
    for axis in ("fx", "fy", "fz", "p", "q", "r"):
        assert set(d["perception"][axis]) >= {
            "rmse",
            "correlation",
            "max_abs_error",
            "false_cue_fraction",
            "felt_cue_fraction",
            "aircraft_cue_fraction",
            "iae",
        }
    for dof in ("x", "y", "z", "roll", "pitch", "yaw"):
        assert set(d["platform"][dof]) >= {"max_abs", "max_abs_velocity", "max_abs_acceleration"}
    assert d["perception"]["fy"]["correlation"] is None  # no sway signal: undefined, not NaN
    assert d["perception"]["fx"]["correlation"] > 0.5
    assert d["objective"] > 0


def test_identical_motion_scores_perfectly():
    tr = make_trace("roll_sine")
    ves = telban_cardullo()
    s = ves.sense(tr.f, tr.w, tr.dt)
    m = perception_metrics(tr.t, s, s, ves)
    assert m["p"]["rmse"] == 0 and m["p"]["correlation"] == pytest.approx(1.0)
    assert m["p"]["false_cue_fraction"] == 0
    # the roll sine is felt in the aircraft, and every felt sample is felt in the simulator
    assert m["p"]["aircraft_cue_fraction"] > 0.1 and m["p"]["felt_cue_fraction"] == 1.0
    # no motion: nothing the aircraft pilot feels is felt
    rest = ves.sense(np.tile([0.0, 0.0, -9.81], (tr.n, 1)), np.zeros((tr.n, 3)), tr.dt)
    m0 = perception_metrics(tr.t, s, rest, ves)
    assert m0["p"]["felt_cue_fraction"] == 0.0 and m0["p"]["false_cue_fraction"] == 0.0
    # the sway the aircraft never feels has no felt-cue fraction (no cue to reproduce)
    assert m0["fx"]["aircraft_cue_fraction"] == 0.0 and np.isnan(m0["fx"]["felt_cue_fraction"])


def test_false_cue_definition():
    th = 1.0
    ac = np.array([0.0, 2.0, 2.0, -2.0, 0.5])
    sim = np.array([1.5, 1.5, -1.5, -1.5, 0.5])
    # felt with aircraft below threshold; right; opposite sign; right; not felt
    assert false_cue_mask(sim, ac, th).tolist() == [True, False, True, False, False]
    # felt in the aircraft: samples 1, 2, 3; felt in the simulator with its sign: 1 and 3
    assert felt_cue_mask(sim, ac, th).tolist() == [False, True, False, True, False]
    assert felt_cue_fraction(sim, ac, th) == pytest.approx(2 / 3)
    assert np.isnan(felt_cue_fraction(sim, np.zeros(5), th))


@settings(max_examples=60, deadline=None)
@given(
    arrays(float, 40, elements=st.floats(-5, 5)),
    arrays(float, 40, elements=st.floats(-5, 5)),
    st.floats(0.05, 3.0),
)
def test_felt_and_false_cues_partition_the_simulator_cues(ac, sim, th):
    """Every simulator sample felt (|sim| > th) is either the aircraft's cue, felt right, or a
    false cue; never both. The felt fraction is a fraction of the aircraft's felt samples."""
    felt, false = felt_cue_mask(sim, ac, th), false_cue_mask(sim, ac, th)
    assert not np.any(felt & false)
    assert np.array_equal(felt | false, np.abs(sim) > th)
    frac = felt_cue_fraction(sim, ac, th)
    n = np.count_nonzero(np.abs(ac) > th)
    assert (np.isnan(frac) and n == 0) or (0.0 <= frac <= 1.0 and frac * n == pytest.approx(np.count_nonzero(felt)))
    assert felt_cue_fraction(ac, ac, th) in (1.0,) or n == 0


def test_envelope_violation_detected():
    from washout.platform.limits import default_limits

    t = np.arange(100) * 0.01
    pose = np.zeros((100, 6))
    pose[50:, 0] = 1.0  # 1 m jump: outside +-0.6 m and far too fast
    rep = default_limits().check(CabinTrajectory.from_poses(t, pose))
    assert not rep.ok and not rep.per_dof["x"]["pose_ok"] and not rep.per_dof["x"]["velocity_ok"]
    assert rep.per_dof["y"]["pose_ok"]


def test_scenarios_listed():
    names = [i.name for i in available()]
    assert set(SYNTH) <= set(names)


def test_streaming_survives_corrupt_samples():
    tr = make_trace("pitch_doublet", duration=5.0)
    p = Pipeline(tr.dt)
    outs = []
    for k, (f, w) in enumerate(zip(tr.f, tr.w)):
        if k % 50 == 7:
            f = np.array([np.nan, np.inf, 0.0])
        outs.append(p.step(f, w))
    assert p.nonfinite_inputs == len(range(7, tr.n, 50))
    for o in outs:
        assert np.all(np.isfinite(o.cabin.pose)) and np.all(np.isfinite(o.sensed_aircraft))
        assert np.all(np.isfinite(o.sensed_sim))
