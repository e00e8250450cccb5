"""The merger: galaxy cores on an orbit, stars as test particles, friction.

Each galaxy's core is one massive particle carrying the galaxy's rigid
potential (`Galaxy`). Cores attract each other through a symmetric pair
potential, ``W = (M_i Phi_j(r) + M_j Phi_i(r)) / 2``, so their orbit has a
conserved energy; Chandrasekhar dynamical friction (each core moving
through the other's bulge and halo) then drains that energy and the cores
merge. Stars feel every core's potential but act on nothing. Everything is
integrated with one fixed-step leapfrog (kick-drift-kick), vectorized over
the stars with numpy; runs are deterministic for a given seed.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import astropy.units as u  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt

from lichtspiel.sim.galaxy import G, Galaxy
from lichtspiel.snapshots.hdf5 import write_hdf5
from lichtspiel.snapshots.model import GADGET_UNITS, Family, Snapshot

__all__ = ["MergerConfig", "MergerRun", "default_galaxies", "simulate"]

Array = npt.NDArray[np.float64]


def default_galaxies() -> tuple[Galaxy, Galaxy]:
    """Two equal Milky-Way-like discs, one nearly prograde and one inclined
    (7000 stars each: 5600 disc, 1400 bulge)."""
    return (Galaxy(inclination=20.0, node=0.0), Galaxy(inclination=70.0, node=40.0))


@dataclass(frozen=True)
class MergerConfig:
    """A merger run. Lengths in kpc, times in Gadget time units
    (kpc/(km/s) = 0.978 Gyr).

    Attributes
    ----------
    galaxies
        Two or more galaxies. With two and no explicit positions, they are
        put on a Keplerian orbit (point masses of the galaxies' total masses)
        of ``eccentricity`` and ``pericentre``, ``separation`` apart,
        approaching, in the x-y plane, centre of mass at rest at the origin.
        With more, every galaxy needs ``position`` and ``velocity``.
    eccentricity
        1 for a parabolic orbit (the default), below 1 for a bound one.
    t_end
        Duration. The default covers the first passage, the tidal tails and
        the final merger.
    dt
        Largest step; the step used divides each snapshot interval evenly.
    n_snapshots
        Snapshots written, including t = 0: 251 gives 250 intervals, i.e.
        2500 frames at 10 frames per interval, 100 s of movie at 25 fps.
    friction
        Chandrasekhar dynamical friction on the cores (off: the orbit
        conserves energy, which the tests check).
    coulomb_log
        ln(Lambda) in Chandrasekhar's formula.
    core_softening, star_softening
        Softening lengths (kpc) of the core-core and core-star forces.
    seed
        Seed of the star positions; a run is a pure function of its config.
    """

    galaxies: tuple[Galaxy, ...] = field(default_factory=default_galaxies)
    eccentricity: float = 1.0
    pericentre: float = 6.0
    separation: float = 80.0
    t_end: float = 2.2
    dt: float = 5e-4
    n_snapshots: int = 251
    friction: bool = True
    coulomb_log: float = 0.2
    core_softening: float = 1.0
    star_softening: float = 0.1
    seed: int = 5

    def __post_init__(self) -> None:
        if len(self.galaxies) < 2:
            raise ValueError("a merger needs at least two galaxies")
        if self.n_snapshots < 2 or self.t_end <= 0 or self.dt <= 0:
            raise ValueError("n_snapshots >= 2, t_end > 0 and dt > 0 are required")
        if len(self.galaxies) > 2 and any(
            g.position is None or g.velocity is None for g in self.galaxies
        ):
            raise ValueError("with more than two galaxies every one needs position and velocity")

    @property
    def steps_per_snapshot(self) -> int:
        """Leapfrog steps between snapshots."""
        return max(1, math.ceil(self.t_end / self.dt / (self.n_snapshots - 1)))

    @property
    def step(self) -> float:
        """The step actually used (at most ``dt``)."""
        return self.t_end / (self.steps_per_snapshot * (self.n_snapshots - 1))


def _two_body_orbit(cfg: MergerConfig) -> tuple[Array, Array]:
    """Core positions and velocities of a Kepler orbit for two galaxies."""
    g1, g2 = cfg.galaxies
    m = g1.mass + g2.mass
    e, q, r = cfg.eccentricity, cfg.pericentre, cfg.separation
    if not 0 <= e <= 1 or q <= 0 or r < q:
        raise ValueError("need 0 <= eccentricity <= 1 and separation >= pericentre > 0")
    p = q * (1 + e)  # semi-latus rectum
    if e < 1 and r > p / (1 - e):
        raise ValueError(f"a bound orbit with pericentre {q} never reaches separation {r}")
    cos_f = np.clip((p / r - 1) / e, -1, 1) if e > 0 else 1.0
    f = -np.arccos(cos_f)  # before pericentre: approaching
    gm = G * m
    rel_x = r * np.array([np.cos(f), np.sin(f), 0.0])
    # Velocity on a conic in polar form: radial and tangential components.
    vr = np.sqrt(gm / p) * e * np.sin(f)
    vt = np.sqrt(gm / p) * (1 + e * np.cos(f))
    rel_v = vr * np.array([np.cos(f), np.sin(f), 0]) + vt * np.array([-np.sin(f), np.cos(f), 0])
    x = np.array([g2.mass / m * rel_x, -g1.mass / m * rel_x])
    v = np.array([g2.mass / m * rel_v, -g1.mass / m * rel_v])
    return x, v


def _core_accel(gal: Sequence[Galaxy], x: Array, cfg: MergerConfig) -> Array:
    """Accelerations of the cores from the pair potentials."""
    eps = cfg.core_softening
    a = np.zeros_like(x)
    for i in range(len(gal)):
        for j in range(i + 1, len(gal)):
            d = x[i] - x[j]
            r2 = np.array(d @ d)
            gi = float(gal[i].accel_factor(r2, eps))
            gj = float(gal[j].accel_factor(r2, eps))
            # -dW/dx_i with W = (M_i Phi_j + M_j Phi_i) / 2: equal and opposite.
            f = 0.5 * (gal[i].mass * gj + gal[j].mass * gi)
            a[i] -= f / gal[i].mass * d
            a[j] += f / gal[j].mass * d
    return a


def _drag_rate(sat: Galaxy, host: Galaxy, r: float, speed: float, cfg: MergerConfig) -> float:
    """Chandrasekhar's drag on ``sat`` moving at ``speed`` through ``host`` at
    distance ``r``, as a rate ``gamma`` (acceleration ``-gamma * dv``):
    ``4 pi G^2 M rho lnL [erf(X) - 2X/sqrt(pi) exp(-X^2)] / |dv|^3``, with the
    host's local dispersion sigma = v_c / sqrt(2) and X = |dv| / (sqrt(2) sigma)."""
    eps = cfg.core_softening
    rho = float(host.density(r, eps))
    sigma = float(host.circular_speed(max(r, eps), eps)) / math.sqrt(2)
    x = speed / (math.sqrt(2) * sigma)
    if x < 1e-4:  # the bracket goes as 4 X^3 / (3 sqrt(pi)): keep the ratio finite
        bracket_over_v3 = 4 / (3 * math.sqrt(math.pi)) / (math.sqrt(2) * sigma) ** 3
    else:
        bracket_over_v3 = (math.erf(x) - 2 * x / math.sqrt(math.pi) * math.exp(-x * x)) / speed**3
    return 4 * math.pi * G * G * sat.mass * rho * cfg.coulomb_log * bracket_over_v3


def _apply_friction(gal: Sequence[Galaxy], x: Array, v: Array, h: float, cfg: MergerConfig) -> None:
    """Dynamical friction over a time ``h``, in place on ``v``.

    Each core is dragged by the other's bulge and halo, and the host takes
    the reaction (momentum is conserved). The drag decays the pair's
    relative velocity by ``exp(-gamma' h)``, solved exactly rather than
    stepped: deep in the merged centre the drag time is far shorter than the
    step, where an explicit kick would overshoot and blow up.
    """
    for i in range(len(gal)):
        for j in range(i + 1, len(gal)):
            d, dv = x[i] - x[j], v[i] - v[j]
            r, speed = float(np.sqrt(d @ d)), float(np.sqrt(dv @ dv))
            mi, mj = gal[i].mass, gal[j].mass
            # i through j's spheroids and j through i's; each reaction adds
            # the mass ratio, so the relative velocity decays at rate_ij.
            rate = (
                _drag_rate(gal[i], gal[j], r, speed, cfg) * (mi + mj) / mj
                + _drag_rate(gal[j], gal[i], r, speed, cfg) * (mi + mj) / mi
            )
            change = dv * math.expm1(-rate * h)
            v[i] += mj / (mi + mj) * change
            v[j] -= mi / (mi + mj) * change


def _star_accel(gal: Sequence[Galaxy], cores: Array, xs: Array, eps: float) -> Array:
    a = np.zeros_like(xs)
    for k, g in enumerate(gal):
        d = xs - cores[k]
        r2 = np.einsum("ij,ij->i", d, d)
        a -= g.accel_factor(r2, eps)[:, None] * d
    return a


def core_energy(gal: Sequence[Galaxy], x: Array, v: Array, eps: float) -> float:
    """Kinetic plus pair-potential energy of the cores (1e10 Msun (km/s)^2)."""
    e = sum(0.5 * g.mass * float(v[i] @ v[i]) for i, g in enumerate(gal))
    for i in range(len(gal)):
        for j in range(i + 1, len(gal)):
            r = float(np.linalg.norm(x[i] - x[j]))
            e += 0.5 * (
                gal[i].mass * float(gal[j].potential(r, eps))
                + gal[j].mass * float(gal[i].potential(r, eps))
            )
    return e


@dataclass(frozen=True)
class MergerRun:
    """The result of `simulate`: every snapshot, stacked.

    Attributes
    ----------
    config
        The configuration that produced the run.
    times
        ``(S,)`` snapshot times (Gadget time units).
    positions, velocities
        ``(S, N, 3)`` float32 star and black-hole positions (kpc) and
        velocities (km/s); black holes ride with their cores.
    ids, family, masses, galaxy
        ``(N,)`` IDs (1..N), `Family` codes (disk, bulge, black hole),
        masses (component mass / star count; the black hole's own mass) and
        the index of the galaxy each particle belongs to.
    core_positions, core_velocities
        ``(S, G, 3)`` core trajectories at the snapshots (float64).
    energy, energy_times
        Core-orbit energy after every step, and the step times.
    """

    config: MergerConfig
    times: Array
    positions: npt.NDArray[np.float32]
    velocities: npt.NDArray[np.float32]
    ids: npt.NDArray[np.uint64]
    family: npt.NDArray[np.uint8]
    masses: Array
    galaxy: npt.NDArray[np.int32]
    core_positions: Array
    core_velocities: Array
    energy: Array
    energy_times: Array

    @property
    def energy_error(self) -> float:
        """Largest drift of the core-orbit energy, ``max |E(t) - E(0)|``,
        relative to ``max K(t)``, the cores' largest kinetic energy (the
        orbit's energy scale: a parabolic orbit has E = 0)."""
        return float(np.max(np.abs(self.energy - self.energy[0])) / self.kinetic_max)

    @property
    def kinetic_max(self) -> float:
        """Largest kinetic energy of the cores at a snapshot."""
        m = np.array([g.mass for g in self.config.galaxies])
        k = 0.5 * np.einsum("g,sgi,sgi->s", m, self.core_velocities, self.core_velocities)
        return float(k.max())

    def snapshot(self, i: int) -> Snapshot:
        """Snapshot ``i`` as a `Snapshot` (no copy of the arrays)."""
        un = GADGET_UNITS
        return Snapshot(
            positions=u.Quantity(self.positions[i], un.length, copy=False),
            velocities=u.Quantity(self.velocities[i], un.velocity, copy=False),
            masses=u.Quantity(self.masses, un.mass, copy=False),
            ids=self.ids,
            family=self.family,
            time=u.Quantity(float(self.times[i]), un.time),
            units=un,
            columns={"Galaxy": self.galaxy},
            source=f"<merger snapshot {i}>",
            meta={"format": "sim", "seed": self.config.seed, "time_from_file": True},
        )

    def snapshots(self) -> list[Snapshot]:
        """Every snapshot, in time order."""
        return [self.snapshot(i) for i in range(len(self.times))]

    def write(self, directory: str | os.PathLike[str], prefix: str = "snap_") -> list[Path]:
        """Writes every snapshot as ``prefix000.hdf5 ...`` (HDF5, Gadget layout)."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        width = max(3, len(str(len(self.times) - 1)))
        return [
            write_hdf5(out / f"{prefix}{i:0{width}d}.hdf5", self.snapshot(i))
            for i in range(len(self.times))
        ]


def simulate(config: MergerConfig | None = None) -> MergerRun:
    """Runs the merger; see `MergerConfig` for what is simulated.

    Examples
    --------
    >>> from lichtspiel.sim import Galaxy, MergerConfig, simulate
    >>> small = (Galaxy(n_disc=40, n_bulge=10), Galaxy(n_disc=40, n_bulge=10, inclination=60))
    >>> run = simulate(MergerConfig(galaxies=small, t_end=0.2, n_snapshots=5))
    >>> run.positions.shape
    (5, 102, 3)
    """
    cfg = config or MergerConfig()
    gal = cfg.galaxies
    rng = np.random.default_rng(cfg.seed)
    if len(gal) == 2 and (gal[0].position is None or gal[1].position is None):
        xc, vc = _two_body_orbit(cfg)
    else:
        xc = np.array([g.position for g in gal], dtype=np.float64)
        vc = np.array([g.velocity for g in gal], dtype=np.float64)
    eps_s = cfg.star_softening
    pos_parts, vel_parts, fam_parts, mass_parts, gal_parts = [], [], [], [], []
    for k, g in enumerate(gal):
        s = g.stars(rng, eps_s)
        pos_parts += [s.disc_pos + xc[k], s.bulge_pos + xc[k]]
        vel_parts += [s.disc_vel + vc[k], s.bulge_vel + vc[k]]
        fam_parts += [
            np.full(g.n_disc, Family.DISK, np.uint8),
            np.full(g.n_bulge, Family.BULGE, np.uint8),
        ]
        mass_parts += [
            np.full(g.n_disc, g.disc_mass / max(g.n_disc, 1)),
            np.full(g.n_bulge, g.bulge_mass / max(g.n_bulge, 1)),
        ]
        gal_parts += [np.full(g.n_disc + g.n_bulge, k, np.int32)]
    xs = np.concatenate(pos_parts) if pos_parts else np.zeros((0, 3))
    vs = np.concatenate(vel_parts) if vel_parts else np.zeros((0, 3))
    n_stars, n_gal = len(xs), len(gal)
    family = np.concatenate([*fam_parts, np.full(n_gal, Family.BLACK_HOLE, np.uint8)])
    masses = np.concatenate([*mass_parts, np.array([g.bh_mass for g in gal])])
    galaxy = np.concatenate([*gal_parts, np.arange(n_gal, dtype=np.int32)])
    n = n_stars + n_gal

    steps, dt = cfg.steps_per_snapshot, cfg.step
    n_snap = cfg.n_snapshots
    times = np.arange(n_snap, dtype=np.float64) * (steps * dt)
    out_pos = np.empty((n_snap, n, 3), np.float32)
    out_vel = np.empty((n_snap, n, 3), np.float32)
    core_x = np.empty((n_snap, n_gal, 3))
    core_v = np.empty((n_snap, n_gal, 3))
    energy = np.empty(steps * (n_snap - 1) + 1)

    def record(i: int) -> None:
        out_pos[i, :n_stars], out_vel[i, :n_stars] = xs, vs
        out_pos[i, n_stars:], out_vel[i, n_stars:] = xc, vc
        core_x[i], core_v[i] = xc, vc

    record(0)
    energy[0] = core_energy(gal, xc, vc, cfg.core_softening)
    ac = _core_accel(gal, xc, cfg)
    as_ = _star_accel(gal, xc, xs, eps_s)
    half = 0.5 * dt
    for k in range(1, len(energy)):
        # Friction is split off the conservative kicks (half a step on each
        # side), so with friction off the scheme is the plain symplectic KDK.
        if cfg.friction:
            _apply_friction(gal, xc, vc, half, cfg)
        vc += half * ac
        vs += half * as_
        xc += dt * vc
        xs += dt * vs
        ac = _core_accel(gal, xc, cfg)
        as_ = _star_accel(gal, xc, xs, eps_s)
        vc += half * ac
        vs += half * as_
        if cfg.friction:
            _apply_friction(gal, xc, vc, half, cfg)
        energy[k] = core_energy(gal, xc, vc, cfg.core_softening)
        if k % steps == 0:
            record(k // steps)
    return MergerRun(
        config=cfg,
        times=times,
        positions=out_pos,
        velocities=out_vel,
        ids=np.arange(1, n + 1, dtype=np.uint64),
        family=family,
        masses=masses,
        galaxy=galaxy,
        core_positions=core_x,
        core_velocities=core_v,
        energy=energy,
        energy_times=np.arange(len(energy), dtype=np.float64) * dt,
    )
