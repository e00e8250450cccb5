"""Smooth motion between snapshots: per-particle interpolation matched by ID.

Simulations write a snapshot every few frames; rendering each frame from
the nearest snapshot makes slow stars jump (the seed's complaint). Here each
particle follows a cubic Hermite curve between the two snapshots around the
frame time, matched by ID (particles may be reordered between outputs):

- with velocities, the curve's end tangents are the stored velocities
  (which must be in position units per time unit: `Motion.from_snapshots`
  converts them with astropy; for Gadget units, km/s times kpc/(km/s) is
  kpc, so the factor is 1);
- without, tangents are Catmull-Rom's, from the neighbouring snapshots
  (non-uniform times: ``(p[k+1] - p[k-1]) / (t[k+1] - t[k-1])``).

Both are exact at the snapshots and C1 across them. Particles present in
only one of the two snapshots move along their tangent and fade (a weight
from 1 to 0 or 0 to 1, smoothstep in time). In periodic boxes the curve
takes the short way across the boundary and the result is wrapped back
into the box for the particles that crossed it.

Examples
--------
>>> import numpy as np
>>> from lichtspiel.motion import Motion
>>> m = Motion([0.0, 1.0], [np.zeros((1, 3)), np.ones((1, 3))], [np.array([7]), np.array([7])],
...            velocities=[np.zeros((1, 3)), np.zeros((1, 3))])
>>> f = m.at(0.5)
>>> f.ids.tolist(), f.positions.tolist(), f.weights.tolist()
([7], [[0.5, 0.5, 0.5]], [1.0])
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from lichtspiel.snapshots.model import Snapshot

__all__ = ["FrameState", "Motion", "hermite"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class FrameState:
    """Particles at one frame time.

    Attributes
    ----------
    time
        The frame time.
    ids
        ``(M,)`` IDs, sorted: every particle present in either snapshot
        around ``time`` (at a snapshot time exactly: that snapshot's).
    positions, velocities
        ``(M, 3)`` interpolated positions and their time derivative.
    weights
        ``(M,)`` fade weights in [0, 1]: 1 for particles in both snapshots.
    attributes
        Per-particle arrays carried along (family, mass, ...), taken from
        the earlier snapshot where the particle is in it.
    """

    time: float
    ids: npt.NDArray[np.uint64]
    positions: Array
    velocities: Array
    weights: Array
    attributes: Mapping[str, npt.NDArray[Any]]


def hermite(p0: Array, m0: Array, p1: Array, m1: Array, h: float, s: float) -> Array:
    """Cubic Hermite curve at ``s`` in [0, 1] between ``p0`` and ``p1`` with
    tangents ``m0``, ``m1`` (per unit time) over an interval of length ``h``."""
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * p0
        + (s3 - 2 * s2 + s) * h * m0
        + (3 * s2 - 2 * s3) * p1
        + (s3 - s2) * h * m1
    )


def _hermite_rate(p0: Array, m0: Array, p1: Array, m1: Array, h: float, s: float) -> Array:
    """Time derivative of `hermite`."""
    s2 = s * s
    return (6 * s2 - 6 * s) * (p0 - p1) / h + (3 * s2 - 4 * s + 1) * m0 + (3 * s2 - 2 * s) * m1


def _take(a: npt.NDArray[Any], rows: npt.NDArray[np.intp]) -> npt.NDArray[Any]:
    """``a[rows]``, or zeros when ``a`` is empty (a snapshot with no
    particles: every row is then masked out by the caller)."""
    if len(a):
        return a[rows]
    return np.zeros((len(rows), *a.shape[1:]), a.dtype)


def _smoothstep(s: float) -> float:
    return s * s * (3 - 2 * s)


@dataclass(frozen=True)
class _Segment:
    """Everything needed to evaluate frames between snapshots k and k+1."""

    k: int
    ids: npt.NDArray[np.uint64]
    p0: Array
    m0: Array
    p1: Array
    m1: Array
    only0: npt.NDArray[np.bool_]  # leaving after snapshot k
    only1: npt.NDArray[np.bool_]  # arriving at snapshot k+1
    crossed: npt.NDArray[np.bool_]  # took a periodic image
    attributes: dict[str, npt.NDArray[Any]]


class Motion:
    """Interpolates particle positions between snapshots.

    Parameters
    ----------
    times
        ``(S,)`` strictly increasing snapshot times.
    positions
        One ``(N_s, 3)`` array per snapshot.
    ids
        One ``(N_s,)`` array of unique integer IDs per snapshot.
    velocities
        One ``(N_s, 3)`` array per snapshot, in position units per unit of
        ``times``; ``None`` for Catmull-Rom tangents.
    box_size
        ``(3,)`` periodic box (positions in ``[0, box)``), or ``None``.
    attributes
        Optional per-snapshot dicts of per-particle arrays to carry along.
    """

    def __init__(
        self,
        times: Sequence[float] | Array,
        positions: Sequence[Array],
        ids: Sequence[npt.NDArray[np.integer[Any]]],
        velocities: Sequence[Array] | None = None,
        box_size: Sequence[float] | Array | None = None,
        attributes: Sequence[Mapping[str, npt.NDArray[Any]]] | None = None,
    ) -> None:
        self.times = np.asarray(times, dtype=np.float64)
        n = len(self.times)
        if n < 1 or len(positions) != n or len(ids) != n:
            raise ValueError("times, positions and ids need one entry per snapshot")
        if n > 1 and not (np.diff(self.times) > 0).all():
            raise ValueError("snapshot times must be strictly increasing")
        if velocities is not None and len(velocities) != n:
            raise ValueError("velocities need one entry per snapshot")
        self._pos = [np.asarray(p) for p in positions]
        self._vel = None if velocities is None else [np.asarray(v) for v in velocities]
        self._attrs = (
            [dict(a) for a in attributes] if attributes is not None else [{} for _ in range(n)]
        )
        self.box = None if box_size is None else np.asarray(box_size, dtype=np.float64)
        # Each snapshot's IDs sorted once, with the permutation back to rows;
        # ID matching is then a binary search per particle.
        self._sorted: list[npt.NDArray[np.uint64]] = []
        self._order: list[npt.NDArray[np.intp]] = []
        for s, raw in enumerate(ids):
            sid: npt.NDArray[np.uint64] = np.asarray(raw).astype(np.uint64, copy=False)
            if len(sid) != len(self._pos[s]):
                raise ValueError(f"snapshot {s}: {len(sid)} IDs for {len(self._pos[s])} positions")
            order = np.argsort(sid, kind="stable")
            si = sid[order]
            if len(si) > 1 and not (np.diff(si) > 0).all():
                raise ValueError(f"snapshot {s}: IDs are not unique")
            self._sorted.append(si)
            self._order.append(order)
        self._cache: _Segment | None = None

    @classmethod
    def from_snapshots(
        cls,
        snaps: Sequence[Snapshot],
        use_velocities: bool | None = None,
        attributes: Sequence[Mapping[str, npt.NDArray[Any]]] | None = None,
    ) -> Motion:
        """A `Motion` over snapshots (sorted by time), in the first one's units.

        Velocities are converted to length per unit of the snapshots' time
        with astropy, so Hermite tangents match the positions. They are not
        used (Catmull-Rom instead) for cosmological snapshots, where Gadget
        stores ``sqrt(a) dx/dt`` but the time is the scale factor ``a``;
        ``use_velocities`` overrides that choice. The per-particle arrays
        carried along are each snapshot's family and masses, or
        ``attributes`` (one dict per snapshot) when given.
        """
        if not snaps:
            raise ValueError("no snapshots")
        first = snaps[0]
        length = first.units.length
        tunit = first.time.unit
        have_vel = all(s.velocities is not None for s in snaps)
        if use_velocities is None:
            use_velocities = have_vel and not any(s.cosmological for s in snaps)
        if use_velocities and not have_vel:
            raise ValueError("use_velocities: some snapshots have no velocities")
        vel = (
            [s.velocities.to_value(length / tunit) for s in snaps if s.velocities is not None]
            if use_velocities
            else None
        )
        attrs = (
            list(attributes)
            if attributes is not None
            else [
                {"family": s.family, **({"masses": s.masses.value} if s.masses is not None else {})}
                for s in snaps
            ]
        )
        box = None
        if first.periodic and first.box_size is not None:
            box = first.box_size.to_value(length)
        return cls(
            [float(s.time.to_value(tunit)) for s in snaps],
            [s.positions.to_value(length) for s in snaps],
            [s.ids for s in snaps],
            velocities=vel,
            box_size=box,
            attributes=attrs,
        )

    def frame_times(self, n_frames: int) -> Array:
        """``n_frames`` evenly spaced times from the first to the last snapshot."""
        return np.linspace(self.times[0], self.times[-1], n_frames)

    def _lookup(
        self, s: int, ids: npt.NDArray[np.uint64]
    ) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.bool_]]:
        """Rows of ``ids`` in snapshot ``s`` and whether each is there."""
        si = self._sorted[s]
        j = np.searchsorted(si, ids)
        jc = np.minimum(j, max(len(si) - 1, 0))
        found = (j < len(si)) & (si[jc] == ids) if len(si) else np.zeros(len(ids), bool)
        return self._order[s][jc] if len(si) else jc, found

    def _unwrap(self, ref: Array, p: Array) -> Array:
        """The image of ``p`` nearest to ``ref`` (periodic boxes only)."""
        if self.box is None:
            return p
        d = p - ref
        return ref + d - self.box * np.round(d / self.box)

    def _segment(self, k: int) -> _Segment:
        if self._cache is not None and self._cache.k == k:
            return self._cache
        t = self.times
        union = np.union1d(self._sorted[k], self._sorted[k + 1])
        r0, in0 = self._lookup(k, union)
        r1, in1 = self._lookup(k + 1, union)
        h = t[k + 1] - t[k]
        p0 = np.where(in0[:, None], _take(self._pos[k], r0), _take(self._pos[k + 1], r1)).astype(
            np.float64
        )
        p1_raw = np.where(in1[:, None], _take(self._pos[k + 1], r1), p0).astype(np.float64)
        p1 = self._unwrap(p0, p1_raw)
        crossed = (p1 != p1_raw).any(axis=1) if self.box is not None else np.zeros(len(p0), bool)
        chord = (p1 - p0) / h
        if self._vel is not None:
            m0 = np.where(in0[:, None], _take(self._vel[k], r0), _take(self._vel[k + 1], r1))
            m1 = np.where(in1[:, None], _take(self._vel[k + 1], r1), m0).astype(np.float64)
            m0 = m0.astype(np.float64)
        else:
            m0, m1 = self._catmull_rom(k, union, p0, p1, in0, in1, chord)
        # Particles in one snapshot only: a straight line along their tangent
        # from the snapshot they are in (Hermite with matching end points).
        leave = in0 & ~in1
        arrive = in1 & ~in0
        p1 = np.where(leave[:, None], p0 + h * m0, p1)
        m1 = np.where(leave[:, None], m0, m1)
        p0 = np.where(arrive[:, None], p1 - h * m1, p0)
        m0 = np.where(arrive[:, None], m1, m0)
        attrs: dict[str, npt.NDArray[Any]] = {}
        for name in self._attrs[k].keys() & self._attrs[k + 1].keys():
            a0, a1 = self._attrs[k][name], self._attrs[k + 1][name]
            attrs[name] = np.where(
                in0.reshape((-1,) + (1,) * (a0.ndim - 1)), _take(a0, r0), _take(a1, r1)
            )
        seg = _Segment(k, union, p0, m0, p1, m1, leave, arrive, crossed, attrs)
        self._cache = seg
        return seg

    def _catmull_rom(
        self,
        k: int,
        union: npt.NDArray[np.uint64],
        p0: Array,
        p1: Array,
        in0: npt.NDArray[np.bool_],
        in1: npt.NDArray[np.bool_],
        chord: Array,
    ) -> tuple[Array, Array]:
        """Tangents at snapshots k and k+1 from their neighbours; one-sided
        (the chord) where a neighbour is missing, so knots shared by two
        segments get the same tangent from both."""
        t = self.times
        m0 = chord.copy()
        m1 = chord.copy()
        if k > 0:
            rp, inp = self._lookup(k - 1, union)
            ok = inp & in0 & in1
            pp = self._unwrap(p0, _take(self._pos[k - 1], rp).astype(np.float64))
            m0[ok] = (p1[ok] - pp[ok]) / (t[k + 1] - t[k - 1])
            # Leaving particles continue along their last chord.
            lv = inp & in0 & ~in1
            m0[lv] = (p0[lv] - pp[lv]) / (t[k] - t[k - 1])
        else:
            m0[in0 & ~in1] = 0.0
        if k + 2 < len(t):
            rn, inn = self._lookup(k + 2, union)
            ok = inn & in0 & in1
            pn = self._unwrap(p1, _take(self._pos[k + 2], rn).astype(np.float64))
            m1[ok] = (pn[ok] - p0[ok]) / (t[k + 2] - t[k])
            ar = inn & in1 & ~in0
            m1[ar] = (pn[ar] - p1[ar]) / (t[k + 2] - t[k + 1])
        else:
            m1[in1 & ~in0] = 0.0
        # A particle in one snapshot only and no usable neighbour stays put.
        m0[in1 & ~in0] = m1[in1 & ~in0]
        m1[in0 & ~in1] = m0[in0 & ~in1]
        return m0, m1

    def at(self, time: float) -> FrameState:
        """The particles at ``time`` (between the first and last snapshot)."""
        t = self.times
        if not t[0] <= time <= t[-1]:
            raise ValueError(f"time {time} is outside the snapshots' [{t[0]}, {t[-1]}]")
        k = int(np.searchsorted(t, time, side="right")) - 1
        if t[k] == time:
            return self._knot(k)
        seg = self._segment(k)
        h = float(t[k + 1] - t[k])
        s = (time - t[k]) / h
        pos = hermite(seg.p0, seg.m0, seg.p1, seg.m1, h, s)
        vel = _hermite_rate(seg.p0, seg.m0, seg.p1, seg.m1, h, s)
        if self.box is not None and seg.crossed.any():
            c = seg.crossed
            pos[c] = np.mod(pos[c], self.box)
        w = np.ones(len(seg.ids))
        w[seg.only0] = 1 - _smoothstep(s)
        w[seg.only1] = _smoothstep(s)
        return FrameState(float(time), seg.ids, pos, vel, w, seg.attributes)

    def _knot(self, k: int) -> FrameState:
        """Snapshot ``k`` itself, sorted by ID: interpolation is exact here."""
        order = self._order[k]
        pos = self._pos[k][order].astype(np.float64)
        if self._vel is not None:
            vel = self._vel[k][order].astype(np.float64)
        elif len(self.times) > 1:
            # The Catmull-Rom tangent at this knot, as the segments use it.
            seg = self._segment(min(k, len(self.times) - 2))
            rows = np.searchsorted(seg.ids, self._sorted[k])
            vel = (seg.m0 if seg.k == k else seg.m1)[rows]
        else:
            vel = np.zeros_like(pos)
        attrs = {name: a[order] for name, a in self._attrs[k].items()}
        return FrameState(
            float(self.times[k]), self._sorted[k], pos, vel, np.ones(len(order)), attrs
        )
