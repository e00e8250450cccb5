//! Grids: the diced form of a surface piece, shaded all at once.
//!
//! A grid is `nu x nv` vertices in row-major order (`index = j * nu + i`,
//! `i` along u). Every varying quantity is stored structure-of-arrays, one
//! contiguous `f32` array per component, so that shading runs over
//! contiguous lanes.

use std::sync::Arc;

use crate::math::Vec3;
use rib::Decl;

/// Three components stored as three arrays.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct V3s {
    /// x components.
    pub x: Vec<f32>,
    /// y components.
    pub y: Vec<f32>,
    /// z components.
    pub z: Vec<f32>,
}

impl V3s {
    /// `n` zero vectors.
    pub fn zeros(n: usize) -> Self {
        V3s { x: vec![0.0; n], y: vec![0.0; n], z: vec![0.0; n] }
    }

    /// `n` copies of `v`.
    pub fn splat(n: usize, v: Vec3) -> Self {
        V3s { x: vec![v.x; n], y: vec![v.y; n], z: vec![v.z; n] }
    }

    /// Number of vectors.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Vector `i`.
    #[inline]
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.x[i], self.y[i], self.z[i])
    }

    /// Sets vector `i`.
    #[inline]
    pub fn set(&mut self, i: usize, v: Vec3) {
        self.x[i] = v.x;
        self.y[i] = v.y;
        self.z[i] = v.z;
    }
}

/// A primitive variable on a grid that is not one of the standard ones
/// (user-declared variables, handed to shaders by name).
#[derive(Clone, Debug, PartialEq)]
pub struct GridVar {
    /// The variable's name.
    pub name: Arc<str>,
    /// Its declaration (class, type, array length).
    pub decl: Decl,
    /// Scalars per vertex (components times array length).
    pub size: usize,
    /// `size` planes of `n` values each (`data[c * n + i]`), or, for
    /// constant and uniform variables, just `size` values.
    pub data: Vec<f32>,
    /// Whether the variable is the same at every vertex.
    pub uniform: bool,
}

/// A diced surface piece: positions, derivatives and primitive variables
/// at every vertex. After dicing, positions are in object space; the
/// renderer transforms them to camera space before shading.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Grid {
    /// Vertices along u.
    pub nu: usize,
    /// Vertices along v.
    pub nv: usize,
    /// Position.
    pub p: V3s,
    /// Derivative of P along the surface's u.
    pub dpdu: V3s,
    /// Derivative of P along the surface's v.
    pub dpdv: V3s,
    /// Shading normal: the "N" primitive variable if given, else Ng.
    pub n: V3s,
    /// Geometric normal.
    pub ng: V3s,
    /// Surface parameter u of each vertex (global, in [0, 1]).
    pub u: Vec<f32>,
    /// Surface parameter v of each vertex.
    pub v: Vec<f32>,
    /// Texture coordinate s.
    pub s: Vec<f32>,
    /// Texture coordinate t.
    pub t: Vec<f32>,
    /// Parameter step between neighbouring vertices along u.
    pub du: f32,
    /// Parameter step between neighbouring vertices along v.
    pub dv: f32,
    /// Surface color (the "Cs" variable, or the Color attribute).
    pub cs: V3s,
    /// Surface opacity (the "Os" variable, or the Opacity attribute).
    pub os: V3s,
    /// Whether "N" was given as a primitive variable (else N is Ng).
    pub has_n: bool,
    /// For a grid of `Points`: the radius (half the width, in the space of
    /// P) of each point's disk, which faces the camera. Such a grid is one
    /// row (`nv == 1`) and is sampled as disks, not as micropolygons.
    pub point_radius: Option<Vec<f32>>,
    /// Other primitive variables.
    pub user: Vec<GridVar>,
}

impl Grid {
    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.nu * self.nv
    }

    /// Whether the grid has no vertices.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// A grid of `nu x nv` vertices with every array allocated (zeros).
    pub fn new(nu: usize, nv: usize) -> Self {
        let n = nu * nv;
        Grid {
            nu,
            nv,
            p: V3s::zeros(n),
            dpdu: V3s::zeros(n),
            dpdv: V3s::zeros(n),
            n: V3s::zeros(n),
            ng: V3s::zeros(n),
            u: vec![0.0; n],
            v: vec![0.0; n],
            s: vec![0.0; n],
            t: vec![0.0; n],
            du: 0.0,
            dv: 0.0,
            cs: V3s::zeros(n),
            os: V3s::zeros(n),
            has_n: false,
            point_radius: None,
            user: Vec::new(),
        }
    }

    /// A grid of `copies` vertices in one row, each holding vertex `k`'s
    /// values (uniform variables as they are).
    pub fn vertex(&self, k: usize, copies: usize) -> Grid {
        let one = |v: &V3s| V3s { x: vec![v.x[k]; copies], y: vec![v.y[k]; copies], z: vec![v.z[k]; copies] };
        let n = self.len();
        Grid {
            nu: copies,
            nv: 1,
            p: one(&self.p),
            dpdu: one(&self.dpdu),
            dpdv: one(&self.dpdv),
            n: one(&self.n),
            ng: one(&self.ng),
            u: vec![self.u[k]; copies],
            v: vec![self.v[k]; copies],
            s: vec![self.s[k]; copies],
            t: vec![self.t[k]; copies],
            du: self.du,
            dv: self.dv,
            cs: one(&self.cs),
            os: one(&self.os),
            has_n: self.has_n,
            point_radius: self.point_radius.as_ref().map(|r| vec![r[k]; copies]),
            user: self
                .user
                .iter()
                .map(|var| GridVar {
                    data: if var.uniform {
                        var.data.clone()
                    } else {
                        (0..var.size).flat_map(|c| std::iter::repeat_n(var.data[c * n + k], copies)).collect()
                    },
                    ..var.clone()
                })
                .collect(),
        }
    }
}
