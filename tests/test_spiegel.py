"""The Spiegel scenes: gravitational-wave iso-surfaces, point-cloud
reconstruction, nebula; rendered small."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lichtspiel.scene import spiegel

CLOUDS = Path(__file__).parents[2] / "shared" / "data" / "pointclouds"


def _coverage(png: Path) -> float:
    import av  # PyAV reads PNG frames

    with av.open(str(png)) as c:
        frame = next(c.decode(video=0)).to_ndarray(format="rgba")
    return float((frame[..., 3] > 0).mean())


def test_gwave_field_is_an_outgoing_quadrupole() -> None:
    f0 = spiegel.gwave_field(32, t=0.0)
    f1 = spiegel.gwave_field(32, t=0.5)
    assert f0.shape == (32, 32, 32)
    assert np.abs(f0).max() == pytest.approx(1.0)
    # Quadrupole: symmetric under a half turn about z.
    assert np.allclose(f0, np.rot90(f0, 2, axes=(0, 1)), atol=1e-6)
    assert not np.allclose(f0, f1)


def test_gwave_renders_iso_surfaces(tmp_path: Path) -> None:
    pngs = spiegel.render_gwave(tmp_path, n=32, res=64, frames=2)
    assert len(pngs) == 2
    assert all(0.05 < _coverage(p) < 0.95 for p in pngs)
    assert (tmp_path / "gwave_0000.rib").read_text().count("ReadArchive") == 2


@pytest.mark.skipif(not CLOUDS.exists(), reason="shared data not present")
def test_pointcloud_renders(tmp_path: Path) -> None:
    import math

    png = spiegel.render_pointcloud(CLOUDS / "sphere926.pwn", tmp_path, res=128)
    # The cloud is a sphere of radius 10; the camera frames its bounding box
    # (half-diagonal 10 sqrt 3) in a 35 degree view from 1.05 times the
    # distance that fits it: the disc seen covers pi/4 (tan a / tan 17.5)^2.
    d = 10 * math.sqrt(3) / math.sin(math.radians(17.5)) * 1.05
    a = math.asin(10 / d)
    expected = math.pi / 4 * (math.tan(a) / math.tan(math.radians(17.5))) ** 2
    assert _coverage(png) == pytest.approx(expected, rel=0.1)


def test_nebula_renders(tmp_path: Path) -> None:
    assert _coverage(spiegel.render_nebula(tmp_path, res=64, stars=50)) > 0.2


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "lichtspiel", "scene", *args],
        capture_output=True,
        text=True,
        check=False,
    )


def test_bad_input_is_reported(tmp_path: Path) -> None:
    bad = tmp_path / "bad.npy"
    grid = np.zeros((8, 8, 8))
    grid[1, 1, 1] = np.nan
    np.save(bad, grid)
    r = _cli("gwave", "--input", str(bad), "-o", str(tmp_path / "o"), "--res", "32")
    assert r.returncode == 2
    assert "NaN" in r.stderr
    assert "Traceback" not in r.stderr
    empty = tmp_path / "empty.xyz"
    empty.write_text("")
    r = _cli("pointcloud", str(empty), "-o", str(tmp_path / "o"))
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    r = _cli("pointcloud", str(tmp_path / "missing.xyz"))
    assert r.returncode == 2
    assert "no such file" in r.stderr
    r = _cli("--help")
    assert "gwave" in r.stdout
