"""RIB parse throughput and peak memory, against the I/O lower bound.

Generates a RIB file of seed-style 14000-star frames (each star: three
spheres with their own shaders, as in the galaxy-merger paper, plus an
ObjectInstance variant), repeated up to the requested size. Then, in the
same run:

* ``cat FILE | wc -c`` — reading the bytes and nothing else (I/O bound);
* ``lichtspiel`` — the full typed parse (``rib check``), one thread;

and the same for the gzip-compressed file against ``gzip -dc FILE | wc -c``.
Each command runs in its own process, so its peak RSS is its own; the parse
is also run on a file a tenth the size to show that memory does not grow
with the file.

Usage: ``python bench/rib_parse.py [--size-mb 1024] [--gzip-size-mb 256]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from benchutil import timed

HEADER = """##RenderMan RIB-Structure 1.1
version 3.04
Option "searchpath" "shader" [".:&"]
Format 768 768 1
PixelSamples 3 3
Display "frame.png" "png" "rgba"
Projection "perspective" "fov" [30]
FrameBegin {frame}
Translate 0 0 60
WorldBegin
LightSource "ambientlight" 1 "intensity" [0.2]
ObjectBegin "star"
  Sphere 1 -1 1 360
ObjectEnd
"""


def star_frame(frame: int, nstars: int = 14000) -> bytes:
    """One frame: every star as three shaded spheres, every tenth one as an
    instance of a prototype."""
    rng = np.random.default_rng(frame)
    pos = rng.normal(0.0, 8.0, (nstars, 3))
    col = rng.uniform(0.5, 1.0, (nstars, 3))
    rad = rng.uniform(0.02, 0.08, nstars)
    out = [HEADER.format(frame=frame)]
    for i in range(nstars):
        x, y, z = pos[i]
        r = rad[i]
        c = col[i]
        if i % 10 == 0:
            out.append(
                f"AttributeBegin\n  Translate {x:.6f} {y:.6f} {z:.6f}\n"
                f"  Scale {r:.5f} {r:.5f} {r:.5f}\n"
                f"  Color [{c[0]:.4f} {c[1]:.4f} {c[2]:.4f}]\n"
                f'  ObjectInstance "star"\nAttributeEnd\n'
            )
            continue
        out.append(
            f"AttributeBegin\n"
            f"  Translate {x:.6f} {y:.6f} {z:.6f}\n"
            f"  Color [{c[0]:.4f} {c[1]:.4f} {c[2]:.4f}]\n"
            f'  Surface "starsurface" "float seed" [{i}] "color basecolor" [1 1 1]\n'
            f"  Sphere {r:.5f} {-r:.5f} {r:.5f} 360\n"
            f'  Surface "prominence"\n  Displacement "prominence" "float Km" [0.2]\n'
            f"  Sphere {1.1 * r:.5f} {-1.1 * r:.5f} {1.1 * r:.5f} 360\n"
            f'  Surface "galaxyglow" "float octaves" [5] "float lacunarity" [3.6]\n'
            f"  Opacity [0.02 0.02 0.03]\n"
            f"  Sphere {25 * r:.5f} {-25 * r:.5f} {25 * r:.5f} 360\n"
            f"AttributeEnd\n"
        )
    out.append("WorldEnd\nFrameEnd\n")
    return "".join(out).encode()


def make_file(path: Path, size: int) -> int:
    """Writes frames until `size` bytes; returns the number of frames."""
    frames = [star_frame(f) for f in range(4)]
    written = 0
    n = 0
    with path.open("wb") as f:
        while written < size:
            b = frames[n % len(frames)]
            f.write(b)
            written += len(b)
            n += 1
    return n


PARSE = (
    "import sys, time; from lichtspiel import _core; t = time.perf_counter(); "
    "n, errs, ne = _core.check_file(sys.argv[1]); "
    "assert ne == 0, errs[:3]; print(n, time.perf_counter() - t)"
)


def parse_cmd(path: Path) -> list[str]:
    return [sys.executable, "-c", PARSE, str(path)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size-mb", type=int, default=1024, help="size of the ASCII file")
    ap.add_argument(
        "--gzip-size-mb",
        type=int,
        default=256,
        help="size (uncompressed) of the gzip file; 0 skips it",
    )
    ap.add_argument("--dir", default=None, help="where to put the generated files")
    args = ap.parse_args()
    size = args.size_mb << 20
    with tempfile.TemporaryDirectory(dir=args.dir) as d:
        big = Path(d) / "frames.rib"
        small = Path(d) / "frames_small.rib"
        print(f"generating {args.size_mb} MiB of 14000-star frames ...", flush=True)
        nframes = make_file(big, size)
        make_file(small, size // 10)
        nbytes = big.stat().st_size
        mb = nbytes / 1e6
        subprocess.run(["cat", str(big)], stdout=subprocess.DEVNULL, check=True)  # warm cache

        t_io, _, _ = timed(f"cat '{big}' | wc -c", shell=True)
        t_rib, rss_big, out = timed(parse_cmd(big))
        _, rss_small, _ = timed(parse_cmd(small))
        nreq = int(out.split()[0])
        t_inner = float(out.split()[1])
        print(f"\nASCII RIB: {mb:.0f} MB, {nframes} frames, {nreq} requests")
        print(f"  cat | wc -c (I/O bound)   {t_io:7.2f} s  {mb / t_io:8.0f} MB/s")
        print(
            f"  lichtspiel parse (1 core) {t_rib:7.2f} s  {mb / t_rib:8.0f} MB/s  "
            f"{nreq / t_rib / 1e6:.1f} M requests/s"
        )
        print(
            f"  (parse alone, without interpreter start: {t_inner:.2f} s, {mb / t_inner:.0f} MB/s)"
        )
        print(f"  ratio lichtspiel / I/O bound time: {t_rib / t_io:.2f}x")
        print(
            f"  peak RSS: {rss_big:.0f} MiB on {mb:.0f} MB, {rss_small:.0f} MiB on "
            f"{mb / 10:.0f} MB (ratio {rss_big / rss_small:.2f})"
        )

        if args.gzip_size_mb:
            gz = Path(d) / "frames.rib.gz"
            src = Path(d) / "frames_gz_src.rib"
            make_file(src, args.gzip_size_mb << 20)
            umb = src.stat().st_size / 1e6
            subprocess.run(f"gzip -1 -c '{src}' > '{gz}'", shell=True, check=True)
            src.unlink()
            t_gz, _, _ = timed(f"gzip -dc '{gz}' | wc -c", shell=True)
            t_rgz, rss_gz, _ = timed(parse_cmd(gz))
            print(f"\ngzip RIB: {gz.stat().st_size / 1e6:.0f} MB compressed, {umb:.0f} MB of RIB")
            print(
                f"  gzip -dc | wc -c          {t_gz:7.2f} s  {umb / t_gz:8.0f} MB/s (uncompressed)"
            )
            print(
                f"  lichtspiel parse          {t_rgz:7.2f} s  {umb / t_rgz:8.0f} MB/s  "
                f"peak RSS {rss_gz:.0f} MiB"
            )
            print(f"  ratio lichtspiel / gzip -dc time: {t_rgz / t_gz:.2f}x")


if __name__ == "__main__":
    main()
