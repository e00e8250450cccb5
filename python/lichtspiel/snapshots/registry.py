"""Snapshot formats: registration, detection from file contents, loading.

Each format module registers one `SnapshotFormat` (a name, an
``identify(head, path)`` test on the file's first bytes, a reader, and the
usual suffixes). Detection asks every format; the suffix only breaks ties,
so a Gadget file called ``snap.txt`` is still read as Gadget.
"""

from __future__ import annotations

import glob
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from lichtspiel.errors import SnapshotError
from lichtspiel.snapshots.model import Family, Snapshot, UnitSystem

__all__ = [
    "ReadOptions",
    "SnapshotFormat",
    "detect_format",
    "formats",
    "load_run",
    "read_snapshot",
    "read_snapshots",
    "register_format",
]

#: Bytes handed to ``identify``: enough for every signature we test
#: (HDF5 may sit behind a user block of 512, 1024 or 2048 bytes).
HEAD_BYTES = 4096


@dataclass(frozen=True)
class ReadOptions:
    """What a reader may need beyond the file.

    Attributes
    ----------
    units
        Code units to attach where the file records none (Gadget binary,
        text, NPY); ``None`` means `GADGET_UNITS`.
    family
        Family of particles whose file gives none (text, NPY, headerless
        HDF5); ``None`` means `Family.STARS`.
    columns
        Column names for text files without a header line.
    """

    units: UnitSystem | None = None
    family: Family | None = None
    columns: Sequence[str] | None = None


Reader = Callable[[Path, ReadOptions], list[Snapshot]]


@dataclass(frozen=True)
class SnapshotFormat:
    """One registered format.

    Attributes
    ----------
    name
        Short name users pass as ``format=`` (``"gadget"``, ``"hdf5"``, ...).
    identify
        ``identify(head, path)``: whether the file starting with ``head``
        is (or claims to be) in this format. Must not raise.
    read
        ``read(path, options)``: the snapshots in the file (usually one;
        a text file with a time column may hold several).
    suffixes
        Usual file suffixes, used only to break ties between formats.
    pieces
        ``pieces(path)``: every file of the snapshot ``path`` belongs to
        (multi-file Gadget), so a run does not read a piece twice.
    """

    name: str
    identify: Callable[[bytes, Path], bool]
    read: Reader
    suffixes: tuple[str, ...] = ()
    pieces: Callable[[Path], list[Path]] = field(default=lambda p: [p])


_FORMATS: dict[str, SnapshotFormat] = {}


def register_format(fmt: SnapshotFormat) -> SnapshotFormat:
    """Adds (or replaces) a format; returns it."""
    _FORMATS[fmt.name] = fmt
    return fmt


def formats() -> dict[str, SnapshotFormat]:
    """The registered formats by name."""
    return dict(_FORMATS)


_PIECE = re.compile(r"^(?P<base>.+)\.(?P<index>\d+)(?P<suffix>\.hdf5|\.h5)?$")


def resolve(path: str | os.PathLike[str]) -> Path:
    """The file to open for ``path``: ``snap_000`` names ``snap_000.0`` (or
    ``snap_000.0.hdf5``) when only the pieces of a multi-file snapshot exist."""
    p = Path(path)
    if not p.exists():
        for cand in (p.with_name(p.name + ".0"), p.with_name(p.name + ".0.hdf5")):
            if cand.exists():
                return cand
    return p


def piece_set(path: Path, num_files: int) -> list[Path]:
    """The ``num_files`` sibling pieces ``base.0 .. base.(n-1)`` of ``path``."""
    m = _PIECE.match(path.name)
    if num_files <= 1 or m is None:
        return [path]
    suffix = m.group("suffix") or ""
    return [path.with_name(f"{m.group('base')}.{i}{suffix}") for i in range(num_files)]


def _head(path: Path) -> bytes:
    with open(path, "rb") as f:
        return f.read(HEAD_BYTES)


def detect_format(path: str | os.PathLike[str]) -> SnapshotFormat:
    """The format of the file at ``path``, from its contents.

    Raises `SnapshotError` when no format recognises the file, or several
    do and the suffix does not pick one.
    """
    p = resolve(path)
    head = _head(p)
    hits = [f for f in _FORMATS.values() if f.identify(head, p)]
    if len(hits) > 1:
        by_suffix = [f for f in hits if p.suffix.lower() in f.suffixes]
        hits = by_suffix if len(by_suffix) == 1 else hits
    if len(hits) == 1:
        return hits[0]
    if not hits:
        raise SnapshotError(
            str(p),
            "file signature",
            "a snapshot format (" + ", ".join(_FORMATS) + ")",
            f"first bytes {head[:8].hex(' ')}" if head else "an empty file",
        )
    raise SnapshotError(
        str(p),
        "file signature",
        "one format",
        "several: " + ", ".join(f.name for f in hits) + " (pass format=)",
    )


def _format(name: str) -> SnapshotFormat:
    try:
        return _FORMATS[name]
    except KeyError:
        raise ValueError(
            f"unknown snapshot format {name!r}; known: {', '.join(_FORMATS)}"
        ) from None


def read_snapshots(
    path: str | os.PathLike[str], format: str | None = None, options: ReadOptions | None = None
) -> list[Snapshot]:
    """Every snapshot in one file (or one multi-file Gadget set)."""
    p = resolve(path)
    fmt = _format(format) if format is not None else detect_format(p)
    return fmt.read(p, options or ReadOptions())


def read_snapshot(
    path: str | os.PathLike[str], format: str | None = None, options: ReadOptions | None = None
) -> Snapshot:
    """The one snapshot in ``path``, format detected from the contents.

    Examples
    --------
    >>> from lichtspiel.snapshots import read_snapshot  # doctest: +SKIP
    >>> snap = read_snapshot("galaxy_littleendian.dat")  # doctest: +SKIP
    >>> snap.counts  # doctest: +SKIP
    (0, 40000, 20000, 0, 0, 0)
    """
    snaps = read_snapshots(path, format, options)
    if len(snaps) != 1:
        raise SnapshotError(
            str(path), "time column", "one snapshot", f"{len(snaps)} snapshots (use load_run)"
        )
    return snaps[0]


def _natural_key(p: Path) -> list[object]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(p))]


def _candidates(spec: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> list[Path]:
    if isinstance(spec, (str, os.PathLike)):
        s = os.fspath(spec)
        if os.path.isdir(s):
            return [
                Path(s, n)
                for n in os.listdir(s)
                if not n.startswith(".") and os.path.isfile(os.path.join(s, n))
            ]
        if glob.has_magic(s):
            return [Path(n) for n in glob.glob(s) if os.path.isfile(n)]
        return [resolve(s)]
    return [Path(x) for x in spec]


def load_run(
    spec: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    format: str | None = None,
    options: ReadOptions | None = None,
) -> list[Snapshot]:
    """All snapshots of a run, sorted by time.

    ``spec`` is a directory, a glob pattern, one file or a list of files.
    In a directory or glob, files no format recognises are skipped (a run
    folder may hold logs and parameter files); named files must be readable.
    The pieces of a multi-file Gadget snapshot are read once, as one
    snapshot. When no snapshot records a time (plain text, NPY), their
    order is the natural order of the file names and times are 0, 1, 2, ...
    """
    paths = sorted(set(_candidates(spec)), key=_natural_key)
    explicit = not (
        isinstance(spec, (str, os.PathLike))
        and (os.path.isdir(os.fspath(spec)) or glob.has_magic(os.fspath(spec)))
    )
    seen: set[Path] = set()
    snaps: list[Snapshot] = []
    for p in paths:
        if p in seen:
            continue
        if format is not None:
            fmt = _format(format)
        else:
            try:
                fmt = detect_format(p)
            except SnapshotError:
                if explicit:
                    raise
                continue
        pieces = fmt.pieces(p)
        seen.update(pieces)
        snaps.extend(fmt.read(pieces[0], options or ReadOptions()))
    if not snaps:
        raise SnapshotError(
            os.fspath(spec) if isinstance(spec, (str, os.PathLike)) else "<file list>",
            "run",
            "at least one snapshot file",
            "none",
        )
    if all(not s.meta.get("time_from_file", True) for s in snaps):
        snaps = [replace(s, time=i * s.units.time) for i, s in enumerate(snaps)]
    # A stable sort keeps file order among equal times.
    return sorted(snaps, key=lambda s: float(s.time.si.value))
