"""Import of recorded flight logs (CSV) through a mapping file.

A mapping (TOML, schema in ``docs/scenarios.md``) says which column of the log is which trace
signal, in which unit and with which sign, and optionally which rows to keep. The shipped
mappings live in ``mappings/*.toml`` and are found by name (``jsbsim``, ``ardupilot-imu``).

Signals: ``time``, ``fx fy fz`` (specific force at the head, body axes x forward, y right,
z down), ``p q r`` (body rates), ``phi theta psi`` (attitude, all three or none), and the
flight-parameter columns ``lat lon alt agl heading mach airspeed``. Every value becomes SI
(latitude and longitude stay in degrees, as their column names ``lat_deg``/``lon_deg`` say):
``value = sign * (raw + offset) * unit``. A log's yaw is unwrapped (continuous); without a
``heading`` column the heading is taken from the yaw.
"""
from __future__ import annotations

import csv
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from ..errors import ConfigError, TraceError
from ..io import read_user_text
from ..trace import JITTER_TOLERANCE, Trace, _resample
from ..units import DEG, dimension, to_si, units_of

__all__ = ["LogMapping", "SIGNALS", "SignalMap", "import_log", "load_mapping", "mappings"]

MAPPINGS_DIR = Path(__file__).with_name("mappings")

#: signal -> (what it measures, trace column it fills)
SIGNALS: dict[str, tuple[str, str]] = {
    "time": ("time", "time_s"),
    "fx": ("acceleration", "fx_mps2"), "fy": ("acceleration", "fy_mps2"),
    "fz": ("acceleration", "fz_mps2"),
    "p": ("angular rate", "p_radps"), "q": ("angular rate", "q_radps"),
    "r": ("angular rate", "r_radps"),
    "phi": ("angle", "phi_rad"), "theta": ("angle", "theta_rad"), "psi": ("angle", "psi_rad"),
    "lat": ("angle", "lat_deg"), "lon": ("angle", "lon_deg"), "alt": ("length", "alt_m"),
    "agl": ("length", "agl_m"), "heading": ("angle", "heading_rad"),
    "mach": ("dimensionless", "mach"), "airspeed": ("speed", "airspeed_mps"),
}
REQUIRED = ("time", "fx", "fy", "fz", "p", "q", "r")
ATTITUDE = ("phi", "theta", "psi")
_DEGREE_COLUMNS = ("lat", "lon")   # kept in degrees


@dataclass(frozen=True)
class SignalMap:
    """Where one trace signal comes from.

    Parameters
    ----------
    signal : str
        A key of :data:`SIGNALS`.
    column : str
        Column name in the log's header.
    unit : str
        Unit of the column (a name of :data:`washout.units.TO_SI` of the signal's dimension).
    sign : float
        +1, or -1 where the log's axis points the other way.
    offset : float
        Added to the raw value (in the column's unit) before conversion.
    optional : bool
        A missing column is skipped instead of refused (not for required signals).
    """

    signal: str
    column: str
    unit: str
    sign: float = 1.0
    offset: float = 0.0
    optional: bool = False

    def __post_init__(self) -> None:
        if self.signal not in SIGNALS:
            raise ConfigError(f"unknown signal '{self.signal}' (known: {', '.join(SIGNALS)})")
        dim = SIGNALS[self.signal][0]
        try:
            got = dimension(self.unit)
        except KeyError:
            raise ConfigError(f"signal '{self.signal}': unknown unit '{self.unit}' (units of "
                              f"{dim}: {', '.join(units_of(dim)) or '1'})") from None
        if got != dim:
            raise ConfigError(f"signal '{self.signal}': unit '{self.unit}' measures {got}, but "
                              f"'{self.signal}' is {'an' if dim[0] in 'aeiou' else 'a'} {dim} "
                              f"(use one of: {', '.join(units_of(dim)) or '1'})")
        if self.sign not in (1.0, -1.0):
            raise ConfigError(f"signal '{self.signal}': sign must be 1 or -1, got {self.sign}")
        if self.optional and self.signal in REQUIRED:
            raise ConfigError(f"signal '{self.signal}' is required and cannot be optional")

    @property
    def factor(self) -> float:
        """Multiplier from the column's unit to the trace column's unit."""
        f = self.sign * to_si(self.unit)
        return f / DEG if self.signal in _DEGREE_COLUMNS else f


@dataclass(frozen=True)
class LogMapping:
    """A validated mapping file.

    Parameters
    ----------
    name, description, source : str
        Identity, and where the format is documented.
    signals : mapping of str to SignalMap
        At least the :data:`REQUIRED` signals; the attitude all three or none.
    delimiter : str
        Column separator (one character), or ``"whitespace"``.
    comment : str
        Lines starting with it are skipped ("" for none).
    keep : mapping of str to float
        Keep only rows whose column equals the value (for example ``{"I": 0}``).
    """

    name: str
    signals: Mapping[str, SignalMap]
    description: str = ""
    source: str = ""
    delimiter: str = ","
    comment: str = ""
    keep: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        sig = dict(self.signals)
        missing = [s for s in REQUIRED if s not in sig]
        if missing:
            raise ConfigError(f"mapping '{self.name}' lacks the required signal(s) "
                              f"{', '.join(missing)}")
        att = [s for s in ATTITUDE if s in sig]
        if att and len(att) != 3:
            lack = [s for s in ATTITUDE if s not in sig]
            raise ConfigError(f"mapping '{self.name}': attitude needs phi, theta and psi; "
                              f"missing {', '.join(lack)}")
        if self.delimiter != "whitespace" and len(self.delimiter) != 1:
            raise ConfigError(f"mapping '{self.name}': delimiter must be one character or "
                              f"'whitespace', got {self.delimiter!r}")
        object.__setattr__(self, "signals", MappingProxyType(sig))
        object.__setattr__(self, "keep", MappingProxyType(dict(self.keep)))


def mappings() -> dict[str, Path]:
    """The shipped mapping files by name (the file's stem)."""
    return {p.stem: p for p in sorted(MAPPINGS_DIR.glob("*.toml"))}


def load_mapping(path_or_name: str | Path) -> LogMapping:
    """Read a mapping file, or a shipped mapping by name.

    Raises
    ------
    ConfigError
        Naming the file and the key of the first problem.
    """
    shipped = mappings()
    p = shipped.get(str(path_or_name), Path(path_or_name))
    src = str(p)
    text = read_user_text(p, ConfigError, f"no such mapping file (shipped mappings: {', '.join(shipped)})",
                          encoding="utf-8")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{src}: not valid TOML ({exc})") from None
    for key in doc:
        if key not in ("mapping", "filter", "signals"):
            raise ConfigError(f"{src}: unknown table '{key}' (allowed: [mapping], [filter], [signals])")
    head = _table(src, "[mapping]", doc.get("mapping", {}))
    allowed = {"name", "description", "source", "delimiter", "comment"}
    _no_unknown(src, "[mapping]", head, allowed)
    for key in allowed:
        if key in head and not isinstance(head[key], str):
            raise ConfigError(f"{src}: [mapping] key '{key}' must be a string, got {head[key]!r}")
    keep = {}
    for col, val in _table(src, "[filter]", doc.get("filter", {})).items():
        if isinstance(val, bool) or not isinstance(val, (int, float)):
            raise ConfigError(f"{src}: [filter] key '{col}' must be a number, got {val!r}")
        keep[col] = float(val)
    signals = {}
    for sig, spec in _table(src, "[signals]", doc.get("signals", {})).items():
        where = f"[signals] '{sig}'"
        if sig not in SIGNALS:
            raise ConfigError(f"{src}: {where}: unknown signal (known: {', '.join(SIGNALS)})")
        spec = _table(src, where, spec)
        _no_unknown(src, where, spec, {"column", "unit", "sign", "offset", "optional"})
        for key in ("column", "unit"):
            if not isinstance(spec.get(key), str):
                raise ConfigError(f"{src}: {where} key '{key}' must be a string, got "
                                  f"{spec.get(key)!r}")
        num = {}
        for key, default in (("sign", 1.0), ("offset", 0.0)):
            v = spec.get(key, default)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"{src}: {where} key '{key}' must be a number, got {v!r}")
            num[key] = float(v)
        opt = spec.get("optional", False)
        if not isinstance(opt, bool):
            raise ConfigError(f"{src}: {where} key 'optional' must be true or false, got {opt!r}")
        try:
            signals[sig] = SignalMap(sig, spec["column"], spec["unit"], num["sign"],
                                     num["offset"], opt)
        except ConfigError as exc:
            raise ConfigError(f"{src}: {where}: {exc}") from None
    try:
        return LogMapping(name=head.get("name", p.stem), signals=signals,
                          description=head.get("description", ""), source=head.get("source", ""),
                          delimiter=head.get("delimiter", ","), comment=head.get("comment", ""),
                          keep=keep)
    except ConfigError as exc:
        raise ConfigError(f"{src}: {exc}") from None


def _table(src: str, where: str, v) -> dict:
    if not isinstance(v, dict):
        raise ConfigError(f"{src}: {where} must be a table, got {v!r}")
    return v


def _no_unknown(src: str, where: str, table: dict, allowed: set[str]) -> None:
    extra = [k for k in table if k not in allowed]
    if extra:
        raise ConfigError(f"{src}: {where}: unknown key(s) {', '.join(repr(k) for k in extra)} "
                          f"(allowed: {', '.join(sorted(allowed))})")


def import_log(path: str | Path, mapping: LogMapping | str | Path, rate_hz: float | None = None,
               notice: Callable[[str], None] | None = None) -> Trace:
    """Read a recorded log into a Trace.

    Parameters
    ----------
    path : str or Path
        The log (CSV or other delimited text with a header row).
    mapping : LogMapping, str or Path
        A mapping, a mapping file, or the name of a shipped mapping.
    rate_hz : float, optional
        Resample to this rate; by default a jittered log is resampled to its median rate.
    notice : callable, optional
        Called with a one-line message when the log was resampled or rows were filtered.

    Raises
    ------
    TraceError
        Naming the file, the line and the column of the first problem.
    ConfigError
        If the mapping is wrong.
    """
    m = mapping if isinstance(mapping, LogMapping) else load_mapping(mapping)
    path = Path(path)
    text = read_user_text(path, TraceError)
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not (m.comment and ln.lstrip().startswith(m.comment))]
    if not lines:
        raise TraceError(f"{path}: file is empty")
    if m.delimiter == "whitespace":
        rows = [(n, ln.split()) for n, ln in lines]
    else:
        rows = list(zip((n for n, _ in lines), csv.reader([ln for _, ln in lines],
                                                          delimiter=m.delimiter)))
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    index = {h: j for j, h in enumerate(header)}
    for col in m.keep:
        if col not in index:
            raise TraceError(f"{path}: the mapping's [filter] column '{col}' is not in the header "
                             f"(line {header_line})")
    used = {}
    for sig, sm in m.signals.items():
        if sm.column not in index:
            if sm.optional:
                continue
            raise TraceError(f"{path}: missing column '{sm.column}' (signal '{sig}' of mapping "
                             f"'{m.name}'); header (line {header_line}) has: {', '.join(header)}")
        used[sig] = sm
    wanted = sorted({index[sm.column] for sm in used.values()} | {index[c] for c in m.keep})
    body, dropped = [], 0
    for lineno, row in rows[1:]:
        if len(row) != len(header):
            raise TraceError(f"{path}: line {lineno}: {len(row)} cells, header has {len(header)}")
        vals = {}
        for j in wanted:
            s = row[j].strip()
            try:
                v = float(s)
            except ValueError:
                raise TraceError(f"{path}: line {lineno}, column '{header[j]}': '{s}' is not a "
                                 "number") from None
            if not math.isfinite(v):
                raise TraceError(f"{path}: line {lineno}, column '{header[j]}': value {s} is "
                                 "not finite")
            vals[j] = v
        if any(vals[index[c]] != want for c, want in m.keep.items()):
            dropped += 1
            continue
        body.append((lineno, vals))
    if len(body) < 2:
        raise TraceError(f"{path}: {len(body)} data row(s) left after the mapping's filter; at "
                         "least two samples are needed")
    if dropped and notice is not None:
        notice(f"{path}: kept {len(body)} rows, dropped {dropped} by the mapping's filter")
    col = {sig: np.array([v[index[sm.column]] for _, v in body]) for sig, sm in used.items()}
    data = {sig: (col[sig] + sm.offset) * sm.factor for sig, sm in used.items()}
    t = data.pop("time")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.argmax(dt <= 0)) + 1
        raise TraceError(f"{path}: line {body[k][0]}, column '{m.signals['time'].column}': time "
                         f"{t[k]:g} s is not after the previous {t[k - 1]:g} s (time must "
                         "strictly increase)")
    t = t - t[0]
    f = np.column_stack([data.pop(s) for s in ("fx", "fy", "fz")])
    w = np.column_stack([data.pop(s) for s in ("p", "q", "r")])
    att = None
    if "phi" in data:
        att = np.column_stack([data.pop("phi"), data.pop("theta"), np.unwrap(data.pop("psi"))])
    heading = data.pop("heading", None)
    if heading is None and att is not None:
        heading = att[:, 2]
    extra = {SIGNALS[s][1]: v for s, v in data.items()}
    if heading is not None:
        extra["heading_rad"] = np.unwrap(heading)
    median = float(np.median(dt))
    spread = float(np.max(np.abs(dt - median)))
    jittered = spread > JITTER_TOLERANCE * median + 1e-12
    if rate_hz is None and not jittered:
        trace = Trace(t, f, w, att, extra, path.stem)
    else:
        target = (1.0 / median) if rate_hz is None else float(rate_hz)
        if notice is not None:
            notice(f"{path}: resampled from a {median * 1e3:.4g} ms median step"
                   f"{' (jittered)' if jittered else ''} to {target:g} Hz")
        trace = _resample(t, f, w, att, extra, target, path.stem)
    if "heading_rad" in trace.extra:
        extra = dict(trace.extra)
        extra["heading_rad"] = np.mod(extra["heading_rad"], 2 * np.pi)
        trace = Trace(trace.t, trace.f, trace.w, trace.att, extra, trace.name)
    return trace
