"""The Python face of the RIB reader: check, cat, parse."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from lichtspiel import rib

SCENE = b"""##RenderMan RIB
version 3.04
Format 64 48 1
Display "out.tif" "file" "rgba"
WorldBegin
  AttributeBegin
    Color [1 0.5 0]
    Surface "plastic" "Kd" 0.7 "uniform string texname" "a\\"b"
    Sphere 1 -1 1 360 "constant color Cs" [1 0 0]
  AttributeEnd
  PointsPolygons [3] [0 1 2] "P" [0 0 0 1 0 0 1 1 0] "varying float s" [0 1 1]
WorldEnd
"""

BAD = b"""WorldBegin
Sphere 1 -1 "x" 360
Spher 1 2
Polygon "P" [0 0 0 1 0 0 1 1]
Sphere 2 -2 2 360
WorldEnd
"""


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    p = tmp_path / "scene.rib"
    p.write_bytes(SCENE)
    return p


def test_parse_values(scene: Path) -> None:
    reqs, errors = rib.parse(scene)
    assert errors == []
    names = [r.name for r in reqs]
    assert names == [
        "ArchiveRecord",
        "version",
        "Format",
        "Display",
        "WorldBegin",
        "AttributeBegin",
        "Color",
        "Surface",
        "Sphere",
        "AttributeEnd",
        "PointsPolygons",
        "WorldEnd",
    ]
    surface = reqs[7]
    assert surface.args == ["plastic"]
    assert surface.params["uniform string texname"] == ['a"b']
    np.testing.assert_array_equal(surface.params["Kd"], np.array([0.7], np.float32))
    pp = reqs[10]
    assert pp.args[0].dtype == np.int32
    assert pp.args[1].tolist() == [0, 1, 2]
    assert pp.params["P"].dtype == np.float32
    assert pp.params["P"].shape == (9,)


def test_check_counts_and_messages(tmp_path: Path) -> None:
    p = tmp_path / "bad.rib"
    p.write_bytes(BAD)
    result = rib.check(p)
    assert result.error_count == 3
    assert not result.ok
    assert result.errors == [
        f"{p}:2:1: error: Sphere: argument 'zmax': expected a number, found string \"x\"",
        f"{p}:3:1: error: unknown request 'Spher'",
        f'{p}:4:1: error: Polygon: parameter "P": 8 values is not a multiple of 3, '
        "the size of one element",
    ]
    # Reading goes on after each error: WorldBegin, Polygon (without P),
    # the second Sphere and WorldEnd are read.
    assert result.requests == 4


def test_check_max_errors_counts_all(tmp_path: Path) -> None:
    p = tmp_path / "many.rib"
    p.write_bytes(b"Spher 1\n" * 50)
    result = rib.check(p, max_errors=5)
    assert len(result.errors) == 5
    assert result.error_count == 50


def test_progress_called(scene: Path) -> None:
    calls: list[tuple[int, int]] = []
    rib.check(scene, progress=lambda d, t: calls.append((d, t)))
    size = scene.stat().st_size
    assert calls[-1] == (size, size)


@pytest.mark.parametrize(
    ("binary", "gz"), [(False, False), (True, False), (False, True), (True, True)]
)
def test_cat_round_trip(scene: Path, tmp_path: Path, binary: bool, gz: bool) -> None:
    out = tmp_path / "out.rib"
    result = rib.cat(scene, out, binary=binary, gzip=gz)
    assert result.ok
    data = out.read_bytes()
    assert data[:2] == b"\x1f\x8b" if gz else data[:2] != b"\x1f\x8b"
    if binary:
        raw = gzip.decompress(data) if gz else data
        assert any(b >= 0x80 for b in raw)
    a, _ = rib.parse(scene)
    b, errors = rib.parse(out)
    assert errors == []
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.name == y.name
        assert len(x.args) == len(y.args)
        for u, v in zip(x.args, y.args, strict=True):
            np.testing.assert_array_equal(u, v)
        assert x.params.keys() == y.params.keys()
        for k in x.params:
            np.testing.assert_array_equal(x.params[k], y.params[k])


def test_cat_is_indented(scene: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.rib"
    rib.cat(scene, out)
    lines = out.read_text().splitlines()
    assert '    Sphere 1 -1 1 360 "constant color Cs" [1 0 0]' in lines
    assert "  AttributeBegin" in lines
    assert "WorldEnd" in lines


def test_cat_failure_leaves_no_file(tmp_path: Path) -> None:
    out = tmp_path / "out.rib"
    with pytest.raises(FileNotFoundError):
        rib.cat(tmp_path / "missing.rib", out)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_gzip_detected_from_bytes_not_name(scene: Path, tmp_path: Path) -> None:
    p = tmp_path / "plain_name.rib"
    p.write_bytes(gzip.compress(SCENE))
    reqs, errors = rib.parse(p)
    assert errors == []
    assert len(reqs) == 12


def test_missing_file_is_oserror(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError) as info:
        rib.check(tmp_path / "nope.rib")
    assert info.value.filename == str(tmp_path / "nope.rib")


def test_request_names_cover_the_binding() -> None:
    names = set(rib.request_names())
    for n in [
        "WorldBegin",
        "Sphere",
        "PointsGeneralPolygons",
        "NuPatch",
        "MakeCubeFaceEnvironment",
        "ReadArchive",
        "ArchiveBegin",
        "MotionBegin",
        "ErrorHandler",
        "version",
        "Declare",
    ]:
        assert n in names
    assert "ArchiveRecord" not in names
