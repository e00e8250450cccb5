//! Geometric primitives: how each RenderMan primitive is bounded, split
//! and diced.
//!
//! Every primitive becomes one or more [`Shape`]s — parametric surfaces over
//! `(u, v)` in `[0, 1]^2` — with their primitive variables attached as
//! [`SurfaceVar`]s. The REYES pipeline only ever sees a shape and a
//! [`Piece`] of its parameter rectangle: it asks for a bound, splits the
//! rectangle until the piece is small on screen, and dices it into a
//! [`Grid`](crate::grid::Grid) with [`dice`].

pub mod cap;
pub mod curves;
pub mod dice;
pub mod nupatch;
pub mod patch;
pub mod points;
pub mod polygon;
pub mod quadric;
pub mod vars;

use std::sync::Arc;

use crate::math::{Bound3, Mat4, Vec3};
use crate::grid::V3s;

pub use dice::dice;
pub use vars::{ClassCounts, PrimVar, SurfaceVar, VarInterp};

/// A family's constructor: the shapes of a request, or `None` if the
/// request belongs to another family.
type Family = fn(&rib::Request, &BuildContext) -> Result<Option<Vec<Shape>>, vars::PrimError>;

/// Builds the shapes of a geometric request: `None` if the request is not
/// a primitive any family knows.
pub fn from_request(req: &rib::Request, ctx: &BuildContext) -> Result<Option<Vec<Shape>>, vars::PrimError> {
    let families: [Family; 6] = [
        quadric::from_request,
        patch::from_request,
        polygon::from_request,
        nupatch::from_request,
        points::from_request,
        curves::from_request,
    ];
    for f in families {
        if let Some(shapes) = f(req, ctx)? {
            return Ok(Some(shapes));
        }
    }
    Ok(None)
}

/// What building a primitive from its request needs from the graphics
/// state.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildContext {
    /// Components of a color (`ColorSamples`; 3 unless changed).
    pub ncolor: usize,
    /// The current u basis (`Basis`): the sixteen numbers of RenderMan's
    /// matrix `M` (RISpec 5.2, row after row) loaded with
    /// [`mat4_from_rib`](crate::math::mat4_from_rib), so this `Mat4` is
    /// `M` transposed. A cubic segment over control points `G0..G3` is
    /// `P(t) = [t^3 t^2 t 1] * M * [G0 G1 G2 G3]^T`: the weight of `Gj` is
    /// `(ubasis * Vec4::new(t^3, t^2, t, 1))[j]`. Make one with
    /// [`patch::basis_from_spec`]. (`Default` gives the identity, which is
    /// the power basis; RenderMan's default, Bezier, is the RI state's.)
    pub ubasis: Mat4,
    /// Control points between successive u segments of a patch mesh.
    pub ustep: usize,
    /// The current v basis, as `ubasis` (also the basis of cubic Curves).
    pub vbasis: Mat4,
    /// Control points between successive v segments (also of cubic Curves).
    pub vstep: usize,
    /// Object to camera space (for primitives that face the camera:
    /// Points and Curves).
    pub camera_from_object: Mat4,
}

impl Default for BuildContext {
    fn default() -> Self {
        BuildContext {
            ncolor: 3,
            ubasis: Mat4::IDENTITY,
            ustep: 3,
            vbasis: Mat4::IDENTITY,
            vstep: 3,
            camera_from_object: Mat4::IDENTITY,
        }
    }
}

/// A sub-rectangle of a surface's parameter space `[0, 1]^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Piece {
    /// Start of the u range.
    pub u0: f32,
    /// End of the u range.
    pub u1: f32,
    /// Start of the v range.
    pub v0: f32,
    /// End of the v range.
    pub v1: f32,
}

impl Piece {
    /// The whole surface.
    pub const WHOLE: Piece = Piece { u0: 0.0, u1: 1.0, v0: 0.0, v1: 1.0 };

    /// The two halves, split across u (`along_u`) or v.
    pub fn halves(&self, along_u: bool) -> [Piece; 2] {
        if along_u {
            let m = 0.5 * (self.u0 + self.u1);
            [Piece { u1: m, ..*self }, Piece { u0: m, ..*self }]
        } else {
            let m = 0.5 * (self.v0 + self.v1);
            [Piece { v1: m, ..*self }, Piece { v0: m, ..*self }]
        }
    }
}

/// Position and first derivatives of a surface at one `(u, v)`, in object
/// space; derivatives are with respect to the global `u` and `v`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SurfacePoint {
    /// Position.
    pub p: Vec3,
    /// dP/du.
    pub dpdu: Vec3,
    /// dP/dv.
    pub dpdv: Vec3,
}

/// What a split produces.
pub enum Split {
    /// Sub-rectangles of the same shape (parametric surfaces).
    Pieces(Vec<Piece>),
    /// New shapes, each to be taken whole (point sets, curve groups).
    Shapes(Vec<Arc<Shape>>),
}

/// The operations every primitive family provides to the pipeline.
pub trait Surface {
    /// An object-space bound of the surface over `piece`; it must contain
    /// every point [`Surface::eval`] returns there (tests check this).
    fn bound(&self, piece: &Piece) -> Bound3;

    /// Position and derivatives at global parameters `(u, v)`.
    fn eval(&self, u: f32, v: f32) -> SurfacePoint;

    /// [`Surface::eval`] at every `(us[i], vs[j])`, row after row (`v`
    /// outer) into `out` (`us.len() * vs.len()` points): the same values.
    /// Families whose evaluation separates in u and v override it (a
    /// sphere's lattice needs one sine and cosine per row and column, not
    /// per point).
    fn eval_lattice(&self, us: &[f32], vs: &[f32], out: &mut Vec<SurfacePoint>) {
        out.clear();
        out.extend(vs.iter().flat_map(|&v| us.iter().map(move |&u| (u, v))).map(|(u, v)| self.eval(u, v)));
    }

    /// [`Surface::eval_lattice`]'s positions, dP/du, dP/dv and their cross
    /// product (Ng) as planes, for families that evaluate them faster so
    /// (array by array, in vector code); `None` for the others. The same
    /// values.
    fn eval_lattice_planes(&self, _us: &[f32], _vs: &[f32]) -> Option<(V3s, V3s, V3s, V3s)> {
        None
    }

    /// The positions of [`Surface::eval_lattice`]'s points (the same
    /// values), for callers that need no derivatives.
    fn eval_positions(&self, us: &[f32], vs: &[f32], out: &mut Vec<Vec3>) {
        out.clear();
        out.extend(vs.iter().flat_map(|&v| us.iter().map(move |&u| (u, v))).map(|(u, v)| self.eval(u, v).p));
    }

    /// The primitive variables (other than P) of this surface.
    fn vars(&self) -> &[SurfaceVar];

    /// Evaluates a vertex-class variable (interpolated like P) whose control
    /// values are `values` (`size` scalars each) at `(u, v)` into `out`.
    /// The default is bilinear over four corner values, which is right for
    /// quadrics, bilinear patches and polygons.
    fn eval_vertex(&self, values: &[f32], size: usize, u: f32, v: f32, out: &mut [f32]) {
        vars::bilinear(values, size, u, v, out)
    }

    /// Splits `piece` in two across u or v. Families that are not one
    /// parametric surface (points, curve groups) return new shapes instead.
    fn split(&self, piece: &Piece, along_u: bool) -> Split {
        Split::Pieces(piece.halves(along_u).to_vec())
    }

    /// For point sets: dice into a points grid (one vertex per point)
    /// instead of a lattice, with `defaults` where the set has no Cs, Os.
    /// `None` for surfaces.
    fn dice_points(&self, _camera_from_object: &Mat4, _defaults: &dice::DiceDefaults) -> Option<crate::grid::Grid> {
        None
    }
}

macro_rules! shapes {
    ($( $(#[$m:meta])* $name:ident($ty:ty), )*) => {
        /// Every primitive family, as one closed set.
        #[allow(missing_docs)]
        pub enum Shape {
            $( $(#[$m])* $name($ty), )*
        }

        impl Shape {
            /// The family's implementation of the pipeline operations.
            pub fn surface(&self) -> &dyn Surface {
                match self {
                    $( Shape::$name(s) => s.surface_ref(), )*
                }
            }
        }
    };
}

shapes! {
    Sphere(quadric::Sphere),
    Cone(quadric::Cone),
    Cylinder(quadric::Cylinder),
    Hyperboloid(quadric::Hyperboloid),
    Paraboloid(quadric::Paraboloid),
    Disk(quadric::Disk),
    Torus(quadric::Torus),
    // Boxed: they are hundreds of bytes, and a frame of spheres would
    // carry that size in every shape.
    PatchMesh(Box<patch::PatchMesh>),
    Bilinear(polygon::BilinearPatch),
    NuPatch(Box<nupatch::NuPatch>),
    Points(points::PointSet),
    Curve(Box<curves::Curve>),
    /// One side of a sphere, laid out as the camera sees it (made by the
    /// hider, never by a request).
    SphereCap(Box<cap::SphereCap>),
}

/// A shape's payload as the pipeline's trait object, boxed or not.
trait SurfaceRef {
    fn surface_ref(&self) -> &dyn Surface;
}

impl<T: Surface> SurfaceRef for T {
    fn surface_ref(&self) -> &dyn Surface {
        self
    }
}

macro_rules! boxed_surface_ref {
    ($($ty:ty),*) => {$(
        impl SurfaceRef for Box<$ty> {
            fn surface_ref(&self) -> &dyn Surface {
                &**self
            }
        }
    )*};
}

boxed_surface_ref!(patch::PatchMesh, nupatch::NuPatch, curves::Curve, cap::SphereCap);
