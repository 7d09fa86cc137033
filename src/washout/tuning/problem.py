"""The tuning problem: chromosome, bounds, initial population, candidate evaluation, pymoo problem.

Chromosome. The genes are the free coefficients of the reduced optimal washout filter (the
paper's eq. 18-20): per entry W_ij the numerator N(s) and the denominator D(s) without its
leading 1 (:meth:`~washout.cueing.owf_reduce.ReducedOWFCoefficients.to_vector`). The zeros at
s = 0 and the monic leading coefficients are structure and never change. ``channels`` selects
whose entries are genes (default all four: 89 genes with the paper's 5th-order entries); the
others stay at the seed.

Bounds, from the seed x0 and ``bounds_factor`` b (default 1):

- denominator genes: [x0 / (1 + b), x0 (1 + b)] (a factor 2 either way; they are positive for a
  stable seed and stay positive, a necessary condition of stability);
- numerator genes: x0 +- b s, with s = max(|x0|, 0.1 max|numerator of the same entry|), so a
  coefficient that is nearly zero in the seed can still move on the scale of its neighbours.

Initial population: the seed itself, then perturbations of it drawn with ``numpy.random.default_rng(seed)``:
denominator genes multiplied by exp(spread z), numerator genes shifted by spread s z (z standard
normal, ``spread`` default 0.05), clipped to the bounds.

Evaluation (:class:`CandidateEvaluator`): per training scenario the filter is simulated from its
coefficients (:class:`~washout.tuning.filterbank.FilterBank`, a fast cueing run), the envelope
excess recorded, the motion saturated at the envelope
(:func:`~washout.tuning.objective.enforce_envelope`), and what the simulator pilot feels computed
by the pipeline's own piece (:func:`washout.perception.sense_cabin`: exact specific force and
rates, no small angles, then the vestibular model). The scaled input and the aircraft side come
from :meth:`washout.pipeline.Pipeline.prepare`, once per scenario (:func:`prepare_scenario`).
The terms of :mod:`washout.tuning.objective` are averaged over the scenarios.

Constraints (pymoo, feasible when <= 0):

- ``G[0]`` pole margin: largest real part of any entry's poles plus ``min_decay`` (right
  half-plane or too slow a pole is infeasible);
- ``G[1]`` envelope excess: largest fraction of any pose, velocity or acceleration limit used
  on any training scenario, minus 1.

An infeasible-by-poles candidate is not simulated: its objective and envelope constraint are
set to :data:`UNSIMULATED`, so every stable candidate ranks before it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pymoo.core.problem import Problem

from ..cueing.owf_reduce import CHANNELS, ReducedOWFCoefficients
from ..errors import ConfigError
from ..evaluation import sensed_deviation
from ..perception.simulator import sense_cabin
from ..perception.vestibular import VestibularModel
from ..pipeline import Pipeline
from ..platform.limits import PlatformLimits
from ..scaling import Scaling
from ..trace import Trace
from ..validation import number, set_fields
from .filterbank import FilterBank
from .objective import (
    TERMS,
    ObjectiveConfig,
    active_axes,
    combine,
    enforce_envelope,
    envelope_excess,
    objective_terms,
    split,
)

__all__ = [
    "ScenarioData",
    "prepare_scenario",
    "GeneLayout",
    "CandidateEvaluator",
    "CandidateResult",
    "TuningProblem",
    "initial_population",
    "evaluate_chunk",
    "OUT_COLUMNS",
    "UNSIMULATED",
]

#: objective and envelope-constraint value of a candidate that was not simulated (unstable)
UNSIMULATED = 1.0e6
#: columns of :meth:`CandidateEvaluator.evaluate_many`
OUT_COLUMNS = ("objective", "f_perception", "f_platform", "pole_margin", "envelope_excess") + TERMS


# ============================================================================ scenarios
@dataclass(frozen=True, eq=False)
class ScenarioData:
    """What the evaluation needs of one scenario, computed once.

    Attributes
    ----------
    name : str
    t : ndarray, shape (n,)
        Time, s (uniform).
    U : ndarray, shape (n, 6)
        Scaled cueing input (fx, fy, fz + g, p, q, r), the filters' input.
    ac_dev : ndarray, shape (n, 6)
        The aircraft pilot's sensed signals as deviations from 1 g at rest.
    active : ndarray, shape (6,) of bool
        Axes of the correlation term.
    """

    name: str
    t: np.ndarray
    U: np.ndarray
    ac_dev: np.ndarray
    active: np.ndarray

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def n(self) -> int:
        return int(self.t.size)


def prepare_scenario(
    trace: Trace,
    scaling: Scaling,
    vestibular: VestibularModel,
    active_fraction: float = 0.1,
    name: str | None = None,
) -> ScenarioData:
    """Scale the cueing input and sense the aircraft side of a trace: :meth:`Pipeline.prepare`."""
    prep = Pipeline(trace.dt, None, scaling=scaling, vestibular=vestibular).prepare(trace)
    ac = sensed_deviation(prep.sensed_aircraft, vestibular)
    act = active_axes(ac, np.asarray(vestibular.thresholds), active_fraction)
    return ScenarioData(
        name or trace.name,
        np.asarray(prep.trace.t, float),
        np.ascontiguousarray(prep.u_scaled),
        np.ascontiguousarray(ac),
        act,
    )


# ============================================================================ genes
@dataclass(frozen=True, eq=False)
class GeneLayout:
    """Which coefficients are genes, their bounds and their names.

    Parameters
    ----------
    seed : ReducedOWFCoefficients
        The LQR solution (reduced); its coefficients are the seed chromosome.
    channels : sequence of str
        Channels whose entries are genes (default all).
    bounds_factor : float
        b of the module docstring (positive).

    Attributes
    ----------
    free : ndarray of int
        Positions of the genes in the full coefficient vector.
    lower, upper : ndarray
        Gene bounds.
    is_den : ndarray of bool
        Which genes are denominator coefficients.
    scale : ndarray
        The numerator scale s of each gene (the magnitude of the denominator ones).
    full_seed : ndarray
        The seed's full coefficient vector.
    """

    seed: ReducedOWFCoefficients
    channels: tuple = tuple(CHANNELS)
    bounds_factor: float = 1.0
    # derived in __post_init__ (see Attributes)
    free: np.ndarray = field(init=False, repr=False)
    lower: np.ndarray = field(init=False, repr=False)
    upper: np.ndarray = field(init=False, repr=False)
    is_den: np.ndarray = field(init=False, repr=False)
    scale: np.ndarray = field(init=False, repr=False)
    full_seed: np.ndarray = field(init=False, repr=False)
    all_names: tuple = field(init=False, repr=False)

    def __post_init__(self):
        ch = tuple(self.channels)
        bad = [c for c in ch if c not in CHANNELS]
        if bad or not ch:
            raise ConfigError(
                f"tuning channels must be a non-empty subset of {list(CHANNELS)}, got {list(ch)}"
            )
        b = number(self.bounds_factor, "bounds_factor", positive=True)
        set_fields(self, channels=tuple(c for c in CHANNELS if c in ch), bounds_factor=b)
        if not self.seed.is_stable():
            raise ConfigError(
                "the seed filter is not stable (a pole in the right half-plane): it cannot seed the "
                "tuning; check the LQR design weights"
            )
        full = self.seed.to_vector()
        free, kind, scale, names = [], [], [], []
        pos = 0
        for name, i, j, e in self.seed.entries():
            nn, nd = len(e.num), len(e.den) - 1
            nscale = 0.1 * max(float(np.max(np.abs(e.num))), 1e-12)
            for q in range(nn):
                if name in self.channels:
                    free.append(pos + q)
                    kind.append(0)
                    scale.append(max(abs(full[pos + q]), nscale))
                names.append(f"{name}.W{i + 1}{j + 1}.num[{q}]")
            for q in range(nd):
                if name in self.channels:
                    free.append(pos + nn + q)
                    kind.append(1)
                    scale.append(abs(full[pos + nn + q]))
                names.append(f"{name}.W{i + 1}{j + 1}.den[{q + 1}]")
            pos += nn + nd
        free = np.array(free, int)
        kind = np.array(kind, int)
        scale = np.array(scale, float)
        x0 = full[free]
        is_den = (kind == 1) & (x0 > 0)
        lo = np.where(is_den, x0 / (1 + b), x0 - b * scale)
        hi = np.where(is_den, x0 * (1 + b), x0 + b * scale)
        set_fields(
            self,
            full_seed=full,
            free=free,
            is_den=is_den,
            scale=scale,
            lower=lo,
            upper=hi,
            all_names=tuple(names),
        )

    def __reduce__(self):  # the coefficient set holds read-only mappings: travel as its document
        return (_layout_from_state, (self.seed.to_dict(), self.channels, self.bounds_factor))

    @property
    def n_var(self) -> int:
        """Number of genes."""
        return int(self.free.size)

    @property
    def x0(self) -> np.ndarray:
        """The seed chromosome, shape (n_var,)."""
        return self.full_seed[self.free].copy()

    @property
    def names(self) -> tuple[str, ...]:
        """Gene names, e.g. ``surge_pitch.W11.num[0]``."""
        return tuple(self.all_names[k] for k in self.free)

    def expand(self, X: np.ndarray) -> np.ndarray:
        """Full coefficient vectors (the seed where a coefficient is not a gene), shape (k, n_full)."""
        X = np.atleast_2d(np.asarray(X, float))
        if X.shape[1] != self.n_var:
            raise ConfigError(f"chromosome needs {self.n_var} genes, got {X.shape[1]}")
        full = np.tile(self.full_seed, (X.shape[0], 1))
        full[:, self.free] = X
        return full

    def coefficients(self, x: np.ndarray) -> ReducedOWFCoefficients:
        """The coefficient set of chromosome ``x``."""
        return self.seed.with_vector(self.expand(x)[0])

    def to_dict(self) -> dict:
        return {"channels": list(self.channels), "bounds_factor": self.bounds_factor, "n_var": self.n_var}


def _layout_from_state(seed: dict, channels: tuple, bounds_factor: float) -> GeneLayout:
    return GeneLayout(ReducedOWFCoefficients.from_dict(seed), channels, bounds_factor)


def initial_population(layout: GeneLayout, size: int, seed: int, spread: float = 0.05) -> np.ndarray:
    """The seed chromosome and ``size - 1`` perturbations of it (module docstring), shape (size, n_var)."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 1:
        raise ConfigError(f"population must be a positive integer, got {size!r}")
    rng = np.random.default_rng(seed)
    x0 = layout.x0
    z = rng.standard_normal((int(size) - 1, x0.size))
    pert = np.where(layout.is_den, x0 * np.exp(spread * z), x0 + spread * layout.scale * z)
    X = np.vstack([x0[None, :], pert])
    return np.clip(X, layout.lower, layout.upper)


# ============================================================================ evaluation
@dataclass(frozen=True)
class CandidateResult:
    """One candidate's evaluation.

    Attributes
    ----------
    objective : float
        Weighted sum of the terms (:data:`UNSIMULATED` when not simulated).
    terms : dict
        Terms I-V averaged over the scenarios (NaN when not simulated).
    f_perception, f_platform : float
        The two objectives of the multi-objective form.
    pole_margin : float
        Largest pole real part plus ``min_decay``, rad/s (> 0: infeasible).
    envelope_excess : float
        Largest fraction of any limit used, minus 1 (> 0: infeasible).
    feasible : bool
    reason : str
        Empty when feasible, else why not.
    per_scenario : dict
        Scenario name -> its terms and envelope excess.
    """

    objective: float
    terms: dict
    f_perception: float
    f_platform: float
    pole_margin: float
    envelope_excess: float
    feasible: bool
    reason: str
    per_scenario: dict


def _unsimulated(margin: float, reason: str, per_scenario: dict) -> CandidateResult:
    """The result of a candidate that was not (or not fully) simulated: infeasible, NaN terms."""
    nan_terms = {k: math.nan for k in TERMS}
    return CandidateResult(
        UNSIMULATED, nan_terms, UNSIMULATED, UNSIMULATED, margin, UNSIMULATED, False, reason, per_scenario
    )


class CandidateEvaluator:
    """Evaluates coefficient vectors on the training scenarios; picklable (for worker processes).

    Parameters
    ----------
    template : ReducedOWFCoefficients
        The structure (and seed) of the candidates; full gene vectors use its layout.
    scenarios : sequence of ScenarioData
        Training scenarios (:func:`prepare_scenario`).
    limits : PlatformLimits
        The envelope.
    vestibular : VestibularModel
    objective : ObjectiveConfig
    """

    def __init__(
        self,
        template: ReducedOWFCoefficients,
        scenarios: Sequence[ScenarioData],
        limits: PlatformLimits,
        vestibular: VestibularModel,
        objective: ObjectiveConfig,
    ):
        if not scenarios:
            raise ConfigError("tuning needs at least one training scenario")
        self.template = template
        self.scenarios = tuple(scenarios)
        self.limits = limits
        self.vestibular = vestibular
        self.objective = objective
        self.thresholds = np.asarray(vestibular.thresholds, float)
        self._build()

    def _build(self):
        self._banks = {}
        self._stages = {}
        for sc in self.scenarios:
            key = round(sc.dt, 12)
            if key not in self._banks:
                self._banks[key] = FilterBank(self.template, sc.dt)
                self._stages[key] = self.vestibular.stage(sc.dt)
        self._any_bank = next(iter(self._banks.values()))

    def __getstate__(self):
        d = self.__dict__.copy()
        for k in ("_banks", "_stages", "_any_bank"):
            d.pop(k, None)
        d["template"] = self.template.to_dict()  # read-only mappings do not pickle; the document does
        return d

    def __setstate__(self, d):
        d = dict(d)
        d["template"] = ReducedOWFCoefficients.from_dict(d["template"])
        self.__dict__.update(d)
        self._build()

    @property
    def n_genes(self) -> int:
        return self._any_bank.n_genes

    # ------------------------------------------------------------------ pieces
    def pole_margin(self, x: np.ndarray) -> float:
        """Largest real part of any entry's poles plus ``min_decay``, rad/s."""
        return self._any_bank.max_pole_real(x) + self.objective.min_decay

    def cabin(self, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Commanded cabin pose, velocity, acceleration of coefficient vector ``x`` on scenario ``k``."""
        sc = self.scenarios[k]
        return self._banks[round(sc.dt, 12)].simulate(x, sc.U)

    def sense_sim(self, pose: np.ndarray, vel: np.ndarray, acc: np.ndarray, k: int) -> np.ndarray:
        """The simulator pilot's sensed deviation (n, 6) for a cabin motion on scenario ``k``."""
        sc = self.scenarios[k]
        _, _, sensed = sense_cabin(self._stages[round(sc.dt, 12)], pose, vel, acc)
        return sensed_deviation(sensed, self.vestibular)

    def scenario_terms(self, x: np.ndarray, k: int) -> tuple[np.ndarray, float]:
        """Terms I-VI (6,) on scenario ``k`` (enforced motion) and its envelope excess.

        Compiled (:func:`washout.kernels.objective.scenario_terms`); the reference code below
        inside ``washout.kernels.reference()``.
        """
        pose, vel, acc = self.cabin(x, k)
        from ..kernels import compiled

        if compiled():
            from ..kernels import objective as kobj
            from ..units import G_MPS2

            return kobj.scenario_terms(self, pose, vel, acc, k, G_MPS2)
        exc = envelope_excess(pose, vel, acc, self.limits)
        if not math.isfinite(exc):
            return np.full(len(TERMS), np.nan), math.inf
        pose, vel, acc = enforce_envelope(pose, vel, acc, self.limits)
        sim = self.sense_sim(pose, vel, acc, k)
        sc = self.scenarios[k]
        terms = objective_terms(sc.ac_dev, sim, pose, vel, acc, self.thresholds, self.limits, sc.active)
        return terms, exc

    # ------------------------------------------------------------------ whole candidates
    def evaluate_full(self, x: np.ndarray) -> CandidateResult:
        """Evaluate one full coefficient vector, with per-scenario detail."""
        x = np.asarray(x, float).reshape(-1)
        w = self.objective.weights
        margin = self.pole_margin(x)
        if not margin <= 0:
            return _unsimulated(
                margin,
                f"unstable: a pole has real part {margin - self.objective.min_decay:.4g} rad/s "
                f"(needs < {-self.objective.min_decay:g})",
                {},
            )
        per = {}
        all_terms = []
        worst = -math.inf
        for k, sc in enumerate(self.scenarios):
            terms, exc = self.scenario_terms(x, k)
            per[sc.name] = {
                "terms": dict(zip(TERMS, terms.tolist())),
                "objective": combine(terms, w),
                "envelope_excess": exc,
            }
            all_terms.append(terms)
            worst = max(worst, exc)
        if not math.isfinite(worst):
            return _unsimulated(margin, "the simulated motion is not finite", per)
        mean = np.mean(all_terms, axis=0)
        fp, fq = split(mean, w)
        reason = "" if worst <= 0 else f"leaves the envelope: uses {1 + worst:.3g} of a limit"
        return CandidateResult(
            float(combine(mean, w)),
            dict(zip(TERMS, mean.tolist())),
            float(fp),
            float(fq),
            margin,
            float(worst),
            worst <= 0,
            reason,
            per,
        )

    def evaluate_many(self, X: np.ndarray) -> np.ndarray:
        """Evaluate full coefficient vectors (k, n_genes); rows in :data:`OUT_COLUMNS` order."""
        X = np.atleast_2d(np.asarray(X, float))
        out = np.empty((X.shape[0], len(OUT_COLUMNS)))
        for r, x in enumerate(X):
            res = self.evaluate_full(x)
            out[r, :5] = (
                res.objective,
                res.f_perception,
                res.f_platform,
                res.pole_margin,
                res.envelope_excess,
            )
            out[r, 5:] = [res.terms[k] for k in TERMS]
        return out


def evaluate_chunk(item) -> np.ndarray:
    """Evaluate one chunk of a population: ``item = (evaluator or None, X_full)``.

    ``None`` means the evaluator installed in this worker process (:func:`install_worker`). This
    is the function the pymoo runners map over the chunks.
    """
    ev, X = item
    if ev is None:
        ev = _WORKER.get("evaluator")
        if ev is None:
            raise RuntimeError("no tuning evaluator installed in this worker process")
    return ev.evaluate_many(X)


_WORKER: dict = {}


def install_worker(evaluator: CandidateEvaluator) -> None:
    """Pool initializer: keep the evaluator in this worker for :func:`evaluate_chunk`."""
    _WORKER["evaluator"] = evaluator


# ============================================================================ pymoo problem
class TuningProblem(Problem):
    """The pymoo problem: minimise the objective (or the pair of :func:`~washout.tuning.objective.split`)
    subject to the pole-margin and envelope constraints.

    The population is evaluated as a whole (``elementwise=False``): it is cut into ``n_chunks``
    chunks that the ``runner`` (a pymoo parallelization object: looped, starmap over a process
    pool, or Dask) maps :func:`evaluate_chunk` over. Besides ``F`` and ``G`` every individual
    gets ``terms`` (6) and ``objective`` (the scalar, also in the multi-objective form).

    Parameters
    ----------
    layout : GeneLayout
    evaluator : CandidateEvaluator
    pareto : bool
        Two objectives (perception error, platform usage) instead of one.
    runner : callable, optional
        ``runner(f, items) -> list``; default: a plain loop in this process.
    payload : object, optional
        What each chunk carries as its evaluator: the evaluator itself (default), ``None``
        (installed in the workers) or a Dask future of it.
    n_chunks : int
        Number of chunks per population.
    """

    def __init__(
        self,
        layout: GeneLayout,
        evaluator: CandidateEvaluator,
        *,
        pareto: bool = False,
        runner=None,
        payload=...,
        n_chunks: int = 1,
    ):
        super().__init__(
            n_var=layout.n_var,
            n_obj=2 if pareto else 1,
            n_ieq_constr=2,
            xl=layout.lower,
            xu=layout.upper,
            exclude_from_serialization=["runner", "payload"],
        )
        self.layout = layout
        self.evaluator = evaluator
        self.pareto = bool(pareto)
        self.attach(runner, payload, n_chunks)

    def attach(self, runner=None, payload=..., n_chunks: int = 1) -> None:
        """Set how populations are evaluated (also after loading from a checkpoint)."""
        from pymoo.core.problem import LoopedElementwiseEvaluation

        self.runner = runner if runner is not None else LoopedElementwiseEvaluation()
        self.payload = self.evaluator if payload is ... else payload
        self.n_chunks = max(1, int(n_chunks))

    def _evaluate(self, X, out, *args, **kwargs):
        full = self.layout.expand(X)
        k = min(self.n_chunks, full.shape[0])
        chunks = [c for c in np.array_split(full, k) if c.shape[0]]
        rows = self.runner(evaluate_chunk, [(self.payload, c) for c in chunks])
        R = np.vstack(rows)
        out["F"] = R[:, 1:3] if self.pareto else R[:, :1]
        out["G"] = R[:, 3:5]
        out["objective"] = R[:, 0]
        out["terms"] = R[:, 5:]
