//! Bindings of the shading-language compiler (`lichtspiel slc`).

use std::mem::MaybeUninit;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{io_error, ShaderError};

/// Compiles the shader at `path` (includes searched next to it, then in
/// `include_dirs`); returns its name, kind and parameters, or raises
/// ShaderError with every diagnostic (file:line:col, the line, a caret).
#[pyfunction]
#[pyo3(signature = (path, include_dirs = Vec::new()))]
fn compile_shader<'py>(py: Python<'py>, path: &str, include_dirs: Vec<String>) -> PyResult<Bound<'py, PyDict>> {
    let text = std::fs::read_to_string(path).map_err(|e| io_error(path, e))?;
    let loader = sl::stdlib::StdLoader { fs: sl::FsLoader { dirs: include_dirs.into_iter().map(Into::into).collect() } };
    let shader = py.detach(|| sl::compile(path, &text, &loader)).map_err(|e| ShaderError::new_err(e.to_string()))?;
    describe(py, &shader)
}

fn describe<'py>(py: Python<'py>, shader: &sl::Shader) -> PyResult<Bound<'py, PyDict>> {
    let compiled = shader.variant(&[]).map_err(|e| ShaderError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("name", shader.name())?;
    d.set_item("kind", shader.kind().name())?;
    let params: Vec<(String, String, bool, bool)> = compiled
        .params
        .iter()
        .map(|p| (p.name.clone(), p.ty.to_string(), p.varying, p.output))
        .collect();
    d.set_item("params", params)?;
    d.set_item("registers", compiled.regs.len())?;
    Ok(d)
}

/// Names of the shaders shipped in the library.
#[pyfunction]
fn shipped_shaders() -> Vec<&'static str> {
    sl::stdlib::SHADERS.iter().map(|s| s.0).collect()
}

/// The source of a shipped shader.
#[pyfunction]
fn shipped_shader_source(name: &str) -> Option<&'static str> {
    sl::stdlib::source(name)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(compile_shader, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_shaders, m)?)?;
    m.add_function(wrap_pyfunction!(shipped_shader_source, m)?)?;
    m.add_function(wrap_pyfunction!(shade_points, m)?)?;
    m.add_function(wrap_pyfunction!(txmake, m)?)?;
    Ok(())
}

fn shader_values(params: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, sl::Value)>> {
    let mut out = Vec::new();
    let Some(params) = params else { return Ok(out) };
    for (k, v) in params.iter() {
        let name: String = k.extract()?;
        let value = if let Ok(s) = v.extract::<String>() {
            sl::Value::Strings(vec![s.into()])
        } else if let Ok(x) = v.extract::<f32>() {
            sl::Value::Floats(vec![x])
        } else if let Ok(xs) = v.extract::<Vec<f32>>() {
            sl::Value::Floats(xs)
        } else {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "shader parameter {name}: give a number, a sequence of numbers or a string"
            )));
        };
        out.push((name, value));
    }
    Ok(out)
}

fn find_shader(name: &str) -> PyResult<std::sync::Arc<sl::Compiled>> {
    let (path, text) = match std::fs::read_to_string(name) {
        Ok(t) => (name.to_string(), t),
        Err(_) => match sl::stdlib::source(name) {
            Some(t) => (format!("{name}.sl"), t.to_string()),
            None => return Err(ShaderError::new_err(format!("no shader file or shipped shader named {name:?}"))),
        },
    };
    let s = sl::compile_source(&path, &text).map_err(|e| ShaderError::new_err(e.to_string()))?;
    s.variant(&[]).map_err(|e| ShaderError::new_err(e.to_string()))
}

/// Runs a surface shader over `n` points given as numpy arrays (globals
/// "P", "N", "I", "Cs", "Os" as (n, 3), "s", "t", "u", "v" as (n,); I
/// defaults to P, the eye at the origin; Cs and Os to 1), in rows of
/// `grid` points on `threads` threads (0: all cores), with the
/// given lights; returns "Ci" and "Oi" as (n, 3) float32 arrays.
#[pyfunction]
#[pyo3(signature = (shader, globals, params = None, lights = Vec::new(), grid = 2048, threads = 0))]
fn shade_points<'py>(
    py: Python<'py>,
    shader: &str,
    globals: &Bound<'py, PyDict>,
    params: Option<&Bound<'py, PyDict>>,
    lights: Vec<(String, Option<Bound<'py, PyDict>>)>,
    grid: usize,
    threads: usize,
) -> PyResult<Bound<'py, PyDict>> {
    use numpy::PyReadonlyArrayDyn;
    use rayon::prelude::*;
    let surface = find_shader(shader)?;
    let vals = shader_values(params)?;
    let refs: Vec<(&str, sl::Value)> = vals.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
    let (inst, unknown) = sl::Instance::new(surface.clone(), &refs, glam::Mat4::IDENTITY);
    if let Some(u) = unknown.first() {
        return Err(pyo3::exceptions::PyValueError::new_err(format!("shader {shader} has no parameter {u:?}")));
    }
    let mut light_insts = Vec::new();
    for (name, p) in &lights {
        let c = find_shader(name)?;
        let v = shader_values(p.as_ref())?;
        let r: Vec<(&str, sl::Value)> = v.iter().map(|(n, x)| (n.as_str(), x.clone())).collect();
        light_insts.push(sl::Instance::new(c, &r, glam::Mat4::IDENTITY).0);
    }
    // Globals stay in the numpy buffers (rows of comps floats); each
    // chunk of points gathers its own planes on its worker thread.
    let mut n = None;
    let mut arrays: Vec<(&'static str, PyReadonlyArrayDyn<'py, f32>, usize)> = Vec::new();
    for (k, v) in globals.iter() {
        let name: String = k.extract()?;
        let Some(&(gname, ty, _)) = sl::lower::GLOBALS.iter().find(|g| g.0 == name) else {
            return Err(pyo3::exceptions::PyValueError::new_err(format!("{name:?} is not a shader global")));
        };
        let a: PyReadonlyArrayDyn<'py, f32> = v.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!("global {name}: a float32 numpy array is needed"))
        })?;
        let comps = ty.floats();
        let len = a.as_slice().map(|x| x.len()).unwrap_or(usize::MAX);
        let count = len / comps.max(1);
        if len == usize::MAX || count * comps != len {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "global {name}: expected a contiguous array of shape (n, {comps})"
            )));
        }
        if *n.get_or_insert(count) != count {
            return Err(pyo3::exceptions::PyValueError::new_err("all globals must have the same number of points"));
        }
        arrays.push((gname, a, comps));
    }
    let n = n.unwrap_or(0);
    let grid = grid.max(1);
    // Only what the shader or one of its lights reads is gathered: a
    // shader that never names P (plastic under distant lights) costs no
    // pass over the P array.
    let per_point_lights: Vec<&sl::Instance> = light_insts.iter().filter(|l| !l.point_independent()).collect();
    let read = |name: &str| {
        let by = |c: &sl::Compiled| c.global(name).is_some();
        by(&inst.shader)
            || (name == "Os" && inst.shader.global("Oi").is_some())
            || (!per_point_lights.is_empty() && name == "P")
            || per_point_lights.iter().any(|l| by(&l.shader))
    };
    let mut rows: Vec<(&'static str, &[f32], usize)> = arrays
        .iter()
        .filter(|(g, _, _)| read(g))
        .filter_map(|(g, a, c)| a.as_slice().ok().map(|s| (*g, s, *c)))
        .collect();
    // Without an I, the eye is at the origin (camera space): I = P. The
    // P rows are gathered twice, the second time from the cache.
    if !rows.iter().any(|r| r.0 == "I") && read("I") {
        if let Some(p) = arrays.iter().find(|a| a.0 == "P").and_then(|a| a.1.as_slice().ok()) {
            rows.push(("I", p, 3));
        }
    }
    // The results go straight into the numpy arrays returned. They start
    // uninitialised, and every row is written below: a zeroed array would
    // be cleared first, serially (calloc clears memory the allocator
    // reuses, which is every call after the first).
    let mut ci_arr = new_rows(py, n);
    let mut oi_arr = new_rows(py, n);
    let (ci, oi) = (rows_mut(&mut ci_arr), rows_mut(&mut oi_arr));
    let run_all = |ci: &mut [MaybeUninit<f32>], oi: &mut [MaybeUninit<f32>]| {
        // Each worker keeps its globals' buffers from chunk to chunk.
        let init = || sl::Globals { connected: true, ..Default::default() };
        ci.par_chunks_mut(3 * grid).zip(oi.par_chunks_mut(3 * grid)).enumerate().for_each_init(init, |g, (k, (co, oo))| {
            let a = k * grid;
            let m = co.len() / 3;
            (g.nu, g.nv, g.seed) = (m, 1, a as u64);
            for (name, data, comps) in &rows {
                let q = g.var_mut(name);
                q.resize(m * comps, 0.0);
                planes_from_rows(q, &data[a * comps..(a + m) * comps], *comps);
            }
            // While this chunk computes, memory brings in the next one
            // (the chunk a worker most likely takes next).
            for (_, data, comps) in &rows {
                prefetch(data.get((a + m) * comps..((a + 2 * m) * comps).min(data.len())).unwrap_or(&[]));
            }
            g.set_uniform("du", vec![1.0 / m.max(2) as f32]);
            g.set_uniform("dv", vec![0.0]);
            let env = sl::Env { services: &sl::NoServices, lights: &light_insts, peers: &[] };
            // The planes were gathered for this run alone: they move.
            let out = sl::run_taking(&inst, g, &env);
            rows_from_planes(co, out.global_planes(&inst.shader, "Ci"), 0.0);
            rows_from_planes(oo, out.global_planes(&inst.shader, "Oi"), 1.0);
        });
    };
    py.detach(|| {
        if threads > 0 {
            match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
                Ok(pool) => pool.install(|| run_all(ci, oi)),
                Err(_) => run_all(ci, oi),
            }
        } else {
            run_all(ci, oi)
        }
    });
    let d = PyDict::new(py);
    d.set_item("Ci", ci_arr)?;
    d.set_item("Oi", oi_arr)?;
    Ok(d)
}

/// Asks the CPU to bring `data` into its caches (a hint).
#[allow(unsafe_code)]
fn prefetch(data: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    for line in data.chunks(16) {
        // SAFETY: `_mm_prefetch` is unsafe only for the SSE target
        // feature it names, and SSE is part of every x86_64 CPU (the
        // baseline this crate is built for). A prefetch is a hint: it
        // never faults, reads nothing into registers and writes nothing,
        // and the address is inside a live slice anyway.
        unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(line.as_ptr().cast()) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = data;
}

/// Planes (x x x ... y y y ... z z z ...) from rows of `comps` floats
/// (x y z x y z ...); `planes` holds as many floats as `rows`.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn planes_from_rows(planes: &mut [f32], rows: &[f32], comps: usize) {
    let m = planes.len() / comps.max(1);
    match comps {
        1 => planes.copy_from_slice(rows),
        3 => {
            let (x, rest) = planes.split_at_mut(m);
            let (y, z) = rest.split_at_mut(m);
            for (((r, x), y), z) in rows.chunks_exact(3).zip(x).zip(y).zip(z) {
                (*x, *y, *z) = (r[0], r[1], r[2]);
            }
        }
        _ => {
            for (i, r) in rows.chunks_exact(comps).enumerate() {
                for (c, &v) in r.iter().enumerate() {
                    planes[c * m + i] = v;
                }
            }
        }
    }
}

/// A new C-ordered (n, 3) float32 array, its elements not yet written.
#[allow(unsafe_code)]
fn new_rows(py: Python<'_>, n: usize) -> Bound<'_, numpy::PyArray2<f32>> {
    // SAFETY: `PyArray::new` is unsafe only because the elements start
    // uninitialised: f32 needs no drop, and nothing reads them before
    // `shade_points` has written every row through `rows_mut` (Python sees
    // the array only after that).
    unsafe { numpy::PyArray2::<f32>::new(py, [n, 3], false) }
}

/// The elements of an array made by [`new_rows`], to write once each,
/// before the array is shared (the `&mut` borrow keeps it unshared).
#[allow(unsafe_code)]
fn rows_mut<'a>(arr: &'a mut Bound<'_, numpy::PyArray2<f32>>) -> &'a mut [MaybeUninit<f32>] {
    use numpy::{PyArrayMethods, PyUntypedArrayMethods};
    let len = arr.len();
    if len == 0 {
        return &mut [];
    }
    // SAFETY: the array is new (from `new_rows`): C-contiguous, aligned
    // for f32, `len` elements, and no other view of it exists while the
    // `&mut` borrow `'a` lasts (it has not reached Python, and the borrow
    // excludes any other slice made here); the array outlives `'a`.
    // `MaybeUninit<f32>` has f32's layout and may hold uninitialised bytes.
    unsafe { std::slice::from_raw_parts_mut(arr.data().cast::<MaybeUninit<f32>>(), len) }
}

/// Rows of 3 floats from a run's 3 planes (`(planes, width)`; width 1: a
/// uniform value for every row), or `fill` where the shader has no value.
/// Writes every element of `rows`.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn rows_from_planes(rows: &mut [MaybeUninit<f32>], planes: Option<(&[f32], usize)>, fill: f32) {
    let m = rows.len() / 3;
    match planes {
        Some((p, w)) if w == m && p.len() == 3 * m => {
            let (x, rest) = p.split_at(m);
            let (y, z) = rest.split_at(m);
            for (((r, &x), &y), &z) in rows.chunks_exact_mut(3).zip(x).zip(y).zip(z) {
                r[0].write(x);
                r[1].write(y);
                r[2].write(z);
            }
        }
        Some((p, 1)) if p.len() == 3 => {
            for r in rows.chunks_exact_mut(3) {
                r[0].write(p[0]);
                r[1].write(p[1]);
                r[2].write(p[2]);
            }
        }
        _ => {
            for r in rows.iter_mut() {
                r.write(fill);
            }
        }
    }
}

/// Converts an image (TIFF, PNG, EXR) to a mip-mapped texture file (a
/// multi-page float TIFF); returns the number of levels.
#[pyfunction]
fn txmake(py: Python<'_>, input: &str, output: &str) -> PyResult<usize> {
    if !std::path::Path::new(input).is_file() {
        return Err(io_error(input, std::io::Error::from(std::io::ErrorKind::NotFound)));
    }
    py.detach(|| {
        let map = render::texture::load(std::path::Path::new(input))?;
        render::texture::write_mipmap(&map, std::path::Path::new(output))?;
        Ok::<usize, String>(map.levels.len())
    })
    .map_err(crate::errors::LichtspielError::new_err)
}
