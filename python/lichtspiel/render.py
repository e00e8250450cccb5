"""Rendering RIB files with lichtspiel's REYES renderer.

Examples
--------
>>> import tempfile, os
>>> from lichtspiel import render
>>> d = tempfile.mkdtemp()
>>> rib = os.path.join(d, "s.rib")
>>> with open(rib, "w") as f:
...     _ = f.write('Format 32 32 1 Display "s" "framebuffer" "rgba" '
...                 'WorldBegin Surface "constant" Sphere 1 -1 1 360 WorldEnd')
>>> result = render.render_file(rib)
>>> result.errors
[]
>>> frame = result.frames[0]
>>> frame.rgba.shape
(32, 32, 4)
>>> round(float(frame.rgba[16, 16, 3]), 3)
1.0
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

from lichtspiel import _core

if TYPE_CHECKING:
    # Only for the annotations: rendering to files needs no numpy, and
    # importing it costs a tenth of a second and starts its BLAS threads.
    import numpy as np
    import numpy.typing as npt

__all__ = ["Frame", "RenderResult", "render_file"]


@dataclass(frozen=True)
class Frame:
    """One rendered frame.

    Attributes
    ----------
    number
        The number given to ``FrameBegin`` (0 without one).
    resolution
        The full image size ``(width, height)``.
    origin
        Top-left pixel of the rendered (crop) window in the image.
    rgba
        Premultiplied color and alpha of the window, float32 ``(h, w, 4)``,
        before exposure and quantization.
    z
        Camera depth of the nearest opaque surface, ``(h, w)``; ``inf``
        where there is none.
    displays
        The displays written: dicts with ``name``, ``type``, ``mode`` and,
        for ``"framebuffer"`` displays, ``pixels``.
    stats
        Seconds and counts (grids, micropolygons, visible points ...).
    statistics
        The level of ``Option "statistics" "endofframe"``.
    """

    number: int
    resolution: tuple[int, int]
    origin: tuple[int, int]
    displays: list[dict[str, Any]]
    stats: dict[str, float]
    statistics: int = 0
    # The window's (height, width) and its pixels as native float32 bytes,
    # viewed as numpy arrays on first use (so that rendering to files does
    # not import numpy).
    shape: tuple[int, int] = (0, 0)
    rgba_bytes: bytearray = field(default_factory=bytearray, repr=False)
    z_bytes: bytearray = field(default_factory=bytearray, repr=False)

    @cached_property
    def rgba(self) -> npt.NDArray[np.float32]:
        """Premultiplied color and alpha, float32 ``(h, w, 4)``."""
        import numpy as np

        return np.frombuffer(self.rgba_bytes, dtype=np.float32).reshape(*self.shape, 4)

    @cached_property
    def z(self) -> npt.NDArray[np.float32]:
        """Nearest opaque depth, float32 ``(h, w)``."""
        import numpy as np

        return np.frombuffer(self.z_bytes, dtype=np.float32).reshape(self.shape)


@dataclass(frozen=True)
class RenderResult:
    """The frames of a RIB file and the errors met while reading it."""

    frames: list[Frame] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether there were no errors."""
        return not self.errors


def render_file(
    path: str | os.PathLike[str],
    *,
    threads: int = 0,
    crop: Sequence[float] | None = None,
    resolution: tuple[int, int] | None = None,
    allow_procedurals: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> RenderResult:
    """Render every frame of a RIB file to the displays it names.

    Parameters
    ----------
    path
        The RIB file (ASCII, binary or gzip).
    threads
        Worker threads; 0 uses every core. The pixels do not depend on it.
    crop
        ``(xmin, xmax, ymin, ymax)`` in NDC, overriding ``CropWindow``.
    resolution
        ``(width, height)``, overriding ``Format``.
    allow_procedurals
        Let ``Procedural "RunProgram"`` and ``"DynamicLoad"`` run code.
    progress
        Called as ``progress(buckets_done, buckets_total)`` during each frame.
    """
    c = None if crop is None else (float(crop[0]), float(crop[1]), float(crop[2]), float(crop[3]))
    if crop is not None and len(crop) != 4:
        raise ValueError("crop takes four numbers: xmin xmax ymin ymax")
    raw, errors = _core.render_file(
        os.fspath(path), threads, c, resolution, allow_procedurals, progress
    )
    frames = [
        Frame(
            number=f["number"],
            resolution=tuple(f["resolution"]),
            origin=tuple(f["origin"]),
            displays=f["displays"],
            stats=f["stats"],
            statistics=f["statistics"],
            shape=tuple(f["shape"]),
            rgba_bytes=f["rgba"],
            z_bytes=f["z"],
        )
        for f in raw
    ]
    return RenderResult(frames, errors)
