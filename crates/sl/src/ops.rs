//! Arithmetic kernels: whole-plane loops the compiler can vectorise.

use glam::{Mat4, Vec3};

use crate::ir::{Bin, Un};
use crate::vm::Ctx;

/// `d[i] = f(a[i], b[i])` over planes, with width-1 operands broadcast.
#[inline]
fn zip2(d: &mut [f32], a: &[f32], b: &[f32], f: impl Fn(f32, f32) -> f32) {
    match (a.len(), b.len()) {
        (1, 1) => d.iter_mut().for_each(|x| *x = f(a[0], b[0])),
        (1, _) => {
            let a0 = a[0];
            d.iter_mut().zip(b).for_each(|(x, &y)| *x = f(a0, y));
        }
        (_, 1) => {
            let b0 = b[0];
            d.iter_mut().zip(a).for_each(|(x, &y)| *x = f(y, b0));
        }
        _ => d.iter_mut().zip(a.iter().zip(b)).for_each(|(x, (&p, &q))| *x = f(p, q)),
    }
}

/// A read-only view of a float or triple register, fetched once per call
/// so that per-lane reads are plain indexing.
#[derive(Clone, Copy)]
pub(crate) struct View<'f> {
    x: &'f [f32],
    y: &'f [f32],
    z: &'f [f32],
    /// 0 for a uniform register (every lane reads element 0), 1 otherwise.
    step: usize,
}

impl<'f> View<'f> {
    #[inline]
    pub(crate) fn of(ctx: &'f Ctx<'_>, r: usize) -> View<'f> {
        let w = ctx.frame.w[r];
        let f = &ctx.frame.f[r];
        let step = usize::from(w > 1);
        if ctx.shader.regs[r].ty.floats() >= 3 {
            View { x: &f[..w], y: &f[w..2 * w], z: &f[2 * w..3 * w], step }
        } else {
            View { x: &f[..w], y: &f[..w], z: &f[..w], step }
        }
    }

    #[inline(always)]
    pub(crate) fn v(&self, i: usize) -> Vec3 {
        let j = i * self.step;
        Vec3::new(self.x[j], self.y[j], self.z[j])
    }

    #[inline(always)]
    pub(crate) fn f(&self, i: usize) -> f32 {
        self.x[i * self.step]
    }

    /// The three planes' first `n` values, if the register is varying
    /// (for loops that the compiler vectorizes).
    #[inline]
    pub(crate) fn planes(&self, n: usize) -> Option<(&'f [f32], &'f [f32], &'f [f32])> {
        (self.step == 1 && self.x.len() >= n).then(|| (&self.x[..n], &self.y[..n], &self.z[..n]))
    }
}

/// `1 / |(x, y, z)|`, or 0 where that is not a positive finite number
/// (glam's `normalize_or_zero` rule), without a branch.
#[inline(always)]
pub(crate) fn inv_length_or_zero(x: f32, y: f32, z: f32) -> f32 {
    let r = 1.0 / (x * x + y * y + z * z).sqrt();
    if r.is_finite() && r > 0.0 {
        r
    } else {
        0.0
    }
}

/// `(x, y, z)` normalised, or zero (exactly glam's `normalize_or_zero`),
/// without a branch.
#[inline(always)]
pub(crate) fn normalize_or_zero3(x: f32, y: f32, z: f32) -> (f32, f32, f32) {
    let r = inv_length_or_zero(x, y, z);
    if r > 0.0 {
        (x * r, y * r, z * r)
    } else {
        (0.0, 0.0, 0.0)
    }
}

/// `a * b + c`, fused where `fma` (a constant of the caller: true only in
/// code compiled for FMA, where it is one instruction; elsewhere
/// `mul_add` would be a library call).
#[inline(always)]
fn madd(a: f32, b: f32, c: f32, fma: bool) -> f32 {
    if fma {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `x^y` for `x` in (0, 1] and `y` >= 0, the specular lobe's power, as
/// `exp2(y log2 x)` with polynomials: relative error about 1e-6, inline
/// and without branches so the lighting loops vectorize (libm's `powf` is
/// a call per point). Other arguments give unspecified results; callers
/// select them away.
///
/// With `fma` (a constant of the caller: true only in code compiled for
/// FMA) the polynomials run in fused multiply-adds; the result may differ
/// in the last bits.
#[inline(always)]
pub(crate) fn pow_unit(x: f32, y: f32, fma: bool) -> f32 {
    // log2 x: x = m 2^e with m in [sqrt(1/2), sqrt(2)); log2 m from the
    // series of atanh in t = (m - 1) / (m + 1), |t| <= 0.172.
    let bits = x.to_bits();
    let mut e = ((bits >> 23) & 0xff) as i32 - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    if m > std::f32::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let t = (m - 1.0) / (m + 1.0);
    let t2 = t * t;
    let h = |acc: f32, k: f32| madd(t2, acc, k, fma);
    let series = t * h(h(h(h(2.0 / 9.0, 2.0 / 7.0), 2.0 / 5.0), 2.0 / 3.0), 2.0);
    let l = e as f32 + series * std::f32::consts::LOG2_E;
    // exp2 of y l = n + f, f in [-1/2, 1/2]: Taylor series of e^(f ln 2).
    let v = (y * l).clamp(-126.0, 127.0);
    // Round to nearest by the 1.5 * 2^23 trick (no SSE4.1 `round` needed):
    // the low mantissa bits of `r` hold n itself, read as an integer with
    // no float-to-int conversion (whose saturation does not vectorize).
    let r = v + 12_582_912.0;
    let n = r - 12_582_912.0;
    let ni = (r.to_bits() as i32).wrapping_sub(0x4b40_0000);
    let f = (v - n) * std::f32::consts::LN_2;
    let g = |acc: f32, k: f32| madd(f, acc, k, fma);
    let p = g(g(g(g(g(g(g(1.0 / 5040.0, 1.0 / 720.0), 1.0 / 120.0), 1.0 / 24.0), 1.0 / 6.0), 0.5), 1.0), 1.0);
    p * f32::from_bits((ni.wrapping_add(127) as u32) << 23)
}

/// Writes triples into the planes of a destination buffer.
pub(crate) struct Out3<'d> {
    pub(crate) x: &'d mut [f32],
    pub(crate) y: &'d mut [f32],
    pub(crate) z: &'d mut [f32],
}

impl<'d> Out3<'d> {
    #[inline]
    pub(crate) fn of(d: &'d mut [f32], w: usize) -> Out3<'d> {
        let (x, rest) = d.split_at_mut(w);
        let (y, z) = rest.split_at_mut(w);
        Out3 { x, y, z: &mut z[..w] }
    }

    /// Sets every point to `v`.
    pub(crate) fn fill(&mut self, v: f32) {
        self.x.fill(v);
        self.y.fill(v);
        self.z.fill(v);
    }

    #[inline(always)]
    pub(crate) fn set(&mut self, i: usize, v: Vec3) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }
}

/// Plane `c` of register `r` (plane 0 for one-component registers).
#[inline]
pub(crate) fn plane<'f>(ctx: &'f Ctx<'_>, r: usize, c: usize) -> &'f [f32] {
    let w = ctx.frame.w[r];
    let comps = ctx.shader.regs[r].ty.floats();
    let c = if comps == 1 { 0 } else { c };
    &ctx.frame.f[r][c * w..(c + 1) * w]
}

#[inline]
pub(crate) fn v3(ctx: &Ctx<'_>, r: usize, i: usize) -> Vec3 {
    let w = ctx.frame.w[r];
    let j = if w == 1 { 0 } else { i };
    let f = &ctx.frame.f[r];
    if ctx.shader.regs[r].ty.floats() == 1 {
        Vec3::splat(f[j])
    } else {
        Vec3::new(f[j], f[w + j], f[2 * w + j])
    }
}

#[inline]
pub(crate) fn f1(ctx: &Ctx<'_>, r: usize, i: usize) -> f32 {
    let w = ctx.frame.w[r];
    ctx.frame.f[r][if w == 1 { 0 } else { i }]
}

/// The 16 floats of a matrix register at point `i`, as a glam matrix.
#[inline]
pub(crate) fn mat(ctx: &Ctx<'_>, r: usize, i: usize) -> Mat4 {
    let w = ctx.frame.w[r];
    let j = if w == 1 { 0 } else { i };
    let f = &ctx.frame.f[r];
    if ctx.shader.regs[r].ty.floats() == 1 {
        return Mat4::from_diagonal(glam::Vec4::splat(f[j]));
    }
    let mut m = [0.0f32; 16];
    for (k, x) in m.iter_mut().enumerate() {
        *x = f[k * w + j];
    }
    Mat4::from_cols_array(&m)
}

#[inline]
pub(crate) fn set_mat(d: &mut [f32], w: usize, i: usize, m: &Mat4) {
    for (k, x) in m.to_cols_array().iter().enumerate() {
        d[k * w + i] = *x;
    }
}

#[inline]
pub(crate) fn set_v3(d: &mut [f32], w: usize, i: usize, v: Vec3) {
    d[i] = v.x;
    d[w + i] = v.y;
    d[2 * w + i] = v.z;
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub(crate) fn unary<'c>(ctx: &mut Ctx<'c>, op: Un, dst: usize, a: usize) {
    let mut d = std::mem::take(&mut ctx.frame.f[dst]);
    let dw = ctx.frame.w[dst];
    match op {
        Un::Neg | Un::Not => {
            let comps = ctx.shader.regs[dst].ty.floats();
            for c in 0..comps {
                let ap = plane(ctx, a, c);
                let dp = &mut d[c * dw..(c + 1) * dw];
                if op == Un::Neg {
                    zip2(dp, ap, &[0.0], |x, _| -x);
                } else {
                    zip2(dp, ap, &[0.0], |x, _| if x == 0.0 { 1.0 } else { 0.0 });
                }
            }
        }
        Un::FloatToMatrix => {
            for i in 0..dw {
                let m = Mat4::from_diagonal(glam::Vec4::splat(f1(ctx, a, i)));
                set_mat(&mut d, dw, i, &m);
            }
        }
        Un::Inverse => {
            for i in 0..dw {
                let m = mat(ctx, a, i).inverse();
                set_mat(&mut d, dw, i, &m);
            }
        }
    }
    ctx.frame.f[dst] = d;
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub(crate) fn binary<'c>(ctx: &mut Ctx<'c>, op: Bin, dst: usize, a: usize, b: usize) {
    let mut d = std::mem::take(&mut ctx.frame.f[dst]);
    let dw = ctx.frame.w[dst];
    let ac = ctx.shader.regs[a].ty.floats();
    let bc = ctx.shader.regs[b].ty.floats();
    match op {
        Bin::Add | Bin::Sub | Bin::Mul | Bin::Div if ac != 16 && bc != 16 || (ac == 16 && bc == 16 && !matches!(op, Bin::Mul | Bin::Div)) || (ac == 1 || bc == 1) => {
            let comps = ctx.shader.regs[dst].ty.floats();
            for c in 0..comps {
                let (ap, bp) = (plane(ctx, a, c), plane(ctx, b, c));
                let dp = &mut d[c * dw..(c + 1) * dw];
                match op {
                    Bin::Add => zip2(dp, ap, bp, |x, y| x + y),
                    Bin::Sub => zip2(dp, ap, bp, |x, y| x - y),
                    Bin::Mul => zip2(dp, ap, bp, |x, y| x * y),
                    _ => zip2(dp, ap, bp, |x, y| if y == 0.0 { 0.0 } else { x / y }),
                }
            }
        }
        Bin::Eq | Bin::Ne => {
            let comps = ac.max(bc);
            let eq = op == Bin::Eq;
            d.fill(1.0);
            let mut tmp = vec![0.0; dw];
            for c in 0..comps {
                zip2(&mut tmp, plane(ctx, a, c), plane(ctx, b, c), |x, y| if x == y { 1.0 } else { 0.0 });
                for (x, &t) in d.iter_mut().zip(&tmp) {
                    *x *= t;
                }
            }
            if !eq {
                d.iter_mut().for_each(|x| *x = 1.0 - *x);
            }
        }
        Bin::Lt => zip2(&mut d, plane(ctx, a, 0), plane(ctx, b, 0), |x, y| f32::from(u8::from(x < y))),
        Bin::Le => zip2(&mut d, plane(ctx, a, 0), plane(ctx, b, 0), |x, y| f32::from(u8::from(x <= y))),
        Bin::Gt => zip2(&mut d, plane(ctx, a, 0), plane(ctx, b, 0), |x, y| f32::from(u8::from(x > y))),
        Bin::Ge => zip2(&mut d, plane(ctx, a, 0), plane(ctx, b, 0), |x, y| f32::from(u8::from(x >= y))),
        Bin::And => zip2(&mut d, plane(ctx, a, 0), plane(ctx, b, 0), |x, y| f32::from(u8::from(x != 0.0 && y != 0.0))),
        Bin::Or => zip2(&mut d, plane(ctx, a, 0), plane(ctx, b, 0), |x, y| f32::from(u8::from(x != 0.0 || y != 0.0))),
        Bin::Dot => {
            d.fill(0.0);
            let mut tmp = vec![0.0; dw];
            for c in 0..3 {
                zip2(&mut tmp, plane(ctx, a, c), plane(ctx, b, c), |x, y| x * y);
                for (x, &t) in d.iter_mut().zip(&tmp) {
                    *x += t;
                }
            }
        }
        Bin::Cross => {
            for i in 0..dw {
                set_v3(&mut d, dw, i, v3(ctx, a, i).cross(v3(ctx, b, i)));
            }
        }
        Bin::MatMul | Bin::Mul | Bin::Div | Bin::Add | Bin::Sub => {
            for i in 0..dw {
                // Row-vector convention: a * b applies a first.
                let (ma, mb) = (mat(ctx, a, i), mat(ctx, b, i));
                let m = match op {
                    Bin::Div => mb.inverse() * ma,
                    _ => mb * ma,
                };
                set_mat(&mut d, dw, i, &m);
            }
        }
        Bin::StrEq | Bin::StrNe => {
            let eq = ctx.frame.s[a][0] == ctx.frame.s[b][0];
            d[0] = f32::from(u8::from(eq == (op == Bin::StrEq)));
        }
    }
    ctx.frame.f[dst] = d;
}

pub(crate) fn select(ctx: &mut Ctx<'_>, dst: usize, c: usize, a: usize, b: usize) {
    if ctx.shader.regs[dst].ty.base == crate::types::Base::String {
        let pick = if ctx.frame.f[c][0] != 0.0 { a } else { b };
        let v = ctx.frame.s[pick].clone();
        ctx.frame.s[dst] = v;
        return;
    }
    let mut d = std::mem::take(&mut ctx.frame.f[dst]);
    let dw = ctx.frame.w[dst];
    let comps = ctx.shader.regs[dst].ty.floats();
    let cp = plane(ctx, c, 0).to_vec();
    for k in 0..comps {
        let (ap, bp) = (plane(ctx, a, k), plane(ctx, b, k));
        for i in 0..dw {
            let cv = cp[if cp.len() == 1 { 0 } else { i }];
            d[k * dw + i] = if cv != 0.0 { ap[if ap.len() == 1 { 0 } else { i }] } else { bp[if bp.len() == 1 { 0 } else { i }] };
        }
    }
    ctx.frame.f[dst] = d;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_power_matches_powf() {
        for i in 0..=2000 {
            let x = (i as f32 / 2000.0).max(1e-30);
            for y in [0.0f32, 0.5, 1.0, 4.0, 10.0, 37.5, 400.0] {
                for fma in [false, true] {
                    let (got, want) = (pow_unit(x, y, fma), x.powf(y));
                    assert!((got - want).abs() <= 1e-5 * want + 1e-37, "{x}^{y} (fma {fma}): {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn inverse_length_follows_normalize_or_zero() {
        for v in [glam::Vec3::new(3.0, 4.0, 12.0), glam::Vec3::new(1e-30, 0.0, 0.0), glam::Vec3::ZERO, glam::Vec3::splat(f32::INFINITY)] {
            let (x, y, z) = normalize_or_zero3(v.x, v.y, v.z);
            assert_eq!(glam::Vec3::new(x, y, z), v.normalize_or_zero(), "{v}");
        }
    }
}
