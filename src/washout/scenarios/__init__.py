"""Scenarios: where aircraft motion comes from.

``available()`` lists every built-in scenario; ``make_trace(name)`` builds one as a Trace.
Synthetic scenarios live in :mod:`.synthetic`.
"""
from __future__ import annotations

from ..errors import ScenarioError
from ..trace import Trace
from .synthetic import SYNTHETIC, ScenarioInfo, make_synthetic

__all__ = ["ScenarioInfo", "available", "make_trace"]


def available() -> list[ScenarioInfo]:
    """Every built-in scenario, synthetic first."""
    return [info for _, info in SYNTHETIC.values()]


def make_trace(name: str, *, seed: int | None = None, rate_hz: float | None = None,
               duration: float | None = None) -> Trace:
    """Build the trace of a scenario by name.

    Raises
    ------
    ScenarioError
        If no scenario has that name.
    """
    if name in SYNTHETIC:
        return make_synthetic(name, rate_hz=rate_hz, duration=duration)
    names = ", ".join(i.name for i in available())
    raise ScenarioError(f"unknown scenario '{name}'; available: {names}")
