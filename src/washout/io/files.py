"""Atomic writes, output-path checks and the small readers/writers of user files.

Every result file is written under a temporary name in its own folder and renamed onto its
final name only once it is complete (``os.replace``, atomic on POSIX and Windows), so an
interrupted or failed write never leaves a truncated file that looks valid.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import stat
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OutputError

__all__ = [
    "atomic_path",
    "atomic_open",
    "check_output",
    "check_input",
    "write_text",
    "write_bytes",
    "write_json",
    "write_columns",
    "read_user_text",
    "read_toml_table",
    "same_file",
    "json_safe",
]


# --------------------------------------------------------------------------- checks
def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether two paths name the same file (existing: same inode; else same resolved path)."""
    a, b = Path(a), Path(b)
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _nearest_existing(p: Path) -> Path:
    q = p
    while not q.exists() and q != q.parent:
        q = q.parent
    return q


def check_input(path: str | Path, error: type[Exception], missing: str = "no such file") -> Path:
    """``path`` as a Path if it is a readable regular file, else ``error`` naming it.

    A folder is reported as a folder, not as a missing file.
    """
    p = Path(path)
    if p.is_dir():
        raise error(f"{p}: is a directory, not a file")
    if not p.exists():
        raise error(f"{p}: {missing}")
    if not p.is_file():
        raise error(f"{p}: is not a regular file")
    if not os.access(p, os.R_OK):
        raise error(f"{p}: cannot be read (permission denied)")
    return p


def check_output(
    path: str | Path, kind: str = "file", inputs: Iterable[str | Path] = (), what: str = "--out"
) -> Path:
    """Check an output path before any work is done; return it as a Path.

    Parameters
    ----------
    path : path
        Where a result will be written.
    kind : {"file", "dir"}
        A file to (over)write, or a folder to hold a run's files.
    inputs : iterable of path
        The files the command reads; the output may not be one of them.
    what : str
        How the user named the path, for the message (``"--out"``).

    Raises
    ------
    OutputError
        One line naming the path and what is wrong: a directory where a file is expected (or a
        file where a folder is), a device or other non-regular file such as /dev/null, the same
        file as an input, a parent that is a file, or a place that is not writable.
    """
    if kind not in ("file", "dir"):
        raise ValueError(f"kind must be 'file' or 'dir', got {kind!r}")
    p = Path(path)
    if str(path) == "":
        raise OutputError(f"{what}: empty path")
    for src in inputs:
        if src is not None and same_file(p, src):
            raise OutputError(f"{what} {p}: is the input file {src}; write the result elsewhere")
    if p.exists() or p.is_symlink():
        try:
            mode = p.stat().st_mode
        except OSError as exc:
            raise OutputError(f"{what} {p}: cannot be used ({exc.strerror})") from None
        if kind == "file":
            if stat.S_ISDIR(mode):
                raise OutputError(f"{what} {p}: is a directory; give a file name")
            if not stat.S_ISREG(mode):
                raise OutputError(
                    f"{what} {p}: is not a regular file (a device such as /dev/null "
                    "or a pipe); give a file name"
                )
        else:
            if stat.S_ISREG(mode):
                raise OutputError(f"{what} {p}: is an existing file; give a folder")
            if not stat.S_ISDIR(mode):
                raise OutputError(
                    f"{what} {p}: is not a folder (a device such as /dev/null or a pipe); give a folder"
                )
        folder = p.parent if kind == "file" else p
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputError(f"{what} {p}: folder {folder} is not writable")
        return p
    base = _nearest_existing(p.parent if p.parent != p else p)
    if not base.is_dir():
        raise OutputError(f"{what} {p}: {base} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {p}: folder {base} is not writable")
    return p


# --------------------------------------------------------------------------- atomic writes
def _mkdir(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{folder}: exists and is not a folder") from None
    except OSError as exc:
        raise OutputError(f"{folder}: cannot create the folder ({exc.strerror})") from None


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path``, renamed onto it when the block ends without error.

    The temporary name keeps the suffix (so ``fig.savefig(tmp)`` picks the format). On an
    exception the temporary file is removed and ``path`` is left as it was.

    Examples
    --------
    >>> with atomic_path(out / "cabin.png") as tmp:   # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a directory; cannot write a file there")
    if path.exists() and not path.is_file():
        raise OutputError(f"{path}: is not a regular file (a device such as /dev/null?)")
    _mkdir(path.parent)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        yield tmp
        if not tmp.exists():
            raise OutputError(f"{path}: nothing was written")
        os.replace(tmp, path)
    except OSError as exc:
        _unlink(tmp)
        raise OutputError(f"{path}: cannot be written ({exc.strerror or exc})") from None
    except BaseException:
        _unlink(tmp)
        raise


def _unlink(p: Path) -> None:
    try:
        p.unlink()
    except OSError:
        pass


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", encoding: str | None = "utf-8"):
    """Open a temporary file beside ``path`` for writing; renamed onto ``path`` on success."""
    if "b" in mode:
        encoding = None
    with atomic_path(path) as tmp:
        with open(tmp, mode, encoding=encoding, newline=None if encoding else None) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    with atomic_open(path, "w") as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


#: rows formatted per block by :func:`write_columns` (bounds its memory, whatever the length)
BLOCK_ROWS = 1 << 13


def write_columns(
    path: str | Path, columns: Mapping[str, np.ndarray], fmt: str = "%.10g", block_rows: int = BLOCK_ROWS
) -> Path:
    """Write equal-length named columns as CSV with a header row (atomically, streamed).

    Rows are formatted and written ``block_rows`` at a time, so the memory used is that of one
    block, not of the whole table (a 10-hour run's ``platform.csv`` is about 1 GB of text).
    Text columns (numpy dtype object or str, e.g. ``platform.csv``'s ``safety``) go last, as
    they are; their cells must not contain a comma, a quote or a line break.

    Raises
    ------
    ValueError
        Columns of different lengths, or a text cell with a comma, quote or line break (then
        nothing is written).
    """
    path = Path(path)
    names = list(columns)
    arrays = {k: np.asarray(columns[k]).reshape(-1) for k in names}
    text = [k for k in names if arrays[k].dtype.kind in "OUS"]
    nums = [k for k in names if k not in text]
    lengths = {arrays[k].shape[0] for k in names}
    if len(lengths) > 1:
        raise ValueError(f"columns of {path} have different lengths {sorted(lengths)}")
    n = lengths.pop() if lengths else 0
    step = max(1, int(block_rows))
    row = ",".join([fmt] * len(nums) + ["%s"] * len(text)) + "\n"  # numpy.savetxt's row format
    with atomic_open(path, "w") as fh:
        fh.write(",".join(nums + text) + "\n")
        for i in range(0, n, step):
            j = min(n, i + step)
            cols = [np.asarray(arrays[k][i:j], float).tolist() for k in nums]
            if text:
                cells = [[str(x) for x in arrays[k][i:j]] for k in text]
                if any(("," in c or '"' in c or "\n" in c or "\r" in c) for col in cells for c in col):
                    raise ValueError(f"text columns {text} of {path} contain a comma, quote or line break")
                cols += cells
            fh.write("".join([row % r for r in zip(*cols)]))
    return path


def json_safe(v):
    """``v`` with numpy scalars/arrays as Python values and NaN/inf as None (JSON null)."""
    if isinstance(v, Mapping):
        return {str(k): json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, np.ndarray):
        return json_safe(v.tolist())
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, Path):
        return str(v)
    return v


def write_json(path: str | Path, obj) -> Path:
    """Write ``obj`` as indented JSON (atomically); NaN and infinity become null."""
    return write_text(path, json.dumps(json_safe(obj), indent=2) + "\n")


# --------------------------------------------------------------------------- user files
def read_user_text(
    path: str | Path, error: type[Exception], missing: str = "no such file", encoding: str = "utf-8-sig"
) -> str:
    """The text of a user's file, or ``error`` with a one-line message naming the file.

    Parameters
    ----------
    path : path
    error : exception class
        The :mod:`washout.errors` class to raise (TraceError, ConfigError, ...).
    missing : str
        Message for a file that does not exist ("no such scenario file").
    encoding : str
        Text encoding (the default drops a byte-order mark).
    """
    path = check_input(path, error, missing)
    try:
        return path.read_text(encoding=encoding)
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot be read ({exc})") from None


def read_config(path: str | Path, table: str, what: str, parse: Callable[[dict], Any]) -> Any:
    """A configuration object from a TOML file's ``[table]``: ``parse(keys)``, every error of
    the file or of its values as one line that starts with the file's name.

    Parameters
    ----------
    path, table, what
        As :func:`read_toml_table`.
    parse : callable
        Makes the configuration from the table's keys (e.g. ``OWFConfig.from_dict``); raises
        :class:`washout.errors.ConfigError` on a bad value.
    """
    from ..errors import ConfigError

    path = Path(path)
    data = read_toml_table(path, table, what)
    try:
        return parse(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def read_toml_table(path: str | Path, table: str, what: str) -> dict:
    """Read a TOML file holding one ``[table]`` (or the same keys at top level).

    Parameters
    ----------
    path : path
        The file.
    table : str
        The table name ("optimal", "tune", ...); any other top-level table beside it is an error.
    what : str
        What the file is, for messages ("OWF weights file").

    Raises
    ------
    ConfigError
        Naming the file: missing, unreadable, not TOML, or with unknown tables.
    """
    import tomllib

    from ..errors import ConfigError

    path = Path(path)
    text = read_user_text(path, ConfigError, f"no such {what}")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not a readable TOML file ({exc})") from None
    if table in data:
        extra = set(data) - {table}
        if extra:
            raise ConfigError(f"{path}: unknown table(s) {sorted(extra)} beside [{table}]")
        data = data[table]
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: [{table}] must be a table")
    return data
