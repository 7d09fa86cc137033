"""The scenario registry, the trace cache, `washout scenario list|make|plot` and the Fig. 9 plot."""
from __future__ import annotations

import numpy as np
import pytest

from washout.cli import main
from washout.errors import ScenarioError, TraceError
from washout.report.flight import plot_flight_parameters
from washout.scenarios import CACHE_ENV, available, cache_dir, library, make_trace
from washout.scenarios import jsbsim as jsb
from washout.scenarios.synthetic import SYNTHETIC
from washout.trace import Trace, read_csv

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_available_lists_synthetic_then_jsbsim_with_aircraft():
    infos = available()
    names = [i.name for i in infos]
    assert len(names) == len(set(names))
    n_syn = len(SYNTHETIC)
    assert names[:n_syn] == list(SYNTHETIC)
    jsbsim = {i.name: i for i in infos[n_syn:]}
    assert set(jsbsim) == set(library())
    assert all(i.source == "jsbsim" for i in jsbsim.values())
    assert jsbsim["cruise"].aircraft == "737" and jsbsim["doublet"].aircraft == "c172x"


def test_make_trace_keeps_the_lead_s_signature_for_both_kinds():
    syn = make_trace("surge_step", seed=None, rate_hz=50.0, duration=5.0)
    assert syn.rate_hz == pytest.approx(50.0) and syn.duration == pytest.approx(5.0)
    tr = make_trace("cruise", seed=None, rate_hz=None, duration=3.0)
    assert tr.name == "cruise" and tr.rate_hz == pytest.approx(100.0)
    assert "mach" in tr.extra


def test_cache_reuses_a_trace_and_keys_on_seed_rate_duration(_cache, monkeypatch):
    a = make_trace("turbulence", duration=3.0)
    files = sorted(cache_dir().glob("*.npz"))
    assert len(files) == 1 and files[0].name.startswith("turbulence-")
    assert cache_dir().parent == _cache

    def no_flying(*args, **kw):
        raise AssertionError("flew although a cached trace exists")

    monkeypatch.setattr(jsb, "fly", no_flying)
    b = make_trace("turbulence", duration=3.0)
    assert np.array_equal(a.f, b.f) and np.array_equal(a.att, b.att)
    assert dict(a.extra).keys() == dict(b.extra).keys()
    assert b.name == "turbulence"
    for kw in ({"seed": 11, "duration": 3.0}, {"rate_hz": 50.0, "duration": 3.0}, {"duration": 2.0}):
        with pytest.raises(AssertionError, match="flew although"):
            make_trace("turbulence", **kw)


def test_cache_key_follows_the_file_content(tmp_path):
    src = library()["doublet"].read_text()
    p = tmp_path / "mine.toml"
    p.write_text(src)
    a = make_trace(str(p), duration=2.0)
    p.write_text(src.replace("elevator = -0.15", "elevator = -0.25"))
    make_trace(str(p), duration=2.0)
    assert len(list(cache_dir().glob("doublet-*.npz"))) == 2
    assert a.name == "doublet"


def test_damaged_cache_file_is_flown_again():
    make_trace("cruise", duration=2.0)
    (f,) = cache_dir().glob("*.npz")
    f.write_bytes(b"not a numpy file")
    tr = make_trace("cruise", duration=2.0)
    assert tr.n == 201
    assert f.stat().st_size > 1000


def test_cache_dir_follows_xdg_then_home(tmp_path, monkeypatch):
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "washout" / "scenarios"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "washout" / "scenarios"


def test_make_trace_without_cache_writes_nothing():
    make_trace("doublet", duration=1.0, cache=False)
    assert not cache_dir().exists()


def test_unknown_names_and_missing_files_are_clear():
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'; available: surge_step.*cruise"):
        make_trace("nope")
    with pytest.raises(ScenarioError, match="missing.toml: no such scenario file"):
        make_trace("missing.toml")


# ------------------------------------------------------------------------ command line
def test_cli_scenario_list_shows_every_scenario(capsys):
    assert main(["scenario", "list"]) == 0
    out = capsys.readouterr().out
    for info in available():
        line = next(ln for ln in out.splitlines() if ln.startswith(info.name + " "))
        assert info.source in line and info.aircraft in line and info.description in line
    assert "DURATION" in out.splitlines()[0]


def test_cli_scenario_make_with_overrides(tmp_path, capsys):
    out = tmp_path / "t" / "takeoff.csv"
    assert main(["scenario", "make", "takeoff", "--out", str(out), "--rate", "50",
                 "--duration", "4", "--seed", "3"]) == 0
    tr = read_csv(out)
    assert tr.rate_hz == pytest.approx(50.0) and tr.duration == pytest.approx(4.0)
    assert {"lat_deg", "lon_deg", "alt_m", "heading_rad", "mach", "airspeed_mps", "wow"} <= set(tr.extra)
    assert tr.extra["wow"][0] == 1.0
    assert "wrote" in capsys.readouterr().err


def test_cli_user_scenario_error_is_one_line_naming_the_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(library()["turn"].read_text().replace("seed = 2", "seed = 2\nsped = 3"))
    assert main(["scenario", "make", str(bad), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "bad.toml" in err and "'sped'" in err and "unknown key" in err
    assert not (tmp_path / "x.csv").exists()


def test_cli_rejects_bad_overrides(tmp_path, capsys):
    assert main(["scenario", "make", "cruise", "--out", str(tmp_path / "x.csv"), "--rate", "0"]) == 2
    assert "--rate" in capsys.readouterr().err


def test_cli_scenario_plot_writes_the_figure(tmp_path, capsys):
    csv = tmp_path / "turn.csv"
    assert main(["scenario", "make", "turn", "--out", str(csv), "--duration", "20"]) == 0
    assert main(["scenario", "plot", str(csv)]) == 0
    png = tmp_path / "turn.png"
    assert png.read_bytes()[:8] == PNG and png.stat().st_size > 20_000
    other = tmp_path / "fig" / "f.svg"
    assert main(["scenario", "plot", str(csv), "--out", str(other)]) == 0
    assert other.read_text().lstrip().startswith("<?xml")


def test_plot_needs_the_flight_columns(tmp_path, capsys):
    t = np.arange(10) / 10
    z = np.zeros((10, 3))
    plain = Trace(t, z, z, name="plain")
    with pytest.raises(TraceError, match="no column.*lat_deg.*mach"):
        plot_flight_parameters(plain, tmp_path / "x.png")
    plain.to_csv(tmp_path / "plain.csv")
    assert main(["scenario", "plot", str(tmp_path / "plain.csv")]) == 2
    assert "lat_deg" in capsys.readouterr().err
    assert not (tmp_path / "plain.png").exists()
