"""One model galaxy: a rigid, softened, spherical potential and its stars.

Each galaxy is a central black hole (Plummer-softened point mass), a
Hernquist bulge, an exponential disc (its mass taken as spherically
distributed, which keeps the potential analytic and spherical) and a
Hernquist dark halo. Stars are test particles in these potentials, as in
Toomre & Toomre (1972): disc stars start on circular orbits in the disc
plane, bulge stars on circular orbits in random planes, so each galaxy is in
equilibrium on its own. Units are Gadget's (kpc, 1e10 Msun, km/s).

All functions take a softening ``eps``: the profile is evaluated at
``r_s = sqrt(r^2 + eps^2)``, so the softened force is exactly the gradient
of the softened potential (the leapfrog then conserves the cores' energy).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import astropy.constants as const  # type: ignore[import-untyped]
import astropy.units as u  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt

__all__ = ["G", "Galaxy", "StarSet"]

Array = npt.NDArray[np.float64]

#: Newton's constant in kpc (km/s)^2 / (1e10 Msun), about 43009.
G: float = float(const.G.to_value(u.kpc * (u.km / u.s) ** 2 / (1e10 * u.Msun)))


@dataclass(frozen=True)
class Galaxy:
    """Parameters of one galaxy (masses in 1e10 Msun, lengths in kpc).

    Attributes
    ----------
    bh_mass, bulge_mass, disc_mass, halo_mass
        Component masses.
    bulge_scale, disc_scale, halo_scale
        Hernquist scale radius of bulge and halo; exponential scale length
        of the disc.
    n_disc, n_bulge
        Number of disc and bulge stars (test particles).
    disc_extent
        Disc stars are drawn out to ``disc_extent * disc_scale``.
    inclination, node
        Orientation of the disc spin in degrees: the spin is the orbital
        plane's normal (+z) tilted by ``inclination`` about the x axis and
        then turned by ``node`` about z (Toomre & Toomre's i and omega).
    position, velocity
        Initial core position (kpc) and velocity (km/s); ``None`` lets the
        merger set up a two-galaxy orbit.
    """

    bh_mass: float = 0.004
    bulge_mass: float = 1.0
    disc_mass: float = 5.0
    halo_mass: float = 60.0
    bulge_scale: float = 0.7
    disc_scale: float = 3.0
    halo_scale: float = 20.0
    n_disc: int = 5600
    n_bulge: int = 1400
    disc_extent: float = 5.0
    inclination: float = 0.0
    node: float = 0.0
    position: tuple[float, float, float] | None = None
    velocity: tuple[float, float, float] | None = None

    @property
    def mass(self) -> float:
        """Total mass of the galaxy (what its core carries)."""
        return self.bh_mass + self.bulge_mass + self.disc_mass + self.halo_mass

    @property
    def spin(self) -> Array:
        """Unit normal of the disc plane."""
        i, w = np.radians(self.inclination), np.radians(self.node)
        return np.array([np.sin(i) * np.sin(w), -np.sin(i) * np.cos(w), np.cos(i)])

    def enclosed_mass(self, rs: Any) -> Any:
        """Mass within (softened) radius ``rs``."""
        x = rs / self.disc_scale
        return (
            self.bh_mass
            + self.bulge_mass * (rs / (rs + self.bulge_scale)) ** 2
            + self.halo_mass * (rs / (rs + self.halo_scale)) ** 2
            + self.disc_mass * (1.0 - (1.0 + x) * np.exp(-x))
        )

    def potential(self, r: Any, eps: float) -> Any:
        """Potential at distance ``r`` from the centre, in (km/s)^2."""
        rs = np.sqrt(np.square(r) + eps * eps)
        return -G * (
            self.bh_mass / rs
            + self.bulge_mass / (rs + self.bulge_scale)
            + self.halo_mass / (rs + self.halo_scale)
            + self.disc_mass * -np.expm1(-rs / self.disc_scale) / rs
        )

    def accel_factor(self, r2: Array, eps: float) -> Array:
        """``g`` with acceleration ``-g * d`` at offset ``d`` (``r2 = |d|^2``)."""
        rs2 = r2 + eps * eps
        rs = np.sqrt(rs2)
        return G * self.enclosed_mass(rs) / (rs2 * rs)  # type: ignore[no-any-return]

    def density(self, r: Any, eps: float) -> Any:
        """Density of bulge and halo (the spheroids that cause dynamical
        friction), in 1e10 Msun / kpc^3."""
        rs = np.sqrt(np.square(r) + eps * eps)
        return self.bulge_mass * self.bulge_scale / (
            2 * np.pi * rs * (rs + self.bulge_scale) ** 3
        ) + self.halo_mass * self.halo_scale / (2 * np.pi * rs * (rs + self.halo_scale) ** 3)

    def circular_speed(self, r: Any, eps: float) -> Any:
        """Speed of a circular orbit at radius ``r`` in the softened potential."""
        r = np.asarray(r, dtype=np.float64)
        return np.sqrt(self.accel_factor(r * r, eps)) * r

    def stars(self, rng: np.random.Generator, eps: float) -> StarSet:
        """Draws this galaxy's stars around the origin, at rest as a whole."""
        spin = self.spin
        # Two unit vectors spanning the disc plane.
        e1 = np.cross(spin, [0.0, 0.0, 1.0]) if abs(spin[2]) < 0.999 else np.array([1.0, 0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(spin, e1)
        # Exponential disc: radial density R exp(-R/Rd), a Gamma(2, Rd) law.
        r_max = self.disc_extent * self.disc_scale
        radius = _truncated(lambda k: rng.gamma(2.0, self.disc_scale, k), self.n_disc, 0.3, r_max)
        phi = rng.uniform(0, 2 * np.pi, self.n_disc)
        height = rng.normal(0.0, 0.02 * self.disc_scale, self.n_disc)
        radial = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
        disc_pos = radial * radius[:, None] + np.outer(height, spin)
        tangent = np.cross(spin, radial)
        disc_vel = tangent * self.circular_speed(radius, eps)[:, None]

        # Hernquist bulge by inverting M(<r)/M = r^2 / (r + a)^2.
        def hernquist(k: int) -> Array:
            q = np.sqrt(rng.uniform(0, 1, k))
            return self.bulge_scale * q / (1 - q)  # type: ignore[no-any-return]

        rb = _truncated(hernquist, self.n_bulge, 0.2, 6 * self.bulge_scale)
        rhat = _unit(rng.normal(size=(self.n_bulge, 3)))
        # A random direction perpendicular to each radius: a random orbital plane.
        t = _unit(np.cross(rhat, rng.normal(size=(self.n_bulge, 3))))
        bulge_pos = rhat * rb[:, None]
        bulge_vel = t * self.circular_speed(rb, eps)[:, None]
        return StarSet(disc_pos, disc_vel, bulge_pos, bulge_vel)


@dataclass(frozen=True)
class StarSet:
    """Initial stars of one galaxy relative to its core (kpc, km/s)."""

    disc_pos: Array
    disc_vel: Array
    bulge_pos: Array
    bulge_vel: Array


def _unit(v: Array) -> Array:
    return v / np.linalg.norm(v, axis=1, keepdims=True)  # type: ignore[no-any-return]


def _truncated(draw: Any, n: int, lo: float, hi: float) -> Array:
    """``n`` draws of ``draw(k)`` kept within ``[lo, hi]`` (redrawing the rest)."""
    out = np.empty(0)
    while len(out) < n:
        x = draw(2 * (n - len(out)) + 16)
        out = np.concatenate([out, x[(x >= lo) & (x <= hi)]])
    return out[:n]
