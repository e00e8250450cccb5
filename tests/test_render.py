"""`lichtspiel render` and `lichtspiel.render`: frames from RIB files."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from lichtspiel import render

SCENE = """Format 64 48 1
PixelSamples 3 3
Projection "orthographic"
ScreenWindow -1 1 -0.75 0.75
Display "{out}" "{kind}" "rgba"
WorldBegin
  Surface "constant"
  Translate 0 0 5
  Disk 0 0.5 360
WorldEnd
"""


def write(tmp_path: Path, kind: str = "png", name: str = "out.png", extra: str = "") -> Path:
    rib = tmp_path / "scene.rib"
    rib.write_text(
        SCENE.format(out=tmp_path / name, kind=kind).replace("WorldEnd", extra + "WorldEnd")
    )
    return rib


def test_cli_renders_a_png(tmp_path: Path) -> None:
    rib = write(tmp_path)
    r = subprocess.run(
        ["lichtspiel", "render", str(rib)], capture_output=True, text=True, check=False
    )
    assert r.returncode == 0, r.stderr
    png = (tmp_path / "out.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "frame 0: 64x48" in r.stdout
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_rendering_to_files_does_not_import_numpy(tmp_path: Path) -> None:
    """File displays need no numpy (its import is a tenth of a second): the
    frame's arrays are made when first asked for, and the CLI imports the
    movie pipeline only for its own commands."""
    rib = write(tmp_path)
    code = (
        "import sys; from lichtspiel import render; r = render.render_file(sys.argv[1]); "
        "before = 'numpy' in sys.modules; f = r.frames[0]; "
        "print(before, f.rgba.shape, float(f.rgba[24, 32, 3]), float(f.rgba[0, 0, 3]), f.z.shape)"
    )
    r = subprocess.run([sys.executable, "-c", code, str(rib)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "(48,", "64,", "4)", "1.0", "0.0", "(48,", "64)"]
    r = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "lichtspiel", "render", "-q", str(rib)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    imported = {line.split("|")[-1].strip() for line in r.stderr.splitlines() if "|" in line}
    assert "lichtspiel.render" in imported
    assert "numpy" not in imported
    assert "lichtspiel.movie" not in imported


def test_framebuffer_coverage_matches_the_disk(tmp_path: Path) -> None:
    rib = write(tmp_path, kind="framebuffer", name="fb")
    result = render.render_file(rib)
    assert result.ok, result.errors
    (frame,) = result.frames
    assert frame.rgba.shape == (48, 64, 4)
    pixels = frame.displays[0]["pixels"]
    assert pixels.shape == (48, 64, 4)
    # The disk covers pi r^2 of the 2 x 1.5 screen.
    expected = math.pi * 0.25 / 3.0
    assert abs(float(frame.rgba[..., 3].mean()) - expected) / expected < 0.02


def test_threads_and_crop_and_res(tmp_path: Path) -> None:
    rib = write(tmp_path, kind="framebuffer", name="fb")
    one = render.render_file(rib, threads=1).frames[0]
    two = render.render_file(rib, threads=2).frames[0]
    np.testing.assert_array_equal(one.rgba, two.rgba)
    crop = render.render_file(rib, crop=(0.5, 1.0, 0.0, 0.5)).frames[0]
    assert crop.origin == (32, 0)
    assert crop.rgba.shape == (24, 32, 4)
    np.testing.assert_array_equal(crop.rgba, one.rgba[0:24, 32:64])
    big = render.render_file(rib, resolution=(128, 96)).frames[0]
    assert big.rgba.shape == (96, 128, 4)


def test_errors_are_reported_and_the_frame_still_renders(tmp_path: Path) -> None:
    rib = write(
        tmp_path, extra='  Sphere 1 -1 1 360 "varying color Cs" [1 0 0]\n  ReadArchive "nope.rib"\n'
    )
    r = subprocess.run(
        ["lichtspiel", "render", str(rib)], capture_output=True, text=True, check=False
    )
    assert r.returncode == 1
    assert 'scene.rib:10:3: error: Sphere: primitive variable "Cs"' in r.stderr
    assert 'cannot find archive "nope.rib"' in r.stderr
    assert "Traceback" not in r.stderr
    assert (tmp_path / "out.png").exists()


def test_procedurals_are_refused_unless_allowed(tmp_path: Path) -> None:
    rib = write(tmp_path, extra='  Procedural "RunProgram" ["echo" ""] [-1 1 -1 1 -1 1]\n')
    result = render.render_file(rib)
    assert any("--allow-procedurals" in e for e in result.errors)


def test_allowed_runprogram_draws_what_its_program_writes(tmp_path: Path) -> None:
    """A RunProgram helper answering on the procedural searchpath: its
    sphere covers the analytic area, and ``detail`` is the bound's raster
    area (64 x 48 pixels over 2 x 1.5 units: a unit square is 1024)."""
    helpers = tmp_path / "helpers"
    helpers.mkdir()
    (helpers / "blob.py").write_text(
        "import sys\n"
        "for line in sys.stdin:\n"
        "    detail, radius = line.split()\n"
        "    sys.stderr.write(f'detail {detail}\\n')\n"
        "    sys.stdout.buffer.write(f'Sphere {radius} -1 1 360\\n'.encode() + b'\\377')\n"
        "    sys.stdout.buffer.flush()\n"
    )
    call = (
        f'  Option "searchpath" "procedural" ["{helpers}"]\n'
        f'  Procedural "RunProgram" ["{sys.executable} {helpers / "blob.py"}" "0.25"]'
        " [-0.5 0.5 -0.5 0.5 -0.5 0.5]\n"
    )
    rib = write(tmp_path, extra=call)
    # Without the scene's disk: only the helper's sphere.
    rib.write_text(rib.read_text().replace("  Disk 0 0.5 360\n", ""))
    r = subprocess.run(
        ["lichtspiel", "render", "--allow-procedurals", str(rib)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    assert "detail 1024\n" in r.stderr
    from PIL import Image

    alpha = np.asarray(Image.open(tmp_path / "out.png"), dtype=np.float64)[..., 3] / 255.0
    want = math.pi * 0.25**2 / (2.0 * 1.5)
    assert abs(alpha.mean() - want) / want < 0.02, (alpha.mean(), want)
    refused = subprocess.run(
        ["lichtspiel", "render", str(rib)], capture_output=True, text=True, check=False
    )
    assert refused.returncode == 1
    assert "--allow-procedurals" in refused.stderr
    assert "detail" not in refused.stderr


REPO = Path(__file__).resolve().parents[1]


def test_a_dynamicload_plugin_built_with_the_shipped_header_renders(tmp_path: Path) -> None:
    """The C plugin of the renderer's tests, built against the installed
    ``ri.h``, gives the same PNG bytes as its geometry written inline."""
    import shutil

    import lichtspiel

    cc = shutil.which("cc") or shutil.which("gcc")
    assert cc, "this test builds a C plugin: it needs cc"
    so = tmp_path / "spheres.so"
    src = REPO / "crates/render/tests/it/plugins/spheres.c"
    subprocess.run(
        [cc, "-shared", "-fPIC", "-O2", "-I", lichtspiel.include_dir(), "-o", so, src], check=True
    )
    log = tmp_path / "calls.log"
    head = SCENE.split("WorldBegin")[0].replace("{kind}", "png") + "WorldBegin\n"
    head += '  Surface "constant"\n  Translate 0 0 5\n'
    plugin = tmp_path / "plugin.rib"
    plugin.write_text(
        head.replace("{out}", os.fspath(tmp_path / "plugin.png"))
        + f'  Procedural "DynamicLoad" ["{so}" "2 0.5 {log}"] [-1.5 1.5 -1 1 -1 1]\nWorldEnd\n'
    )
    inline = tmp_path / "inline.rib"
    inline.write_text(
        head.replace("{out}", os.fspath(tmp_path / "inline.png"))
        + "  AttributeBegin\n  Color 1 0.5 0.25\n  TransformBegin\n  Translate -0.5 0 0\n"
        '  Sphere 0.5 -0.5 0.5 360 "varying color Cs" [1 0 0 0 1 0 0 0 1 1 1 1]\n'
        "  TransformEnd\n  AttributeEnd\n"
        "  AttributeBegin\n  Color 0.25 1 0.5\n  TransformBegin\n  Translate 0.5 0 0\n"
        "  Sphere 0.5 -0.5 0.5 300\n  TransformEnd\n  AttributeEnd\n"
        '  Declare "grey" "uniform float"\n'
        '  Polygon "P" [-1.5 -1 1 1.5 -1 1 1.5 1 1 -1.5 1 1] "grey" [0.5]\nWorldEnd\n'
    )
    for rib in (plugin, inline):
        r = subprocess.run(
            ["lichtspiel", "render", "--allow-procedurals", "-q", str(rib)],
            capture_output=True,
            text=True,
            check=False,
        )
        assert r.returncode == 0, r.stderr
        assert "error" not in r.stderr, r.stderr
    assert (tmp_path / "plugin.png").read_bytes() == (tmp_path / "inline.png").read_bytes()
    assert sorted(log.read_text().split("\n")[:-1]) == [
        "free 0-1 0",
        "free 1-2 0",
        "subdivide 0-1 6144",
        "subdivide 1-2 1536",
    ]


def test_cli_crop_tiles_reassemble_the_full_frame(tmp_path: Path) -> None:
    """--crop renders the window alone (an image of its size); the two
    halves of a frame, side by side, are the full frame's pixels."""
    from PIL import Image

    rib = write(tmp_path)
    rib.write_text(rib.read_text().replace("Disk 0 0.5 360", "Sphere 0.6 -0.6 0.6 360"))

    def run(*crop: str) -> np.ndarray:
        r = subprocess.run(
            ["lichtspiel", "render", "-q", *crop, str(rib)],
            capture_output=True,
            text=True,
            check=False,
        )
        assert r.returncode == 0, r.stderr
        return np.asarray(Image.open(tmp_path / "out.png"))

    full = run()
    left = run("--crop", "0", "0.5", "0", "1")
    right = run("--crop", "0.5", "1", "0", "1")
    assert full.shape == (48, 64, 4)
    assert left.shape == right.shape == (48, 32, 4)
    assert full[..., 3].mean() > 50, "the sphere is in the frame"
    assert np.array_equal(np.concatenate([left, right], axis=1), full)


def test_statistics_are_printed(tmp_path: Path) -> None:
    rib = write(tmp_path)
    rib.write_text('Option "statistics" "endofframe" [1]\n' + rib.read_text())
    r = subprocess.run(
        ["lichtspiel", "render", str(rib)], capture_output=True, text=True, check=False
    )
    assert r.returncode == 0, r.stderr
    assert "statistics:" in r.stdout
    assert "micropolygons" in r.stdout


def test_ctrl_c_stops_a_render_cleanly(tmp_path: Path) -> None:
    """SIGINT during a long render: exit status 130, one line, no traceback,
    and no half-written image."""
    import signal
    import sys
    import time

    from lichtspiel import ri

    rib = tmp_path / "slow.rib"
    out = tmp_path / "slow.png"
    r = ri.Ri()
    r.Begin(str(rib))
    r.Format(1024, 1024, 1)
    r.PixelSamples(8, 8)
    r.Display(str(out), "png", "rgba")
    r.Projection(ri.PERSPECTIVE, {ri.FOV: 40})
    r.Translate(0, 0, 30)
    r.WorldBegin()
    r.Surface("star_glow")
    rng = np.random.default_rng(3)
    for x, y, z in rng.normal(scale=3, size=(3000, 3)):
        r.TransformBegin()
        r.Translate(float(x), float(y), float(z))
        r.Sphere(2, -2, 2, 360)
        r.TransformEnd()
    r.WorldEnd()
    r.End()
    proc = subprocess.Popen(
        [sys.executable, "-m", "lichtspiel", "render", str(rib)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(3.0)
    assert proc.poll() is None, "the render finished before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert "Traceback" not in err
    assert not out.exists()
