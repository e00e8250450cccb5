//! Renders RIB files to their displays (a profiling aid; the product's
//! command is `lichtspiel render`).
use render::state::{Frame, FrameSink, RenderConfig, Renderer, RiError};

#[global_allocator]
static ALLOC: mimalloc::MiMalloc = mimalloc::MiMalloc;

struct Sink;

impl FrameSink for Sink {
    fn frame(&mut self, frame: Frame) {
        let (outs, errs) = render::output::write_frame(&frame);
        let s = &frame.stats;
        use std::sync::atomic::Ordering::Relaxed;
        println!(
            "frame {}: {:.3} s, {} grids, {} micropolygons, {} points, max {} per bucket -> {:?}",
            frame.number,
            frame.seconds,
            s.grids.load(Relaxed),
            s.micropolygons.load(Relaxed),
            s.visible_points.load(Relaxed),
            s.max_bucket_points.load(Relaxed),
            outs.iter().map(|o| o.name.as_str()).collect::<Vec<_>>()
        );
        for e in errs {
            eprintln!("{e}");
        }
    }
    fn error(&mut self, e: &RiError) {
        eprintln!("{e}");
    }
}

fn main() {
    // Freed pages kept a second, as the Python module keeps them (see its
    // allocator), unless the environment says otherwise.
    if std::env::var_os("MIMALLOC_PURGE_DELAY").is_none() {
        // SAFETY: `mi_option_set` stores a value in mimalloc's table of
        // options (any value of a valid option is accepted, and the purge
        // delay is read afresh at each purge); it takes no pointers.
        #[allow(unsafe_code)]
        unsafe {
            libmimalloc_sys::mi_option_set(libmimalloc_sys::mi_option_purge_delay, 1000);
        }
    }
    for path in std::env::args().skip(1) {
        let mut sink = Sink;
        let mut r = Renderer::new(&mut sink, RenderConfig::default());
        if let Err(e) = r.read_file(std::path::Path::new(&path)) {
            eprintln!("{path}: {e}");
        }
    }
}
