"""Iso-surfaces of density grids.

`marching_cubes` extracts the surface where a 3-D grid crosses a level, as
a closed (where the surface does not leave the grid), 2-manifold, welded
`Mesh`:

- ``method="mc33"``: marching cubes 33 (Chernyaev; Lewiner et al. 2003):
  the topology of the trilinear interpolant, with face ambiguities resolved
  by the asymptotic decider and interior ones (tunnels) by an exact test;
- ``method="tetra"``: marching tetrahedra, six per cube.

Vertex coordinates follow the array's axis order, ``origin + index *
spacing`` (as in scikit-image); faces wind counter-clockwise seen from the
side of lower values and the normals (the negated field gradient) point
there too, i.e. out of the region above the level, as for a density. The
work runs in Rust on all cores with the GIL released; the result does not
depend on the number of threads.

Examples
--------
>>> import numpy as np
>>> from lichtspiel.geom.iso import marching_cubes
>>> x = np.linspace(-1.5, 1.5, 61)
>>> density = 1 - np.sqrt((x[:, None, None] ** 2 + x[None, :, None] ** 2 + x[None, None, :] ** 2))
>>> mesh = marching_cubes(density, 0.0, spacing=(0.05,) * 3, origin=(-1.5,) * 3)
>>> mesh.is_closed(), mesh.euler_characteristic()
(True, 2)
>>> bool(abs(mesh.volume() - 4 / 3 * np.pi) < 0.01 * 4 / 3 * np.pi)
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from lichtspiel import _core
from lichtspiel.errors import GeomError, native_geom_errors
from lichtspiel.geom.mesh import Mesh

__all__ = ["Method", "marching_cubes"]

#: The triangulation methods of `marching_cubes`.
Method = Literal["mc33", "tetra"]


def _triple(value: float | Sequence[float], name: str) -> tuple[float, float, float]:
    if isinstance(value, int | float):
        v = (float(value),) * 3
    else:
        items = tuple(float(x) for x in value)
        if len(items) != 3:
            raise GeomError(f"{name} must have 3 entries (one per axis), found {len(items)}")
        v = (items[0], items[1], items[2])
    if not all(math.isfinite(x) for x in v):
        raise GeomError(f"{name} must be finite, found {v}")
    return v


def marching_cubes(
    volume: npt.ArrayLike,
    level: float,
    spacing: float | Sequence[float] = (1.0, 1.0, 1.0),
    origin: float | Sequence[float] = (0.0, 0.0, 0.0),
    method: Method = "mc33",
    *,
    threads: int | None = None,
) -> Mesh:
    """Extract the iso-surface of a 3-D grid.

    Parameters
    ----------
    volume
        A 3-D array of samples, at least 2 along every axis, all finite.
        float32 and float64 are read in place (when C-contiguous); other
        real types are converted to float64.
    level
        The iso-value.
    spacing
        The distance between samples along each axis (one number for all).
    origin
        The position of sample ``[0, 0, 0]``.
    method
        ``"mc33"`` (marching cubes 33) or ``"tetra"`` (marching tetrahedra).
    threads
        Worker threads; None uses one per core.

    Returns
    -------
    Mesh
        float32 vertices and unit normals, int32 faces. Empty (no faces)
        when the level is not crossed.

    Raises
    ------
    GeomError
        For a volume that is not 3-D, smaller than 2 along an axis, or holds
        NaN or infinity (the message names the first such index); a level,
        spacing or origin that is not finite, a spacing that is not
        positive, or an unknown method.
    TypeError
        For a volume that is not real-valued.
    """
    a = np.asarray(volume)
    if a.dtype not in (np.float32, np.float64):
        if a.dtype == np.bool_ or not (
            np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)
        ):
            raise TypeError(f"the volume must hold real numbers, found dtype {a.dtype}")
        a = a.astype(np.float64)
    if a.ndim != 3:
        raise GeomError(f"the volume must be 3-D, found shape {a.shape}")
    a = np.ascontiguousarray(a)
    lvl = float(level)
    if not math.isfinite(lvl):
        raise GeomError(f"the level must be finite, found {lvl}")
    s = _triple(spacing, "spacing")
    if not all(x > 0 for x in s):
        raise GeomError(f"spacing must be positive, found {s}")
    o = _triple(origin, "origin")
    if method not in ("mc33", "tetra"):
        raise GeomError(f"method must be 'mc33' or 'tetra', found {method!r}")
    if threads is not None and threads < 1:
        raise GeomError(f"threads must be at least 1, found {threads}")
    with native_geom_errors():
        vertices, faces, normals = _core.iso_surface(a, lvl, s, o, method, threads)
    return Mesh._trusted(vertices, faces, normals)
