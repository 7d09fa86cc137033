"""Platform-aware sizing (issue 13 item 1): designs sized to an envelope use it up to the target."""
import numpy as np
import pytest

from washout.cli import main
from washout.cueing import make_cueing
from washout.cueing.classical import ClassicalConfig
from washout.cueing.optimal import OWFConfig
from washout.cueing.sizing import bryson_rescale, envelope_use, per_dof_use, size_classical, size_optimal
from washout.errors import ConfigError
from washout.platform.limits import PlatformLimits, default_limits
from washout.scenarios import make_trace


def _env(scale):
    d = default_limits()
    return PlatformLimits(d.pose_min * scale, d.pose_max * scale, d.vel_max * scale, d.acc_max * scale, source="test")


def test_bryson_rescale_is_inverse_square_and_identity_on_the_reference():
    cfg = OWFConfig()
    same = bryson_rescale(cfg, default_limits())
    for ch in ("surge_pitch", "sway_roll", "heave", "yaw"):
        assert getattr(same, ch).to_dict() == pytest.approx(getattr(cfg, ch).to_dict(), rel=1e-12)
    half = bryson_rescale(cfg, _env(0.5))
    assert half.surge_pitch.r_pos == pytest.approx(4 * cfg.surge_pitch.r_pos)
    assert half.heave.r_acc == pytest.approx(4 * cfg.heave.r_acc)
    assert half.yaw.r_angle == pytest.approx(4 * cfg.yaw.r_angle)
    assert half.surge_pitch.q_f == cfg.surge_pitch.q_f            # perception weights untouched


def test_envelope_use_names_the_binding_limit():
    from washout.motion import CabinTrajectory

    t = np.arange(5) * 0.1
    pose = np.zeros((5, 6))
    pose[2, 2] = 0.2                                                  # z at half its 0.4 m range
    traj = CabinTrajectory(t, pose, np.zeros((5, 6)), np.zeros((5, 6)))
    assert envelope_use(traj, default_limits()) == (pytest.approx(0.5), "z position")
    assert per_dof_use(traj, default_limits())[2] == pytest.approx(0.5)


@pytest.mark.parametrize("kind", ["classical", "optimal"])
def test_sized_design_uses_the_envelope_up_to_the_target(kind):
    tr = make_trace("surge_step")
    env = _env(0.5)
    fn = size_classical if kind == "classical" else size_optimal
    res = fn(env, [tr], target=0.7, iters=7)
    use = res.use["surge_step"]
    assert 0.45 < use <= 0.7 + 1e-9, (use, res.binding)
    # independent check: run the sized configuration through the registry's factory
    cue = make_cueing(kind, tr.dt, params={kind: res.config.to_dict()} if kind == "classical"
                      else {"optimal": res.config.to_dict()})
    from washout.cueing import cueing_input
    from washout.scaling import Scaling

    U = Scaling()(cueing_input(tr.f, tr.w))
    cue.reset(U[0])
    assert envelope_use(cue.run(U, tr.t), env)[0] == pytest.approx(use, rel=1e-6)


def test_sizing_errors():
    tr = make_trace("surge_step")
    with pytest.raises(ConfigError, match="at least one training flight"):
        size_classical(default_limits(), [])
    with pytest.raises(ConfigError, match="target use"):
        size_classical(default_limits(), [tr], target=1.5)


def test_design_classical_for_a_platform_writes_a_runnable_file(tmp_path, capsys):
    out = tmp_path / "classical.toml"
    assert main(["design", "classical", "--platform", "hexapod", "--scenarios", "surge_step",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "sized to hexapod's envelope" in text and "surge_step" in text
    cfg = ClassicalConfig.from_dict(__import__("tomllib").loads(out.read_text())["classical"])
    assert cfg.hp_omega != ClassicalConfig().hp_omega
    assert main(["design", "classical", "--out", str(tmp_path / "x.toml")]) == 2   # needs --platform


def test_classical_sizing_lowers_the_gain_where_only_a_gain_can_keep_the_acceleration():
    """A high-pass passes a step's onset unchanged: with a 20x smaller acceleration limit no
    frequency keeps the cabin inside, so the sizing lowers the gain (never above 1)."""
    d = default_limits()
    env = PlatformLimits(d.pose_min, d.pose_max, d.vel_max, d.acc_max * 0.05, source="test")
    tr = make_trace("surge_step")
    res = size_classical(env, [tr], target=0.7, iters=6)
    assert res.factor["gain_x"] < 0.5
    assert all(0 < res.factor[f"gain_{d}"] <= 1 for d in ("x", "y", "z", "roll", "pitch", "yaw"))
    assert res.use["surge_step"] <= 0.7 + 1e-9
    assert res.config.hp_gain[0] == pytest.approx(res.factor["gain_x"])
    # the tilt coordination is bounded to the platform's angular range
    assert res.config.tilt_max <= 0.6 * 0.7 * d.pose_max[4] + 1e-12


def test_classical_gain_scales_the_high_pass_motion_exactly():
    """hp_gain / rot_gain multiply the high-passed motion (linear filters; tilt untouched)."""
    from washout.cueing import cueing_input
    from washout.scaling import Scaling

    tr = make_trace("pitch_doublet")
    U = Scaling()(cueing_input(tr.f, tr.w))
    U[:, :2] = 0.0                                              # no tilt coordination
    a = make_cueing("classical", tr.dt, params={}).run(U)
    b = make_cueing("classical", tr.dt, params={"hp_gain": [0.5, 0.5, 0.5], "rot_gain": [0.25, 0.25, 0.25]}).run(U)
    np.testing.assert_allclose(b.pose[:, :3], 0.5 * a.pose[:, :3], atol=1e-12)
    np.testing.assert_allclose(b.pose[:, 3:], 0.25 * a.pose[:, 3:], atol=1e-12)
    with pytest.raises(ConfigError, match="hp_gain"):
        ClassicalConfig(hp_gain=(1.0, 0.0, 1.0))


def test_training_traces_are_named_by_their_spec():
    from washout.cueing.sizing import TRAINING, training_traces

    (tr,) = training_traces(["surge_step@3"])
    assert tr.name == "surge_step@3"
    with pytest.raises(ConfigError, match="seed after '@'"):
        training_traces(["surge_step@x"])
    assert "turbulence" not in TRAINING                       # the library's turbulence flight is held out
    assert not {"takeoff", "landing"} & set(TRAINING)


def test_tilt_tradeoff_is_chosen_on_the_training_flights_and_reported():
    from washout.cueing.sizing import apply_tradeoff, choose_tilt_tradeoff

    tr = make_trace("pitch_doublet", duration=10.0)
    ch = choose_tilt_tradeoff(default_limits(), [tr], grid=(1.0, 8.0))
    rows = ch.table["surge_pitch"]
    assert [r["q_w_multiplier"] for r in rows] == [1.0, 8.0] and rows[0]["flights"] == 1
    # a heavier canal weight trades the sustained surge cue for the pitch-rate cue
    assert rows[1]["fx"] < rows[0]["fx"] and rows[1]["q"] >= rows[0]["q"]
    assert ch.multiplier["surge_pitch"] in (1.0, 8.0)
    assert ch.table["sway_roll"][0]["flights"] == 0 and ch.multiplier["sway_roll"] == 1.0  # no roll in it
    cfg = apply_tradeoff(OWFConfig(), ch)
    assert cfg.surge_pitch.q_w == pytest.approx(OWFConfig().surge_pitch.q_w * ch.multiplier["surge_pitch"])


def test_design_for_another_scaling_is_sized_for_it(tmp_path, capsys):
    """``washout design ... --scaling FILE`` sizes for that input scaling: run with it, the design
    uses the envelope up to the target, where the default-scaling design uses less."""
    import tomllib

    from washout.cueing import cueing_input
    from washout.platform import get_platform
    from washout.scaling import Scaling

    weak = tmp_path / "weak.toml"
    weak.write_text('[scaling]\npreset = "default"\nfx = {kind = "linear", gain = 0.125, limit = 3.0}\n')
    files = {}
    for name, extra in (("default", []), ("weak", ["--scaling", str(weak)])):
        files[name] = tmp_path / f"classical_{name}.toml"
        assert main(["design", "classical", "--platform", "hexapod", "--scenarios", "surge_step",
                     "--out", str(files[name]), *extra]) == 0
    capsys.readouterr()
    tr = make_trace("surge_step")
    env = get_platform("hexapod").envelope()
    U = Scaling.load(str(weak))(cueing_input(tr.f, tr.w))
    use = {}
    for name, path in files.items():
        cfg = tomllib.loads(path.read_text())["classical"]
        cue = make_cueing("classical", tr.dt, params={"classical": cfg})
        cue.reset(U[0])
        use[name] = envelope_use(cue.run(U, tr.t), env)[0]
    assert use["weak"] == pytest.approx(0.75, abs=0.05)
    assert use["default"] < use["weak"] - 0.05


def test_weaker_cue_gain_lowers_the_optimal_floor_and_still_uses_the_envelope():
    """A cue gain k makes every input k times smaller: the boldest factor falls by k^2 (0.1 for
    the default and for a stronger scaling), and the sizing still reaches the target use,
    which the fixed floor of 0.1 could not (use 0.08 on this flight)."""
    from washout.cueing import cueing_input
    from washout.cueing.sizing import OPTIMAL_FACTOR_RANGE, factor_floor
    from washout.scaling import Scaling

    tr = make_trace("surge_step")
    floor = OPTIMAL_FACTOR_RANGE[0]
    assert factor_floor([tr], Scaling()) == pytest.approx([floor] * 4)
    assert factor_floor([tr], Scaling.preset("paper")) == pytest.approx([floor] * 4)
    weak = Scaling().with_cue_gain(0.1)
    low = factor_floor([tr], weak)
    # surge/pitch carries the flight: its inputs are 0.1 times the default's
    assert low[0] == pytest.approx(floor * 0.01, rel=1e-9)
    env = _env(0.5)
    res = size_optimal(env, [tr], target=0.7, iters=10, scaling=weak)
    assert res.factor["surge_pitch"] < floor
    assert 0.6 < res.use["surge_step"] <= 0.7 + 1e-9, res.use
    cue = make_cueing("optimal", tr.dt, params={"optimal": res.config.to_dict()})
    U = weak(cueing_input(tr.f, tr.w))
    cue.reset(U[0])
    assert envelope_use(cue.run(U, tr.t), env)[0] == pytest.approx(res.use["surge_step"], rel=1e-6)
