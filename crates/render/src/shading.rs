//! The shading interface: grids go to the shading language VM (`sl`)
//! and come back with `Ci` and `Oi` (and, from displacement, new `P` and
//! `N`).
//!
//! Shaders are found by name on `Option "searchpath" "shader"` (a file
//! `name.sl`, compiled on first use and cached for the renderer's life),
//! else among the shaders shipped in the `sl` crate (the standard shaders
//! of RISpec 3.2 Appendix A and lichtspiel's own).

use std::borrow::Cow;
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use crate::attributes::{Attributes, ShaderRef};
use crate::grid::{Grid, V3s};
use crate::math::{Mat4, Vec3};
use crate::texture::TextureCache;
use rib::{ParamList, ParamValue};
use sl::{Env, Globals, Instance, Services, Value};

/// A light: a light shader bound to its parameters.
pub type Light = Instance;

/// The shaders a primitive is shaded with.
#[derive(Clone, Debug)]
pub struct Shaders {
    /// Surface shader (`defaultsurface` when none is bound).
    pub surface: Instance,
    /// Displacement shader.
    pub displacement: Option<Instance>,
    /// Atmosphere (volume) shader.
    pub atmosphere: Option<Instance>,
}

impl Shaders {
    /// `defaultsurface` alone, for when nothing else can be bound.
    pub fn fallback() -> Shaders {
        let src = sl::stdlib::source("defaultsurface").unwrap_or("surface defaultsurface() { Ci = Cs; }");
        let compiled = sl::compile_source("defaultsurface.sl", src)
            .and_then(|s| s.variant(&[]))
            .unwrap_or_else(|e| unreachable!("the shipped defaultsurface compiles: {e}"));
        let (surface, _) = Instance::new(compiled, &[], Mat4::IDENTITY);
        Shaders { surface, displacement: None, atmosphere: None }
    }
}

/// A shader found and compiled, or why not.
type Lookup = Result<Arc<sl::Shader>, String>;

/// Finds, compiles and caches shaders by name (and search path).
#[derive(Debug, Default)]
pub struct ShaderLibrary {
    cache: Mutex<HashMap<(String, Vec<PathBuf>), Lookup>>,
}

impl ShaderLibrary {
    /// The shader `name`, searched in `dirs`, then among the shipped ones.
    pub fn get(&self, name: &str, dirs: &[PathBuf]) -> Result<Arc<sl::Shader>, String> {
        let key = (name.to_string(), dirs.to_vec());
        let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(r) = cache.get(&key) {
            return r.clone();
        }
        let r = Self::load(name, dirs);
        cache.insert(key, r.clone());
        r
    }

    fn load(name: &str, dirs: &[PathBuf]) -> Result<Arc<sl::Shader>, String> {
        let file = if name.ends_with(".sl") { name.to_string() } else { format!("{name}.sl") };
        let found = dirs.iter().map(|d| d.join(&file)).find(|p| p.is_file());
        let (path, text) = match found {
            Some(p) => match std::fs::read_to_string(&p) {
                Ok(t) => (p.display().to_string(), t),
                Err(e) => return Err(format!("cannot read shader {}: {e}", p.display())),
            },
            None => match sl::stdlib::source(name.trim_end_matches(".sl")) {
                Some(t) => (format!("{name}.sl"), t.to_string()),
                None => {
                    return Err(format!(
                        "cannot find shader \"{name}\" ({file} is not on the shader searchpath {dirs:?}, and no shipped shader has that name)"
                    ))
                }
            },
        };
        let loader = sl::stdlib::StdLoader { fs: sl::FsLoader { dirs: dirs.to_vec() } };
        sl::compile(&path, &text, &loader).map(Arc::new).map_err(|e| e.to_string())
    }
}

/// Converts a request's parameter list to shader parameter values.
pub fn param_values(params: &ParamList) -> Vec<(String, Value)> {
    params
        .iter()
        .map(|p| {
            let v = match &p.value {
                ParamValue::Floats(v) => Value::Floats(v.clone()),
                ParamValue::Ints(v) => Value::Floats(v.iter().map(|&i| i as f32).collect()),
                ParamValue::Strs(v) => Value::Strings(v.iter().map(|s| Arc::from(s.as_str())).collect()),
            };
            (p.name.to_string(), v)
        })
        .collect()
}

/// Binds `r` to its compiled shader. Errors say why the shader cannot be
/// used; unknown parameter names come back for a warning.
pub fn bind(lib: &ShaderLibrary, dirs: &[PathBuf], r: &ShaderRef) -> Result<(Instance, Vec<String>), String> {
    let shader = lib.get(&r.name, dirs)?;
    let compiled = shader.variant(&[]).map_err(|e| e.to_string())?;
    let values = param_values(&r.params);
    let refs: Vec<(&str, Value)> = values.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
    Ok(Instance::new(compiled, &refs, r.camera_from_shader))
}

/// Spaces, options and textures shaders can ask about during one frame.
#[derive(Debug, Default)]
pub struct FrameSpaces {
    /// camera-from-space matrices ("world", named coordinate systems).
    pub spaces: HashMap<String, Mat4>,
    /// Near and far clipping planes.
    pub clipping: (f32, f32),
    /// Loaded texture maps.
    pub textures: Arc<TextureCache>,
    /// Folders searched for textures.
    pub texture_dirs: Vec<PathBuf>,
    /// Shader messages already printed (each is printed once).
    printed: Mutex<HashSet<String>>,
    /// Shaders whose run faulted on some grid (an internal error: those
    /// grids got the default surface), each named once, for the frame to
    /// report through the error handler.
    faults: Mutex<Vec<String>>,
}

impl FrameSpaces {
    /// Spaces for a frame.
    pub fn new(
        spaces: HashMap<String, Mat4>,
        clipping: (f32, f32),
        textures: Arc<TextureCache>,
        texture_dirs: Vec<PathBuf>,
    ) -> Self {
        FrameSpaces { spaces, clipping, textures, texture_dirs, printed: Mutex::new(HashSet::new()), faults: Mutex::new(Vec::new()) }
    }

    /// The shaders that faulted during the frame (see [`shade_grid`]),
    /// in the order they first did; empties the list.
    pub fn take_faults(&self) -> Vec<String> {
        std::mem::take(&mut *self.faults.lock().unwrap_or_else(|e| e.into_inner()))
    }
}

struct PrimServices<'a> {
    frame: &'a FrameSpaces,
    camera_from_object: Mat4,
    attrs: &'a Attributes,
}

impl Services for PrimServices<'_> {
    fn current_from(&self, space: &str) -> Option<Mat4> {
        match space {
            "object" => Some(self.camera_from_object),
            "camera" | "current" => Some(Mat4::IDENTITY),
            other => self.frame.spaces.get(other).copied(),
        }
    }

    fn attribute(&self, name: &str) -> Option<Value> {
        match name {
            "identifier:name" => self.attrs.name.as_ref().map(|n| Value::Strings(vec![n.clone()])),
            "ShadingRate" => Some(Value::Floats(vec![self.attrs.shading_rate])),
            "Sides" => Some(Value::Floats(vec![f32::from(self.attrs.sides)])),
            "Matte" => Some(Value::Floats(vec![f32::from(u8::from(self.attrs.matte))])),
            "displacementbound:sphere" => Some(Value::Floats(vec![self.attrs.displacement_bound])),
            _ => {
                let (group, key) = name.split_once(':')?;
                let (_, params) = self.attrs.user.iter().rev().find(|(g, _)| &**g == group)?;
                let p = params.get(key)?;
                param_values(&ParamList(vec![p.clone()])).pop().map(|(_, v)| v)
            }
        }
    }

    fn option(&self, name: &str) -> Option<Value> {
        match name {
            "Clipping" => Some(Value::Floats(vec![self.frame.clipping.0, self.frame.clipping.1])),
            _ => None,
        }
    }

    fn texture(&self, name: &str, channel: usize, comps: usize, s: f32, t: f32, width: f32, out: &mut [f32]) -> bool {
        let map = self.frame.textures.get(name, &self.frame.texture_dirs);
        let Ok(m) = &*map else { return false };
        let c = m.channels();
        for (k, o) in out.iter_mut().enumerate().take(comps) {
            // A one-channel map gives the same value to every component.
            let ch = if c == 1 { 0 } else { channel + k };
            *o = m.lookup(s, t, width, ch);
        }
        true
    }

    fn shadow(&self, name: &str, p: Vec3) -> Option<f32> {
        let map = self.frame.textures.shadows.get(name, &self.frame.texture_dirs);
        let m = map.as_ref().as_ref().ok()?;
        let world_from_camera = self.frame.spaces.get("world").map_or(Mat4::IDENTITY, |m| m.inverse());
        let pw = world_from_camera.transform_point3(p);
        let depth = m.camera_from_world.transform_point3(pw).z;
        Some(m.occlusion(pw, 0.01 + 0.002 * depth.abs()))
    }

    fn texture_info(&self, name: &str, query: &str) -> Option<Value> {
        let map = self.frame.textures.get(name, &self.frame.texture_dirs);
        let m = map.as_ref().as_ref().ok()?;
        let l = &m.levels[0];
        match query {
            "resolution" => Some(Value::Floats(vec![l.w as f32, l.h as f32])),
            "channels" => Some(Value::Floats(vec![l.c as f32])),
            "type" => Some(Value::Strings(vec!["texture".into()])),
            _ => None,
        }
    }

    fn environment(&self, name: &str, channel: usize, comps: usize, dir: Vec3, out: &mut [f32]) -> bool {
        let map = self.frame.textures.get(name, &self.frame.texture_dirs);
        let Ok(m) = &*map else { return false };
        // A latitude-longitude map: s around the z axis, t from +z (top)
        // to -z (bottom).
        let d = dir.normalize_or_zero();
        if d == Vec3::ZERO {
            return false;
        }
        let s = 0.5 + d.y.atan2(d.x) / std::f32::consts::TAU;
        let t = d.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
        let c = m.channels();
        for (k, o) in out.iter_mut().enumerate().take(comps) {
            let ch = if c == 1 { 0 } else { channel + k };
            *o = m.lookup(s, t, 0.0, ch);
        }
        true
    }

    fn message(&self, text: &str) {
        let mut p = self.frame.printed.lock().unwrap_or_else(|e| e.into_inner());
        if p.len() < 1000 && p.insert(text.to_string()) {
            eprintln!("lichtspiel: {text}");
        }
    }
}

/// The result of shading a grid: premultiplied color and opacity.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Shaded {
    /// Ci per vertex.
    pub ci: V3s,
    /// Oi per vertex.
    pub oi: V3s,
}

fn planes(v: &V3s) -> Vec<f32> {
    v.planes().to_vec()
}

/// The `n` vectors of planes `p` (zeros if it is too short; the first
/// `3 n` values if longer).
fn from_planes(mut p: Vec<f32>, n: usize) -> V3s {
    if p.len() < 3 * n {
        return V3s::zeros(n);
    }
    p.truncate(3 * n);
    V3s::from_planes(p)
}

/// Seed for `random()`: from the grid's first vertex, so that it does not
/// depend on which thread shades the grid.
fn grid_seed(grid: &Grid) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for x in [grid.p.x().first(), grid.p.y().first(), grid.p.z().first()].into_iter().flatten() {
        h = (h ^ u64::from(x.to_bits())).wrapping_mul(0x1000_0000_01b3);
    }
    h ^ ((grid.nu as u64) << 32 | grid.nv as u64)
}

fn globals(grid: &Grid, flip: bool) -> Globals {
    globals_for(grid, flip, &|_| true)
}

/// Which of the grid's varying globals the shaders of `job` can read: those
/// a shader names (a light's too, which reads the surface's), `Os` for `Oi`
/// (its starting value), `P` when there are lights (the surface's points),
/// and always `N`, `s` and `t`, which the VM reads for some calls whatever
/// the shader names (`calculatenormal`, `texture` without coordinates).
fn read_by(job: &ShadeJob<'_>) -> impl Fn(&str) -> bool {
    let mut names: Vec<&'static str> = vec!["N", "s", "t"];
    let shaders = [Some(&job.shaders.surface), job.shaders.displacement.as_ref(), job.shaders.atmosphere.as_ref()];
    for inst in shaders.into_iter().flatten().chain(job.lights) {
        names.extend(inst.shader.globals.iter().map(|g| g.0));
    }
    if !job.lights.is_empty() {
        names.push("P");
    }
    if names.contains(&"Oi") {
        names.push("Os");
    }
    if names.contains(&"Ps") {
        names.push("P");
    }
    move |name| names.contains(&name)
}

/// The shading globals of a grid, of the varying ones only those `wanted`.
fn globals_for(grid: &Grid, flip: bool, wanted: &dyn Fn(&str) -> bool) -> Globals {
    let n = grid.len();
    let mut g = Globals {
        nu: grid.nu,
        nv: grid.nv,
        connected: grid.point_radius.is_none(),
        seed: grid_seed(grid),
        ..Default::default()
    };
    if wanted("I") {
        g.set_var("I", planes(&grid.p));
    }
    let vectors = [("P", &grid.p), ("N", &grid.n), ("Ng", &grid.ng), ("dPdu", &grid.dpdu), ("dPdv", &grid.dpdv), ("Cs", &grid.cs), ("Os", &grid.os)];
    for (name, v) in vectors {
        if wanted(name) {
            g.set_var(name, planes(v));
        }
    }
    for (name, v) in [("s", &grid.s), ("t", &grid.t), ("u", &grid.u), ("v", &grid.v)] {
        if wanted(name) {
            g.set_var(name, v.clone());
        }
    }
    g.set_uniform("du", vec![grid.du]);
    g.set_uniform("dv", vec![grid.dv]);
    g.set_uniform("E", vec![0.0; 3]);
    g.set_uniform("ncomps", vec![3.0]);
    g.set_uniform("time", vec![0.0]);
    g.set_uniform("__flipnormal", vec![f32::from(u8::from(flip))]);
    for u in &grid.user {
        if u.uniform {
            g.prim_vars.push((u.name.to_string(), u.data.clone(), false));
        } else if u.data.len() == u.size * n {
            g.prim_vars.push((u.name.to_string(), u.data.clone(), true));
        }
    }
    g
}

/// The instance's shader specialised for the grid's varying primitive
/// variables that match its parameters.
fn specialise<'i>(inst: &'i Instance, lib_shader: Option<&sl::Shader>, g: &Globals) -> Cow<'i, Instance> {
    let varying: Vec<String> = g
        .prim_vars
        .iter()
        .filter(|(name, _, v)| *v && inst.shader.params.iter().any(|p| &p.name == name && !p.varying))
        .map(|(n, _, _)| n.clone())
        .collect();
    // Most grids bind no varying variable to a parameter: no copy then.
    match (varying.is_empty(), lib_shader) {
        (false, Some(s)) => match s.variant(&varying) {
            Ok(c) => {
                let mut i = inst.clone();
                i.shader = c;
                Cow::Owned(i)
            }
            Err(_) => Cow::Borrowed(inst),
        },
        _ => Cow::Borrowed(inst),
    }
}

/// Everything [`shade_grid`] needs besides the grid.
pub struct ShadeJob<'a> {
    /// The shaders.
    pub shaders: &'a Shaders,
    /// The lights that are on.
    pub lights: &'a [Light],
    /// The primitive's attributes.
    pub attrs: &'a Attributes,
    /// Object to camera space.
    pub camera_from_object: Mat4,
    /// Frame-wide spaces.
    pub frame: &'a FrameSpaces,
    /// Whether normals computed from derivatives must be flipped.
    pub flip: bool,
    /// The source shaders, for variants with varying parameters.
    pub sources: &'a ShaderSources,
}

/// The compiled-from shaders of a [`Shaders`] set (for specialisation).
#[derive(Clone, Debug, Default)]
pub struct ShaderSources {
    /// Surface.
    pub surface: Option<Arc<sl::Shader>>,
    /// Displacement.
    pub displacement: Option<Arc<sl::Shader>>,
}

/// Shades every vertex of a camera-space grid: displacement (which may
/// move `P` and change `N` in the grid), surface, atmosphere.
pub fn shade_grid(grid: &mut Grid, job: &ShadeJob<'_>) -> Shaded {
    let n = grid.len();
    // A fault in the VM (a bug, never an RSL error: those are caught when
    // compiling) must not take the render down: the grid is shaded by the
    // fallback instead and the fault reported once.
    // (Displacement writes the grid only after its run returns.)
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| shade_grid_inner(grid, job))) {
        Ok(s) => s,
        Err(_) => {
            let services = PrimServices { frame: job.frame, camera_from_object: job.camera_from_object, attrs: job.attrs };
            {
                let mut faults = job.frame.faults.lock().unwrap_or_else(|e| e.into_inner());
                let name = &job.shaders.surface.shader.name;
                if !faults.iter().any(|f| f == name) {
                    faults.push(name.clone());
                }
            }
            let fb = Shaders::fallback();
            let g = globals(grid, job.flip);
            let env = Env { services: &services, lights: &[], peers: &[] };
            let out = sl::run(&fb.surface, &g, &env);
            let ci = out.global(&fb.surface.shader, "Ci").unwrap_or_else(|| vec![0.0; 3 * n]);
            Shaded { ci: from_planes(ci, n), oi: grid.os.clone() }
        }
    }
}

fn shade_grid_inner(grid: &mut Grid, job: &ShadeJob<'_>) -> Shaded {
    let n = grid.len();
    let services = PrimServices { frame: job.frame, camera_from_object: job.camera_from_object, attrs: job.attrs };
    let mut g = globals_for(grid, job.flip, &read_by(job));
    let mut disp_run = None;
    if let Some(d) = &job.shaders.displacement {
        let inst = specialise(d, job.sources.displacement.as_deref(), &g);
        let env = Env { services: &services, lights: &[], peers: &[] };
        let out = sl::run(&inst, &g, &env);
        if let Some(p) = out.global(&inst.shader, "P") {
            grid.p = from_planes(p.clone(), n);
            g.set_var("P", p);
        }
        if let Some(nn) = out.global(&inst.shader, "N") {
            grid.n = from_planes(nn.clone(), n);
            g.set_var("N", nn);
        }
        disp_run = Some((inst, out));
    }
    let inst = specialise(&job.shaders.surface, job.sources.surface.as_deref(), &g);
    // The displacement's parameters are readable with displacement().
    let peers: Vec<(sl::ShaderKind, &sl::Compiled, &sl::Frame)> = disp_run
        .as_ref()
        .map(|(i, o)| (sl::ShaderKind::Displacement, &*i.shader, &o.frame))
        .into_iter()
        .collect();
    let env = Env { services: &services, lights: job.lights, peers: &peers };
    let out = sl::run(&inst, &g, &env);
    let ci = out.global(&inst.shader, "Ci").unwrap_or_else(|| vec![0.0; 3 * n]);
    let oi = out.global(&inst.shader, "Oi").unwrap_or_else(|| planes(&grid.os));
    let (ci, oi) = match &job.shaders.atmosphere {
        Some(a) => {
            g.set_var("Ci", ci.clone());
            g.set_var("Oi", oi.clone());
            let mut peers = peers.clone();
            peers.push((sl::ShaderKind::Surface, &*inst.shader, &out.frame));
            let env = Env { services: &services, lights: job.lights, peers: &peers };
            let aout = sl::run(a, &g, &env);
            (aout.global(&a.shader, "Ci").unwrap_or(ci), aout.global(&a.shader, "Oi").unwrap_or(oi))
        }
        None => (ci, oi),
    };
    Shaded { ci: from_planes(ci, n), oi: from_planes(oi, n) }
}

/// Runs an imager shader over the finished pixels: `P` is the raster
/// position of the pixel centre, `Ci` the premultiplied color, `Oi` and
/// `alpha` the coverage; the shader's `Ci` and `Oi` replace them.
pub fn run_imager(inst: &Instance, fb: &mut crate::hider::Framebuffer, frame: &FrameSpaces) {
    let (w, h) = (fb.width, fb.height);
    let n = w * h;
    if n == 0 {
        return;
    }
    let mut g = Globals { nu: w, nv: h, connected: true, seed: 0, ..Default::default() };
    let mut p = vec![0.0; 3 * n];
    let mut ci = vec![0.0; 3 * n];
    let mut oi = vec![0.0; 3 * n];
    let mut alpha = vec![0.0; n];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            p[i] = (fb.origin.0 + x) as f32 + 0.5;
            p[n + i] = (fb.origin.1 + y) as f32 + 0.5;
            for c in 0..3 {
                ci[c * n + i] = fb.rgba[i * 4 + c];
                oi[c * n + i] = fb.rgba[i * 4 + 3];
            }
            alpha[i] = fb.rgba[i * 4 + 3];
        }
    }
    g.set_var("P", p);
    g.set_var("Ci", ci);
    g.set_var("Oi", oi);
    g.set_var("alpha", alpha);
    g.set_uniform("du", vec![1.0]);
    g.set_uniform("dv", vec![1.0]);
    g.set_uniform("ncomps", vec![3.0]);
    let attrs = Attributes::default();
    let services = PrimServices { frame, camera_from_object: Mat4::IDENTITY, attrs: &attrs };
    let env = Env { services: &services, lights: &[], peers: &[] };
    let out = sl::run(inst, &g, &env);
    let ci = out.global(&inst.shader, "Ci");
    let oi = out.global(&inst.shader, "Oi");
    for i in 0..n {
        if let Some(c) = &ci {
            for k in 0..3 {
                fb.rgba[i * 4 + k] = c[k * n + i];
            }
        }
        if let Some(o) = &oi {
            fb.rgba[i * 4 + 3] = (o[i] + o[n + i] + o[2 * n + i]) / 3.0;
        }
    }
}
