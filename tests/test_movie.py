"""Movies: configuration, resumable frames, the video, the commands."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from lichtspiel.cli import cli
from lichtspiel.movie import Movie, assemble_video, motion_from_snapshots, png_complete
from lichtspiel.movie_cli import DEFAULTS, ConfigError, load_config, parse_config
from lichtspiel.scene import Fixed, RenderSettings, SceneError, StarLook
from lichtspiel.scene.camera import Camera
from lichtspiel.sim import Galaxy, MergerConfig, simulate
from lichtspiel.snapshots import write_hdf5

av = pytest.importorskip("av")


@pytest.fixture(scope="module")
def run():
    gals = (Galaxy(n_disc=60, n_bulge=15), Galaxy(n_disc=60, n_bulge=15, inclination=60))
    return simulate(MergerConfig(galaxies=gals, t_end=0.4, n_snapshots=4))


def _movie(run, tmp_path, n=3):
    motion = motion_from_snapshots(run.snapshots())
    cam = Fixed(Camera(position=(0, -160, 90), look_at=(0, 0, 0), up=(0, 0, 1), fov=40))
    look = StarLook(radius=0.3, glow_scale=6.0)
    return Movie(
        motion, look, cam, RenderSettings(resolution=(48, 32), samples=(1, 1)), n, tmp_path
    )


# --- configuration ----------------------------------------------------------------


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "movie.toml"
    p.write_text(text)
    return p


def test_empty_config_takes_every_default(tmp_path):
    cfg = load_config(_write(tmp_path, ""))
    assert cfg.output == DEFAULTS["output"]
    assert cfg.look["palette"] == "seed"
    assert cfg.camera["preset"] == "orbit"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[look]\ncolour_by = 'mass'",
            r"look\.colour_by: unknown key \(did you mean 'color_by'\?\)",
        ),
        ("[look]\nradius = 'big'", r'look\.radius: expected a number, found "big"'),
        ("[render]\nresolution = [64]", r"render\.resolution: expected 2 numbers"),
        ("[render]\nresolution = [64, 0]", r"render\.resolution\[1\]: expected a positive number"),
        ("[output]\nframes = 2.5", r"output\.frames: expected an integer"),
        ("[camera]\npreset = 'dolly'", r"camera\.preset: expected one of fixed, orbit"),
        ("[camera]\npreset = 'keyframes'", r"camera\.keyframes: expected at least one"),
        ("[[camera.keyframes]]\ntime = 0\nposition = [0, 1]", r"camera\.keyframes\[0\]\.position"),
        ("[cam]\nfov = 3", r"cam: unknown key \(did you mean 'camera'\?\)"),
        ("[look]\nsurface = {Kd = 'x'}", r"look\.surface\.Kd: expected a number"),
        ("[look\n", r"not valid TOML"),
    ],
)
def test_config_errors_name_the_key(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message) as e:
        load_config(_write(tmp_path, text))
    assert str(e.value).startswith(str(tmp_path / "movie.toml"))


def test_printed_defaults_read_back_as_the_defaults(tmp_path):
    r = _cli("movie", "--defaults")
    assert r.exit_code == 0
    cfg = load_config(_write(tmp_path, r.output))
    assert (cfg.input, cfg.output, cfg.render, cfg.look) == (
        DEFAULTS["input"],
        DEFAULTS["output"],
        DEFAULTS["render"],
        DEFAULTS["look"],
    )
    assert _cli("movie").exit_code == 2  # no CONFIG: a usage error


def test_config_value_errors_from_the_look_and_camera(tmp_path):
    from lichtspiel.movie_cli import make_camera, make_look

    cfg = load_config(_write(tmp_path, "[look]\npalette = 'neon'"))
    with pytest.raises(ConfigError, match="unknown palette 'neon'"):
        make_look(cfg)
    cfg = parse_config({"camera": {"preset": "fixed", "position": [0, 0, 0]}}, "x.toml")
    with pytest.raises(ConfigError, match=r"x\.toml: camera: .*same point"):
        make_camera(cfg)


# --- frames --------------------------------------------------------------------------


def test_frames_are_rendered_once_and_a_truncated_one_again(run, tmp_path):
    movie = _movie(run, tmp_path)
    first = movie.render_frames()
    assert [r.skipped for r in first] == [False] * 3
    assert all(png_complete(r.path) for r in first)
    # Nothing but the frames (and the mark of their configuration) is left.
    assert sorted(p.name for p in movie.frames_dir.iterdir()) == [
        ".lichtspiel-frames",
        "frame_00001.png",
        "frame_00002.png",
        "frame_00003.png",
    ]
    assert not list(tmp_path.glob(".rib*"))
    kept = movie.frame_path(0).stat().st_mtime_ns
    broken = movie.frame_path(1)
    data = broken.read_bytes()
    broken.write_bytes(data[: len(data) // 2])
    dead = 2**22 + 12345  # above Linux's largest process id: never running
    (movie.frames_dir / f".frame_00003.png.tmp-{dead}.png").write_bytes(b"junk")
    (movie.frames_dir / f".frame_00001.png.tmp-{os.getppid()}.png").write_bytes(b"live")
    second = movie.render_frames()
    assert [r.skipped for r in second] == [True, False, True]
    # A killed run's temporary file goes; a running one's stays.
    assert not (movie.frames_dir / f".frame_00003.png.tmp-{dead}.png").exists()
    (movie.frames_dir / f".frame_00001.png.tmp-{os.getppid()}.png").unlink()
    assert movie.frame_path(0).stat().st_mtime_ns == kept
    assert broken.read_bytes()[:8] == data[:8]
    assert png_complete(broken)
    assert len(list(movie.frames_dir.iterdir())) == 4


def test_frames_of_another_configuration_are_not_mixed_in(run, tmp_path):
    _movie(run, tmp_path, n=1).render_frames()
    other = _movie(run, tmp_path, n=2)
    with pytest.raises(SceneError, match="another configuration"):
        other.render_frames()
    assert png_complete(other.frame_path(0))


def test_frames_show_the_galaxies(run, tmp_path):
    motion = motion_from_snapshots(run.snapshots())
    cam = Fixed(Camera(position=(0, -80, 45), look_at=(0, 0, 0), up=(0, 0, 1), fov=40))
    movie = Movie(
        motion,
        StarLook(radius=1.0, glow_scale=4.0),
        cam,
        RenderSettings(resolution=(96, 64), samples=(2, 2)),
        1,
        tmp_path,
    )
    movie.render_frames()
    with av.open(os.fspath(movie.frame_path(0))) as c:
        img = next(c.decode(video=0)).to_ndarray(format="rgb24")
    assert img.shape == (64, 96, 3)
    lit = img.sum(axis=2) > 60
    assert 5 < lit.sum() < 0.5 * lit.size  # stars, not an empty or a blown-out frame


def test_video_is_an_mp4_with_every_frame(run, tmp_path):
    movie = _movie(run, tmp_path, n=4)
    movie.render_frames()
    out = assemble_video([movie.frame_path(i) for i in range(4)], tmp_path / "m.mp4", fps=25)
    with av.open(os.fspath(out)) as c:
        s = c.streams.video[0]
        assert c.format.name.startswith("mov")
        assert s.codec_context.name == "h264"
        assert (s.width, s.height) == (48, 32)
        assert sum(1 for _ in c.decode(video=0)) == 4
        assert s.average_rate == 25
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_video_refuses_missing_frames(tmp_path):
    from lichtspiel.errors import LichtspielError

    with pytest.raises(LichtspielError, match="missing or incomplete"):
        assemble_video([tmp_path / "none.png"], tmp_path / "m.mp4")
    assert not (tmp_path / "m.mp4").exists()


def test_rib_only_writes_frames_shaders_and_the_header(run, tmp_path, monkeypatch):
    from lichtspiel import rib

    movie = _movie(run, tmp_path, n=2)
    out = movie.write_rib()
    assert sorted(p.name for p in out.glob("*.rib")) == [
        "frame_00001.rib",
        "frame_00002.rib",
        "look.rib",
    ]
    assert {p.stem for p in (out / "shaders").glob("*.sl")} >= {"star_surface", "star_glow"}
    for p in out.glob("*.rib"):
        assert rib.check(p).ok
    # They render from their folder, as another renderer would run them.
    from lichtspiel import render

    monkeypatch.chdir(out)
    result = render.render_file("frame_00001.rib")
    assert result.errors == []
    assert (out / "frame_00001.tif").stat().st_size > 0


def test_nothing_to_draw_is_refused(run, tmp_path):
    motion = motion_from_snapshots(run.snapshots())
    with pytest.raises(SceneError, match=r"nothing to draw.*the run has: black_hole, bulge, disk"):
        Movie(motion, StarLook(families=["gas"]), Fixed(), RenderSettings(), 2, tmp_path)


def test_empty_snapshot_is_refused(run):
    empty = run.snapshot(0).select(np.zeros(len(run.ids), bool))
    with pytest.raises(SceneError, match="empty"):
        motion_from_snapshots([empty])


# --- the commands ------------------------------------------------------------------


def _cli(*args):
    return CliRunner().invoke(cli, list(args))


def test_movie_command_makes_frames_and_video(run, tmp_path):
    snaps = tmp_path / "run"
    snaps.mkdir()
    for i in range(3):
        write_hdf5(snaps / f"snap_{i:03d}.hdf5", run.snapshot(i))
    cfg = _write(
        tmp_path,
        f"""
[input]
snapshots = "{snaps}"
[output]
directory = "{tmp_path / "out"}"
frames = 3
[render]
resolution = [32, 32]
samples = [1, 1]
[look]
radius = 0.3
glow_scale = 5.0
color_by = "mass"
[camera]
preset = "follow"
galaxy = 1
offset = [0, -120, 60]
""",
    )
    r = _cli("movie", str(cfg), "-q")
    assert r.exit_code == 0, r.output
    assert len(list((tmp_path / "out" / "frames").glob("frame_*.png"))) == 3
    with av.open(os.fspath(tmp_path / "out" / "movie.mp4")) as c:
        assert sum(1 for _ in c.decode(video=0)) == 3


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("[look]\ncolor_by = 'Metallicity'", "no column 'Metallicity'"),
        ("[camera]\npreset = 'fixed'\nposition = [0, 0, 0.01]\nlook_at = [0, 1, 0]", "inside star"),
        ("[look]\nradiuss = 1", "look.radiuss: unknown key"),
    ],
)
def test_movie_command_reports_bad_input_without_a_traceback(run, tmp_path, body, message):
    snaps = tmp_path / "run"
    snaps.mkdir()
    snap = run.snapshot(0)
    # Put a star at the origin, for the camera to be inside.
    snap.positions.value[0] = 0.0
    write_hdf5(snaps / "snap_000.hdf5", snap)
    cfg = _write(
        tmp_path,
        f'[input]\nsnapshots = "{snaps}"\n[output]\ndirectory = '
        f'"{tmp_path / "out"}"\nframes = 1\n' + body,
    )
    r = _cli("movie", str(cfg), "-q")
    assert r.exit_code == 2
    assert message in r.output
    assert "Traceback" not in r.output


def test_movie_command_on_a_corrupt_snapshot(tmp_path):
    bad = tmp_path / "snap_000.hdf5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 50)
    cfg = _write(tmp_path, f'[input]\nsnapshots = "{bad}"\n')
    r = _cli("movie", str(cfg), "-q")
    assert r.exit_code == 2
    assert str(bad) in r.output
    assert "Traceback" not in r.output


def test_movie_command_on_a_missing_config(tmp_path):
    r = _cli("movie", str(tmp_path / "nope.toml"))
    assert r.exit_code == 2
    assert "cannot read" in r.output


@pytest.mark.slow
def test_demo_runs_end_to_end(tmp_path):
    r = _cli("demo", "-o", str(tmp_path / "demo"), "--frames", "3", "-q")
    assert r.exit_code == 0, r.output
    with av.open(os.fspath(tmp_path / "demo" / "movie.mp4")) as c:
        assert sum(1 for _ in c.decode(video=0)) == 3


def test_demo_rib_only(tmp_path, monkeypatch):
    # The always-run form of the demo: the simulator and the scene, no render.
    import lichtspiel.movie_cli as mc

    monkeypatch.setitem(mc.DEMO, "input", {"stars": 200, "snapshots_count": 3})
    r = _cli("demo", "-o", str(tmp_path / "demo"), "--frames", "2", "--rib-only", "-q")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "demo" / "rib" / "frame_00002.rib").exists()
