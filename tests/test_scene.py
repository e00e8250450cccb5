"""The scene builder: binary instances, cameras, the star look, frame RIB."""

from __future__ import annotations

import numpy as np
import pytest

from lichtspiel import _core, render, ri, rib
from lichtspiel.scene import (
    Camera,
    Follow,
    FrameWriter,
    Keyframes,
    Orbit,
    RenderSettings,
    SceneError,
    StarLook,
    Stars,
)
from lichtspiel.scene.binary import Floats, Num, RequestTemplate
from lichtspiel.snapshots.model import Family

# --- binary instances ------------------------------------------------------------


def _parsed(data: bytes):
    reqs, errors = _core.parse_bytes(data)
    assert errors == []
    return [(n, [np.asarray(a).tolist() for a in args], p) for n, args, p in reqs]


def test_template_reads_back_as_the_ri_calls(tmp_path):
    rng = np.random.default_rng(3)
    p = rng.normal(size=(5, 3)).astype(np.float32)
    s = rng.uniform(0.1, 1, 5).astype(np.float32)
    c = rng.uniform(size=(5, 3)).astype(np.float32)
    t = RequestTemplate(
        [
            ("AttributeBegin", ()),
            ("Translate", (Num("x"), Num("y"), Num("z"))),
            ("Scale", (Num("s"), Num("s"), Num("s"))),
            ("Color", (Floats("c", 3),)),
            ("ObjectInstance", (300,)),
            ("Opacity", ([0.5, 0.5, 0.5],)),
            ("ShadingRate", (2.0,)),
            ("AttributeEnd", ()),
        ]
    )
    ours = t.encode(5, x=p[:, 0], y=p[:, 1], z=p[:, 2], s=s, c=c)
    path = tmp_path / "w.rib"
    with ri.Ri().begin(path, binary=True) as r:
        for i in range(5):
            r.AttributeBegin()
            r.Translate(*map(float, p[i]))
            r.Scale(*[float(s[i])] * 3)
            r.Color(c[i])
            r.ObjectInstance(300)
            r.Opacity([0.5, 0.5, 0.5])
            r.ShadingRate(2)
            r.AttributeEnd()
    assert _parsed(ours) == _parsed(path.read_bytes())
    # The steady-state record is byte for byte what the Rust writer writes,
    # up to the request codes it picks.
    assert len(ours) - len(t.prefix) == 5 * t.record_size


def test_template_written_in_chunks_is_the_encoded_block(monkeypatch):
    import io

    from lichtspiel.scene import binary

    monkeypatch.setattr(binary, "WRITE_CHUNK", 7)
    rng = np.random.default_rng(4)
    n = 40
    x, c = rng.normal(size=n).astype(np.float32), rng.uniform(size=(n, 3)).astype(np.float32)
    t = RequestTemplate([("Translate", (Num("x"), Num("y"), 0.0)), ("Color", (Floats("c", 3),))])
    f = io.BytesIO()
    # Per-record arrays are cut into chunks; a single number is for all.
    size = t.write(f, n, x=x, y=2.5, c=c)
    assert f.getvalue() == t.encode(n, x=x, y=2.5, c=c)
    assert size == len(f.getvalue())


def test_template_rejects_non_finite_and_missing_values():
    t = RequestTemplate([("Translate", (Num("x"), 0.0, 0.0))])
    with pytest.raises(ValueError, match="finite"):
        t.encode(2, x=np.array([1.0, np.nan]))
    with pytest.raises(TypeError, match="missing"):
        t.encode(2)


# --- cameras -------------------------------------------------------------------------


def test_camera_matrix_is_a_mirrored_rotation_and_projects_the_centre():
    cam = Camera(position=(3, -20, 7), look_at=(1, 2, 0), up=(0, 0, 1), fov=30)
    m = cam.world_to_camera()
    rot = m[:3, :3]
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(-1.0)
    xy, z = cam.project([cam.look_at, cam.position + np.array([0, 0, 0.0])], (200, 100))
    np.testing.assert_allclose(xy[0], [100, 50])
    assert z[0] == pytest.approx(np.linalg.norm(np.subtract(cam.look_at, cam.position)))
    # Up in the world is up in the picture (smaller raster y).
    up_xy, _ = cam.project([np.add(cam.look_at, [0, 0, 1])], (200, 100))
    assert up_xy[0, 1] < 50


def test_bad_cameras_name_the_problem():
    with pytest.raises(SceneError, match="same point"):
        Camera(position=(0, 0, 0), look_at=(0, 0, 0))
    with pytest.raises(SceneError, match="parallel"):
        Camera(position=(0, 0, 5), look_at=(0, 0, 0), up=(0, 0, 1))
    with pytest.raises(SceneError, match="fov"):
        Camera(fov=0)


def test_orbit_keeps_its_distance_and_turns():
    o = Orbit(centre=(1, 2, 3), distance=10, elevation=30, turns=0.5)
    a, b = o.camera(0.0), o.camera(1.0)
    for c in (a, b):
        assert np.linalg.norm(np.subtract(c.position, (1, 2, 3))) == pytest.approx(10)
    # Half a turn: opposite sides in the orbit plane, same height.
    assert a.position[2] == pytest.approx(b.position[2])
    assert a.position[0] - 1 == pytest.approx(-(b.position[0] - 1))
    zoom = Orbit(distance=100, end_distance=50)
    assert np.linalg.norm(zoom.camera(1.0).position) == pytest.approx(50)


def test_orbit_without_a_centre_circles_the_centre_of_mass():
    o = Orbit(centre=None, distance=10)
    o.prepare([_State([[100, 0, 0], [102, 2, 0]], {"masses": np.array([1.0, 3.0])})])
    np.testing.assert_allclose(o.camera(0.3).look_at, [101.5, 1.5, 0])


def test_keyframes_pass_through_their_keys_smoothly():
    views = [
        Camera(position=(0, -10, 0)),
        Camera(position=(10, -10, 5)),
        Camera(position=(0, -20, 10), fov=20),
    ]
    k = Keyframes(times=[0, 0.4, 1], views=views)
    for t, v in zip([0, 0.4, 1], views, strict=True):
        np.testing.assert_allclose(k.camera(t).position, v.position, atol=1e-12)
    assert k.camera(0.7).fov == pytest.approx(40 + (20 - 40) * 0.5)
    # C1: the velocity just before and after a key matches.
    e = 1e-6
    v1 = (np.subtract(k.camera(0.4).position, k.camera(0.4 - e).position)) / e
    v2 = (np.subtract(k.camera(0.4 + e).position, k.camera(0.4).position)) / e
    np.testing.assert_allclose(v1, v2, rtol=1e-3, atol=1e-3)
    with pytest.raises(SceneError, match="increase"):
        Keyframes(times=[0, 0], views=views[:2])


class _State:
    def __init__(self, pos, attrs):
        self.ids = np.arange(len(pos), dtype=np.uint64)
        self.positions = np.asarray(pos, float)
        self.weights = np.ones(len(pos))
        self.attributes = attrs


def test_follow_tracks_one_galaxy_and_names_a_missing_column():
    s0 = _State([[0, 0, 0], [10, 0, 0]], {"Galaxy": np.array([0, 1])})
    s1 = _State([[0, 5, 0], [10, 9, 0]], {"Galaxy": np.array([0, 1])})
    f = Follow(offset=(0, -30, 0), up=(0, 0, 1), galaxy=1)
    f.prepare([s0, s1])
    np.testing.assert_allclose(f.camera(0.0).look_at, [10, 0, 0])
    np.testing.assert_allclose(f.camera(1.0).look_at, [10, 9, 0])
    with pytest.raises(SceneError, match="no column 'Galaxy'"):
        Follow(galaxy=0).prepare([_State([[0, 0, 0]], {})])


# --- the look --------------------------------------------------------------------


def _attrs(n, **extra):
    fam = np.full(n, int(Family.DISK), np.uint8)
    return {"family": fam, "masses": np.linspace(1, 2, n), **extra}


def test_look_colours_by_family_and_hides_black_holes():
    n = 6
    attrs = _attrs(n)
    attrs["family"][1] = Family.BULGE
    attrs["family"][5] = Family.BLACK_HOLE
    pos = np.arange(3 * n, dtype=float).reshape(n, 3)
    stars = StarLook().stars(np.arange(n, dtype=np.uint64), pos, np.ones(n), attrs)
    assert len(stars) == 5
    assert 5 not in stars.ids
    assert len(stars.black_holes) == 0
    assert not np.allclose(stars.colors[0], stars.colors[1])
    drawn = StarLook(draw_black_holes=True).stars(
        np.arange(n, dtype=np.uint64), pos, np.ones(n), attrs
    )
    np.testing.assert_allclose(drawn.black_holes, pos[5:])


def test_look_sizes_by_mass_and_fades_with_weight():
    n = 5
    attrs = _attrs(n)
    look = StarLook(size_by="mass").fit(attrs)
    w = np.array([1, 1, 1, 1, 0.25])
    st = look.stars(np.arange(n, dtype=np.uint64), np.zeros((n, 3)), w, attrs)
    assert (np.diff(st.radii[:4]) > 0).all()
    assert st.radii[0] == pytest.approx(look.radius / look.size_spread, rel=0.1)


def test_unknown_column_is_named_with_the_ones_there_are():
    attrs = _attrs(3, Temperature=np.ones(3))
    look = StarLook(color_by="Metallicity")
    with pytest.raises(SceneError, match=r"unknown column 'Metallicity' \(have: .*Temperature"):
        look.stars(np.arange(3, dtype=np.uint64), np.zeros((3, 3)), np.ones(3), attrs)


def test_look_rejects_bad_values():
    with pytest.raises(SceneError, match="radius"):
        StarLook(radius=-1)
    with pytest.raises(SceneError, match="families"):
        StarLook(families=["dust"])


# --- frames ------------------------------------------------------------------------


def _stars(pos, radius=0.3, color=(1.0, 0.9, 0.7)):
    pos = np.asarray(pos, float)
    n = len(pos)
    return Stars(
        positions=pos,
        radii=np.full(n, radius, np.float32),
        colors=np.tile(np.asarray(color, np.float32), (n, 1)),
        ids=np.arange(1, n + 1, dtype=np.uint64),
    )


CAM = Camera(position=(2, -30, 12), look_at=(0, 0, 0), up=(0, 0, 1), fov=35)


def _render(tmp_path, stars, look, res=(96, 80), cam=CAM):
    fw = FrameWriter(tmp_path, look, RenderSettings(resolution=res, samples=(2, 2)))
    info = fw.write(tmp_path / "f.rib", stars, cam, "f", driver="framebuffer", mode="rgba")
    result = render.render_file(tmp_path / "f.rib")
    assert result.errors == []
    return info, result.frames[0].rgba


@pytest.mark.parametrize("lod", [0.0, 100.0], ids=["spheres", "points"])
def test_bright_pixels_are_where_the_camera_projects_the_stars(tmp_path, lod):
    pos = np.array([[0, 0, 0], [6, 2, 3], [-7, -3, -2], [3, 5, -4]], float)
    look = StarLook(glow=False, lod_pixels=lod)
    info, rgba = _render(tmp_path, _stars(pos), look)
    assert (info.spheres, info.points) == ((4, 0) if lod == 0 else (0, 4))
    lum = rgba[..., :3].sum(axis=2)
    xy, _ = CAM.project(pos, (96, 80))
    hit = np.zeros_like(lum, bool)
    for x, y in xy:
        # The brightest pixel near the projection is within a pixel of it.
        ix, iy = int(x), int(y)
        win = lum[iy - 3 : iy + 4, ix - 3 : ix + 4]
        by, bx = np.unravel_index(np.argmax(win), win.shape)
        assert abs(ix - 3 + bx + 0.5 - x) <= 1.5
        assert abs(iy - 3 + by + 0.5 - y) <= 1.5
        assert win.max() > 0.2
        hit[iy - 4 : iy + 5, ix - 4 : ix + 5] = True
    # Everything away from the stars stays black.
    assert lum[~hit].max() < 0.02


def test_glow_spreads_faint_light_around_each_star(tmp_path):
    pos = np.array([[0, 0, 0]], float)
    look = StarLook(lod_pixels=0.0, glow_scale=8.0)
    _, rgba = _render(tmp_path, _stars(pos, radius=0.4), look)
    lum = rgba[..., :3].sum(axis=2)
    xy, _ = CAM.project(pos, (96, 80))
    x, y = xy[0].astype(int)
    ring = lum[y, x + 4 : x + 9]  # outside the star, inside its glow (8 r: about 12 px)
    assert (ring > 0).all()
    assert ring.max() < 0.2 * lum[y, x]
    assert lum[y, x + 16 :].max() == 0


def test_tiny_stars_shade_with_their_own_shaders(tmp_path, capfd):
    # Stars far below a pixel: the prominence's displacement has no
    # derivatives there and keeps the sphere's own normal. No shader may
    # fail on such grids (the renderer would fall back to its default
    # surface and say so on stderr).
    pos = np.array([[0, 0, 0], [6, 2, 3], [-7, -3, -2]], float)
    look = StarLook(lod_pixels=0.0)
    _, rgba = _render(tmp_path, _stars(pos, radius=0.01), look)
    err = capfd.readouterr().err
    assert "failed" not in err, err
    assert "panicked" not in err, err
    lum = rgba[..., :3].sum(axis=2)
    xy, _ = CAM.project(pos, (96, 80))
    for x, y in xy.astype(int):
        # Each star's glow (25 r: about a pixel) still lights its pixel.
        assert lum[y - 1 : y + 2, x - 1 : x + 2].max() > 0


def test_stars_outside_the_view_are_left_out(tmp_path):
    pos = np.array([[0, 0, 0], [0, -60, 12], [500, 0, 0]], float)  # centre, behind, far aside
    fw = FrameWriter(tmp_path, StarLook(), RenderSettings(resolution=(64, 64)))
    info = fw.write(tmp_path / "f.rib", _stars(pos, radius=0.05), CAM, "f.png")
    assert (info.spheres + info.points, info.culled) == (1, 2)


def test_camera_inside_a_star_is_an_error(tmp_path):
    fw = FrameWriter(tmp_path, StarLook(), RenderSettings(resolution=(32, 32)))
    inside = _stars([[2, -30, 12.1]], radius=0.5)
    with pytest.raises(SceneError, match=r"inside star 1 at \(2, -30, 12.1\)"):
        fw.write(tmp_path / "f.rib", inside, CAM, "f.png")
    assert not (tmp_path / "f.rib").exists()


def test_portable_rib_uses_standard_requests_only(tmp_path):
    pos = np.random.default_rng(1).normal(0, 3, (50, 3))
    fw = FrameWriter(
        tmp_path,
        StarLook(lod_pixels=2.0, draw_black_holes=True),
        RenderSettings(resolution=(64, 64)),
        portable=True,
    )
    st = _stars(pos, radius=0.05)
    radii = np.where(np.arange(50) % 2 == 0, 0.05, 1.0).astype(np.float32)
    st = Stars(
        st.positions,
        radii,
        st.colors,
        st.ids,
        black_holes=np.zeros((1, 3)),
        black_hole_radii=np.ones(1, np.float32) * 0.1,
    )
    info = fw.write(tmp_path / "frame_00001.rib", st, CAM, "frame_00001.tif", driver="file")
    assert info.points > 0
    assert info.spheres > 0
    reqs, errors = rib.parse(tmp_path / "frame_00001.rib")
    assert errors == []
    names = {r[0] for r in reqs}
    assert {"ReadArchive", "WorldBegin", "ObjectInstance", "Points", "Surface"} <= names
    assert not names & {"ArchiveBegin", "IfBegin", "Resource", "Procedural"}
    head, herrors = rib.parse(tmp_path / "look.rib")
    assert herrors == []
    assert ("ReadArchive", ["look.rib"], {}) in [(n, a, p) for n, a, p in reqs]
    assert [r[0] for r in head].count("ObjectBegin") == 3
