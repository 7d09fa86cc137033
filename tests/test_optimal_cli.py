"""``washout design optimal`` end to end, its errors, and the file it writes driving the chain."""
import json

import numpy as np

from washout.cli import main
from washout.cueing import make_cueing
from washout.cueing.owf_reduce import ReducedOWFCoefficients
from washout.pipeline import run_chain
from washout.scenarios import make_trace


def test_design_writes_a_loadable_file_and_figures(tmp_path, capsys):
    out = tmp_path / "owf.json"
    figs = tmp_path / "figs"
    assert main(["design", "optimal", "--out", str(out), "--dt", "0.01", "--plot", str(figs)]) == 0
    text = capsys.readouterr().out
    assert "Riccati" in text and "surge_pitch" in text and "W12" in text
    coeffs = ReducedOWFCoefficients.load(out)
    assert coeffs.is_stable()
    doc = json.loads(out.read_text())
    assert doc["design"]["dt_s"] == 0.01
    assert max(doc["design"]["riccati_residual"].values()) < 1e-10
    assert sorted(p.name for p in figs.iterdir()) == ["owf_heave.png", "owf_surge_pitch.png",
                                                      "owf_sway_roll.png", "owf_yaw.png"]
    # the file drives the chain (what `washout run --cueing optimal --params owf.json` does)
    tr = make_trace("surge_step")
    res = run_chain(tr, make_cueing("optimal", tr.dt, params=str(out)))
    assert res.metrics.envelope_ok
    assert np.max(np.abs(res.cabin.pose[:, 0])) > 0.01


def test_design_with_weights_file(tmp_path):
    w = tmp_path / "w.toml"
    w.write_text("[optimal.surge_pitch]\nq_w = 50.0\n")
    out = tmp_path / "owf.json"
    assert main(["design", "optimal", "--params", str(w), "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["design"]["config"]["surge_pitch"]["q_w"] == 50.0


def test_design_errors_are_one_line_exit_2(tmp_path, capsys):
    w = tmp_path / "w.toml"
    w.write_text("[optimal.surge_pitch]\nq_ww = 50.0\n")
    assert main(["design", "optimal", "--params", str(w), "--out", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "q_ww" in err and "w.toml" in err
    assert main(["design", "optimal", "--dt", "-1", "--out", str(tmp_path / "o.json")]) == 2
    assert "--dt" in capsys.readouterr().err
    # --scaling sizes a platform design: without --platform it would be ignored, so refused
    assert main(["design", "optimal", "--scaling", "paper", "--out", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--scaling" in err and "--platform" in err
    bad = tmp_path / "s.toml"
    bad.write_text("[scaling]\nfx = {kind = 'quartic'}\n")
    assert main(["design", "optimal", "--platform", "irb7600", "--scaling", str(bad),
                 "--out", str(tmp_path / "o.json")]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    assert not (tmp_path / "o.json").exists()


def test_washout_run_with_the_optimal_filter(tmp_path):
    owf = tmp_path / "owf.json"
    assert main(["design", "optimal", "--out", str(owf)]) == 0
    for extra in ([], ["--params", str(owf)]):
        out = tmp_path / ("run_json" if extra else "run_default")
        assert main(["run", "--scenario", "pitch_doublet", "--cueing", "optimal", *extra,
                     "--no-plots", "--out", str(out)]) == 0
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["cueing"]["parameters"]["algorithm"] == "optimal"
        assert metrics["cueing"]["parameters"]["form"] == ("reduced" if extra else "full")
        assert metrics["envelope_ok"]


def test_comparison_table_rows_and_markdown():
    from washout.comparison import compare, comparison_markdown, summary_markdown

    rows = compare(["pitch_doublet"], algorithms=("none", "classical", "optimal"))
    assert [r["algorithm"] for r in rows] == ["none", "classical", "optimal"]
    none, _, owf = rows
    assert none["usage"]["pitch"] == 0.0 and none["envelope_fraction"] == 0.0
    assert owf["usage"]["pitch"] > 0.0
    assert owf["perception_error"] < none["perception_error"]
    table = comparison_markdown(rows)
    assert table.count("\n") == 4 and "| pitch_doublet | optimal |" in table
    assert "E optimal" in summary_markdown(rows)
