"""Plain-text snapshots: whitespace- or comma-separated columns.

The seeds' "positional data of every star and black hole for each
timestep". A header line (optionally behind ``#``) names the columns;
recognised names are ``x y z``, ``vx vy vz``, ``mass``, ``id``, ``type``
(a Gadget type number or a family name such as ``disk``) and ``time``
(rows with several times make several snapshots); any other name becomes
an extra column. Without a header, 3, 4, 6 or 7 columns mean ``x y z``,
``x y z mass``, ``x y z vx vy vz`` and ``x y z vx vy vz mass``. A comment
``# time = 1.5`` (or ``box = 100``) gives the time (box size).
"""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import astropy.units as u  # type: ignore[import-untyped]
import numpy as np

from lichtspiel.errors import SnapshotError
from lichtspiel.snapshots.model import GADGET_UNITS, Family, Snapshot
from lichtspiel.snapshots.registry import ReadOptions, SnapshotFormat, register_format

__all__ = ["canonical_name", "read_text", "snapshot_from_columns", "write_text"]

_ALIASES = {
    "x": ("x", "pos_x", "px", "posx", "x_pos"),
    "y": ("y", "pos_y", "py", "posy", "y_pos"),
    "z": ("z", "pos_z", "pz", "posz", "z_pos"),
    "vx": ("vx", "vel_x", "velx", "v_x"),
    "vy": ("vy", "vel_y", "vely", "v_y"),
    "vz": ("vz", "vel_z", "velz", "v_z"),
    "mass": ("mass", "m", "masses"),
    "id": ("id", "ids", "pid", "particleid", "particleids"),
    "type": ("type", "family", "ptype", "parttype", "kind"),
    "time": ("time", "t"),
}
_CANON = {alias: key for key, names in _ALIASES.items() for alias in names}
_POSITIONAL = {
    3: ["x", "y", "z"],
    4: ["x", "y", "z", "mass"],
    6: ["x", "y", "z", "vx", "vy", "vz"],
    7: ["x", "y", "z", "vx", "vy", "vz", "mass"],
}
_META = re.compile(r"^#\s*(time|t|box|box_?size)\s*[=:]\s*([-+0-9.eE]+)\s*$", re.IGNORECASE)
_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(nan|inf)$", re.IGNORECASE)


def canonical_name(name: str) -> str:
    """The standard name (``x``, ``vx``, ``mass``, ``id``, ``type``, ``time``)
    for a column name, or the name itself when it is none of those."""
    return _CANON.get(name.strip().lower(), name.strip())


def _split(line: str, comma: bool) -> list[str]:
    return [t.strip() for t in line.split(",")] if comma else line.split()


def _identify(head: bytes, path: Path) -> bool:
    if b"\x00" in head:
        return False
    try:
        text = head.decode("utf-8", errors="strict" if len(head) < 4096 else "ignore")
    except UnicodeDecodeError:
        return False
    lines = [ln for ln in text.splitlines()[: -1 if len(head) >= 4096 else None] if ln.strip()]
    data = [ln for ln in lines if not ln.lstrip().startswith("#")]
    if not data:
        return False
    comma = "," in data[0]
    first = _split(data[0], comma)
    numeric = [bool(_NUMBER.match(t)) for t in first]
    if not any(numeric) and len(data) > 1:  # a header line, then the first row
        row = _split(data[1], comma)
    elif not all(numeric) and sum(numeric) < 3:
        return False
    else:
        row = first
        comments = [ln.lstrip()[1:] for ln in lines if ln.lstrip().startswith("#")]
        first = _split(comments[-1].strip(), comma) if comments else row
        first = first if len(first) == len(row) else row
    if sum(bool(_NUMBER.match(t)) for t in row) < 3:
        return False
    if not all(_NUMBER.match(t) or _is_family(t) for t in row):
        return False
    # The header must name as many columns as the first row has: this
    # tells a table from e.g. an OFF or PCD file.
    return len(first) == len(row)


def _is_family(token: str) -> bool:
    try:
        Family.parse(token)
    except ValueError:
        return False
    return True


def _parse_header(path: Path) -> tuple[list[str] | None, int, dict[str, float], bool]:
    """Column names (or None), lines to skip, ``# key = value`` metadata, comma."""
    names: list[str] | None = None
    meta: dict[str, float] = {}
    skip = 0
    last_comment: list[str] | None = None
    with open(path, encoding="utf-8") as f:
        for line in f:
            s = line.strip()
            if not s:
                skip += 1
                continue
            if s.startswith("#"):
                m = _META.match(s)
                if m:
                    key = "time" if m.group(1).lower() in ("time", "t") else "box"
                    meta[key] = float(m.group(2))
                else:
                    last_comment = s.lstrip("#").strip().replace(",", " ").split()
                skip += 1
                continue
            comma = "," in s
            toks = _split(s, comma)
            if not all(_NUMBER.match(t) for t in toks) and not any(_NUMBER.match(t) for t in toks):
                names = toks
                skip += 1
            elif last_comment is not None and len(last_comment) == len(toks):
                names = last_comment
            return names, skip, meta, comma
    return names, skip, meta, False


def read_text(path: str | os.PathLike[str], options: ReadOptions | None = None) -> list[Snapshot]:
    """Reads a text/CSV snapshot file; several snapshots if it has a time
    column with several values (sorted by time).

    Raises `SnapshotError` naming the file, line and column for a value
    that is not a number, a row with the wrong number of columns, a missing
    ``x``/``y``/``z``, or an unknown family name.
    """
    options = options or ReadOptions()
    p = Path(path)
    names, skip, meta, comma = _parse_header(p)
    if options.columns is not None:
        names = list(options.columns)
    rows: list[list[str]] = []
    linenos: list[int] = []
    with open(p, encoding="utf-8") as f:
        for i, line in enumerate(f, start=1):
            if i <= skip:
                continue
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            toks = _split(s, comma)
            if rows and len(toks) != len(rows[0]):
                raise SnapshotError(str(p), f"line {i}", f"{len(rows[0])} columns", f"{len(toks)}")
            rows.append(toks)
            linenos.append(i)
    width = len(rows[0]) if rows else len(names or [])
    if names is None:
        if width not in _POSITIONAL:
            raise SnapshotError(
                str(p),
                "header line",
                "column names (a header line) for a table that is not x y z [vx vy vz] [mass]",
                f"{width} unnamed columns",
            )
        names = _POSITIONAL[width]
    if len(names) != width:
        raise SnapshotError(
            str(p), "header line", f"{width} column names", f"{len(names)}: {' '.join(names)}"
        )
    table = np.array(rows, dtype=str).reshape(len(rows), width)
    columns: dict[str, np.ndarray] = {}
    for j, name in enumerate(names):
        key = canonical_name(name)
        if key in columns:
            raise SnapshotError(str(p), f"column {name!r}", "unique column names", f"{key!r} twice")
        if key == "type":
            columns[key] = table[:, j]
            continue
        try:
            columns[key] = table[:, j].astype(np.float64)
        except ValueError:
            bad = next(i for i, t in enumerate(table[:, j]) if not _NUMBER.match(t))
            raise SnapshotError(
                str(p),
                f"line {linenos[bad]}, column {name!r}",
                "a number",
                repr(str(table[bad, j])),
            ) from None
    return snapshot_from_columns(
        columns, str(p), options, meta.get("time"), meta.get("box"), lines=linenos
    )


def _family(values: np.ndarray, source: str, lines: Sequence[int] | None) -> np.ndarray:
    if values.dtype.kind in "iuf":
        v = np.asarray(values)
        bad = np.flatnonzero((v != np.round(v)) | (v < 0) | (v > 5))
        if bad.size:
            where = f"line {lines[bad[0]]}, column 'type'" if lines else "column 'type'"
            raise SnapshotError(source, where, "a Gadget type 0..5", repr(v[bad[0]].item()))
        return v.astype(np.uint8)
    uniq, inverse = np.unique(values, return_inverse=True)
    codes = np.empty(len(uniq), np.uint8)
    for k, name in enumerate(uniq):
        try:
            codes[k] = Family.parse(str(name))
        except ValueError:
            i = int(np.flatnonzero(inverse == k)[0])
            where = f"line {lines[i]}, column 'type'" if lines else "column 'type'"
            raise SnapshotError(
                source,
                where,
                "a family (gas, halo, disk, bulge, stars, bh) or 0..5",
                repr(str(name)),
            ) from None
    return codes[inverse]


def snapshot_from_columns(
    columns: Mapping[str, np.ndarray],
    source: str,
    options: ReadOptions,
    time: float | None = None,
    box: float | None = None,
    lines: Sequence[int] | None = None,
) -> list[Snapshot]:
    """Snapshots from named 1-D columns (standard names: see `canonical_name`).

    Shared by the text and NPY readers. A ``time`` column splits the rows
    into one snapshot per distinct time.
    """
    cols = dict(columns)
    missing = [k for k in ("x", "y", "z") if k not in cols]
    if missing:
        raise SnapshotError(
            source,
            "columns",
            "x, y and z",
            f"no {', '.join(missing)} among: {', '.join(cols) or 'none'}",
        )
    n = len(cols["x"])
    units = options.units or GADGET_UNITS
    fam = (
        _family(cols["type"], source, lines)
        if "type" in cols
        else np.full(
            n, int(options.family if options.family is not None else Family.STARS), np.uint8
        )
    )
    times = cols.get("time")
    groups: list[tuple[float | None, np.ndarray]]
    if times is not None:
        uniq = np.unique(times)
        groups = [(float(t), np.flatnonzero(times == t)) for t in uniq]
    else:
        groups = [(time, np.arange(n))]
    standard = {"x", "y", "z", "vx", "vy", "vz", "mass", "id", "type", "time"}
    has_vel = all(k in cols for k in ("vx", "vy", "vz"))
    out = []
    for t, rows in groups:
        pos = np.stack([cols["x"][rows], cols["y"][rows], cols["z"][rows]], axis=1)
        vel = (
            np.stack([cols["vx"][rows], cols["vy"][rows], cols["vz"][rows]], axis=1)
            if has_vel
            else None
        )
        if "id" in cols:
            idv = cols["id"][rows]
            if (idv < 0).any() or (idv != np.round(idv)).any():
                raise SnapshotError(
                    source,
                    "column 'id'",
                    "non-negative integers",
                    repr(idv[(idv < 0) | (idv != np.round(idv))][0].item()),
                )
            ids = idv.astype(np.uint64)
            if len(np.unique(ids)) != len(ids):
                raise SnapshotError(
                    source, "column 'id'", "unique IDs within a snapshot", "repeated IDs"
                )
        else:
            ids = np.arange(len(rows), dtype=np.uint64)
        extra = {k: v[rows] for k, v in cols.items() if k not in standard}
        out.append(
            Snapshot(
                positions=u.Quantity(pos, units.length, copy=False),
                velocities=None if vel is None else u.Quantity(vel, units.velocity, copy=False),
                masses=u.Quantity(cols["mass"][rows], units.mass, copy=False)
                if "mass" in cols
                else None,
                ids=ids,
                family=fam[rows],
                time=u.Quantity(t or 0.0, units.time),
                units=units,
                box_size=None if box is None else u.Quantity(np.full(3, box), units.length),
                periodic=box is not None,
                columns=extra,
                source=source,
                meta=dict(
                    format="text",
                    units="assumed" if options.units is None else "given",
                    ids="file" if "id" in cols else "generated",
                    time_from_file=t is not None,
                ),
            )
        )
    return out


def write_text(path: str | os.PathLike[str], snap: Snapshot, comma: bool = False) -> Path:
    """Writes ``snap`` as a text table that `read_text` reads back: a
    ``# time = ...`` line, a header, then ``x y z [vx vy vz] [mass] id type``
    and any 1-D extra columns, in the snapshot's code units."""
    from lichtspiel.snapshots.gadget import time_value

    un = snap.units
    cols: list[tuple[str, Any]] = []
    pos = snap.positions.to_value(un.length)
    cols += [("x", pos[:, 0]), ("y", pos[:, 1]), ("z", pos[:, 2])]
    if snap.velocities is not None:
        vel = snap.velocities.to_value(un.velocity)
        cols += [("vx", vel[:, 0]), ("vy", vel[:, 1]), ("vz", vel[:, 2])]
    if snap.masses is not None:
        cols.append(("mass", snap.masses.to_value(un.mass)))
    cols += [("id", snap.ids), ("type", snap.family)]
    for k, v in snap.columns.items():
        arr = np.asarray(v.value if isinstance(v, u.Quantity) else v)
        if arr.ndim == 1:
            cols.append((k, arr))
    sep = "," if comma else " "
    out = Path(path)
    with open(out, "w", encoding="utf-8") as f:
        f.write(f"# time = {time_value(snap)!r}\n")
        if snap.box_size is not None and snap.periodic:
            f.write(f"# box = {float(snap.box_size.to_value(un.length).max())!r}\n")
        f.write(sep.join(k for k, _ in cols) + "\n")
        fmt = sep.join("%d" if np.asarray(v).dtype.kind in "iu" else "%.17g" for _, v in cols)
        np.savetxt(f, np.column_stack([np.asarray(v, dtype=np.float64) for _, v in cols]), fmt=fmt)
    return out


def _read(path: Path, options: ReadOptions) -> list[Snapshot]:
    return read_text(path, options)


register_format(
    SnapshotFormat(
        name="text",
        identify=_identify,
        read=_read,
        suffixes=(".txt", ".csv", ".dat", ".tsv", ".asc"),
    )
)
