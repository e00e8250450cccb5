"""Binary RIB for the same few requests repeated once per particle.

A frame of a million stars is a million copies of one short request
sequence (``AttributeBegin Translate Scale Color ObjectInstance
AttributeEnd``) that differ only in their numbers. The RI API writes one
request per Python call, which costs microseconds each; here the sequence
is laid out once as a packed numpy record in the RIB binary encoding
(RISpec 3.2, Appendix C: the same bytes `lichtspiel.ri` writes with
``binary=True``), and the per-particle numbers are stored into it column by
column. RIB readers accept binary requests between ASCII ones, so the block
goes inline into an otherwise readable frame.

Examples
--------
>>> import numpy as np
>>> from lichtspiel import _core
>>> t = RequestTemplate([("Translate", (Num("x"), Num("y"), Num("z"))),
...                      ("Color", (Floats("c", 3),)), ("ObjectInstance", (1,))])
>>> data = t.encode(2, x=np.array([1.0, 2.0]), y=0.0, z=0.0, c=np.ones((2, 3)))
>>> [r[0] for r in _core.parse_bytes(data)[0]]
['Translate', 'Color', 'ObjectInstance', 'Translate', 'Color', 'ObjectInstance']
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, BinaryIO, TypeAlias

import numpy as np
import numpy.typing as npt

__all__ = ["Floats", "Num", "RequestTemplate"]


@dataclass(frozen=True)
class Num:
    """One float argument, filled per record from the array named ``name``."""

    name: str


@dataclass(frozen=True)
class Floats:
    """A float array argument of ``count`` values per record (``Color [r g b]``)."""

    name: str
    count: int


#: A request argument: per-record numbers, or a constant int, float or float list.
Arg: TypeAlias = Num | Floats | int | float | Sequence[float]


def _short_string(s: str) -> bytes:
    b = s.encode()
    if len(b) < 16:
        return bytes([0x90 + len(b)]) + b
    if len(b) < 256:
        return bytes([0xA0, len(b)]) + b
    raise ValueError(f"request name too long: {s!r}")


def _int(v: int) -> bytes:
    # Smallest width, as the Rust writer chooses (0x80 + bytes - 1).
    for n in (1, 2, 3, 4):
        if -(1 << (8 * n - 1)) <= v < (1 << (8 * n - 1)):
            return bytes([0x80 + n - 1]) + v.to_bytes(4, "big", signed=True)[4 - n :]
    raise ValueError(f"integer {v} does not fit 32 bits")


def _float_array_header(n: int) -> bytes:
    if not 0 < n < 256:
        raise ValueError(f"float array of {n} values per record is not supported")
    return bytes([0xC8, n])


#: Records encoded at a time by `RequestTemplate.write`.
WRITE_CHUNK = 1 << 16


class RequestTemplate:
    """A fixed sequence of RIB requests, encoded once per record.

    Parameters
    ----------
    requests
        ``(name, args)`` pairs in RIB order. Each argument is a `Num` or a
        `Floats` (filled per record) or a constant: an int (written as a
        RIB integer), a float, or a sequence of floats (a float array).

    The block starts with the binary definitions of the request codes it
    uses, so it can be placed anywhere in a RIB stream.
    """

    def __init__(self, requests: Sequence[tuple[str, Sequence[Arg]]]) -> None:
        codes: dict[str, int] = {}
        fields: list[tuple[str, Any]] = []
        self._constants: dict[str, bytes] = {}
        self._slots: list[tuple[str, str, int]] = []  # (dtype field, value name, count)
        pending = bytearray()

        def flush() -> None:
            if pending:
                key = f"_c{len(fields)}"
                fields.append((key, ("u1", (len(pending),))))
                self._constants[key] = bytes(pending)
                pending.clear()

        for name, args in requests:
            code = codes.setdefault(name, len(codes))
            pending += bytes([0xA6, code])
            for a in args:
                if isinstance(a, Num):
                    pending.append(0xA4)
                    flush()
                    key = f"_v{len(fields)}"
                    fields.append((key, ">f4"))
                    self._slots.append((key, a.name, 1))
                elif isinstance(a, Floats):
                    pending += _float_array_header(a.count)
                    flush()
                    key = f"_v{len(fields)}"
                    fields.append((key, (">f4", (a.count,))))
                    self._slots.append((key, a.name, a.count))
                elif isinstance(a, bool | int):
                    pending += _int(int(a))
                elif isinstance(a, float):
                    pending += b"\xa4" + struct.pack(">f", a)
                else:
                    vals = [float(x) for x in a]
                    pending += _float_array_header(len(vals)) + struct.pack(f">{len(vals)}f", *vals)
        flush()
        # A list of fields packs them without padding: the records are the bytes.
        self.dtype = np.dtype(fields)
        one = np.zeros(1, self.dtype)
        for key, b in self._constants.items():
            one[key] = np.frombuffer(b, np.uint8)
        self._template = one.view(np.uint8)
        self.prefix = b"".join(b"\xcc" + bytes([c]) + _short_string(n) for n, c in codes.items())
        self.names = sorted({s[1] for s in self._slots})

    @property
    def record_size(self) -> int:
        """Bytes per record."""
        return self.dtype.itemsize

    def records(self, n: int, **values: npt.ArrayLike) -> npt.NDArray[np.void]:
        """The ``n`` packed records; ``values`` maps each `Num` name to ``(n,)``
        numbers (or one number for all) and each `Floats` name to ``(n, count)``."""
        missing = set(self.names) - values.keys()
        if missing:
            raise TypeError(f"values missing for {sorted(missing)}")
        # Tiling the bytes of one record sets every constant at memcpy speed.
        rec = np.tile(self._template, n).view(self.dtype)
        for key, name, count in self._slots:
            v = np.asarray(values[name], dtype=np.float32)
            if count > 1 and v.ndim == 2 and v.shape[1] != count:
                raise ValueError(f"{name}: expected {count} values per record, found {v.shape[1]}")
            if not np.isfinite(v).all():
                raise ValueError(f"{name}: values must be finite (RIB has no NaN or inf)")
            rec[key] = v
        return rec

    def encode(self, n: int, **values: npt.ArrayLike) -> bytes:
        """The whole block (definitions and ``n`` records) as bytes."""
        return self.prefix + self.records(n, **values).tobytes()

    def write(self, f: BinaryIO, n: int, **values: npt.ArrayLike) -> int:
        """Writes the block to an open binary file; returns the bytes written.

        Records are encoded and written `WRITE_CHUNK` at a time: a million
        stars' records are 50 MB a layer, and memory that large is fresh
        pages for the kernel to clear on every frame.
        """
        f.write(self.prefix)
        arrays = {k: np.asarray(v) for k, v in values.items()}
        # Per-record values are cut with the records: (n,) for a Num, (n, count)
        # for Floats; a single number (or one (count,) array) is for all.
        per_record = {name: (1 if count == 1 else 2) for _, name, count in self._slots}
        size = len(self.prefix)
        for start in range(0, n, WRITE_CHUNK):
            stop = min(n, start + WRITE_CHUNK)
            part = {
                k: v[start:stop] if v.ndim == per_record.get(k, -1) and len(v) == n else v
                for k, v in arrays.items()
            }
            rec = self.records(stop - start, **part)
            f.write(rec.data.cast("B"))
            size += rec.nbytes
        return size
