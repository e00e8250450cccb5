//! Property tests of the primitives: bounds hold every diced point.

use render::math::{Bound3, Vec3};
use render::prim::dice::DiceDefaults;
use render::prim::quadric::{self, Cone, Cylinder, Disk, Hyperboloid, Paraboloid, Sphere, Torus};
use render::prim::vars::PrimError;
use render::prim::{dice, BuildContext, Piece, Shape, Surface, VarInterp};

/// Dices `s` finely over `piece` and checks each vertex lies in the bound.
pub fn assert_bound_holds(s: &dyn Surface, piece: &Piece) {
    let b: Bound3 = s.bound(piece);
    let g = dice(s, piece, 33, 33, &DiceDefaults::default());
    for k in 0..g.len() {
        let p = g.p.get(k);
        assert!(b.contains(p), "point {p:?} outside bound {b:?} of piece {piece:?}");
    }
}

fn pieces() -> Vec<Piece> {
    let mut out = vec![Piece::WHOLE];
    for a in Piece::WHOLE.halves(true) {
        for b in a.halves(false) {
            out.push(b);
            out.extend(b.halves(true));
        }
    }
    out
}

#[test]
fn sphere_bounds_hold() {
    for (r, zmin, zmax, tmax) in
        [(1.0, -1.0, 1.0, 360.0), (2.0, -0.5, 1.5, 270.0), (-1.0, -1.0, 1.0, 360.0), (1.0, 0.2, 0.9, -120.0)]
    {
        let s = Sphere::new(r, zmin, zmax, tmax, Vec::new());
        for p in pieces() {
            assert_bound_holds(&s, &p);
        }
    }
}

#[test]
fn sphere_normals_point_outward() {
    let s = Sphere::new(1.0, -1.0, 1.0, 360.0, Vec::new());
    let g = dice(&s, &Piece::WHOLE, 9, 9, &DiceDefaults::default());
    for k in 0..g.len() {
        let (p, n) = (g.p.get(k), g.ng.get(k));
        if n.length() > 1e-4 {
            assert!(p.dot(n) > 0.0, "normal {n:?} at {p:?} points inward");
        }
    }
}

/// One quadric under test: a label, the surface, and whether its
/// parametrisation is smooth everywhere inside the parameter square (so
/// that finite differences apply).
struct Case {
    label: String,
    surface: Box<dyn Surface>,
    smooth: bool,
}

fn case(label: impl Into<String>, surface: impl Surface + 'static, smooth: bool) -> Case {
    Case { label: label.into(), surface: Box::new(surface), smooth }
}

/// Every quadric with several parameter sets: ordinary ones, negative
/// sweeps and radii, sweeps past a full turn, and degenerate ones.
fn quadric_cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (r, zmin, zmax, tmax) in [
        (1.0, -1.0, 1.0, 360.0),
        (2.0, -0.5, 1.5, 270.0),
        (-1.0, -1.0, 1.0, 360.0),
        (1.0, 0.2, 0.9, -120.0),
        (1.0, 0.5, 0.5, 90.0),
        (1.0, 3.0, -3.0, 45.0),
    ] {
        // The sphere clamps to its poles, where phi has a kink only at the
        // clamp; its interior is smooth.
        out.push(case(format!("Sphere {r} {zmin} {zmax} {tmax}"), Sphere::new(r, zmin, zmax, tmax, Vec::new()), true));
    }
    for (r, zmin, zmax, tmax) in [
        (1.0, -1.0, 1.0, 360.0),
        (0.5, 0.0, 2.0, 200.0),
        (-1.5, -1.0, 1.0, 360.0),
        (1.0, 1.0, -1.0, -90.0),
        (1.0, 0.3, 0.3, 360.0),
        (0.0, 0.0, 1.0, 360.0),
        (2.0, -1.0, 1.0, 720.0),
    ] {
        out.push(case(
            format!("Cylinder {r} {zmin} {zmax} {tmax}"),
            Cylinder::new(r, zmin, zmax, tmax, Vec::new()),
            true,
        ));
    }
    for (h, r, tmax) in [
        (1.0, 1.0, 360.0),
        (2.0, 0.5, 135.0),
        (-1.0, 1.0, 360.0),
        (1.0, -2.0, -270.0),
        (0.0, 1.0, 360.0),
        (1.0, 0.0, 360.0),
        (1.0, 1.0, 0.0),
    ] {
        out.push(case(format!("Cone {h} {r} {tmax}"), Cone::new(h, r, tmax, Vec::new()), true));
    }
    for (h, r, tmax) in [(0.0, 1.0, 360.0), (1.5, 2.0, 100.0), (-1.0, -1.0, -300.0), (0.5, 0.0, 360.0)] {
        out.push(case(format!("Disk {h} {r} {tmax}"), Disk::new(h, r, tmax, Vec::new()), true));
    }
    for (rmax, zmin, zmax, tmax) in [
        (1.0, 0.0, 1.0, 360.0),
        (2.0, 0.25, 3.0, 210.0),
        (-1.0, 0.0, 2.0, -360.0),
        (1.0, -2.0, -0.5, 360.0),
        (1.0, 0.5, 0.5, 360.0),
        (1.0, 1.0, 0.0, 360.0),
        (1.0, 0.0, 0.0, 360.0),
    ] {
        // zmax == 0 and the apex at v = 0 are singular or clamped.
        let smooth = zmax != 0.0 && zmin / zmax > 0.0;
        out.push(case(
            format!("Paraboloid {rmax} {zmin} {zmax} {tmax}"),
            Paraboloid::new(rmax, zmin, zmax, tmax, Vec::new()),
            smooth,
        ));
    }
    let v = Vec3::new;
    for (p1, p2, tmax) in [
        (v(1.0, 0.0, -1.0), v(1.0, 0.0, 1.0), 360.0),
        (v(1.0, -1.0, -1.0), v(1.0, 1.0, 1.0), 360.0),
        (v(1.0, -1.0, -1.0), v(1.0, 1.0, 1.0), 90.0),
        (v(0.5, 2.0, 0.0), v(2.0, -0.3, 1.0), -150.0),
        (v(0.0, 0.0, 0.0), v(1.0, 0.0, 0.0), 360.0),
        (v(-1.0, -1.0, 0.5), v(1.0, 1.0, -0.5), 200.0),
        (v(0.3, 0.7, 0.2), v(0.3, 0.7, 0.2), 360.0),
        (v(2.0, 1.0, 0.0), v(-1.0, 3.0, 2.0), 30.0),
    ] {
        out.push(case(format!("Hyperboloid {p1} {p2} {tmax}"), Hyperboloid::new(p1, p2, tmax, Vec::new()), true));
    }
    for (rmaj, rmin, pmin, pmax, tmax) in [
        (1.0, 0.25, 0.0, 360.0, 360.0),
        (2.0, 0.5, -90.0, 90.0, 270.0),
        (0.5, 1.0, 0.0, 360.0, 360.0),
        (1.0, -0.3, 45.0, -200.0, -100.0),
        (1.0, 0.5, 30.0, 30.0, 360.0),
        (0.0, 0.0, 0.0, 360.0, 360.0),
    ] {
        out.push(case(
            format!("Torus {rmaj} {rmin} {pmin} {pmax} {tmax}"),
            Torus::new(rmaj, rmin, pmin, pmax, tmax, Vec::new()),
            true,
        ));
    }
    out
}

#[test]
fn quadric_bounds_hold() {
    for c in quadric_cases() {
        for p in pieces() {
            let b = c.surface.bound(&p);
            assert!(!b.is_empty() && b.min.is_finite() && b.max.is_finite(), "{}: bad bound {b:?} of {p:?}", c.label);
            assert_bound_holds(&*c.surface, &p);
        }
    }
}

/// The bounds are exact up to a small widening: each face of the box
/// touches the densely sampled surface.
#[test]
fn quadric_bounds_are_tight() {
    for c in quadric_cases() {
        for p in pieces() {
            let b = c.surface.bound(&p);
            let (nu, nv) = (721, 129);
            let mut s = Bound3::EMPTY;
            for j in 0..nv {
                let v = p.v0 + (p.v1 - p.v0) * j as f32 / (nv - 1) as f32;
                for i in 0..nu {
                    let u = p.u0 + (p.u1 - p.u0) * i as f32 / (nu - 1) as f32;
                    s = s.with(c.surface.eval(u, v).p);
                }
            }
            let scale = (s.max - s.min).max_element().max(s.max.abs().max_element()).max(s.min.abs().max_element());
            let tol = 1e-3 * scale + 1e-5;
            let slack = (s.min - b.min).max(b.max - s.max);
            assert!(slack.max_element() <= tol, "{}: bound {b:?} of {p:?} loose against samples {s:?}", c.label);
        }
    }
}

/// dP/du and dP/dv from `eval` match central differences of P.
#[test]
fn quadric_derivatives_match_finite_differences() {
    let h = 1e-3;
    for c in quadric_cases().into_iter().filter(|c| c.smooth) {
        let s = &*c.surface;
        for j in 1..10 {
            for i in 0..=10 {
                let (u, v) = (i as f32 / 10.0, j as f32 / 10.0);
                let sp = s.eval(u, v);
                let fu = (s.eval(u + h, v).p - s.eval(u - h, v).p) / (2.0 * h);
                let fv = (s.eval(u, v + h).p - s.eval(u, v - h).p) / (2.0 * h);
                let close = |a: Vec3, b: Vec3| (a - b).length() <= 2e-3 * (1.0 + b.length());
                assert!(close(fu, sp.dpdu), "{} at ({u}, {v}): dPdu {:?}, differences {fu:?}", c.label, sp.dpdu);
                assert!(close(fv, sp.dpdv), "{} at ({u}, {v}): dPdv {:?}, differences {fv:?}", c.label, sp.dpdv);
            }
        }
    }
}

/// Checks `outward(p, ng) > 0` at every vertex with a non-degenerate Ng.
fn assert_normals(label: &str, s: &dyn Surface, outward: impl Fn(Vec3, Vec3) -> f32) {
    let g = dice(s, &Piece::WHOLE, 9, 9, &DiceDefaults::default());
    let mut checked = 0;
    for k in 0..g.len() {
        let (p, n) = (g.p.get(k), g.ng.get(k));
        // On the axis (a cone's apex) "outward" is not defined.
        let on_axis = p.x.abs() < 1e-6 && p.y.abs() < 1e-6;
        if n.length() > 1e-4 && !on_axis {
            assert!(outward(p, n) > 0.0, "{label}: normal {n:?} at {p:?} points the wrong way");
            checked += 1;
        }
    }
    assert!(checked > g.len() / 2, "{label}: too few non-degenerate normals");
}

fn radial(p: Vec3, n: Vec3) -> f32 {
    p.x * n.x + p.y * n.y
}

#[test]
fn quadric_normals_point_outward() {
    for tmax in [360.0, 120.0] {
        assert_normals("cylinder", &Cylinder::new(1.0, -1.0, 1.0, tmax, Vec::new()), radial);
        assert_normals("cylinder r<0", &Cylinder::new(-1.0, -1.0, 1.0, tmax, Vec::new()), radial);
        // Outward and, the apex being on top, upward.
        assert_normals("cone", &Cone::new(2.0, 1.0, tmax, Vec::new()), |p, n| radial(p, n).min(n.z));
        // Opening upward: outward and downward.
        assert_normals("paraboloid", &Paraboloid::new(1.0, 0.0, 2.0, tmax, Vec::new()), |p, n| radial(p, n).min(-n.z));
        assert_normals("paraboloid zmin>0", &Paraboloid::new(1.5, 0.5, 2.0, tmax, Vec::new()), |p, n| {
            radial(p, n).min(-n.z)
        });
        assert_normals("disk", &Disk::new(0.5, 1.0, tmax, Vec::new()), |_, n| n.z);
        assert_normals("disk at h<0", &Disk::new(-2.0, 3.0, tmax, Vec::new()), |_, n| n.z);
        let hyps = [
            (Vec3::new(1.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 1.0)),
            (Vec3::new(1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, 1.0)),
            (Vec3::new(0.5, 0.0, 0.0), Vec3::new(0.0, 2.0, 1.0)),
        ];
        for (p1, p2) in hyps {
            assert_normals("hyperboloid", &Hyperboloid::new(p1, p2, tmax, Vec::new()), radial);
        }
        for (rmaj, rmin, pmin, pmax) in [(1.0, 0.25, 0.0, 360.0), (2.0, 0.5, -90.0, 90.0), (1.0, 0.5, 90.0, 270.0)] {
            let t = Torus::new(rmaj, rmin, pmin, pmax, tmax, Vec::new());
            // Away from the tube's centre circle.
            assert_normals("torus", &t, |p, n| {
                let c = Vec3::new(p.x, p.y, 0.0).normalize() * rmaj;
                (p - c).dot(n)
            });
        }
        assert_normals("sphere", &Sphere::new(1.0, -1.0, 1.0, tmax, Vec::new()), |p, n| p.dot(n));
    }
}

fn request(rib: &str) -> rib::Request {
    let mut reqs: Vec<_> = rib::Parser::new(rib.as_bytes(), "<test>").collect();
    assert_eq!(reqs.len(), 1, "{rib}");
    match reqs.remove(0) {
        Ok(r) => r.value,
        Err(e) => panic!("{rib}: {e}"),
    }
}

fn build(rib: &str) -> Result<Option<Vec<Shape>>, PrimError> {
    quadric::from_request(&request(rib), &BuildContext::default())
}

const QUADRIC_RIB: [&str; 7] = [
    "Sphere 1 -0.5 1 300",
    "Cone 2 0.5 270",
    "Cylinder 1 -1 2 -90",
    "Hyperboloid 1 0 -1 0 1 1 360",
    "Paraboloid 1 0.25 2 180",
    "Disk 0.5 2 360",
    "Torus 1 0.25 -90 180 270",
];

#[test]
fn from_request_builds_every_quadric() {
    let cs = " \"varying color Cs\" [1 0 0  0 1 0  0 0 1  1 1 1] \"constant float k\" 3";
    for rib in QUADRIC_RIB {
        let shapes = match build(&format!("{rib}{cs}")) {
            Ok(Some(s)) => s,
            Ok(None) => panic!("{rib}: not taken as a quadric"),
            Err(e) => panic!("{rib}: {e}"),
        };
        assert_eq!(shapes.len(), 1);
        let s = shapes[0].surface();
        assert_eq!(s.vars().len(), 2, "{rib}");
        assert!(matches!(&s.vars()[0].interp, VarInterp::Bilinear(c) if c.len() == 12), "{rib}");
        assert!(matches!(&s.vars()[1].interp, VarInterp::Constant(c) if **c == [3.0]), "{rib}");
        for p in pieces() {
            assert_bound_holds(s, &p);
        }
        // The corners of the grid carry the four corner colours.
        let g = dice(s, &Piece::WHOLE, 5, 5, &DiceDefaults::default());
        assert_eq!(g.cs.get(0), Vec3::new(1.0, 0.0, 0.0), "{rib}");
        assert_eq!(g.cs.get(4), Vec3::new(0.0, 1.0, 0.0), "{rib}");
        assert_eq!(g.cs.get(24), Vec3::new(1.0, 1.0, 1.0), "{rib}");
    }
}

#[test]
fn from_request_arguments_reach_the_shapes() {
    let one = |rib: &str| match build(rib) {
        Ok(Some(mut s)) if s.len() == 1 => s.remove(0),
        _ => panic!("{rib}: no single shape"),
    };
    let v = Vec3::new;
    assert!(matches!(one(QUADRIC_RIB[0]), Shape::Sphere(s) if s == Sphere::new(1.0, -0.5, 1.0, 300.0, Vec::new())));
    assert!(matches!(one(QUADRIC_RIB[1]), Shape::Cone(s) if s == Cone::new(2.0, 0.5, 270.0, Vec::new())));
    assert!(matches!(one(QUADRIC_RIB[2]), Shape::Cylinder(s) if s == Cylinder::new(1.0, -1.0, 2.0, -90.0, Vec::new())));
    assert!(matches!(one(QUADRIC_RIB[3]),
        Shape::Hyperboloid(s) if s == Hyperboloid::new(v(1.0, 0.0, -1.0), v(0.0, 1.0, 1.0), 360.0, Vec::new())));
    assert!(
        matches!(one(QUADRIC_RIB[4]), Shape::Paraboloid(s) if s == Paraboloid::new(1.0, 0.25, 2.0, 180.0, Vec::new()))
    );
    assert!(matches!(one(QUADRIC_RIB[5]), Shape::Disk(s) if s == Disk::new(0.5, 2.0, 360.0, Vec::new())));
    assert!(
        matches!(one(QUADRIC_RIB[6]), Shape::Torus(s) if s == Torus::new(1.0, 0.25, -90.0, 180.0, 270.0, Vec::new()))
    );
}

#[test]
fn from_request_rejects_wrong_length_varying() {
    for rib in QUADRIC_RIB {
        // Two colours where a quadric's four corners need four.
        match build(&format!("{rib} \"varying color Cs\" [1 0 0 0 1 0]")) {
            Err(e @ PrimError::VarLength { .. }) => {
                assert_eq!(
                    e.to_string(),
                    "primitive variable \"Cs\" (varying color): expected 12 values, found 6",
                    "{rib}"
                );
            }
            Err(e) => panic!("{rib}: wrong error {e:?}"),
            Ok(_) => panic!("{rib}: a wrong-length varying Cs was accepted"),
        }
        // Uniform takes one value, vertex four.
        assert!(
            matches!(
                build(&format!("{rib} \"uniform float a\" [1 2]")),
                Err(PrimError::VarLength { expected: 1, found: 2, .. })
            ),
            "{rib}"
        );
        assert!(
            matches!(
                build(&format!("{rib} \"vertex float a\" [1 2 3]")),
                Err(PrimError::VarLength { expected: 4, found: 3, .. })
            ),
            "{rib}"
        );
    }
}

#[test]
fn from_request_ignores_other_requests() {
    for rib in ["Polygon \"P\" [0 0 0 1 0 0 1 1 0]", "WorldBegin", "Translate 1 2 3"] {
        assert!(matches!(build(rib), Ok(None)), "{rib}");
    }
}

/// A lattice evaluated at once (a sphere's separates in u and v) holds
/// exactly what evaluating its points one by one gives.
#[test]
fn lattices_evaluate_as_their_points() {
    let us = [0.0, 0.1, 0.37, 0.5, 0.99, 1.0];
    let vs = [0.0, 0.25, 0.6, 1.0];
    for c in quadric_cases() {
        let mut lattice = Vec::new();
        c.surface.eval_lattice(&us, &vs, &mut lattice);
        assert_eq!(lattice.len(), us.len() * vs.len(), "{}", c.label);
        for (j, &v) in vs.iter().enumerate() {
            for (i, &u) in us.iter().enumerate() {
                assert_eq!(lattice[j * us.len() + i], c.surface.eval(u, v), "{} at ({u}, {v})", c.label);
            }
        }
    }
}

/// A window of a grid is that grid's vertices, bit for bit: positions,
/// derivatives, parameters, texture coordinates and the steps du, dv.
#[test]
fn a_dice_window_is_part_of_the_whole_grid() {
    let sphere = Sphere::new(1.5, -1.5, 1.5, 300.0, Vec::new());
    let piece = Piece { u0: 0.25, u1: 0.75, v0: 0.1, v1: 0.9 };
    let d = DiceDefaults::default();
    let (nu, nv) = (13, 9);
    let whole = dice(&sphere, &piece, nu, nv, &d);
    for [i0, i1, j0, j1] in [[0, nu, 0, nv], [3, 8, 2, 9], [0, 2, 7, 9], [11, 13, 0, 4]] {
        let w = render::prim::dice::dice_window(&sphere, &piece, nu, nv, [i0, i1, j0, j1], &d);
        assert_eq!((w.nu, w.nv, w.du, w.dv), (i1 - i0, j1 - j0, whole.du, whole.dv));
        for j in 0..w.nv {
            for i in 0..w.nu {
                let (k, kw) = ((j0 + j) * nu + i0 + i, j * w.nu + i);
                assert_eq!(w.p.get(kw), whole.p.get(k));
                assert_eq!(w.dpdu.get(kw), whole.dpdu.get(k));
                assert_eq!(w.ng.get(kw), whole.ng.get(k));
                assert_eq!((w.u[kw], w.v[kw], w.s[kw], w.t[kw]), (whole.u[k], whole.v[k], whole.s[k], whole.t[k]));
            }
        }
    }
}
