//! Points shaded per second for a shader over grids of 16x16 points, on
//! one thread: `cargo run --release --example shadebench -p lichtspiel-sl [shader.sl]`.

use std::time::Instant;

use glam::Mat4;
use sl::{compile_source, run, Env, Globals, Instance, NoServices, Value};

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "plastic".into());
    let src = match std::fs::read_to_string(&name) {
        Ok(s) => s,
        Err(_) => sl::stdlib::source(&name).expect("a shipped shader name or a file").to_string(),
    };
    let shader = compile_source("bench.sl", &src).unwrap_or_else(|e| panic!("{e}"));
    let c = shader.variant(&[]).expect("compiles");
    eprintln!("{} registers, {} named", c.regs.len(), c.regs.iter().filter(|r| r.var).count());
    let (inst, _) = Instance::new(c, &[], Mat4::IDENTITY);
    let light = |n: &str, p: &[(&str, Value)]| {
        let s = compile_source("l.sl", sl::stdlib::source(n).expect("shipped")).expect("compiles");
        Instance::new(s.variant(&[]).expect("compiles"), p, Mat4::IDENTITY).0
    };
    let lights = vec![
        light("distantlight", &[("to", Value::Floats(vec![0.3, -0.5, 1.0]))]),
        light("ambientlight", &[("intensity", Value::Floats(vec![0.1]))]),
    ];
    let side: usize = std::env::var("GRID").ok().and_then(|s| s.parse().ok()).unwrap_or(16);
    let (nu, nv) = (side, side);
    let n = nu * nv;
    let mut g = Globals { nu, nv, connected: true, seed: 1, ..Default::default() };
    let mut p = vec![0.0; 3 * n];
    let mut nn = vec![0.0; 3 * n];
    for j in 0..nv {
        for i in 0..nu {
            let k = j * nu + i;
            let (th, ph) = (i as f32 / nu as f32 * 3.0, j as f32 / nv as f32 * 1.5);
            let d = glam::Vec3::new(th.cos() * ph.sin(), th.sin() * ph.sin(), ph.cos());
            p[k] = d.x;
            p[n + k] = d.y;
            p[2 * n + k] = d.z + 5.0;
            nn[k] = d.x;
            nn[n + k] = d.y;
            nn[2 * n + k] = d.z;
        }
    }
    g.set_var("P", p.clone());
    g.set_var("I", p);
    g.set_var("N", nn.clone());
    g.set_var("Ng", nn);
    g.set_var("Cs", vec![0.8; 3 * n]);
    g.set_var("Os", vec![1.0; 3 * n]);
    g.set_var("s", vec![0.5; n]);
    g.set_var("t", vec![0.5; n]);
    g.set_uniform("du", vec![1.0 / (side - 1) as f32]);
    g.set_uniform("dv", vec![1.0 / (side - 1) as f32]);
    let env = Env { services: &NoServices, lights: &lights, peers: &[] };
    let t = Instant::now();
    let mut grids = 0usize;
    let mut check = 0.0f32;
    let max_grids: usize = std::env::var("GRIDS").ok().and_then(|s| s.parse().ok()).unwrap_or(usize::MAX);
    while t.elapsed().as_secs_f64() < 2.0 && grids < max_grids {
        let out = run(&inst, &g, &env);
        check += out.global(&inst.shader, "Ci").map_or(0.0, |c| c[0]);
        grids += 1;
    }
    let secs = t.elapsed().as_secs_f64();
    println!("{name}: {:.2} M points/s on one thread ({grids} grids of {n}; check {check:.3})", (grids * n) as f64 / secs / 1e6);
}
