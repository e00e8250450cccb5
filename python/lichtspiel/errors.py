"""Exceptions raised by lichtspiel.

Every error lichtspiel raises on purpose derives from `LichtspielError`, so a
caller can catch them all at once; I/O problems stay `OSError`.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from lichtspiel._core import LichtspielError, RibError, ShaderError

__all__ = ["GeomError", "LichtspielError", "RibError", "ShaderError", "SnapshotError"]


class SnapshotError(LichtspielError):
    """A snapshot file that cannot be read as what it claims to be.

    The message names the file, the block (or dataset, column, line) and
    what was expected against what was found, e.g.
    ``snap.dat: block POS: expected 720000 bytes, found 719996``.
    The parts are kept as attributes for callers that format their own.
    """

    def __init__(self, path: str, block: str, expected: str, found: str) -> None:
        self.path = path
        self.block = block
        self.expected = expected
        self.found = found
        super().__init__(f"{path}: {block}: expected {expected}, found {found}")


class GeomError(LichtspielError, ValueError):
    """Bad input to the geometry toolkit (`lichtspiel.geom`).

    Raised for grids, clouds, meshes and point-cloud files that cannot be
    used: wrong shapes or dtypes, NaN or infinite values, empty or
    degenerate clouds, malformed files. The message says what was expected
    and what was found. It is also a `ValueError`, so code written against
    the plain-numpy convention keeps working.
    """


@contextmanager
def native_geom_errors() -> Iterator[None]:
    """Re-raise the native geometry kernels' `ValueError` as `GeomError`."""
    try:
        yield
    except GeomError:
        raise
    except ValueError as e:
        raise GeomError(str(e)) from None
