"""The seed paper's frame: 14000 stars, each three concentric spheres.

Shared by the seed-frame benchmark and by tests: writes the RIB of one frame
with ``lichtspiel.ri`` (a galaxy-like cloud of stars: an exponential disc
plus a bulge, seen at an angle).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from lichtspiel import ri


def star_cloud(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions (n, 3), radii (n,) and colours (n, 3) of a disc galaxy."""
    rng = np.random.default_rng(seed)
    nb = n // 5
    nd = n - nb
    r = rng.exponential(3.0, nd)
    phi = rng.uniform(0, 2 * np.pi, nd)
    disc = np.stack([r * np.cos(phi), r * np.sin(phi), rng.normal(0, 0.25, nd)], axis=1)
    bulge = rng.normal(0, 1.0, (nb, 3))
    pos = np.concatenate([disc, bulge]).astype(np.float32)
    radius = rng.uniform(0.01, 0.03, n).astype(np.float32)
    t = rng.uniform(0, 1, n)
    colour = np.stack([0.8 + 0.2 * t, 0.7 + 0.2 * t, 1.0 - 0.4 * t], axis=1).astype(np.float32)
    return pos, radius, colour


def write_stars(pos: np.ndarray, radius: np.ndarray, colour: np.ndarray) -> None:
    """Writes each star's three spheres: opaque star, prominence (1.3 r,
    semi-transparent) and glow (25 r, opacity 0.02 0.02 0.03)."""
    for p, r, c in zip(pos, radius, colour, strict=True):
        ri.AttributeBegin()
        ri.Translate(float(p[0]), float(p[1]), float(p[2]))
        ri.Color(c.tolist())
        ri.Opacity([1, 1, 1])
        ri.Sphere(float(r), -float(r), float(r), 360)
        ri.Opacity([0.5, 0.5, 0.5])
        r1 = 1.3 * float(r)
        ri.Sphere(r1, -r1, r1, 360)
        ri.Opacity([0.02, 0.02, 0.03])
        ri.ShadingRate(16)
        r2 = 25 * float(r)
        ri.Sphere(r2, -r2, r2, 360)
        ri.AttributeEnd()


def write_world(path: Path, world: Callable[[], object], res: int = 768, samples: int = 3) -> None:
    """Writes the frame's options and camera, then what ``world`` writes
    between WorldBegin and WorldEnd (under a constant surface)."""
    ri.Begin(str(path))
    ri.Format(res, res, 1)
    ri.PixelSamples(samples, samples)
    ri.PixelFilter("gaussian", 2, 2)
    ri.Display(str(path.with_suffix(".png")), "png", "rgba")
    ri.Projection(ri.PERSPECTIVE, {ri.FOV: 40})
    ri.Translate(0, 0, 30)
    ri.Rotate(-60, 1, 0, 0)
    ri.WorldBegin()
    ri.Surface("constant")
    world()
    ri.WorldEnd()
    ri.End()


def write_frame(path: Path, n: int = 14000, res: int = 768, samples: int = 3) -> None:
    """Writes the frame of ``n`` stars (see [`write_stars`])."""
    write_world(path, lambda: write_stars(*star_cloud(n)), res, samples)


if __name__ == "__main__":
    import sys

    write_frame(Path(sys.argv[1]), int(sys.argv[2]) if len(sys.argv) > 2 else 14000)
