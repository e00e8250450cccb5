"""The RIB of a frame: a static header archive and per-star instances.

A run's frames share one header archive (``look.rib``): the image options
(samples, filter) and the star prototypes, unit spheres for the star, its
prominence and its glow, defined once with ``ObjectBegin``. Standard RI
objects keep geometry only and take their attributes from where they are
instanced, so each frame binds a layer's shaders once (``Surface``,
``Displacement``, ``ShadingRate``) and instances that layer's prototype
for every star with its own ``Translate``, ``Scale`` and ``Color``. Those
per-star requests are packed from numpy arrays in the RIB binary encoding
(`lichtspiel.scene.binary`) inline between the ASCII requests written by
`lichtspiel.ri`; a million stars take well under a second.

Stars whose glow lies outside the view are left out. Stars smaller on
screen than ``StarLook.lod_pixels`` become two ``Points`` primitives (star
and glow) instead of spheres, widened to at least 1.5 pixels with their
colour dimmed to keep their light, so that they do not flicker: their cost
then follows pixels, not particles.

Everything written is standard RenderMan Interface 3.2, so the frames
render with other RenderMan renderers too (given the shaders, compiled from
`lichtspiel.shaders.source`).
"""

from __future__ import annotations

import functools
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import numpy.typing as npt

from lichtspiel import ri
from lichtspiel.scene.binary import Floats, Num, RequestTemplate
from lichtspiel.scene.camera import Camera
from lichtspiel.scene.errors import SceneError
from lichtspiel.scene.look import PALETTES, StarLook, Stars

__all__ = ["STAR_SHADERS", "FrameInfo", "FrameWriter", "RenderSettings"]

#: The shaders the look uses (all shipped with lichtspiel).
STAR_SHADERS = ("star_surface", "star_prominence", "star_prominence_disp", "star_glow", "constant")

# Object handles of the prototypes in the header archive.
_STAR, _PROMINENCE, _GLOW = 1, 2, 3


def _instances(handle: int, colored: bool) -> RequestTemplate:
    """Per-star requests instancing prototype ``handle``; the glow shader
    ignores Cs, so its layer needs no Color."""
    color: list[tuple[str, tuple[Floats]]] = [("Color", (Floats("c", 3),))] if colored else []
    return RequestTemplate(
        [
            ("AttributeBegin", ()),
            ("Translate", (Num("x"), Num("y"), Num("z"))),
            ("Scale", (Num("r"), Num("r"), Num("r"))),
            *color,
            ("ObjectInstance", (handle,)),
            ("AttributeEnd", ()),
        ]
    )


_LAYERS = {
    _STAR: _instances(_STAR, True),
    _PROMINENCE: _instances(_PROMINENCE, True),
    _GLOW: _instances(_GLOW, False),
}

# Smallest on-screen diameter of a star drawn as a point (pixels).
_MIN_POINT_PIXELS = 1.5
# star_prominence_disp pushes the prominence out by at most 2 (1 - 0.45) Km
# star radii (noise is in [0, 1]); with a margin, the displaced prominence
# stays inside 1.2 times its sphere.
_DISPLACEMENT_REACH = 1.2


@dataclass(frozen=True)
class RenderSettings:
    """Image settings shared by every frame."""

    resolution: tuple[int, int] = (768, 768)
    samples: tuple[int, int] = (3, 3)
    filter: str = "gaussian"
    filter_width: tuple[float, float] = (2.0, 2.0)
    #: Stop compositing a sample once it is this opaque (``Option "limits"``).
    othreshold: float = 0.996

    def __post_init__(self) -> None:
        w, h = self.resolution
        if w < 1 or h < 1:
            raise SceneError(f"resolution: expected two positive numbers, found {self.resolution}")
        if min(self.samples) < 1:
            raise SceneError(f"samples: expected two positive numbers, found {self.samples}")


@dataclass(frozen=True)
class FrameInfo:
    """What a frame's RIB holds: stars as spheres and as points, stars left
    out as outside the view, and the RIB's size in bytes."""

    spheres: int
    points: int
    culled: int
    bytes: int


class FrameWriter:
    """Writes frame RIBs that share one header archive in ``directory``.

    Parameters
    ----------
    directory
        Where the header archive is written (frames may go anywhere; they
        name the archive by absolute path unless ``portable``).
    look, settings
        The star look and the image settings.
    portable
        Name the header archive relative to the frame (frames and archive in
        the same folder) and add ``Option "searchpath"`` entries for shaders
        in ``shaders/`` beside them, for other renderers.
    """

    def __init__(
        self,
        directory: str | os.PathLike[str],
        look: StarLook,
        settings: RenderSettings,
        portable: bool = False,
    ) -> None:
        self.directory = Path(directory)
        self.look = look
        self.settings = settings
        self.portable = portable
        self.header = self.directory / "look.rib"
        self.directory.mkdir(parents=True, exist_ok=True)
        self._scratch = self.directory / f".lichtspiel-{os.getpid()}-{id(self)}.rib"
        self._write_header()

    # --- the header archive ------------------------------------------------

    def _write_header(self) -> None:
        look, s = self.look, self.settings
        fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=".look-", suffix=".rib")
        os.close(fd)
        try:
            r = ri.Ri()
            with r.begin(tmp):
                r.ArchiveRecord(ri.STRUCTURE, "lichtspiel star look: options and prototypes")
                r.PixelSamples(*s.samples)
                r.PixelFilter(s.filter, *s.filter_width)
                r.Option("limits", {"othreshold": [s.othreshold] * 3})
                if self.portable:
                    r.Option("searchpath", {"shader": "shaders:&", "archive": ".:&"})
                r.ObjectBegin(_STAR)
                r.Sphere(1, -1, 1, 360)
                r.ObjectEnd()
                p = look.prominence_scale
                r.ObjectBegin(_PROMINENCE)
                r.Sphere(p, -p, p, 360)
                r.ObjectEnd()
                g = look.glow_scale
                r.ObjectBegin(_GLOW)
                r.Sphere(g, -g, g, 360)
                r.ObjectEnd()
            os.replace(tmp, self.header)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)

    # --- a frame ----------------------------------------------------------------

    def _rib(self, calls: Callable[[ri.Ri], None], binary: bool = False) -> bytes:
        """The RIB of some RI calls, written through the checked RI API: ASCII
        to be readable, binary for the bulk arrays of ``Points``."""
        r = ri.Ri()
        with r.begin(self._scratch, binary=binary):
            calls(r)
        data = self._scratch.read_bytes()
        self._scratch.unlink()
        return data

    def check_camera(self, stars: Stars, camera: Camera) -> None:
        """Raises `SceneError` if the camera is inside a star (or its prominence)."""
        if not len(stars):
            return
        diff = stars.positions - np.asarray(camera.position, np.float64)
        d2 = np.einsum("ij,ij->i", diff, diff)
        reach = stars.radii * (
            self.look.prominence_scale * _DISPLACEMENT_REACH if self.look.prominence else 1.0
        )
        inside = np.flatnonzero(d2 < reach.astype(np.float64) ** 2)
        d = np.sqrt(d2)
        if len(inside):
            i = int(inside[np.argmin(d[inside])])
            p = ", ".join(f"{v:g}" for v in stars.positions[i])
            cam = ", ".join(f"{v:g}" for v in camera.position)
            raise SceneError(
                f"the camera at ({cam}) is inside star {int(stars.ids[i])} "
                f"at ({p}) of radius {float(reach[i]):g}; move the camera"
            )

    def _visible(
        self, cam_pos: npt.NDArray[np.float64], reach: npt.NDArray[np.float64], camera: Camera
    ) -> npt.NDArray[np.bool_]:
        """Stars whose sphere of radius ``reach`` may overlap the view."""
        w, h = self.settings.resolution
        ty = math.tan(math.radians(camera.fov) / 2) * max(h / w, 1.0)
        tx = math.tan(math.radians(camera.fov) / 2) * max(w / h, 1.0)
        x, y, z = cam_pos[:, 0], cam_pos[:, 1], cam_pos[:, 2]
        keep = z > -reach
        for a, t in ((x, tx), (-x, tx), (y, ty), (-y, ty)):
            keep &= (a - t * z) / math.sqrt(1 + t * t) < reach
        return np.asarray(keep, np.bool_)

    def write(
        self,
        path: str | os.PathLike[str],
        stars: Stars,
        camera: Camera,
        display: str,
        driver: str = "png",
        mode: str = "rgb",
        frame: int = 1,
    ) -> FrameInfo:
        """Writes one frame's RIB to ``path``, showing ``stars`` from ``camera``
        into the display ``display`` (a file name, or any name for the
        ``"framebuffer"`` driver). Raises `SceneError` if the camera is inside
        a star."""
        self.check_camera(stars, camera)
        look, s = self.look, self.settings
        c = camera.to_camera(stars.positions)
        r = stars.radii.astype(np.float64)
        reach = r * (look.glow_scale if look.glow else look.prominence_scale)
        vis = self._visible(c, reach, camera)
        k = camera.pixel_scale(s.resolution)
        with np.errstate(divide="ignore"):
            px = np.where(c[:, 2] > 0, r * k / np.maximum(c[:, 2], 1e-30), np.inf)
        as_points = vis & (px < look.lod_pixels) & (c[:, 2] > 0)
        as_spheres = vis & ~as_points
        header = os.path.basename(self.header) if self.portable else os.fspath(self.header)

        def prologue(rr: ri.Ri) -> None:
            rr.ArchiveRecord(ri.STRUCTURE, "lichtspiel frame")
            rr.FrameBegin(frame)
            rr.ReadArchive(header)
            rr.Format(s.resolution[0], s.resolution[1], 1)
            rr.Display(display, driver, mode)
            rr.Projection(ri.PERSPECTIVE, {ri.FOV: camera.fov})
            rr.Transform(camera.world_to_camera())
            rr.WorldBegin()

        tmp = Path(path).with_name(f".{Path(path).name}.tmp-{os.getpid()}")
        try:
            with open(tmp, "wb") as f:
                size = self._write_body(f, prologue, stars, c, k, as_spheres, as_points)
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        return FrameInfo(
            spheres=int(as_spheres.sum()),
            points=int(as_points.sum()),
            culled=int((~vis).sum()),
            bytes=size,
        )

    def _write_body(
        self,
        f: BinaryIO,
        prologue: Callable[[ri.Ri], None],
        stars: Stars,
        c: npt.NDArray[np.float64],
        k: float,
        as_spheres: npt.NDArray[np.bool_],
        as_points: npt.NDArray[np.bool_],
    ) -> int:
        look = self.look
        size = f.write(self._rib(prologue))
        sp = np.flatnonzero(as_spheres)
        pos = stars.positions[sp].astype(np.float32)
        rad = stars.radii[sp]
        col = stars.colors[sp]
        cols: dict[str, Any] = {"x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "r": rad}
        rmax = float(rad.max()) if len(rad) else look.radius
        layers: list[tuple[Callable[[ri.Ri], None], int]] = [(self._surface_layer, _STAR)]
        if look.prominence:
            layers.append((lambda rr: self._prominence_layer(rr, rmax), _PROMINENCE))
        if look.glow:
            layers.append((self._glow_layer, _GLOW))
        for bind, handle in layers if len(sp) else []:
            size += f.write(self._rib(functools.partial(_block, bind=bind)))
            template = _LAYERS[handle]
            size += template.write(
                f, len(sp), **({"c": col} if "c" in template.names else {}), **cols
            )
            size += f.write(self._rib(lambda rr: rr.AttributeEnd()))
        if as_points.any():
            size += f.write(
                self._rib(lambda rr: self._points(rr, stars, as_points, c, k), binary=True)
            )
        if len(stars.black_holes):
            size += f.write(self._rib(lambda rr: self._black_holes(rr, stars)))
        size += f.write(self._rib(_epilogue))
        return size

    def _surface_layer(self, rr: ri.Ri) -> None:
        look = self.look
        params: dict[str, Any] = _floats(look.surface)
        params["uniform color basecolor"] = PALETTES[look.palette].basecolor
        rr.Surface("star_surface", params)
        rr.ShadingRate(look.shading_rate)

    def _prominence_layer(self, rr: ri.Ri, rmax: float) -> None:
        look = self.look
        rr.Opacity([look.prominence_opacity] * 3)
        rr.Surface("star_prominence", _floats(look.prominence_params))
        rr.Displacement("star_prominence_disp", _floats(look.displacement))
        km = float(look.displacement.get("Km", 0.15))
        bound = 1.1 * km * rmax * _DISPLACEMENT_REACH
        rr.Attribute("displacementbound", {"sphere": [bound], "coordinatesystem": ["world"]})
        rr.ShadingRate(look.shading_rate)

    def _glow_layer(self, rr: ri.Ri) -> None:
        look = self.look
        rr.Surface("star_glow", _floats(look.glow_params))
        rr.ShadingRate(look.glow_shading_rate)
        rr.Sides(look.glow_sides)

    def _points(
        self,
        rr: ri.Ri,
        stars: Stars,
        mask: npt.NDArray[np.bool_],
        cam: npt.NDArray[np.float64],
        k: float,
    ) -> None:
        look = self.look
        idx = np.flatnonzero(mask)
        p = stars.positions[idx].astype(np.float32)
        # World size of the smallest point drawn, at each star's depth.
        floor = _MIN_POINT_PIXELS * cam[idx, 2] / k
        d_star = 2.0 * stars.radii[idx] * (look.prominence_scale if look.prominence else 1.0)
        w_star = np.maximum(d_star, floor)
        dim = (d_star / w_star) ** 2
        rr.AttributeBegin()
        rr.Surface("constant")
        rr.Points(
            {
                ri.P: p,
                "varying float width": w_star.astype(np.float32),
                "varying color Cs": (stars.colors[idx] * dim[:, None]).astype(np.float32),
            }
        )
        rr.AttributeEnd()
        if look.glow:
            d_glow = 2.0 * stars.radii[idx] * look.glow_scale
            w_glow = np.maximum(d_glow, floor)
            rr.AttributeBegin()
            self._glow_layer(rr)
            rr.Points({ri.P: p, "varying float width": w_glow.astype(np.float32)})
            rr.AttributeEnd()

    def _black_holes(self, rr: ri.Ri, stars: Stars) -> None:
        rr.AttributeBegin()
        rr.Surface("constant")
        rr.Color([0, 0, 0])
        for p, r in zip(stars.black_holes, stars.black_hole_radii, strict=True):
            rr.AttributeBegin()
            rr.Translate(float(p[0]), float(p[1]), float(p[2]))
            rr.Scale(float(r), float(r), float(r))
            rr.ObjectInstance(_STAR)
            rr.AttributeEnd()
        rr.AttributeEnd()

    def close(self) -> None:
        """Removes the scratch file, if a failed write left it."""
        if self._scratch.exists():
            self._scratch.unlink()


def _block(rr: ri.Ri, bind: Callable[[ri.Ri], None]) -> None:
    rr.AttributeBegin()
    bind(rr)


def _epilogue(rr: ri.Ri) -> None:
    rr.WorldEnd()
    rr.FrameEnd()


def _floats(params: Mapping[str, float]) -> dict[str, float]:
    """Shader parameters with inline declarations, so no Declare is needed."""
    return {f"uniform float {k}": float(v) for k, v in params.items()}
