"""Vestibular models against their analytic transfer functions and published values.

Published values: Telban & Cardullo (NASA CR-2005-213747) otolith DC gain 0.4 and k_o = 50 in
the pole/zero form (reference sheet, section 3, erratum of the paper's Table 1); canal mid-band
gain 1 and high-frequency gain tau_L / tau_2 = 12; Reid & Nahon (1985) thresholds.
"""
import control
import numpy as np
import pytest

from washout.errors import ConfigError
from washout.perception import get_model, reid_nahon, telban_cardullo
from washout.perception.vestibular import Canal, Otolith
from washout.units import DEG

W = np.logspace(-2, 2, 25)


def test_otolith_frequency_response_analytic():
    m = telban_cardullo()
    K, ta, tL, ts = 0.4, 10.0, 5.0, 0.016
    for axis in ("fx", "fy", "fz"):
        h = np.array([complex(m.tf(axis)(1j * w)) for w in W])
        ref = K * (1j * W * ta + 1) / ((1j * W * tL + 1) * (1j * W * ts + 1))
        np.testing.assert_allclose(h, ref, rtol=1e-12)


def test_otolith_published_gains():
    oto = telban_cardullo().otolith[0]
    assert control.dcgain(oto.tf()) == pytest.approx(0.4)
    assert oto.pole_zero_gain == pytest.approx(50.0)
    # pole/zero form of the paper: k_o (s + 1/10) / ((s + 1/5)(s + 62.5))
    pz = control.tf([50.0, 5.0], np.polymul([1, 0.2], [1, 62.5]))
    for w in W:
        assert complex(oto.tf()(1j * w)) == pytest.approx(complex(pz(1j * w)), rel=1e-12)


def test_canal_frequency_response_analytic():
    m = telban_cardullo()
    t1, t2, ta, tL = 5.73, 0.005, 80.0, 0.06
    for axis in ("p", "q", "r"):
        s = 1j * W
        ref = ta * t1 * s**2 * (tL * s + 1) / ((ta * s + 1) * (t1 * s + 1) * (t2 * s + 1))
        h = np.array([complex(m.tf(axis)(x)) for x in s])
        np.testing.assert_allclose(h, ref, rtol=1e-12)


def test_canal_gains():
    tf = telban_cardullo().tf("q")
    assert abs(control.dcgain(tf)) < 1e-12
    assert abs(tf(1j * 1.0)) == pytest.approx(1.0, abs=0.02)  # mid-band gain 1
    assert abs(tf(1j * 1e5)) == pytest.approx(12.0, rel=1e-3)  # tau_L / tau_2


def test_reid_nahon_canals():
    m = reid_nahon()
    for axis, t1 in zip("pqr", (6.1, 5.3, 10.2)):
        s = 1j * 0.7
        ref = t1 * 30.0 * s**2 / ((t1 * s + 1) * (0.1 * s + 1) * (30.0 * s + 1))
        assert complex(m.tf(axis)(s)) == pytest.approx(ref, rel=1e-12)
    assert control.dcgain(m.tf("fx")) == pytest.approx(0.4)


def test_thresholds():
    m = telban_cardullo()
    assert m.thresholds[:3] == (0.17, 0.17, 0.28)
    assert m.thresholds[3:] == pytest.approx((3.0 * DEG, 3.6 * DEG, 2.6 * DEG))


def test_discrete_matches_continuous_simulation():
    m = telban_cardullo()
    dt = 0.01
    t = np.arange(0, 40, dt)
    u = np.sin(0.7 * t) * np.minimum(t / 2.0, 1.0)
    f = np.column_stack([u, 0 * u, 0 * u])
    w = np.column_stack([0 * u, u, 0 * u])
    sensed = m.sense(f, w, dt, settle=False)
    ref_f = control.forced_response(m.tf("fx"), t, u).outputs
    ref_q = control.forced_response(m.tf("q"), t, u).outputs
    # first-order-hold discretisation = forced_response's linear interpolation of the input
    assert np.max(np.abs(sensed[:, 0] - ref_f)) < 1e-9 * np.max(np.abs(ref_f))
    assert np.max(np.abs(sensed[:, 4] - ref_q)) < 1e-9 * np.max(np.abs(ref_q))


def test_settle_gravity_is_quiet():
    m = telban_cardullo()
    n = 500
    f = np.tile([0.0, 0.0, -9.81], (n, 1))
    s = m.sense(f, np.zeros((n, 3)), 0.01)
    np.testing.assert_allclose(s[:, 2], 0.4 * -9.81, rtol=1e-9)


def test_streaming_equals_batch(rng):
    m = telban_cardullo()
    U = rng.normal(size=(400, 6))
    st = m.stage(0.01)
    Y, _ = st.run(U)
    Ys = np.array([st.step(u) for u in U])
    assert np.max(np.abs(Y - Ys)) < 1e-9


def test_bad_parameters():
    with pytest.raises(ConfigError, match="tau_a"):
        Otolith(tau_a=-1)
    with pytest.raises(ConfigError, match="form"):
        Canal(form="bogus")
    with pytest.raises(ConfigError, match="unknown vestibular model"):
        get_model("nope")
