//! Rendering RIB files for Python.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict};

use render::output::write_frame;
use render::state::{Frame, FrameSink, RenderConfig, Renderer, RiError};

use crate::errors::io_error;

/// What a render produced, gathered while the GIL is released.
#[derive(Default)]
struct Collect {
    errors: Vec<String>,
    frames: Vec<FrameOut>,
    progress: Option<Py<PyAny>>,
    /// The last progress report's bucket count, so that Python is called
    /// a bounded number of times.
    last: Mutex<usize>,
}

struct FrameOut {
    number: i32,
    resolution: (u32, u32),
    origin: (usize, usize),
    width: usize,
    height: usize,
    rgba: Vec<f32>,
    z: Vec<f32>,
    outputs: Vec<(String, String, String, Option<render::image::Image>)>,
    stats: Vec<(&'static str, f64)>,
    statistics: i32,
}

impl FrameSink for Collect {
    fn frame(&mut self, frame: Frame) {
        let (outputs, errors) = write_frame(&frame);
        self.errors.extend(errors);
        let s = &frame.stats;
        use std::sync::atomic::Ordering::Relaxed;
        let stats = vec![
            ("seconds", frame.seconds),
            ("grids", s.grids.load(Relaxed) as f64),
            ("micropolygons", s.micropolygons.load(Relaxed) as f64),
            ("visible_points", s.visible_points.load(Relaxed) as f64),
            ("max_bucket_points", s.max_bucket_points.load(Relaxed) as f64),
            ("occlusion_culled", s.occlusion_culled.load(Relaxed) as f64),
            ("archives_expanded", s.archives_expanded.load(Relaxed) as f64),
            ("archives_freed", s.archives_freed.load(Relaxed) as f64),
            ("peak_rss_mib", peak_rss_mib()),
        ];
        let fb = frame.image;
        let statistics = frame.options.statistics;
        self.frames.push(FrameOut {
            number: frame.number,
            resolution: frame.resolution,
            origin: fb.origin,
            width: fb.width,
            height: fb.height,
            rgba: fb.rgba,
            z: fb.z,
            outputs: outputs.into_iter().map(|o| (o.name, o.kind, o.mode, o.image)).collect(),
            stats,
            statistics,
        });
    }

    fn error(&mut self, error: &RiError) {
        self.errors.push(error.to_string());
    }

    fn progress(&self, done: usize, total: usize) {
        let Some(cb) = &self.progress else { return };
        let step = (total / 200).max(1);
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if done < total && done < *last + step {
            return;
        }
        *last = done;
        Python::attach(|py| {
            // A failing progress callback must not stop the render.
            let _ = cb.call1(py, (done, total));
        });
    }
}

/// The process's peak resident memory in MiB (Linux; NaN elsewhere).
fn peak_rss_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

/// `v` as a bytearray of native-endian float32 values.
fn f32_bytes<'py>(py: Python<'py>, v: &[f32]) -> PyResult<Bound<'py, PyByteArray>> {
    PyByteArray::new_with(py, v.len() * 4, |buf| {
        for (b, x) in buf.chunks_exact_mut(4).zip(v) {
            b.copy_from_slice(&x.to_ne_bytes());
        }
        Ok(())
    })
}

fn frame_to_py<'py>(py: Python<'py>, f: FrameOut) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("number", f.number)?;
    d.set_item("resolution", f.resolution)?;
    d.set_item("origin", f.origin)?;
    // The pixels as bytes (native-endian float32), which Python views as
    // numpy arrays only when asked: rendering to files needs no numpy, whose
    // import costs a tenth of a second.
    d.set_item("shape", (f.height, f.width))?;
    d.set_item("rgba", f32_bytes(py, &f.rgba)?)?;
    d.set_item("z", f32_bytes(py, &f.z)?)?;
    let outs = pyo3::types::PyList::empty(py);
    for (name, kind, mode, image) in f.outputs {
        let o = PyDict::new(py);
        o.set_item("name", name)?;
        o.set_item("type", kind)?;
        o.set_item("mode", mode)?;
        if let Some(img) = image {
            let arr = PyArray1::from_vec(py, img.data).reshape([img.height, img.width, img.channels])?;
            o.set_item("pixels", arr)?;
        }
        outs.append(o)?;
    }
    d.set_item("displays", outs)?;
    let stats = PyDict::new(py);
    for (k, v) in f.stats {
        stats.set_item(k, v)?;
    }
    d.set_item("stats", stats)?;
    d.set_item("statistics", f.statistics)?;
    Ok(d)
}

/// render_file(path, threads=0, crop=None, resolution=None, allow_procedurals=False, progress=None)
/// --
///
/// Renders every frame of a RIB file to its displays. Returns (frames,
/// errors): one dict per frame (its window's shape and pixels as float32
/// bytes, the displays written with a framebuffer's pixels as an array,
/// statistics) and the error messages of the stream.
#[pyfunction]
#[pyo3(signature = (path, threads=0, crop=None, resolution=None, allow_procedurals=false, progress=None))]
fn render_file(
    py: Python<'_>,
    path: &str,
    threads: usize,
    crop: Option<[f32; 4]>,
    resolution: Option<(u32, u32)>,
    allow_procedurals: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<(Vec<Py<PyDict>>, Vec<String>)> {
    let cancel = Arc::new(AtomicBool::new(false));
    let config = RenderConfig { threads, crop, resolution, allow_procedurals, cancel: Some(cancel.clone()) };
    let mut sink = Collect { progress, ..Default::default() };
    // The render runs on its own thread; this one waits and looks for
    // Ctrl-C (signals reach Python only on the main thread), which stops
    // the render at the next bucket.
    let (result, interrupt) = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| {
                let mut r = Renderer::new(&mut sink, config);
                r.read_file(Path::new(path))
            });
            let mut interrupt = None;
            while !worker.is_finished() {
                std::thread::sleep(Duration::from_millis(20));
                if interrupt.is_none() {
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        cancel.store(true, Ordering::Relaxed);
                        interrupt = Some(e);
                    }
                }
            }
            let result = worker.join().unwrap_or_else(|_| Err(std::io::Error::other("the renderer stopped unexpectedly")));
            (result, interrupt)
        })
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    result.map_err(|e| io_error(path, e))?;
    let frames = std::mem::take(&mut sink.frames);
    let out = frames.into_iter().map(|f| frame_to_py(py, f).map(Bound::unbind)).collect::<PyResult<Vec<_>>>()?;
    Ok((out, sink.errors))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(render_file, m)?)?;
    Ok(())
}
