"""Scaling and limiting of the cueing inputs, chosen per axis: the paper's cubic, a linear gain, or none.

The scaled channels are the cueing inputs f_x, f_y, f_z + g (gravity removed, reference sheet
section 4) and p, q, r. Each axis has one of three laws:

- ``cubic`` (:class:`CubicScaling`): the reference paper's odd-symmetric cubic with a hard
  limit (section 3), y = sign(x) (p3 |x|^3 + p2 |x|^2 + p1 |x|) for |x| <= x_amax and
  y = sign(x) x_zmax beyond, with p1 = s0, p2 = (3 x_zmax - 2 s0 x_amax - s1 x_amax) / x_amax^2
  and p3 = (s0 x_amax - 2 x_zmax + s1 x_amax) / x_amax^3 (paper eq. 9-10);
- ``linear`` (:class:`LinearScaling`): y = gain x, limited to +-limit;
- ``none`` (:class:`NoScaling`): y = x.

Defaults (:data:`DEFAULT_AXES`, preset ``"default"``) never amplify: on every axis the slope is
at most 1 and |y| <= |x| for every input (``Scaling.amplifies()`` is empty; the property test
in tests/test_scaling.py checks it). The paper's scaling (preset ``"paper"``) is kept and
documented: its X cubic (s0 = 1, x_zmax = x_amax = 6 m/s^2, s1 = 0.1) amplifies mid-range
inputs, x1.125 at 1 m/s^2 and x1.225 at 3 m/s^2, which is why it is no longer the default
(issue 13: a linear 0.5 on X took the sensed-pitch correlation through the IRB 7600 from .16 to
.29 on the 737 turbulence flight, fx unchanged within .01). The default keeps the paper's
non-amplifying Y and rotational cubics and replaces X by a linear 0.5 and Z by a linear 0.5
(the paper's Z slope of 0.2 left about 1 % of the aircraft's heave in the cabin); see
docs/fidelity.md for the measurements.

Configuration (a TOML ``[scaling]`` table or a mapping; frozen, validated, unknown keys refused)::

    [scaling]
    preset = "default"        # or "paper" or "none": the base the axis tables change
    enabled = true
    fx = {kind = "linear", gain = 0.5, limit = 3.0}
    fy = {kind = "cubic", x_amax = 6.0, x_zmax = 0.8, s0 = 0.2, s1 = 0.1}
    r  = {kind = "none"}

An axis table without ``kind`` keeps the base axis's law (or takes the law its keys name),
merging key by key.

``cue_gain = k`` (in (0, 1]) multiplies every axis's output by k after the axis tables
(:meth:`Scaling.with_cue_gain`: a cubic's x_zmax, s0 and s1, a linear law's gain and limit; an
axis of kind ``none`` has no output scale and is refused). It is the one knob of the trade
between the size of the cues and their shape (docs/fidelity.md, "Correlation against felt
cues"): correlation does not depend on the size of a cue, so a smaller gain lets a platform
design follow more of the slow motion inside the same envelope, while the pilot feels less.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .perception.vestibular import AXES
from .validation import boolean, check, check_keys, finite_number, validated

__all__ = ["CubicScaling", "LinearScaling", "NoScaling", "Scaling", "PRESETS", "DEFAULT_AXES", "PAPER_AXES"]


_PARAMETER = "scaling parameter '{name}'"


@dataclass(frozen=True)
@validated(where=_PARAMETER)
class CubicScaling:
    """One axis of the paper's cubic scaling with limiting.

    Parameters
    ----------
    x_amax : float
        Largest input the cubic acts on (input units); beyond it the output holds.
    x_zmax : float
        Output at ``x_amax``.
    s0, s1 : float
        Slopes at 0 and at ``x_amax``.
    """

    x_amax: float = field(metadata=check(finite_number))
    x_zmax: float = field(metadata=check(finite_number))
    s0: float = field(metadata=check(finite_number))
    s1: float = field(metadata=check(finite_number))

    kind = "cubic"
    _keys = ("x_amax", "x_zmax", "s0", "s1")

    def __post_init__(self):
        if self.x_amax <= 0 or self.x_zmax <= 0:
            raise ConfigError(f"scaling needs x_amax > 0 and x_zmax > 0, got {self.x_amax}, {self.x_zmax}")
        if self.s0 < 0 or self.s1 < 0:
            raise ConfigError(f"scaling slopes s0, s1 must be >= 0, got {self.s0}, {self.s1}")
        # monotonic on [0, x_amax]: the derivative p1 + 2 p2 x + 3 p3 x^2 must stay >= 0
        worst = min(self._slope_extremes())
        if worst < -1e-12:
            raise ConfigError(
                f"scaling (x_amax={self.x_amax}, x_zmax={self.x_zmax}, s0={self.s0}, s1={self.s1}) is not "
                f"monotonic: its slope reaches {worst:.4g} < 0 inside [0, x_amax]; "
                "choose x_zmax closer to the straight line between the slopes (for s0 = s1 = s, x_zmax = s x_amax)"
            )

    def _slope_extremes(self) -> list[float]:
        p1, p2, p3 = self.coefficients
        xs = [0.0, self.x_amax]
        if p3 != 0:
            xv = -p2 / (3 * p3)
            if 0 < xv < self.x_amax:
                xs.append(xv)
        return [p1 + 2 * p2 * x + 3 * p3 * x * x for x in xs]

    @property
    def coefficients(self) -> tuple[float, float, float]:
        """(p1, p2, p3) of the paper's eq. 10."""
        a, z, s0, s1 = self.x_amax, self.x_zmax, self.s0, self.s1
        return s0, (3 * z - 2 * s0 * a - s1 * a) / a**2, (s0 * a - 2 * z + s1 * a) / a**3

    @property
    def max_slope(self) -> float:
        """Largest slope dy/dx over all inputs."""
        return max(self._slope_extremes())

    @property
    def max_gain(self) -> float:
        """Largest y / x over x > 0 (the cubic's y/x = p1 + p2 x + p3 x^2 on (0, x_amax], then falls)."""
        p1, p2, p3 = self.coefficients
        xs = [1e-300, self.x_amax]
        if p3 != 0 and 0 < -p2 / (2 * p3) < self.x_amax:
            xs.append(-p2 / (2 * p3))
        return max(p1 + p2 * x + p3 * x * x for x in xs)

    def _poly(self):
        return (*self.coefficients, self.x_amax, self.x_zmax)

    def __call__(self, x):
        """Scaled and limited value(s); +-inf maps to +-x_zmax and NaN to 0."""
        return _cubic(np.asarray(x, float), *self._poly())

    def slope(self, x):
        """dy/dx at |x| (0 beyond the limit)."""
        p1, p2, p3 = self.coefficients
        ax = np.abs(np.asarray(x, float))
        return np.where(ax < self.x_amax, p1 + 2 * p2 * ax + 3 * p3 * ax * ax, 0.0)

    def to_dict(self) -> dict:
        return {"kind": self.kind, **{k: getattr(self, k) for k in self._keys}}

    def describe(self) -> str:
        return f"cubic s0={self.s0:g}, s1={self.s1:g}, x_zmax={self.x_zmax:g} at {self.x_amax:g}"


@dataclass(frozen=True)
@validated(where=_PARAMETER)
class LinearScaling:
    """One axis of linear scaling with a hard limit: y = gain x, held at +-limit.

    Parameters
    ----------
    gain : float
        Slope, >= 0 (<= 1 does not amplify).
    limit : float
        Largest output magnitude (output units), > 0.
    """

    gain: float = field(metadata=check(finite_number))
    limit: float = field(metadata=check(finite_number))

    kind = "linear"
    _keys = ("gain", "limit")

    def __post_init__(self):
        if self.gain < 0:
            raise ConfigError(f"linear scaling gain must be >= 0, got {self.gain}")
        if self.limit <= 0:
            raise ConfigError(f"linear scaling limit must be > 0, got {self.limit}")

    # the cubic's vocabulary, so plots and reports treat every axis alike
    @property
    def x_amax(self) -> float:
        """Input at which the limit is reached (``inf`` for a zero gain)."""
        return self.limit / self.gain if self.gain > 0 else math.inf

    @property
    def x_zmax(self) -> float:
        return self.limit

    @property
    def s0(self) -> float:
        return self.gain

    @property
    def s1(self) -> float:
        return self.gain

    max_slope = s0
    max_gain = s0

    def _poly(self):
        return (self.gain, 0.0, 0.0, self.x_amax, self.limit)

    def __call__(self, x):
        """Scaled and limited value(s); +-inf maps to +-limit and NaN to 0."""
        return _cubic(np.asarray(x, float), *self._poly())

    def slope(self, x):
        ax = np.abs(np.asarray(x, float))
        return np.where(ax < self.x_amax, self.gain, 0.0)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "gain": self.gain, "limit": self.limit}

    def describe(self) -> str:
        return f"linear {self.gain:g}, limit {self.limit:g}"


@dataclass(frozen=True)
class NoScaling:
    """One axis passed through unchanged (y = x; NaN still maps to 0)."""

    kind = "none"
    _keys = ()
    x_amax = math.inf
    x_zmax = math.inf
    s0 = 1.0
    s1 = 1.0
    max_slope = 1.0
    max_gain = 1.0

    def _poly(self):
        return (1.0, 0.0, 0.0, math.inf, math.inf)

    def __call__(self, x):
        return _cubic(np.asarray(x, float), *self._poly())

    def slope(self, x):
        return np.ones_like(np.asarray(x, float))

    def to_dict(self) -> dict:
        return {"kind": self.kind}

    def describe(self) -> str:
        return "none"


_KINDS: dict[str, type[CubicScaling] | type[LinearScaling] | type[NoScaling]] = {
    "cubic": CubicScaling,
    "linear": LinearScaling,
    "none": NoScaling,
}
AxisScaling = CubicScaling | LinearScaling | NoScaling


def _cubic(x, p1, p2, p3, x_amax, x_zmax):
    """Odd cubic with hard limit, elementwise (parameters broadcast against ``x``)."""
    x = np.where(np.isnan(x), 0.0, x)
    ax = np.minimum(np.abs(x), x_amax)
    with np.errstate(invalid="ignore"):
        y = np.where(ax >= x_amax, x_zmax, ((p3 * ax + p2) * ax + p1) * ax)
    return np.copysign(y, x)


def _translational(x_zmax, s0):
    return CubicScaling(x_amax=6.0, x_zmax=x_zmax, s0=s0, s1=0.1)


def _rotational():
    return CubicScaling(x_amax=3.14, x_zmax=1.57, s0=0.785, s1=0.1)


#: the reference paper's scaling (eq. 11-14): cubics on every axis; X amplifies mid-range inputs
PAPER_AXES = (
    _translational(6.0, 1.0),
    _translational(0.8, 0.2),
    _translational(0.8, 0.2),
    _rotational(),
    _rotational(),
    _rotational(),
)
#: the default: never amplifies (linear 0.5 on X and Z, limited to 3 m/s^2; the paper's Y and
#: rotational cubics, whose slope is at most 0.2 and 0.785)
DEFAULT_AXES = (
    LinearScaling(0.5, 3.0),
    _translational(0.8, 0.2),
    LinearScaling(0.5, 3.0),
    _rotational(),
    _rotational(),
    _rotational(),
)
#: named bases of a scaling configuration
PRESETS = {"default": DEFAULT_AXES, "paper": PAPER_AXES, "none": (NoScaling(),) * 6}


def _axis_from_dict(name: str, sub, base_axis) -> AxisScaling:
    where = f"scaling.{name}"
    if not isinstance(sub, Mapping):
        raise ConfigError(
            f'{where} must be a table (e.g. {{kind = "linear", gain = 0.5, limit = 3.0}}), got {sub!r}'
        )
    sub = dict(sub)
    kind = sub.pop("kind", None)
    if kind is None:
        kinds = [k for k, c in _KINDS.items() if sub and set(sub) <= set(c._keys)]
        kind = (
            base_axis.kind if (not sub or set(sub) <= set(base_axis._keys)) else (kinds[0] if kinds else None)
        )
        if kind is None:
            raise ConfigError(
                f"unknown {where} key(s) {sorted(sub)}; allowed: kind, "
                + "; ".join(f"{k}: {', '.join(c._keys) or '-'}" for k, c in _KINDS.items())
            )
    if kind not in _KINDS:
        raise ConfigError(f"{where}.kind must be one of {', '.join(_KINDS)}, got {kind!r}")
    cls = _KINDS[kind]
    bad = set(sub) - set(cls._keys)
    if bad:
        raise ConfigError(
            f"unknown {where} key(s) {sorted(bad)} for kind '{kind}'; allowed: "
            f"{', '.join(cls._keys) or 'none'}"
        )
    if kind == base_axis.kind:
        start = {k: getattr(base_axis, k) for k in cls._keys}
    elif kind == "cubic":
        start = {k: getattr(PAPER_AXES[AXES.index(name)], k) for k in cls._keys}
    else:
        start = {}
    merged = {**start, **sub}
    missing = [k for k in cls._keys if k not in merged]
    if missing:
        raise ConfigError(f"{where} (kind '{kind}') needs {', '.join(missing)}")
    try:
        return cls(**merged)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _axis_laws(axes, where: str) -> tuple:
    axes = tuple(axes)
    if len(axes) != 6 or not all(isinstance(a, tuple(_KINDS.values())) for a in axes):
        raise ConfigError("scaling needs six axis laws (cubic, linear or none) for fx, fy, fz, p, q, r")
    return axes


@dataclass(frozen=True)
@validated(where="scaling.{name}")
class Scaling:
    """Scaling and limiting of the six cueing inputs (fx, fy, fz + g, p, q, r).

    Parameters
    ----------
    axes : tuple of 6 axis laws
        :class:`CubicScaling`, :class:`LinearScaling` or :class:`NoScaling` per axis; default
        :data:`DEFAULT_AXES` (never amplifies). ``Scaling.preset("paper")`` is the paper's.
    enabled : bool
        ``False`` passes the inputs through unchanged.
    """

    axes: tuple = field(default_factory=lambda: DEFAULT_AXES, metadata=check(_axis_laws))
    enabled: bool = field(default=True, metadata=check(boolean))

    @classmethod
    def preset(cls, name: str, enabled: bool = True) -> Scaling:
        """A named scaling: 'default' (never amplifies), 'paper' (the paper's cubics) or 'none'."""
        if name not in PRESETS:
            raise ConfigError(f"unknown scaling preset {name!r}; choose from {', '.join(PRESETS)}")
        return cls(PRESETS[name], enabled)

    @classmethod
    def from_dict(cls, d: Mapping | str) -> Scaling:
        """From a preset name or a mapping ``{"preset": .., "enabled": .., "fx": {..}, ...}``.

        Unknown keys are errors; axis tables merge into the preset's axes (module docstring).
        """
        if isinstance(d, str):
            return cls.preset(d)
        if not isinstance(d, Mapping):
            raise ConfigError(f"scaling must be a preset name or a table, got {d!r}")
        check_keys(d, sorted(set(AXES) | {"enabled", "preset", "cue_gain"}), "scaling")
        base = cls.preset(d.get("preset", "default"))
        axes = [
            (_axis_from_dict(ax, d[ax], base.axes[i]) if ax in d else base.axes[i])
            for i, ax in enumerate(AXES)
        ]
        out = cls(tuple(axes), d.get("enabled", True))
        return out.with_cue_gain(d["cue_gain"]) if "cue_gain" in d else out

    def with_cue_gain(self, gain: float) -> Scaling:
        """This scaling with every axis's output multiplied by ``gain`` in (0, 1] (module docstring).

        Raises
        ------
        ConfigError
            ``gain`` not a number in (0, 1], or an axis of kind ``none`` (no output scale).
        """
        from .validation import number

        g = number(gain, "scaling.cue_gain (in (0, 1]: it never amplifies)", positive=True, hi=1.0)
        axes: list[AxisScaling] = []
        for name, a in zip(AXES, self.axes):
            if isinstance(a, CubicScaling):
                axes.append(CubicScaling(a.x_amax, a.x_zmax * g, a.s0 * g, a.s1 * g))
            elif isinstance(a, LinearScaling):
                axes.append(LinearScaling(a.gain * g, a.limit * g))
            elif g != 1.0:
                raise ConfigError(
                    f"scaling.cue_gain cannot scale axis {name} (kind 'none' has no output scale); "
                    f'give it a linear law, e.g. {name} = {{kind = "linear", gain = 1.0, limit = 10.0}}'
                )
            else:
                axes.append(a)
        return type(self)(tuple(axes), self.enabled)

    @classmethod
    def load(cls, spec: str | Path | Mapping | None) -> Scaling:
        """A preset name, a mapping, or a TOML file (``[scaling]`` table or top-level keys); None: default."""
        if spec is None:
            return cls()
        if isinstance(spec, Mapping):
            return cls.from_dict(spec)
        if isinstance(spec, str) and spec in PRESETS:
            return cls.preset(spec)
        path = Path(spec)
        if path.suffix.lower() != ".toml":
            raise ConfigError(
                f"scaling must be one of {', '.join(PRESETS)} or a .toml file, got {str(spec)!r}"
            )
        from .io import read_config

        return read_config(path, "scaling", "scaling file", cls.from_dict)

    def to_dict(self) -> dict:
        d = {"enabled": self.enabled}
        for name, a in zip(AXES, self.axes):
            d[name] = a.to_dict()
        return d

    def amplifies(self) -> list[str]:
        """Axes whose law has a slope above 1 or an output larger than its input somewhere."""
        if not self.enabled:
            return []
        return [n for n, a in zip(AXES, self.axes) if a.max_slope > 1 + 1e-12 or a.max_gain > 1 + 1e-12]

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Scale inputs of shape (..., 6) (columns fx, fy, fz + g, p, q, r)."""
        u = np.asarray(u, float)
        if not self.enabled:
            return u.copy()
        if u.ndim == 2 and u.shape[1] == 6 and u.shape[0] > 256:
            from .kernels import compiled

            if compiled():  # washout.kernels.perception.scale_rows: _cubic's arithmetic, one pass
                from .kernels import perception as kper

                out = np.empty(u.shape)
                kper.scale_rows(np.ascontiguousarray(u), kper.scaling_table(self), out)
                return out
        return _cubic(u, *self._vectors)

    @cached_property
    def _vectors(self):
        co = np.array([a._poly() for a in self.axes], float)
        return tuple(co[:, i].copy() for i in range(5))
