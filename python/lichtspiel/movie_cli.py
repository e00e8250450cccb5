"""``lichtspiel movie CONFIG.toml`` and ``lichtspiel demo``.

The movie configuration is a TOML file, the analogue of the seed's
Spiegel scripts. Every key has a default, so an empty file makes a movie of
the built-in merger. Sections and keys (see `DEFAULTS`):

``[input]``
    ``snapshots`` (a file, folder or glob; empty: simulate), ``format``
    (reader name; empty: detect), ``stars`` and ``snapshots_count`` (the
    simulation's size when simulating).
``[output]``
    ``directory``, ``frames``, ``fps``, ``video`` (file name in the
    directory; empty for no video), ``rib_only``.
``[render]``
    ``resolution``, ``samples``, ``filter``, ``filter_width``, ``threads``.
``[look]``
    every field of `lichtspiel.scene.StarLook` (``palette``, ``color_by``,
    ``size_by``, ``radius``, ``draw_black_holes`` ...), with the shader
    parameters as sub-tables ``[look.surface]``, ``[look.glow_params]`` ...
``[camera]``
    ``preset`` = ``"fixed"``, ``"orbit"``, ``"follow"`` or ``"keyframes"``
    and that preset's keys (an orbit's ``centre`` is ``"auto"``, the first
    frame's centre of mass, or three numbers); keyframes as
    ``[[camera.keyframes]]`` tables with ``time`` (0..1), ``position``,
    ``look_at``, ``up``, ``fov``.

Errors name the file and the key (``movie.toml: look.radius: expected a
positive number, found "big"``) and exit with status 2; frames already
rendered stay.
"""

from __future__ import annotations

import difflib
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from lichtspiel.errors import LichtspielError
from lichtspiel.scene import (
    Camera,
    CameraPath,
    Fixed,
    Follow,
    Keyframes,
    Orbit,
    RenderSettings,
    SceneError,
    StarLook,
)

if TYPE_CHECKING:
    from lichtspiel.movie import FrameReport, Movie

# lichtspiel.movie (and through it the snapshot readers, astropy and h5py)
# is imported where a movie is made, so that the CLI starts quickly for the
# commands that make none.

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[import-not-found,unused-ignore]

__all__ = ["DEFAULTS", "ConfigError", "MovieConfig", "demo_cmd", "load_config", "movie_cmd"]


class ConfigError(LichtspielError):
    """A movie configuration that is not valid; the message names the key."""


_LOOK = StarLook()
_SUBTABLES = ("surface", "prominence_params", "displacement", "glow_params")

#: Every section and key with its default value.
DEFAULTS: dict[str, dict[str, Any]] = {
    "input": {"snapshots": "", "format": "", "stars": 14000, "snapshots_count": 251},
    "output": {
        "directory": "movie",
        "frames": 2500,
        "fps": 25,
        "video": "movie.mp4",
        "rib_only": False,
    },
    "render": {
        "resolution": [768, 768],
        "samples": [3, 3],
        "filter": "gaussian",
        "filter_width": [2.0, 2.0],
        "threads": 0,
    },
    "look": {f.name: getattr(_LOOK, f.name) for f in fields(StarLook)},
    "camera": {
        "preset": "orbit",
        "fov": 40.0,
        "position": [0.0, -150.0, 80.0],
        "look_at": [0.0, 0.0, 0.0],
        "up": [0.0, 0.0, 1.0],
        "centre": "auto",
        "distance": 160.0,
        "end_distance": 110.0,
        "elevation": 35.0,
        "azimuth": -90.0,
        "turns": 0.25,
        "axis": [0.0, 0.0, 1.0],
        "offset": [0.0, -90.0, 60.0],
        "galaxy": -1,
        "galaxy_column": "Galaxy",
        "keyframes": [],
    },
}
# Keys whose default is None in StarLook: what TOML (which has no null) leaves out.
_OPTIONAL = {"color_range", "size_range", "families"}


@dataclass(frozen=True)
class MovieConfig:
    """A validated configuration: the sections with every key filled in."""

    source: str
    input: dict[str, Any]
    output: dict[str, Any]
    render: dict[str, Any]
    look: dict[str, Any]
    camera: dict[str, Any]


def _fail(source: str, key: str, expected: str, found: Any) -> ConfigError:
    shown = f'"{found}"' if isinstance(found, str) else repr(found)
    return ConfigError(f"{source}: {key}: expected {expected}, found {shown}")


def _check_value(source: str, key: str, default: Any, value: Any) -> Any:
    """``value`` converted to the type of ``default``, or ConfigError."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise _fail(source, key, "true or false", value)
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, int):
            raise _fail(source, key, "an integer", value)
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _fail(source, key, "a number", value)
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise _fail(source, key, "a string", value)
        return value
    if isinstance(default, (list, tuple)):
        if not isinstance(value, list):
            raise _fail(source, key, f"a list like {list(default)}", value)
        if default and all(isinstance(d, (int, float)) for d in default):
            if len(value) != len(default):
                raise _fail(source, key, f"{len(default)} numbers", value)
            return [
                _check_value(source, f"{key}[{i}]", d, v)
                for i, (d, v) in enumerate(zip(default, value, strict=True))
            ]
        return value
    if isinstance(default, Mapping):
        if not isinstance(value, dict):
            raise _fail(source, key, "a table", value)
        out = dict(default)
        for k, v in value.items():
            if k not in default:
                raise _unknown(source, f"{key}.{k}", k, default)
            out[k] = _check_value(source, f"{key}.{k}", default[k], v)
        return out
    return value


def _unknown(source: str, key: str, name: str, known: Mapping[str, Any]) -> ConfigError:
    near = difflib.get_close_matches(name, list(known), n=1)
    hint = f" (did you mean '{near[0]}'?)" if near else ""
    return ConfigError(f"{source}: {key}: unknown key{hint}; known: {', '.join(known)}")


def parse_config(data: Mapping[str, Any], source: str = "<config>") -> MovieConfig:
    """Validates a parsed TOML document against `DEFAULTS`."""
    sections: dict[str, dict[str, Any]] = {}
    for name in data:
        if name not in DEFAULTS:
            raise _unknown(source, name, name, DEFAULTS)
    for name, defaults in DEFAULTS.items():
        given = data.get(name, {})
        if not isinstance(given, dict):
            raise _fail(source, name, "a table", given)
        out = dict(defaults)
        for k, v in given.items():
            if k not in defaults:
                raise _unknown(source, f"{name}.{k}", k, defaults)
            key = f"{name}.{k}"
            if name == "look" and k in _OPTIONAL:
                if k == "families":
                    if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
                        raise _fail(source, key, "a list of family names", v)
                    out[k] = v
                else:
                    out[k] = tuple(_check_value(source, key, [0.0, 1.0], v))
                continue
            if name == "camera" and k == "keyframes":
                out[k] = _keyframes(source, v)
                continue
            if name == "camera" and k == "centre":
                if v != "auto":
                    out[k] = _check_value(source, key, [0.0, 0.0, 0.0], v)
                continue
            out[k] = _check_value(source, key, defaults[k], v)
        sections[name] = out
    cfg = MovieConfig(
        source,
        sections["input"],
        sections["output"],
        sections["render"],
        sections["look"],
        sections["camera"],
    )
    _check_ranges(cfg)
    return cfg


def _keyframes(source: str, value: Any) -> list[dict[str, Any]]:
    if not isinstance(value, list):
        raise _fail(source, "camera.keyframes", "a list of tables ([[camera.keyframes]])", value)
    cam = DEFAULTS["camera"]
    proto = {
        "time": 0.0,
        "position": cam["position"],
        "look_at": cam["look_at"],
        "up": cam["up"],
        "fov": cam["fov"],
    }
    return [_check_value(source, f"camera.keyframes[{i}]", proto, k) for i, k in enumerate(value)]


def _check_ranges(cfg: MovieConfig) -> None:
    src = cfg.source
    positive = [
        ("output.frames", cfg.output["frames"]),
        ("output.fps", cfg.output["fps"]),
        ("input.stars", cfg.input["stars"]),
        ("render.resolution[0]", cfg.render["resolution"][0]),
        ("render.resolution[1]", cfg.render["resolution"][1]),
        ("render.samples[0]", cfg.render["samples"][0]),
        ("render.samples[1]", cfg.render["samples"][1]),
    ]
    for key, v in positive:
        if v < 1:
            raise _fail(src, key, "a positive number", v)
    if cfg.input["snapshots_count"] < 2:
        raise _fail(src, "input.snapshots_count", "at least 2", cfg.input["snapshots_count"])
    if cfg.render["threads"] < 0:
        raise _fail(src, "render.threads", "0 (all cores) or more", cfg.render["threads"])
    presets = ("fixed", "orbit", "follow", "keyframes")
    if cfg.camera["preset"] not in presets:
        raise _fail(src, "camera.preset", "one of " + ", ".join(presets), cfg.camera["preset"])
    if cfg.camera["preset"] == "keyframes" and not cfg.camera["keyframes"]:
        raise _fail(src, "camera.keyframes", "at least one [[camera.keyframes]] table", [])


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def defaults_toml() -> str:
    """Every key with its default, as a TOML file to start from."""
    lines = ["# lichtspiel movie configuration: every key with its default value."]
    for name, keys in DEFAULTS.items():
        lines.append(f"\n[{name}]")
        subtables = []
        for k, v in keys.items():
            if isinstance(v, Mapping):
                subtables.append((k, v))
            elif v is None:
                lines.append(f"# {k} = ...  (not set)")
            elif name == "camera" and k == "keyframes":
                lines.append("# [[camera.keyframes]] tables: time, position, look_at, up, fov")
            else:
                lines.append(f"{k} = {_toml_value(v)}")
        for k, v in subtables:
            lines.append(f"\n[{name}.{k}]")
            lines += [f"{sk} = {_toml_value(sv)}" for sk, sv in v.items()]
    return "\n".join(lines) + "\n"


def load_config(path: str | os.PathLike[str]) -> MovieConfig:
    """Reads and validates a movie configuration file."""
    src = os.fspath(path)
    try:
        with open(src, "rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{src}: not valid TOML: {e}") from None
    except OSError as e:
        raise ConfigError(f"{src}: cannot read: {e.strerror or e}") from None
    return parse_config(data, src)


# --- building the movie --------------------------------------------------------


def make_look(cfg: MovieConfig) -> StarLook:
    """The `StarLook` of a configuration."""
    kw = dict(cfg.look)
    for k in ("color_range", "size_range"):
        if kw[k] is not None:
            kw[k] = tuple(kw[k])
    for k in _SUBTABLES:
        kw[k] = {n: float(v) for n, v in kw[k].items()}
    try:
        return StarLook(**kw)
    except SceneError as e:
        raise ConfigError(f"{cfg.source}: {e}") from None


def make_camera(cfg: MovieConfig) -> CameraPath:
    """The camera path of a configuration."""
    c = cfg.camera
    try:
        if c["preset"] == "fixed":
            return Fixed(
                Camera(tuple(c["position"]), tuple(c["look_at"]), tuple(c["up"]), c["fov"])
            )
        if c["preset"] == "orbit":
            centre = None if c["centre"] == "auto" else tuple(c["centre"])
            return Orbit(
                centre=centre,
                distance=c["distance"],
                end_distance=c["end_distance"] or None,
                elevation=c["elevation"],
                azimuth=c["azimuth"],
                turns=c["turns"],
                fov=c["fov"],
                axis=tuple(c["axis"]),
            )
        if c["preset"] == "follow":
            return Follow(
                offset=tuple(c["offset"]),
                up=tuple(c["up"]),
                fov=c["fov"],
                galaxy=None if c["galaxy"] < 0 else c["galaxy"],
                galaxy_column=c["galaxy_column"],
            )
        keys = c["keyframes"]
        return Keyframes(
            times=[k["time"] for k in keys],
            views=[
                Camera(tuple(k["position"]), tuple(k["look_at"]), tuple(k["up"]), k["fov"])
                for k in keys
            ],
        )
    except SceneError as e:
        raise ConfigError(f"{cfg.source}: camera: {e}") from None


def make_settings(cfg: MovieConfig) -> RenderSettings:
    """The image settings of a configuration."""
    r = cfg.render
    return RenderSettings(
        resolution=(r["resolution"][0], r["resolution"][1]),
        samples=(r["samples"][0], r["samples"][1]),
        filter=r["filter"],
        filter_width=(r["filter_width"][0], r["filter_width"][1]),
    )


def load_snapshots(cfg: MovieConfig, echo: Callable[[str], None]) -> list[Any]:
    """The run's snapshots: read from ``input.snapshots`` or simulated."""
    spec = cfg.input["snapshots"]
    if spec:
        from lichtspiel.snapshots import load_run

        return load_run(spec, format=cfg.input["format"] or None)
    from lichtspiel.sim import Galaxy, MergerConfig, simulate

    n = cfg.input["stars"]
    per = max(n // 2, 1)
    disc, bulge = per - per // 5, per // 5
    gals = (
        Galaxy(n_disc=disc, n_bulge=bulge, inclination=20.0, node=0.0),
        Galaxy(n_disc=disc, n_bulge=bulge, inclination=70.0, node=40.0),
    )
    echo(
        f"simulating a merger of two galaxies, {2 * per} stars, "
        f"{cfg.input['snapshots_count']} snapshots ..."
    )
    t0 = time.perf_counter()
    run = simulate(MergerConfig(galaxies=gals, n_snapshots=cfg.input["snapshots_count"]))
    echo(f"  done in {time.perf_counter() - t0:.1f} s")
    return run.snapshots()


def build_movie(cfg: MovieConfig, echo: Callable[[str], None]) -> Movie:
    """The `Movie` a configuration describes."""
    from lichtspiel.movie import Movie, motion_from_snapshots

    look = make_look(cfg)
    camera = make_camera(cfg)
    settings = make_settings(cfg)
    snaps = load_snapshots(cfg, echo)
    columns = [b for b in (look.color_by, look.size_by) if b not in ("family", "mass", "constant")]
    if isinstance(camera, Follow) and camera.galaxy is not None:
        columns.append(camera.galaxy_column)
    motion = motion_from_snapshots(snaps, columns)
    return Movie(
        motion,
        look,
        camera,
        settings,
        cfg.output["frames"],
        cfg.output["directory"],
        threads=cfg.render["threads"],
    )


# --- the commands ------------------------------------------------------------------


class _FrameBar:
    """Progress over the frames (and the buckets of the frame in work), on a
    terminal only; plain lines otherwise when ``verbose``."""

    def __init__(self, total: int, label: str, enabled: bool) -> None:
        self._bar: Any = None
        self.total = total
        self.rendered = 0
        self.skipped = 0
        self.seconds = 0.0
        self._enabled = enabled
        if enabled and sys.stderr.isatty():
            self._bar = click.progressbar(
                length=total,
                label=label,
                file=sys.stderr,
                show_eta=True,
                show_pos=True,
                item_show_func=lambda s: s,
            )
            self._bar.render_progress()

    def frame(self, rep: FrameReport) -> None:
        if rep.skipped:
            self.skipped += 1
        else:
            self.rendered += 1
            self.seconds += rep.seconds
        note = f"{rep.path.name} {'kept' if rep.skipped else f'{rep.seconds:.1f} s'}"
        if self._bar is not None:
            self._bar.current_item = note
            self._bar.update(1)
        elif self._enabled and not rep.skipped:
            click.echo(f"frame {rep.index + 1}/{self.total}: {note}", err=True)

    def step(self, note: str) -> None:
        """One item done that is not a rendered frame (a frame encoded)."""
        if self._bar is not None:
            self._bar.current_item = note
            self._bar.update(1)

    def buckets(self, done: int, total: int) -> None:
        """The buckets of the frame in work, shown beside the frame count."""
        if self._bar is not None and total:
            self._bar.current_item = f"frame {self._bar.pos + 1}: {100 * done // total}%"
            self._bar.render_progress()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.render_finish()


def _run(
    cfg: MovieConfig, quiet: bool, cluster: str | None = None, retries: int = 2, force: bool = False
) -> None:
    echo: Callable[[str], None] = (lambda s: None) if quiet else (lambda s: click.echo(s, err=True))
    movie = build_movie(cfg, echo)
    out = Path(cfg.output["directory"])
    if cfg.output["rib_only"]:
        bar = _FrameBar(movie.n_frames, "writing RIB", not quiet)
        try:
            where = movie.write_rib(progress=bar.frame)
        finally:
            bar.close()
        echo(f"{movie.n_frames} frames of RIB in {where} (shaders in {where / 'shaders'})")
        return
    if cluster is not None:  # the farm renders; the loop below then finds every frame done
        from lichtspiel import farm

        failed = farm.render_movie(cfg, movie, cluster, retries=retries, force=force, quiet=quiet)
        if failed:
            click.echo(f"lichtspiel: no video: {failed} frame(s) failed", err=True)
            sys.exit(failed)
    bar = _FrameBar(movie.n_frames, "rendering", not quiet)
    t0 = time.perf_counter()
    try:
        movie.render_frames(progress=bar.frame, buckets=bar.buckets)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    if bar.rendered:
        rate = 60.0 * bar.rendered / wall
        echo(
            f"{bar.rendered} frames rendered in {wall:.1f} s ({rate:.1f} frames/minute), "
            f"{bar.skipped} already done"
        )
    else:
        echo(f"all {bar.skipped} frames were already done")
    if cfg.output["video"]:
        from lichtspiel.movie import assemble_video

        video = out / cfg.output["video"]
        frames = [movie.frame_path(i) for i in range(movie.n_frames)]
        vbar = _FrameBar(len(frames), "encoding", not quiet)
        try:
            assemble_video(
                frames, video, fps=cfg.output["fps"], progress=lambda i: vbar.step(frames[i].name)
            )
        finally:
            vbar.close()
        echo(f"video: {video} ({movie.n_frames} frames at {cfg.output['fps']} fps)")


def _guard(fn: Callable[[], None]) -> None:
    """Turns the errors users cause into a message and exit status 2."""
    from lichtspiel.errors import SnapshotError

    try:
        fn()
    except (ConfigError, SceneError, SnapshotError) as e:
        click.echo(f"lichtspiel: error: {e}", err=True)
        sys.exit(2)
    except OSError as e:
        name = f"{e.filename}: " if e.filename else ""
        click.echo(f"lichtspiel: error: {name}{e.strerror or e}", err=True)
        sys.exit(2)


@click.command("movie")
@click.argument("config", type=click.Path(dir_okay=False), required=False)
@click.option(
    "--defaults",
    is_flag=True,
    help="Print every configuration key with its default (a TOML file) and exit.",
)
@click.option(
    "--rib-only",
    is_flag=True,
    help="Write the frames' RIB (and shader sources) instead of rendering.",
)
@click.option("-o", "--output", default=None, help="Output folder (overrides output.directory).")
@click.option(
    "--frames", type=int, default=None, help="Number of frames (overrides output.frames)."
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bars or messages.")
@click.option(
    "--cluster",
    default=None,
    metavar="SPEC",
    help="Render on Dask, a task per frame: local[:N], tcp://HOST:PORT, "
    "slurm|pbs|sge[:JOBS]; the exit status counts failed frames.",
)
@click.option(
    "--retries",
    type=click.IntRange(0),
    default=2,
    show_default=True,
    help="With --cluster: tries again for a frame whose worker died.",
)
@click.option("--force", is_flag=True, help="With --cluster: render every frame again.")
def movie_cmd(
    config: str | None,
    defaults: bool,
    rib_only: bool,
    output: str | None,
    frames: int | None,
    quiet: bool,
    cluster: str | None,
    retries: int,
    force: bool,
) -> None:
    """Render the movie described by the TOML file CONFIG.

    Frames go to DIRECTORY/frames as PNG, each written under a temporary
    name and renamed when complete; a re-run renders only the missing
    ones. The video (H.264 MP4) is assembled at the end. Every key of
    CONFIG has a default (see --defaults); an unknown key or a wrong value
    stops with a message naming it (exit status 2).
    """
    if defaults:
        click.echo(defaults_toml(), nl=False)
        return
    if config is None:
        raise click.UsageError(
            "give the movie's CONFIG.toml (lichtspiel movie --defaults prints one to start from)"
        )

    def go() -> None:
        cfg = load_config(config)
        if rib_only or output is not None or frames is not None:
            o = dict(cfg.output)
            o["rib_only"] = rib_only or o["rib_only"]
            o["directory"] = output if output is not None else o["directory"]
            o["frames"] = frames if frames is not None else o["frames"]
            cfg2 = MovieConfig(cfg.source, cfg.input, o, cfg.render, cfg.look, cfg.camera)
            _check_ranges(cfg2)
            cfg = cfg2
        _run(cfg, quiet, cluster, retries, force)

    _guard(go)


# The demo's glow subtracts 0.1 rather than the seed's 0.4: with the shipped
# star_glow (colour premultiplied by its 0.02 opacity) hundreds of glow
# layers in a galaxy centre add up to an opaque fog of that colour, which at
# 0.4 is a dark grey that hides the centre's stars; at 0.1 the centres glow.
_DEMO_GLOW = {"offset": 0.1}

#: The demo at reduced size: a whole merger in 100 frames at 320x320.
DEMO: dict[str, Any] = {
    "input": {"stars": 6000, "snapshots_count": 41},
    "output": {"directory": "lichtspiel-demo", "frames": 100},
    "render": {"resolution": [320, 320], "samples": [2, 2]},
    "look": {"glow_shading_rate": 32.0, "glow_sides": 1, "glow_params": _DEMO_GLOW},
}
#: The seed's full size: 14000 stars, 768x768, 3x3 samples, 2500 frames (100 s).
DEMO_FULL: dict[str, Any] = {
    "input": {"stars": 14000, "snapshots_count": 251},
    "output": {"directory": "lichtspiel-demo", "frames": 2500},
    "render": {"resolution": [768, 768], "samples": [3, 3]},
    "look": {"glow_params": _DEMO_GLOW},
}


@click.command("demo")
@click.option(
    "--full",
    is_flag=True,
    help="The seed's size: 14000 stars, 768x768, 3x3 samples, 2500 frames "
    "(about 3 s a frame on two cores: two hours).",
)
@click.option("-o", "--output", default=None, help="Output folder [default: lichtspiel-demo].")
@click.option("--frames", type=int, default=None, help="Number of frames.")
@click.option("--rib-only", is_flag=True, help="Write RIB instead of rendering.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bars or messages.")
def demo_cmd(
    full: bool, output: str | None, frames: int | None, rib_only: bool, quiet: bool
) -> None:
    """Simulate a galaxy merger and make a short movie of it.

    Without --full: 6000 stars, 100 frames at 320x320 (a few minutes on
    two cores). Output in lichtspiel-demo/ (frames/ and movie.mp4); a
    re-run keeps the frames already rendered.
    """

    def go() -> None:
        data = {k: dict(v) for k, v in (DEMO_FULL if full else DEMO).items()}
        if output is not None:
            data["output"]["directory"] = output
        if frames is not None:
            data["output"]["frames"] = frames
        data["output"]["rib_only"] = rib_only
        _run(parse_config(data, "demo"), quiet)

    _guard(go)
