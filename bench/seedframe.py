"""The seed paper's frame, rendered by lichtspiel and by Mitsuba 3.

14000 stars, each three concentric spheres (opaque star r, prominence 1.3 r
at opacity 0.5, glow 25 r at opacity 0.02 0.02 0.03), 768x768, PixelSamples
3 3, gaussian 2 2, constant shading. Both renderers run in this process run
on the same spheres at the same samples per pixel; each in its own process,
so that its peak RSS is its own. Also prints how lichtspiel's time and
memory grow from 1400 to 14000 (and, with --large, 140000) stars.

Mitsuba (PyPI ``mitsuba``) renders the spheres with a ``mask`` BSDF (the
opacity) over a ``diffuse`` one, lit by a constant environment, with the
``path`` integrator (the ``direct`` one leaves masked spheres opaque). Its
llvm variant needs Debian's libLLVM 19 (``DRJIT_LIBLLVM_PATH``); without it
the scalar variant runs, which is much slower, and the report says so.

Usage: ``python bench/seedframe.py [--stars 14000] [--large] [--no-mitsuba]``
"""

from __future__ import annotations

import argparse
import glob
import itertools
import json
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import seedscene
from benchutil import timed, timed_cpu

RENDER = (
    "import sys, json; from lichtspiel import render; "
    "r = render.render_file(sys.argv[1]); "
    "print(json.dumps({'errors': r.errors[:3], 'stats': r.frames[0].stats}))"
)

MITSUBA = r"""
import sys, json, time, os
import numpy as np
sys.path.insert(0, sys.argv[3])
import seedscene
import mitsuba as mi
variant = sys.argv[2]
mi.set_variant(variant)
pos, radius, colour = seedscene.star_cloud(int(sys.argv[1]))
shapes = {}
for i, (p, r, c) in enumerate(zip(pos, radius, colour)):
    for k, (scale, op) in enumerate([(1.0, 1.0), (1.3, 0.5), (25.0, 0.02)]):
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": c.tolist()}}
        if op < 1.0:
            bsdf = {"type": "mask", "opacity": op, "material": bsdf}
        shapes[f"s{i}_{k}"] = {
            "type": "sphere", "center": p.tolist(), "radius": float(r * scale), "bsdf": bsdf,
        }
scene = {
    "type": "scene",
    "integrator": {"type": "path", "max_depth": 2048},
    "sensor": {
        "type": "perspective", "fov": 40, "fov_axis": "smaller",
        "to_world": mi.ScalarTransform4f().look_at(
            origin=[0, 26, -15], target=[0, 0, 0], up=[0, 0.5, 0.866]),
        "film": {"type": "hdrfilm", "width": 768, "height": 768, "rfilter": {"type": "gaussian"}},
        "sampler": {"type": "independent", "sample_count": 9},
    },
    "env": {"type": "constant", "radiance": 1.0},
}
scene.update(shapes)
t0 = time.perf_counter()
s = mi.load_dict(scene)
img = mi.render(s)
np.asarray(img)
print(json.dumps({"seconds": time.perf_counter() - t0, "variant": variant}))
"""


def lichtspiel(
    n: int, d: Path, repeat: int = 1
) -> list[tuple[float, float, float, dict[str, float]]]:
    """Writes the frame of `n` stars and renders it `repeat` times: (wall,
    peak RSS, CPU seconds, statistics) per run, fastest first."""
    rib = d / f"seed{n}.rib"
    seedscene.write_frame(rib, n)
    return sorted((render_once(rib) for _ in range(repeat)), key=lambda r: r[0])


def render_once(rib: Path) -> tuple[float, float, float, dict[str, float]]:
    dt, rss, cpu, out = timed_cpu([sys.executable, "-c", RENDER, str(rib)])
    info = json.loads(out)
    if info["errors"]:
        raise RuntimeError(f"lichtspiel reported errors: {info['errors']}")
    return dt, rss, cpu, info["stats"]


def mitsuba_variant() -> tuple[str, dict[str, str]]:
    env = dict(os.environ)
    libs = glob.glob("/usr/lib/*/libLLVM.so.19*") + glob.glob("/usr/lib/llvm-19/lib/libLLVM*.so*")
    if libs:
        env["DRJIT_LIBLLVM_PATH"] = sorted(libs)[0]
        return "llvm_ad_rgb", env
    return "scalar_rgb", env


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stars", type=int, default=14000)
    ap.add_argument("--large", action="store_true", help="also render 140000 stars")
    ap.add_argument("--no-mitsuba", action="store_true")
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        metavar="N",
        help="render the main frame N times and report min / median / max wall "
        "(the median is the one compared); for a host whose load changes",
    )
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error("--repeat takes a positive count")
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        cores = os.cpu_count()
        print(f"lichtspiel, seed frame (768x768, 3x3 samples, gaussian 2 2), {cores} cores")
        scales = [args.stars // 10, args.stars] + ([args.stars * 10] if args.large else [])
        rows = []
        for n in scales:
            runs = lichtspiel(n, d, args.repeat if n == args.stars else 1)
            # The median run (the upper one of an even count) stands for them.
            dt, _, _, st = runs[len(runs) // 2]
            rss = max(r[1] for r in runs)
            rows.append((n, dt, rss))
            print(
                f"  {n:7d} stars: {dt:7.2f} s wall (render {st['seconds']:.2f} s), peak RSS "
                f"{rss:6.0f} MiB, {int(st['micropolygons'])} micropolygons, "
                f"{int(st['visible_points'])} visible points"
            )
            if len(runs) > 1:
                cpu = sorted(r[2] for r in runs)[len(runs) // 2]
                print(
                    f"           {len(runs)} runs: min {runs[0][0]:.2f} s, median {dt:.2f} s, "
                    f"max {runs[-1][0]:.2f} s; median CPU {cpu:.2f} s (all threads, "
                    f"{cpu / (cores or 1):.2f} s per core); load average now "
                    f"{os.getloadavg()[0]:.1f}"
                )
        for (n0, t0, m0), (n1, t1, m1) in itertools.pairwise(rows):
            print(
                f"  {n0} -> {n1} stars: time x{t1 / t0:.1f}, memory x{m1 / m0:.1f} "
                f"(linear would be x{n1 / n0:.0f})"
            )
        if args.no_mitsuba:
            return
        try:
            import mitsuba  # noqa: F401
        except ImportError:
            print("Mitsuba 3 is not installed (pip install mitsuba); no peer timing")
            return
        variant, env = mitsuba_variant()
        here = str(Path(__file__).parent)
        dt, rss, out = timed(
            [sys.executable, "-c", MITSUBA, str(args.stars), variant, here], env=env
        )
        mi = json.loads(out)
        ours = rows[1][1]
        print(
            f"Mitsuba 3 ({mi['variant']}), {args.stars} stars, 9 spp: {dt:.2f} s wall "
            f"(render {mi['seconds']:.2f} s), peak RSS {rss:.0f} MiB"
        )
        print(f"ratio lichtspiel / Mitsuba wall time: {ours / dt:.2f}")


if __name__ == "__main__":
    main()
