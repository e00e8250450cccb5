//! Perlin gradient noise in RenderMan's convention (values in about [0, 1],
//! mean 0.5), its periodic form, and cell noise.
//!
//! Improved noise (Perlin 2002): quintic fade, gradients picked by a hash
//! of the lattice point. The hash is a fixed permutation, so the same
//! input gives the same value on every run and machine.

const PERM: [u8; 256] = {
    // Perlin's reference permutation.
    [
        151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69, 142, 8, 99, 37,
        240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117, 35, 11, 32, 57, 177,
        33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175, 74, 165, 71, 134, 139, 48, 27, 166, 77, 146,
        158, 231, 83, 111, 229, 122, 60, 211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25,
        63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100,
        109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206,
        59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153,
        101, 155, 167, 43, 172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218,
        246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107,
        49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205,
        93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
    ]
};

#[inline]
fn hash(mut h: u32, x: i32) -> u32 {
    h = PERM[((h as i32 ^ x) & 255) as usize] as u32;
    h
}

/// `x.floor()` as an integer without a libm call (x86-64 without SSE4.1
/// has no floor instruction). Exact for |x| < 2^31.
#[inline(always)]
fn ifloor(x: f32) -> i32 {
    let i = x as i32;
    i - i32::from((i as f32) > x)
}

#[inline]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn lerp(t: f32, a: f32, b: f32) -> f32 {
    a + t * (b - a)
}

#[inline]
fn grad1(h: u32, x: f32) -> f32 {
    let g = 1.0 + (h & 7) as f32;
    if h & 8 != 0 {
        -g * x / 4.0
    } else {
        g * x / 4.0
    }
}

#[inline]
fn grad2(h: u32, x: f32, y: f32) -> f32 {
    let (u, v) = if h & 4 != 0 { (y, x) } else { (x, y) };
    let u = if h & 1 != 0 { -u } else { u };
    let v = if h & 2 != 0 { -2.0 * v } else { 2.0 * v };
    (u + v) * 0.5
}

/// Perlin's improved-noise `grad()`: the dot product of (x, y, z) with one
/// of his 16 gradient directions (the 12 cube edges, four repeated), picked
/// by the hash, with selects and sign-bit flips instead of his branches,
/// which mispredict on incoherent points (and, unlike a table of the
/// directions, no load at the end of the hash chain).
#[inline(always)]
fn grad3(h: u32, x: f32, y: f32, z: f32) -> f32 {
    let h = h & 15;
    let u = if h < 8 { x } else { y };
    let v = if h < 4 {
        y
    } else if h == 12 || h == 14 {
        x
    } else {
        z
    };
    let u = f32::from_bits(u.to_bits() ^ ((h & 1) << 31));
    let v = f32::from_bits(v.to_bits() ^ ((h & 2) << 30));
    u + v
}

#[inline]
fn grad4(h: u32, x: f32, y: f32, z: f32, w: f32) -> f32 {
    let h = h & 31;
    let u = if h < 24 { x } else { y };
    let v = if h < 16 { y } else { z };
    let t = if h < 8 { z } else { w };
    (if h & 1 == 0 { u } else { -u }) + (if h & 2 == 0 { v } else { -v }) + (if h & 4 == 0 { t } else { -t })
}

/// Lattice coordinate `i` wrapped to `period` (0: no period).
#[inline]
fn wrap(i: i32, period: i32) -> i32 {
    if period > 0 {
        i.rem_euclid(period)
    } else {
        i
    }
}

/// Signed noise in about [-1, 1]; `period` per axis (0 = none), `seed`
/// decorrelates the components of color/point noise.
pub fn snoise(p: [f32; 4], dims: usize, period: [i32; 4], seed: u32) -> f32 {
    let mut i = [0i32; 4];
    let mut f = [0f32; 4];
    for k in 0..dims {
        i[k] = ifloor(p[k]);
        f[k] = p[k] - i[k] as f32;
    }
    let h = |c: [i32; 4]| -> u32 {
        let mut x = seed & 255;
        for k in (0..dims).rev() {
            x = hash(x, wrap(c[k], period[k]));
        }
        x
    };
    match dims {
        1 => {
            let u = fade(f[0]);
            lerp(u, grad1(h([i[0], 0, 0, 0]), f[0]), grad1(h([i[0] + 1, 0, 0, 0]), f[0] - 1.0)) * 1.0
        }
        2 => {
            let (u, v) = (fade(f[0]), fade(f[1]));
            let g = |a: i32, b: i32| grad2(h([i[0] + a, i[1] + b, 0, 0]), f[0] - a as f32, f[1] - b as f32);
            lerp(v, lerp(u, g(0, 0), g(1, 0)), lerp(u, g(0, 1), g(1, 1))) * 1.0
        }
        3 => {
            let (u, v, w) = (fade(f[0]), fade(f[1]), fade(f[2]));
            let g = |a: i32, b: i32, c: i32| {
                grad3(h([i[0] + a, i[1] + b, i[2] + c, 0]), f[0] - a as f32, f[1] - b as f32, f[2] - c as f32)
            };
            let x0 = lerp(v, lerp(u, g(0, 0, 0), g(1, 0, 0)), lerp(u, g(0, 1, 0), g(1, 1, 0)));
            let x1 = lerp(v, lerp(u, g(0, 0, 1), g(1, 0, 1)), lerp(u, g(0, 1, 1), g(1, 1, 1)));
            lerp(w, x0, x1) * 0.936
        }
        _ => {
            let fd = [fade(f[0]), fade(f[1]), fade(f[2]), fade(f[3])];
            let g = |a: i32, b: i32, c: i32, d: i32| {
                grad4(
                    h([i[0] + a, i[1] + b, i[2] + c, i[3] + d]),
                    f[0] - a as f32,
                    f[1] - b as f32,
                    f[2] - c as f32,
                    f[3] - d as f32,
                )
            };
            let mut acc = [0f32; 2];
            for (d, slot) in acc.iter_mut().enumerate() {
                let d = d as i32;
                let x0 = lerp(fd[1], lerp(fd[0], g(0, 0, 0, d), g(1, 0, 0, d)), lerp(fd[0], g(0, 1, 0, d), g(1, 1, 0, d)));
                let x1 = lerp(fd[1], lerp(fd[0], g(0, 0, 1, d), g(1, 0, 1, d)), lerp(fd[0], g(0, 1, 1, d), g(1, 1, 1, d)));
                *slot = lerp(fd[2], x0, x1);
            }
            lerp(fd[3], acc[0], acc[1]) * 0.87
        }
    }
}

/// Three-dimensional signed noise without the generic machinery (the
/// hot case: `noise(P)`). Same values as `snoise(.., 3, no period, seed)`.
#[inline]
pub fn snoise3(x: f32, y: f32, z: f32, seed: u32) -> f32 {
    let (ix, iy, iz) = (ifloor(x), ifloor(y), ifloor(z));
    let (x, y, z) = (x - ix as f32, y - iy as f32, z - iz as f32);
    let (u, v, w) = (fade(x), fade(y), fade(z));
    let s = seed & 255;
    // hash order matches `snoise`: z first, then y, then x.
    let hz0 = hash(s, iz);
    let hz1 = hash(s, iz + 1);
    let h = |hz: u32, b: i32, a: i32| hash(hash(hz, iy + b), ix + a);
    let g = |hz: u32, a: i32, b: i32, c: f32| grad3(h(hz, b, a), x - a as f32, y - b as f32, c);
    let x0 = lerp(v, lerp(u, g(hz0, 0, 0, z), g(hz0, 1, 0, z)), lerp(u, g(hz0, 0, 1, z), g(hz0, 1, 1, z)));
    let z1 = z - 1.0;
    let x1 = lerp(v, lerp(u, g(hz1, 0, 0, z1), g(hz1, 1, 0, z1)), lerp(u, g(hz1, 0, 1, z1), g(hz1, 1, 1, z1)));
    lerp(w, x0, x1) * 0.936
}

/// [`snoise3`] at four points at once: the same operations in the same
/// order (so the same bits), laid out so that the four points' lattice
/// lookups overlap and their arithmetic runs in SIMD lanes; one point's
/// noise alone is a chain of dependent table loads.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub fn snoise3x4(x: [f32; 4], y: [f32; 4], z: [f32; 4], seed: u32) -> [f32; 4] {
    let s = seed & 255;
    let (mut fx, mut fy, mut fz) = ([0f32; 4], [0f32; 4], [0f32; 4]);
    // Corner gradients, corner index a + 2 b + 4 c for offsets (a, b, c).
    let mut g = [[0f32; 4]; 8];
    for l in 0..4 {
        let (ix, iy, iz) = (ifloor(x[l]), ifloor(y[l]), ifloor(z[l]));
        fx[l] = x[l] - ix as f32;
        fy[l] = y[l] - iy as f32;
        fz[l] = z[l] - iz as f32;
        for c in 0..2 {
            let hz = hash(s, iz + c as i32);
            let zc = fz[l] - c as f32;
            for b in 0..2 {
                let hy = hash(hz, iy + b as i32);
                for a in 0..2 {
                    g[a + 2 * b + 4 * c][l] = grad3(hash(hy, ix + a as i32), fx[l] - a as f32, fy[l] - b as f32, zc);
                }
            }
        }
    }
    let mut out = [0f32; 4];
    for l in 0..4 {
        let (u, v, w) = (fade(fx[l]), fade(fy[l]), fade(fz[l]));
        let x0 = lerp(v, lerp(u, g[0][l], g[1][l]), lerp(u, g[2][l], g[3][l]));
        let x1 = lerp(v, lerp(u, g[4][l], g[5][l]), lerp(u, g[6][l], g[7][l]));
        out[l] = lerp(w, x0, x1) * 0.936;
    }
    out
}

/// RenderMan `noise`: about [0, 1], mean 0.5.
#[inline]
pub fn noise(p: [f32; 4], dims: usize, period: [i32; 4], seed: u32) -> f32 {
    (0.5 + 0.5 * snoise(p, dims, period, seed)).clamp(0.0, 1.0)
}

/// `cellnoise`: one value in [0, 1) per integer cell.
pub fn cellnoise(p: [f32; 4], dims: usize, seed: u32) -> f32 {
    let mut h: u32 = 0x9e37_79b9 ^ seed.wrapping_mul(0x85eb_ca6b);
    for &x in p.iter().take(dims) {
        let c = x.floor() as i32 as u32;
        h ^= c.wrapping_mul(0xcc9e_2d51);
        h = h.rotate_left(15).wrapping_mul(0x1b87_3593);
        h ^= h >> 13;
        h = h.wrapping_mul(0xc2b2_ae35);
        h ^= h >> 16;
    }
    (h >> 8) as f32 / (1u32 << 24) as f32
}

/// A hash-based uniform random number in [0, 1) for `random()`.
pub fn random(seed: u64, lane: u64, call: u64) -> f32 {
    let mut z = seed ^ lane.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ call.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_3d_path_matches_the_generic_one() {
        for k in 0..500 {
            let p = [k as f32 * 0.173 - 20.0, k as f32 * 0.091 + 3.3, k as f32 * -0.057 + 1.1, 0.0];
            for seed in [0, 57, 114] {
                assert_eq!(snoise3(p[0], p[1], p[2], seed), snoise(p, 3, [0; 4], seed));
            }
        }
    }

    #[test]
    fn four_wide_noise_is_the_scalar_noise() {
        for k in 0..500 {
            let p: [[f32; 3]; 4] = std::array::from_fn(|l| {
                let t = (4 * k + l) as f32;
                [t * 0.173 - 20.0, t * 0.091 + 3.3, t * -0.057 + 1.1]
            });
            for seed in [0, 57, 114] {
                let got = snoise3x4(p.map(|q| q[0]), p.map(|q| q[1]), p.map(|q| q[2]), seed);
                for l in 0..4 {
                    assert_eq!(got[l].to_bits(), snoise3(p[l][0], p[l][1], p[l][2], seed).to_bits());
                }
            }
        }
    }

    #[test]
    fn gradients_are_perlins_grad() {
        // Perlin's improved-noise grad(), with its branches.
        fn reference(h: u32, x: f32, y: f32, z: f32) -> f32 {
            let h = h & 15;
            let u = if h < 8 { x } else { y };
            let v = if h < 4 {
                y
            } else if h == 12 || h == 14 {
                x
            } else {
                z
            };
            (if h & 1 == 0 { u } else { -u }) + (if h & 2 == 0 { v } else { -v })
        }
        for h in 0..32 {
            for (x, y, z) in [(0.3, -0.7, 0.45), (-0.9, 0.1, 0.2), (0.5, 0.5, -0.25)] {
                assert_eq!(grad3(h, x, y, z), reference(h, x, y, z), "h = {h}");
            }
        }
    }

    #[test]
    fn zero_at_lattice_points() {
        for d in 1..=4 {
            assert_eq!(snoise([3.0, -2.0, 5.0, 1.0], d, [0; 4], 0), 0.0);
        }
    }
}
