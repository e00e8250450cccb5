"""The one in-memory form every snapshot reader returns.

A `Snapshot` holds numpy arrays wrapped as astropy quantities (no copy: the
arrays are the quantities' buffers), particles ordered by family as Gadget
orders them (gas, halo, disk, bulge, stars, black holes).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import astropy.units as u  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt

from lichtspiel.errors import SnapshotError
from lichtspiel.family import Family

__all__ = ["GADGET_UNITS", "Family", "Snapshot", "UnitSystem"]


@dataclass(frozen=True)
class UnitSystem:
    """Code units of a snapshot: length, mass and velocity; time follows.

    Gadget-like codes store velocities in ``velocity`` and times in
    ``length / velocity``, so velocity times time is a length in code units
    (what cubic Hermite interpolation needs).
    """

    length: Any
    mass: Any
    velocity: Any

    @property
    def time(self) -> Any:
        """The unit of time, ``length / velocity`` (0.978 Gyr for Gadget)."""
        return (self.length / self.velocity).decompose()

    @classmethod
    def from_cgs(cls, length_cm: float, mass_g: float, velocity_cm_s: float) -> UnitSystem:
        """Units given as Gadget's ``UnitLength_in_cm``, ``UnitMass_in_g`` and
        ``UnitVelocity_in_cm_per_s``."""
        return cls(
            _named(length_cm * u.cm, (u.kpc, u.Mpc, u.pc, u.cm)),
            _named(mass_g * u.g, (u.Unit(1e10 * u.Msun), u.Msun, u.g)),
            _named(velocity_cm_s * u.cm / u.s, (u.km / u.s, u.cm / u.s)),
        )


def _named(q: Any, names: tuple[Any, ...]) -> Any:
    """A named unit equal to ``q`` to 1e-9 (what our own files store), else
    ``q`` as a scaled unit: Gadget's 1.989e43 g is not astropy's 1e10 Msun."""
    for unit in names:
        if abs(float(q.to_value(unit)) - 1) < 1e-9:
            return unit
    return u.Unit(q)


#: Gadget's default code units (kpc, 1e10 solar masses, km/s), also used
#: by the built-in simulator. No factor of h is applied: for cosmological
#: runs lengths are then comoving kpc/h as the file stores them.
GADGET_UNITS = UnitSystem(u.kpc, u.Unit(1e10 * u.Msun), u.km / u.s)

FloatArray = npt.NDArray[np.floating[Any]]


@dataclass(frozen=True, eq=False)
class Snapshot:
    """Particles of one simulation output.

    Attributes
    ----------
    positions
        ``(N, 3)`` quantity, length.
    velocities
        ``(N, 3)`` quantity, velocity; ``None`` where the file has none.
    masses
        ``(N,)`` quantity, mass; ``None`` where the file has none.
    ids
        ``(N,)`` unsigned integer IDs, unique within the snapshot; readers
        number particles 0..N-1 when the file stores none (``meta["ids"]``
        is then ``"generated"``).
    family
        ``(N,)`` uint8 `Family` values.
    time
        Scalar quantity (the scale factor, dimensionless, for comoving
        cosmological runs: see ``cosmological``).
    units
        The file's code units (what the quantities are expressed in).
    box_size
        ``(3,)`` length quantity, or ``None``.
    periodic
        Whether positions wrap around ``box_size``.
    cosmological
        Whether ``time`` is a scale factor and velocities are Gadget's
        comoving ``sqrt(a) dx/dt`` (then they are not dx/dtime).
    columns
        Further per-particle arrays by name (``InternalEnergy``,
        ``Density``, ...), quantities where the unit is known.
    source
        The file (or files, joined by ``", "``) it was read from.
    meta
        Header values as read, for provenance.
    """

    positions: Any
    velocities: Any | None
    masses: Any | None
    ids: npt.NDArray[np.unsignedinteger[Any]]
    family: npt.NDArray[np.uint8]
    time: Any
    units: UnitSystem = GADGET_UNITS
    box_size: Any | None = None
    periodic: bool = False
    cosmological: bool = False
    columns: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<memory>"
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.ids)
        # Invariants are checked where a snapshot is made, so every consumer
        # (interpolation, scene builder) can rely on aligned arrays.
        if np.shape(self.positions) != (n, 3):
            raise ValueError(f"positions have shape {np.shape(self.positions)}, expected ({n}, 3)")
        if self.velocities is not None and np.shape(self.velocities) != (n, 3):
            raise ValueError(
                f"velocities have shape {np.shape(self.velocities)}, expected ({n}, 3)"
            )
        if self.masses is not None and np.shape(self.masses) != (n,):
            raise ValueError(f"masses have shape {np.shape(self.masses)}, expected ({n},)")
        if np.shape(self.family) != (n,):
            raise ValueError(f"family has shape {np.shape(self.family)}, expected ({n},)")
        for name, col in self.columns.items():
            if len(col) != n:
                raise ValueError(f"column {name!r} has {len(col)} rows, expected {n}")

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def counts(self) -> tuple[int, int, int, int, int, int]:
        """Number of particles of each family (Gadget's ``Npart``)."""
        c = np.bincount(self.family, minlength=6)
        return (int(c[0]), int(c[1]), int(c[2]), int(c[3]), int(c[4]), int(c[5]))

    def column(self, name: str) -> Any:
        """A per-particle column by name: ``positions``, ``velocities``,
        ``masses``, ``ids``, ``family`` or one of ``columns``.

        Raises `SnapshotError` naming the columns there are when ``name`` is
        not one of them (or the file had no such data).
        """
        base = {
            "positions": self.positions,
            "velocities": self.velocities,
            "masses": self.masses,
            "ids": self.ids,
            "family": self.family,
        }
        value = base.get(name, self.columns.get(name))
        if value is None:
            have = [k for k, v in base.items() if v is not None] + list(self.columns)
            raise SnapshotError(
                self.source, f"column {name!r}", "one of " + ", ".join(have), "no such column"
            )
        return value

    def select(self, mask: npt.NDArray[np.bool_] | Family) -> Snapshot:
        """The particles where ``mask`` is true (or of one family)."""
        if isinstance(mask, Family):
            mask = self.family == mask
        return Snapshot(
            positions=self.positions[mask],
            velocities=None if self.velocities is None else self.velocities[mask],
            masses=None if self.masses is None else self.masses[mask],
            ids=self.ids[mask],
            family=self.family[mask],
            time=self.time,
            units=self.units,
            box_size=self.box_size,
            periodic=self.periodic,
            cosmological=self.cosmological,
            columns={k: v[mask] for k, v in self.columns.items()},
            source=self.source,
            meta=self.meta,
        )
