"""Iso-surfaces: topology and measures on analytic fields, agreement with
scikit-image, ambiguous grids, bad input, RIB / PLY / OBJ output."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from lichtspiel import rib
from lichtspiel.errors import GeomError, LichtspielError
from lichtspiel.geom.iso import marching_cubes
from lichtspiel.geom.mesh import Mesh

METHODS = ["mc33", "tetra"]


def grid(n: tuple[int, int, int], lo: float, h: tuple[float, float, float]) -> list[np.ndarray]:
    axes = [lo + h[a] * np.arange(n[a]) for a in range(3)]
    return list(np.meshgrid(*axes, indexing="ij"))


def sphere(radius: float = 1.0, h: tuple[float, float, float] = (0.04, 0.04, 0.04)):
    lo = -1.3 * radius
    n = tuple(int(2.6 * radius / s) + 1 for s in h)
    x, y, z = grid(n, lo, h)  # type: ignore[arg-type]
    return radius - np.sqrt(x * x + y * y + z * z), h, (lo, lo, lo)


def torus(big: float = 1.0, small: float = 0.4, h: float = 0.03):
    lo = -(big + small) * 1.1
    n = int(-2 * lo / h) + 1
    x, y, z = grid((n, n, n), lo, (h, h, h))
    q = np.sqrt(x * x + y * y) - big
    return small - np.sqrt(q * q + z * z), (h, h, h), (lo, lo, lo)


def rel(found: float, want: float) -> float:
    return abs(found - want) / abs(want)


@pytest.mark.parametrize("method", METHODS)
def test_sphere_is_closed_manifold_with_analytic_measures(method):
    vol, h, o = sphere(h=(0.04, 0.035, 0.05))
    mesh = marching_cubes(vol, 0.0, spacing=h, origin=o, method=method)
    assert mesh.is_closed()
    assert mesh.is_manifold()
    assert mesh.euler_characteristic() == 2
    assert mesh.components() == 1
    assert rel(mesh.area(), 4 * math.pi) < 0.01
    assert rel(mesh.volume(), 4 / 3 * math.pi) < 0.01
    r = np.linalg.norm(mesh.vertices, axis=1)
    assert np.abs(r - 1).max() < 2e-3
    assert mesh.normals is not None
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1, atol=1e-5)
    outward = np.einsum("ij,ij->i", mesh.normals, mesh.vertices) / r
    assert outward.min() > 0.99


@pytest.mark.parametrize("method", METHODS)
def test_torus_is_closed_manifold_with_analytic_measures(method):
    vol, h, o = torus()
    mesh = marching_cubes(vol, 0.0, spacing=h, origin=o, method=method)
    assert mesh.is_closed()
    assert mesh.is_manifold()
    assert mesh.euler_characteristic() == 0
    assert rel(mesh.area(), 4 * math.pi**2 * 1.0 * 0.4) < 0.01
    assert rel(mesh.volume(), 2 * math.pi**2 * 1.0 * 0.4**2) < 0.01


def test_dtypes_and_layouts_give_the_same_mesh():
    vol, h, o = sphere(h=(0.1, 0.1, 0.1))
    a = marching_cubes(vol, 0.0, h, o)
    b = marching_cubes(vol.astype(np.float32), 0.0, h, o)
    assert np.array_equal(a.faces, b.faces)
    # A transposed (non-contiguous) view: the same surface, axes swapped.
    t = marching_cubes(vol.transpose(2, 1, 0), 0.0, h[::-1], o[::-1])
    assert t.n_faces == a.n_faces
    assert rel(t.volume(), a.volume()) < 1e-6
    ints = marching_cubes((vol * 100).astype(np.int32), 0, h, o)
    assert ints.is_closed()


def test_output_does_not_depend_on_threads():
    rng = np.random.default_rng(5)
    vol = rng.normal(size=(40, 33, 70))
    one = marching_cubes(vol, 0.1, threads=1)
    two = marching_cubes(vol, 0.1, threads=2)
    three = marching_cubes(vol, 0.1, threads=3)
    for m in (two, three):
        assert np.array_equal(one.vertices, m.vertices)
        assert np.array_equal(one.faces, m.faces)


@pytest.mark.parametrize("method", METHODS)
def test_random_and_ambiguous_grids_have_no_holes(method):
    rng = np.random.default_rng(11)
    for trial in range(20):
        n = 6 + trial % 9
        vol = np.full((n, n + 1, n + 2), -1.0)
        inner = rng.normal(size=(n - 2, n - 1, n))
        if trial % 3 == 1:
            inner = np.sign(inner)  # exact ties on the ambiguous faces
        vol[1:-1, 1:-1, 1:-1] = inner
        mesh = marching_cubes(vol, 0.0, method=method)
        assert mesh.is_closed(), trial
        assert mesh.is_manifold(), trial
        assert mesh.boundary_edges() == 0
        assert mesh.nonmanifold_edges() == 0


@pytest.mark.parametrize("method", METHODS)
def test_checkerboard_every_face_ambiguous(method):
    i, j, k = np.indices((9, 9, 9))
    vol = np.where((i + j + k) % 2 == 0, 1.0, -1.0)
    vol[[0, -1], :, :] = vol[:, [0, -1], :] = -1.0
    vol[:, :, [0, -1]] = -1.0
    mesh = marching_cubes(vol, 0.0, method=method)
    assert mesh.is_closed()
    assert mesh.is_manifold()


def test_mc33_interior_test_connects_strong_diagonals():
    vol = np.full((4, 4, 4), -1.0)
    vol[1:3, 1:3, 1:3] = -0.1
    vol[1, 1, 1] = vol[2, 2, 2] = 10.0
    joined = marching_cubes(vol, 0.0)
    assert joined.components() == 1
    assert joined.euler_characteristic() == 2
    vol[1:3, 1:3, 1:3] = -1.0
    vol[1, 1, 1] = vol[2, 2, 2] = 0.1
    apart = marching_cubes(vol, 0.0)
    assert apart.components() == 2
    assert apart.euler_characteristic() == 4


def blobs(n: int = 48) -> np.ndarray:
    x, y, z = grid((n, n, n), 0.0, (1 / (n - 1),) * 3)
    rng = np.random.default_rng(3)
    out = np.zeros_like(x)
    for _ in range(7):
        c = rng.uniform(0.2, 0.8, 3)
        s = rng.uniform(0.05, 0.12)
        out += np.exp(-((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) / (2 * s * s))
    return out


@pytest.mark.parametrize(
    "case", ["sphere", "torus", "blobs-0.3", "blobs-0.6", "gyroid"], ids=lambda c: c
)
def test_same_topology_as_scikit_image(case):
    measure = pytest.importorskip("skimage.measure")
    if case == "sphere":
        vol, h, _ = sphere(h=(0.05, 0.05, 0.05))
        level = 0.0
    elif case == "torus":
        vol, h, _ = torus(h=0.05)
        level = 0.0
    elif case == "gyroid":
        t = np.linspace(0, 4 * np.pi, 40)
        x, y, z = np.meshgrid(t, t, t, indexing="ij")
        vol = np.sin(x) * np.cos(y) + np.sin(y) * np.cos(z) + np.sin(z) * np.cos(x)
        # Closed: pad with a value below the level.
        vol = np.pad(vol, 1, constant_values=-2.0)
        h, level = (1.0, 1.0, 1.0), 0.0
    else:
        vol = blobs()
        h, level = (1.0, 1.0, 1.0), float(case.split("-")[1])
    ours = marching_cubes(vol, level, spacing=h)
    verts, faces, _, _ = measure.marching_cubes(vol, level, spacing=h, method="lewiner")
    theirs = Mesh(verts, faces)
    assert ours.is_closed()
    assert ours.is_manifold()
    assert ours.euler_characteristic() == theirs.euler_characteristic()
    assert ours.components() == theirs.components()
    assert rel(abs(ours.volume()), abs(theirs.volume())) < 1e-3


@pytest.mark.parametrize(
    ("volume", "match"),
    [
        (np.zeros((0, 0, 0)), "at least 2"),
        (np.zeros((1, 5, 5)), "at least 2"),
        (np.zeros((5, 5)), "3-D"),
        (np.zeros((2, 2, 2, 2)), "3-D"),
    ],
)
def test_bad_shapes_are_value_errors(volume, match):
    with pytest.raises(GeomError, match=match):
        marching_cubes(volume, 0.0)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_samples_are_value_errors(bad):
    vol = np.zeros((4, 5, 6), dtype=np.float32)
    vol[2, 3, 4] = bad
    with pytest.raises(GeomError, match=r"index \[2, 3, 4\]") as info:
        marching_cubes(vol, 0.5)
    # One base class for every error lichtspiel raises on purpose, and still
    # a ValueError for numpy-style callers.
    assert isinstance(info.value, LichtspielError)
    assert isinstance(info.value, ValueError)


def test_bad_arguments():
    vol = np.zeros((3, 3, 3))
    with pytest.raises(GeomError, match="level"):
        marching_cubes(vol, math.nan)
    with pytest.raises(GeomError, match="spacing"):
        marching_cubes(vol, 0.0, spacing=(1, 0, 1))
    with pytest.raises(GeomError, match="spacing"):
        marching_cubes(vol, 0.0, spacing=(1, 1))
    with pytest.raises(GeomError, match="origin"):
        marching_cubes(vol, 0.0, origin=(0, math.inf, 0))
    with pytest.raises(GeomError, match="method"):
        marching_cubes(vol, 0.0, method="lorensen")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="real"):
        marching_cubes(vol.astype(complex), 0.0)
    with pytest.raises(GeomError, match="threads"):
        marching_cubes(vol, 0.0, threads=0)


def test_no_crossing_gives_an_empty_mesh():
    mesh = marching_cubes(np.ones((4, 4, 4)), 0.0)
    assert mesh.n_faces == 0
    assert mesh.n_vertices == 0
    assert mesh.vertices.shape == (0, 3)
    assert mesh.faces.shape == (0, 3)


def test_rib_chunks_in_delayed_read_archives(tmp_path):
    vol, h, o = sphere(h=(0.1, 0.1, 0.1))
    mesh = marching_cubes(vol, 0.0, h, o)
    main = tmp_path / "sphere.rib"
    files = mesh.write_rib(main, chunk_faces=300)
    chunks = math.ceil(mesh.n_faces / 300)
    assert len(files) == 1 + chunks
    requests, errors = rib.parse(str(main))
    assert errors == []
    procs = [r for r in requests if r[0] == "Procedural"]
    assert len(procs) == chunks
    total = 0
    for (_, args, _), path in zip(procs, files[1:], strict=True):
        assert args[0] == "DelayedReadArchive"
        assert list(args[1]) == [os.path.basename(path)]
        bound = np.asarray(args[2])
        sub, sub_errors = rib.parse(path)
        assert sub_errors == []
        [(name, sargs, params)] = sub
        assert name == "PointsPolygons"
        assert set(np.asarray(sargs[0])) == {3}
        p = np.asarray(params["P"]).reshape(-1, 3)
        assert len(np.asarray(params["N"])) == p.size
        assert (p >= bound[[0, 2, 4]] - 1e-6).all()
        assert (p <= bound[[1, 3, 5]] + 1e-6).all()
        total += len(sargs[0])
    assert total == mesh.n_faces


def test_small_mesh_is_one_points_polygons(tmp_path):
    vol, h, o = sphere(h=(0.2, 0.2, 0.2))
    mesh = marching_cubes(vol, 0.0, h, o)
    files = mesh.write_rib(tmp_path / "s.rib")
    requests, errors = rib.parse(files[0])
    assert errors == []
    assert [r[0] for r in requests] == ["PointsPolygons"]


@pytest.mark.parametrize("ext", ["ply", "obj"])
def test_ply_and_obj_round_trip(tmp_path, ext):
    pytest.importorskip("trimesh")
    vol, h, o = sphere(h=(0.15, 0.15, 0.15))
    mesh = marching_cubes(vol, 0.0, h, o)
    path = tmp_path / f"sphere.{ext}"
    mesh.write(path)
    back = Mesh.read(path)
    assert back.n_faces == mesh.n_faces
    assert back.euler_characteristic() == 2
    assert rel(back.volume(), mesh.volume()) < 1e-5


def test_chunked_rib_renders_like_the_surface(tmp_path):
    from lichtspiel import render

    vol, h, o = sphere(h=(0.08, 0.08, 0.08))
    mesh = marching_cubes(vol, 0.0, h, o)
    files = mesh.write_rib(tmp_path / "sphere.rib", chunk_faces=400)
    assert len(files) > 3
    scene = tmp_path / "scene.rib"
    scene.write_text(
        'Format 64 48 1\nPixelSamples 3 3\nProjection "orthographic"\n'
        'ScreenWindow -2 2 -1.5 1.5\nDisplay "fb" "framebuffer" "rgba"\n'
        f'WorldBegin\n  Surface "constant"\n  Translate 0 0 5\n'
        f'  ReadArchive "{files[0]}"\nWorldEnd\n'
    )
    result = render.render_file(scene)
    assert result.ok, result.errors
    (frame,) = result.frames
    # The unit sphere covers pi of the 4 x 3 screen.
    coverage = float(frame.rgba[..., 3].mean())
    assert abs(coverage - math.pi / 12) / (math.pi / 12) < 0.03
