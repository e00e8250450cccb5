//! `Procedural "DynamicLoad"` (RISpec 3.2, 5.7): plugins in shared
//! libraries.
//!
//! A plugin defines `ConvertParameters`, `Subdivide` and `Free`, and makes
//! geometry in `Subdivide` with the RenderMan C binding that
//! `python/lichtspiel/include/ri.h` declares. Those Ri calls are not
//! symbols resolved against the renderer: `ri.h` sends each through a
//! table of functions ([`Api`]) whose address the renderer writes into the
//! plugin's `LsRiApiPointer` when it loads it. So a plugin links against
//! nothing, and loads the same into the Python module, an executable or a
//! test.
//!
//! The table's functions do not touch the renderer: while a plugin runs,
//! they turn each call into a [`Request`] (sizing its parameter arrays by
//! the RISpec rules for the primitive's classes) and collect them on the
//! calling thread. The renderer reads them once the plugin has returned,
//! in the state of the `Procedural` call, like the RIB of a
//! `DelayedReadArchive`. A nested `RiProcedural` with the plugin's own
//! subdivide function is delayed the same way.
//!
//! Calls into one plugin are made one at a time (a lock per library), so a
//! plugin need not be thread-safe. Libraries stay loaded until the process
//! ends.

// Loading a library and calling into it, and reading the C arrays its Ri
// calls pass, cannot be done without `unsafe`: each block says what it
// relies on. The rest of the crate stays free of it.
#![allow(unsafe_code)]

use std::cell::RefCell;
use std::collections::HashMap;
use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, LazyLock, Mutex};

use crate::prim::patch::{PatchMesh, Spline1};
use crate::prim::ClassCounts;
use glam::Mat4;
use rib::{BasisSpec, Decl, Declarations, Handle, Param, ParamList, Request, Type, Value};

type RtInt = i32;
type RtFloat = f32;
type RtBoolean = i16;
type RtToken = *const c_char;
type RtPointer = *mut c_void;
type Tokens = *const RtToken;
type Values = *const RtPointer;
type SubdivFn = unsafe extern "C" fn(RtPointer, RtFloat);
type FreeFn = unsafe extern "C" fn(RtPointer);
type ConvertFn = unsafe extern "C" fn(*const c_char) -> RtPointer;

/// The version of [`Api`] in `ri.h`.
const API_VERSION: i32 = 1;

/// The renderer's side of `ri.h`'s `LsRiApi`: field for field the same.
#[repr(C)]
pub struct Api {
    version: i32,
    attribute_begin: extern "C" fn(),
    attribute_end: extern "C" fn(),
    transform_begin: extern "C" fn(),
    transform_end: extern "C" fn(),
    identity: extern "C" fn(),
    transform: extern "C" fn(*const f32),
    concat_transform: extern "C" fn(*const f32),
    translate: extern "C" fn(RtFloat, RtFloat, RtFloat),
    rotate: extern "C" fn(RtFloat, RtFloat, RtFloat, RtFloat),
    scale: extern "C" fn(RtFloat, RtFloat, RtFloat),
    skew: extern "C" fn(RtFloat, RtFloat, RtFloat, RtFloat, RtFloat, RtFloat, RtFloat),
    coordinate_system: extern "C" fn(RtToken),
    coord_sys_transform: extern "C" fn(RtToken),
    color: extern "C" fn(*const f32),
    opacity: extern "C" fn(*const f32),
    shading_rate: extern "C" fn(RtFloat),
    sides: extern "C" fn(RtInt),
    orientation: extern "C" fn(RtToken),
    reverse_orientation: extern "C" fn(),
    matte: extern "C" fn(RtBoolean),
    basis: extern "C" fn(*const f32, RtInt, *const f32, RtInt),
    declare: extern "C" fn(RtToken, RtToken) -> RtToken,
    illuminate: extern "C" fn(RtPointer, RtBoolean),
    object_begin: extern "C" fn() -> RtPointer,
    object_end: extern "C" fn(),
    object_instance: extern "C" fn(RtPointer),
    attribute_v: extern "C" fn(RtToken, RtInt, Tokens, Values),
    surface_v: extern "C" fn(RtToken, RtInt, Tokens, Values),
    displacement_v: extern "C" fn(RtToken, RtInt, Tokens, Values),
    atmosphere_v: extern "C" fn(RtToken, RtInt, Tokens, Values),
    light_source_v: extern "C" fn(RtToken, RtInt, Tokens, Values) -> RtPointer,
    sphere_v: extern "C" fn(RtFloat, RtFloat, RtFloat, RtFloat, RtInt, Tokens, Values),
    cone_v: extern "C" fn(RtFloat, RtFloat, RtFloat, RtInt, Tokens, Values),
    cylinder_v: extern "C" fn(RtFloat, RtFloat, RtFloat, RtFloat, RtInt, Tokens, Values),
    hyperboloid_v: extern "C" fn(*const f32, *const f32, RtFloat, RtInt, Tokens, Values),
    paraboloid_v: extern "C" fn(RtFloat, RtFloat, RtFloat, RtFloat, RtInt, Tokens, Values),
    disk_v: extern "C" fn(RtFloat, RtFloat, RtFloat, RtInt, Tokens, Values),
    torus_v: extern "C" fn(RtFloat, RtFloat, RtFloat, RtFloat, RtFloat, RtInt, Tokens, Values),
    polygon_v: extern "C" fn(RtInt, RtInt, Tokens, Values),
    general_polygon_v: extern "C" fn(RtInt, *const RtInt, RtInt, Tokens, Values),
    points_polygons_v: extern "C" fn(RtInt, *const RtInt, *const RtInt, RtInt, Tokens, Values),
    points_general_polygons_v: extern "C" fn(RtInt, *const RtInt, *const RtInt, *const RtInt, RtInt, Tokens, Values),
    patch_v: extern "C" fn(RtToken, RtInt, Tokens, Values),
    points_v: extern "C" fn(RtInt, RtInt, Tokens, Values),
    curves_v: extern "C" fn(RtToken, RtInt, *const RtInt, RtToken, RtInt, Tokens, Values),
    patch_mesh_v: extern "C" fn(RtToken, RtInt, RtToken, RtInt, RtToken, RtInt, Tokens, Values),
    #[allow(clippy::type_complexity)]
    nu_patch_v: extern "C" fn(RtInt, RtInt, *const f32, f32, f32, RtInt, RtInt, *const f32, f32, f32, RtInt, Tokens, Values),
    read_archive_v: extern "C" fn(RtToken, RtPointer, RtInt, Tokens, Values),
    procedural: extern "C" fn(RtPointer, *const f32, Option<SubdivFn>, Option<FreeFn>),
    proc_delayed_read_archive: SubdivFn,
    proc_run_program: SubdivFn,
    proc_dynamic_load: SubdivFn,
}

static API: Api = Api {
    version: API_VERSION,
    attribute_begin,
    attribute_end,
    transform_begin,
    transform_end,
    identity,
    transform,
    concat_transform,
    translate,
    rotate,
    scale,
    skew,
    coordinate_system,
    coord_sys_transform,
    color,
    opacity,
    shading_rate,
    sides,
    orientation,
    reverse_orientation,
    matte,
    basis,
    declare,
    illuminate,
    object_begin,
    object_end,
    object_instance,
    attribute_v,
    surface_v,
    displacement_v,
    atmosphere_v,
    light_source_v,
    sphere_v,
    cone_v,
    cylinder_v,
    hyperboloid_v,
    paraboloid_v,
    disk_v,
    torus_v,
    polygon_v,
    general_polygon_v,
    points_polygons_v,
    points_general_polygons_v,
    patch_v,
    points_v,
    curves_v,
    patch_mesh_v,
    nu_patch_v,
    read_archive_v,
    procedural,
    proc_delayed_read_archive,
    proc_run_program,
    proc_dynamic_load,
};

/// A loaded plugin library.
pub struct Plugin {
    path: PathBuf,
    convert: ConvertFn,
    subdivide: SubdivFn,
    free: FreeFn,
    /// Held over every call into the library.
    lock: Mutex<()>,
    /// Kept so that the library stays loaded (plugins are never unloaded:
    /// data they handed out may outlive any one frame).
    _lib: libloading::Library,
}

static PLUGINS: LazyLock<Mutex<HashMap<PathBuf, Arc<Plugin>>>> = LazyLock::new(|| Mutex::new(HashMap::new()));

/// The library a `DynamicLoad` names: a path is taken as given if it names
/// a file; else `name`, then `name.so`, in `dirs` (the procedural
/// searchpath and the RIB file's folder).
fn find_library(name: &str, dirs: &[PathBuf]) -> Option<PathBuf> {
    let given = Path::new(name);
    let with_so = format!("{name}.so");
    if given.is_absolute() || name.contains('/') {
        return [given.to_path_buf(), PathBuf::from(&with_so)].into_iter().find(|p| p.is_file());
    }
    dirs.iter().flat_map(|d| [d.join(name), d.join(&with_so)]).find(|p| p.is_file())
}

/// Loads (once per process) the plugin `name`.
pub fn load(name: &str, dirs: &[PathBuf]) -> Result<Arc<Plugin>, String> {
    let Some(path) = find_library(name, dirs) else {
        return Err(format!("cannot find the plugin \"{name}\" (nor \"{name}.so\") on the procedural searchpath {dirs:?}"));
    };
    let path = path.canonicalize().unwrap_or(path);
    let mut plugins = PLUGINS.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(p) = plugins.get(&path) {
        return Ok(p.clone());
    }
    let shown = path.display();
    // SAFETY: loading a library runs its initialisers, which may do
    // anything: that is the code the user let the RIB file run with
    // --allow-procedurals, and no memory of ours is at stake until it does.
    let lib = unsafe { libloading::Library::new(&path) }.map_err(|e| format!("cannot load the plugin {shown}: {e}"))?;
    // SAFETY: the types are those RISpec gives these three functions; a
    // library that defines them otherwise breaks the binding's contract.
    let (convert, subdivide, free) = unsafe {
        let f = |n: &[u8]| format!("the plugin {shown} defines no {}", String::from_utf8_lossy(&n[..n.len() - 1]));
        let c = *lib.get::<ConvertFn>(b"ConvertParameters\0").map_err(|_| f(b"ConvertParameters\0"))?;
        let s = *lib.get::<SubdivFn>(b"Subdivide\0").map_err(|_| f(b"Subdivide\0"))?;
        let r = *lib.get::<FreeFn>(b"Free\0").map_err(|_| f(b"Free\0"))?;
        (c, s, r)
    };
    // SAFETY: `LsRiApiPointer` is the `const LsRiApi *` variable that ri.h
    // defines in every plugin; writing the address of our table (static,
    // so valid for ever) into it before any call into the plugin, under
    // the PLUGINS lock, is what the header expects.
    unsafe {
        let slot = lib.get::<*mut *const Api>(b"LsRiApiPointer\0").map_err(|_| {
            format!("the plugin {shown} was not built with lichtspiel's ri.h (it defines no LsRiApiPointer)")
        })?;
        let slot: *mut *const Api = *slot;
        if slot.is_null() {
            return Err(format!("the plugin {shown} has a null LsRiApiPointer"));
        }
        slot.write(&API);
    }
    let plugin = Arc::new(Plugin { path: path.clone(), convert, subdivide, free, lock: Mutex::new(()), _lib: lib });
    plugins.insert(path, plugin.clone());
    Ok(plugin)
}

/// One procedural's blind data and the functions that expand and free it.
pub struct DsoProc {
    plugin: Arc<Plugin>,
    data: RtPointer,
    subdivide: SubdivFn,
    free: Option<FreeFn>,
}

// SAFETY: the data pointer is only ever handed back to the plugin's own
// functions, each call made under the plugin's lock, so it is never used
// from two threads at once; the renderer never reads through it.
unsafe impl Send for DsoProc {}
// SAFETY: as above: shared references give no access to the data but
// through `subdivide`, which takes the plugin's lock.
unsafe impl Sync for DsoProc {}

impl std::fmt::Debug for DsoProc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DsoProc").field("plugin", &self.plugin.path).finish()
    }
}

/// What the renderer knows that sizes a plugin's parameter arrays.
#[derive(Clone, Debug)]
pub struct Context {
    /// The names declared so far.
    pub decls: Declarations,
    /// Components of a color.
    pub ncolor: usize,
    /// The current u and v steps of the basis (for patch meshes and
    /// cubic curves).
    pub steps: (i32, i32),
}

/// A call a plugin made.
pub enum Call {
    /// An RI request.
    Request(Request),
    /// `RiProcedural` with the plugin's own subdivide function.
    Procedural(DsoProc, [f32; 6]),
}

/// What a plugin call left: its requests, the declarations after them,
/// and messages for what could not be read.
pub struct Collected {
    /// The calls, in order.
    pub calls: Vec<Call>,
    /// The declarations after the calls.
    pub decls: Declarations,
    /// Problems, one message each.
    pub errors: Vec<String>,
}

impl DsoProc {
    /// `ConvertParameters(params)` of `plugin`: a top-level procedural.
    pub fn convert(plugin: Arc<Plugin>, params: &str, ctx: Context) -> Result<(DsoProc, Collected), String> {
        let c = CString::new(params).map_err(|_| "the plugin's parameter string holds a NUL byte".to_string())?;
        let (data, collected) = {
            let _g = plugin.lock.lock().unwrap_or_else(|e| e.into_inner());
            let f = plugin.convert;
            // SAFETY: a NUL-ended string, alive for the call, as RISpec's
            // ConvertParameters takes.
            collect(&plugin, ctx, || unsafe { f(c.as_ptr()) })
        };
        let (subdivide, free) = (plugin.subdivide, Some(plugin.free));
        Ok((DsoProc { plugin, data, subdivide, free }, collected))
    }

    /// Calls the subdivide function at `detail`; the calls it made.
    pub fn subdivide(&self, detail: f32, ctx: Context) -> Collected {
        let _g = self.plugin.lock.lock().unwrap_or_else(|e| e.into_inner());
        let f = self.subdivide;
        // SAFETY: the data came from this plugin (ConvertParameters or its
        // own RiProcedural) and is not freed until `self` is dropped.
        collect(&self.plugin, ctx, || unsafe { f(self.data, detail) }).1
    }
}

impl Drop for DsoProc {
    fn drop(&mut self) {
        if let Some(free) = self.free {
            let _g = self.plugin.lock.lock().unwrap_or_else(|e| e.into_inner());
            // SAFETY: the plugin's free function for this data, called once.
            unsafe { free(self.data) };
        }
    }
}

/// The calls being collected on this thread, while a plugin runs.
struct Collector {
    plugin: Arc<Plugin>,
    calls: Vec<Call>,
    ctx: Context,
    /// The basis steps saved by each open AttributeBegin.
    saved_steps: Vec<(i32, i32)>,
    errors: Vec<String>,
}

thread_local! {
    static COLLECTOR: RefCell<Option<Collector>> = const { RefCell::new(None) };
}

/// Runs `f` (a call into `plugin`) collecting the Ri calls it makes.
fn collect<T>(plugin: &Arc<Plugin>, ctx: Context, f: impl FnOnce() -> T) -> (T, Collected) {
    let c = Collector { plugin: plugin.clone(), calls: Vec::new(), ctx, saved_steps: Vec::new(), errors: Vec::new() };
    let outer = COLLECTOR.with(|slot| slot.replace(Some(c)));
    let out = f();
    let c = COLLECTOR.with(|slot| slot.replace(outer));
    let collected = match c {
        Some(c) => Collected { calls: c.calls, decls: c.ctx.decls, errors: c.errors },
        None => Collected { calls: Vec::new(), decls: Declarations::new(), errors: Vec::new() },
    };
    (out, collected)
}

/// Runs `f` on this thread's collector (none outside a plugin call: the
/// call is then dropped).
fn with(f: impl FnOnce(&mut Collector)) {
    COLLECTOR.with(|slot| {
        if let Ok(mut c) = slot.try_borrow_mut() {
            if let Some(c) = c.as_mut() {
                f(c);
            }
        }
    });
}

fn push(r: Request) {
    with(|c| c.calls.push(Call::Request(r)));
}

const ONE: ClassCounts = ClassCounts { uniform: 1, varying: 1, vertex: 1, facevarying: 1 };

/// `n` values from a C array.
///
/// # Safety
/// `p` is null or points to at least `n` initialised values: the RISpec C
/// binding's contract for the array arguments of each call, which the
/// calling plugin keeps.
unsafe fn array<T: Copy>(p: *const T, n: usize) -> Vec<T> {
    if p.is_null() || n == 0 {
        return Vec::new();
    }
    // SAFETY: per this function's contract.
    unsafe { std::slice::from_raw_parts(p, n) }.to_vec()
}

/// A C string (empty for null).
///
/// # Safety
/// `p` is null or points to a NUL-ended string, as the binding requires.
unsafe fn string(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: per this function's contract.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

fn count(n: RtInt) -> usize {
    usize::try_from(n).unwrap_or(0)
}

fn sum(v: &[RtInt]) -> usize {
    v.iter().map(|&x| count(x)).sum()
}

/// The RIB handle of a light or object handle a plugin was given.
fn handle(h: usize) -> Handle {
    Handle::Name(format!("__dynamicload_{h}"))
}

static NEXT_HANDLE: AtomicUsize = AtomicUsize::new(1);

impl Collector {
    /// A parameter list from the binding's arrays, each sized by its class.
    fn params(&mut self, n: RtInt, tokens: Tokens, values: Values, counts: ClassCounts) -> ParamList {
        let n = count(n);
        // SAFETY: the binding gives `n` tokens and `n` values.
        let (tokens, values) = unsafe { (array(tokens, n), array(values, n)) };
        let mut list = ParamList::new();
        for (&t, &v) in tokens.iter().zip(&values) {
            // SAFETY: tokens are NUL-ended strings.
            let token = unsafe { string(t) };
            let decl = match self.ctx.decls.resolve(&token) {
                Ok(decl) => decl,
                Err(e) => {
                    self.errors.push(format!("the plugin's parameter \"{token}\": {e}"));
                    continue;
                }
            };
            let len = decl.element_size(self.ctx.ncolor) * counts.of(decl.class);
            // SAFETY: the value of a parameter of this declaration holds
            // `len` elements of its type (RISpec's sizing by class).
            let value = unsafe {
                match decl.ty {
                    Type::String => {
                        Value::Strs(array(v as *const *const c_char, len).into_iter().map(|p| string(p)).collect())
                    }
                    Type::Integer => Value::Ints(array(v as *const RtInt, len)),
                    _ => Value::Floats(array(v as *const f32, len)),
                }
            };
            match Param::resolve(&token, value, &self.ctx.decls, self.ctx.ncolor) {
                Ok(p) => list.0.push(p),
                Err(e) => self.errors.push(format!("the plugin's parameter \"{token}\": {e}")),
            }
        }
        list
    }

    /// The basis steps as usizes (at least 1).
    fn steps(&self) -> (usize, usize) {
        (count(self.ctx.steps.0).max(1), count(self.ctx.steps.1).max(1))
    }
}

/// Pushes a primitive made from the parameter list.
fn prim(n: RtInt, tokens: Tokens, values: Values, counts: impl FnOnce(&Collector) -> ClassCounts, make: impl FnOnce(ParamList) -> Request) {
    checked_prim(n, tokens, values, |c| Ok(counts(c)), make);
}

/// As [`prim`], for a primitive whose topology may be wrong: then its
/// parameters are not read (their sizes are unknown) and the call is
/// reported and dropped.
fn checked_prim(
    n: RtInt,
    tokens: Tokens,
    values: Values,
    counts: impl FnOnce(&Collector) -> Result<ClassCounts, String>,
    make: impl FnOnce(ParamList) -> Request,
) {
    with(|c| match counts(c) {
        Ok(counts) => {
            let params = c.params(n, tokens, values, counts);
            c.calls.push(Call::Request(make(params)));
        }
        Err(why) => c.errors.push(why),
    });
}

extern "C" fn attribute_begin() {
    with(|c| {
        c.saved_steps.push(c.ctx.steps);
        c.calls.push(Call::Request(Request::AttributeBegin {}));
    });
}
extern "C" fn attribute_end() {
    with(|c| {
        if let Some(steps) = c.saved_steps.pop() {
            c.ctx.steps = steps;
        }
        c.calls.push(Call::Request(Request::AttributeEnd {}));
    });
}
extern "C" fn transform_begin() {
    push(Request::TransformBegin {});
}
extern "C" fn transform_end() {
    push(Request::TransformEnd {});
}
extern "C" fn identity() {
    push(Request::Identity {});
}
fn matrix(m: *const f32) -> Option<[f32; 16]> {
    // SAFETY: an RtMatrix is 16 floats.
    let v = unsafe { array(m, 16) };
    v.try_into().ok()
}
extern "C" fn transform(m: *const f32) {
    if let Some(transform) = matrix(m) {
        push(Request::Transform { transform });
    }
}
extern "C" fn concat_transform(m: *const f32) {
    if let Some(transform) = matrix(m) {
        push(Request::ConcatTransform { transform });
    }
}
extern "C" fn translate(dx: f32, dy: f32, dz: f32) {
    push(Request::Translate { dx, dy, dz });
}
extern "C" fn rotate(angle: f32, dx: f32, dy: f32, dz: f32) {
    push(Request::Rotate { angle, dx, dy, dz });
}
extern "C" fn scale(sx: f32, sy: f32, sz: f32) {
    push(Request::Scale { sx, sy, sz });
}
extern "C" fn skew(angle: f32, dx1: f32, dy1: f32, dz1: f32, dx2: f32, dy2: f32, dz2: f32) {
    push(Request::Skew { angle, dx1, dy1, dz1, dx2, dy2, dz2 });
}
extern "C" fn coordinate_system(s: RtToken) {
    // SAFETY: a NUL-ended string.
    push(Request::CoordinateSystem { space: unsafe { string(s) } });
}
extern "C" fn coord_sys_transform(s: RtToken) {
    // SAFETY: a NUL-ended string.
    push(Request::CoordSysTransform { space: unsafe { string(s) } });
}
fn color_of(p: *const f32) -> Option<rib::Color> {
    let mut out = None;
    with(|c| {
        // SAFETY: an RtColor holds ncolor floats.
        let v = unsafe { array(p, c.ctx.ncolor) };
        if !v.is_empty() {
            out = Some(rib::Color(v));
        }
    });
    out
}
extern "C" fn color(p: *const f32) {
    if let Some(color) = color_of(p) {
        push(Request::Color { color });
    }
}
extern "C" fn opacity(p: *const f32) {
    if let Some(opacity) = color_of(p) {
        push(Request::Opacity { opacity });
    }
}
extern "C" fn shading_rate(size: f32) {
    push(Request::ShadingRate { size });
}
extern "C" fn sides(nsides: RtInt) {
    push(Request::Sides { nsides });
}
extern "C" fn orientation(o: RtToken) {
    // SAFETY: a NUL-ended string.
    push(Request::Orientation { orientation: unsafe { string(o) } });
}
extern "C" fn reverse_orientation() {
    push(Request::ReverseOrientation {});
}
extern "C" fn matte(on: RtBoolean) {
    push(Request::Matte { onoff: on != 0 });
}
extern "C" fn basis(u: *const f32, ustep: RtInt, v: *const f32, vstep: RtInt) {
    let (Some(ub), Some(vb)) = (matrix(u), matrix(v)) else { return };
    with(|c| {
        c.ctx.steps = (ustep, vstep);
        c.calls.push(Call::Request(Request::Basis {
            ubasis: BasisSpec::Matrix(Box::new(ub)),
            ustep,
            vbasis: BasisSpec::Matrix(Box::new(vb)),
            vstep,
        }));
    });
}
extern "C" fn declare(name: RtToken, decl: RtToken) -> RtToken {
    // SAFETY: NUL-ended strings.
    let (n, d) = unsafe { (string(name), string(decl)) };
    with(|c| match Decl::parse(&d) {
        Some((parsed, _)) => {
            c.ctx.decls.declare(&n, parsed);
            c.calls.push(Call::Request(Request::Declare { name: n, declaration: d }));
        }
        None => c.errors.push(format!("the plugin declared \"{n}\" as \"{d}\", which is not a declaration")),
    });
    name
}
extern "C" fn illuminate(h: RtPointer, on: RtBoolean) {
    push(Request::Illuminate { light: handle(h as usize), onoff: on != 0 });
}
extern "C" fn object_begin() -> RtPointer {
    let h = NEXT_HANDLE.fetch_add(1, Ordering::Relaxed);
    push(Request::ObjectBegin { handle: handle(h) });
    h as RtPointer
}
extern "C" fn object_end() {
    push(Request::ObjectEnd {});
}
extern "C" fn object_instance(h: RtPointer) {
    push(Request::ObjectInstance { handle: handle(h as usize) });
}
fn shader_like(name: RtToken, n: RtInt, t: Tokens, v: Values, make: impl FnOnce(String, ParamList) -> Request) {
    // SAFETY: a NUL-ended string.
    let name = unsafe { string(name) };
    prim(n, t, v, |_| ONE, |params| make(name, params));
}
extern "C" fn attribute_v(name: RtToken, n: RtInt, t: Tokens, v: Values) {
    shader_like(name, n, t, v, |name, params| Request::Attribute { name, params });
}
extern "C" fn surface_v(name: RtToken, n: RtInt, t: Tokens, v: Values) {
    shader_like(name, n, t, v, |name, params| Request::Surface { name, params });
}
extern "C" fn displacement_v(name: RtToken, n: RtInt, t: Tokens, v: Values) {
    shader_like(name, n, t, v, |name, params| Request::Displacement { name, params });
}
extern "C" fn atmosphere_v(name: RtToken, n: RtInt, t: Tokens, v: Values) {
    shader_like(name, n, t, v, |name, params| Request::Atmosphere { name, params });
}
extern "C" fn light_source_v(name: RtToken, n: RtInt, t: Tokens, v: Values) -> RtPointer {
    let h = NEXT_HANDLE.fetch_add(1, Ordering::Relaxed);
    shader_like(name, n, t, v, |name, params| Request::LightSource { name, handle: handle(h), params });
    h as RtPointer
}
extern "C" fn sphere_v(radius: f32, zmin: f32, zmax: f32, thetamax: f32, n: RtInt, t: Tokens, v: Values) {
    prim(n, t, v, |_| ClassCounts::QUADRIC, |params| Request::Sphere { radius, zmin, zmax, thetamax, params });
}
extern "C" fn cone_v(height: f32, radius: f32, thetamax: f32, n: RtInt, t: Tokens, v: Values) {
    prim(n, t, v, |_| ClassCounts::QUADRIC, |params| Request::Cone { height, radius, thetamax, params });
}
extern "C" fn cylinder_v(radius: f32, zmin: f32, zmax: f32, thetamax: f32, n: RtInt, t: Tokens, v: Values) {
    prim(n, t, v, |_| ClassCounts::QUADRIC, |params| Request::Cylinder { radius, zmin, zmax, thetamax, params });
}
fn point(p: *const f32) -> [f32; 3] {
    // SAFETY: an RtPoint is 3 floats.
    let v = unsafe { array(p, 3) };
    v.try_into().unwrap_or([0.0; 3])
}
extern "C" fn hyperboloid_v(p1: *const f32, p2: *const f32, thetamax: f32, n: RtInt, t: Tokens, v: Values) {
    let (point1, point2) = (point(p1), point(p2));
    prim(n, t, v, |_| ClassCounts::QUADRIC, |params| Request::Hyperboloid { point1, point2, thetamax, params });
}
extern "C" fn paraboloid_v(rmax: f32, zmin: f32, zmax: f32, thetamax: f32, n: RtInt, t: Tokens, v: Values) {
    prim(n, t, v, |_| ClassCounts::QUADRIC, |params| Request::Paraboloid { rmax, zmin, zmax, thetamax, params });
}
extern "C" fn disk_v(height: f32, radius: f32, thetamax: f32, n: RtInt, t: Tokens, v: Values) {
    prim(n, t, v, |_| ClassCounts::QUADRIC, |params| Request::Disk { height, radius, thetamax, params });
}
extern "C" fn torus_v(majorradius: f32, minorradius: f32, phimin: f32, phimax: f32, thetamax: f32, n: RtInt, t: Tokens, v: Values) {
    prim(n, t, v, |_| ClassCounts::QUADRIC, |params| Request::Torus { majorradius, minorradius, phimin, phimax, thetamax, params });
}
extern "C" fn polygon_v(nverts: RtInt, n: RtInt, t: Tokens, v: Values) {
    let k = count(nverts);
    prim(n, t, v, |_| ClassCounts { uniform: 1, varying: k, vertex: k, facevarying: k }, |params| Request::Polygon { params });
}
extern "C" fn general_polygon_v(nloops: RtInt, nverts: *const RtInt, n: RtInt, t: Tokens, v: Values) {
    // SAFETY: `nloops` vertex counts.
    let nvertices = unsafe { array(nverts, count(nloops)) };
    let k = sum(&nvertices);
    prim(n, t, v, |_| ClassCounts { uniform: 1, varying: k, vertex: k, facevarying: k }, |params| Request::GeneralPolygon { nvertices, params });
}
/// Counts of a polygon mesh: faces, shared vertices (one more than the
/// largest index) and face corners.
fn mesh_counts(faces: usize, vertices: &[RtInt], corners: usize) -> ClassCounts {
    let shared = vertices.iter().map(|&i| count(i) + 1).max().unwrap_or(0);
    ClassCounts { uniform: faces, varying: shared, vertex: shared, facevarying: corners }
}
extern "C" fn points_polygons_v(npolys: RtInt, nverts: *const RtInt, verts: *const RtInt, n: RtInt, t: Tokens, v: Values) {
    // SAFETY: `npolys` vertex counts, then as many indices as they sum to.
    let nvertices = unsafe { array(nverts, count(npolys)) };
    let corners = sum(&nvertices);
    // SAFETY: as above.
    let vertices = unsafe { array(verts, corners) };
    let counts = mesh_counts(count(npolys), &vertices, corners);
    prim(n, t, v, |_| counts, |params| Request::PointsPolygons { nvertices, vertices, params });
}
extern "C" fn points_general_polygons_v(npolys: RtInt, nloops: *const RtInt, nverts: *const RtInt, verts: *const RtInt, n: RtInt, t: Tokens, v: Values) {
    // SAFETY: `npolys` loop counts, as many vertex counts as they sum to,
    // and as many indices as those sum to.
    let nl = unsafe { array(nloops, count(npolys)) };
    // SAFETY: as above.
    let nvertices = unsafe { array(nverts, sum(&nl)) };
    let corners = sum(&nvertices);
    // SAFETY: as above.
    let vertices = unsafe { array(verts, corners) };
    let counts = mesh_counts(count(npolys), &vertices, corners);
    prim(n, t, v, |_| counts, |params| Request::PointsGeneralPolygons { nloops: nl, nvertices, vertices, params });
}
extern "C" fn patch_v(ty: RtToken, n: RtInt, t: Tokens, v: Values) {
    // SAFETY: a NUL-ended string.
    let patch_type = unsafe { string(ty) };
    let vertex = if patch_type == "bicubic" { 16 } else { 4 };
    prim(n, t, v, |_| ClassCounts { uniform: 1, varying: 4, vertex, facevarying: 4 }, |params| Request::Patch { patch_type, params });
}
extern "C" fn points_v(npoints: RtInt, n: RtInt, t: Tokens, v: Values) {
    let k = count(npoints);
    prim(n, t, v, |_| ClassCounts { uniform: 1, varying: k, vertex: k, facevarying: k }, |params| Request::Points { params });
}
extern "C" fn curves_v(ty: RtToken, ncurves: RtInt, nverts: *const RtInt, wrap: RtToken, n: RtInt, t: Tokens, v: Values) {
    // SAFETY: NUL-ended strings and `ncurves` vertex counts.
    let (curve_type, wrap, nvertices) = unsafe { (string(ty), string(wrap), array(nverts, count(ncurves))) };
    let periodic = wrap == "periodic";
    let counts = |c: &Collector| -> Result<ClassCounts, String> {
        let (_, vstep) = c.steps();
        let mut splines = Vec::with_capacity(nvertices.len());
        for (i, &k) in nvertices.iter().enumerate() {
            let what = format!("Curves (curve {i})");
            let s = match curve_type.as_str() {
                "cubic" => Spline1::cubic(count(k), &Mat4::IDENTITY, vstep, periodic, &what),
                _ => Spline1::linear(count(k), periodic, &what),
            };
            splines.push(s.map_err(|e| e.to_string())?);
        }
        let vertex = splines.iter().map(|s| s.len()).sum();
        let varying = splines.iter().map(|s| s.nvarying()).sum();
        Ok(ClassCounts { uniform: splines.len(), varying, vertex, facevarying: varying })
    };
    let (ct, w, nv) = (curve_type.clone(), wrap.clone(), nvertices.clone());
    checked_prim(n, t, v, counts, |params| Request::Curves { curve_type: ct, nvertices: nv, wrap: w, params });
}
extern "C" fn patch_mesh_v(ty: RtToken, nu: RtInt, uwrap: RtToken, nv: RtInt, vwrap: RtToken, n: RtInt, t: Tokens, v: Values) {
    // SAFETY: NUL-ended strings.
    let (patch_type, uwrap, vwrap) = unsafe { (string(ty), string(uwrap), string(vwrap)) };
    let counts = |c: &Collector| -> Result<ClassCounts, String> {
        let (us, vs) = c.steps();
        let (uw, vw) = (uwrap == "periodic", vwrap == "periodic");
        let (u, v) = if patch_type == "bicubic" {
            (Spline1::cubic(count(nu), &Mat4::IDENTITY, us, uw, "PatchMesh"), Spline1::cubic(count(nv), &Mat4::IDENTITY, vs, vw, "PatchMesh"))
        } else {
            (Spline1::linear(count(nu), uw, "PatchMesh"), Spline1::linear(count(nv), vw, "PatchMesh"))
        };
        Ok(PatchMesh::counts_of(&u.map_err(|e| e.to_string())?, &v.map_err(|e| e.to_string())?))
    };
    let (pt, uw, vw) = (patch_type.clone(), uwrap.clone(), vwrap.clone());
    checked_prim(n, t, v, counts, |params| Request::PatchMesh { patch_type: pt, nu, uwrap: uw, nv, vwrap: vw, params });
}
#[allow(clippy::too_many_arguments)]
extern "C" fn nu_patch_v(
    nu: RtInt,
    uorder: RtInt,
    uknot: *const f32,
    umin: f32,
    umax: f32,
    nv: RtInt,
    vorder: RtInt,
    vknot: *const f32,
    vmin: f32,
    vmax: f32,
    n: RtInt,
    t: Tokens,
    v: Values,
) {
    // SAFETY: nu + uorder and nv + vorder knots.
    let (uk, vk) = unsafe { (array(uknot, count(nu) + count(uorder)), array(vknot, count(nv) + count(vorder))) };
    let counts = |_: &Collector| -> Result<ClassCounts, String> {
        if uorder < 1 || vorder < 1 || nu < uorder || nv < vorder {
            return Err(format!("NuPatch: {nu} x {nv} control points cannot make a patch of order {uorder} x {vorder}"));
        }
        let (su, sv) = (count(nu - uorder + 1), count(nv - vorder + 1));
        Ok(ClassCounts { uniform: su * sv, varying: (su + 1) * (sv + 1), vertex: count(nu) * count(nv), facevarying: (su + 1) * (sv + 1) })
    };
    checked_prim(n, t, v, counts, |params| Request::NuPatch {
        nu,
        uorder,
        uknot: uk,
        umin,
        umax,
        nv,
        vorder,
        vknot: vk,
        vmin,
        vmax,
        params,
    });
}
extern "C" fn read_archive_v(name: RtToken, _callback: RtPointer, n: RtInt, t: Tokens, v: Values) {
    // SAFETY: a NUL-ended string.
    let name = unsafe { string(name) };
    prim(n, t, v, |_| ONE, |params| Request::ReadArchive { name, params });
}
extern "C" fn procedural(data: RtPointer, bound: *const f32, subdivide: Option<SubdivFn>, free: Option<FreeFn>) {
    // SAFETY: an RtBound is 6 floats.
    let b: Option<[f32; 6]> = unsafe { array(bound, 6) }.try_into().ok();
    let (Some(bound), Some(subdivide)) = (b, subdivide) else {
        with(|c| c.errors.push("the plugin called RiProcedural without a bound or a subdivide function".to_string()));
        return;
    };
    let builtin = [
        (proc_delayed_read_archive as SubdivFn, "DelayedReadArchive", 1),
        (proc_run_program as SubdivFn, "RunProgram", 2),
        (proc_dynamic_load as SubdivFn, "DynamicLoad", 2),
    ];
    if let Some(&(_, name, nargs)) = builtin.iter().find(|(f, _, _)| std::ptr::fn_addr_eq(*f, subdivide)) {
        // SAFETY: the built-in procedurals' data is an RtString array of
        // their number of arguments.
        let args: Vec<String> = unsafe { array(data as *const *const c_char, nargs) }.into_iter().map(|p| unsafe { string(p) }).collect();
        if let Some(free) = free {
            // SAFETY: the plugin's free function for its own data; the data
            // has been copied and is not used again.
            unsafe { free(data) };
        }
        push(Request::Procedural { name: name.to_string(), args, bound });
        return;
    }
    with(|c| {
        let proc = DsoProc { plugin: c.plugin.clone(), data, subdivide, free };
        c.calls.push(Call::Procedural(proc, bound));
    });
}
/// Stand-ins for `RiProcDelayedReadArchive` and the like: only their
/// addresses are used, to recognise the built-in procedurals.
extern "C" fn proc_delayed_read_archive(_data: RtPointer, _detail: RtFloat) {}
extern "C" fn proc_run_program(_data: RtPointer, _detail: RtFloat) {
    // Distinct bodies keep the three from being merged into one address.
    std::hint::black_box(1);
}
extern "C" fn proc_dynamic_load(_data: RtPointer, _detail: RtFloat) {
    std::hint::black_box(2);
}
