"""The genetic algorithm's objective: the reference paper's sub-objectives I-V, normalised and weighted.

The paper (section 4, eq. 21) sums five sub-problems into O = O_sener + O_cor + O_lim. Here each
is a dimensionless term computed per training scenario on the motion the simulator actually
makes (the cabin trajectory after the envelope is enforced, see :func:`enforce_envelope`) and
averaged over the scenarios:

=====  =============  ==============================================================  ========
term   name           definition (time means over the scenario)                       eq. 21
=====  =============  ==============================================================  ========
I      perception     mean over the six sensed axes of mean|e_i| / threshold_i         O_sener
II     displacement   mean over the six DoF of mean|pose_j| / limit_j                  O_lim
III    variance       mean over the six sensed axes of std(e_i) / threshold_i          O_sener
IV     correlation    mean over the active axes of (1 - Pearson(aircraft_i, sim_i))    O_cor
V      motion         mean over the six DoF of (mean|vel_j| / vel_max_j
                      + mean|acc_j| / acc_max_j) / 2                                   O_lim
VI     false cues     mean over the six sensed axes of the fraction of samples with a  (new)
                      false cue: |sim_i| > threshold_i while the aircraft's |ac_i| is
                      at most threshold_i or of the other sign
=====  =============  ==============================================================  ========

``e_i`` is the perception error on axis i (fx, fy, fz, p, q, r): simulator pilot's sensed
signal minus aircraft pilot's, both as deviations from the sensation of 1 g at rest
(:func:`washout.evaluation.sensed_deviation`); thresholds are the vestibular model's (Reid &
Nahon: 0.17, 0.17, 0.28 m/s^2, 3.0, 3.6, 2.6 deg/s), so term I is the paper's eq. 19
perception integral divided by the duration and expressed in thresholds. ``limit_j`` is the
envelope on the side of the excursion (pose_max above neutral, -pose_min below), so term II is
eq. 19's |z_sim - z_0| generalised to all six DoF, in units of the envelope. Term III is the
standard deviation, the square root of the paper's variance, so that it has the same units
(thresholds) as term I and does not swamp it. An axis is *active* for term IV when the aircraft
pilot's sensed signal has a standard deviation of at least ``active_fraction`` (default 0.1) of
its threshold; a simulator signal with no variation counts as correlation 0. Term VI is the
evaluation's false-cue fraction (:func:`washout.evaluation.false_cue_mask`, ``false_cue_fraction``
in ``metrics.json``), so that the tuning weighs what the evaluation reports: a felt cue the
aircraft pilot does not feel, or feels the other way (the tilt's false pitch and roll rate, the
g sin(phi) side force of a roll), costs its share of the flight whatever its size.

The objective is ``sum_k weight_k * term_k`` (:class:`ObjectiveWeights`). The multi-objective
form splits the same sum in two: perception error (I + III + IV + VI, weighted) and platform usage
(II + V, weighted), so the two objectives of the Pareto front add up to the scalar objective.

Feasibility is not part of the objective: :func:`envelope_excess` (largest use of any limit
minus 1) and the filter's pole margin are the genetic algorithm's constraints.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from ..errors import ConfigError
from ..evaluation.metrics import false_cue_mask
from ..platform.limits import PlatformLimits
from ..validation import check_keys, number, set_fields

__all__ = [
    "TERMS",
    "TERM_LABELS",
    "ObjectiveWeights",
    "ObjectiveConfig",
    "objective_terms",
    "combine",
    "split",
    "enforce_envelope",
    "envelope_excess",
    "active_axes",
]

#: term keys, in the order of the paper's sub-problems I-V, then the false cues (VI)
TERMS = ("perception", "displacement", "variance", "correlation", "motion", "false_cue")
TERM_LABELS = {
    "perception": "I perception error",
    "displacement": "II platform displacement",
    "variance": "III error variation",
    "correlation": "IV 1 - correlation",
    "motion": "V platform velocity/acceleration",
    "false_cue": "VI false-cue fraction",
}
#: which objective each term belongs to in the multi-objective form
PERCEPTION_TERMS = ("perception", "variance", "correlation", "false_cue")
PLATFORM_TERMS = ("displacement", "motion")


def _number(owner: str, name: str, v, *, positive: bool = False) -> float:
    return number(v, f"{owner}.{name}", positive=positive, nonnegative=True)


@dataclass(frozen=True)
class ObjectiveWeights:
    """Weights of the six terms (dimensionless, non-negative, not all zero).

    Defaults: perception error 1, platform displacement 0.5, error variation 0.5,
    correlation 0.5, platform velocity/acceleration 0.5, false cues 3. They make the perception
    error the leading term while the platform terms still resist needless motion; docs/tuning.md
    gives the magnitudes at the LQR seed that they were chosen against (and why 3 for the
    false-cue fraction).

    Attributes
    ----------
    perception, displacement, variance, correlation, motion, false_cue : float
        Weights of terms I, II, III, IV, V, VI.
    """

    perception: float = 1.0
    displacement: float = 0.5
    variance: float = 0.5
    correlation: float = 0.5
    motion: float = 0.5
    false_cue: float = 3.0

    def __post_init__(self):
        for f in fields(self):
            set_fields(self, **{f.name: _number("weights", f.name, getattr(self, f.name))})
        if not any(getattr(self, k) > 0 for k in TERMS):
            raise ConfigError("weights: at least one objective weight must be positive")

    def vector(self) -> np.ndarray:
        """Weights in :data:`TERMS` order, shape (6,)."""
        return np.array([getattr(self, k) for k in TERMS])

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "weights") -> ObjectiveWeights:
        """Override the defaults with ``d``; unknown keys are errors."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where} must be a table of weights, got {d!r}")
        d = check_keys(d, TERMS, where)
        try:
            return replace(cls(), **d)
        except ConfigError as exc:
            raise ConfigError(str(exc).replace("weights.", f"{where}.", 1)) from None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class ObjectiveConfig:
    """Everything that defines the objective besides the scenarios and the envelope.

    Attributes
    ----------
    weights : ObjectiveWeights
    active_fraction : float
        An axis counts in the correlation term when the aircraft pilot's sensed signal varies
        by at least this fraction of its threshold (standard deviation).
    min_decay : float
        Feasibility needs every pole's real part below ``-min_decay`` rad/s (default 1e-4: a
        time constant under about 3 hours).
    """

    weights: ObjectiveWeights = field(default_factory=ObjectiveWeights)
    active_fraction: float = 0.1
    min_decay: float = 1e-4

    def __post_init__(self):
        if not isinstance(self.weights, ObjectiveWeights):
            raise ConfigError(
                f"objective weights must be ObjectiveWeights, got {type(self.weights).__name__}"
            )
        set_fields(
            self,
            active_fraction=_number("objective", "active_fraction", self.active_fraction),
            min_decay=_number("objective", "min_decay", self.min_decay),
        )

    def to_dict(self) -> dict:
        return {
            "weights": self.weights.to_dict(),
            "active_fraction": self.active_fraction,
            "min_decay": self.min_decay,
        }

    @classmethod
    def from_dict(cls, d: Mapping, where: str = "objective") -> ObjectiveConfig:
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where} must be a table, got {d!r}")
        kw = check_keys(d, ("weights", "active_fraction", "min_decay"), where)
        if "weights" in kw:
            kw["weights"] = ObjectiveWeights.from_dict(kw["weights"], f"{where}.weights")
        return cls(**kw)


# ---------------------------------------------------------------------------- envelope
def _limits_arrays(limits: PlatformLimits):
    return (
        np.asarray(limits.pose_min, float),
        np.asarray(limits.pose_max, float),
        np.asarray(limits.vel_max, float),
        np.asarray(limits.acc_max, float),
    )


def enforce_envelope(
    pose: np.ndarray, vel: np.ndarray, acc: np.ndarray, limits: PlatformLimits
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Saturate a cabin trajectory at the envelope, per DoF and sample.

    Pose is clipped to [pose_min, pose_max], velocity to +-vel_max and acceleration to
    +-acc_max: the motion a platform that stops at its limits would make, which is what the
    objective is evaluated on. A trajectory inside the envelope is returned unchanged (as copies).
    """
    lo, hi, vmax, amax = _limits_arrays(limits)
    return np.clip(pose, lo, hi), np.clip(vel, -vmax, vmax), np.clip(acc, -amax, amax)


def envelope_excess(pose: np.ndarray, vel: np.ndarray, acc: np.ndarray, limits: PlatformLimits) -> float:
    """Largest fraction of any limit used, minus 1 (<= 0 inside the envelope).

    Non-finite motion gives ``inf``.
    """
    lo, hi, vmax, amax = _limits_arrays(limits)
    use = max(
        float(np.max(np.maximum(pose / hi, pose / lo))) if pose.size else 0.0,
        float(np.max(np.abs(vel) / vmax)) if vel.size else 0.0,
        float(np.max(np.abs(acc) / amax)) if acc.size else 0.0,
    )
    return use - 1.0 if math.isfinite(use) else math.inf


# ---------------------------------------------------------------------------- terms
def active_axes(ac_dev: np.ndarray, thresholds: np.ndarray, fraction: float) -> np.ndarray:
    """Axes whose aircraft-side sensed signal varies enough to be correlated against, (6,) bool."""
    return np.std(ac_dev, axis=0) >= fraction * np.asarray(thresholds, float)


def objective_terms(
    ac_dev: np.ndarray,
    sim_dev: np.ndarray,
    pose: np.ndarray,
    vel: np.ndarray,
    acc: np.ndarray,
    thresholds: np.ndarray,
    limits: PlatformLimits,
    active: np.ndarray,
) -> np.ndarray:
    """The six terms (I-VI) of one scenario, in :data:`TERMS` order.

    Parameters
    ----------
    ac_dev, sim_dev : ndarray, shape (n, 6) or (b, n, 6)
        Sensed signals of the aircraft and the simulator pilot as deviations from 1 g at rest
        (a leading batch axis evaluates several candidates at once; ``ac_dev`` broadcasts).
    pose, vel, acc : ndarray, shape (n, 6) or (b, n, 6)
        The (enforced) cabin motion.
    thresholds : ndarray, shape (6,)
        Perception thresholds, m/s^2 and rad/s.
    limits : PlatformLimits
    active : ndarray, shape (6,) of bool
        Axes of the correlation term (:func:`active_axes`).

    Returns
    -------
    ndarray, shape (6,) or (b, 6)
    """
    th = np.asarray(thresholds, float)
    lo, hi, vmax, amax = _limits_arrays(limits)
    e = sim_dev - ac_dev
    t_perc = np.mean(np.mean(np.abs(e), axis=-2) / th, axis=-1)
    t_var = np.mean(np.std(e, axis=-2) / th, axis=-1)
    use = np.maximum(pose / hi, pose / lo)  # |pose| / limit on its side
    t_disp = np.mean(np.mean(use, axis=-2), axis=-1)
    t_mot = np.mean(
        0.5 * (np.mean(np.abs(vel), axis=-2) / vmax + np.mean(np.abs(acc), axis=-2) / amax), axis=-1
    )
    act = np.asarray(active, bool)
    if np.any(act):
        a = ac_dev[..., act]
        s = sim_dev[..., act]
        a = a - np.mean(a, axis=-2, keepdims=True)
        s = s - np.mean(s, axis=-2, keepdims=True)
        num = np.sum(a * s, axis=-2)
        den = np.sqrt(np.sum(a * a, axis=-2) * np.sum(s * s, axis=-2))
        # a simulator signal without variation (relative to the aircraft's) correlates 0
        flat = np.sqrt(np.sum(s * s, axis=-2)) <= 1e-12 * np.sqrt(np.sum(a * a, axis=-2))
        rho = np.where(flat, 0.0, num / np.where(flat, 1.0, den))
        t_cor = np.mean(1.0 - np.clip(rho, -1.0, 1.0), axis=-1)
    else:
        t_cor = np.zeros(np.shape(t_perc))
    t_false = np.mean(np.mean(false_cue_mask(sim_dev, ac_dev, th), axis=-2), axis=-1)
    return np.stack(np.broadcast_arrays(t_perc, t_disp, t_var, t_cor, t_mot, t_false), axis=-1)


def combine(terms: np.ndarray, weights: ObjectiveWeights) -> np.ndarray | float:
    """Scalar objective sum_k w_k term_k of terms in :data:`TERMS` order (last axis)."""
    out = np.asarray(terms, float) @ weights.vector()
    return float(out) if np.ndim(out) == 0 else out


def split(terms: np.ndarray, weights: ObjectiveWeights) -> np.ndarray:
    """(perception error, platform usage) of the multi-objective form; they add up to :func:`combine`."""
    t = np.asarray(terms, float)
    w = weights.vector()
    mp = np.array([k in PERCEPTION_TERMS for k in TERMS], float)
    return np.stack([t @ (w * mp), t @ (w * (1.0 - mp))], axis=-1)
