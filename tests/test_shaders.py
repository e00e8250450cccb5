"""The shading-language compiler from Python and `lichtspiel slc`."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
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


def _plastic_reference(p, n, cs, light_to, ka=1.0, kd=0.5, ks=0.5, rough=0.1, amb=0.1):
    """RISpec's plastic under one distant light and an ambient one, in numpy."""
    nn = n / np.linalg.norm(n, axis=1, keepdims=True)
    nf = np.where((nn * p).sum(1, keepdims=True) > 0, -nn, nn)
    v = -p / np.linalg.norm(p, axis=1, keepdims=True)
    ldir = -light_to / np.linalg.norm(light_to)
    cosl = nf @ ldir
    h = ldir[None, :] + v
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    spec = np.where(cosl > 0, np.maximum((nf * h).sum(1), 0) ** (1 / rough), 0)
    diff = np.where(cosl > 0, cosl, 0)
    return cs * (ka * amb + kd * diff[:, None]) + ks * spec[:, None]


def _points(n: int = 5000):
    rng = np.random.default_rng(3)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = (d + np.array([0, 0, 5], np.float32)).astype(np.float32)
    cs = rng.uniform(0.2, 1, size=(n, 3)).astype(np.float32)
    return p, d, cs


LIGHTS = [("distantlight", {"to": [0.3, -0.5, 1.0]}), ("ambientlight", {"intensity": 0.1})]


@pytest.mark.parametrize("grid", [1, 256, 2048, 100000])
def test_shade_plastic_matches_the_closed_form(grid: int) -> None:
    p, n, cs = _points()
    out = shaders.shade("plastic", {"P": p, "I": p, "N": n, "Cs": cs}, lights=LIGHTS, grid=grid)
    want = _plastic_reference(p, n, cs, np.array([0.3, -0.5, 1.0]))
    assert out["Ci"].shape == (len(p), 3)
    assert np.abs(out["Ci"] - want).max() < 2e-5
    # Os not given: opaque.
    assert (out["Oi"] == 1).all()


def test_shade_takes_i_from_p_and_ignores_globals_it_does_not_read() -> None:
    p, n, cs = _points(3000)
    given = shaders.shade("plastic", {"P": p, "I": p, "N": n, "Cs": cs}, lights=LIGHTS)
    implied = shaders.shade("plastic", {"P": p, "N": n, "Cs": cs}, lights=LIGHTS)
    assert np.array_equal(given["Ci"], implied["Ci"])
    # Plastic under distant lights never reads P (given I): any P will do.
    other = shaders.shade("plastic", {"P": -p, "I": p, "N": n, "Cs": cs}, lights=LIGHTS)
    assert np.array_equal(given["Ci"], other["Ci"])
    # Os is read (Oi = Os): half-transparent points are half as bright.
    os_ = np.full_like(cs, 0.5)
    half = shaders.shade("plastic", {"I": p, "N": n, "Cs": cs, "Os": os_}, lights=LIGHTS)
    assert np.allclose(half["Ci"], 0.5 * given["Ci"], rtol=1e-6, atol=1e-7)
    assert (half["Oi"] == 0.5).all()


def test_shade_reports_bad_globals() -> None:
    p, n, _ = _points(10)
    with pytest.raises((ValueError, LichtspielError), match="not a shader global"):
        shaders.shade("plastic", {"P": p, "Q": p})
    with pytest.raises((ValueError, LichtspielError), match="same number of points"):
        shaders.shade("plastic", {"P": p, "N": n[:5]})
