"""The RenderMan Shading Language compiler and the shaders shipped with lichtspiel.

The renderer compiles ``.sl`` files itself when a RIB names them; this module
checks shaders ahead of time (``lichtspiel slc``) and lists the shipped ones.

>>> "plastic" in shipped()
True
>>> source("constant").splitlines()[1]
'surface constant()'
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

from lichtspiel import _core

__all__ = ["Param", "ShaderInfo", "compile", "shade", "shipped", "source", "txmake"]

ParamValue = float | str | Sequence[float]


@dataclass(frozen=True)
class Param:
    """A shader parameter: name, type (``"color"``, ``"float[4]"``), detail, output."""

    name: str
    type: str
    varying: bool
    output: bool


@dataclass(frozen=True)
class ShaderInfo:
    """What compiling a shader found: its name, kind and parameters."""

    name: str
    kind: str
    params: tuple[Param, ...]


def compile(path: str | os.PathLike[str], include_dirs: list[str] | None = None) -> ShaderInfo:
    """Compile the shader at ``path``.

    Raises `lichtspiel.errors.ShaderError` listing every error as
    ``file:line:col: error: message`` with the source line and a caret, and
    `OSError` if the file cannot be read.
    """
    d = _core.compile_shader(os.fspath(path), list(include_dirs or []))
    raw: list[tuple[str, str, bool, bool]] = d["params"]  # type: ignore[assignment]
    params = tuple(Param(n, t, v, o) for (n, t, v, o) in raw)
    return ShaderInfo(name=str(d["name"]), kind=str(d["kind"]), params=params)


def shipped() -> list[str]:
    """Names of the shaders built into lichtspiel (found without a searchpath)."""
    return list(_core.shipped_shaders())


def source(name: str) -> str:
    """The RSL source of a shipped shader; `KeyError` if there is none of that name."""
    s = _core.shipped_shader_source(name)
    if s is None:
        raise KeyError(name)
    return str(s)


def shade(
    shader: str,
    globals: Mapping[str, npt.ArrayLike],
    params: Mapping[str, ParamValue] | None = None,
    lights: Sequence[tuple[str, Mapping[str, ParamValue] | None]] = (),
    grid: int = 2048,
    threads: int = 0,
) -> dict[str, npt.NDArray[np.float32]]:
    """Run a surface shader over points given as numpy arrays.

    ``shader`` is a shipped shader's name or a ``.sl`` file. ``globals`` maps
    shader globals to arrays: ``(n, 3)`` for P, N, I, Cs, Os ...; ``(n,)``
    for s, t, u, v. Without I the eye is at the origin (``I = P``, as in
    camera space); Cs and Os default to 1. Points are shaded in rows of
    ``grid`` on ``threads`` threads (0: all cores). Returns
    ``{"Ci": (n, 3), "Oi": (n, 3)}``.

    >>> import numpy as np
    >>> p = np.array([[0, 0, 1]], np.float32)
    >>> out = shade("matte", {"P": p, "I": p, "N": -p, "Cs": np.ones((1, 3), np.float32)},
    ...             lights=[("pointlight", {"intensity": 4.0})])
    >>> round(float(out["Ci"][0, 0]), 3)
    4.0
    """
    import numpy as np

    g = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in globals.items()}
    p = {
        k: (list(map(float, v)) if isinstance(v, Sequence) and not isinstance(v, str) else v)
        for k, v in (params or {}).items()
    }
    ls = [(name, dict(lp) if lp is not None else None) for name, lp in lights]
    out = _core.shade_points(shader, g, p, ls, grid, threads)
    return {k: np.asarray(v) for k, v in out.items()}


def txmake(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> int:
    """Convert an image (TIFF, PNG, OpenEXR) to a mip-mapped texture.

    The result is a multi-page float TIFF, one page per level down to 1x1,
    that ``texture()`` reads without building the pyramid again. It is
    written under a temporary name and renamed. Returns the number of levels.
    """
    return int(_core.txmake(os.fspath(src), os.fspath(dst)))
