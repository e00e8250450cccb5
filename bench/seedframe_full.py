"""The seed frame end to end with the real look, against py-sphviewer.

lichtspiel: 14000 stars (``seedscene.star_cloud``), each the seed's three
spheres with the shipped shaders (``star_surface``; ``star_prominence`` +
``star_prominence_disp``; ``star_glow`` at 25x the radius), 768x768,
PixelSamples 3 3, gaussian 2 2, written by the scene builder
(`lichtspiel.scene.FrameWriter`) and rendered in the same process: the time
includes the RIB. Level of detail is off, so every star is spheres.

Also: RIB generation for 1e6 stars (all spheres, and with level of
detail), against writing the same per-star requests with one `lichtspiel.ri`
call each (measured on 20000 stars and scaled).

Peer: py-sphviewer 1.2.4 (SPH splatting, 32 neighbours) rendering the same
positions at 768x768, smoothing lengths included. It builds against numpy 2
with ``CFLAGS="-DPyArray_FLOAT=NPY_FLOAT -DPyArray_DOUBLE=NPY_DOUBLE
-DNPY_OWNDATA=NPY_ARRAY_OWNDATA" pip install --no-build-isolation
py-sphviewer==1.2.4``. Each renderer runs in its own process (wall time and
peak RSS from wait4), in this one run.

Usage: ``python bench/seedframe_full.py [--stars 14000] [--rib-stars 1000000]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import numpy as np

import seedscene
from benchutil import timed
from lichtspiel import ri
from lichtspiel.scene import Camera, FrameWriter, RenderSettings, StarLook, Stars

#: The seed benchmark's view (bench/seedframe.py's Mitsuba camera).
CAMERA = Camera(
    position=(0.0, 26.0, -15.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 0.5, 0.866), fov=40.0
)


def _stars(n: int) -> Stars:
    pos, rad, col = seedscene.star_cloud(n)
    return Stars(
        positions=pos.astype(np.float64),
        radii=rad,
        colors=col,
        ids=np.arange(1, n + 1, dtype=np.uint64),
    )


def one_lichtspiel(n: int, d: Path) -> dict[str, float]:
    from lichtspiel import render

    stars = _stars(n)
    c0 = time.process_time()
    t0 = time.perf_counter()
    # The seed's colours as they are; every star as its three spheres.
    fw = FrameWriter(d, StarLook(lod_pixels=0.0, brightness=1.0), RenderSettings())
    fw.write(d / "seed.rib", stars, CAMERA, os.fspath(d / "seed.png"))
    t1 = time.perf_counter()
    result = render.render_file(d / "seed.rib")
    t2 = time.perf_counter()
    cpu = time.process_time() - c0
    if result.errors:
        raise SystemExit(f"lichtspiel reported errors: {result.errors[:3]}")
    st = result.frames[0].stats
    return {
        "rib": t1 - t0,
        "render": t2 - t1,
        "total": t2 - t0,
        "cpu": cpu,
        "micropolygons": st["micropolygons"],
        "visible_points": st["visible_points"],
    }


def one_sphviewer(n: int) -> dict[str, float]:
    import sphviewer

    pos, _, _ = seedscene.star_cloud(n)
    t0 = time.perf_counter()
    c0 = time.process_time()
    p = sphviewer.Particles(pos.astype(np.float64), np.ones(n), nb=32)
    t1 = time.perf_counter()
    scene = sphviewer.Scene(p)
    # Distance 30, tilted 60 degrees: the lichtspiel camera's view.
    scene.update_camera(
        x=0, y=0, z=0, r=30, t=60, p=0, roll=0, zoom=1, xsize=768, ysize=768, extent=None
    )
    img = sphviewer.Render(scene).get_image()
    t2 = time.perf_counter()
    assert img.shape == (768, 768)
    return {
        "smoothing": t1 - t0,
        "render": t2 - t1,
        "total": t2 - t0,
        "cpu": time.process_time() - c0,
    }


def rib_speed(n: int, d: Path) -> dict[str, float]:
    rng = np.random.default_rng(2)
    stars = Stars(
        positions=rng.normal(0, 4, (n, 3)),
        radii=rng.uniform(0.01, 0.03, n).astype(np.float32),
        colors=rng.uniform(0.5, 1, (n, 3)).astype(np.float32),
        ids=np.arange(1, n + 1, dtype=np.uint64),
    )
    cam = Camera(position=(0.0, -40.0, 20.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0))
    out: dict[str, float] = {}
    # Three writes each: this machine's kernel spends a second or more of
    # system time on the first 150 MB a process writes (plain Python writing
    # the same bytes shows it too), so the first and the best are both shown.
    for name, lod in (("spheres", 0.0), ("lod", 0.5)):
        fw = FrameWriter(d, StarLook(lod_pixels=lod), RenderSettings())
        for k in range(3):
            t0, c0 = time.perf_counter(), time.process_time()
            info = fw.write(d / f"big_{name}.rib", stars, cam, "big.png")
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            if k == 0:
                out[f"{name}_first_seconds"] = wall
            if k == 0 or wall < out[f"{name}_seconds"]:
                out[f"{name}_seconds"], out[f"{name}_cpu"] = wall, cpu
            out[f"{name}_mib"] = info.bytes / 2**20
            out[f"{name}_as_points"] = info.points
            (d / f"big_{name}.rib").unlink()
    # The same per-star requests through the RI API, one call each.
    m = 20000
    r = ri.Ri()
    t0 = time.perf_counter()
    with r.begin(d / "calls.rib", binary=True):
        p, rad, col = stars.positions[:m], stars.radii[:m], stars.colors[:m]
        for handle in (1, 2, 3):
            for i in range(m):
                r.AttributeBegin()
                r.Translate(float(p[i, 0]), float(p[i, 1]), float(p[i, 2]))
                s = float(rad[i])
                r.Scale(s, s, s)
                if handle != 3:
                    r.Color(col[i])
                r.ObjectInstance(handle)
                r.AttributeEnd()
    out["ri_calls_seconds"] = (time.perf_counter() - t0) * n / m
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stars", type=int, default=14000)
    ap.add_argument("--rib-stars", type=int, default=1_000_000)
    ap.add_argument("--one", choices=["lichtspiel", "sphviewer", "rib"], help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        with tempfile.TemporaryDirectory() as tmp:
            if args.one == "lichtspiel":
                res = one_lichtspiel(args.stars, Path(tmp))
            elif args.one == "sphviewer":
                res = one_sphviewer(args.stars)
            else:
                res = rib_speed(args.rib_stars, Path(tmp))
        print(json.dumps(res))
        return
    me = [
        sys.executable,
        __file__,
        "--stars",
        str(args.stars),
        "--rib-stars",
        str(args.rib_stars),
        "--one",
    ]
    print(
        f"seed frame: {args.stars} stars, 3 spheres each with the seed shaders, 768x768, "
        f"3x3 samples, {os.cpu_count()} cores"
    )
    wall, rss, out = timed([*me, "lichtspiel"])
    ls = json.loads(out)
    print(
        f"  lichtspiel: {wall:.2f} s wall ({ls['total']:.2f} s in process: RIB "
        f"{ls['rib']:.3f} s, render {ls['render']:.2f} s), peak RSS {rss:.0f} MiB, "
        f"{int(ls['micropolygons'])} micropolygons, {int(ls['visible_points'])} visible points"
    )
    # CPU seconds do not grow when other processes share the cores.
    print(
        f"    CPU {ls['cpu']:.1f} s (all threads); on {os.cpu_count()} idle cores about "
        f"{ls['cpu'] / (os.cpu_count() or 1):.1f} s wall; load average now "
        f"{os.getloadavg()[0]:.1f}"
    )
    try:
        import sphviewer  # noqa: F401
    except ImportError:
        print("  py-sphviewer is not installed (see this file's docstring); no peer timing")
    else:
        pwall, prss, pout = timed([*me, "sphviewer"])
        ps = json.loads(pout)
        print(
            f"  py-sphviewer: {pwall:.2f} s wall ({ps['total']:.2f} s in process: smoothing "
            f"lengths {ps['smoothing']:.2f} s, render {ps['render']:.2f} s), peak RSS "
            f"{prss:.0f} MiB"
        )
        print(
            f"  ratio lichtspiel / py-sphviewer: wall {wall / pwall:.1f}, "
            f"in process {ls['total'] / ps['total']:.1f}, CPU {ls['cpu'] / ps['cpu']:.1f} "
            "(py-sphviewer splats density; lichtspiel shades 42000 spheres)"
        )
    _, _, rout = timed([*me, "rib"])
    rs = json.loads(rout)
    n = args.rib_stars
    print(
        f"RIB for {n} stars (best of 3; first write in brackets): all spheres "
        f"{rs['spheres_seconds']:.2f} s wall [{rs['spheres_first_seconds']:.2f} s], "
        f"{rs['spheres_cpu']:.2f} s CPU ({rs['spheres_mib']:.0f} MiB); with level of detail "
        f"{rs['lod_seconds']:.2f} s wall [{rs['lod_first_seconds']:.2f} s], "
        f"{rs['lod_cpu']:.2f} s CPU ({rs['lod_mib']:.0f} MiB, "
        f"{int(rs['lod_as_points'])} stars as points)"
    )
    print(
        f"  one RI call per request instead: {rs['ri_calls_seconds']:.1f} s (scaled from "
        f"20000 stars); ratio {rs['ri_calls_seconds'] / rs['spheres_seconds']:.0f}x"
    )


if __name__ == "__main__":
    main()
