//! Bilinear and bicubic patches and patch meshes (RISpec 3.2 section 5.2):
//! `Patch "bilinear" | "bicubic"` and `PatchMesh` with periodic or
//! nonperiodic wrapping, evaluated with the current `Basis`.
//!
//! # Basis convention
//!
//! A basis is the RenderMan 4x4 matrix `M` of RISpec section 5.2 (the C
//! array `RtBasis`, written row after row in RIB), stored in a glam `Mat4`
//! by [`mat4_from_rib`] like every other RIB matrix: column `i` of the
//! `Mat4` holds row `i` of `M`. A cubic segment with geometry `G0..G3`
//! (four control points, `step` apart) is
//! `P(t) = [t^3 t^2 t 1] * M * [G0 G1 G2 G3]^T`, so the weight of `Gj` at
//! `t` is `(basis * Vec4(t^3, t^2, t, 1))[j]`.
//!
//! A patch mesh is one [`Surface`] over the whole mesh: `(u, v)` in
//! `[0, 1]^2` cover all its patches (RISpec: "a patch mesh is parameterized
//! by a (u,v) which goes from 0 to 1 for the entire mesh"), `split` cuts
//! along patch boundaries first, and bounds are the convex hulls of each
//! patch's control points converted to Bezier form (a change of basis,
//! restricted to the piece), which holds for every basis.
//!
//! This file also holds the machinery the other spline families share:
//! [`Spline1`] (one parametric direction of a uniform spline) and the
//! encoding of per-segment variables (`Layout`: uniform and varying values
//! of multi-patch surfaces are stored as vertex-interpolated data that
//! `eval_vertex` tells apart by their element count).

use rib::{BasisSpec, Class, Request};

use crate::math::{mat4_from_rib, Bound3, Mat4, Vec3, Vec4};
use crate::prim::vars::{collect_vars, PrimError};
use crate::prim::{BuildContext, ClassCounts, Piece, PrimVar, Shape, Split, Surface, SurfacePoint, SurfaceVar, VarInterp};

// ---------------------------------------------------------------------------
// Basis matrices
// ---------------------------------------------------------------------------

/// `RiBezierBasis`, in RIB order (step 3).
pub const BEZIER: [f32; 16] = [-1.0, 3.0, -3.0, 1.0, 3.0, -6.0, 3.0, 0.0, -3.0, 3.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

/// `RiBSplineBasis`, uniform cubic B-spline (step 1).
pub const B_SPLINE: [f32; 16] = [
    -1.0 / 6.0,
    3.0 / 6.0,
    -3.0 / 6.0,
    1.0 / 6.0,
    3.0 / 6.0,
    -6.0 / 6.0,
    3.0 / 6.0,
    0.0,
    -3.0 / 6.0,
    0.0,
    3.0 / 6.0,
    0.0,
    1.0 / 6.0,
    4.0 / 6.0,
    1.0 / 6.0,
    0.0,
];

/// `RiCatmullRomBasis` (step 1).
pub const CATMULL_ROM: [f32; 16] =
    [-0.5, 1.5, -1.5, 0.5, 1.0, -2.5, 2.0, -0.5, -0.5, 0.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0];

/// `RiHermiteBasis`, geometry (point0, vector0, point1, vector1) (step 2).
pub const HERMITE: [f32; 16] = [2.0, 1.0, -2.0, 1.0, -3.0, -2.0, 3.0, -1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];

/// `RiPowerBasis`: the identity (step 4).
pub const POWER: [f32; 16] = [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];

/// The basis matrix of a `Basis` argument (see the module documentation
/// for the convention). Names: `"bezier"`, `"b-spline"` (also `"bspline"`),
/// `"catmull-rom"` (also `"catmullrom"`), `"hermite"`, `"power"`.
pub fn basis_from_spec(spec: &BasisSpec) -> Result<Mat4, PrimError> {
    match spec {
        BasisSpec::Named(name) => match name.as_str() {
            "bezier" => Ok(mat4_from_rib(&BEZIER)),
            "b-spline" | "bspline" => Ok(mat4_from_rib(&B_SPLINE)),
            "catmull-rom" | "catmullrom" => Ok(mat4_from_rib(&CATMULL_ROM)),
            "hermite" => Ok(mat4_from_rib(&HERMITE)),
            "power" => Ok(mat4_from_rib(&POWER)),
            other => Err(PrimError::Invalid(format!(
                "unknown basis \"{other}\" (expected \"bezier\", \"b-spline\", \"catmull-rom\", \"hermite\", \"power\" or a matrix)"
            ))),
        },
        BasisSpec::Matrix(m) => {
            if m.iter().all(|x| x.is_finite()) {
                Ok(mat4_from_rib(m))
            } else {
                Err(PrimError::Invalid("basis matrix has non-finite entries".to_string()))
            }
        }
    }
}

/// The step RISpec gives for a named basis (`None` for unknown names).
pub fn basis_step(name: &str) -> Option<usize> {
    Some(match name {
        "bezier" => 3,
        "b-spline" | "bspline" | "catmull-rom" | "catmullrom" => 1,
        "hermite" => 2,
        "power" => 4,
        _ => return None,
    })
}

/// The rows of the RenderMan matrix `M` held in `basis` (`rows[i][j]` =
/// `M[i][j]`).
fn basis_rows(basis: &Mat4) -> [[f64; 4]; 4] {
    let mut r = [[0.0f64; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        let c = basis.col(i);
        *row = [c.x as f64, c.y as f64, c.z as f64, c.w as f64];
    }
    r
}

/// The inverse of the Bezier matrix (power coefficients to Bezier points).
const BEZIER_INV: [[f64; 4]; 4] = [
    [0.0, 0.0, 0.0, 1.0],
    [0.0, 0.0, 1.0 / 3.0, 1.0],
    [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0],
    [1.0, 1.0, 1.0, 1.0],
];

fn mat_mul(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut r = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            r[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

// ---------------------------------------------------------------------------
// Shared helpers of the families
// ---------------------------------------------------------------------------

/// Grows a bound a little against rounding: the bound is computed in f64
/// from converted control points, the surface is evaluated in f32.
pub(crate) fn pad_bound(b: Bound3) -> Bound3 {
    if b.is_empty() {
        return b;
    }
    let extent = (b.max - b.min).max_element();
    let mag = b.min.abs().max(b.max.abs()).max_element();
    b.expand(2e-5 * extent.max(mag) + 1e-30)
}

/// Number of elements of the position variable ("P", "Pw" or, when
/// `allow_pz`, "Pz") of a parameter list, before any length check.
pub(crate) fn position_count(params: &rib::ParamList, allow_pz: bool) -> Result<usize, PrimError> {
    if let Some(p) = params.get("P") {
        Ok(p.value.len() / 3)
    } else if let Some(p) = params.get("Pw") {
        Ok(p.value.len() / 4)
    } else if let Some(p) = params.get("Pz").filter(|_| allow_pz) {
        Ok(p.value.len())
    } else {
        Err(PrimError::MissingPosition)
    }
}

/// Positions as given by a primitive.
pub(crate) enum Positions {
    /// "P" (or "Pw" with all weights 1).
    Points(Vec<Vec3>),
    /// "Pw": homogeneous points.
    Homogeneous(Vec<Vec4>),
    /// "Pz": heights.
    Heights(Vec<f32>),
}

impl Positions {
    /// The positions as homogeneous points (heights need the caller's
    /// parametric layout and are not handled here).
    pub(crate) fn homogeneous(&self) -> Option<Vec<Vec4>> {
        match self {
            Positions::Points(p) => Some(p.iter().map(|q| q.extend(1.0)).collect()),
            Positions::Homogeneous(p) => Some(p.clone()),
            Positions::Heights(_) => None,
        }
    }

    /// The positions as points (homogeneous points divided by w).
    pub(crate) fn projected(&self) -> Result<Vec<Vec3>, PrimError> {
        match self {
            Positions::Points(p) => Ok(p.clone()),
            Positions::Homogeneous(p) => p
                .iter()
                .map(|q| {
                    if q.w != 0.0 && q.w.is_finite() {
                        Ok(q.truncate() / q.w)
                    } else {
                        Err(PrimError::Invalid(format!("\"Pw\" has a point with weight {}", q.w)))
                    }
                })
                .collect(),
            Positions::Heights(_) => Err(PrimError::Invalid("\"Pz\" is only allowed on patches".to_string())),
        }
    }
}

/// Splits checked variables into the positions and the rest; the position
/// variables ("P", "Pw", "Pz") are removed from `vars`.
pub(crate) fn take_positions(vars: &mut Vec<PrimVar>, allow_pz: bool) -> Result<Positions, PrimError> {
    let find = |vars: &[PrimVar], name: &str, size: usize| vars.iter().position(|v| &*v.name == name && v.size == size);
    let pos = if let Some(i) = find(vars, "P", 3) {
        let v = &vars[i];
        Positions::Points(v.data.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect())
    } else if let Some(i) = find(vars, "Pw", 4) {
        let v = &vars[i];
        let h: Vec<Vec4> = v.data.chunks_exact(4).map(|c| Vec4::new(c[0], c[1], c[2], c[3])).collect();
        if h.iter().all(|q| q.w == 1.0) {
            Positions::Points(h.iter().map(|q| q.truncate()).collect())
        } else {
            Positions::Homogeneous(h)
        }
    } else if let Some(i) = find(vars, "Pz", 1).filter(|_| allow_pz) {
        Positions::Heights(vars[i].data.to_vec())
    } else {
        return Err(PrimError::MissingPosition);
    };
    vars.retain(|v| !matches!(&*v.name, "P" | "Pw" | "Pz"));
    Ok(pos)
}

/// How per-segment variables of a multi-segment surface are stored.
///
/// A surface made of many patches or spans (a patch mesh, a NURBS, a curve
/// with several segments) can only hand the dicer one [`SurfaceVar`] per
/// variable, over the whole surface, so uniform (one value per patch) and
/// varying (one per patch corner, piecewise bilinear) data cannot be
/// [`VarInterp::Constant`] or [`VarInterp::Bilinear`]. They are stored as
/// [`VarInterp::Vertex`] and the surface's `eval_vertex` tells the classes
/// apart by the number of elements: each class gets a distinct element
/// count (padded with zero elements where two classes would need the same
/// count).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    /// Elements of a vertex-class variable as stored.
    pub vertex: usize,
    /// Elements of a varying-class variable as stored.
    pub varying: usize,
    /// Elements of a uniform-class variable as stored.
    pub uniform: usize,
}

/// Which class an encoded variable belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Enc {
    Vertex,
    Varying,
    Uniform,
}

impl Layout {
    /// Distinct stored counts for the real counts.
    pub(crate) fn new(counts: &ClassCounts) -> Layout {
        let vertex = counts.vertex;
        let mut varying = counts.varying;
        while varying == vertex {
            varying += 1;
        }
        let mut uniform = counts.uniform;
        while uniform == vertex || uniform == varying {
            uniform += 1;
        }
        Layout { vertex, varying, uniform }
    }

    /// The variable for the whole surface.
    pub(crate) fn surface_var(&self, v: &PrimVar, counts: &ClassCounts) -> SurfaceVar {
        let pad = |stored: usize| -> Box<[f32]> {
            let mut d = v.data.to_vec();
            d.resize(stored * v.size, 0.0);
            d.into_boxed_slice()
        };
        let interp = match v.decl.class {
            Class::Constant => VarInterp::Constant(v.data.iter().copied().collect()),
            Class::Uniform if counts.uniform == 1 => VarInterp::Constant(v.data.iter().copied().collect()),
            Class::Uniform => VarInterp::Vertex(pad(self.uniform)),
            Class::Varying | Class::FaceVarying | Class::FaceVertex => VarInterp::Vertex(pad(self.varying)),
            Class::Vertex => VarInterp::Vertex(pad(self.vertex)),
        };
        SurfaceVar { name: v.name.clone(), decl: v.decl, size: v.size, interp }
    }

    /// The class of stored values.
    pub(crate) fn class_of(&self, len: usize, size: usize) -> Option<Enc> {
        let e = len / size.max(1);
        if e == self.vertex {
            Some(Enc::Vertex)
        } else if e == self.varying {
            Some(Enc::Varying)
        } else if e == self.uniform {
            Some(Enc::Uniform)
        } else {
            None
        }
    }
}

/// `out = sum_k w[k] * values[idx[k]]` over `size`-scalar elements.
#[inline]
pub(crate) fn blend(values: &[f32], size: usize, idx: &[usize], w: &[f32], out: &mut [f32]) {
    out[..size].fill(0.0);
    for (&i, &wk) in idx.iter().zip(w) {
        let e = &values[i * size..(i + 1) * size];
        for (o, x) in out.iter_mut().zip(e) {
            *o += wk * x;
        }
    }
}

// ---------------------------------------------------------------------------
// One parametric direction of a uniform spline
// ---------------------------------------------------------------------------

/// One parametric direction of a patch mesh or curve: `n` control points
/// making `nseg` linear or cubic segments, the global parameter `[0, 1]`
/// divided evenly among the segments.
#[derive(Clone, Debug, PartialEq)]
pub struct Spline1 {
    /// `None` for linear segments, else the basis rows `M[i][j]`.
    cubic: Option<[[f64; 4]; 4]>,
    /// `M` in f32, column-major for the weights (`wt[j][i] = M[i][j]`).
    wt: [[f32; 4]; 4],
    step: usize,
    n: usize,
    nseg: usize,
    periodic: bool,
}

impl Spline1 {
    /// A linear direction (`Patch "bilinear"`, linear curves).
    pub(crate) fn linear(n: usize, periodic: bool, what: &str) -> Result<Spline1, PrimError> {
        if n < 2 {
            return Err(PrimError::Invalid(format!("{what}: a linear direction needs at least 2 vertices, found {n}")));
        }
        let nseg = if periodic { n } else { n - 1 };
        Ok(Spline1 { cubic: None, wt: [[0.0; 4]; 4], step: 1, n, nseg, periodic })
    }

    /// A cubic direction with basis `basis` and `step`.
    pub(crate) fn cubic(n: usize, basis: &Mat4, step: usize, periodic: bool, what: &str) -> Result<Spline1, PrimError> {
        if step == 0 {
            return Err(PrimError::Invalid(format!("{what}: basis step must be positive")));
        }
        let nseg = if periodic {
            if n == 0 || n % step != 0 {
                return Err(PrimError::Invalid(format!(
                    "{what}: a periodic cubic direction needs a multiple of the step {step} vertices, found {n}"
                )));
            }
            n / step
        } else {
            if n < 4 || (n - 4) % step != 0 {
                return Err(PrimError::Invalid(format!(
                    "{what}: a nonperiodic cubic direction needs 4 + k * {step} vertices, found {n}"
                )));
            }
            (n - 4) / step + 1
        };
        let rows = basis_rows(basis);
        let mut wt = [[0.0f32; 4]; 4];
        for (i, row) in rows.iter().enumerate() {
            for (j, &m) in row.iter().enumerate() {
                wt[j][i] = m as f32;
            }
        }
        Ok(Spline1 { cubic: Some(rows), wt, step, n, nseg, periodic })
    }

    /// Number of control points.
    pub(crate) fn len(&self) -> usize {
        self.n
    }

    /// Number of segments.
    pub(crate) fn nseg(&self) -> usize {
        self.nseg
    }

    /// Control points per segment (2 or 4).
    pub(crate) fn order(&self) -> usize {
        if self.cubic.is_some() {
            4
        } else {
            2
        }
    }

    /// Number of varying values (segment ends).
    pub(crate) fn nvarying(&self) -> usize {
        if self.periodic {
            self.nseg
        } else {
            self.nseg + 1
        }
    }

    /// The segment holding global parameter `x` and the local parameter.
    #[inline]
    pub(crate) fn locate(&self, x: f32) -> (usize, f32) {
        let x = x.clamp(0.0, 1.0);
        let f = x * self.nseg as f32;
        let s = (f.floor() as usize).min(self.nseg - 1);
        (s, f - s as f32)
    }

    /// Control point `k` of segment `s`.
    #[inline]
    pub(crate) fn index(&self, s: usize, k: usize) -> usize {
        (s * self.step + k) % self.n
    }

    /// The control points of segment `s`.
    #[inline]
    pub(crate) fn indices(&self, s: usize) -> [usize; 4] {
        [self.index(s, 0), self.index(s, 1), self.index(s, 2 % self.order()), self.index(s, 3 % self.order())]
    }

    /// Weights of the control points of a segment at local `t`, and their
    /// first and second derivatives with respect to the global parameter.
    #[inline]
    pub(crate) fn weights(&self, t: f32) -> ([f32; 4], [f32; 4], [f32; 4]) {
        let k = self.nseg as f32;
        if self.cubic.is_none() {
            return ([1.0 - t, t, 0.0, 0.0], [-k, k, 0.0, 0.0], [0.0; 4]);
        }
        let tv = [t * t * t, t * t, t, 1.0];
        let dv = [3.0 * t * t * k, 2.0 * t * k, k, 0.0];
        let ddv = [6.0 * t * k * k, 2.0 * k * k, 0.0, 0.0];
        let dot = |r: &[f32; 4], x: &[f32; 4]| r[0] * x[0] + r[1] * x[1] + r[2] * x[2] + r[3] * x[3];
        let mut w = [0.0; 4];
        let mut dw = [0.0; 4];
        let mut ddw = [0.0; 4];
        for j in 0..4 {
            w[j] = dot(&self.wt[j], &tv);
            dw[j] = dot(&self.wt[j], &dv);
            ddw[j] = dot(&self.wt[j], &ddv);
        }
        (w, dw, ddw)
    }

    /// The matrix `C` giving the Bezier control points of a segment
    /// restricted to local `[a, b]`: `Q_k = sum_j C[k][j] G_j` (for linear
    /// segments the top-left 2x2: the two end points).
    pub(crate) fn bezier(&self, a: f64, b: f64) -> [[f64; 4]; 4] {
        let Some(m) = &self.cubic else {
            let mut c = [[0.0; 4]; 4];
            c[0][0] = 1.0 - a;
            c[0][1] = a;
            c[1][0] = 1.0 - b;
            c[1][1] = b;
            return c;
        };
        let h = b - a;
        // T(a + h s) = T(s) R.
        let r = [
            [h * h * h, 0.0, 0.0, 0.0],
            [3.0 * a * h * h, h * h, 0.0, 0.0],
            [3.0 * a * a * h, 2.0 * a * h, h, 0.0],
            [a * a * a, a * a, a, 1.0],
        ];
        mat_mul(&BEZIER_INV, &mat_mul(&r, m))
    }

    /// The segments a global range `[x0, x1]` touches, with the local
    /// ranges in the first and last.
    pub(crate) fn range(&self, x0: f32, x1: f32) -> impl Iterator<Item = (usize, f64, f64)> {
        let (s0, t0) = self.locate(x0.min(x1));
        let (s1, t1) = self.locate(x0.max(x1));
        (s0..=s1).map(move |s| {
            let a = if s == s0 { t0 as f64 } else { 0.0 };
            let b = if s == s1 { t1 as f64 } else { 1.0 };
            (s, a, b)
        })
    }

    /// The segment boundary to split `[x0, x1]` at, if it spans more than
    /// one segment.
    pub(crate) fn split_point(&self, x0: f32, x1: f32) -> Option<f32> {
        let k = self.nseg as f32;
        let first = (x0 * k).floor() + 1.0;
        let last = (x1 * k).ceil() - 1.0;
        if first > last {
            return None;
        }
        let mid = (0.5 * (x0 + x1) * k).round().clamp(first, last);
        let m = mid / k;
        (m > x0 && m < x1).then_some(m)
    }

    /// Varying (segment end) values around global `x`: the two indices and
    /// the weight of the second.
    #[inline]
    pub(crate) fn varying_at(&self, x: f32) -> (usize, usize, f32) {
        let (s, t) = self.locate(x);
        let nv = self.nvarying();
        (s % nv, (s + 1) % nv, t)
    }
}

// ---------------------------------------------------------------------------
// Patch meshes
// ---------------------------------------------------------------------------

/// A bilinear or bicubic patch, or a mesh of them, as one surface.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchMesh {
    u: Spline1,
    v: Spline1,
    /// `nu * nv` homogeneous control points, u fastest.
    cp: Vec<Vec4>,
    rational: bool,
    layout: Layout,
    vars: Vec<SurfaceVar>,
}

impl PatchMesh {
    /// Builds the surface from checked pieces: `cp` homogeneous control
    /// points (u fastest) of the directions `u` and `v`, and the variables
    /// other than the positions.
    pub(crate) fn new(u: Spline1, v: Spline1, cp: Vec<Vec4>, vars: &[PrimVar]) -> Result<PatchMesh, PrimError> {
        debug_assert_eq!(cp.len(), u.len() * v.len());
        let counts = Self::counts_of(&u, &v);
        let layout = Layout::new(&counts);
        let single = u.nseg() == 1 && v.nseg() == 1 && !u.periodic && !v.periodic;
        let vars = vars
            .iter()
            .map(|pv| if single { SurfaceVar::for_quadric(pv) } else { layout.surface_var(pv, &counts) })
            .collect();
        let rational = cp.iter().any(|q| q.w != 1.0);
        let mesh = PatchMesh { u, v, cp, rational, layout, vars };
        if rational {
            // The hull bound needs positive Bezier weights.
            for sv in 0..mesh.v.nseg() {
                for su in 0..mesh.u.nseg() {
                    let ok = mesh.bezier_points(su, (0.0, 1.0), sv, (0.0, 1.0)).iter().all(|q| q[3] > 0.0);
                    if !ok {
                        return Err(PrimError::Invalid(
                            "rational patch: \"Pw\" weights must be positive (in Bezier form)".to_string(),
                        ));
                    }
                }
            }
        }
        Ok(mesh)
    }

    /// The class counts of a mesh with these directions.
    pub(crate) fn counts_of(u: &Spline1, v: &Spline1) -> ClassCounts {
        let varying = u.nvarying() * v.nvarying();
        ClassCounts { uniform: u.nseg() * v.nseg(), varying, vertex: u.len() * v.len(), facevarying: varying }
    }

    /// Patches across u and v.
    pub fn patches(&self) -> (usize, usize) {
        (self.u.nseg(), self.v.nseg())
    }

    /// The Bezier control points (homogeneous, f64) of patch `(su, sv)`
    /// restricted to local ranges `ru` x `rv`.
    #[allow(clippy::needless_range_loop)]
    fn bezier_points(&self, su: usize, ru: (f64, f64), sv: usize, rv: (f64, f64)) -> Vec<[f64; 4]> {
        let (ou, ov) = (self.u.order(), self.v.order());
        let cu = self.u.bezier(ru.0, ru.1);
        let cv = self.v.bezier(rv.0, rv.1);
        let iu = self.u.indices(su);
        let iv = self.v.indices(sv);
        let nu = self.u.len();
        // Convert along u for each control row, then along v.
        let mut rows = [[[0.0f64; 4]; 4]; 4];
        for jv in 0..ov {
            for ku in 0..ou {
                let mut acc = [0.0f64; 4];
                for ju in 0..ou {
                    let c = cu[ku][ju];
                    if c != 0.0 {
                        let g = self.cp[iv[jv] * nu + iu[ju]];
                        acc[0] += c * g.x as f64;
                        acc[1] += c * g.y as f64;
                        acc[2] += c * g.z as f64;
                        acc[3] += c * g.w as f64;
                    }
                }
                rows[jv][ku] = acc;
            }
        }
        let mut out = Vec::with_capacity(ou * ov);
        for kv in 0..ov {
            for ku in 0..ou {
                let mut acc = [0.0f64; 4];
                for (jv, row) in rows.iter().enumerate().take(ov) {
                    let c = cv[kv][jv];
                    for (a, r) in acc.iter_mut().zip(row[ku]) {
                        *a += c * r;
                    }
                }
                out.push(acc);
            }
        }
        out
    }

    #[inline]
    fn eval_h(&self, u: f32, v: f32) -> (Vec4, Vec4, Vec4) {
        let (su, tu) = self.u.locate(u);
        let (sv, tv) = self.v.locate(v);
        let (wu, dwu, _) = self.u.weights(tu);
        let (wv, dwv, _) = self.v.weights(tv);
        let iu = self.u.indices(su);
        let iv = self.v.indices(sv);
        let nu = self.u.len();
        let (mut p, mut pu, mut pv) = (Vec4::ZERO, Vec4::ZERO, Vec4::ZERO);
        for b in 0..self.v.order() {
            let (mut row, mut drow) = (Vec4::ZERO, Vec4::ZERO);
            for a in 0..self.u.order() {
                let g = self.cp[iv[b] * nu + iu[a]];
                row += wu[a] * g;
                drow += dwu[a] * g;
            }
            p += wv[b] * row;
            pu += wv[b] * drow;
            pv += dwv[b] * row;
        }
        (p, pu, pv)
    }
}

/// Point and derivatives of a homogeneous point and its derivatives.
#[inline]
pub(crate) fn project(p: Vec4, pu: Vec4, pv: Vec4, rational: bool) -> SurfacePoint {
    if !rational {
        return SurfacePoint { p: p.truncate(), dpdu: pu.truncate(), dpdv: pv.truncate() };
    }
    let w = p.w;
    let q = p.truncate() / w;
    SurfacePoint { p: q, dpdu: (pu.truncate() - q * pu.w) / w, dpdv: (pv.truncate() - q * pv.w) / w }
}

impl Surface for PatchMesh {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let mut b = Bound3::EMPTY;
        for (sv, av, bv) in self.v.range(piece.v0, piece.v1) {
            for (su, au, bu) in self.u.range(piece.u0, piece.u1) {
                for q in self.bezier_points(su, (au, bu), sv, (av, bv)) {
                    let w = if self.rational { q[3] } else { 1.0 };
                    b = b.with(Vec3::new((q[0] / w) as f32, (q[1] / w) as f32, (q[2] / w) as f32));
                }
            }
        }
        pad_bound(b)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (p, pu, pv) = self.eval_h(u, v);
        project(p, pu, pv, self.rational)
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }

    fn eval_vertex(&self, values: &[f32], size: usize, u: f32, v: f32, out: &mut [f32]) {
        match self.layout.class_of(values.len(), size) {
            Some(Enc::Vertex) => {
                let (su, tu) = self.u.locate(u);
                let (sv, tv) = self.v.locate(v);
                let (wu, _, _) = self.u.weights(tu);
                let (wv, _, _) = self.v.weights(tv);
                let iu = self.u.indices(su);
                let iv = self.v.indices(sv);
                let nu = self.u.len();
                let mut idx = [0usize; 16];
                let mut w = [0.0f32; 16];
                let mut n = 0;
                for b in 0..self.v.order() {
                    for a in 0..self.u.order() {
                        let i = iv[b] * nu + iu[a];
                        idx[n] = i;
                        w[n] = wu[a] * wv[b] * if self.rational { self.cp[i].w } else { 1.0 };
                        n += 1;
                    }
                }
                if self.rational {
                    let total: f32 = w[..n].iter().sum();
                    if total != 0.0 {
                        w[..n].iter_mut().for_each(|x| *x /= total);
                    }
                }
                blend(values, size, &idx[..n], &w[..n], out);
            }
            Some(Enc::Varying) => {
                let (a0, a1, tu) = self.u.varying_at(u);
                let (b0, b1, tv) = self.v.varying_at(v);
                let n = self.u.nvarying();
                let idx = [b0 * n + a0, b0 * n + a1, b1 * n + a0, b1 * n + a1];
                let w = [(1.0 - tu) * (1.0 - tv), tu * (1.0 - tv), (1.0 - tu) * tv, tu * tv];
                blend(values, size, &idx, &w, out);
            }
            Some(Enc::Uniform) => {
                let (su, _) = self.u.locate(u);
                let (sv, _) = self.v.locate(v);
                let i = sv * self.u.nseg() + su;
                out[..size].copy_from_slice(&values[i * size..(i + 1) * size]);
            }
            None => crate::prim::vars::bilinear(values, size, u, v, out),
        }
    }

    fn split(&self, piece: &Piece, along_u: bool) -> Split {
        let cut = if along_u { self.u.split_point(piece.u0, piece.u1) } else { self.v.split_point(piece.v0, piece.v1) };
        match cut {
            Some(m) if along_u => Split::Pieces(vec![Piece { u1: m, ..*piece }, Piece { u0: m, ..*piece }]),
            Some(m) => Split::Pieces(vec![Piece { v1: m, ..*piece }, Piece { v0: m, ..*piece }]),
            None => Split::Pieces(piece.halves(along_u).to_vec()),
        }
    }
}

fn wrap_mode(s: &str, what: &str) -> Result<bool, PrimError> {
    match s {
        "periodic" => Ok(true),
        "nonperiodic" => Ok(false),
        other => Err(PrimError::Invalid(format!("{what}: wrap mode \"{other}\" is neither \"periodic\" nor \"nonperiodic\""))),
    }
}

/// Builds `Patch` and `PatchMesh`; `None` for other requests.
pub fn from_request(req: &Request, ctx: &BuildContext) -> Result<Option<Vec<Shape>>, PrimError> {
    let (what, ty, nu, uwrap, nv, vwrap, params) = match req {
        Request::Patch { patch_type, params } => {
            let n = match patch_type.as_str() {
                "bilinear" => 2,
                "bicubic" => 4,
                other => {
                    return Err(PrimError::Invalid(format!("Patch: unknown type \"{other}\" (\"bilinear\" or \"bicubic\")")))
                }
            };
            ("Patch", patch_type, n as i64, false, n as i64, false, params)
        }
        Request::PatchMesh { patch_type, nu, uwrap, nv, vwrap, params } => {
            let uw = wrap_mode(uwrap, "PatchMesh")?;
            let vw = wrap_mode(vwrap, "PatchMesh")?;
            ("PatchMesh", patch_type, *nu as i64, uw, *nv as i64, vw, params)
        }
        _ => return Ok(None),
    };
    if nu <= 0 || nv <= 0 {
        return Err(PrimError::Invalid(format!("{what}: nu and nv must be positive, found {nu} x {nv}")));
    }
    let (nu, nv) = (nu as usize, nv as usize);
    let (u, v) = match ty.as_str() {
        "bilinear" => (Spline1::linear(nu, uwrap, what)?, Spline1::linear(nv, vwrap, what)?),
        "bicubic" => {
            // A single patch has one segment whatever the step.
            let (us, vs) = if what == "Patch" { (1, 1) } else { (ctx.ustep, ctx.vstep) };
            (Spline1::cubic(nu, &ctx.ubasis, us, uwrap, what)?, Spline1::cubic(nv, &ctx.vbasis, vs, vwrap, what)?)
        }
        other => {
            return Err(PrimError::Invalid(format!("{what}: unknown type \"{other}\" (\"bilinear\" or \"bicubic\")")))
        }
    };
    let counts = PatchMesh::counts_of(&u, &v);
    position_count(params, true)?;
    let mut vars = collect_vars(params, &counts, ctx.ncolor)?;
    let pos = take_positions(&mut vars, true)?;
    let cp = match pos {
        Positions::Heights(z) => {
            if uwrap || vwrap {
                return Err(PrimError::Invalid(format!("{what}: height fields (\"Pz\") cannot be periodic")));
            }
            let mut cp = Vec::with_capacity(nu * nv);
            for j in 0..nv {
                for i in 0..nu {
                    let x = i as f32 / (nu - 1) as f32;
                    let y = j as f32 / (nv - 1) as f32;
                    cp.push(Vec4::new(x, y, z[j * nu + i], 1.0));
                }
            }
            cp
        }
        other => other.homogeneous().unwrap_or_default(),
    };
    Ok(Some(vec![Shape::PatchMesh(Box::new(PatchMesh::new(u, v, cp, &vars)?))]))
}
