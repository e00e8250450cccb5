"""Snapshot read throughput: lichtspiel's readers against pynbody and the I/O floor.

Reads, in the same process run and from a warm page cache (best of
``--repeat`` runs each):

* the real GADGET-1 file ``shared/data/gadget/galaxy_littleendian.dat``;
* a generated snapshot of ``--n`` particles (default 4e6) written by our
  writers as Gadget-2 binary (little- and big-endian) and as HDF5 in the
  Gadget layout.

For each file, three readers load positions, velocities, IDs and masses:

* ``lichtspiel``: `lichtspiel.snapshots.read_snapshot` (format detected
  from the contents, record markers and sizes checked, byte order swapped
  to native, astropy units attached);
* ``pynbody``: ``pynbody.load`` and the ``pos``, ``vel``, ``iord`` and
  ``mass`` arrays (skipped when pynbody is not installed);
* ``floor``: the same arrays read straight from known offsets with
  ``numpy.fromfile`` (binary; no checks, no byte swap) or ``h5py``
  dataset reads (HDF5).

Prints seconds, MB/s and the ratios lichtspiel / pynbody and lichtspiel /
floor. Usage: ``python bench/snapshot_read.py [--n 4000000] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import astropy.units as u
import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

from lichtspiel.snapshots import (  # noqa: E402 (after the path set-up)
    GADGET_UNITS,
    Snapshot,
    read_snapshot,
    write_gadget,
    write_hdf5,
)

GALAXY = ROOT.parent / "shared" / "data" / "gadget" / "galaxy_littleendian.dat"


def best(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time of ``repeat`` calls (the first call warms the cache)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def ours(path: Path) -> None:
    s = read_snapshot(path)
    assert s.velocities is not None
    assert s.masses is not None


def pynbody_reader() -> Callable[[Path], None] | None:
    try:
        import pynbody
    except ImportError:
        return None

    def read(path: Path) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            f = pynbody.load(str(path))
            for key in ("pos", "vel", "iord", "mass"):
                np.asarray(f[key])

    return read


def gadget_floor(path: Path, order: str, fmt: int) -> Callable[[], None]:
    """numpy.fromfile at the block offsets (single file, float32, 32-bit IDs)."""
    skip = 16 if fmt == 2 else 0  # format 2: a label record before each block
    npart = np.fromfile(path, order + "i4", count=6, offset=skip + 4)
    massarr = np.fromfile(path, order + "f8", count=6, offset=skip + 4 + 24)
    n = int(npart.sum())
    n_mass = int(npart[massarr == 0].sum())
    off_pos = skip + 264 + skip + 4
    off_vel = off_pos + 12 * n + 8 + skip
    off_id = off_vel + 12 * n + 8 + skip
    off_mass = off_id + 4 * n + 8 + skip

    def read() -> None:
        np.fromfile(path, order + "f4", count=3 * n, offset=off_pos)
        np.fromfile(path, order + "f4", count=3 * n, offset=off_vel)
        np.fromfile(path, order + "u4", count=n, offset=off_id)
        if n_mass:
            np.fromfile(path, order + "f4", count=n_mass, offset=off_mass)

    return read


def hdf5_floor(path: Path) -> Callable[[], None]:
    def read() -> None:
        with h5py.File(path, "r") as f:
            for t in range(6):
                g = f.get(f"PartType{t}")
                if g is None:
                    continue
                for name in ("Coordinates", "Velocities", "ParticleIDs", "Masses"):
                    if name in g:
                        g[name][...]

    return read


def generated(n: int) -> Snapshot:
    """A disc-and-halo-like snapshot: halo with one mass, disc with varied masses."""
    rng = np.random.default_rng(0)
    n_disc = n // 4
    fam = np.repeat(np.array([1, 2], np.uint8), [n - n_disc, n_disc])
    mass = np.where(fam == 1, 1e-3, rng.uniform(1e-4, 3e-4, n))
    return Snapshot(
        positions=rng.normal(0, 50, (n, 3)).astype(np.float32) * u.kpc,
        velocities=rng.normal(0, 100, (n, 3)).astype(np.float32) * u.km / u.s,
        masses=mass * GADGET_UNITS.mass,
        ids=np.arange(1, n + 1, dtype=np.uint64),
        family=fam,
        time=0.5 * GADGET_UNITS.time,
    )


def row(
    name: str,
    path: Path,
    floor: Callable[[], None],
    repeat: int,
    peer: Callable[[Path], None] | None,
) -> None:
    mb = path.stat().st_size / 2**20
    t_ours = best(lambda: ours(path), repeat)
    t_floor = best(floor, repeat)
    t_peer = best(lambda: peer(path), repeat) if peer is not None else float("nan")
    print(
        f"{name:<28} {mb:8.1f} {t_ours:9.4f} {mb / t_ours:8.0f} {t_peer:9.4f} "
        f"{t_floor:9.4f} {t_ours / t_peer:8.2f} {t_ours / t_floor:8.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, default=4e6, help="particles in the generated files")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    peer = pynbody_reader()
    if peer is None:
        print("pynbody not installed: peer column is nan (pip install pynbody)")
    print(
        f"{'file':<28} {'MB':>8} {'ours s':>9} {'MB/s':>8} {'pynbody':>9} {'floor s':>9} "
        f"{'/pynbody':>8} {'/floor':>8}"
    )
    if GALAXY.exists():
        row(
            "galaxy_littleendian (G1)",
            GALAXY,
            gadget_floor(GALAXY, "<", 1),
            max(args.repeat, 20),
            peer,
        )
    with tempfile.TemporaryDirectory() as tmp:
        n = int(args.n)
        snap = generated(n)
        for order, tag in (("<", "LE"), (">", "BE")):
            (path,) = write_gadget(Path(tmp, f"gen_{tag}.g2"), snap, fmt=2, byte_order=order)
            row(
                f"generated {n:.0e} G2 {tag}", path, gadget_floor(path, order, 2), args.repeat, peer
            )
        path = write_hdf5(Path(tmp, "gen.hdf5"), snap)
        row(f"generated {n:.0e} HDF5", path, hdf5_floor(path), args.repeat, peer)


if __name__ == "__main__":
    main()
