"""The seed's star look: palettes, star colours and sizes, shader settings.

Each star is three concentric spheres (seed ``000_*.txt``): the surface
(``star_surface``: noise through a spline over a five-colour palette, with
sunspots), a slightly larger prominence (``star_prominence`` with the
``star_prominence_disp`` displacement) and a transparent glow of 25 times
the radius (``star_glow``, shaded at a coarser rate). A star's colour comes
from its particle family, its mass or any per-particle column, through a
`Palette`; its radius likewise. Black holes are hidden, as in the seed,
unless ``draw_black_holes`` is set (then they are black spheres that hide
what is behind them).

Examples
--------
>>> sorted(PALETTES)
['ember', 'hubble', 'mono', 'seed']
>>> StarLook(palette="nope")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
lichtspiel.scene.errors.SceneError: look palette: unknown palette 'nope' (have: ember, ...)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from lichtspiel.family import Family
from lichtspiel.scene.errors import SceneError

__all__ = ["PALETTES", "Palette", "StarLook", "Stars"]

RGB = tuple[float, float, float]
Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Palette:
    """Star colours: one per particle family, and a ramp for colouring by a
    value (mass or a column; low values take the first colour).
    ``basecolor`` is the first colour of the star surface's spline (white or
    black, per the seed)."""

    families: Mapping[Family, RGB]
    ramp: Sequence[RGB]
    basecolor: RGB = (1.0, 1.0, 1.0)

    def family_colors(self, family: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
        """Colours ``(N, 3)`` of particles by family (white for families the
        palette leaves out)."""
        table = np.ones((6, 3), np.float32)
        for fam, rgb in self.families.items():
            table[int(fam)] = rgb
        return table[np.clip(np.asarray(family, np.intp), 0, 5)]

    def ramp_colors(self, t: Array) -> npt.NDArray[np.float32]:
        """Colours ``(N, 3)`` along the ramp at ``t`` in [0, 1]."""
        ramp = np.asarray(self.ramp, np.float64)
        x = np.linspace(0.0, 1.0, len(ramp))
        t = np.clip(t, 0.0, 1.0)
        return np.stack([np.interp(t, x, ramp[:, c]) for c in range(3)], axis=1).astype(np.float32)


#: The palettes by name. "seed" follows the seed paper's Figure 3 (white,
#: yellow, orange, red and blue stars); "hubble" is bluer discs and golden
#: bulges; "ember" reds and oranges on a black base; "mono" white.
PALETTES: dict[str, Palette] = {
    "seed": Palette(
        families={
            Family.DISK: (0.75, 0.85, 1.0),
            Family.BULGE: (1.0, 0.8, 0.45),
            Family.STARS: (0.6, 0.75, 1.0),
            Family.GAS: (1.0, 0.5, 0.4),
            Family.HALO: (0.7, 0.7, 0.7),
            Family.BLACK_HOLE: (0.0, 0.0, 0.0),
        },
        ramp=[
            (1.0, 0.45, 0.3),
            (1.0, 0.7, 0.35),
            (1.0, 0.95, 0.7),
            (0.95, 0.95, 1.0),
            (0.6, 0.75, 1.0),
        ],
    ),
    "hubble": Palette(
        families={
            Family.DISK: (0.55, 0.7, 1.0),
            Family.BULGE: (1.0, 0.75, 0.35),
            Family.STARS: (0.45, 0.6, 1.0),
            Family.GAS: (1.0, 0.4, 0.55),
            Family.HALO: (0.6, 0.6, 0.65),
            Family.BLACK_HOLE: (0.0, 0.0, 0.0),
        },
        ramp=[(1.0, 0.6, 0.25), (1.0, 0.85, 0.6), (0.85, 0.9, 1.0), (0.45, 0.6, 1.0)],
    ),
    "ember": Palette(
        families={
            Family.DISK: (1.0, 0.55, 0.25),
            Family.BULGE: (1.0, 0.3, 0.15),
            Family.STARS: (1.0, 0.8, 0.4),
            Family.GAS: (0.9, 0.2, 0.1),
            Family.HALO: (0.5, 0.3, 0.2),
            Family.BLACK_HOLE: (0.0, 0.0, 0.0),
        },
        ramp=[(0.6, 0.1, 0.05), (1.0, 0.35, 0.1), (1.0, 0.7, 0.3), (1.0, 0.95, 0.7)],
        basecolor=(0.0, 0.0, 0.0),
    ),
    "mono": Palette(
        families={f: (1.0, 1.0, 1.0) for f in Family}, ramp=[(0.5, 0.5, 0.5), (1.0, 1.0, 1.0)]
    ),
}

_DEFAULT_FAMILIES = ("disk", "bulge", "stars")
#: Relative sizes by family: bulge stars are older and redder, a little smaller.
_FAMILY_SIZE = {
    Family.DISK: 1.0,
    Family.BULGE: 0.8,
    Family.STARS: 1.2,
    Family.GAS: 1.0,
    Family.HALO: 0.6,
    Family.BLACK_HOLE: 1.0,
}


@dataclass(frozen=True)
class Stars:
    """What the frame writer draws: star positions ``(N, 3)``, radii ``(N,)``,
    colours ``(N, 3)`` and IDs; black holes apart (positions, radii)."""

    positions: Array
    radii: npt.NDArray[np.float32]
    colors: npt.NDArray[np.float32]
    ids: npt.NDArray[np.uint64]
    black_holes: Array = field(default_factory=lambda: np.zeros((0, 3)))
    black_hole_radii: npt.NDArray[np.float32] = field(
        default_factory=lambda: np.zeros(0, np.float32)
    )

    def __len__(self) -> int:
        return len(self.ids)


@dataclass(frozen=True)
class StarLook:
    """How stars look. Lengths are in the snapshot's length unit (kpc for
    Gadget and the built-in simulator).

    Attributes
    ----------
    palette
        A name in `PALETTES`.
    color_by, size_by
        ``"family"``, ``"mass"``, ``"constant"`` or the name of a
        per-particle column; values are mapped linearly between their 2nd
        and 98th percentiles over the run (``color_range``/``size_range``
        fix them instead).
    radius
        Star radius (for ``size_by`` by value: the radius at the middle of
        the range; the ends get ``size_spread`` times less and more).
    families
        Families drawn as stars; None: disk, bulge and new stars, or, when a
        run has none of those, every family but black holes.
    draw_black_holes
        Draw black holes as black spheres of ``black_hole_radius``.
    prominence, glow
        Draw the prominence and the glow spheres.
    prominence_scale, glow_scale
        Their radii relative to the star's (the seed: "slightly larger", 25).
    prominence_opacity
        ``Opacity`` of the fog-like prominence: below 1 the spotted surface
        shows through it.
    shading_rate, glow_shading_rate
        ``ShadingRate`` of star and prominence, and of the glow, in pixels
        per micropolygon: the glow's noise is faint and may be shaded coarsely.
    glow_sides
        ``Sides`` of the glow sphere: 2 (the seed's) composites its near and
        far halves, 1 only the near half, at about half the cost.
    lod_pixels
        Stars whose projected radius is below this many pixels are drawn as
        ``Points`` (a star point and a glow point) instead of spheres; 0 never.
    brightness
        Scales the star colours (``Cs``); the default 2 suits stars seen as
        a few pixels or less, whose light is spread by the filter.
    surface, prominence_params, displacement, glow_params
        Parameters of the shaders ``star_surface``, ``star_prominence``,
        ``star_prominence_disp`` and ``star_glow``.
    """

    palette: str = "seed"
    color_by: str = "family"
    size_by: str = "constant"
    color_range: tuple[float, float] | None = None
    size_range: tuple[float, float] | None = None
    radius: float = 0.1
    size_spread: float = 2.0
    families: Sequence[str] | None = None
    draw_black_holes: bool = False
    black_hole_radius: float = 0.15
    prominence: bool = True
    glow: bool = True
    prominence_scale: float = 1.2
    prominence_opacity: float = 0.5
    glow_scale: float = 25.0
    shading_rate: float = 1.0
    glow_shading_rate: float = 16.0
    glow_sides: int = 2
    lod_pixels: float = 0.5
    brightness: float = 2.0
    surface: Mapping[str, float] = field(
        default_factory=lambda: {
            "Ka": 1.0,
            "Kd": 0.2,
            "frequency": 4.0,
            "spotfrequency": 9.0,
            "spotthreshold": 0.62,
            "spotdarkness": 0.7,
        }
    )
    prominence_params: Mapping[str, float] = field(
        default_factory=lambda: {"intensity": 1.2, "falloff": 2.0}
    )
    displacement: Mapping[str, float] = field(
        default_factory=lambda: {"Km": 0.15, "frequency": 6.0}
    )
    glow_params: Mapping[str, float] = field(
        default_factory=lambda: {
            "octaves": 5.0,
            "lacunarity": 3.6,
            "gain": 0.5,
            "frequency": 1.0,
            "offset": 0.4,
        }
    )

    def __post_init__(self) -> None:
        if self.palette not in PALETTES:
            raise SceneError(
                f"look palette: unknown palette {self.palette!r} "
                f"(have: {', '.join(sorted(PALETTES))})"
            )
        for name in (
            "radius",
            "prominence_scale",
            "glow_scale",
            "shading_rate",
            "glow_shading_rate",
            "size_spread",
            "black_hole_radius",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and v > 0 and np.isfinite(v)):
                raise SceneError(f"look {name}: expected a positive number, found {v!r}")
        if not 0 < self.prominence_opacity <= 1:
            raise SceneError(
                "look prominence_opacity: expected a number in (0, 1], found "
                f"{self.prominence_opacity!r}"
            )
        if self.glow_sides not in (1, 2):
            raise SceneError(f"look glow_sides: expected 1 or 2, found {self.glow_sides!r}")
        if self.lod_pixels < 0:
            raise SceneError(f"look lod_pixels: expected 0 or more, found {self.lod_pixels}")
        for fam in self.families or ():
            try:
                Family.parse(fam)
            except ValueError:
                raise SceneError(
                    f"look families: unknown particle family {fam!r} (have: "
                    "gas, halo, disk, bulge, stars, black hole)"
                ) from None

    # --- per-star values ---------------------------------------------------

    def drawn_families(self, present: npt.NDArray[Any]) -> set[int]:
        """The family codes drawn as stars, given the codes present in a run."""
        if self.families is not None:
            return {int(Family.parse(f)) for f in self.families}
        fams = {int(Family.parse(f)) for f in _DEFAULT_FAMILIES}
        have = {int(f) for f in np.unique(present)}
        if fams & have:
            return fams
        return have - {int(Family.BLACK_HOLE)}

    def _values(self, by: str, attrs: Mapping[str, Any], what: str) -> Array:
        key = "masses" if by == "mass" else by
        if key not in attrs:
            cols = sorted(k for k in attrs if k not in ("family", "masses"))
            have = ", ".join(["family", "mass", "constant", *cols])
            raise SceneError(f"look {what}: unknown column {by!r} (have: {have})")
        v = np.asarray(attrs[key], np.float64)
        if v.ndim != 1:
            raise SceneError(
                f"look {what}: column {by!r} has {v.ndim} dimensions; "
                "a colour or size needs one number per particle"
            )
        return v

    def fit(self, attrs: Mapping[str, Any]) -> StarLook:
        """This look with ``color_range`` and ``size_range`` set from the
        values in ``attrs`` (one snapshot's per-particle arrays), so that
        colours and sizes do not flicker from frame to frame."""
        updates: dict[str, tuple[float, float]] = {}
        for by, rng, what in (
            (self.color_by, self.color_range, "color_by"),
            (self.size_by, self.size_range, "size_by"),
        ):
            if by in ("family", "constant") or rng is not None:
                continue
            v = self._values(by, attrs, what)
            v = v[np.isfinite(v)]
            lo, hi = np.percentile(v, [2, 98]) if len(v) else (0.0, 1.0)
            updates["color_range" if what == "color_by" else "size_range"] = (float(lo), float(hi))
        if not updates:
            return self
        from dataclasses import replace

        return replace(self, **updates)  # type: ignore[arg-type]

    def _unit(self, v: Array, rng: tuple[float, float] | None) -> Array:
        lo, hi = rng if rng is not None else (float(np.nanmin(v)), float(np.nanmax(v)))
        if hi <= lo:
            return np.full(len(v), 0.5)
        return np.asarray(np.clip((v - lo) / (hi - lo), 0.0, 1.0), np.float64)

    def stars(
        self,
        ids: npt.NDArray[np.uint64],
        positions: Array,
        weights: Array,
        attrs: Mapping[str, Any],
    ) -> Stars:
        """The stars of one frame (particles, fade weights, per-particle
        arrays including ``family``): colours, radii, and the black holes."""
        n = len(ids)
        family = np.asarray(attrs.get("family", np.full(n, int(Family.STARS))), np.intp)
        pal = PALETTES[self.palette]
        drawn = np.isin(family, sorted(self.drawn_families(family)))
        drawn &= family != int(Family.BLACK_HOLE)
        drawn &= weights > 1e-3
        if self.color_by == "family":
            col = pal.family_colors(family)
        elif self.color_by == "constant":
            col = np.tile(np.asarray(pal.ramp[-1], np.float32), (n, 1))
        else:
            col = pal.ramp_colors(
                self._unit(self._values(self.color_by, attrs, "color_by"), self.color_range)
            )
        if self.size_by == "family":
            table = np.array([_FAMILY_SIZE[Family(i)] for i in range(6)])
            scale = table[np.clip(family, 0, 5)]
        elif self.size_by == "constant":
            scale = np.ones(n)
        else:
            t = self._unit(self._values(self.size_by, attrs, "size_by"), self.size_range)
            scale = self.size_spread ** (2 * t - 1)
        # Particles fading in or out shrink and dim together.
        w = np.clip(weights, 0.0, 1.0)
        radii = (self.radius * scale * np.sqrt(w)).astype(np.float32)
        colors = (col * (self.brightness * w)[:, None]).astype(np.float32)
        bh = family == int(Family.BLACK_HOLE)
        if not self.draw_black_holes:
            bh[:] = False
        return Stars(
            positions=np.asarray(positions[drawn], np.float64),
            radii=radii[drawn],
            colors=colors[drawn],
            ids=np.asarray(ids[drawn], np.uint64),
            black_holes=np.asarray(positions[bh], np.float64),
            black_hole_radii=np.full(int(bh.sum()), self.black_hole_radius, np.float32),
        )
