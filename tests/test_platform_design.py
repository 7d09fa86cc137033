"""The platform design a run gets by default, and its per-user cache (issue 13 item 1)."""

import json
import os

import numpy as np
import pytest

from washout.cli import main
from washout.cueing import cueing_input, make_cueing
from washout.cueing.classical import ClassicalConfig
from washout.cueing.platform_design import (
    DesignSpec,
    _file_name,
    _valid,
    design_dir,
    design_key,
    platform_params,
    resolve_params,
)
from washout.cueing.sizing import envelope_use
from washout.errors import ConfigError
from washout.pipeline import Pipeline
from washout.platform import get_platform, platform_names
from washout.scaling import Scaling
from washout.scenarios import make_trace

SPEC = DesignSpec(scenarios=("surge_step",), target=0.7)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("WASHOUT_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture(scope="module")
def hexapod():
    return get_platform("hexapod")


def _design(plat, msgs, spec=SPEC):
    return platform_params("classical", plat, spec, notice=msgs.append, packaged=False)


def test_miss_then_hit_names_the_file_and_stays_inside_the_envelope(cache, hexapod):
    msgs = []
    path = _design(hexapod, msgs)
    assert path.parent == design_dir() and str(path).startswith(str(cache))
    assert "sizing on 1 training flights" in msgs[0] and str(path) in msgs[-1]
    stamp = path.stat().st_mtime_ns
    msgs.clear()
    assert _design(hexapod, msgs) == path
    assert msgs == [f"classical washout sized for hexapod: {path} (cached)"]
    assert path.stat().st_mtime_ns == stamp  # not rewritten
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary file left
    # the file is a classical parameter file, sized: inside the envelope on its training flight
    tr = make_trace("surge_step")
    cue = make_cueing("classical", tr.dt, path)
    assert cue.config != ClassicalConfig()
    U = Scaling()(cueing_input(tr.f, tr.w))
    cue.reset(U[0])
    assert envelope_use(cue.run(U, tr.t), hexapod.envelope())[0] <= 0.7 + 1e-9


def test_a_changed_design_or_platform_is_a_new_key(cache, hexapod):
    k = design_key("classical", hexapod, SPEC)
    assert k == design_key("classical", hexapod, DesignSpec(("surge_step",), 0.7))
    assert k != design_key("classical", hexapod, DesignSpec(("surge_step",), 0.6))
    assert k != design_key("classical", hexapod, DesignSpec(("surge_step", "roll_sine"), 0.7))
    assert k != design_key("optimal", hexapod, SPEC)
    assert k != design_key("classical", get_platform("irb7600"), SPEC)


def test_a_run_with_another_scaling_gets_the_design_sized_for_it(cache, hexapod):
    """The input scaling is part of the design: the default scaling keeps the default key (the
    packaged designs stay valid), another scaling has its own design, sized for its inputs."""
    weak = Scaling().with_cue_gain(0.5)
    k = design_key("classical", hexapod, SPEC)
    assert design_key("classical", hexapod, DesignSpec(("surge_step",), 0.7, Scaling())) == k
    weak_spec = DesignSpec(("surge_step",), 0.7, weak)
    assert design_key("classical", hexapod, weak_spec) != k
    with pytest.raises(ConfigError, match="Scaling"):
        DesignSpec(("surge_step",), 0.7, "paper")
    default_path, weak_path = _design(hexapod, []), _design(hexapod, [], weak_spec)
    assert default_path != weak_path and "cue_gain" not in weak_path.read_text()
    assert '"fx": {"kind": "linear", "gain": 0.25' in weak_path.read_text()  # recorded in the file
    tr = make_trace("surge_step")
    U = weak(cueing_input(tr.f, tr.w))
    use = {}
    for name, path in (("default", default_path), ("weak", weak_path)):
        cue = make_cueing("classical", tr.dt, path)
        cue.reset(U[0])
        use[name] = envelope_use(cue.run(U, tr.t), hexapod.envelope())[0]
    # run with the weak inputs, the design for them uses the envelope up to the target
    assert use["weak"] == pytest.approx(0.7, abs=0.05) and use["default"] < use["weak"] - 0.05
    # resolve_params (what `washout run --platform NAME --scaling FILE` calls): the default
    # scaling gets the default design
    assert resolve_params("classical", None, hexapod, scaling=Scaling()) == platform_params("classical", hexapod)


def test_the_key_does_not_depend_on_where_the_model_file_lies(tmp_path):
    """A clone or an installed wheel elsewhere finds the packaged designs (same numbers, same key)."""
    import shutil

    from washout.platform.serial import default_model_path, irb7600

    copy = tmp_path / "elsewhere" / "irb7600.toml"
    copy.parent.mkdir()
    shutil.copy(default_model_path(), copy)
    here, there = get_platform("irb7600"), irb7600(model=str(copy))
    assert there.model.path != here.model.path
    assert design_key("classical", there, SPEC) == design_key("classical", here, SPEC)
    assert design_key("classical", irb7600(model=str(copy), acc_scale=0.9), SPEC) != design_key(
        "classical", here, SPEC
    )


def test_stale_key_in_the_file_is_recomputed_with_a_notice(cache, hexapod):
    path = _design(hexapod, [])
    key = design_key("classical", hexapod, SPEC)
    text = path.read_text()
    path.write_text(text.replace(key, "0" * 64))
    assert _valid("classical", path, key)[1].startswith("stale")
    msgs = []
    assert _design(hexapod, msgs) == path
    assert "cache file stale" in msgs[0]
    assert path.read_text() == text


@pytest.mark.parametrize("garbage", ["not toml [", "[classical]\nhp_omega = 'x'\n"])
def test_corrupt_cache_file_is_recomputed_with_a_notice(cache, hexapod, garbage):
    path = design_dir() / _file_name("classical", "hexapod", design_key("classical", hexapod, SPEC))
    path.parent.mkdir(parents=True)
    path.write_text(garbage)
    msgs = []
    assert _design(hexapod, msgs) == path
    assert "cache file unreadable" in msgs[0], msgs
    assert _valid("classical", path, design_key("classical", hexapod, SPEC))[0]


def test_resolve_params_only_fills_in_a_missing_design(cache, hexapod):
    assert resolve_params("classical", "mine.toml", hexapod) == "mine.toml"
    assert resolve_params("classical", None, None) is None
    assert resolve_params("classical", None, hexapod, unsized=True) is None
    assert resolve_params("mpc", None, hexapod) is None
    with pytest.raises(ConfigError, match="no platform design"):
        platform_params("mpc", hexapod)


def test_packaged_designs_are_current():
    """Every packaged design is that of its platform as it is now (else: tools/platform_designs.py).

    A platform with no packaged design at all (a robot added as one model file) is sized on
    first use and cached; the shipped platforms carry theirs, so a change to their model, the
    workspace code, the sizing or the defaults shows here as a stale file."""
    from importlib import resources
    from pathlib import Path

    folder = resources.files("washout.cueing").joinpath("designs")
    shipped = {f.name for f in folder.iterdir() if f.name.endswith((".toml", ".json"))}
    assert {"irb7600", "hexapod"} <= {n.split("-")[1] for n in shipped}
    for name in platform_names():
        plat = get_platform(name)
        for alg in ("classical", "optimal"):
            if not any(n.startswith(f"{alg}-{name}-") for n in shipped):
                continue
            key = design_key(alg, plat)
            f = folder.joinpath(_file_name(alg, name, key))
            assert f.name in shipped, f"{f.name} missing (stale design shipped): run tools/platform_designs.py"
            assert _valid(alg, Path(str(f)), key)[0]
    stale = shipped - {_file_name(a, n, design_key(a, get_platform(n))) for n in platform_names() for a in ("classical", "optimal")}
    assert not stale, f"designs of no current platform: {sorted(stale)}"


@pytest.mark.parametrize("cue", ["classical", "optimal"])
def test_run_on_a_platform_uses_its_design_with_no_safety_intervention(cache, tmp_path, capsys, cue):
    """`washout run --platform irb7600` without --params: the packaged, platform-sized design;
    on the library's takeoff (a flight the design never saw) the platform follows it exactly."""
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "--scenario",
                "takeoff",
                "--cueing",
                cue,
                "--platform",
                "irb7600",
                "--no-plots",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    line = [ln for ln in err.splitlines() if "sized for irb7600" in ln]
    assert len(line) == 1 and "(packaged design)" in line[0] and str(design_dir()) in line[0]
    m = json.loads((out / "metrics.json").read_text())
    assert m["safety"]["samples_limited"] == 0
    # the unsized defaults differ
    assert (
        main(
            [
                "run",
                "--scenario",
                "surge_step",
                "--cueing",
                cue,
                "--platform",
                "irb7600",
                "--unsized",
                "--no-plots",
                "--out",
                str(tmp_path / "u"),
            ]
        )
        == 0
    )
    assert "sized for" not in capsys.readouterr().err


def test_platform_design_matches_the_pipeline_run(cache):
    """The cached file runs through the pipeline exactly like the parameters it records."""
    plat = get_platform("hexapod")
    path = _design(plat, [])
    tr = make_trace("surge_step")
    a = Pipeline(tr.dt, "classical", platform=plat, params=path).run(tr)
    cfg = ClassicalConfig.from_dict(__import__("tomllib").loads(path.read_text())["classical"])
    b = Pipeline(tr.dt, "classical", platform=plat, params={"classical": cfg.to_dict()}).run(tr)
    np.testing.assert_array_equal(a.cabin.pose, b.cabin.pose)
    assert os.path.getsize(path) > 0


def test_compare_and_omct_on_a_platform_use_its_designs(cache, tmp_path, capsys):
    """`washout compare --platform` and `washout omct --platform` without --params run the
    designs sized for the platform, as `washout run --platform` does (the file is named; the
    OMCT records it as an input of its run folder)."""
    import json

    from washout.cli import main

    plat = get_platform("hexapod")
    assert main(["compare", "--platform", "hexapod", "--cueing", "classical,optimal", "--summary", "surge_step"]) == 0
    err = capsys.readouterr().err
    for alg in ("classical", "optimal"):
        assert str(platform_params(alg, plat)) in err
    out = tmp_path / "omct"
    assert main(["omct", "--cueing", "classical", "--platform", "hexapod", "--frequencies", "1", "--tests", "pitch",
                 "--settle", "3", "--workers", "1", "--no-plots", "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["inputs"] == [str(platform_params("classical", plat))]
    written = json.loads((out / "omct.json").read_text())["algorithms"][0]["parameters"]
    sized = make_cueing("classical", 0.01, platform_params("classical", plat)).params()
    assert written["hp_omega"] == pytest.approx(list(sized["hp_omega"]))
    assert written["hp_omega"] != pytest.approx(list(ClassicalConfig().hp_omega))  # not the defaults
