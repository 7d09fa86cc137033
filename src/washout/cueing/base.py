"""The cueing-algorithm interface shared by classical, optimal and tuned washout.

A cueing algorithm maps the scaled cueing input u = (fx, fy, fz + g, p, q, r) (m/s^2, rad/s;
gravity removed from fz, reference sheet section 4) to a cabin trajectory. It has three
consistent forms: stateful ``step(u) -> CabinState``, batch ``run(U, t) -> CabinTrajectory``,
and explicit state (``state`` / ``with_state(state)``).
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from ..motion import CabinState, CabinTrajectory
from ..units import G_MPS2


@runtime_checkable
class Cueing(Protocol):
    """A motion cueing algorithm (see module docstring)."""

    name: str
    dt: float

    def reset(self) -> None: ...

    def step(self, u: np.ndarray) -> CabinState: ...

    def run(self, U: np.ndarray, t: np.ndarray | None = None) -> CabinTrajectory: ...

    @property
    def state(self) -> Any: ...

    def with_state(self, state: Any) -> Cueing: ...

    def params(self) -> dict: ...


def cueing_input(f: np.ndarray, w: np.ndarray, g: float = G_MPS2) -> np.ndarray:
    """Stack specific force and rates into the cueing input (n, 6), removing gravity from fz.

    Parameters
    ----------
    f : ndarray, shape (n, 3)
        Specific force at the pilot's head, m/s^2 (level flight (0, 0, -g)).
    w : ndarray, shape (n, 3)
        Body rates, rad/s.
    """
    u = np.hstack([np.asarray(f, float), np.asarray(w, float)])
    u[..., 2] += g
    return u
