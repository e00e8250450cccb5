"""Point-cloud reconstruction: sampled spheres and tori against the true
surface, the real clouds of shared/data/pointclouds, bad input, readers."""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from lichtspiel.errors import GeomError, LichtspielError
from lichtspiel.geom import pointcloud, recon
from lichtspiel.geom.mesh import Mesh

DATA = Path(__file__).parents[2] / "shared" / "data" / "pointclouds"

ALGORITHMS: dict[str, Callable[..., Mesh]] = {
    "ball_pivoting": recon.ball_pivoting,
    "ipd": recon.ipd,
    "pivoting_circles": recon.pivoting_circles,
}


def fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    t = np.pi * (3 - np.sqrt(5)) * i
    r = np.sqrt(1 - z * z)
    return np.stack([r * np.cos(t), r * np.sin(t), z], axis=1)


BIG, SMALL = 1.0, 0.35


def torus_grid(spacing: float, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A torus sampled nearly uniformly: rings of constant v, each with as
    many jittered points as its circumference needs."""
    rng = np.random.default_rng(seed)
    nv = round(2 * np.pi * SMALL / spacing)
    pts, nrm = [], []
    for j in range(nv):
        v = 2 * np.pi * (j + 0.2 * rng.uniform(-0.5, 0.5)) / nv
        ring = BIG + SMALL * np.cos(v)
        nu = round(2 * np.pi * ring / spacing)
        u = 2 * np.pi * (np.arange(nu) + rng.uniform() + 0.2 * rng.uniform(-0.5, 0.5, nu)) / nu
        n = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.full(nu, np.sin(v))], 1)
        pts.append(np.stack([BIG * np.cos(u), BIG * np.sin(u), np.zeros(nu)], 1) + SMALL * n)
        nrm.append(n)
    return np.concatenate(pts), np.concatenate(nrm)


def sphere_distance(p: np.ndarray) -> np.ndarray:
    return np.abs(np.linalg.norm(p, axis=1) - 1.0)


def torus_distance(p: np.ndarray) -> np.ndarray:
    q = np.linalg.norm(p[:, :2], axis=1) - BIG
    return np.abs(np.hypot(q, p[:, 2]) - SMALL)


def face_samples(mesh: Mesh) -> np.ndarray:
    """Vertices, edge midpoints and centroids of every face."""
    v = mesh.vertices.astype(np.float64)
    a, b, c = (v[mesh.faces[:, k]] for k in range(3))
    return np.concatenate([a, (a + b) / 2, (b + c) / 2, (c + a) / 2, (a + b + c) / 3])


def nearest(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Distance from each row of src to its nearest row of dst (brute force)."""
    out = np.empty(len(src))
    d2 = (dst * dst).sum(1)
    step = max(1, 2_000_000 // max(len(dst), 1))
    for i in range(0, len(src), step):
        s = src[i : i + step]
        d = (s * s).sum(1)[:, None] - 2 * s @ dst.T + d2[None, :]
        out[i : i + step] = np.sqrt(np.maximum(d.min(1), 0))
    return out


def distances(
    mesh: Mesh, surface: np.ndarray, dist: Callable[[np.ndarray], np.ndarray]
) -> tuple[float, float]:
    """(Hausdorff, Chamfer) between the mesh and the true surface.

    Mesh to surface: exact distance of the face samples. Surface to mesh:
    from `surface` (dense samples of the true surface) to the nearest face
    sample, an upper bound of the distance to the mesh."""
    samples = face_samples(mesh)
    m2s = dist(samples)
    s2m = nearest(surface, samples)
    return float(max(m2s.max(), s2m.max())), float((m2s.mean() + s2m.mean()) / 2)


def check_manifold(mesh: Mesh) -> None:
    t = recon.topology(mesh)
    assert t.non_manifold_edges == 0
    assert mesh.nonmanifold_edges() == 0


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_sphere_is_closed_and_close(name: str) -> None:
    pts = fibonacci_sphere(3000)
    mesh = ALGORITHMS[name](pts, normals=pts)
    spacing = recon.mean_spacing(pts)
    t = recon.topology(mesh)
    check_manifold(mesh)
    # A Fibonacci sphere is sampled well enough to close completely.
    assert (t.boundary_loops, t.euler, t.vertices) == (0, 2, 3000)
    assert mesh.volume() > 0  # faces wind counter-clockwise seen from outside
    rng = np.random.default_rng(0)
    truth = rng.normal(size=(2000, 3))
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    hausdorff, chamfer = distances(mesh, truth, sphere_distance)
    # Chords of length ~spacing sag by spacing^2 / 8; the bound leaves room
    # for the surface samples that fall between face samples.
    assert hausdorff < 0.6 * spacing
    assert chamfer < 0.15 * spacing


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_torus_with_estimated_normals(name: str) -> None:
    pts, _ = torus_grid(0.05)
    mesh = ALGORITHMS[name](pts)  # normals estimated
    spacing = recon.mean_spacing(pts)
    t = recon.topology(mesh)
    check_manifold(mesh)
    print(f"{name}: {t}")
    assert t.boundary_loops <= 2
    if t.boundary_loops == 0:
        assert t.euler == 0
    assert mesh.volume() > 0
    rng = np.random.default_rng(1)
    u, v = rng.uniform(0, 2 * np.pi, (2, 2000))
    truth = np.stack(
        [(BIG + SMALL * np.cos(v)) * np.cos(u), (BIG + SMALL * np.cos(v)) * np.sin(u),
         SMALL * np.sin(v)], axis=1)  # fmt: skip
    hausdorff, chamfer = distances(mesh, truth, torus_distance)
    assert hausdorff < 0.75 * spacing
    assert chamfer < 0.15 * spacing


def test_random_sphere_ball_pivoting_radius_schedule() -> None:
    """Uniformly random samples have gaps far above the mean spacing: one
    small ball leaves many holes, each larger ball of the schedule closes
    more, and the default schedule (1, 2, 4 spacings) closes the sphere."""
    rng = np.random.default_rng(5)
    pts = rng.normal(size=(20000, 3))
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    s = recon.mean_spacing(pts)
    holes = [
        recon.holes(recon.ball_pivoting(pts, radii=[f * s for f in factors], normals=pts))
        for factors in ([1.25], [1.25, 2.5])
    ]
    mesh = recon.ball_pivoting(pts, normals=pts)
    t = recon.topology(mesh)
    print(f"holes: one radius {holes[0]}, two radii {holes[1]}, default schedule {t}")
    assert holes[0] > holes[1] > 0
    check_manifold(mesh)
    assert t.vertices == 20000
    assert t.boundary_loops <= 3
    if t.boundary_loops == 0:
        assert t.euler == 2
    truth = rng.normal(size=(1000, 3))
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    hausdorff, chamfer = distances(mesh, truth, sphere_distance)
    # Triangles reach a circumradius of a few spacings here, and the
    # surface-to-mesh distance is bounded through face samples only.
    assert hausdorff < 2.5 * s
    assert chamfer < 0.3 * s


def test_default_radii_follow_spacing() -> None:
    pts = fibonacci_sphere(500)
    s = recon.mean_spacing(pts)
    assert recon.default_radii(pts) == pytest.approx([s, 2 * s, 4 * s])
    # Spacing of a Fibonacci sphere: about sqrt(4 pi / n).
    assert 0.7 * np.sqrt(4 * np.pi / 500) < s < 1.3 * np.sqrt(4 * np.pi / 500)


def test_estimate_and_orient_normals() -> None:
    pts, exact = torus_grid(0.05)
    n = recon.estimate_normals(pts, k=10)
    assert n.shape == pts.shape
    assert n.dtype == np.float64
    assert np.allclose(np.linalg.norm(n, axis=1), 1)
    assert (np.einsum("ij,ij->i", n, exact) > 0.9).all()
    flips = np.where(np.random.default_rng(2).uniform(size=len(pts)) < 0.5, -1.0, 1.0)
    fixed = recon.orient_normals(pts, 3 * exact * flips[:, None])
    assert np.allclose(fixed, exact)


def test_deterministic() -> None:
    pts, nrm = torus_grid(0.05)
    a = recon.ball_pivoting(pts, normals=nrm)
    b = recon.ball_pivoting(pts.copy(), normals=nrm.copy())
    assert np.array_equal(a.faces, b.faces)


def test_point_cloud_object_is_accepted() -> None:
    pts = fibonacci_sphere(800)
    cloud = pointcloud.PointCloud(pts, pts * 2)
    mesh = recon.ipd(cloud)
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1)  # the cloud's, normalised
    assert recon.holes(mesh) == 0


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_bad_input(name: str) -> None:
    f = ALGORITHMS[name]
    with pytest.raises(GeomError, match="empty") as info:
        f(np.zeros((0, 3)))
    assert isinstance(info.value, LichtspielError)
    bad = fibonacci_sphere(50)
    bad[7, 1] = np.nan
    with pytest.raises(GeomError, match="point 7"):
        f(bad)
    bad[7, 1] = np.inf
    with pytest.raises(GeomError, match="point 7"):
        f(bad)
    with pytest.raises(GeomError, match=r"\(N, 3\)"):
        f(np.zeros((10, 2)))
    pts = fibonacci_sphere(50)
    with pytest.raises(GeomError, match="one normal per point"):
        f(pts, normals=pts[:10])
    zero = pts.copy()
    zero[3] = 0
    with pytest.raises(GeomError, match="normal 3"):
        f(pts, normals=zero)
    # Documented results: no faces for clouds without three distinct,
    # non-collinear points.
    assert f(np.ones((20, 3))).n_faces == 0
    assert f(np.array([[0.0, 0, 0], [1, 0, 0]])).n_faces == 0
    line = np.stack([np.arange(30.0), np.zeros(30), np.zeros(30)], axis=1)
    assert f(line).n_faces == 0
    # Duplicates: every point twice still gives a closed sphere over one
    # copy of each.
    pts = fibonacci_sphere(400)
    twice = np.concatenate([pts, pts])
    mesh = f(twice, normals=twice)
    check_manifold(mesh)
    assert recon.holes(mesh) == 0


def test_bad_radii() -> None:
    pts = fibonacci_sphere(50)
    for radii in ([-1.0], [0.0], [float("nan")], [float("inf")], []):
        with pytest.raises(GeomError, match=r"radius|radii"):
            recon.ball_pivoting(pts, radii=radii)
    with pytest.raises(GeomError, match="radius"):
        recon.pivoting_circles(pts, radius=-2.0)
    with pytest.raises(GeomError, match="k must be"):
        recon.estimate_normals(pts, k=1)
    with pytest.raises(GeomError, match="distinct"):
        recon.mean_spacing(np.ones((5, 3)))


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_planar_cloud_is_one_disc(name: str) -> None:
    rng = np.random.default_rng(4)
    g = np.stack(np.meshgrid(np.arange(25.0), np.arange(25.0)), -1).reshape(-1, 2)
    g += rng.uniform(-0.2, 0.2, g.shape)
    pts = np.concatenate([g, np.zeros((len(g), 1))], axis=1)
    mesh = ALGORITHMS[name](pts)
    t = recon.topology(mesh)
    check_manifold(mesh)
    assert t.faces > 0.9 * 2 * 24 * 24
    assert t.boundary_loops <= 3


REAL = sorted(DATA.glob("*")) if DATA.is_dir() else []


@pytest.mark.skipif(not REAL, reason=f"no point clouds in {DATA}")
@pytest.mark.parametrize("path", REAL, ids=[p.name for p in REAL])
@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_real_clouds(path: Path, name: str) -> None:
    cloud = pointcloud.read(path)
    assert len(cloud) > 100
    mesh = ALGORITHMS[name](cloud)
    check_manifold(mesh)
    t = recon.topology(mesh)
    print(f"{path.name} {name}: {len(cloud)} points, {t}")
    assert t.faces > len(cloud)
    assert t.vertices > 0.97 * len(cloud)


# --- readers ----------------------------------------------------------------

PTS = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, -2.0], [3.25, 1.0, 1e-3]])
NRM = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def _ply_header(fmt: str, normals: bool, faces: int = 0) -> bytes:
    props = "".join(f"property float {c}\n" for c in "xyz")
    if normals:
        props += "".join(f"property float n{c}\n" for c in "xyz")
    face = f"element face {faces}\nproperty list uchar int vertex_indices\n" if faces else ""
    return (f"ply\nformat {fmt} 1.0\ncomment made by a test\nelement vertex 3\n{props}"
            f"{face}end_header\n").encode()  # fmt: skip


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_read_ply(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / "c.ply"
    data = np.concatenate([PTS, NRM], axis=1)
    if fmt == "ascii":
        body = "".join(" ".join(map(str, r)) + "\n" for r in data).encode() + b"3 0 1 2\n"
    else:
        order = "<" if fmt == "binary_little_endian" else ">"
        body = data.astype(order + "f4").tobytes() + struct.pack(order + "B3i", 3, 0, 1, 2)
    path.write_bytes(_ply_header(fmt, True, faces=1) + body)
    assert pointcloud.detect(path) == "ply"
    c = pointcloud.read(path)
    assert np.allclose(c.points, PTS, atol=1e-6)
    assert c.normals is not None
    assert np.allclose(c.normals, NRM)


def test_read_pcd_ascii_and_binary(tmp_path: Path) -> None:
    head = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb\n"
            "SIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n")  # fmt: skip
    a = tmp_path / "a.pcd"
    a.write_text(head + "DATA ascii\n" + "".join(f"{x} {y} {z} 7\n" for x, y, z in PTS))
    b = tmp_path / "b.pcd"
    rows = np.zeros(3, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgb", "<u4")])
    rows["x"], rows["y"], rows["z"] = PTS.T
    b.write_bytes((head + "DATA binary\n").encode() + rows.tobytes())
    for p in (a, b):
        assert pointcloud.detect(p) == "pcd"
        c = pointcloud.read(p)
        assert np.allclose(c.points, PTS, atol=1e-6)
        assert c.normals is None
    c = tmp_path / "c.pcd"
    c.write_text(head + "DATA binary_compressed\n")
    with pytest.raises(GeomError, match="binary_compressed"):
        pointcloud.read(c)


def test_read_off_obj_xyz(tmp_path: Path) -> None:
    off = tmp_path / "a.off"
    off.write_text("OFF\n# comment\n3 1 0\n" + "".join(f"{x} {y} {z}\n" for x, y, z in PTS)
                   + "3 0 1 2\n")  # fmt: skip
    noff = tmp_path / "b.off"
    noff.write_text("NOFF\n3 0 0\n" + "".join(" ".join(map(str, r)) + "\n"
                                              for r in np.concatenate([PTS, NRM], 1)))  # fmt: skip
    obj = tmp_path / "c.obj"
    obj.write_text("# obj\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in PTS)
                   + "".join(f"vn {x} {y} {z}\n" for x, y, z in NRM) + "f 1 2 3\n")  # fmt: skip
    xyz = tmp_path / "d.xyz"
    xyz.write_text("# x y z\n" + "".join(f"{x} {y} {z}\n" for x, y, z in PTS))
    pwn = tmp_path / "e.pwn"
    pwn.write_text("".join(" ".join(map(str, r)) + "\n" for r in np.concatenate([PTS, NRM], 1)))
    for path, fmt, has_normals in [(off, "off", False), (noff, "off", True), (obj, "obj", True),
                                   (xyz, "xyz", False), (pwn, "pwn", True)]:  # fmt: skip
        assert pointcloud.detect(path) == fmt
        c = pointcloud.read(path)
        assert np.allclose(c.points, PTS)
        assert (c.normals is not None) == has_normals
        if c.normals is not None:
            assert np.allclose(c.normals, NRM)
    bad = tmp_path / "bad.xyz"
    bad.write_text("1 2 3\n4 5 x\n")
    with pytest.raises(GeomError, match=r"bad.xyz:2"):
        pointcloud.read(bad)
    with pytest.raises(GeomError, match="unknown point-cloud format"):
        pointcloud.read(xyz, format="las")


def test_finite_drops_missing_points() -> None:
    pts = PTS.copy()
    pts[1, 0] = np.nan
    c = pointcloud.PointCloud(pts, NRM).finite()
    assert len(c) == 2
    assert c.normals is not None
    assert len(c.normals) == 2


@pytest.mark.slow
def test_large_sphere_closes() -> None:
    pts = fibonacci_sphere(300_000)
    mesh = recon.ball_pivoting(pts, normals=pts)
    t = recon.topology(mesh)
    assert (t.boundary_loops, t.non_manifold_edges, t.euler) == (0, 0, 2)
