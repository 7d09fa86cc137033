"""washout: motion cueing for flight simulators.

The public namespace: traces and scenarios in, scaling and cueing, perception, the pipeline
that wires them, and metrics out. Platform models live in :mod:`washout.platform`.
"""
__version__ = "0.1.0"

from .cueing import ClassicalConfig, ClassicalWashout, make_cueing  # noqa: E402
from .errors import (ConfigError, DesignError, PlatformError, ScenarioError, TraceError,  # noqa: E402
                     WashoutError)
from .evaluation import Metrics, evaluate  # noqa: E402
from .motion import CabinState, CabinTrajectory  # noqa: E402
from .perception import VestibularModel, get_model, telban_cardullo  # noqa: E402
from .pipeline import ChainResult, Pipeline, run_chain  # noqa: E402
from .platform.limits import PlatformLimits, default_limits  # noqa: E402
from .scaling import CubicScaling, Scaling  # noqa: E402
from .scenarios import available as available_scenarios  # noqa: E402
from .scenarios import make_trace  # noqa: E402
from .trace import Trace, read_csv  # noqa: E402

__all__ = [
    "__version__", "Trace", "read_csv", "make_trace", "available_scenarios",
    "Scaling", "CubicScaling", "ClassicalConfig", "ClassicalWashout", "make_cueing",
    "VestibularModel", "telban_cardullo", "get_model", "CabinState", "CabinTrajectory",
    "PlatformLimits", "default_limits", "Pipeline", "run_chain", "ChainResult", "Metrics", "evaluate",
    "WashoutError", "TraceError", "ConfigError", "ScenarioError", "DesignError", "PlatformError",
]
