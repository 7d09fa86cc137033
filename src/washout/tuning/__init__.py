"""Genetic-algorithm tuning of the optimal washout filter (the reference paper's section 4).

- :mod:`.objective`: the sub-objectives I-V, their normalisation and weights;
- :mod:`.filterbank`: fast simulation of reduced-filter candidates from their coefficients;
- :mod:`.problem`: chromosome, bounds, initial population, candidate evaluation, the pymoo problem;
- :mod:`.runner`: configuration, evaluation backends (process pool, Dask), the generation loop;
- :mod:`.checkpoint`: per-generation checkpoints and resuming;
- :mod:`.results`: the parameter file, the before/after table and the figures;
- :mod:`.experiment`: the paper's experiment end to end (``washout experiment``).

Typical use::

    from washout.tuning import TuneConfig, run_tuning
    rep = run_tuning(TuneConfig(scenarios=("cruise",), validate=("turn",), population=40,
                                generations=30, seed=1), "out/tune")
"""
from .objective import TERMS, ObjectiveConfig, ObjectiveWeights
from .problem import CandidateEvaluator, GeneLayout, TuningProblem, initial_population, prepare_scenario
from .results import TuningReport, compare, run_tuning, write_outputs
from .runner import TuneConfig, TuneResult, build_problem, load_config, tune

__all__ = ["TERMS", "ObjectiveConfig", "ObjectiveWeights", "CandidateEvaluator", "GeneLayout", "TuningProblem",
           "initial_population", "prepare_scenario", "TuneConfig", "TuneResult", "build_problem", "load_config",
           "tune", "TuningReport", "compare", "run_tuning", "write_outputs", "run_experiment"]


def __getattr__(name):  # the experiment pulls in JSBSim and the report: load it on demand
    if name == "run_experiment":
        from .experiment import run_experiment

        return run_experiment
    raise AttributeError(name)
