"""Cubic scaling and limiting: the paper's boundary conditions (eq. 8) and coefficients."""
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from washout.errors import ConfigError
from washout.scaling import CubicScaling, Scaling


def test_worked_coefficients():
    # reference sheet section 4: X p2 = 0.15, p3 = -0.025; Y/Z p2 = -1/60, p3 = 1/1080
    s = Scaling()
    p1, p2, p3 = s.axes[0].coefficients
    assert (p1, p2, p3) == pytest.approx((1.0, 0.15, -0.025))
    p1, p2, p3 = s.axes[1].coefficients
    assert (p1, p2, p3) == pytest.approx((0.2, -1 / 60, 1 / 1080))
    assert s.axes[2].coefficients == pytest.approx(s.axes[1].coefficients)


@pytest.mark.parametrize("axis", range(6))
def test_four_boundary_conditions(axis):
    a = Scaling().axes[axis]
    h = 1e-6
    assert a(0.0) == 0.0
    assert a(a.x_amax) == pytest.approx(a.x_zmax, rel=1e-12)
    assert (a(h) - a(0.0)) / h == pytest.approx(a.s0, rel=1e-4)
    assert (a(a.x_amax) - a(a.x_amax - h)) / h == pytest.approx(a.s1, rel=1e-3, abs=1e-5)


def test_limit_and_odd_symmetry():
    a = Scaling().axes[0]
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


def test_from_dict_unknown_key():
    with pytest.raises(ConfigError, match="unknown scaling key"):
        Scaling.from_dict({"fw": {}})
    with pytest.raises(ConfigError, match="unknown scaling.fx key"):
        Scaling.from_dict({"fx": {"slope": 1}})
    s = Scaling.from_dict({"fx": {"x_zmax": 4.0}})
    assert s.axes[0].x_zmax == 4.0 and s.axes[0].x_amax == 6.0


@given(st.floats(allow_nan=True, allow_infinity=True), st.integers(0, 5))
def test_output_bounded_and_finite(x, axis):
    a = Scaling().axes[axis]
    y = float(a(x))
    assert np.isfinite(y) and abs(y) <= a.x_zmax + 1e-12


@given(st.floats(0, 10), st.floats(0, 10), st.integers(0, 5))
def test_monotonic(x1, x2, axis):
    a = Scaling().axes[axis]
    lo, hi = sorted((x1, x2))
    assert a(lo) <= a(hi) + 1e-12
