//! The RI state machine: turns a stream of requests into frames.
//!
//! It keeps the option and attribute state with their stacks, named
//! coordinate systems, lights, object definitions and inline archives, and
//! builds each primitive's shapes as it arrives. At `WorldEnd` the frame is
//! rendered by the hider. Errors follow the RI error handler: by default
//! each is reported (with its RIB location) and the request is skipped,
//! and the rest of the frame still renders.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use rib::{Handle, Loc, Located, ParamList, Request};

use crate::attributes::{Attributes, ShaderRef};
use crate::camera::{Camera, Projection};
use crate::filter::PixelFilter;
use crate::hider::{self, Delayed, Expansion, Framebuffer, HiderSettings, PrimInstance, Stats};
use crate::math::Bound3;
use crate::math::{mat4_from_rib, Mat4, Vec3};
use crate::options::{DisplaySpec, Options, QuantizeSpec};
use crate::prim::{self, BuildContext, Piece, Shape};
use crate::program::Programs;
use crate::shading::{bind, FrameSpaces, Light, ShaderLibrary, ShaderSources, Shaders};

/// How errors are handled (`ErrorHandler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorMode {
    /// Report and go on (the default).
    Print,
    /// Go on silently.
    Ignore,
    /// Report and stop.
    Abort,
}

/// An error met while interpreting requests.
#[derive(Clone, Debug, PartialEq)]
pub struct RiError {
    /// Where the request came from, if from a RIB stream.
    pub loc: Option<Loc>,
    /// The request.
    pub request: &'static str,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for RiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.loc {
            Some(l) => write!(f, "{l}: error: {}: {}", self.request, self.message),
            None => write!(f, "error: {}: {}", self.request, self.message),
        }
    }
}

/// A rendered frame, ready for the display drivers.
pub struct Frame {
    /// The frame number given to FrameBegin (0 if none).
    pub number: i32,
    /// The pixels of the crop window.
    pub image: Framebuffer,
    /// Full image resolution.
    pub resolution: (u32, u32),
    /// The options in force (displays, exposure, quantize ...).
    pub options: Options,
    /// Counters.
    pub stats: Stats,
    /// Seconds spent rendering.
    pub seconds: f64,
}

/// What the caller wants done with frames and errors.
pub trait FrameSink: Sync {
    /// A frame has been rendered.
    fn frame(&mut self, frame: Frame);
    /// An error was met (already filtered by the error handler mode).
    fn error(&mut self, error: &RiError);
    /// Bucket progress of the frame being rendered.
    fn progress(&self, _done: usize, _total: usize) {}
}

/// Settings from the command line or the caller, not from RIB.
#[derive(Clone, Debug, Default)]
pub struct RenderConfig {
    /// Threads (0: all cores).
    pub threads: usize,
    /// Override of CropWindow.
    pub crop: Option<[f32; 4]>,
    /// Override of the Format resolution.
    pub resolution: Option<(u32, u32)>,
    /// Whether Procedural "RunProgram" / "DynamicLoad" may run.
    pub allow_procedurals: bool,
    /// Set (from another thread) to interrupt: the frame being rendered
    /// stops, is not displayed, and the stream is not read further.
    pub cancel: Option<Arc<AtomicBool>>,
}

#[derive(Clone)]
struct GraphicsState {
    attrs: Attributes,
    /// Current (object) space to world space inside the world block; to
    /// camera space before it.
    ctm: Mat4,
    ubasis: Mat4,
    ustep: usize,
    vbasis: Mat4,
    vstep: usize,
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Block {
    Frame,
    World,
    Attribute,
    Transform,
    Solid,
    Object,
    Motion,
}

struct ObjectPrim {
    shape: Arc<Shape>,
    /// Prim space to the object's definition space.
    object_from_prim: Mat4,
    /// If the definition changed attributes: the state at ObjectBegin and
    /// at the primitive. The attributes it changed stay with the object;
    /// all others come from where it is instanced.
    attrs: Option<Arc<(Attributes, Attributes)>>,
}

/// The attributes of an object instance: those the definition changed
/// (from `start` to `now`) over the instance's own `base`.
fn overlay(base: &Attributes, start: &Attributes, now: &Attributes) -> Attributes {
    let mut a = base.clone();
    macro_rules! take {
        ($($f:ident),*) => {$(
            if now.$f != start.$f {
                a.$f = now.$f.clone();
            }
        )*};
    }
    take!(color, opacity, st, surface, displacement, atmosphere, lights, sides, inside, shading_rate, smooth, matte, name,
          displacement_bound, user);
    a
}

/// The bound shaders of each combination of shader requests in the frame:
/// by a key made of the requests (their names, parameters and spaces),
/// and the last combination by identity (the same `Arc`s, held here so
/// that they stay the same).
type BoundShaders = (Arc<Shaders>, Arc<ShaderSources>);

#[derive(Clone, Default)]
struct SurfaceCache {
    by_key: HashMap<String, BoundShaders>,
    last: Option<([Option<Arc<ShaderRef>>; 3], BoundShaders)>,
}

/// The RenderMan Interface state machine.
pub struct Renderer<'s> {
    sink: &'s mut dyn FrameSink,
    config: RenderConfig,
    options: Options,
    saved_options: Vec<Options>,
    gs: GraphicsState,
    stack: Vec<(Block, Option<GraphicsState>)>,
    in_world: bool,
    frame: i32,
    ncolor: usize,
    coordsys: HashMap<String, Mat4>,
    lights: Vec<Light>,
    light_handles: HashMap<Handle, usize>,
    next_light: i32,
    prims: Vec<PrimInstance>,
    objects: HashMap<Handle, Arc<Vec<ObjectPrim>>>,
    defining: Option<(Handle, Mat4, Vec<ObjectPrim>)>,
    archives: HashMap<String, Arc<Vec<Located<Request>>>>,
    recording: Option<(String, usize, Vec<Located<Request>>)>,
    mode: ErrorMode,
    aborted: bool,
    archive_depth: usize,
    /// Directory of the file being read, for relative archive names.
    base_dir: Vec<PathBuf>,
    surface_cache: SurfaceCache,
    shader_lib: Arc<ShaderLibrary>,
    textures: Arc<crate::texture::TextureCache>,
    errors: usize,
    /// Requests seen in the open motion block.
    motion: Option<usize>,
    /// Names declared by the streams read so far.
    decls: rib::Declarations,
    /// The attributes at the ObjectBegin being defined.
    defining_attrs: Attributes,
    /// The frame's delayed archives (or, in an expansion, those nested in
    /// it).
    delayed: Vec<Arc<Delayed>>,
    /// Where this renderer's delayed archives sit in the tree of delayed
    /// archives (empty for the frame's own), to order their errors.
    delayed_path: Vec<u32>,
    /// Errors met while expanding delayed archives, reported after the
    /// buckets.
    delayed_reports: Arc<Mutex<Vec<DelayedReport>>>,
    /// Whether this renderer reads a delayed archive's expansion.
    expanding: bool,
    /// The frame's RunProgram helpers (shared with the expansions).
    programs: Arc<Programs>,
}

/// The errors of one delayed archive's expansion.
struct DelayedReport {
    path: Vec<u32>,
    /// Those that passed the error handler.
    errors: Vec<RiError>,
    /// All of them.
    count: usize,
    aborted: bool,
}

/// What a delayed procedural reads when a bucket first needs it.
enum DelayedSource {
    /// `DelayedReadArchive`: an archive file.
    Archive(String),
    /// `RunProgram`: the RIB a helper program writes for `data`.
    Program { command: String, data: String, detail: f32 },
    /// `DynamicLoad` (or a plugin's own `RiProcedural`): what the plugin's
    /// subdivide function makes.
    Plugin { proc: Arc<crate::dso::DsoProc>, detail: f32 },
}

/// The state at a delayed `Procedural` call: what its RIB is read with
/// when a bucket first needs it.
struct DelayedSnapshot {
    source: DelayedSource,
    loc: Option<Loc>,
    path: Vec<u32>,
    config: RenderConfig,
    options: Options,
    gs: GraphicsState,
    ncolor: usize,
    coordsys: HashMap<String, Mat4>,
    lights: Vec<Light>,
    light_handles: HashMap<Handle, usize>,
    next_light: i32,
    objects: HashMap<Handle, Arc<Vec<ObjectPrim>>>,
    archives: HashMap<String, Arc<Vec<Located<Request>>>>,
    mode: ErrorMode,
    archive_depth: usize,
    base_dir: Vec<PathBuf>,
    surface_cache: SurfaceCache,
    shader_lib: Arc<ShaderLibrary>,
    textures: Arc<crate::texture::TextureCache>,
    decls: rib::Declarations,
    reports: Arc<Mutex<Vec<DelayedReport>>>,
    programs: Arc<Programs>,
}

/// Collects the errors of an expansion.
struct ErrorList(Vec<RiError>);

impl FrameSink for ErrorList {
    fn frame(&mut self, _frame: Frame) {}
    fn error(&mut self, error: &RiError) {
        self.0.push(error.clone());
    }
}

impl DelayedSnapshot {
    /// Reads the archive in the state of the call; its primitives (and
    /// nested delayed archives) are the expansion. Deterministic.
    fn expand(&self) -> Expansion {
        let mut sink = ErrorList(Vec::new());
        let mut r = Renderer::new(&mut sink, self.config.clone());
        r.options = self.options.clone();
        r.gs = self.gs.clone();
        r.ncolor = self.ncolor;
        r.coordsys = self.coordsys.clone();
        r.lights = self.lights.clone();
        r.light_handles = self.light_handles.clone();
        r.next_light = self.next_light;
        r.objects = self.objects.clone();
        r.archives = self.archives.clone();
        r.mode = self.mode;
        r.archive_depth = self.archive_depth;
        r.base_dir = self.base_dir.clone();
        r.surface_cache = self.surface_cache.clone();
        r.shader_lib = self.shader_lib.clone();
        r.textures = self.textures.clone();
        r.decls = self.decls.clone();
        r.in_world = true;
        r.stack.push((Block::World, None));
        r.delayed_path = self.path.clone();
        r.delayed_reports = self.reports.clone();
        r.expanding = true;
        r.programs = self.programs.clone();
        match &self.source {
            DelayedSource::Archive(file) => r.read_archive(file, self.loc.as_ref(), "Procedural"),
            DelayedSource::Program { command, data, detail } => {
                r.run_program(command, data, *detail, self.loc.as_ref());
            }
            DelayedSource::Plugin { proc, detail } => r.run_plugin(proc, *detail, self.loc.as_ref()),
        }
        let exp = Expansion { prims: std::mem::take(&mut r.prims), delayed: std::mem::take(&mut r.delayed) };
        let (count, aborted) = (r.errors, r.aborted);
        drop(r);
        if count > 0 || aborted {
            let report = DelayedReport { path: self.path.clone(), errors: sink.0, count, aborted };
            self.reports.lock().unwrap_or_else(|e| e.into_inner()).push(report);
        }
        exp
    }
}

const MAX_ARCHIVE_DEPTH: usize = 64;

impl GraphicsState {
    fn new() -> Self {
        let bezier = prim::patch::basis_from_spec(&rib::BasisSpec::Named("bezier".to_string())).unwrap_or(Mat4::IDENTITY);
        GraphicsState { attrs: Attributes::default(), ctm: Mat4::IDENTITY, ubasis: bezier, ustep: 3, vbasis: bezier, vstep: 3 }
    }
}

fn path_list(params: &ParamList, name: &str, old: &[String]) -> Option<Vec<String>> {
    let s = params.get(name)?.value.as_strs()?.first()?.clone();
    let mut out = Vec::new();
    for part in s.split(':') {
        match part {
            "&" => out.extend(old.iter().cloned()),
            "@" => out.push(".".to_string()),
            "" => {}
            p => out.push(p.to_string()),
        }
    }
    Some(out)
}

impl<'s> Renderer<'s> {
    /// A renderer that hands frames and errors to `sink`.
    pub fn new(sink: &'s mut dyn FrameSink, config: RenderConfig) -> Self {
        let programs = Arc::new(Programs::new(config.cancel.clone()));
        Renderer {
            sink,
            config,
            options: Options::default(),
            saved_options: Vec::new(),
            gs: GraphicsState::new(),
            stack: Vec::new(),
            in_world: false,
            frame: 0,
            ncolor: 3,
            coordsys: HashMap::new(),
            lights: Vec::new(),
            light_handles: HashMap::new(),
            next_light: 0,
            prims: Vec::new(),
            objects: HashMap::new(),
            defining: None,
            archives: HashMap::new(),
            recording: None,
            mode: ErrorMode::Print,
            aborted: false,
            archive_depth: 0,
            base_dir: Vec::new(),
            surface_cache: SurfaceCache::default(),
            shader_lib: Arc::new(ShaderLibrary::default()),
            textures: Arc::default(),
            errors: 0,
            motion: None,
            decls: rib::Declarations::new(),
            defining_attrs: Attributes::default(),
            delayed: Vec::new(),
            delayed_path: Vec::new(),
            delayed_reports: Arc::new(Mutex::new(Vec::new())),
            expanding: false,
            programs,
        }
    }

    /// Number of errors reported so far.
    pub fn error_count(&self) -> usize {
        self.errors
    }

    /// Whether an error under `ErrorHandler "abort"` stopped the stream.
    pub fn aborted(&self) -> bool {
        self.aborted
    }

    /// Reports an error per the error handler.
    pub fn error(&mut self, loc: Option<&Loc>, request: &'static str, message: impl Into<String>) {
        self.errors += 1;
        let e = RiError { loc: loc.cloned(), request, message: message.into() };
        match self.mode {
            ErrorMode::Ignore => {}
            ErrorMode::Print => self.sink.error(&e),
            ErrorMode::Abort => {
                self.sink.error(&e);
                self.aborted = true;
            }
        }
    }

    /// Reads a RIB file and interprets it.
    pub fn read_file(&mut self, path: &Path) -> std::io::Result<()> {
        let mut parser = rib::open(path)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        self.base_dir.push(dir);
        self.read_parser(&mut parser);
        self.base_dir.pop();
        Ok(())
    }

    /// Interprets a parser's stream. `Declare` is global in RenderMan, so
    /// the parser starts with the names declared so far (by the files that
    /// read this one) and hands back what it declares, also after each
    /// archive it reads.
    fn read_parser<R: std::io::Read>(&mut self, parser: &mut rib::Parser<R>) {
        parser.context_mut().set_declarations(self.decls.clone());
        while let Some(item) = parser.next() {
            if self.aborted || self.config.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
                break;
            }
            match item {
                Ok(r) => {
                    let reads_archive = matches!(r.value, Request::ReadArchive { .. } | Request::Procedural { .. });
                    self.request(&r.value, Some(&r.loc));
                    if matches!(r.value, Request::Declare { .. }) {
                        self.decls = parser.context().decls.clone();
                    } else if reads_archive {
                        parser.context_mut().set_declarations(self.decls.clone());
                    }
                }
                Err(e) => {
                    let req = e.request.unwrap_or("RIB");
                    self.error(Some(&e.loc), req, e.kind.to_string());
                }
            }
        }
    }

    /// Interprets a RIB stream held in memory (gzip detected); `name`
    /// names it in error messages.
    pub fn read_bytes(&mut self, data: &[u8], name: &str) -> std::io::Result<()> {
        let mut parser = rib::Parser::from_reader(data, name)?;
        self.read_parser(&mut parser);
        Ok(())
    }


    fn push(&mut self, b: Block, save: bool) {
        self.stack.push((b, if save { Some(self.gs.clone()) } else { None }));
    }

    fn pop(&mut self, b: Block, loc: Option<&Loc>, name: &'static str) -> bool {
        match self.stack.last() {
            Some((top, _)) if *top == b => {
                if let Some((_, Some(gs))) = self.stack.pop() {
                    self.gs = gs;
                }
                true
            }
            Some((top, _)) => {
                let top = *top;
                self.error(loc, name, format!("does not match the open {top:?} block"));
                false
            }
            None => {
                self.error(loc, name, "no block is open");
                false
            }
        }
    }

    /// The current object-to-camera transform.
    fn camera_from_object(&self) -> Mat4 {
        if self.in_world {
            self.options.camera_from_world * self.gs.ctm
        } else {
            self.gs.ctm
        }
    }

    fn set_camera_from_object(&mut self, m: Mat4) {
        self.gs.ctm = if self.in_world { self.options.camera_from_world.inverse() * m } else { m };
    }

    fn named_space(&self, name: &str) -> Option<Mat4> {
        match name {
            "camera" => Some(Mat4::IDENTITY),
            "world" => Some(self.options.camera_from_world),
            "object" | "current" => Some(self.camera_from_object()),
            "shader" => Some(self.gs.attrs.surface.as_ref().map(|s| s.camera_from_shader).unwrap_or(self.camera_from_object())),
            "screen" | "NDC" | "raster" => {
                let cam = Self::frame_camera(&self.frame_options());
                cam.spaces().into_iter().find(|(n, _)| *n == name).map(|(_, m)| m)
            }
            _ => self.coordsys.get(name).copied(),
        }
    }

    fn shader_ref(&self, name: &str, params: &ParamList) -> Arc<ShaderRef> {
        Arc::new(ShaderRef { name: Arc::from(name), params: Arc::new(params.clone()), camera_from_shader: self.camera_from_object() })
    }

    /// Interprets one request.
    pub fn request(&mut self, req: &Request, loc: Option<&Loc>) {
        if self.aborted {
            return;
        }
        // Inside ArchiveBegin/End requests are recorded, not run.
        if let Some((_, depth, recorded)) = self.recording.as_mut() {
            match req {
                Request::ArchiveEnd {} if *depth == 0 => {
                    if let Some((name, _, reqs)) = self.recording.take() {
                        self.archives.insert(name, Arc::new(reqs));
                    }
                    return;
                }
                Request::ArchiveEnd {} => *depth -= 1,
                Request::ArchiveBegin { .. } => *depth += 1,
                _ => {}
            }
            let loc = loc.cloned().unwrap_or_else(|| Loc::synthetic("<ri>"));
            recorded.push(Located { loc, value: req.clone() });
            return;
        }
        let name = req.name();
        // Motion blur is not rendered: of the requests of a motion block
        // (one per time sample) the first, at shutter open, stands.
        if let Some(k) = self.motion.as_mut() {
            if !matches!(req, Request::MotionEnd {}) {
                *k += 1;
                if *k > 1 {
                    return;
                }
            }
        }
        if self.expanding
            && matches!(req, Request::FrameBegin { .. } | Request::FrameEnd {} | Request::WorldBegin {} | Request::WorldEnd {})
        {
            self.error(loc, name, "not allowed inside a delayed archive; ignored");
            return;
        }
        match req {
            Request::Version { .. } | Request::ArchiveRecord { .. } | Request::Declare { .. } => {}
            Request::ErrorHandler { handler } => {
                self.mode = match handler.as_str() {
                    "ignore" => ErrorMode::Ignore,
                    "abort" => ErrorMode::Abort,
                    "print" => ErrorMode::Print,
                    other => {
                        self.error(loc, name, format!("unknown handler \"{other}\" (print, ignore, abort)"));
                        self.mode
                    }
                }
            }
            Request::ColorSamples { nrgb, .. } => {
                let n = nrgb.len() / 3;
                if n > 0 {
                    self.ncolor = n;
                }
            }
            Request::FrameBegin { frame } => {
                self.frame = *frame;
                self.saved_options.push(self.options.clone());
                self.push(Block::Frame, true);
            }
            Request::FrameEnd {} => {
                if self.pop(Block::Frame, loc, name) {
                    if let Some(o) = self.saved_options.pop() {
                        self.options = o;
                    }
                }
            }
            Request::WorldBegin {} => {
                if self.in_world {
                    self.error(loc, name, "already inside WorldBegin/WorldEnd");
                    return;
                }
                self.options.camera_from_world = self.gs.ctm;
                self.coordsys.insert("camera".into(), Mat4::IDENTITY);
                self.coordsys.insert("world".into(), self.options.camera_from_world);
                self.in_world = true;
                self.push(Block::World, true);
                self.gs.ctm = Mat4::IDENTITY;
            }
            Request::WorldEnd {} => {
                if !self.in_world {
                    self.error(loc, name, "no WorldBegin is open");
                    return;
                }
                // Close blocks the stream left open inside the world.
                while let Some((b, _)) = self.stack.last() {
                    if *b == Block::World {
                        break;
                    }
                    let b = *b;
                    self.error(loc, name, format!("{b:?} block left open; closed here"));
                    if let Some((_, Some(gs))) = self.stack.pop() {
                        self.gs = gs;
                    }
                }
                self.pop(Block::World, loc, name);
                self.in_world = false;
                self.render_frame(loc);
            }
            Request::AttributeBegin {} => self.push(Block::Attribute, true),
            Request::AttributeEnd {} => {
                self.pop(Block::Attribute, loc, name);
            }
            Request::TransformBegin {} => {
                self.stack.push((Block::Transform, Some(self.gs.clone())));
            }
            Request::TransformEnd {} => {
                // Only the transform is restored.
                match self.stack.last() {
                    Some((Block::Transform, _)) => {
                        if let Some((_, Some(gs))) = self.stack.pop() {
                            self.gs.ctm = gs.ctm;
                        }
                    }
                    _ => {
                        self.pop(Block::Transform, loc, name);
                    }
                }
            }
            Request::SolidBegin { .. } => self.push(Block::Solid, true),
            Request::SolidEnd {} => {
                self.pop(Block::Solid, loc, name);
            }
            Request::MotionBegin { .. } => {
                self.push(Block::Motion, false);
                self.motion = Some(0);
            }
            Request::MotionEnd {} => {
                self.pop(Block::Motion, loc, name);
                self.motion = None;
            }
            // --- options
            Request::Format { xresolution, yresolution, pixelaspectratio } => {
                if *xresolution <= 0 || *yresolution <= 0 {
                    self.error(loc, name, format!("resolution {xresolution}x{yresolution} must be positive"));
                    return;
                }
                self.options.xres = *xresolution as u32;
                self.options.yres = *yresolution as u32;
                self.options.pixel_aspect = if *pixelaspectratio > 0.0 { *pixelaspectratio } else { 1.0 };
            }
            Request::FrameAspectRatio { frameaspectratio } => self.options.frame_aspect = Some(*frameaspectratio),
            Request::ScreenWindow { left, right, bottom, top } => {
                self.options.screen_window = Some([*left, *right, *bottom, *top])
            }
            Request::CropWindow { xmin, xmax, ymin, ymax } => self.options.crop = [*xmin, *xmax, *ymin, *ymax],
            Request::Projection { name: pname, params } => {
                self.options.projection = match pname.as_str() {
                    "perspective" => {
                        let fov = params.get("fov").and_then(|p| p.value.as_floats()).and_then(|v| v.first().copied()).unwrap_or(90.0);
                        Projection::Perspective { fov }
                    }
                    "orthographic" | "" => Projection::Orthographic,
                    other => {
                        self.error(loc, name, format!("unknown projection \"{other}\" (perspective, orthographic)"));
                        return;
                    }
                };
                // The projection request also makes the current space
                // "camera" (RISpec 3.2, 4.1.1): the CTM restarts.
                self.gs.ctm = Mat4::IDENTITY;
            }
            Request::Clipping { near, far } => self.options.clipping = (*near, *far),
            Request::PixelSamples { xsamples, ysamples } => {
                self.options.pixel_samples = (xsamples.max(1.0), ysamples.max(1.0))
            }
            Request::PixelFilter { filter, xwidth, ywidth } => {
                if let Err(e) = PixelFilter::from_name(filter, *xwidth, *ywidth) {
                    self.error(loc, name, e);
                    return;
                }
                self.options.filter = (filter.clone(), *xwidth, *ywidth);
            }
            Request::Exposure { gain, gamma } => self.options.exposure = (*gain, *gamma),
            Request::Quantize { channel, one, min, max, ditheramplitude } => {
                let q = QuantizeSpec { one: *one, min: *min, max: *max, dither: *ditheramplitude };
                match channel.as_str() {
                    "rgba" | "rgb" => self.options.quantize_color = q,
                    "z" => self.options.quantize_z = q,
                    other => self.error(loc, name, format!("unknown channel \"{other}\" (rgba, z)")),
                }
            }
            Request::Display { name: dname, display_type, mode, params } => {
                let spec = DisplaySpec {
                    name: dname.trim_start_matches('+').to_string(),
                    kind: display_type.clone(),
                    mode: mode.clone(),
                    params: Arc::new(params.clone()),
                };
                if !dname.starts_with('+') {
                    self.options.displays.clear();
                }
                self.options.displays.push(spec);
            }
            Request::Option { name: oname, params } => self.option(oname, params),
            Request::Hider { .. } | Request::PixelVariance { .. } | Request::RelativeDetail { .. }
            | Request::Shutter { .. } | Request::DepthOfField { .. } | Request::DisplayChannel { .. }
            | Request::Camera { .. } | Request::ClippingPlane { .. } => {}
            Request::Imager { name: iname, params } => {
                self.options.imager = if iname == "null" || iname.is_empty() {
                    None
                } else {
                    Some(ShaderRef { name: Arc::from(iname.as_str()), params: Arc::new(params.clone()), camera_from_shader: Mat4::IDENTITY })
                };
            }
            // --- attributes
            Request::Color { color } => self.gs.attrs.color = color3(&color.0),
            Request::Opacity { opacity } => self.gs.attrs.opacity = color3(&opacity.0),
            Request::TextureCoordinates { st } => self.gs.attrs.st = *st,
            Request::Surface { name: sname, params } => self.gs.attrs.surface = Some(self.shader_ref(sname, params)),
            Request::Displacement { name: sname, params } => {
                self.gs.attrs.displacement = Some(self.shader_ref(sname, params))
            }
            Request::Atmosphere { name: sname, params } => self.gs.attrs.atmosphere = Some(self.shader_ref(sname, params)),
            Request::Interior { .. } | Request::Exterior { .. } | Request::Shader { .. } => {}
            Request::LightSource { name: lname, handle, params } | Request::AreaLightSource { name: lname, handle, params } => {
                let r = self.shader_ref(lname, params);
                match bind(&self.shader_lib, &self.shader_dirs(), &r) {
                    Ok((l, unknown)) if l.shader.kind == sl::ShaderKind::Light => {
                        for u in unknown {
                            self.error(loc, name, format!("light shader \"{lname}\" has no parameter \"{u}\""));
                        }
                        let id = self.lights.len();
                        self.lights.push(l);
                        self.light_handles.insert(handle.clone(), id);
                        self.next_light += 1;
                        self.gs.attrs.lights.push(id);
                    }
                    Ok((l, _)) => self.error(loc, name, format!("\"{lname}\" is a {} shader, not a light", l.shader.kind.name())),
                    Err(e) => self.error(loc, name, e),
                }
            }
            Request::Illuminate { light, onoff } => match self.light_handles.get(light).copied() {
                Some(id) => {
                    self.gs.attrs.lights.retain(|&l| l != id);
                    if *onoff {
                        self.gs.attrs.lights.push(id);
                    }
                }
                None => self.error(loc, name, format!("no light with handle {light:?}")),
            },
            Request::ShadingRate { size } => self.gs.attrs.shading_rate = size.max(1e-3),
            Request::ShadingInterpolation { interpolation } => self.gs.attrs.smooth = interpolation == "smooth",
            Request::Matte { onoff } => self.gs.attrs.matte = *onoff,
            Request::Sides { nsides } => self.gs.attrs.sides = if *nsides == 1 { 1 } else { 2 },
            Request::Orientation { orientation } => {
                let det_neg = flips_handedness(&self.camera_from_object());
                self.gs.attrs.inside = match orientation.as_str() {
                    "outside" => false,
                    "inside" => true,
                    // Handedness: "lh" is outside in a left-handed space.
                    "lh" => det_neg,
                    "rh" => !det_neg,
                    other => {
                        self.error(loc, name, format!("unknown orientation \"{other}\" (outside, inside, lh, rh)"));
                        self.gs.attrs.inside
                    }
                }
            }
            Request::ReverseOrientation {} => self.gs.attrs.inside = !self.gs.attrs.inside,
            Request::Attribute { name: aname, params } => self.attribute(aname, params, loc),
            Request::Bound { .. } | Request::Detail { .. } | Request::DetailRange { .. } | Request::GeometricApproximation { .. } => {}
            Request::Basis { ubasis, ustep, vbasis, vstep } => {
                match (prim::patch::basis_from_spec(ubasis), prim::patch::basis_from_spec(vbasis)) {
                    (Ok(u), Ok(v)) => {
                        self.gs.ubasis = u;
                        self.gs.vbasis = v;
                        self.gs.ustep = (*ustep).max(1) as usize;
                        self.gs.vstep = (*vstep).max(1) as usize;
                    }
                    (Err(e), _) | (_, Err(e)) => self.error(loc, name, e.to_string()),
                }
            }
            // --- transforms
            Request::Identity {} => self.gs.ctm = Mat4::IDENTITY,
            Request::Transform { transform } => self.gs.ctm = mat4_from_rib(transform),
            Request::ConcatTransform { transform } => self.gs.ctm *= mat4_from_rib(transform),
            Request::Perspective { fov } => {
                // Concatenates a perspective matrix (RISpec 3.2, 4.3).
                let t = (fov.to_radians() * 0.5).tan();
                let m = Mat4::from_cols_array(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, t, t, 0.0, 0.0, -t, 0.0]);
                self.gs.ctm *= m;
            }
            Request::Translate { dx, dy, dz } => self.gs.ctm *= Mat4::from_translation(Vec3::new(*dx, *dy, *dz)),
            Request::Rotate { angle, dx, dy, dz } => {
                if let Some(axis) = Vec3::new(*dx, *dy, *dz).try_normalize() {
                    self.gs.ctm *= Mat4::from_axis_angle(axis, angle.to_radians());
                } else {
                    self.error(loc, name, "the rotation axis is zero");
                }
            }
            Request::Scale { sx, sy, sz } => self.gs.ctm *= Mat4::from_scale(Vec3::new(*sx, *sy, *sz)),
            Request::Skew { angle, dx1, dy1, dz1, dx2, dy2, dz2 } => {
                match skew_matrix(*angle, Vec3::new(*dx1, *dy1, *dz1), Vec3::new(*dx2, *dy2, *dz2)) {
                    Some(m) => self.gs.ctm *= m,
                    None => self.error(loc, name, "degenerate skew"),
                }
            }
            Request::Deformation { .. } => self.error(loc, name, "deformation shaders are not supported"),
            Request::CoordinateSystem { space } | Request::ScopedCoordinateSystem { space } => {
                let m = self.camera_from_object();
                self.coordsys.insert(space.clone(), m);
            }
            Request::CoordSysTransform { space } => match self.named_space(space) {
                Some(m) => self.set_camera_from_object(m),
                None => self.error(loc, name, format!("unknown coordinate system \"{space}\"")),
            },
            Request::Resource { .. } | Request::ResourceBegin {} | Request::ResourceEnd {} => {}
            // --- objects and archives
            Request::ObjectBegin { handle } => {
                if self.defining.is_some() {
                    self.error(loc, name, "object definitions do not nest");
                    return;
                }
                self.push(Block::Object, true);
                self.defining = Some((handle.clone(), self.camera_from_object(), Vec::new()));
                self.defining_attrs = self.gs.attrs.clone();
            }
            Request::ObjectEnd {} => {
                if self.pop(Block::Object, loc, name) {
                    if let Some((h, _, prims)) = self.defining.take() {
                        self.objects.insert(h, Arc::new(prims));
                    }
                }
            }
            Request::ObjectInstance { handle } => match self.objects.get(handle).cloned() {
                Some(obj) => {
                    let m = self.camera_from_object();
                    for op in obj.iter() {
                        match &op.attrs {
                            Some(a) => {
                                let merged = overlay(&self.gs.attrs, &a.0, &a.1);
                                let saved = std::mem::replace(&mut self.gs.attrs, merged);
                                self.add_shape(op.shape.clone(), m * op.object_from_prim);
                                self.gs.attrs = saved;
                            }
                            None => self.add_shape(op.shape.clone(), m * op.object_from_prim),
                        }
                    }
                }
                None => self.error(loc, name, format!("no object with handle {handle:?}")),
            },
            Request::ArchiveBegin { name: aname, .. } => self.recording = Some((aname.clone(), 0, Vec::new())),
            Request::ArchiveEnd {} => self.error(loc, name, "no ArchiveBegin is open"),
            Request::ReadArchive { name: aname, .. } => self.read_archive(aname, loc, name),
            Request::Procedural { name: pname, args, bound } => self.procedural(pname, args, bound, loc),
            Request::IfBegin { .. } | Request::ElseIf { .. } | Request::Else {} | Request::IfEnd {} => {
                self.error(loc, name, "conditional RIB is not supported; the requests inside are all read")
            }
            Request::MakeTexture { picturename, texturename, .. }
            | Request::MakeLatLongEnvironment { picturename, texturename, .. } => {
                let (src, dst) = (self.resolve_path(picturename), self.resolve_path(texturename));
                let r = crate::texture::load(&src).and_then(|m| crate::texture::write_mipmap(&m, &dst));
                if let Err(e) = r {
                    self.error(loc, name, e);
                }
            }
            Request::MakeShadow { picturename, texturename, .. } => {
                let (src, dst) = (self.resolve_path(picturename), self.resolve_path(texturename));
                if let Err(e) = crate::texture::ShadowMap::read(&src).and_then(|m| m.write(&dst)) {
                    self.error(loc, name, e);
                }
            }
            Request::MakeBump { .. } | Request::MakeCubeFaceEnvironment { .. } => {
                self.error(loc, name, "bump and cube-face environment maps are not supported; use MakeTexture or MakeLatLongEnvironment")
            }
            Request::Geometry { geometry_type, .. } => {
                self.error(loc, name, format!("unknown geometry \"{geometry_type}\""))
            }
            Request::TrimCurve { .. } => {}
            Request::SubdivisionMesh { .. } | Request::Blobby { .. } => {
                self.error(loc, name, "this primitive is not supported yet; skipped")
            }
            _ => self.geometry(req, loc),
        }
    }

    fn option(&mut self, oname: &str, params: &ParamList) {
        match oname {
            "limits" => {
                if let Some(v) = params.get("bucketsize").and_then(|p| p.value.as_ints()) {
                    if v.len() >= 2 && v[0] > 0 && v[1] > 0 {
                        self.options.bucket_size = (v[0] as usize, v[1] as usize);
                    }
                }
                if let Some(v) = params.get("gridsize").and_then(|p| p.value.as_ints()) {
                    if let Some(&g) = v.first() {
                        self.options.grid_size = g.max(1) as usize;
                    }
                }
                if let Some(v) = params.get("othreshold").and_then(|p| p.value.as_floats()) {
                    self.options.othreshold = color3(v);
                }
            }
            "searchpath" => {
                let o = &mut self.options;
                if let Some(p) = path_list(params, "archive", &o.archive_path) {
                    o.archive_path = p;
                }
                if let Some(p) = path_list(params, "shader", &o.shader_path) {
                    o.shader_path = p;
                }
                if let Some(p) = path_list(params, "texture", &o.texture_path) {
                    o.texture_path = p;
                }
                if let Some(p) = path_list(params, "procedural", &o.procedural_path) {
                    o.procedural_path = p;
                }
            }
            "statistics" => {
                if let Some(v) = params.get("endofframe").and_then(|p| p.value.as_ints()) {
                    self.options.statistics = v.first().copied().unwrap_or(0);
                }
            }
            _ => {}
        }
        self.options.other.push((Arc::from(oname), Arc::new(params.clone())));
    }

    fn attribute(&mut self, aname: &str, params: &ParamList, _loc: Option<&Loc>) {
        match aname {
            "identifier" => {
                if let Some(n) = params.get("name").and_then(|p| p.value.as_strs()).and_then(|v| v.first()) {
                    self.gs.attrs.name = Some(Arc::from(n.as_str()));
                }
            }
            "displacementbound" => {
                if let Some(r) = params.get("sphere").and_then(|p| p.value.as_floats()).and_then(|v| v.first()) {
                    // The radius is given in "coordinatesystem" (object by
                    // default); the bound is kept in camera units.
                    let space = params
                        .get("coordinatesystem")
                        .and_then(|p| p.value.as_strs())
                        .and_then(|v| v.first().cloned())
                        .unwrap_or_else(|| "object".to_string());
                    let m = self.named_space(&space).unwrap_or(self.camera_from_object());
                    let scale = m.transform_vector3(Vec3::X).length().max(m.transform_vector3(Vec3::Y).length()).max(m.transform_vector3(Vec3::Z).length());
                    self.gs.attrs.displacement_bound = r.abs() * scale;
                }
            }
            _ => {}
        }
        self.gs.attrs.user.push((Arc::from(aname), Arc::new(params.clone())));
    }

    /// A file name of a request, relative to the folder of the RIB file.
    fn resolve_path(&self, name: &str) -> PathBuf {
        let p = Path::new(name);
        match self.base_dir.last() {
            Some(d) if p.is_relative() => d.join(p),
            _ => p.to_path_buf(),
        }
    }

    /// Folders searched for shaders: the searchpath, then the folder of
    /// the file being read.
    fn shader_dirs(&self) -> Vec<PathBuf> {
        let mut dirs: Vec<PathBuf> = self.options.shader_path.iter().map(PathBuf::from).collect();
        if let Some(d) = self.base_dir.last() {
            dirs.push(d.clone());
        }
        dirs
    }

    fn find_file(&self, name: &str, path: &[String]) -> Option<PathBuf> {
        let p = Path::new(name);
        if p.is_absolute() {
            return p.exists().then(|| p.to_path_buf());
        }
        self.search_dirs(path).into_iter().map(|d| d.join(name)).find(|c| c.exists())
    }

    /// The folders of a searchpath, then that of the file being read.
    fn search_dirs(&self, path: &[String]) -> Vec<PathBuf> {
        let mut dirs: Vec<PathBuf> = path.iter().map(PathBuf::from).collect();
        dirs.extend(self.base_dir.last().cloned());
        dirs
    }

    /// Whether a procedural met now waits for the first bucket its bound
    /// reaches (in the world), rather than being read at once (in an
    /// object definition).
    fn defers_procedurals(&self) -> bool {
        self.in_world && self.defining.is_none()
    }

    /// Reads an archive now; `request` names the request in errors.
    fn read_archive(&mut self, aname: &str, loc: Option<&Loc>, request: &'static str) {
        if self.archive_depth >= MAX_ARCHIVE_DEPTH {
            self.error(loc, request, format!("archives nested deeper than {MAX_ARCHIVE_DEPTH} (a cycle?)"));
            return;
        }
        if let Some(reqs) = self.archives.get(aname).cloned() {
            self.archive_depth += 1;
            for r in reqs.iter() {
                self.request(&r.value, Some(&r.loc));
            }
            self.archive_depth -= 1;
            return;
        }
        let Some(path) = self.find_file(aname, &self.options.archive_path.clone()) else {
            self.error(
                loc,
                request,
                format!("cannot find archive \"{aname}\" on the archive searchpath {:?}", self.options.archive_path),
            );
            return;
        };
        self.archive_depth += 1;
        if let Err(e) = self.read_file(&path) {
            self.error(loc, request, format!("{}: {e}", path.display()));
        }
        self.archive_depth -= 1;
    }

    fn procedural(&mut self, pname: &str, args: &[String], bound: &[f32; 6], loc: Option<&Loc>) {
        match pname {
            "DelayedReadArchive" => match args.first() {
                // In the world the archive is read when the first bucket
                // its bound reaches is rendered; elsewhere (an object
                // definition) at once.
                Some(file) if self.defers_procedurals() => {
                    self.delay(DelayedSource::Archive(file.clone()), bound, loc)
                }
                Some(file) => {
                    let file = file.clone();
                    self.read_archive(&file, loc, "Procedural")
                }
                None => self.error(loc, "Procedural", "DelayedReadArchive needs a file name"),
            },
            "RunProgram" | "DynamicLoad" if !self.config.allow_procedurals => self.error(
                loc,
                "Procedural",
                format!("\"{pname}\" runs code from the RIB file and is refused; enable it with --allow-procedurals"),
            ),
            "RunProgram" => match args {
                [command, data, ..] => {
                    let detail = self.raster_detail(bound);
                    let source = DelayedSource::Program { command: command.clone(), data: data.clone(), detail };
                    if self.defers_procedurals() {
                        self.delay(source, bound, loc);
                    } else {
                        self.run_program(command, data, detail, loc);
                    }
                }
                _ => self.error(loc, "Procedural", "RunProgram needs two strings: the program and its data"),
            },
            "DynamicLoad" => match args {
                [library, params, ..] => self.dynamic_load(library, params, bound, loc),
                _ => self.error(loc, "Procedural", "DynamicLoad needs two strings: the plugin and its parameters"),
            },
            other => self.error(loc, "Procedural", format!("procedural \"{other}\" is not supported")),
        }
    }

    /// An object-space bound (`[x0 x1 y0 y1 z0 z1]`) in camera space.
    fn camera_bound(&self, bound: &[f32; 6]) -> Bound3 {
        let [x0, x1, y0, y1, z0, z1] = *bound;
        Bound3::new(Vec3::new(x0, y0, z0), Vec3::new(x1, y1, z1)).transform(&self.camera_from_object())
    }

    /// RISpec's `detail` of an object-space bound: the area in pixels of
    /// its raster bound (RI_INFINITY if it reaches past the near plane,
    /// 0 if it lies outside the clipping range).
    fn raster_detail(&self, bound: &[f32; 6]) -> f32 {
        let camera = Self::frame_camera(&self.frame_options());
        match hider::raster_bound(&camera, &self.camera_bound(bound)) {
            None => 0.0,
            Some(None) => f32::INFINITY,
            Some(Some((r, _, _))) => {
                let area = (r.x1 - r.x0) * (r.y1 - r.y0);
                if area.is_finite() { area.max(0.0) } else { f32::INFINITY }
            }
        }
    }

    fn procedural_dirs(&self) -> Vec<PathBuf> {
        self.search_dirs(&self.options.procedural_path)
    }

    fn plugin_context(&self) -> crate::dso::Context {
        crate::dso::Context {
            decls: self.decls.clone(),
            ncolor: self.ncolor,
            steps: (i32::try_from(self.gs.ustep).unwrap_or(1), i32::try_from(self.gs.vstep).unwrap_or(1)),
        }
    }

    /// `Procedural "DynamicLoad"`: loads the plugin, converts its
    /// parameters now and subdivides when a bucket reaches the bound.
    fn dynamic_load(&mut self, library: &str, params: &str, bound: &[f32; 6], loc: Option<&Loc>) {
        let plugin = match crate::dso::load(library, &self.procedural_dirs()) {
            Ok(p) => p,
            Err(why) => return self.error(loc, "Procedural", format!("DynamicLoad: {why}")),
        };
        let (proc, collected) = match crate::dso::DsoProc::convert(plugin, params, self.plugin_context()) {
            Ok(p) => p,
            Err(why) => return self.error(loc, "Procedural", format!("DynamicLoad \"{library}\": {why}")),
        };
        if !collected.calls.is_empty() {
            self.error(loc, "Procedural", format!("DynamicLoad \"{library}\": Ri calls in ConvertParameters are ignored"));
        }
        drop(collected);
        self.plugin_procedural(proc, bound, loc);
    }

    /// A plugin's procedural: delayed in the world, else subdivided now.
    fn plugin_procedural(&mut self, proc: crate::dso::DsoProc, bound: &[f32; 6], loc: Option<&Loc>) {
        let detail = self.raster_detail(bound);
        if self.defers_procedurals() {
            self.delay(DelayedSource::Plugin { proc: Arc::new(proc), detail }, bound, loc);
        } else {
            self.run_plugin(&proc, detail, loc);
        }
    }

    /// Subdivides a plugin's procedural and reads the requests it made.
    fn run_plugin(&mut self, proc: &crate::dso::DsoProc, detail: f32, loc: Option<&Loc>) {
        if self.archive_depth >= MAX_ARCHIVE_DEPTH {
            self.error(loc, "Procedural", format!("procedurals nested deeper than {MAX_ARCHIVE_DEPTH} (a cycle?)"));
            return;
        }
        let collected = proc.subdivide(detail, self.plugin_context());
        self.decls = collected.decls;
        for why in collected.errors {
            self.error(loc, "Procedural", format!("DynamicLoad: {why}"));
        }
        self.archive_depth += 1;
        for call in collected.calls {
            if self.aborted {
                break;
            }
            match call {
                crate::dso::Call::Request(r) => self.request(&r, loc),
                crate::dso::Call::Procedural(p, bound) => self.plugin_procedural(p, &bound, loc),
            }
        }
        self.archive_depth -= 1;
    }

    /// Asks the RunProgram helper of `command` for the RIB of `data` and
    /// reads it here.
    fn run_program(&mut self, command: &str, data: &str, detail: f32, loc: Option<&Loc>) {
        if self.archive_depth >= MAX_ARCHIVE_DEPTH {
            self.error(loc, "Procedural", format!("procedurals nested deeper than {MAX_ARCHIVE_DEPTH} (a cycle?)"));
            return;
        }
        let dirs = self.procedural_dirs();
        match self.programs.call(command, &dirs, detail, data) {
            Ok(rib) => {
                self.archive_depth += 1;
                let name = format!("RunProgram \"{command}\"");
                if let Err(e) = self.read_bytes(&rib, &name) {
                    self.error(loc, "Procedural", format!("{name}: {e}"));
                }
                self.archive_depth -= 1;
            }
            Err(why) => self.error(loc, "Procedural", format!("RunProgram \"{command}\": {why}")),
        }
    }

    /// Queues a delayed procedural of object-space `bound`, to be read
    /// with the state in force now.
    fn delay(&mut self, source: DelayedSource, bound: &[f32; 6], loc: Option<&Loc>) {
        let cb = self.camera_bound(bound);
        let mut path = self.delayed_path.clone();
        path.push(self.delayed.len() as u32);
        let snap = DelayedSnapshot {
            source,
            loc: loc.cloned(),
            path,
            config: self.config.clone(),
            options: self.options.clone(),
            gs: self.gs.clone(),
            ncolor: self.ncolor,
            coordsys: self.coordsys.clone(),
            lights: self.lights.clone(),
            light_handles: self.light_handles.clone(),
            next_light: self.next_light,
            objects: self.objects.clone(),
            archives: self.archives.clone(),
            mode: self.mode,
            archive_depth: self.archive_depth,
            base_dir: self.base_dir.clone(),
            surface_cache: self.surface_cache.clone(),
            shader_lib: self.shader_lib.clone(),
            textures: self.textures.clone(),
            decls: self.decls.clone(),
            reports: self.delayed_reports.clone(),
            programs: self.programs.clone(),
        };
        self.delayed.push(Arc::new(Delayed::new(cb, Box::new(move || snap.expand()))));
    }

    /// Reports the errors of the frame's delayed archives, in the order of
    /// the archives' tree (each archive's errors in stream order).
    fn report_delayed_errors(&mut self) {
        let mut reports = std::mem::take(&mut *self.delayed_reports.lock().unwrap_or_else(|e| e.into_inner()));
        reports.sort_by(|a, b| a.path.cmp(&b.path));
        for r in reports {
            self.errors += r.count;
            for e in &r.errors {
                self.sink.error(e);
            }
            self.aborted |= r.aborted;
        }
    }

    fn build_context(&self) -> BuildContext {
        BuildContext {
            ncolor: self.ncolor,
            ubasis: self.gs.ubasis,
            ustep: self.gs.ustep,
            vbasis: self.gs.vbasis,
            vstep: self.gs.vstep,
            camera_from_object: self.camera_from_object(),
        }
    }

    fn geometry(&mut self, req: &Request, loc: Option<&Loc>) {
        if !self.in_world && self.defining.is_none() {
            self.error(loc, req.name(), "geometry outside WorldBegin/WorldEnd is ignored");
            return;
        }
        let ctx = self.build_context();
        match prim::from_request(req, &ctx) {
            Ok(Some(shapes)) => {
                let m = self.camera_from_object();
                if let Some((_, def_m, prims)) = self.defining.as_mut() {
                    let rel = def_m.inverse() * m;
                    let own = (self.gs.attrs != self.defining_attrs)
                        .then(|| Arc::new((self.defining_attrs.clone(), self.gs.attrs.clone())));
                    prims.extend(
                        shapes.into_iter().map(|s| ObjectPrim { shape: Arc::new(s), object_from_prim: rel, attrs: own.clone() }),
                    );
                    return;
                }
                for s in shapes {
                    self.add_shape(Arc::new(s), m);
                }
            }
            Ok(None) => self.error(loc, req.name(), "not a geometric primitive this renderer knows"),
            Err(e) => self.error(loc, req.name(), e.to_string()),
        }
    }

    /// Binds a shader request of the current attributes, reporting why a
    /// shader cannot be used (the caller falls back).
    fn bind_kind(&mut self, r: &ShaderRef, kind: sl::ShaderKind, request: &'static str) -> Option<(sl::Instance, Arc<sl::Shader>)> {
        let shader = match self.shader_lib.get(&r.name, &self.shader_dirs()) {
            Ok(s) => s,
            Err(e) => {
                self.error(None, request, e);
                return None;
            }
        };
        if shader.kind() != kind {
            self.error(None, request, format!("\"{}\" is a {} shader, not a {} shader", r.name, shader.kind().name(), kind.name()));
            return None;
        }
        match bind(&self.shader_lib, &self.shader_dirs(), r) {
            Ok((inst, unknown)) => {
                for u in unknown {
                    self.error(None, request, format!("shader \"{}\" has no parameter \"{u}\"", r.name));
                }
                Some((inst, shader))
            }
            Err(e) => {
                self.error(None, request, e);
                None
            }
        }
    }

    fn surface_for(&mut self) -> (Arc<Shaders>, Arc<ShaderSources>) {
        let a = &self.gs.attrs;
        let refs = [a.surface.clone(), a.displacement.clone(), a.atmosphere.clone()];
        if let Some((last, v)) = &self.surface_cache.last {
            // The same shader requests as the last primitive's (most
            // primitives of a frame share them): no key to build.
            let same = |x: &Option<Arc<ShaderRef>>, y: &Option<Arc<ShaderRef>>| match (x, y) {
                (Some(x), Some(y)) => Arc::ptr_eq(x, y),
                (None, None) => true,
                _ => false,
            };
            if last.iter().zip(&refs).all(|(x, y)| same(x, y)) {
                return v.clone();
            }
        }
        let key = format!("{:?}|{:?}|{:?}", a.surface, a.displacement, a.atmosphere);
        if let Some(s) = self.surface_cache.by_key.get(&key) {
            let s = s.clone();
            self.surface_cache.last = Some((refs, s.clone()));
            return s;
        }
        let (surface_ref, disp_ref, atmo_ref) = (a.surface.clone(), a.displacement.clone(), a.atmosphere.clone());
        let surface = surface_ref.as_ref().and_then(|r| self.bind_kind(r, sl::ShaderKind::Surface, "Surface"));
        let (surface, surface_src) = match surface {
            Some((i, s)) => (i, Some(s)),
            None => {
                let r = ShaderRef { name: "defaultsurface".into(), params: Arc::new(ParamList::new()), camera_from_shader: Mat4::IDENTITY };
                match self.bind_kind(&r, sl::ShaderKind::Surface, "Surface") {
                    Some((i, s)) => (i, Some(s)),
                    None => return (Arc::new(Shaders::fallback()), Arc::new(ShaderSources::default())),
                }
            }
        };
        let disp = disp_ref.as_ref().and_then(|r| self.bind_kind(r, sl::ShaderKind::Displacement, "Displacement"));
        let atmo = atmo_ref.as_ref().and_then(|r| self.bind_kind(r, sl::ShaderKind::Volume, "Atmosphere"));
        let sources = ShaderSources { surface: surface_src, displacement: disp.as_ref().map(|d| d.1.clone()) };
        let shaders = Shaders { surface, displacement: disp.map(|d| d.0), atmosphere: atmo.map(|a| a.0) };
        let v = (Arc::new(shaders), Arc::new(sources));
        self.surface_cache.by_key.insert(key, v.clone());
        self.surface_cache.last = Some((refs, v.clone()));
        v
    }

    fn add_shape(&mut self, shape: Arc<Shape>, camera_from_object: Mat4) {
        let (surface, sources) = self.surface_for();
        let lights: Arc<[Light]> = self.gs.attrs.lights.iter().map(|&i| self.lights[i].clone()).collect();
        self.prims.push(PrimInstance {
            shape,
            piece: Piece::WHOLE,
            attrs: Arc::new(self.gs.attrs.clone()),
            surface,
            sources,
            lights,
            camera_from_object,
        });
    }

    /// The options of the frame with the command-line overrides applied.
    fn frame_options(&self) -> Options {
        let mut o = self.options.clone();
        if let Some((x, y)) = self.config.resolution {
            o.xres = x;
            o.yres = y;
        }
        if let Some(c) = self.config.crop {
            o.crop = c;
        }
        o
    }

    /// The camera the frame's options describe.
    fn frame_camera(o: &Options) -> Camera {
        Camera::for_options(o)
    }

    fn render_frame(&mut self, _loc: Option<&Loc>) {
        let start = std::time::Instant::now();
        let o = self.frame_options();
        let camera = Self::frame_camera(&o);
        // The filter was checked when PixelFilter was read; the default
        // (gaussian 2 2) stands in if none was valid.
        let filter = PixelFilter::from_name(&o.filter.0, o.filter.1, o.filter.2)
            .or_else(|_| PixelFilter::from_name("gaussian", 2.0, 2.0));
        let Ok(filter) = filter else { return };
        let table = crate::filter_table::FilterTable::new(&filter, o.filter.1.max(1e-3), o.filter.2.max(1e-3));
        let texture_dirs = {
            let mut d: Vec<PathBuf> = o.texture_path.iter().map(PathBuf::from).collect();
            d.extend(self.base_dir.last().cloned());
            d
        };
        let mut spaces = self.coordsys.clone();
        spaces.extend(camera.spaces().into_iter().map(|(n, m)| (n.to_string(), m)));
        let frame_spaces = FrameSpaces::new(spaces, o.clipping, self.textures.clone(), texture_dirs);
        let imager = o.imager.as_ref().and_then(|r| self.bind_kind(r, sl::ShaderKind::Imager, "Imager"));
        let settings = HiderSettings {
            xsamples: o.pixel_samples.0.round().max(1.0) as usize,
            ysamples: o.pixel_samples.1.round().max(1.0) as usize,
            filter_xwidth: o.filter.1.max(1e-3),
            filter_ywidth: o.filter.2.max(1e-3),
            filter: &table,
            bucket: o.bucket_size,
            grid_size: o.grid_size,
            othreshold: o.othreshold,
            window: o.crop_pixels(),
            cancel: self.config.cancel.as_deref(),
            frame: &frame_spaces,
        };
        let stats = Stats::default();
        let prims = std::mem::take(&mut self.prims);
        let delayed = std::mem::take(&mut self.delayed);
        let sink: &dyn FrameSink = &*self.sink;
        let progress = |d: usize, t: usize| sink.progress(d, t);
        let mut image = if self.config.threads > 0 {
            match rayon::ThreadPoolBuilder::new().num_threads(self.config.threads).build() {
                Ok(pool) => pool.install(|| hider::render(&prims, &delayed, &camera, &settings, &stats, &progress)),
                Err(_) => hider::render(&prims, &delayed, &camera, &settings, &stats, &progress),
            }
        } else {
            hider::render(&prims, &delayed, &camera, &settings, &stats, &progress)
        };
        drop(delayed);
        drop(prims);
        // The frame's RunProgram helpers are done: their input is closed.
        let programs = std::mem::replace(&mut self.programs, Arc::new(Programs::new(self.config.cancel.clone())));
        for problem in programs.finish() {
            self.error(None, "WorldEnd", problem);
        }
        if let Some((inst, _)) = imager {
            crate::shading::run_imager(&inst, &mut image, &frame_spaces);
        }
        self.report_delayed_errors();
        for name in frame_spaces.take_faults() {
            self.error(None, "WorldEnd", format!("internal error: shader {name} failed on some grids; they were shaded with the default surface"));
        }
        if self.config.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
            self.aborted = true;
            return;
        }
        let frame = Frame {
            number: self.frame,
            image,
            resolution: (o.xres, o.yres),
            options: o,
            stats,
            seconds: start.elapsed().as_secs_f64(),
        };
        self.lights.clear();
        self.light_handles.clear();
        self.surface_cache = SurfaceCache::default();
        self.sink.frame(frame);
    }
}

fn color3(v: &[f32]) -> Vec3 {
    match v {
        [r, g, b, ..] => Vec3::new(*r, *g, *b),
        [x] => Vec3::splat(*x),
        _ => Vec3::ONE,
    }
}

/// Whether `m` turns a left-handed space right-handed (or back).
fn flips_handedness(m: &Mat4) -> bool {
    crate::math::Mat3::from_mat4(*m).determinant() < 0.0
}

/// RiSkew (RISpec 3.2, 4.3): a shear along `b` that turns the direction
/// `a` by `angle` degrees towards `b`. `None` if the angle is out of range.
fn skew_matrix(angle: f32, a: Vec3, b: Vec3) -> Option<Mat4> {
    let d1 = a.try_normalize()?;
    let d2 = b.try_normalize()?;
    let par = d1.dot(d2);
    let alpha = par.clamp(-1.0, 1.0).acos();
    let angle = angle.to_radians();
    if angle >= alpha || angle <= alpha - std::f32::consts::PI {
        return None;
    }
    // d1 = par d2 + perp d1p; points move along d2 by their d1p component.
    let d1p = (d1 - d2 * par).try_normalize()?;
    let perp = d1.dot(d1p);
    let shear = 1.0 / (alpha - angle).tan() - par / perp;
    let col = |e: Vec3, c: f32| (e + d2 * (shear * c)).extend(0.0);
    Some(Mat4::from_cols(col(Vec3::X, d1p.x), col(Vec3::Y, d1p.y), col(Vec3::Z, d1p.z), Vec3::ZERO.extend(1.0)))
}
