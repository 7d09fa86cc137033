"""Running the genetic algorithm: configuration, evaluation backends, the generation loop, checkpoints.

:func:`tune` is the library entry point behind ``washout tune``:

1. the training scenarios are flown (or built), scaled and sensed on the aircraft side once;
2. the LQR optimal washout filter is designed and reduced to the paper's eq. 18 entries: the seed;
3. pymoo's GA (real-valued SBX crossover and polynomial mutation, fitness survival: elitist) or,
   with ``pareto``, NSGA-II on (perception error, platform usage) runs from the seed and
   perturbations of it (:mod:`washout.tuning.problem`), seeded with ``seed``;
4. every generation a checkpoint is written; a run interrupted at any point continues with
   ``resume`` and reaches the result of an uninterrupted run with the same seed (the whole
   pymoo algorithm, its random generator included, is what is checkpointed);
5. the termination rule: at most ``generations`` generations, or ``stagnation`` generations in
   a row without an improvement of the best objective above ``stagnation_tol``, or
   ``max_time_s`` of wall time (summed over resumed sessions), whichever comes first.

Evaluation backends, all giving the same numbers (the evaluation is deterministic and every
random draw happens in this process): in this process (``workers=1``), a pool of ``workers``
processes (pymoo ``StarmapParallelization`` over ``multiprocessing.Pool.starmap``), or a Dask
distributed cluster (``dask="tcp://host:8786"``, pymoo ``DaskParallelization``; the evaluator is
scattered to the workers once). Each population is cut into one chunk per worker.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..cueing.owf_reduce import CHANNELS, ReducedOWFCoefficients
from ..errors import ConfigError
from ..platform.limits import PlatformLimits
from ..validation import boolean, check_keys, integer, number, optional_number, set_fields
from ._threads import single_threaded_children
from .objective import TERMS, ObjectiveConfig
from .problem import (
    CandidateEvaluator,
    GeneLayout,
    TuningProblem,
    initial_population,
    install_worker,
    prepare_scenario,
)

__all__ = [
    "TuneConfig",
    "TuneResult",
    "load_config",
    "tune",
    "build_problem",
    "versions",
    "ActiveTimeTermination",
]


# ============================================================================ configuration
def _int(name: str, v, lo: int) -> int:
    return integer(v, f"tune '{name}'", lo=lo)


def _float(name: str, v, *, positive: bool = False, optional: bool = False) -> float | None:
    if optional:
        return optional_number(v, f"tune '{name}'", positive=positive, nonnegative=True)
    return number(v, f"tune '{name}'", positive=positive, nonnegative=True)


def _names(name: str, v) -> tuple:
    if isinstance(v, str):
        v = (v,)
    try:
        t = tuple(v)
    except TypeError:
        raise ConfigError(f"tune '{name}' must be a list of scenario names, got {v!r}") from None
    if not all(isinstance(s, str) and s for s in t):
        raise ConfigError(f"tune '{name}' must be a list of scenario names, got {v!r}")
    return t


@dataclass(frozen=True)
class TuneConfig:
    """What ``washout tune`` does; frozen and validated.

    Attributes
    ----------
    scenarios : tuple of str
        Training scenarios (built-in names or scenario .toml paths); at least one.
    validate : tuple of str
        Held-out scenarios, evaluated before and after but never optimised on.
    population : int
        Population size (at least 2).
    generations : int
        Largest number of generations (the initial population is generation 1).
    seed : int
        Seed of the initial perturbations and of pymoo's random generator.
    workers : int
        Evaluation processes on this machine (1: in this process). Does not change results.
    dask : str or None
        Address of a Dask scheduler to evaluate on instead. Does not change results.
    pareto : bool
        NSGA-II on (perception error, platform usage) instead of the scalar GA.
    stagnation : int
        Stop after this many generations in a row without improvement (0: never).
    stagnation_tol : float
        Smallest improvement of the best objective that counts.
    max_time_s : float or None
        Wall-time budget in s (None: none).
    rate_hz : float
        Sample rate the scenarios are run at.
    duration_s : float or None
        Scenario duration override (None: each scenario's own).
    scenario_seed : int or None
        Turbulence seed of JSBSim scenarios (None: each scenario's own).
    channels : tuple of str
        Channels whose coefficients are genes.
    bounds_factor, spread : float
        Gene bounds and initial perturbation size (:mod:`washout.tuning.problem`).
    crossover_prob, crossover_eta, mutation_eta : float
        SBX crossover probability and distribution index; polynomial-mutation distribution index.
    objective : ObjectiveConfig
        Weights and constants of the objective (:mod:`washout.tuning.objective`).
    owf : mapping
        Overrides of the LQR design weights (keys of :class:`washout.cueing.optimal.OWFConfig`).
    vestibular : str
        Vestibular model name.
    platform : str or None
        Take the envelope from this platform model ('irb7600', 'hexapod') and evaluate the
        results through it; None: the placeholder envelope (or ``limits``).
    limits : mapping or None
        An explicit envelope (keys of :class:`~washout.platform.limits.PlatformLimits`).
    """

    scenarios: tuple = ()
    validate: tuple = ()
    population: int = 40
    generations: int = 30
    seed: int = 0
    workers: int = 1
    dask: str | None = None
    pareto: bool = False
    stagnation: int = 0
    stagnation_tol: float = 1e-6
    max_time_s: float | None = None
    rate_hz: float = 100.0
    duration_s: float | None = None
    scenario_seed: int | None = None
    channels: tuple = tuple(CHANNELS)
    bounds_factor: float = 1.0
    spread: float = 0.05
    crossover_prob: float = 0.9
    crossover_eta: float = 15.0
    mutation_eta: float = 20.0
    objective: ObjectiveConfig = field(default_factory=ObjectiveConfig)
    owf: Mapping = field(default_factory=dict)
    vestibular: str = "telban_cardullo"
    platform: str | None = None
    limits: Mapping | None = None

    def __post_init__(self):
        sc = _names("scenarios", self.scenarios)
        if not sc:
            raise ConfigError("tune needs at least one training scenario (--scenario NAME)")
        set_fields(self, scenarios=sc)
        set_fields(self, validate=_names("validate", self.validate))
        set_fields(self, population=_int("population", self.population, 2))
        set_fields(self, generations=_int("generations", self.generations, 1))
        set_fields(self, seed=_int("seed", self.seed, 0))
        set_fields(self, workers=_int("workers", self.workers, 1))
        if self.dask is not None and (not isinstance(self.dask, str) or not self.dask.strip()):
            raise ConfigError(
                f"tune 'dask' must be a scheduler address such as tcp://host:8786, got {self.dask!r}"
            )
        boolean(self.pareto, "tune 'pareto'")
        set_fields(self, stagnation=_int("stagnation", self.stagnation, 0))
        set_fields(self, stagnation_tol=_float("stagnation_tol", self.stagnation_tol))
        set_fields(self, max_time_s=_float("max_time_s", self.max_time_s, positive=True, optional=True))
        set_fields(self, rate_hz=_float("rate_hz", self.rate_hz, positive=True))
        set_fields(self, duration_s=_float("duration_s", self.duration_s, positive=True, optional=True))
        if self.scenario_seed is not None:
            set_fields(self, scenario_seed=_int("scenario_seed", self.scenario_seed, 0))
        ch = _names("channels", self.channels)
        bad = [c for c in ch if c not in CHANNELS]
        if bad or not ch:
            raise ConfigError(
                f"tune 'channels' must be a non-empty subset of {list(CHANNELS)}, got {list(ch)}"
            )
        set_fields(self, channels=tuple(c for c in CHANNELS if c in ch))
        set_fields(self, bounds_factor=_float("bounds_factor", self.bounds_factor, positive=True))
        set_fields(self, spread=_float("spread", self.spread))
        p = number(self.crossover_prob, "tune 'crossover_prob'", nonnegative=True)
        if p > 1:
            raise ConfigError(f"tune 'crossover_prob' must be in [0, 1], got {p}")
        set_fields(self, crossover_prob=p)
        set_fields(self, crossover_eta=_float("crossover_eta", self.crossover_eta, positive=True))
        set_fields(self, mutation_eta=_float("mutation_eta", self.mutation_eta, positive=True))
        if not isinstance(self.objective, ObjectiveConfig):
            raise ConfigError("tune 'objective' must be an ObjectiveConfig")
        if not isinstance(self.owf, Mapping):
            raise ConfigError(f"tune 'owf' must be a table of LQR design weights, got {self.owf!r}")
        from ..cueing.optimal import OWFConfig

        OWFConfig.from_dict(dict(self.owf))  # validates (unknown keys are errors)
        set_fields(self, owf=_freeze(self.owf))
        from ..perception.vestibular import get_model

        get_model(self.vestibular)
        if self.platform is not None:
            from ..platform import PLATFORM_NAMES

            if self.platform not in PLATFORM_NAMES:
                raise ConfigError(
                    f"tune 'platform' must be one of {', '.join(PLATFORM_NAMES)}, got {self.platform!r}"
                )
        if self.limits is not None:
            if self.platform is not None:
                raise ConfigError("tune: give either 'platform' or 'limits', not both")
            PlatformLimits.from_dict(dict(self.limits))
            set_fields(self, limits=_freeze(self.limits))

    # ------------------------------------------------------------------ mapping form
    def to_dict(self) -> dict:
        d = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "objective":
                v = v.to_dict()
            elif isinstance(v, tuple):
                v = list(v)
            elif isinstance(v, Mapping):
                v = _thaw(v)
            d[f.name] = v
        return d

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "tune") -> TuneConfig:
        """From a mapping such as a TOML ``[tune]`` table; unknown keys are errors."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where} configuration must be a table, got {d!r}")
        kw = check_keys(d, [f.name for f in fields(cls)], where)
        if "objective" in kw:
            kw["objective"] = ObjectiveConfig.from_dict(kw["objective"], f"{where}.objective")
        try:
            return cls(**kw)
        except TypeError as exc:  # pragma: no cover - guarded by the key check
            raise ConfigError(f"{where}: {exc}") from None

    def with_overrides(self, **kw) -> TuneConfig:
        """A copy with some fields replaced (validated)."""
        return replace(self, **kw)


class _FrozenDict(dict):
    """A dict that refuses changes, hashable enough for a frozen dataclass field."""

    def _refuse(self, *a, **k):
        raise TypeError("configuration tables are read-only")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _refuse

    def __reduce__(self):
        return (_FrozenDict, (dict(self),))


def _freeze(v):
    if isinstance(v, Mapping):
        return _FrozenDict({str(k): _freeze(x) for k, x in v.items()})
    if isinstance(v, list):
        return tuple(_freeze(x) for x in v)
    return v


def _thaw(v):
    if isinstance(v, Mapping):
        return {k: _thaw(x) for k, x in v.items()}
    if isinstance(v, tuple):
        return [_thaw(x) for x in v]
    return v


def load_config(path: str | Path) -> TuneConfig:
    """Read a tuning configuration from TOML (a ``[tune]`` table, or the keys at top level)."""
    from ..io import read_config

    return read_config(path, "tune", "tuning configuration file", TuneConfig.from_dict)


def versions() -> dict:
    """Versions of washout and of the libraries the result depends on."""
    import platform as _pf

    import control
    import pymoo
    import scipy

    from .. import __version__

    out = {
        "washout": __version__,
        "python": _pf.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "control": control.__version__,
        "pymoo": getattr(pymoo, "__version__", None) or _pymoo_version(),
    }
    try:
        import jsbsim

        out["jsbsim"] = jsbsim.__version__
    except Exception:  # optional for synthetic scenarios
        pass
    return out


def _pymoo_version() -> str:
    from pymoo.version import __version__

    return __version__


# ============================================================================ building the problem
def load_traces(names: Sequence[str], config: TuneConfig) -> list:
    """The traces of scenario names at the configured rate and duration (ScenarioError if unknown)."""
    from ..scenarios import make_trace

    out = []
    for name in names:
        base, sep, seed = str(name).rpartition("@")
        if sep and seed.isdigit():  # NAME@SEED: a JSBSim scenario flown with another seed
            tr = make_trace(base, seed=int(seed), rate_hz=config.rate_hz, duration=config.duration_s)
        else:
            tr = make_trace(
                name, seed=config.scenario_seed, rate_hz=config.rate_hz, duration=config.duration_s
            )
        out.append(tr.at_rate(config.rate_hz))
    return out


def envelope(config: TuneConfig) -> tuple[PlatformLimits, Any]:
    """The envelope the tuning keeps to, and the platform model (or None).

    The pipeline's rule (:func:`washout.pipeline.envelope_for`); the configuration names either
    a platform or explicit limits, never both.
    """
    from ..pipeline import envelope_for

    plat = None
    if config.platform is not None:
        from ..platform import get_platform

        plat = get_platform(config.platform)
    limits = PlatformLimits.from_dict(_thaw(config.limits)) if config.limits is not None else None
    return envelope_for(plat, limits), plat


def seed_coefficients(config: TuneConfig) -> ReducedOWFCoefficients:
    """The LQR optimal washout filter reduced to the paper's form: the genetic algorithm's seed.

    The design is deterministic, so it is computed once per (weights, vestibular model) in a process.
    With a ``platform`` and no ``owf`` overrides (and the default vestibular model) the seed is
    that platform's sized design (:func:`washout.cueing.platform_design.platform_params`, cached),
    the filter ``washout run --cueing optimal --platform NAME`` runs.
    """
    import json

    key = (json.dumps(_thaw(config.owf), sort_keys=True), config.vestibular, config.platform)
    hit = _SEED_CACHE.get(key)
    if hit is None and config.platform is not None and not config.owf:
        from ..cueing.optimal import OWFConfig

        if config.vestibular == OWFConfig().vestibular:
            from ..cueing.platform_design import platform_params
            from ..platform import get_platform

            path = platform_params("optimal", get_platform(config.platform))
            hit = _SEED_CACHE[key] = ReducedOWFCoefficients.load(path)
    if hit is None:
        from ..cueing.optimal import OWFConfig, design_owf
        from ..perception.vestibular import get_model

        cfg = OWFConfig.from_dict(_thaw(config.owf)) if config.owf else OWFConfig()
        cfg = replace(cfg, vestibular=config.vestibular)
        hit = _SEED_CACHE[key] = design_owf(
            get_model(config.vestibular), cfg, reduce=True
        ).reduced_coefficients()
    return hit


_SEED_CACHE: dict = {}


def build_problem(config: TuneConfig, *, notice: Callable[[str], None] | None = None) -> TuningProblem:
    """Scenarios, seed, gene layout and evaluator of a configuration, as a pymoo problem."""
    from ..perception.vestibular import get_model
    from ..scaling import Scaling

    say = notice or (lambda m: None)
    ves = get_model(config.vestibular)
    limits, _ = envelope(config)
    say(f"training scenarios: {', '.join(config.scenarios)}")
    traces = load_traces(config.scenarios, config)
    scaling = Scaling()
    data = [
        prepare_scenario(tr, scaling, ves, config.objective.active_fraction, name=n)
        for tr, n in zip(traces, config.scenarios)
    ]
    say("designing the LQR optimal washout filter (seed)")
    seed = seed_coefficients(config)
    layout = GeneLayout(seed, config.channels, config.bounds_factor)
    ev = CandidateEvaluator(seed, data, limits, ves, config.objective)
    return TuningProblem(layout, ev, pareto=config.pareto)


# ============================================================================ termination
from pymoo.core.termination import TerminateIfAny, Termination  # noqa: E402
from pymoo.termination.ftol import MultiObjectiveSpaceTermination, SingleObjectiveSpaceTermination  # noqa: E402
from pymoo.termination.max_gen import MaximumGenerationTermination  # noqa: E402
from pymoo.termination.robust import RobustTermination  # noqa: E402


class ActiveTimeTermination(Termination):
    """Stop after ``max_time`` s of wall time, summed over the sessions of a resumed run.

    The clock is saved with the checkpoint (pickling stores the time used so far) and restarts
    when the checkpoint is loaded, so the time between an interruption and its resumption does
    not count.
    """

    def __init__(self, max_time: float):
        super().__init__()
        self.max_time = float(max_time)
        self.used = 0.0
        self._since = time.monotonic()

    def elapsed(self) -> float:
        return self.used + (time.monotonic() - self._since)

    def _update(self, algorithm):
        return self.elapsed() / self.max_time

    def __getstate__(self):
        d = self.__dict__.copy()
        d["used"] = self.elapsed()
        d.pop("_since", None)
        return d

    def __setstate__(self, d):
        self.__dict__.update(d)
        self._since = time.monotonic()


def make_termination(config: TuneConfig) -> Termination:
    """Generations, stagnation and wall time; the first one reached ends the run."""
    crit: list[Termination] = [MaximumGenerationTermination(config.generations)]
    if config.stagnation > 0:
        inner = (
            MultiObjectiveSpaceTermination(tol=max(config.stagnation_tol, 1e-12))
            if config.pareto
            else SingleObjectiveSpaceTermination(tol=config.stagnation_tol)
        )
        crit.append(RobustTermination(inner, period=config.stagnation))
    if config.max_time_s is not None:
        crit.append(ActiveTimeTermination(config.max_time_s))
    return TerminateIfAny(*crit)


def make_algorithm(problem: TuningProblem, tc: TuneConfig):
    """pymoo GA (or NSGA-II) with SBX crossover and polynomial mutation, seeded initial population."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM

    X0 = initial_population(problem.layout, tc.population, tc.seed, tc.spread)
    kw = dict(
        pop_size=tc.population,
        sampling=X0,
        crossover=SBX(prob=tc.crossover_prob, eta=tc.crossover_eta),
        mutation=PM(eta=tc.mutation_eta),
        eliminate_duplicates=True,
    )
    alg = NSGA2(**kw) if tc.pareto else GA(**kw)
    alg.setup(problem, termination=make_termination(tc), seed=tc.seed, verbose=False)
    return alg


# ============================================================================ backends
def _start_method():
    """The multiprocessing context of the worker pool.

    ``fork`` where it exists and this process runs no other thread (fast, nothing re-imported;
    forking a process with threads can deadlock its children), otherwise ``spawn`` (workers
    import the main module again: scripts must guard their entry point with
    ``if __name__ == "__main__":``).
    """
    import multiprocessing as mp
    import threading

    if "fork" in mp.get_all_start_methods() and threading.active_count() == 1:
        return mp.get_context("fork")
    return mp.get_context("spawn")


class _Backend:
    """Where populations are evaluated: this process, a process pool, or a Dask cluster."""

    def __init__(self, problem: TuningProblem, workers: int, dask: str | None):
        self.problem = problem
        self.workers = workers
        self.dask = dask
        self.pool = None
        self.client = None
        self.description = "in this process"

    def __enter__(self):
        from pymoo.parallelization import DaskParallelization, StarmapParallelization

        ev = self.problem.evaluator
        if self.dask is not None:
            try:
                from distributed import Client
            except ImportError:  # pragma: no cover - a declared dependency
                raise ConfigError("--dask needs the 'distributed' package") from None
            try:
                self.client = Client(self.dask, timeout=30)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError(f"cannot connect to the Dask scheduler at {self.dask!r} ({exc})") from None
            fut = self.client.scatter(ev, broadcast=True)
            n = max(1, sum(self.client.nthreads().values()))
            self.problem.attach(DaskParallelization(self.client), fut, n)
            self.description = f"on the Dask cluster at {self.dask} ({n} worker threads)"
        elif self.workers > 1:
            with single_threaded_children():
                self.pool = _start_method().Pool(self.workers, initializer=install_worker, initargs=(ev,))
            self.problem.attach(StarmapParallelization(self.pool.starmap), None, self.workers)
            self.description = f"in {self.workers} worker processes"
        else:
            self.problem.attach(None, ..., 1)
        return self

    def __exit__(self, *exc):
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
        if self.client is not None:
            self.client.close()
        self.problem.attach(None, ..., 1)
        return False


# ============================================================================ the run
@dataclass(frozen=True, eq=False)
class TuneResult:
    """The outcome of :func:`tune`.

    Attributes
    ----------
    config : TuneConfig
    problem : TuningProblem
        Holds the gene layout and the evaluator of the training scenarios.
    seed : ReducedOWFCoefficients
        The LQR solution.
    best : ReducedOWFCoefficients
        The tuned filter (for a Pareto run: the front member with the smallest scalar objective).
    best_x : ndarray
        Its chromosome.
    history : tuple of dict
        One record per generation (see :func:`_record`).
    front_x : ndarray or None
        Pareto run: chromosomes of the front, shape (k, n_var).
    front_F : ndarray or None
        Pareto run: their (perception error, platform usage), shape (k, 2).
    n_evaluations : int
    wall_s : float
        Wall time of the optimisation in this session, s.
    complete : bool
        The termination rule was reached (not interrupted).
    """

    config: TuneConfig
    problem: TuningProblem
    seed: ReducedOWFCoefficients
    best: ReducedOWFCoefficients
    best_x: np.ndarray
    history: tuple
    front_x: np.ndarray | None
    front_F: np.ndarray | None
    n_evaluations: int
    wall_s: float
    complete: bool


def _record(alg, prev_eval: int, dt: float, elapsed: float) -> dict:
    """One history line: generation, evaluations, best and mean objective, infeasible counts."""
    pop = alg.pop
    obj = pop.get("objective").astype(float).reshape(-1)
    G = pop.get("G")
    feas = np.all(G <= 0, axis=1)
    off = alg.off if alg.off is not None else pop
    Go = off.get("G")
    n_new = alg.evaluator.n_eval - prev_eval
    opt = alg.opt
    opt_obj = opt.get("objective").astype(float).reshape(-1)
    opt_feas = np.all(opt.get("G") <= 0, axis=1)
    best_i = (
        int(np.argmin(np.where(opt_feas, opt_obj, np.inf))) if np.any(opt_feas) else int(np.argmin(opt_obj))
    )
    terms = opt.get("terms")[best_i]
    rec = {
        "generation": int(alg.n_gen) - 1,  # pymoo has already counted on to the next one
        "evaluations": int(alg.evaluator.n_eval),
        "best": float(opt_obj[best_i]) if opt_feas[best_i] else None,
        "mean": float(np.mean(obj[feas])) if np.any(feas) else None,
        "feasible_in_population": int(np.sum(feas)),
        "evaluated": int(len(off)),
        "infeasible": int(np.sum(np.any(Go > 0, axis=1))),
        "unstable": int(np.sum(Go[:, 0] > 0)),
        "outside_envelope": int(np.sum((Go[:, 0] <= 0) & (Go[:, 1] > 0))),
        "evals_per_s": float(n_new / dt) if dt > 0 else None,
        "elapsed_s": float(elapsed),
        "best_terms": {k: float(v) for k, v in zip(TERMS, terms)},
    }
    if alg.problem.n_obj == 2:
        F = opt.get("F")[opt_feas] if np.any(opt_feas) else np.empty((0, 2))
        rec["front_size"] = int(F.shape[0])
        rec["min_perception"] = float(F[:, 0].min()) if F.size else None
        rec["min_platform"] = float(F[:, 1].min()) if F.size else None
    return rec


def _bar(total: int, initial: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc="tuning",
        unit="gen",
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        leave=True,
    )


def _fmt(v) -> str:
    return "-" if v is None else f"{v:.4g}"


def tune(
    config: TuneConfig | None = None,
    out: str | Path | None = None,
    *,
    resume: bool = False,
    progress: bool = True,
    notice: Callable[[str], None] | None = None,
    on_generation: Callable[[dict], None] | None = None,
    workers: int | None = None,
    dask: str | None = None,
) -> TuneResult:
    """Run the genetic-algorithm tuning.

    Parameters
    ----------
    config : TuneConfig, optional
        What to do; required unless ``resume``.
    out : path, optional
        Folder of the checkpoint (``checkpoint.pkl``, written every generation). None: no
        checkpoint (then no resume either).
    resume : bool
        Continue the run checkpointed in ``out`` (its configuration is used; ``config`` must
        be None or describe the same run).
    progress : bool
        Show a progress bar on stderr (generation, best and mean objective, evaluations/s).
    notice : callable, optional
        Receives one-line progress messages (setup steps).
    on_generation : callable, optional
        Called with each generation's history record after its checkpoint is written.
    workers, dask : optional
        Override the configuration's evaluation backend (a resumed run may use another one).

    Returns
    -------
    TuneResult

    Raises
    ------
    ConfigError, ScenarioError
        Bad configuration, unknown scenario, missing or unreadable checkpoint.
    """
    from .checkpoint import load_checkpoint, save_checkpoint

    say = notice or (lambda m: None)
    if resume:
        if out is None:
            raise ConfigError("resume needs the folder of the interrupted run")
        state = load_checkpoint(out)
        saved = TuneConfig.from_dict(state["config"])
        if config is not None and _run_defining(config) != _run_defining(saved):
            raise ConfigError(
                f"{out}: the checkpoint is of a different run (configuration differs); "
                "resume it without a new configuration"
            )
        config = saved
        alg = state["algorithm"]
        history = list(state["history"])
        complete = bool(state.get("complete", False))
        say(f"resuming {out} at generation {len(history)}")
    else:
        if config is None:
            raise ConfigError("tune needs a configuration")
        problem = build_problem(config, notice=say)
        alg = make_algorithm(problem, config)
        history = []
        complete = False
    problem = alg.problem
    w = config.workers if workers is None else workers
    dk = config.dask if dask is None else dask
    t_start = time.perf_counter()
    n_at_start = alg.evaluator.n_eval
    with _Backend(problem, w, dk) as backend:
        say(
            f"evaluating {backend.description}; {problem.n_var} genes, population {config.population}, "
            f"at most {config.generations} generations"
        )
        bar = _bar(config.generations, len(history), progress and not complete)
        try:
            last_t = time.perf_counter()
            while not complete and alg.has_next():
                prev = alg.evaluator.n_eval
                alg.next()
                now = time.perf_counter()
                elapsed = (history[-1]["elapsed_s"] if history else 0.0) + (now - last_t)
                rec = _record(alg, prev, now - last_t, elapsed)
                last_t = now
                history.append(rec)
                complete = not alg.has_next()
                if out is not None:
                    save_checkpoint(
                        out,
                        {
                            "config": config.to_dict(),
                            "algorithm": alg,
                            "history": history,
                            "complete": complete,
                        },
                    )
                bar.update(1)
                bar.set_postfix_str(
                    f"best {_fmt(rec['best'])} mean {_fmt(rec['mean'])} "
                    f"infeasible {rec['infeasible']}/{rec['evaluated']} "
                    f"{_fmt(rec['evals_per_s'])} eval/s",
                    refresh=True,
                )
                if on_generation is not None:
                    on_generation(rec)
        finally:
            bar.close()
    return _result(
        config, alg, history, complete, time.perf_counter() - t_start, alg.evaluator.n_eval - n_at_start
    )


def _run_defining(cfg: TuneConfig) -> dict:
    d = cfg.to_dict()
    for k in ("workers", "dask"):
        d.pop(k)
    return d


def _result(config: TuneConfig, alg, history: list, complete: bool, wall: float, n_new: int) -> TuneResult:
    problem = alg.problem
    layout = problem.layout
    opt = alg.opt
    X = opt.get("X")
    obj = opt.get("objective").astype(float).reshape(-1)
    feas = np.all(opt.get("G") <= 0, axis=1)
    if not np.any(feas):
        raise ConfigError(
            "tuning found no feasible filter (every candidate was unstable or left the envelope); "
            "check the envelope and the training scenarios"
        )
    idx = np.flatnonzero(feas)
    best_i = idx[int(np.argmin(obj[idx]))]
    front_x = front_F = None
    if config.pareto:
        F = opt.get("F")[idx]
        order = np.argsort(F[:, 0], kind="stable")
        front_x, front_F = X[idx][order], F[order]
    best_x = np.asarray(X[best_i], float)
    return TuneResult(
        config,
        problem,
        layout.seed,
        layout.coefficients(best_x),
        best_x,
        tuple(history),
        front_x,
        front_F,
        int(alg.evaluator.n_eval),
        wall,
        complete,
    )
