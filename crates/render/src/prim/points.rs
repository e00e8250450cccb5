//! Point sets (RISpec 3.2 section 5.5 and PRMan, `Points`): camera-facing
//! disks of diameter "width" (varying, one per point) or
//! "constantwidth" (default 1), in the space of P.
//!
//! A point set is not a parametric surface: [`Surface::dice_points`] turns
//! it into one row of vertices (`nv == 1`), one per point, with
//! `point_radius` set; [`Surface::split`] halves it by point index into new
//! shapes sharing the same data. A `Points` request becomes shapes of at
//! most [`MAX_POINTS_PER_GRID`] points each (consecutive runs, sharing one
//! copy of the data), so that no split is needed for dicing; the hider may
//! still split further.
//!
//! Grids of points carry the primitive's "Cs", "Os", "s", "t", "st" and
//! "N" when given; without "Cs" / "Os" they are white and opaque (the
//! pipeline replaces them with the Color / Opacity attributes when the set
//! has no such variable).

use std::sync::Arc;

use rib::{Class, Request};

use crate::prim::dice::DiceDefaults;
use crate::grid::{Grid, GridVar, V3s};
use crate::math::{Bound3, Mat3, Mat4, Vec3};
use crate::prim::patch::{pad_bound, position_count, take_positions};
use crate::prim::vars::{collect_vars, PrimError};
use crate::prim::{BuildContext, ClassCounts, Piece, Shape, Split, Surface, SurfacePoint, SurfaceVar, VarInterp};

/// A good number of points for one grid.
pub const MAX_POINTS_PER_GRID: usize = 4096;

#[derive(Debug)]
struct PointData {
    p: Vec<Vec3>,
    /// Radius of each point.
    radius: Vec<f32>,
    /// Per-point variables as [`VarInterp::Vertex`] with one element per
    /// point of the whole set; constant and uniform ones as
    /// [`VarInterp::Constant`].
    vars: Vec<SurfaceVar>,
}

/// Points `start..end` of a point set.
#[derive(Clone, Debug)]
pub struct PointSet {
    data: Arc<PointData>,
    start: usize,
    end: usize,
}

impl PointSet {
    /// Points in this set.
    pub fn len(&self) -> usize {
        self.end - self.start
    }

    /// Whether the set holds no points.
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }

    /// The positions of the set's points.
    pub fn positions(&self) -> &[Vec3] {
        &self.data.p[self.start..self.end]
    }

    /// The radius of each point.
    pub fn radii(&self) -> &[f32] {
        &self.data.radius[self.start..self.end]
    }

    fn sub(&self, start: usize, end: usize) -> Arc<Shape> {
        Arc::new(Shape::Points(PointSet { data: self.data.clone(), start, end }))
    }
}

impl Surface for PointSet {
    fn bound(&self, _piece: &Piece) -> Bound3 {
        let b = Bound3::from_points(self.positions().iter().copied());
        let r = self.radii().iter().fold(0.0f32, |m, &r| m.max(r.abs()));
        pad_bound(b.expand(r))
    }

    fn eval(&self, u: f32, _v: f32) -> SurfacePoint {
        let n = self.len();
        if n == 0 {
            return SurfacePoint::default();
        }
        let i = ((u.clamp(0.0, 1.0) * (n - 1) as f32).round() as usize).min(n - 1);
        SurfacePoint { p: self.positions()[i], ..SurfacePoint::default() }
    }

    /// The set's variables, with values for every point of the original
    /// primitive (not just this part).
    fn vars(&self) -> &[SurfaceVar] {
        &self.data.vars
    }

    fn eval_vertex(&self, values: &[f32], size: usize, u: f32, _v: f32, out: &mut [f32]) {
        let n = self.len().max(1);
        let i = self.start + ((u.clamp(0.0, 1.0) * (n - 1) as f32).round() as usize).min(n - 1);
        match values.get(i * size..(i + 1) * size) {
            Some(e) => out[..size].copy_from_slice(e),
            None => out[..size].fill(0.0),
        }
    }

    fn split(&self, _piece: &Piece, _along_u: bool) -> Split {
        if self.len() < 2 {
            return Split::Shapes(vec![self.sub(self.start, self.end)]);
        }
        let mid = self.start + self.len() / 2;
        Split::Shapes(vec![self.sub(self.start, mid), self.sub(mid, self.end)])
    }

    fn dice_points(&self, camera_from_object: &Mat4, defaults: &DiceDefaults) -> Option<Grid> {
        let m = self.len();
        let mut g = Grid::new(m, 1);
        g.du = 1.0;
        g.dv = 1.0;
        // Disks face the camera: their normal is the camera's -z, in
        // object space (normals transform by the transposed inverse).
        let facing = (Mat3::from_mat4(*camera_from_object).transpose() * Vec3::NEG_Z).normalize_or(Vec3::NEG_Z);
        let t1 = facing.any_orthonormal_vector();
        let t2 = facing.cross(t1);
        for (k, (&p, &r)) in self.positions().iter().zip(self.radii()).enumerate() {
            g.p.set(k, p);
            g.n.set(k, facing);
            g.ng.set(k, facing);
            g.dpdu.set(k, t1 * (2.0 * r));
            g.dpdv.set(k, t2 * (2.0 * r));
        }
        g.point_radius = Some(self.radii().to_vec());
        let (mut have_cs, mut have_os) = (false, false);
        for var in &self.data.vars {
            let size = var.size;
            let planes: Vec<f32> = match &var.interp {
                VarInterp::Constant(c) | VarInterp::Bilinear(c) => {
                    let mut d = vec![0.0; size * m];
                    for (ci, x) in c.iter().take(size).enumerate() {
                        d[ci * m..(ci + 1) * m].fill(*x);
                    }
                    d
                }
                VarInterp::Vertex(c) => {
                    let mut d = vec![0.0; size * m];
                    for k in 0..m {
                        let e = &c[(self.start + k) * size..(self.start + k + 1) * size];
                        for (ci, x) in e.iter().enumerate() {
                            d[ci * m + k] = *x;
                        }
                    }
                    d
                }
            };
            let v3 = |d: &[f32]| V3s::from_planes(d[..3 * m].to_vec());
            match (&*var.name, size) {
                ("s", 1) => g.s = planes,
                ("t", 1) => g.t = planes,
                ("st", 2) => {
                    g.s = planes[..m].to_vec();
                    g.t = planes[m..].to_vec();
                }
                ("Cs", 3) => {
                    g.cs = v3(&planes);
                    have_cs = true;
                }
                ("Os", 3) => {
                    g.os = v3(&planes);
                    have_os = true;
                }
                ("N", 3) => {
                    g.n = v3(&planes);
                    g.has_n = true;
                }
                _ => {
                    let (data, uniform) = match &var.interp {
                        VarInterp::Constant(c) => (c.to_vec(), true),
                        _ => (planes, false),
                    };
                    g.user.push(GridVar { name: var.name.clone(), decl: var.decl, size, data, uniform });
                }
            }
        }
        if !have_cs {
            g.cs = V3s::splat(m, defaults.color);
        }
        if !have_os {
            g.os = V3s::splat(m, defaults.opacity);
        }
        Some(g)
    }
}

/// Builds `Points`; `None` for other requests.
pub fn from_request(req: &Request, ctx: &BuildContext) -> Result<Option<Vec<Shape>>, PrimError> {
    let Request::Points { params } = req else { return Ok(None) };
    let n = position_count(params, false)?;
    let counts = ClassCounts { uniform: 1, varying: n, vertex: n, facevarying: n };
    let mut vars = collect_vars(params, &counts, ctx.ncolor)?;
    let p = take_positions(&mut vars, false)?.projected()?;
    if n == 0 {
        return Ok(Some(Vec::new()));
    }
    let mut radius = vec![0.5f32; n];
    let width = vars.iter().find(|v| &*v.name == "width" && v.size == 1);
    let constant = vars.iter().find(|v| &*v.name == "constantwidth" && v.size == 1);
    match (width, constant) {
        (Some(w), _) => match w.decl.class {
            Class::Constant | Class::Uniform => radius.fill(0.5 * w.data[0]),
            _ => radius.iter_mut().zip(w.data.iter()).for_each(|(r, w)| *r = 0.5 * w),
        },
        (None, Some(c)) => radius.fill(0.5 * c.data[0]),
        (None, None) => {}
    }
    if radius.iter().any(|r| !r.is_finite()) {
        return Err(PrimError::Invalid("Points: width is not finite".to_string()));
    }
    radius.iter_mut().for_each(|r| *r = r.abs());
    vars.retain(|v| !matches!(&*v.name, "width" | "constantwidth"));
    let vars = vars
        .iter()
        .map(|v| {
            let data: Box<[f32]> = v.data.iter().copied().collect();
            let interp = match v.decl.class {
                Class::Constant | Class::Uniform => VarInterp::Constant(data),
                _ => VarInterp::Vertex(data),
            };
            SurfaceVar { name: v.name.clone(), decl: v.decl, size: v.size, interp }
        })
        .collect();
    let data = Arc::new(PointData { p, radius, vars });
    let shapes = (0..n)
        .step_by(MAX_POINTS_PER_GRID)
        .map(|start| Shape::Points(PointSet { data: data.clone(), start, end: (start + MAX_POINTS_PER_GRID).min(n) }))
        .collect();
    Ok(Some(shapes))
}
