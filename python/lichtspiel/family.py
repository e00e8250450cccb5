"""Particle families (the Gadget particle types), apart from the snapshot
model so that what needs only the families (the scene builder's star look)
imports neither astropy nor the snapshot readers."""

from __future__ import annotations

import enum

import numpy as np

__all__ = ["Family"]


class Family(enum.IntEnum):
    """Particle family; the value is the Gadget particle type (PartType0..5).

    Gadget gives the types no fixed meaning, but its example setups and most
    codes use them this way: 0 gas, 1 dark halo, 2 disk, 3 bulge, 4 (newly
    formed) stars, 5 black holes.
    """

    GAS = 0
    HALO = 1
    DISK = 2
    BULGE = 3
    STARS = 4
    BLACK_HOLE = 5

    @classmethod
    def parse(cls, value: str | int) -> Family:
        """The family named by ``value``: a type number or a name such as
        ``"disk"``, ``"bh"``, ``"black hole"``, ``"dm"``, ``"star"``."""
        if isinstance(value, (int, np.integer)):
            return cls(int(value))
        key = value.strip().lower().replace("_", " ").replace("-", " ")
        if key.isdigit():
            return cls(int(key))
        try:
            return _FAMILY_NAMES[key]
        except KeyError:
            raise ValueError(f"unknown particle family {value!r}") from None


_FAMILY_NAMES = {
    "gas": Family.GAS,
    "halo": Family.HALO,
    "dm": Family.HALO,
    "dark matter": Family.HALO,
    "disk": Family.DISK,
    "disc": Family.DISK,
    "bulge": Family.BULGE,
    "stars": Family.STARS,
    "star": Family.STARS,
    "black hole": Family.BLACK_HOLE,
    "blackhole": Family.BLACK_HOLE,
    "bh": Family.BLACK_HOLE,
}
