"""Type stubs of the private Rust module (see crates/py)."""

from collections.abc import Callable, Mapping, Sequence
from typing import Any

__version__: str

class LichtspielError(Exception): ...
class RibError(LichtspielError): ...

ParsedRequest = tuple[str, list[Any], dict[str, Any]]

def check_file(
    path: str, progress: Callable[[int, int], None] | None = None, max_errors: int = 1000
) -> tuple[int, list[str], int]: ...
def cat_file(
    src: str,
    dst: str,
    binary: bool = False,
    gzip: bool = False,
    progress: Callable[[int, int], None] | None = None,
    max_errors: int = 1000,
) -> tuple[int, list[str], int]: ...
def parse_file(path: str) -> tuple[list[ParsedRequest], list[str]]: ...
def parse_bytes(data: bytes, name: str = "<bytes>") -> tuple[list[ParsedRequest], list[str]]: ...
def request_table() -> list[tuple[str, list[str]]]: ...
def render_file(
    path: str,
    threads: int = 0,
    crop: tuple[float, float, float, float] | None = None,
    resolution: tuple[int, int] | None = None,
    allow_procedurals: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], list[str]]: ...

class RibWriter:
    def __init__(self, path: str, binary: bool = False, gzip: bool = False) -> None: ...
    def request(
        self, name: str, args: Sequence[Any], params: Mapping[str, Any] | None = None
    ) -> None: ...
    def comment(self, text: str) -> None: ...
    def close(self) -> None: ...
    @property
    def closed(self) -> bool: ...

# --- geom.recon (crates/py/src/recon.rs) ---
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

def recon_ball_pivoting(
    points: NDArray[np.float64],
    radii: Sequence[float] | None = None,
    normals: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]: ...
def recon_ipd(
    points: NDArray[np.float64], normals: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.int64], NDArray[np.float64]]: ...
def recon_pivoting_circles(
    points: NDArray[np.float64],
    radius: float | None = None,
    normals: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.int64], NDArray[np.float64]]: ...
def recon_estimate_normals(points: NDArray[np.float64], k: int) -> NDArray[np.float64]: ...
def recon_orient_normals(
    points: NDArray[np.float64], normals: NDArray[np.float64], k: int
) -> NDArray[np.float64]: ...
def recon_mean_spacing(points: NDArray[np.float64]) -> float: ...
def recon_topology(n_vertices: int, faces: NDArray[np.int64]) -> dict[str, int]: ...

# --- geom.iso (crates/py/src/geom.rs) ---
import numpy as _np  # noqa: E402
from numpy.typing import NDArray as _NDArray  # noqa: E402

def iso_surface(
    volume: _NDArray[_np.float32] | _NDArray[_np.float64],
    level: float,
    spacing: tuple[float, float, float],
    origin: tuple[float, float, float],
    method: str,
    threads: int | None = None,
) -> tuple[_NDArray[_np.float32], _NDArray[_np.int32], _NDArray[_np.float32]]: ...

class ShaderError(LichtspielError): ...

def compile_shader(path: str, include_dirs: list[str] = ...) -> dict[str, object]: ...
def shipped_shaders() -> list[str]: ...
def shipped_shader_source(name: str) -> str | None: ...
def shade_points(
    shader: str,
    globals: dict[str, Any],
    params: dict[str, Any] | None = ...,
    lights: list[tuple[str, dict[str, Any] | None]] = ...,
    grid: int = ...,
    threads: int = ...,
) -> dict[str, Any]: ...
def txmake(input: str, output: str) -> int: ...
