"""Instructions and simulated cache misses of the seed frame, repeatably.

On a shared host, wall and CPU time of the same binary swing by 50% and
more from minute to minute, far more than most changes to the renderer:
this counts what does not swing. It renders the seed frame (see
``seedscene``) with the renderer's ``rrender`` example under valgrind's
cachegrind, with one worker (``RAYON_NUM_THREADS=1``: two workers share
the simulated cache, and how their buckets interleave changes its misses
by about 5% from run to run) and a 1 MB L2 as the last level (the cost that
matters: the bucket's working set against the core's own cache), and prints
the instructions and the data misses at each level. Pass two or more
binaries to compare them on the same frame: each is reported with its
ratio to the first.

It is a diagnosis, not a benchmark: it says whether a change does less work
or touches less memory, not how fast it runs (the seed frame's timing is
``seedframe.py``). It takes about three minutes a binary at 14000 stars.

Usage: ``python bench/cachesim.py [--stars 14000] [BINARY ...]`` (default
binary: ``target/release/examples/rrender``, built with ``cargo build
--release --example rrender -p lichtspiel-render``).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import seedscene

ROOT = Path(__file__).resolve().parent.parent
EVENTS = ("I   refs", "D1  misses", "LLd misses")


def simulate(binary: Path, rib: Path, out: Path) -> dict[str, int]:
    """Runs ``binary rib`` under cachegrind; gives its totals by event."""
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    cmd = [
        "valgrind",
        "--tool=cachegrind",
        "--cache-sim=yes",
        "--D1=49152,12,64",
        "--LL=1048576,16,64",
        f"--cachegrind-out-file={out}",
        str(binary),
        str(rib),
    ]
    p = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    if p.returncode != 0:
        raise SystemExit(f"{binary}: cachegrind failed:\n{p.stderr[-2000:]}")
    totals = {}
    for name in EVENTS:
        m = re.search(re.escape(name) + r":\s+([\d,]+)", p.stderr)
        if m is None:
            raise SystemExit(f"{binary}: no '{name}' in cachegrind's report")
        totals[name] = int(m.group(1).replace(",", ""))
    return totals


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--stars", type=int, default=14000, help="stars in the frame (default 14000)")
    ap.add_argument("binaries", nargs="*", type=Path, help="rrender binaries to compare")
    args = ap.parse_args()
    if shutil.which("valgrind") is None:
        raise SystemExit("cachesim needs valgrind (apt install valgrind)")
    binaries = args.binaries or [ROOT / "target" / "release" / "examples" / "rrender"]
    for b in binaries:
        if not b.is_file():
            build = "cargo build --release --example rrender -p lichtspiel-render"
            raise SystemExit(f"{b}: no such binary ({build})")
    with tempfile.TemporaryDirectory() as tmp:
        rib = Path(tmp) / "seed.rib"
        seedscene.write_frame(rib, args.stars)
        print(
            f"seed frame, {args.stars} stars; one worker, cachegrind with D1 48 KB"
            " and a 1 MB L2 as last level"
        )
        first: dict[str, int] | None = None
        for i, b in enumerate(binaries):
            t = simulate(b, rib, Path(tmp) / f"cg.{i}.out")
            first = first or t
            cols = "  ".join(
                f"{k.split()[0]} {t[k] / 1e6:9.1f}M (x{t[k] / first[k]:.3f})" for k in EVENTS
            )
            print(f"  {b}: {cols}")


if __name__ == "__main__":
    main()
