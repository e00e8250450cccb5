"""Shaded points per second: lichtspiel's grid VM against the same shaders
written as vectorized numpy, on the same points, in the same run.

    python bench/shading.py [--points 2000000] [--threads 2]

Shaders: the standard plastic under a distant and an ambient light, and a
5-octave fractal-noise glow like the seed's (float Perlin noise,
lacunarity 3.6). Prints M points/s for both and the ratio.
Targets (issue 4): plastic >= 50 M/s and glow >= 10 M/s on 2 cores, and
>= 20x numpy.
"""

from __future__ import annotations

import argparse
import os

# OpenBLAS worker threads spin after numpy's linear algebra (the set-up's
# norms) and would take cores from whichever side runs next.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import time
from collections.abc import Callable
from typing import TypeVar

import numpy as np

from lichtspiel import shaders

T = TypeVar("T")


def timed(f: Callable[[], T], repeat: int = 7) -> tuple[T, float]:
    """The result of f and its best wall time over `repeat` runs (after one
    untimed run). Seven: on a shared 2-core machine the first few runs of a
    process are often slower (page faults, clock ramp-up), for both sides."""
    best = float("inf")
    out = f()
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return out, best


GLOW = """
surface glow(float octaves = 5; float lacunarity = 3.6;) {
    float sum = 0, amp = 1, f = 1, i;
    for (i = 0; i < octaves; i += 1) {
        sum += amp * (float noise(P * f) - 0.5); f *= lacunarity; amp *= 0.5;
    }
    Oi = color(0.02, 0.02, 0.03);
    Ci = Oi * max(sum + 0.5 - 0.4, 0);
}
"""

# Perlin's permutation, as in crates/sl/src/builtins/noise.rs.
PERM = np.array(
    [
        151,
        160,
        137,
        91,
        90,
        15,
        131,
        13,
        201,
        95,
        96,
        53,
        194,
        233,
        7,
        225,
        140,
        36,
        103,
        30,
        69,
        142,
        8,
        99,
        37,
        240,
        21,
        10,
        23,
        190,
        6,
        148,
        247,
        120,
        234,
        75,
        0,
        26,
        197,
        62,
        94,
        252,
        219,
        203,
        117,
        35,
        11,
        32,
        57,
        177,
        33,
        88,
        237,
        149,
        56,
        87,
        174,
        20,
        125,
        136,
        171,
        168,
        68,
        175,
        74,
        165,
        71,
        134,
        139,
        48,
        27,
        166,
        77,
        146,
        158,
        231,
        83,
        111,
        229,
        122,
        60,
        211,
        133,
        230,
        220,
        105,
        92,
        41,
        55,
        46,
        245,
        40,
        244,
        102,
        143,
        54,
        65,
        25,
        63,
        161,
        1,
        216,
        80,
        73,
        209,
        76,
        132,
        187,
        208,
        89,
        18,
        169,
        200,
        196,
        135,
        130,
        116,
        188,
        159,
        86,
        164,
        100,
        109,
        198,
        173,
        186,
        3,
        64,
        52,
        217,
        226,
        250,
        124,
        123,
        5,
        202,
        38,
        147,
        118,
        126,
        255,
        82,
        85,
        212,
        207,
        206,
        59,
        227,
        47,
        16,
        58,
        17,
        182,
        189,
        28,
        42,
        223,
        183,
        170,
        213,
        119,
        248,
        152,
        2,
        44,
        154,
        163,
        70,
        221,
        153,
        101,
        155,
        167,
        43,
        172,
        9,
        129,
        22,
        39,
        253,
        19,
        98,
        108,
        110,
        79,
        113,
        224,
        232,
        178,
        185,
        112,
        104,
        218,
        246,
        97,
        228,
        251,
        34,
        242,
        193,
        238,
        210,
        144,
        12,
        191,
        179,
        162,
        241,
        81,
        51,
        145,
        235,
        249,
        14,
        239,
        107,
        49,
        192,
        214,
        31,
        181,
        199,
        106,
        157,
        184,
        84,
        204,
        176,
        115,
        121,
        50,
        45,
        127,
        4,
        150,
        254,
        138,
        236,
        205,
        93,
        222,
        114,
        67,
        29,
        24,
        72,
        243,
        141,
        128,
        195,
        78,
        66,
        215,
        61,
        156,
        180,
    ],
    dtype=np.int64,
)


def _grad(h: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    h = h & 15
    u = np.where(h < 8, x, y)
    v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
    return np.where(h & 1 == 0, u, -u) + np.where(h & 2 == 0, v, -v)


def np_noise(p: np.ndarray) -> np.ndarray:
    """RenderMan-style 3-D Perlin noise in [0, 1], the same function as ours."""
    i = np.floor(p).astype(np.int64)
    f = (p - i).astype(np.float32)
    fade = f * f * f * (f * (f * 6 - 15) + 10)
    x, y, z = f[:, 0], f[:, 1], f[:, 2]
    u, v, w = fade[:, 0], fade[:, 1], fade[:, 2]

    def h(a: int, b: int, c: int) -> np.ndarray:
        hz = PERM[(0 ^ (i[:, 2] + c)) & 255]
        hy = PERM[(hz ^ (i[:, 1] + b)) & 255]
        return PERM[(hy ^ (i[:, 0] + a)) & 255]

    def g(a: int, b: int, c: int) -> np.ndarray:
        return _grad(h(a, b, c), x - a, y - b, z - c)

    def lerp(t: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return a + t * (b - a)

    x0 = lerp(v, lerp(u, g(0, 0, 0), g(1, 0, 0)), lerp(u, g(0, 1, 0), g(1, 1, 0)))
    x1 = lerp(v, lerp(u, g(0, 0, 1), g(1, 0, 1)), lerp(u, g(0, 1, 1), g(1, 1, 1)))
    return np.clip(0.5 + 0.5 * 0.936 * lerp(w, x0, x1), 0, 1)


def np_glow(p: np.ndarray) -> np.ndarray:
    s = np.zeros(len(p), np.float32)
    amp, f = 1.0, 1.0
    for _ in range(5):
        s += amp * (np_noise(p * f) - 0.5)
        f *= 3.6
        amp *= 0.5
    return np.maximum(s + 0.5 - 0.4, 0)[:, None] * np.array([0.02, 0.02, 0.03], np.float32)


def _norm(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def np_plastic(p: np.ndarray, n: np.ndarray, cs: np.ndarray, light_to: np.ndarray) -> np.ndarray:
    nn = _norm(n)
    nf = np.where((nn * p).sum(1, keepdims=True) > 0, -nn, nn)
    v = -_norm(p)
    ldir = -light_to / np.linalg.norm(light_to)
    cosl = nf @ ldir
    lit = cosl > 0
    h = _norm(ldir[None, :] + v)
    spec = np.where(lit, np.maximum((nf * h).sum(1), 0) ** (1 / 0.1), 0)
    diff = np.where(lit, cosl, 0)
    amb = 0.1
    return cs * (1.0 * amb + 0.5 * diff[:, None]) + 0.5 * spec[:, None]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=float, default=2e6)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    n = int(args.points)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p = (d + np.array([0, 0, 5], np.float32)).astype(np.float32)
    nrm = d.copy()
    cs = rng.uniform(0.2, 1, size=(n, 3)).astype(np.float32)
    light_to = np.array([0.3, -0.5, 1.0], np.float32)
    # The same inputs as numpy's: P, N, Cs (I is P, the eye at the origin;
    # Os is 1, opaque: both the defaults).
    g = {"P": p, "N": nrm, "Cs": cs}
    lights = [("distantlight", {"to": light_to.tolist()}), ("ambientlight", {"intensity": 0.1})]

    print(f"{n} points, {args.threads} threads (numpy uses its own, mostly one core)")
    ours, t_ours = timed(lambda: shaders.shade("plastic", g, lights=lights, threads=args.threads))
    ref, t_np = timed(lambda: np_plastic(p, nrm, cs, light_to))
    err = float(np.abs(ours["Ci"] - ref).max())
    print(
        f"plastic: lichtspiel {n / t_ours / 1e6:7.1f} M/s   numpy {n / t_np / 1e6:6.1f} M/s   "
        f"ratio {t_np / t_ours:5.1f}x   max |diff| {err:.1e}"
    )
    # The renderer's grids are at most 16 x 16 micropolygons (289 points):
    # the same shading in batches of that size.
    _, t_256 = timed(
        lambda: shaders.shade("plastic", g, lights=lights, threads=args.threads, grid=256)
    )
    print(f"plastic, grids of 256 points: {n / t_256 / 1e6:7.1f} M/s   ratio {t_np / t_256:5.1f}x")

    path = os.path.join(os.path.dirname(__file__), "out", "glow.sl")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write(GLOW)
    pg = p * 3.0
    gg = {"P": pg}
    ours, t_ours = timed(lambda: shaders.shade(path, gg, threads=args.threads))
    ref, t_np = timed(lambda: np_glow(pg), repeat=3)  # 3 s a run
    err = float(np.abs(ours["Ci"] - ref).max())
    print(
        f"glow:    lichtspiel {n / t_ours / 1e6:7.1f} M/s   numpy {n / t_np / 1e6:6.1f} M/s   "
        f"ratio {t_np / t_ours:5.1f}x   max |diff| {err:.1e}"
    )


if __name__ == "__main__":
    main()
