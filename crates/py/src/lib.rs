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
/// of grids a frame); mimalloc's per-thread free lists serve them in a
/// third of the instructions of the system allocator's, with fresher
/// cache lines: the seed frame takes 3% fewer instructions and about 5%
/// less CPU (`bench/seedframe.py`), for some 55 MiB more peak RSS.
#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    rib::register(m)?;
    render::register(m)?;
    geom::register(m)?;
    recon::register(m)?;
    shader::register(m)?;
    Ok(())
}
