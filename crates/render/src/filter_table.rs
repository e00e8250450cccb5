//! A pixel filter sampled on a fine lattice, for the hider's inner loop.
//!
//! Every sample is weighted for every pixel whose filter reaches it; with a
//! Gaussian that is an `exp` per pair and dominated the filtering cost. The
//! table holds the exact weights at 1/64-pixel steps and interpolates
//! bilinearly between them: the pixel value is a ratio of weighted sums, so
//! the relative error this adds is below 1e-4 for the smooth filters and
//! zero where a filter is constant (box).

use crate::filter::PixelFilter;

/// Lattice steps per pixel.
const STEPS: f32 = 64.0;

/// The filter on a lattice over its support.
pub struct FilterTable {
    hx: f32,
    hy: f32,
    nx: usize,
    ny: usize,
    w: Vec<f32>,
    /// Box filters are exact without a table.
    constant: bool,
    /// For a separable filter (the lattice is the outer product of its
    /// middle row and column to 1e-6 of the peak): the row scaled by the
    /// centre's inverse, and the column; a weight is then two 1-D lookups.
    rows: Option<(Vec<f32>, Vec<f32>)>,
}

impl FilterTable {
    /// Tabulates `filter`, whose support is `xwidth` x `ywidth` pixels.
    pub fn new(filter: &PixelFilter, xwidth: f32, ywidth: f32) -> Self {
        let (hx, hy) = (0.5 * xwidth, 0.5 * ywidth);
        let nx = (xwidth * STEPS).ceil() as usize + 1;
        let ny = (ywidth * STEPS).ceil() as usize + 1;
        let mut w = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            let dy = -hy + ywidth * j as f32 / (ny - 1) as f32;
            for i in 0..nx {
                let dx = -hx + xwidth * i as f32 / (nx - 1) as f32;
                w.push(filter.weight(dx, dy));
            }
        }
        let constant = filter.kind() == crate::filter::FilterKind::Box;
        let centre = filter.weight(0.0, 0.0);
        let row: Vec<f32> = (0..nx).map(|i| filter.weight(-hx + xwidth * i as f32 / (nx - 1) as f32, 0.0)).collect();
        let col: Vec<f32> = (0..ny).map(|j| filter.weight(0.0, -hy + ywidth * j as f32 / (ny - 1) as f32)).collect();
        let peak = w.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        let separable = centre.abs() > 1e-3 * peak
            && (0..ny).all(|j| (0..nx).all(|i| (w[j * nx + i] - row[i] * col[j] / centre).abs() <= 1e-6 * peak));
        let rows = separable.then(|| (row.iter().map(|x| x / centre).collect(), col));
        FilterTable { hx, hy, nx, ny, w, constant, rows }
    }

    /// The weight at offset (dx, dy) pixels from the pixel centre.
    #[inline]
    pub fn weight(&self, dx: f32, dy: f32) -> f32 {
        if dx.abs() > self.hx || dy.abs() > self.hy {
            return 0.0;
        }
        if self.is_separable() {
            return self.x_factor(dx) * self.y_factor(dy);
        }
        let fx = (dx + self.hx) / (2.0 * self.hx) * (self.nx - 1) as f32;
        let fy = (dy + self.hy) / (2.0 * self.hy) * (self.ny - 1) as f32;
        let (ix, iy) = ((fx as usize).min(self.nx - 2), (fy as usize).min(self.ny - 2));
        let (tx, ty) = (fx - ix as f32, fy - iy as f32);
        let r0 = iy * self.nx + ix;
        let r1 = r0 + self.nx;
        let a = self.w[r0] + (self.w[r0 + 1] - self.w[r0]) * tx;
        let b = self.w[r1] + (self.w[r1 + 1] - self.w[r1]) * tx;
        a + (b - a) * ty
    }

    /// Whether every weight is a product `x_factor(dx) * y_factor(dy)`
    /// (box and Gaussian filters): then a sample's two factors, found once,
    /// weigh it for every pixel it reaches.
    pub fn is_separable(&self) -> bool {
        self.constant || self.rows.is_some()
    }

    /// The factors of a separable filter; `None` for the others.
    pub fn factors(&self) -> Option<Factors<'_>> {
        match &self.rows {
            _ if self.constant => Some(Factors { hx: self.hx, hy: self.hy, row: &[], col: &[] }),
            Some((row, col)) => Some(Factors { hx: self.hx, hy: self.hy, row: &row[..self.nx], col: &col[..self.ny] }),
            None => None,
        }
    }

    /// The x factor of a separable filter (0 outside the support, and for
    /// a filter that is not separable); with [`FilterTable::y_factor`],
    /// `weight(dx, dy)` is exactly their product.
    #[inline]
    pub fn x_factor(&self, dx: f32) -> f32 {
        self.factors().map_or(0.0, |f| f.x(dx))
    }

    /// The y factor of a separable filter (0 outside the support).
    #[inline]
    pub fn y_factor(&self, dy: f32) -> f32 {
        self.factors().map_or(0.0, |f| f.y(dy))
    }
}

/// A separable filter's factors ([`FilterTable::factors`]), what
/// [`FilterTable::x_factor`] and [`FilterTable::y_factor`] give, with the
/// table found once rather than per call (a bucket asks for six per
/// sample).
#[derive(Clone, Copy, Debug)]
pub struct Factors<'a> {
    hx: f32,
    hy: f32,
    /// The tabulated row and column; empty for a box filter (1 within the
    /// support).
    row: &'a [f32],
    col: &'a [f32],
}

impl Factors<'_> {
    /// The factor at offset `d` of the support `-h..=h` tabulated in `v`
    /// (1 inside it when `v` is empty): [`Factors::factors_into`] at one
    /// offset. (Not inlined: only the general filter path calls it per
    /// sample, and inlined into `render_bucket` it cost the 3x3 path 2%
    /// more instructions on an empty frame; called, 2% fewer.)
    #[inline(never)]
    fn factor(d: f32, h: f32, v: &[f32]) -> f32 {
        let mut out = [0.0];
        Self::factors_into(&[d], &mut out, h, v);
        out[0]
    }

    /// The factors at offsets `d`, into `out`, in one loop without
    /// branches (vector code).
    #[inline(always)]
    fn factors_into(d: &[f32], out: &mut [f32], h: f32, v: &[f32]) {
        if v.len() < 2 {
            for (o, &d) in out.iter_mut().zip(d) {
                *o = if d.abs() > h { 0.0 } else { 1.0 };
            }
            return;
        }
        let n = v.len();
        for (o, &d) in out.iter_mut().zip(d) {
            let f = (d + h) / (2.0 * h) * (n - 1) as f32;
            // Out of the support f may be out of range too: the index is
            // clamped, and the weight replaced by 0.
            let i = ((f as i32).max(0) as usize).min(n - 2);
            let w = lerp_at(v, i, f - i as f32);
            *o = if d.abs() > h { 0.0 } else { w };
        }
    }

    /// [`Factors::x`] at the offsets `dx`, into `out`.
    #[inline(always)]
    pub fn x_into(&self, dx: &[f32], out: &mut [f32]) {
        Self::factors_into(dx, out, self.hx, self.row)
    }

    /// [`Factors::y`] at the offsets `dy`, into `out`.
    #[inline(always)]
    pub fn y_into(&self, dy: &[f32], out: &mut [f32]) {
        Self::factors_into(dy, out, self.hy, self.col)
    }

    /// [`FilterTable::x_factor`].
    #[inline(always)]
    pub fn x(&self, dx: f32) -> f32 {
        Self::factor(dx, self.hx, self.row)
    }

    /// [`FilterTable::y_factor`].
    #[inline(always)]
    pub fn y(&self, dy: f32) -> f32 {
        Self::factor(dy, self.hy, self.col)
    }
}

/// `v[i] + (v[i + 1] - v[i]) t`.
#[inline(always)]
fn lerp_at(v: &[f32], i: usize, t: f32) -> f32 {
    v[i] + (v[i + 1] - v[i]) * t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separable_filters_are_found_and_radial_ones_are_not() {
        for (name, w, separable) in [("gaussian", 2.0, true), ("box", 1.0, true), ("catmull-rom", 4.0, false), ("disk", 2.0, false), ("blackman-harris", 4.0, false)] {
            let f = PixelFilter::from_name(name, w, w).expect("known filter");
            assert_eq!(FilterTable::new(&f, w, w).rows.is_some(), separable, "{name}");
        }
    }

    #[test]
    fn table_matches_the_filter() {
        for (name, w) in [("gaussian", 2.0), ("catmull-rom", 4.0), ("triangle", 2.0), ("sinc", 4.0), ("box", 1.0)] {
            let f = PixelFilter::from_name(name, w, w).expect("known filter");
            let t = FilterTable::new(&f, w, w);
            let peak = f.weight(0.0, 0.0);
            for k in 0..997 {
                let dx = (k as f32 * 0.618_034).fract() * w - 0.5 * w;
                let dy = (k as f32 * 0.414_214).fract() * w - 0.5 * w;
                let err = (t.weight(dx, dy) - f.weight(dx, dy)).abs();
                assert!(err <= 2e-3 * peak, "{name} at ({dx}, {dy}): {} vs {}", t.weight(dx, dy), f.weight(dx, dy));
            }
        }
    }

    #[test]
    fn factors_in_lanes_are_the_scalar_ones() {
        for (name, w) in [("gaussian", 2.0), ("box", 1.0), ("gaussian", 3.0)] {
            let f = PixelFilter::from_name(name, w, w).expect("known filter");
            let t = FilterTable::new(&f, w, w);
            let fs = t.factors().expect("separable");
            let mut d: Vec<f32> = (0..1600).map(|k| (k as f32 * 0.618_034).fract() * 1.6 * w - 0.8 * w).collect();
            d.extend([0.5 * w, -0.5 * w, 0.5 * w + 1e-3, f32::INFINITY, f32::NEG_INFINITY, 0.0, 1e-7, -1e-7, 0.25]);
            let (mut x, mut y) = (vec![0.0; d.len()], vec![0.0; d.len()]);
            fs.x_into(&d, &mut x);
            fs.y_into(&d, &mut y);
            for (l, &d) in d.iter().enumerate() {
                assert_eq!(x[l].to_bits(), fs.x(d).to_bits(), "{name} x at {d}");
                assert_eq!(y[l].to_bits(), fs.y(d).to_bits(), "{name} y at {d}");
            }
        }
    }

    #[test]
    fn separable_weights_are_exactly_the_products_of_their_factors() {
        for (name, w, separable) in [("gaussian", 2.0, true), ("box", 1.0, true), ("gaussian", 3.0, true), ("catmull-rom", 4.0, false)] {
            let f = PixelFilter::from_name(name, w, w).expect("known filter");
            let t = FilterTable::new(&f, w, w);
            assert_eq!(t.is_separable(), separable, "{name}");
            if !separable {
                continue;
            }
            // Offsets inside and outside the support, and on its edge.
            for k in 0..1000 {
                let dx = (k as f32 * 0.618_034).fract() * 1.4 * w - 0.7 * w;
                let dy = (k as f32 * 0.414_214).fract() * 1.4 * w - 0.7 * w;
                assert_eq!(t.weight(dx, dy).to_bits(), (t.x_factor(dx) * t.y_factor(dy)).to_bits(), "{name} ({dx}, {dy})");
            }
            assert_eq!(t.x_factor(0.5 * w) * t.y_factor(0.0), t.weight(0.5 * w, 0.0));
            assert_eq!(t.x_factor(0.5 * w + 1e-3), 0.0);
        }
    }
}
