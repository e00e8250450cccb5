//! The REYES hider: buckets, split/dice, shading, sampling and compositing.
//!
//! Each bucket is rendered on its own, in parallel: it takes the primitives
//! whose raster bound reaches it, splits them until each piece dices into a
//! grid of at most `grid_size` micropolygons of about `ShadingRate` pixels,
//! shades the grid, and samples its micropolygons at jittered positions
//! into a list of visible points (depth, color, opacity). The list is then
//! sorted by sample and depth and composited front to back — per channel,
//! so that hundreds of overlapping transparent layers add up correctly —
//! and the samples are filtered into the bucket's pixels. A bucket takes
//! the samples of a margin around it (the filter radius) so that its
//! pixels never depend on another bucket: results are the same for any
//! number of threads, and memory is one bucket's worth per thread.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use rayon::prelude::*;

use crate::attributes::Attributes;
use crate::camera::Camera;
use crate::grid::{Grid, V3s};
use crate::math::{Bound3, Mat3, Mat4, Rect, Vec3};
use crate::prim::dice::{dice_window, lattice_uv, DiceDefaults};
use crate::prim::{dice, Piece, Shape, Split};
use crate::shading::{shade_grid, FrameSpaces, Light, ShadeJob, ShaderSources, Shaded, Shaders};

/// One primitive (or piece of one) placed in the frame.
#[derive(Clone)]
pub struct PrimInstance {
    /// The geometry.
    pub shape: Arc<Shape>,
    /// The part of its parameter space.
    pub piece: Piece,
    /// Its attributes.
    pub attrs: Arc<Attributes>,
    /// The shaders to run.
    pub surface: Arc<Shaders>,
    /// What they were compiled from (for variants).
    pub sources: Arc<ShaderSources>,
    /// The lights that shine on it.
    pub lights: Arc<[Light]>,
    /// Object to camera space.
    pub camera_from_object: Mat4,
}

impl PrimInstance {
    /// Its camera-space bound, displacement included.
    fn camera_bound(&self) -> Bound3 {
        self.shape.surface().bound(&self.piece).transform(&self.camera_from_object).expand(self.attrs.displacement_bound)
    }
}

/// What a delayed archive reads to: its primitives, and the delayed
/// archives nested in it.
#[derive(Default)]
pub struct Expansion {
    /// The primitives.
    pub prims: Vec<PrimInstance>,
    /// Nested delayed archives.
    pub delayed: Vec<Arc<Delayed>>,
}

/// Buckets (x0, x1, y0, y1), half-open, in bucket units.
type BucketRange = [usize; 4];

/// A primitive read only when the first bucket its bound reaches is
/// rendered (`Procedural "DelayedReadArchive"`). Its expansion is kept
/// while buckets of its bound remain, and freed after the last.
pub struct Delayed {
    bound: Bound3,
    expand: Box<dyn Fn() -> Expansion + Send + Sync>,
    /// The buckets its bound reaches (within its parent's), once binned.
    range: std::sync::OnceLock<BucketRange>,
    /// Buckets of `range` not yet rendered.
    remaining: AtomicUsize,
    cache: Mutex<Option<Arc<Expanded>>>,
}

impl Delayed {
    /// A delayed primitive of camera-space `bound`, made by `expand`
    /// (which must be deterministic: every bucket sees the same result).
    pub fn new(bound: Bound3, expand: Box<dyn Fn() -> Expansion + Send + Sync>) -> Self {
        Delayed { bound, expand, range: std::sync::OnceLock::new(), remaining: AtomicUsize::new(0), cache: Mutex::new(None) }
    }

    /// Its camera-space bound.
    pub fn bound(&self) -> Bound3 {
        self.bound
    }

    /// Sets the buckets it reaches; false if none.
    fn bin(&self, r: BucketRange) -> bool {
        let n = (r[1].saturating_sub(r[0])) * (r[3].saturating_sub(r[2]));
        if n == 0 {
            return false;
        }
        self.remaining.store(n, Ordering::Release);
        let _ = self.range.set(r);
        true
    }

    fn reaches(&self, bx: usize, by: usize) -> bool {
        self.range.get().is_some_and(|r| in_range(r, bx, by))
    }

    /// The expansion, read by the first bucket that asks.
    fn get(&self, binning: &Binning, camera: &Camera, stats: &Stats) -> Arc<Expanded> {
        let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = cache.as_ref() {
            return e.clone();
        }
        let parent = self.range.get().copied().unwrap_or([0; 4]);
        let within = |r: BucketRange| [r[0].max(parent[0]), r[1].min(parent[1]), r[2].max(parent[2]), r[3].min(parent[3])];
        let exp = (self.expand)();
        // Its primitives are rendered in the buckets of their own bound
        // that its bound reaches (the others are done or never come).
        let pw = parent[1].saturating_sub(parent[0]);
        let mut bins = vec![Vec::new(); pw * parent[3].saturating_sub(parent[2])];
        let mut prims = Vec::new();
        for p in exp.prims {
            let Some((z, r)) = binning.range(camera, &p.camera_bound()) else { continue };
            let r = within(r);
            if r[0] >= r[1] || r[2] >= r[3] {
                continue;
            }
            for by in r[2]..r[3] {
                for bx in r[0]..r[1] {
                    bins[(by - parent[2]) * pw + (bx - parent[0])].push(prims.len() as u32);
                }
            }
            prims.push((p, z));
        }
        let delayed = exp
            .delayed
            .into_iter()
            .filter(|d| binning.range(camera, &d.bound).is_some_and(|(_, r)| d.bin(within(r))))
            .collect();
        let e = Arc::new(Expanded { prims, bins, origin: (parent[0], parent[2]), width: pw, delayed });
        stats.archives_expanded.fetch_add(1, Ordering::Relaxed);
        *cache = Some(e.clone());
        e
    }

    /// One of its buckets is done; the last frees the expansion.
    fn release(&self, stats: &Stats) {
        if self.remaining.fetch_sub(1, Ordering::AcqRel) == 1 {
            let freed = self.cache.lock().unwrap_or_else(|e| e.into_inner()).take();
            if freed.is_some() {
                stats.archives_freed.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

/// A delayed archive's expansion, binned.
struct Expanded {
    /// Primitives with their nearest depth.
    prims: Vec<(PrimInstance, f32)>,
    /// Per bucket of the archive's range, row by row: the primitives
    /// that reach it.
    bins: Vec<Vec<u32>>,
    /// First bucket and width of the range.
    origin: (usize, usize),
    width: usize,
    /// Nested delayed archives that reach some bucket.
    delayed: Vec<Arc<Delayed>>,
}

#[inline]
fn in_range(r: &BucketRange, bx: usize, by: usize) -> bool {
    bx >= r[0] && bx < r[1] && by >= r[2] && by < r[3]
}

/// How far outside a bucket's sample region (in pixels) a primitive's
/// raster bound may end and the bucket still take it. A sample on the
/// region's edge can be covered by a micropolygon that stops short of it by
/// the edge tolerance ([`EDGE_TOLERANCE`]), and whichever bucket samples a
/// pixel must take every micropolygon that covers it: the pixels along a
/// bucket's edge are filtered from its samples and its neighbours' (see
/// [`filter_rim`]), the same as if one bucket held them all.
const REACH: f32 = 0.5;

/// How raster bounds map to buckets.
struct Binning {
    wx0: usize,
    wy0: usize,
    /// The window's size in pixels.
    w: usize,
    h: usize,
    bw: usize,
    bh: usize,
    nbx: usize,
    nby: usize,
    /// Filter margin in pixels.
    mx: i64,
    my: i64,
}

impl Binning {
    /// Nearest depth and the buckets a camera-space bound reaches (those
    /// whose sample region it comes within [`REACH`] of, see
    /// [`Binning::span`]); `None` if outside the clipping range. Bounds
    /// crossing the eye plane reach every bucket.
    fn range(&self, camera: &Camera, cb: &Bound3) -> Option<(f32, BucketRange)> {
        let (r, zmin) = match raster_bound(camera, cb)? {
            Some((r, zmin, _)) => (r, zmin),
            None => (Rect { x0: f32::MIN, y0: f32::MIN, x1: f32::MAX, y1: f32::MAX }, cb.min.z),
        };
        let (bx0, bx1) = Binning::span((r.x0, r.x1), self.wx0, self.w, self.bw, self.nbx, self.mx);
        let (by0, by1) = Binning::span((r.y0, r.y1), self.wy0, self.h, self.bh, self.nby, self.my);
        Some((zmin, [bx0, bx1, by0, by1]))
    }

    /// The buckets along one axis (`count` of `size` pixels from `origin`,
    /// over `n` pixels) whose sample region raster coordinates `lo..=hi`
    /// come within a pixel of (more than [`REACH`]): a bucket samples its
    /// own pixels, and the first and last also those within `margin`
    /// outside the window (see [`render`]).
    fn span((lo, hi): (f32, f32), origin: usize, n: usize, size: usize, count: usize, margin: i64) -> (usize, usize) {
        let origin = origin as i64;
        // (Saturating: the bound of a primitive crossing the eye plane is
        // the whole plane.)
        let a = ((lo as f64).floor() as i64).saturating_sub(origin + 1);
        let b = ((hi as f64).floor() as i64).saturating_sub(origin - 1);
        let n = n as i64;
        if n == 0 || b < -margin || a >= n + margin {
            return (0, 0);
        }
        let first = a.clamp(0, n - 1) as usize / size;
        let last = b.clamp(0, n - 1) as usize / size;
        (first.min(count), (last + 1).min(count))
    }

    /// The bucket that samples pixel (`qx`, `qy`): the one holding it, or
    /// for a pixel outside the window the one on the window's edge nearest
    /// to it.
    fn owner(&self, qx: i64, qy: i64) -> usize {
        let bx = ((qx - self.wx0 as i64).max(0) as usize / self.bw).min(self.nbx - 1);
        let by = ((qy - self.wy0 as i64).max(0) as usize / self.bh).min(self.nby - 1);
        by * self.nbx + bx
    }
}

/// How the hider samples and filters.
pub struct HiderSettings<'a> {
    /// Samples per pixel along x.
    pub xsamples: usize,
    /// Samples per pixel along y.
    pub ysamples: usize,
    /// Filter width in pixels along x.
    pub filter_xwidth: f32,
    /// Filter width in pixels along y.
    pub filter_ywidth: f32,
    /// Filter weight at an offset (in pixels) from the pixel centre.
    pub filter: &'a crate::filter_table::FilterTable,
    /// Bucket size in pixels.
    pub bucket: (usize, usize),
    /// Most micropolygons in one grid.
    pub grid_size: usize,
    /// Opacity at which a sample counts as opaque (`Option "limits" "othreshold"`).
    pub othreshold: Vec3,
    /// Pixels to render: x0, x1, y0, y1 (half-open), within the image.
    pub window: (usize, usize, usize, usize),
    /// Set from another thread to stop: buckets not yet started are
    /// skipped (left empty).
    pub cancel: Option<&'a AtomicBool>,
    /// Spaces and options shaders can query.
    pub frame: &'a FrameSpaces,
}

/// The rendered pixels of the window: RGBA premultiplied, and depth.
#[derive(Clone, Debug, PartialEq)]
pub struct Framebuffer {
    /// Width of the window in pixels.
    pub width: usize,
    /// Height of the window in pixels.
    pub height: usize,
    /// Position of the window's top-left pixel in the image.
    pub origin: (usize, usize),
    /// `width * height * 4` values: r, g, b, a.
    pub rgba: Vec<f32>,
    /// `width * height` depths (camera z; `f32::INFINITY` where empty).
    pub z: Vec<f32>,
}

/// Counts kept while rendering a frame.
#[derive(Debug, Default)]
pub struct Stats {
    /// Grids shaded.
    pub grids: AtomicU64,
    /// Micropolygons sampled.
    pub micropolygons: AtomicU64,
    /// Visible points stored.
    pub visible_points: AtomicU64,
    /// Most visible points held by one bucket.
    pub max_bucket_points: AtomicU64,
    /// Pieces culled as hidden behind opaque surfaces.
    pub occlusion_culled: AtomicU64,
    /// Delayed archives read (expanded) during the frame.
    pub archives_expanded: AtomicU64,
    /// Expansions of delayed archives freed after their last bucket.
    pub archives_freed: AtomicU64,
}

/// A piece waiting in a bucket's queue, nearest first.
struct Work {
    zmin: f32,
    seq: u64,
    prim: u32,
    shape: Arc<Shape>,
    piece: Piece,
    depth: u32,
    /// Raster bound; `None` for pieces crossing the eye plane.
    rect: Option<Rect>,
}

impl PartialEq for Work {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}

impl Eq for Work {}

impl PartialOrd for Work {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

impl Ord for Work {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.zmin.total_cmp(&o.zmin).then(self.seq.cmp(&o.seq))
    }
}

/// `f` of a micropolygon's four corners (`ids`), inlined (the array's own
/// `map` is not, in the hot loops).
#[inline(always)]
fn gather<T>(ids: &[usize; 4], f: impl Fn(usize) -> T) -> [T; 4] {
    [f(ids[0]), f(ids[1]), f(ids[2]), f(ids[3])]
}

/// `m` applied to every point (`point`: with translation) or vector of `v`,
/// in place.
#[inline(always)]
fn transform_planes(m: &Mat4, v: &mut V3s, point: bool) {
    let (a, b, c, d) = (m.x_axis, m.y_axis, m.z_axis, m.w_axis);
    let (x, y, z) = v.xyz_mut();
    for ((x, y), z) in x.iter_mut().zip(y.iter_mut()).zip(z.iter_mut()) {
        let (px, py, pz) = (*x, *y, *z);
        let (mut rx, mut ry, mut rz) = ((a.x * px + b.x * py) + c.x * pz, (a.y * px + b.y * py) + c.y * pz, (a.z * px + b.z * py) + c.z * pz);
        if point {
            (rx, ry, rz) = (rx + d.x, ry + d.y, rz + d.z);
        }
        (*x, *y, *z) = (rx, ry, rz);
    }
}

/// A visible point: what one micropolygon leaves in one pixel. What the
/// points of one micropolygon share (its colour, opacity, depth range...)
/// is one [`Rec`] that they all name, and a point is 16 bytes. A
/// bucket's points wait to be composited in depth order, tens of MB of
/// them where glows crowd, and are read back from memory: their size is
/// most of that traffic.
///
/// A point holds one slot of [`SLOT`] samples of its pixel: slot `k` of
/// pixel `p` is `slot = p * slots + k`, `slots` the pixel's samples over
/// [`SLOT`] (one, and `slot` the pixel, up to [`SLOT`] samples a pixel). A
/// point of a pixel of more samples is stored as one per slot it covers
/// (which composite as one: the same depth and record, other samples).
#[derive(Clone, Copy, Debug, Default)]
struct Hit {
    slot: u32,
    z: f32,
    /// The slot's samples it covers: bit `b` is sample `SLOT * k + b`.
    mask: u32,
    /// Its [`Rec`] (an index into the bucket's records).
    rec: u32,
}

/// Samples per slot of a [`Hit`].
const SLOT: usize = 32;

/// The pixel of a [`Hit`]'s `slot`, for pixels of `slots` slots (what
/// [`slot_samples`] gives first, for the loops that need only that).
#[inline(always)]
fn slot_pixel(slot: u32, slots: usize) -> usize {
    if slots == 1 {
        slot as usize
    } else {
        slot as usize / slots
    }
}

/// The pixel of a [`Hit`]'s `slot` (for pixels of `slots` slots), the
/// group of 64 samples it is in, and its `mask` placed in that group.
#[inline(always)]
fn slot_samples(slot: u32, mask: u32, slots: usize) -> (usize, usize, u64) {
    if slots == 1 {
        (slot as usize, 0, u64::from(mask))
    } else {
        let (p, k) = (slot as usize / slots, slot as usize % slots);
        (p, k / 2, u64::from(mask) << (SLOT * (k % 2)))
    }
}

/// What a visible point takes from its micropolygon (or, for a point that
/// merges several, from all of them): shared by the points of a
/// micropolygon of flat colour, one per point otherwise.
#[derive(Clone, Copy, Debug, Default)]
struct Rec {
    /// The primitive and the screen winding of its micropolygons (see
    /// [`Merged`]): `prim << 1 | front`, the primitive's index in the
    /// bucket's list (compared only for equality; far fewer than 2^31).
    side: u32,
    /// The depth range of its micropolygons.
    zlo: f32,
    zhi: f32,
    c: [f32; 3],
    o: [f32; 3],
    matte: bool,
}

/// Records per chunk of a bucket's records: a chunk is reused once the
/// bins of all the points naming its records are composited.
const REC_CHUNK: usize = 64;

/// No record yet (see [`BucketState::add_frag`]).
const NO_REC: u32 = u32::MAX;

/// An integer that orders like the depth `z` (IEEE-754 bits, with the sign
/// handled), for sorting.
#[inline]
fn depth_key(z: f32) -> u32 {
    let b = z.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// `x.floor() as i64` without a libm call (baseline x86-64 has no SSE4.1
/// `roundss`): the hot loops take pixel ranges of every micropolygon.
/// Saturates like `as` for values out of range; NaN gives 0.
#[inline(always)]
fn ifloor(x: f32) -> i64 {
    let i = x as i64;
    i.saturating_sub(i64::from((i as f32) > x))
}

/// `x.ceil() as i64`, the same way.
#[inline(always)]
fn iceil(x: f32) -> i64 {
    let i = x as i64;
    i.saturating_add(i64::from((i as f32) < x))
}

#[cfg(test)]
mod floor_tests {
    use super::{iceil, ifloor};

    #[test]
    fn integer_floor_and_ceil_match_the_float_ones() {
        for x in [-3.5f32, -3.0, -0.25, -0.0, 0.0, 0.25, 2.0, 2.75, 1e9, -1e9, f32::INFINITY, f32::NEG_INFINITY, f32::NAN] {
            assert_eq!(ifloor(x), x.floor() as i64, "floor {x}");
            assert_eq!(iceil(x), x.ceil() as i64, "ceil {x}");
        }
    }
}

/// The stratified, jittered position of sample `s` of pixel (px, py) at
/// `xs` x `ys` samples a pixel: a function of the pixel and sample alone, so
/// that every bucket (and every thread count) places a pixel's samples
/// identically. (The definition; [`Samples::new_in`] computes the same, pixel
/// by pixel.)
#[cfg(test)]
fn jittered(px: i64, py: i64, s: usize, xs: usize, ys: usize) -> (f32, f32) {
    let (sx, sy) = (s % xs, s / xs);
    let jx = hash01(px as u32, py as u32, s as u32, 0);
    let jy = hash01(px as u32, py as u32, s as u32, 1);
    (px as f32 + (sx as f32 + jx) / xs as f32, py as f32 + (sy as f32 + jy) / ys as f32)
}

#[cfg(test)]
mod sample_tests {
    use super::Samples;

    #[test]
    fn samples_are_placed_by_their_definition() {
        for (xs, ys) in [(1, 1), (3, 3), (4, 2), (5, 7)] {
            let s = Samples::new(-3, 5, 7, 4, xs, ys);
            for py in 5..9 {
                for px in -3..4 {
                    for k in 0..xs * ys {
                        let (x, y) = s.position(px, py, k);
                        assert_eq!((x.to_bits(), y.to_bits()), {
                            let (a, b) = super::jittered(px, py, k, xs, ys);
                            (a.to_bits(), b.to_bits())
                        });
                        let (fx, fy) = (x - px as f32, y - py as f32);
                        assert!((0.0..1.0).contains(&fx) && (0.0..1.0).contains(&fy), "({x}, {y}) outside pixel ({px}, {py})");
                        if xs * ys <= super::LANES {
                            let l = s.pixel(px, py) * super::LANES + k;
                            assert_eq!((s.lane_x[l], s.lane_y[l]), (fx, fy));
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod filter_block_tests {
    use super::{filter_block, SampleValue};
    use crate::filter::PixelFilter;
    use crate::filter_table::FilterTable;

    #[test]
    fn a_block_is_the_samples_weighted_one_by_one() {
        let f = PixelFilter::from_name("gaussian", 2.0, 2.0).expect("gaussian");
        let t = FilterTable::new(&f, 2.0, 2.0);
        let fs = t.factors().expect("separable");
        for (ns, (qx, qy)) in [(9usize, (37i64, -1i64)), (16, (0, 700)), (1, (-1, 5))] {
            let r = |k: usize, a: f32| (k as f32 * a).fract();
            let xs: Vec<f32> = (0..ns).map(|l| qx as f32 + r(l, 0.618_034)).collect();
            let ys: Vec<f32> = (0..ns).map(|l| qy as f32 + r(l, 0.414_214)).collect();
            let values: Vec<SampleValue> = (0..ns).map(|l| SampleValue { c: [r(l, 0.3), r(l, 0.7), f32::INFINITY], a: r(l, 0.9), z: 1.0 }).collect();
            let blk = filter_block::<3>(&fs, (&xs, &ys), (qx as f32, qy as f32), &values);
            let mut want = [[[0.0f32; 8]; 3]; 3];
            for (l, v) in values.iter().enumerate() {
                let v8 = [v.c[0], v.c[1], v.c[2], v.a, 1.0, 0.0, 0.0, 0.0];
                for (dy, row) in want.iter_mut().enumerate() {
                    for (dx, b) in row.iter_mut().enumerate() {
                        let w = fs.x(xs[l] - ((qx + dx as i64 - 1) as f32 + 0.5)) * fs.y(ys[l] - ((qy + dy as i64 - 1) as f32 + 0.5));
                        if w != 0.0 {
                            for k in 0..8 {
                                b[k] += w * v8[k];
                            }
                        }
                    }
                }
            }
            assert_eq!(blk.map(|r| r.map(|b| b.map(f32::to_bits))), want.map(|r| r.map(|b| b.map(f32::to_bits))), "{ns} samples at ({qx}, {qy})");
        }
    }
}

#[cfg(test)]
mod needed_sources_tests {
    use super::{needed_sources, SampleValue};

    #[test]
    fn the_filter_takes_the_pixels_within_twice_its_reach_of_a_live_one() {
        let (w, h, ns) = (13usize, 9usize, 4usize);
        let empty = SampleValue { c: [0.0; 3], a: 0.0, z: f32::INFINITY };
        let mut values = vec![empty; w * h * ns];
        // One sample of some colour (no alpha) at (5, 4), one of some alpha
        // at the corner (12, 0); a zero-alpha point's depth alone is empty.
        values[(4 * w + 5) * ns + 3].c[1] = 0.25;
        values[12 * ns].a = -1.0;
        values[(8 * w) * ns].z = 1.0;
        let (mut rows, mut needed) = (Vec::new(), Vec::new());
        for (mx, my) in [(1usize, 1usize), (2, 1), (0, 0)] {
            needed_sources(&values, (w, h, ns), (mx, my), &mut rows, &mut needed);
            for y in 0..h {
                for x in 0..w {
                    let near = |(lx, ly): (usize, usize)| x.abs_diff(lx) <= 2 * mx && y.abs_diff(ly) <= 2 * my;
                    assert_eq!(needed[y * w + x], near((5, 4)) || near((12, 0)), "({x}, {y}) reach ({mx}, {my})");
                }
            }
        }
    }
}

/// Deterministic jitter in [0, 1) from integer coordinates.
#[inline]
#[cfg(test)]
fn hash01(x: u32, y: u32, s: u32, axis: u32) -> f32 {
    hash_finish(hash_base(x, y) ^ s.wrapping_mul(HASH_S) ^ axis.wrapping_mul(HASH_AXIS))
}

/// The multipliers of [`hash01`]'s sample index and axis (axis 1 is the
/// constant itself).
const HASH_S: u32 = 0xcb1a_b31f;
const HASH_AXIS: u32 = 0x9e37_79b9;

/// The pixel's part of [`hash01`]'s input.
#[inline(always)]
fn hash_base(x: u32, y: u32) -> u32 {
    x.wrapping_mul(0x8da6_b343) ^ y.wrapping_mul(0xd816_3841)
}

/// [`hash01`]'s mixing of its combined input.
#[inline(always)]
fn hash_finish(mut h: u32) -> f32 {
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The samples of one bucket's sample region.
struct Samples {
    /// First pixel of the region (may be negative at image borders).
    x0: i64,
    y0: i64,
    /// Region size in pixels.
    w: usize,
    h: usize,
    ns: usize,
    /// Raster x and y of every sample of the region, by sample index (two
    /// planes, for the micropolygon fast path's loop over a pixel's samples).
    pos_x: Vec<f32>,
    pos_y: Vec<f32>,
    /// When a pixel has at most [`LANES`] samples: their offsets within the
    /// pixel, [`LANES`] slots per pixel (the unused ones zero), for the
    /// fixed-width coverage test that the compiler vectorizes.
    lane_x: Vec<f32>,
    lane_y: Vec<f32>,
}

/// Slots per pixel of the fixed-width coverage test.
const LANES: usize = 16;

impl Samples {
    /// The samples of a region, in new buffers.
    #[cfg(test)]
    fn new(x0: i64, y0: i64, w: usize, h: usize, xs: usize, ys: usize) -> Self {
        Self::new_in(x0, y0, w, h, xs, ys, Default::default())
    }

    /// The samples of the region of `w` x `h` pixels from (x0, y0), at
    /// `xs` x `ys` a pixel, in the buffers of an earlier region's (see
    /// [`Samples::into_buffers`]): every value is written, so they are not
    /// cleared first, and a bucket's megabyte of positions is neither
    /// allocated (fresh pages for the kernel to fault in) nor zeroed.
    /// (Inlined into the bucket's loop, whose AVX2 copy vectorizes the
    /// hash's 32-bit products: the x86-64 baseline has no such
    /// instruction.)
    #[inline(always)]
    fn new_in(x0: i64, y0: i64, w: usize, h: usize, xs: usize, ys: usize, [mut pos_x, mut pos_y, mut lane_x, mut lane_y]: [Vec<f32>; 4]) -> Self {
        let ns = xs * ys;
        let mut s = Samples {
            x0,
            y0,
            w,
            h,
            ns,
            pos_x: Vec::new(),
            pos_y: Vec::new(),
            lane_x: Vec::new(),
            lane_y: Vec::new(),
        };
        let n = w * h * ns;
        let lanes = if ns <= LANES { w * h * LANES } else { 0 };
        for (v, n) in [(&mut pos_x, n), (&mut pos_y, n), (&mut lane_x, lanes), (&mut lane_y, lanes)] {
            v.resize(n, 0.0);
        }
        // The positions `jittered` defines, pixel by pixel, over its samples
        // in one loop of plain arithmetic (vector code): the same values.
        let strata: Vec<(f32, f32, u32)> = (0..ns).map(|k| ((k % xs) as f32, (k / xs) as f32, (k as u32).wrapping_mul(HASH_S))).collect();
        let (fx, fy) = (xs as f32, ys as f32);
        for py in y0..y0 + h as i64 {
            for px in x0..x0 + w as i64 {
                let p = s.pixel(px, py);
                let (xs_, ys_) = (&mut pos_x[p * ns..(p + 1) * ns], &mut pos_y[p * ns..(p + 1) * ns]);
                let base = hash_base(px as u32, py as u32);
                let (pxf, pyf) = (px as f32, py as f32);
                for (k, &(sx, sy, hs)) in strata.iter().enumerate() {
                    xs_[k] = pxf + (sx + hash_finish(base ^ hs)) / fx;
                    ys_[k] = pyf + (sy + hash_finish(base ^ hs ^ HASH_AXIS)) / fy;
                }
                if lanes > 0 {
                    let l0 = p * LANES;
                    for k in 0..ns {
                        lane_x[l0 + k] = xs_[k] - pxf;
                        lane_y[l0 + k] = ys_[k] - pyf;
                    }
                    lane_x[l0 + ns..l0 + LANES].fill(0.0);
                    lane_y[l0 + ns..l0 + LANES].fill(0.0);
                }
            }
        }
        (s.pos_x, s.pos_y, s.lane_x, s.lane_y) = (pos_x, pos_y, lane_x, lane_y);
        s
    }

    /// The buffers, for the next region's [`Samples::new_in`].
    fn into_buffers(self) -> [Vec<f32>; 4] {
        [self.pos_x, self.pos_y, self.lane_x, self.lane_y]
    }

    /// Raster position of sample `s` of pixel (px, py) (inside the region).
    #[inline]
    fn position(&self, px: i64, py: i64, s: usize) -> (f32, f32) {
        self.at(self.index(px, py, s))
    }

    /// Raster position of the sample with index `i`.
    #[inline]
    fn at(&self, i: usize) -> (f32, f32) {
        (self.pos_x[i], self.pos_y[i])
    }

    /// Index of pixel (px, py) of the region.
    #[inline]
    fn pixel(&self, px: i64, py: i64) -> usize {
        (py - self.y0) as usize * self.w + (px - self.x0) as usize
    }

    #[inline]
    fn index(&self, px: i64, py: i64, s: usize) -> usize {
        (((py - self.y0) as usize * self.w) + (px - self.x0) as usize) * self.ns + s
    }
}

/// Asks the CPU to bring `x` into the cache (a hint: it changes nothing
/// else).
#[inline(always)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: PREFETCHT0 only hints the cache. It reads no memory
    // architecturally, cannot fault (on any address), and has no effect the
    // program can observe; `x` is besides a live reference. SSE, which the
    // instruction needs, is part of the x86-64 baseline.
    #[allow(unsafe_code)]
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((x as *const T).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

// The bucket's hot loops, compiled twice: for the x86-64 baseline and with
// AVX2 and FMA, picked at run time by what the CPU has. Each method below
// calls its `_mv` function, whose copies inline the method's `_body` (and
// the small helpers marked `inline(always)`) with their own instruction
// set: wider vectors and three-operand forms, 8% less CPU on the seed frame.
// The pixels are the same bit for bit: Rust never fuses a multiply and an
// add by itself, and this code calls no `mul_add`.
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn process_all_mv<'a>(st: &mut BucketState<'a>, prims: &[&PrimInstance]) {
    st.process_all_body(prims)
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn composite_upto_mv<'a>(st: &mut BucketState<'a>, end: usize) {
    st.composite_upto_body(end)
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn shade_and_sample_mv<'a>(st: &mut BucketState<'a>, prim: &PrimInstance, grid: Grid) {
    st.shade_and_sample_body(prim, grid)
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn sample_grid_mv<'a>(st: &mut BucketState<'a>, prim: &PrimInstance, grid: &Grid, sh: &Shaded, raster: &[Vec3], cull: bool) {
    st.sample_grid_body(prim, grid, sh, raster, cull)
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn any_visible_micropolygon_mv<'a>(st: &BucketState<'a>, grid: &Grid, raster: &[Vec3]) -> bool {
    st.any_visible_micropolygon_body(grid, raster)
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn mark_outline_mv<'a>(st: &mut BucketState<'a>, grid: &Grid, raster: &[Vec3], winding: &[i8]) {
    st.mark_outline_body(grid, raster, winding)
}

#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn bucket_window_mv<'a>(st: &mut BucketState<'a>, surf: &dyn crate::prim::Surface, piece: &Piece, prim: &PrimInstance, n: (usize, usize), rect: &Rect) -> [usize; 4] {
    st.bucket_window_body(surf, piece, prim, n, rect)
}

/// Sets a pixel's farthest and nearest opaque depths from its samples'
/// (the farthest no deeper than `layers_z`, where its layers hide every
/// sample: see [`Layers`]).
fn update_pixel_max(opaque_z: &[f32], layers_z: &[f32], pixel_max_z: &mut [f32], pixel_min_z: &mut [f32], pixel: usize, ns: usize) {
    let zs = &opaque_z[pixel * ns..(pixel + 1) * ns];
    pixel_max_z[pixel] = zs.iter().copied().fold(f32::NEG_INFINITY, f32::max).min(layers_z[pixel]);
    pixel_min_z[pixel] = zs.iter().copied().fold(f32::INFINITY, f32::min);
}

/// Bucket-local state while its primitives are processed.
struct BucketState<'a> {
    samples: Samples,
    region: Rect,
    /// The bucket's depth bins of points and its per-sample and per-pixel
    /// arrays (see [`Scratch`]).
    buf: Scratch,
    settings: &'a HiderSettings<'a>,
    camera: &'a Camera,
    stats: &'a Stats,
    /// The primitive being processed.
    prim_id: u32,
    /// Visible points made in this bucket.
    points: u64,
    /// Serial of the grid being sampled.
    grid_serial: u32,
    /// Slots of a pixel's samples (see [`Hit`]).
    slots: usize,
    /// How depths map to the bins of `buf.bins` (see [`Bins`]).
    bins: Bins,
    /// The transmittance at or below which a pixel's [`Layers`] make every
    /// sample opaque enough.
    layers_cut: f32,
}

/// A bucket's buffers, which its worker's next bucket takes over (emptied
/// and refilled: together a few MB, which allocated anew would be fresh
/// pages to fault in and clear), so that a frame allocates them once per
/// worker.
#[derive(Default)]
struct Scratch {
    /// The visible points waiting to be composited, by depth (see
    /// [`Bins`]): per bin, the chunks of `store` holding its points.
    bins: Vec<Bin>,
    /// The points, in chunks of [`CHUNK`].
    store: Vec<Hit>,
    /// Chunks of `store` free for reuse.
    free: Vec<u32>,
    /// The points' records, in chunks of [`REC_CHUNK`] (see
    /// [`Scratch::push_rec`]): the chunks filled, in order, each with the
    /// farthest bin of a point naming one of its records; those free for
    /// reuse; the chunk being filled, its records so far and its farthest
    /// bin.
    recs: Vec<Rec>,
    rec_filled: std::collections::VecDeque<(u32, u32)>,
    rec_free: Vec<u32>,
    rec_chunk: u32,
    rec_fill: usize,
    rec_bin: u32,
    /// Scratch for sorting a bin's points: their keys (depth, arrival),
    /// pixel by pixel; per pixel the last of its points (`u32::MAX` when
    /// none) with `next` chaining them, and the pixels they reach.
    keys: Vec<u64>,
    /// The bin's points' depth keys, read with their pixels in one pass,
    /// and the points themselves, copied out of `store` in that pass: the
    /// compositing reads them in sort order, all over the copy (just
    /// written, in sequence, and the size of the bin) instead of all over
    /// the bin's chunks of the store.
    zkeys: Vec<u32>,
    local: Vec<Hit>,
    pix_head: Vec<u32>,
    next: Vec<u32>,
    touched: Vec<u32>,
    /// Nearest opaque depth per sample.
    opaque_z: Vec<f32>,
    /// Farthest of the samples' opaque depths, per pixel (no deeper than
    /// `layers_z`).
    pixel_max_z: Vec<f32>,
    /// Per pixel: the transmittance of the layers it has taken, by depth
    /// (see [`Layers`]); the depth behind which they hide every sample
    /// (infinity until they do); and the layer the grid being sampled
    /// leaves in it, counted when the grid is done (see
    /// [`BucketState::note_layer`]), with the pixels that have one.
    layer_gates: Vec<LayerGate>,
    layers: Vec<Layers>,
    layers_z: Vec<f32>,
    layer_notes: Vec<LayerNote>,
    noted: Vec<u32>,
    /// The nearest opaque depth over each pixel's samples: a point in
    /// front of it is hidden at none of them.
    pixel_min_z: Vec<f32>,
    /// Per sample: what has been composited so far (front to back); valid
    /// for the pixels marked in `acc_live` (see [`touch_acc`]).
    acc: Vec<Acc>,
    acc_live: Vec<bool>,
    /// Per pixel: its pending run of points covering all its samples.
    segs: Vec<Seg>,
    /// Per pixel and group of 64 samples: those opaque enough
    /// (`othreshold`), which later points no longer change.
    done: Vec<u64>,
    /// The grid being sampled: its fragments per pixel, merged (see
    /// [`BucketState::merge_frag`]) and stored when the grid is done.
    merged: Vec<Merged>,
    /// Per pixel of the region: the first of its merged fragments
    /// (`u32::MAX` when none), chained by `Merged::next`.
    merged_head: Vec<u32>,
    /// Per pixel of the region: the serial of the last grid whose outline
    /// reaches it (see [`BucketState::mark_outline`]).
    outline: Vec<u32>,
    /// Buffers of [`BucketState::bucket_window`]: a grid's lattice.
    lattice_u: Vec<f32>,
    lattice_v: Vec<f32>,
    lattice: Vec<Vec3>,
    lattice_raster: Vec<Vec3>,
    /// Per-grid buffers of [`BucketState::sample_grid`].
    behind: Vec<bool>,
    shapes: Vec<Option<MpShape>>,
    winding: Vec<i8>,
    /// The composited samples and the filter's scratch (see
    /// [`render_bucket`]).
    values: Vec<SampleValue>,
    filter: FilterScratch,
    /// The buffers of the bucket's [`Samples`].
    sample_buffers: [Vec<f32>; 4],
}

impl Scratch {
    /// Empties the buffers for a bucket of `npix` pixels of `ns` samples.
    fn reset(&mut self, npix: usize, ns: usize) {
        let n = npix * ns;
        refill(&mut self.opaque_z, n, f32::INFINITY);
        refill(&mut self.pixel_max_z, npix, f32::INFINITY);
        refill(&mut self.pixel_min_z, npix, f32::INFINITY);
        refill(&mut self.layer_gates, npix, LayerGate::default());
        // (Set when first used: see [`Layers`] and [`touch_acc`].)
        at_least(&mut self.layers, npix);
        refill(&mut self.layers_z, npix, f32::INFINITY);
        refill(&mut self.layer_notes, npix, LayerNote::default());
        self.noted.clear();
        at_least(&mut self.acc, n);
        refill(&mut self.acc_live, npix, false);
        refill(&mut self.segs, npix, Seg::default());
        refill(&mut self.done, npix * ns.div_ceil(64), 0);
        refill(&mut self.merged_head, npix, u32::MAX);
        refill(&mut self.pix_head, npix, u32::MAX);
        refill(&mut self.outline, npix, 0);
        self.free_recs();
    }

    /// Stores a record, gives its index. The points stored name a record
    /// of the chunk being filled (see [`BucketState::add_frag`]): its
    /// farthest bin is known when it is left, and it is free once the bins
    /// before `cursor` (those composited) hold it. Chunks are freed in the
    /// order they were filled, which keeps a few longer than needed and
    /// costs nothing per point.
    #[inline(always)]
    fn push_rec(&mut self, rec: &Rec, cursor: usize) -> u32 {
        if self.rec_fill == REC_CHUNK || self.rec_chunk == NO_REC {
            if self.rec_chunk != NO_REC {
                self.rec_filled.push_back((self.rec_chunk, self.rec_bin));
            }
            while let Some(&(c, bin)) = self.rec_filled.front() {
                if bin as usize >= cursor {
                    break;
                }
                self.rec_free.push(c);
                self.rec_filled.pop_front();
            }
            self.rec_chunk = self.rec_free.pop().unwrap_or_else(|| {
                let n = self.recs.len() / REC_CHUNK;
                self.recs.resize((n + 1) * REC_CHUNK, Rec::default());
                n as u32
            });
            self.rec_fill = 0;
            self.rec_bin = 0;
        }
        let id = self.rec_chunk as usize * REC_CHUNK + self.rec_fill;
        self.recs[id] = *rec;
        self.rec_fill += 1;
        id as u32
    }

    /// Every record free (once every point is composited).
    fn free_recs(&mut self) {
        self.rec_filled.clear();
        self.rec_free.clear();
        self.rec_free.extend((0..(self.recs.len() / REC_CHUNK) as u32).rev());
        self.rec_chunk = NO_REC;
        self.rec_fill = 0;
        self.rec_bin = 0;
    }
}

/// `v` with at least `n` elements (any added are defaults), for scratch
/// whose first `n` are written before they are read: not cleared first.
fn at_least<T: Clone + Default>(v: &mut Vec<T>, n: usize) {
    if v.len() < n {
        v.resize(n, T::default());
    }
}

/// `v` emptied and refilled with `n` copies of `x`, keeping its buffer.
fn refill<T: Clone>(v: &mut Vec<T>, n: usize, x: T) {
    v.clear();
    v.resize(n, x);
}

/// What the micropolygons of one grid leave in one pixel, merged: the
/// samples they cover and the sums of their centroid values, weighted by
/// sample count.
#[derive(Clone, Copy)]
struct Merged {
    pixel: u32,
    next: u32,
    mask: u64,
    n: f32,
    z: f32,
    c: Vec3,
    o: Vec3,
    /// Depth range of the micropolygons merged in.
    zlo: f32,
    zhi: f32,
    /// Their winding on screen (the two sides of a fold never merge).
    front: bool,
}

/// A sample's composite of the visible points already known to be final
/// (channels in four lanes, the fourth unused, so that compositing a
/// point is one vector operation per quantity). One cache line: the
/// samples' accumulators outgrow the caches, and compositing a point
/// touches all of one.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Acc {
    c: [f32; 4],
    a: [f32; 4],
    trans: [f32; 4],
    /// Depth of the first point composited.
    z: f32,
    /// The last point composited.
    last: Last,
}

impl Default for Acc {
    fn default() -> Self {
        Acc { c: [0.0; 4], a: [0.0; 4], trans: [1.0; 4], z: f32::INFINITY, last: Last::NONE }
    }
}

/// The last point composited into a sample (or into all of a pixel's):
/// its primitive, depth range and winding, to count the overlap of
/// neighbouring micropolygons once.
#[derive(Clone, Copy)]
struct Last {
    /// The primitive and winding: `prim << 1 | front` (a bucket's list
    /// holds far fewer than 2^31 primitives).
    side: u32,
    zlo: f32,
    zhi: f32,
}

impl Last {
    const NONE: Last = Last { side: u32::MAX, zlo: f32::INFINITY, zhi: f32::NEG_INFINITY };

    #[inline(always)]
    fn of(h: &Rec) -> Last {
        Last { side: h.side, zlo: h.zlo, zhi: h.zhi }
    }

    /// Whether `h` repeats this point: of the same primitive, of the same
    /// winding and a depth range that meets this one's (within `eps`), it
    /// is the overlap of neighbouring micropolygons (two grids' along the
    /// edge they share, or two that both hold a pixel's centre).
    #[inline(always)]
    fn repeated_by(&self, h: &Rec) -> bool {
        h.side == self.side && ranges_meet((h.zlo, h.zhi), (self.zlo, self.zhi), meet_eps(h.zhi))
    }
}

/// The tolerance within which two micropolygons' depth ranges, the farther
/// end at `zhi`, meet (for merging a grid's points and for the duplicate
/// test, which must agree).
#[inline(always)]
fn meet_eps(zhi: f32) -> f32 {
    1e-5 * zhi.abs().max(1.0)
}

/// Whether depth ranges `a` and `b` meet within `eps`.
#[inline(always)]
fn ranges_meet(a: (f32, f32), b: (f32, f32), eps: f32) -> bool {
    a.0 <= b.1 + eps && a.1 >= b.0 - eps
}

/// Composites a layer of colour `colour`, alpha `alpha` and transmittance
/// `clear` behind the colour `c`, alpha `a` and transmittance `t` composited
/// so far (front to back; per channel, the fourth lane unused).
#[inline(always)]
fn composite_behind(c: &mut [f32; 4], a: &mut [f32; 4], t: &mut [f32; 4], (colour, alpha, clear): (&[f32; 4], &[f32; 4], &[f32; 4])) {
    for k in 0..4 {
        c[k] += t[k] * colour[k];
        a[k] += t[k] * alpha[k];
        t[k] *= clear[k];
    }
}

/// A pixel's pending composite of the points that cover all its samples
/// alike (see [`BucketState::composite_upto`]): a run of such points
/// composites into this one value, front to back, and the run into each of
/// the pixel's samples only when it ends — at a point that covers only some
/// samples, when a sample may have become opaque enough, or at the end of
/// the bucket. Compositing is associative: the run's colour `c`, alpha `a`
/// and transmittance `t` do to a sample what its points one by one would
/// (up to rounding), and most points of glow-like layers cover their whole
/// pixel, so they cost one vector operation instead of one per sample (and
/// touch this instead of the samples' accumulators, which outgrow the
/// cache).
#[derive(Clone, Copy)]
struct Seg {
    c: [f32; 4],
    a: [f32; 4],
    t: [f32; 4],
    /// Per channel, at most the transmittance of every sample of the pixel
    /// not yet opaque enough: no sample can become opaque enough by the run
    /// while `tmin * t` is above the limit in some channel.
    tmin: [f32; 4],
    /// Depths of the run's first and last points.
    zfirst: f32,
    zlast: f32,
    /// The last point composited into every sample not yet opaque enough
    /// (valid while `uniform`).
    last: Last,
    /// Whether a run is pending.
    active: bool,
    /// Whether every sample not yet opaque enough had `last` as its last
    /// point before the run: then a point covering the pixel takes the
    /// duplicate test once, against these, and may join the run.
    uniform: bool,
}

impl Default for Seg {
    fn default() -> Self {
        Seg {
            c: [0.0; 4],
            a: [0.0; 4],
            t: [1.0; 4],
            tmin: [1.0; 4],
            zfirst: f32::INFINITY,
            zlast: f32::INFINITY,
            last: Last::NONE,
            active: false,
            uniform: true,
        }
    }
}

/// Composites pixel `p`'s pending run ([`Seg`]) into its samples not yet
/// opaque enough (`ns <= 64`: one group), marks those that now are, and
/// ends the run; gives whether an opaque depth changed.
#[inline(always)]
fn flush_seg(buf: &mut Scratch, p: usize, ns: usize, limit: &[f32; 4]) -> bool {
    if !buf.segs[p].active {
        return false;
    }
    touch_acc(buf, p, ns);
    let seg = &mut buf.segs[p];
    let full = u64::MAX >> (64 - ns);
    let base = p * ns;
    let mut m = full & !buf.done[p];
    let mut tmin = [f32::INFINITY; 4];
    let mut opaque = false;
    while m != 0 {
        let bit = m.trailing_zeros() as usize;
        m &= m - 1;
        let s = base + bit;
        let acc = &mut buf.acc[s];
        if acc.z == f32::INFINITY {
            acc.z = seg.zfirst;
        }
        composite_behind(&mut acc.c, &mut acc.a, &mut acc.trans, (&seg.c, &seg.a, &seg.t));
        acc.last = seg.last;
        if (0..4).all(|k| acc.trans[k] <= limit[k]) {
            buf.done[p] |= 1 << bit;
            if seg.zlast < buf.opaque_z[s] {
                buf.opaque_z[s] = seg.zlast;
                opaque = true;
            }
        } else {
            tmin = std::array::from_fn(|k| tmin[k].min(acc.trans[k]));
        }
    }
    seg.tmin = tmin;
    seg.active = false;
    seg.uniform = true;
    opaque
}

/// Readies pixel `p`'s sample accumulators for compositing: they are set
/// to nothing composited when the bucket first composites into them, not
/// when it starts, so that they are written once, just before they are
/// used (they outgrow the caches: clearing them all first costs a pass
/// over them that the first composite then repeats).
#[inline(always)]
fn touch_acc(buf: &mut Scratch, p: usize, ns: usize) {
    if !buf.acc_live[p] {
        buf.acc[p * ns..(p + 1) * ns].fill(Acc::default());
        buf.acc_live[p] = true;
    }
}

/// Per channel, the least transmittance of pixel `p`'s samples not yet
/// opaque enough (`ns <= 64`).
#[inline(always)]
fn live_tmin(buf: &Scratch, p: usize, ns: usize) -> [f32; 4] {
    if !buf.acc_live[p] {
        return Acc::default().trans;
    }
    let full = u64::MAX >> (64 - ns);
    let mut m = full & !buf.done[p];
    let mut tmin = [f32::INFINITY; 4];
    while m != 0 {
        let bit = m.trailing_zeros() as usize;
        m &= m - 1;
        let acc = &buf.acc[p * ns + bit];
        tmin = std::array::from_fn(|k| tmin[k].min(acc.trans[k]));
    }
    tmin
}

/// Visible points per chunk of a bucket's point store.
const CHUNK: usize = 64;

/// The most depth bins a bucket has.
const MAX_BINS: usize = 4096;

/// Depth keys ([`depth_key`]) that differ only in this many low bits share
/// a bin: a bin spans 2^-10 of its depth (more when the bucket's depth
/// range would need more than [`MAX_BINS`]).
const BIN_SHIFT: u32 = 13;

/// A bucket's visible points wait for compositing in bins by depth: bin `i`
/// holds the points whose [`depth_key`] shifted right by `shift` is
/// `base + i` (a constant fraction of their depth wide), those nearer than
/// the first bin in it and those farther than the last in that. When the
/// queue's front passes a bin's far edge no point can come in front of its
/// points any more: the bin is sorted (by pixel, then depth, then arrival:
/// its points are chained per pixel, then each pixel's few are sorted) and
/// composited, and its chunks are freed. So every sample composites its
/// points front to back, as soon as the front has passed them (and samples
/// that become opaque cull what lies behind them at once), and a point is
/// written once, in sequence, into its bin, instead of into a list per
/// pixel scattered over memory.
#[derive(Clone, Copy, Default)]
struct Bins {
    base: u32,
    shift: u32,
    /// Bins in use.
    n: usize,
    /// The first bin not yet composited (points that arrive nearer still go
    /// here).
    cursor: usize,
}

impl Bins {
    /// Bins over depths `lo..=hi` (clamped to the clipping range).
    fn new(lo: f32, hi: f32, near: f32, far: f32) -> Self {
        let (lo, hi) = (lo.max(near), hi.min(far));
        // (Also when either is NaN.)
        if lo.partial_cmp(&hi).is_none_or(|o| o == std::cmp::Ordering::Greater) {
            return Bins { base: 0, shift: 31, n: 1, cursor: 0 };
        }
        let (klo, khi) = (depth_key(lo), depth_key(hi));
        let mut shift = BIN_SHIFT;
        while ((khi >> shift) - (klo >> shift)) as usize >= MAX_BINS {
            shift += 1;
        }
        Bins { base: klo >> shift, shift, n: ((khi >> shift) - (klo >> shift)) as usize + 1, cursor: 0 }
    }

    /// The bin a point at depth `z` goes to.
    #[inline]
    fn of(&self, z: f32) -> usize {
        let i = ((depth_key(z) >> self.shift).saturating_sub(self.base) as usize).min(self.n - 1);
        i.max(self.cursor)
    }

    /// The nearest depth that goes to bin `i` or a later one (for `i` in
    /// 1..n: a point at a depth of at least this is binned at `i` or after).
    #[inline]
    fn start(&self, i: usize) -> f32 {
        key_depth((self.base + i as u32) << self.shift)
    }

    /// Bins wholly nearer than `front` end before this one.
    #[inline]
    fn passed(&self, front: f32) -> usize {
        ((depth_key(front) >> self.shift).saturating_sub(self.base) as usize).min(self.n)
    }
}

/// The points of one depth bin: the chunks of the store that hold them, in
/// arrival order, the last one filled up to `len % CHUNK`; `tail`, the
/// store's slot for the next point (when `len % CHUNK` is not 0), so that
/// storing a point reads no chunk list.
#[derive(Default)]
struct Bin {
    chunks: Vec<u32>,
    len: usize,
    tail: usize,
}

/// Depth bins per slab of [`Layers`] (a power of two: a slab is 2^-7 of its
/// depth wide at the finest bins).
const SLAB_SHIFT: usize = 3;

/// Slabs a pixel's [`Layers`] tracks, from the first not yet composited.
const SLABS: usize = 16;

/// 0, 1, ... SLABS - 1.
const SLAB_INDEX: [i32; SLABS] = {
    let mut a = [0; SLABS];
    let mut i = 0;
    while i < SLABS {
        a[i] = i as i32;
        i += 1;
    }
    a
};

/// A pixel's layers not yet composited, for culling what they will hide
/// before it is stored. Compositing multiplies a sample's transmittance by
/// 1 - opacity of every point in front of it, in any order: so the product
/// over the points that cover all of a pixel's samples, in bins before a
/// given one, bounds the transmittance of every sample there, composited or
/// not. Once it is below `othreshold`'s limit every sample will be opaque
/// enough before that bin, and a point there would be composited into
/// none (see [`BucketState::count_layer`]).
///
/// The layers are counted by slabs of [`SLAB_SHIFT`] bins, those in the
/// [`SLABS`] slabs from `origin` on (farther ones are not counted): `front[i]`
/// is the product over the layers in slabs before `origin + i`, `all` over
/// all of them.
///
/// Until their product falls to [`LAYER_GATE`] — most pixels of faint
/// glows never get there, and no slab can be hidden before — only the
/// product (`pre`) and the farthest slab (`far`) are kept: no slabs to move
/// and multiply per layer. Then the slabs start from what those two bound
/// (see [`BucketState::count_layer`]); `far` is `u32::MAX` from then on.
///
/// `pre` and `far` are kept apart from the slabs ([`LayerGate`]): most
/// pixels never leave them, and a layer counted there touches eight bytes
/// of the pixel, not the eighty of its slabs. The slabs are set whole when
/// a pixel starts them, so they need no clearing per bucket.
#[derive(Clone, Copy, Default)]
struct Layers {
    origin: u32,
    all: f32,
    front: [f32; SLABS],
}

/// The part of a pixel's [`Layers`] before it counts by slabs.
#[derive(Clone, Copy)]
struct LayerGate {
    pre: f32,
    far: u32,
}

impl Default for LayerGate {
    fn default() -> Self {
        LayerGate { pre: 1.0, far: 0 }
    }
}

/// The product of a pixel's layers above which they are counted without
/// their slabs (see [`Layers`]); at least the cut itself is used.
const LAYER_GATE: f32 = 0.5;

/// The layer a grid leaves in a pixel, until the grid is done: the grid's
/// serial, the bin of its farthest point there and the most transmittance
/// of any (see [`BucketState::note_layer`]).
#[derive(Clone, Copy, Default)]
struct LayerNote {
    serial: u32,
    bin: u32,
    clear: f32,
}

/// The most transmittance a point of opacity `o` leaves in any channel,
/// for [`BucketState::note_layer`]. Points of an opacity outside 0..=1
/// count as none (1): the bound, like the opaque-depth tests, takes no
/// point to raise a sample's transmittance.
#[inline(always)]
fn layer_clear(o: Vec3) -> f32 {
    if o.cmpge(Vec3::ZERO).all() && o.cmple(Vec3::ONE).all() {
        (Vec3::ONE - o).max_element()
    } else {
        1.0
    }
}

/// The inverse of [`depth_key`].
#[inline]
fn key_depth(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & 0x7fff_ffff } else { !k })
}

const MAX_SPLIT_DEPTH: u32 = 28;

/// Spheres up to this radius in pixels (times the square root of their
/// ShadingRate) are drawn as disks (see [`BucketState::tiny_sphere`]).
const DISK_RADIUS: f32 = 2.0;

/// Primitives whose raster bound is at most this many pixels across are
/// diced by their curvature too ([`MAX_TURN`]).
const SMALL_PRIMITIVE: f32 = 16.0;

/// The most a surface's normal turns across one micropolygon when dicing
/// by size alone would allow more (radians; 24 facets around a circle
/// keep 98.9% of its area).
const MAX_TURN: f32 = std::f32::consts::PI / 12.0;

/// Raster-space bound and depth range of a camera-space box; `None` if the
/// box lies wholly outside the clipping range, `Some(None)` if it crosses
/// the eye plane (no finite raster bound).
pub(crate) fn raster_bound(camera: &Camera, b: &Bound3) -> Option<Option<(Rect, f32, f32)>> {
    if b.is_empty() || b.max.z < camera.near || b.min.z > camera.far {
        return None;
    }
    if camera.is_perspective() && b.min.z < camera.near.max(1e-6) {
        return Some(None);
    }
    let mut r = Rect { x0: f32::INFINITY, y0: f32::INFINITY, x1: f32::NEG_INFINITY, y1: f32::NEG_INFINITY };
    for c in b.corners() {
        let p = camera.raster(c);
        r.x0 = r.x0.min(p.x);
        r.x1 = r.x1.max(p.x);
        r.y0 = r.y0.min(p.y);
        r.y1 = r.y1.max(p.y);
    }
    Some(Some((r, b.min.z, b.max.z)))
}

impl<'a> BucketState<'a> {
    /// Farthest opaque depth over the pixels of `r` (infinity if any
    /// sample there is still open).
    #[inline(always)]
    fn max_opaque_z(&self, r: &Rect) -> f32 {
        let s = &self.samples;
        let px0 = ifloor(r.x0).max(s.x0);
        let px1 = iceil(r.x1).min(s.x0 + s.w as i64);
        let py0 = ifloor(r.y0).max(s.y0);
        let py1 = iceil(r.y1).min(s.y0 + s.h as i64);
        let mut m = f32::NEG_INFINITY;
        for py in py0..py1 {
            let row = (py - s.y0) as usize * s.w;
            for px in px0..px1 {
                m = m.max(self.buf.pixel_max_z[row + (px - s.x0) as usize]);
                if m == f32::INFINITY {
                    return m;
                }
            }
        }
        m
    }

    /// Processes the bucket's primitives, all their pieces in one queue
    /// ordered by nearest depth, so that opaque surfaces are sampled before
    /// what they hide and the hidden pieces are culled before dicing.
    /// A primitive's id (for merging its duplicate points) is its index
    /// in `prims`, the bucket's list.
    fn process_all(&mut self, prims: &[&PrimInstance]) {
        process_all_mv(self, prims)
    }

    #[inline(always)]
    fn process_all_body(&mut self, prims: &[&PrimInstance]) {
        let mut queue = BinaryHeap::new();
        let mut seq = 0u64;
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for (i, &p) in prims.iter().enumerate() {
            if let Some((zmin, zmax)) = self.enqueue(&mut queue, &mut seq, i as u32, p, p.shape.clone(), p.piece, 0) {
                lo = lo.min(zmin);
                hi = hi.max(zmax);
            }
        }
        self.bins = Bins::new(lo, hi, self.camera.near, self.camera.far);
        let limit = self.trans_limit();
        self.layers_cut = limit[0].min(limit[1]).min(limit[2]).max(0.0) * 0.999;
        self.buf.bins.resize_with(self.bins.n.max(self.buf.bins.len()), Bin::default);
        while let Some(Reverse(w)) = queue.pop() {
            // Every point still to come lies at or behind this piece's
            // nearest depth (less the bounds' rounding margin): the bins
            // nearer than that are final.
            let front = w.zmin - 1e-4 * w.zmin.abs() - 1e-6;
            self.composite_upto(self.bins.passed(front));
            let prim = prims[w.prim as usize];
            if let Some(r) = &w.rect {
                if w.zmin > self.max_opaque_z(r) {
                    self.stats.occlusion_culled.fetch_add(1, Ordering::Relaxed);
                    continue;
                }
            }
            self.prim_id = w.prim;
            let Work { shape, piece, depth, .. } = w;
            let surf = shape.surface();
            let defaults = DiceDefaults { color: prim.attrs.color, opacity: prim.attrs.opacity, st: prim.attrs.st };
            if let Some(grid) = surf.dice_points(&prim.camera_from_object, &defaults) {
                // Point sets dice straight to points; big sets split first.
                if grid.len() > self.settings.grid_size * 16 && depth < MAX_SPLIT_DEPTH {
                    if let Split::Shapes(v) = surf.split(&piece, true) {
                        for s in v {
                            self.enqueue(&mut queue, &mut seq, w.prim, prim, s, Piece::WHOLE, depth + 1);
                        }
                        continue;
                    }
                }
                self.shade_and_sample(prim, grid);
                continue;
            }
            if let Some(grid) = self.tiny_sphere(&shape, &piece, prim, &defaults) {
                self.shade_and_sample(prim, grid);
                continue;
            }
            if let Some(caps) = self.sphere_caps(&shape, &piece, prim) {
                for c in caps {
                    self.enqueue(&mut queue, &mut seq, w.prim, prim, Arc::new(Shape::SphereCap(Box::new(c))), Piece::WHOLE, depth + 1);
                }
                continue;
            }
            // A cap is diced whole at the rate found for its sphere, the
            // same for both caps, whose edges then meet vertex for vertex.
            let cap = match &*shape {
                Shape::SphereCap(c) => Some(c.n),
                _ => None,
            };
            let (nu, nv, split_u) = match (cap, w.rect) {
                (Some(n), _) => (n, n, true),
                (None, None) => (0, 0, depth % 2 == 0),
                (None, Some(_)) => self.dice_rate(surf, &piece, prim),
            };
            let too_big = cap.is_none() && (nu == 0 || (nu - 1) * (nv - 1) > self.settings.grid_size);
            if too_big && depth < MAX_SPLIT_DEPTH {
                match surf.split(&piece, split_u) {
                    Split::Pieces(ps) => {
                        for p in ps {
                            self.enqueue(&mut queue, &mut seq, w.prim, prim, shape.clone(), p, depth + 1);
                        }
                    }
                    Split::Shapes(ss) => {
                        for s in ss {
                            self.enqueue(&mut queue, &mut seq, w.prim, prim, s, Piece::WHOLE, depth + 1);
                        }
                    }
                }
                continue;
            }
            let (nu, nv) = if nu == 0 { (2, 2) } else { (nu, nv) };
            let window = match w.rect {
                Some(r) => self.bucket_window(surf, &piece, prim, (nu, nv), &r),
                None => [0, nu, 0, nv],
            };
            let grid = dice_window(surf, &piece, nu, nv, window, &defaults);
            self.shade_and_sample(prim, grid);
        }
    }

    /// Composites the bins before bin `end` (see [`Bins`]), each sorted by
    /// pixel, then depth, then arrival: every sample takes its points front
    /// to back. Samples that become opaque enough (`othreshold`) take
    /// nothing more and hide everything behind them, which the queue then
    /// culls — `othreshold` turns hundreds of faint layers into occlusion.
    fn composite_upto(&mut self, end: usize) {
        composite_upto_mv(self, end)
    }

    #[inline(always)]
    fn composite_upto_body(&mut self, end: usize) {
        let ns = self.samples.ns;
        let groups = ns.div_ceil(64);
        let limit = self.trans_limit();
        // Runs of points covering a whole pixel ([`Seg`]) when a pixel's
        // samples are one group.
        let runs = groups == 1;
        let slots = self.slots;
        let full = if runs { u64::MAX >> (64 - ns) } else { u64::MAX };
        while self.bins.cursor < end {
            let b = self.bins.cursor;
            self.bins.cursor += 1;
            let bin = std::mem::take(&mut self.buf.bins[b]);
            if bin.len == 0 {
                self.buf.bins[b] = bin;
                continue;
            }
            let buf = &mut self.buf;
            // The bin's points by pixel (a list per pixel, through `next`),
            // then each pixel's by depth and arrival: only the order within
            // a pixel matters, and a pixel holds a few of a bin's points.
            // (`local`: the points, by arrival.)
            // (The scratch arrays are made at least the bin's size first, not
            // cleared, and written through slices: no capacity test per
            // point.)
            let n = bin.len;
            // (`touched[..nt]`: the pixels reached, written whether new or
            // not and kept when new, which a branch predictor cannot tell.)
            let mut touched = std::mem::take(&mut buf.touched);
            at_least(&mut touched, n);
            let mut nt = 0;
            let (mut zkeys, mut local, mut next) = (std::mem::take(&mut buf.zkeys), std::mem::take(&mut buf.local), std::mem::take(&mut buf.next));
            at_least(&mut zkeys, n);
            at_least(&mut local, n);
            at_least(&mut next, n);
            let pix_head = &mut buf.pix_head[..];
            for (c, &chunk) in bin.chunks.iter().enumerate() {
                let (first, lo) = (chunk as usize * CHUNK, c * CHUNK);
                let m = CHUNK.min(n - lo);
                let hits = buf.store[first..first + m].iter();
                let out = zkeys[lo..lo + m].iter_mut().zip(local[lo..lo + m].iter_mut().zip(&mut next[lo..lo + m]));
                for (k, (h, (zk, (copy, nx)))) in hits.zip(out).enumerate() {
                    let p = slot_pixel(h.slot, slots);
                    *zk = depth_key(h.z);
                    *copy = *h;
                    let head = std::mem::replace(&mut pix_head[p], (lo + k) as u32);
                    touched[nt] = p as u32;
                    nt += usize::from(head == u32::MAX);
                    *nx = head;
                }
            }
            let mut keys = std::mem::take(&mut buf.keys);
            at_least(&mut keys, n);
            let mut w = 0;
            for &p in &touched[..nt] {
                let start = w;
                let mut i = std::mem::replace(&mut pix_head[p as usize], u32::MAX);
                while i != u32::MAX {
                    let z = zkeys[i as usize];
                    keys[w] = (u64::from(z) << 32) | u64::from(i);
                    w += 1;
                    i = next[i as usize];
                }
                if w - start > 1 {
                    keys[start..w].sort_unstable();
                }
            }
            (buf.zkeys, buf.next) = (zkeys, next);
            buf.touched = touched;
            let mut opaque_pixel = u32::MAX;
            // (Every point is in one pixel's list: `keys[..n]` is written
            // whole.)
            debug_assert_eq!(w, n);
            let sorted = &keys[..n];
            for (j, &k) in sorted.iter().enumerate() {
                // The point eight ahead fetched early, and for the point
                // four ahead (which has arrived by now) its pixel's run,
                // and its samples when it covers only some: the bin's
                // points are read in sort order (scattered over the copy)
                // and their pixels are spread over the bucket.
                if let Some(&ahead) = sorted.get(j + 8) {
                    prefetch(&local[ahead as u32 as usize]);
                }
                if let Some(&ahead) = sorted.get(j + 4) {
                    let a = &local[ahead as u32 as usize];
                    let ap = slot_pixel(a.slot, slots);
                    prefetch(&buf.recs[a.rec as usize]);
                    prefetch(&buf.segs[ap]);
                    if !runs || u64::from(a.mask) != full {
                        prefetch(&buf.acc[ap * ns]);
                    }
                }
                let h = local[k as u32 as usize];
                let r = buf.recs[h.rec as usize];
                // The point's pixel and its samples in their group of 64.
                let (p, group, hmask) = slot_samples(h.slot, h.mask, slots);
                let hp = p as u32;
                if hp != opaque_pixel && opaque_pixel != u32::MAX {
                    update_pixel_max(&buf.opaque_z, &buf.layers_z, &mut buf.pixel_max_z, &mut buf.pixel_min_z, opaque_pixel as usize, ns);
                    opaque_pixel = u32::MAX;
                }
                let g = p * groups + group;
                let base = p * ns + group * 64;
                // Samples already opaque enough take nothing more.
                let mut m = hmask & !buf.done[g];
                if m == 0 {
                    continue;
                }
                let colour = [r.c[0], r.c[1], r.c[2], 0.0];
                let alpha = if r.matte { [0.0; 4] } else { [r.o[0], r.o[1], r.o[2], 0.0] };
                let clear = [1.0 - r.o[0], 1.0 - r.o[1], 1.0 - r.o[2], 1.0];
                if runs {
                    let seg = &mut buf.segs[p];
                    if hmask == full && (seg.active || seg.uniform) {
                        // The point covers the pixel, and every live sample
                        // last took the same point: the duplicate test is
                        // the pixel's, and the point joins the run.
                        if seg.last.repeated_by(&r) {
                            continue;
                        }
                        if !seg.active {
                            (seg.active, seg.c, seg.a, seg.t, seg.zfirst) = (true, [0.0; 4], [0.0; 4], [1.0; 4], h.z);
                        }
                        composite_behind(&mut seg.c, &mut seg.a, &mut seg.t, (&colour, &alpha, &clear));
                        (seg.last, seg.zlast) = (Last::of(&r), h.z);
                        // A sample may be opaque enough now: end the run
                        // here, so that it culls what lies behind at once.
                        if (0..4).all(|k| seg.tmin[k] * seg.t[k] <= limit[k]) && flush_seg(buf, p, ns, &limit) {
                            opaque_pixel = hp;
                        }
                        continue;
                    }
                    if flush_seg(buf, p, ns, &limit) {
                        opaque_pixel = hp;
                    }
                    m = hmask & !buf.done[g];
                }
                // Whether every live sample takes the point (so that they
                // all have it as their last), and whether one became
                // opaque enough (so that the pixel's `tmin` is found anew).
                let mut all_took = m == full & !buf.done[g];
                let mut newly_done = false;
                let mut tmin = if runs { buf.segs[p].tmin } else { [0.0; 4] };
                touch_acc(buf, p, ns);
                while m != 0 {
                    let bit = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let s = base + bit;
                    let acc = &mut buf.acc[s];
                    // The overlap of neighbouring micropolygons counts once.
                    if acc.last.repeated_by(&r) {
                        all_took = false;
                        continue;
                    }
                    if acc.z == f32::INFINITY {
                        acc.z = h.z;
                    }
                    composite_behind(&mut acc.c, &mut acc.a, &mut acc.trans, (&colour, &alpha, &clear));
                    acc.last = Last::of(&r);
                    if (0..4).all(|k| acc.trans[k] <= limit[k]) {
                        buf.done[g] |= 1 << bit;
                        newly_done = true;
                        if h.z < buf.opaque_z[s] {
                            buf.opaque_z[s] = h.z;
                            opaque_pixel = hp;
                        }
                    } else {
                        tmin = std::array::from_fn(|k| tmin[k].min(acc.trans[k]));
                    }
                }
                if runs {
                    if newly_done {
                        tmin = live_tmin(buf, p, ns);
                    }
                    let seg = &mut buf.segs[p];
                    seg.tmin = tmin;
                    seg.uniform = all_took;
                    if all_took {
                        seg.last = Last::of(&r);
                    }
                }
            }
            buf.keys = keys;
            buf.local = local;
            if opaque_pixel != u32::MAX {
                update_pixel_max(&buf.opaque_z, &buf.layers_z, &mut buf.pixel_max_z, &mut buf.pixel_min_z, opaque_pixel as usize, ns);
            }
            let Bin { mut chunks, .. } = bin;
            buf.free.append(&mut chunks);
            buf.bins[b] = Bin { chunks, len: 0, tail: 0 };
        }
    }

    /// The transmittance at or below which a sample is opaque enough in
    /// every channel: 1 - trans >= othreshold, that is trans <= 1 -
    /// othreshold (the unused fourth lane always passes).
    fn trans_limit(&self) -> [f32; 4] {
        let t = self.settings.othreshold.to_array();
        [1.0 - t[0], 1.0 - t[1], 1.0 - t[2], f32::INFINITY]
    }

    /// Once the last bin is composited: ends every pixel's pending run of
    /// points ([`Seg`]) and gives the samples' values into `values` (by
    /// sample index), pixel by pixel, while the pixel's accumulators are
    /// in the cache.
    fn finish(&mut self, values: &mut Vec<SampleValue>) {
        let ns = self.samples.ns;
        let limit = self.trans_limit();
        let npix = self.samples.w * self.samples.h;
        let none = SampleValue::of(&Acc::default());
        values.clear();
        values.reserve(npix * ns);
        for p in 0..npix {
            if ns <= 64 {
                flush_seg(&mut self.buf, p, ns, &limit);
            }
            if self.buf.acc_live[p] {
                values.extend(self.buf.acc[p * ns..(p + 1) * ns].iter().map(SampleValue::of));
            } else {
                values.extend(std::iter::repeat_n(none, ns));
            }
        }
    }

    /// Bounds a piece and queues it, unless it is outside the bucket or
    /// the clipping range; gives its depth range when queued.
    #[allow(clippy::too_many_arguments)]
    fn enqueue(
        &self,
        queue: &mut BinaryHeap<Reverse<Work>>,
        seq: &mut u64,
        id: u32,
        prim: &PrimInstance,
        shape: Arc<Shape>,
        piece: Piece,
        depth: u32,
    ) -> Option<(f32, f32)> {
        let cb = shape.surface().bound(&piece).transform(&prim.camera_from_object).expand(prim.attrs.displacement_bound);
        let rb = raster_bound(self.camera, &cb)?;
        let (rect, zmin) = match rb {
            Some((r, zmin, _)) => {
                let g = &self.region;
                let reach = Rect { x0: g.x0 - REACH, y0: g.y0 - REACH, x1: g.x1 + REACH, y1: g.y1 + REACH };
                if !r.overlaps(&reach) {
                    return None;
                }
                (Some(r), zmin)
            }
            None => (None, cb.min.z),
        };
        *seq += 1;
        queue.push(Reverse(Work { zmin, seq: *seq, prim: id, shape, piece, depth, rect }));
        Some((zmin, cb.max.z))
    }

    /// A whole sphere of at most [`DISK_RADIUS`] pixels' radius (times
    /// the square root of its ShadingRate) as a one-point grid: a disk
    /// facing the camera, of the sphere's exact outline (two, front and
    /// back, when it is two-sided: seen through, it is two layers), shaded
    /// once each with the values of the sphere's middle. Diced, such a
    /// sphere is a handful of flat facets that cover much less than its
    /// disk (the seed's stars are spheres of about one pixel); and at
    /// ShadingRate 1 a few pixels' sphere is shaded a few times at most.
    fn tiny_sphere(&self, shape: &Shape, piece: &Piece, prim: &PrimInstance, defaults: &DiceDefaults) -> Option<Grid> {
        let Shape::Sphere(sphere) = shape else { return None };
        let whole = *piece == Piece::WHOLE
            && sphere.thetamax >= std::f32::consts::TAU
            && sphere.phimin <= -std::f32::consts::FRAC_PI_2
            && sphere.phimax >= std::f32::consts::FRAC_PI_2;
        if !whole {
            return None;
        }
        let m = prim.camera_from_object;
        let m3 = Mat3::from_mat4(m);
        // Only where the transform keeps it a sphere (a uniform scale).
        let cols = [m3.x_axis.length(), m3.y_axis.length(), m3.z_axis.length()];
        if (cols[0] - cols[1]).abs() > 1e-3 * cols[0] || (cols[0] - cols[2]).abs() > 1e-3 * cols[0] {
            return None;
        }
        let centre = m.transform_point3(Vec3::ZERO);
        let radius = sphere.radius.abs() * cols[0];
        if centre.z - radius <= self.camera.near.max(1e-6) {
            return None;
        }
        let pixels = radius * self.camera.pixels_per_unit(centre.z);
        if pixels > DISK_RADIUS * prim.attrs.shading_rate.max(1e-4).sqrt() {
            return None;
        }
        // Its near and (seen through, if two-sided) far sides, as disks of
        // its radius with its outward normals there.
        // A one-sided sphere shows the side whose normal faces the eye: the
        // near one, or the far one if it is inside out (negative radius).
        let outward = if sphere.radius < 0.0 { -1.0 } else { 1.0 };
        let sides: &[f32] = match (prim.attrs.sides == 1, outward > 0.0) {
            (false, _) => &[1.0, -1.0],
            (true, true) => &[1.0],
            (true, false) => &[-1.0],
        };
        let layers = sides.len();
        let grid = dice(shape.surface(), piece, 3, 3, defaults);
        let mut g = grid.vertex(4, layers);
        let facing = (m3.transpose() * Vec3::NEG_Z).normalize_or(Vec3::NEG_Z);
        let (t1, t2) = (facing.any_orthonormal_vector(), facing.cross(facing.any_orthonormal_vector()));
        let r = sphere.radius.abs();
        for (k, &side) in sides.iter().enumerate() {
            g.p.set(k, facing * (side * r));
            g.n.set(k, facing * (side * outward));
            g.ng.set(k, facing * (side * outward));
            g.dpdu.set(k, t1 * (2.0 * r));
            g.dpdv.set(k, t2 * (2.0 * r));
        }
        g.has_n = true;
        g.point_radius = Some(vec![r; layers]);
        Some(g)
    }

    /// A whole sphere as its two caps, the near and far sides of its
    /// silhouette, each laid out evenly on screen (see
    /// [`crate::prim::cap`]): only the side that can face the eye when it
    /// is one-sided. Only where no shader can tell the layout from the
    /// sphere's own: a whole sphere without displacement, of constant
    /// primitive variables, whose shaders and lights do not read its
    /// parametrisation ([`sl::Compiled::parametric`]), wholly in front of
    /// the eye, and small enough on screen that each cap makes one grid
    /// of at most four times the grid size at its ShadingRate.
    fn sphere_caps(&self, shape: &Shape, piece: &Piece, prim: &PrimInstance) -> Option<Vec<crate::prim::cap::SphereCap>> {
        use crate::prim::cap::SphereCap;
        use crate::prim::{Surface, VarInterp};
        let Shape::Sphere(sphere) = shape else { return None };
        let whole = *piece == Piece::WHOLE
            && sphere.radius > 0.0
            && sphere.thetamax >= std::f32::consts::TAU
            && sphere.phimin <= -std::f32::consts::FRAC_PI_2
            && sphere.phimax >= std::f32::consts::FRAC_PI_2;
        if !whole || prim.surface.displacement.is_some() || sphere.vars.iter().any(|v| !matches!(v.interp, VarInterp::Constant(_))) {
            return None;
        }
        let sh = &prim.surface;
        let mut shaders = std::iter::once(&sh.surface).chain(sh.atmosphere.as_ref()).chain(prim.lights.iter());
        if shaders.any(|i| i.shader.parametric) {
            return None;
        }
        let m = prim.camera_from_object;
        let cb = sphere.bound(piece).transform(&m);
        let perspective = self.camera.is_perspective();
        if cb.min.z <= self.camera.near.max(1e-6) || cb.max.z > self.camera.far {
            return None;
        }
        // The rate: the cap's area on screen over the ShadingRate (a
        // side of at least 6 micropolygons: 24 around the silhouette, as
        // for small primitives by their curvature). The area is that of
        // the silhouette's outline, a polygon of 16 sides on screen, over
        // the part of its circle such a polygon covers.
        const M: usize = 16;
        let [mut near, mut far] = SphereCap::pair(sphere.radius, &m.inverse(), perspective, 2, &sphere.vars)?;
        let mut ring = [Vec3::ZERO; M];
        for (r, p) in ring.iter_mut().zip(near.silhouette(M)) {
            *r = self.camera.raster(m.transform_point3(p));
        }
        let polygon = 0.5 * (0..M).map(|k| ring[k].x * ring[(k + 1) % M].y - ring[(k + 1) % M].x * ring[k].y).sum::<f32>().abs();
        let inscribed = (std::f32::consts::TAU / M as f32).sin() * M as f32 / std::f32::consts::TAU;
        let area = polygon / inscribed;
        let side = (area / prim.attrs.shading_rate.max(1e-4)).sqrt().ceil().max(6.0);
        if side.is_nan() || side * side > (4 * self.settings.grid_size) as f32 {
            return None;
        }
        (near.n, far.n) = (side as usize + 1, side as usize + 1);
        // One-sided, the side whose normal faces the eye: the near one,
        // or the far one when the sphere is inside out.
        Some(match (prim.attrs.sides == 1, prim.attrs.inside) {
            (false, _) => vec![near, far],
            (true, false) => vec![near],
            (true, true) => vec![far],
        })
    }

    /// The part of the `nu x nv` grid of `piece` that this bucket needs:
    /// its vertex ranges `[i0, i1, j0, j1]` holding every micropolygon
    /// whose raster bound reaches the bucket's sample region (as
    /// [`BucketState::sample_grid`] tests it), and one ring of vertices
    /// more, so that the shaders' derivatives (central differences) are
    /// those of the whole grid. A piece that crosses the region's edge is
    /// then diced, shaded and sampled only where the bucket sees it; the
    /// micropolygons are the same, bit for bit, as the whole grid's.
    ///
    /// The whole grid when the piece lies inside the region, crosses the
    /// eye plane, or is displaced (displacement moves its micropolygons
    /// after this test).
    fn bucket_window(&mut self, surf: &dyn crate::prim::Surface, piece: &Piece, prim: &PrimInstance, n: (usize, usize), rect: &Rect) -> [usize; 4] {
        bucket_window_mv(self, surf, piece, prim, n, rect)
    }

    #[inline(always)]
    fn bucket_window_body(&mut self, surf: &dyn crate::prim::Surface, piece: &Piece, prim: &PrimInstance, (nu, nv): (usize, usize), rect: &Rect) -> [usize; 4] {
        let whole = [0, nu, 0, nv];
        let g = &self.region;
        let inside = rect.x0 - 0.01 >= g.x0 && rect.x1 + 0.01 < g.x1 && rect.y0 - 0.01 >= g.y0 && rect.y1 + 0.01 < g.y1;
        if inside || prim.surface.displacement.is_some() || (nu - 1) * (nv - 1) < 16 {
            return whole;
        }
        let near = self.camera.near.max(1e-6);
        // (The lattice's buffers are the worker's, reused grid to grid.)
        let (mut us, mut vs) = (std::mem::take(&mut self.buf.lattice_u), std::mem::take(&mut self.buf.lattice_v));
        let (mut points, mut raster) = (std::mem::take(&mut self.buf.lattice), std::mem::take(&mut self.buf.lattice_raster));
        us.clear();
        us.extend((0..nu).map(|i| lattice_uv(piece, nu, nv, i, 0).0));
        vs.clear();
        vs.extend((0..nv).map(|j| lattice_uv(piece, nu, nv, 0, j).1));
        surf.eval_positions(&us, &vs, &mut points);
        raster.clear();
        let mut crosses = false;
        for &p in &points {
            let pc = prim.camera_from_object.transform_point3(p);
            if pc.z < near {
                crosses = true;
                break;
            }
            raster.push(self.camera.raster(pc));
        }
        let window = if crosses { whole } else { self.window_of(&raster, nu, nv) };
        (self.buf.lattice_u, self.buf.lattice_v, self.buf.lattice, self.buf.lattice_raster) = (us, vs, points, raster);
        window
    }

    /// The part of a grid of `nu` x `nv` vertices at `raster` that sample_grid
    /// would sample in this bucket (see [`BucketState::bucket_window`]).
    #[inline(always)]
    fn window_of(&self, raster: &[Vec3], nu: usize, nv: usize) -> [usize; 4] {
        let g = &self.region;
        let (mut i0, mut i1, mut j0, mut j1) = (usize::MAX, 0, usize::MAX, 0);
        for j in 0..nv - 1 {
            for i in 0..nu - 1 {
                let q = [raster[j * nu + i], raster[j * nu + i + 1], raster[(j + 1) * nu + i], raster[(j + 1) * nu + i + 1]];
                let x0 = q.iter().map(|p| p.x).fold(f32::INFINITY, f32::min);
                let x1 = q.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max);
                let y0 = q.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
                let y1 = q.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
                // sample_grid's test of its pixel range (the region's
                // edges are whole pixels): the same raster positions.
                if x0 - 0.01 < g.x1 && x1 + 0.01 >= g.x0 && y0 - 0.01 < g.y1 && y1 + 0.01 >= g.y0 {
                    (i0, i1, j0, j1) = (i0.min(i), i1.max(i), j0.min(j), j1.max(j));
                }
            }
        }
        if i0 == usize::MAX {
            // None reaches the region: the smallest grid (it samples nothing).
            return [0, 2, 0, 2];
        }
        // Micropolygons i0..=i1 have vertices i0..=i1 + 1; one more ring.
        [i0.saturating_sub(1), (i1 + 3).min(nu), j0.saturating_sub(1), (j1 + 3).min(nv)]
    }

    /// Vertices along u and v for a grid of micropolygons of about
    /// ShadingRate pixels, and which way to split if that is too many.
    ///
    /// On a small primitive ([`SMALL_PRIMITIVE`]), also at least one
    /// micropolygon per [`MAX_TURN`] of the surface's normal: a curved
    /// surface that is small on screen would otherwise be
    /// diced into a few flat facets whose outline cuts into its own (a
    /// sphere of one pixel's radius, the seed's stars, diced by size alone
    /// into four facets around, covers 63% of its disk).
    fn dice_rate(&self, surf: &dyn crate::prim::Surface, piece: &Piece, prim: &PrimInstance) -> (usize, usize, bool) {
        const K: usize = 5;
        let mut pts = [Vec3::ZERO; K * K];
        let mut nrm = [Vec3::ZERO; K * K];
        let us: [f32; K] = std::array::from_fn(|i| piece.u0 + (piece.u1 - piece.u0) * i as f32 / (K - 1) as f32);
        let vs: [f32; K] = std::array::from_fn(|j| piece.v0 + (piece.v1 - piece.v0) * j as f32 / (K - 1) as f32);
        // The turn of the normal is needed only on small primitives: on a
        // large one the facets that size gives are flat to a small fraction
        // of the whole (a sphere of ten pixels' radius keeps 99.9% of its
        // disk).
        let small = match raster_bound(self.camera, &prim.camera_bound()) {
            Some(Some((r, _, _))) => (r.x1 - r.x0).max(r.y1 - r.y0) <= SMALL_PRIMITIVE,
            _ => false,
        };
        let mut lattice = Vec::with_capacity(K * K);
        surf.eval_lattice(&us, &vs, &mut lattice);
        for (k, sp) in lattice.iter().enumerate() {
            let pc = prim.camera_from_object.transform_point3(sp.p);
            pts[k] = self.camera.raster(pc.with_z(pc.z.max(self.camera.near.max(1e-6))));
            if small {
                nrm[k] = sp.dpdu.cross(sp.dpdv).normalize_or_zero();
            }
        }
        let turn = |a: Vec3, b: Vec3| if a == Vec3::ZERO || b == Vec3::ZERO { 0.0 } else { a.dot(b).clamp(-1.0, 1.0).acos() };
        let (mut lu, mut lv, mut tu, mut tv) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
        for j in 0..K {
            let (mut a, mut b, mut ta, mut tb) = (0.0, 0.0, 0.0, 0.0);
            for i in 0..K - 1 {
                a += (pts[j * K + i + 1] - pts[j * K + i]).truncate().length();
                b += (pts[(i + 1) * K + j] - pts[i * K + j]).truncate().length();
                if small {
                    ta += turn(nrm[j * K + i + 1], nrm[j * K + i]);
                    tb += turn(nrm[(i + 1) * K + j], nrm[i * K + j]);
                }
            }
            lu = lu.max(a);
            lv = lv.max(b);
            tu = tu.max(ta);
            tv = tv.max(tb);
        }
        let step = prim.attrs.shading_rate.max(1e-4).sqrt();
        let (tu, tv) = (tu / MAX_TURN, tv / MAX_TURN);
        let nu = ((lu / step).max(tu).ceil() as usize).clamp(1, 1 << 20) + 1;
        let nv = ((lv / step).max(tv).ceil() as usize).clamp(1, 1 << 20) + 1;
        (nu, nv, lu >= lv)
    }

    /// Moves the grid to camera space, orients its normals, shades it and
    /// samples it.
    fn shade_and_sample(&mut self, prim: &PrimInstance, grid: Grid) {
        shade_and_sample_mv(self, prim, grid)
    }

    #[inline(always)]
    fn shade_and_sample_body(&mut self, prim: &PrimInstance, mut grid: Grid) {
        let m = prim.camera_from_object;
        let nm = Mat3::from_mat4(m).inverse().transpose();
        let flip = (Mat3::from_mat4(m).determinant() < 0.0) != prim.attrs.inside;
        let is_points = grid.point_radius.is_some();
        let scale = Mat3::from_mat4(m).determinant().abs().cbrt();
        // Array by array (vector code; the same arithmetic as glam's
        // transform_point3, transform_vector3, cross and Mat3 product).
        transform_planes(&m, &mut grid.p, true);
        if !is_points {
            transform_planes(&m, &mut grid.dpdu, false);
            transform_planes(&m, &mut grid.dpdv, false);
            let sign = if flip { -1.0 } else { 1.0 };
            let ((dux, duy, duz), (dvx, dvy, dvz)) = (grid.dpdu.xyz(), grid.dpdv.xyz());
            let (ngx, ngy, ngz) = grid.ng.xyz_mut();
            for k in 0..dux.len().min(dvx.len()).min(ngx.len()) {
                let (ax, ay, az, bx, by, bz) = (dux[k], duy[k], duz[k], dvx[k], dvy[k], dvz[k]);
                // (-1 * x is -x exactly: the flipped normal as before.)
                ngx[k] = sign * (ay * bz - by * az);
                ngy[k] = sign * (az * bx - bz * ax);
                ngz[k] = sign * (ax * by - bx * ay);
            }
            grid.fix_degenerate_normals();
            if grid.has_n {
                transform_planes(&Mat4::from_mat3(nm), &mut grid.n, false);
            } else {
                grid.n.clone_from(&grid.ng);
            }
        }
        if let Some(r) = grid.point_radius.as_mut() {
            r.iter_mut().for_each(|x| *x *= scale);
            for k in 0..grid.len() {
                // Disks face the eye; those standing for a sphere's sides
                // (`has_n`) keep the sphere's normals, moved to camera space.
                let toward_eye = -grid.p.get(k).normalize_or_zero();
                let n = if grid.has_n { (nm * grid.n.get(k)).normalize_or_zero() } else { toward_eye };
                grid.n.set(k, n);
                grid.ng.set(k, n);
            }
        }
        if prim.attrs.sides == 1 && !is_points {
            let facing = (0..grid.len()).any(|k| grid.ng.get(k).dot(grid.p.get(k)) <= 0.0);
            if !facing {
                return;
            }
        }
        // Before shading: which micropolygons could still be seen. Those
        // behind the opaque depth of every pixel they reach are dropped,
        // and a grid with none left is not shaded at all (where thousands
        // of glow spheres overlap, most of them are behind samples that
        // their front layers made opaque). Displacement moves the points
        // after this, so displaced grids are all kept.
        let before = if is_points || prim.surface.displacement.is_some() {
            None
        } else {
            let raster = self.raster(&grid);
            if !self.any_visible_micropolygon(&grid, &raster) {
                self.stats.occlusion_culled.fetch_add(1, Ordering::Relaxed);
                return;
            }
            Some(raster)
        };
        self.stats.grids.fetch_add(1, Ordering::Relaxed);
        let job = ShadeJob {
            shaders: &prim.surface,
            lights: &prim.lights,
            attrs: &prim.attrs,
            camera_from_object: m,
            frame: self.settings.frame,
            flip,
            sources: &prim.sources,
        };
        let shaded = shade_grid(&mut grid, &job);
        if is_points {
            self.sample_points(prim, &grid, &shaded);
        } else {
            // Only displacement moves P: without it the raster positions
            // found before shading still hold.
            let (raster, cull) = match before {
                Some(r) => (r, true),
                None => (self.raster(&grid), false),
            };
            self.sample_grid(prim, &grid, &shaded, &raster, cull);
        }
    }

    /// Raster positions of a (camera-space) grid's points.
    fn raster(&self, grid: &Grid) -> Vec<Vec3> {
        (0..grid.len()).map(|k| self.camera.raster(grid.p.get(k))).collect()
    }

    /// Whether some micropolygon of a (camera-space) grid reaches a pixel
    /// that is not opaque in front of its nearest corner (see
    /// [`BucketState::mp_hidden`]), or crosses the eye plane.
    fn any_visible_micropolygon(&self, grid: &Grid, raster: &[Vec3]) -> bool {
        any_visible_micropolygon_mv(self, grid, raster)
    }

    #[inline(always)]
    fn any_visible_micropolygon_body(&self, grid: &Grid, raster: &[Vec3]) -> bool {
        let (nu, nv) = (grid.nu, grid.nv);
        let near = self.camera.near.max(1e-6);
        let pz = grid.p.z();
        for j in 0..nv - 1 {
            for i in 0..nu - 1 {
                let ids = [j * nu + i, j * nu + i + 1, (j + 1) * nu + i, (j + 1) * nu + i + 1];
                if ids.iter().any(|&k| pz[k] < near) {
                    // Crosses the eye plane: sample_grid decides.
                    return true;
                }
                let q = gather(&ids, |k| raster[k]);
                if !self.mp_hidden(&q) {
                    return true;
                }
            }
        }
        false
    }

    /// Whether a micropolygon (its raster corners) lies behind the opaque
    /// depth of every pixel its bound reaches.
    #[inline(always)]
    fn mp_hidden(&self, q: &[Vec3; 4]) -> bool {
        let zmin = q.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
        let x0 = q.iter().map(|p| p.x).fold(f32::INFINITY, f32::min);
        let x1 = q.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max);
        let y0 = q.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
        let y1 = q.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
        self.hidden_behind(zmin, [x0, x1, y0, y1])
    }

    /// [`BucketState::mp_hidden`] of a micropolygon of nearest depth `zmin`
    /// and raster bound `[x0, x1, y0, y1]`.
    #[inline(always)]
    fn hidden_behind(&self, zmin: f32, [x0, x1, y0, y1]: [f32; 4]) -> bool {
        let r = Rect { x0: x0 - 0.01, x1: x1 + 0.01, y0: y0 - 0.01, y1: y1 + 0.01 };
        // (A NaN depth counts as hidden.)
        zmin.partial_cmp(&self.max_opaque_z(&r)).is_none_or(|o| o == std::cmp::Ordering::Greater)
    }

    /// Stores what one micropolygon (or point) leaves in one pixel: the
    /// samples it covers as a mask, with one depth and color (and the depth
    /// range and winding of the micropolygons it stands for). A fragment
    /// stands for up to 64 samples, so large transparent micropolygons cost
    /// one stored point per pixel instead of one per sample.
    ///
    /// `rec` is the point's record ([`Rec`]): `*id` names it once stored,
    /// [`NO_REC`] until then, and a caller whose points share one passes
    /// the same `id` for all (it is stored with the first point kept).
    #[inline(always)]
    fn add_frag(&mut self, pixel: usize, group: usize, mut mask: u64, z: f32, (rec, id): (&Rec, &mut u32), layer: Option<f32>) {
        let o = rec.o;
        if z < self.camera.near || z > self.camera.far {
            return;
        }
        let ns = self.samples.ns;
        let base = pixel * ns + group * 64;
        // Behind every sample's opaque depth, or behind the layers that
        // will make them all opaque enough.
        if z >= self.buf.pixel_max_z[pixel] {
            return;
        }
        if z >= self.buf.pixel_min_z[pixel] {
            // Behind an opaque depth at some sample: keep those it is in
            // front of (every sample compared, without branches).
            let zs = &self.buf.opaque_z[base..base + (ns - group * 64).min(64)];
            let keep = zs.iter().enumerate().fold(0u64, |k, (b, &oz)| k | (u64::from(z < oz) << b));
            mask &= keep;
            if mask == 0 {
                return;
            }
        }
        let t = self.settings.othreshold;
        if o[0] >= t.x && o[1] >= t.y && o[2] >= t.z {
            let mut m = mask;
            while m != 0 {
                let b = m.trailing_zeros() as usize;
                m &= m - 1;
                self.buf.opaque_z[base + b] = z;
            }
            self.update_pixel_max(pixel);
        }
        // (A record stored before the chunk being filled is stored again:
        // the chunk's farthest bin must count every point naming it.)
        if *id == NO_REC || *id as usize / REC_CHUNK != self.buf.rec_chunk as usize {
            *id = self.buf.push_rec(rec, self.bins.cursor);
        }
        self.points += 1;
        let b = self.bins.of(z);
        self.buf.rec_bin = self.buf.rec_bin.max(b as u32);
        if let Some(clear) = layer {
            self.note_layer(pixel, b, clear);
        }
        // (Samples 64 group .. of the pixel are its slots 2 group and
        // 2 group + 1.)
        let (lo, hi) = (mask as u32, (mask >> SLOT) as u32);
        if self.slots == 1 {
            self.push_hit(b, Hit { slot: pixel as u32, z, mask: lo, rec: *id });
            return;
        }
        let first = pixel * self.slots + 2 * group;
        for (slot, m) in [(first, lo), (first + 1, hi)] {
            if m != 0 {
                self.push_hit(b, Hit { slot: slot as u32, z, mask: m, rec: *id });
            }
        }
    }

    /// Stores a point in bin `b`.
    #[inline(always)]
    fn push_hit(&mut self, b: usize, hit: Hit) {
        let bin = &mut self.buf.bins[b];
        if bin.len % CHUNK == 0 {
            let chunk = self.buf.free.pop().unwrap_or_else(|| {
                let n = self.buf.store.len();
                self.buf.store.resize(n + CHUNK, Hit::default());
                (n / CHUNK) as u32
            });
            bin.chunks.push(chunk);
            bin.tail = chunk as usize * CHUNK;
        }
        self.buf.store[bin.tail] = hit;
        bin.len += 1;
        bin.tail += 1;
    }

    /// The record of points of the primitive being processed (see [`Rec`]).
    #[inline(always)]
    fn rec(&self, front: bool, (zlo, zhi): (f32, f32), c: Vec3, o: Vec3, matte: bool) -> Rec {
        let c = if matte { Vec3::ZERO } else { c };
        Rec { side: self.prim_id << 1 | u32::from(front), zlo, zhi, c: c.to_array(), o: o.to_array(), matte }
    }

    /// Notes a stored point of transmittance at most `clear` (see
    /// [`layer_clear`]) covering all of pixel `pixel`'s
    /// samples (one of `ns <= 64`), in bin `b`, from inside the outline of
    /// the grid being sampled (see [`BucketState::mark_outline`]): when the
    /// grid is done its layer there counts into the pixel's [`Layers`]
    /// ([`BucketState::count_layers`]).
    ///
    /// A grid's points in a pixel count as one layer, of the most
    /// transmittance among them and in the bin of the farthest: compositing
    /// takes at least one of them (where two micropolygons hold the pixel's
    /// centre, on the edge they share, it takes one of the two points), and
    /// any one lets through no more than that. Only points inside a grid's
    /// outline count, so that no point counted repeats another grid's.
    #[inline(always)]
    fn note_layer(&mut self, pixel: usize, b: usize, clear: f32) {
        if self.samples.ns > 64 {
            return;
        }
        let n = &mut self.buf.layer_notes[pixel];
        if n.serial != self.grid_serial {
            *n = LayerNote { serial: self.grid_serial, bin: b as u32, clear };
            self.buf.noted.push(pixel as u32);
        } else {
            n.bin = n.bin.max(b as u32);
            n.clear = n.clear.max(clear);
        }
    }

    /// Counts the layers the grid just sampled left (see
    /// [`BucketState::note_layer`]).
    #[inline(always)]
    fn count_layers(&mut self) {
        let noted = std::mem::take(&mut self.buf.noted);
        for &p in &noted {
            let n = self.buf.layer_notes[p as usize];
            self.count_layer(p as usize, n.bin as usize, n.clear);
        }
        self.buf.noted = noted;
        self.buf.noted.clear();
    }

    /// Counts a layer of transmittance `clear` (at most, in every channel)
    /// covering all of pixel `pixel`'s samples, in bin `b`, into the pixel's
    /// [`Layers`], and lowers its farthest opaque depth to where they hide
    /// every sample. A sample is opaque enough when its transmittance is
    /// at most `1 - othreshold` in each channel; the bound is compared with
    /// the least channel's limit less a thousandth, far more than the
    /// rounding of the products.
    #[inline(always)]
    fn count_layer(&mut self, pixel: usize, b: usize, clear: f32) {
        let g = &mut self.buf.layer_gates[pixel];
        let now = (self.bins.cursor >> SLAB_SHIFT) as u32;
        let slab = (b >> SLAB_SHIFT) as u32;
        let cut = self.layers_cut;
        let l = if g.far != u32::MAX {
            // Not yet by slabs. While the product of every layer is above
            // the cut, so is that of any of them: nothing is hidden.
            g.pre *= clear;
            g.far = g.far.max(slab);
            if g.pre > LAYER_GATE.max(cut) {
                return;
            }
            // By slabs from here on, starting from the window at the
            // cursor: the slabs after `far` have every layer so far in
            // front, the others none that can be told (a bound all the
            // same: fewer factors in 0..=1). `all` is over the window's
            // slabs, so it takes them only if they all lie in it.
            let l = &mut self.buf.layers[pixel];
            l.origin = now;
            for (f, i) in l.front.iter_mut().zip(0u32..) {
                *f = if now + i > g.far { g.pre } else { 1.0 };
            }
            l.all = if g.far < now + SLABS as u32 { g.pre } else { 1.0 };
            g.far = u32::MAX;
            l
        } else {
            let l = &mut self.buf.layers[pixel];
            // The window moves on with the cursor (the slabs it passed are
            // before every slab to come).
            if l.origin < now {
                let d = ((now - l.origin) as usize).min(SLABS);
                l.front.copy_within(d.., 0);
                l.front[SLABS - d..].fill(l.all);
                l.origin = now;
            }
            let Some(j) = slab.checked_sub(l.origin).map(|j| j as usize).filter(|&j| j < SLABS) else { return };
            // Every slab behind this one has the layer in front (vector
            // code: a select and a product per lane).
            let j = j as i32;
            for (f, i) in l.front.iter_mut().zip(SLAB_INDEX) {
                *f *= if i > j { clear } else { 1.0 };
            }
            l.all *= clear;
            l
        };
        // `all` has every factor of each `front[i]` and more (each in 0..=1,
        // and rounding is monotone): it is at most each of them, so while
        // it is above the cut no slab is hidden.
        if l.all > cut {
            return;
        }
        // The products only fall from slab to slab (each factor is in
        // 0..=1): the slabs not yet hidden come first, and the count of
        // them is the first hidden one.
        let open = l.front.iter().map(|&f| u32::from(f > cut)).sum::<u32>();
        let hide = if open < SLABS as u32 {
            Some(l.origin + open)
        } else if l.all <= cut {
            Some(l.origin + SLABS as u32)
        } else {
            None
        };
        let Some(s) = hide else { return };
        let first = (s as usize) << SLAB_SHIFT;
        if first == 0 || first >= self.bins.n {
            return;
        }
        // (Less a margin, as for the queue's front: pieces are culled by
        // their bounds.)
        let zs = self.bins.start(first);
        let zs = zs + 1e-4 * zs.abs() + 1e-6;
        if zs < self.buf.layers_z[pixel] {
            self.buf.layers_z[pixel] = zs;
            self.buf.pixel_max_z[pixel] = self.buf.pixel_max_z[pixel].min(zs);
        }
    }

    /// Takes what one micropolygon of the grid being sampled leaves in a
    /// pixel on the grid's outline (see [`BucketState::mark_outline`]):
    /// `mask` of `n` samples valued at their centroid, from a micropolygon
    /// of depths `zlo..=zhi` and screen winding `front`. (A pixel inside
    /// the outline takes the one point at its centre directly.)
    ///
    /// Micropolygons of a grid that share a pixel tile it: they are merged
    /// into one point with the union of their samples, valued at the
    /// centroid of all of them — as a single micropolygon covering the same
    /// samples would be. This is what the sampling's cost is for glow-like
    /// layers: along every edge between micropolygons two points become
    /// one, so a pixel holds about one point per layer. Only neighbours
    /// merge: the same winding (the two sides of a silhouette fold stay
    /// apart) and touching depth ranges (other layers of a folded grid
    /// stay apart).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn merge_frag(&mut self, pixel: usize, mask: u64, n: f32, z: f32, c: Vec3, o: Vec3, (zlo, zhi): (f32, f32), front: bool) {
        let eps = meet_eps(zhi);
        let mut at = self.buf.merged_head[pixel];
        while at != u32::MAX {
            let m = &mut self.buf.merged[at as usize];
            if m.front == front && ranges_meet((zlo, zhi), (m.zlo, m.zhi), eps) {
                m.mask |= mask;
                m.n += n;
                m.z += z * n;
                m.c += c * n;
                m.o += o * n;
                m.zlo = m.zlo.min(zlo);
                m.zhi = m.zhi.max(zhi);
                return;
            }
            at = m.next;
        }
        self.buf.merged.push(Merged {
            pixel: pixel as u32,
            next: self.buf.merged_head[pixel],
            mask,
            n,
            z: z * n,
            c: c * n,
            o: o * n,
            zlo,
            zhi,
            front,
        });
        self.buf.merged_head[pixel] = (self.buf.merged.len() - 1) as u32;
    }

    /// Stores the merged fragments of the grid just sampled, in the order
    /// they were made.
    #[inline(always)]
    fn emit_merged(&mut self, matte: bool) {
        let merged = std::mem::take(&mut self.buf.merged);
        for m in &merged {
            self.buf.merged_head[m.pixel as usize] = u32::MAX;
            let inv = 1.0 / m.n;
            let (rec, mut id) = (self.rec(m.front, (m.zlo, m.zhi), m.c * inv, m.o * inv, matte), NO_REC);
            self.add_frag(m.pixel as usize, 0, m.mask, m.z * inv, (&rec, &mut id), None);
        }
        self.buf.merged = merged;
        self.buf.merged.clear();
    }

    fn update_pixel_max(&mut self, pixel: usize) {
        update_pixel_max(&self.buf.opaque_z, &self.buf.layers_z, &mut self.buf.pixel_max_z, &mut self.buf.pixel_min_z, pixel, self.samples.ns);
    }

    /// Marks the pixels that the outline of the grid's sampled
    /// micropolygons reaches, for [`BucketState::sample_grid`]: the
    /// micropolygons that take the edge-plane path (`regular`, with their
    /// screen winding) tile a region of the screen, and a pixel that
    /// meets that region but no edge of its outline — an edge between a
    /// regular micropolygon and none, an irregular one, or one of the
    /// other winding (a silhouette fold) — lies wholly inside it: all its
    /// samples are covered, and the micropolygon holding the pixel's
    /// centre gives its value, without testing samples. Only the outline's
    /// pixels are sampled sample by sample. An edge marks the pixels of its
    /// raster bound (widened past the edge tolerance): a superset of those
    /// it crosses.
    fn mark_outline(&mut self, grid: &Grid, raster: &[Vec3], winding: &[i8]) {
        mark_outline_mv(self, grid, raster, winding)
    }

    #[inline(always)]
    fn mark_outline_body(&mut self, grid: &Grid, raster: &[Vec3], winding: &[i8]) {
        self.grid_serial = self.grid_serial.wrapping_add(1);
        if self.grid_serial == 0 {
            self.buf.outline.fill(0);
            self.buf.layer_notes.fill(LayerNote::default());
            self.grid_serial = 1;
        }
        let (nu, nv) = (grid.nu, grid.nv);
        let s = &self.samples;
        let (sx0, sy0, sx1, sy1) = (s.x0, s.y0, s.x0 + s.w as i64, s.y0 + s.h as i64);
        let (w, serial) = (s.w, self.grid_serial);
        let mp = |i: usize, j: usize| winding[j * (nu - 1) + i];
        let mut mark = |a: Vec3, b: Vec3| {
            const PAD: f32 = 0.05;
            let (ylo, yhi) = (a.y.min(b.y) - PAD, a.y.max(b.y) + PAD);
            let (xlo, xhi) = (a.x.min(b.x) - PAD, a.x.max(b.x) + PAD);
            let py0 = ifloor(ylo).max(sy0);
            let py1 = (ifloor(yhi) + 1).min(sy1);
            // Per row of pixels, the part of the edge within the row (both
            // widened by PAD): a segment crosses O(its length) pixels, not
            // its bound's.
            let dy = b.y - a.y;
            let slope = if dy.abs() > 1e-6 { (b.x - a.x) / dy } else { 0.0 };
            let steep = dy.abs() > 1e-6;
            for py in py0..py1 {
                let (r0, r1) = ((py as f32 - PAD).max(ylo), (py as f32 + 1.0 + PAD).min(yhi));
                let (x0, x1) = if steep {
                    let (u, v) = (a.x + (r0 - a.y) * slope, a.x + (r1 - a.y) * slope);
                    ((u.min(v) - PAD).max(xlo), (u.max(v) + PAD).min(xhi))
                } else {
                    (xlo, xhi)
                };
                let px0 = ifloor(x0).max(sx0);
                let px1 = (ifloor(x1) + 1).min(sx1);
                let row = (py - sy0) as usize * w;
                for px in px0..px1 {
                    self.buf.outline[row + (px - sx0) as usize] = serial;
                }
            }
        };
        // An edge is on the outline unless both its micropolygons are
        // regular with the same winding; it matters only if one is regular.
        let on_outline = |x: i8, y: i8| (x != 0 || y != 0) && x != y;
        // A closed surface's grid (a whole sphere, torus, cylinder...) meets
        // itself: where its first and last columns (rows) are the same
        // points, the micropolygons on either side of that seam are
        // neighbours, and the seam is no outline.
        let same = |a: usize, b: usize| {
            let (p, q) = (grid.p.get(a), grid.p.get(b));
            (p - q).abs().max_element() <= 1e-5 * p.abs().max_element().max(q.abs().max_element())
        };
        let wrap_u = nu > 2 && (0..nv).all(|j| same(j * nu, j * nu + nu - 1));
        let wrap_v = nv > 2 && (0..nu).all(|i| same(i, (nv - 1) * nu + i));
        for j in 0..nv {
            for i in 0..nu - 1 {
                let below = if j > 0 {
                    mp(i, j - 1)
                } else if wrap_v {
                    mp(i, nv - 2)
                } else {
                    0
                };
                let above = if j + 1 < nv {
                    mp(i, j)
                } else if wrap_v {
                    mp(i, 0)
                } else {
                    0
                };
                if on_outline(below, above) {
                    mark(raster[j * nu + i], raster[j * nu + i + 1]);
                }
            }
        }
        for j in 0..nv - 1 {
            for i in 0..nu {
                let left = if i > 0 {
                    mp(i - 1, j)
                } else if wrap_u {
                    mp(nu - 2, j)
                } else {
                    0
                };
                let right = if i + 1 < nu {
                    mp(i, j)
                } else if wrap_u {
                    mp(0, j)
                } else {
                    0
                };
                if on_outline(left, right) {
                    mark(raster[j * nu + i], raster[(j + 1) * nu + i]);
                }
            }
        }
    }

    fn sample_grid(&mut self, prim: &PrimInstance, grid: &Grid, sh: &Shaded, raster: &[Vec3], cull: bool) {
        sample_grid_mv(self, prim, grid, sh, raster, cull)
    }

    #[inline(always)]
    fn sample_grid_body(&mut self, prim: &PrimInstance, grid: &Grid, sh: &Shaded, raster: &[Vec3], cull: bool) {
        let (nu, nv) = (grid.nu, grid.nv);
        let mut behind = std::mem::take(&mut self.buf.behind);
        behind.clear();
        let near = self.camera.near.max(1e-6);
        behind.extend(grid.p.z().iter().map(|&z| z < near));
        let two_sided = prim.attrs.sides != 1;
        let matte = prim.attrs.matte;
        let smooth = prim.attrs.smooth;
        let ns = self.samples.ns;
        let corners = |i: usize, j: usize| [j * nu + i, j * nu + i + 1, (j + 1) * nu + i, (j + 1) * nu + i + 1];
        // Which micropolygons are sampled, and which of those take the
        // edge-plane path (with their winding): the outline between those
        // and the rest is sampled sample by sample, the inside by centres.
        // (The outline is the same in every bucket: it does not depend on
        // the occlusion test, whose culled micropolygons hide nothing.)
        let sampled = |i: usize, j: usize| {
            let ids = corners(i, j);
            !ids.iter().any(|&k| behind[k]) && (two_sided || ng_facing(grid, &ids))
        };
        let mut shapes = std::mem::take(&mut self.buf.shapes);
        shapes.clear();
        shapes.reserve((nu - 1) * (nv - 1));
        for j in 0..nv - 1 {
            for i in 0..nu - 1 {
                shapes.push(sampled(i, j).then(|| MpShape::new(&gather(&corners(i, j), |k| raster[k]))));
            }
        }
        let mut winding = std::mem::take(&mut self.buf.winding);
        winding.clear();
        winding.extend(shapes
            .iter()
            .map(|shape| match shape {
                Some(sh) if ns <= 64 && sh.kind != MpKind::Irregular => {
                    if sh.front {
                        1
                    } else {
                        -1
                    }
                }
                _ => 0,
            })
            );
        self.mark_outline(grid, raster, &winding);
        let serial = self.grid_serial;
        let s = &self.samples;
        let (sx0, sy0) = (s.x0, s.y0);
        let (sx1, sy1) = (s.x0 + s.w as i64, s.y0 + s.h as i64);
        let mut mpolys = 0u64;
        for j in 0..nv - 1 {
            for i in 0..nu - 1 {
                let Some(shape) = &shapes[j * (nu - 1) + i] else { continue };
                let ids = corners(i, j);
                let q = gather(&ids, |k| raster[k]);
                let x0 = q.iter().map(|p| p.x).fold(f32::INFINITY, f32::min);
                let x1 = q.iter().map(|p| p.x).fold(f32::NEG_INFINITY, f32::max);
                let y0 = q.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
                let y1 = q.iter().map(|p| p.y).fold(f32::NEG_INFINITY, f32::max);
                let zr = (q.iter().map(|p| p.z).fold(f32::INFINITY, f32::min), q.iter().map(|p| p.z).fold(f32::NEG_INFINITY, f32::max));
                // Hidden behind opaque samples (`cull`: the grid was not
                // displaced, so these are the positions the test before
                // shading saw).
                if cull && self.hidden_behind(zr.0, [x0, x1, y0, y1]) {
                    continue;
                }
                let px0 = ifloor(x0 - 0.01).max(sx0);
                let px1 = (ifloor(x1 + 0.01) + 1).min(sx1);
                let py0 = ifloor(y0 - 0.01).max(sy0);
                let py1 = (ifloor(y1 + 0.01) + 1).min(sy1);
                if px0 >= px1 || py0 >= py1 {
                    continue;
                }
                mpolys += 1;
                let col = gather(&ids, |k| sh.ci.get(k));
                let opa = gather(&ids, |k| sh.oi.get(k));
                let flat_c = (col[0] + col[1] + col[2] + col[3]) * 0.25;
                let flat_o = (opa[0] + opa[1] + opa[2] + opa[3]) * 0.25;
                let flat_clear = layer_clear(flat_o);
                // The record the micropolygon's points share when its
                // colour is flat (stored with the first point kept).
                let flat_rec = self.rec(shape.front, zr, flat_c, flat_o, matte);
                let mut flat_id = NO_REC;
                let (tri_a, tri_b) = (Tri::new(q[0], q[1], q[3]), Tri::new(q[0], q[3], q[2]));
                let front = shape.front;
                // Convex quads, and quads with two corners in one (at a
                // sphere's poles: a triangle), take the edge-plane path.
                let fast = match shape.kind {
                    _ if ns > 64 => None,
                    MpKind::Quad => Some((Quad::new(&MpShape::ring(&q), &shape.turn), None)),
                    MpKind::Triangle(0) => Some((Quad::triangle(&[q[0], q[1], q[3]]), Some(0))),
                    MpKind::Triangle(_) => Some((Quad::triangle(&[q[0], q[3], q[2]]), Some(1))),
                    MpKind::Irregular => None,
                };
                if let Some((quad, only)) = fast {
                    let tris = [(tri_a, [0usize, 1, 3]), (tri_b, [0usize, 3, 2])];
                    let full = u64::MAX >> (64 - ns);
                    // The triangle a point at (x, y) lies in (the side of
                    // the diagonal (0, 3) it is on) and its weights there.
                    let locate = |cx: f32, cy: f32| match only {
                        Some(t) => (tris[t].0.weights(cx, cy), tris[t].1),
                        None => {
                            let wa = tri_a.weights(cx, cy);
                            if wa[1] >= 0.0 {
                                (wa, tris[0].1)
                            } else {
                                (tri_b.weights(cx, cy), tris[1].1)
                            }
                        }
                    };
                    let row_w = self.samples.w;
                    for py in py0..py1 {
                        // The row's pixels of the grid's outline are
                        // sampled sample by sample: the covered samples give
                        // a point valued at their centroid (z, Ci and Oi are
                        // linear over each triangle: the mean of the
                        // samples' own), merged with the grid's others there.
                        let row = (py - sy0) as usize * row_w;
                        let (first, last) = (row + (px0 - sx0) as usize, row + (px1 - sx0) as usize);
                        if self.buf.outline[first..last].contains(&serial) {
                            for px in px0..px1 {
                                let pixel = row + (px - sx0) as usize;
                                if self.buf.outline[pixel] != serial {
                                    continue;
                                }
                                let Some((mask, cx, cy)) = quad.cover(&self.samples, px, py) else { continue };
                                let (w, tri) = locate(cx, cy);
                                let z = w[0] * q[tri[0]].z + w[1] * q[tri[1]].z + w[2] * q[tri[2]].z;
                                let (c, o) = if smooth {
                                    (
                                        col[tri[0]] * w[0] + col[tri[1]] * w[1] + col[tri[2]] * w[2],
                                        opa[tri[0]] * w[0] + opa[tri[1]] * w[1] + opa[tri[2]] * w[2],
                                    )
                                } else {
                                    (flat_c, flat_o)
                                };
                                self.merge_frag(pixel, mask, mask.count_ones() as f32, z, c, o, zr, front);
                            }
                        }
                        // Inside the outline the pixel is covered: the
                        // micropolygon holding its centre gives the point
                        // (two on a shared edge: compositing counts such a
                        // pair once), stored at once. The centres inside are
                        // one run of the row (see `Quad::centre_run`).
                        let (c0, c1) = quad.centre_run(py, px0, px1);
                        let cy = py as f32 + 0.5;
                        for px in c0..c1 {
                            let pixel = row + (px - sx0) as usize;
                            if self.buf.outline[pixel] == serial {
                                continue;
                            }
                            let cx = px as f32 + 0.5;
                            let (w, tri) = locate(cx, cy);
                            let z = w[0] * q[tri[0]].z + w[1] * q[tri[1]].z + w[2] * q[tri[2]].z;
                            if smooth {
                                let c = col[tri[0]] * w[0] + col[tri[1]] * w[1] + col[tri[2]] * w[2];
                                let o = opa[tri[0]] * w[0] + opa[tri[1]] * w[1] + opa[tri[2]] * w[2];
                                let (own, mut own_id) = (self.rec(front, zr, c, o, matte), NO_REC);
                                self.add_frag(pixel, 0, full, z, (&own, &mut own_id), Some(layer_clear(o)));
                            } else {
                                self.add_frag(pixel, 0, full, z, (&flat_rec, &mut flat_id), Some(flat_clear));
                            }
                        }
                    }
                    continue;
                }
                for py in py0..py1 {
                    for px in px0..px1 {
                        let pixel = self.samples.pixel(px, py);
                        for group in 0..ns.div_ceil(64) {
                            let (mut mask, mut zs, mut cs, mut os, mut n) = (0u64, 0.0f32, Vec3::ZERO, Vec3::ZERO, 0u32);
                            for b in 0..(ns - group * 64).min(64) {
                                let si = group * 64 + b;
                                let (x, y) = self.samples.position(px, py, si);
                                if x < x0 - 0.01 || x > x1 + 0.01 || y < y0 - 0.01 || y > y1 + 0.01 {
                                    continue;
                                }
                                // Two triangles: (0, 1, 3) and (0, 3, 2).
                                let hit = tri_a
                                    .at(x, y)
                                    .map(|b| (b, [0usize, 1, 3]))
                                    .or_else(|| tri_b.at(x, y).map(|b| (b, [0usize, 3, 2])));
                                let Some((w, tri)) = hit else { continue };
                                mask |= 1u64 << b;
                                n += 1;
                                zs += w[0] * q[tri[0]].z + w[1] * q[tri[1]].z + w[2] * q[tri[2]].z;
                                if smooth {
                                    cs += col[tri[0]] * w[0] + col[tri[1]] * w[1] + col[tri[2]] * w[2];
                                    os += opa[tri[0]] * w[0] + opa[tri[1]] * w[1] + opa[tri[2]] * w[2];
                                }
                            }
                            if mask == 0 {
                                continue;
                            }
                            let inv = 1.0 / n as f32;
                            let (c, o) = if smooth { (cs * inv, os * inv) } else { (flat_c, flat_o) };
                            if ns <= 64 {
                                self.merge_frag(pixel, mask, n as f32, zs * inv, c, o, zr, front);
                            } else {
                                let (rec, mut id) = (self.rec(front, zr, c, o, matte), NO_REC);
                                self.add_frag(pixel, group, mask, zs * inv, (&rec, &mut id), None);
                            }
                        }
                    }
                }
            }
        }
        self.emit_merged(matte);
        self.count_layers();
        (self.buf.behind, self.buf.shapes, self.buf.winding) = (behind, shapes, winding);
        self.stats.micropolygons.fetch_add(mpolys, Ordering::Relaxed);
    }

    fn sample_points(&mut self, prim: &PrimInstance, grid: &Grid, sh: &Shaded) {
        let Some(radius) = grid.point_radius.as_ref() else { return };
        let s = &self.samples;
        let (sx0, sy0) = (s.x0, s.y0);
        let (sx1, sy1) = (s.x0 + s.w as i64, s.y0 + s.h as i64);
        let ns = s.ns;
        for (k, &radius) in radius.iter().enumerate() {
            let p = grid.p.get(k);
            if p.z < self.camera.near.max(1e-6) {
                continue;
            }
            let c = self.camera.raster(p);
            let r = radius * self.camera.pixels_per_unit(p.z);
            let px0 = ifloor(c.x - r).max(sx0);
            let px1 = (ifloor(c.x + r) + 1).min(sx1);
            let py0 = ifloor(c.y - r).max(sy0);
            let py1 = (ifloor(c.y + r) + 1).min(sy1);
            let (col, opa) = (sh.ci.get(k), sh.oi.get(k));
            // One record for all the particle's points.
            let rec = self.rec(true, (c.z, c.z), col, opa, prim.attrs.matte);
            let mut id = NO_REC;
            for py in py0..py1 {
                for px in px0..px1 {
                    let pixel = self.samples.pixel(px, py);
                    for group in 0..ns.div_ceil(64) {
                        let mut mask = 0u64;
                        for b in 0..(ns - group * 64).min(64) {
                            let (x, y) = self.samples.position(px, py, group * 64 + b);
                            if (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y) <= r * r {
                                mask |= 1u64 << b;
                            }
                        }
                        if mask != 0 {
                            self.add_frag(pixel, group, mask, c.z, (&rec, &mut id), None);
                        }
                    }
                }
            }
        }
        self.stats.micropolygons.fetch_add(grid.len() as u64, Ordering::Relaxed);
    }
}

/// How a micropolygon is sampled.
#[derive(Clone, Copy, PartialEq, Eq)]
enum MpKind {
    /// Convex, by its four edge planes.
    Quad,
    /// Two corners in one: the triangle (0, 1, 3) or (0, 3, 2) of its
    /// two, by its three edges.
    Triangle(u8),
    /// Anything else (non-convex, degenerate): sample by sample against
    /// its two triangles.
    Irregular,
}

/// A micropolygon's raster shape: the doubled signed area of each corner's
/// triangle (the corners in order around it: [`MpShape::ring`]), its kind
/// and winding.
struct MpShape {
    turn: [f32; 4],
    kind: MpKind,
    front: bool,
}

impl MpShape {
    /// From the grid-order corners (i, j), (i+1, j), (i, j+1), (i+1, j+1).
    #[inline(always)]
    fn new(q: &[Vec3; 4]) -> Self {
        let ring = Self::ring(q);
        let edge = |a: Vec3, b: Vec3, c: Vec3| (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
        let turn: [f32; 4] = std::array::from_fn(|e| edge(ring[e], ring[(e + 1) % 4], ring[(e + 2) % 4]));
        // turn[0] and turn[2] are the doubled areas of the triangles
        // (0, 1, 3) and (0, 3, 2), with the ring's winding.
        let ok = |a: f32| a != 0.0 && a.is_finite();
        let convex = turn.iter().all(|&t| t > 0.0) || turn.iter().all(|&t| t < 0.0);
        let kind = if convex {
            MpKind::Quad
        } else if ok(turn[0]) != ok(turn[2]) {
            MpKind::Triangle(if ok(turn[0]) { 0 } else { 1 })
        } else {
            MpKind::Irregular
        };
        MpShape { turn, kind, front: turn[0] + turn[2] > 0.0 }
    }

    /// The grid-order corners in order around the micropolygon.
    #[inline(always)]
    fn ring(q: &[Vec3; 4]) -> [Vec3; 4] {
        [q[0], q[1], q[3], q[2]]
    }
}

/// Whether the micropolygon's normal faces the eye (for Sides 1).
#[inline]
fn ng_facing(grid: &Grid, ids: &[usize; 4]) -> bool {
    ids.iter().any(|&k| grid.ng.get(k).dot(grid.p.get(k)) <= 0.0)
}

/// How far outside its edges (in barycentric units, about pixels for
/// micropolygons of a pixel) a triangle still counts as covering a sample.
/// Neighbouring grids diced at different rates meet along edges that are
/// different polylines of the same curve, leaving slivers a fraction of a
/// pixel wide; this overlap closes them, and the duplicate points it makes
/// where micropolygons of one primitive overlap are merged when the sample
/// is composited.
const EDGE_TOLERANCE: f32 = 2e-3;

/// A raster triangle set up for sampling: its barycentric coordinates as
/// planes in (x, y), so that testing a sample costs two multiply-adds per
/// coordinate and no division.
#[derive(Clone, Copy)]
struct Tri {
    /// The first vertex: coordinates are taken relative to it, which keeps
    /// the planes' constant terms small (raster coordinates are hundreds of
    /// pixels, micropolygons a fraction of one).
    origin: (f32, f32),
    w0: [f32; 3],
    w1: [f32; 3],
    ok: bool,
}

impl Tri {
    #[inline(always)]
    fn new(a: Vec3, b: Vec3, c: Vec3) -> Tri {
        let (bx, by, cx, cy) = (b.x - a.x, b.y - a.y, c.x - a.x, c.y - a.y);
        let area = bx * cy - by * cx;
        if area == 0.0 || !area.is_finite() {
            return Tri { origin: (a.x, a.y), w0: [0.0; 3], w1: [0.0; 3], ok: false };
        }
        let r = 1.0 / area;
        // With a at the origin: w0 = ((b - p) x (c - p)) / area and
        // w1 = ((c - p) x (a - p)) / area, linear in p.
        Tri {
            origin: (a.x, a.y),
            w0: [(bx * cy - by * cx) * r, (by - cy) * r, (cx - bx) * r],
            w1: [0.0, cy * r, -cx * r],
            ok: true,
        }
    }

    /// Barycentric coordinates of (x, y), if inside or within
    /// [`EDGE_TOLERANCE`] of the triangle (either winding).
    #[inline]
    fn at(&self, x: f32, y: f32) -> Option<[f32; 3]> {
        let [w0, w1, w2] = self.weights(x, y);
        let t = -EDGE_TOLERANCE;
        if self.ok && w0 >= t && w1 >= t && w2 >= t {
            Some([w0, w1, w2])
        } else {
            None
        }
    }

    /// Barycentric coordinates of (x, y), inside the triangle or not.
    #[inline]
    fn weights(&self, x: f32, y: f32) -> [f32; 3] {
        let (x, y) = (x - self.origin.0, y - self.origin.1);
        let w0 = self.w0[0] + self.w0[1] * x + self.w0[2] * y;
        let w1 = self.w1[0] + self.w1[1] * x + self.w1[2] * y;
        [w0, w1, 1.0 - w0 - w1]
    }
}

/// A convex raster quadrilateral set up for sampling: its four edges as
/// planes `a x + b y + c >= 0` inside, relative to its first corner.
///
/// Testing a sample against the four edges is the same test as against
/// the quad's two triangles (0, 1, 3) and (0, 3, 2) — their union is the
/// quad — with the same tolerance: each edge's plane is that of the
/// barycentric coordinate of its triangle's opposite corner, scaled by the
/// triangle's doubled area, so `EDGE_TOLERANCE` in barycentric units is
/// `EDGE_TOLERANCE * area` here.
struct Quad {
    origin: (f32, f32),
    /// Per edge: a, b, c (tolerance folded into c).
    planes: [[f32; 3]; 4],
    /// Per edge: its minimum and maximum over a unit pixel square, less
    /// the value at the square's corner (x0, y0).
    lo: [f32; 4],
    hi: [f32; 4],
    /// Per edge: 1 / a (for [`Quad::centre_span`]; 0 where |a| is tiny).
    inv_a: [f32; 4],
}

/// The longest row [`Quad::centre_run`] tests in one pass of vector lanes.
const RUN_LANES: usize = 16;

/// 1 / a, or 0 where |a| is too small for [`Quad::centre_span`] to use.
#[inline(always)]
fn inv_slope(a: f32) -> f32 {
    if a.abs() > 1e-6 {
        1.0 / a
    } else {
        0.0
    }
}

impl Quad {
    /// `ring`: the corners in order around the quad; `turn[e]`: the doubled
    /// signed area of the triangle (ring[e], ring[e+1], ring[e+2]).
    #[inline(always)]
    fn new(ring: &[Vec3; 4], turn: &[f32; 4]) -> Self {
        let sign = if turn[0] > 0.0 { 1.0 } else { -1.0 };
        let o = (ring[0].x, ring[0].y);
        let mut planes = [[0.0; 3]; 4];
        let (mut lo, mut hi) = ([0.0; 4], [0.0; 4]);
        for e in 0..4 {
            let (a, b) = (ring[e], ring[(e + 1) % 4]);
            let (ax, ay) = (a.x - o.0, a.y - o.1);
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            // (b - a) x (p - a), sign-corrected so that inside is positive.
            let pa = -dy * sign;
            let pb = dx * sign;
            // Edges 0 and 1 belong to triangle (0, 1, 3), edges 2 and 3 to
            // (0, 3, 2); turn[0] and turn[2] are their doubled areas.
            let area = if e < 2 { turn[0] } else { turn[2] }.abs();
            let pc = (dy * ax - dx * ay) * sign + EDGE_TOLERANCE * area;
            planes[e] = [pa, pb, pc];
            lo[e] = pa.min(0.0) + pb.min(0.0);
            hi[e] = pa.max(0.0) + pb.max(0.0);
        }
        Quad { origin: o, planes, lo, hi, inv_a: planes.map(|p| inv_slope(p[0])) }
    }

    /// The same for a (non-degenerate) triangle: its three edges, and a
    /// fourth plane that every sample passes.
    #[inline(always)]
    fn triangle(v: &[Vec3; 3]) -> Self {
        let area = (v[1].x - v[0].x) * (v[2].y - v[0].y) - (v[1].y - v[0].y) * (v[2].x - v[0].x);
        let sign = if area > 0.0 { 1.0 } else { -1.0 };
        let o = (v[0].x, v[0].y);
        let mut planes = [[0.0, 0.0, 1.0]; 4];
        let (mut lo, mut hi) = ([0.0; 4], [0.0; 4]);
        for e in 0..3 {
            let (a, b) = (v[e], v[(e + 1) % 3]);
            let (ax, ay) = (a.x - o.0, a.y - o.1);
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let (pa, pb) = (-dy * sign, dx * sign);
            let pc = (dy * ax - dx * ay) * sign + EDGE_TOLERANCE * area.abs();
            planes[e] = [pa, pb, pc];
            lo[e] = pa.min(0.0) + pb.min(0.0);
            hi[e] = pa.max(0.0) + pb.max(0.0);
        }
        Quad { origin: o, planes, lo, hi, inv_a: planes.map(|p| inv_slope(p[0])) }
    }

    /// Whether the centre of pixel (px, py) is inside (within the edge
    /// tolerance).
    #[inline]
    fn holds_centre(&self, px: i64, py: i64) -> bool {
        let (rx, ry) = (px as f32 + 0.5 - self.origin.0, py as f32 + 0.5 - self.origin.1);
        self.planes.iter().all(|p| p[0] * rx + p[1] * ry + p[2] >= 0.0)
    }

    /// Pixels of row `py` within `px0..px1` whose centres may be inside:
    /// a range holding every `px` for which [`Quad::holds_centre`] is true
    /// (widened by one pixel each side for rounding).
    #[inline(always)]
    fn centre_span(&self, py: i64, px0: i64, px1: i64) -> (i64, i64) {
        let ry = py as f32 + 0.5 - self.origin.1;
        let (mut lo, mut hi) = (px0 as f32 + 0.5 - self.origin.0, px1 as f32 - 0.5 - self.origin.0);
        for (p, &inv) in self.planes.iter().zip(&self.inv_a) {
            // p[0] x + p[1] ry + p[2] >= 0.
            let r = p[1] * ry + p[2];
            if p[0] > 1e-6 {
                lo = lo.max(-r * inv);
            } else if p[0] < -1e-6 {
                hi = hi.min(-r * inv);
            }
        }
        // A NaN bound (a degenerate plane) gives the empty span too.
        if lo.partial_cmp(&hi).is_none_or(|o| o == std::cmp::Ordering::Greater) {
            return (px0, px0);
        }
        let c0 = ifloor(lo + self.origin.0 - 0.5).max(px0);
        let c1 = (iceil(hi + self.origin.0 - 0.5) + 1).min(px1);
        (c0, c1)
    }

    /// The pixels of row `py` within `px0..px1` whose centres are inside:
    /// exactly those for which [`Quad::holds_centre`] is true. They are one
    /// run: along a row each edge's value `a * rx + b * ry + c`, rounded as
    /// it is evaluated, never decreases (a >= 0) or never increases
    /// (a <= 0) with `px` (rounding is monotone, and `rx` grows with
    /// `px`), so each edge passes a prefix or a suffix of the row (none
    /// when its value is NaN), and the four pass where those meet.
    ///
    /// A row of up to [`RUN_LANES`] pixels (a micropolygon's is a few) is
    /// tested whole, every centre against every edge at once in vector
    /// lanes, with the same operations in the same order as
    /// [`Quad::holds_centre`]: the same bits. A longer one is searched from
    /// the ends of [`Quad::centre_span`] inwards.
    #[inline(always)]
    fn centre_run(&self, py: i64, px0: i64, px1: i64) -> (i64, i64) {
        // (Pixel coordinates this small are exact as floats whether
        // converted whole or as the row's start plus a lane.)
        const EXACT: i64 = 1 << 24;
        if px1 - px0 > RUN_LANES as i64 || px0 <= -EXACT || px1 >= EXACT {
            return self.centre_run_walk(py, px0, px1);
        }
        if px1 <= px0 {
            return (px0, px0);
        }
        let ry = py as f32 + 0.5 - self.origin.1;
        let x0 = px0 as f32;
        let rx: [f32; RUN_LANES] = std::array::from_fn(|l| (x0 + l as f32) + 0.5 - self.origin.0);
        let mut inside = [true; RUN_LANES];
        for p in &self.planes {
            let by = p[1] * ry;
            for (ok, &x) in inside.iter_mut().zip(&rx) {
                *ok &= p[0] * x + by + p[2] >= 0.0;
            }
        }
        let n = (px1 - px0) as usize;
        let mask = inside.iter().take(n).enumerate().fold(0u32, |m, (l, &ok)| m | (u32::from(ok) << l));
        if mask == 0 {
            return (px0, px0);
        }
        (px0 + i64::from(mask.trailing_zeros()), px0 + i64::from(32 - mask.leading_zeros()))
    }

    /// [`Quad::centre_run`] for any row: from the ends of
    /// [`Quad::centre_span`] inwards.
    #[inline(always)]
    fn centre_run_walk(&self, py: i64, px0: i64, px1: i64) -> (i64, i64) {
        let (mut c0, mut c1) = self.centre_span(py, px0, px1);
        while c0 < c1 && !self.holds_centre(c0, py) {
            c0 += 1;
        }
        while c1 > c0 && !self.holds_centre(c1 - 1, py) {
            c1 -= 1;
        }
        (c0, c1)
    }

    /// The samples of pixel (px, py) inside the quad, and their centroid
    /// (raster coordinates); `None` when there are none.
    #[inline(always)]
    fn cover(&self, samples: &Samples, px: i64, py: i64) -> Option<(u64, f32, f32)> {
        let (rx, ry) = (px as f32 - self.origin.0, py as f32 - self.origin.1);
        let base: [f32; 4] = std::array::from_fn(|e| self.planes[e][0] * rx + self.planes[e][1] * ry + self.planes[e][2]);
        if (0..4).any(|e| base[e] + self.hi[e] < 0.0) {
            return None;
        }
        let ns = samples.ns;
        if (0..4).all(|e| base[e] + self.lo[e] >= 0.0) {
            // The whole pixel square is inside: every sample is covered.
            let full = u64::MAX >> (64 - ns);
            return Some((full, px as f32 + 0.5, py as f32 + 0.5));
        }
        if ns <= LANES {
            // Only the edges that cross the pixel can reject a sample: one
            // for most pixels along a large micropolygon's border, two at
            // its corners; tested against every slot at once.
            let crossing: u32 = (0..4).map(|e| u32::from(base[e] + self.lo[e] < 0.0) << e).sum();
            let plane = |e: u32| {
                let pl = &self.planes[e as usize];
                [pl[0], pl[1], base[e as usize]]
            };
            let first = crossing.trailing_zeros();
            let rest = crossing & crossing.wrapping_sub(1);
            if rest == 0 {
                return cover_lanes(samples, px, py, &[plane(first)]);
            }
            if rest & rest.wrapping_sub(1) == 0 {
                return cover_lanes(samples, px, py, &[plane(first), plane(rest.trailing_zeros())]);
            }
            let planes: [[f32; 3]; 4] = std::array::from_fn(|e| if crossing >> e & 1 == 1 { plane(e as u32) } else { [0.0, 0.0, 1.0] });
            return cover_lanes(samples, px, py, &planes);
        }
        // Only the edges that cross the pixel can reject a sample: one for
        // most pixels along a large micropolygon's border, two at corners.
        // (Unused slots hold a plane every sample passes.)
        let mut cross = [[0.0f32, 0.0, 1.0]; 4];
        let mut nc = 0;
        for ((b, lo), pl) in base.iter().zip(&self.lo).zip(&self.planes) {
            if b + lo < 0.0 {
                cross[nc] = [pl[0], pl[1], *b];
                nc += 1;
            }
        }
        let i0 = samples.index(px, py, 0);
        let (xs, ys) = (&samples.pos_x[i0..i0 + ns], &samples.pos_y[i0..i0 + ns]);
        let (fx, fy) = (px as f32, py as f32);
        let (mut mask, mut sx, mut sy, mut n) = (0u64, 0.0f32, 0.0f32, 0.0f32);
        let [p0, p1, p2, p3] = cross;
        let four = nc > 2;
        for (k, (&x, &y)) in xs.iter().zip(ys).enumerate() {
            // Offsets within the pixel: the planes are taken at its corner.
            let (x, y) = (x - fx, y - fy);
            let mut inside = (p0[0] * x + p0[1] * y + p0[2] >= 0.0) & (p1[0] * x + p1[1] * y + p1[2] >= 0.0);
            if four {
                inside &= (p2[0] * x + p2[1] * y + p2[2] >= 0.0) & (p3[0] * x + p3[1] * y + p3[2] >= 0.0);
            }
            let f = f32::from(u8::from(inside));
            mask |= u64::from(inside) << k;
            sx += f * x;
            sy += f * y;
            n += f;
        }
        if mask == 0 {
            return None;
        }
        Some((mask, sx / n + fx, sy / n + fy))
    }
}

#[cfg(test)]
mod centre_run_tests {
    use super::*;

    /// Random quads (micropolygon-sized to row-wide, convex, and
    /// triangles) and rows through them: a row's run is exactly the pixels
    /// whose centres [`Quad::holds_centre`] takes, by the lanes and by the
    /// walk alike.
    #[test]
    fn a_rows_run_is_the_centres_inside() {
        let mut seed = 0x2545_f491_u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let (mut runs, mut rows) = (0, 0);
        for k in 0..4000 {
            let size = [0.3, 1.0, 4.0, 12.0, 40.0][k % 5];
            let (cx, cy) = (200.0 + 50.0 * rnd(), 300.0 + 50.0 * rnd());
            // Corners at increasing angles around the centre: convex.
            let mut ang: [f32; 4] = std::array::from_fn(|_| rnd() * std::f32::consts::TAU);
            ang.sort_by(f32::total_cmp);
            let v: [Vec3; 4] = std::array::from_fn(|i| {
                let r = size * (0.3 + rnd());
                Vec3::new(cx + r * ang[i].cos(), cy + r * ang[i].sin(), 1.0)
            });
            let quad = if k % 7 == 0 {
                Quad::triangle(&[v[0], v[1], v[2]])
            } else {
                // Grid order (0, 1, 2, 3) -> ring (0, 1, 3, 2).
                let q = [v[0], v[1], v[3], v[2]];
                let shape = MpShape::new(&q);
                if shape.kind != MpKind::Quad {
                    continue;
                }
                Quad::new(&MpShape::ring(&q), &shape.turn)
            };
            let (x0, x1) = (ifloor(cx - 2.0 * size) - 2, ifloor(cx + 2.0 * size) + 3);
            let (y0, y1) = (ifloor(cy - 2.0 * size) - 1, ifloor(cy + 2.0 * size) + 2);
            for py in y0..y1 {
                // The whole bound's row, and a part of it.
                let cut = x0 + (rnd() * (x1 - x0) as f32) as i64;
                for (a, b) in [(x0, x1), (x0, cut), (cut, x1), (cut, (cut + 5).min(x1))] {
                    let held: Vec<i64> = (a..b).filter(|&px| quad.holds_centre(px, py)).collect();
                    for (c0, c1) in [quad.centre_run(py, a, b), quad.centre_run_walk(py, a, b)] {
                        let got: Vec<i64> = (c0..c1).collect();
                        assert_eq!(got, held, "quad {k}, row {py}, pixels {a}..{b}");
                    }
                    rows += 1;
                    runs += usize::from(!held.is_empty());
                }
            }
        }
        // The cases are not all empty or all short.
        assert!(runs > rows / 10, "{runs} of {rows} rows hold centres");
    }
}

/// [`Quad::cover`] for a pixel of at most [`LANES`] samples: the `P`
/// planes (taken at the pixel's corner) against four slots at a time, a
/// loop without branches that compiles to vector code.
#[inline(always)]
fn cover_lanes<const P: usize>(samples: &Samples, px: i64, py: i64, planes: &[[f32; 3]; P]) -> Option<(u64, f32, f32)> {
    let i0 = samples.pixel(px, py) * LANES;
    let (Some(xs), Some(ys)) =
        (samples.lane_x[i0..].first_chunk::<LANES>(), samples.lane_y[i0..].first_chunk::<LANES>())
    else {
        return None;
    };
    // Four samples at a time (one vector), four partial sums per quantity.
    // The slots past the pixel's samples hold zero offsets: they add
    // nothing to the sums, and the mask drops them.
    let ns = samples.ns;
    let (mut mask, mut sx, mut sy) = (0u64, [0.0f32; 4], [0.0f32; 4]);
    for c in 0..ns.div_ceil(4) {
        let x: [f32; 4] = std::array::from_fn(|l| xs[4 * c + l]);
        let y: [f32; 4] = std::array::from_fn(|l| ys[4 * c + l]);
        let mut ok = [true; 4];
        for p in planes {
            for l in 0..4 {
                ok[l] &= p[0] * x[l] + p[1] * y[l] + p[2] >= 0.0;
            }
        }
        let mut bits = 0u64;
        for l in 0..4 {
            let f = f32::from(u8::from(ok[l]));
            sx[l] += f * x[l];
            sy[l] += f * y[l];
            bits |= u64::from(ok[l]) << l;
        }
        mask |= bits << (4 * c);
    }
    mask &= u64::MAX >> (64 - ns);
    if mask == 0 {
        return None;
    }
    let (sx, sy, n) = (sx.iter().sum::<f32>(), sy.iter().sum::<f32>(), mask.count_ones() as f32);
    Some((mask, sx / n + px as f32, sy / n + py as f32))
}

/// The composited value of one sample.
#[derive(Clone, Copy, Default)]
struct SampleValue {
    c: [f32; 3],
    a: f32,
    z: f32,
}

impl SampleValue {
    /// A sample's value from its accumulator.
    #[inline(always)]
    fn of(a: &Acc) -> Self {
        SampleValue { c: [a.c[0], a.c[1], a.c[2]], a: (a.a[0] + a.a[1] + a.a[2]) / 3.0, z: a.z }
    }

    /// One vector for the filter: colour, alpha and the weight itself
    /// (times 1) in eight lanes.
    #[inline(always)]
    fn lanes(&self) -> [f32; 8] {
        [self.c[0], self.c[1], self.c[2], self.a, 1.0, 0.0, 0.0, 0.0]
    }
}

/// Renders the window of the image: every bucket in parallel. The
/// `delayed` primitives are expanded by the first bucket their bound
/// reaches and freed after the last.
pub fn render(
    prims: &[PrimInstance],
    delayed: &[Arc<Delayed>],
    camera: &Camera,
    settings: &HiderSettings<'_>,
    stats: &Stats,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Framebuffer {
    let (wx0, wx1, wy0, wy1) = settings.window;
    let (bw, bh) = (settings.bucket.0.max(1), settings.bucket.1.max(1));
    let width = wx1.saturating_sub(wx0);
    let height = wy1.saturating_sub(wy0);
    let nbx = width.div_ceil(bw);
    let nby = height.div_ceil(bh);
    let mx = (settings.filter_xwidth * 0.5).ceil() as i64;
    let my = (settings.filter_ywidth * 0.5).ceil() as i64;
    let binning = Binning { wx0, wy0, w: width, h: height, bw, bh, nbx, nby, mx, my };

    // Bin primitives into the buckets whose sample region their raster
    // bound reaches (see [`Binning::span`]). Primitives crossing the eye
    // plane go everywhere.
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); nbx * nby];
    let mut order: Vec<(f32, u32)> = Vec::with_capacity(prims.len());
    let mut zmins = vec![0.0f32; prims.len()];
    for (i, p) in prims.iter().enumerate() {
        if let Some((zmin, [bx0, bx1, by0, by1])) = binning.range(camera, &p.camera_bound()) {
            order.push((zmin, i as u32));
            zmins[i] = zmin;
            for by in by0..by1 {
                for bx in bx0..bx1 {
                    bins[by * nbx + bx].push(i as u32);
                }
            }
        }
    }
    let mut dbins: Vec<Vec<u32>> = vec![Vec::new(); nbx * nby];
    for (j, d) in delayed.iter().enumerate() {
        if let Some((_, r)) = binning.range(camera, &d.bound) {
            if d.bin(r) {
                for by in r[2]..r[3] {
                    for bx in r[0]..r[1] {
                        dbins[by * nbx + bx].push(j as u32);
                    }
                }
            }
        }
    }
    // Front to back, so that opaque surfaces hide what comes later.
    let mut rank = vec![0u32; prims.len()];
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (r, (_, i)) in order.iter().enumerate() {
        rank[*i as usize] = r as u32;
    }
    for b in &mut bins {
        b.sort_by_key(|&i| rank[i as usize]);
    }

    let done = AtomicUsize::new(0);
    let total = nbx * nby;
    // Heaviest buckets first (by the primitives binned to them), each
    // worker taking the next one left: the buckets that finish last are
    // light ones, so no core waits long on another's (a galaxy's centre
    // bucket can hold a tenth of the frame's work). Each worker reuses its
    // scratch from bucket to bucket. The pixels do not depend on the order.
    let mut schedule: Vec<usize> = (0..total).collect();
    schedule.sort_by_key(|&b| (Reverse(bins[b].len() + dbins[b].len()), b));
    let next = AtomicUsize::new(0);
    let workers = rayon::current_num_threads().clamp(1, total.max(1));
    let bucket = |b: usize, scratch: &mut Scratch| {
        let (bx, by) = (b % nbx, b / nbx);
        let px0 = wx0 + bx * bw;
        let py0 = wy0 + by * bh;
        let px1 = (px0 + bw).min(wx1);
        let py1 = (py0 + bh).min(wy1);
        if settings.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            let n = (px1 - px0) * (py1 - py0);
            return (Tile { px0, py0, rgba: vec![0.0; n * 4], z: vec![f32::INFINITY; n] }, Band::default());
        }
        // The delayed archives this bucket reaches (nested ones too),
        // read by the first bucket that needs each.
        let mut touched: Vec<Arc<Delayed>> = dbins[b].iter().map(|&j| delayed[j as usize].clone()).collect();
        let mut exps: Vec<Arc<Expanded>> = Vec::new();
        while exps.len() < touched.len() {
            let e = touched[exps.len()].get(&binning, camera, stats);
            touched.extend(e.delayed.iter().filter(|d| d.reaches(bx, by)).cloned());
            exps.push(e);
        }
        // The bucket samples its own pixels, and on the window's edges
        // those within the filter's reach outside it.
        let outer = (
            if bx == 0 { mx } else { 0 },
            if bx + 1 == nbx { mx } else { 0 },
            if by == 0 { my } else { 0 },
            if by + 1 == nby { my } else { 0 },
        );
        let tile = {
            let mut list: Vec<(f32, &PrimInstance)> = bins[b].iter().map(|&i| (zmins[i as usize], &prims[i as usize])).collect();
            for e in &exps {
                let bin = &e.bins[(by - e.origin.1) * e.width + (bx - e.origin.0)];
                list.extend(bin.iter().map(|&i| (e.prims[i as usize].1, &e.prims[i as usize].0)));
            }
            if !exps.is_empty() {
                // Stable: the frame's own primitives keep their order.
                list.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            let list: Vec<&PrimInstance> = list.into_iter().map(|(_, p)| p).collect();
            render_bucket(&list, camera, settings, stats, (px0, px1, py0, py1), ((mx, my), outer), scratch)
        };
        for d in &touched {
            d.release(stats);
        }
        drop(exps);
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        progress(d, total);
        tile
    };
    let mut tiles: Vec<(usize, (Tile, Band))> = (0..workers)
        .into_par_iter()
        .map(|_| {
            let mut scratch = Scratch::default();
            let mut out = Vec::new();
            loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&b) = schedule.get(k) else { break };
                out.push((b, bucket(b, &mut scratch)));
            }
            out
        })
        .flatten()
        .collect();
    tiles.sort_unstable_by_key(|t| t.0);
    let (mut tiles, bands): (Vec<Tile>, Vec<Band>) = tiles.into_iter().map(|(_, t)| t).unzip();
    // The pixels along the buckets' shared edges, filtered from the
    // samples of the buckets on both sides.
    if settings.cancel.is_none_or(|c| !c.load(Ordering::Relaxed)) {
        tiles.par_iter_mut().enumerate().for_each_init(RimScratch::default, |rs, (b, t)| filter_rim(b, t, &bands, &binning, settings, rs));
    }
    drop(bands);

    let mut rgba = vec![0.0f32; width * height * 4];
    let mut z = vec![f32::INFINITY; width * height];
    for Tile { px0, py0, rgba: trgba, z: tz } in tiles {
        let tw = (px0 + bw).min(wx1) - px0;
        let th = trgba.len() / 4 / tw.max(1);
        for row in 0..th {
            let dst = (py0 - wy0 + row) * width + (px0 - wx0);
            rgba[dst * 4..(dst + tw) * 4].copy_from_slice(&trgba[row * tw * 4..(row + 1) * tw * 4]);
            z[dst..dst + tw].copy_from_slice(&tz[row * tw..(row + 1) * tw]);
        }
    }
    Framebuffer { width, height, origin: (wx0, wy0), rgba, z }
}

/// Renders one bucket of the primitives that reach it (nearest first): its
/// pixels, and the band of its samples that its neighbours filter with (see
/// [`Band`]).
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn render_bucket<'s>(
    prims: &[&PrimInstance],
    camera: &Camera,
    settings: &HiderSettings<'s>,
    stats: &Stats,
    tile: (usize, usize, usize, usize),
    ((mx, my), (left, right, top, bottom)): ((i64, i64), (i64, i64, i64, i64)),
    scratch: &mut Scratch,
) -> (Tile, Band) {
    let (px0, px1, py0, py1) = tile;
    let ns = settings.xsamples * settings.ysamples;
    let samples = Samples::new_in(
        px0 as i64 - left,
        py0 as i64 - top,
        (px1 - px0) + (left + right) as usize,
        (py1 - py0) + (top + bottom) as usize,
        settings.xsamples,
        settings.ysamples,
        std::mem::take(&mut scratch.sample_buffers),
    );
    let region = Rect {
        x0: samples.x0 as f32,
        y0: samples.y0 as f32,
        x1: (samples.x0 + samples.w as i64) as f32,
        y1: (samples.y0 + samples.h as i64) as f32,
    };
    let npix = samples.w * samples.h;
    let mut buf = std::mem::take(scratch);
    buf.reset(npix, ns);
    let mut st = BucketState {
        samples,
        region,
        buf,
        settings,
        camera,
        stats,
        prim_id: 0,
        points: 0,
        grid_serial: 0,
        slots: ns.div_ceil(SLOT),
        bins: Bins::default(),
        layers_cut: 0.0,
    };
    st.process_all(prims);
    st.composite_upto(st.bins.n);
    let mut values = std::mem::take(&mut st.buf.values);
    st.finish(&mut values);
    stats.visible_points.fetch_add(st.points, Ordering::Relaxed);
    stats.max_bucket_points.fetch_max(st.points, Ordering::Relaxed);
    // Every bin is empty now; the store serves the next bucket whole. (Cut
    // back, it grew again in every dense bucket: copies as it doubled, and
    // fresh pages for the kernel to fault in and clear, 2-5% of the seed
    // frame's time. The heaviest buckets come first, so its size is the
    // peak either way.)
    st.buf.free.clear();
    st.buf.free.extend(0..(st.buf.store.len() / CHUNK) as u32);
    let mut buf = st.buf;

    // Filter the samples into the bucket's pixels (those along an edge
    // shared with another bucket again later, from both sides' samples:
    // see [`filter_rim`]), and keep those that the neighbours' edges take.
    let s = &st.samples;
    let (tw, th) = (px1 - px0, py1 - py0);
    let mut rgba = vec![0.0f32; tw * th * 4];
    let mut z = vec![f32::INFINITY; tw * th];
    filter_samples(s, &values, settings, (tile, (mx, my)), &mut buf.filter, &mut rgba, &mut z);
    let band = Band::new(s, &values, tile, (mx, my));
    buf.values = values;
    buf.sample_buffers = st.samples.into_buffers();
    *scratch = buf;
    (Tile { px0, py0, rgba, z }, band)
}

/// A bucket's pixels, filtered: colour and alpha (four to a pixel) and
/// depth, row by row from (`px0`, `py0`).
struct Tile {
    px0: usize,
    py0: usize,
    rgba: Vec<f32>,
    z: Vec<f32>,
}

/// Scratch of [`filter_samples`].
#[derive(Default)]
struct FilterScratch {
    /// The filter's factors by column and row, a block of sums around a
    /// source pixel and the sums of the tile's pixels.
    wx: Vec<f32>,
    wy: Vec<f32>,
    block: Vec<[f32; 8]>,
    sums: Vec<[f32; 8]>,
    /// Per pixel of the region: whether the filter takes its samples (see
    /// [`needed_sources`]), and scratch for finding it.
    needed: Vec<bool>,
    live_rows: Vec<bool>,
}

/// Filters the samples `values` of the region `s` into the pixels of the
/// tile `px0..px1` x `py0..py1` (`rgba`, zero, four to a pixel), with the
/// filter reaching `mx`, `my` pixels around each; `zs` takes the nearest
/// depth of each pixel's own samples. A pixel takes the samples of the
/// region within the filter's reach: all of them where the region holds
/// its neighbourhood.
#[inline(always)]
fn filter_samples(
    s: &Samples,
    values: &[SampleValue],
    settings: &HiderSettings<'_>,
    ((px0, px1, py0, py1), (mx, my)): ((usize, usize, usize, usize), (i64, i64)),
    fs: &mut FilterScratch,
    rgba: &mut [f32],
    zs: &mut [f32],
) {
    let (hx, hy) = (settings.filter_xwidth * 0.5, settings.filter_ywidth * 0.5);
    let filter = settings.filter;
    let ns = s.ns;
    if let Some(factors) = filter.factors() {
        // Source pixel by source pixel: its samples' x and y factors for the
        // 2 m + 1 columns and rows of pixels around it (a weight is their
        // product, the same as `weight` gives), its samples weighted into a
        // block of sums for those pixels, and the block into the pixels of
        // the tile it reaches.
        let (kx, ky) = ((2 * mx + 1) as usize, (2 * my + 1) as usize);
        let (mut fxs, mut fys) = (std::mem::take(&mut fs.wx), std::mem::take(&mut fs.wy));
        refill(&mut fxs, kx * ns, 0.0f32);
        refill(&mut fys, ky * ns, 0.0f32);
        let mut block = std::mem::take(&mut fs.block);
        refill(&mut block, kx * ky, [0.0f32; 8]);
        let (tw, th) = (px1 - px0, py1 - py0);
        let mut sums = std::mem::take(&mut fs.sums);
        refill(&mut sums, tw * th, [0.0f32; 8]);
        let (tx0, tx1, ty0, ty1) = (px0 as i64, px1 as i64, py0 as i64, py1 as i64);
        let mut needed = std::mem::take(&mut fs.needed);
        needed_sources(values, (s.w, s.h, ns), (mx as usize, my as usize), &mut fs.live_rows, &mut needed);
        // The rows and columns of pixels around a source pixel that lie in
        // the tile.
        let within = |q: i64, m: i64, k: usize, lo: i64, hi: i64| (lo - (q - m)).clamp(0, k as i64) as usize..(hi - (q - m)).clamp(0, k as i64) as usize;
        for qy in s.y0..s.y0 + s.h as i64 {
            let dys = within(qy, my, ky, ty0, ty1);
            for qx in s.x0..s.x0 + s.w as i64 {
                let dxs = within(qx, mx, kx, tx0, tx1);
                if dxs.is_empty() || dys.is_empty() || !needed[(qy - s.y0) as usize * s.w + (qx - s.x0) as usize] {
                    continue;
                }
                let i0 = s.index(qx, qy, 0);
                let (xs, ys) = (&s.pos_x[i0..i0 + ns], &s.pos_y[i0..i0 + ns]);
                let first = (qx + dxs.start as i64 - mx - tx0) as usize;
                // The common case (a 3 x 3 neighbourhood, at most 16
                // samples a pixel) in registers.
                if kx == 3 && ky == 3 && ns <= LANES {
                    let blk = filter_block::<3>(&factors, (xs, ys), (qx as f32, qy as f32), &values[i0..i0 + ns]);
                    for dy in dys.clone() {
                        let row = (qy + dy as i64 - my - ty0) as usize * tw + first;
                        for (acc, b) in sums[row..row + dxs.len()].iter_mut().zip(&blk[dy][dxs.clone()]) {
                            for k in 0..8 {
                                acc[k] += b[k];
                            }
                        }
                    }
                    continue;
                }
                // Factors by column (row), over the samples.
                for d in dxs.clone() {
                    let c = (qx + d as i64 - mx) as f32 + 0.5;
                    for (f, &x) in fxs[d * ns..(d + 1) * ns].iter_mut().zip(xs) {
                        *f = factors.x(x - c);
                    }
                }
                for d in dys.clone() {
                    let c = (qy + d as i64 - my) as f32 + 0.5;
                    for (f, &y) in fys[d * ns..(d + 1) * ns].iter_mut().zip(ys) {
                        *f = factors.y(y - c);
                    }
                }
                for dy in dys.clone() {
                    block[dy * kx + dxs.start..dy * kx + dxs.end].fill([0.0; 8]);
                }
                for (l, v) in values[i0..i0 + ns].iter().enumerate() {
                    let v8 = v.lanes();
                    for dy in dys.clone() {
                        let fy = fys[dy * ns + l];
                        for dx in dxs.clone() {
                            weigh(&mut block[dy * kx + dx], fxs[dx * ns + l] * fy, &v8);
                        }
                    }
                }
                for dy in dys.clone() {
                    let row = (qy + dy as i64 - my - ty0) as usize * tw + first;
                    for (acc, b) in sums[row..row + dxs.len()].iter_mut().zip(&block[dy * kx + dxs.start..dy * kx + dxs.end]) {
                        for k in 0..8 {
                            acc[k] += b[k];
                        }
                    }
                }
            }
        }
        for py in ty0..ty1 {
            for px in tx0..tx1 {
                let o = (py - ty0) as usize * tw + (px - tx0) as usize;
                let acc = &sums[o];
                if acc[4] != 0.0 {
                    for k in 0..4 {
                        rgba[o * 4 + k] = acc[k] / acc[4];
                    }
                }
                zs[o] = (0..ns).map(|si| values[s.index(px, py, si)].z).fold(f32::INFINITY, f32::min);
            }
        }
        (fs.wx, fs.wy, fs.sums, fs.block, fs.needed) = (fxs, fys, sums, block, needed);
    } else {
        filter_tile(s, values, ((px0, px1, py0, py1), (mx, my)), rgba, zs, |i, _, (cx, cy)| {
            let (x, y) = s.at(i);
            let (dx, dy) = (x - cx, y - cy);
            if dx.abs() > hx || dy.abs() > hy {
                0.0
            } else {
                filter.weight(dx, dy)
            }
        });
    }
}

/// The samples of a bucket's region that its neighbours' pixels along the
/// shared edges take (see [`filter_rim`]): those within twice the filter's
/// reach of its tile's edges, and those outside the tile (on the window's
/// edges). Rows `0..top` and `bottom..h` of the region are kept whole, and
/// of the rows between, the columns `0..left` and `right..w`.
#[derive(Default)]
struct Band {
    x0: i64,
    y0: i64,
    w: usize,
    h: usize,
    ns: usize,
    top: usize,
    bottom: usize,
    left: usize,
    right: usize,
    values: Vec<SampleValue>,
}

impl Band {
    /// The band of region `s` (of samples `values`) around the tile
    /// `px0..px1` x `py0..py1`, for a filter reaching `mx`, `my`.
    fn new(s: &Samples, values: &[SampleValue], (px0, px1, py0, py1): (usize, usize, usize, usize), (mx, my): (i64, i64)) -> Band {
        let (w, h, ns) = (s.w, s.h, s.ns);
        let cut = |at: i64, origin: i64, lo: usize, n: usize| ((at - origin).max(0) as usize).clamp(lo, n);
        let top = cut(py0 as i64 + 2 * my, s.y0, 0, h);
        let bottom = cut(py1 as i64 - 2 * my, s.y0, top, h);
        let left = cut(px0 as i64 + 2 * mx, s.x0, 0, w);
        let right = cut(px1 as i64 - 2 * mx, s.x0, left, w);
        let mut kept = Vec::with_capacity(((top + h - bottom) * w + (bottom - top) * (left + w - right)) * ns);
        for (y, row) in values.chunks_exact(w * ns).enumerate().take(h) {
            if y < top || y >= bottom {
                kept.extend_from_slice(row);
            } else {
                kept.extend_from_slice(&row[..left * ns]);
                kept.extend_from_slice(&row[right * ns..]);
            }
        }
        Band { x0: s.x0, y0: s.y0, w, h, ns, top, bottom, left, right, values: kept }
    }

    /// The samples of pixel (`qx`, `qy`), if the band holds them.
    fn get(&self, qx: i64, qy: i64) -> Option<&[SampleValue]> {
        let (x, y) = (qx - self.x0, qy - self.y0);
        if x < 0 || y < 0 || x >= self.w as i64 || y >= self.h as i64 {
            return None;
        }
        let (x, y) = (x as usize, y as usize);
        let side = self.left + (self.w - self.right);
        let k = if y < self.top {
            y * self.w + x
        } else if y >= self.bottom {
            self.top * self.w + (self.bottom - self.top) * side + (y - self.bottom) * self.w + x
        } else {
            let row = self.top * self.w + (y - self.top) * side;
            if x < self.left {
                row + x
            } else if x >= self.right {
                row + self.left + (x - self.right)
            } else {
                return None;
            }
        };
        self.values.get(k * self.ns..(k + 1) * self.ns)
    }
}

/// Scratch of [`filter_rim`].
#[derive(Default)]
struct RimScratch {
    filter: FilterScratch,
    values: Vec<SampleValue>,
    sample_buffers: [Vec<f32>; 4],
    rgba: Vec<f32>,
    z: Vec<f32>,
}

/// Filters again the pixels of bucket `b` (`tile`) within the filter's
/// reach of an edge it shares with another bucket, from the samples of
/// every bucket around (their [`Band`]s). Each bucket samples only its own
/// pixels (and, on the window's edges, those outside it), so these pixels'
/// neighbourhoods are split between buckets: they are filtered once every
/// bucket is done, from the same samples in the same order as if one
/// bucket held them all. Edge by edge: the strip of pixels along it, from
/// the samples within the filter's reach of those (a pixel in a corner is
/// found twice, the same both times).
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn filter_rim<'s>(b: usize, tile: &mut Tile, bands: &[Band], binning: &Binning, settings: &HiderSettings<'s>, rs: &mut RimScratch) {
    let (bx, by) = (b % binning.nbx, b / binning.nbx);
    let (px0, py0) = (tile.px0, tile.py0);
    let tw = (px0 + binning.bw).min(binning.wx0 + binning.w) - px0;
    let th = (py0 + binning.bh).min(binning.wy0 + binning.h) - py0;
    let (px1, py1) = (px0 + tw, py0 + th);
    let (mx, my) = (binning.mx as usize, binning.my as usize);
    // Per edge shared with another bucket: the strip of its pixels
    // (x0, x1, y0, y1), clipped to the tile.
    let mut strips = Vec::with_capacity(4);
    if bx > 0 {
        strips.push((px0, (px0 + mx).min(px1), py0, py1));
    }
    if bx + 1 < binning.nbx {
        strips.push((px1.saturating_sub(mx).max(px0), px1, py0, py1));
    }
    if by > 0 {
        strips.push((px0, px1, py0, (py0 + my).min(py1)));
    }
    if by + 1 < binning.nby {
        strips.push((px0, px1, py1.saturating_sub(my).max(py0), py1));
    }
    let none = SampleValue::of(&Acc::default());
    for (x0, x1, y0, y1) in strips {
        if x0 >= x1 || y0 >= y1 {
            continue;
        }
        // The samples the strip's pixels take, from the buckets that hold
        // them.
        let s = Samples::new_in(
            x0 as i64 - mx as i64,
            y0 as i64 - my as i64,
            x1 - x0 + 2 * mx,
            y1 - y0 + 2 * my,
            settings.xsamples,
            settings.ysamples,
            std::mem::take(&mut rs.sample_buffers),
        );
        let ns = s.ns;
        refill(&mut rs.values, s.w * s.h * ns, none);
        for qy in s.y0..s.y0 + s.h as i64 {
            for qx in s.x0..s.x0 + s.w as i64 {
                if let Some(v) = bands[binning.owner(qx, qy)].get(qx, qy) {
                    let i0 = s.index(qx, qy, 0);
                    rs.values[i0..i0 + ns].copy_from_slice(v);
                }
            }
        }
        let (w, h) = (x1 - x0, y1 - y0);
        refill(&mut rs.rgba, w * h * 4, 0.0);
        refill(&mut rs.z, w * h, f32::INFINITY);
        filter_samples(&s, &rs.values, settings, ((x0, x1, y0, y1), (mx as i64, my as i64)), &mut rs.filter, &mut rs.rgba, &mut rs.z);
        for y in 0..h {
            let o = ((y0 - py0 + y) * tw + (x0 - px0)) * 4;
            tile.rgba[o..o + w * 4].copy_from_slice(&rs.rgba[y * w * 4..(y + 1) * w * 4]);
        }
        rs.sample_buffers = s.into_buffers();
    }
}

/// Which pixels of a region of `w` x `h` pixels of `ns` samples (`values`,
/// pixel by pixel) the filter, reaching `mx` and `my` pixels around each,
/// must take: those within `2 mx`, `2 my` of a pixel with a sample of some
/// colour or alpha. The others reach only pixels whose every source is
/// empty, and those are black (a weighted sum of zeros) whatever the
/// weights: skipping them leaves the same values (as +0, where a negative
/// sum of weights would have made -0), and saves the filter on the empty
/// parts of a frame. (Only the separable filters' path skips them.)
/// `rows` is scratch.
fn needed_sources(values: &[SampleValue], (w, h, ns): (usize, usize, usize), (mx, my): (usize, usize), rows: &mut Vec<bool>, needed: &mut Vec<bool>) {
    let live = |p: usize| values[p * ns..(p + 1) * ns].iter().any(|v| v.a != 0.0 || v.c.iter().any(|&c| c != 0.0));
    // Live pixels within 2 mx along the row, then within 2 my of those
    // along the column.
    refill(rows, w * h, false);
    for y in 0..h {
        for x in 0..w {
            if live(y * w + x) {
                rows[y * w + x.saturating_sub(2 * mx)..y * w + (x + 2 * mx + 1).min(w)].fill(true);
            }
        }
    }
    refill(needed, w * h, false);
    for y in 0..h {
        for x in 0..w {
            if rows[y * w + x] {
                for yy in y.saturating_sub(2 * my)..(y + 2 * my + 1).min(h) {
                    needed[yy * w + x] = true;
                }
            }
        }
    }
}

/// The weighted sums the samples of source pixel (`qx`, `qy`) (at most
/// [`LANES`], at `xs`, `ys`, with values `values`) give the `K` x `K`
/// pixels around it: colour, alpha and weight in eight lanes, by row and
/// column. Every factor is found in lanes, and the sums stay in registers.
#[inline(always)]
fn filter_block<const K: usize>(factors: &crate::filter_table::Factors, (xs, ys): (&[f32], &[f32]), (qx, qy): (f32, f32), values: &[SampleValue]) -> [[[f32; 8]; K]; K] {
    let (m, ns) = ((K / 2) as f32, values.len().min(LANES));
    // The offsets from each pixel's centre, as the per-sample loop takes
    // them, x - ((qx + d - m) + 0.5), column by column (`ns` apart), and
    // their factors in one loop over them all.
    let (mut dx, mut dy) = ([[0.0f32; LANES]; K], [[0.0f32; LANES]; K]);
    let (dxf, dyf) = (dx.as_flattened_mut(), dy.as_flattened_mut());
    for d in 0..K {
        let c = d as f32 - m + 0.5;
        for l in 0..ns {
            dxf[d * ns + l] = xs[l] - (qx + c);
            dyf[d * ns + l] = ys[l] - (qy + c);
        }
    }
    let (mut fx, mut fy) = ([[0.0f32; LANES]; K], [[0.0f32; LANES]; K]);
    factors.x_into(&dxf[..K * ns], &mut fx.as_flattened_mut()[..K * ns]);
    factors.y_into(&dyf[..K * ns], &mut fy.as_flattened_mut()[..K * ns]);
    let (fx, fy) = (fx.as_flattened(), fy.as_flattened());
    let mut blk = [[[0.0f32; 8]; K]; K];
    for (l, v) in values.iter().enumerate().take(ns) {
        let v8 = v.lanes();
        for (dy, row) in blk.iter_mut().enumerate() {
            for (dx, b) in row.iter_mut().enumerate() {
                weigh(b, fx[dx * ns + l] * fy[dy * ns + l], &v8);
            }
        }
    }
    blk
}

/// Adds a sample's lanes `v8` ([`SampleValue::lanes`]) at weight `w` to the
/// sums `b`. A zero weight adds +0 instead of its product (selected, not
/// branched on: whether a jittered sample reaches a pixel is a coin toss
/// for the branch predictor), and no 0 * inf.
#[inline(always)]
fn weigh(b: &mut [f32; 8], w: f32, v8: &[f32; 8]) {
    for k in 0..8 {
        b[k] += if w == 0.0 { 0.0 } else { w * v8[k] };
    }
}

/// Filters a bucket's samples into its pixels: each pixel is the weighted
/// mean of the samples of the pixels within the margin (`mx`, `my`) around
/// it, `weight(i, (px - qx + mx, py - qy + my), (cx, cy))` weighing sample
/// `i` of pixel (qx, qy) for the pixel centred at (cx, cy); its depth is the
/// nearest of its own samples'.
#[inline(always)]
fn filter_tile(
    s: &Samples,
    values: &[SampleValue],
    ((px0, px1, py0, py1), (mx, my)): ((usize, usize, usize, usize), (i64, i64)),
    rgba: &mut [f32],
    zs: &mut [f32],
    weight: impl Fn(usize, (usize, usize), (f32, f32)) -> f32,
) {
    let ns = s.ns;
    let tw = px1 - px0;
    for py in py0 as i64..py1 as i64 {
        for px in px0 as i64..px1 as i64 {
            let (cx, cy) = (px as f32 + 0.5, py as f32 + 0.5);
            let mut acc = [0.0f32; 4];
            let mut wsum = 0.0f32;
            for qy in (py - my)..=(py + my) {
                for qx in (px - mx)..=(px + mx) {
                    if qx < s.x0 || qy < s.y0 || qx >= s.x0 + s.w as i64 || qy >= s.y0 + s.h as i64 {
                        continue;
                    }
                    let cell = ((px - qx + mx) as usize, (py - qy + my) as usize);
                    let i0 = s.index(qx, qy, 0);
                    for (i, v) in (i0..).zip(&values[i0..i0 + ns]) {
                        let w = weight(i, cell, (cx, cy));
                        if w == 0.0 {
                            continue;
                        }
                        acc[0] += w * v.c[0];
                        acc[1] += w * v.c[1];
                        acc[2] += w * v.c[2];
                        acc[3] += w * v.a;
                        wsum += w;
                    }
                }
            }
            let o = (py as usize - py0) * tw + (px as usize - px0);
            if wsum != 0.0 {
                for k in 0..4 {
                    rgba[o * 4 + k] = acc[k] / wsum;
                }
            }
            zs[o] = (0..ns).map(|si| values[s.index(px, py, si)].z).fold(f32::INFINITY, f32::min);
        }
    }
}
