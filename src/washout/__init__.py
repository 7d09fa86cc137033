"""washout: motion cueing for flight simulators.

The public namespace: traces and scenarios in, scaling and cueing, perception, the pipeline
that wires them, and metrics out. Platform models live in :mod:`washout.platform`.

The names below are imported on first use (PEP 562), so ``import washout`` and the command
line's start-up do not pay for python-control, scipy or matplotlib until a stage needs them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .errors import ConfigError, DesignError, PlatformError, ScenarioError, TraceError, WashoutError
from .registry import lazy_attributes

__version__ = "0.1.0"

#: public name -> (module, attribute) it comes from
_LAZY = {
    "ClassicalConfig": (".cueing", "ClassicalConfig"),
    "ClassicalWashout": (".cueing", "ClassicalWashout"),
    "make_cueing": (".cueing", "make_cueing"),
    "Metrics": (".evaluation", "Metrics"),
    "evaluate": (".evaluation", "evaluate"),
    "OfflineConfig": (".evaluation.bound", "OfflineConfig"),
    "offline_optimum": (".evaluation.bound", "offline_optimum"),
    "CabinState": (".motion", "CabinState"),
    "CabinTrajectory": (".motion", "CabinTrajectory"),
    "VestibularModel": (".perception", "VestibularModel"),
    "get_model": (".perception", "get_model"),
    "telban_cardullo": (".perception", "telban_cardullo"),
    "ChainResult": (".pipeline", "ChainResult"),
    "Pipeline": (".pipeline", "Pipeline"),
    "run_chain": (".pipeline", "run_chain"),
    "PlatformLimits": (".platform.limits", "PlatformLimits"),
    "default_limits": (".platform.limits", "default_limits"),
    "CubicScaling": (".scaling", "CubicScaling"),
    "Scaling": (".scaling", "Scaling"),
    "available_scenarios": (".scenarios", "available"),
    "make_trace": (".scenarios", "make_trace"),
    "Trace": (".trace", "Trace"),
    "read_csv": (".trace", "read_csv"),
}

__all__ = [
    "__version__",
    "Trace",
    "read_csv",
    "make_trace",
    "available_scenarios",
    "Scaling",
    "CubicScaling",
    "ClassicalConfig",
    "ClassicalWashout",
    "make_cueing",
    "VestibularModel",
    "telban_cardullo",
    "get_model",
    "CabinState",
    "CabinTrajectory",
    "PlatformLimits",
    "default_limits",
    "Pipeline",
    "run_chain",
    "ChainResult",
    "Metrics",
    "evaluate",
    "OfflineConfig",
    "offline_optimum",
    "WashoutError",
    "TraceError",
    "ConfigError",
    "ScenarioError",
    "DesignError",
    "PlatformError",
]

if TYPE_CHECKING:  # pragma: no cover
    from .cueing import ClassicalConfig, ClassicalWashout, make_cueing
    from .evaluation import Metrics, evaluate
    from .evaluation.bound import OfflineConfig, offline_optimum
    from .motion import CabinState, CabinTrajectory
    from .perception import VestibularModel, get_model, telban_cardullo
    from .pipeline import ChainResult, Pipeline, run_chain
    from .platform.limits import PlatformLimits, default_limits
    from .scaling import CubicScaling, Scaling
    from .scenarios import available as available_scenarios
    from .scenarios import make_trace
    from .trace import Trace, read_csv

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)
