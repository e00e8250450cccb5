"""The three objects of the Spiegel thesis (seed ``001``) as scenes.

- `gwave_field` / `render_gwave`: a gravitational wave's density grid and
  its iso-surfaces at several levels, Gooch-shaded; one frame per time.
- `render_pointcloud`: a point cloud (XYZ, PLY, PCD, PWN, OFF, OBJ)
  reconstructed by ball pivoting (or IPD, pivoting circles) and rendered.
- `render_nebula`: the wispy nebula cloud with a few stars behind it.

Meshes go to RIB through `Mesh.write_rib` (chunks in DelayedReadArchives);
each scene is a RIB file that any RenderMan renderer reads, rendered here by
lichtspiel.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from lichtspiel import ri
from lichtspiel.errors import LichtspielError
from lichtspiel.geom import iso, pointcloud, recon
from lichtspiel.geom.mesh import Mesh
from lichtspiel.render import render_file

__all__ = ["gwave_field", "render_gwave", "render_nebula", "render_pointcloud"]

FloatArray = npt.NDArray[np.float64]


def gwave_field(
    n: int = 96, t: float = 0.0, extent: float = 10.0, omega: float = 2.0, k: float = 2.0
) -> FloatArray:
    """An outgoing quadrupole gravitational wave sampled on an ``n^3`` grid.

    The strain of a circular binary at the centre, to leading order:
    h_+ ~ (1 + cos^2 theta) / 2 cos 2(phi - omega t + k r) / r and
    h_x ~ cos theta sin 2(phi - omega t + k r) / r; the density is the wave's
    energy-like amplitude h_+^2 + h_x^2 times the oscillation, softened at
    the centre, in [-1, 1] after normalisation. The 1/r fall-off is taken
    out (r h, as wave-extraction codes plot it), so the spiral wave fronts
    fill the grid.
    """
    if n < 8:
        raise ValueError(f"a grid of {n}^3 is too small (at least 8)")
    x = np.linspace(-extent, extent, n)
    xx, yy, zz = np.meshgrid(x, x, x, indexing="ij")
    r = np.sqrt(xx * xx + yy * yy + zz * zz) + 1e-9
    cos_t = zz / r
    phi = np.arctan2(yy, xx)
    phase = 2.0 * (phi - omega * t + k * r)
    soft = r / np.sqrt(r * r + 1.0)
    hp = 0.5 * (1.0 + cos_t**2) * np.cos(phase) * soft
    hx = cos_t * np.sin(phase) * soft
    field = hp + 0.5 * hx
    return np.asarray(field / np.abs(field).max(), dtype=np.float64)


def _camera(
    r: ri.Ri,
    center: Sequence[float],
    radius: float,
    fov: float = 35.0,
    tilt: float = -25.0,
    turn: float = 35.0,
) -> None:
    """A camera outside the bounding sphere, looking at its centre."""
    d = radius / math.sin(math.radians(fov) / 2) * 1.05
    r.Projection(ri.PERSPECTIVE, {ri.FOV: fov})
    r.Clipping(max(d - 2 * radius, 1e-3), d + 4 * radius)
    r.Translate(0, 0, d)
    r.Rotate(tilt, 1, 0, 0)
    r.Rotate(turn, 0, 1, 0)
    r.Translate(-center[0], -center[1], -center[2])


def _lights(r: ri.Ri, scale: float) -> None:
    r.LightSource("ambientlight", {"intensity": 0.15})
    r.LightSource("distantlight", {"intensity": 0.9, "from": [0, 0, 0], "to": [1, -1.5, 1]})
    r.LightSource(
        "pointlight",
        {"intensity": 2.0 * scale * scale, "from": [-2 * scale, 2 * scale, -2 * scale]},
    )


def _begin(rib: Path, png: Path, res: int) -> ri.Ri:
    """A RIB file for one frame: format, samples, display."""
    r = ri.Ri()
    r.Begin(str(rib))
    r.Format(res, res, 1)
    r.PixelSamples(3, 3)
    r.Display(str(png), "png", "rgba")
    return r


def _render(rib: Path, png: Path) -> Path:
    result = render_file(str(rib))
    if result.errors:
        raise LichtspielError(f"{rib}: " + "; ".join(result.errors[:3]))
    if not png.exists():
        raise LichtspielError(f"{rib}: the renderer wrote no image")
    return png


def _mesh_scene(
    mesh: Mesh,
    out: Path,
    name: str,
    surface: str,
    params: dict[str, object],
    res: int,
    color: Sequence[float],
) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    if len(mesh.faces) == 0:
        raise LichtspielError(f"{name}: the surface has no triangles")
    geo = out / f"{name}.geo.rib"
    mesh.write_rib(geo)
    v = np.asarray(mesh.vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    center = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo) / 2) or 1.0
    rib, png = out / f"{name}.rib", out / f"{name}.png"
    r = _begin(rib, png, res)
    _camera(r, center.tolist(), radius)
    r.WorldBegin()
    _lights(r, radius)
    r.Color(list(color))
    r.Surface(surface, params)
    r.Sides(2)
    r.ReadArchive(geo.name)
    r.WorldEnd()
    r.End()
    return _render(rib, png)


def render_gwave(
    out: str | os.PathLike[str],
    n: int = 96,
    levels: Sequence[float] = (0.6, -0.6),
    frames: int = 1,
    res: int = 512,
    field: FloatArray | None = None,
) -> list[Path]:
    """Iso-surfaces of a gravitational-wave grid, one PNG per time step.

    ``field`` is a given grid (e.g. from .npy or HDF5) instead of the
    analytic wave; then ``frames`` must be 1.
    """
    paths = []
    colors = [(1.0, 0.55, 0.25), (0.3, 0.55, 1.0), (0.5, 0.9, 0.4), (0.9, 0.9, 0.4)]
    for f in range(frames):
        grid = field if field is not None else gwave_field(n, t=f * 0.25)
        if not np.all(np.isfinite(grid)):
            raise LichtspielError("the density grid holds NaN or infinite values")
        meshes = []
        for lv in levels:
            m = iso.marching_cubes(grid, lv, spacing=2.0 / max(grid.shape), origin=-1.0)
            meshes.append(m)
        out_dir = Path(out)
        out_dir.mkdir(parents=True, exist_ok=True)
        rib, png = out_dir / f"gwave_{f:04d}.rib", out_dir / f"gwave_{f:04d}.png"
        r = _begin(rib, png, res)
        verts = [m.vertices for m in meshes if len(m.faces)]
        if not verts:
            raise LichtspielError(f"no iso-surface at levels {list(levels)}")
        v = np.concatenate(verts)
        lo, hi = v.min(axis=0), v.max(axis=0)
        _camera(r, ((lo + hi) / 2).tolist(), float(np.linalg.norm(hi - lo) / 2) or 1.0, tilt=-35.0)
        r.WorldBegin()
        _lights(r, 1.0)
        r.Sides(2)
        for i, m in enumerate(meshes):
            if len(m.faces) == 0:
                continue
            geo = out_dir / f"gwave_{f:04d}_{i}.geo.rib"
            m.write_rib(geo)
            r.AttributeBegin()
            r.Color(list(colors[i % len(colors)]))
            r.Surface("gooch")
            r.ReadArchive(geo.name)
            r.AttributeEnd()
        r.WorldEnd()
        r.End()
        paths.append(_render(rib, png))
    return paths


def render_pointcloud(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str],
    method: str = "ball_pivoting",
    res: int = 512,
) -> Path:
    """Reconstructs the cloud in ``path`` and renders the surface."""
    cloud = pointcloud.read(path)
    if len(cloud.points) < 3:
        raise LichtspielError(f"{path}: {len(cloud.points)} points are too few for a surface")
    if method == "ball_pivoting":
        mesh = recon.ball_pivoting(cloud.points, normals=cloud.normals)
    elif method == "ipd":
        mesh = recon.ipd(cloud.points, normals=cloud.normals)
    elif method == "pivoting_circles":
        mesh = recon.pivoting_circles(cloud.points, normals=cloud.normals)
    else:
        raise LichtspielError(f"unknown method {method!r} (ball_pivoting, ipd, pivoting_circles)")
    name = Path(path).stem
    return _mesh_scene(mesh, Path(out), name, "plastic", {"roughness": 0.2}, res, (0.8, 0.75, 0.65))


def render_nebula(
    out: str | os.PathLike[str], res: int = 512, stars: int = 300, seed: int = 1
) -> Path:
    """The thesis' nebula: a turbulent, glowing cloud in front of stars."""
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rib, png = out_dir / "nebula.rib", out_dir / "nebula.png"
    rng = np.random.default_rng(seed)
    r = _begin(rib, png, res)
    r.Projection(ri.PERSPECTIVE, {ri.FOV: 40})
    r.Translate(0, 0, 6)
    r.WorldBegin()
    r.AttributeBegin()
    r.Surface("constant")
    pos = np.column_stack(
        [rng.uniform(-8, 8, stars), rng.uniform(-8, 8, stars), rng.uniform(6, 12, stars)]
    )
    r.Points({ri.P: pos.astype(np.float32), "constantwidth": 0.04})
    r.AttributeEnd()
    clouds = [
        (0.0, 0.0, 1.6, (1, 0.55, 0.3)),
        (0.9, 0.5, 1.1, (0.9, 0.4, 0.8)),
        (-0.8, -0.4, 1.2, (0.3, 0.5, 1.0)),
    ]
    for i, (dx, dy, rad, tint) in enumerate(clouds):
        r.AttributeBegin()
        r.Translate(dx, dy, 0.3 * i)
        r.Rotate(37.0 * i, 0.3, 1, 0.2)
        r.ShadingRate(2)
        r.Surface("nebula", {"float frequency": 1.2 + 0.3 * i, "color inner": list(tint)})
        r.Sphere(rad, -rad, rad, 360)
        r.AttributeEnd()
    r.WorldEnd()
    r.End()
    return _render(rib, png)
