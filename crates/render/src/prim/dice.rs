//! The generic dicer: evaluate a surface over a lattice of its parameter
//! rectangle and fill a grid.

use crate::grid::{Grid, GridVar, V3s};
use crate::math::Vec3;
use crate::prim::vars::bilinear;
use crate::prim::{Piece, Surface, SurfacePoint, VarInterp};

/// Values a grid takes where the primitive gives no variable: the
/// attribute state's Color, Opacity and TextureCoordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiceDefaults {
    /// Cs when the primitive has no "Cs".
    pub color: Vec3,
    /// Os when the primitive has no "Os".
    pub opacity: Vec3,
    /// (s, t) at the corners (u, v) = (0,0), (1,0), (0,1), (1,1).
    pub st: [f32; 8],
}

impl Default for DiceDefaults {
    fn default() -> Self {
        DiceDefaults { color: Vec3::ONE, opacity: Vec3::ONE, st: [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0] }
    }
}

/// `f` of every point, as three arrays.
#[inline(always)]
fn planes(points: &[SurfacePoint], f: impl Fn(&SurfacePoint) -> Vec3) -> V3s {
    let mut planes = Vec::with_capacity(3 * points.len());
    planes.extend(points.iter().map(|sp| f(sp).x));
    planes.extend(points.iter().map(|sp| f(sp).y));
    planes.extend(points.iter().map(|sp| f(sp).z));
    V3s::from_planes(planes)
}

/// Dices `piece` of `surface` into `nu x nv` vertices (each at least 2).
///
/// Positions, derivatives and normals are in object space; Ng is
/// dP/du x dP/dv (the renderer orients it). Variables named "s", "t", "st",
/// "Cs", "Os" and "N" fill the standard fields; all others go to
/// `grid.user`.
pub fn dice(surface: &dyn Surface, piece: &Piece, nu: usize, nv: usize, defaults: &DiceDefaults) -> Grid {
    dice_window(surface, piece, nu, nv, [0, nu, 0, nv], defaults)
}

/// Parameters (u, v) of vertex (i, j) of `piece` diced into `nu x nv`
/// vertices: the lattice [`dice`] uses, its last row and column exactly
/// on the piece's edges.
#[inline]
pub fn lattice_uv(piece: &Piece, nu: usize, nv: usize, i: usize, j: usize) -> (f32, f32) {
    let du = (piece.u1 - piece.u0) / (nu - 1) as f32;
    let dv = (piece.v1 - piece.v0) / (nv - 1) as f32;
    let u = if i + 1 == nu { piece.u1 } else { piece.u0 + du * i as f32 };
    let v = if j + 1 == nv { piece.v1 } else { piece.v0 + dv * j as f32 };
    (u, v)
}

/// The vertices `i0..i1` along u and `j0..j1` along v of the grid that
/// [`dice`] makes of `piece` at `nu x nv`: the same values, bit for bit,
/// as that grid's (a window of at least 2 x 2 vertices).
pub fn dice_window(
    surface: &dyn Surface,
    piece: &Piece,
    full_nu: usize,
    full_nv: usize,
    [i0, i1, j0, j1]: [usize; 4],
    defaults: &DiceDefaults,
) -> Grid {
    assert!(full_nu >= 2 && full_nv >= 2, "a grid needs at least 2 x 2 vertices");
    assert!(i0 + 2 <= i1 && i1 <= full_nu && j0 + 2 <= j1 && j1 <= full_nv, "a window of at least 2 x 2 vertices");
    let (nu, nv) = (i1 - i0, j1 - j0);
    let n = nu * nv;
    let us: Vec<f32> = (i0..i1).map(|i| lattice_uv(piece, full_nu, full_nv, i, 0).0).collect();
    let vs: Vec<f32> = (j0..j1).map(|j| lattice_uv(piece, full_nu, full_nv, 0, j).1).collect();
    let (p, dpdu, dpdv, ng) = surface.eval_lattice_planes(&us, &vs).unwrap_or_else(|| {
        let mut points = Vec::with_capacity(n);
        surface.eval_lattice(&us, &vs, &mut points);
        // Each array is written once, at its size (no zeros first).
        (planes(&points, |sp| sp.p), planes(&points, |sp| sp.dpdu), planes(&points, |sp| sp.dpdv), planes(&points, |sp| sp.dpdu.cross(sp.dpdv)))
    });
    let mut g = Grid {
        nu,
        nv,
        p,
        dpdu,
        dpdv,
        ng,
        u: vec![0.0; n],
        v: vec![0.0; n],
        du: (piece.u1 - piece.u0) / (full_nu - 1) as f32,
        dv: (piece.v1 - piece.v0) / (full_nv - 1) as f32,
        ..Grid::default()
    };
    for (j, (ur, vr)) in g.u.chunks_exact_mut(nu).zip(g.v.chunks_exact_mut(nu)).enumerate() {
        ur.copy_from_slice(&us);
        vr.fill(vs[j]);
    }
    let mut have_s = false;
    let mut have_t = false;
    let mut have_cs = false;
    let mut have_os = false;
    let mut scratch = Vec::new();
    for var in surface.vars() {
        let size = var.size;
        scratch.resize(size, 0.0);
        // Evaluate the variable at every vertex into planar storage.
        let eval_all = |scratch: &mut Vec<f32>| -> Vec<f32> {
            let mut planes = vec![0.0f32; size * n];
            for k in 0..n {
                match &var.interp {
                    VarInterp::Constant(c) => scratch.copy_from_slice(c),
                    VarInterp::Bilinear(c) => bilinear(c, size, g.u[k], g.v[k], scratch),
                    VarInterp::Vertex(c) => surface.eval_vertex(c, size, g.u[k], g.v[k], scratch),
                }
                for (c, x) in scratch.iter().enumerate() {
                    planes[c * n + k] = *x;
                }
            }
            planes
        };
        match (&*var.name, size) {
            ("s", 1) => {
                g.s = eval_all(&mut scratch);
                have_s = true;
            }
            ("t", 1) => {
                g.t = eval_all(&mut scratch);
                have_t = true;
            }
            ("st", 2) => {
                let planes = eval_all(&mut scratch);
                g.s = planes[..n].to_vec();
                g.t = planes[n..].to_vec();
                have_s = true;
                have_t = true;
            }
            ("Cs", 3) | ("Os", 3) | ("N", 3) => {
                let planes = eval_all(&mut scratch);
                let v3 = V3s::from_planes(planes);
                match &*var.name {
                    "Cs" => {
                        g.cs = v3;
                        have_cs = true;
                    }
                    "Os" => {
                        g.os = v3;
                        have_os = true;
                    }
                    _ => {
                        g.n = v3;
                        g.has_n = true;
                    }
                }
            }
            _ => {
                let (data, uniform) = match &var.interp {
                    VarInterp::Constant(c) => (c.to_vec(), true),
                    _ => (eval_all(&mut scratch), false),
                };
                g.user.push(GridVar { name: var.name.clone(), decl: var.decl, size, data, uniform });
            }
        }
    }
    if !have_s || !have_t {
        let mut st = [0.0f32; 2];
        let (mut s, mut t) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for k in 0..n {
            bilinear(&defaults.st, 2, g.u[k], g.v[k], &mut st);
            s.push(st[0]);
            t.push(st[1]);
        }
        if !have_s {
            g.s = s;
        }
        if !have_t {
            g.t = t;
        }
    }
    if !have_cs {
        g.cs = V3s::splat(n, defaults.color);
    }
    if !have_os {
        g.os = V3s::splat(n, defaults.opacity);
    }
    if !g.has_n {
        g.n = g.ng.clone();
    }
    g
}
