"""The Dask farm against a plain ``multiprocessing.Pool``, in the same run.

Throughput: frames of the demo movie (``lichtspiel demo``: 6000 stars,
320x320, 2x2 samples; ``--frames`` of its 100, evenly spaced) rendered with
1 and with 2 local worker processes, one render thread each, by the farm
(`lichtspiel.farm.render_jobs` on a `distributed.LocalCluster`: manifest,
checksums and all) and by ``Pool.imap_unordered`` over the same jobs. Each
worker builds the movie (simulates the run) before the clock starts, as a
long run would amortise it. Scaling efficiency is frames/minute with 2
workers over twice that with 1.

Per-task overhead: ``--tiny`` 16x16 RIB frames through 1 worker; the wall
time per frame minus the same frames' cost rendered in this process.

The 2-core machine is shared with other work: efficiency below the 90 %
target can be the machine's load; the Pool run in the same conditions is
the reference.

Usage: ``python bench/farm.py [--frames 8] [--tiny 200] [--repeat 1]``
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from lichtspiel import farm, ri
from lichtspiel.movie_cli import DEMO, parse_config


def _demo_jobs(folder: Path, frames: int) -> list[farm.MovieJob]:
    data: dict[str, Any] = {k: dict(v) for k, v in DEMO.items()}
    data["output"]["directory"] = os.fspath(folder)
    cfg = parse_config(data, "demo")
    total = cfg.output["frames"]
    every = max(1, total // frames)
    jobs = farm.movie_jobs(cfg, folder / "frames", total, threads=1)
    return jobs[::every][:frames]


def _into(jobs: Sequence[Any], folder: Path) -> list[Any]:
    """The same jobs writing into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    return [replace(j, final=os.fspath(folder / Path(j.final).name)) for j in jobs]


def _pool_init(job: farm.MovieJob | None, barrier: Any) -> None:
    if job is not None:
        job.prepare()
    barrier.wait()


def _with_pool(n: int, jobs: Sequence[Any], warm: farm.MovieJob | None) -> float:
    ctx = mp.get_context("spawn")
    barrier = ctx.Barrier(n + 1)
    with ctx.Pool(n, initializer=_pool_init, initargs=(warm, barrier)) as pool:
        barrier.wait()
        t0 = time.perf_counter()
        outs = list(pool.imap_unordered(farm.run_job, jobs))
        wall = time.perf_counter() - t0
    bad = [o for o in outs if o.error]
    if bad:
        raise SystemExit(f"pool: frame {bad[0].number}: {bad[0].error}")
    return wall


def _with_farm(
    n: int, jobs: Sequence[Any], warm: farm.MovieJob | None, manifest: Path
) -> tuple[float, float]:
    """Wall time and the time the workers spent in the jobs."""
    with farm.open_cluster(f"local:{n}", dashboard=False) as client:
        client.wait_for_workers(n, timeout=120)
        if warm is not None:
            client.run(warm.prepare)
        t0 = time.perf_counter()
        report = farm.render_jobs(client, jobs, farm.Manifest(manifest), force=True)
        wall = time.perf_counter() - t0
    if report.failed:
        f = report.failed[0]
        raise SystemExit(f"farm: frame {f.number}: {f.message}")
    return wall, sum(o.seconds for o in report.rendered)


def _spin(n: int) -> int:
    """Pure CPU work, no memory traffic: what the machine's cores give."""
    x = 0
    for i in range(n):
        x = (x * 31 + i) % 1000003
    return x


def _machine_scaling(n: int = 20_000_000) -> float:
    """Throughput of 2 processes over twice that of 1, on `_spin`."""
    ctx = mp.get_context("spawn")
    walls = []
    for procs in (1, 2):
        with ctx.Pool(procs) as pool:
            pool.map(_spin, [1] * procs)
            t0 = time.perf_counter()
            pool.map(_spin, [n] * (2 * procs), chunksize=1)
            walls.append(time.perf_counter() - t0)
    return walls[0] / walls[1]


def _tiny_ribs(folder: Path, n: int) -> list[farm.RibJob]:
    folder.mkdir(parents=True, exist_ok=True)
    jobs = []
    for i in range(1, n + 1):
        p = folder / f"t_{i:05d}.rib"
        ri.Begin(os.fspath(p))
        ri.Format(16, 16, 1)
        ri.Display(f"tiny_{i:05d}.png", "png", "rgba")
        ri.WorldBegin()
        ri.Surface("constant")
        ri.Sphere(0.5, -0.5, 0.5, 360)
        ri.WorldEnd()
        ri.End()
        s = os.fspath(p)
        jobs.append(farm.RibJob(s, i, farm.rib_stamp(s), s, os.fspath(folder), threads=1))
    return jobs


def _same(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.glob("frame_*.png"))
    return (
        bool(names)
        and names == sorted(p.name for p in b.glob("frame_*.png"))
        and all((a / n).read_bytes() == (b / n).read_bytes() for n in names)
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=8, help="demo movie frames per run")
    ap.add_argument("--tiny", type=int, default=200, help="tiny frames for the overhead")
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="runs of each; the best counts (the machine is shared)",
    )
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="lichtspiel-bench-farm-"))
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}; work in {root}")
    print(
        f"machine scaling on pure CPU work (2 processes / twice 1): "
        f"{100 * _machine_scaling():.1f} %"
    )

    # --- per-task overhead --------------------------------------------------------
    tiny = _tiny_ribs(root / "tiny", args.tiny)
    t0 = time.perf_counter()
    for j in tiny:
        farm.run_job(j)
    local = (time.perf_counter() - t0) / len(tiny)
    f_wall, f_busy = _with_farm(1, tiny, None, root / "tiny-manifest.json")
    p_wall = _with_pool(1, tiny, None)
    f_over = f_wall / len(tiny) - local
    p_over = p_wall / len(tiny) - local
    print(
        f"\nper-task overhead, {len(tiny)} tiny 16x16 frames, 1 worker "
        f"(in-process cost {1e3 * local:.1f} ms a frame):"
    )
    print(
        f"  farm   {1e3 * f_wall / len(tiny):6.1f} ms a frame -> overhead "
        f"{1e3 * f_over:5.1f} ms (workers busy {1e3 * f_busy / len(tiny):.1f} ms a frame)"
    )
    print(f"  Pool   {1e3 * p_wall / len(tiny):6.1f} ms a frame -> overhead {1e3 * p_over:5.1f} ms")

    # --- throughput on the demo movie -------------------------------------------------
    jobs = _demo_jobs(root / "demo", args.frames)
    print(
        f"\ndemo movie, {len(jobs)} frames (of {jobs[0].config.output['frames']}): "
        f"{[j.number for j in jobs]}"
    )
    fpm: dict[tuple[str, int], float] = {}
    for rep in range(args.repeat):
        for n in (1, 2):
            wall, busy = _with_farm(
                n, _into(jobs, root / f"farm{n}"), jobs[0], root / f"farm{n}-{rep}.json"
            )
            rate = 60.0 * len(jobs) / wall
            fpm["farm", n] = max(fpm.get(("farm", n), 0.0), rate)
            print(
                f"  farm  {n} worker(s): {wall:6.1f} s, {rate:5.1f} frames/minute "
                f"({busy / len(jobs):.2f} s a frame in the workers)"
            )
            wall = _with_pool(n, _into(jobs, root / f"pool{n}"), jobs[0])
            rate = 60.0 * len(jobs) / wall
            fpm["pool", n] = max(fpm.get(("pool", n), 0.0), rate)
            print(f"  Pool  {n} worker(s): {wall:6.1f} s, {rate:5.1f} frames/minute")
    if args.repeat > 1:
        print(
            f"  best of {args.repeat}: "
            + ", ".join(f"{k} {n}: {v:.1f}" for (k, n), v in sorted(fpm.items()))
            + " frames/minute"
        )
    same = all(_same(root / "farm1", root / d) for d in ("farm2", "pool1", "pool2"))
    print(f"  frames bit-identical across the four runs: {same}")
    print(f"\nload average at the end: {os.getloadavg()[0]:.1f}")
    print("scaling efficiency (2 workers / twice 1 worker):")
    for k in ("farm", "pool"):
        print(f"  {k}: {100 * fpm[k, 2] / (2 * fpm[k, 1]):5.1f} %")
    print("farm / Pool frames per minute:")
    for n in (1, 2):
        print(f"  {n} worker(s): {fpm['farm', n] / fpm['pool', n]:.3f}")
    print(
        f"per-task overhead farm / Pool: {f_over / p_over:.2f}"
        if p_over > 0
        else f"per-task overhead: farm {1e3 * f_over:.1f} ms, Pool {1e3 * p_over:.1f} ms"
    )


if __name__ == "__main__":
    main()
