"""What a farm run shows a person: the dashboard address, one progress bar
over the whole cluster, a line per frame (worker, time, memory) and the
failures with their frame numbers; and the two entry points the commands
call, `render_ribs` (``lichtspiel render FILES --cluster ...``) and
`render_movie` (``lichtspiel movie CONFIG --cluster ...``)."""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from lichtspiel.farm.cluster import open_cluster, parse_spec
from lichtspiel.farm.jobs import FrameJob, FrameOutcome, RibJob, movie_jobs, rib_stamp
from lichtspiel.farm.manifest import Manifest
from lichtspiel.farm.run import FarmReport, FrameFailure, render_jobs

if TYPE_CHECKING:
    from lichtspiel.movie import Movie
    from lichtspiel.movie_cli import MovieConfig

__all__ = ["MANIFEST_NAME", "render_movie", "render_ribs"]

#: The manifest's file name: in the working folder for ``render``, in the
#: frames folder for ``movie``.
MANIFEST_NAME = "lichtspiel-farm.json"


class FarmConsole:
    """Progress bar and per-frame lines on standard error."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self._bar: Any = None
        self._total = 0

    def echo(self, msg: str, *, always: bool = False) -> None:
        if self.quiet and not always:
            return
        if self._bar is not None:
            # Clear the bar's line, print, and draw the bar again below.
            sys.stderr.write("\r\x1b[2K")
            click.echo(msg, err=True)
            self._bar.render_progress()
        else:
            click.echo(msg, err=True)

    def dashboard(self, client: Any) -> None:
        info = client.scheduler_info()
        where = (
            client.dashboard_link
            if "dashboard" in info.get("services", {})
            else "none (pip install 'lichtspiel[cluster]' for it)"
        )
        self.echo(
            f"cluster: {client.scheduler.address}, {len(info['workers'])} workers so far; "
            f"dashboard: {where}"
        )

    def start(self, todo: int, kept: int) -> None:
        self._total = todo
        self.echo(f"{todo} frames to render, {kept} already done")
        if not self.quiet and todo and sys.stderr.isatty():
            self._bar = click.progressbar(
                length=todo, label="rendering", file=sys.stderr, show_eta=True, show_pos=True
            )
            self._bar.render_progress()

    def frame(self, job: FrameJob, out: FrameOutcome) -> None:
        names = ", ".join(os.path.basename(o.path) for o in out.outputs)
        self.echo(
            f"frame {job.number} {job.label}: {out.seconds:.2f} s on {out.worker} "
            f"({out.host} pid {out.pid}), peak {out.rss_mib:.0f} MiB -> {names}"
        )
        if self._bar is not None:
            self._bar.update(1)

    def failure(self, f: FrameFailure) -> None:
        self.echo(f"frame {f.number} {f.label}: error: {f.message}", always=True)
        if self._bar is not None:
            self._bar.update(1)

    def lost(self, worker: str, frames: list[int]) -> None:
        which = f"; frames {', '.join(map(str, frames))} go to other workers" if frames else ""
        self.echo(f"worker {worker} lost{which}", always=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.render_finish()
            self._bar = None

    def summary(self, report: FarmReport) -> None:
        n = len(report.rendered)
        rate = f" ({60.0 * n / report.seconds:.1f} frames/minute)" if n and report.seconds else ""
        self.echo(
            f"{n} frames rendered in {report.seconds:.1f} s{rate}, "
            f"{len(report.kept)} already done, {len(report.failed)} failed"
        )
        if report.failed:
            nums = ", ".join(str(f.number) for f in sorted(report.failed, key=lambda f: f.number))
            self.echo(f"{len(report.failed)} of {report.total} frames failed: {nums}", always=True)


def _run(
    cluster: str,
    jobs: Sequence[FrameJob],
    manifest: Manifest,
    *,
    retries: int,
    force: bool,
    quiet: bool,
    settings: Mapping[str, Any] | None = None,
) -> FarmReport:
    con = FarmConsole(quiet)
    spec = parse_spec(cluster)
    with open_cluster(spec, settings=settings) as client:
        con.dashboard(client)
        try:
            report = render_jobs(
                client,
                jobs,
                manifest,
                force=force,
                retries=retries,
                on_start=con.start,
                on_frame=con.frame,
                on_failure=con.failure,
                on_lost=con.lost,
            )
        finally:
            con.close()
    return report


def _threads_for(cluster: str, threads: int) -> int:
    """Render threads per frame: local workers share the cores between them,
    batch jobs run a worker process per core; on a scheduler given by
    address, 0 lets each render use its machine's cores."""
    spec = parse_spec(cluster)
    if threads or spec.kind == "address":
        return threads
    if spec.kind == "local":
        return max(1, (os.cpu_count() or 1) // spec.count)
    return 1


def render_ribs(
    files: Sequence[str],
    cluster: str,
    *,
    retries: int = 2,
    force: bool = False,
    threads: int = 0,
    crop: Sequence[float] | None = None,
    resolution: tuple[int, int] | None = None,
    allow_procedurals: bool = False,
    quiet: bool = False,
    manifest: str | os.PathLike[str] | None = None,
) -> int:
    """Renders RIB ``files`` on ``cluster``, one task each (frame numbers
    follow the order given); returns the exit status, the number of frames
    that failed (at most 100). The manifest defaults to `MANIFEST_NAME` in
    the working folder."""
    cwd = os.getcwd()
    jobs: list[FrameJob] = []
    missing: list[FrameFailure] = []
    c = None if crop is None else (float(crop[0]), float(crop[1]), float(crop[2]), float(crop[3]))
    per = _threads_for(cluster, threads)
    for i, f in enumerate(files, start=1):
        path = os.path.abspath(f)
        try:
            stamp = rib_stamp(path)
        except OSError as e:
            missing.append(FrameFailure(i, f, f"cannot read: {e.strerror or e}"))
            continue
        jobs.append(
            RibJob(path, i, stamp, path, cwd, per, c, resolution, allow_procedurals, label=f)
        )
    man = Manifest.load(manifest if manifest is not None else os.path.join(cwd, MANIFEST_NAME))
    for m in missing:
        click.echo(f"frame {m.number} {m.label}: error: {m.message}", err=True)
    report = (
        _run(cluster, jobs, man, retries=retries, force=force, quiet=quiet)
        if jobs
        else FarmReport(0)
    )
    report.failed.extend(missing)
    report.total += len(missing)
    FarmConsole(quiet).summary(report)
    return report.exit_status


def render_movie(
    cfg: MovieConfig,
    movie: Movie,
    cluster: str,
    *,
    retries: int = 2,
    force: bool = False,
    quiet: bool = False,
    settings: Mapping[str, Any] | None = None,
) -> int:
    """Renders the frames of ``movie`` (built from ``cfg``) on ``cluster``:
    each worker builds the movie from the configuration itself and renders
    its frames into ``movie.frames_dir``. Returns the number of frames that
    failed (at most 100); the caller assembles the video when it is 0."""
    frames = movie.frames_dir
    frames.mkdir(parents=True, exist_ok=True)
    jobs: list[FrameJob] = list(
        movie_jobs(cfg, frames, movie.n_frames, _threads_for(cluster, movie.threads))
    )
    man = Manifest.load(frames / MANIFEST_NAME)
    try:
        report = _run(
            cluster, jobs, man, retries=retries, force=force, quiet=quiet, settings=settings
        )
    finally:
        for d in Path(frames).glob(".farm-*"):
            shutil.rmtree(d, ignore_errors=True)
    FarmConsole(quiet).summary(report)
    return report.exit_status
