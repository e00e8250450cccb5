"""Helpers shared by the benchmarks."""

from __future__ import annotations

import os
import subprocess
import time


def timed(
    cmd: list[str] | str, shell: bool = False, env: dict[str, str] | None = None
) -> tuple[float, float, str]:
    """Runs a command; returns (seconds, peak RSS in MiB, stdout).

    The RSS is the command's own, from wait4 on its process (for a shell
    pipeline: the shell's, so pipelines are timed but not weighed).
    """
    dt, rss, _, out = timed_cpu(cmd, shell, env)
    return dt, rss, out


def timed_cpu(
    cmd: list[str] | str, shell: bool = False, env: dict[str, str] | None = None
) -> tuple[float, float, float, str]:
    """As [`timed`], with the command's CPU seconds (user and system, all its
    threads) after the RSS: (seconds, peak RSS in MiB, CPU seconds, stdout).
    CPU seconds leave out the time the command waited for a core (other
    processes of this machine), so they tell a busy machine from a slower
    program; they still grow where the cores themselves run slower (a
    virtual machine's host shared with others)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, shell=shell, stdout=subprocess.PIPE, text=True, env=env)
    assert p.stdout is not None
    out = p.stdout.read()
    _, status, usage = os.wait4(p.pid, 0)
    dt = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"command failed ({status}): {cmd if shell else cmd[:3]}")
    return dt, usage.ru_maxrss / 1024, usage.ru_utime + usage.ru_stime, out
