"""The record of finished frames that lets a re-run skip them.

A manifest is one JSON file::

    {"version": 1,
     "frames": {"/abs/frames/f_00001.rib": {
         "number": 1, "stamp": "rib 1843 1734012345000000000",
         "outputs": [{"path": "/abs/frames/frame_00001.png", "size": 40961,
                      "sha256": "9f2c..."}],
         "seconds": 0.41, "worker": "tcp://127.0.0.1:40123", "host": "node7",
         "pid": 4242, "rss_mib": 91.5, "finished": "2026-12-12T17:20:00Z"}}}

Each entry is keyed by the frame's source (a RIB path, or a movie frame's
name) and carries a ``stamp`` of that source, so a changed RIB or movie
configuration is rendered again. The file is rewritten whole under a
temporary name, synced and renamed, so a reader (or a killed run) never sees
half of it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from lichtspiel.errors import LichtspielError

__all__ = ["FrameRecord", "Manifest", "OutputRecord", "file_digest"]

_VERSION = 1


def file_digest(path: str | os.PathLike[str]) -> tuple[int, str]:
    """``(size, sha256 hex)`` of a file, read in 1 MiB blocks."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
            size += len(block)
    return size, h.hexdigest()


@dataclass(frozen=True)
class OutputRecord:
    """One image file a frame wrote."""

    path: str
    size: int
    sha256: str

    def intact(self) -> bool:
        """Whether the file is there with the recorded size and checksum."""
        try:
            if os.path.getsize(self.path) != self.size:
                return False
            return file_digest(self.path) == (self.size, self.sha256)
        except OSError:
            return False


@dataclass(frozen=True)
class FrameRecord:
    """A finished frame: what it wrote, how long it took and where."""

    number: int
    stamp: str
    outputs: tuple[OutputRecord, ...]
    seconds: float
    worker: str
    host: str
    pid: int
    rss_mib: float
    finished: str = ""

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["outputs"] = [asdict(o) for o in self.outputs]
        return d

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> FrameRecord:
        outs = tuple(
            OutputRecord(str(o["path"]), int(o["size"]), str(o["sha256"])) for o in d["outputs"]
        )
        return cls(
            int(d["number"]),
            str(d["stamp"]),
            outs,
            float(d["seconds"]),
            str(d["worker"]),
            str(d["host"]),
            int(d["pid"]),
            float(d["rss_mib"]),
            str(d.get("finished", "")),
        )


@dataclass
class Manifest:
    """The finished frames of a farm run, kept in ``path``."""

    path: Path
    frames: dict[str, FrameRecord] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Manifest:
        """Reads ``path``; a missing file is an empty manifest. Raises
        `LichtspielError` for a file that is not a manifest."""
        p = Path(path)
        try:
            text = p.read_text()
        except FileNotFoundError:
            return cls(p)
        try:
            data = json.loads(text)
            if data.get("version") != _VERSION:
                raise ValueError(f"version {data.get('version')!r}, expected {_VERSION}")
            frames = {str(k): FrameRecord.from_json(v) for k, v in data["frames"].items()}
        except (ValueError, KeyError, TypeError, AttributeError) as e:
            raise LichtspielError(
                f"{p}: not a lichtspiel farm manifest ({e}); remove it or use --force"
            ) from None
        return cls(p, frames)

    def done(self, key: str, stamp: str) -> bool:
        """Whether frame ``key`` is recorded for this ``stamp`` and every
        output it wrote is on disk with its recorded size and checksum."""
        rec = self.frames.get(key)
        return (
            rec is not None
            and rec.stamp == stamp
            and bool(rec.outputs)
            and all(o.intact() for o in rec.outputs)
        )

    def record(self, key: str, rec: FrameRecord) -> None:
        self.frames[key] = rec

    def forget(self, key: str) -> None:
        self.frames.pop(key, None)

    def save(self) -> None:
        """Writes the manifest atomically (temporary file, fsync, rename)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        data = {
            "version": _VERSION,
            "frames": {k: v.to_json() for k, v in sorted(self.frames.items())},
        }
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            with open(tmp, "w") as f:
                json.dump(data, f, indent=1)
                f.write("\n")
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        finally:
            with contextlib.suppress(OSError):
                tmp.unlink()

    def __iter__(self) -> Iterator[str]:
        return iter(self.frames)

    def __len__(self) -> int:
        return len(self.frames)
