"""Interpolation between snapshots: exact at knots, C1, ID matching, fades, periodic boxes."""

from __future__ import annotations

import astropy.units as u
import numpy as np
import pytest

from lichtspiel.motion import Motion, hermite
from lichtspiel.snapshots import GADGET_UNITS, Snapshot

RNG = np.random.default_rng(1)
TIMES = np.array([0.0, 0.7, 1.1, 2.0, 3.4])  # deliberately uneven


def cubic(t):
    """A cubic trajectory per particle and its derivative (positions (N, 3))."""
    c = np.random.default_rng(2).normal(size=(4, 20, 3))
    return (c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3, c[1] + 2 * c[2] * t + 3 * c[3] * t**2)


def make(velocities: bool, permute: bool = False) -> tuple[Motion, list, list]:
    pos, vel, ids = [], [], []
    for k, t in enumerate(TIMES):
        p, v = cubic(t)
        i = np.arange(100, 120)
        if permute and k % 2:
            perm = np.random.default_rng(k).permutation(20)
            p, v, i = p[perm], v[perm], i[perm]
        pos.append(p)
        vel.append(v)
        ids.append(i)
    return Motion(TIMES, pos, ids, velocities=vel if velocities else None), pos, ids


@pytest.mark.parametrize("velocities", [True, False])
def test_exact_at_knots(velocities):
    m, pos, ids = make(velocities, permute=True)
    for k, t in enumerate(TIMES):
        f = m.at(t)
        order = np.argsort(ids[k])
        assert np.array_equal(f.ids, ids[k][order])
        assert np.array_equal(f.positions, pos[k][order])
        assert np.array_equal(f.weights, np.ones(20))


def test_hermite_reproduces_a_cubic_exactly():
    m, _, _ = make(velocities=True)
    for t in np.linspace(0, 3.4, 57):
        p, v = cubic(t)
        f = m.at(float(t))
        np.testing.assert_allclose(f.positions, p, rtol=0, atol=1e-10)
        np.testing.assert_allclose(f.velocities, v, rtol=0, atol=1e-9)


def test_hermite_formula_end_points():
    p0, m0, p1, m1 = (RNG.normal(size=(5, 3)) for _ in range(4))
    assert np.array_equal(hermite(p0, m0, p1, m1, 2.0, 0.0), p0)
    np.testing.assert_allclose(hermite(p0, m0, p1, m1, 2.0, 1.0), p1, atol=1e-15)


@pytest.mark.parametrize("velocities", [True, False])
def test_c1_across_knots(velocities):
    m, _, _ = make(velocities)
    d = 1e-6
    for t in TIMES[1:-1]:
        left, mid, right = m.at(t - d), m.at(t), m.at(t + d)
        # Continuous: both sides approach the knot.
        np.testing.assert_allclose(left.positions, mid.positions, atol=1e-4)
        np.testing.assert_allclose(right.positions, mid.positions, atol=1e-4)
        # Continuous first derivative: one-sided differences agree.
        dl = (mid.positions - left.positions) / d
        dr = (right.positions - mid.positions) / d
        np.testing.assert_allclose(dl, dr, atol=1e-3 * max(1.0, np.abs(dl).max()))
    # Not C2 in general: Catmull-Rom on a cubic has a second-derivative jump,
    # so the test above is a real check of the first derivative only.


def test_catmull_rom_reproduces_linear_motion_with_uneven_times():
    p0, v = RNG.normal(size=(7, 3)), RNG.normal(size=(7, 3))
    m = Motion(TIMES, [p0 + v * t for t in TIMES], [np.arange(7)] * len(TIMES))
    for t in np.linspace(0, 3.4, 23):
        np.testing.assert_allclose(m.at(float(t)).positions, p0 + v * t, atol=1e-12)


def test_catmull_rom_is_not_linear_interpolation():
    # On a parabola the tangents bend the curve: at mid-segment it differs
    # from the chord (and, with even spacing, matches the parabola inside).
    times = np.arange(5.0)
    pos = [np.array([[t * t, 0.0, 0.0]]) for t in times]
    m = Motion(times, pos, [np.array([1])] * 5)
    x = m.at(1.5).positions[0, 0]
    assert x == pytest.approx(2.25, abs=1e-12)
    assert abs(x - 2.5) > 0.2  # the chord would give 2.5


def test_id_reordering_gives_the_same_motion():
    a, _, _ = make(velocities=True)
    b, _, _ = make(velocities=True, permute=True)
    for t in (0.3, 0.9, 1.5, 2.9):
        fa, fb = a.at(t), b.at(t)
        assert np.array_equal(fa.ids, fb.ids)
        np.testing.assert_allclose(fa.positions, fb.positions, atol=1e-12)


def test_appearing_and_disappearing_particles_fade():
    times = [0.0, 1.0, 2.0]
    pos = [
        np.array([[0.0, 0, 0], [5.0, 0, 0]]),  # ids 1, 2
        np.array([[1.0, 0, 0], [9.0, 0, 0]]),  # ids 1, 3
        np.array([[2.0, 0, 0], [9.0, 1, 0]]),
    ]  # ids 1, 3
    ids = [np.array([1, 2]), np.array([1, 3]), np.array([1, 3])]
    vel = [
        np.array([[1.0, 0, 0], [2.0, 0, 0]]),
        np.array([[1.0, 0, 0], [0, 1.0, 0]]),
        np.array([[1.0, 0, 0], [0, 1.0, 0]]),
    ]
    m = Motion(times, pos, ids, velocities=vel)
    f = m.at(0.5)
    assert f.ids.tolist() == [1, 2, 3]
    assert f.weights.tolist() == [1.0, 0.5, 0.5]  # smoothstep(0.5) = 0.5
    # The leaving one coasts along its velocity; the arriving one comes in along its own.
    np.testing.assert_allclose(f.positions[1], [6.0, 0, 0])
    np.testing.assert_allclose(f.positions[2], [9.0, -0.5, 0])
    ws = np.array([m.at(t).weights for t in np.linspace(0.01, 0.99, 50)])
    assert (np.diff(ws[:, 1]) < 0).all()
    assert (np.diff(ws[:, 2]) > 0).all()
    assert ((ws >= 0) & (ws <= 1)).all()
    # At the knots: only the particles of that snapshot, at full weight.
    assert m.at(0.0).ids.tolist() == [1, 2]
    assert m.at(1.0).ids.tolist() == [1, 3]
    assert m.at(1.5).weights.tolist() == [1.0, 1.0]


def test_periodic_box_takes_the_short_way_across():
    box = np.array([1.0, 1.0, 1.0])
    times = [0.0, 1.0, 2.0]
    pos = [np.array([[0.95, 0.5, 0.5]]), np.array([[0.05, 0.5, 0.5]]), np.array([[0.15, 0.5, 0.5]])]
    for vel in (None, [np.array([[0.1, 0, 0]])] * 3):
        m = Motion(times, pos, [np.array([4])] * 3, velocities=vel, box_size=box)
        mid = m.at(0.5).positions[0, 0]
        assert min(mid, 1 - mid) < 0.02  # at the boundary, not near 0.5
        xs = np.array([m.at(t).positions[0, 0] for t in np.linspace(0, 2, 201)])
        assert ((xs >= 0) & (xs < 1)).all()
        step = np.diff(xs)
        step -= np.round(step)  # minimal image
        assert np.abs(step).max() < 0.002
        assert m.at(1.0).positions[0, 0] == 0.05


def test_from_snapshots_converts_velocity_units():
    # Positions in kpc, velocities in km/s, times in Myr: Hermite needs
    # velocity x time in kpc; a cubic must come back exactly.
    kms_in_kpc_per_myr = (1 * u.km / u.s).to_value(u.kpc / u.Myr)
    a, b = np.array([[1.0, 2.0, 3.0]]), np.array([[0.5, -0.2, 0.1]])  # kpc, kpc/Myr

    def snap(t):
        x = a + b * t**3 / 100
        v = 3 * b * t**2 / 100 / kms_in_kpc_per_myr
        return Snapshot(
            positions=x * u.kpc,
            velocities=v * u.km / u.s,
            masses=None,
            ids=np.array([1], np.uint64),
            family=np.array([2], np.uint8),
            time=t * u.Myr,
            units=GADGET_UNITS,
        )

    m = Motion.from_snapshots([snap(0.0), snap(10.0), snap(20.0)])
    np.testing.assert_allclose(m.at(13.0).positions, a + b * 13.0**3 / 100, rtol=1e-12)


def test_hermite_beats_linear_on_simulated_orbits():
    from lichtspiel.sim import Galaxy, MergerConfig, simulate

    gal = (Galaxy(n_disc=300, n_bulge=50), Galaxy(n_disc=300, n_bulge=50, inclination=60))
    run = simulate(MergerConfig(galaxies=gal, t_end=0.4, n_snapshots=41))
    m = Motion.from_snapshots(run.snapshots()[::2])  # every other snapshot (20 Myr apart)
    for k in range(1, 40, 6):
        truth = run.positions[k].astype(np.float64)
        f = m.at(float(run.times[k]))
        assert np.array_equal(f.ids, run.ids)
        herm = np.linalg.norm(f.positions - truth, axis=1)
        lin = np.linalg.norm(0.5 * (run.positions[k - 1] + run.positions[k + 1]) - truth, axis=1)
        # The median star is followed far better than by straight lines. (The
        # innermost bulge stars orbit in ~10 Myr, faster than any 20 Myr
        # sampling can follow, so the maximum is no measure.)
        assert np.median(herm) < 0.1 * np.median(lin)
