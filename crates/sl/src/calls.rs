//! The kernels of the built-in functions, dispatched on [`Bi`].

// Kernels index several planes (and the lane masks) by the same lane
// number; iterator zips over four or five slices would hide that.
#![allow(clippy::needless_range_loop)]

use std::sync::Arc;

use glam::{Mat4, Vec3};

use crate::builtins::{color, noise, spline, Bi, Msg, XfForm, XfKind, M1, M2, M3};
use crate::ops::{f1, inv_length_or_zero, mat, normalize_or_zero3, plane, pow_unit, set_mat, set_v3, v3, Out3, View};
use crate::types::Base;
use crate::vm::{Ctx, Value};

fn m1(m: M1, x: f32) -> f32 {
    match m {
        M1::Sin => x.sin(),
        M1::Cos => x.cos(),
        M1::Tan => x.tan(),
        M1::Asin => x.clamp(-1.0, 1.0).asin(),
        M1::Acos => x.clamp(-1.0, 1.0).acos(),
        M1::Atan => x.atan(),
        M1::Sinh => x.sinh(),
        M1::Cosh => x.cosh(),
        M1::Tanh => x.tanh(),
        M1::Exp => x.exp(),
        M1::Log => {
            if x > 0.0 {
                x.ln()
            } else {
                f32::MIN
            }
        }
        M1::Sqrt => x.max(0.0).sqrt(),
        M1::InvSqrt => {
            if x > 0.0 {
                1.0 / x.sqrt()
            } else {
                0.0
            }
        }
        M1::Abs => x.abs(),
        M1::Sign => {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            }
        }
        M1::Floor => x.floor(),
        M1::Ceil => x.ceil(),
        M1::Round => x.round(),
        M1::Radians => x.to_radians(),
        M1::Degrees => x.to_degrees(),
    }
}

fn m2(m: M2, a: f32, b: f32) -> f32 {
    match m {
        M2::Atan2 => a.atan2(b),
        M2::Pow => {
            let r = a.powf(b);
            if r.is_nan() {
                0.0
            } else {
                r
            }
        }
        M2::Mod => {
            if b == 0.0 {
                0.0
            } else {
                a - b * (a / b).floor()
            }
        }
        M2::Min => a.min(b),
        M2::Max => a.max(b),
        M2::Step => {
            if b < a {
                0.0
            } else {
                1.0
            }
        }
        M2::LogBase => {
            if a > 0.0 && b > 0.0 && b != 1.0 {
                a.ln() / b.ln()
            } else {
                0.0
            }
        }
    }
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    if x < e0 {
        return 0.0;
    }
    if x >= e1 {
        return 1.0;
    }
    let t = (x - e0) / (e1 - e0);
    t * t * (3.0 - 2.0 * t)
}

fn m3(m: M3, a: f32, b: f32, c: f32) -> f32 {
    match m {
        M3::Clamp => a.max(b).min(c),
        M3::Mix => a * (1.0 - c) + b * c,
        M3::Smoothstep => smoothstep(a, b, c),
    }
}

/// Finite differences of register `r`, component `c`, along u (or v),
/// divided by du (dv): central inside, one-sided at the edges.
fn deriv_plane(ctx: &Ctx<'_>, r: usize, c: usize, along_v: bool) -> Vec<f32> {
    let n = ctx.n;
    let mut out = vec![0.0; n];
    if ctx.frame.w[r] == 1 || !ctx.g.connected {
        return out;
    }
    let (nu, nv) = (ctx.g.nu, ctx.g.nv);
    let p = plane(ctx, r, c);
    let d = ctx.g.uniform(if along_v { "dv" } else { "du" }).and_then(|x| x.first().copied()).unwrap_or(0.0);
    if d == 0.0 {
        return out;
    }
    if !along_v {
        if nu < 2 {
            return out;
        }
        for j in 0..nv {
            let row = &p[j * nu..(j + 1) * nu];
            let o = &mut out[j * nu..(j + 1) * nu];
            o[0] = (row[1] - row[0]) / d;
            o[nu - 1] = (row[nu - 1] - row[nu - 2]) / d;
            for i in 1..nu - 1 {
                o[i] = (row[i + 1] - row[i - 1]) / (2.0 * d);
            }
        }
    } else {
        if nv < 2 {
            return out;
        }
        for j in 0..nv {
            let (a, b, s) = if j == 0 {
                (1, 0, 1.0)
            } else if j == nv - 1 {
                (nv - 1, nv - 2, 1.0)
            } else {
                (j + 1, j - 1, 2.0)
            };
            for i in 0..nu {
                out[j * nu + i] = (p[a * nu + i] - p[b * nu + i]) / (s * d);
            }
        }
    }
    out
}

fn du_dv(ctx: &Ctx<'_>) -> (f32, f32) {
    let g = |s| ctx.g.uniform(s).and_then(|x| x.first().copied()).unwrap_or(0.0);
    (g("du"), g("dv"))
}

fn string(ctx: &Ctx<'_>, r: usize) -> Arc<str> {
    ctx.frame.s[r].first().cloned().unwrap_or_else(|| "".into())
}

/// Runs built-in `f` writing `dst`.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
pub(crate) fn call<'c>(ctx: &mut Ctx<'c>, f: Bi, dst: Option<usize>, args: &[u32]) {
    // Arguments as usize without a heap allocation for the usual counts.
    let mut small = [0usize; 24];
    let long: Vec<usize>;
    let a: &[usize] = if args.len() <= small.len() {
        for (s, &x) in small.iter_mut().zip(args) {
            *s = x as usize;
        }
        &small[..args.len()]
    } else {
        long = args.iter().map(|&x| x as usize).collect();
        &long
    };
    let Some(dst) = dst else {
        call_void(ctx, f, a);
        return;
    };
    if ctx.shader.regs[dst].ty.base == Base::String {
        let s = call_string(ctx, f, a);
        ctx.frame.s[dst][0] = s.into();
        return;
    }
    let mut d = std::mem::take(&mut ctx.frame.f[dst]);
    let dw = ctx.frame.w[dst];
    let dc = ctx.shader.regs[dst].ty.floats();
    match f {
        Bi::M1(m) => {
            for c in 0..dc {
                let ap = plane(ctx, a[0], c);
                let dp = &mut d[c * dw..(c + 1) * dw];
                if ap.len() == 1 {
                    dp.fill(m1(m, ap[0]));
                } else {
                    for (x, &y) in dp.iter_mut().zip(ap) {
                        *x = m1(m, y);
                    }
                }
            }
        }
        Bi::M2(m) => {
            for c in 0..dc {
                let (ap, bp) = (plane(ctx, a[0], c), plane(ctx, a[1], c));
                for i in 0..dw {
                    d[c * dw + i] = m2(m, ap[i.min(ap.len() - 1)], bp[i.min(bp.len() - 1)]);
                }
            }
        }
        Bi::M3(m) => {
            for c in 0..dc {
                let (ap, bp, cp) = (plane(ctx, a[0], c), plane(ctx, a[1], c), plane(ctx, a[2], c));
                for i in 0..dw {
                    d[c * dw + i] = m3(m, ap[i.min(ap.len() - 1)], bp[i.min(bp.len() - 1)], cp[i.min(cp.len() - 1)]);
                }
            }
        }
        Bi::Filterstep => {
            let (du, dv) = du_dv(ctx);
            let dsu = deriv_plane(ctx, a[1], 0, false);
            let dsv = deriv_plane(ctx, a[1], 0, true);
            let has_s1 = a.len() > 2 && ctx.shader.regs[a[2]].ty == crate::types::Ty::FLOAT;
            for i in 0..dw {
                let e = f1(ctx, a[0], i);
                let s0 = f1(ctx, a[1], i);
                let (lo, hi) = if has_s1 {
                    let s1 = f1(ctx, a[2], i);
                    (s0.min(s1), s0.max(s1))
                } else {
                    let w = if dw > 1 { dsu[i].abs() * du + dsv[i].abs() * dv } else { 0.0 };
                    (s0 - w / 2.0, s0 + w / 2.0)
                };
                d[i] = if hi - lo <= 0.0 {
                    if s0 < e {
                        0.0
                    } else {
                        1.0
                    }
                } else {
                    ((hi - e) / (hi - lo)).clamp(0.0, 1.0)
                };
            }
        }
        Bi::Make3 => {
            for c in 0..3 {
                let ap = plane(ctx, a[c], 0);
                for i in 0..dw {
                    d[c * dw + i] = ap[i.min(ap.len() - 1)];
                }
            }
        }
        Bi::Make16 => {
            for c in 0..16 {
                let ap = plane(ctx, a[c], 0);
                for i in 0..dw {
                    d[c * dw + i] = ap[i.min(ap.len() - 1)];
                }
            }
        }
        Bi::Length => {
            let x = View::of(ctx, a[0]);
            (0..dw).for_each(|i| d[i] = x.v(i).length());
        }
        Bi::Normalize => {
            let x = View::of(ctx, a[0]);
            let o = Out3::of(&mut d, dw);
            match x.planes(dw) {
                Some((xs, ys, zs)) => {
                    for i in 0..dw {
                        (o.x[i], o.y[i], o.z[i]) = normalize_or_zero3(xs[i], ys[i], zs[i]);
                    }
                }
                None => {
                    let mut o = o;
                    (0..dw).for_each(|i| o.set(i, x.v(i).normalize_or_zero()));
                }
            }
        }
        Bi::Distance => (0..dw).for_each(|i| d[i] = v3(ctx, a[0], i).distance(v3(ctx, a[1], i))),
        Bi::Ptlined => {
            for i in 0..dw {
                let (p0, p1, q) = (v3(ctx, a[0], i), v3(ctx, a[1], i), v3(ctx, a[2], i));
                let seg = p1 - p0;
                let l2 = seg.length_squared();
                let t = if l2 > 0.0 { ((q - p0).dot(seg) / l2).clamp(0.0, 1.0) } else { 0.0 };
                d[i] = q.distance(p0 + seg * t);
            }
        }
        Bi::Rotate => {
            for i in 0..dw {
                let (q, ang, p0, p1) = (v3(ctx, a[0], i), f1(ctx, a[1], i), v3(ctx, a[2], i), v3(ctx, a[3], i));
                let axis = (p1 - p0).normalize_or_zero();
                let r = if axis == Vec3::ZERO { q } else { p0 + glam::Quat::from_axis_angle(axis, ang) * (q - p0) };
                set_v3(&mut d, dw, i, r);
            }
        }
        Bi::Faceforward => {
            let (nv, iv) = (View::of(ctx, a[0]), View::of(ctx, a[1]));
            let rv = if a.len() > 2 { View::of(ctx, a[2]) } else { nv };
            let mut o = Out3::of(&mut d, dw);
            match (nv.planes(dw), iv.planes(dw), rv.planes(dw)) {
                (Some((nx, ny, nz)), Some((ix, iy, iz)), Some((rx, ry, rz))) => {
                    // Branch-free over the planes (vectorizes): the sign
                    // bit of -1 where I . Nref > 0 flips N's.
                    for i in 0..dw {
                        let flip = if ix[i] * rx[i] + iy[i] * ry[i] + iz[i] * rz[i] > 0.0 { -1.0f32 } else { 1.0 };
                        (o.x[i], o.y[i], o.z[i]) = (flip * nx[i], flip * ny[i], flip * nz[i]);
                    }
                }
                _ => {
                    for i in 0..dw {
                        let nn = nv.v(i);
                        o.set(i, if iv.v(i).dot(rv.v(i)) > 0.0 { -nn } else { nn });
                    }
                }
            }
        }
        Bi::Reflect => {
            for i in 0..dw {
                let (ii, nn) = (v3(ctx, a[0], i), v3(ctx, a[1], i));
                set_v3(&mut d, dw, i, ii - 2.0 * ii.dot(nn) * nn);
            }
        }
        Bi::Refract => {
            for i in 0..dw {
                let (ii, nn, eta) = (v3(ctx, a[0], i), v3(ctx, a[1], i), f1(ctx, a[2], i));
                set_v3(&mut d, dw, i, refract(ii, nn, eta));
            }
        }
        Bi::CompN(c) => (0..dw).for_each(|i| d[i] = v3(ctx, a[0], i)[c as usize]),
        Bi::Comp => {
            for i in 0..dw {
                let k = (f1(ctx, a[1], i).max(0.0) as usize).min(2);
                d[i] = v3(ctx, a[0], i)[k];
            }
        }
        Bi::MatComp => {
            for i in 0..dw {
                let (r, c) = ((f1(ctx, a[1], i).max(0.0) as usize).min(3), (f1(ctx, a[2], i).max(0.0) as usize).min(3));
                // RIB row r, column c is glam column r, row c.
                d[i] = mat(ctx, a[0], i).col(r)[c];
            }
        }
        Bi::Area => {
            let (du, dv) = du_dv(ctx);
            let (pu, pv) = grad(ctx, a[0]);
            for i in 0..dw {
                d[i] = (pu[i].cross(pv[i])).length() * du * dv;
            }
        }
        Bi::CalculateNormal => {
            let (pu, pv) = grad(ctx, a[0]);
            let flip = ctx.g.uniform("__flipnormal").is_some_and(|v| v.first().is_some_and(|&x| x != 0.0));
            // Where P has no derivatives (a point of a Points grid, or a
            // disk standing for a tiny sphere: no neighbours) the surface's
            // own N is the normal.
            let own = ctx.shader.global("N").map(|r| r as usize);
            for i in 0..dw {
                let nn = pu[i].cross(pv[i]);
                let nn = if flip { -nn } else { nn };
                let nn = match own {
                    Some(r) if nn == Vec3::ZERO => v3(ctx, r, i),
                    _ if nn == Vec3::ZERO => ctx.g.var("N").map_or(nn, |v| {
                        let m = v.len() / 3;
                        let k = i.min(m.saturating_sub(1));
                        Vec3::new(v[k], v[m + k], v[2 * m + k])
                    }),
                    _ => nn,
                };
                set_v3(&mut d, dw, i, nn);
            }
        }
        Bi::Depth => {
            let (near, far) = ctx
                .env
                .services
                .option("Clipping")
                .and_then(|v| match v {
                    Value::Floats(f) if f.len() >= 2 => Some((f[0], f[1])),
                    _ => None,
                })
                .unwrap_or((0.0, 1.0));
            for i in 0..dw {
                let z = v3(ctx, a[0], i).z;
                d[i] = if far > near { (z - near) / (far - near) } else { z };
            }
        }
        Bi::Transform(kind, form) => transform(ctx, kind, form, a, &mut d, dw),
        Bi::Ctransform(has_from) => {
            let (from, to, v) = if has_from { (string(ctx, a[0]), string(ctx, a[1]), a[2]) } else { ("rgb".into(), string(ctx, a[0]), a[1]) };
            for i in 0..dw {
                let c = color::from_rgb(&to, color::to_rgb(&from, v3(ctx, v, i)));
                set_v3(&mut d, dw, i, c);
            }
        }
        Bi::ColorFrom => {
            let sp = string(ctx, a[0]);
            for i in 0..dw {
                set_v3(&mut d, dw, i, color::to_rgb(&sp, v3(ctx, a[1], i)));
            }
        }
        Bi::MatrixFrom => {
            let m_s = ctx.space(&string(ctx, a[0]));
            for i in 0..dw {
                let m = m_s * mat(ctx, a[1], i);
                set_mat(&mut d, dw, i, &m);
            }
        }
        Bi::Determinant => (0..dw).for_each(|i| d[i] = mat(ctx, a[0], i).determinant()),
        Bi::Translate | Bi::ScaleM | Bi::RotateM => {
            for i in 0..dw {
                let m = mat(ctx, a[0], i);
                let x = match f {
                    Bi::Translate => Mat4::from_translation(v3(ctx, a[1], i)),
                    Bi::ScaleM => Mat4::from_scale(v3(ctx, a[1], i)),
                    _ => Mat4::from_axis_angle(v3(ctx, a[2], i).normalize_or_zero(), f1(ctx, a[1], i)),
                };
                // RSL: the new transform applies before the existing one.
                set_mat(&mut d, dw, i, &(m * x));
            }
        }
        Bi::Du | Bi::Dv => {
            let along_v = f == Bi::Dv;
            for c in 0..dc {
                let p = deriv_plane(ctx, a[0], c, along_v);
                d[c * dw..(c + 1) * dw].copy_from_slice(&p[..dw]);
            }
        }
        Bi::Deriv => {
            let (bu, bv) = (deriv_plane(ctx, a[1], 0, false), deriv_plane(ctx, a[1], 0, true));
            for c in 0..dc {
                let (nu, nv) = (deriv_plane(ctx, a[0], c, false), deriv_plane(ctx, a[0], c, true));
                for i in 0..dw {
                    let x = if bu[i] != 0.0 { nu[i] / bu[i] } else { 0.0 };
                    let y = if bv[i] != 0.0 { nv[i] / bv[i] } else { 0.0 };
                    d[c * dw + i] = x + y;
                }
            }
        }
        Bi::Noise(3, oc) => {
            let pv = View::of(ctx, a[0]);
            let mask = if dw > 1 && !ctx.mask().all { Some(&ctx.mask().on) } else { None };
            for c in 0..oc as usize {
                let seed = c as u32 * 57;
                let out = &mut d[c * dw..(c + 1) * dw];
                // Four points at a time (the same values as one at a time).
                let whole = dw / 4 * 4;
                for i0 in (0..whole).step_by(4) {
                    let p: [_; 4] = std::array::from_fn(|l| pv.v(i0 + l));
                    let n = noise::snoise3x4(p.map(|q| q.x), p.map(|q| q.y), p.map(|q| q.z), seed);
                    for l in 0..4 {
                        out[i0 + l] = (0.5 + 0.5 * n[l]).clamp(0.0, 1.0);
                    }
                }
                for (i, o) in out.iter_mut().enumerate().skip(whole) {
                    let p = pv.v(i);
                    *o = (0.5 + 0.5 * noise::snoise3(p.x, p.y, p.z, seed)).clamp(0.0, 1.0);
                }
                if let Some(m) = mask {
                    for (o, &on) in out.iter_mut().zip(m.iter()) {
                        if !on {
                            *o = 0.0;
                        }
                    }
                }
            }
        }
        Bi::Noise(dims, oc) | Bi::Pnoise(dims, oc) | Bi::Cellnoise(dims, oc) => {
            let periodic = matches!(f, Bi::Pnoise(..));
            let cell = matches!(f, Bi::Cellnoise(..));
            let k = if periodic { a.len() / 2 } else { a.len() };
            let mask = if dw > 1 && !ctx.mask().all { Some(ctx.mask().on.clone()) } else { None };
            for i in 0..dw {
                if mask.as_ref().is_some_and(|m| !m[i]) {
                    // Points that are off still get a defined value.
                    for c in 0..oc as usize {
                        d[c * dw + i] = 0.0;
                    }
                    continue;
                }
                let p = noise_input(ctx, &a[..k], dims, i);
                let period = if periodic {
                    let q = noise_input(ctx, &a[k..], dims, i);
                    [q[0].round() as i32, q[1].round() as i32, q[2].round() as i32, q[3].round() as i32]
                } else {
                    [0; 4]
                };
                for c in 0..oc as usize {
                    let v = if cell {
                        noise::cellnoise(p, dims as usize, c as u32)
                    } else {
                        noise::noise(p, dims as usize, period, c as u32 * 57)
                    };
                    d[c * dw + i] = v;
                }
            }
        }
        Bi::Random(comps) => {
            let call = ctx.random_calls;
            ctx.random_calls += 1;
            for c in 0..comps as usize {
                for i in 0..dw {
                    d[c * dw + i] = noise::random(ctx.g.seed, i as u64, call * 3 + c as u64);
                }
            }
        }
        Bi::Spline { basis, array } => {
            let name: Arc<str> = if basis { string(ctx, a[0]) } else { "catmull-rom".into() };
            if spline::basis(&name).is_none() {
                ctx.env.services.message(&format!("shader {}: unknown spline basis \"{name}\"", ctx.shader.name));
            }
            let first = usize::from(basis);
            let t = a[first];
            let vals = &a[first + 1..];
            let mut buf = Vec::new();
            for c in 0..dc {
                for i in 0..dw {
                    buf.clear();
                    if array {
                        let r = vals[0];
                        let len = ctx.shader.regs[r].ty.len.unwrap_or(1);
                        let comps = ctx.shader.regs[r].ty.base.comps();
                        let w = ctx.frame.w[r];
                        for k in 0..len {
                            buf.push(ctx.frame.f[r][(k * comps + c.min(comps - 1)) * w + if w == 1 { 0 } else { i }]);
                        }
                    } else {
                        for &r in vals {
                            let p = plane(ctx, r, c);
                            buf.push(p[i.min(p.len() - 1)]);
                        }
                    }
                    d[c * dw + i] = spline::eval(&name, f1(ctx, t, i), &buf);
                }
            }
        }
        Bi::Ambient => {
            let lights = ctx.lights_at_p();
            let n = ctx.n;
            // The first ambient light writes the sum (a fill where it is
            // point-independent), later ones add to it.
            let mut first = true;
            for l in lights.iter().filter(|l| l.ambient) {
                for c in 0..3 {
                    let (dp, cl) = (&mut d[c * dw..(c + 1) * dw], &l.cl[c * n..c * n + dw]);
                    match (first, l.uniform && dw > 0) {
                        (true, true) => dp.fill(cl[0]),
                        (true, false) => dp.copy_from_slice(cl),
                        (false, _) => dp.iter_mut().zip(cl).for_each(|(o, &x)| *o += x),
                    }
                }
                first = false;
            }
            if first {
                d.fill(0.0);
            }
        }
        Bi::Diffuse | Bi::Specular | Bi::Phong => lighting(ctx, f, a, &mut d, dw),
        Bi::SpecularBrdf => {
            for i in 0..dw {
                let (l, nn, v, rough) = (v3(ctx, a[0], i), v3(ctx, a[1], i), v3(ctx, a[2], i), f1(ctx, a[3], i));
                let h = (l.normalize_or_zero() + v).normalize_or_zero();
                let s = nn.dot(h).max(0.0).powf(1.0 / rough.max(1e-4));
                set_v3(&mut d, dw, i, Vec3::splat(s));
            }
        }
        Bi::Trace => {
            d.fill(0.0);
            warn_once(ctx, "trace() and gather() have no ray tracer yet: rays miss (trace returns black)");
        }
        Bi::Match => {
            let (pat, subj) = (string(ctx, a[0]), string(ctx, a[1]));
            d[0] = f32::from(u8::from(regex_match(&pat, &subj)));
        }
        Bi::Message(m) => message(ctx, m, a, &mut d),
        Bi::TextureInfo => {
            let (name, query, out) = (string(ctx, a[0]), string(ctx, a[1]), a[2]);
            let v = ctx.env.services.texture_info(&name, &query);
            let ok = match v {
                Some(Value::Floats(v)) if ctx.shader.regs[out].ty.base != Base::String => {
                    let w = ctx.frame.w[out];
                    let comps = ctx.shader.regs[out].ty.floats();
                    if v.len() >= comps {
                        for c in 0..comps {
                            ctx.frame.f[out][c * w..(c + 1) * w].fill(v[c]);
                        }
                        true
                    } else {
                        false
                    }
                }
                Some(Value::Strings(v)) if ctx.shader.regs[out].ty.base == Base::String => {
                    if let Some(x) = v.into_iter().next() {
                        ctx.frame.s[out][0] = x;
                    }
                    true
                }
                _ => false,
            };
            d.fill(f32::from(u8::from(ok)));
        }
        Bi::Texture { comps, coords } => texture(ctx, comps as usize, coords as usize, a, &mut d, dw),
        Bi::Environment { comps } => {
            let name = string(ctx, a[0]);
            let chan = f1(ctx, a[1], 0).max(0.0) as usize;
            let mut out = [0.0f32; 3];
            let mut ok = true;
            for i in 0..dw {
                let dir = v3(ctx, a[2], i);
                ok &= ctx.env.services.environment(&name, chan, comps as usize, dir, &mut out[..comps as usize]);
                for c in 0..comps as usize {
                    d[c * dw + i] = out[c];
                }
            }
            if !ok {
                warn_once(ctx, &format!("environment(\"{name}\"): cannot read the map; using black"));
            }
        }
        Bi::Shadow => {
            let name = string(ctx, a[0]);
            let mut ok = true;
            for i in 0..dw {
                let p = v3(ctx, a[2], i);
                d[i] = match ctx.env.services.shadow(&name, p) {
                    Some(s) => s,
                    None => {
                        ok = false;
                        0.0
                    }
                };
            }
            if !ok {
                warn_once(ctx, &format!("shadow(\"{name}\"): cannot read the map; no shadow"));
            }
        }
        Bi::Bump => {
            let p = ctx.shader.global("P").map(|r| ctx.frame.read(r)).unwrap_or_default();
            for c in 0..3 {
                for i in 0..dw {
                    d[c * dw + i] = p.get(c * ctx.n + i).copied().unwrap_or(0.0);
                }
            }
        }
        Bi::Printf | Bi::Fresnel | Bi::SetComp | Bi::SetCompN(_) | Bi::SetMatComp | Bi::Format | Bi::Concat => {}
    }
    ctx.frame.f[dst] = d;
}

fn warn_once(ctx: &Ctx<'_>, msg: &str) {
    ctx.env.services.message(&format!("shader {}: {msg}", ctx.shader.name));
}

fn noise_input(ctx: &Ctx<'_>, a: &[usize], dims: u8, i: usize) -> [f32; 4] {
    match dims {
        1 => [f1(ctx, a[0], i), 0.0, 0.0, 0.0],
        2 => [f1(ctx, a[0], i), f1(ctx, a[1], i), 0.0, 0.0],
        3 => {
            let p = v3(ctx, a[0], i);
            [p.x, p.y, p.z, 0.0]
        }
        _ => {
            let p = v3(ctx, a[0], i);
            [p.x, p.y, p.z, f1(ctx, a[1], i)]
        }
    }
}

fn refract(i: Vec3, n: Vec3, eta: f32) -> Vec3 {
    let idotn = i.dot(n);
    let k = 1.0 - eta * eta * (1.0 - idotn * idotn);
    if k < 0.0 {
        Vec3::ZERO
    } else {
        eta * i - (eta * idotn + k.sqrt()) * n
    }
}

/// dP/du and dP/dv of a triple register at every point.
fn grad(ctx: &Ctx<'_>, r: usize) -> (Vec<Vec3>, Vec<Vec3>) {
    let n = ctx.n;
    let pu: Vec<Vec<f32>> = (0..3).map(|c| deriv_plane(ctx, r, c, false)).collect();
    let pv: Vec<Vec<f32>> = (0..3).map(|c| deriv_plane(ctx, r, c, true)).collect();
    let a = (0..n).map(|i| Vec3::new(pu[0][i], pu[1][i], pu[2][i])).collect();
    let b = (0..n).map(|i| Vec3::new(pv[0][i], pv[1][i], pv[2][i])).collect();
    (a, b)
}

fn apply(kind: XfKind, m: &Mat4, v: Vec3) -> Vec3 {
    match kind {
        XfKind::Point => m.project_point3(v),
        XfKind::Vector => m.transform_vector3(v),
        XfKind::Normal => m.inverse().transpose().transform_vector3(v),
    }
}

fn transform(ctx: &mut Ctx<'_>, kind: XfKind, form: XfForm, a: &[usize], d: &mut [f32], dw: usize) {
    let (m, v, per_point) = match form {
        XfForm::FromSpace => (Some(ctx.space(&string(ctx, a[0]))), a[1], false),
        XfForm::To => (Some(ctx.space(&string(ctx, a[0])).inverse()), a[1], false),
        XfForm::FromTo => {
            let from = ctx.space(&string(ctx, a[0]));
            let to = ctx.space(&string(ctx, a[1])).inverse();
            (Some(to * from), a[2], false)
        }
        XfForm::Matrix => (None, a[1], true),
        XfForm::FromMatrix => (None, a[2], true),
    };
    if let Some(m) = m {
        // One matrix for the grid: set up once (a normal's inverse
        // transpose too), then a tight loop.
        let mm = if kind == XfKind::Normal { m.inverse().transpose() } else { m };
        // An affine matrix's w is exactly 1: no division (same bits).
        let affine = mm.row(3) == glam::Vec4::new(0.0, 0.0, 0.0, 1.0);
        let pv = View::of(ctx, v);
        let mut o = Out3::of(d, dw);
        for i in 0..dw {
            let p = pv.v(i);
            let r = match kind {
                XfKind::Point if affine => mm.transform_point3(p),
                XfKind::Point => mm.project_point3(p),
                _ => mm.transform_vector3(p),
            };
            o.set(i, r);
        }
        return;
    }
    for i in 0..dw {
        let mm = match (m, form) {
            (Some(m), _) => m,
            (None, XfForm::Matrix) => mat(ctx, a[0], i),
            (None, _) => mat(ctx, a[1], i) * ctx.space(&string(ctx, a[0])).inverse(),
        };
        let _ = per_point;
        set_v3(d, dw, i, apply(kind, &mm, v3(ctx, v, i)));
    }
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn lighting<'c>(ctx: &mut Ctx<'c>, f: Bi, a: &[usize], d: &mut [f32], dw: usize) {
    let lights = ctx.lights_at_p();
    // The first light's loop writes `d`; later ones add to it.
    let mut first = true;
    let nv = View::of(ctx, a[0]);
    let (vv, kv) = if f == Bi::Diffuse { (nv, nv) } else { (View::of(ctx, a[1]), View::of(ctx, a[2])) };
    let mut o = Out3::of(d, dw);
    for l in lights.iter().filter(|l| !l.ambient) {
        let (lx, ly, lz) = (&l.ln[..dw], &l.ln[l.n..l.n + dw], &l.ln[2 * l.n..2 * l.n + dw]);
        let (cx, cy, cz) = (&l.cl[..dw], &l.cl[l.n..l.n + dw], &l.cl[2 * l.n..2 * l.n + dw]);
        // Varying N and V with a uniform roughness (the usual case): the
        // same formulas without branches, over planes, in vector lanes.
        let uniform_k = f == Bi::Diffuse || kv.planes(dw).is_none();
        if let (Some((nx, ny, nz)), Some((vx, vy, vz)), true, Bi::Diffuse | Bi::Specular) =
            (nv.planes(dw), vv.planes(dw), uniform_k, f)
        {
            let n = || nx.iter().zip(ny).zip(nz).map(|((x, y), z)| (*x, *y, *z));
            let keep = if std::mem::take(&mut first) { 0.0 } else { 1.0 };
            // A distant light's L and Cl are the same at every point: as
            // scalars the loop reads three planes fewer, and six registers
            // hold them.
            let splat = |x: &[f32], y: &[f32], z: &[f32]| std::iter::repeat((x[0], y[0], z[0]));
            if f == Bi::Diffuse {
                if l.uniform && dw > 0 {
                    diffuse_loop(&mut o, n(), splat(lx, ly, lz), splat(cx, cy, cz), keep);
                } else {
                    diffuse_loop(&mut o, n(), triples(lx, ly, lz), triples(cx, cy, cz), keep);
                }
            } else {
                let inv_rough = 1.0 / kv.f(0).max(1e-4);
                // A constant per compiled copy of this function.
                let fma = multiversion::target::target_cfg_f!(target_feature = "fma");
                let v = vx.iter().zip(vy).zip(vz).map(|((x, y), z)| (*x, *y, *z));
                if l.uniform && dw > 0 {
                    specular_loop(&mut o, n().zip(v), splat(lx, ly, lz), splat(cx, cy, cz), keep, inv_rough, fma);
                } else {
                    specular_loop(&mut o, n().zip(v), triples(lx, ly, lz), triples(cx, cy, cz), keep, inv_rough, fma);
                }
            }
            continue;
        }
        if std::mem::take(&mut first) {
            o.fill(0.0);
        }
        for i in 0..dw {
            let ld = Vec3::new(lx[i], ly[i], lz[i]);
            let nn = nv.v(i);
            let cosl = nn.dot(ld);
            // The lighting functions integrate over the hemisphere around
            // N (illuminance(P, N, PI/2)); unlit points have zero Cl.
            if cosl <= 0.0 {
                continue;
            }
            let k = match f {
                Bi::Diffuse => cosl,
                Bi::Specular => {
                    let h = (ld + vv.v(i)).normalize_or_zero();
                    let c = nn.dot(h);
                    if c <= 0.0 {
                        continue;
                    }
                    c.powf(1.0 / kv.f(i).max(1e-4))
                }
                _ => {
                    let v = vv.v(i);
                    let r = -v - 2.0 * (-v).dot(nn) * nn;
                    let c = r.dot(ld);
                    if c <= 0.0 {
                        continue;
                    }
                    c.powf(kv.f(i))
                }
            };
            o.x[i] += cx[i] * k;
            o.y[i] += cy[i] * k;
            o.z[i] += cz[i] * k;
        }
    }
    if first {
        o.fill(0.0);
    }
}

type Triple = (f32, f32, f32);

/// The points of three planes.
#[inline(always)]
fn triples<'a>(x: &'a [f32], y: &'a [f32], z: &'a [f32]) -> impl Iterator<Item = Triple> + 'a {
    x.iter().zip(y).zip(z).map(|((x, y), z)| (*x, *y, *z))
}

/// `o += Cl max(N . L, 0)` (or `=` where `keep` is 0) over the points.
#[inline(always)]
fn diffuse_loop(o: &mut Out3<'_>, n: impl Iterator<Item = Triple>, ld: impl Iterator<Item = Triple>, cl: impl Iterator<Item = Triple>, keep: f32) {
    let out = o.x.iter_mut().zip(o.y.iter_mut()).zip(o.z.iter_mut());
    for ((((ox, oy), oz), (nx, ny, nz)), ((lx, ly, lz), (cx, cy, cz))) in out.zip(n).zip(ld.zip(cl)) {
        let k = (nx * lx + ny * ly + nz * lz).max(0.0);
        (*ox, *oy, *oz) = (add_to(*ox, keep, cx * k), add_to(*oy, keep, cy * k), add_to(*oz, keep, cz * k));
    }
}

/// `o += Cl (N . H)^(1/roughness)` where lit (or `=` where `keep` is 0)
/// over the points (`nv`: N and V).
#[inline(always)]
fn specular_loop(
    o: &mut Out3<'_>,
    nv: impl Iterator<Item = (Triple, Triple)>,
    ld: impl Iterator<Item = Triple>,
    cl: impl Iterator<Item = Triple>,
    keep: f32,
    inv_rough: f32,
    fma: bool,
) {
    let out = o.x.iter_mut().zip(o.y.iter_mut()).zip(o.z.iter_mut());
    for ((((ox, oy), oz), ((nx, ny, nz), (vx, vy, vz))), ((lx, ly, lz), (cx, cy, cz))) in out.zip(nv).zip(ld.zip(cl)) {
        let cosl = nx * lx + ny * ly + nz * lz;
        let (hx, hy, hz) = (lx + vx, ly + vy, lz + vz);
        let c = (nx * hx + ny * hy + nz * hz) * inv_length_or_zero(hx, hy, hz);
        let p = pow_unit(c.clamp(f32::MIN_POSITIVE, 1.0), inv_rough, fma);
        let k = if cosl > 0.0 && c > 0.0 { p } else { 0.0 };
        (*ox, *oy, *oz) = (add_to(*ox, keep, cx * k), add_to(*oy, keep, cy * k), add_to(*oz, keep, cz * k));
    }
}

/// `acc + v` where `keep` is 1, `v` where it is 0, whatever `acc` holds
/// (a recycled buffer may hold anything, NaN included).
#[inline(always)]
fn add_to(acc: f32, keep: f32, v: f32) -> f32 {
    if keep == 0.0 {
        v
    } else {
        acc + v
    }
}

fn texture(ctx: &mut Ctx<'_>, comps: usize, coords: usize, a: &[usize], d: &mut [f32], dw: usize) {
    let name = string(ctx, a[0]);
    let chan = f1(ctx, a[1], 0).max(0.0) as usize;
    let (du, dv) = du_dv(ctx);
    let (s_reg, t_reg) = match coords {
        0 => (ctx.shader.global("s"), ctx.shader.global("t")),
        _ => (Some(a[2] as u32), Some(a[3] as u32)),
    };
    let read = |ctx: &Ctx<'_>, r: Option<u32>, name: &str| -> Vec<f32> {
        match r {
            Some(r) => ctx.frame.read(r),
            None => ctx.g.var(name).map(|v| v.to_vec()).unwrap_or_else(|| vec![0.0; ctx.n]),
        }
    };
    let s = read(ctx, s_reg, "s");
    let t = read(ctx, t_reg, "t");
    let width = |ctx: &Ctx<'_>, r: Option<u32>, i: usize| -> f32 {
        let Some(r) = r else { return 0.0 };
        let (a, b) = (deriv_plane(ctx, r as usize, 0, false), deriv_plane(ctx, r as usize, 0, true));
        a[i].abs() * du + b[i].abs() * dv
    };
    let mut out = [0.0f32; 3];
    let mut ok = true;
    let ws: Vec<f32> = if coords == 8 {
        (0..dw)
            .map(|i| {
                let ss = [a[2], a[4], a[6], a[8]].map(|r| f1(ctx, r, i));
                let ts = [a[3], a[5], a[7], a[9]].map(|r| f1(ctx, r, i));
                let fs = |v: [f32; 4]| v.iter().cloned().fold(f32::MIN, f32::max) - v.iter().cloned().fold(f32::MAX, f32::min);
                fs(ss).max(fs(ts))
            })
            .collect()
    } else {
        (0..dw).map(|i| width(ctx, s_reg, i).max(width(ctx, t_reg, i))).collect()
    };
    for i in 0..dw {
        let (si, ti) = if coords == 8 {
            let ss = [a[2], a[4], a[6], a[8]].map(|r| f1(ctx, r, i));
            let ts = [a[3], a[5], a[7], a[9]].map(|r| f1(ctx, r, i));
            (ss.iter().sum::<f32>() / 4.0, ts.iter().sum::<f32>() / 4.0)
        } else {
            (s[i.min(s.len() - 1)], t[i.min(t.len() - 1)])
        };
        ok &= ctx.env.services.texture(&name, chan, comps, si, ti, ws[i], &mut out[..comps]);
        for c in 0..comps {
            d[c * dw + i] = out[c];
        }
    }
    if !ok {
        warn_once(ctx, &format!("texture(\"{name}\"): cannot read the map; using black"));
    }
}

fn message(ctx: &mut Ctx<'_>, m: Msg, a: &[usize], d: &mut [f32]) {
    let name = string(ctx, a[0]);
    let out = a[1];
    let found: Option<Value> = match m {
        Msg::Lightsource => ctx.current_light.as_ref().and_then(|(lights, k)| {
            let lr = &lights[*k];
            let light = &ctx.env.lights[lr.index];
            light.shader.params.iter().find(|p| *p.name == *name).map(|p| {
                if p.ty.base == Base::String {
                    Value::Strings(lr.frame.s[p.reg as usize].clone())
                } else {
                    Value::Floats(lr.frame.read(p.reg))
                }
            })
        }),
        Msg::Surface | Msg::Displacement | Msg::Atmosphere => {
            let kind = match m {
                Msg::Surface => crate::ast::ShaderKind::Surface,
                Msg::Displacement => crate::ast::ShaderKind::Displacement,
                _ => crate::ast::ShaderKind::Volume,
            };
            ctx.env.peers.iter().find(|p| p.0 == kind).and_then(|(_, sh, fr)| {
                sh.params.iter().find(|p| *p.name == *name).map(|p| {
                    if p.ty.base == Base::String {
                        Value::Strings(fr.s[p.reg as usize].clone())
                    } else {
                        Value::Floats(fr.read(p.reg))
                    }
                })
            })
        }
        Msg::Attribute => ctx.env.services.attribute(&name),
        Msg::Option => ctx.env.services.option(&name),
        Msg::RendererInfo => match &*name {
            "renderer" => Some(Value::Strings(vec!["lichtspiel".into()])),
            "version" => Some(Value::Floats(vec![0.0, 1.0, 0.0, 0.0])),
            "versionstring" => Some(Value::Strings(vec![env!("CARGO_PKG_VERSION").into()])),
            _ => None,
        },
        Msg::Incident | Msg::Opposite => None,
    };
    let ok = match found {
        Some(Value::Strings(s)) if ctx.shader.regs[out].ty.base == Base::String => {
            let len = ctx.frame.s[out].len();
            for (k, x) in s.into_iter().take(len).enumerate() {
                ctx.frame.s[out][k] = x;
            }
            true
        }
        Some(Value::Floats(v)) if ctx.shader.regs[out].ty.base != Base::String => {
            let comps = ctx.shader.regs[out].ty.floats();
            let w = ctx.frame.w[out];
            let n = ctx.n;
            let o = &mut ctx.frame.f[out];
            if v.len() == comps * n && n > 0 {
                for c in 0..comps {
                    for i in 0..w {
                        o[c * w + i] = v[c * n + i];
                    }
                }
                true
            } else if v.len() >= comps {
                for c in 0..comps {
                    o[c * w..(c + 1) * w].fill(v[c]);
                }
                true
            } else {
                false
            }
        }
        _ => false,
    };
    d.fill(f32::from(u8::from(ok)));
}

fn call_void(ctx: &mut Ctx<'_>, f: Bi, a: &[usize]) {
    match f {
        Bi::Printf => {
            let n = ctx.n;
            let varying = a.iter().any(|&r| ctx.frame.w[r] > 1);
            let lanes: Vec<usize> = if varying { (0..n).filter(|&i| ctx.mask().on[i]).collect() } else { vec![0] };
            for i in lanes {
                let s = format_string(ctx, a, i);
                ctx.env.services.message(s.trim_end_matches('\n'));
            }
        }
        Bi::Fresnel => {
            let outs: Vec<usize> = a[3..].to_vec();
            let w = outs.iter().map(|&r| ctx.frame.w[r]).max().unwrap_or(1);
            for i in 0..w {
                let (ii, nn, eta) = (v3(ctx, a[0], i).normalize_or_zero(), v3(ctx, a[1], i).normalize_or_zero(), f1(ctx, a[2], i));
                let (kr, kt) = fresnel(ii, nn, eta);
                let r = ii - 2.0 * ii.dot(nn) * nn;
                let t = refract(ii, nn, eta);
                for (k, &o) in outs.iter().enumerate() {
                    let ow = ctx.frame.w[o];
                    if ow == 1 && i > 0 {
                        continue;
                    }
                    let j = if ow == 1 { 0 } else { i };
                    match k {
                        0 => ctx.frame.f[o][j] = kr,
                        1 => ctx.frame.f[o][j] = kt,
                        2 => set_v3(&mut ctx.frame.f[o], ow, j, r),
                        _ => set_v3(&mut ctx.frame.f[o], ow, j, t.normalize_or_zero()),
                    }
                }
            }
        }
        Bi::SetComp | Bi::SetCompN(_) => {
            let o = a[0];
            let w = ctx.frame.w[o];
            for i in 0..w {
                let (k, val) = match f {
                    Bi::SetCompN(c) => (c as usize, f1(ctx, a[1], i)),
                    _ => ((f1(ctx, a[1], i).max(0.0) as usize).min(2), f1(ctx, a[2], i)),
                };
                ctx.frame.f[o][k * w + i] = val;
            }
        }
        Bi::SetMatComp => {
            let o = a[0];
            let w = ctx.frame.w[o];
            for i in 0..w {
                let (r, c) = ((f1(ctx, a[1], i).max(0.0) as usize).min(3), (f1(ctx, a[2], i).max(0.0) as usize).min(3));
                let v = f1(ctx, a[3], i);
                ctx.frame.f[o][(r * 4 + c) * w + i] = v;
            }
        }
        _ => {}
    }
}

fn call_string(ctx: &mut Ctx<'_>, f: Bi, a: &[usize]) -> String {
    match f {
        Bi::Format => format_string(ctx, a, 0),
        Bi::Concat => a.iter().map(|&r| string(ctx, r).to_string()).collect(),
        _ => String::new(),
    }
}

fn fresnel(i: Vec3, n: Vec3, eta: f32) -> (f32, f32) {
    let c = (-i.dot(n)).abs();
    let g2 = 1.0 / (eta * eta) - 1.0 + c * c;
    if g2 < 0.0 {
        return (1.0, 0.0);
    }
    let g = g2.sqrt();
    let a = (g - c) / (g + c);
    let b = (c * (g + c) - 1.0) / (c * (g - c) + 1.0);
    let kr = (0.5 * a * a * (1.0 + b * b)).clamp(0.0, 1.0);
    (kr, 1.0 - kr)
}

/// printf/format with %f %g %e %d %i %s %c %p %x and %m, at point `i`.
fn format_string(ctx: &Ctx<'_>, a: &[usize], i: usize) -> String {
    let fmt = string(ctx, a[0]);
    let mut out = String::new();
    let mut next = 1;
    let mut chars = fmt.chars().peekable();
    while let Some(c) = chars.next() {
        if c != '%' {
            out.push(c);
            continue;
        }
        let mut spec = String::new();
        while let Some(&d) = chars.peek() {
            if d.is_ascii_digit() || d == '.' || d == '-' || d == '+' {
                spec.push(d);
                chars.next();
            } else {
                break;
            }
        }
        let Some(conv) = chars.next() else { break };
        if conv == '%' {
            out.push('%');
            continue;
        }
        let Some(&r) = a.get(next) else {
            out.push('%');
            out.push(conv);
            continue;
        };
        next += 1;
        let prec: Option<usize> = spec.split('.').nth(1).and_then(|p| p.parse().ok());
        let num = |x: f32| match (conv, prec) {
            ('d' | 'i', _) => format!("{}", x as i64),
            (_, Some(p)) => format!("{x:.p$}"),
            _ => format!("{x}"),
        };
        let ty = ctx.shader.regs[r].ty;
        let text = if ty.base == Base::String {
            string(ctx, r).to_string()
        } else if ty.floats() == 1 {
            num(f1(ctx, r, i))
        } else {
            let w = ctx.frame.w[r];
            let j = if w == 1 { 0 } else { i };
            (0..ty.floats()).map(|k| num(ctx.frame.f[r][k * w + j])).collect::<Vec<_>>().join(" ")
        };
        out.push_str(&text);
    }
    out
}

/// A small regular-expression matcher (`.`, `*`, `^`, `$`, literals), as
/// `match()` needs: true when `pat` matches somewhere in `s`.
pub fn regex_match(pat: &str, s: &str) -> bool {
    let p: Vec<char> = pat.chars().collect();
    let t: Vec<char> = s.chars().collect();
    if p.first() == Some(&'^') {
        return match_here(&p[1..], &t);
    }
    (0..=t.len()).any(|k| match_here(&p, &t[k..]))
}

fn match_here(p: &[char], t: &[char]) -> bool {
    if p.is_empty() {
        return true;
    }
    if p.len() >= 2 && p[1] == '*' {
        let mut k = 0;
        loop {
            if match_here(&p[2..], &t[k..]) {
                return true;
            }
            if k < t.len() && (p[0] == '.' || p[0] == t[k]) {
                k += 1;
            } else {
                return false;
            }
        }
    }
    if p[0] == '$' && p.len() == 1 {
        return t.is_empty();
    }
    !t.is_empty() && (p[0] == '.' || p[0] == t[0]) && match_here(&p[1..], &t[1..])
}

