"""The shading-language compiler from Python and `lichtspiel slc`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from lichtspiel import shaders
from lichtspiel.errors import LichtspielError, ShaderError


def _slc(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "lichtspiel", "slc", *args],
        capture_output=True,
        text=True,
        check=False,
    )


def test_every_shipped_shader_compiles(tmp_path: Path) -> None:
    names = shaders.shipped()
    for required in [
        "constant",
        "matte",
        "metal",
        "shinymetal",
        "plastic",
        "paintedplastic",
        "ambientlight",
        "distantlight",
        "pointlight",
        "spotlight",
        "depthcue",
        "fog",
        "bumpy",
        "defaultsurface",
    ]:
        assert required in names
    for name in names:
        p = tmp_path / f"{name}.sl"
        p.write_text(shaders.source(name))
        info = shaders.compile(p)
        assert info.name == name


def test_compile_reports_parameters(tmp_path: Path) -> None:
    p = tmp_path / "k.sl"
    p.write_text(
        "surface k(float Kd = 1; varying color c = 0; output float o = 0;) { Ci = c * Kd; }"
    )
    info = shaders.compile(p)
    assert info.kind == "surface"
    assert [(q.name, q.type, q.varying, q.output) for q in info.params] == [
        ("Kd", "float", False, False),
        ("c", "color", True, False),
        ("o", "float", False, True),
    ]


def test_errors_have_position_and_caret(tmp_path: Path) -> None:
    p = tmp_path / "bad.sl"
    p.write_text("surface bad() {\n  Ci = nosuch(1);\n}\n")
    with pytest.raises(ShaderError) as e:
        shaders.compile(p)
    assert isinstance(e.value, LichtspielError)
    expected = f"{p}:2:8: error: unknown function 'nosuch'\n      Ci = nosuch(1);\n           ^"
    assert str(e.value) == expected
    r = _slc(str(p))
    assert r.returncode == 1
    assert "2:8: error: unknown function 'nosuch'" in r.stderr
    assert "Traceback" not in r.stderr


def test_slc_cli(tmp_path: Path) -> None:
    good = tmp_path / "good.sl"
    good.write_text('#include "lib.h"\nsurface good(float k = K) { Ci = k; }')
    (tmp_path / "lib.h").write_text("#define K 2\n")
    r = _slc(str(good))
    assert r.returncode == 0, r.stderr
    assert "surface good(float k)" in r.stdout
    r = _slc(str(tmp_path / "missing.sl"))
    assert r.returncode == 1
    assert "cannot read" in r.stderr
    r = _slc("--list")
    assert "plastic" in r.stdout.split()
    r = _slc("--help")
    assert "Shading Language" in r.stdout
    with pytest.raises(KeyError):
        shaders.source("nope")


def test_txmake_builds_levels(tmp_path: Path) -> None:
    from lichtspiel import ri
    from lichtspiel.render import render_file

    # A 64x32 image rendered by ourselves, then converted.
    rib = tmp_path / "img.rib"
    png_path = tmp_path / "img.png"
    r = ri.Ri()
    r.Begin(str(rib))
    r.Format(64, 32, 1)
    r.Display(str(png_path), "png", "rgb")
    r.WorldBegin()
    r.Surface("constant")
    r.Color([1, 0.5, 0.25])
    r.Polygon({"P": [-10, -10, 5, 10, -10, 5, 10, 10, 5, -10, 10, 5]})
    r.WorldEnd()
    r.End()
    render_file(str(rib))
    tex = tmp_path / "img.tex"
    assert shaders.txmake(png_path, tex) == 7
    out = subprocess.run(
        [sys.executable, "-m", "lichtspiel", "txmake", str(png_path), str(tex)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0
    assert "7 levels" in out.stdout
    out = subprocess.run(
        [sys.executable, "-m", "lichtspiel", "txmake", str(tmp_path / "no.png"), str(tex)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 1
    assert "Traceback" not in out.stderr
