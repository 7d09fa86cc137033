"""Aircraft motion traces: a uniformly sampled time series at the pilot's head.

A :class:`Trace` holds time ``t`` (n,), specific force ``f`` (n, 3) in m/s^2, body angular
velocity ``w`` (n, 3) in rad/s, optionally attitude ``att`` (n, 3) (roll, pitch, yaw in rad)
and extra named columns (n,). It is validated on construction: finite values, strictly
increasing uniform time, at least two samples.

CSV files use the column names of :data:`CSV_COLUMNS`; reading one reports the file, the row
(as a 1-based line number of the file) and the column of anything wrong. Increasing but
jittered timestamps are resampled to a uniform rate by linear interpolation.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .errors import TraceError

FORCE_COLUMNS = ("fx_mps2", "fy_mps2", "fz_mps2")
RATE_COLUMNS = ("p_radps", "q_radps", "r_radps")
ATTITUDE_COLUMNS = ("phi_rad", "theta_rad", "psi_rad")
REQUIRED_COLUMNS = ("time_s",) + FORCE_COLUMNS + RATE_COLUMNS
CSV_COLUMNS = REQUIRED_COLUMNS + ATTITUDE_COLUMNS

#: relative spread of the sample interval above which a trace counts as jittered
JITTER_TOLERANCE = 1e-6


def _as_2d(name: str, a, n: int) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if arr.shape != (n, 3):
        raise TraceError(f"trace field '{name}' must have shape ({n}, 3), got {arr.shape}")
    return arr


def _check_finite(name: str, a: np.ndarray, columns: tuple[str, ...] | None = None) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        idx = np.argwhere(bad)[0]
        row = int(idx[0])
        col = columns[int(idx[1])] if columns is not None and a.ndim == 2 else name
        raise TraceError(f"trace sample {row}: column '{col}' is {a[tuple(idx)]!r} (not finite)")


@dataclass(frozen=True, eq=False)
class Trace:
    """Uniformly sampled aircraft motion at the pilot's head.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time in s, strictly increasing with a uniform step.
    f : array_like, shape (n, 3)
        Specific force at the pilot's head in body axes, m/s^2 (level flight: (0, 0, -9.81)).
    w : array_like, shape (n, 3)
        Body angular velocity (p, q, r), rad/s.
    att : array_like, shape (n, 3), optional
        Attitude (phi, theta, psi), rad.
    extra : mapping of str to array_like (n,), optional
        Further named columns (for example ``alt_m``), carried along and written to CSV.
    name : str
        A label for reports.
    """

    t: np.ndarray
    f: np.ndarray
    w: np.ndarray
    att: np.ndarray | None = None
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    name: str = "trace"

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float).reshape(-1)
        n = t.size
        if n < 2:
            raise TraceError(f"trace '{self.name}' has {n} sample(s); at least two are needed")
        f = _as_2d("f", self.f, n)
        w = _as_2d("w", self.w, n)
        _check_finite("time_s", t)
        _check_finite("f", f, FORCE_COLUMNS)
        _check_finite("w", w, RATE_COLUMNS)
        att = None
        if self.att is not None:
            att = _as_2d("att", self.att, n)
            _check_finite("att", att, ATTITUDE_COLUMNS)
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.argmax(dt <= 0)) + 1
            raise TraceError(f"trace '{self.name}' sample {k}: time {t[k]!r} is not after {t[k - 1]!r}")
        step = float(np.median(dt))
        if np.max(np.abs(dt - step)) > JITTER_TOLERANCE * step + 1e-12:
            raise TraceError(
                f"trace '{self.name}' is not uniformly sampled (interval {dt.min():.6g} to "
                f"{dt.max():.6g} s); use Trace.resampled() or read_csv, which resamples")
        extra = {}
        for key, val in dict(self.extra).items():
            arr = np.array(val, dtype=float).reshape(-1)
            if arr.size != n:
                raise TraceError(f"trace extra column '{key}' has {arr.size} values, expected {n}")
            _check_finite(key, arr)
            arr.setflags(write=False)
            extra[key] = arr
        for arr in (t, f, w) + ((att,) if att is not None else ()):
            arr.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "f", f)
        object.__setattr__(self, "w", w)
        object.__setattr__(self, "att", att)
        object.__setattr__(self, "extra", MappingProxyType(extra))

    # ----------------------------------------------------------------- properties
    @property
    def n(self) -> int:
        """Number of samples."""
        return self.t.size

    @property
    def dt(self) -> float:
        """Sample interval, s."""
        return float((self.t[-1] - self.t[0]) / (self.n - 1))

    @property
    def rate_hz(self) -> float:
        """Sample rate, Hz."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Duration, s."""
        return float(self.t[-1] - self.t[0])

    def __len__(self) -> int:
        return self.n

    # ----------------------------------------------------------------- transforms
    def resampled(self, rate_hz: float) -> Trace:
        """Return this trace linearly interpolated onto a uniform grid at ``rate_hz``."""
        return _resample(self.t, self.f, self.w, self.att, dict(self.extra), rate_hz, self.name)

    def window(self, t0: float, t1: float) -> Trace:
        """Return the samples with ``t0 <= t <= t1``."""
        m = (self.t >= t0) & (self.t <= t1)
        return Trace(self.t[m], self.f[m], self.w[m], None if self.att is None else self.att[m],
                     {k: v[m] for k, v in self.extra.items()}, self.name)

    # ----------------------------------------------------------------- CSV
    def to_csv(self, path: str | Path) -> None:
        """Write the trace as CSV with the standard column names (then any extra columns)."""
        cols = [self.t[:, None], self.f, self.w]
        names = list(REQUIRED_COLUMNS)
        if self.att is not None:
            cols.append(self.att)
            names += list(ATTITUDE_COLUMNS)
        for key, val in self.extra.items():
            cols.append(val[:, None])
            names.append(key)
        data = np.hstack(cols)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")

    @classmethod
    def read_csv(cls, path: str | Path, rate_hz: float | None = None,
                 notice: Callable[[str], None] | None = None) -> Trace:
        """Read a trace CSV, validating every cell; see :func:`read_csv`."""
        return read_csv(path, rate_hz=rate_hz, notice=notice)


def _resample(t, f, w, att, extra, rate_hz: float, name: str) -> Trace:
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise TraceError(f"resampling rate must be a positive number of Hz, got {rate_hz!r}")
    step = 1.0 / rate_hz
    n = int(math.floor((t[-1] - t[0]) / step + 1e-9)) + 1
    if n < 2:
        raise TraceError(f"trace '{name}' lasts {t[-1] - t[0]:.6g} s, shorter than one sample at {rate_hz:g} Hz")
    tu = t[0] + step * np.arange(n)

    def interp(a):
        a = np.asarray(a)
        if a.ndim == 1:
            return np.interp(tu, t, a)
        return np.column_stack([np.interp(tu, t, a[:, j]) for j in range(a.shape[1])])

    return Trace(tu, interp(f), interp(w), None if att is None else interp(att),
                 {k: interp(v) for k, v in extra.items()}, name)


def read_csv(path: str | Path, rate_hz: float | None = None,
             notice: Callable[[str], None] | None = None) -> Trace:
    """Read a motion trace from CSV.

    Parameters
    ----------
    path : str or Path
        CSV file with a header row holding at least ``time_s, fx_mps2, fy_mps2, fz_mps2,
        p_radps, q_radps, r_radps``; ``phi_rad, theta_rad, psi_rad`` are optional (all three or
        none), any other column is kept as an extra column.
    rate_hz : float, optional
        Resample to this rate. By default a jittered file is resampled to its median rate.
    notice : callable, optional
        Called with a one-line message when the file was resampled.

    Raises
    ------
    TraceError
        Naming the file, the line and the column of the first problem found.
    """
    from .io import read_user_text

    path = Path(path)
    text = read_user_text(path, TraceError)
    lines = [ln for ln in text.splitlines()]
    rows = list(csv.reader(lines))
    # drop fully blank lines but remember line numbers (1-based, header = line 1)
    numbered = [(i + 1, r) for i, r in enumerate(rows) if any(c.strip() for c in r)]
    if not numbered:
        raise TraceError(f"{path}: file is empty")
    header_line, header = numbered[0]
    header = [h.strip() for h in header]
    dup = {h for h in header if header.count(h) > 1}
    if dup:
        raise TraceError(f"{path}: line {header_line}: duplicate column(s) {sorted(dup)}")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise TraceError(f"{path}: missing column(s) {', '.join(missing)} "
                         f"(header has: {', '.join(header) or 'nothing'})")
    att_present = [c for c in ATTITUDE_COLUMNS if c in header]
    if att_present and len(att_present) != 3:
        lack = [c for c in ATTITUDE_COLUMNS if c not in header]
        raise TraceError(f"{path}: attitude columns must come as a set; missing {', '.join(lack)}")
    body = numbered[1:]
    if not body:
        raise TraceError(f"{path}: file has a header but no data rows")
    ncol = len(header)
    data = np.empty((len(body), ncol))
    for k, (lineno, row) in enumerate(body):
        if len(row) != ncol:
            raise TraceError(f"{path}: line {lineno}: {len(row)} cells, header has {ncol}")
        for j, cell in enumerate(row):
            s = cell.strip()
            try:
                v = float(s)
            except ValueError:
                raise TraceError(f"{path}: line {lineno}, column '{header[j]}': "
                                 f"'{s}' is not a number") from None
            if not math.isfinite(v):
                raise TraceError(f"{path}: line {lineno}, column '{header[j]}': "
                                 f"value {s} is not finite")
            data[k, j] = v
    if data.shape[0] < 2:
        raise TraceError(f"{path}: {data.shape[0]} data row; at least two samples are needed")
    col = {h: data[:, j] for j, h in enumerate(header)}
    t = col["time_s"]
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0)) + 1
        raise TraceError(f"{path}: line {body[k][0]}, column 'time_s': time {t[k]:g} is not after "
                         f"the previous {t[k - 1]:g} (time must strictly increase)")
    f = np.column_stack([col[c] for c in FORCE_COLUMNS])
    w = np.column_stack([col[c] for c in RATE_COLUMNS])
    att = np.column_stack([col[c] for c in ATTITUDE_COLUMNS]) if att_present else None
    extra = {h: col[h] for h in header if h not in CSV_COLUMNS}
    median = float(np.median(dt))
    spread = float(np.max(np.abs(dt - median)))
    jittered = spread > JITTER_TOLERANCE * median + 1e-12
    name = path.stem
    if rate_hz is None and not jittered:
        return Trace(t, f, w, att, extra, name)
    # the median rate, to 3 significant figures (a jittered 100 Hz log resamples to 100 Hz)
    target = float(f"{1.0 / median:.3g}") if rate_hz is None else float(rate_hz)
    if notice is not None:
        if jittered:
            notice(f"{path}: timestamps jitter by up to {spread * 1e3:.3g} ms around a "
                   f"{median * 1e3:.4g} ms step; resampled to {target:g} Hz")
        else:
            notice(f"{path}: resampled from {1.0 / median:g} Hz to {target:g} Hz")
    return _resample(t, f, w, att, extra, target, name)
