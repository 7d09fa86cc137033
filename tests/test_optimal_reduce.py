"""Reduced optimal washout filter: structure, accuracy, the coefficient file, stability screening,
and the GA's path (from_reduced, gene vectors)."""
import json

import numpy as np
import pytest

from washout.cueing import owf_reduce as red
from washout.cueing.optimal import OptimalWashout, design_owf
from washout.cueing.owf_reduce import ReducedEntry, ReducedOWFCoefficients, stability_margin
from washout.errors import ConfigError, DesignError

DT = 0.01


@pytest.fixture(scope="module")
def design():
    return design_owf()


@pytest.fixture(scope="module")
def coeffs(design):
    return design.reduced_coefficients()


def test_reduced_entries_have_the_papers_form(design):
    expected = {"surge_pitch": [[3, 3], [1, 1]], "sway_roll": [[3, 3], [1, 1]], "heave": [[3]], "yaw": [[2]]}
    for name, ch in design.channels.items():
        for i, row in enumerate(ch.reduced):
            for j, e in enumerate(row):
                assert e.order == 5
                assert e.den[0] == 1.0
                assert e.origin_zeros == expected[name][i][j]
                assert len(e.num) == 6 - e.origin_zeros     # proper: numerator degree <= 5
                tf = e.tf()
                assert np.allclose(tf.num[0][0][-e.origin_zeros:], 0.0, atol=0)  # exact zeros at s = 0
                assert np.all(e.poles().real < 0)


def test_full_filter_entries_have_the_structural_origin_zeros(design):
    # the low-frequency slope of |W_ij| is k decades per decade
    for name, ch in design.channels.items():
        for i in range(len(ch.inputs)):
            for j in range(len(ch.inputs)):
                e = ch.entry(i, j)
                g1, g2 = abs(e(1e-4j)), abs(e(1e-3j))
                assert np.log10(g2 / g1) == pytest.approx(ch.origin_zeros[i, j], abs=0.02), (name, i, j)


def test_reduced_matches_full_within_stated_error(design):
    for name, ch in design.channels.items():
        for i in range(len(ch.inputs)):
            for j in range(len(ch.inputs)):
                e = ch.reduced[i][j]
                err = red.relative_error(e, ch.entry(i, j), npts=1500)
                assert err < 0.05, (name, i, j, err)
                # the recorded error is what an independent, denser check finds
                assert err == pytest.approx(e.error, rel=0.05, abs=1e-6)


def test_plain_balanced_truncation_loses_the_washout_the_structured_one_keeps(design):
    # the reference sheet's pitfall: plain balanced truncation of the whole W_11 gives it a DC
    # gain, and DC matching keeps W(0) = 0 but not all three zeros, so a sustained input makes
    # the cabin drift; the structured reduction keeps the three zeros at s = 0
    import control

    ch = design.channels["surge_pitch"]
    trunc = control.balred(ch.entry(0, 0), 5, method="truncate")
    assert abs(trunc.dcgain()) > 1e-6
    match = control.balred(ch.entry(0, 0), 5, method="matchdc")
    slope = np.log10(abs(match(1e-5j)) / abs(match(1e-6j)))
    assert slope < 2.5
    e = ch.reduced[0][0]
    assert np.log10(abs(e(1e-5j)) / abs(e(1e-6j))) == pytest.approx(3.0, abs=1e-4)
    U = np.zeros((int(400 / DT), 6))
    U[:, 0] = 1.0
    traj = OptimalWashout.from_design(DT, design, "reduced").run(U)
    assert np.max(np.abs(traj.pose[:, 0])) > 0.01
    assert abs(traj.pose[-1, 0]) < 1e-3
    assert traj.pose[-1, 4] > 0


def test_reduced_and_full_cabin_trajectories_agree(design):
    from washout.cueing import cueing_input
    from washout.scaling import Scaling
    from washout.scenarios import make_trace

    tr = make_trace("pitch_doublet")
    u = Scaling()(cueing_input(tr.f, tr.w))
    a = OptimalWashout.from_design(tr.dt, design, "full").run(u)
    b = OptimalWashout.from_design(tr.dt, design, "reduced").run(u)
    for dof in range(6):
        scale = np.max(np.abs(a.pose[:, dof]))
        if scale > 1e-6:
            assert np.max(np.abs(a.pose[:, dof] - b.pose[:, dof])) < 0.05 * scale


def test_file_round_trip(tmp_path, coeffs, rng):
    path = tmp_path / "owf.json"
    coeffs.save(path)
    doc = json.loads(path.read_text())
    assert doc["format"] == "washout-owf-reduced" and doc["version"] == 1
    w11 = doc["channels"]["surge_pitch"]["W"][0][0]
    assert w11["origin_zeros"] == 3 and len(w11["num"]) == 3 and w11["den"][0] == 1
    back = ReducedOWFCoefficients.load(path)
    assert np.array_equal(back.to_vector(), coeffs.to_vector())
    U = rng.normal(size=(400, 6)) * 0.3
    a = OptimalWashout.from_reduced(DT, coeffs).run(U)
    b = OptimalWashout.from_reduced(DT, back).run(U)
    assert np.array_equal(a.pose, b.pose) and np.array_equal(a.acc, b.acc)


def test_file_errors_name_the_problem(tmp_path, coeffs):
    doc = coeffs.to_dict()
    doc["channels"]["heave"]["W"][0][0]["dem"] = [1, 2]
    with pytest.raises(ConfigError, match="heave.*dem"):
        ReducedOWFCoefficients.from_dict(doc)
    doc = coeffs.to_dict()
    doc["channels"]["yaw"]["W"][0][0]["den"][0] = 2.0
    with pytest.raises(ConfigError, match="yaw.*monic"):
        ReducedOWFCoefficients.from_dict(doc)
    doc = coeffs.to_dict()
    doc["channels"]["surge_pitch"]["W"][0][1]["num"] = [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(ConfigError, match="surge_pitch.*numerator"):
        ReducedOWFCoefficients.from_dict(doc)
    doc = coeffs.to_dict()
    doc["channels"]["surge_pitch"]["W"][0][0].update(origin_zeros=1, num=[0.0] * 5)
    with pytest.raises(ConfigError, match="origin_zeros must be at least 2"):
        ReducedOWFCoefficients.from_dict(doc)
    doc = coeffs.to_dict()
    del doc["channels"]["yaw"]
    with pytest.raises(ConfigError, match="missing channel"):
        ReducedOWFCoefficients.from_dict(doc)
    doc = coeffs.to_dict()
    doc["extra"] = 1
    with pytest.raises(ConfigError, match="extra"):
        ReducedOWFCoefficients.from_dict(doc)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ConfigError, match="bad.json"):
        ReducedOWFCoefficients.load(bad)


def test_gene_vector_round_trip_keeps_structure(coeffs):
    x = coeffs.to_vector()
    n_expected = sum(len(e.num) + len(e.den) - 1 for _, _, _, e in coeffs.entries())
    # pairs: 8 genes an acceleration entry (3 + 5), 10 a rate entry (5 + 5); heave 8; yaw 9 (4 + 5)
    assert x.size == n_expected == 2 * (2 * 8 + 2 * 10) + 8 + 9
    back = coeffs.with_vector(x)
    assert np.array_equal(back.to_vector(), x)
    y = x.copy()
    y[0] += 1.0
    moved = coeffs.with_vector(y)
    e = moved.channels["surge_pitch"][0][0]
    assert e.num[0] == x[0] + 1.0 and e.origin_zeros == 3 and e.den[0] == 1.0
    with pytest.raises(ConfigError, match="gene vector"):
        coeffs.with_vector(x[:-1])


def test_unstable_coefficient_set_is_detected(coeffs):
    assert coeffs.is_stable() and stability_margin(coeffs) < 0
    ch = dict(coeffs.channels)
    e = ch["heave"][0][0]
    den = list(e.den)
    den[1] = -abs(den[1])        # s^5 - |d4| s^4 + ...: a root in the right half-plane
    ch["heave"] = ((ReducedEntry(e.origin_zeros, e.num, den),),)
    bad = ReducedOWFCoefficients(ch, coeffs.smoothing)
    assert not bad.is_stable() and stability_margin(bad) > 0
    with pytest.raises(DesignError, match="unstable"):
        OptimalWashout.from_reduced(DT, bad)


def test_from_reduced_streaming_and_batch_agree(coeffs, rng):
    owf = OptimalWashout.from_reduced(DT, coeffs)
    U = rng.normal(size=(800, 6)) * 0.5
    b = owf.run(U)
    owf.reset()
    s = np.array([owf.step(u).acc for u in U])
    assert np.max(np.abs(s - b.acc)) < 1e-9 * max(1.0, np.max(np.abs(b.acc)))


def test_reduce_entry_refuses_unstable_rest():
    import control

    with pytest.raises(DesignError, match="not stable"):
        red.reduce_entry(control.ss([[0.1]], [[1.0]], [[1.0]], [[0.0]]), 1)
