"""Triangle meshes: the result of iso-surfacing and of surface reconstruction.

A `Mesh` holds numpy arrays only (vertices, faces, optional vertex
normals) and knows the few measures the tests and scenes need: area,
enclosed volume, Euler characteristic, boundary and non-manifold edges,
connected components. It is written as RIB (``PointsPolygons``, split into
``DelayedReadArchive`` chunks for large meshes) through `lichtspiel.ri`, and
as PLY/OBJ/STL/... through `trimesh`.

Examples
--------
>>> import numpy as np
>>> tetra = Mesh(
...     np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float32),
...     np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]),
... )
>>> tetra.euler_characteristic(), tetra.is_closed(), tetra.is_manifold()
(2, True, True)
>>> round(tetra.volume(), 6)
0.166667
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from lichtspiel.errors import GeomError

__all__ = ["Mesh", "concatenate"]

FloatArray = npt.NDArray[np.floating[Any]]
IntArray = npt.NDArray[np.integer[Any]]

#: Faces per RIB chunk when `Mesh.write_rib` splits a mesh.
DEFAULT_CHUNK_FACES = 250_000


class Mesh:
    """A triangle mesh.

    Parameters
    ----------
    vertices
        (N, 3) float32 or float64 positions.
    faces
        (M, 3) integer vertex indices. Faces wind counter-clockwise seen
        from the side their normal points to.
    normals
        Optional (N, 3) unit vertex normals.

    Raises
    ------
    GeomError
        If the shapes are wrong or a face names a vertex that does not exist.
    """

    __slots__ = ("faces", "normals", "vertices")

    vertices: FloatArray
    faces: IntArray
    normals: FloatArray | None

    def __init__(
        self,
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        normals: npt.ArrayLike | None = None,
    ) -> None:
        v = np.asarray(vertices)
        if v.dtype not in (np.float32, np.float64):
            v = v.astype(np.float64)
        if v.ndim != 2 or v.shape[1] != 3:
            raise GeomError(f"vertices must have shape (N, 3), found {v.shape}")
        f = np.asarray(faces)
        if f.size == 0:
            f = f.reshape(0, 3).astype(np.int64)
        if not np.issubdtype(f.dtype, np.integer):
            raise GeomError(f"faces must be integers, found dtype {f.dtype}")
        if f.ndim != 2 or f.shape[1] != 3:
            raise GeomError(f"faces must have shape (M, 3), found {f.shape}")
        if f.size and (int(f.min()) < 0 or int(f.max()) >= len(v)):
            raise GeomError(
                f"faces index vertices 0..{len(v) - 1}, found {int(f.min())}..{int(f.max())}"
            )
        n: FloatArray | None = None
        if normals is not None:
            n = np.asarray(normals)
            if n.shape != v.shape:
                raise GeomError(
                    f"normals must have the shape of vertices {v.shape}, found {n.shape}"
                )
        self.vertices = v
        self.faces = f
        self.normals = n

    @classmethod
    def _trusted(
        cls, vertices: FloatArray, faces: IntArray, normals: FloatArray | None = None
    ) -> Mesh:
        """A mesh from arrays lichtspiel made itself, known to be valid: no checks."""
        mesh = cls.__new__(cls)
        mesh.vertices, mesh.faces, mesh.normals = vertices, faces, normals
        return mesh

    def __repr__(self) -> str:
        return f"<Mesh {len(self.vertices)} vertices, {len(self.faces)} faces>"

    @property
    def n_vertices(self) -> int:
        """The number of vertices."""
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        """The number of triangles."""
        return len(self.faces)

    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """The (min, max) corners of the axis-aligned bounding box.

        Raises `GeomError` for a mesh without vertices.
        """
        if len(self.vertices) == 0:
            raise GeomError("an empty mesh has no bounds")
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def _corners(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        v = self.vertices.astype(np.float64, copy=False)
        return v[self.faces[:, 0]], v[self.faces[:, 1]], v[self.faces[:, 2]]

    def face_normals(self) -> FloatArray:
        """(M, 3) unit normals of the triangles, by their winding (zero for degenerate ones)."""
        a, b, c = self._corners()
        n = np.cross(b - a, c - a)
        length = np.linalg.norm(n, axis=1, keepdims=True)
        out: FloatArray = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        return out

    def area(self) -> float:
        """The total surface area."""
        a, b, c = self._corners()
        return float(0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())

    def volume(self) -> float:
        """The signed volume enclosed (divergence theorem).

        Positive when the faces wind counter-clockwise seen from outside;
        meaningful for closed meshes only.
        """
        a, b, c = self._corners()
        # Relative to the centroid, so that far-off meshes lose no precision.
        o = self.vertices.astype(np.float64).mean(axis=0) if len(self.vertices) else 0.0
        return float(np.einsum("ij,ij->i", a - o, np.cross(b - o, c - o)).sum() / 6.0)

    def edges(self) -> tuple[IntArray, IntArray]:
        """The distinct undirected edges (E, 2), sorted, and how many faces use each."""
        f = self.faces.astype(np.int64, copy=False)
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        e.sort(axis=1)
        unique, counts = np.unique(e, axis=0, return_counts=True)
        return unique, counts

    def boundary_edges(self) -> int:
        """The number of edges used by exactly one face."""
        return int((self.edges()[1] == 1).sum())

    def nonmanifold_edges(self) -> int:
        """The number of edges used by more than two faces."""
        return int((self.edges()[1] > 2).sum())

    def is_closed(self) -> bool:
        """Whether every edge is shared by exactly two faces."""
        counts = self.edges()[1]
        return bool(len(counts) > 0 and (counts == 2).all())

    def is_manifold(self) -> bool:
        """Whether every edge has one or two faces, consistently oriented,
        and every vertex's faces form a single fan (no pinched vertices)."""
        if self.nonmanifold_edges():
            return False
        f = self.faces.astype(np.int64, copy=False)
        directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        if len(np.unique(directed, axis=0)) != len(directed):
            return False  # an edge used twice in the same direction: orientation flips
        return self._fans_per_vertex() == self._used_vertices()

    def _used_vertices(self) -> int:
        return len(np.unique(self.faces))

    def _fans_per_vertex(self) -> int:
        """Sum over the used vertices of the number of face fans around each."""
        f = self.faces.astype(np.int64, copy=False)
        m = len(f)
        if m == 0:
            return 0
        # A corner is (slot, face): id slot * m + face. Two corners of one
        # vertex are in the same fan when their faces share an edge through it.
        half = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        face_of = np.tile(np.arange(m), 3)
        key = np.sort(half, axis=1)
        order = np.lexsort((key[:, 1], key[:, 0]))
        k = key[order]
        same = (k[1:] == k[:-1]).all(axis=1)
        fa, fb = face_of[order[:-1][same]], face_of[order[1:][same]]
        shared = k[:-1][same]
        a = np.concatenate([_corner(f, fa, shared[:, 0]), _corner(f, fa, shared[:, 1])])
        b = np.concatenate([_corner(f, fb, shared[:, 0]), _corner(f, fb, shared[:, 1])])
        return len(np.unique(_union_labels(3 * m, a, b)))

    def euler_characteristic(self) -> int:
        """V - E + F over the vertices the faces use."""
        return self._used_vertices() - len(self.edges()[0]) + len(self.faces)

    def components(self) -> int:
        """The number of edge-connected components of the faces."""
        if len(self.faces) == 0:
            return 0
        f = self.faces.astype(np.int64, copy=False)
        a = np.concatenate([f[:, 0], f[:, 1]])
        b = np.concatenate([f[:, 1], f[:, 2]])
        label = _union_labels(len(self.vertices), a, b)
        return len(np.unique(label[np.unique(f)]))

    # --- Output -----------------------------------------------------------

    def to_trimesh(self) -> Any:
        """A `trimesh.Trimesh` sharing nothing with this mesh (no processing)."""
        import trimesh

        return trimesh.Trimesh(
            vertices=self.vertices,
            faces=self.faces,
            vertex_normals=self.normals,
            process=False,
        )

    def write(self, path: str | os.PathLike[str], file_type: str | None = None) -> None:
        """Write PLY, OBJ, STL, OFF, GLB ... through trimesh.

        Parameters
        ----------
        path
            The file; its extension picks the format unless `file_type` does.
        file_type
            A trimesh export type such as ``"ply"`` or ``"obj"``.
        """
        self.to_trimesh().export(os.fspath(path), file_type=file_type)

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> Mesh:
        """Read a triangle mesh (PLY, OBJ, STL, OFF ...) through trimesh, as stored.

        Vertex normals are not read (trimesh would compute missing ones).
        """
        import trimesh

        tm = trimesh.load_mesh(os.fspath(path), process=False)
        return cls(np.asarray(tm.vertices), np.asarray(tm.faces))

    def write_rib(
        self,
        path: str | os.PathLike[str],
        *,
        chunk_faces: int = DEFAULT_CHUNK_FACES,
        params: dict[str, Any] | None = None,
        binary: bool = False,
        gzip: bool = False,
    ) -> list[str]:
        """Write the mesh as RIB ``PointsPolygons``.

        A mesh of up to `chunk_faces` triangles is written into `path` as one
        request. A larger one is split into chunks of `chunk_faces` faces
        (in face order, which for iso-surfaces is slab order, so chunks are
        compact), each written to its own archive ``<stem>.<i>.rib`` beside
        `path`; `path` then holds one ``Procedural "DelayedReadArchive"``
        per chunk with the chunk's bound, so a renderer reads a chunk only
        when a bucket reaches it and may free it after.

        The RIB holds geometry only (no ``WorldBegin``): include it in a
        scene with ``ReadArchive``.

        Parameters
        ----------
        path
            The main RIB file.
        chunk_faces
            The most triangles in one ``PointsPolygons``.
        params
            Extra primitive variables given to every chunk (uniform or
            constant only: they are not split), e.g. ``{"constant color Cs": (1, 0, 0)}``.
        binary, gzip
            The encoding of every file written.

        Returns
        -------
        list[str]
            Every file written, the main one first.
        """
        from lichtspiel.ri import Ri

        if chunk_faces < 1:
            raise GeomError(f"chunk_faces must be at least 1, found {chunk_faces}")
        main = os.fspath(path)
        written = [main]
        r = Ri()
        with r.begin(main, binary=binary, gzip=gzip):
            if len(self.faces) <= chunk_faces:
                if len(self.faces):
                    self._points_polygons(r, self.faces, params)
                return written
            stem, ext = _split_ext(main)
            for i, start in enumerate(range(0, len(self.faces), chunk_faces)):
                part = self.faces[start : start + chunk_faces]
                name = f"{stem}.{i}{ext}"
                sub = Mesh(self.vertices, part, self.normals)
                with Ri().begin(name, binary=binary, gzip=gzip) as rc:
                    sub._points_polygons(rc, part, params)
                lo, hi = sub._used_bounds(part)
                bound = [lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]]
                r.Procedural("DelayedReadArchive", [os.path.basename(name)], bound)
                written.append(name)
        return written

    def _used_bounds(self, faces: IntArray) -> tuple[FloatArray, FloatArray]:
        used = self.vertices[np.unique(faces)]
        return used.min(axis=0), used.max(axis=0)

    def _points_polygons(self, r: Any, faces: IntArray, params: dict[str, Any] | None) -> None:
        used, inverse = np.unique(faces, return_inverse=True)
        plist: dict[str, Any] = {"P": np.ascontiguousarray(self.vertices[used], dtype=np.float32)}
        if self.normals is not None:
            plist["N"] = np.ascontiguousarray(self.normals[used], dtype=np.float32)
        plist.update(params or {})
        nverts = np.full(len(faces), 3, dtype=np.int32)
        r.PointsPolygons(nverts, inverse.reshape(-1).astype(np.int32), plist)


def _corner(f: IntArray, face: IntArray, vertex: IntArray) -> IntArray:
    """The corner ids (3 * face + slot) at which `face` uses `vertex`."""
    slot = np.argmax(f[face] == vertex[:, None], axis=1)
    out: IntArray = slot * len(f) + face
    return out


def _union_labels(n: int, a: IntArray, b: IntArray) -> IntArray:
    """Component labels of n items joined pairwise (a[i], b[i]): min-label
    propagation with pointer jumping, vectorised."""
    label = np.arange(n)
    while True:
        la, lb = label[a], label[b]
        if (la == lb).all():
            return label
        lo = np.minimum(la, lb)
        np.minimum.at(label, a, lo)
        np.minimum.at(label, b, lo)
        while True:
            jumped = label[label]
            if (jumped == label).all():
                break
            label = jumped


def _split_ext(path: str) -> tuple[str, str]:
    for ext in (".rib.gz", ".ribz", ".rib"):
        if path.endswith(ext):
            return path[: -len(ext)], ext
    stem, ext = os.path.splitext(path)
    return stem, ext or ".rib"


def concatenate(meshes: Sequence[Mesh]) -> Mesh:
    """One mesh holding all of `meshes` (vertex indices shifted)."""
    if not meshes:
        return Mesh(np.zeros((0, 3), np.float32), np.zeros((0, 3), np.int64))
    offsets = np.cumsum([0] + [m.n_vertices for m in meshes[:-1]])
    verts = np.concatenate([m.vertices for m in meshes])
    faces = np.concatenate(
        [m.faces.astype(np.int64) + o for m, o in zip(meshes, offsets, strict=True)]
    )
    normals = None
    if all(m.normals is not None for m in meshes):
        normals = np.concatenate([m.normals for m in meshes if m.normals is not None])
    return Mesh(verts, faces, normals)
