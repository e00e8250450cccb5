//! Grids: the diced form of a surface piece, shaded all at once.
//!
//! A grid is `nu x nv` vertices in row-major order (`index = j * nu + i`,
//! `i` along u). Every varying quantity is stored structure-of-arrays, one
//! contiguous `f32` array per component, so that shading runs over
//! contiguous lanes.

use std::sync::Arc;

use crate::math::Vec3;
use rib::Decl;

/// Three components stored as three planes of one array: the x of every
/// vector, then every y, then every z (the layout the shading VM reads and
/// writes, so that a grid's arrays pass to and from it without copies).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct V3s {
    planes: Vec<f32>,
    n: usize,
}

impl V3s {
    /// `n` zero vectors.
    pub fn zeros(n: usize) -> Self {
        V3s { planes: vec![0.0; 3 * n], n }
    }

    /// `n` copies of `v`.
    pub fn splat(n: usize, v: Vec3) -> Self {
        let mut planes = Vec::with_capacity(3 * n);
        planes.resize(n, v.x);
        planes.resize(2 * n, v.y);
        planes.resize(3 * n, v.z);
        V3s { planes, n }
    }

    /// The vectors of three planes laid end to end (`3 n` values).
    pub fn from_planes(planes: Vec<f32>) -> Self {
        let n = planes.len() / 3;
        debug_assert_eq!(planes.len(), 3 * n, "three planes of equal length");
        V3s { planes, n }
    }

    /// The three planes, end to end.
    pub fn planes(&self) -> &[f32] {
        &self.planes
    }

    /// Number of vectors.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The x components.
    pub fn x(&self) -> &[f32] {
        &self.planes[..self.n]
    }

    /// The y components.
    pub fn y(&self) -> &[f32] {
        &self.planes[self.n..2 * self.n]
    }

    /// The z components.
    pub fn z(&self) -> &[f32] {
        &self.planes[2 * self.n..]
    }

    /// The x, y and z components.
    pub fn xyz(&self) -> (&[f32], &[f32], &[f32]) {
        (self.x(), self.y(), self.z())
    }

    /// The x, y and z components, to write.
    pub fn xyz_mut(&mut self) -> (&mut [f32], &mut [f32], &mut [f32]) {
        let (x, yz) = self.planes.split_at_mut(self.n);
        let (y, z) = yz.split_at_mut(self.n);
        (x, y, z)
    }

    /// Vector `i`.
    #[inline]
    pub fn get(&self, i: usize) -> Vec3 {
        Vec3::new(self.planes[i], self.planes[self.n + i], self.planes[2 * self.n + i])
    }

    /// Sets vector `i`.
    #[inline]
    pub fn set(&mut self, i: usize, v: Vec3) {
        assert!(i < self.n, "vector {i} of {}", self.n);
        self.planes[i] = v.x;
        self.planes[self.n + i] = v.y;
        self.planes[2 * self.n + i] = v.z;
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
    /// Where dP/du x dP/dv vanishes — the pole of a sphere, the apex of a
    /// cone or paraboloid, the centre of a disk — takes Ng from the next
    /// vertex along v towards the grid's inside (down from the first row,
    /// up from any other), else along u: the normal a vanishing step away.
    /// A zero Ng would shade the point as if unlit. A vertex counts as
    /// degenerate when its |Ng| is under 1e-6 of that neighbour's, so that
    /// the windows of a grid (poles lie on its first or last row) decide
    /// as the whole grid does.
    pub fn fix_degenerate_normals(&mut self) {
        let (nu, nv) = (self.nu, self.nv);
        if nu * nv != self.ng.len() {
            return;
        }
        // Most grids have none: then no vertex is under 1e-6 of the largest.
        let (x, y, z) = self.ng.xyz();
        let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
        for ((x, y), z) in x.iter().zip(y).zip(z) {
            let l = x * x + y * y + z * z;
            lo = lo.min(l);
            hi = hi.max(l);
        }
        if lo > hi * 1e-12 {
            return;
        }
        let orig = self.ng.clone();
        for j in 0..nv {
            let step: isize = if j == 0 { 1 } else { -1 };
            for i in 0..nu {
                let k = j * nu + i;
                let l = orig.get(k).length_squared();
                let (i, j) = (i as isize, j as isize);
                for (ci, cj) in [(i, j + step), (i, j - step), (i + 1, j), (i - 1, j)] {
                    if ci < 0 || cj < 0 || ci >= nu as isize || cj >= nv as isize {
                        continue;
                    }
                    let m = orig.get(cj as usize * nu + ci as usize);
                    let lm = m.length_squared();
                    if lm > 0.0 && lm.is_finite() {
                        if l <= lm * 1e-12 {
                            self.ng.set(k, m);
                        }
                        break;
                    }
                }
            }
        }
    }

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
        let one = |v: &V3s| V3s::splat(copies, v.get(k));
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
