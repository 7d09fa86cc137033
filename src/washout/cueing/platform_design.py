"""The design a platform gets by default, cached per user (issue 13 item 1).

``washout run --platform NAME`` with no ``--params`` runs the classical or optimal washout
sized to that platform's envelope (:mod:`washout.cueing.sizing`, on the training flights
:data:`~washout.cueing.sizing.TRAINING`), not the defaults sized for the placeholder envelope.
Sizing takes from 10 s (classical) to a few minutes (optimal), so the result is kept in a per-user cache folder,
``<cache>/designs/`` next to the scenario cache (``$WASHOUT_CACHE_DIR``, else
``$XDG_CACHE_HOME/washout``, else ``~/.cache/washout``), one file per design:

- the key is a SHA-256 of the algorithm, the platform's name, its model numbers
  (``Platform.fingerprint()``), its envelope, the design configuration (training flights,
  target use, base parameters, and the input scaling when it is not the default: a run with
  ``--scaling FILE`` gets the design sized for that scaling) and the washout version, so a
  changed model, envelope, design or release never reuses an old file; the key is also written into the file and checked
  when it is read;
- the file is written atomically (a temporary file in the same folder, then ``os.replace``);
- a file that cannot be read, or whose recorded key differs, is recomputed with a notice;
- every use prints one line naming the file (``notice``).

The same files, generated for the packaged platforms by ``tools/platform_designs.py``, ship in
``washout/cueing/designs/``: a packaged file whose key matches the current model is copied into
the cache instead of being recomputed.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import ConfigError, WashoutError
from ..validation import set_fields

__all__ = [
    "DESIGNED",
    "DesignSpec",
    "design_dir",
    "design_key",
    "platform_params",
]

#: algorithms that have a platform design
DESIGNED = ("classical", "optimal")
_SUFFIX = {"classical": ".toml", "optimal": ".json"}
_KEY_LINE = "# washout-design-key: "
#: bump when the file format or the sizing method changes in a way the key does not capture
FORMAT = 4


@dataclass(frozen=True)
class DesignSpec:
    """What a platform design is computed from (part of its cache key).

    Attributes
    ----------
    scenarios : tuple of str
        Training flights (:func:`washout.cueing.sizing.training_traces` specs).
    target : float
        Largest envelope use the sizing aims at, in (0, 1].
    scaling : Scaling, optional
        The scaling of the cueing input the design is sized for (None: the default scaling).
    """

    scenarios: tuple = ()
    target: float = 0.75
    scaling: Any = None

    def __post_init__(self) -> None:
        from ..scaling import Scaling
        from .sizing import TRAINING

        sc = tuple(str(s) for s in (self.scenarios or TRAINING))
        if isinstance(self.target, bool) or not (
            isinstance(self.target, (int, float)) and 0 < self.target <= 1
        ):
            raise ConfigError(f"design target use must be in (0, 1], got {self.target!r}")
        scaling = self.scaling
        if scaling is not None and not isinstance(scaling, Scaling):
            raise ConfigError(f"design scaling must be a Scaling, got {scaling!r}")
        if scaling == Scaling():  # the default: the same design (and key) as no scaling given
            scaling = None
        set_fields(self, scenarios=sc, target=float(self.target), scaling=scaling)


def design_dir() -> Path:
    """The per-user folder of cached platform designs (``<cache>/designs``)."""
    from ..scenarios import cache_dir

    return cache_dir().parent / "designs"


def _base_config(algorithm: str) -> dict:
    if algorithm == "classical":
        from .classical import ClassicalConfig

        return ClassicalConfig().to_dict()
    from .optimal import OWFConfig

    return OWFConfig().to_dict()


def design_key(algorithm: str, platform: Any, spec: DesignSpec | None = None) -> str:
    """SHA-256 (hex) identifying the design of ``algorithm`` for ``platform`` (module docstring)."""
    from .. import __version__

    spec = spec or DesignSpec()
    h = hashlib.sha256()
    h.update(repr(platform.fingerprint()).encode())
    doc = {
        "format": FORMAT,
        "algorithm": algorithm,
        "platform": platform.name,
        "envelope": platform.envelope().to_dict(),
        "scenarios": list(spec.scenarios),
        "target": spec.target,
        "base": _base_config(algorithm),
        "version": __version__,
    }
    if spec.scaling is not None:  # absent for the default scaling: those keys are unchanged
        doc["scaling"] = spec.scaling.to_dict()
    h.update(json.dumps(doc, sort_keys=True, default=repr).encode())
    return h.hexdigest()


def _file_name(algorithm: str, platform_name: str, key: str) -> str:
    return f"{algorithm}-{platform_name}-{key[:16]}{_SUFFIX[algorithm]}"


def _recorded_key(algorithm: str, path: Path) -> str | None:
    """The key written in a design file, validating the file as a parameter document."""
    text = path.read_text(encoding="utf-8")
    if algorithm == "classical":
        import tomllib

        from .classical import ClassicalConfig

        ClassicalConfig.from_dict(tomllib.loads(text)["classical"])
        for line in text.splitlines():
            if line.startswith(_KEY_LINE):
                return line[len(_KEY_LINE) :].strip()
        return None
    from .owf_reduce import ReducedOWFCoefficients

    coeffs = ReducedOWFCoefficients.from_dict(json.loads(text))
    key = dict(coeffs.design).get("cache_key")
    return str(key) if key is not None else None


def _compute(algorithm: str, platform: Any, spec: DesignSpec, key: str) -> str:
    """The text of the design file (sized on the training flights)."""
    from .sizing import classical_toml, size_classical, training_traces

    env = platform.envelope()
    traces = training_traces(spec.scenarios)
    if algorithm == "classical":
        sized = size_classical(env, traces, target=spec.target, scaling=spec.scaling)
        for_scaling = (
            f"for the input scaling {json.dumps(spec.scaling.to_dict())}\n"
            if spec.scaling is not None
            else ""
        )
        header = (
            f"classical washout sized to {platform.name}'s envelope on {', '.join(spec.scenarios)} "
            f"(target use {spec.target:g}); largest use {max(sized.use.values()):.2f}\n{for_scaling}"
            f"factors: {json.dumps(dict(sized.factor))}\n{_KEY_LINE.lstrip('# ')}{key}"
        )
        return classical_toml(sized.config, header)
    from .sizing import platform_optimal

    sized, steps = platform_optimal(env, traces, target=spec.target, scaling=spec.scaling)
    assert sized.design is not None
    coeffs = sized.design.reduced_coefficients()
    info = dict(coeffs.design)
    info["cache_key"] = key
    info["platform_sizing"] = {
        "platform": platform.name,
        "scenarios": list(spec.scenarios),
        **({"scaling": spec.scaling.to_dict()} if spec.scaling is not None else {}),
        **sized.to_dict(),
        **steps,
    }
    coeffs = type(coeffs)(coeffs.channels, coeffs.smoothing, info)
    return json.dumps(coeffs.to_dict(), indent=1) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _valid(algorithm: str, path: Path, key: str) -> tuple[bool, str]:
    """(usable, why not) for a design file."""
    if not path.is_file():
        return False, "missing"
    try:
        recorded = _recorded_key(algorithm, path)
    except (OSError, ValueError, KeyError, TypeError, WashoutError) as exc:
        return False, f"unreadable ({type(exc).__name__}: {str(exc).splitlines()[0][:80]})"
    if recorded != key:
        return False, "stale (its key does not match this platform and design)"
    return True, ""


def _packaged(algorithm: str, name: str) -> Path | None:
    try:
        p = resources.files(__package__).joinpath("designs", name)
        return Path(str(p)) if p.is_file() else None
    except (FileNotFoundError, ModuleNotFoundError, TypeError):
        return None


def platform_params(
    algorithm: str,
    platform: Any,
    spec: DesignSpec | None = None,
    *,
    notice: Callable[[str], None] | None = None,
    packaged: bool = True,
) -> Path:
    """The parameter file of ``algorithm`` sized for ``platform``: from the cache, else from the
    packaged designs (same key), else computed now and cached.

    Parameters
    ----------
    algorithm : {'classical', 'optimal'}
    platform : Platform
        The platform model (its ``name``, ``fingerprint()`` and ``envelope()``).
    spec : DesignSpec, optional
        Training flights and target (default: :data:`~washout.cueing.sizing.TRAINING`, 0.75).
    notice : callable, optional
        Called with one line naming the file used (and why it was recomputed).
    packaged : bool
        Also look in the packaged designs.

    Returns
    -------
    Path
        A file ``make_cueing(algorithm, dt, params=path)`` reads.
    """
    if algorithm not in DESIGNED:
        raise ConfigError(f"no platform design for cueing {algorithm!r}; designed: {', '.join(DESIGNED)}")
    spec = spec or DesignSpec()
    say = notice or (lambda _msg: None)
    key = design_key(algorithm, platform, spec)
    path = design_dir() / _file_name(algorithm, platform.name, key)
    ok, why = _valid(algorithm, path, key)
    if ok:
        say(f"{algorithm} washout sized for {platform.name}: {path} (cached)")
        return path
    if packaged and why == "missing":
        src = _packaged(algorithm, path.name)
        if src is not None and _valid(algorithm, src, key)[0]:
            _write_atomic(path, src.read_text(encoding="utf-8"))
            say(f"{algorithm} washout sized for {platform.name}: {path} (packaged design)")
            return path
    t0 = time.perf_counter()
    reason = "" if why == "missing" else f"cache file {why}, "
    say(
        f"{algorithm} washout sized for {platform.name}: {reason}sizing on "
        f"{len(spec.scenarios)} training flights (up to a few minutes, once) ..."
    )
    _write_atomic(path, _compute(algorithm, platform, spec, key))
    say(
        f"{algorithm} washout sized for {platform.name}: {path} (computed in {time.perf_counter() - t0:.0f} s)"
    )
    return path


def resolve_params(
    algorithm: str,
    params: Any,
    platform: Any,
    *,
    notice: Callable[[str], None] | None = None,
    unsized: bool = False,
    scaling: Any = None,
) -> Any:
    """The parameters a run uses: ``params`` when given, else (a platform given, the algorithm
    designed, ``unsized`` False) the platform design's file for the input ``scaling`` (None:
    the default scaling), else None (the defaults)."""
    if params is not None or platform is None or unsized or algorithm not in DESIGNED:
        return params
    return platform_params(algorithm, platform, DesignSpec(scaling=scaling), notice=notice)


def designed_names() -> Sequence[str]:
    """The algorithms that have a platform design."""
    return DESIGNED
