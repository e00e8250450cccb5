"""The Dask farm on real LocalCluster worker processes (no mocks): frames
bit-identical to a serial render, a killed worker, an interrupted and
resumed run, a corrupt frame failing alone."""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from lichtspiel import farm, render, ri
from lichtspiel.cli import cli
from lichtspiel.errors import LichtspielError

pytest.importorskip("distributed")

PYTHON_DIR = Path(farm.__file__).resolve().parents[2]


# A RunProgram helper that takes `pause` seconds over each request before
# answering with a sphere: frames that take a known time however fast the
# renderer is.
_SLOW_HELPER = """\
import sys, time
for line in sys.stdin:
    time.sleep(float(line.split()[1]))
    sys.stdout.buffer.write(b"Sphere 1 -1 1 360\\n\\377")
    sys.stdout.buffer.flush()
"""


def _ribs(
    folder: Path, n: int, spheres: int = 1, samples: int = 1, pause: float = 0.0
) -> list[Path]:
    """``n`` 64x64 RIB frames (a sphere turning, or ``spheres`` small ones
    to make a frame take longer), each displaying ``frame_NNNNN.png``
    relative to the working folder. With ``pause``, the turning sphere
    comes from a RunProgram helper that first waits that many seconds."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(7)
    centres = rng.uniform(-1.5, 1.5, (spheres, 3))
    helper = folder / "slow_helper.py"
    if pause:
        helper.write_text(_SLOW_HELPER)
    paths = []
    for i in range(1, n + 1):
        p = folder / f"f_{i:05d}.rib"
        ri.Begin(os.fspath(p))
        ri.Format(64, 64, 1)
        ri.PixelSamples(samples, samples)
        ri.Display(f"frame_{i:05d}.png", "png", "rgba")
        ri.Projection(ri.PERSPECTIVE, {ri.FOV: 30})
        ri.Translate(0, 0, 6)
        ri.WorldBegin()
        ri.LightSource("distantlight", {})
        ri.Surface("plastic")
        ri.Rotate(i * 7.0, 0, 1, 0)
        if pause:
            command = f"{shlex.quote(sys.executable)} {shlex.quote(os.fspath(helper))}"
            ri.Procedural(ri.RUNPROGRAM, [command, str(pause)], [-1, 1, -1, 1, -1, 1])
        elif spheres == 1:
            ri.Sphere(1, -1, 1, 360, {"constant color Cs": (1, 0.8, 0.6)})
        else:
            for c in centres:
                ri.TransformBegin()
                ri.Translate(*c)
                ri.Sphere(0.3, -0.3, 0.3, 360)
                ri.TransformEnd()
        ri.WorldEnd()
        ri.End()
        paths.append(p)
    return paths


def _serial(ribs: list[Path], folder: Path, monkeypatch) -> dict[str, bytes]:
    """The frames rendered one after the other in this process."""
    folder.mkdir(parents=True, exist_ok=True)
    with monkeypatch.context() as m:
        m.chdir(folder)
        for p in ribs:
            assert render.render_file(p, threads=1, allow_procedurals=True).ok
    return {f.name: f.read_bytes() for f in sorted(folder.glob("frame_*.png"))}


def _jobs(ribs: list[Path], cwd: Path, start: int = 1) -> list[farm.RibJob]:
    return [
        farm.RibJob(
            os.fspath(p),
            i,
            farm.rib_stamp(os.fspath(p)),
            os.fspath(p),
            os.fspath(cwd),
            threads=1,
            allow_procedurals=True,
            label=p.name,
        )
        for i, p in enumerate(ribs, start=start)
    ]


def _frames(folder: Path) -> dict[str, bytes]:
    return {f.name: f.read_bytes() for f in sorted(folder.glob("frame_*.png"))}


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


@pytest.fixture(scope="module")
def client():
    with farm.open_cluster("local:2", dashboard=False) as c:
        c.wait_for_workers(2, timeout=60)
        yield c


def test_parse_spec():
    assert farm.parse_spec("local:3") == farm.ClusterSpec("local", 3)
    assert farm.parse_spec("local").count == (os.cpu_count() or 1)
    assert farm.parse_spec("tcp://10.0.0.1:8786").address == "tcp://10.0.0.1:8786"
    assert farm.parse_spec("slurm:4") == farm.ClusterSpec("slurm", 4)
    for bad in ("locale", "local:0", "http://x", "slurm:-1"):
        with pytest.raises(LichtspielError, match="--cluster"):
            farm.parse_spec(bad)


def test_two_workers_match_a_serial_render(client, tmp_path, monkeypatch):
    ribs = _ribs(tmp_path / "rib", 8)
    ref = _serial(ribs, tmp_path / "serial", monkeypatch)
    out = tmp_path / "farm"
    out.mkdir()
    man = farm.Manifest.load(out / "m.json")
    report = farm.render_jobs(client, _jobs(ribs, out), man)
    assert not report.failed
    assert len(report.rendered) == 8
    assert _frames(out) == ref
    assert len({o.pid for o in report.rendered}) == 2
    data = json.loads((out / "m.json").read_text())
    rec = data["frames"][os.fspath(ribs[0])]
    assert rec["outputs"][0]["path"] == os.fspath(out / "frame_00001.png")
    assert rec["outputs"][0]["sha256"] == farm.file_digest(out / "frame_00001.png")[1]
    assert rec["worker"].startswith("tcp://")
    assert rec["seconds"] > 0
    # A second run has nothing to do; --force renders everything again.
    again = farm.render_jobs(client, _jobs(ribs, out), farm.Manifest.load(out / "m.json"))
    assert (len(again.rendered), len(again.kept)) == (0, 8)
    forced = farm.render_jobs(
        client, _jobs(ribs, out), farm.Manifest.load(out / "m.json"), force=True
    )
    assert len(forced.rendered) == 8
    assert _frames(out) == ref


def test_an_existing_scheduler_by_address(client, tmp_path, monkeypatch):
    ribs = _ribs(tmp_path / "rib", 3)
    ref = _serial(ribs, tmp_path / "serial", monkeypatch)
    out = tmp_path / "farm"
    out.mkdir()
    with farm.open_cluster(client.scheduler.address) as other:
        report = farm.render_jobs(other, _jobs(ribs, out), farm.Manifest.load(out / "m.json"))
        with pytest.raises(LichtspielError, match="given twice"):
            farm.render_jobs(other, _jobs(ribs[:1] * 2, out), farm.Manifest(out / "x.json"))
    assert not report.failed
    assert _frames(out) == ref


def test_a_killed_worker_loses_no_frame(client, tmp_path, monkeypatch):
    # Each frame takes at least 0.2 s, so a worker is busy when the first
    # frame lands.
    ribs = _ribs(tmp_path / "rib", 10, pause=0.2)
    ref = _serial(ribs, tmp_path / "serial", monkeypatch)
    out = tmp_path / "farm"
    out.mkdir()
    killed: list[int] = []

    def kill_a_busy_worker(job, outcome):
        if killed:
            return
        busy = [w for w, tasks in client.processing().items() if tasks]
        if busy:
            pid = client.run(os.getpid, workers=busy[:1])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    lost: list[tuple[str, list[int]]] = []
    report = farm.render_jobs(
        client,
        _jobs(ribs, out),
        farm.Manifest.load(out / "m.json"),
        on_frame=kill_a_busy_worker,
        on_lost=lambda w, frames: lost.append((w, frames)),
    )
    assert killed, "no worker was busy to kill"
    assert len(lost) == 1
    assert lost[0][1], "the killed worker had no frame in work"
    assert killed[0] not in {o.pid for o in report.rendered if o.number in lost[0][1]}
    assert not report.failed
    assert sorted(o.number for o in report.rendered) == list(range(1, 11))
    assert _frames(out) == ref
    assert _leftovers(out) == []
    assert len(farm.Manifest.load(out / "m.json")) == 10
    client.wait_for_workers(2, timeout=60)


def test_rerun_renders_only_missing_and_damaged_frames(client, tmp_path, monkeypatch):
    ribs = _ribs(tmp_path / "rib", 8)
    ref = _serial(ribs, tmp_path / "serial", monkeypatch)
    out = tmp_path / "farm"
    out.mkdir()
    jobs = _jobs(ribs, out)
    farm.render_jobs(client, jobs[:5], farm.Manifest.load(out / "m.json"))
    # Frame 2 damaged on disk (same name, cut short), frame 4 removed.
    (out / "frame_00002.png").write_bytes(ref["frame_00002.png"][:100])
    (out / "frame_00004.png").unlink()
    report = farm.render_jobs(client, jobs, farm.Manifest.load(out / "m.json"))
    assert sorted(o.number for o in report.rendered) == [2, 4, 6, 7, 8]
    assert len(report.kept) == 3
    assert _frames(out) == ref


def test_a_corrupt_frame_fails_alone(client, tmp_path, monkeypatch):
    ribs = _ribs(tmp_path / "rib", 5)
    ref = _serial(ribs, tmp_path / "serial", monkeypatch)
    ribs[2].write_bytes(
        b'Format 64 64 1 Display "frame_00003.png" "png" "rgba"\n'
        b"WorldBegin Sphere 1 -1 \x9c\x01 garbage ]]] WorldEnd\n"
    )
    ribs[3].unlink()
    out = tmp_path / "farm"
    out.mkdir()
    gone = farm.RibJob(
        os.fspath(ribs[3]), 4, "gone", os.fspath(ribs[3]), os.fspath(out), label=ribs[3].name
    )
    jobs = [*_jobs(ribs[:3], out), gone, *_jobs(ribs[4:], out, start=5)]
    report = farm.render_jobs(client, jobs, farm.Manifest.load(out / "m.json"))
    failed = {f.number: f.message for f in report.failed}
    assert sorted(failed) == [3, 4]
    assert "f_00003.rib" in failed[3]
    assert "error" in failed[3]
    assert "f_00004.rib" in failed[4]
    assert "No such file" in failed[4]
    assert report.exit_status == 2
    got = _frames(out)
    for name in ("frame_00001.png", "frame_00002.png", "frame_00005.png"):
        assert got[name] == ref[name]
    man = farm.Manifest.load(out / "m.json")
    assert sorted(man.frames[k].number for k in man) == [1, 2, 5]


def test_an_unexpected_error_is_retried_then_reported(client, tmp_path):
    ribs = _ribs(tmp_path / "rib", 2)
    good, bad = _jobs(ribs, tmp_path)
    # A crop of two numbers is a caller's mistake, not the RIB's: the
    # renderer raises, the farm tries again, then reports it.
    bad = farm.RibJob(
        bad.key, bad.number, bad.stamp, bad.rib, bad.cwd, crop=(0.0, 1.0), label=bad.label
    )
    report = farm.render_jobs(client, [good, bad], farm.Manifest(tmp_path / "m.json"), retries=1)
    assert [o.number for o in report.rendered] == [1]
    (f,) = report.failed
    assert f.number == 2
    assert "IndexError" in f.message
    assert "after 2 attempts" in f.message


def test_render_cluster_command_reports_failures_without_traceback(tmp_path, monkeypatch):
    ribs = _ribs(tmp_path, 3)
    ribs[1].write_text('Format 64 64 1 Display "frame_00002.png" "png" "rgba" Spher 1\n')
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(
        cli, ["render", *map(str, ribs), "--cluster", "local:2", "--threads", "1"]
    )
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output
    assert re.search(r"frame 2 .*f_00002\.rib: error: .*Spher", r.output)
    assert "1 of 3 frames failed: 2" in r.output
    assert "dashboard:" in r.output
    assert (tmp_path / "frame_00001.png").exists()
    assert (tmp_path / "frame_00003.png").exists()
    assert (tmp_path / farm.MANIFEST_NAME).exists()
    r = CliRunner().invoke(cli, ["render", str(ribs[0]), "--force"])
    assert r.exit_code == 2
    assert "--cluster" in r.output


def test_a_movie_on_two_workers_matches_its_serial_render(client, tmp_path):
    from lichtspiel.movie_cli import build_movie, parse_config

    def config(folder: Path):
        return parse_config(
            {
                "input": {"stars": 300, "snapshots_count": 3},
                "output": {"directory": os.fspath(folder), "frames": 4},
                "render": {"resolution": [64, 48], "samples": [1, 1]},
            },
            "t",
        )

    build_movie(config(tmp_path / "serial"), lambda s: None).render_frames()
    cfg = config(tmp_path / "farm")
    jobs = farm.movie_jobs(cfg, tmp_path / "farm" / "frames", 4, threads=1)
    man = farm.Manifest.load(tmp_path / "farm" / "frames" / farm.MANIFEST_NAME)
    report = farm.render_jobs(client, jobs, man)
    assert not report.failed
    assert len({o.pid for o in report.rendered}) == 2
    assert _frames(tmp_path / "farm" / "frames") == _frames(tmp_path / "serial" / "frames")
    assert _leftovers(tmp_path / "farm" / "frames") == []


def test_a_worker_builds_a_movie_once_whatever_folder_its_jobs_write(tmp_path):
    """Building the movie (simulating the run) costs far more than a frame:
    jobs of the same configuration reuse it, wherever their frames go, and
    each job still writes its temporaries beside its own frame."""
    from dataclasses import replace

    from lichtspiel.movie_cli import parse_config

    cfg = parse_config(
        {
            "input": {"stars": 300, "snapshots_count": 3},
            "output": {"directory": os.fspath(tmp_path / "a"), "frames": 2},
            "render": {"resolution": [32, 24], "samples": [1, 1]},
        },
        "t",
    )
    job = farm.movie_jobs(cfg, tmp_path / "a" / "frames", 2, threads=1)[0]
    moved = replace(job, final=os.fspath(tmp_path / "b" / "frame_00001.png"))
    first = job.prepare()
    assert first.directory.parent == tmp_path / "a" / "frames"
    second = moved.prepare()
    assert second is first
    assert second.directory.parent == tmp_path / "b"
    (tmp_path / "b").mkdir()
    assert moved.run() == [moved.final]
    assert Path(moved.final).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_movie_command_on_a_cluster_makes_the_video(tmp_path, monkeypatch):
    cfg = tmp_path / "m.toml"
    cfg.write_text(
        "[input]\nstars = 300\nsnapshots_count = 3\n"
        '[output]\ndirectory = "out"\nframes = 3\n'
        "[render]\nresolution = [64, 48]\nsamples = [1, 1]\n"
    )
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(cli, ["movie", str(cfg), "--cluster", "local:2"])
    assert r.exit_code == 0, r.output
    assert "3 frames to render, 0 already done" in r.output
    assert (tmp_path / "out" / "movie.mp4").exists()
    assert (tmp_path / "out" / "frames" / farm.MANIFEST_NAME).exists()
    assert _leftovers(tmp_path / "out" / "frames") in ([], [".lichtspiel-frames"])


def _cli(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([os.fspath(PYTHON_DIR), os.environ.get("PYTHONPATH", "")]),
    )
    return subprocess.Popen(
        [sys.executable, "-m", "lichtspiel", "render", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _manifest_count(path: Path) -> int:
    try:
        return len(json.loads(path.read_text())["frames"])
    except (OSError, ValueError):
        return 0


@pytest.mark.slow
def test_interrupted_run_resumes_with_only_the_missing_frames(tmp_path, monkeypatch):
    # Frames of at least 0.3 s each, so that the run outlasts the
    # manifest's first save (after a second) by seconds, however fast the
    # renderer.
    n = 16
    ribs = _ribs(tmp_path / "rib", n, pause=0.3)
    ref = _serial(ribs, tmp_path / "serial", monkeypatch)
    out = tmp_path / "farm"
    out.mkdir()
    args = [*map(os.fspath, ribs), "--cluster", "local:2", "--threads", "1", "--allow-procedurals"]
    manifest = out / farm.MANIFEST_NAME
    proc = _cli(args, out)
    deadline = time.monotonic() + 120
    while _manifest_count(manifest) < 2 and proc.poll() is None:
        assert time.monotonic() < deadline, "the farm never recorded a frame"
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err, err
    assert "Traceback" not in err, err
    done = json.loads(manifest.read_text())["frames"]
    assert 2 <= len(done) < n, "interrupt came too late to test a resume"
    # One recorded frame is then cut short on disk: it is rendered again.
    damaged = Path(next(iter(done.values()))["outputs"][0]["path"])
    damaged.write_bytes(damaged.read_bytes()[:200])
    proc = _cli(args, out)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    todo = n - len(done) + 1
    assert f"{todo} frames to render, {len(done) - 1} already done" in err
    assert len(re.findall(r"^frame \d+ \S*f_\d+\.rib: .* -> frame_\d+\.png$", err, re.M)) == todo
    assert _frames(out) == ref
    assert _leftovers(out) == []
    assert _manifest_count(manifest) == n


def _slurm_up() -> bool:
    if shutil.which("sbatch") is None or shutil.which("sinfo") is None:
        return False
    r = subprocess.run(
        ["sinfo", "-h", "-o", "%a"], capture_output=True, text=True, timeout=30, check=False
    )
    return r.returncode == 0 and "up" in r.stdout


@pytest.mark.skipif(not _slurm_up(), reason="no running Slurm (sbatch/sinfo); see the test")
def test_slurm_jobs_render_like_a_serial_render(tmp_path, monkeypatch):
    """On a real single-node Slurm (Debian: slurmctld slurmd slurm-client
    munge; munged as user munge; slurm.conf with ProctrackType=
    proctrack/linuxproc, TaskPlugin=task/none, SelectType=select/cons_tres,
    one NodeName and a default PartitionName; then slurmctld and slurmd)."""
    pytest.importorskip("dask_jobqueue")
    ribs = _ribs(tmp_path / "rib", 4)
    ref = _serial(ribs, tmp_path / "serial", monkeypatch)
    out = tmp_path / "farm"
    out.mkdir()
    settings = {
        "cores": 1,
        "memory": "1GB",
        "walltime": "00:05:00",
        "interface": "lo",
        "log_directory": os.fspath(tmp_path / "logs"),
    }
    with farm.open_cluster("slurm:1", settings=settings) as c:
        c.wait_for_workers(1, timeout=120)
        report = farm.render_jobs(c, _jobs(ribs, out), farm.Manifest.load(out / "m.json"))
    assert not report.failed
    assert _frames(out) == ref
