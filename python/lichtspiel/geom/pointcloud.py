"""Point clouds from files: XYZ, PWN, PLY, PCD, OFF and OBJ vertices.

`read` detects the format from the file's first bytes (``ply``, a PCD
header, ``OFF``, OBJ ``v`` lines, or plain columns of numbers) and falls
back on the extension only to tell XYZ from PWN, which look alike. Every
reader returns a `PointCloud`: float64 positions and, when the file has
them, normals.

Examples
--------
>>> import tempfile, os
>>> path = os.path.join(tempfile.mkdtemp(), "three.xyz")
>>> _ = open(path, "w").write("0 0 0\\n1 0 0\\n0 1 0\\n")
>>> cloud = read(path)
>>> cloud.points.shape, cloud.normals is None
((3, 3), True)
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from lichtspiel.errors import GeomError

__all__ = ["FORMATS", "PointCloud", "detect", "read"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class PointCloud:
    """Points, with normals when the source has them.

    Attributes
    ----------
    points
        (N, 3) float64 positions.
    normals
        (N, 3) float64 normals as stored (not normalised or oriented), or
        ``None``.
    """

    points: FloatArray
    normals: FloatArray | None = None

    def __post_init__(self) -> None:
        if self.points.ndim != 2 or self.points.shape[1] != 3:
            raise GeomError(f"points must have shape (N, 3), found {self.points.shape}")
        if self.normals is not None and self.normals.shape != self.points.shape:
            raise GeomError(
                f"normals must have the shape of points {self.points.shape}, "
                f"found {self.normals.shape}"
            )

    def __len__(self) -> int:
        return len(self.points)

    def finite(self) -> PointCloud:
        """The cloud without the points that have a NaN or infinite coordinate
        (PCD files mark missing points so)."""
        keep = np.isfinite(self.points).all(axis=1)
        if self.normals is not None:
            return PointCloud(self.points[keep], self.normals[keep])
        return PointCloud(self.points[keep])


def _cloud(cols: FloatArray, path: str) -> PointCloud:
    if cols.ndim != 2 or cols.shape[1] < 3:
        raise GeomError(f"{path}: expected at least 3 numbers a point, found {cols.shape}")
    pts = np.ascontiguousarray(cols[:, :3], dtype=np.float64)
    nrm = np.ascontiguousarray(cols[:, 3:6], dtype=np.float64) if cols.shape[1] >= 6 else None
    return PointCloud(pts, nrm)


def _numbers(lines: list[str], path: str, first_line: int) -> FloatArray:
    """Rows of floats, one a line; a bad line is named."""
    rows = []
    width = -1
    for i, line in enumerate(lines):
        s = line.split("#", 1)[0].split()
        if not s:
            continue
        try:
            row = [float(x) for x in s]
        except ValueError:
            raise GeomError(
                f"{path}:{first_line + i}: expected numbers, found {line.strip()!r}"
            ) from None
        if width < 0:
            width = len(row)
        elif len(row) != width:
            raise GeomError(f"{path}:{first_line + i}: expected {width} numbers, found {len(row)}")
        rows.append(row)
    if not rows:
        return np.zeros((0, 3))
    return np.asarray(rows, dtype=np.float64)


def read_xyz(path: str) -> PointCloud:
    """Columns ``x y z`` or ``x y z nx ny nz`` (XYZ and PWN), ``#`` comments."""
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = f.readlines()
    return _cloud(_numbers(lines, path, 1), path)


def read_off(path: str) -> PointCloud:
    """The vertices of an OFF file (``OFF``, ``NOFF`` with normals, ``COFF``...)."""
    with open(path, encoding="utf-8", errors="replace") as f:
        lines = [(i + 1, ln.split("#", 1)[0].strip()) for i, ln in enumerate(f)]
    lines = [(i, ln) for i, ln in lines if ln]
    if not lines:
        raise GeomError(f"{path}: empty OFF file")
    _, head = lines[0]
    m = re.match(r"^(ST)?(C)?(N)?(4)?(n)?OFF\b(.*)$", head)
    if not m:
        raise GeomError(f"{path}:1: expected an OFF header, found {head!r}")
    has_normals = m.group(3) is not None
    rest = m.group(6).split()
    body = lines[1:]
    if not rest:
        if not body:
            raise GeomError(f"{path}: OFF file without counts")
        rest = body[0][1].split()
        body = body[1:]
    try:
        nv = int(rest[0])
    except (ValueError, IndexError):
        raise GeomError(f"{path}: expected vertex count, found {' '.join(rest)!r}") from None
    if len(body) < nv:
        raise GeomError(f"{path}: expected {nv} vertices, found {len(body)} lines")
    cols = _numbers([ln for _, ln in body[:nv]], path, body[0][0] if body else 1)
    if len(cols) and not has_normals:
        cols = cols[:, :3]
    return _cloud(cols if cols.size else np.zeros((0, 3)), path)


def read_obj(path: str) -> PointCloud:
    """The ``v`` vertices of a Wavefront OBJ file; ``vn`` normals too when
    there is exactly one per vertex (as point-cloud exporters write them)."""
    v: list[list[float]] = []
    vn: list[list[float]] = []
    with open(path, encoding="utf-8", errors="replace") as f:
        for i, line in enumerate(f):
            s = line.split()
            if not s or s[0] not in ("v", "vn"):
                continue
            try:
                xyz = [float(x) for x in s[1:4]]
            except ValueError:
                raise GeomError(
                    f"{path}:{i + 1}: expected numbers, found {line.strip()!r}"
                ) from None
            if len(xyz) != 3:
                raise GeomError(f"{path}:{i + 1}: expected 3 coordinates, found {len(xyz)}")
            (v if s[0] == "v" else vn).append(xyz)
    pts = np.asarray(v, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(vn, dtype=np.float64).reshape(-1, 3) if len(vn) == len(v) and vn else None
    return PointCloud(pts, nrm)


_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip


def _pick(table: Any, names: list[str], path: str) -> PointCloud:
    """x y z (and nx ny nz when all three exist) from a structured table."""
    for c in "xyz":
        if c not in names:
            raise GeomError(f"{path}: vertices have no '{c}' property (found {names})")
    pts = np.stack([np.asarray(table[c], dtype=np.float64) for c in "xyz"], axis=1)
    nrm = None
    if all(c in names for c in ("nx", "ny", "nz")):
        nrm = np.stack([np.asarray(table[c], dtype=np.float64) for c in ("nx", "ny", "nz")], 1)
    elif all(c in names for c in ("normal_x", "normal_y", "normal_z")):
        nrm = np.stack([np.asarray(table[f"normal_{c}"], dtype=np.float64) for c in "xyz"], axis=1)
    return PointCloud(np.ascontiguousarray(pts), None if nrm is None else np.ascontiguousarray(nrm))


def read_ply(path: str) -> PointCloud:
    """The vertex element of a PLY file (ASCII or binary, either byte order)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise GeomError(f"{path}: not a PLY file (no 'ply' ... 'end_header')")
    nl = data.find(b"\n", end)
    body = data[nl + 1 :] if nl >= 0 else b""
    header = data[:end].decode("ascii", errors="replace").splitlines()
    fmt = ""
    elements: list[tuple[str, int, list[tuple[str, str, str | None]]]] = []
    for ln in header[1:]:
        s = ln.split()
        if not s or s[0] in ("comment", "obj_info"):
            continue
        if s[0] == "format":
            fmt = s[1]
        elif s[0] == "element":
            elements.append((s[1], int(s[2]), []))
        elif s[0] == "property" and elements:
            if s[1] == "list":
                elements[-1][2].append((s[4], s[3], s[2]))
            else:
                elements[-1][2].append((s[2], s[1], None))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise GeomError(f"{path}: unknown PLY format {fmt!r}")
    names = [e[0] for e in elements]
    if "vertex" not in names:
        raise GeomError(f"{path}: no vertex element")
    if fmt == "ascii":
        rows = body.decode("ascii", errors="replace").splitlines()
        skip = 0
        for name, count, props in elements:
            if name == "vertex":
                cols = [p[0] for p in props]
                if any(p[2] is not None for p in props):
                    raise GeomError(f"{path}: list properties in vertices are not supported")
                arr = _numbers(rows[skip : skip + count], path, len(header) + 2 + skip)
                if len(arr) != count:
                    raise GeomError(f"{path}: expected {count} vertices, found {len(arr)}")
                return _pick({c: arr[:, i] for i, c in enumerate(cols)}, cols, path)
            skip += count
    order = "<" if fmt == "binary_little_endian" else ">"
    offset = 0
    for name, count, props in elements:
        if any(p[2] is not None for p in props):
            if name == "vertex":
                raise GeomError(f"{path}: list properties in vertices are not supported")
            raise GeomError(f"{path}: element {name!r} with lists before the vertices")
        dt = np.dtype([(p[0], order + _PLY_TYPES[p[1]]) for p in props])
        if name == "vertex":
            need = dt.itemsize * count
            if len(body) - offset < need:
                raise GeomError(f"{path}: truncated: {count} vertices need {need} bytes")
            table = np.frombuffer(body, dtype=dt, count=count, offset=offset)
            return _pick(table, [p[0] for p in props], path)
        offset += dt.itemsize * count
    raise AssertionError("unreachable: vertex element checked above")


_PCD_TYPES = {
    ("F", 4): "f4", ("F", 8): "f8",
    ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8",
    ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("U", 8): "u8",
}  # fmt: skip


def read_pcd(path: str) -> PointCloud:
    """A PCL PCD file, ``DATA ascii`` or ``binary`` (not ``binary_compressed``).

    Points PCL marks as missing (NaN) are kept; see `PointCloud.finite`.
    """
    with open(path, "rb") as f:
        data = f.read()
    head: dict[str, list[str]] = {}
    pos = 0
    line_no = 0
    while pos < len(data):
        nl = data.find(b"\n", pos)
        nl = len(data) if nl < 0 else nl
        ln = data[pos:nl].decode("ascii", errors="replace").strip()
        pos = nl + 1
        line_no += 1
        if not ln or ln.startswith("#"):
            continue
        key, *vals = ln.split()
        head[key.upper()] = vals
        if key.upper() == "DATA":
            break
    if "FIELDS" not in head or "DATA" not in head:
        raise GeomError(f"{path}: not a PCD file (no FIELDS / DATA header)")
    fields = head["FIELDS"]
    n = len(fields)
    sizes = [int(x) for x in head.get("SIZE", ["4"] * n)]
    types = head.get("TYPE", ["F"] * n)
    counts = [int(x) for x in head.get("COUNT", ["1"] * n)]
    default = int(head.get("WIDTH", ["0"])[0]) * int(head.get("HEIGHT", ["1"])[0])
    npts = int(head.get("POINTS", [str(default)])[0])
    kind = head["DATA"][0].lower()
    if kind == "ascii":
        text = data[pos:].decode("ascii", errors="replace").splitlines()
        arr = _numbers(text, path, line_no + 1)
        cols: list[str] = []
        for name, c in zip(fields, counts, strict=True):
            cols += [name] if c == 1 else [f"{name}_{i}" for i in range(c)]
        if len(arr) != npts:
            raise GeomError(f"{path}: expected {npts} points, found {len(arr)}")
        if arr.size and arr.shape[1] != len(cols):
            raise GeomError(f"{path}: expected {len(cols)} values a point, found {arr.shape[1]}")
        if arr.size:
            table = {c: arr[:, i] for i, c in enumerate(cols)}
        else:
            table = {c: np.zeros(0) for c in cols}
        return _pick(table, cols, path)
    if kind == "binary":
        try:
            dt = np.dtype(
                [
                    (name, "<" + _PCD_TYPES[(t, s)], (c,) if c > 1 else ())
                    for name, s, t, c in zip(fields, sizes, types, counts, strict=True)
                ]
            )
        except KeyError as e:
            raise GeomError(f"{path}: unsupported PCD field type {e.args[0]}") from None
        if len(data) - pos < dt.itemsize * npts:
            raise GeomError(f"{path}: truncated: {npts} points need {dt.itemsize * npts} bytes")
        rows = np.frombuffer(data, dtype=dt, count=npts, offset=pos)
        return _pick(rows, list(fields), path)
    raise GeomError(f"{path}: PCD DATA {kind!r} is not supported (use ascii or binary)")


#: Format name -> reader.
FORMATS: dict[str, Callable[[str], PointCloud]] = {
    "xyz": read_xyz,
    "pwn": read_xyz,
    "ply": read_ply,
    "pcd": read_pcd,
    "off": read_off,
    "obj": read_obj,
}


def detect(path: str | os.PathLike[str]) -> str:
    """The format of a point-cloud file, from its content."""
    p = os.fspath(path)
    with open(p, "rb") as f:
        head = f.read(4096)
    text = head.decode("ascii", errors="replace")
    first = next((ln.strip() for ln in text.splitlines() if ln.strip()), "")
    if head.startswith(b"ply"):
        return "ply"
    if re.search(r"^\s*(# \.PCD|VERSION|FIELDS)\b", text, re.MULTILINE) and "FIELDS" in text:
        return "pcd"
    if re.match(r"^(ST)?C?N?4?n?OFF\b", first):
        return "off"
    if re.search(r"^\s*v\s", text, re.MULTILINE):
        return "obj"
    ext = os.path.splitext(p)[1].lower().lstrip(".")
    return "pwn" if ext == "pwn" else "xyz"


def read(path: str | os.PathLike[str], format: str | None = None) -> PointCloud:
    """Read a point cloud.

    Parameters
    ----------
    path
        The file.
    format
        One of `FORMATS` (``"xyz"``, ``"pwn"``, ``"ply"``, ``"pcd"``,
        ``"off"``, ``"obj"``); detected from the content when ``None``.

    Raises
    ------
    GeomError
        If the file is malformed (the message names the file and, for text
        formats, the line) or the format is unknown.
    """
    p = os.fspath(path)
    fmt = detect(p) if format is None else format.lower()
    if fmt not in FORMATS:
        raise GeomError(f"unknown point-cloud format {format!r}; known: {sorted(FORMATS)}")
    return FORMATS[fmt](p)
