"""The seed frame's stars through each kind of procedural, against the
same stars written inline.

The 14000 stars (three spheres each, as in ``seedframe.py``) are cut into
64 cells of the sky, and one frame is rendered four ways, each in its own
process (wall time, CPU, peak RSS):

- ``inline``: every star in the RIB file (the peer: the plain path);
- ``DelayedReadArchive``: one archive file per cell, read when a bucket
  reaches the cell's bound;
- ``RunProgram``: a Python helper writes each cell's RIB on request;
- ``DynamicLoad``: a C plugin (``bench/plugins/stars.c``, built here with
  ``cc``) reads the cell's stars from a binary file and makes the spheres
  with Ri calls: no RIB text at all.

All four must give the same image bytes; the ratios to ``inline`` are
printed. Usage: ``python bench/procedurals.py [--stars N] [--repeat N]``.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

import lichtspiel
import seedscene
from benchutil import timed_cpu
from lichtspiel import ri

HELPER = r"""
import sys
import numpy as np
stars = np.load(sys.argv[1])
cells = np.load(sys.argv[2])
out = sys.stdout.buffer
f = lambda x: format(float(x), ".9g")
for line in sys.stdin:
    k = int(line.split()[1])
    parts = []
    for s in stars[cells[k] : cells[k + 1]]:
        x, y, z, r, cr, cg, cb = s
        r1, r2 = np.float32(1.3 * float(r)), np.float32(25.0 * float(r))
        parts.append(
            f"AttributeBegin\nTranslate {f(x)} {f(y)} {f(z)}\nColor {f(cr)} {f(cg)} {f(cb)}\n"
            f"Opacity 1 1 1\nSphere {f(r)} {f(-r)} {f(r)} 360\nOpacity 0.5 0.5 0.5\n"
            f"Sphere {f(r1)} {f(-r1)} {f(r1)} 360\nOpacity 0.02 0.02 0.03\nShadingRate 16\n"
            f"Sphere {f(r2)} {f(-r2)} {f(r2)} 360\nAttributeEnd\n"
        )
    out.write("".join(parts).encode() + b"\377")
    out.flush()
"""

RENDER = (
    "import sys; from lichtspiel import render; "
    "r = render.render_file(sys.argv[1], allow_procedurals=True); "
    "sys.exit(1 if r.errors else 0)"
)


def cells(n: int, grid: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """The stars as float32 records (x y z r r g b), sorted into `grid` x
    `grid` cells of x and y, and where each cell starts (grid^2 + 1)."""
    pos, radius, colour = seedscene.star_cloud(n)
    stars = np.concatenate([pos, radius[:, None], colour], axis=1).astype(np.float32)
    q = [np.quantile(pos[:, a], np.linspace(0, 1, grid + 1)[1:-1]) for a in (0, 1)]
    cell = np.searchsorted(q[0], pos[:, 0]) * grid + np.searchsorted(q[1], pos[:, 1])
    order = np.argsort(cell, kind="stable")
    starts = np.searchsorted(cell[order], np.arange(grid * grid + 1))
    return stars[order], starts


def bound(stars: np.ndarray) -> list[float]:
    """A cell's object-space bound, glows (25 r) included."""
    if len(stars) == 0:
        return [0, 0, 0, 0, 0, 0]
    g = 25.0 * stars[:, 3:4]
    lo, hi = (stars[:, :3] - g).min(0), (stars[:, :3] + g).max(0)
    return [float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]), float(lo[2]), float(hi[2])]


def write_stars(stars: np.ndarray) -> None:
    """The stars of float32 records (x y z r r g b), as the seed frame has them."""
    seedscene.write_stars(stars[:, :3], stars[:, 3], stars[:, 4:])


def scenes(d: Path, n: int) -> dict[str, Path]:
    stars, starts = cells(n)
    ncell = len(starts) - 1
    chunks = [stars[starts[k] : starts[k + 1]] for k in range(ncell)]
    out = {}
    out["inline"] = d / "inline.rib"
    seedscene.write_world(out["inline"], lambda: write_stars(stars))
    for k, c in enumerate(chunks):
        ri.Begin(str(d / f"cell{k}.rib"))
        write_stars(c)
        ri.End()
    out["DelayedReadArchive"] = d / "archives.rib"
    seedscene.write_world(
        out["DelayedReadArchive"],
        lambda: [
            ri.Procedural(ri.DELAYEDREADARCHIVE, [str(d / f"cell{k}.rib")], bound(c))
            for k, c in enumerate(chunks)
            if len(c)
        ],
    )
    np.save(d / "stars.npy", stars)
    np.save(d / "starts.npy", starts)
    (d / "helper.py").write_text(HELPER)
    command = f"{sys.executable} {d / 'helper.py'} {d / 'stars.npy'} {d / 'starts.npy'}"
    out["RunProgram"] = d / "program.rib"
    seedscene.write_world(
        out["RunProgram"],
        lambda: [
            ri.Procedural(ri.RUNPROGRAM, [command, str(k)], bound(c))
            for k, c in enumerate(chunks)
            if len(c)
        ],
    )
    stars.tofile(d / "stars.f32")
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc:
        src = Path(__file__).parent / "plugins" / "stars.c"
        so = d / "stars.so"
        cmd = [cc, "-shared", "-fPIC", "-O2", "-I", lichtspiel.include_dir(), "-o", so, src]
        subprocess.run(cmd, check=True)
        out["DynamicLoad"] = d / "plugin.rib"
        seedscene.write_world(
            out["DynamicLoad"],
            lambda: [
                ri.Procedural(
                    ri.DYNAMICLOAD,
                    [str(so), f"{d / 'stars.f32'} {starts[k]} {len(c)}"],
                    bound(c),
                )
                for k, c in enumerate(chunks)
                if len(c)
            ],
        )
    else:
        print("  (no C compiler: DynamicLoad is left out)")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stars", type=int, default=14000)
    ap.add_argument("--repeat", type=int, default=3, metavar="N", help="runs of each (median)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        ribs = scenes(d, args.stars)
        sizes = {k: p.stat().st_size for k, p in ribs.items()}
        sizes["DelayedReadArchive"] += sum(p.stat().st_size for p in d.glob("cell*.rib"))
        print(
            f"seed frame, {args.stars} stars in 64 cells, 768x768, 3x3 samples, "
            f"median of {args.repeat}"
        )
        runs: dict[str, list[tuple[float, float, float]]] = {k: [] for k in ribs}
        for _ in range(args.repeat):
            # Alternating, so that the host's drift falls on all alike.
            for k, p in ribs.items():
                dt, rss, cpu, _ = timed_cpu([sys.executable, "-c", RENDER, str(p)])
                runs[k].append((dt, rss, cpu))
        images = {k: p.with_suffix(".png").read_bytes() for k, p in ribs.items()}
        base = statistics.median(r[0] for r in runs["inline"])
        for k, rs in runs.items():
            dt = statistics.median(r[0] for r in rs)
            cpu = statistics.median(r[2] for r in rs)
            rss = max(r[1] for r in rs)
            same = "same image" if images[k] == images["inline"] else "IMAGE DIFFERS"
            print(
                f"  {k:19s} {dt:6.2f} s wall  {cpu:6.2f} s CPU  {rss:5.0f} MiB  "
                f"RIB {sizes[k] / 1e6:6.2f} MB  x{dt / base:.2f} of inline  {same}"
            )
        if any(images[k] != images["inline"] for k in images):
            raise SystemExit("the procedurals' images differ from the inline one")


if __name__ == "__main__":
    main()
