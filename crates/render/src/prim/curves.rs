//! Curves (RISpec 3.2 section 5.6 `Curves`, as PRMan draws them): linear
//! or cubic (current v basis and v step), periodic or not, drawn as
//! flat ribbons of "width" (varying: one per segment end; or vertex, or
//! "constantwidth"; default 1).
//!
//! Each curve is one [`Curve`] surface: `v` runs along the whole curve
//! (all segments, evenly), `u` across the ribbon from one edge (0) to the
//! other (1). With "N" the ribbon's normal is N (the ribbon spans
//! `dC/dv x N`); otherwise it turns to face the eye, whose object-space
//! position comes from `BuildContext::camera_from_object` (the camera-space
//! origin). "constantnormal" orients every curve alike when "N" is not
//! given. dP/dv includes the turning of the ribbon, so it is exact.
//!
//! Variables: vertex-class values interpolate with the basis along the
//! curve, varying (and facevarying) values linearly between segment ends,
//! uniform values are one per curve; none vary across the ribbon.

use rib::{Class, Request};

use crate::math::{Bound3, Vec3};
use crate::prim::patch::{pad_bound, take_positions, Enc, Layout, Spline1};
use crate::prim::vars::{collect_vars, PrimError};
use crate::prim::{BuildContext, ClassCounts, Piece, PrimVar, Shape, Surface, SurfacePoint, SurfaceVar};

/// How a per-curve quantity (width, normal) varies along it.
#[derive(Clone, Debug, PartialEq)]
enum Along<T> {
    Constant(T),
    /// One per segment end.
    Varying(Vec<T>),
    /// One per control vertex, interpolated with the basis.
    Vertex(Vec<T>),
}

/// One curve of a `Curves` primitive, as a ribbon.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    spline: Spline1,
    cp: Vec<Vec3>,
    width: Along<f32>,
    normal: Option<Along<Vec3>>,
    eye: Vec3,
    /// Largest half width over each segment.
    half_width: Vec<f32>,
    layout: Layout,
    vars: Vec<SurfaceVar>,
}

impl Curve {
    /// Segments of the curve.
    pub fn segments(&self) -> usize {
        self.spline.nseg()
    }

    fn along_f32(&self, a: &Along<f32>, v: f32) -> (f32, f32) {
        match a {
            Along::Constant(c) => (*c, 0.0),
            Along::Varying(vals) => {
                let (i0, i1, t) = self.spline.varying_at(v);
                let k = self.spline.nseg() as f32;
                (vals[i0] + (vals[i1] - vals[i0]) * t, (vals[i1] - vals[i0]) * k)
            }
            Along::Vertex(vals) => {
                let (s, t) = self.spline.locate(v);
                let (w, dw, _) = self.spline.weights(t);
                let idx = self.spline.indices(s);
                let (mut x, mut dx) = (0.0, 0.0);
                for k in 0..self.spline.order() {
                    x += w[k] * vals[idx[k]];
                    dx += dw[k] * vals[idx[k]];
                }
                (x, dx)
            }
        }
    }

    fn along_vec(&self, a: &Along<Vec3>, v: f32) -> (Vec3, Vec3) {
        match a {
            Along::Constant(c) => (*c, Vec3::ZERO),
            Along::Varying(vals) => {
                let (i0, i1, t) = self.spline.varying_at(v);
                let k = self.spline.nseg() as f32;
                (vals[i0].lerp(vals[i1], t), (vals[i1] - vals[i0]) * k)
            }
            Along::Vertex(vals) => {
                let (s, t) = self.spline.locate(v);
                let (w, dw, _) = self.spline.weights(t);
                let idx = self.spline.indices(s);
                let (mut x, mut dx) = (Vec3::ZERO, Vec3::ZERO);
                for k in 0..self.spline.order() {
                    x += w[k] * vals[idx[k]];
                    dx += dw[k] * vals[idx[k]];
                }
                (x, dx)
            }
        }
    }

    /// The spine: position, first and second derivative along v.
    #[inline]
    fn spine(&self, v: f32) -> (Vec3, Vec3, Vec3) {
        let (s, t) = self.spline.locate(v);
        let (w, dw, ddw) = self.spline.weights(t);
        let idx = self.spline.indices(s);
        let (mut c, mut d, mut dd) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO);
        for k in 0..self.spline.order() {
            let g = self.cp[idx[k]];
            c += w[k] * g;
            d += dw[k] * g;
            dd += ddw[k] * g;
        }
        (c, d, dd)
    }
}

impl Surface for Curve {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let mut b = Bound3::EMPTY;
        let order = self.spline.order();
        for (s, a, e) in self.spline.range(piece.v0, piece.v1) {
            let c = self.spline.bezier(a, e);
            let idx = self.spline.indices(s);
            let mut seg = Bound3::EMPTY;
            for row in c.iter().take(order) {
                let mut q = [0.0f64; 3];
                for j in 0..order {
                    let g = self.cp[idx[j]];
                    q[0] += row[j] * g.x as f64;
                    q[1] += row[j] * g.y as f64;
                    q[2] += row[j] * g.z as f64;
                }
                seg = seg.with(Vec3::new(q[0] as f32, q[1] as f32, q[2] as f32));
            }
            b = b.union(seg.expand(self.half_width[s]));
        }
        pad_bound(b)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (c, t, a) = self.spine(v);
        let (w, dw) = self.along_f32(&self.width, v);
        let (raw, draw) = match &self.normal {
            Some(n) => {
                let (n, dn) = self.along_vec(n, v);
                (t.cross(n), a.cross(n) + t.cross(dn))
            }
            None => {
                let d = self.eye - c;
                // d/dv (t x d) = a x d + t x (-t) = a x d.
                (t.cross(d), a.cross(d))
            }
        };
        let len = raw.length();
        let (side, dside) = if len > 1e-20 && len.is_finite() {
            let side = raw / len;
            (side, (draw - side * side.dot(draw)) / len)
        } else {
            let fallback = if t.length_squared() > 0.0 { t } else { self.eye - c };
            (fallback.normalize_or(Vec3::Z).any_orthonormal_vector(), Vec3::ZERO)
        };
        let o = u - 0.5;
        SurfacePoint { p: c + side * (o * w), dpdu: side * w, dpdv: t + (side * dw + dside * w) * o }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }

    fn eval_vertex(&self, values: &[f32], size: usize, _u: f32, v: f32, out: &mut [f32]) {
        match self.layout.class_of(values.len(), size) {
            Some(Enc::Vertex) => {
                let (s, t) = self.spline.locate(v);
                let (w, _, _) = self.spline.weights(t);
                let idx = self.spline.indices(s);
                let o = self.spline.order();
                crate::prim::patch::blend(values, size, &idx[..o], &w[..o], out);
            }
            Some(Enc::Varying) => {
                let (i0, i1, t) = self.spline.varying_at(v);
                crate::prim::patch::blend(values, size, &[i0, i1], &[1.0 - t, t], out);
            }
            Some(Enc::Uniform) | None => out[..size].copy_from_slice(&values[..size]),
        }
    }
}

/// Where curve `i`'s elements of each class start, and how many it has.
#[derive(Clone, Copy)]
struct CurveSlice {
    index: usize,
    vertex: (usize, usize),
    varying: (usize, usize),
}

fn slice_var(v: &PrimVar, c: &CurveSlice) -> PrimVar {
    let (start, n) = match v.decl.class {
        Class::Constant => (0, 1),
        Class::Uniform => (c.index, 1),
        Class::Vertex => c.vertex,
        Class::Varying | Class::FaceVarying | Class::FaceVertex => c.varying,
    };
    PrimVar { name: v.name.clone(), decl: v.decl, size: v.size, data: v.data[start * v.size..(start + n) * v.size].into() }
}

fn along_f32(v: &PrimVar) -> Along<f32> {
    match v.decl.class {
        Class::Constant | Class::Uniform => Along::Constant(v.data[0]),
        Class::Vertex => Along::Vertex(v.data.to_vec()),
        _ => Along::Varying(v.data.to_vec()),
    }
}

fn along_vec(v: &PrimVar) -> Along<Vec3> {
    let pts: Vec<Vec3> = v.data.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
    match v.decl.class {
        Class::Constant | Class::Uniform => Along::Constant(pts[0]),
        Class::Vertex => Along::Vertex(pts),
        _ => Along::Varying(pts),
    }
}

/// Builds `Curves` (one shape per curve); `None` for other requests.
pub fn from_request(req: &Request, ctx: &BuildContext) -> Result<Option<Vec<Shape>>, PrimError> {
    let Request::Curves { curve_type, nvertices, wrap, params } = req else { return Ok(None) };
    let periodic = match wrap.as_str() {
        "periodic" => true,
        "nonperiodic" => false,
        other => {
            return Err(PrimError::Invalid(format!(
                "Curves: wrap mode \"{other}\" is neither \"periodic\" nor \"nonperiodic\""
            )))
        }
    };
    let cubic = match curve_type.as_str() {
        "linear" => false,
        "cubic" => true,
        other => return Err(PrimError::Invalid(format!("Curves: unknown type \"{other}\" (\"linear\" or \"cubic\")"))),
    };
    let mut splines = Vec::with_capacity(nvertices.len());
    for (i, &n) in nvertices.iter().enumerate() {
        if n < 0 {
            return Err(PrimError::Invalid(format!("Curves: nvertices[{i}] is negative ({n})")));
        }
        let what = format!("Curves (curve {i})");
        let s = if cubic {
            Spline1::cubic(n as usize, &ctx.vbasis, ctx.vstep, periodic, &what)?
        } else {
            Spline1::linear(n as usize, periodic, &what)?
        };
        splines.push(s);
    }
    let vertex: usize = splines.iter().map(|s| s.len()).sum();
    let varying: usize = splines.iter().map(|s| s.nvarying()).sum();
    let counts = ClassCounts { uniform: splines.len(), varying, vertex, facevarying: varying };
    let mut vars = collect_vars(params, &counts, ctx.ncolor)?;
    let pos = take_positions(&mut vars, false)?.projected()?;
    let width = vars.iter().position(|v| &*v.name == "width" && v.size == 1);
    let constant = vars.iter().find(|v| &*v.name == "constantwidth" && v.size == 1).map(|v| v.data[0]);
    let normal = vars.iter().position(|v| &*v.name == "N" && v.size == 3);
    let constant_normal = vars
        .iter()
        .find(|v| &*v.name == "constantnormal" && v.size == 3)
        .map(|v| Vec3::new(v.data[0], v.data[1], v.data[2]));
    let m = ctx.camera_from_object.inverse();
    let eye = Some(m.transform_point3(Vec3::ZERO)).filter(|e| e.is_finite()).unwrap_or(Vec3::ZERO);
    let mut out = Vec::with_capacity(splines.len());
    let (mut voff, mut yoff) = (0, 0);
    for (i, spline) in splines.into_iter().enumerate() {
        let slice = CurveSlice { index: i, vertex: (voff, spline.len()), varying: (yoff, spline.nvarying()) };
        voff += spline.len();
        yoff += spline.nvarying();
        let cp = pos[slice.vertex.0..slice.vertex.0 + slice.vertex.1].to_vec();
        let w = match (width, constant) {
            (Some(k), _) => along_f32(&slice_var(&vars[k], &slice)),
            (None, Some(c)) => Along::Constant(c),
            (None, None) => Along::Constant(1.0),
        };
        let half_width = (0..spline.nseg())
            .map(|s| {
                0.5 * match &w {
                    Along::Constant(c) => c.abs(),
                    Along::Varying(vals) => {
                        let nv = spline.nvarying();
                        vals[s % nv].abs().max(vals[(s + 1) % nv].abs())
                    }
                    Along::Vertex(vals) => {
                        let c = spline.bezier(0.0, 1.0);
                        let idx = spline.indices(s);
                        (0..spline.order())
                            .map(|k| (0..spline.order()).map(|j| c[k][j] * vals[idx[j]] as f64).sum::<f64>().abs() as f32)
                            .fold(0.0, f32::max)
                    }
                }
            })
            .collect::<Vec<f32>>();
        if half_width.iter().any(|h| !h.is_finite()) {
            return Err(PrimError::Invalid("Curves: width is not finite".to_string()));
        }
        let nrm = normal.map(|k| along_vec(&slice_var(&vars[k], &slice))).or(constant_normal.map(Along::Constant));
        let ccounts = ClassCounts { uniform: 1, varying: spline.nvarying(), vertex: spline.len(), facevarying: spline.nvarying() };
        let layout = Layout::new(&ccounts);
        let svars = vars
            .iter()
            .filter(|v| !matches!(&*v.name, "width" | "constantwidth"))
            .map(|v| layout.surface_var(&slice_var(v, &slice), &ccounts))
            .collect();
        out.push(Shape::Curve(Box::new(Curve { spline, cp, width: w, normal: nrm, eye, half_width, layout, vars: svars })));
    }
    Ok(Some(out))
}
