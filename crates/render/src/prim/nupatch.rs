//! Non-uniform rational B-spline patches (RISpec 3.2 section 5.2,
//! `NuPatch`): any order, any knot vectors, drawn over the sub-range
//! `[umin, umax] x [vmin, vmax]` of the knots.
//!
//! The surface's `(u, v)` in `[0, 1]^2` maps linearly onto that range
//! (`U = umin + u * (umax - umin)`), so dP/du is dP/dU times the range.
//! P is evaluated with the B-spline basis functions and their first
//! derivatives (Piegl & Tiller A2.2, A2.3), rationally when "Pw" is given.
//! The bound of a piece is, span by span, the hull of the span's
//! polynomial restricted to the piece in Bezier form (by blossoming the
//! span's control points), projected from homogeneous coordinates; this
//! needs positive weights, which are required.
//!
//! Variables: vertex-class values interpolate like P (rationally);
//! varying values sit at the knots `uknot[uorder-1] ..= uknot[nu]` and
//! interpolate bilinearly in knot space; uniform values are one per span
//! (empty spans included, as RISpec counts them).

use rib::Request;

use crate::math::{Bound3, Vec3, Vec4};
use crate::prim::patch::{blend, pad_bound, project, take_positions, Enc, Layout, Positions};
use crate::prim::vars::{collect_vars, PrimError};
use crate::prim::{BuildContext, ClassCounts, Piece, Shape, Surface, SurfacePoint, SurfaceVar};

/// Highest order supported.
pub const MAX_ORDER: usize = 16;

/// One direction of a NURBS: knots, order and the drawn range.
#[derive(Clone, Debug, PartialEq)]
pub struct Knots {
    order: usize,
    n: usize,
    k: Vec<f32>,
    min: f32,
    max: f32,
}

impl Knots {
    /// Checks and builds one direction: `n` control points of `order`.
    pub fn new(n: i32, order: i32, k: &[f32], min: f32, max: f32, dir: &str) -> Result<Knots, PrimError> {
        let err = |m: String| Err(PrimError::Invalid(format!("NuPatch: {m}")));
        if order < 1 || order as usize > MAX_ORDER {
            return err(format!("{dir}order is {order}; it must be between 1 and {MAX_ORDER}"));
        }
        if n < order {
            return err(format!("n{dir} is {n}, less than the order {order}"));
        }
        let (n, order) = (n as usize, order as usize);
        if k.len() != n + order {
            return err(format!("{dir}knot has {} values; n{dir} + {dir}order = {} needed", k.len(), n + order));
        }
        if k.iter().any(|x| !x.is_finite()) || k.windows(2).any(|w| w[1] < w[0]) {
            return err(format!("{dir}knot must be finite and non-decreasing"));
        }
        let (lo, hi) = (k[order - 1], k[n]);
        if min >= max || min.is_nan() || max.is_nan() {
            return err(format!("{dir}min ({min}) must be less than {dir}max ({max})"));
        }
        let tol = 1e-5 * (hi - lo).abs().max(lo.abs()).max(hi.abs()).max(1e-30);
        if min < lo - tol || max > hi + tol {
            return err(format!("[{dir}min, {dir}max] = [{min}, {max}] lies outside the knot range [{lo}, {hi}]"));
        }
        let (min, max) = (min.max(lo), max.min(hi));
        if min >= max || min.is_nan() || max.is_nan() {
            return err(format!("[{dir}min, {dir}max] is empty"));
        }
        Ok(Knots { order, n, k: k.to_vec(), min, max })
    }

    fn degree(&self) -> usize {
        self.order - 1
    }

    /// Spans (segments), empty ones included.
    fn nseg(&self) -> usize {
        self.n - self.order + 1
    }

    /// The knot parameter of global `x` in [0, 1].
    #[inline]
    fn param(&self, x: f32) -> f32 {
        (self.min + x.clamp(0.0, 1.0) * (self.max - self.min)).clamp(self.min, self.max)
    }

    /// The non-empty span `i` with `k[i] <= t < k[i+1]` (the last one at
    /// the end of the range).
    #[inline]
    fn span(&self, t: f32) -> usize {
        let p = self.degree();
        let n = self.n;
        if t >= self.k[n] {
            let mut i = n - 1;
            while i > p && self.k[i] >= self.k[i + 1] {
                i -= 1;
            }
            return i;
        }
        if t <= self.k[p] {
            let mut i = p;
            while i + 1 < n && self.k[i] >= self.k[i + 1] {
                i += 1;
            }
            return i;
        }
        let (mut lo, mut hi) = (p, n);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if t < self.k[mid] {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        lo
    }

    /// The `order` non-zero basis functions on `span` at `t` and their
    /// derivatives with respect to `t`.
    #[inline]
    fn basis(&self, span: usize, t: f32) -> ([f32; MAX_ORDER], [f32; MAX_ORDER]) {
        let p = self.degree();
        let k = &self.k;
        let mut nb = [0.0f32; MAX_ORDER];
        let mut left = [0.0f32; MAX_ORDER];
        let mut right = [0.0f32; MAX_ORDER];
        let mut low = [0.0f32; MAX_ORDER];
        nb[0] = 1.0;
        for j in 1..=p {
            if j == p {
                low = nb;
            }
            left[j] = t - k[span + 1 - j];
            right[j] = k[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                let temp = nb[r] / (right[r + 1] + left[j - r]);
                nb[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            nb[j] = saved;
        }
        let mut d = [0.0f32; MAX_ORDER];
        if p > 0 {
            let pf = p as f32;
            for (kk, dk) in d.iter_mut().enumerate().take(p + 1) {
                let i = span - p + kk;
                let mut x = 0.0;
                if kk >= 1 {
                    x += low[kk - 1] / (k[i + p] - k[i]);
                }
                if kk < p {
                    x -= low[kk] / (k[i + p + 1] - k[i + 1]);
                }
                *dk = pf * x;
            }
        }
        (nb, d)
    }

    /// The non-empty spans meeting `[t0, t1]`, with the part of each.
    fn spans(&self, t0: f32, t1: f32) -> Vec<(usize, f64, f64)> {
        let (s0, s1) = (self.span(t0), self.span(t1));
        (s0..=s1)
            .filter(|&s| self.k[s] < self.k[s + 1])
            .map(|s| (s, t0.max(self.k[s]) as f64, t1.min(self.k[s + 1]) as f64))
            .collect()
    }

    /// `C[m * order + j]`: the Bezier points of span `s` restricted to
    /// `[a, b]` are `Q_m = sum_j C[m][j] P_{s-p+j}` (blossoming).
    fn bezier(&self, s: usize, a: f64, b: f64) -> Vec<f64> {
        let p = self.degree();
        let o = self.order;
        let mut c = vec![0.0f64; o * o];
        let mut d = vec![0.0f64; o * o]; // d[jj * o + j]: coefficient of P_j in the running point jj
        for m in 0..o {
            d.fill(0.0);
            for jj in 0..o {
                d[jj * o + jj] = 1.0;
            }
            for r in 1..=p {
                let tr = if r <= p - m { a } else { b };
                for jj in (r..=p).rev() {
                    let lo = self.k[s - p + jj] as f64;
                    let hi = self.k[s + jj + 1 - r] as f64;
                    let alpha = (tr - lo) / (hi - lo);
                    for j in 0..o {
                        d[jj * o + j] = (1.0 - alpha) * d[(jj - 1) * o + j] + alpha * d[jj * o + j];
                    }
                }
            }
            c[m * o..(m + 1) * o].copy_from_slice(&d[p * o..(p + 1) * o]);
        }
        c
    }
}

/// A NURBS patch.
#[derive(Clone, Debug, PartialEq)]
pub struct NuPatch {
    u: Knots,
    v: Knots,
    /// `nu * nv` homogeneous control points, u fastest.
    cp: Vec<Vec4>,
    rational: bool,
    layout: Layout,
    vars: Vec<SurfaceVar>,
}

impl NuPatch {
    fn counts_of(u: &Knots, v: &Knots) -> ClassCounts {
        let varying = (u.nseg() + 1) * (v.nseg() + 1);
        ClassCounts { uniform: u.nseg() * v.nseg(), varying, vertex: u.n * v.n, facevarying: varying }
    }

    #[inline]
    fn eval_h(&self, u: f32, v: f32) -> (Vec4, Vec4, Vec4) {
        let (tu, tv) = (self.u.param(u), self.v.param(v));
        let (su, sv) = (self.u.span(tu), self.v.span(tv));
        let (bu, dbu) = self.u.basis(su, tu);
        let (bv, dbv) = self.v.basis(sv, tv);
        let (p, q) = (self.u.degree(), self.v.degree());
        let nu = self.u.n;
        let (mut s, mut su_, mut sv_) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
        for b in 0..=q {
            let row = (sv - q + b) * nu + su - p;
            let (mut acc, mut dacc) = (Vec4::ZERO, Vec4::ZERO);
            for a in 0..=p {
                let g = self.cp[row + a];
                acc += bu[a] * g;
                dacc += dbu[a] * g;
            }
            s += bv[b] * acc;
            su_ += bv[b] * dacc;
            sv_ += dbv[b] * acc;
        }
        (s, su_ * (self.u.max - self.u.min), sv_ * (self.v.max - self.v.min))
    }
}

impl Surface for NuPatch {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let (u0, u1) = (self.u.param(piece.u0.min(piece.u1)), self.u.param(piece.u0.max(piece.u1)));
        let (v0, v1) = (self.v.param(piece.v0.min(piece.v1)), self.v.param(piece.v0.max(piece.v1)));
        let (ou, ov) = (self.u.order, self.v.order);
        let (p, q) = (self.u.degree(), self.v.degree());
        let nu = self.u.n;
        let uspans = self.u.spans(u0, u1);
        let mut b = Bound3::EMPTY;
        let mut rows = vec![[0.0f64; 4]; ou * ov];
        for (sv, av, bv) in self.v.spans(v0, v1) {
            let cv = self.v.bezier(sv, av, bv);
            for &(su, au, bu) in &uspans {
                let cu = self.u.bezier(su, au, bu);
                // Along u for each control row.
                for jv in 0..ov {
                    let base = (sv - q + jv) * nu + su - p;
                    for ku in 0..ou {
                        let mut acc = [0.0f64; 4];
                        for ju in 0..ou {
                            let c = cu[ku * ou + ju];
                            let g = self.cp[base + ju];
                            acc[0] += c * g.x as f64;
                            acc[1] += c * g.y as f64;
                            acc[2] += c * g.z as f64;
                            acc[3] += c * g.w as f64;
                        }
                        rows[jv * ou + ku] = acc;
                    }
                }
                // Then along v.
                for kv in 0..ov {
                    for ku in 0..ou {
                        let mut acc = [0.0f64; 4];
                        for jv in 0..ov {
                            let c = cv[kv * ov + jv];
                            let r = rows[jv * ou + ku];
                            for (x, y) in acc.iter_mut().zip(r) {
                                *x += c * y;
                            }
                        }
                        let w = if self.rational { acc[3] } else { 1.0 };
                        b = b.with(Vec3::new((acc[0] / w) as f32, (acc[1] / w) as f32, (acc[2] / w) as f32));
                    }
                }
            }
        }
        pad_bound(b)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (s, su, sv) = self.eval_h(u, v);
        project(s, su, sv, self.rational)
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }

    #[allow(clippy::needless_range_loop)]
    fn eval_vertex(&self, values: &[f32], size: usize, u: f32, v: f32, out: &mut [f32]) {
        let (tu, tv) = (self.u.param(u), self.v.param(v));
        let (su, sv) = (self.u.span(tu), self.v.span(tv));
        let (p, q) = (self.u.degree(), self.v.degree());
        match self.layout.class_of(values.len(), size) {
            Some(Enc::Vertex) => {
                let (bu, _) = self.u.basis(su, tu);
                let (bv, _) = self.v.basis(sv, tv);
                let nu = self.u.n;
                let mut idx = Vec::with_capacity((p + 1) * (q + 1));
                let mut w = Vec::with_capacity((p + 1) * (q + 1));
                for b in 0..=q {
                    for a in 0..=p {
                        let i = (sv - q + b) * nu + su - p + a;
                        idx.push(i);
                        w.push(bu[a] * bv[b] * if self.rational { self.cp[i].w } else { 1.0 });
                    }
                }
                if self.rational {
                    let total: f32 = w.iter().sum();
                    if total != 0.0 {
                        w.iter_mut().for_each(|x| *x /= total);
                    }
                }
                blend(values, size, &idx, &w, out);
            }
            Some(Enc::Varying) => {
                let frac = |k: &Knots, s: usize, t: f32| (t - k.k[s]) / (k.k[s + 1] - k.k[s]);
                let (mu, mv) = (su - p, sv - q);
                let (fu, fv) = (frac(&self.u, su, tu), frac(&self.v, sv, tv));
                let n = self.u.nseg() + 1;
                let idx = [mv * n + mu, mv * n + mu + 1, (mv + 1) * n + mu, (mv + 1) * n + mu + 1];
                let w = [(1.0 - fu) * (1.0 - fv), fu * (1.0 - fv), (1.0 - fu) * fv, fu * fv];
                blend(values, size, &idx, &w, out);
            }
            Some(Enc::Uniform) => {
                let i = (sv - q) * self.u.nseg() + su - p;
                out[..size].copy_from_slice(&values[i * size..(i + 1) * size]);
            }
            None => crate::prim::vars::bilinear(values, size, u, v, out),
        }
    }
}

/// Builds `NuPatch`; `None` for other requests.
pub fn from_request(req: &Request, ctx: &BuildContext) -> Result<Option<Vec<Shape>>, PrimError> {
    let Request::NuPatch { nu, uorder, uknot, umin, umax, nv, vorder, vknot, vmin, vmax, params } = req else {
        return Ok(None);
    };
    let u = Knots::new(*nu, *uorder, uknot, *umin, *umax, "u")?;
    let v = Knots::new(*nv, *vorder, vknot, *vmin, *vmax, "v")?;
    let counts = NuPatch::counts_of(&u, &v);
    let mut vars = collect_vars(params, &counts, ctx.ncolor)?;
    let cp = match take_positions(&mut vars, false)? {
        Positions::Points(p) => p.iter().map(|q| q.extend(1.0)).collect::<Vec<_>>(),
        Positions::Homogeneous(h) => h,
        Positions::Heights(_) => return Err(PrimError::MissingPosition),
    };
    let rational = cp.iter().any(|q| q.w != 1.0);
    if rational && cp.iter().any(|q| q.w <= 0.0 || q.w.is_nan()) {
        return Err(PrimError::Invalid("NuPatch: \"Pw\" weights must be positive".to_string()));
    }
    let layout = Layout::new(&counts);
    let vars = vars.iter().map(|pv| layout.surface_var(pv, &counts)).collect();
    Ok(Some(vec![Shape::NuPatch(Box::new(NuPatch { u, v, cp, rational, layout, vars }))]))
}
