"""Cueing algorithms: classical washout, the LQR optimal washout filter and its GA-tuned form.

``make_cueing(name, dt, ...)`` is the one factory the pipeline, the command line and the tuner
call. Every algorithm follows :class:`~washout.cueing.base.Cueing`.
"""
from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .base import Cueing, cueing_input
from .classical import ClassicalConfig, ClassicalWashout

__all__ = ["Cueing", "cueing_input", "ClassicalConfig", "ClassicalWashout", "make_cueing", "ALGORITHMS"]

ALGORITHMS = ("classical", "optimal", "tuned")


def make_cueing(name: str, dt: float, *, params: str | Path | dict | None = None) -> Cueing:
    """Build a cueing algorithm by name.

    Parameters
    ----------
    name : {'classical', 'optimal', 'tuned'}
        Algorithm.
    dt : float
        Sample interval, s.
    params : path or dict, optional
        Parameters: for 'classical' a mapping of :class:`ClassicalConfig` fields (or a TOML
        file with a ``[classical]`` table); for 'optimal' an OWF design file (TOML of design
        weights, or the JSON written by ``washout design optimal``); for 'tuned' the
        ``params.json`` written by ``washout tune`` (required).
    """
    if name == "classical":
        cfg = ClassicalConfig()
        if params is not None:
            d = _load_table(params, "classical")
            cfg = ClassicalConfig.from_dict(d)
        return ClassicalWashout(dt, cfg)
    if name == "optimal":
        from .optimal import make_optimal

        return make_optimal(dt, params)
    if name == "tuned":
        if params is None:
            raise ConfigError("cueing 'tuned' needs --params DIR/params.json (written by 'washout tune')")
        from .tuned import make_tuned

        return make_tuned(dt, params)
    raise ConfigError(f"unknown cueing algorithm '{name}'; choose from {', '.join(ALGORITHMS)}")


def _load_table(params: str | Path | dict, table: str) -> dict:
    if isinstance(params, dict):
        return dict(params.get(table, params))
    from ..io import read_toml_table

    return read_toml_table(Path(params), table, "parameter file")
