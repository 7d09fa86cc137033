"""washout's one I/O layer: every file the library or the command line reads or writes goes here.

The library's functions take and return data; the command line turns paths into data through
this package. Stages never open files.

Writing results (``washout.io.files``, ``washout.io.runfolder``)
-----------------------------------------------------------------
Check every output path *before any work*, so a bad ``--out`` costs nothing and leaves nothing:

``check_output(path, kind="file"|"dir", inputs=(...), what="--out") -> Path``
    Raises :class:`~washout.errors.OutputError` (exit 2, one line) when the path is a directory
    where a file is expected, an existing file where a folder is expected, a device or pipe
    (``/dev/null``), the same file as one of ``inputs``, below a parent that is a file, or in a
    folder that is not writable. A missing folder is fine (it is created on writing).

``atomic_path(path)`` (context manager) -> a temporary path beside ``path`` (same suffix),
renamed onto ``path`` only when the block ends without error, removed otherwise:
``with atomic_path(out) as tmp: fig.savefig(tmp)``. ``atomic_open(path, mode)`` is the same for
an open file. ``write_text``, ``write_bytes``, ``write_json`` (NaN/inf -> null) and
``write_columns`` (CSV with a header row) all write atomically.

``RunFolder(path, inputs=(...), command="run", info=None, what="--out")``: a command's output
folder. Constructing it runs ``check_output(path, "dir", inputs)`` and refuses a non-empty folder
that has no ``manifest.json`` (nothing of a user's is deleted) and a folder holding one of the
inputs among the previous run's files. Then::

    folder = RunFolder(args.out, inputs=[args.trace], command="run")   # before the work
    result = ...                                                        # the work
    with folder:                          # removes the files the previous manifest lists
        folder.write_columns("platform.csv", cols)        # atomic, registered
        folder.write_json("metrics.json", metrics)
        with folder.atomic("cabin.png") as tmp:           # for code that writes a path
            fig.savefig(tmp)
        write_columns(folder / "joints.csv", cols)        # folder / name registers the file
    # on success manifest.json says "complete" and lists every file (bytes, SHA-256);
    # an exception leaves "failed" (with the error); during the block it says "writing".

``read_manifest(folder) -> dict | None``. ``folder.file(name)`` registers a name and returns its
final path (the caller must write it atomically, e.g. with ``atomic_path``).

Reading user files (``washout.io.files``, ``washout.io.csv``, ``washout.io.logs``)
----------------------------------------------------------------------------------
``check_input(path, error)`` (a directory is "is a directory", not "no such file"),
``read_user_text(path, error, missing)``, ``read_toml_table(path, table, what)``,
``read_config(path, table, what, parse)`` (the table's keys through ``parse``, errors prefixed
with the file's name).

``read_table(path, columns=None, delimiter=",", comment="", required=(), error=TraceError)``
-> :class:`Table` (``header``, ``columns``, ``data`` (n, k) float64 all finite, ``line(row)``
the 1-based file line of a data row): the fast CSV reader shared by traces and log import
(numpy's C parser for clean files; a per-cell scan only to name the first bad cell).

``read_log(path)`` (in :mod:`washout.io.logs`): ArduPilot dataflash ``.bin`` (pymavlink) and PX4
``.ulg`` (pyulog) as ``{message: {field: array}}``, for :mod:`washout.scenarios.logimport`.
"""

from __future__ import annotations

from ..errors import OutputError
from .csv import Table, missing_columns_message, read_header, read_table, sniff_delimiter
from .files import (
    atomic_open,
    atomic_path,
    check_input,
    check_output,
    json_safe,
    read_config,
    read_toml_table,
    read_user_text,
    same_file,
    write_bytes,
    write_columns,
    write_json,
    write_text,
)
from .runfolder import MANIFEST, RunFolder, read_manifest

__all__ = [
    "OutputError",
    "Table",
    "read_table",
    "read_header",
    "sniff_delimiter",
    "missing_columns_message",
    "atomic_open",
    "atomic_path",
    "check_input",
    "check_output",
    "json_safe",
    "read_config",
    "read_toml_table",
    "read_user_text",
    "same_file",
    "write_bytes",
    "write_columns",
    "write_json",
    "write_text",
    "MANIFEST",
    "RunFolder",
    "read_manifest",
]
