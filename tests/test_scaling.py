"""Scaling and limiting per axis: the paper's cubic (eq. 8-10, worked values), linear, none; defaults never amplify.

The tests of the paper's cubic request it explicitly (``Scaling.preset("paper")``): since issue 13
the default no longer uses the paper's X cubic, which amplifies.
"""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from washout.errors import ConfigError
from washout.scaling import CubicScaling, LinearScaling, NoScaling, Scaling

PAPER = Scaling.preset("paper")


def test_worked_coefficients():
    # reference sheet section 4: X p2 = 0.15, p3 = -0.025; Y/Z p2 = -1/60, p3 = 1/1080
    p1, p2, p3 = PAPER.axes[0].coefficients
    assert (p1, p2, p3) == pytest.approx((1.0, 0.15, -0.025))
    p1, p2, p3 = PAPER.axes[1].coefficients
    assert (p1, p2, p3) == pytest.approx((0.2, -1 / 60, 1 / 1080))
    assert PAPER.axes[2].coefficients == pytest.approx(PAPER.axes[1].coefficients)


def test_paper_x_cubic_amplifies_as_the_issue_measured():
    # issue 13: x1.125 at 1 m/s^2 and x1.225 at 3 m/s^2 (from p1 = 1, p2 = 0.15, p3 = -0.025)
    x = PAPER.axes[0]
    assert float(x(1.0)) == pytest.approx(1.125, rel=1e-12)
    assert float(x(3.0)) / 3.0 == pytest.approx(1.225, rel=1e-12)
    assert PAPER.amplifies() == ["fx"]
    assert x.max_slope == pytest.approx(1.3)          # slope p1 + 2 p2 x + 3 p3 x^2 peaks at x = 2
    assert x.max_gain == pytest.approx(1.225)         # y / x peaks at x = 3


@pytest.mark.parametrize("axis", range(6))
def test_four_boundary_conditions(axis):
    a = PAPER.axes[axis]
    h = 1e-6
    assert a(0.0) == 0.0
    assert a(a.x_amax) == pytest.approx(a.x_zmax, rel=1e-12)
    assert (a(h) - a(0.0)) / h == pytest.approx(a.s0, rel=1e-4)
    assert (a(a.x_amax) - a(a.x_amax - h)) / h == pytest.approx(a.s1, rel=1e-3, abs=1e-5)


def test_limit_and_odd_symmetry():
    a = PAPER.axes[0]
    x = np.array([-100.0, -6.0, -3.0, 3.0, 6.0, 100.0, np.inf, -np.inf])
    y = a(x)
    assert y[0] == -6.0 and y[5] == 6.0 and y[6] == 6.0 and y[7] == -6.0
    assert y[2] == -y[3]


def test_non_monotonic_rejected():
    with pytest.raises(ConfigError, match="not monotonic"):
        CubicScaling(x_amax=6.0, x_zmax=0.8, s0=1.0, s1=1.0)


@pytest.mark.parametrize("kw, match", [({"x_amax": -1.0}, "x_amax > 0"), ({"s0": float("nan")}, "finite"),
                                       ({"s1": -0.1}, "slopes")])
def test_bad_parameters(kw, match):
    base = dict(x_amax=6.0, x_zmax=6.0, s0=1.0, s1=0.1)
    with pytest.raises(ConfigError, match=match):
        CubicScaling(**{**base, **kw})


@pytest.mark.parametrize("kw, match", [({"gain": -0.5}, "gain must be >= 0"), ({"limit": 0.0}, "limit must be > 0"),
                                       ({"gain": float("inf")}, "finite"), ({"limit": True}, "finite number")])
def test_bad_linear_parameters(kw, match):
    with pytest.raises(ConfigError, match=match):
        LinearScaling(**{**dict(gain=0.5, limit=3.0), **kw})


def test_linear_and_none_laws():
    a = LinearScaling(0.5, 3.0)
    assert a(np.array([-10.0, -2.0, 0.0, 4.0, 6.0, 8.0, np.inf, np.nan])).tolist() == [-3.0, -1.0, 0.0, 2.0, 3.0, 3.0,
                                                                                      3.0, 0.0]
    assert a.x_amax == 6.0 and a.s0 == a.s1 == 0.5
    n = NoScaling()
    assert n(np.array([-7.5, 0.0, 1e6])).tolist() == [-7.5, 0.0, 1e6]
    assert float(n(np.nan)) == 0.0


def test_default_is_per_axis_and_documented():
    d = Scaling().to_dict()
    assert d["fx"] == {"kind": "linear", "gain": 0.5, "limit": 3.0}
    assert d["fz"]["kind"] == "linear"
    assert d["fy"]["kind"] == "cubic" and d["p"]["kind"] == "cubic"
    assert Scaling().amplifies() == []


def test_from_dict_unknown_key():
    with pytest.raises(ConfigError, match="unknown scaling key"):
        Scaling.from_dict({"fw": {}})
    with pytest.raises(ConfigError, match="unknown scaling.fx key"):
        Scaling.from_dict({"fx": {"slope": 1}})
    with pytest.raises(ConfigError, match="unknown scaling.fx key.*for kind 'linear'"):
        Scaling.from_dict({"fx": {"kind": "linear", "gain": 0.5, "limit": 3.0, "s0": 1.0}})
    with pytest.raises(ConfigError, match="kind must be one of"):
        Scaling.from_dict({"q": {"kind": "quadratic"}})
    with pytest.raises(ConfigError, match="unknown scaling preset"):
        Scaling.from_dict({"preset": "papers"})
    with pytest.raises(ConfigError, match="enabled must be true or false"):
        Scaling.from_dict({"enabled": "yes"})
    with pytest.raises(ConfigError, match=r"scaling.p \(kind 'linear'\) needs limit"):
        Scaling.from_dict({"p": {"kind": "linear", "gain": 0.5}})


def test_from_dict_merges_per_axis():
    # cubic keys on an axis whose default is linear: the paper's cubic of that axis, merged
    s = Scaling.from_dict({"fx": {"x_zmax": 4.0}})
    assert isinstance(s.axes[0], CubicScaling) and s.axes[0].x_zmax == 4.0 and s.axes[0].x_amax == 6.0
    s = Scaling.from_dict({"preset": "paper", "fz": {"kind": "linear", "gain": 0.4, "limit": 2.0},
                           "r": {"kind": "none"}, "fy": {"s0": 0.3}})
    assert s.axes[0] == PAPER.axes[0]
    assert s.axes[2] == LinearScaling(0.4, 2.0) and isinstance(s.axes[5], NoScaling)
    assert s.axes[1].s0 == 0.3 and s.axes[1].x_zmax == 0.8
    assert Scaling.from_dict({"fx": {"limit": 2.0}}).axes[0] == LinearScaling(0.5, 2.0)


def test_round_trip_and_presets():
    for name in ("default", "paper", "none"):
        s = Scaling.preset(name)
        assert Scaling.from_dict(s.to_dict()) == s
        assert Scaling.from_dict(name) == s
    u = np.array([[2.0, -1.0, 0.7, 0.3, -0.2, 0.1]])
    assert np.array_equal(Scaling.preset("none")(u), u)


def test_load_toml(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[scaling]\npreset = "paper"\nfx = {kind = "linear", gain = 0.6, limit = 2.5}\n')
    s = Scaling.load(p)
    assert s.axes[0] == LinearScaling(0.6, 2.5) and s.axes[1] == PAPER.axes[1]
    assert Scaling.load("paper") == PAPER and Scaling.load(None) == Scaling()
    bad = tmp_path / "bad.toml"
    bad.write_text('[scaling]\nfx = {kind = "linear", gain = -0.6}\n')
    with pytest.raises(ConfigError, match=r"bad.toml: scaling.fx"):
        Scaling.load(bad)
    with pytest.raises(ConfigError, match="preset name|toml"):
        Scaling.load("cubic")


def test_frozen():
    with pytest.raises(AttributeError):
        Scaling().enabled = False
    with pytest.raises(AttributeError):
        LinearScaling(0.5, 3.0).gain = 2.0


def test_vectorised_equals_per_axis():
    rng = np.random.default_rng(3)
    U = rng.normal(scale=4.0, size=(200, 6))
    for s in (Scaling(), PAPER):
        Y = s(U)
        for i, a in enumerate(s.axes):
            np.testing.assert_array_equal(Y[:, i], a(U[:, i]))


@given(st.floats(allow_nan=True, allow_infinity=True), st.integers(0, 5), st.sampled_from(["default", "paper"]))
def test_output_bounded_and_finite(x, axis, preset):
    a = Scaling.preset(preset).axes[axis]
    y = float(a(x))
    assert np.isfinite(y) and abs(y) <= a.x_zmax + 1e-12


@given(st.floats(0, 10), st.floats(0, 10), st.integers(0, 5), st.sampled_from(["default", "paper"]))
def test_monotonic(x1, x2, axis, preset):
    a = Scaling.preset(preset).axes[axis]
    lo, hi = sorted((x1, x2))
    assert a(lo) <= a(hi) + 1e-12


@given(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6), st.integers(0, 5))
def test_default_never_amplifies(x1, x2, axis):
    """No default axis amplifies: |y| <= |x| for every input, and no secant slope above 1."""
    a = Scaling().axes[axis]
    y1, y2 = float(a(x1)), float(a(x2))
    assert abs(y1) <= abs(x1) * (1 + 1e-12)
    assert np.sign(y1) in (0.0, np.sign(x1))
    if x1 != x2:
        assert abs(y2 - y1) <= abs(x2 - x1) * (1 + 1e-9) + 1e-12
    assert float(a.slope(x1)) <= 1.0 + 1e-12


@given(
    st.floats(-1e4, 1e4), st.integers(0, 5), st.sampled_from(["default", "paper"]), st.floats(0.01, 1.0)
)
def test_cue_gain_scales_every_axis_output(x, axis, preset, k):
    """cue_gain = k is the base law times k, at every input, on every axis (so it never
    amplifies what the base does not)."""
    base = Scaling.preset(preset)
    scaled = Scaling.from_dict({"preset": preset, "cue_gain": k})
    assert float(scaled.axes[axis](x)) == pytest.approx(k * float(base.axes[axis](x)), rel=1e-9, abs=1e-12)
    if preset == "default":
        assert scaled.amplifies() == []


def test_cue_gain_config_and_errors(tmp_path):
    s = Scaling.from_dict({"cue_gain": 0.25, "fx": {"kind": "linear", "gain": 0.4, "limit": 2.0}})
    assert s.axes[0] == LinearScaling(0.1, 0.5)  # after the axis table
    assert s.axes[3] == CubicScaling(3.14, 1.57 * 0.25, 0.785 * 0.25, 0.1 * 0.25)
    assert Scaling.from_dict(s.to_dict()) == s  # the scaled laws round-trip without the key
    assert Scaling().with_cue_gain(1.0) == Scaling()
    p = tmp_path / "weak.toml"
    p.write_text("[scaling]\ncue_gain = 0.5\n")
    assert Scaling.load(p) == Scaling().with_cue_gain(0.5)
    for bad in (0.0, 1.5, -0.1, "half", True, float("nan")):
        with pytest.raises(ConfigError, match="cue_gain"):
            Scaling.from_dict({"cue_gain": bad})
    with pytest.raises(ConfigError, match="axis r .*kind 'none'"):
        Scaling.from_dict({"cue_gain": 0.5, "r": {"kind": "none"}})
    p.write_text("[scaling]\ncue_gain = 2\n")
    with pytest.raises(ConfigError, match="weak.toml"):
        Scaling.load(p)
