"""Scaling and limiting: the reference paper's odd-symmetric cubic with a hard limit (section 3).

Per axis, y = sign(x) (p3 |x|^3 + p2 |x|^2 + p1 |x|) for |x| <= x_amax and y = sign(x) x_zmax
beyond, with p1 = s0, p2 = (3 x_zmax - 2 s0 x_amax - s1 x_amax) / x_amax^2 and
p3 = (s0 x_amax - 2 x_zmax + s1 x_amax) / x_amax^3 (paper eq. 9-10). The scaled channels are
the cueing inputs f_x, f_y, f_z + g (gravity removed, reference sheet section 4) and p, q, r.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError
from .perception.vestibular import AXES


@dataclass(frozen=True)
class CubicScaling:
    """One axis of cubic scaling with limiting.

    Parameters
    ----------
    x_amax : float
        Largest input the cubic acts on (input units); beyond it the output holds.
    x_zmax : float
        Output at ``x_amax``.
    s0, s1 : float
        Slopes at 0 and at ``x_amax``.
    """

    x_amax: float
    x_zmax: float
    s0: float
    s1: float

    def __post_init__(self):
        for k in ("x_amax", "x_zmax", "s0", "s1"):
            v = getattr(self, k)
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"scaling parameter '{k}' must be a finite number, got {v!r}")
        if self.x_amax <= 0 or self.x_zmax <= 0:
            raise ConfigError(f"scaling needs x_amax > 0 and x_zmax > 0, got {self.x_amax}, {self.x_zmax}")
        if self.s0 < 0 or self.s1 < 0:
            raise ConfigError(f"scaling slopes s0, s1 must be >= 0, got {self.s0}, {self.s1}")
        # monotonic on [0, x_amax]: the derivative p1 + 2 p2 x + 3 p3 x^2 must stay >= 0
        p1, p2, p3 = self.coefficients
        xs = [0.0, self.x_amax]
        if p3 != 0:
            xv = -p2 / (3 * p3)
            if 0 < xv < self.x_amax:
                xs.append(xv)
        worst = min(p1 + 2 * p2 * x + 3 * p3 * x * x for x in xs)
        if worst < -1e-12:
            raise ConfigError(
                f"scaling (x_amax={self.x_amax}, x_zmax={self.x_zmax}, s0={self.s0}, s1={self.s1}) is not "
                f"monotonic: its slope reaches {worst:.4g} < 0 inside [0, x_amax]; "
                "choose x_zmax closer to the straight line between the slopes (for s0 = s1 = s, x_zmax = s x_amax)")

    @property
    def coefficients(self) -> tuple[float, float, float]:
        """(p1, p2, p3) of the paper's eq. 10."""
        a, z, s0, s1 = self.x_amax, self.x_zmax, self.s0, self.s1
        return s0, (3 * z - 2 * s0 * a - s1 * a) / a**2, (s0 * a - 2 * z + s1 * a) / a**3

    def __call__(self, x):
        """Scaled and limited value(s); +-inf maps to +-x_zmax and NaN to 0."""
        p1, p2, p3 = self.coefficients
        return _cubic(np.asarray(x, float), p1, p2, p3, self.x_amax, self.x_zmax)

    def slope(self, x):
        """dy/dx at |x| (0 beyond the limit)."""
        p1, p2, p3 = self.coefficients
        ax = np.abs(np.asarray(x, float))
        return np.where(ax < self.x_amax, p1 + 2 * p2 * ax + 3 * p3 * ax * ax, 0.0)


def _cubic(x, p1, p2, p3, x_amax, x_zmax):
    """Odd cubic with hard limit, elementwise (parameters broadcast against ``x``)."""
    x = np.where(np.isnan(x), 0.0, x)
    ax = np.minimum(np.abs(x), x_amax)
    y = np.where(ax >= x_amax, x_zmax, ((p3 * ax + p2) * ax + p1) * ax)
    return np.copysign(y, x)


def _translational(x_zmax, s0):
    return CubicScaling(x_amax=6.0, x_zmax=x_zmax, s0=s0, s1=0.1)


def _rotational():
    return CubicScaling(x_amax=3.14, x_zmax=1.57, s0=0.785, s1=0.1)


@dataclass(frozen=True)
class Scaling:
    """Scaling and limiting of the six cueing inputs (fx, fy, fz + g, p, q, r).

    The defaults are the paper's (eq. 11-14): translational x_amax 6 m/s^2, x_zmax 6 (X) and
    0.8 (Y, Z), s0 1 (X) and 0.2 (Y, Z), s1 0.1; rotational x_amax 3.14 rad/s, x_zmax 1.57,
    s0 0.785, s1 0.1. ``enabled=False`` passes the inputs through unchanged.
    """

    axes: tuple = field(default_factory=lambda: (_translational(6.0, 1.0), _translational(0.8, 0.2),
                                                 _translational(0.8, 0.2), _rotational(), _rotational(),
                                                 _rotational()))
    enabled: bool = True

    def __post_init__(self):
        if len(self.axes) != 6 or not all(isinstance(a, CubicScaling) for a in self.axes):
            raise ConfigError("scaling needs six CubicScaling axes (fx, fy, fz, p, q, r)")

    @classmethod
    def from_dict(cls, d: dict) -> Scaling:
        """From ``{"enabled": bool, "fx": {"x_amax":..}, ...}``; unknown keys are errors."""
        allowed = set(AXES) | {"enabled"}
        unknown = set(d) - allowed
        if unknown:
            raise ConfigError(f"unknown scaling key(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
        base = cls()
        axes = list(base.axes)
        for i, ax in enumerate(AXES):
            if ax in d:
                sub = dict(d[ax])
                bad = set(sub) - {"x_amax", "x_zmax", "s0", "s1"}
                if bad:
                    raise ConfigError(f"unknown scaling.{ax} key(s) {sorted(bad)}; allowed: x_amax, x_zmax, s0, s1")
                cur = axes[i]
                axes[i] = CubicScaling(**{**{k: getattr(cur, k) for k in ("x_amax", "x_zmax", "s0", "s1")}, **sub})
        return cls(tuple(axes), bool(d.get("enabled", True)))

    def to_dict(self) -> dict:
        d = {"enabled": self.enabled}
        for name, a in zip(AXES, self.axes):
            d[name] = {"x_amax": a.x_amax, "x_zmax": a.x_zmax, "s0": a.s0, "s1": a.s1}
        return d

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """Scale inputs of shape (..., 6) (columns fx, fy, fz + g, p, q, r)."""
        u = np.asarray(u, float)
        if not self.enabled:
            return u.copy()
        return _cubic(u, *self._vectors)

    @property
    def _vectors(self):
        v = self.__dict__.get("_vec")
        if v is None:
            co = np.array([a.coefficients for a in self.axes])
            v = (co[:, 0], co[:, 1], co[:, 2], np.array([a.x_amax for a in self.axes]),
                 np.array([a.x_zmax for a in self.axes]))
            object.__setattr__(self, "_vec", v)
        return v
