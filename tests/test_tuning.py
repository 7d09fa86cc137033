"""Genetic-algorithm tuning: fast candidate simulation, objective, constraints, the pymoo run.

Everything here runs on short synthetic scenarios so that it is fast and needs no JSBSim.
"""
import math

import numpy as np
import pytest

from washout.cueing.optimal import OptimalWashout, design_owf
from washout.errors import ConfigError
from washout.evaluation import sensed_deviation
from washout.perception.vestibular import telban_cardullo
from washout.pipeline import run_chain
from washout.platform.limits import default_limits
from washout.scaling import Scaling
from washout.scenarios import make_trace
from washout.tuning import (
    CandidateEvaluator,
    GeneLayout,
    ObjectiveConfig,
    ObjectiveWeights,
    TuneConfig,
    initial_population,
    prepare_scenario,
    tune,
)
from washout.tuning import filterbank as fb
from washout.tuning.objective import TERMS, combine, enforce_envelope, envelope_excess, objective_terms, split
from washout.tuning.problem import UNSIMULATED, TuningProblem


@pytest.fixture(scope="module")
def seed():
    return design_owf().reduced_coefficients()


@pytest.fixture(scope="module")
def ves():
    return telban_cardullo()


@pytest.fixture(scope="module")
def surge(ves):
    tr = make_trace("surge_step", duration=15.0)
    return tr, prepare_scenario(tr, Scaling(), ves)


@pytest.fixture(scope="module")
def evaluator(seed, surge, ves):
    return CandidateEvaluator(seed, [surge[1]], default_limits(), ves, ObjectiveConfig())


def _input(name, duration):
    tr = make_trace(name, duration=duration)
    from washout.cueing import cueing_input

    return tr, Scaling()(cueing_input(tr.f, tr.w))


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


# ---------------------------------------------------------------------- fast simulation
@pytest.mark.parametrize("scenario", ["surge_step", "roll_sine", "coordinated_turn"])
def test_filterbank_equals_the_library_filter(seed, scenario):
    tr, U = _input(scenario, 12.0)
    rng = np.random.default_rng(3)
    bank = fb.FilterBank(seed, tr.dt)
    for x in (seed.to_vector(), seed.to_vector() * (1 + 0.05 * rng.standard_normal(seed.to_vector().size))):
        assert bank.max_pole_real(x) < 0
        ref = OptimalWashout.from_reduced(tr.dt, seed.with_vector(x)).run(U)
        pose, vel, acc = bank.simulate(x, U)
        for got, want in ((pose, ref.pose), (vel, ref.vel), (acc, ref.acc)):
            assert _rel(got, want) < 1e-9
    assert bank.fallbacks == 0


def test_filterbank_general_path_for_repeated_poles(seed, monkeypatch):
    tr, U = _input("surge_step", 8.0)
    # a denominator with a double pole (s + 2)^2 (s + 1)(s + 3)(s + 4): the modal form is singular there
    den = np.poly([-2.0, -2.0, -1.0, -3.0, -4.0])
    name, i, j, e = next(iter(seed.entries()))
    x = seed.to_vector()
    nn = len(e.num)
    x[nn:nn + 5] = den[1:]
    bank = fb.FilterBank(seed, tr.dt)
    ref = OptimalWashout.from_reduced(tr.dt, seed.with_vector(x)).run(U)
    pose, vel, acc = bank.simulate(x, U)
    assert bank.fallbacks == 1
    assert _rel(pose, ref.pose) < 1e-9 and _rel(acc, ref.acc) < 1e-9
    # forcing every entry onto the general path changes nothing but rounding
    monkeypatch.setattr(fb, "REPEATED_TOL", 1e9)
    pose2, _, acc2 = fb.FilterBank(seed, tr.dt).simulate(x, U)
    assert _rel(pose2, pose) < 1e-9 and _rel(acc2, acc) < 1e-9


def test_evaluator_senses_like_the_pipeline(seed, surge, evaluator, ves):
    tr, _ = surge
    res = run_chain(tr, OptimalWashout.from_reduced(tr.dt, seed))
    x = seed.to_vector()
    sim = evaluator.sense_sim(*evaluator.cabin(x, 0), 0)
    np.testing.assert_allclose(sim, sensed_deviation(res.sensed_sim, ves), atol=1e-9)
    np.testing.assert_allclose(evaluator.scenarios[0].ac_dev, sensed_deviation(res.sensed_aircraft, ves), atol=1e-12)
    # the seed stays inside the envelope here, so the objective is that of the pipeline's own motion
    terms, exc = evaluator.scenario_terms(x, 0)
    assert exc < 0
    a = res.achieved
    want = objective_terms(sensed_deviation(res.sensed_aircraft, ves), sensed_deviation(res.sensed_sim, ves),
                           a.pose, a.vel, a.acc, np.array(ves.thresholds), default_limits(), evaluator.scenarios[0].active)
    np.testing.assert_allclose(terms, want, rtol=1e-8, atol=1e-12)


# ---------------------------------------------------------------------- objective
def test_objective_terms_by_hand():
    lim = default_limits()
    th = np.array([0.2, 0.2, 0.2, 0.05, 0.05, 0.05])
    n = 400
    t = np.linspace(0, 4, n)
    ac = np.column_stack([np.sin(3 * t + k) for k in range(6)])
    zero = np.zeros((n, 6))
    active = np.ones(6, bool)
    perfect = objective_terms(ac, ac, zero, zero, zero, th, lim, active)
    np.testing.assert_allclose(perfect, 0.0, atol=1e-12)
    # a constant error of one threshold: term I = 1, variation 0; an inverted signal: correlation term 2
    assert objective_terms(ac, ac + th, zero, zero, zero, th, lim, active)[0] == pytest.approx(1.0)
    assert objective_terms(ac, ac + th, zero, zero, zero, th, lim, active)[2] == pytest.approx(0.0, abs=1e-12)
    assert objective_terms(ac, -ac, zero, zero, zero, th, lim, active)[3] == pytest.approx(2.0)
    # a simulator that does nothing correlates 0: term IV = 1
    assert objective_terms(ac, zero, zero, zero, zero, th, lim, active)[3] == pytest.approx(1.0)
    # the cabin at its full travel on one DoF (positive and negative side) uses 1/6 of term II
    pose = np.zeros((n, 6))
    pose[: n // 2, 0] = lim.pose_max[0]
    pose[n // 2:, 0] = lim.pose_min[0]
    assert objective_terms(ac, ac, pose, zero, zero, th, lim, active)[1] == pytest.approx(1 / 6)
    vel = np.tile(lim.vel_max, (n, 1))
    assert objective_terms(ac, ac, zero, vel, zero, th, lim, active)[4] == pytest.approx(0.5)
    # term VI, false cues: a felt cue where the aircraft pilot feels nothing is false on every
    # sample; one below threshold is not felt; an inverted cue is false wherever it is felt
    assert objective_terms(zero, zero + 2 * th, zero, zero, zero, th, lim, active)[5] == pytest.approx(1.0)
    assert objective_terms(zero, zero + 0.5 * th, zero, zero, zero, th, lim, active)[5] == 0.0
    felt = np.mean(np.abs(ac) > th, axis=0).mean()
    assert 0.5 < felt < 1.0
    assert objective_terms(ac, -ac, zero, zero, zero, th, lim, active)[5] == pytest.approx(felt)
    # it is the evaluation's false-cue fraction, averaged over the axes
    from washout.evaluation import false_cue_mask

    sim = ac + np.column_stack([0.3 * np.cos(5 * t + k) for k in range(6)])
    ref = np.mean([np.mean(false_cue_mask(sim[:, i], ac[:, i], th[i])) for i in range(6)])
    assert objective_terms(ac, sim, zero, zero, zero, th, lim, active)[5] == pytest.approx(ref, abs=1e-15)
    w = ObjectiveWeights()
    terms = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    assert combine(terms, w) == pytest.approx(1 + 0.5 * (2 + 3 + 4 + 5) + 3 * 6)
    assert split(terms, w).sum() == pytest.approx(combine(terms, w))


def test_weights_and_objective_config_are_validated():
    assert ObjectiveWeights.from_dict({"correlation": 2}).correlation == 2.0
    with pytest.raises(ConfigError, match="unknown weights key.*'bogus'"):
        ObjectiveWeights.from_dict({"bogus": 1})
    with pytest.raises(ConfigError, match="weights.motion must be non-negative"):
        ObjectiveWeights(motion=-1)
    with pytest.raises(ConfigError, match="at least one"):
        ObjectiveWeights(0, 0, 0, 0, 0, 0)
    with pytest.raises(ConfigError, match="unknown objective key"):
        ObjectiveConfig.from_dict({"weight": {}})


def test_envelope_enforcement_and_excess():
    lim = default_limits()
    n = 50
    pose = np.zeros((n, 6))
    vel = np.zeros((n, 6))
    acc = np.zeros((n, 6))
    assert envelope_excess(pose, vel, acc, lim) == pytest.approx(-1.0)
    pose[10, 1] = 1.5 * lim.pose_max[1]
    acc[20, 4] = -3.0 * lim.acc_max[4]
    assert envelope_excess(pose, vel, acc, lim) == pytest.approx(2.0)
    p2, v2, a2 = enforce_envelope(pose, vel, acc, lim)
    assert envelope_excess(p2, v2, a2, lim) == pytest.approx(0.0)
    assert p2[10, 1] == lim.pose_max[1] and a2[20, 4] == -lim.acc_max[4]
    pose[30, 2] = np.nan
    assert envelope_excess(pose, vel, acc, lim) == math.inf


# ---------------------------------------------------------------------- genes and feasibility
def test_gene_layout_keeps_the_structure(seed):
    lay = GeneLayout(seed)
    assert lay.n_var == seed.to_vector().size
    assert np.all(lay.lower < lay.x0) and np.all(lay.x0 < lay.upper)
    assert np.all(lay.lower[lay.is_den] > 0)
    X = initial_population(lay, 9, seed=4)
    assert np.array_equal(X[0], lay.x0)
    assert np.array_equal(X, initial_population(lay, 9, seed=4))
    assert not np.array_equal(X, initial_population(lay, 9, seed=5))
    assert np.all((X >= lay.lower) & (X <= lay.upper))
    c = lay.coefficients(lay.upper)
    for (_, _, _, e0), (_, _, _, e1) in zip(seed.entries(), c.entries()):
        assert e1.origin_zeros == e0.origin_zeros and e1.den[0] == 1.0
    only = GeneLayout(seed, ("sway_roll",))
    full = only.expand(only.upper)[0]
    changed = np.flatnonzero(full != seed.to_vector())
    assert changed.size == only.n_var and only.n_var < lay.n_var
    with pytest.raises(ConfigError, match="channels"):
        GeneLayout(seed, ("pitch",))
    with pytest.raises(ConfigError, match="population must be a positive integer"):
        initial_population(lay, 0, seed=1)


def test_infeasible_candidates_are_reported(seed, evaluator):
    x = seed.to_vector()
    ok = evaluator.evaluate_full(x)
    assert ok.feasible and ok.reason == "" and ok.pole_margin < 0 and ok.envelope_excess < 0
    unstable = x.copy()
    name, i, j, e = next(iter(seed.entries()))
    unstable[len(e.num) + 4] = -abs(unstable[len(e.num) + 4])  # d_0 < 0: a real pole in the right half-plane
    bad = evaluator.evaluate_full(unstable)
    assert not bad.feasible and bad.pole_margin > 0 and "unstable" in bad.reason
    assert bad.objective == UNSIMULATED and bad.envelope_excess == UNSIMULATED
    loud = seed.to_vector()
    loud[: len(e.num)] *= 40.0  # surge gain x40: the cabin leaves the envelope
    out = evaluator.evaluate_full(loud)
    assert out.pole_margin < 0 and out.envelope_excess > 0 and not out.feasible
    assert "leaves the envelope" in out.reason and math.isfinite(out.objective)
    # through pymoo: constraints, not a penalty
    lay = GeneLayout(seed)
    prob = TuningProblem(lay, evaluator)
    X = np.vstack([x, unstable, loud])
    res = prob.evaluate(X, return_values_of=["F", "G"], return_as_dictionary=True)
    G = res["G"]
    assert np.all(G[0] <= 0) and G[1, 0] > 0 and G[2, 0] <= 0 < G[2, 1]
    assert res["F"][0, 0] == pytest.approx(ok.objective)


# ---------------------------------------------------------------------- the genetic algorithm
def _cfg(**kw):
    base = dict(scenarios=("surge_step", "roll_sine"), population=8, generations=4, seed=11, duration_s=8.0)
    base.update(kw)
    return TuneConfig(**base)


@pytest.fixture(scope="module")
def reference_run():
    return tune(_cfg(), None, progress=False)


def test_same_seed_same_result_and_elitism(reference_run):
    a = reference_run
    b = tune(_cfg(), None, progress=False)
    assert np.array_equal(a.best_x, b.best_x)
    assert [h["best"] for h in a.history] == [h["best"] for h in b.history]
    c = tune(_cfg(seed=12), None, progress=False)
    assert not np.array_equal(a.best_x, c.best_x)
    ev = a.problem.evaluator
    seed_obj = ev.evaluate_full(a.seed.to_vector()).objective
    tuned_obj = ev.evaluate_full(a.best.to_vector()).objective
    assert tuned_obj <= seed_obj
    best = [h["best"] for h in a.history]
    assert best[0] <= seed_obj and all(y <= x for x, y in zip(best, best[1:]))
    assert len(a.history) == 4 and a.complete and a.n_evaluations >= 8


def test_resume_reaches_the_uninterrupted_result(reference_run, tmp_path):
    class Stop(Exception):
        pass

    def stop_after_2(rec):
        if rec["generation"] == 2:
            raise Stop

    with pytest.raises(Stop):
        tune(_cfg(), tmp_path, progress=False, on_generation=stop_after_2)
    resumed = tune(None, tmp_path, resume=True, progress=False)
    assert np.array_equal(resumed.best_x, reference_run.best_x)
    assert [h["best"] for h in resumed.history] == [h["best"] for h in reference_run.history]
    assert resumed.complete
    with pytest.raises(ConfigError, match="different run"):
        tune(_cfg(seed=99), tmp_path, resume=True, progress=False)


def test_parallel_backends_give_the_local_result(reference_run):
    from distributed import LocalCluster

    pool = tune(_cfg(), None, progress=False, workers=2)
    assert np.array_equal(pool.best_x, reference_run.best_x)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        dk = tune(_cfg(), None, progress=False, dask=cluster.scheduler_address)
    assert np.array_equal(dk.best_x, reference_run.best_x)
    assert [h["best"] for h in dk.history] == [h["best"] for h in reference_run.history]


def test_termination_by_stagnation_and_time():
    r = tune(_cfg(generations=50, stagnation=2, stagnation_tol=1e9), None, progress=False)
    assert r.complete and len(r.history) < 50
    r = tune(_cfg(generations=10_000, max_time_s=0.5), None, progress=False)
    assert r.complete and len(r.history) < 10_000


def test_pareto_front(tmp_path):
    from washout.jobs.tune import write_outputs
    from washout.tuning import compare

    r = tune(_cfg(pareto=True, population=10, generations=3), None, progress=False)
    assert r.front_F is not None and r.front_F.shape[1] == 2 and r.front_x.shape[0] == r.front_F.shape[0]
    assert np.all(np.diff(r.front_F[:, 0]) >= 0)  # sorted by perception error
    # no member dominates another
    F = r.front_F
    for i in range(len(F)):
        assert not np.any(np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1))
    ev = r.problem.evaluator
    chosen = ev.evaluate_full(r.best.to_vector())
    assert chosen.objective == pytest.approx(np.min(F.sum(axis=1)))
    write_outputs(r, tmp_path, compare(r), plots=True)
    lines = (tmp_path / "pareto" / "front.csv").read_text().splitlines()
    assert lines[0].startswith("index,perception_error,platform_usage") and len(lines) == len(F) + 1
    assert (tmp_path / "pareto" / "front.png").is_file() and (tmp_path / "pareto" / "params_000.json").is_file()


def test_tune_config_validation(tmp_path):
    from washout.tuning import load_config

    with pytest.raises(ConfigError, match="at least one training scenario"):
        TuneConfig()
    with pytest.raises(ConfigError, match="'population' must be at least 2, got 0"):
        _cfg(population=0)
    with pytest.raises(ConfigError, match="unknown tune key.*'populaton'"):
        TuneConfig.from_dict({"scenarios": ["surge_step"], "populaton": 3})
    with pytest.raises(ConfigError, match="unknown optimal key"):
        _cfg(owf={"q_f": 1})
    p = tmp_path / "t.toml"
    p.write_text('[tune]\nscenarios = ["surge_step"]\n[tune.objective.weights]\ncorrelation = 2.0\n')
    cfg = load_config(p)
    assert cfg.objective.weights.correlation == 2.0 and TuneConfig.from_dict(cfg.to_dict()) == cfg
    p.write_text('[tune]\nscenarios = ["surge_step"]\nbogus = 1\n')
    with pytest.raises(ConfigError, match=f"{p}.*bogus"):
        load_config(p)
    from washout.errors import ScenarioError

    with pytest.raises(ScenarioError, match="unknown scenario 'nope'"):
        tune(TuneConfig(scenarios=("nope",)), None, progress=False)


def test_cli_config_file_may_leave_the_scenarios_to_the_options(tmp_path):
    """A --config file with only the objective's weights, the scenarios from --scenario: the
    options go on top of the file, and the whole is validated once (errors name the file)."""
    from washout.cli import build_parser
    from washout.cli.tune import config_from_args

    p = tmp_path / "w.toml"
    p.write_text("[tune.objective.weights]\nfalse_cue = 3.0\n")
    args = build_parser().parse_args(["tune", "--config", str(p), "--scenario", "surge_step"])
    cfg = config_from_args(args)
    assert cfg.scenarios == ("surge_step",) and cfg.objective.weights.false_cue == 3.0
    p.write_text("[tune.objective.weights]\nfalse_cue = -1\n")
    with pytest.raises(ConfigError, match=f"{p}: .*false_cue must be non-negative"):
        config_from_args(build_parser().parse_args(["tune", "--config", str(p), "--scenario", "surge_step"]))


def test_checkpoint_errors(tmp_path):
    from washout.tuning.checkpoint import load_checkpoint

    with pytest.raises(ConfigError, match="no checkpoint"):
        load_checkpoint(tmp_path)
    (tmp_path / "checkpoint.pkl").write_bytes(b"not a pickle")
    with pytest.raises(ConfigError, match="not a readable tuning checkpoint"):
        load_checkpoint(tmp_path)


def test_terms_are_reported_in_history(reference_run):
    for h in reference_run.history:
        assert set(h["best_terms"]) == set(TERMS)
        assert h["infeasible"] == h["unstable"] + h["outside_envelope"]
        assert h["evaluated"] >= 1 and h["mean"] is not None
