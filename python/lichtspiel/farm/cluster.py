"""Opening a Dask cluster from a ``--cluster`` specification.

``local`` / ``local:N``
    A `distributed.LocalCluster` of N worker processes (default: one per
    core), one thread each.
``tcp://HOST:PORT``
    An existing scheduler (``dask scheduler`` and ``dask worker`` started by
    hand or by a batch system; ``dask worker --nworkers N --nthreads 1``
    matches one render a process). Workers must see the same files under
    the same paths and import the same lichtspiel.
``slurm`` / ``pbs`` / ``sge``, optionally ``:JOBS``
    dask-jobqueue (``pip install 'lichtspiel[cluster]'``) submits JOBS batch
    jobs (default 1), each running a Dask worker process per core. Queue, account, cores, memory,
    walltime and the rest come from dask-jobqueue's own configuration
    (``~/.config/dask/jobqueue.yaml``, key ``jobqueue.slurm`` etc., or
    environment variables such as ``DASK_JOBQUEUE__SLURM__QUEUE=short``),
    overridden by the ``settings`` a caller passes (a ``[cluster]`` table).
    For example ``~/.config/dask/jobqueue.yaml``::

        jobqueue:
          slurm:
            queue: short
            account: astro
            cores: 8          # a job: 8 worker processes, one frame each at a time
            memory: 16GB
            walltime: "02:00:00"
            log_directory: farm-logs

    Jobs start the worker with the same Python and put this lichtspiel on
    PYTHONPATH; the frames, the RIB or snapshot files and the manifest must
    be on a filesystem every node sees under the same path.
"""

from __future__ import annotations

import logging
import os
import re
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from lichtspiel.errors import LichtspielError

__all__ = ["ClusterSpec", "open_cluster", "parse_spec"]

_JOBQUEUE = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "sge": "SGECluster"}


@dataclass(frozen=True)
class ClusterSpec:
    """A parsed ``--cluster`` value: ``kind`` is ``local``, ``address`` or a
    batch system; ``count`` the local workers or batch jobs."""

    kind: str
    count: int = 0
    address: str = ""


def parse_spec(spec: str) -> ClusterSpec:
    """Parses a ``--cluster`` value; raises `LichtspielError` naming what is
    accepted.

    >>> parse_spec("local:2")
    ClusterSpec(kind='local', count=2, address='')
    >>> parse_spec("slurm").count
    1
    """
    s = spec.strip()
    if re.fullmatch(r"(tcp|tls|ucx|inproc)://\S+", s):
        return ClusterSpec("address", address=s)
    m = re.fullmatch(r"(local|slurm|pbs|sge)(?::(\d+))?", s)
    if not m:
        raise LichtspielError(
            f"--cluster {spec!r}: expected local[:N], tcp://HOST:PORT, "
            "slurm[:JOBS], pbs[:JOBS] or sge[:JOBS]"
        )
    count = int(m.group(2)) if m.group(2) else 0
    if m.group(2) and count < 1:
        raise LichtspielError(f"--cluster {spec!r}: the count must be at least 1")
    if m.group(1) == "local":
        return ClusterSpec("local", count or (os.cpu_count() or 1))
    return ClusterSpec(m.group(1), count or 1)


def _package_root() -> str:
    import lichtspiel

    return os.path.dirname(os.path.dirname(os.path.abspath(lichtspiel.__file__)))


def _pythonpath() -> str:
    """PYTHONPATH for workers: this lichtspiel first, then the caller's."""
    parts = [_package_root()] + [
        os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p
    ]
    return os.pathsep.join(dict.fromkeys(parts))


@contextmanager
def open_cluster(
    spec: str | ClusterSpec, *, dashboard: bool = True, settings: Mapping[str, Any] | None = None
) -> Iterator[Any]:
    """A `distributed.Client` on the cluster ``spec`` names, closed (and a
    cluster this opened shut down) on exit."""
    cs = parse_spec(spec) if isinstance(spec, str) else spec
    try:
        import distributed
    except ImportError:
        raise LichtspielError("--cluster needs Dask: pip install distributed") from None
    dist: Any = distributed  # untyped: calls through Any
    Client, LocalCluster = dist.Client, dist.LocalCluster
    if cs.kind == "address":
        try:
            client = Client(cs.address, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise LichtspielError(f"cannot reach the Dask scheduler at {cs.address}: {e}") from None
        with client:
            yield client
        return
    if cs.kind == "local":
        with warnings.catch_warnings():
            # "Port 8787 is already in use": another port is taken, and the
            # address printed is the one in use.
            warnings.filterwarnings("ignore", "Port .* is already in use", UserWarning)
            cluster: Any = LocalCluster(
                n_workers=cs.count,
                threads_per_worker=1,
                processes=True,
                silence_logs=logging.CRITICAL,
                dashboard_address=":8787" if dashboard else None,
                env={"PYTHONPATH": _pythonpath()},
            )
    else:
        cluster = _jobqueue(cs, settings or {})
    with cluster, Client(cluster) as client:
        yield client


def _jobqueue(cs: ClusterSpec, settings: Mapping[str, Any]) -> Any:
    try:
        import dask_jobqueue
    except ImportError:
        raise LichtspielError(
            f"--cluster {cs.kind} needs dask-jobqueue: pip install 'lichtspiel[cluster]'"
        ) from None
    cls = getattr(dask_jobqueue, _JOBQUEUE[cs.kind])
    kw = dict(settings)
    prologue = list(kw.pop("job_script_prologue", []))
    prologue.append(f"export PYTHONPATH={_pythonpath()}")
    if "processes" not in kw:
        # A worker process per core, one frame at a time each (as local:N).
        import dask

        cores = kw.get("cores") or dask.config.get(f"jobqueue.{cs.kind}.cores", None)
        if cores:
            kw["processes"] = int(cores)
    try:
        cluster = cls(job_script_prologue=prologue, silence_logs=logging.CRITICAL, **kw)
    except (ValueError, TypeError) as e:
        raise LichtspielError(
            f"--cluster {cs.kind}: {e} (set queue, cores, memory and "
            f"walltime in the jobqueue.{cs.kind} Dask configuration)"
        ) from None
    cluster.scale(jobs=cs.count)
    return cluster
