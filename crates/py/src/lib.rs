//! `lichtspiel._core`: the only crate that knows Python.
//!
//! Everything here is private to the Python package: the public, typed and
//! documented API lives in `python/lichtspiel/` and wraps these functions.

use pyo3::prelude::*;

mod convert;
mod errors;
mod geom;
mod recon;
mod render;
mod rib;
mod shader;

/// The module's allocator. A frame allocates and frees a few buffers per
/// grid (diced positions, shader globals and registers: tens of thousands
/// of grids a frame); mimalloc's per-thread free lists serve them in
/// about half the instructions of the system allocator's (0.34G against
/// 0.73G on the seed frame, cachegrind), with fresher cache lines: the
/// frame takes 3% fewer instructions and about 5% less CPU
/// (`bench/seedframe.py`), for some 55 MiB more peak RSS.
///
/// Freed pages are kept a second before they go back to the system
/// (mimalloc's default is 10 ms): a bucket's buffers, freed, are soon
/// wanted again by the next, and pages given back are faulted in and
/// zeroed anew by the kernel, some 5% of the frame's CPU.
/// `MIMALLOC_PURGE_DELAY` in the environment still decides.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Milliseconds mimalloc keeps freed pages (see [`ALLOC`]).
const PURGE_DELAY_MS: std::ffi::c_long = 1000;

fn keep_freed_pages() {
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        // SAFETY: `mi_option_set` stores a value in mimalloc's table of
        // options (any value of a valid option is accepted; the purge
        // delay is read afresh at each purge, so setting it after start-up
        // is supported); it takes no pointers and touches no Rust memory.
        #[allow(unsafe_code)]
        unsafe {
            libmimalloc_sys::mi_option_set(libmimalloc_sys::mi_option_purge_delay, PURGE_DELAY_MS);
        }
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    keep_freed_pages();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    rib::register(m)?;
    render::register(m)?;
    geom::register(m)?;
    recon::register(m)?;
    shader::register(m)?;
    Ok(())
}
