"""The ``lichtspiel`` command."""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar

import click

from lichtspiel import __version__, rib, shaders
from lichtspiel import render as render_mod
from lichtspiel.errors import LichtspielError, ShaderError

# Progress bars only for files big enough that the wait is noticeable.
_PROGRESS_MIN_BYTES = 64 << 20


@contextmanager
def _progress(path: str, label: str) -> Iterator[rib.Progress | None]:
    size = os.path.getsize(path) if os.path.exists(path) else 0
    if size < _PROGRESS_MIN_BYTES or not sys.stderr.isatty():
        yield None
        return
    with click.progressbar(
        length=size, label=label, file=sys.stderr, show_eta=True, show_percent=True
    ) as bar:
        last = [0]

        def update(done: int, total: int) -> None:
            bar.update(done - last[0])
            last[0] = done

        yield update


class _LazyGroup(click.Group):
    """A group whose heavier commands (the movie pipeline and the Spiegel
    scenes, which import numpy, astropy and h5py) are imported when named,
    so that ``lichtspiel render`` starts in a few tens of milliseconds."""

    LAZY: ClassVar[dict[str, tuple[str, str]]] = {
        "demo": ("lichtspiel.movie_cli", "demo_cmd"),
        "movie": ("lichtspiel.movie_cli", "movie_cmd"),
        "scene": ("lichtspiel.spiegel_cli", "scene_cmd"),
    }

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted({*super().list_commands(ctx), *self.LAZY})

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name in self.LAZY and cmd_name not in self.commands:
            module, attr = self.LAZY[cmd_name]
            self.add_command(getattr(importlib.import_module(module), attr), cmd_name)
        return super().get_command(ctx, cmd_name)


@click.group(cls=_LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="lichtspiel")
def cli() -> None:
    """lichtspiel: RenderMan for scientific visualization.

    Turns simulation data (galaxy mergers above all) into film-quality
    images and movies through the RenderMan Interface: a RIB reader and
    writer, a REYES renderer with its shading language, and the movie
    pipeline.
    """


@cli.group("rib")
def rib_group() -> None:
    """Check and convert RIB (RenderMan Interface Bytestream) files.

    ASCII, binary and gzip-compressed RIB are all read; gzip is recognised
    from the file's bytes, not its name.
    """


@rib_group.command("check")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "--max-errors",
    default=1000,
    show_default=True,
    help="Error messages to list per file (all are counted).",
)
@click.option("-q", "--quiet", is_flag=True, help="Print only errors and the totals.")
def rib_check(files: tuple[str, ...], max_errors: int, quiet: bool) -> None:
    """Read FILES and list every error in them.

    Reading goes on after an error at the next request, so one run shows
    all mistakes. Exits with status 1 if any file had an error.
    """
    total_errors = 0
    total_requests = 0
    for path in files:
        try:
            with _progress(path, f"checking {os.path.basename(path)}") as cb:
                result = rib.check(path, progress=cb, max_errors=max_errors)
        except OSError as e:
            click.echo(f"{path}: error: {e.strerror or e}", err=True)
            total_errors += 1
            continue
        for msg in result.errors:
            click.echo(msg)
        if result.error_count > len(result.errors):
            click.echo(f"{path}: ... and {result.error_count - len(result.errors)} more errors")
        if not quiet:
            status = "ok" if result.ok else f"{result.error_count} error(s)"
            click.echo(f"{path}: {result.requests} requests, {status}")
        total_errors += result.error_count
        total_requests += result.requests
    if len(files) > 1:
        click.echo(f"{len(files)} files, {total_requests} requests, {total_errors} error(s)")
    if total_errors:
        sys.exit(1)


@rib_group.command("cat")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option(
    "-o", "--output", default="-", show_default=True, help="Where to write; '-' is standard output."
)
@click.option("--binary", is_flag=True, help="Write the binary encoding (RISpec 3.2 App. C).")
@click.option("--gzip", "gzip_", is_flag=True, help="Compress the output with gzip.")
def rib_cat(file: str, output: str, binary: bool, gzip_: bool) -> None:
    """Rewrite FILE in normal form, or convert it (like catrib).

    The output is ASCII indented by block unless --binary is given. A file
    output is written under a temporary name and renamed at the end, so it
    is never left half-written. Requests with errors are reported and left
    out; the exit status is then 1.
    """
    if output == "-" and (binary or gzip_) and sys.stdout.isatty():
        raise click.UsageError("refusing to write binary RIB to a terminal; use -o FILE")
    try:
        with _progress(file, f"converting {os.path.basename(file)}") as cb:
            result = rib.cat(file, output, binary=binary, gzip=gzip_, progress=cb)
    except OSError as e:
        click.echo(f"{file}: error: {e.strerror or e}", err=True)
        sys.exit(1)
    for msg in result.errors:
        click.echo(msg, err=True)
    if not result.ok:
        sys.exit(1)


class _BucketBar:
    """A progress bar over the buckets of each frame, on a terminal only."""

    def __init__(self, label: str, enabled: bool) -> None:
        self._bar: Any = None
        if enabled and sys.stderr.isatty():
            self._bar = click.progressbar(length=1, label=label, file=sys.stderr, show_percent=True)
        self._done = 0

    def update(self, done: int, total: int) -> None:
        if self._bar is None:
            return
        if self._bar.length != total or done < self._done:
            self._bar.length = total
            self._bar.pos = 0
            self._done = 0
        self._bar.update(done - self._done)
        self._done = done

    def close(self) -> None:
        if self._bar is not None:
            self._bar.render_finish()


@cli.command("render")
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option(
    "-t",
    "--threads",
    default=0,
    show_default=True,
    help="Worker threads (0: all cores). The image does not depend on it.",
)
@click.option(
    "--crop",
    nargs=4,
    type=float,
    default=None,
    metavar="XMIN XMAX YMIN YMAX",
    help="Render only this window (NDC), like CropWindow.",
)
@click.option(
    "--res", nargs=2, type=int, default=None, metavar="W H", help="Override the Format resolution."
)
@click.option(
    "--allow-procedurals",
    is_flag=True,
    help='Let Procedural "RunProgram" and "DynamicLoad" run programs and plugins named by '
    "the RIB (plugins are built with the ri.h in lichtspiel.include_dir()).",
)
@click.option("-q", "--quiet", is_flag=True, help="No progress bar or per-frame lines.")
@click.option(
    "--cluster",
    default=None,
    metavar="SPEC",
    help="Render on Dask, one task per file: local[:N], tcp://HOST:PORT, slurm|pbs|sge[:JOBS].",
)
@click.option(
    "--retries",
    type=click.IntRange(0),
    default=None,
    help="With --cluster: tries again for a frame whose worker died or that "
    "raised unexpectedly  [default: 2].",
)
@click.option(
    "--force", is_flag=True, help="With --cluster: render every file, even those the manifest has."
)
def render_cmd(
    files: tuple[str, ...],
    threads: int,
    crop: tuple[float, ...] | None,
    res: tuple[int, int] | None,
    allow_procedurals: bool,
    quiet: bool,
    cluster: str | None,
    retries: int | None,
    force: bool,
) -> None:
    """Render the frames of RIB FILES to the displays they name.

    Files without a Display request are written to ri.tif. Errors in the
    RIB are reported with their place and the rest of the frame still
    renders; the exit status is then 1. With Option "statistics"
    "endofframe" [1] each frame's time, grids and micropolygons are printed.

    With --cluster each file is a Dask task. Finished files are recorded in
    lichtspiel-farm.json in the working folder (outputs, sha256, time,
    worker); a re-run renders only files missing there or whose images fail
    their checksum. A file with errors fails alone; the exit status is the
    number of files that failed (at most 100).
    """
    if cluster is not None:
        from lichtspiel import farm

        sys.exit(
            farm.render_ribs(
                files,
                cluster,
                retries=2 if retries is None else retries,
                force=force,
                threads=threads,
                crop=crop,
                resolution=(res[0], res[1]) if res else None,
                allow_procedurals=allow_procedurals,
                quiet=quiet,
            )
        )
    if retries is not None or force:
        raise click.UsageError("--retries and --force go with --cluster")
    failed = False
    for path in files:
        bar = _BucketBar(f"rendering {os.path.basename(path)}", enabled=not quiet)
        try:
            result = render_mod.render_file(
                path,
                threads=threads,
                crop=crop,
                resolution=(res[0], res[1]) if res else None,
                allow_procedurals=allow_procedurals,
                progress=bar.update,
            )
        except OSError as e:
            click.echo(f"{path}: error: {e.strerror or e}", err=True)
            failed = True
            continue
        finally:
            bar.close()
        for msg in result.errors:
            click.echo(msg, err=True)
        failed = failed or not result.ok
        for f in result.frames:
            names = ", ".join(d["name"] for d in f.displays) or "no display"
            if not quiet:
                w, h = f.resolution
                secs = f.stats["seconds"]
                click.echo(f"{path}: frame {f.number}: {w}x{h} in {secs:.2f} s -> {names}")
            if f.statistics:
                st = f.stats
                click.echo(
                    f"  statistics: {st['seconds']:.3f} s, {int(st['grids'])} grids, "
                    f"{int(st['micropolygons'])} micropolygons, "
                    f"{int(st['visible_points'])} visible points "
                    f"(at most {int(st['max_bucket_points'])} in one bucket), "
                    f"{int(st['occlusion_culled'])} pieces culled as hidden, "
                    f"peak memory {st['peak_rss_mib']:.0f} MiB"
                )
    if failed:
        sys.exit(1)


@cli.command("slc")
@click.argument("files", nargs=-1, type=click.Path(dir_okay=False))
@click.option(
    "-I",
    "--include",
    "include_dirs",
    multiple=True,
    metavar="DIR",
    help="Folder searched for #include files (after the shader's own folder).",
)
@click.option(
    "--list", "list_shipped", is_flag=True, help="List the shaders shipped with lichtspiel."
)
@click.option("-q", "--quiet", is_flag=True, help="Print errors only.")
def slc_cmd(
    files: tuple[str, ...], include_dirs: tuple[str, ...], list_shipped: bool, quiet: bool
) -> None:
    """Compile RenderMan Shading Language FILES and report their errors.

    Each error is shown as file:line:col with the source line and a caret.
    The renderer compiles shaders itself when a RIB names them (on
    Option "searchpath" "shader"); slc checks them ahead of time. Exits
    with status 1 if any file fails.
    """
    if list_shipped:
        for name in shaders.shipped():
            click.echo(name)
        if not files:
            return
    if not files:
        raise click.UsageError("give .sl files to compile (or --list)")
    failed = 0
    for path in files:
        try:
            info = shaders.compile(path, list(include_dirs))
        except OSError as e:
            click.echo(f"{path}: cannot read: {e.strerror or e}", err=True)
            failed += 1
            continue
        except ShaderError as e:
            click.echo(str(e), err=True)
            failed += 1
            continue
        if not quiet:
            params = ", ".join(f"{p.type} {p.name}" for p in info.params)
            click.echo(f"{path}: {info.kind} {info.name}({params})")
    if failed:
        sys.exit(1)


@cli.command("txmake")
@click.argument("src", type=click.Path(dir_okay=False))
@click.argument("dst", type=click.Path(dir_okay=False))
def txmake_cmd(src: str, dst: str) -> None:
    """Convert the image SRC (TIFF, PNG, OpenEXR) to the mip-mapped texture DST.

    texture() and environment() read any of these formats directly and
    build the mip-map pyramid on first use; txmake does that once, ahead of
    time, and writes a multi-page float TIFF.
    """
    try:
        levels = shaders.txmake(src, dst)
    except OSError as e:
        click.echo(f"lichtspiel: error: {src}: {e.strerror or e}", err=True)
        sys.exit(1)
    click.echo(f"{dst}: {levels} levels")


def main() -> None:
    """Entry point of the ``lichtspiel`` command."""
    try:
        code = cli.main(prog_name="lichtspiel", standalone_mode=False)
    except (KeyboardInterrupt, click.exceptions.Abort):
        click.echo("lichtspiel: interrupted", err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except LichtspielError as e:
        click.echo(f"lichtspiel: error: {e}", err=True)
        sys.exit(1)
    sys.exit(code if isinstance(code, int) else 0)
