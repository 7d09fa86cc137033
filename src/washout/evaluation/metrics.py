"""Metrics: how far the simulator pilot's sensations are from the aircraft pilot's.

Per sensed axis (fx, fy, fz, p, q, r): RMS and integrated absolute perception error, Pearson
correlation, largest absolute error, the false-cue fraction, and whether the cues the aircraft
pilot feels are felt in the simulator (the felt-cue fraction, and the share of the flight on
which the aircraft pilot feels anything on that axis). Per cabin DoF: largest
displacement, velocity and acceleration, and whether the platform envelope held. And the
reference paper's objective (eq. 19).

Sensed specific force is compared as a deviation from what 1 g at rest is sensed as, so the
thresholds apply to the felt change, not to gravity itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..motion import CabinTrajectory
from ..perception.vestibular import AXES, VestibularModel
from ..platform.limits import PlatformLimits
from ..units import G_MPS2


def _pearson(a: np.ndarray, b: np.ndarray) -> float:
    sa, sb = np.std(a), np.std(b)
    scale = max(np.max(np.abs(a)), np.max(np.abs(b)), 1e-300)
    if sa <= 1e-12 * scale or sb <= 1e-12 * scale:
        return math.nan
    return float(np.clip(np.corrcoef(a, b)[0, 1], -1.0, 1.0))


def false_cue_mask(sim: np.ndarray, ac: np.ndarray, threshold: float | np.ndarray) -> np.ndarray:
    """Samples where the simulator cue is felt (|sim| > threshold) but wrong.

    Wrong means the aircraft's sensed signal is below threshold, or has the opposite sign.
    ``threshold`` may be one per axis (shape (6,)), broadcast over the last axis of ``sim``
    and ``ac`` (the tuning objective's term VI passes (n, 6) or (b, n, 6) arrays).
    """
    felt = np.abs(sim) > threshold
    return felt & ((np.abs(ac) <= threshold) | (np.sign(sim) != np.sign(ac)))


def felt_cue_mask(sim: np.ndarray, ac: np.ndarray, threshold: float | np.ndarray) -> np.ndarray:
    """Samples where the aircraft pilot's cue (|ac| > threshold) is felt in the simulator too:
    |sim| > threshold with the aircraft's sign. The complement, within the aircraft's felt
    samples, is the missed (or reversed) cue. ``threshold`` broadcasts as in
    :func:`false_cue_mask`."""
    return (np.abs(ac) > threshold) & (np.abs(sim) > threshold) & (np.sign(sim) == np.sign(ac))


def felt_cue_fraction(sim: np.ndarray, ac: np.ndarray, threshold: float) -> float:
    """Of the samples on which the aircraft pilot feels a cue on this axis, the fraction on which
    the simulator pilot feels it too, with the same sign (:func:`felt_cue_mask`); NaN when the
    aircraft pilot feels nothing on it (there is no cue to reproduce)."""
    felt_ac = np.abs(ac) > threshold
    n = int(np.count_nonzero(felt_ac))
    if n == 0:
        return math.nan
    return float(np.count_nonzero(felt_cue_mask(sim, ac, threshold)) / n)


@dataclass(frozen=True)
class Metrics:
    """Perception and platform-usage metrics of one run; ``to_dict()`` is JSON-safe.

    ``correlation`` is NaN (``null`` in JSON) where an axis carries no signal.
    """

    perception: dict = field(default_factory=dict)
    platform: dict = field(default_factory=dict)
    envelope_ok: bool = True
    objective: float = 0.0

    def to_dict(self) -> dict:
        def clean(v):
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, float) and not math.isfinite(v):
                return None
            return v

        return clean(
            {
                "perception": self.perception,
                "platform": self.platform,
                "envelope_ok": self.envelope_ok,
                "objective": self.objective,
            }
        )


def sensed_deviation(sensed: np.ndarray, vestibular: VestibularModel, g: float = G_MPS2) -> np.ndarray:
    """Sensed signals (n, 6) less the sensation of 1 g at rest (only fz changes)."""
    out = np.array(sensed, float, copy=True)
    kz = vestibular.otolith[2].K
    out[:, 2] -= kz * (-g)
    return out


def perception_metrics(
    t: np.ndarray, sensed_ac: np.ndarray, sensed_sim: np.ndarray, vestibular: VestibularModel
) -> dict:
    """Per-axis perception metrics.

    Returns
    -------
    dict
        Per axis name (fx, fy, fz, p, q, r): ``rmse`` and ``max_abs_error`` (m/s^2 or rad/s,
        sensed units), ``iae`` (their integral over time), ``correlation`` (Pearson; NaN where
        an axis carries no signal), ``false_cue_fraction`` (:func:`false_cue_mask`, of all
        samples), ``felt_cue_fraction`` (:func:`felt_cue_fraction`: of the samples where the
        aircraft pilot feels a cue, NaN where there is none), ``aircraft_cue_fraction`` (the
        share of samples on which the aircraft pilot feels a cue on that axis) and
        ``threshold``. Specific force is compared as a deviation from 1 g at rest (module
        docstring).
    """
    dt = float(t[1] - t[0])
    ac = sensed_deviation(sensed_ac, vestibular)
    sim = sensed_deviation(sensed_sim, vestibular)
    out = {}
    for i, axis in enumerate(AXES):
        e = sim[:, i] - ac[:, i]
        th = vestibular.thresholds[i]
        out[axis] = {
            "rmse": float(np.sqrt(np.mean(e * e))),
            "iae": float(np.sum(np.abs(e)) * dt),
            "correlation": _pearson(ac[:, i], sim[:, i]),
            "max_abs_error": float(np.max(np.abs(e))),
            "false_cue_fraction": float(np.mean(false_cue_mask(sim[:, i], ac[:, i], th))),
            "felt_cue_fraction": felt_cue_fraction(sim[:, i], ac[:, i], th),
            "aircraft_cue_fraction": float(np.mean(np.abs(ac[:, i]) > th)),
            "threshold": th,
        }
    return out


def paper_objective(
    t: np.ndarray, cabin: CabinTrajectory, sensed_ac: np.ndarray, sensed_sim: np.ndarray, z0: float = 0.0
) -> float:
    """The reference paper's eq. 19: integral of |z_sim - z0| + |p_ac - p_sim| dt.

    ``p`` is the vector of the six sensed signals and |.| the sum of absolute values of its
    components, all in SI (m, m/s^2, rad/s), as the paper adds them.
    """
    dt = float(t[1] - t[0])
    return float((np.sum(np.abs(cabin.pose[:, 2] - z0)) + np.sum(np.abs(sensed_ac - sensed_sim))) * dt)


def evaluate(
    t: np.ndarray,
    sensed_ac: np.ndarray,
    sensed_sim: np.ndarray,
    cabin: CabinTrajectory,
    limits: PlatformLimits,
    vestibular: VestibularModel,
    safety=None,
) -> Metrics:
    """All metrics of a run.

    Parameters
    ----------
    t : ndarray, shape (n,)
    sensed_ac, sensed_sim : ndarray, shape (n, 6)
        Sensed fx, fy, fz, p, q, r of the aircraft pilot and of the simulator pilot.
    cabin : CabinTrajectory
        The cabin motion that produced ``sensed_sim``.
    limits : PlatformLimits
        The envelope to check against.
    vestibular : VestibularModel
    safety : SafetyReport or dict, optional
        The platform's safety report (``PlatformRun.safety``), when a platform model drove the
        cabin.

    Notes
    -----
    ``envelope_ok`` is true exactly when the achieved motion stayed inside ``limits`` (pose,
    speed and acceleration, every DoF, every sample) *and*, with a platform, neither the
    envelope limiter nor the safety filter had to intervene on any sample
    (``safety.samples_limited == 0``). The safety filter and the metrics share one envelope
    (``Platform.envelope()``), so a run that was not limited and stayed inside it is the
    cueing's own motion, reproduced exactly.
    """
    rep = limits.check(cabin)
    ok = rep.ok
    if safety is not None:
        limited = safety["samples_limited"] if isinstance(safety, dict) else safety.samples_limited
        ok = ok and int(limited) == 0
    return Metrics(
        perception_metrics(t, sensed_ac, sensed_sim, vestibular),
        rep.per_dof,
        bool(ok),
        paper_objective(t, cabin, sensed_ac, sensed_sim),
    )
