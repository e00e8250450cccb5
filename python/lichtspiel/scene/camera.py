"""Cameras and camera paths: where the movie looks from, frame by frame.

A `Camera` is a pinhole: position, look-at point, up vector and the field
of view (degrees, across the shorter image side, as RenderMan's
``Projection "perspective" "fov"``). `Camera.world_to_camera` is the matrix
the frame's RIB loads with ``Transform``; `Camera.project` is the same
projection in numpy (the scene builder uses it for level of detail and
culling, the tests to check where stars land in the picture).

A `CameraPath` gives the camera at movie time ``u`` in [0, 1] (first to last
frame), optionally looking at the particles of that frame. Presets:

- `Fixed`: one camera for the whole movie;
- `Orbit`: circles a centre at a fixed distance and elevation;
- `Follow`: keeps a fixed offset from the centre of mass of all stars or of
  one galaxy (smoothed over the path, so one star leaving does not shake
  the picture);
- `Keyframes`: cameras at given times, Catmull-Rom in between.

Examples
--------
>>> cam = Camera(position=(0, 0, -10), look_at=(0, 0, 0), up=(0, 1, 0), fov=40)
>>> xy, depth = cam.project([[0, 0, 0]], (100, 100))
>>> xy.tolist(), depth.tolist()
([[50.0, 50.0]], [10.0])
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from lichtspiel.scene.errors import SceneError

if TYPE_CHECKING:
    from lichtspiel.motion import FrameState

__all__ = ["Camera", "CameraPath", "Fixed", "Follow", "Keyframes", "Orbit", "centre_of_mass"]

Array = npt.NDArray[np.float64]
Vec3 = tuple[float, float, float]


def _vec(v: Sequence[float] | Array, what: str) -> Array:
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,) or not np.isfinite(a).all():
        raise SceneError(f"{what}: expected three finite numbers, found {v!r}")
    return a


@dataclass(frozen=True)
class Camera:
    """A pinhole camera. ``fov`` in degrees across the shorter image side."""

    position: Sequence[float] = (0.0, -60.0, 40.0)
    look_at: Sequence[float] = (0.0, 0.0, 0.0)
    up: Sequence[float] = (0.0, 0.0, 1.0)
    fov: float = 40.0

    def __post_init__(self) -> None:
        p = _vec(self.position, "camera position")
        t = _vec(self.look_at, "camera look_at")
        u = _vec(self.up, "camera up")
        if not 0 < self.fov < 180:
            raise SceneError(f"camera fov: expected degrees in (0, 180), found {self.fov}")
        f = t - p
        if np.linalg.norm(f) == 0:
            raise SceneError("camera: position and look_at are the same point")
        if np.linalg.norm(np.cross(f, u)) <= 1e-9 * np.linalg.norm(f) * np.linalg.norm(u):
            raise SceneError("camera: up is parallel to the viewing direction")

    def basis(self) -> tuple[Array, Array, Array]:
        """Right, up and forward unit vectors in world space."""
        p = np.asarray(self.position, np.float64)
        f = np.asarray(self.look_at, np.float64) - p
        f /= np.linalg.norm(f)
        r = np.cross(f, np.asarray(self.up, np.float64))
        r /= np.linalg.norm(r)
        return r, np.cross(r, f), f

    def world_to_camera(self) -> Array:
        """The 4x4 world-to-camera matrix in RenderMan's row-vector convention
        (``p_camera = p_world @ M``): x right, y up, z forward (camera space
        is left-handed, so the matrix has determinant -1)."""
        r, u, f = self.basis()
        p = np.asarray(self.position, np.float64)
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2] = r, u, f
        m[3, :3] = -p @ m[:3, :3]
        return m

    def to_camera(self, points: npt.ArrayLike) -> Array:
        """World points ``(N, 3)`` in camera space."""
        m = self.world_to_camera()
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        # Column by column rather than a BLAS matmul: (N, 3) @ (3, 3) gains
        # nothing from threads, and BLAS threads fight the renderer's.
        out = np.empty_like(pts)
        for j in range(3):
            out[:, j] = pts[:, 0] * m[0, j] + pts[:, 1] * m[1, j] + pts[:, 2] * m[2, j] + m[3, j]
        return out

    def pixel_scale(self, resolution: tuple[int, int]) -> float:
        """Pixels per unit of ``x / z`` in camera space (the focal length in pixels)."""
        return 0.5 * min(resolution) / math.tan(math.radians(self.fov) / 2)

    def project(self, points: npt.ArrayLike, resolution: tuple[int, int]) -> tuple[Array, Array]:
        """Raster positions ``(N, 2)`` (x right, y down, pixel centres at
        half-integers) and camera depths ``(N,)`` of world points.

        Points behind the camera get a negative depth and meaningless
        raster positions."""
        c = self.to_camera(points)
        w, h = resolution
        k = self.pixel_scale(resolution)
        z = c[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = 0.5 * w + k * c[:, 0] / z
            y = 0.5 * h - k * c[:, 1] / z
        return np.stack([x, y], axis=1), z


class CameraPath:
    """The camera over the movie: `camera` at time ``u`` in [0, 1]."""

    def camera(self, u: float, state: FrameState | None = None) -> Camera:
        """The camera at movie time ``u`` (0: first frame, 1: last)."""
        raise NotImplementedError

    def probes(self) -> int:
        """How many frame states, evenly spaced over the movie, `prepare`
        wants (0: the path does not look at the particles)."""
        return 0

    def prepare(self, states: Sequence[FrameState]) -> None:
        """Called once with `probes` of the movie's frame states, evenly
        spaced, first and last included, before any `camera` call."""


@dataclass
class Fixed(CameraPath):
    """The same camera in every frame."""

    view: Camera = field(default_factory=Camera)

    def camera(self, u: float, state: FrameState | None = None) -> Camera:
        return self.view


@dataclass
class Orbit(CameraPath):
    """Circles ``centre`` at ``distance``, ``elevation`` degrees above the
    plane normal to ``axis``, starting at ``azimuth`` and making ``turns``
    revolutions over the movie; with ``end_distance`` the distance changes
    evenly to that by the last frame (a slow zoom). A ``centre`` of None is
    the centre of mass of the first frame (see `CameraPath.prepare`)."""

    centre: Sequence[float] | None = (0.0, 0.0, 0.0)
    distance: float = 80.0
    elevation: float = 30.0
    azimuth: float = -90.0
    turns: float = 0.25
    fov: float = 40.0
    axis: Sequence[float] = (0.0, 0.0, 1.0)
    end_distance: float | None = None

    def __post_init__(self) -> None:
        for d in (self.distance, self.end_distance):
            if d is not None and not d > 0:
                raise SceneError(f"orbit distance: expected a positive number, found {d}")
        if self.centre is not None:
            _vec(self.centre, "orbit centre")
        if np.linalg.norm(_vec(self.axis, "orbit axis")) == 0:
            raise SceneError("orbit axis: must not be zero")

    def probes(self) -> int:
        return 1 if self.centre is None else 0

    def prepare(self, states: Sequence[FrameState]) -> None:
        if self.centre is None and states:
            self.centre = tuple(float(x) for x in centre_of_mass(states[0]))

    def camera(self, u: float, state: FrameState | None = None) -> Camera:
        a = np.asarray(self.axis, np.float64)
        a /= np.linalg.norm(a)
        # Two unit vectors spanning the orbit plane.
        helper = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
        e1 = np.cross(a, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(a, e1)
        phi = math.radians(self.azimuth + 360.0 * self.turns * u)
        el = math.radians(self.elevation)
        d = math.cos(el) * (math.cos(phi) * e1 + math.sin(phi) * e2) + math.sin(el) * a
        c = np.asarray(self.centre if self.centre is not None else (0.0, 0.0, 0.0), np.float64)
        dist = self.distance
        if self.end_distance is not None:
            dist += (self.end_distance - self.distance) * u
        return Camera(tuple(c + dist * d), tuple(c), tuple(a), self.fov)


def centre_of_mass(state: FrameState, mask: npt.NDArray[np.bool_] | None = None) -> Array:
    """Centre of the particles of ``state`` (those in ``mask``), weighted by
    mass where the state carries masses and by the fade weights."""
    attrs: Any = state.attributes
    if mask is None:
        mask = np.ones(len(state.ids), bool)
    w = np.asarray(state.weights, np.float64)[mask]
    if "masses" in attrs:
        w = w * np.asarray(attrs["masses"], np.float64)[mask]
    if not len(w):
        return np.zeros(3)
    if w.sum() <= 0:
        w = np.ones(len(w))
    return np.asarray(np.average(state.positions[mask], axis=0, weights=w), np.float64)


def _catmull_rom(keys: Array, times: Array, u: float) -> Array:
    """Catmull-Rom (non-uniform tangents) through ``keys`` at ``times``."""
    if len(keys) == 1:
        return np.array(keys[0], np.float64)
    k = int(np.clip(np.searchsorted(times, u, side="right") - 1, 0, len(times) - 2))
    t0, t1 = times[k], times[k + 1]
    s = float(np.clip((u - t0) / (t1 - t0), 0.0, 1.0))
    h = t1 - t0

    def tangent(i: int) -> Array:
        lo, hi = max(i - 1, 0), min(i + 1, len(keys) - 1)
        return np.asarray((keys[hi] - keys[lo]) / (times[hi] - times[lo]), np.float64)

    m0, m1 = tangent(k), tangent(k + 1)
    s2, s3 = s * s, s * s * s
    return np.asarray(
        (2 * s3 - 3 * s2 + 1) * keys[k]
        + (s3 - 2 * s2 + s) * h * m0
        + (3 * s2 - 2 * s3) * keys[k + 1]
        + (s3 - s2) * h * m1,
        np.float64,
    )


@dataclass
class Keyframes(CameraPath):
    """Cameras at movie times ``times`` (increasing, in [0, 1]); positions and
    look-at points follow Catmull-Rom splines, up and fov are blended."""

    times: Sequence[float] = (0.0,)
    views: Sequence[Camera] = (Camera(),)

    def __post_init__(self) -> None:
        if len(self.times) != len(self.views) or not self.views:
            raise SceneError("camera keyframes: one time per keyframe, at least one keyframe")
        t = np.asarray(self.times, np.float64)
        if (np.diff(t) <= 0).any():
            raise SceneError(f"camera keyframes: times must increase, found {list(self.times)}")

    def camera(self, u: float, state: FrameState | None = None) -> Camera:
        t = np.asarray(self.times, np.float64)
        pos = _catmull_rom(np.array([v.position for v in self.views], np.float64), t, u)
        look = _catmull_rom(np.array([v.look_at for v in self.views], np.float64), t, u)
        up = _catmull_rom(np.array([v.up for v in self.views], np.float64), t, u)
        fov = float(np.interp(u, t, [v.fov for v in self.views]))
        return Camera(tuple(pos), tuple(look), tuple(up), fov)


@dataclass
class Follow(CameraPath):
    """Stays at ``offset`` from the centre of mass of the stars (``galaxy``
    None) or of one galaxy (its index in the per-particle ``galaxy_column``).

    The centre is measured on the frame states given to `prepare` and
    followed along a Catmull-Rom spline through them, so the camera moves
    smoothly even where stars stream away in tidal tails."""

    offset: Sequence[float] = (0.0, -60.0, 40.0)
    up: Sequence[float] = (0.0, 0.0, 1.0)
    fov: float = 40.0
    galaxy: int | None = None
    galaxy_column: str = "Galaxy"
    _times: Array = field(default_factory=lambda: np.zeros(0), init=False, repr=False)
    _centres: Array = field(default_factory=lambda: np.zeros((0, 3)), init=False, repr=False)

    def centre(self, state: FrameState) -> Array:
        """Mass-weighted centre of the followed particles in ``state``."""
        attrs: Any = state.attributes
        mask = np.ones(len(state.ids), bool)
        if self.galaxy is not None:
            if self.galaxy_column not in attrs:
                raise SceneError(
                    f"camera follow: the snapshots have no column "
                    f"{self.galaxy_column!r} to tell galaxies apart "
                    f"(have: {', '.join(sorted(attrs)) or 'none'})"
                )
            mask = np.asarray(attrs[self.galaxy_column]) == self.galaxy
            if not mask.any():
                raise SceneError(
                    f"camera follow: no particle of galaxy {self.galaxy} "
                    f"in column {self.galaxy_column!r}"
                )
        return centre_of_mass(state, mask)

    def probes(self) -> int:
        return 64

    def prepare(self, states: Sequence[FrameState]) -> None:
        if not states:
            return
        n = len(states)
        self._times = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
        self._centres = np.array([self.centre(s) for s in states])

    def camera(self, u: float, state: FrameState | None = None) -> Camera:
        if len(self._centres):
            c = _catmull_rom(self._centres, self._times, u)
        elif state is not None:
            c = self.centre(state)
        else:
            c = np.zeros(3)
        off = _vec(self.offset, "camera offset")
        return Camera(tuple(c + off), tuple(c), tuple(self.up), self.fov)
