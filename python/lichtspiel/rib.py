"""Reading, checking and converting RIB files.

The work is done by the Rust reader (``crates/rib``), which streams: a file of
any size is read in constant memory, with the GIL released.

Examples
--------
>>> from lichtspiel import rib
>>> reqs, errors = rib.parse(b'WorldBegin Sphere 1 -1 1 360 "constant color Cs" [1 0 0] WorldEnd')
>>> [r.name for r in reqs]
['WorldBegin', 'Sphere', 'WorldEnd']
>>> reqs[1].args
[1.0, -1.0, 1.0, 360.0]
>>> reqs[1].params["constant color Cs"].tolist()
[1.0, 0.0, 0.0]
>>> errors
[]
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from lichtspiel import _core

__all__ = ["CheckResult", "Request", "cat", "check", "parse", "request_names"]

Progress = Callable[[int, int], None]


class Request(NamedTuple):
    """One request as read from RIB.

    Attributes
    ----------
    name
        The RIB name (``"Sphere"``); ``"ArchiveRecord"`` for ``##`` comments.
    args
        Positional arguments in RIB order: ``int``, ``float``, ``str``,
        numpy arrays (float32 / int32) and lists of strings.
    params
        The parameter list: token (bare name, or inline declaration and
        name) to value (a numpy array, or a list of strings).
    """

    name: str
    args: list[Any]
    params: dict[str, Any]


@dataclass(frozen=True)
class CheckResult:
    """What reading a RIB file found.

    Attributes
    ----------
    path
        The file read.
    requests
        Number of requests read (or written, for `cat`) without error.
    errors
        The error messages, ``file:line:col: error: ...``; at most
        ``max_errors`` of them.
    error_count
        The number of errors, including those not kept in `errors`.
    """

    path: str
    requests: int
    errors: list[str] = field(default_factory=list)
    error_count: int = 0

    @property
    def ok(self) -> bool:
        """Whether the file had no errors."""
        return self.error_count == 0


def check(
    path: str | os.PathLike[str], progress: Progress | None = None, max_errors: int = 1000
) -> CheckResult:
    """Read a RIB file (ASCII, binary or gzip) and report every error.

    Parameters
    ----------
    path
        The file.
    progress
        Called now and then as ``progress(bytes_read, file_size)``.
    max_errors
        How many error messages to keep (all are counted).
    """
    p = os.fspath(path)
    n, errors, count = _core.check_file(p, progress, max_errors)
    return CheckResult(p, n, errors, count)


def cat(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    *,
    binary: bool = False,
    gzip: bool = False,
    progress: Progress | None = None,
    max_errors: int = 1000,
) -> CheckResult:
    """Rewrite a RIB file in normal form, like ``catrib``.

    The output is ASCII indented by block, or the binary encoding, optionally
    gzip-compressed. It is written to a temporary file and renamed, so a
    failure never leaves half a file; ``dst="-"`` writes to standard output.
    Requests with errors are left out and reported.
    """
    s, d = os.fspath(src), os.fspath(dst)
    n, errors, count = _core.cat_file(s, d, binary, gzip, progress, max_errors)
    return CheckResult(s, n, errors, count)


def parse(source: str | os.PathLike[str] | bytes) -> tuple[list[Request], list[str]]:
    """Read a whole RIB file (a path) or RIB bytes into Python.

    Returns the requests and the error messages. Meant for inspection and
    tests; large files are better streamed by `check` or the renderer.
    """
    if isinstance(source, bytes):
        raw, errors = _core.parse_bytes(source)
    else:
        raw, errors = _core.parse_file(os.fspath(source))
    return [Request(*r) for r in raw], errors


def request_names() -> list[str]:
    """Every request of the RIB binding that lichtspiel reads and writes."""
    return [name for name, _ in _core.request_table()]
