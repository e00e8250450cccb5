"""Gadget binary snapshots: format 1 ("SnapFormat 1") and format 2.

Every block is a Fortran record (``int32 nbytes``, payload, ``int32
nbytes``); format 2 puts an 8-byte record (a 4-character label and the
size of the next record) before each block. The byte order comes from the
first marker (256 for format 1, 8 for format 2). Multi-file snapshots are
``snap.0 .. snap.(N-1)``, each with its own ``Npart`` and the totals in
``Nall`` (IC files often leave ``Nall`` 0: ``Npart`` is used then).
"""

from __future__ import annotations

import io
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Literal, cast

import astropy.units as u  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt

from lichtspiel.errors import SnapshotError
from lichtspiel.snapshots.model import GADGET_UNITS, Snapshot, UnitSystem
from lichtspiel.snapshots.registry import (
    ReadOptions,
    SnapshotFormat,
    piece_set,
    register_format,
)

__all__ = ["HEADER_DTYPE", "read_gadget", "write_gadget"]

#: The 256-byte Gadget-2 header (``io.c``), without the padding.
HEADER_DTYPE = np.dtype(
    [
        ("npart", "i4", 6),
        ("massarr", "f8", 6),
        ("time", "f8"),
        ("redshift", "f8"),
        ("flag_sfr", "i4"),
        ("flag_feedback", "i4"),
        ("nall", "u4", 6),
        ("flag_cooling", "i4"),
        ("num_files", "i4"),
        ("box_size", "f8"),
        ("omega0", "f8"),
        ("omega_lambda", "f8"),
        ("hubble_param", "f8"),
        ("flag_age", "i4"),
        ("flag_metals", "i4"),
        ("nall_hw", "u4", 6),
        ("flag_entr_ics", "i4"),
    ]
)
HEADER_BYTES = 256

# Optional blocks: label -> (column name, particle types, components, unit kind).
# Format 1 files carry no labels: only the gas blocks U, RHO, HSML are read
# there, in Gadget-2's output order, as long as their sizes fit.
_GAS = (0,)
_ALL = (0, 1, 2, 3, 4, 5)
_EXTRA = {
    "U": ("InternalEnergy", _GAS, 1, "specific_energy"),
    "RHO": ("Density", _GAS, 1, "density"),
    "HSML": ("SmoothingLength", _GAS, 1, "length"),
    "POT": ("Potential", _ALL, 1, "specific_energy"),
    "ACCE": ("Acceleration", _ALL, 3, "acceleration"),
    "ENDT": ("RateOfChangeOfEntropy", _GAS, 1, None),
    "TSTP": ("TimeStep", _ALL, 1, "time"),
    "NE": ("ElectronAbundance", _GAS, 1, None),
    "NH": ("NeutralHydrogenAbundance", _GAS, 1, None),
    "SFR": ("StarFormationRate", _GAS, 1, None),
    "AGE": ("StellarFormationTime", (4,), 1, None),
    "Z": ("Metallicity", (0, 4), 1, None),
    "BHMA": ("BH_Mass", (5,), 1, "mass"),
    "BHMD": ("BH_Mdot", (5,), 1, None),
}
_FORMAT1_ORDER = ["HEAD", "POS", "VEL", "ID", "MASS"]


def unit_of(kind: str | None, units: UnitSystem) -> Any:
    """The astropy unit of a column kind in ``units`` (None: unitless)."""
    if kind is None:
        return None
    return {
        "length": units.length,
        "mass": units.mass,
        "velocity": units.velocity,
        "time": units.time,
        "specific_energy": units.velocity**2,
        "density": units.mass / units.length**3,
        "acceleration": units.velocity / units.time,
        "pressure": units.mass / units.length / units.time**2,
    }[kind]


@dataclass(frozen=True)
class _Block:
    label: str
    offset: int  # of the payload
    nbytes: int


@dataclass(frozen=True)
class _File:
    path: Path
    order: str  # "<" or ">"
    fmt: int  # 1 or 2
    header: np.void
    blocks: list[_Block]

    @property
    def npart(self) -> npt.NDArray[np.int64]:
        return np.asarray(self.header["npart"], dtype=np.int64)


def _order(order: str) -> Literal["<", ">"]:
    return cast(Literal["<", ">"], order)


def _marker(b: bytes, order: str) -> int:
    return int(np.frombuffer(b, dtype=order + "i4", count=1)[0])


def _byte_order(head: bytes) -> tuple[str, int] | None:
    """(byte order, format) from the first record marker, if it is one."""
    if len(head) < 4:
        return None
    for order in ("<", ">"):
        m = _marker(head[:4], order)
        if m == HEADER_BYTES:
            return order, 1
        if m == 8 and head[4:8] == b"HEAD":
            return order, 2
    return None


def _identify(head: bytes, path: Path) -> bool:
    if _byte_order(head) is not None:
        return True
    # A damaged first marker: still claim the file when the rest of the
    # header record is there, so the reader can say what is wrong with it.
    if head[4:8] == b"HEAD":
        return True
    return len(head) >= 264 and any(_marker(head[260:264], o) == HEADER_BYTES for o in ("<", ">"))


def _scan(f: BinaryIO, path: Path) -> _File:
    size = os.fstat(f.fileno()).st_size
    head = f.read(HEADER_BYTES + 32)
    name = str(path)
    found = _byte_order(head)
    if found is None:
        first = head[:4].hex(" ") if len(head) >= 4 else f"{len(head)} bytes"
        raise SnapshotError(
            name,
            "block HEAD: record marker",
            "256 (00 01 00 00 little-endian or 00 00 01 00 big-endian) "
            "or 8 followed by 'HEAD' (format 2)",
            first,
        )
    order, fmt = found
    blocks: list[_Block] = []
    pos = 0
    while pos < size:
        index = len(blocks)
        label = _FORMAT1_ORDER[index] if index < len(_FORMAT1_ORDER) else f"#{index}"
        if fmt == 2:
            f.seek(pos)
            rec = f.read(16)
            if len(rec) < 16:
                raise SnapshotError(
                    name,
                    f"block label record at byte {pos}",
                    "16 bytes",
                    f"{len(rec)} (file truncated)",
                )
            if _marker(rec[:4], order) != 8 or _marker(rec[12:16], order) != 8:
                raise SnapshotError(
                    name,
                    f"block label record at byte {pos}",
                    "record markers 8",
                    f"{_marker(rec[:4], order)} and {_marker(rec[12:16], order)}",
                )
            label = rec[4:8].decode("latin-1").strip()
            next_size = _marker(rec[8:12], order)
            pos += 16
        f.seek(pos)
        start = f.read(4)
        if len(start) < 4:
            raise SnapshotError(
                name, f"block {label}", "a record marker", "end of file (truncated)"
            )
        n = _marker(start, order)
        if n < 0 or pos + 8 + n > size:
            raise SnapshotError(
                name,
                f"block {label}",
                f"{n} bytes of payload and an end marker at byte {pos + 4}",
                f"the file ends after {size - pos - 4} bytes (truncated or wrong block size)",
            )
        f.seek(pos + 4 + n)
        end = _marker(f.read(4), order)
        if end != n:
            swapped = _marker(
                np.array(end, dtype=order + "i4").tobytes(), ">" if order == "<" else "<"
            )
            hint = " (the end marker is in the other byte order)" if swapped == n else ""
            raise SnapshotError(
                name, f"block {label}: record end marker", f"{n} (the start marker)", f"{end}{hint}"
            )
        if fmt == 2 and next_size != n + 8:
            raise SnapshotError(
                name,
                f"block {label}: size in the label record",
                f"{n + 8} (record size)",
                str(next_size),
            )
        blocks.append(_Block(label, pos + 4, n))
        pos += 8 + n
    if blocks[0].label != "HEAD" or blocks[0].nbytes != HEADER_BYTES:
        raise SnapshotError(
            name,
            "block HEAD",
            f"{HEADER_BYTES} bytes labelled HEAD",
            f"{blocks[0].nbytes} bytes labelled {blocks[0].label!r}",
        )
    f.seek(blocks[0].offset)
    header = np.frombuffer(
        f.read(HEADER_DTYPE.itemsize), dtype=HEADER_DTYPE.newbyteorder(_order(order))
    )[0]
    npart = np.asarray(header["npart"])
    if (npart < 0).any():
        raise SnapshotError(name, "block HEAD: Npart", "counts >= 0", str(list(npart)))
    return _File(path, order, fmt, header, blocks)


def _open_scan(path: Path) -> _File:
    try:
        with open(path, "rb") as f:
            return _scan(f, path)
    except FileNotFoundError:
        raise SnapshotError(
            str(path), "file", "a piece of a multi-file snapshot", "no such file"
        ) from None


def _pieces(path: Path) -> list[Path]:
    try:
        g = _open_scan(path)
    except SnapshotError:
        return [path]
    return piece_set(path, int(g.header["num_files"]))


@dataclass
class _Layout:
    """Where each file's particles of each type go in the joined arrays."""

    totals: npt.NDArray[np.int64]
    type_start: npt.NDArray[np.int64]
    file_start: list[npt.NDArray[np.int64]]  # per file: start row per type


def _layout(files: Sequence[_File]) -> _Layout:
    per_file = np.array([g.npart for g in files])
    totals = per_file.sum(axis=0)
    g0 = files[0]
    nall = np.asarray(g0.header["nall"], dtype=np.int64) + (
        np.asarray(g0.header["nall_hw"], dtype=np.int64) << 32
    )
    # IC files often leave Nall 0; then the pieces' Npart are the totals.
    if nall.any() and not np.array_equal(nall, totals):
        raise SnapshotError(
            str(g0.path),
            "block HEAD: Nall",
            f"the sum of Npart over {len(files)} file(s), {list(totals)}",
            str(list(nall)),
        )
    type_start = np.concatenate([[0], np.cumsum(totals)[:-1]])
    before = np.concatenate([np.zeros((1, 6), np.int64), np.cumsum(per_file, axis=0)[:-1]])
    return _Layout(totals, type_start, [type_start + b for b in before])


def _read_block(
    f: io.BufferedReader,
    g: _File,
    block: _Block,
    types: Sequence[int],
    comps: int,
    itemsize: int,
    out: np.ndarray,
    lay: _Layout,
    fi: int,
) -> None:
    """Reads ``block`` of file ``fi`` into the rows of ``out`` its types own."""
    npart = g.npart
    n = int(sum(npart[t] for t in types))
    want = n * comps * itemsize
    if block.nbytes != want:
        raise SnapshotError(
            str(g.path),
            f"block {block.label}",
            f"{want} bytes ({n} particles x {comps} x {itemsize})",
            f"{block.nbytes} bytes",
        )
    f.seek(block.offset)
    for t in types:
        k = int(npart[t])
        if k == 0:
            continue
        row = int(lay.file_start[fi][t])
        dest = out[row : row + k]
        got = f.readinto(dest.data.cast("B"))
        if got != dest.nbytes:
            raise SnapshotError(
                str(g.path), f"block {block.label}", f"{dest.nbytes} bytes", f"{got} (truncated)"
            )


def _size_of(g: _File, block: _Block, n: int, comps: int, what: str) -> int:
    """The item size (4 or 8) that makes ``block`` hold ``n x comps`` values."""
    for size in (4, 8):
        if block.nbytes == n * comps * size:
            return size
    raise SnapshotError(
        str(g.path),
        f"block {block.label}",
        f"{n * comps * 4} or {n * comps * 8} bytes ({n} {what} x {comps} x 4 or 8 bytes)",
        f"{block.nbytes} bytes",
    )


def read_gadget(path: str | os.PathLike[str], options: ReadOptions | None = None) -> Snapshot:
    """Reads a Gadget format 1 or 2 snapshot (all pieces of a multi-file one).

    Raises `SnapshotError` naming the file and block for truncated files,
    wrong block sizes, inconsistent record markers and headers.
    """
    options = options or ReadOptions()
    p = Path(path)
    scanned = _open_scan(p)
    pieces = piece_set(p, int(scanned.header["num_files"]))
    files = [scanned if q == p else _open_scan(q) for q in pieces]
    first = files[0]
    lay = _layout(files)
    n_total = int(lay.totals.sum())
    units = options.units or GADGET_UNITS
    massarr = np.asarray(first.header["massarr"], dtype=np.float64)
    mass_types = [t for t in range(6) if massarr[t] == 0 and lay.totals[t] > 0]

    def blocks_of(g: _File) -> dict[str, _Block]:
        if g.fmt == 2:
            return {b.label: b for b in g.blocks}
        named: dict[str, _Block] = {}
        rest = list(g.blocks[1:])
        for label in ("POS", "VEL", "ID") + (("MASS",) if mass_types else ()):
            if not rest:
                raise SnapshotError(
                    str(g.path), f"block {label}", "a record", "end of file (truncated)"
                )
            named[label] = _Block(label, rest[0].offset, rest[0].nbytes)
            rest.pop(0)
        ngas = int(g.npart[0])
        for label in ("U", "RHO", "HSML"):
            if rest and ngas and rest[0].nbytes in (ngas * 4, ngas * 8):
                named[label] = _Block(label, rest[0].offset, rest[0].nbytes)
                rest.pop(0)
        named.update({f"#{i}": b for i, b in enumerate(rest)})
        return named

    named = [blocks_of(g) for g in files]
    for g, nb in zip(files, named, strict=True):
        for label in ("POS", "VEL", "ID") + (("MASS",) if mass_types else ()):
            if label not in nb:
                raise SnapshotError(
                    str(g.path),
                    f"block {label}",
                    f"a block labelled {label!r}",
                    "blocks " + ", ".join(nb),
                )
    # Precision from the first file with particles: Gadget writes floats or
    # doubles (and 32- or 64-bit IDs) depending on compile options.
    g_ref = next((g for g in files if g.npart.sum() > 0), files[0])
    nb_ref = named[files.index(g_ref)]
    n_ref = int(g_ref.npart.sum())
    fsize = _size_of(g_ref, nb_ref["POS"], n_ref, 3, "particles") if n_ref else 4
    isize = _size_of(g_ref, nb_ref["ID"], n_ref, 1, "particles") if n_ref else 4
    # Arrays in the file's byte order are read straight into; they are
    # swapped in place to native order at the end (no copy).
    fdt = np.dtype(f"{first.order}f{fsize}")
    pos = np.empty((n_total, 3), fdt)
    vel = np.empty((n_total, 3), fdt)
    ids = np.empty(n_total, np.dtype(f"{first.order}u{isize}"))
    mass = np.empty(n_total, fdt)
    columns: dict[str, Any] = {}
    skipped: list[str] = []
    for fi, (g, nb) in enumerate(zip(files, named, strict=True)):
        with open(g.path, "rb") as f:
            _read_block(f, g, nb["POS"], _ALL, 3, fsize, pos, lay, fi)
            _read_block(f, g, nb["VEL"], _ALL, 3, fsize, vel, lay, fi)
            _read_block(f, g, nb["ID"], _ALL, 1, isize, ids, lay, fi)
            if mass_types:
                _read_block(f, g, nb["MASS"], mass_types, 1, fsize, mass, lay, fi)
            for label, block in nb.items():
                if label in ("POS", "VEL", "ID", "MASS", "HEAD"):
                    continue
                spec = _EXTRA.get(label)
                if spec is None:
                    spec = _guess_extra(label, block, g.npart, fsize)
                if spec is None:
                    skipped.append(label)
                    continue
                col, types, comps, _ = spec
                if col not in columns:
                    shape = (n_total, comps) if comps > 1 else (n_total,)
                    columns[col] = np.full(shape, np.nan, fdt)
                _read_block(f, g, block, types, comps, fsize, columns[col], lay, fi)
    for t in range(6):
        if t not in mass_types:
            mass[lay.type_start[t] : lay.type_start[t] + lay.totals[t]] = massarr[t]
    pos, vel, ids, mass = (_native(a) for a in (pos, vel, ids, mass))
    columns = {k: _native(v) for k, v in columns.items()}
    family = np.repeat(np.arange(6, dtype=np.uint8), lay.totals)
    h = first.header
    box = float(h["box_size"])
    time = float(h["time"])
    z = float(h["redshift"])
    cosmo = float(h["omega0"]) > 0 and abs((1 + z) * time - 1) < 1e-5
    meta = {name: h[name].tolist() for name in HEADER_DTYPE.names or ()}
    meta.update(
        format=f"gadget{first.fmt}",
        byte_order=first.order,
        num_files=len(files),
        units="assumed" if options.units is None else "given",
    )
    if skipped:
        meta["skipped_blocks"] = skipped
    return Snapshot(
        positions=u.Quantity(pos, units.length, copy=False),
        velocities=u.Quantity(vel, units.velocity, copy=False),
        masses=u.Quantity(mass, units.mass, copy=False),
        ids=ids,
        family=family,
        time=u.Quantity(time, u.dimensionless_unscaled if cosmo else units.time),
        units=units,
        box_size=u.Quantity(np.full(3, box), units.length) if box > 0 else None,
        periodic=box > 0,
        cosmological=cosmo,
        columns={k: _with_unit(k, v, units) for k, v in columns.items()},
        source=", ".join(str(g.path) for g in files),
        meta=meta,
    )


def _with_unit(name: str, values: np.ndarray, units: UnitSystem) -> Any:
    kind = next((s[3] for s in _EXTRA.values() if s[0] == name), None)
    unit = unit_of(kind, units)
    return values if unit is None else u.Quantity(values, unit, copy=False)


def _guess_extra(
    label: str, block: _Block, npart: np.ndarray, fsize: int
) -> tuple[str, tuple[int, ...], int, str | None] | None:
    """An unknown format-2 block that holds one value (or three) per particle
    of all types or of the gas; other layouts cannot be placed and are skipped."""
    for types in (_ALL, _GAS):
        n = int(sum(npart[t] for t in types))
        for comps in (1, 3):
            if n and block.nbytes == n * comps * fsize:
                return label, types, comps, None
    return None


def _native(a: np.ndarray) -> np.ndarray:
    """``a`` in native byte order, swapped in place when it is not."""
    if a.dtype.byteorder in ("=", "|") or a.dtype.byteorder == _NATIVE:
        return a
    swapped: np.ndarray = a.byteswap(inplace=True).view(a.dtype.newbyteorder("="))
    return swapped


_NATIVE = "<" if sys.byteorder == "little" else ">"


def time_value(snap: Snapshot) -> float:
    """``snap.time`` as a plain number in its code unit of time (the scale
    factor for cosmological snapshots)."""
    t = snap.time
    if snap.cosmological or t.unit.physical_type == "dimensionless":
        return float(t.to_value(u.dimensionless_unscaled))
    return float(t.to_value(snap.units.time))


def _read(path: Path, options: ReadOptions) -> list[Snapshot]:
    return [read_gadget(path, options)]


def write_gadget(
    path: str | os.PathLike[str],
    snap: Snapshot,
    fmt: int = 2,
    byte_order: str = "<",
    precision: str = "f4",
    num_files: int = 1,
) -> list[Path]:
    """Writes ``snap`` as a Gadget binary snapshot; returns the files written.

    ``fmt`` 1 or 2; ``byte_order`` ``"<"`` or ``">"``; ``precision``
    ``"f4"`` or ``"f8"``; with ``num_files`` > 1 the particles of each type
    are split over ``path.0 .. path.(n-1)``. Types whose particles all have
    one mass go into ``Massarr``, the rest into the MASS block. Missing
    velocities are written as zeros (Gadget requires the block). Extra
    columns with a Gadget block name (InternalEnergy -> U, ...) for the gas
    are written too. Units are not stored in the format: the caller keeps
    ``snap.units``.
    """
    if fmt not in (1, 2) or byte_order not in ("<", ">") or precision not in ("f4", "f8"):
        raise ValueError("fmt must be 1 or 2, byte_order '<' or '>', precision 'f4' or 'f8'")
    order = np.argsort(snap.family, kind="stable")
    fam = snap.family[order]
    counts = np.bincount(fam, minlength=6)
    u_ = snap.units
    pos = np.asarray(snap.positions.to_value(u_.length))[order]
    vel = (
        np.zeros_like(pos)
        if snap.velocities is None
        else np.asarray(snap.velocities.to_value(u_.velocity))[order]
    )
    mass = (
        np.zeros(len(snap))
        if snap.masses is None
        else np.asarray(snap.masses.to_value(u_.mass))[order]
    )
    massarr = np.zeros(6)
    for t in range(6):
        m = mass[fam == t]
        if len(m) and (m == m[0]).all():
            massarr[t] = m[0]
    in_block = massarr[fam] == 0
    fdt = np.dtype(byte_order + precision)
    idt = np.dtype(byte_order + ("u8" if snap.ids.max(initial=0) >= 2**32 else "u4"))
    gas_cols = []
    for label in ("U", "RHO", "HSML"):
        col = _EXTRA[label][0]
        if col in snap.columns and counts[0]:
            v = snap.columns[col]
            arr = np.asarray(
                v.to_value(unit_of(_EXTRA[label][3], u_)) if isinstance(v, u.Quantity) else v
            )[order]
            gas_cols.append((label, arr))
    # Split each type into num_files nearly equal parts.
    splits = [np.array_split(np.arange(counts[t]) + counts[:t].sum(), num_files) for t in range(6)]
    out = Path(path)
    written = []
    for fi in range(num_files):
        rows = np.concatenate([splits[t][fi] for t in range(6)]).astype(np.int64)
        npart = np.array([len(splits[t][fi]) for t in range(6)])
        h: Any = np.zeros(1, HEADER_DTYPE.newbyteorder(_order(byte_order)))
        h["npart"] = npart
        h["massarr"] = massarr
        h["time"] = time_value(snap)
        h["nall"] = counts & 0xFFFFFFFF
        h["nall_hw"] = counts >> 32
        h["num_files"] = num_files
        if snap.box_size is not None and snap.periodic:
            h["box_size"] = float(np.asarray(snap.box_size.to_value(u_.length))[0])
        head = h.tobytes() + bytes(HEADER_BYTES - HEADER_DTYPE.itemsize)
        blocks = [
            ("HEAD", head),
            ("POS", pos[rows].astype(fdt).tobytes()),
            ("VEL", vel[rows].astype(fdt).tobytes()),
            ("ID", snap.ids[order][rows].astype(idt).tobytes()),
        ]
        mrows = rows[in_block[rows]]
        if in_block.any():
            blocks.append(("MASS", mass[mrows].astype(fdt).tobytes()))
        gas_rows = rows[fam[rows] == 0]
        for label, arr in gas_cols:
            blocks.append((label, arr[gas_rows].astype(fdt).tobytes()))
        target = out if num_files == 1 else out.with_name(f"{out.name}.{fi}")
        with open(target, "wb") as f:
            for label, payload in blocks:
                mark = np.array(len(payload), byte_order + "i4").tobytes()
                if fmt == 2:
                    f.write(np.array(8, byte_order + "i4").tobytes())
                    f.write(label.ljust(4).encode())
                    f.write(np.array(len(payload) + 8, byte_order + "i4").tobytes())
                    f.write(np.array(8, byte_order + "i4").tobytes())
                f.write(mark)
                f.write(payload)
                f.write(mark)
        written.append(target)
    return written


register_format(
    SnapshotFormat(
        name="gadget",
        identify=_identify,
        read=_read,
        suffixes=("", ".dat", ".gadget", ".g2", ".bin"),
        pieces=_pieces,
    )
)
