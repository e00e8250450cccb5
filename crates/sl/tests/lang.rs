//! Language semantics: control flow under masks, uniform inference,
//! functions, arrays, and compile errors with exact messages.

mod util;
use sl::Value;
use util::*;

fn close(a: &[f32], b: &[f32], tol: f32) {
    assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= tol, "{a:?} vs {b:?}");
    }
}

#[test]
fn arithmetic_and_precedence() {
    let g = row(4);
    assert_eq!(eval_float("1 + 2 * 3 - 4 / 2", &g), vec![5.0; 4]);
    assert_eq!(eval_float("-(2 + 1) * 2", &g), vec![-6.0; 4]);
    assert_eq!(eval_float("(1, 2, 3) . (4, 5, 6)", &g), vec![32.0; 4]);
    assert_eq!(eval_float("zcomp(vector (1, 0, 0) ^ vector (0, 1, 0))", &g), vec![1.0; 4]);
    assert_eq!(eval_float("2 > 1 && 3 <= 3 ? 10 : 20", &g), vec![10.0; 4]);
    close(&eval_float("s * 3", &g), &[0.0, 1.0, 2.0, 3.0], 1e-6);
}

#[test]
fn varying_if_else_masks_lanes() {
    let g = row(4);
    let v = eval_float("0; if (s < 0.5) r = 1; else r = 2", &g);
    let _ = v;
    let src = "surface t() { float r = 0; if (s < 0.5) r = 1; else if (s < 0.9) r = 2; else r = 3; Ci = r; }";
    let ci = shade(src, &[], &g, &[], "Ci");
    assert_eq!(&ci[..4], &[1.0, 1.0, 2.0, 3.0]);
}

#[test]
fn loops_break_continue_with_varying_exits() {
    let g = row(4);
    // Sum 1..k where k depends on the point, via break.
    let src = "surface t() { float i, acc = 0; for (i = 1; i <= 10; i += 1) { if (i > s * 3 + 1) break; acc += i; } Ci = acc; }";
    assert_eq!(&shade(src, &[], &g, &[], "Ci")[..4], &[1.0, 3.0, 6.0, 10.0]);
    // continue skips the even numbers; break 2 leaves both loops.
    let src = "surface t() { float i, j, acc = 0;
        for (i = 0; i < 5; i += 1) { if (mod(i, 2) == 0) continue; acc += i; }
        for (i = 0; i < 3; i += 1) { for (j = 0; j < 3; j += 1) { if (j > s * 2) break 2; acc += 100; } }
        Ci = acc; }";
    assert_eq!(&shade(src, &[], &g, &[], "Ci")[..4], &[104.0, 104.0, 204.0, 904.0]);
    // while with a varying condition.
    let src = "surface t() { float x = s * 4; float k = 0; while (x > 0.5) { x /= 2; k += 1; } Ci = k; }";
    assert_eq!(&shade(src, &[], &g, &[], "Ci")[..4], &[0.0, 2.0, 3.0, 3.0]);
}

#[test]
fn functions_inline_with_outputs_and_returns() {
    let g = row(4);
    let src = "
        float sq(float x) { return x * x; }
        void twice(output float y) { y *= 2; }
        float pick(float x) { if (x < 0.5) return 10; return 20; }
        color tint(color c; float k) { return c * k; }
        surface t() {
            float a = sq(s + 1);
            twice(a);
            float b = pick(s);
            color c = tint(color(1, 2, 3), 2);
            Ci = color(a, b, comp(c, 2));
        }";
    let ci = shade(src, &[], &g, &[], "Ci");
    close(&ci[..4], &[2.0, 2.0 * (4.0 / 3.0f32).powi(2), 2.0 * (5.0 / 3.0f32).powi(2), 8.0], 1e-5);
    assert_eq!(&ci[4..8], &[10.0, 10.0, 20.0, 20.0]);
    assert_eq!(&ci[8..], &[6.0; 4]);
}

#[test]
fn nested_functions_see_outer_variables_through_extern() {
    let g = row(2);
    let src = "surface t() {
        float base = 5;
        float add(float x) { extern float base; return base + x; }
        Ci = add(1);
    }";
    assert_eq!(&shade(src, &[], &g, &[], "Ci")[..2], &[6.0, 6.0]);
}

#[test]
fn arrays_with_uniform_and_varying_indices() {
    let g = row(4);
    let src = "surface t(float k[4] = {10, 20, 30, 40}) {
        float a[3];
        a[0] = 1; a[1] = 2; a[2] = 3;
        float i = floor(s * 3);
        Ci = color(a[1], k[i], k[3]);
    }";
    let ci = shade(src, &[], &g, &[], "Ci");
    assert_eq!(&ci[..4], &[2.0; 4]);
    assert_eq!(&ci[4..8], &[10.0, 20.0, 30.0, 40.0]);
    assert_eq!(&ci[8..], &[40.0; 4]);
}

#[test]
fn parameters_defaults_and_bound_values() {
    let g = row(2);
    let src = "surface t(float Kd = 0.5; color c = color(1, 0, 0); string name = \"x\"; float twice = Kd * 2;) {
        Ci = c * twice + (name == \"y\" ? 100 : 0); }";
    let ci = shade(src, &[], &g, &[], "Ci");
    assert_eq!(ci, vec![1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    let ci = shade(src, &[("Kd", Value::Floats(vec![2.0])), ("name", Value::Strings(vec!["y".into()]))], &g, &[], "Ci");
    assert_eq!(ci, vec![104.0, 104.0, 100.0, 100.0, 100.0, 100.0]);
}

#[test]
fn loop_counters_are_inferred_uniform() {
    let c = compiled("surface t(float octaves = 5) { float i, sum = 0; for (i = 0; i < octaves; i += 1) sum += noise(P * i); Ci = sum; }");
    let ir = format!("{:?}", c.code);
    // The loop condition is a uniform register: find the Loop's cond.
    fn find(nodes: &[sl::ir::Node]) -> Option<u32> {
        nodes.iter().find_map(|n| match n {
            sl::ir::Node::Loop { cond, .. } => *cond,
            sl::ir::Node::Region(b) => find(b),
            _ => None,
        })
    }
    let cond = find(&c.code).expect("a loop");
    assert!(!c.regs[cond as usize].varying, "{ir}");
    // A variable that receives a varying value stays varying.
    let c = compiled("surface t() { float x = 0; x = s; Ci = x; }");
    assert!(c.regs.iter().any(|r| r.varying));
}

#[test]
fn preprocessor_macros_in_shaders() {
    let g = row(2);
    let src = "#define SCALE 3\n#define SQ(x) ((x) * (x))\n#ifdef SCALE\nsurface t() { Ci = SQ(SCALE); }\n#else\nsurface t() { Ci = 0; }\n#endif\n";
    assert_eq!(&shade(src, &[], &g, &[], "Ci")[..2], &[9.0, 9.0]);
}

#[test]
fn errors_name_position_and_show_a_caret() {
    let e = compile_error("surface t() {\n  float x = 1;\n  x = \"s\";\n}");
    assert_eq!(e, "test.sl:3:3: error: cannot convert string to float\n      x = \"s\";\n      ^");
    let e = compile_error("surface t() { Ci = foo(1); }");
    assert_eq!(e, "test.sl:1:20: error: unknown function 'foo'\n    surface t() { Ci = foo(1); }\n                       ^");
    let e = compile_error("surface t() { Ci = y; }");
    assert!(e.starts_with("test.sl:1:20: error: unknown variable 'y'"), "{e}");
    let e = compile_error("surface t() { uniform float u0 = 0; u0 = s; }");
    assert!(e.starts_with("test.sl:1:37: error: cannot assign a varying value to uniform variable 'u0'"), "{e}");
    let e = compile_error("surface t() { uniform float u0 = 0; if (s > 0) u0 = 1; }");
    assert!(e.contains("cannot assign to uniform variable 'u0' under varying control flow"), "{e}");
    let e = compile_error("surface t() { float x = 1 }");
    assert!(e.starts_with("test.sl:1:27: error: expected ';' after the declaration, found '}'"), "{e}");
    let e = compile_error("surface t(float k) { }");
    assert!(e.contains("shader parameter 'k' needs a default value"), "{e}");
    let e = compile_error("surface t() { float x = length(1, 2); }");
    assert!(e.contains("no form of length() takes (float, float)"), "{e}");
    let e = compile_error("float f(float x) { return f(x); } surface t() { Ci = f(1); }");
    assert!(e.contains("recursive call of 'f'"), "{e}");
    let e = compile_error("surface t() { break; }");
    assert!(e.contains("break 1 outside of 1 loop(s)"), "{e}");
    let e = compile_error("surface t() { color c = 1; float f = c; }");
    assert!(e.contains("cannot convert color to float"), "{e}");
    let e = compile_error("#include \"missing.h\"\nsurface t() {}");
    assert!(e.starts_with("test.sl:1:1: error: cannot find include file \"missing.h\""), "{e}");
    let e = compile_error("surface t() { Ci = color \"lab\" (1, 2, 3); }");
    assert!(e.contains("unknown color space \"lab\""), "{e}");
}

#[test]
fn all_shipped_shaders_compile() {
    for (name, src) in sl::stdlib::SHADERS {
        let s = sl::compile_source(&format!("{name}.sl"), src).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.name(), *name);
    }
}

#[test]
fn gather_without_a_ray_tracer_runs_its_else_branch() {
    let g = row(2);
    let src = "surface t() { color hit = 0; float misses = 0;
        gather(\"illuminance\", P, N, 0.5, 16, \"surface:Ci\", hit) { misses -= 1; } else { misses += 1; }
        Ci = misses; }";
    assert_eq!(&shade(src, &[], &g, &[], "Ci")[..2], &[1.0, 1.0]);
}

/// Copy propagation: top-level `x = expr` computes straight into `x`
/// (no whole-grid copy), except where `expr` reads `x` itself or where
/// the assignment is under a varying condition (only some points move).
#[test]
fn top_level_assignments_need_no_copy() {
    let moves = |src: &str| {
        let c = compiled(src);
        let mut n = 0;
        sl::ir::Node::visit_insts(&c.code, &mut |i| {
            n += usize::from(matches!(i, sl::ir::Inst::Move { .. }))
        });
        n
    };
    let src = "surface t() { normal Nf = faceforward(normalize(N), I); color c = Cs * 2; \
               c = c * s; Oi = Os; if (s > 0.5) Nf = -Nf; Ci = c * (Nf . N) + 1; }";
    // Left: c = c * s (reads c), Oi = Os (a global), Nf = -Nf (masked).
    assert_eq!(moves(src), 3);
    let g = row(4);
    let ci = shade(src, &[], &g, &[], "Ci");
    // N = -z and I = P (z = 1): I . N < 0, so faceforward keeps N and
    // N_f . N = 1, except where s > 0.5 negated N_f.
    let want: Vec<f32> = (0..4)
        .map(|i| i as f32 / 3.0)
        .map(|s| 2.0 * s * if s > 0.5 { -1.0 } else { 1.0 } + 1.0)
        .collect();
    close(&ci[..4], &want, 1e-6);
}

/// `N = calculatenormal(P)` where P has no derivatives (points with no
/// neighbours) keeps the surface's own N, which the call reads though it
/// is not an argument: the assignment must not compute into N directly.
#[test]
fn calculatenormal_without_derivatives_keeps_n() {
    let mut g = row(4);
    g.connected = false;
    let src = "displacement d() { P = P + N * 0.1; N = calculatenormal(P); }";
    let c = compiled(src);
    let (inst, _) = sl::Instance::new(c.clone(), &[], glam::Mat4::IDENTITY);
    let env = sl::Env { services: &sl::NoServices, lights: &[], peers: &[] };
    let n = sl::run(&inst, &g, &env).global(&c, "N").expect("N is used");
    close(&n, &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, -1.0, -1.0, -1.0], 1e-6);
}

#[test]
fn parametric_shaders_are_told_apart() {
    // Reads of the parametrisation: the globals, texture without
    // coordinates (s and t implicitly), bump, and a parameter's default.
    let reads = [
        "surface a() { Ci = color(u, v, 0); }",
        "surface a() { Ci = s; }",
        "surface a() { Ci = length(dPdu) * du; }",
        "surface a(string m = \"x.tex\") { Ci = texture(m); }",
        "surface a() { N = bump(\"x.tex\", N, dPdu, dPdv, 0); Ci = 1; }",
        "surface a(varying float k = t) { Ci = k; }",
    ];
    for src in reads {
        assert!(compiled(src).parametric, "{src}");
    }
    // Positions, normals, noise, derivatives by differences and texture
    // at given coordinates do not depend on how the surface is laid out.
    let free = [
        "surface a() { Ci = Cs * noise(transform(\"object\", P)); Oi = Os; }",
        "surface a() { Ci = area(P) + length(calculatenormal(P)) + Du(xcomp(P)); }",
        "surface a(string m = \"x.tex\") { float x = xcomp(P); Ci = texture(m, x, x); }",
        "surface a() { Ci = color(normalize(N) . normalize(I)); }",
    ];
    for src in free {
        assert!(!compiled(src).parametric, "{src}");
    }
}
