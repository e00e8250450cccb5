//! The grid VM: runs a compiled shader over every point of a grid at once.
//!
//! Each register is one contiguous `f32` array per component ("plane"),
//! `n` long when varying and 1 long when uniform. Instructions loop over
//! whole planes; varying control flow keeps a stack of lane masks, and
//! only the writes to named variables ([`Inst::Move`], [`Inst::SetElem`])
//! look at them.

use std::sync::{Arc, Mutex};

use glam::{Mat4, Vec3};

use crate::ast::ShaderKind;
use crate::ir::*;
use crate::lower::Compiled;
use crate::types::Base;

/// A value handed to a shader parameter or returned by a query.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// Floats (one value, or `n` planes for a varying parameter: see
    /// [`Instance::varying`]).
    Floats(Vec<f32>),
    /// Strings.
    Strings(Vec<Arc<str>>),
}

/// What the renderer provides to shaders.
pub trait Services: Sync {
    /// The matrix taking points of the named space to "current" (camera)
    /// space, in RIB's row-vector layout; `None` for an unknown space.
    fn current_from(&self, space: &str) -> Option<Mat4>;
    /// `attribute(name)`.
    fn attribute(&self, name: &str) -> Option<Value> {
        let _ = name;
        None
    }
    /// `option(name)`.
    fn option(&self, name: &str) -> Option<Value> {
        let _ = name;
        None
    }
    /// A texture lookup: `comps` channels from `channel` at (s, t) with the
    /// filter footprint `width` (in texture coordinates); `None` when the
    /// map cannot be read.
    #[allow(clippy::too_many_arguments)]
    fn texture(&self, name: &str, channel: usize, comps: usize, s: f32, t: f32, width: f32, out: &mut [f32]) -> bool {
        let _ = (name, channel, comps, s, t, width, out);
        false
    }
    /// `textureinfo(name, query)`: "resolution" (2 floats), "channels",
    /// "type" ("texture"); None when the map cannot be read.
    fn texture_info(&self, name: &str, query: &str) -> Option<Value> {
        let _ = (name, query);
        None
    }
    /// `environment()` lookups in direction `dir`.
    fn environment(&self, name: &str, channel: usize, comps: usize, dir: Vec3, out: &mut [f32]) -> bool {
        let _ = (name, channel, comps, dir, out);
        false
    }
    /// `shadow()`: fraction in shadow at camera-space point `p`.
    fn shadow(&self, name: &str, p: Vec3) -> Option<f32> {
        let _ = (name, p);
        None
    }
    /// A message from the shader (printf) or about it (warnings).
    fn message(&self, text: &str) {
        eprintln!("{text}");
    }
}

/// Services for running shaders outside a renderer: every space is camera
/// space, there are no attributes, textures or options.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoServices;

impl Services for NoServices {
    fn current_from(&self, space: &str) -> Option<Mat4> {
        matches!(space, "current" | "camera" | "world" | "object" | "shader").then_some(Mat4::IDENTITY)
    }
}

/// A shader with its parameter values bound (a `Surface`, `LightSource`,
/// ... request).
#[derive(Clone, Debug)]
pub struct Instance {
    /// The compiled shader.
    pub shader: Arc<Compiled>,
    /// Values for parameters, by index into `shader.params` (None: the
    /// default).
    pub values: Vec<Option<Value>>,
    /// Which bound values are varying (one value per grid point).
    pub varying: Vec<bool>,
    /// Shader space to current space (the transform when it was bound).
    pub current_from_shader: Mat4,
    /// Light categories (`__category`), for `illuminance("cat", ...)`.
    pub categories: Vec<String>,
    /// For a light whose results do not depend on the surface point (see
    /// [`Instance::point_independent`]): its run on one point, made on
    /// first use and broadcast to every grid after.
    uniform_light: std::sync::OnceLock<UniformLight>,
}

/// A point-independent light's result: on one point, and broadcast to the
/// grid sizes asked for so far.
#[derive(Debug)]
struct UniformLight {
    one: LightResult,
    wide: Mutex<Vec<(usize, usize, Arc<LightResult>)>>,
}

impl Clone for UniformLight {
    fn clone(&self) -> Self {
        UniformLight { one: self.one.clone(), wide: Mutex::new(Vec::new()) }
    }
}

impl UniformLight {
    /// The result over `n` points, as light `index`.
    fn over(&self, n: usize, index: usize) -> Arc<LightResult> {
        let mut wide = self.wide.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(r) = wide.iter().find(|w| w.0 == n && w.1 == index) {
            return r.2.clone();
        }
        let r = Arc::new(self.one.broadcast(n, index));
        // Grid sizes are few (the dicing rates); keep a bounded number.
        if wide.len() < 1024 {
            wide.push((n, index, r.clone()));
        }
        r
    }
}

impl Instance {
    /// Binds `values` (by parameter name) to `shader`. Unknown names are
    /// returned so the caller can report them.
    pub fn new(shader: Arc<Compiled>, values: &[(&str, Value)], current_from_shader: Mat4) -> (Instance, Vec<String>) {
        let mut v: Vec<Option<Value>> = vec![None; shader.params.len()];
        let mut unknown = Vec::new();
        let mut categories = Vec::new();
        for (name, val) in values {
            if *name == "__category" {
                if let Value::Strings(s) = val {
                    categories = s.iter().flat_map(|c| c.split(',').map(|x| x.trim().to_string())).collect();
                }
            }
            match shader.params.iter().position(|p| p.name == *name) {
                Some(i) => v[i] = Some(spatial(shader.params[i].ty.base, val, &current_from_shader)),
                None => unknown.push(name.to_string()),
            }
        }
        let varying = vec![false; v.len()];
        let uniform_light = std::sync::OnceLock::new();
        (Instance { shader, values: v, varying, current_from_shader, categories, uniform_light }, unknown)
    }

    /// Whether this light computes the same for every surface point of
    /// every grid: it reads no global but the `L`, `Cl` and `Ol` it sets
    /// (so no `Ps`, no `illuminate` from a position), its values are
    /// uniform, and the compiler found nothing else varying in it (which
    /// rules out `random()` and the like). `distantlight` and
    /// `ambientlight` are such lights: they run once, not once per grid.
    pub fn point_independent(&self) -> bool {
        let sh = &self.shader;
        sh.kind == ShaderKind::Light
            && sh.globals.iter().all(|(name, _)| matches!(*name, "L" | "Cl" | "Ol"))
            && !self.varying.iter().any(|&v| v)
            && sh.regs.iter().enumerate().all(|(r, info)| !info.varying || sh.globals.iter().any(|g| g.1 as usize == r))
    }
}

/// Points, vectors and normals given to a shader are in shader space (the
/// coordinate system when the shader was bound, as RISpec says); the
/// shader sees them in current space.
fn spatial(base: Base, val: &Value, m: &Mat4) -> Value {
    let Value::Floats(f) = val else { return val.clone() };
    if !base.is_spatial() || f.len() % 3 != 0 || *m == Mat4::IDENTITY {
        return val.clone();
    }
    let nm = m.inverse().transpose();
    let out = f
        .chunks(3)
        .flat_map(|c| {
            let v = Vec3::new(c[0], c[1], c[2]);
            let r = match base {
                Base::Point => m.transform_point3(v),
                Base::Vector => m.transform_vector3(v),
                _ => nm.transform_vector3(v),
            };
            [r.x, r.y, r.z]
        })
        .collect();
    Value::Floats(out)
}

/// The grid a shader runs on: global variables as planes (`x` plane, then
/// `y`, then `z` for triples).
#[derive(Clone, Debug, Default)]
pub struct Globals {
    /// Vertices along u.
    pub nu: usize,
    /// Vertices along v.
    pub nv: usize,
    /// Whether neighbouring points are neighbours on the surface (false for
    /// `Points`, whose derivatives are zero).
    pub connected: bool,
    /// Seed for `random()` (the renderer derives it from the grid).
    pub seed: u64,
    /// Varying globals: name and planes (`P`, `N`, `Ng`, `I`, `s`, ...).
    pub vars: Vec<(&'static str, Vec<f32>)>,
    /// Uniform globals (`E`, `du`, `dv`, `time`, `ncomps`).
    pub uniforms: Vec<(&'static str, Vec<f32>)>,
    /// Primitive variables handed to parameters of the same name: name,
    /// values (planes when varying), varying.
    pub prim_vars: Vec<(String, Vec<f32>, bool)>,
}

impl Globals {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.nu * self.nv
    }

    /// Whether the grid is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The planes of a varying global.
    pub fn var(&self, name: &str) -> Option<&[f32]> {
        self.vars.iter().find(|v| v.0 == name).map(|v| v.1.as_slice())
    }

    /// A uniform global.
    pub fn uniform(&self, name: &str) -> Option<&[f32]> {
        self.uniforms.iter().find(|v| v.0 == name).map(|v| v.1.as_slice())
    }

    /// Sets (or adds) a varying global.
    pub fn set_var(&mut self, name: &'static str, planes: Vec<f32>) {
        *self.var_mut(name) = planes;
    }

    /// The planes of a varying global to fill in place (added empty if the
    /// grid has none yet): a caller shading grid after grid keeps its
    /// buffers.
    pub fn var_mut(&mut self, name: &'static str) -> &mut Vec<f32> {
        let i = match self.vars.iter().position(|v| v.0 == name) {
            Some(i) => i,
            None => {
                self.vars.push((name, Vec::new()));
                self.vars.len() - 1
            }
        };
        &mut self.vars[i].1
    }

    /// Sets (or adds) a uniform global.
    pub fn set_uniform(&mut self, name: &'static str, value: Vec<f32>) {
        match self.uniforms.iter_mut().find(|v| v.0 == name) {
            Some(v) => v.1 = value,
            None => self.uniforms.push((name, value)),
        }
    }
}

/// What a light computed for a grid.
#[derive(Clone, Debug)]
pub struct LightResult {
    /// Whether the light has no `illuminate`/`solar` (an ambient light).
    pub ambient: bool,
    /// From the surface point to the light (planes), as `L` in the
    /// surface's `illuminance`.
    pub l: Vec<f32>,
    /// `l` normalised (planes).
    pub ln: Vec<f32>,
    /// Points per plane.
    pub n: usize,
    /// Light color (planes), zero where the light does not reach.
    pub cl: Vec<f32>,
    /// Light opacity (planes).
    pub ol: Vec<f32>,
    /// Which points the light reaches.
    pub lit: Vec<bool>,
    /// The light's registers, for `lightsource()`.
    pub frame: Frame,
    /// Index of the light in the list.
    pub index: usize,
    /// Whether every point has the same values (a point-independent
    /// light broadcast): the lighting loops read them as scalars.
    pub uniform: bool,
}

impl LightResult {
    /// A one-point result repeated over `n` points, for light `index`.
    fn broadcast(&self, n: usize, index: usize) -> LightResult {
        let wide = |v: &[f32]| {
            let mut out = Vec::with_capacity(v.len() * n);
            for &x in v {
                out.resize(out.len() + n, x);
            }
            out
        };
        let mut frame = self.frame.clone();
        // Every register is one value wide: reads broadcast them.
        frame.n = n;
        LightResult {
            ambient: self.ambient,
            l: wide(&self.l),
            ln: wide(&self.ln),
            n,
            cl: wide(&self.cl),
            ol: wide(&self.ol),
            lit: vec![self.lit.first().copied().unwrap_or(false); n],
            frame,
            index,
            uniform: true,
        }
    }
}

/// Runs light `light` over the `n` points of `g`.
fn light_result(light: &Instance, g: &Globals, services: &dyn Services, n: usize, index: usize) -> LightResult {
    let env = Env { services, lights: &[], peers: &[] };
    let mut ctx = Ctx::new(light, g, &env);
    ctx.init_globals();
    ctx.init_params();
    ctx.regions.push(0);
    ctx.exec(&light.shader.code);
    let ambient = ctx.lit.is_none();
    let lit = ctx.lit.take().unwrap_or_else(|| vec![false; n]);
    let sh = &light.shader;
    let read = |name: &str| sh.global(name).map(|r| ctx.frame.read(r)).unwrap_or_else(|| vec![0.0; 3 * n]);
    let mut l = read("L");
    for x in &mut l {
        *x = -*x;
    }
    let mut cl = read("Cl");
    let ol = read("Ol");
    if !ambient {
        for (i, &on) in lit.iter().enumerate() {
            if !on {
                cl[i] = 0.0;
                cl[n + i] = 0.0;
                cl[2 * n + i] = 0.0;
            }
        }
    }
    let mut ln = l.clone();
    for i in 0..n {
        let v = Vec3::new(l[i], l[n + i], l[2 * n + i]).normalize_or_zero();
        ln[i] = v.x;
        ln[n + i] = v.y;
        ln[2 * n + i] = v.z;
    }
    LightResult { ambient, l, ln, n, cl, ol, lit, frame: ctx.frame, index, uniform: false }
}

/// The lights' results for one grid.
pub(crate) type Lights = Arc<Vec<Arc<LightResult>>>;

/// Register storage of one run.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    /// Points in the grid.
    pub n: usize,
    /// Float registers (planes).
    pub f: Vec<Vec<f32>>,
    /// String registers.
    pub s: Vec<Vec<Arc<str>>>,
    /// Register widths (n or 1).
    pub w: Vec<usize>,
}

thread_local! {
    /// Register buffers of finished runs, reused by the next run on this
    /// thread (a grid's registers are a few hundred small arrays).
    static POOL: std::cell::RefCell<Vec<Vec<f32>>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A buffer of `len` floats; zeroed when `zero`, else with whatever the
/// recycled buffer held (temporaries are written whole before use).
fn buffer(len: usize, zero: bool) -> Vec<f32> {
    let mut v = POOL.with(|p| p.borrow_mut().pop()).unwrap_or_default();
    if zero {
        v.clear();
    }
    v.truncate(len);
    v.resize(len, 0.0);
    v
}

impl Drop for Frame {
    fn drop(&mut self) {
        POOL.with(|p| {
            let mut p = p.borrow_mut();
            // In reverse, so that the next run of the same shader pops each
            // register's own buffer back (no resizing, no filling).
            for b in self.f.drain(..).rev() {
                if p.len() < 4096 && b.capacity() > 0 {
                    p.push(b);
                }
            }
        });
    }
}

impl Frame {
    fn new(shader: &Compiled, n: usize) -> Frame {
        let mut f = Vec::with_capacity(shader.regs.len());
        let mut s = Vec::with_capacity(shader.regs.len());
        let mut w = Vec::with_capacity(shader.regs.len());
        for r in &shader.regs {
            let width = if r.varying { n } else { 1 };
            w.push(width);
            if r.ty.base == Base::String {
                f.push(Vec::new());
                s.push(vec![Arc::<str>::from(""); r.ty.len.unwrap_or(1)]);
            } else {
                f.push(buffer(r.ty.floats() * width, r.zero));
                s.push(Vec::new());
            }
        }
        Frame { n, f, s, w }
    }

    /// The value of register `r` broadcast to `n` points (planes).
    pub fn read(&self, r: Reg) -> Vec<f32> {
        let r = r as usize;
        if self.w[r] == self.n {
            return self.f[r].clone();
        }
        let mut v = Vec::with_capacity(self.f[r].len() * self.n);
        for &x in &self.f[r] {
            v.resize(v.len() + self.n, x);
        }
        v
    }
}

/// Everything a run can see besides its own registers.
pub struct Env<'a> {
    /// Renderer services.
    pub services: &'a dyn Services,
    /// The lights that are on, for `illuminance` and the lighting functions.
    pub lights: &'a [Instance],
    /// Registers of other shaders that ran on this grid (displacement
    /// before surface), for message passing.
    pub peers: &'a [(ShaderKind, &'a Compiled, &'a Frame)],
}

/// A run of one shader on one grid.
pub struct Ctx<'a> {
    pub(crate) shader: &'a Compiled,
    pub(crate) inst: &'a Instance,
    pub(crate) frame: Frame,
    pub(crate) n: usize,
    pub(crate) g: &'a Globals,
    pub(crate) env: &'a Env<'a>,
    masks: Vec<Mask>,
    loops: Vec<(usize, usize)>,
    regions: Vec<usize>,
    /// The lights' results and the points they were computed for (`None`:
    /// the grid's own P, which a shader that does not name P cannot change).
    pub(crate) light_cache: Option<(Option<Vec<f32>>, Lights)>,
    /// The light whose `illuminance` pass is running (for lightsource()).
    pub(crate) current_light: Option<(Lights, usize)>,
    /// For light shaders: where illuminate/solar reached, and whether any ran.
    pub(crate) lit: Option<Vec<bool>>,
    pub(crate) random_calls: u64,
}

/// A lane mask and whether every lane is on.
#[derive(Clone, Debug)]
pub(crate) struct Mask {
    pub(crate) on: Vec<bool>,
    pub(crate) all: bool,
    pub(crate) any: bool,
}

impl Mask {
    fn full(n: usize) -> Mask {
        Mask { on: vec![true; n], all: true, any: n > 0 }
    }
    fn from(on: Vec<bool>) -> Mask {
        let all = on.iter().all(|&b| b);
        let any = all && !on.is_empty() || on.iter().any(|&b| b);
        Mask { on, all, any }
    }
    fn refresh(&mut self) {
        self.all = self.on.iter().all(|&b| b);
        self.any = self.all && !self.on.is_empty() || self.on.iter().any(|&b| b);
    }
}

/// The outputs of a run.
pub struct RunResult {
    /// Final register values.
    pub frame: Frame,
}

impl RunResult {
    /// A global's final value broadcast to every point, if the shader uses it.
    pub fn global(&self, shader: &Compiled, name: &str) -> Option<Vec<f32>> {
        shader.global(name).map(|r| self.frame.read(r))
    }

    /// A global's final planes without a copy: `comps` planes of `width`
    /// floats each, where `width` is the grid's size or 1 for a value the
    /// run left uniform.
    pub fn global_planes(&self, shader: &Compiled, name: &str) -> Option<(&[f32], usize)> {
        shader.global(name).map(|r| (self.frame.f[r as usize].as_slice(), self.frame.w[r as usize]))
    }
}

/// Runs `inst` over `g`.
pub fn run(inst: &Instance, g: &Globals, env: &Env<'_>) -> RunResult {
    let mut ctx = Ctx::new(inst, g, env);
    ctx.init_globals();
    RunResult { frame: ctx.run_body() }
}

/// [`run`] for a caller that refills `g`'s varying globals before it reads
/// them again (batches of points): the globals the shader names move into
/// its registers instead of being copied. `g` gets buffers of the same
/// sizes back, with unspecified contents. Only globals that nothing else
/// reads from `g` during the run move: none when a light runs per point
/// (lights see the surface's variables), and never P (the lights' point)
/// or Os (the default of Oi).
pub fn run_taking(inst: &Instance, g: &mut Globals, env: &Env<'_>) -> RunResult {
    if env.lights.iter().any(|l| !l.point_independent()) {
        return run(inst, g, env);
    }
    let n = g.len();
    let shader = &inst.shader;
    let mut taken: Vec<(&'static str, usize, Vec<f32>)> = Vec::new();
    for &(name, reg) in &shader.globals {
        let r = reg as usize;
        let comps = shader.regs[r].ty.floats();
        if matches!(name, "P" | "Ps" | "Os") || !shader.regs[r].varying {
            continue;
        }
        if let Some(v) = g.vars.iter_mut().find(|v| v.0 == name).map(|v| &mut v.1) {
            if v.len() == comps * n {
                taken.push((name, r, std::mem::take(v)));
            }
        }
    }
    let mut ctx = Ctx::new(inst, g, env);
    // (The taken globals read as empty here: init_globals skips them.)
    ctx.init_globals();
    for (_, r, buf) in &mut taken {
        std::mem::swap(&mut ctx.frame.f[*r], buf);
    }
    let frame = ctx.run_body();
    for (name, _, buf) in taken {
        *g.var_mut(name) = buf;
    }
    RunResult { frame }
}

impl<'a> Ctx<'a> {
    /// Binds the parameters and runs the shader's body (the globals set);
    /// returns the registers.
    fn run_body(mut self) -> Frame {
        self.init_params();
        self.regions.push(0);
        self.exec(&self.shader.code);
        self.frame
    }

    fn new(inst: &'a Instance, g: &'a Globals, env: &'a Env<'a>) -> Ctx<'a> {
        let n = g.len();
        let shader: &'a Compiled = &inst.shader;
        Ctx {
            shader,
            inst,
            frame: Frame::new(shader, n),
            n,
            g,
            env,
            masks: vec![Mask::full(n)],
            loops: Vec::new(),
            regions: Vec::new(),
            light_cache: None,
            current_light: None,
            lit: None,
            random_calls: 0,
        }
    }

    fn init_globals(&mut self) {
        for &(name, reg) in &self.shader.globals {
            let r = reg as usize;
            let w = self.frame.w[r];
            let comps = self.shader.regs[r].ty.floats();
            let src: Option<&[f32]> = self.g.var(name).or_else(|| self.g.uniform(name));
            let src = match (src, name) {
                (Some(s), _) => Some(s),
                (None, "Ps") => self.g.var("P"),
                (None, "Oi") => self.g.var("Os"),
                _ => None,
            };
            let Some(src) = src else {
                // Without a surface color or opacity the defaults of the
                // graphics state apply: white, opaque.
                let v = if matches!(name, "Cs" | "Os" | "Oi") { 1.0 } else { 0.0 };
                self.frame.f[r].fill(v);
                continue;
            };
            let dst = &mut self.frame.f[r];
            let sw = if src.len() == comps * self.n { self.n } else { 1 };
            if src.len() != comps * sw {
                continue;
            }
            if sw == w {
                dst.copy_from_slice(src);
            } else {
                for c in 0..comps {
                    if w == 1 {
                        dst[c] = src[c * sw];
                    } else {
                        dst[c * w..(c + 1) * w].fill(src[c]);
                    }
                }
            }
        }
    }

    fn init_params(&mut self) {
        let shader = self.shader;
        for (i, p) in shader.params.iter().enumerate() {
            let given = self.inst.values.get(i).cloned().flatten();
            let prim = self.g.prim_vars.iter().find(|v| v.0 == p.name);
            let r = p.reg as usize;
            if let Some((_, data, varying)) = prim {
                if self.fill_floats(r, data, *varying) {
                    continue;
                }
            }
            match given {
                Some(Value::Floats(v)) => {
                    let varying = self.inst.varying.get(i).copied().unwrap_or(false);
                    if self.fill_floats(r, &v, varying) {
                        continue;
                    }
                }
                Some(Value::Strings(s)) if p.ty.base == Base::String => {
                    let len = self.frame.s[r].len();
                    for (k, x) in s.into_iter().take(len).enumerate() {
                        self.frame.s[r][k] = x;
                    }
                    continue;
                }
                _ => {}
            }
            self.exec(&p.default);
        }
    }

    /// Fills float register `r` from `data` (one value, or planes of n
    /// when `varying`); false when the sizes do not fit.
    fn fill_floats(&mut self, r: usize, data: &[f32], varying: bool) -> bool {
        let comps = self.shader.regs[r].ty.floats();
        if comps == 0 {
            return false;
        }
        let w = self.frame.w[r];
        let n = self.n;
        let dst = &mut self.frame.f[r];
        if varying && data.len() == comps * n {
            if w == n {
                dst.copy_from_slice(data);
            } else {
                for c in 0..comps {
                    dst[c] = data[c * n];
                }
            }
            true
        } else if data.len() == comps {
            for c in 0..comps {
                dst[c * w..(c + 1) * w].fill(data[c]);
            }
            true
        } else if comps == 3 && data.len() == 1 {
            dst.fill(data[0]);
            true
        } else {
            false
        }
    }

    pub(crate) fn mask(&self) -> &Mask {
        &self.masks[self.masks.len() - 1]
    }

    /// Turns off the active lanes in the mask levels from `from` up.
    fn kill(&mut self, from: usize) {
        let top = self.mask().on.clone();
        for m in &mut self.masks[from..] {
            for (o, &t) in m.on.iter_mut().zip(&top) {
                if t {
                    *o = false;
                }
            }
            m.refresh();
        }
    }

    pub(crate) fn exec(&mut self, nodes: &[Node]) {
        for node in nodes {
            if !self.mask().any {
                return;
            }
            match node {
                Node::Inst(i) => self.inst(i),
                Node::If { cond, then, otherwise } => self.exec_if(*cond, then, otherwise),
                Node::Loop { cond_code, cond, body, step } => self.exec_loop(cond_code, *cond, body, step),
                Node::Break(k) | Node::Continue(k) => {
                    let Some(&(loop_level, iter_level)) = self.loops.get(self.loops.len().wrapping_sub(*k as usize))
                    else {
                        continue;
                    };
                    if matches!(node, Node::Break(_)) {
                        self.kill(loop_level);
                    } else {
                        self.kill(iter_level);
                    }
                }
                Node::Return => {
                    let level = self.regions.last().copied().unwrap_or(0);
                    self.kill(level);
                }
                Node::Region(body) => {
                    let m = self.mask().clone();
                    self.masks.push(m);
                    self.regions.push(self.masks.len() - 1);
                    let saved = std::mem::take(&mut self.loops);
                    self.exec(body);
                    self.loops = saved;
                    self.regions.pop();
                    self.masks.pop();
                }
                Node::Illuminance { category, p, axis, angle, body } => {
                    self.exec_illuminance(*category, *p, *axis, *angle, body)
                }
                Node::Illuminate { p, axis, angle, body } => self.exec_illuminate(Some(*p), *axis, *angle, body),
                Node::Solar { axis, angle, body } => self.exec_illuminate(None, *axis, *angle, body),
            }
        }
    }

    fn exec_if(&mut self, cond: Reg, then: &[Node], otherwise: &[Node]) {
        let c = cond as usize;
        if self.frame.w[c] == 1 {
            if self.frame.f[c][0] != 0.0 {
                self.exec(then);
            } else {
                self.exec(otherwise);
            }
            return;
        }
        let parent = self.mask().on.clone();
        let cv = &self.frame.f[c];
        let t: Vec<bool> = parent.iter().zip(cv).map(|(&m, &x)| m && x != 0.0).collect();
        let tm = Mask::from(t);
        if tm.any {
            self.masks.push(tm);
            self.exec(then);
            self.masks.pop();
        }
        if !otherwise.is_empty() {
            // Lanes that broke out of a loop or returned in `then` are off
            // in the parent mask now.
            let parent = self.mask().on.clone();
            let cv = &self.frame.f[c];
            let e: Vec<bool> = parent.iter().zip(cv).map(|(&m, &x)| m && x == 0.0).collect();
            let em = Mask::from(e);
            if em.any {
                self.masks.push(em);
                self.exec(otherwise);
                self.masks.pop();
            }
        }
    }

    fn exec_loop(&mut self, cond_code: &[Node], cond: Option<Reg>, body: &[Node], step: &[Node]) {
        let m = self.mask().clone();
        self.masks.push(m);
        let loop_level = self.masks.len() - 1;
        let mut guard = 0u64;
        loop {
            guard += 1;
            if guard > 10_000_000 {
                self.env.services.message("shader: loop ran 10 million times; stopped");
                break;
            }
            self.exec(cond_code);
            if let Some(c) = cond {
                let c = c as usize;
                let lm = &mut self.masks[loop_level];
                if self.frame.w[c] == 1 {
                    if self.frame.f[c][0] == 0.0 {
                        break;
                    }
                } else {
                    for (o, &x) in lm.on.iter_mut().zip(&self.frame.f[c]) {
                        if x == 0.0 {
                            *o = false;
                        }
                    }
                    lm.refresh();
                }
            }
            if !self.masks[loop_level].any {
                break;
            }
            let it = self.masks[loop_level].clone();
            self.masks.push(it);
            self.loops.push((loop_level, loop_level + 1));
            self.exec(body);
            self.loops.pop();
            self.masks.pop();
            if !self.masks[loop_level].any {
                break;
            }
            self.exec(step);
        }
        self.masks.truncate(loop_level);
    }

    fn inst(&mut self, i: &Inst) {
        match i {
            Inst::Const { dst, vals } => {
                let d = &mut self.frame.f[*dst as usize];
                d.copy_from_slice(vals);
            }
            Inst::ConstStr { dst, s } => {
                self.frame.s[*dst as usize][0] = s.clone();
            }
            Inst::Move { dst, src } => self.mov(*dst as usize, *src as usize),
            Inst::Un { op, dst, a } => crate::ops::unary(self, *op, *dst as usize, *a as usize),
            Inst::Bin { op, dst, a, b } => crate::ops::binary(self, *op, *dst as usize, *a as usize, *b as usize),
            Inst::Select { dst, c, a, b } => crate::ops::select(self, *dst as usize, *c as usize, *a as usize, *b as usize),
            Inst::Call { f, dst, args } => crate::calls::call(self, *f, dst.map(|d| d as usize), args),
            Inst::Elem { dst, arr, idx } => self.elem(*dst as usize, *arr as usize, *idx as usize),
            Inst::SetElem { arr, idx, src } => self.set_elem(*arr as usize, *idx as usize, *src as usize),
        }
    }

    fn mov(&mut self, dst: usize, src: usize) {
        if dst == src {
            return;
        }
        let ty = self.shader.regs[dst].ty;
        if ty.base == Base::String {
            let v = self.frame.s[src].clone();
            self.frame.s[dst] = v;
            return;
        }
        let (dw, sw) = (self.frame.w[dst], self.frame.w[src]);
        let dc = ty.floats();
        let sc = self.shader.regs[src].ty.floats();
        let mut d = std::mem::take(&mut self.frame.f[dst]);
        let s = &self.frame.f[src];
        let mask = &self.masks[self.masks.len() - 1];
        // A fresh temporary takes every lane (nothing else writes it).
        let all = mask.all || !self.shader.regs[dst].var;
        for c in 0..dc {
            let sc_i = if sc == 1 { 0 } else { c };
            let sp = &s[sc_i * sw..(sc_i + 1) * sw];
            let dp = &mut d[c * dw..(c + 1) * dw];
            if dw == 1 {
                dp[0] = sp[0];
            } else if all {
                if sw == 1 {
                    dp.fill(sp[0]);
                } else {
                    dp.copy_from_slice(sp);
                }
            } else if sw == 1 {
                for (x, &m) in dp.iter_mut().zip(&mask.on) {
                    if m {
                        *x = sp[0];
                    }
                }
            } else {
                for ((x, &y), &m) in dp.iter_mut().zip(sp).zip(&mask.on) {
                    if m {
                        *x = y;
                    }
                }
            }
        }
        self.frame.f[dst] = d;
    }

    fn index_of(&self, idx: usize, i: usize, len: usize) -> usize {
        let w = self.frame.w[idx];
        let x = self.frame.f[idx][if w == 1 { 0 } else { i }];
        if x.is_finite() {
            (x.max(0.0) as usize).min(len.saturating_sub(1))
        } else {
            0
        }
    }

    fn elem(&mut self, dst: usize, arr: usize, idx: usize) {
        let aty = self.shader.regs[arr].ty;
        let len = aty.len.unwrap_or(1);
        if aty.base == Base::String {
            let k = self.index_of(idx, 0, len);
            let v = self.frame.s[arr][k].clone();
            self.frame.s[dst][0] = v;
            return;
        }
        let comps = aty.base.comps();
        let (dw, aw) = (self.frame.w[dst], self.frame.w[arr]);
        let mut d = std::mem::take(&mut self.frame.f[dst]);
        for i in 0..dw {
            let k = self.index_of(idx, i, len);
            for c in 0..comps {
                let plane = k * comps + c;
                d[c * dw + i] = self.frame.f[arr][plane * aw + if aw == 1 { 0 } else { i }];
            }
        }
        self.frame.f[dst] = d;
    }

    fn set_elem(&mut self, arr: usize, idx: usize, src: usize) {
        let aty = self.shader.regs[arr].ty;
        let len = aty.len.unwrap_or(1);
        if aty.base == Base::String {
            let k = self.index_of(idx, 0, len);
            let v = self.frame.s[src][0].clone();
            self.frame.s[arr][k] = v;
            return;
        }
        let comps = aty.base.comps();
        let (aw, sw) = (self.frame.w[arr], self.frame.w[src]);
        let sc = self.shader.regs[src].ty.floats();
        let mut a = std::mem::take(&mut self.frame.f[arr]);
        let mask = &self.masks[self.masks.len() - 1].on;
        for i in 0..aw {
            if aw > 1 && !mask[i] {
                continue;
            }
            let k = self.index_of(idx, i, len);
            for c in 0..comps {
                let scc = if sc == 1 { 0 } else { c };
                let v = self.frame.f[src][scc * sw + if sw == 1 { 0 } else { i }];
                a[(k * comps + c) * aw + i] = v;
            }
        }
        self.frame.f[arr] = a;
    }

    /// The current-from-`space` matrix (glam column form).
    pub(crate) fn space(&self, name: &str) -> Mat4 {
        match name {
            "current" | "camera" | "" => Mat4::IDENTITY,
            "shader" => self.inst.current_from_shader,
            other => match self.env.services.current_from(other) {
                Some(m) => m,
                None => {
                    self.env.services.message(&format!("shader {}: unknown space \"{other}\"", self.shader.name));
                    Mat4::IDENTITY
                }
            },
        }
    }

    /// The lights' results at points `p`; `grid_p`: `p` is the grid's own
    /// P (the cache then needs no copy of it).
    fn lights_for(&mut self, p: &[f32], grid_p: bool) -> Lights {
        if let Some((key, res)) = &self.light_cache {
            let same = match key {
                None => grid_p || self.g.var("P").is_some_and(|v| v == p),
                Some(k) => k.as_slice() == p,
            };
            if same {
                return res.clone();
            }
        }
        let mut results = Vec::with_capacity(self.env.lights.len());
        let mut g = Globals {
            nu: self.g.nu,
            nv: self.g.nv,
            connected: self.g.connected,
            seed: self.g.seed,
            vars: Vec::new(),
            uniforms: self.g.uniforms.clone(),
            prim_vars: Vec::new(),
        };
        // The surface's points and variables, for the lights that read them.
        let per_point = |l: &&Instance| !l.point_independent();
        let used = |name: &str| self.env.lights.iter().filter(per_point).any(|l| l.shader.global(name).is_some());
        if self.env.lights.iter().any(|l| per_point(&l)) {
            g.set_var("Ps", p.to_vec());
        }
        if used("P") {
            g.set_var("P", p.to_vec());
        }
        for name in ["N", "Ng", "s", "t", "u", "v", "dPdu", "dPdv"] {
            if let Some(v) = self.g.var(name).filter(|_| used(name)) {
                g.vars.push((name, v.to_vec()));
            }
        }
        let n = self.n;
        for (index, light) in self.env.lights.iter().enumerate() {
            if light.point_independent() {
                let u = light.uniform_light.get_or_init(|| {
                    let g1 = Globals { nu: 1, nv: 1, connected: false, seed: self.g.seed, ..Default::default() };
                    UniformLight { one: light_result(light, &g1, self.env.services, 1, index), wide: Mutex::new(Vec::new()) }
                });
                results.push(u.over(n, index));
                continue;
            }
            results.push(Arc::new(light_result(light, &g, self.env.services, n, index)));
        }
        let res = Arc::new(results);
        self.light_cache = Some(((!grid_p).then(|| p.to_vec()), res.clone()));
        res
    }

    /// The light results for the current value of the global P.
    pub(crate) fn lights_at_p(&mut self) -> Lights {
        // P is a register when the shader names it (and may change it),
        // else the grid's own points, which stay as they are.
        match self.shader.global("P") {
            Some(r) => {
                let ru = r as usize;
                if let Some((Some(key), res)) = &self.light_cache {
                    if self.frame.w[ru] == self.n && key.as_slice() == self.frame.f[ru].as_slice() {
                        return res.clone();
                    }
                }
                let p = self.frame.read(r);
                self.lights_for(&p, false)
            }
            None => {
                let g = self.g;
                match g.var("P") {
                    Some(p) => self.lights_for(p, true),
                    // No P on the grid: lights that do not read it need
                    // no stand-in (nor a key that changes per grid).
                    None if self.env.lights.iter().all(Instance::point_independent) => self.lights_for(&[], true),
                    None => self.lights_for(&vec![0.0; 3 * self.n], false),
                }
            }
        }
    }

    fn category_ok(&self, light: &Instance, cat: &str) -> bool {
        if cat.is_empty() {
            return true;
        }
        match cat.strip_prefix('-') {
            Some(c) => !light.categories.iter().any(|x| x == c),
            None => light.categories.iter().any(|x| x == cat),
        }
    }

    fn exec_illuminance(&mut self, category: Option<Reg>, p: Reg, axis: Option<Reg>, angle: Option<Reg>, body: &[Node]) {
        let pv = self.frame.read(p);
        let lights = self.lights_for(&pv, false);
        let n = self.n;
        let cat = category.map(|c| self.frame.s[c as usize][0].clone());
        let axis_v = axis.map(|a| self.frame.read(a));
        let cos_angle = angle.map(|a| self.frame.read(a)).map(|v| v.iter().map(|x| x.cos()).collect::<Vec<f32>>());
        let (lg, clg, olg) = (self.shader.global("L"), self.shader.global("Cl"), self.shader.global("Ol"));
        for (k, lr) in lights.iter().enumerate() {
            if lr.ambient {
                continue;
            }
            if let Some(c) = &cat {
                if !self.category_ok(&self.env.lights[lr.index], c) {
                    continue;
                }
            }
            let parent = &self.mask().on;
            let mut on = Vec::with_capacity(n);
            for i in 0..n {
                let mut ok = parent[i] && lr.lit[i];
                if ok {
                    if let (Some(ax), Some(ca)) = (&axis_v, &cos_angle) {
                        let l = Vec3::new(lr.l[i], lr.l[n + i], lr.l[2 * n + i]);
                        let a = Vec3::new(ax[i], ax[n + i], ax[2 * n + i]);
                        let d = l.length() * a.length();
                        ok = d > 0.0 && l.dot(a) >= ca[i] * d - 1e-6 * d;
                    }
                }
                on.push(ok);
            }
            let m = Mask::from(on);
            if !m.any {
                continue;
            }
            for (g, src) in [(lg, &lr.l), (clg, &lr.cl), (olg, &lr.ol)] {
                if let Some(r) = g {
                    self.frame.f[r as usize].copy_from_slice(src);
                }
            }
            self.masks.push(m);
            self.current_light = Some((lights.clone(), k));
            let saved = std::mem::take(&mut self.loops);
            self.exec(body);
            self.loops = saved;
            self.current_light = None;
            self.masks.pop();
        }
    }

    fn exec_illuminate(&mut self, from: Option<Reg>, axis: Option<Reg>, angle: Option<Reg>, body: &[Node]) {
        let n = self.n;
        let Some(lreg) = self.shader.global("L") else { return };
        // solar() (no position) needs no surface points.
        let ps = match (from, self.shader.global("Ps")) {
            (None, _) => Vec::new(),
            (Some(_), Some(r)) => self.frame.read(r),
            (Some(_), None) => self.g.var("P").map(|v| v.to_vec()).unwrap_or_else(|| vec![0.0; 3 * n]),
        };
        let axis_v = axis.map(|a| self.frame.read(a));
        let cos_angle = angle.map(|a| self.frame.read(a)).map(|v| v.iter().map(|x| x.cos()).collect::<Vec<f32>>());
        let mut l = vec![0.0; 3 * n];
        let parent = self.mask().on.clone();
        let mut on = vec![false; n];
        let fromv = from.map(|f| self.frame.read(f));
        for i in 0..n {
            let li = match &fromv {
                Some(f) => Vec3::new(ps[i] - f[i], ps[n + i] - f[n + i], ps[2 * n + i] - f[2 * n + i]),
                None => match &axis_v {
                    Some(a) => Vec3::new(a[i], a[n + i], a[2 * n + i]),
                    None => Vec3::ZERO,
                },
            };
            l[i] = li.x;
            l[n + i] = li.y;
            l[2 * n + i] = li.z;
            let mut ok = parent[i];
            if ok && fromv.is_some() {
                if let (Some(ax), Some(ca)) = (&axis_v, &cos_angle) {
                    let a = Vec3::new(ax[i], ax[n + i], ax[2 * n + i]);
                    let d = li.length() * a.length();
                    ok = d > 0.0 && li.dot(a) >= ca[i] * d - 1e-6 * d;
                }
            }
            on[i] = ok;
        }
        self.frame.f[lreg as usize].copy_from_slice(&l);
        let lit = self.lit.get_or_insert_with(|| vec![false; n]);
        for (x, &o) in lit.iter_mut().zip(&on) {
            *x |= o;
        }
        let m = Mask::from(on);
        if m.any {
            self.masks.push(m);
            self.exec(body);
            self.masks.pop();
        }
    }
}
