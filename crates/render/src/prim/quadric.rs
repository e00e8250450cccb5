//! The quadric surfaces of RISpec 3.2 section 5.3: sphere, cone, cylinder,
//! hyperboloid, paraboloid, disk and torus, each swept around z by
//! `u * thetamax`.

use crate::math::{Bound3, Vec3};
use crate::prim::vars::{collect_vars, ClassCounts, PrimError};
use crate::prim::{BuildContext, Piece, Shape, Surface, SurfacePoint, SurfaceVar};

/// Range of cos over the angle interval `[a, b]` (radians, any order).
pub fn cos_range(a: f32, b: f32) -> (f32, f32) {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    let (mut lo, mut hi) = (a.cos().min(b.cos()), a.cos().max(b.cos()));
    let pi = std::f32::consts::PI;
    // Extremes of cos sit at multiples of pi.
    let mut k = (a / pi).ceil();
    while k * pi <= b {
        if (k as i64).rem_euclid(2) == 0 {
            hi = 1.0;
        } else {
            lo = -1.0;
        }
        k += 1.0;
        if hi == 1.0 && lo == -1.0 {
            break;
        }
    }
    (lo, hi)
}

/// Range of sin over `[a, b]`.
pub fn sin_range(a: f32, b: f32) -> (f32, f32) {
    let h = std::f32::consts::FRAC_PI_2;
    cos_range(a - h, b - h)
}

/// Range of the product of two intervals.
pub fn mul_range(x: (f32, f32), y: (f32, f32)) -> (f32, f32) {
    let c = [x.0 * y.0, x.0 * y.1, x.1 * y.0, x.1 * y.1];
    (c.iter().copied().fold(f32::INFINITY, f32::min), c.iter().copied().fold(f32::NEG_INFINITY, f32::max))
}

/// The bound of `(rho cos theta, rho sin theta, z)` for `rho`, `theta` and
/// `z` each ranging over an interval; exact for surfaces of revolution
/// whose radius and height depend on v alone. Slightly widened against
/// rounding.
pub fn revolution_bound(rho: (f32, f32), theta: (f32, f32), z: (f32, f32)) -> Bound3 {
    let x = mul_range(rho, cos_range(theta.0, theta.1));
    let y = mul_range(rho, sin_range(theta.0, theta.1));
    let b = Bound3::new(Vec3::new(x.0, y.0, z.0.min(z.1)), Vec3::new(x.1, y.1, z.0.max(z.1)));
    let eps = 1e-5 * (b.max - b.min).abs().max_element().max(rho.0.abs().max(rho.1.abs())) + 1e-7;
    b.expand(eps)
}

/// `Sphere radius zmin zmax thetamax`.
#[derive(Clone, Debug, PartialEq)]
pub struct Sphere {
    /// Radius (negative turns the sphere inside out).
    pub radius: f32,
    /// Latitude at v = 0, radians.
    pub phimin: f32,
    /// Latitude at v = 1, radians.
    pub phimax: f32,
    /// Sweep, radians.
    pub thetamax: f32,
    /// Primitive variables.
    pub vars: Vec<SurfaceVar>,
}

impl Sphere {
    /// The sphere of the RI call (angles in degrees, as in RIB).
    pub fn new(radius: f32, zmin: f32, zmax: f32, thetamax: f32, vars: Vec<SurfaceVar>) -> Self {
        let r = radius.abs().max(f32::MIN_POSITIVE);
        let lat = |z: f32| (z / r).clamp(-1.0, 1.0).asin();
        let (zmin, zmax) = (zmin.min(zmax), zmin.max(zmax));
        Sphere {
            radius,
            phimin: if zmin > -r { lat(zmin) } else { -std::f32::consts::FRAC_PI_2 },
            phimax: if zmax < r { lat(zmax) } else { std::f32::consts::FRAC_PI_2 },
            thetamax: thetamax.to_radians(),
            vars,
        }
    }

    fn phi(&self, v: f32) -> f32 {
        self.phimin + v * (self.phimax - self.phimin)
    }

    /// The position of longitude and latitude with these sines and cosines.
    #[inline]
    fn position(&self, (st, ct): (f32, f32), (sp, cp): (f32, f32)) -> Vec3 {
        let r = self.radius;
        Vec3::new(r * cp * ct, r * cp * st, r * sp)
    }

    /// The point of longitude and latitude with these sines and cosines.
    #[inline]
    fn at(&self, (st, ct): (f32, f32), (sp, cp): (f32, f32)) -> SurfacePoint {
        let r = self.radius;
        let dphi = self.phimax - self.phimin;
        SurfacePoint {
            p: self.position((st, ct), (sp, cp)),
            dpdu: Vec3::new(-r * cp * st, r * cp * ct, 0.0) * self.thetamax,
            dpdv: Vec3::new(-r * sp * ct, -r * sp * st, r * cp) * dphi,
        }
    }
}

impl Surface for Sphere {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let (p0, p1) = (self.phi(piece.v0), self.phi(piece.v1));
        let r = self.radius;
        let rho = mul_range((r, r), cos_range(p0, p1));
        let z = mul_range((r, r), sin_range(p0, p1));
        revolution_bound(rho, (piece.u0 * self.thetamax, piece.u1 * self.thetamax), z)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        self.at((u * self.thetamax).sin_cos(), self.phi(v).sin_cos())
    }

    fn eval_lattice(&self, us: &[f32], vs: &[f32], out: &mut Vec<SurfacePoint>) {
        let thetas: Vec<(f32, f32)> = us.iter().map(|&u| (u * self.thetamax).sin_cos()).collect();
        out.clear();
        out.reserve(us.len() * vs.len());
        for &v in vs {
            let phi = self.phi(v).sin_cos();
            for &theta in &thetas {
                out.push(self.at(theta, phi));
            }
        }
    }

    fn eval_positions(&self, us: &[f32], vs: &[f32], out: &mut Vec<Vec3>) {
        out.clear();
        out.reserve(us.len() * vs.len());
        let thetas: Vec<(f32, f32)> = us.iter().map(|&u| (u * self.thetamax).sin_cos()).collect();
        for &v in vs {
            let phi = self.phi(v).sin_cos();
            out.extend(thetas.iter().map(|&theta| self.position(theta, phi)));
        }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

/// The range of `a + v (b - a)` for `v` in `[v0, v1]`, as `(lo, hi)`: a
/// linear function takes its extremes at the ends.
fn lerp_range(a: f32, b: f32, v0: f32, v1: f32) -> (f32, f32) {
    let (x0, x1) = (a + v0 * (b - a), a + v1 * (b - a));
    (x0.min(x1), x0.max(x1))
}

/// `Cylinder radius zmin zmax thetamax`:
/// `P = (r cos theta, r sin theta, zmin + v (zmax - zmin))`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cylinder {
    /// Radius (may be negative).
    pub radius: f32,
    /// Height at v = 0.
    pub zmin: f32,
    /// Height at v = 1.
    pub zmax: f32,
    /// Sweep, radians.
    pub thetamax: f32,
    /// Primitive variables.
    pub vars: Vec<SurfaceVar>,
}

impl Cylinder {
    /// The cylinder of the RI call (thetamax in degrees).
    pub fn new(radius: f32, zmin: f32, zmax: f32, thetamax: f32, vars: Vec<SurfaceVar>) -> Self {
        Cylinder { radius, zmin, zmax, thetamax: thetamax.to_radians(), vars }
    }
}

impl Surface for Cylinder {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let r = self.radius;
        let z = lerp_range(self.zmin, self.zmax, piece.v0, piece.v1);
        revolution_bound((r, r), (piece.u0 * self.thetamax, piece.u1 * self.thetamax), z)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (st, ct) = (u * self.thetamax).sin_cos();
        let r = self.radius;
        SurfacePoint {
            p: Vec3::new(r * ct, r * st, self.zmin + v * (self.zmax - self.zmin)),
            dpdu: Vec3::new(-r * st, r * ct, 0.0) * self.thetamax,
            dpdv: Vec3::new(0.0, 0.0, self.zmax - self.zmin),
        }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

/// `Cone height radius thetamax`:
/// `P = (r (1 - v) cos theta, r (1 - v) sin theta, v height)`, base at
/// v = 0, apex at v = 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Cone {
    /// Height of the apex.
    pub height: f32,
    /// Radius of the base.
    pub radius: f32,
    /// Sweep, radians.
    pub thetamax: f32,
    /// Primitive variables.
    pub vars: Vec<SurfaceVar>,
}

impl Cone {
    /// The cone of the RI call (thetamax in degrees).
    pub fn new(height: f32, radius: f32, thetamax: f32, vars: Vec<SurfaceVar>) -> Self {
        Cone { height, radius, thetamax: thetamax.to_radians(), vars }
    }
}

impl Surface for Cone {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let rho = lerp_range(self.radius, 0.0, piece.v0, piece.v1);
        let z = lerp_range(0.0, self.height, piece.v0, piece.v1);
        revolution_bound(rho, (piece.u0 * self.thetamax, piece.u1 * self.thetamax), z)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (st, ct) = (u * self.thetamax).sin_cos();
        let r = self.radius;
        let rho = r * (1.0 - v);
        SurfacePoint {
            p: Vec3::new(rho * ct, rho * st, v * self.height),
            dpdu: Vec3::new(-rho * st, rho * ct, 0.0) * self.thetamax,
            dpdv: Vec3::new(-r * ct, -r * st, self.height),
        }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

/// `Disk height radius thetamax`:
/// `P = (r (1 - v) cos theta, r (1 - v) sin theta, height)`; v runs from
/// the rim to the centre, so dP/du x dP/dv points along +z.
#[derive(Clone, Debug, PartialEq)]
pub struct Disk {
    /// Height of the disk's plane.
    pub height: f32,
    /// Radius.
    pub radius: f32,
    /// Sweep, radians.
    pub thetamax: f32,
    /// Primitive variables.
    pub vars: Vec<SurfaceVar>,
}

impl Disk {
    /// The disk of the RI call (thetamax in degrees).
    pub fn new(height: f32, radius: f32, thetamax: f32, vars: Vec<SurfaceVar>) -> Self {
        Disk { height, radius, thetamax: thetamax.to_radians(), vars }
    }
}

impl Surface for Disk {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let rho = lerp_range(self.radius, 0.0, piece.v0, piece.v1);
        let h = self.height;
        revolution_bound(rho, (piece.u0 * self.thetamax, piece.u1 * self.thetamax), (h, h))
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (st, ct) = (u * self.thetamax).sin_cos();
        let r = self.radius;
        let rho = r * (1.0 - v);
        SurfacePoint {
            p: Vec3::new(rho * ct, rho * st, self.height),
            dpdu: Vec3::new(-rho * st, rho * ct, 0.0) * self.thetamax,
            dpdv: Vec3::new(-r * ct, -r * st, 0.0),
        }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

/// `Paraboloid rmax zmin zmax thetamax`: `z = zmin + v (zmax - zmin)`,
/// radius `rmax sqrt(z / zmax)`.
///
/// Where `z / zmax` is not positive (the apex, or heights on the wrong
/// side of it) the radius is 0; with `zmax == 0` the surface degenerates
/// to a segment of the z axis. At the apex dr/dv is infinite; there dP/dv
/// is taken along z, so the vertex has a zero Ng, like a sphere's pole.
#[derive(Clone, Debug, PartialEq)]
pub struct Paraboloid {
    /// Radius at `zmax`.
    pub rmax: f32,
    /// Height at v = 0.
    pub zmin: f32,
    /// Height at v = 1.
    pub zmax: f32,
    /// Sweep, radians.
    pub thetamax: f32,
    /// Primitive variables.
    pub vars: Vec<SurfaceVar>,
}

impl Paraboloid {
    /// The paraboloid of the RI call (thetamax in degrees).
    pub fn new(rmax: f32, zmin: f32, zmax: f32, thetamax: f32, vars: Vec<SurfaceVar>) -> Self {
        Paraboloid { rmax, zmin, zmax, thetamax: thetamax.to_radians(), vars }
    }

    /// `z / zmax`, clamped to be non-negative (and 0 when zmax is 0).
    fn ratio(&self, z: f32) -> f32 {
        if self.zmax == 0.0 {
            0.0
        } else {
            (z / self.zmax).max(0.0)
        }
    }
}

impl Surface for Paraboloid {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let z = lerp_range(self.zmin, self.zmax, piece.v0, piece.v1);
        // z / zmax is monotonic in z and sqrt is increasing, so the radius
        // takes its extremes at the ends of the z range.
        let (a, b) = (self.ratio(z.0).sqrt(), self.ratio(z.1).sqrt());
        let rho = mul_range((self.rmax, self.rmax), (a.min(b), a.max(b)));
        revolution_bound(rho, (piece.u0 * self.thetamax, piece.u1 * self.thetamax), z)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (st, ct) = (u * self.thetamax).sin_cos();
        let dz = self.zmax - self.zmin;
        let z = self.zmin + v * dz;
        let q = self.ratio(z).sqrt();
        let rho = self.rmax * q;
        // d rho / dv = rmax * (dz / zmax) / (2 sqrt(z / zmax)).
        let drho = if q > 0.0 { self.rmax * dz / (2.0 * self.zmax * q) } else { 0.0 };
        SurfacePoint {
            p: Vec3::new(rho * ct, rho * st, z),
            dpdu: Vec3::new(-rho * st, rho * ct, 0.0) * self.thetamax,
            dpdv: Vec3::new(drho * ct, drho * st, dz),
        }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

/// `Hyperboloid point1 point2 thetamax`: the segment
/// `(1 - v) point1 + v point2` rotated by theta about z.
#[derive(Clone, Debug, PartialEq)]
pub struct Hyperboloid {
    /// The segment's end at v = 0.
    pub point1: Vec3,
    /// The segment's end at v = 1.
    pub point2: Vec3,
    /// Sweep, radians.
    pub thetamax: f32,
    /// Primitive variables.
    pub vars: Vec<SurfaceVar>,
}

impl Hyperboloid {
    /// The hyperboloid of the RI call (thetamax in degrees).
    pub fn new(point1: Vec3, point2: Vec3, thetamax: f32, vars: Vec<SurfaceVar>) -> Self {
        Hyperboloid { point1, point2, thetamax: thetamax.to_radians(), vars }
    }

    fn line(&self, v: f32) -> Vec3 {
        self.point1 + (self.point2 - self.point1) * v
    }
}

impl Surface for Hyperboloid {
    /// Exact: for a fixed theta each coordinate of the rotated segment is
    /// affine in v, so its extremes over the piece lie on the two boundary
    /// arcs v = v0 and v = v1, each bounded exactly as a circle arc. (The
    /// radius is not monotonic in v, and the point's polar angle drifts
    /// with v, so a plain radius-and-angle interval would be wrong or
    /// loose; the arcs need neither.)
    fn bound(&self, piece: &Piece) -> Bound3 {
        let (t0, t1) = (piece.u0 * self.thetamax, piece.u1 * self.thetamax);
        let arc = |v: f32| {
            let q = self.line(v);
            let rho = q.x.hypot(q.y);
            let alpha = if rho > 0.0 { q.y.atan2(q.x) } else { 0.0 };
            revolution_bound((rho, rho), (alpha + t0, alpha + t1), (q.z, q.z))
        };
        arc(piece.v0).union(arc(piece.v1))
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (st, ct) = (u * self.thetamax).sin_cos();
        let q = self.line(v);
        let d = self.point2 - self.point1;
        let rot = |a: Vec3| Vec3::new(a.x * ct - a.y * st, a.x * st + a.y * ct, a.z);
        let p = rot(q);
        SurfacePoint { p, dpdu: Vec3::new(-p.y, p.x, 0.0) * self.thetamax, dpdv: rot(d) }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

/// `Torus majorradius minorradius phimin phimax thetamax`: with
/// `phi = phimin + v (phimax - phimin)`,
/// `P = ((R + r cos phi) cos theta, (R + r cos phi) sin theta, r sin phi)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Torus {
    /// Distance of the tube's centre from the z axis.
    pub majorradius: f32,
    /// Radius of the tube.
    pub minorradius: f32,
    /// Tube angle at v = 0, radians.
    pub phimin: f32,
    /// Tube angle at v = 1, radians.
    pub phimax: f32,
    /// Sweep, radians.
    pub thetamax: f32,
    /// Primitive variables.
    pub vars: Vec<SurfaceVar>,
}

impl Torus {
    /// The torus of the RI call (angles in degrees).
    pub fn new(
        majorradius: f32,
        minorradius: f32,
        phimin: f32,
        phimax: f32,
        thetamax: f32,
        vars: Vec<SurfaceVar>,
    ) -> Self {
        Torus {
            majorradius,
            minorradius,
            phimin: phimin.to_radians(),
            phimax: phimax.to_radians(),
            thetamax: thetamax.to_radians(),
            vars,
        }
    }

    fn phi(&self, v: f32) -> f32 {
        self.phimin + v * (self.phimax - self.phimin)
    }
}

impl Surface for Torus {
    fn bound(&self, piece: &Piece) -> Bound3 {
        let (p0, p1) = (self.phi(piece.v0), self.phi(piece.v1));
        let r = self.minorradius;
        let c = mul_range((r, r), cos_range(p0, p1));
        let rho = (self.majorradius + c.0, self.majorradius + c.1);
        let z = mul_range((r, r), sin_range(p0, p1));
        revolution_bound(rho, (piece.u0 * self.thetamax, piece.u1 * self.thetamax), z)
    }

    fn eval(&self, u: f32, v: f32) -> SurfacePoint {
        let (st, ct) = (u * self.thetamax).sin_cos();
        let (sp, cp) = self.phi(v).sin_cos();
        let r = self.minorradius;
        let rho = self.majorradius + r * cp;
        let dphi = self.phimax - self.phimin;
        SurfacePoint {
            p: Vec3::new(rho * ct, rho * st, r * sp),
            dpdu: Vec3::new(-rho * st, rho * ct, 0.0) * self.thetamax,
            dpdv: Vec3::new(-r * sp * ct, -r * sp * st, r * cp) * dphi,
        }
    }

    fn vars(&self) -> &[SurfaceVar] {
        &self.vars
    }
}

/// Builds the shape of a quadric request (`Sphere`, `Cone`, `Cylinder`,
/// `Hyperboloid`, `Paraboloid`, `Disk`, `Torus`), checking its primitive
/// variables (one value for constant and uniform, four corners for varying,
/// vertex and facevarying). `None` for any other request.
pub fn from_request(req: &rib::Request, ctx: &BuildContext) -> Result<Option<Vec<Shape>>, PrimError> {
    use rib::Request as R;
    let vars = |params: &rib::ParamList| -> Result<Vec<SurfaceVar>, PrimError> {
        let pv = collect_vars(params, &ClassCounts::QUADRIC, ctx.ncolor)?;
        Ok(pv.iter().map(SurfaceVar::for_quadric).collect())
    };
    let shape = match req {
        R::Sphere { radius, zmin, zmax, thetamax, params } => {
            Shape::Sphere(Sphere::new(*radius, *zmin, *zmax, *thetamax, vars(params)?))
        }
        R::Cone { height, radius, thetamax, params } => {
            Shape::Cone(Cone::new(*height, *radius, *thetamax, vars(params)?))
        }
        R::Cylinder { radius, zmin, zmax, thetamax, params } => {
            Shape::Cylinder(Cylinder::new(*radius, *zmin, *zmax, *thetamax, vars(params)?))
        }
        R::Hyperboloid { point1, point2, thetamax, params } => Shape::Hyperboloid(Hyperboloid::new(
            Vec3::from_array(*point1),
            Vec3::from_array(*point2),
            *thetamax,
            vars(params)?,
        )),
        R::Paraboloid { rmax, zmin, zmax, thetamax, params } => {
            Shape::Paraboloid(Paraboloid::new(*rmax, *zmin, *zmax, *thetamax, vars(params)?))
        }
        R::Disk { height, radius, thetamax, params } => {
            Shape::Disk(Disk::new(*height, *radius, *thetamax, vars(params)?))
        }
        R::Torus { majorradius, minorradius, phimin, phimax, thetamax, params } => {
            Shape::Torus(Torus::new(*majorradius, *minorradius, *phimin, *phimax, *thetamax, vars(params)?))
        }
        _ => return Ok(None),
    };
    Ok(Some(vec![shape]))
}
