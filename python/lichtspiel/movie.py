"""Frames to video: render a run's frames in-process and assemble the movie.

A `Movie` takes the interpolated motion of a run (`lichtspiel.motion`), a
star look, a camera path and render settings. `Movie.render_frames` writes
``frames/frame_00001.png ...``: each frame is rendered into a temporary
file beside its final name and renamed when complete, so a frame on disk is
never half-written, and a re-run skips the frames already there (a PNG
counts as complete when it ends with its IEND chunk; a truncated one is
rendered again). `Movie.write_rib` writes the frames' RIB instead, with the
shaders' sources, for other RenderMan renderers. `assemble_video` encodes
the PNG sequence as H.264 in an MP4 with PyAV.

Examples
--------
>>> png_complete("no-such-file.png")
False
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from lichtspiel import render, shaders
from lichtspiel.errors import LichtspielError
from lichtspiel.motion import FrameState, Motion
from lichtspiel.scene import (
    STAR_SHADERS,
    Camera,
    CameraPath,
    FrameWriter,
    RenderSettings,
    StarLook,
    Stars,
)
from lichtspiel.scene.errors import SceneError
from lichtspiel.snapshots.model import Family, Snapshot

__all__ = ["FrameReport", "Movie", "assemble_video", "motion_from_snapshots", "png_complete"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"IEND\xaeB`\x82"


def png_complete(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a whole PNG file: its signature and, at the very
    end, the IEND chunk (what an interrupted or truncated write lacks)."""
    try:
        with open(path, "rb") as f:
            head = f.read(8)
            f.seek(0, os.SEEK_END)
            if f.tell() < 8 + 12 + 12:
                return False
            f.seek(-8, os.SEEK_END)
            tail = f.read(8)
    except OSError:
        return False
    return head == _PNG_SIGNATURE and tail == _PNG_END


def motion_from_snapshots(snaps: Sequence[Snapshot], columns: Sequence[str] = ()) -> Motion:
    """`Motion.from_snapshots`, also carrying the per-particle ``columns``
    named (for colour, size or a camera that follows one galaxy).

    Raises `SceneError` for an empty snapshot or a column a snapshot lacks.
    """
    if not snaps:
        raise SceneError("no snapshots to make a movie of")
    for s in snaps:
        if len(s) == 0:
            raise SceneError(f"{s.source}: the snapshot is empty (no particles)")
    wanted = [c for c in dict.fromkeys(columns) if c not in ("family", "masses", "mass")]
    if not wanted:
        return Motion.from_snapshots(snaps)
    attrs: list[dict[str, npt.NDArray[Any]]] = []
    for s in snaps:
        a: dict[str, npt.NDArray[Any]] = {"family": s.family}
        if s.masses is not None:
            a["masses"] = np.asarray(s.masses.value)
        for c in wanted:
            if c not in s.columns:
                have = ", ".join(sorted(s.columns)) or "none"
                raise SceneError(f"{s.source}: no column {c!r} (have: {have})")
            a[c] = np.asarray(getattr(s.columns[c], "value", s.columns[c]))
        attrs.append(a)
    return Motion.from_snapshots(snaps, attributes=attrs)


@dataclass(frozen=True)
class FrameReport:
    """One frame done: its index (from 0), file, whether it was skipped as
    already complete, seconds spent and the renderer's statistics."""

    index: int
    path: Path
    skipped: bool
    seconds: float
    stats: Mapping[str, float] = field(default_factory=dict)


class Movie:
    """The frames of a movie over a run.

    Parameters
    ----------
    motion
        The particles' motion; frames are evenly spaced in its time span.
    look, camera, settings
        Star look, camera path and image settings.
    n_frames
        Number of frames.
    directory
        Output folder: ``frames/`` (PNGs), ``rib/`` (``write_rib``) and the
        video go here.
    threads
        Render threads (0: every core).
    """

    def __init__(
        self,
        motion: Motion,
        look: StarLook,
        camera: CameraPath,
        settings: RenderSettings,
        n_frames: int,
        directory: str | os.PathLike[str],
        threads: int = 0,
    ) -> None:
        if n_frames < 1:
            raise SceneError(f"frames: expected at least 1, found {n_frames}")
        self.motion = motion
        self.camera = camera
        self.settings = settings
        self.n_frames = n_frames
        self.directory = Path(directory)
        self.threads = threads
        self.times = motion.frame_times(n_frames)
        first = motion.at(float(self.times[0]))
        self._particles = (len(first.ids), int(first.ids.sum()) if len(first.ids) else 0)
        self.look = look.fit(first.attributes)
        # The camera path may look at the particles (follow, orbit around
        # the centre of mass): give it the frames it asks for.
        want = min(n_frames, camera.probes())
        probe = np.unique(np.linspace(0, n_frames - 1, want).round().astype(int))
        camera.prepare([first if i == 0 else motion.at(float(self.times[i])) for i in probe])
        # Check every option that can fail on the first frame, before any work.
        stars, _ = self.stars(0)
        if not len(stars) and not len(stars.black_holes):
            have = sorted(
                {Family(int(f)).name.lower() for f in np.unique(first.attributes.get("family", []))}
            )
            raise SceneError(
                "nothing to draw: no particle of the families drawn "
                f"(the run has: {', '.join(have) or 'none'}; set look.families)"
            )

    @property
    def frames_dir(self) -> Path:
        """Folder of the PNG sequence."""
        return self.directory / "frames"

    def frame_path(self, i: int) -> Path:
        """The PNG of frame ``i`` (from 0; files are numbered from 1)."""
        return self.frames_dir / f"frame_{i + 1:05d}.png"

    def state(self, i: int) -> FrameState:
        """The particles at frame ``i``."""
        return self.motion.at(float(self.times[i]))

    def stars(self, i: int) -> tuple[Stars, Camera]:
        """The stars and the camera of frame ``i``."""
        st = self.state(i)
        stars = self.look.stars(st.ids, st.positions, st.weights, st.attributes)
        u = i / (self.n_frames - 1) if self.n_frames > 1 else 0.0
        return stars, self.camera.camera(u, st)

    def _clean_stale(self) -> None:
        """Removes temporary files that a killed run left (those of runs still
        going, named by their process id, stay)."""
        stale = [p for p in self.frames_dir.glob(".*.tmp-*") if not _alive(p.name)]
        stale += [p for p in self.directory.glob(".rib-*") if not _alive(p.name)]
        for p in stale:
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                with contextlib.suppress(OSError):
                    p.unlink()

    def fingerprint(self) -> str:
        """A digest of everything that decides the pixels: look, camera,
        image settings, frame count and the run's times and size."""
        key = repr(
            (
                self.look,
                self.camera,
                self.settings,
                self.n_frames,
                self.motion.times.tolist(),
                self._particles,
            )
        )
        return hashlib.sha256(key.encode()).hexdigest()[:16]

    def _check_fingerprint(self) -> None:
        """Refuses to add frames to a folder whose frames were made with other
        settings (a movie mixing them would be wrong); records ours."""
        mark = self.frames_dir / ".lichtspiel-frames"
        mine = self.fingerprint()
        if mark.exists():
            theirs = mark.read_text().strip()
            done = any(png_complete(p) for p in self.frames_dir.glob("frame_*.png"))
            if theirs != mine and done:
                raise SceneError(
                    f"{self.frames_dir}: holds frames made with another "
                    "configuration; remove them or choose another output "
                    "directory"
                )
        if not mark.exists() or mark.read_text().strip() != mine:
            mark.write_text(mine + "\n")

    def render_frames(
        self,
        progress: Callable[[FrameReport], None] | None = None,
        buckets: Callable[[int, int], None] | None = None,
        frames: Sequence[int] | None = None,
    ) -> list[FrameReport]:
        """Renders the frames not yet complete; returns a report per frame.

        ``progress`` is called after each frame, ``buckets(done, total)``
        during each. A frame is written under a temporary name and renamed
        when whole, so interrupting never leaves a partial PNG."""
        self.frames_dir.mkdir(parents=True, exist_ok=True)
        self._check_fingerprint()
        # RIB goes to a folder of this process's own, removed at the end.
        ribdir = self.directory / f".rib-{os.getpid()}"
        self._clean_stale()
        writer = FrameWriter(ribdir, self.look, self.settings)
        reports: list[FrameReport] = []
        try:
            for i in frames if frames is not None else range(self.n_frames):
                final = self.frame_path(i)
                if png_complete(final):
                    rep = FrameReport(i, final, True, 0.0)
                else:
                    rep = self._render_one(writer, i, final, buckets)
                reports.append(rep)
                if progress is not None:
                    progress(rep)
        finally:
            writer.close()
            shutil.rmtree(ribdir, ignore_errors=True)
        return reports

    def _render_one(
        self, writer: FrameWriter, i: int, final: Path, buckets: Callable[[int, int], None] | None
    ) -> FrameReport:
        t0 = time.perf_counter()
        stars, cam = self.stars(i)
        pid = os.getpid()
        rib = writer.directory / f".frame_{i + 1:05d}.tmp-{pid}.rib"
        tmp = final.with_name(f".{final.name}.tmp-{pid}.png")
        try:
            writer.write(rib, stars, cam, os.fspath(tmp), driver="png", mode="rgb", frame=i + 1)
            result = render.render_file(rib, threads=self.threads, progress=buckets)
            if result.errors:
                raise LichtspielError(
                    f"frame {i + 1}: the renderer reported: " + "; ".join(result.errors[:3])
                )
            if not png_complete(tmp):
                raise LichtspielError(f"frame {i + 1}: the renderer wrote no image to {tmp}")
            os.replace(tmp, final)
        finally:
            for p in (rib, tmp):
                with contextlib.suppress(OSError):
                    p.unlink()
        stats = result.frames[0].stats if result.frames else {}
        return FrameReport(i, final, False, time.perf_counter() - t0, dict(stats))

    def write_rib(
        self,
        directory: str | os.PathLike[str] | None = None,
        progress: Callable[[FrameReport], None] | None = None,
    ) -> Path:
        """Writes every frame's RIB (``frame_00001.rib ...``), the header
        archive ``look.rib`` and the shaders' sources in ``shaders/``, for any
        RenderMan renderer (images go to ``frame_00001.tif``, the ``"file"``
        display). Returns the folder."""
        out = Path(directory) if directory is not None else self.directory / "rib"
        (out / "shaders").mkdir(parents=True, exist_ok=True)
        for name in STAR_SHADERS:
            (out / "shaders" / f"{name}.sl").write_text(shaders.source(name))
        writer = FrameWriter(out, self.look, self.settings, portable=True)
        try:
            for i in range(self.n_frames):
                t0 = time.perf_counter()
                stars, cam = self.stars(i)
                path = out / f"frame_{i + 1:05d}.rib"
                writer.write(
                    path,
                    stars,
                    cam,
                    f"frame_{i + 1:05d}.tif",
                    driver="file",
                    mode="rgb",
                    frame=i + 1,
                )
                if progress is not None:
                    progress(FrameReport(i, path, False, time.perf_counter() - t0))
        finally:
            writer.close()
        return out


def _alive(name: str) -> bool:
    """Whether the process whose id ends a temporary name (``...tmp-1234.png``,
    ``.rib-1234``) is running."""
    digits = name.rsplit("-", 1)[-1].split(".", 1)[0]
    if not digits.isdigit():
        return False
    pid = int(digits)
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _frames(paths: Sequence[Path]) -> Iterator[Any]:
    import av

    for p in paths:
        with av.open(os.fspath(p)) as c:
            yield next(c.decode(video=0))


def assemble_video(
    frames: Sequence[str | os.PathLike[str]],
    output: str | os.PathLike[str],
    fps: int = 25,
    crf: int = 18,
    progress: Callable[[int], None] | None = None,
) -> Path:
    """Encodes PNG ``frames`` (in order) as an H.264 MP4 at ``fps``.

    Written under a temporary name and renamed when complete. Odd widths or
    heights are scaled to the even size below (H.264 4:2:0 needs even sizes).
    ``progress(i)`` is called after each frame is encoded.
    """
    import av

    paths = [Path(p) for p in frames]
    if not paths:
        raise LichtspielError("no frames to make a video of")
    for p in paths:
        if not png_complete(p):
            raise LichtspielError(f"{p}: frame missing or incomplete; render the frames first")
    out = Path(output)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    try:
        with av.open(os.fspath(tmp), "w", format="mp4") as container:
            stream: Any = None
            for i, frame in enumerate(_frames(paths)):
                if stream is None:
                    stream = container.add_stream("libx264", rate=fps)
                    stream.width = frame.width - frame.width % 2
                    stream.height = frame.height - frame.height % 2
                    stream.pix_fmt = "yuv420p"
                    stream.options = {"crf": str(crf), "preset": "medium"}
                img = frame.reformat(width=stream.width, height=stream.height, format="yuv420p")
                img.pts = i
                for packet in stream.encode(img):
                    container.mux(packet)
                if progress is not None:
                    progress(i)
            for packet in stream.encode():
                container.mux(packet)
        os.replace(tmp, out)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
    return out
