"""Frame jobs: what travels to a worker and what it runs there.

A job carries only paths and frame parameters (a few hundred bytes); the
worker reads the RIB or the snapshots itself from the shared filesystem,
renders, and returns a `FrameOutcome` with each output's size and sha256.
Images are written by the renderer's display drivers under a temporary name
in the destination folder and renamed when complete, so no half-written
frame is ever visible, whichever process is killed when.

A data error (a RIB the renderer reports errors for, a file that cannot be
read, a scene that cannot be built) comes back as an outcome with ``error``
set, and is not retried; any other exception propagates, and the farm
retries the frame.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import resource
import shutil
import socket
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from lichtspiel.errors import LichtspielError
from lichtspiel.farm.manifest import OutputRecord, file_digest

if TYPE_CHECKING:
    from lichtspiel.movie import Movie
    from lichtspiel.movie_cli import MovieConfig

__all__ = [
    "FrameJob",
    "FrameOutcome",
    "MovieJob",
    "RibJob",
    "movie_jobs",
    "movie_stamp",
    "rib_stamp",
    "run_job",
]


class FrameJob(Protocol):
    """What the farm needs of a job: a key, a number, a stamp and `run`."""

    @property
    def key(self) -> str: ...
    @property
    def number(self) -> int: ...
    @property
    def stamp(self) -> str: ...
    @property
    def label(self) -> str: ...

    def run(self) -> list[str]:
        """Renders the frame; returns the image files written. Raises
        `LichtspielError` or `OSError` for a data error."""
        ...


@dataclass(frozen=True)
class FrameOutcome:
    """A frame's result as the worker saw it."""

    key: str
    number: int
    outputs: tuple[OutputRecord, ...]
    seconds: float
    worker: str
    host: str
    pid: int
    rss_mib: float
    error: str | None = None


def _worker_address() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def _rss_mib() -> float:
    """Peak resident memory of this process, MiB."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1 << 20) if sys.platform == "darwin" else peak / 1024


def run_job(job: FrameJob) -> FrameOutcome:
    """Runs ``job`` on this process (the function a Dask task calls)."""
    t0 = time.perf_counter()
    error: str | None = None
    outputs: tuple[OutputRecord, ...] = ()
    try:
        written = job.run()
        outputs = tuple(OutputRecord(p, *file_digest(p)) for p in written)
    except (LichtspielError, OSError) as e:
        error = _describe(e)
    return FrameOutcome(
        job.key,
        job.number,
        outputs,
        time.perf_counter() - t0,
        _worker_address(),
        socket.gethostname(),
        os.getpid(),
        _rss_mib(),
        error,
    )


def _describe(e: BaseException) -> str:
    if isinstance(e, OSError) and e.strerror:
        return f"{e.filename}: {e.strerror}" if e.filename else e.strerror
    return str(e) or type(e).__name__


# --- RIB files ----------------------------------------------------------------------


def rib_stamp(path: str) -> str:
    """The RIB's size and modification time: a changed file renders again."""
    st = os.stat(path)
    return f"rib {st.st_size} {st.st_mtime_ns}"


# Relative Display names resolve against the process's working folder, which
# a worker shares with the others: renders that need to change it take turns.
_CWD_LOCK = threading.Lock()


@contextlib.contextmanager
def _in_folder(cwd: str) -> Iterator[None]:
    """Runs the block with ``cwd`` as the working folder ("" or the same
    folder: no change)."""
    if not cwd or os.getcwd() == cwd:
        yield
        return
    with _CWD_LOCK:
        back = os.getcwd()
        os.chdir(cwd)
        try:
            yield
        finally:
            os.chdir(back)


@dataclass(frozen=True)
class RibJob:
    """Render one RIB file; its Display names say where the images go
    (relative names against ``cwd``, the submitting process's folder)."""

    key: str
    number: int
    stamp: str
    rib: str
    cwd: str
    threads: int = 0
    crop: tuple[float, float, float, float] | None = None
    resolution: tuple[int, int] | None = None
    allow_procedurals: bool = False
    label: str = ""

    def run(self) -> list[str]:
        from lichtspiel import render

        with _in_folder(self.cwd):
            result = render.render_file(
                self.rib,
                threads=self.threads,
                crop=self.crop,
                resolution=self.resolution,
                allow_procedurals=self.allow_procedurals,
            )
        if result.errors:
            more = f" (and {len(result.errors) - 3} more)" if len(result.errors) > 3 else ""
            raise LichtspielError("the renderer reported: " + "; ".join(result.errors[:3]) + more)
        names = [
            d["name"] for f in result.frames for d in f.displays if d.get("type") != "framebuffer"
        ]
        if not names:
            raise LichtspielError(
                "the RIB renders no image file (no frame or only framebuffer displays)"
            )
        return [os.path.join(self.cwd, n) for n in dict.fromkeys(names)]


# --- movie frames -------------------------------------------------------------------


def movie_stamp(cfg: MovieConfig) -> str:
    """A digest of everything in a movie configuration that changes its
    frames (not the video settings, the output folder or the threads)."""
    out = {k: v for k, v in cfg.output.items() if k in ("frames",)}
    rnd = {k: v for k, v in cfg.render.items() if k != "threads"}
    text = json.dumps([cfg.input, out, rnd, cfg.look, cfg.camera], sort_keys=True, default=repr)
    return "movie " + hashlib.sha256(text.encode()).hexdigest()[:32]


# One worker process keeps the movie it built last: building means reading
# (or simulating) the run, which costs far more than a frame.
_MOVIES: dict[tuple[str, str], Movie] = {}


@dataclass(frozen=True)
class MovieJob:
    """Render frame ``index`` (from 0) of the movie ``config`` describes to
    ``final``. The worker builds the movie from the configuration itself
    (reading the snapshots from the shared filesystem, relative paths
    against ``cwd``) and keeps it for the next frame."""

    key: str
    number: int
    stamp: str
    config: MovieConfig
    index: int
    final: str
    threads: int = 0
    label: str = ""
    cwd: str = ""

    def run(self) -> list[str]:
        final = Path(self.final)
        movie = self.prepare()
        try:
            reports = movie.render_frames(frames=[self.index])
            os.replace(reports[0].path, final)
        finally:
            shutil.rmtree(movie.directory, ignore_errors=True)
        return [os.fspath(final)]

    def prepare(self) -> Movie:
        """This process's movie, built on first use (reading or simulating
        the run) and kept for the next frame of the same configuration."""
        from lichtspiel.movie_cli import MovieConfig, build_movie

        # A private folder beside the frames: the movie's own temporaries
        # (frame RIB, PNG being written) never meet another worker's.
        scratch = Path(self.final).parent / f".farm-{socket.gethostname()}-{os.getpid()}"
        # The built movie depends on the configuration (and the folder its
        # relative paths start from), not on where this job writes: jobs
        # into other folders reuse it.
        cache = (self.stamp, self.cwd)
        movie = _MOVIES.get(cache)
        if movie is None:
            out = dict(self.config.output, directory=os.fspath(scratch))
            cfg = MovieConfig(
                self.config.source,
                self.config.input,
                out,
                self.config.render,
                self.config.look,
                self.config.camera,
            )
            _MOVIES.clear()
            with _in_folder(self.cwd):
                movie = build_movie(cfg, lambda s: None)
            _MOVIES[cache] = movie
        movie.directory = scratch
        movie.threads = self.threads
        return movie


def movie_jobs(
    cfg: MovieConfig, frames_dir: str | os.PathLike[str], n_frames: int, threads: int = 0
) -> list[MovieJob]:
    """A job for each of the ``n_frames`` frames of the movie ``cfg``
    describes, writing ``frames_dir/frame_NNNNN.png`` (numbered from 1, as
    `lichtspiel.movie.Movie.frame_path`)."""
    stamp = movie_stamp(cfg)
    folder = Path(frames_dir).absolute()
    return [
        MovieJob(
            f"frame_{i + 1:05d}.png",
            i + 1,
            stamp,
            cfg,
            i,
            os.fspath(folder / f"frame_{i + 1:05d}.png"),
            threads,
            label=f"frame_{i + 1:05d}.png",
            cwd=os.getcwd(),
        )
        for i in range(n_frames)
    ]
