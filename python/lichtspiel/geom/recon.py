"""Surfaces reconstructed from point clouds.

Three interpolating reconstructions (the mesh's vertices are the input
points; points no triangle reaches stay in `Mesh.vertices`, unreferenced):

- `ball_pivoting`: Bernardini et al. 1999, with a schedule of ball radii;
- `ipd`: intrinsic property driven reconstruction (Lin, Tai & Wang 2004);
- `pivoting_circles`: the seed thesis' pivoting circles (see the Rust
  module ``geom::recon::circles`` for our reading of it).

All need oriented normals; clouds without them get `estimate_normals`
(PCA over the k nearest neighbours, oriented along a minimum spanning tree,
outward on closed surfaces). Every mesh they return is edge-manifold and
consistently oriented: no edge has more than two triangles. The work is
done in Rust with the GIL released.

Bad input: an empty cloud, NaN or infinite coordinates, zero or non-finite
normals, or non-positive radii raise `ValueError`. Clouds with fewer than
three distinct points, or collinear ones, give a mesh without faces.
Duplicate points are allowed; all but one copy stay unreferenced.

Examples
--------
>>> import numpy as np
>>> from lichtspiel.geom import recon
>>> i = np.arange(2000) + 0.5
>>> z = 1 - 2 * i / 2000
>>> t = np.pi * (3 - np.sqrt(5)) * i
>>> r = np.sqrt(1 - z * z)
>>> pts = np.stack([r * np.cos(t), r * np.sin(t), z], axis=1)
>>> mesh = recon.ball_pivoting(pts)
>>> mesh.euler_characteristic(), recon.holes(mesh), mesh.nonmanifold_edges()
(2, 0, 0)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from lichtspiel import _core
from lichtspiel.errors import GeomError, native_geom_errors
from lichtspiel.geom.mesh import Mesh
from lichtspiel.geom.pointcloud import PointCloud

__all__ = [
    "DEFAULT_CIRCLE_FACTOR",
    "DEFAULT_K",
    "DEFAULT_RADIUS_FACTORS",
    "Topology",
    "ball_pivoting",
    "default_radii",
    "estimate_normals",
    "holes",
    "ipd",
    "mean_spacing",
    "orient_normals",
    "pivoting_circles",
    "topology",
]

FloatArray = npt.NDArray[np.float64]
Points = npt.ArrayLike | PointCloud

#: Neighbours used by `estimate_normals` and `orient_normals`.
DEFAULT_K = 12
#: Ball radii of `ball_pivoting` when none are given, in mean spacings.
DEFAULT_RADIUS_FACTORS = (1.0, 2.0, 4.0)
#: Circle radius of `pivoting_circles` when none is given, in mean spacings.
DEFAULT_CIRCLE_FACTOR = 2.5


def _vec3(name: str, a: npt.ArrayLike) -> FloatArray:
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise GeomError(f"{name} must have shape (N, 3), found {arr.shape}")
    return arr


def _split(points: Points, normals: npt.ArrayLike | None) -> tuple[FloatArray, FloatArray | None]:
    """Positions and optional normals, from an array or a `PointCloud`."""
    if isinstance(points, PointCloud):
        if normals is None:
            normals = points.normals
        points = points.points
    p = _vec3("points", points)
    n = None if normals is None else _vec3("normals", normals)
    return p, n


def mean_spacing(points: Points) -> float:
    """The mean distance from a point to its nearest distinct neighbour.

    Raises `GeomError` for an empty or non-finite cloud, or one with fewer
    than two distinct points.
    """
    p, _ = _split(points, None)
    with native_geom_errors():
        return _core.recon_mean_spacing(p)


def default_radii(points: Points) -> list[float]:
    """The ball radii `ball_pivoting` uses when given none:
    `DEFAULT_RADIUS_FACTORS` times the mean spacing."""
    s = mean_spacing(points)
    return [f * s for f in DEFAULT_RADIUS_FACTORS]


def estimate_normals(points: Points, k: int = DEFAULT_K) -> FloatArray:
    """Unit normals by PCA over the `k` nearest neighbours, consistently oriented.

    Orientation propagates along a minimum spanning tree of the neighbour
    graph (Hoppe et al. 1992), starting in each connected part at the point
    farthest from the centroid, turned away from it: closed surfaces get
    outward normals.

    Parameters
    ----------
    points
        (N, 3) positions, or a `PointCloud` (its normals are ignored).
    k
        Neighbours per point, at least 2.

    Returns
    -------
    numpy.ndarray
        (N, 3) float64.
    """
    p, _ = _split(points, None)
    with native_geom_errors():
        return _core.recon_estimate_normals(p, int(k))


def orient_normals(points: Points, normals: npt.ArrayLike, k: int = DEFAULT_K) -> FloatArray:
    """`normals` normalised and flipped into one consistent orientation (as
    `estimate_normals` orients), e.g. for scans whose normals face the sensor."""
    p, n = _split(points, normals)
    assert n is not None
    with native_geom_errors():
        return _core.recon_orient_normals(p, n, int(k))


def _mesh(points: FloatArray, result: tuple[Any, Any]) -> Mesh:
    faces, normals = result
    return Mesh(points, faces, normals)


def ball_pivoting(
    points: Points,
    radii: Sequence[float] | None = None,
    normals: npt.ArrayLike | None = None,
) -> Mesh:
    """Ball pivoting (Bernardini et al. 1999).

    A ball of each radius in turn rolls over the cloud: the smallest first,
    then each larger one retries the holes the smaller left and seeds new
    patches among the points still unused.

    Parameters
    ----------
    points
        (N, 3) positions, or a `PointCloud` (whose normals are used when
        `normals` is ``None``).
    radii
        Ball radii; ``None``: `default_radii` (1, 2 and 4 mean spacings).
        A ball must be larger than the largest gap between neighbouring
        samples and smaller than the features to keep.
    normals
        (N, 3) normals pointing out of the surface; ``None``:
        `estimate_normals`.

    Returns
    -------
    Mesh
        The input points as vertices, the triangles, and the normals used.
    """
    p, n = _split(points, normals)
    rs = None if radii is None else [float(r) for r in radii]
    with native_geom_errors():
        return _mesh(p, _core.recon_ball_pivoting(p, rs, n))


def ipd(points: Points, normals: npt.ArrayLike | None = None) -> Mesh:
    """Intrinsic property driven reconstruction (Lin, Tai & Wang 2004).

    Grows the mesh from seed triangles, closing each front edge with the
    point of its influence region (sized by the cloud's own sampling
    uniformity, so there is no radius to choose) that adds the least edge
    length.

    Parameters
    ----------
    points
        (N, 3) positions or a `PointCloud`.
    normals
        (N, 3) outward normals; ``None``: the cloud's, or `estimate_normals`.
    """
    p, n = _split(points, normals)
    with native_geom_errors():
        return _mesh(p, _core.recon_ipd(p, n))


def pivoting_circles(
    points: Points,
    radius: float | None = None,
    normals: npt.ArrayLike | None = None,
) -> Mesh:
    """Pivoting circles: ball pivoting in the local tangent plane.

    A circle through a front edge, in the tangent plane, swings away from
    the edge's triangle until it touches a (projected) point; that point
    closes the edge if the circle's radius is at most `radius`.

    Parameters
    ----------
    points
        (N, 3) positions or a `PointCloud`.
    radius
        Largest circle radius; ``None``: `DEFAULT_CIRCLE_FACTOR` mean spacings.
    normals
        (N, 3) outward normals; ``None``: the cloud's, or `estimate_normals`.
    """
    p, n = _split(points, normals)
    with native_geom_errors():
        return _mesh(
            p, _core.recon_pivoting_circles(p, None if radius is None else float(radius), n)
        )


@dataclass(frozen=True)
class Topology:
    """Edge counts of a triangle mesh.

    Attributes
    ----------
    vertices
        Vertices some face uses.
    edges, faces
        Distinct undirected edges; triangles.
    boundary_edges
        Edges with one face.
    non_manifold_edges
        Edges with more than two faces, or two faces in the same direction.
    boundary_loops
        Connected groups of boundary edges: the holes (two holes that touch
        at a vertex count once).
    euler
        V - E + F over the used vertices.
    """

    vertices: int
    edges: int
    faces: int
    boundary_edges: int
    non_manifold_edges: int
    boundary_loops: int
    euler: int


def topology(mesh: Mesh) -> Topology:
    """Edge, boundary and manifold counts of `mesh` (computed in Rust)."""
    faces = np.ascontiguousarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    with native_geom_errors():
        return Topology(**_core.recon_topology(mesh.n_vertices, faces))


def holes(mesh: Mesh) -> int:
    """The number of holes (boundary loops) of `mesh`."""
    return topology(mesh).boundary_loops
