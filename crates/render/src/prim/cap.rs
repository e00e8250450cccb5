//! A whole sphere laid out by what the camera sees of it: two caps, the
//! near and the far side of its silhouette, each a grid even on screen.
//!
//! A sphere's own lattice is even in longitude and latitude: on screen its
//! micropolygons shrink towards the poles and the silhouette, so that
//! dicing to the ShadingRate at the largest makes most of them far
//! smaller (a sphere seen from 60 degrees off its axis averages about 40%
//! of the rate). Seen from the eye, a sphere is a disk; each cap maps the
//! unit square onto that disk with the concentric map (Shirley and Chiu
//! 1997, equal area) and the disk onto the sphere along the eye's rays, so
//! that its micropolygons are of almost equal area on screen. The two caps
//! meet on the silhouette circle, where their edge vertices are the same
//! points bit for bit (the far cap is the near one's formula with its
//! parameters swapped, so the same edge parameters give the same points),
//! so there is no crack between them.
//!
//! The caps change only how the sphere is laid out, so the renderer uses
//! them only where no shader can tell: whole spheres without displacement
//! whose shaders read none of u, v, s, t, du, dv, dPdu, dPdv
//! ([`sl::Compiled::parametric`]); see the hider.

use crate::grid::V3s;
use crate::math::{Bound3, Mat4, Vec3};
use crate::prim::{Piece, Surface, SurfacePoint, SurfaceVar};

/// One cap of a sphere of radius `radius` about the object-space origin
/// (see the module's documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct SphereCap {
    radius: f32,
    /// From the eye towards the centre (object space, unit length).
    axis: Vec3,
    /// The disk's axes, `e1 x e2 = -axis` (the near cap's outward normal
    /// at its middle).
    e1: Vec3,
    e2: Vec3,
    /// Perspective: the tangent of the silhouette cone's half angle and the
    /// eye's distance from the centre. Orthographic: both zero.
    tan_b: f32,
    dist: f32,
    /// The far cap.
    back: bool,
    /// Vertices along each side of its grid (the same for both caps).
    pub n: usize,
    bound: Bound3,
    vars: Vec<SurfaceVar>,
}

/// `(sin x, cos x)` for `|x| <= pi / 4`, by their Taylor series to the
/// terms below 2e-9 there (within an ulp or two of the library's, and
/// several times faster).
#[inline(always)]
fn sin_cos_quarter(x: f32) -> (f32, f32) {
    let x2 = x * x;
    let s = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362_880.0)))));
    let c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 + x2 * (-1.0 / 3_628_800.0)))));
    (s, c)
}

/// The concentric map of `(sx, sy)` in `[-1, 1]^2` onto the unit disk,
/// written without branches (selects), so that loops over a lattice row
/// run in vector code.
#[inline(always)]
fn concentric(sx: f32, sy: f32) -> (f32, f32) {
    use std::f32::consts::FRAC_PI_4;
    // Angle pi/4 sy/sx from the x axis at radius sx, or pi/2 - pi/4 sx/sy
    // at radius sy; (0, 0) at the middle.
    let major = sx.abs() >= sy.abs();
    let (num, den) = if major { (sy, sx) } else { (sx, sy) };
    let ratio = if den == 0.0 { 0.0 } else { num / den };
    let (s, c) = sin_cos_quarter(FRAC_PI_4 * ratio);
    if major {
        (sx * c, sx * s)
    } else {
        (sy * s, sy * c)
    }
}

/// A lattice's positions and tangents (see [`Surface::eval_lattice_planes`]).
type Planes = (V3s, V3s, V3s, V3s);

impl SphereCap {
    /// The near and far caps of `radius` (positive) seen from the eye that
    /// `object_from_camera` places in object space (`perspective`: the
    /// camera's origin; else looking along its z axis), with `n` vertices
    /// a side; `None` when the eye is within 0.1% of the sphere.
    pub fn pair(radius: f32, object_from_camera: &Mat4, perspective: bool, n: usize, vars: &[SurfaceVar]) -> Option<[SphereCap; 2]> {
        if radius.is_nan() || radius <= 0.0 || n < 2 {
            return None;
        }
        let (axis, tan_b, dist) = if perspective {
            let eye = object_from_camera.transform_point3(Vec3::ZERO);
            let d = eye.length();
            if !d.is_finite() || d <= radius * 1.001 {
                return None;
            }
            (-eye / d, radius / ((d - radius) * (d + radius)).sqrt(), d)
        } else {
            let a = object_from_camera.transform_vector3(Vec3::Z).normalize_or_zero();
            if a == Vec3::ZERO {
                return None;
            }
            (a, 0.0, 0.0)
        };
        let e1 = axis.any_orthonormal_vector();
        let e2 = e1.cross(axis);
        // The silhouette's plane: p . axis = -r^2 / d (0 orthographic).
        let offset = if perspective { -radius * radius / dist } else { 0.0 };
        let make = |back| SphereCap {
            radius,
            axis,
            e1,
            e2,
            tan_b,
            dist,
            back,
            n,
            bound: cap_bound(radius, axis, offset, back),
            vars: vars.to_vec(),
        };
        Some([make(false), make(true)])
    }

    /// `m` points evenly around the silhouette circle, where the caps
    /// meet (object space).
    pub fn silhouette(&self, m: usize) -> impl Iterator<Item = Vec3> + '_ {
        let (k, d) = (self.tan_b, self.dist);
        let (a, b) = if k > 0.0 { (-(d * k * k) / (1.0 + k * k), k * d / (1.0 + k * k)) } else { (0.0, self.radius) };
        (0..m).map(move |i| {
            let (y, x) = (std::f32::consts::TAU * i as f32 / m as f32).sin_cos();
            self.axis * a + (self.e1 * x + self.e2 * y) * b
        })
    }

    /// Position at `(u, v)` (see the module's documentation).
    #[inline(always)]
    fn position(&self, u: f32, v: f32) -> [f32; 3] {
        // The far cap swaps its parameters: a reflection, which turns its
        // normal outwards too, and its edge vertices are the near cap's.
        let (p, q) = if self.back { (v, u) } else { (u, v) };
        let (x, y) = concentric(2.0 * p - 1.0, 2.0 * q - 1.0);
        let r = self.radius;
        let rho2 = (x * x + y * y).min(1.0);
        // On the square's edge the point is on the silhouette exactly.
        let edge = (p == 0.0) | (p == 1.0) | (q == 0.0) | (q == 1.0);
        let h = if edge { 0.0 } else { (1.0 - rho2).sqrt() };
        let sigma = if self.back { -1.0 } else { 1.0 };
        // p = a * axis + b * (x e1 + y e2): along the eye's ray through
        // the disk point, the near or far root (written about the centre,
        // which keeps its precision far from the eye).
        let (k, d) = (self.tan_b, self.dist);
        let (a, b) = if k > 0.0 {
            let inv = 1.0 / (1.0 + k * k * rho2);
            (-(sigma * r * h + d * k * k * rho2) * inv, k * (d - sigma * r * h) * inv)
        } else {
            (-sigma * r * h, r)
        };
        let (e1, e2, ax) = (self.e1, self.e2, self.axis);
        let w = [e1.x * x + e2.x * y, e1.y * x + e2.y * y, e1.z * x + e2.z * y];
        [ax.x * a + w[0] * b, ax.y * a + w[1] * b, ax.z * a + w[2] * b]
    }

    /// Two tangents at `pos` whose cross product is the outward unit
    /// normal (see `Surface for SphereCap`), and that cross product (what
    /// glam's `any_orthonormal_vector` and `cross` give, written out).
    #[inline(always)]
    fn tangents(&self, pos: [f32; 3]) -> ([f32; 3], [f32; 3], [f32; 3]) {
        let r = self.radius;
        let n = [pos[0] / r, pos[1] / r, pos[2] / r];
        let sign = n[2].signum();
        let a = -1.0 / (sign + n[2]);
        let b = n[0] * n[1] * a;
        let t = [b, sign + n[1] * n[1] * a, -n[1]];
        let cross = |p: [f32; 3], q: [f32; 3]| [p[1] * q[2] - q[1] * p[2], p[2] * q[0] - q[2] * p[0], p[0] * q[1] - q[0] * p[1]];
        let t2 = cross(n, t);
        (t, t2, cross(t, t2))
    }

    /// Position, and with `tangents` the tangents of [`Surface::eval`], at
    /// `(u, v)`.
    #[inline]
    fn at(&self, u: f32, v: f32, tangents: bool) -> SurfacePoint {
        let p = self.position(u, v);
        if !tangents {
            return SurfacePoint { p: Vec3::from_array(p), ..Default::default() };
        }
        let (t, t2, _) = self.tangents(p);
        SurfacePoint { p: Vec3::from_array(p), dpdu: Vec3::from_array(t), dpdv: Vec3::from_array(t2) }
    }

    /// The lattice `us` x `vs` (row after row) as planes: positions, and
    /// with `tangents` the two tangents and their cross product. Loops
    /// over plain arrays, in vector code; the same values as [`Self::at`].
    fn lattice_planes(&self, us: &[f32], vs: &[f32], tangents: bool) -> Planes {
        lattice_planes_mv(self, us, vs, tangents)
    }

    #[inline(always)]
    fn lattice_planes_body(&self, us: &[f32], vs: &[f32], tangents: bool) -> Planes {
        // The lattice in runs of up to 64 points across its rows (which are
        // short for vectors): their parameters first, then one loop.
        const RUN: usize = 64;
        let n = us.len() * vs.len();
        let mut p = V3s::zeros(n);
        let (mut uu, mut vv) = ([0.0f32; RUN], [0.0f32; RUN]);
        let mut params = vs.iter().flat_map(|&v| us.iter().map(move |&u| (u, v)));
        for start in (0..n).step_by(RUN) {
            let m = RUN.min(n - start);
            for (k, (u, v)) in (0..m).zip(params.by_ref()) {
                (uu[k], vv[k]) = (u, v);
            }
            let (x, y, z) = p.xyz_mut();
            let (x, y, z) = (&mut x[start..start + m], &mut y[start..start + m], &mut z[start..start + m]);
            for k in 0..m {
                [x[k], y[k], z[k]] = self.position(uu[k], vv[k]);
            }
        }
        if !tangents {
            return (p, V3s::default(), V3s::default(), V3s::default());
        }
        let mut t = V3s::zeros(n);
        let mut t2 = V3s::zeros(n);
        let mut ng = V3s::zeros(n);
        {
            let (px, py, pz) = p.xyz();
            let ((tx, ty, tz), (sx, sy, sz), (nx, ny, nz)) = (t.xyz_mut(), t2.xyz_mut(), ng.xyz_mut());
            for k in 0..n {
                let (a, b, c) = self.tangents([px[k], py[k], pz[k]]);
                [tx[k], ty[k], tz[k]] = a;
                [sx[k], sy[k], sz[k]] = b;
                [nx[k], ny[k], nz[k]] = c;
            }
        }
        (p, t, t2, ng)
    }
}

// Compiled twice, for the x86-64 baseline and with AVX2 and FMA (as the
// hider's loops are): eight points to a vector. The same values bit for bit:
// Rust fuses no multiply and add by itself.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn lattice_planes_mv(cap: &SphereCap, us: &[f32], vs: &[f32], tangents: bool) -> Planes {
    cap.lattice_planes_body(us, vs, tangents)
}

/// The box of the cap of the sphere of radius `r` about the origin cut by
/// the plane `p . axis = offset`: the near side (`p . axis <= offset`) or
/// the far one, a little widened for rounding.
fn cap_bound(r: f32, axis: Vec3, offset: f32, back: bool) -> Bound3 {
    // The silhouette circle: centre axis * offset, radius rc.
    let rc = (r * r - offset * offset).max(0.0).sqrt();
    let inside = |dir: f32| {
        // Whether r * e (dir = e . axis) lies on the cap's side.
        let s = r * dir;
        if back {
            s >= offset
        } else {
            s <= offset
        }
    };
    let mut lo = [0.0f32; 3];
    let mut hi = [0.0f32; 3];
    for i in 0..3 {
        let c = axis[i];
        let spread = rc * (1.0 - c * c).max(0.0).sqrt();
        hi[i] = if inside(c) { r } else { (offset * c + spread).min(r) };
        lo[i] = if inside(-c) { -r } else { (offset * c - spread).max(-r) };
    }
    let pad = 1e-4 * r;
    Bound3 {
        min: Vec3::from_array(lo) - Vec3::splat(pad),
        max: Vec3::from_array(hi) + Vec3::splat(pad),
    }
}

/// A cap's `dpdu` and `dpdv` are not its derivatives but two tangents
/// whose cross product is the sphere's outward unit normal, exactly (also on
/// the silhouette, where the derivatives are infinite): they make Ng and,
/// with no `N`, N. The shaders a cap is given cannot read dPdu, dPdv, du
/// or dv ([`sl::Compiled::parametric`]); their derivatives (`Du`, `Dv`,
/// `area`, `calculatenormal`) are differences over the grid.
impl Surface for SphereCap {
    fn bound(&self, piece: &Piece) -> Bound3 {
        if *piece == Piece::WHOLE {
            self.bound
        } else {
            let r = self.radius * (1.0 + 1e-4);
            Bound3 { min: Vec3::splat(-r), max: Vec3::splat(r) }
        }
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        self.at(u, v, true)
    }

    fn eval_positions(&self, us: &[f32], vs: &[f32], out: &mut Vec<Vec3>) {
        let (p, ..) = self.lattice_planes(us, vs, false);
        out.clear();
        out.extend((0..p.len()).map(|k| p.get(k)));
    }

    fn eval_lattice_planes(&self, us: &[f32], vs: &[f32]) -> Option<Planes> {
        Some(self.lattice_planes(us, vs, true))
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prim::dice::lattice_uv;

    fn caps(perspective: bool) -> [SphereCap; 2] {
        // An eye 7 units off, at an angle to every axis.
        // (The camera's z axis looks at the centre.)
        let eye = Vec3::new(3.0, -5.0, 4.0);
        let z = -eye.normalize();
        let x = z.cross(Vec3::new(0.2, 0.1, 1.0)).normalize();
        let object_from_camera = Mat4::from_cols(x.extend(0.0), z.cross(x).extend(0.0), z.extend(0.0), eye.extend(1.0));
        SphereCap::pair(1.5, &object_from_camera, perspective, 9, &[]).expect("the eye is outside")
    }

    fn lattice(c: &SphereCap) -> Vec<(f32, f32)> {
        (0..c.n).flat_map(|j| (0..c.n).map(move |i| lattice_uv(&Piece::WHOLE, c.n, c.n, i, j))).collect()
    }

    #[test]
    fn quarter_sine_and_cosine_match_the_library() {
        for i in -1000..=1000 {
            let x = std::f32::consts::FRAC_PI_4 * i as f32 / 1000.0;
            let (s, c) = sin_cos_quarter(x);
            assert!((s - x.sin()).abs() <= 2.0 * f32::EPSILON && (c - x.cos()).abs() <= 2.0 * f32::EPSILON, "{x}");
        }
    }

    #[test]
    fn the_silhouette_is_where_the_eye_sees_the_sphere_edge_on() {
        let eye = Vec3::new(3.0, -5.0, 4.0);
        for c in caps(true) {
            for p in c.silhouette(12) {
                assert!((p.length() - 1.5).abs() < 1e-5, "{p}");
                // The ray from the eye touches the sphere there.
                assert!((eye - p).normalize().dot(p / 1.5).abs() < 1e-5, "{p}");
            }
        }
    }

    #[test]
    fn caps_lie_on_the_sphere_within_their_bounds() {
        for perspective in [true, false] {
            for c in caps(perspective) {
                for (u, v) in lattice(&c) {
                    let p = c.eval(u, v).p;
                    assert!((p.length() - 1.5).abs() < 1e-5, "{p} at ({u}, {v})");
                    let b = c.bound(&Piece::WHOLE);
                    assert!(p.cmpge(b.min).all() && p.cmple(b.max).all(), "{p} outside {b:?}");
                }
            }
        }
    }

    #[test]
    fn caps_share_their_edge_vertices_bit_for_bit() {
        for perspective in [true, false] {
            let [front, back] = caps(perspective);
            let n = front.n;
            for k in 0..n {
                for (i, j) in [(k, 0), (k, n - 1), (0, k), (n - 1, k)] {
                    let (u, v) = lattice_uv(&Piece::WHOLE, n, n, i, j);
                    // The far cap's vertex (j, i) is the near cap's (i, j).
                    let (bu, bv) = lattice_uv(&Piece::WHOLE, n, n, j, i);
                    assert_eq!(front.eval(u, v).p.to_array().map(f32::to_bits), back.eval(bu, bv).p.to_array().map(f32::to_bits));
                }
            }
        }
    }

    #[test]
    fn the_near_cap_faces_the_eye_and_both_normals_point_out() {
        let eye = Vec3::new(3.0, -5.0, 4.0);
        let [front, back] = caps(true);
        for (u, v) in lattice(&front) {
            if u == 0.0 || u == 1.0 || v == 0.0 || v == 1.0 {
                continue;
            }
            for (c, near) in [(&front, true), (&back, false)] {
                let sp = c.eval(u, v);
                let ng = sp.dpdu.cross(sp.dpdv);
                assert!(ng.dot(sp.p) > 0.0, "inward normal at ({u}, {v})");
                // A point on the near side sees the eye from above its
                // tangent plane.
                assert_eq!((eye - sp.p).dot(sp.p) > 0.0, near, "({u}, {v})");
            }
        }
    }

    #[test]
    fn tangents_give_the_outward_unit_normal() {
        for perspective in [true, false] {
            for c in caps(perspective) {
                for (u, v) in lattice(&c) {
                    let sp = c.eval(u, v);
                    let ng = sp.dpdu.cross(sp.dpdv);
                    assert!((ng - sp.p / 1.5).length() < 1e-5, "{ng} at {}", sp.p);
                }
            }
        }
    }

    #[test]
    fn micropolygons_are_of_almost_equal_area_seen_from_the_eye() {
        // Orthographic: the projected area of each lattice cell, along the
        // axis, is the disk's (pi r^2) over the cells, within 15%.
        let [front, _] = caps(false);
        let n = front.n;
        let proj = |p: Vec3| (p.dot(front.e1), p.dot(front.e2));
        let at = |i: usize, j: usize| {
            let (u, v) = lattice_uv(&Piece::WHOLE, n, n, i, j);
            proj(front.eval(u, v).p)
        };
        let mean = std::f32::consts::PI * 1.5 * 1.5 / ((n - 1) * (n - 1)) as f32;
        let mut total = 0.0;
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let q = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                let a = 0.5 * (0..4).map(|k| q[k].0 * q[(k + 1) % 4].1 - q[(k + 1) % 4].0 * q[k].1).sum::<f32>();
                total += a.abs();
                assert!((a.abs() / mean - 1.0).abs() < 0.15 || i == 0 || j == 0 || i == n - 2 || j == n - 2, "cell ({i}, {j}): {a} vs {mean}");
            }
        }
        // The cells tile the inscribed polygon of 4 (n - 1) sides.
        let m = 4.0 * (n - 1) as f32;
        let polygon = 0.5 * m * 1.5 * 1.5 * (std::f32::consts::TAU / m).sin();
        assert!((total / polygon - 1.0).abs() < 1e-3, "{total} vs {polygon}");
    }
}
