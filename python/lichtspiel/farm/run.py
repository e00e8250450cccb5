"""The farm's loop on the submitting side: one Dask task per frame.

Frames the manifest records as finished (for the same source, with every
output present and matching its checksum) are kept; the others are
submitted in order. A worker lost while rendering has its frames
rescheduled by the scheduler; a frame that keeps killing workers comes back
as `distributed.KilledWorker` and, like any unexpected exception, is
submitted again up to ``retries`` times. A data error fails its frame at
once. The manifest is saved at most once a second while frames land, and
at the end, also after an interrupt.
"""

from __future__ import annotations

import contextlib
import datetime
import glob
import os
import queue
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from lichtspiel.errors import LichtspielError
from lichtspiel.farm.jobs import FrameJob, FrameOutcome, run_job
from lichtspiel.farm.manifest import FrameRecord, Manifest

__all__ = ["FarmReport", "FrameFailure", "render_jobs"]

# The exit status counts failed frames up to here.
MAX_EXIT_STATUS = 100
_SAVE_EVERY_S = 1.0


@dataclass(frozen=True)
class FrameFailure:
    """A frame that did not land, with the reason."""

    number: int
    label: str
    message: str


@dataclass
class FarmReport:
    """What a farm run did: frames rendered, kept from before, and failed."""

    total: int
    rendered: list[FrameOutcome] = field(default_factory=list)
    kept: list[str] = field(default_factory=list)
    failed: list[FrameFailure] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def exit_status(self) -> int:
        """The number of failed frames (at most 100): 0 when all landed."""
        return min(len(self.failed), MAX_EXIT_STATUS)


def render_jobs(
    client: Any,
    jobs: Sequence[FrameJob],
    manifest: Manifest,
    *,
    force: bool = False,
    retries: int = 2,
    on_start: Callable[[int, int], None] | None = None,
    on_frame: Callable[[FrameJob, FrameOutcome], None] | None = None,
    on_failure: Callable[[FrameFailure], None] | None = None,
    on_lost: Callable[[str, list[int]], None] | None = None,
) -> FarmReport:
    """Renders on ``client``'s cluster the ``jobs`` the manifest does not
    record as finished (all of them with ``force``).

    ``on_start(to_render, kept)`` is called once the work is known,
    ``on_frame`` as each frame lands and ``on_failure`` for each frame
    that fails for good; ``on_lost(worker, frame_numbers)`` when a worker
    dies with frames in work (the scheduler gives them to others). Returns
    the report; ``KeyboardInterrupt`` cancels the frames in flight, saves
    the manifest and propagates.
    """
    import distributed

    dist: Any = distributed  # untyped: calls through Any
    KilledWorker, as_completed = dist.KilledWorker, dist.as_completed
    t0 = time.perf_counter()
    report = FarmReport(len(jobs))
    keys = [j.key for j in jobs]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise LichtspielError(f"{dup}: given twice (one frame, one task)")
    todo: list[FrameJob] = []
    for j in jobs:
        if not force and manifest.done(j.key, j.stamp):
            report.kept.append(j.key)
        else:
            manifest.forget(j.key)
            todo.append(j)
    if on_start is not None:
        on_start(len(todo), len(report.kept))
    tries: dict[str, int] = {}
    by_key = {j.key: j for j in todo}

    def submit(j: FrameJob) -> Any:
        tries[j.key] = tries.get(j.key, 0) + 1
        return client.submit(
            run_job,
            j,
            key=f"lichtspiel-frame-{j.number}-try{tries[j.key]}"
            f"-{os.getpid()}-{time.monotonic_ns()}",
            pure=False,
            priority=-j.number,
        )

    lost: queue.SimpleQueue[tuple[str, list[str]]] = queue.SimpleQueue()

    def worker_events(event: tuple[float, Any]) -> None:
        # On the client's event loop thread: hand over to the loop below.
        msg = event[1]
        if (
            isinstance(msg, dict)
            and msg.get("action") == "remove-worker"
            and not msg.get("expected")
        ):
            lost.put((str(msg.get("worker")), [str(k) for k in msg.get("processing-tasks", [])]))

    def report_lost() -> None:
        while not lost.empty():
            worker, tasks = lost.get()
            nums = sorted(numbers[t] for t in tasks if t in numbers)
            if on_lost is not None:
                on_lost(worker, nums)

    futures = {submit(j): j.key for j in todo}
    numbers = {f.key: by_key[k].number for f, k in futures.items()}
    if on_lost is not None:
        client.subscribe_topic("all", worker_events)
    pending = as_completed(list(futures))
    last_save = time.monotonic()
    try:
        for fut in pending:
            report_lost()
            key = futures.pop(fut)
            job = by_key[key]
            try:
                out: FrameOutcome = fut.result()
            except KilledWorker:
                why = "the workers rendering it died (out of memory, or killed)"
            except Exception as e:
                why = f"{type(e).__name__}: {e}"
            else:
                if out.error is None:
                    manifest.record(key, _record(job, out))
                    report.rendered.append(out)
                    if on_frame is not None:
                        on_frame(job, out)
                else:
                    _fail(report, FrameFailure(job.number, job.label, out.error), on_failure)
                if time.monotonic() - last_save > _SAVE_EVERY_S:
                    manifest.save()
                    last_save = time.monotonic()
                continue
            if tries[key] <= retries:
                nf = submit(job)
                futures[nf] = key
                numbers[nf.key] = job.number
                pending.add(nf)
            else:
                attempts = f" (after {tries[key]} attempts)" if tries[key] > 1 else ""
                _fail(report, FrameFailure(job.number, job.label, why + attempts), on_failure)
    finally:
        if on_lost is not None:
            with contextlib.suppress(Exception):
                client.unsubscribe_topic("all")
        report_lost()
        if futures:
            with contextlib.suppress(Exception):
                client.cancel(list(futures))
        manifest.save()
    _clean_temporaries(report.rendered)
    report.seconds = time.perf_counter() - t0
    return report


def _fail(
    report: FarmReport, f: FrameFailure, on_failure: Callable[[FrameFailure], None] | None
) -> None:
    report.failed.append(f)
    if on_failure is not None:
        on_failure(f)


def _record(job: FrameJob, out: FrameOutcome) -> FrameRecord:
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return FrameRecord(
        job.number,
        job.stamp,
        out.outputs,
        out.seconds,
        out.worker,
        out.host,
        out.pid,
        out.rss_mib,
        now,
    )


def _clean_temporaries(done: Sequence[FrameOutcome]) -> None:
    """Removes what a worker killed mid-write left beside a frame that has
    since landed (the display drivers' ``.NAME.PID.N.tmp``)."""
    for out in done:
        for o in out.outputs:
            d, name = os.path.split(o.path)
            for p in glob.glob(os.path.join(glob.escape(d), f".{glob.escape(name)}.*.tmp")):
                with contextlib.suppress(OSError):
                    os.unlink(p)
