"""NPY and NPZ snapshots.

NPY: a structured array whose field names are column names (``x y z``,
``vx``..., ``mass``, ``id``, ``type``; or 3-vector fields ``pos`` /
``vel``), or a plain ``(N, k)`` float array read like a text table without
header (k = 3, 4, 6 or 7). NPZ: arrays named ``positions`` (or ``pos``,
``Coordinates``), ``velocities``, ``masses``, ``ids``, ``family``, scalars
``time``, ``box_size``, ``periodic``, ``units`` (three unit strings, as
`write_npz` stores them); other arrays with one row per particle become
columns.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path
from typing import Any

import astropy.units as u  # type: ignore[import-untyped]
import numpy as np

from lichtspiel.errors import SnapshotError
from lichtspiel.snapshots.model import GADGET_UNITS, Family, Snapshot, UnitSystem
from lichtspiel.snapshots.registry import ReadOptions, SnapshotFormat, register_format
from lichtspiel.snapshots.text import _POSITIONAL, canonical_name, snapshot_from_columns

__all__ = ["read_npy", "read_npz", "write_npz"]

_NPY = b"\x93NUMPY"
_ZIP = b"PK\x03\x04"
_VEC = {"pos": "x", "positions": "x", "coordinates": "x", "vel": "vx", "velocities": "vx"}
_KEYS = {
    "positions": ("positions", "pos", "Coordinates", "coordinates", "x"),
    "velocities": ("velocities", "vel", "Velocities"),
    "masses": ("masses", "mass", "Masses"),
    "ids": ("ids", "id", "ParticleIDs"),
    "family": ("family", "type", "types", "ptype"),
}


def _identify(head: bytes, path: Path) -> bool:
    if head.startswith(_NPY):
        return True
    if head.startswith(_ZIP):
        # An NPZ is a zip of .npy members: the first local header's name says so.
        name_len = int.from_bytes(head[26:28], "little")
        return head[30 : 30 + name_len].endswith(b".npy")
    return False


def _load(path: Path, what: str) -> Any:
    try:
        return np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        raise SnapshotError(str(path), what, "a readable NumPy file", str(e)) from None


def read_npy(path: str | os.PathLike[str], options: ReadOptions | None = None) -> list[Snapshot]:
    """Reads an ``.npy`` array of particles (see the module doc for layouts)."""
    options = options or ReadOptions()
    p = Path(path)
    arr = _load(p, "NPY header")
    cols: dict[str, np.ndarray] = {}
    if arr.dtype.names:
        for name in arr.dtype.names:
            v = arr[name]
            key = _VEC.get(name.lower())
            if key is not None and v.ndim == 2 and v.shape[1] == 3:
                base = "" if key == "x" else "v"
                for i, c in enumerate("xyz"):
                    cols[base + c] = np.asarray(v[:, i], np.float64)
            else:
                cols[canonical_name(name)] = np.asarray(v)
    else:
        if arr.ndim != 2 or arr.shape[1] not in _POSITIONAL:
            raise SnapshotError(
                str(p),
                "NPY array",
                "a structured array or (N, 3|4|6|7) columns x y z [vx vy vz] [mass]",
                f"shape {arr.shape}",
            )
        for j, name in enumerate(_POSITIONAL[arr.shape[1]]):
            cols[name] = np.asarray(arr[:, j], np.float64)
    snaps = snapshot_from_columns(cols, str(p), options)
    return snaps


def _get(z: Any, key: str) -> np.ndarray | None:
    for k in _KEYS[key]:
        if k in z.files:
            return np.asarray(z[k])
    return None


def read_npz(path: str | os.PathLike[str], options: ReadOptions | None = None) -> Snapshot:
    """Reads an ``.npz`` archive of named particle arrays."""
    options = options or ReadOptions()
    p = Path(path)
    with _load(p, "NPZ archive") as z:
        pos = _get(z, "positions")
        if pos is None or pos.ndim != 2 or pos.shape[1] != 3:
            raise SnapshotError(
                str(p),
                "array 'positions'",
                "an (N, 3) array",
                "none" if pos is None else f"shape {pos.shape}",
            )
        n = len(pos)
        got = {k: _get(z, k) for k in ("velocities", "masses", "ids", "family")}
        for k, v in got.items():
            want = (n, 3) if k == "velocities" else (n,)
            if v is not None and v.shape != want:
                raise SnapshotError(str(p), f"array {k!r}", f"shape {want}", f"shape {v.shape}")
        units = options.units or GADGET_UNITS
        how = "assumed" if options.units is None else "given"
        if "units" in z.files:
            names = [str(s) for s in z["units"]]
            units = UnitSystem(u.Unit(names[0]), u.Unit(names[1]), u.Unit(names[2]))
            how = "file"
        used = {k for names in _KEYS.values() for k in names} | {
            "time",
            "box_size",
            "periodic",
            "units",
            "cosmological",
        }
        columns = {
            k: np.asarray(z[k])
            for k in z.files
            if k not in used and np.ndim(z[k]) >= 1 and len(z[k]) == n
        }
        time = float(z["time"]) if "time" in z.files else 0.0
        box = np.asarray(z["box_size"], np.float64) if "box_size" in z.files else None
        periodic = bool(z["periodic"]) if "periodic" in z.files else box is not None
        cosmo = bool(z["cosmological"]) if "cosmological" in z.files else False
        fam = got["family"]
        fallback = int(options.family if options.family is not None else Family.STARS)
        ids = got["ids"]
        return Snapshot(
            positions=u.Quantity(pos, units.length, copy=False),
            velocities=None
            if got["velocities"] is None
            else u.Quantity(got["velocities"], units.velocity, copy=False),
            masses=None
            if got["masses"] is None
            else u.Quantity(got["masses"], units.mass, copy=False),
            ids=np.arange(n, dtype=np.uint64) if ids is None else ids.astype(np.uint64),
            family=np.full(n, fallback, np.uint8) if fam is None else fam.astype(np.uint8),
            time=u.Quantity(time, u.dimensionless_unscaled if cosmo else units.time),
            units=units,
            box_size=None
            if box is None or not box.any()
            else u.Quantity(np.broadcast_to(box, (3,)).copy(), units.length),
            periodic=periodic and box is not None,
            cosmological=cosmo,
            columns=columns,
            source=str(p),
            meta=dict(
                format="npz",
                units=how,
                time_from_file="time" in z.files,
                ids="generated" if ids is None else "file",
            ),
        )


def write_npz(path: str | os.PathLike[str], snap: Snapshot) -> Path:
    """Writes ``snap`` as an ``.npz`` that `read_npz` reads back exactly
    (values in the snapshot's code units, which are stored by name)."""
    from lichtspiel.snapshots.gadget import time_value

    un = snap.units
    arrays: dict[str, Any] = {
        "positions": snap.positions.to_value(un.length),
        "ids": snap.ids,
        "family": snap.family,
        "time": time_value(snap),
        "periodic": snap.periodic,
        "cosmological": snap.cosmological,
        "units": np.array([un.length.to_string(), un.mass.to_string(), un.velocity.to_string()]),
    }
    if snap.velocities is not None:
        arrays["velocities"] = snap.velocities.to_value(un.velocity)
    if snap.masses is not None:
        arrays["masses"] = snap.masses.to_value(un.mass)
    if snap.box_size is not None:
        arrays["box_size"] = snap.box_size.to_value(un.length)
    for k, v in snap.columns.items():
        arrays[k] = np.asarray(v.value if isinstance(v, u.Quantity) else v)
    out = Path(path)
    # np.savez adds ".npz" to names without it; write through a file object
    # so the name is exactly the one asked for.
    with open(out, "wb") as f:
        np.savez(f, **arrays)
    return out


def _read(path: Path, options: ReadOptions) -> list[Snapshot]:
    with open(path, "rb") as f:
        magic = f.read(6)
    return read_npy(path, options) if magic == _NPY else [read_npz(path, options)]


register_format(
    SnapshotFormat(name="npy", identify=_identify, read=_read, suffixes=(".npy", ".npz"))
)
