"""Evaluation: perception metrics of a run, the paper's objective (and, later, the OMCT).

- :mod:`.metrics`: per-axis perception scores, per-DoF platform usage, the paper's eq. 19.
- :mod:`.bound`: the offline optimum, the best cabin motion for a flight known in advance
  (``washout bound``; imported on its own: ``from washout.evaluation.bound import ...``).
"""

from __future__ import annotations

from .metrics import (
    Metrics,
    evaluate,
    false_cue_mask,
    felt_cue_fraction,
    felt_cue_mask,
    paper_objective,
    perception_metrics,
    sensed_deviation,
)

__all__ = [
    "Metrics",
    "evaluate",
    "false_cue_mask",
    "felt_cue_fraction",
    "felt_cue_mask",
    "paper_objective",
    "perception_metrics",
    "sensed_deviation",
]
