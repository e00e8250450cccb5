"""HDF5 snapshots in the Gadget layout (GADGET-3/4, AREPO, GIZMO, SWIFT).

``/Header`` attributes (``NumPart_ThisFile``, ``MassTable``, ``Time``,
``BoxSize`` ...) and one group ``/PartTypeN`` per particle type with
``Coordinates``, ``Velocities``, ``ParticleIDs``, ``Masses`` and any other
per-particle datasets. Files with neither header nor PartType groups but a
root ``Coordinates`` dataset (e.g. py-sphviewer's example halo) are read as
one family. Units come from the file where it says (``UnitLength_in_cm``
in ``Header`` or ``Parameters``; SWIFT's ``Units`` group).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import astropy.units as u  # type: ignore[import-untyped]
import h5py  # type: ignore[import-untyped]
import numpy as np

from lichtspiel.errors import SnapshotError
from lichtspiel.snapshots.gadget import time_value, unit_of
from lichtspiel.snapshots.model import GADGET_UNITS, Family, Snapshot, UnitSystem
from lichtspiel.snapshots.registry import (
    ReadOptions,
    SnapshotFormat,
    piece_set,
    register_format,
)

__all__ = ["read_hdf5", "write_hdf5"]

_SIGNATURE = b"\x89HDF\r\n\x1a\n"
# Unit kinds of the common per-particle datasets; others are left unitless.
_KINDS = {
    "InternalEnergy": "specific_energy",
    "InternalEnergies": "specific_energy",
    "Density": "density",
    "Densities": "density",
    "SmoothingLength": "length",
    "SmoothingLengths": "length",
    "Acceleration": "acceleration",
    "Accelerations": "acceleration",
    "Potential": "specific_energy",
    "Potentials": "specific_energy",
    "Pressure": "pressure",
    "Pressures": "pressure",
    "BH_Mass": "mass",
    "TimeStep": "time",
}
_CORE = {"Coordinates", "Velocities", "ParticleIDs", "Masses"}
# Root-dataset names tried, in order, for headerless files.
_FLAT = {
    "positions": ("Coordinates", "Positions", "Position", "pos", "POS", "coordinates"),
    "velocities": ("Velocities", "Velocity", "vel", "VEL", "velocities"),
    "masses": ("Masses", "Mass", "mass", "MASS", "masses"),
    "ids": ("ParticleIDs", "IDs", "ids", "ID", "id"),
}


def _identify(head: bytes, path: Path) -> bool:
    # HDF5 looks for its superblock at 0, 512, 1024, 2048 ... (user blocks).
    return any(head[o : o + 8] == _SIGNATURE for o in (0, 512, 1024, 2048))


def _attr(attrs: Mapping[str, Any], name: str, default: Any = None) -> Any:
    if name not in attrs:
        return default
    v = np.asarray(attrs[name])
    return v.item() if v.size == 1 else v


def _units(f: h5py.File, options: ReadOptions) -> tuple[UnitSystem, str]:
    for group in ("Header", "Parameters"):
        if group in f:
            a = f[group].attrs
            if all(
                k in a for k in ("UnitLength_in_cm", "UnitMass_in_g", "UnitVelocity_in_cm_per_s")
            ):
                return UnitSystem.from_cgs(
                    float(_attr(a, "UnitLength_in_cm")),
                    float(_attr(a, "UnitMass_in_g")),
                    float(_attr(a, "UnitVelocity_in_cm_per_s")),
                ), "file"
    if "Units" in f:  # SWIFT
        a = f["Units"].attrs
        length = float(_attr(a, "Unit length in cgs (U_L)", 1.0))
        mass = float(_attr(a, "Unit mass in cgs (U_M)", 1.0))
        time = float(_attr(a, "Unit time in cgs (U_t)", 1.0))
        return UnitSystem.from_cgs(length, mass, length / time), "file"
    return options.units or GADGET_UNITS, "assumed" if options.units is None else "given"


def _periodic(f: h5py.File, box: float) -> bool:
    for group in ("RuntimePars", "Parameters", "Config"):
        if group in f and "PeriodicBoundariesOn" in f[group].attrs:
            return bool(_attr(f[group].attrs, "PeriodicBoundariesOn"))
    if "Config" in f and "PERIODIC" in f["Config"].attrs:
        return True
    # Gadget uses BoxSize only for periodic runs; 0 means an open domain.
    return box > 0


def _counts(path: Path, f: h5py.File) -> np.ndarray:
    header = f["Header"].attrs if "Header" in f else {}
    if "NumPart_ThisFile" in header:
        counts = np.asarray(header["NumPart_ThisFile"], dtype=np.int64).reshape(-1)
        if counts.shape != (6,) and counts.size < 6:
            counts = np.concatenate([counts, np.zeros(6 - counts.size, np.int64)])
        return counts[:6]
    out = np.zeros(6, np.int64)
    for t in range(6):
        g = f.get(f"PartType{t}")
        if g is not None and "Coordinates" in g:
            out[t] = g["Coordinates"].shape[0]
    return out


def _check_rows(path: Path, ds: h5py.Dataset, n: int, why: str, comps: int | None) -> None:
    shape = ds.shape
    if (
        not shape
        or shape[0] != n
        or (comps is not None and shape[1:] != ((comps,) if comps > 1 else ()))
    ):
        want = f"({n}, {comps})" if comps and comps > 1 else f"({n},)"
        raise SnapshotError(
            str(path), f"dataset {ds.name}", f"shape {want} ({why})", f"shape {shape}"
        )


def read_hdf5(path: str | os.PathLike[str], options: ReadOptions | None = None) -> Snapshot:
    """Reads an HDF5 snapshot (all pieces of a multi-file one).

    Raises `SnapshotError` naming the file and dataset when a dataset's
    length disagrees with the header, a required dataset is missing, or the
    file is not HDF5 at all.
    """
    options = options or ReadOptions()
    p = Path(path)
    try:
        with h5py.File(p, "r") as f:
            if "Header" not in f and not any(f"PartType{t}" in f for t in range(6)):
                return _read_flat(p, f, options)
            nfiles = int(_attr(f["Header"].attrs, "NumFilesPerSnapshot", 1)) if "Header" in f else 1
    except OSError as e:
        raise SnapshotError(
            str(p), "HDF5 superblock", "a readable HDF5 file", f"{e} (truncated or damaged)"
        ) from None
    return _read_gadget_layout(piece_set(p, nfiles), options)


def _read_gadget_layout(pieces: list[Path], options: ReadOptions) -> Snapshot:
    # All pieces stay open while their datasets are read straight into the
    # joined arrays (no per-piece copies, no concatenation).
    with contextlib.ExitStack() as stack:
        files = []
        for p in pieces:
            try:
                files.append(stack.enter_context(h5py.File(p, "r")))
            except OSError as e:
                raise SnapshotError(
                    str(p), "HDF5 superblock", "a readable HDF5 file", f"{e} (truncated or damaged)"
                ) from None
        return _gadget_layout(pieces, files, options)


def _gadget_layout(pieces: list[Path], files: list[h5py.File], options: ReadOptions) -> Snapshot:
    f0 = files[0]
    header0 = f0["Header"].attrs if "Header" in f0 else {}
    h = {k: _attr(header0, k) for k in header0}
    units, how = _units(f0, options)
    box_arr = np.broadcast_to(np.asarray(_attr(header0, "BoxSize", 0.0), np.float64), (3,)).copy()
    periodic = _periodic(f0, float(box_arr.max()))
    swift_cosmo = "Cosmology" in f0 and bool(_attr(f0["Cosmology"].attrs, "Cosmological run", 0))
    per_type: list[dict[str, list[h5py.Dataset]]] = [{} for _ in range(6)]
    counts = np.zeros(6, np.int64)
    for p, f in zip(pieces, files, strict=True):
        n_file = _counts(p, f)
        counts += n_file
        for t in range(6):
            n = int(n_file[t])
            if n == 0:
                continue
            g = f.get(f"PartType{t}")
            if g is None:
                raise SnapshotError(
                    str(p),
                    f"group PartType{t}",
                    f"{n} particles (NumPart_ThisFile[{t}])",
                    "no group",
                )
            if "Coordinates" not in g:
                raise SnapshotError(
                    str(p), f"dataset PartType{t}/Coordinates", f"{n} positions", "no dataset"
                )
            for name, ds in g.items():
                if not isinstance(ds, h5py.Dataset):
                    continue
                comps = 3 if name in ("Coordinates", "Velocities") else None
                _check_rows(p, ds, n, f"NumPart_ThisFile[{t}] = {n}", comps)
                per_type[t].setdefault(name, []).append(ds)
    mass_table = (
        np.zeros(6)
        if h.get("MassTable") is None
        else np.asarray(h["MassTable"], np.float64).reshape(-1)[:6]
    )
    total_hdr = h.get("NumPart_Total")
    if total_hdr is not None:
        total = np.asarray(total_hdr, np.int64).reshape(-1)[:6]
        hw = h.get("NumPart_Total_HighWord")
        if hw is not None:
            total = total + (np.asarray(hw, np.int64).reshape(-1)[:6] << 32)
        if total.any() and not np.array_equal(total, counts):
            raise SnapshotError(
                str(pieces[0]),
                "attribute Header/NumPart_Total",
                f"the sum of NumPart_ThisFile over {len(pieces)} file(s), {list(counts)}",
                str(list(total)),
            )
    types = [t for t in range(6) if counts[t]]
    starts = np.concatenate([[0], np.cumsum(counts)])
    n_all = int(counts.sum())

    def parts(t: int, name: str) -> list[h5py.Dataset] | None:
        # A dataset some pieces of a multi-file snapshot lack is not joined.
        got = per_type[t].get(name)
        if got is None or sum(d.shape[0] for d in got) != counts[t]:
            return None
        return got

    def fill(out: np.ndarray, t: int, dsets: list[h5py.Dataset]) -> None:
        row = int(starts[t])
        for d in dsets:
            k = d.shape[0]
            if k:
                d.read_direct(out, dest_sel=np.s_[row : row + k])
            row += k

    def joined(name: str, missing: float | None = None) -> np.ndarray | None:
        """The dataset ``name`` over all types; types without it get
        ``missing`` (or the whole column is None when ``missing`` is None)."""
        have = {t: parts(t, name) for t in types}
        present = [d for v in have.values() if v is not None for d in v]
        if not present or (missing is None and any(v is None for v in have.values())):
            return None
        widths = {d.shape[1:] for d in present}
        if len(widths) != 1:  # other widths per type: not one column
            return None
        dtype = np.result_type(*[d.dtype for d in present])
        if any(v is None for v in have.values()):
            dtype = np.result_type(dtype, np.float64)
        out = np.empty((n_all, *widths.pop()), dtype)
        for t, v in have.items():
            if v is None:
                out[starts[t] : starts[t + 1]] = missing
            else:
                fill(out, t, v)
        return out

    pos = joined("Coordinates")
    if pos is None:
        pos = np.zeros((0, 3))
    vel = joined("Velocities")
    ids = joined("ParticleIDs")
    ids_how = "file"
    if ids is None:
        ids = np.arange(n_all, dtype=np.uint64)
        ids_how = "generated"
    masses: np.ndarray | None = None
    tabled = [t for t in types if parts(t, "Masses") is None]
    for t in tabled:
        if mass_table[t] == 0 and "MassTable" in h:
            raise SnapshotError(
                str(pieces[0]),
                f"dataset PartType{t}/Masses",
                f"per-particle masses (MassTable[{t}] is 0)",
                "no dataset",
            )
    if types and ("MassTable" in h or not tabled):
        masses = joined("Masses", missing=0.0)
        if masses is None:
            masses = np.zeros(n_all)
        for t in tabled:
            masses[starts[t] : starts[t + 1]] = mass_table[t]
    columns: dict[str, Any] = {}
    for name in sorted({n for t in types for n in per_type[t]} - _CORE):
        col = joined(name, missing=np.nan)
        if col is None:
            continue
        unit = unit_of(_KINDS.get(name), units)
        columns[name] = col if unit is None else u.Quantity(col, unit, copy=False)
    time = float(h.get("Time") or 0.0)
    z = float(h.get("Redshift") or 0.0)
    omega0 = float(h.get("Omega0") or 0.0)
    cosmo = swift_cosmo or (omega0 > 0 and abs((1 + z) * time - 1) < 1e-5)
    return Snapshot(
        positions=u.Quantity(pos, units.length, copy=False),
        velocities=None if vel is None else u.Quantity(vel, units.velocity, copy=False),
        masses=None if masses is None else u.Quantity(masses, units.mass, copy=False),
        ids=ids.astype(np.uint64, copy=False) if ids.dtype.kind == "i" else ids,
        family=np.repeat(np.arange(6, dtype=np.uint8), counts),
        time=u.Quantity(time, u.dimensionless_unscaled if cosmo else units.time),
        units=units,
        box_size=u.Quantity(box_arr, units.length) if box_arr.max() > 0 else None,
        periodic=periodic and box_arr.max() > 0,
        cosmological=cosmo,
        columns=columns,
        source=", ".join(map(str, pieces)),
        meta=dict(
            h,
            format="hdf5",
            layout="gadget",
            units=how,
            ids=ids_how,
            num_files=len(pieces),
            time_from_file="Time" in h,
        ),
    )


def _find(f: h5py.File, names: tuple[str, ...]) -> h5py.Dataset | None:
    for n in names:
        if n in f and isinstance(f[n], h5py.Dataset):
            return f[n]
    return None


def _read_flat(p: Path, f: h5py.File, options: ReadOptions) -> Snapshot:
    ds = _find(f, _FLAT["positions"])
    if ds is None:
        raise SnapshotError(
            str(p),
            "dataset Coordinates",
            "PartType0..5 groups or a root Coordinates dataset",
            "root entries: " + (", ".join(f) or "none"),
        )
    n = ds.shape[0] if ds.shape else 0
    _check_rows(p, ds, n, "positions", 3)
    pos = ds[...]
    units = options.units or GADGET_UNITS
    found: dict[str, np.ndarray | None] = {}
    for key, comps in (("velocities", 3), ("masses", None), ("ids", None)):
        d = _find(f, _FLAT[key])
        if d is not None:
            _check_rows(p, d, n, f"as many rows as {ds.name}", comps)
        found[key] = None if d is None else d[...]
    used = {x for names in _FLAT.values() for x in names}
    columns = {
        k: v[...]
        for k, v in f.items()
        if k not in used and isinstance(v, h5py.Dataset) and v.shape[:1] == (n,)
    }
    ids = found["ids"]
    family = options.family if options.family is not None else Family.STARS
    return Snapshot(
        positions=u.Quantity(pos, units.length, copy=False),
        velocities=None
        if found["velocities"] is None
        else u.Quantity(found["velocities"], units.velocity, copy=False),
        masses=None
        if found["masses"] is None
        else u.Quantity(found["masses"], units.mass, copy=False),
        ids=np.arange(n, dtype=np.uint64) if ids is None else ids.astype(np.uint64),
        family=np.full(n, int(family), np.uint8),
        time=u.Quantity(0.0, units.time),
        units=units,
        columns=columns,
        source=str(p),
        meta=dict(
            format="hdf5",
            layout="flat",
            units="assumed" if options.units is None else "given",
            ids="generated" if ids is None else "file",
            time_from_file=False,
        ),
    )


def _code_value(name: str, col: Any, units: UnitSystem) -> Any:
    """A column's values in the code units the reader will attach to it
    (columns of unknown kind are written as their plain values)."""
    if not isinstance(col, u.Quantity):
        return col
    unit = unit_of(_KINDS.get(name), units)
    return col.value if unit is None else col.to_value(unit)


def _read(path: Path, options: ReadOptions) -> list[Snapshot]:
    return [read_hdf5(path, options)]


def _pieces(path: Path) -> list[Path]:
    try:
        with h5py.File(path, "r") as f:
            n = int(_attr(f["Header"].attrs, "NumFilesPerSnapshot", 1)) if "Header" in f else 1
    except (OSError, KeyError):
        return [path]
    return piece_set(path, n)


def write_hdf5(
    path: str | os.PathLike[str], snap: Snapshot, compression: str | None = None
) -> Path:
    """Writes ``snap`` as an HDF5 snapshot in the Gadget layout.

    Types whose particles all share one mass get it in ``MassTable`` and no
    ``Masses`` dataset, as Gadget does. The code units are written as
    ``UnitLength_in_cm`` etc. in ``Header`` (GIZMO style), so the file reads
    back with the same units. Extra columns become datasets of each type
    (rows that are all NaN for a type are left out for it).
    """
    out = Path(path)
    order = np.argsort(snap.family, kind="stable")
    fam = snap.family[order]
    counts = np.bincount(fam, minlength=6).astype(np.int64)
    un = snap.units
    pos = np.asarray(snap.positions.to_value(un.length))[order]
    vel = (
        None
        if snap.velocities is None
        else np.asarray(snap.velocities.to_value(un.velocity))[order]
    )
    mass = None if snap.masses is None else np.asarray(snap.masses.to_value(un.mass))[order]
    ids = snap.ids[order]
    mass_table = np.zeros(6)
    starts = np.concatenate([[0], np.cumsum(counts)])
    if mass is not None:
        for t in range(6):
            m = mass[starts[t] : starts[t + 1]]
            if len(m) and (m == m[0]).all() and m[0] != 0:
                mass_table[t] = m[0]
    tmp = out.with_name(out.name + ".tmp")
    with h5py.File(tmp, "w") as f:
        h = f.create_group("Header")
        h.attrs["NumPart_ThisFile"] = counts.astype(np.uint32)
        h.attrs["NumPart_Total"] = (counts & 0xFFFFFFFF).astype(np.uint32)
        h.attrs["NumPart_Total_HighWord"] = (counts >> 32).astype(np.uint32)
        h.attrs["MassTable"] = mass_table
        h.attrs["Time"] = time_value(snap)
        h.attrs["Redshift"] = float(snap.meta.get("redshift", snap.meta.get("Redshift", 0.0)))
        box = (
            0.0
            if snap.box_size is None
            else float(np.asarray(snap.box_size.to_value(un.length)).max())
        )
        h.attrs["BoxSize"] = box
        h.attrs["NumFilesPerSnapshot"] = 1
        for k in ("Omega0", "OmegaLambda", "HubbleParam"):
            h.attrs[k] = 0.0
        for k in ("Flag_Sfr", "Flag_Cooling", "Flag_StellarAge", "Flag_Metals", "Flag_Feedback"):
            h.attrs[k] = 0
        h.attrs["Flag_DoublePrecision"] = int(pos.dtype == np.float64)
        h.attrs["UnitLength_in_cm"] = float((1 * un.length).to_value(u.cm))
        h.attrs["UnitMass_in_g"] = float((1 * un.mass).to_value(u.g))
        h.attrs["UnitVelocity_in_cm_per_s"] = float((1 * un.velocity).to_value(u.cm / u.s))
        f.create_group("Parameters").attrs["PeriodicBoundariesOn"] = int(snap.periodic)
        for t in range(6):
            a, b = int(starts[t]), int(starts[t + 1])
            if a == b:
                continue
            g = f.create_group(f"PartType{t}")
            g.create_dataset("Coordinates", data=pos[a:b], compression=compression)
            if vel is not None:
                g.create_dataset("Velocities", data=vel[a:b], compression=compression)
            g.create_dataset("ParticleIDs", data=ids[a:b], compression=compression)
            if mass is not None and mass_table[t] == 0:
                g.create_dataset("Masses", data=mass[a:b], compression=compression)
            for name, col in snap.columns.items():
                values = np.asarray(_code_value(name, col, un))[order]
                part = values[a:b]
                if part.dtype.kind == "f" and np.isnan(part).all():
                    continue
                g.create_dataset(name, data=part, compression=compression)
    # Written under a temporary name and renamed, so a killed run leaves no
    # half-written snapshot behind.
    os.replace(tmp, out)
    return out


register_format(
    SnapshotFormat(
        name="hdf5",
        identify=_identify,
        read=_read,
        suffixes=(".hdf5", ".h5", ".h5py", ".he5"),
        pieces=_pieces,
    )
)
