"""The built-in galaxy-merger simulator, for demos, tests and users without data.

Two (or more) disc galaxies, each with a bulge and a central black hole, on
a parabolic or bound orbit; stars are test particles in the cores' softened
potentials (Toomre & Toomre 1972) and Chandrasekhar dynamical friction on
the cores makes them merge. `simulate` returns a `MergerRun`;
``run.write(directory)`` writes its snapshots as HDF5 in the Gadget layout,
which `lichtspiel.snapshots.load_run` reads back.
"""

from lichtspiel.sim.galaxy import G, Galaxy
from lichtspiel.sim.merger import MergerConfig, MergerRun, core_energy, default_galaxies, simulate

__all__ = [
    "G",
    "Galaxy",
    "MergerConfig",
    "MergerRun",
    "core_energy",
    "default_galaxies",
    "simulate",
]
