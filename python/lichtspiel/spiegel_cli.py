"""``lichtspiel scene``: the Spiegel thesis' objects (gravitational wave,
point cloud, nebula) as rendered scenes."""

from __future__ import annotations

import sys
from pathlib import Path

import click
import numpy as np

from lichtspiel.errors import LichtspielError
from lichtspiel.scene import spiegel


def _fail(msg: str) -> None:
    click.echo(f"lichtspiel: error: {msg}", err=True)
    sys.exit(2)


@click.group("scene")
def scene_cmd() -> None:
    """Render the Spiegel scenes: gwave, pointcloud, nebula.

    Each writes a RIB file (readable by any RenderMan renderer) and its PNG.
    """


@scene_cmd.command("gwave")
@click.option("-o", "--out", default="gwave", show_default=True, help="Output folder.")
@click.option(
    "--grid", "n", default=96, show_default=True, help="Samples per axis of the analytic wave."
)
@click.option(
    "--level",
    "levels",
    multiple=True,
    type=float,
    help="Iso-level (repeatable; default 0.6 and -0.6).",
)
@click.option("--frames", default=1, show_default=True, help="Time steps (one PNG each).")
@click.option("--res", default=512, show_default=True, help="Image size in pixels.")
@click.option(
    "--input",
    "input_path",
    type=click.Path(dir_okay=False),
    help="A density grid to use instead (.npy, or HDF5 with --dataset).",
)
@click.option("--dataset", default=None, help="The HDF5 dataset holding the grid.")
def gwave_cmd(
    out: str,
    n: int,
    levels: tuple[float, ...],
    frames: int,
    res: int,
    input_path: str | None,
    dataset: str | None,
) -> None:
    """Iso-surfaces of a gravitational wave's density grid, Gooch-shaded.

    Without --input the grid is an analytic outgoing quadrupole wave; with
    --frames the wave moves outwards frame by frame.
    """
    field = None
    try:
        if input_path is not None:
            if input_path.endswith(".npy"):
                field = np.load(input_path)
            else:
                import h5py  # type: ignore[import-untyped]

                with h5py.File(input_path, "r") as f:
                    if dataset is None or dataset not in f:
                        _fail(
                            f"{input_path}: give the grid's dataset with --dataset "
                            f"(have: {list(f)})"
                        )
                    field = np.asarray(f[dataset])
            if field is None or field.ndim != 3:
                _fail(f"{input_path}: a 3-D grid is needed")
            frames = 1
        paths = spiegel.render_gwave(
            out, n=n, levels=levels or (0.6, -0.6), frames=frames, res=res, field=field
        )
    except (OSError, ValueError, LichtspielError) as e:
        _fail(str(e))
    for p in paths:
        click.echo(str(p))


@scene_cmd.command("pointcloud")
@click.argument("cloud", type=click.Path(dir_okay=False))
@click.option("-o", "--out", default="pointcloud", show_default=True, help="Output folder.")
@click.option(
    "--method",
    type=click.Choice(["ball_pivoting", "ipd", "pivoting_circles"]),
    default="ball_pivoting",
    show_default=True,
    help="Reconstruction algorithm.",
)
@click.option("--res", default=512, show_default=True, help="Image size in pixels.")
def pointcloud_cmd(cloud: str, out: str, method: str, res: int) -> None:
    """Reconstruct the surface of the point cloud CLOUD and render it.

    XYZ, PLY, PCD, PWN, OFF and OBJ vertices are read (detected from the
    file); normals are estimated when the file has none.
    """
    if not Path(cloud).is_file():
        _fail(f"{cloud}: no such file")
    try:
        click.echo(str(spiegel.render_pointcloud(cloud, out, method=method, res=res)))
    except (OSError, ValueError, LichtspielError) as e:
        _fail(str(e))


@scene_cmd.command("nebula")
@click.option("-o", "--out", default="nebula", show_default=True, help="Output folder.")
@click.option("--res", default=512, show_default=True, help="Image size in pixels.")
def nebula_cmd(out: str, res: int) -> None:
    """The thesis' nebula: turbulent, glowing gas clouds in front of stars."""
    try:
        click.echo(str(spiegel.render_nebula(out, res=res)))
    except (OSError, ValueError, LichtspielError) as e:
        _fail(str(e))
