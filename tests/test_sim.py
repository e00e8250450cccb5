"""The built-in merger: conservation, merging, equilibrium, determinism, output."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lichtspiel.sim import G, Galaxy, MergerConfig, core_energy, simulate
from lichtspiel.sim.merger import _two_body_orbit
from lichtspiel.snapshots import Family, load_run


def cores_only(cfg: MergerConfig) -> MergerConfig:
    return replace(cfg, galaxies=tuple(replace(g, n_disc=0, n_bulge=0) for g in cfg.galaxies))


def small(cfg: MergerConfig | None = None, **kw) -> MergerConfig:
    cfg = cfg or MergerConfig()
    gal = tuple(replace(g, n_disc=200, n_bulge=50) for g in cfg.galaxies)
    return replace(cfg, galaxies=gal, **kw)


def test_default_run_is_the_movie_sized_one():
    cfg = MergerConfig()
    assert sum(g.n_disc + g.n_bulge for g in cfg.galaxies) == 14000
    assert len(cfg.galaxies) == 2
    # 250 intervals x 10 interpolated frames = 2500 frames = 100 s at 25 fps.
    assert (cfg.n_snapshots - 1) * 10 == 100 * 25
    assert cfg.step <= cfg.dt
    assert cfg.steps_per_snapshot * (cfg.n_snapshots - 1) * cfg.step == pytest.approx(cfg.t_end)


@pytest.mark.parametrize("eccentricity", [1.0, 0.9])
def test_kepler_initial_orbit(eccentricity):
    cfg = MergerConfig(eccentricity=eccentricity)
    x, v = _two_body_orbit(cfg)
    m1, m2 = (g.mass for g in cfg.galaxies)
    rel_x, rel_v = x[0] - x[1], v[0] - v[1]
    gm = G * (m1 + m2)
    assert np.linalg.norm(rel_x) == pytest.approx(cfg.separation)
    energy = 0.5 * rel_v @ rel_v - gm / np.linalg.norm(rel_x)
    a_inv = (1 - eccentricity) / cfg.pericentre
    assert energy == pytest.approx(-gm * a_inv / 2, abs=1e-9 * gm / cfg.separation)
    h = np.linalg.norm(np.cross(rel_x, rel_v))
    assert h == pytest.approx(np.sqrt(gm * cfg.pericentre * (1 + eccentricity)))
    assert rel_x @ rel_v < 0  # approaching
    np.testing.assert_allclose(m1 * x[0] + m2 * x[1], 0, atol=1e-9)
    np.testing.assert_allclose(m1 * v[0] + m2 * v[1], 0, atol=1e-9)


@pytest.mark.parametrize("eccentricity", [1.0, 0.9])
def test_core_orbit_energy_is_conserved_without_friction(eccentricity):
    run = simulate(cores_only(MergerConfig(friction=False, eccentricity=eccentricity)))
    assert run.energy_error < 1e-4
    if eccentricity < 1:  # bound: the energy itself is a fine scale too
        drift = np.abs(run.energy - run.energy[0]).max()
        assert drift / abs(run.energy[0]) < 1e-4
    # The check is not vacuous: a 10x coarser step drifts visibly more.
    coarse = simulate(
        cores_only(
            MergerConfig(friction=False, eccentricity=eccentricity, dt=10 * MergerConfig().dt)
        )
    )
    assert coarse.energy_error > 10 * run.energy_error


def test_energy_record_matches_the_cores():
    run = simulate(cores_only(MergerConfig(friction=False, t_end=0.2, n_snapshots=5)))
    k = run.config.steps_per_snapshot
    for i in range(5):
        e = core_energy(
            run.config.galaxies,
            run.core_positions[i],
            run.core_velocities[i],
            run.config.core_softening,
        )
        assert run.energy[i * k] == pytest.approx(e, rel=1e-12)


def test_friction_merges_the_cores_after_a_second_passage():
    run = simulate(cores_only(MergerConfig()))
    sep = np.linalg.norm(run.core_positions[:, 0] - run.core_positions[:, 1], axis=1)
    minima = [i for i in range(1, len(sep) - 1) if sep[i] < sep[i - 1] and sep[i] <= sep[i + 1]]
    # A first passage that does not capture, a wide swing out, then the merger.
    assert 5 < sep[minima[0]] < 20
    assert sep[minima[0] :].max() > 50
    assert sep[-1] < 0.5
    assert sep[-30:].max() < 1.0
    # Friction takes the reaction into the partner: the centre of mass stays put.
    m = np.array([g.mass for g in run.config.galaxies])
    com = np.einsum("g,sgi->si", m, run.core_positions) / m.sum()
    np.testing.assert_allclose(com, 0, atol=1e-8)
    free = simulate(cores_only(MergerConfig(friction=False)))
    free_sep = np.linalg.norm(free.core_positions[:, 0] - free.core_positions[:, 1], axis=1)
    assert free_sep[-1] > 100  # without friction they fly apart again


def test_isolated_discs_stay_in_equilibrium():
    far = (
        replace(Galaxy(n_disc=400, n_bulge=100), position=(-5000.0, 0, 0), velocity=(0, 0, 0)),
        replace(
            Galaxy(n_disc=400, n_bulge=100, inclination=50),
            position=(5000.0, 0, 0),
            velocity=(0, 0, 0),
        ),
    )
    run = simulate(MergerConfig(galaxies=far, t_end=0.3, n_snapshots=4, friction=False))
    fam = run.family
    for i, c in ((0, -5000.0), (1, 5000.0)):
        stars = (run.galaxy == i) & (fam != Family.BLACK_HOLE)
        r0 = np.linalg.norm(run.positions[0, stars] - [c, 0, 0], axis=1)
        r1 = np.linalg.norm(run.positions[-1, stars] - run.core_positions[-1, i], axis=1)
        # Circular orbits keep their radius (0.3 time units: several inner orbits).
        np.testing.assert_allclose(r1, r0, rtol=0.03, atol=0.02)
        disc = stars & (fam == Family.DISK)
        spin = run.config.galaxies[i].spin
        height = (run.positions[-1, disc] - run.core_positions[-1, i]) @ spin
        assert np.abs(height).max() < 1.0  # the disc stays thin


def test_deterministic_for_a_seed():
    a = simulate(small(t_end=0.1, n_snapshots=3))
    b = simulate(small(t_end=0.1, n_snapshots=3))
    c = simulate(small(t_end=0.1, n_snapshots=3, seed=6))
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.velocities, b.velocities)
    assert not np.array_equal(a.positions, c.positions)


def test_snapshots_written_as_gadget_hdf5_read_back(tmp_path):
    run = simulate(small(t_end=0.2, n_snapshots=6))
    files = run.write(tmp_path)
    assert [f.name for f in files] == [f"snap_{i:03d}.hdf5" for i in range(6)]
    back = load_run(tmp_path)
    assert [s.time.value for s in back] == pytest.approx(run.times.tolist())
    n = 2 * 250 + 2
    for i, s in enumerate(back):
        assert s.counts == (0, 0, 400, 100, 0, 2)
        assert s.meta["layout"] == "gadget"
        assert s.meta["units"] == "file"
        o = np.argsort(run.family, kind="stable")  # Gadget files group by type
        assert np.array_equal(s.ids, run.ids[o])
        assert np.array_equal(s.positions.value, run.positions[i][o])
        assert np.array_equal(s.velocities.value, run.velocities[i][o])
        np.testing.assert_allclose(s.masses.value, run.masses[o])
        bh = s.family == Family.BLACK_HOLE
        np.testing.assert_allclose(s.positions.value[bh], run.core_positions[i], rtol=1e-6)
        assert len(s) == n
    total = back[0].masses.value[back[0].family == Family.DISK].sum()
    assert total == pytest.approx(2 * run.config.galaxies[0].disc_mass)


def test_three_galaxies_need_explicit_orbits():
    g = Galaxy(n_disc=50, n_bulge=10)
    with pytest.raises(ValueError, match="position and velocity"):
        MergerConfig(galaxies=(g, g, g))
    three = tuple(
        replace(g, position=p, velocity=v)
        for p, v in (
            ((-60.0, 0, 0), (0, 80.0, 0)),
            ((60.0, 0, 0), (0, -80.0, 0)),
            ((0, 80.0, 0), (0, 0, 0)),
        )
    )
    run = simulate(MergerConfig(galaxies=three, t_end=0.3, n_snapshots=4))
    assert run.positions.shape == (4, 3 * 60 + 3, 3)
    m = np.array([x.mass for x in three])
    p = np.einsum("g,sgi->si", m, run.core_velocities)
    np.testing.assert_allclose(p - p[0], 0, atol=1e-9)


@pytest.mark.slow
def test_full_default_run():
    run = simulate()
    assert run.positions.shape == (251, 14002, 3)
    sep = np.linalg.norm(run.core_positions[-1, 0] - run.core_positions[-1, 1])
    assert sep < 0.5
    # Most stars stay bound to the remnant; tidal tails carry some away.
    d = np.linalg.norm(run.positions[-1] - run.core_positions[-1, 0], axis=1)
    assert 0.8 < np.mean(d < 30) < 1.0
