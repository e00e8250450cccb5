//! Built-in functions against analytic values, noise statistics, and the
//! lighting functions against their closed forms.

mod util;
use sl::Value;
use util::*;

fn at(expr: &str) -> f32 {
    eval_float(expr, &row(2))[0]
}

fn near(a: f32, b: f32, tol: f32) {
    assert!((a - b).abs() <= tol, "{a} vs {b}");
}

#[test]
fn math() {
    let cases: &[(&str, f32)] = &[
        ("abs(-2)", 2.0),
        ("sign(-3)", -1.0),
        ("floor(-1.5)", -2.0),
        ("ceil(1.2)", 2.0),
        ("round(2.5)", 3.0),
        ("mod(-1, 3)", 2.0),
        ("min(3, 1, 2)", 1.0),
        ("max(3, 7)", 7.0),
        ("clamp(5, 0, 1)", 1.0),
        ("mix(2, 4, 0.25)", 2.5),
        ("step(1, 0.5)", 0.0),
        ("smoothstep(0, 1, 0.5)", 0.5),
        ("pow(2, 10)", 1024.0),
        ("exp(0)", 1.0),
        ("log(exp(2))", 2.0),
        ("log(8, 2)", 3.0),
        ("sqrt(16)", 4.0),
        ("inversesqrt(4)", 0.5),
        ("sin(PI / 2)", 1.0),
        ("cos(0)", 1.0),
        ("atan(1, 1)", std::f32::consts::FRAC_PI_4),
        ("degrees(PI)", 180.0),
        ("radians(180)", std::f32::consts::PI),
    ];
    for (e, v) in cases {
        let src = format!("#define PI 3.14159265\n{e}");
        let got = eval_float(&src.replace("#define PI 3.14159265\n", "").replace("PI", "3.14159265"), &row(2))[0];
        near(got, *v, 1e-4 * v.abs().max(1.0));
    }
}

#[test]
fn geometry() {
    near(at("length(vector (3, 4, 0))"), 5.0, 1e-6);
    near(at("distance(point (1, 1, 1), point (1, 4, 5))"), 5.0, 1e-6);
    near(at("ptlined(point (0, 0, 0), point (2, 0, 0), point (1, 3, 0))"), 3.0, 1e-6);
    near(at("ptlined(point (0, 0, 0), point (2, 0, 0), point (5, 4, 0))"), 5.0, 1e-6);
    near(at("xcomp(normalize(vector (0, 3, 4))) + ycomp(normalize(vector (0, 3, 4)))"), 0.6, 1e-6);
    near(at("ycomp(reflect(vector (1, -1, 0), normal (0, 1, 0)))"), 1.0, 1e-6);
    near(at("zcomp(faceforward(normal (0, 0, 1), vector (0, 0, 1)))"), -1.0, 1e-6);
    near(at("ycomp(rotate(point (1, 0, 0), 1.5707963, point (0, 0, 0), point (0, 0, 1)))"), 1.0, 1e-6);
    // Refraction at normal incidence goes straight through.
    near(at("zcomp(refract(vector (0, 0, -1), normal (0, 0, 1), 0.7))"), -1.0, 1e-6);
    // Fresnel at normal incidence: ((n - 1) / (n + 1))^2 for n = 1.5.
    let src = "surface t() { float kr, kt; fresnel(vector (0, 0, -1), normal (0, 0, 1), 1 / 1.5, kr, kt); Ci = color(kr, kt, 0); }";
    let ci = shade(src, &[], &row(2), &[], "Ci");
    near(ci[0], 0.04, 1e-4);
    near(ci[2], 0.96, 1e-4);
    let src = "surface t() { point p = (1, 2, 3); setycomp(p, 7); setcomp(p, 2, 9); Ci = color(comp(p, 0), ycomp(p), zcomp(p)); }";
    assert_eq!(shade(src, &[], &row(1), &[], "Ci"), vec![1.0, 7.0, 9.0]);
}

#[test]
fn matrices_and_spaces() {
    near(at("determinant(matrix (2,0,0,0, 0,3,0,0, 0,0,4,0, 0,0,0,1))"), 24.0, 1e-5);
    near(at("comp(translate(matrix 1, vector (1, 2, 3)), 3, 1)"), 2.0, 1e-6);
    near(at("xcomp(transform(translate(matrix 1, vector (1, 2, 3)), point (1, 1, 1)))"), 2.0, 1e-6);
    near(at("xcomp(vtransform(translate(matrix 1, vector (1, 2, 3)), vector (1, 1, 1)))"), 1.0, 1e-6);
    let m = "matrix (2,0,0,0, 0,2,0,0, 0,0,2,0, 0,0,0,1)";
    near(at(&format!("comp({m} * (1 / {m}), 0, 0)")), 1.0, 1e-6);
    // Normals transform by the inverse transpose: scaling x by 2 halves nx.
    near(at("xcomp(ntransform(matrix (2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1), normal (1, 0, 0)))"), 0.5, 1e-6);
}

#[test]
fn color_spaces() {
    let src = "surface t() { Ci = color \"hsv\" (0, 1, 1) + ctransform(\"hsv\", color (0, 0, 1)) * 0; }";
    assert_eq!(shade(src, &[], &row(1), &[], "Ci"), vec![1.0, 0.0, 0.0]);
    let src = "surface t() { Ci = ctransform(\"hsv\", color (0, 1, 0)); }";
    let c = shade(src, &[], &row(1), &[], "Ci");
    near(c[0], 1.0 / 3.0, 1e-6);
    near(c[1], 1.0, 1e-6);
    near(c[2], 1.0, 1e-6);
    let src = "surface t() { Ci = ctransform(\"XYZ\", \"rgb\", ctransform(\"XYZ\", color (0.2, 0.4, 0.6))); }";
    let c = shade(src, &[], &row(1), &[], "Ci");
    for (x, y) in c.iter().zip([0.2, 0.4, 0.6]) {
        near(*x, y, 1e-4);
    }
    let src = "surface t() { Ci = ctransform(\"YIQ\", color (1, 1, 1)); }";
    near(shade(src, &[], &row(1), &[], "Ci")[0], 1.0, 1e-4);
}

#[test]
fn splines() {
    // Catmull-Rom interpolates the inner knots.
    near(at("spline(0, 0, 1, 4, 9)"), 1.0, 1e-6);
    near(at("spline(1, 0, 1, 4, 9)"), 4.0, 1e-6);
    near(at("spline(\"linear\", 0.5, 0, 2, 4, 0)"), 3.0, 1e-6);
    near(at("spline(\"bezier\", 0.5, 0, 0, 1, 1)"), 0.5, 1e-6);
    // Color and array forms.
    let src = "surface t(color pal[4] = {color(0,0,0), color(1,0,0), color(0,1,0), color(0,0,1)}) {
        Ci = spline(1, pal) + spline(0, color(0,0,0), color(0,0,1), color(1,1,1), color(0,0,0)); }";
    assert_eq!(shade(src, &[], &row(1), &[], "Ci"), vec![0.0, 1.0, 1.0]);
}

#[test]
fn derivatives_of_a_linear_ramp() {
    // s goes 0..1 along the row, du = 1/(n-1): Du(s) = 1, Du(s*s) = 2s
    // (central differences are exact for quadratics inside).
    let g = row(5);
    let v = eval_float("Du(s * 3)", &g);
    for x in v {
        near(x, 3.0, 1e-4);
    }
    let v = eval_float("Du(s * s)", &g);
    for (i, x) in v.iter().enumerate().skip(1).take(3) {
        near(*x, 2.0 * i as f32 / 4.0, 1e-4);
    }
    assert_eq!(eval_float("Dv(s)", &g), vec![0.0; 5]);
    assert_eq!(eval_float("Du(1)", &g), vec![0.0; 5]);
    near(eval_float("Deriv(s * 6, s * 2)", &g)[2], 3.0, 1e-4);
}

#[test]
fn noise_statistics() {
    // Many points along a line through 3-D noise.
    let n = 4000;
    let mut g = row(n);
    let mut p = vec![0.0; 3 * n];
    for i in 0..n {
        p[i] = i as f32 * 0.137 + 0.01;
        p[n + i] = i as f32 * 0.071 + 0.02;
        p[2 * n + i] = i as f32 * 0.053 + 0.03;
    }
    g.set_var("P", p);
    for expr in ["noise(P)", "noise(xcomp(P))", "noise(xcomp(P), ycomp(P))", "noise(P, zcomp(P))"] {
        let v = eval_float(expr, &g);
        let mean = v.iter().sum::<f32>() / n as f32;
        let (lo, hi) = v.iter().fold((1.0f32, 0.0f32), |(a, b), &x| (a.min(x), b.max(x)));
        assert!((mean - 0.5).abs() < 0.03, "{expr}: mean {mean}");
        assert!(lo >= 0.0 && hi <= 1.0 && hi - lo > 0.5, "{expr}: range {lo}..{hi}");
    }
    // Continuity: nearby points give nearby values.
    let v = eval_float("noise(P) - noise(P + vector(1e-3, 0, 0))", &g);
    assert!(v.iter().all(|d| d.abs() < 0.01));
    // pnoise repeats with its period; cellnoise is constant in a cell.
    let v = eval_float("pnoise(P, point(4, 4, 4)) - pnoise(P + vector(4, 0, 0), point(4, 4, 4))", &g);
    assert!(v.iter().all(|d| d.abs() < 1e-4), "{:?}", &v[..4]);
    let v = eval_float("cellnoise(floor(P) + 0.1) - cellnoise(floor(P) + 0.9)", &g);
    assert!(v.iter().all(|d| *d == 0.0));
    let v = eval_float("cellnoise(P)", &g);
    let mean = v.iter().sum::<f32>() / n as f32;
    assert!((mean - 0.5).abs() < 0.03 && v.iter().all(|x| (0.0..1.0).contains(x)));
    // Color noise has decorrelated channels.
    let src = "surface t() { Ci = color noise(P); }";
    let c = shade(src, &[], &g, &[], "Ci");
    assert!(c[..n].iter().zip(&c[n..2 * n]).filter(|(a, b)| (*a - *b).abs() > 0.05).count() > n / 2);
}

#[test]
fn random_is_deterministic_and_uniform() {
    let g = row(2000);
    let a = eval_float("random()", &g);
    let b = eval_float("random()", &g);
    assert_eq!(a, b);
    let mean = a.iter().sum::<f32>() / a.len() as f32;
    assert!((mean - 0.5).abs() < 0.03);
}

#[test]
fn strings() {
    let src = "surface t() { string s = concat(\"ab\", \"cd\"); string f = format(\"%d-%s\", 3, s); Ci = match(\"^3-a.*d$\", f) + match(\"x\", f); }";
    assert_eq!(shade(src, &[], &row(1), &[], "Ci"), vec![1.0; 3]);
}

#[test]
fn matte_and_plastic_match_closed_forms() {
    // One point lit by a distant light at 60 degrees and an ambient light.
    let g = row(1);
    let theta = 60f32.to_radians();
    let dir = [0.0, -theta.sin(), theta.cos()]; // travels away from the eye-facing side
    let sun = light(
        "distantlight",
        &[
            ("intensity", Value::Floats(vec![2.0])),
            ("from", Value::Floats(vec![0.0, 0.0, 0.0])),
            ("to", Value::Floats(dir.to_vec())),
        ],
    );
    let amb = light("ambientlight", &[("intensity", Value::Floats(vec![0.25]))]);
    let lights = [sun, amb];
    let matte = sl::stdlib::source("matte").expect("shipped");
    let ci = shade(matte, &[("Kd", Value::Floats(vec![0.8]))], &g, &lights, "Ci");
    // N = -z faces the eye (I = +z). L makes 60 degrees with N.
    let expect = 1.0 * 0.25 + 0.8 * 2.0 * theta.cos();
    near(ci[0], expect, 1e-5);
    let plastic = sl::stdlib::source("plastic").expect("shipped");
    let ci = shade(plastic, &[("roughness", Value::Floats(vec![0.25]))], &g, &lights, "Ci");
    // V = -I = -z, L = (0, sin, -cos); H = normalize(L + V).
    let l = glam::Vec3::new(0.0, theta.sin(), -theta.cos());
    let v = glam::Vec3::new(0.0, 0.0, -1.0);
    let h = (l + v).normalize();
    let nn = glam::Vec3::new(0.0, 0.0, -1.0);
    let spec = nn.dot(h).powf(4.0) * 2.0;
    let expect = 0.25 + 0.5 * 2.0 * theta.cos() + 0.5 * spec;
    near(ci[0], expect, 1e-5);
    // A point light falls off with the square of the distance.
    let bulb = light("pointlight", &[("intensity", Value::Floats(vec![8.0])), ("from", Value::Floats(vec![0.0, 0.0, -1.0]))]);
    let ci = shade(matte, &[], &g, &[bulb], "Ci");
    near(ci[0], 8.0 / 4.0, 1e-5);
}

#[test]
fn calculatenormal_without_neighbours_is_the_surface_normal() {
    // A lone point (a Points grid, a disk standing for a tiny sphere) has no
    // derivatives of P: calculatenormal gives its N, not a zero vector.
    let mut g = row(1);
    g.connected = false;
    let src = "surface t() { Ci = color(calculatenormal(P)); }";
    let ci = shade(src, &[], &g, &[], "Ci");
    assert_eq!(ci, vec![0.0, 0.0, -1.0]);
    // A one-row grid has no neighbours along v (Dv(P) is zero): N stands
    // in there too (the z plane of the result).
    let ci = shade(src, &[], &row(3), &[], "Ci");
    assert_eq!(&ci[6..9], &[-1.0, -1.0, -1.0]);
}

#[test]
fn plastic_over_a_grid_matches_the_closed_form_at_every_point() {
    // 61 points whose normals turn through 240 degrees about x, under a
    // distant light and an ambient one: lit, grazing and unlit points.
    let n = 61;
    let mut g = row(n);
    let normals: Vec<glam::Vec3> = (0..n)
        .map(|i| {
            let a = (-120.0 + 240.0 * i as f32 / (n - 1) as f32).to_radians();
            glam::Vec3::new(0.0, a.sin(), -a.cos())
        })
        .collect();
    let mut planes = vec![0.0; 3 * n];
    for (i, v) in normals.iter().enumerate() {
        planes[i] = v.x;
        planes[n + i] = v.y;
        planes[2 * n + i] = v.z;
    }
    g.set_var("N", planes.clone());
    g.set_var("Ng", planes);
    let dir = glam::Vec3::new(0.3, -0.5, 1.0);
    let sun = light("distantlight", &[("intensity", Value::Floats(vec![1.5])), ("to", Value::Floats(dir.to_array().to_vec()))]);
    let amb = light("ambientlight", &[("intensity", Value::Floats(vec![0.2]))]);
    assert!(sun.point_independent() && amb.point_independent());
    let bulb = light("pointlight", &[]);
    assert!(!bulb.point_independent(), "a point light depends on the surface point");
    let plastic = sl::stdlib::source("plastic").expect("shipped");
    let roughness = 0.15f32;
    let ci = shade(plastic, &[("roughness", Value::Floats(vec![roughness]))], &g, &[sun, amb], "Ci");
    let l = -dir.normalize();
    let mut lit = 0;
    for (i, nrm) in normals.iter().enumerate() {
        let p = glam::Vec3::new(i as f32 / n as f32, 0.0, 1.0);
        let v = -p.normalize();
        // faceforward(N, I): N already faces against I where N.I < 0.
        let nf = if nrm.dot(p) < 0.0 { *nrm } else { -*nrm };
        let cosl = nf.dot(l);
        let (diff, spec) = if cosl > 0.0 {
            lit += 1;
            let h = (l + v).normalize();
            (cosl, nf.dot(h).max(0.0).powf(1.0 / roughness))
        } else {
            (0.0, 0.0)
        };
        let expect = 0.2 + 0.5 * 1.5 * diff + 0.5 * 1.5 * spec;
        near(ci[i], expect, 2e-5 * expect.max(1.0));
    }
    assert!(lit > 10 && lit < n, "{lit} of {n} points lit");
}

#[test]
fn spotlight_cone_and_categories() {
    let g = row(4);
    // Spot at the origin looking down +z; points at x = 0, .25, .5, .75, z = 1.
    let spot = light(
        "spotlight",
        &[("coneangle", Value::Floats(vec![0.3])), ("conedeltaangle", Value::Floats(vec![0.05]))],
    );
    let src = "surface t() { Ci = 0; illuminance(P, vector(0, 0, -1), 3.2) { Ci += Cl; } }";
    let ci = shade(src, &[], &g, &[spot], "Ci");
    // Inside the cone (atan(.25) = 0.245 < 0.25) lit, outside dark.
    assert!(ci[0] > 0.9 && ci[1] > 0.0);
    assert_eq!(ci[2], 0.0);
    assert_eq!(ci[3], 0.0);
    let mut tagged = light("pointlight", &[]);
    tagged.categories = vec!["key".into()];
    let src = "surface t() { Ci = 0; illuminance(\"fill\", P) { Ci += 1; } illuminance(\"key\", P) { Ci += 10; } illuminance(\"-key\", P) { Ci += 100; } }";
    let ci = shade(src, &[], &g, &[tagged], "Ci");
    assert_eq!(ci[0], 10.0);
}

/// Several lights of each kind over a grid of points (the vector loops,
/// with point-independent lights as scalars): their sums, at the point
/// on the axis where the closed forms are simple.
#[test]
fn lighting_sums_several_lights_over_a_grid() {
    let g = row(8);
    let theta = 60f32.to_radians();
    let sun = |intensity: f32, to: [f32; 3]| {
        light(
            "distantlight",
            &[
                ("intensity", Value::Floats(vec![intensity])),
                ("from", Value::Floats(vec![0.0, 0.0, 0.0])),
                ("to", Value::Floats(to.to_vec())),
            ],
        )
    };
    let amb = |i: f32| light("ambientlight", &[("intensity", Value::Floats(vec![i]))]);
    let lights = [amb(0.25), sun(2.0, [0.0, -theta.sin(), theta.cos()]), amb(0.5), sun(1.0, [0.0, 0.0, 1.0])];
    let matte = sl::stdlib::source("matte").expect("shipped");
    let ci = shade(matte, &[("Kd", Value::Floats(vec![0.8]))], &g, &lights, "Ci");
    // Point 0: P = (0, 0, 1), N = -z; the second sun shines straight on.
    near(ci[0], 0.75 + 0.8 * (2.0 * theta.cos() + 1.0), 1e-5);
    let plastic = sl::stdlib::source("plastic").expect("shipped");
    let ci = shade(plastic, &[("roughness", Value::Floats(vec![0.25]))], &g, &lights, "Ci");
    let (l, v, nn) = (glam::Vec3::new(0.0, theta.sin(), -theta.cos()), glam::Vec3::new(0.0, 0.0, -1.0), glam::Vec3::new(0.0, 0.0, -1.0));
    let spec = nn.dot((l + v).normalize()).powf(4.0) * 2.0 + 1.0;
    near(ci[0], 0.75 + 0.5 * (2.0 * theta.cos() + 1.0) + 0.5 * spec, 1e-5);
}

/// `run_taking` moves the globals into the registers instead of copying
/// them: the same results as `run`, for a shader that reads its globals,
/// one that changes N, and with a light that runs per point (nothing
/// moves then); `g` keeps buffers of the same sizes.
#[test]
fn run_taking_gives_the_same_results_as_run() {
    let sun = light("distantlight", &[("to", Value::Floats(vec![0.3, -0.5, 1.0]))]);
    let lamp = light("pointlight", &[("from", Value::Floats(vec![0.0, 1.0, 0.0]))]);
    let amb = light("ambientlight", &[("intensity", Value::Floats(vec![0.2]))]);
    let bent = "surface b() { N = normalize(N + vector(s, t, 0)); Ci = diffuse(N) + Cs * (I . N); Oi = Os; }";
    let sources = [sl::stdlib::source("plastic").expect("shipped"), sl::stdlib::source("matte").expect("shipped"), bent];
    for src in sources {
        for lights in [vec![sun.clone(), amb.clone()], vec![lamp.clone(), amb.clone()]] {
            let c = compiled(src);
            let (inst, _) = sl::Instance::new(c.clone(), &[], glam::Mat4::IDENTITY);
            let env = sl::Env { services: &sl::NoServices, lights: &lights, peers: &[] };
            let g = row(16);
            let want = sl::run(&inst, &g, &env).global(&c, "Ci").expect("Ci");
            let mut g2 = row(16);
            let got = sl::run_taking(&inst, &mut g2, &env).global(&c, "Ci").expect("Ci");
            assert_eq!(got, want, "{src}");
            for (name, v) in &g.vars {
                assert_eq!(g2.var(name).map(<[f32]>::len), Some(v.len()), "{name}");
            }
        }
    }
}
