//! Floating-point images and the RenderMan imaging pipeline after the pixel
//! filter (RISpec 3.2 section 4.1.2, Figure 4.2): exposure, then
//! quantization with dither.
//!
//! * **Exposure** (`RiExposure gain gamma`) applies to the colour channels
//!   only: `c' = (c * gain)^(1/gamma)`. Alpha and depth pass through. A
//!   negative `c * gain` keeps its sign (`-((-c * gain)^(1/gamma))`) instead
//!   of becoming NaN; with `gamma == 1` the result is exactly `c * gain`.
//! * **Quantize** (`RiQuantize type one min max ditheramplitude`):
//!   `level = clamp(round(one * v + ditheramplitude * random), min, max)`,
//!   `random` in `[-1, 1)`. `round` rounds halves up (`floor(x + 0.5)`).
//!   `one == 0` switches quantization off: the channel stays floating point.
//!   Colour and alpha share the colour quantizer; depth has its own, which
//!   is off by default (z stays camera-space depth, never exposed).
//!   The dither is not drawn from a shared generator: `random` is a hash of
//!   the pixel's raster coordinates and the channel index, so the same
//!   pixel always gets the same noise, whatever the bucket order, thread
//!   count or crop window.
//! * Colours are taken as they come from the hider, which composites
//!   premultiplied colour (`Ci` already holds `Oi`); the spec's "the color
//!   values will be multiplied by this alpha" is therefore not done again.
//!   A display that stores straight alpha (PNG) asks
//!   [`Imaging::process`] to divide colour by alpha first.

use rayon::prelude::*;
use std::fmt;

/// A floating-point image: `channels` interleaved values per pixel, rows
/// from the top, pixels from the left.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Values per pixel.
    pub channels: usize,
    /// `width * height * channels` values, pixel `(x, y)` channel `c` at
    /// `(y * width + x) * channels + c`.
    pub data: Vec<f32>,
}

impl Image {
    /// An image of zeros.
    pub fn new(width: usize, height: usize, channels: usize) -> Self {
        Image { width, height, channels, data: vec![0.0; width * height * channels] }
    }

    /// An image over `data`, which must hold `width * height * channels`
    /// values.
    pub fn from_data(width: usize, height: usize, channels: usize, data: Vec<f32>) -> Result<Self, String> {
        let expected = width.checked_mul(height).and_then(|n| n.checked_mul(channels));
        if expected != Some(data.len()) {
            return Err(format!(
                "image data holds {} values, {width}x{height} pixels of {channels} channels need {}",
                data.len(),
                expected.map_or("more than fit in memory".to_string(), |n| n.to_string())
            ));
        }
        Ok(Image { width, height, channels, data })
    }

    /// Whether `data` has the length the dimensions ask for.
    pub fn is_consistent(&self) -> bool {
        self.width.checked_mul(self.height).and_then(|n| n.checked_mul(self.channels)) == Some(self.data.len())
    }

    /// The values of pixel `(x, y)`.
    pub fn pixel(&self, x: usize, y: usize) -> &[f32] {
        let i = (y * self.width + x) * self.channels;
        &self.data[i..i + self.channels]
    }

    /// The values of pixel `(x, y)`, mutably.
    pub fn pixel_mut(&mut self, x: usize, y: usize) -> &mut [f32] {
        let i = (y * self.width + x) * self.channels;
        &mut self.data[i..i + self.channels]
    }

    /// One channel's values, row by row.
    pub fn channel(&self, c: usize) -> Vec<f32> {
        self.data.iter().skip(c).step_by(self.channels.max(1)).copied().collect()
    }

    /// A new image made of the listed channels of this one, in that order.
    pub fn select_channels(&self, channels: &[usize]) -> Image {
        let mut data = Vec::with_capacity(self.width * self.height * channels.len());
        for px in self.data.chunks_exact(self.channels.max(1)) {
            data.extend(channels.iter().map(|&c| px[c]));
        }
        Image { width: self.width, height: self.height, channels: channels.len(), data }
    }
}

/// What one channel of a display holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ChannelKind {
    /// A colour component: exposed, quantized with the colour quantizer.
    Color,
    /// Coverage: quantized with the colour quantizer, not exposed.
    Alpha,
    /// Camera-space depth: quantized with the depth quantizer only.
    Depth,
}

/// A display mode (`Display name type mode`): any of `rgb`, `a`, `z` in that
/// order: `rgb`, `rgba`, `rgbz`, `rgbaz`, `a`, `az`, `z`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct DisplayMode {
    /// Whether the three colour channels are output.
    pub color: bool,
    /// Whether alpha is output.
    pub alpha: bool,
    /// Whether depth is output.
    pub depth: bool,
}

impl DisplayMode {
    /// `rgb`
    pub const RGB: DisplayMode = DisplayMode { color: true, alpha: false, depth: false };
    /// `rgba`
    pub const RGBA: DisplayMode = DisplayMode { color: true, alpha: true, depth: false };
    /// `rgbaz`
    pub const RGBAZ: DisplayMode = DisplayMode { color: true, alpha: true, depth: true };
    /// `z`
    pub const Z: DisplayMode = DisplayMode { color: false, alpha: false, depth: true };

    /// The mode spelled `mode`.
    pub fn parse(mode: &str) -> Result<Self, String> {
        let (color, rest) = match mode.strip_prefix("rgb") {
            Some(rest) => (true, rest),
            None => (false, mode),
        };
        let (alpha, rest) = match rest.strip_prefix('a') {
            Some(rest) => (true, rest),
            None => (false, rest),
        };
        let (depth, rest) = match rest.strip_prefix('z') {
            Some(rest) => (true, rest),
            None => (false, rest),
        };
        if !rest.is_empty() || !(color || alpha || depth) {
            return Err(format!(
                "unsupported display mode \"{mode}\"; supported modes: rgb, rgba, rgbz, rgbaz, a, az, z"
            ));
        }
        Ok(DisplayMode { color, alpha, depth })
    }

    /// The RIB spelling.
    pub fn name(&self) -> &'static str {
        match (self.color, self.alpha, self.depth) {
            (true, false, false) => "rgb",
            (true, true, false) => "rgba",
            (true, false, true) => "rgbz",
            (true, true, true) => "rgbaz",
            (false, true, false) => "a",
            (false, true, true) => "az",
            (false, false, true) => "z",
            (false, false, false) => "",
        }
    }

    /// Number of channels.
    pub fn channels(&self) -> usize {
        3 * self.color as usize + self.alpha as usize + self.depth as usize
    }

    /// What each channel holds, in order.
    pub fn kinds(&self) -> Vec<ChannelKind> {
        let mut k = Vec::with_capacity(5);
        if self.color {
            k.extend([ChannelKind::Color; 3]);
        }
        if self.alpha {
            k.push(ChannelKind::Alpha);
        }
        if self.depth {
            k.push(ChannelKind::Depth);
        }
        k
    }

    /// Conventional channel names, in order: `R`, `G`, `B`, `A`, `Z`.
    pub fn channel_names(&self) -> Vec<&'static str> {
        let mut n = Vec::with_capacity(5);
        if self.color {
            n.extend(["R", "G", "B"]);
        }
        if self.alpha {
            n.push("A");
        }
        if self.depth {
            n.push("Z");
        }
        n
    }

    /// Index of the alpha channel, if output.
    pub fn alpha_index(&self) -> Option<usize> {
        self.alpha.then_some(3 * self.color as usize)
    }

    /// This mode's channels picked from a five-channel `R G B A Z` image.
    pub fn select(&self, rgbaz: &Image) -> Image {
        assert_eq!(rgbaz.channels, 5, "DisplayMode::select takes an R G B A Z image");
        let mut idx = Vec::with_capacity(5);
        if self.color {
            idx.extend([0, 1, 2]);
        }
        if self.alpha {
            idx.push(3);
        }
        if self.depth {
            idx.push(4);
        }
        rgbaz.select_channels(&idx)
    }
}

impl fmt::Display for DisplayMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `RiExposure gain gamma`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exposure {
    /// Multiplier.
    pub gain: f32,
    /// Gamma: the output is raised to `1/gamma`.
    pub gamma: f32,
}

impl Default for Exposure {
    /// `Exposure 1 1` (RISpec 3.2 Table 4.3).
    fn default() -> Self {
        Exposure { gain: 1.0, gamma: 1.0 }
    }
}

impl Exposure {
    /// An exposure; gain must be finite, gamma finite and positive.
    pub fn new(gain: f32, gamma: f32) -> Result<Self, String> {
        if !gain.is_finite() {
            return Err(format!("Exposure: gain must be a finite number, not {gain}"));
        }
        if !(gamma.is_finite() && gamma > 0.0) {
            return Err(format!("Exposure: gamma must be a positive number, not {gamma}"));
        }
        Ok(Exposure { gain, gamma })
    }

    /// Whether this exposure leaves values unchanged.
    pub fn is_identity(&self) -> bool {
        self.gain == 1.0 && self.gamma == 1.0
    }

    /// `(c * gain)^(1/gamma)`, sign preserved for negative values.
    pub fn apply(&self, c: f32) -> f32 {
        let v = c * self.gain;
        if self.gamma == 1.0 {
            v
        } else {
            v.signum() * v.abs().powf(1.0 / self.gamma)
        }
    }
}

/// `RiQuantize type one min max ditheramplitude`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quantize {
    /// The level 1.0 maps to; 0 for no quantization (floating-point output).
    pub one: i32,
    /// Smallest level.
    pub min: i32,
    /// Largest level.
    pub max: i32,
    /// Amplitude of the dither noise, in levels.
    pub dither: f32,
}

impl Default for Quantize {
    /// The colour default, [`Quantize::COLOR`].
    fn default() -> Self {
        Quantize::COLOR
    }
}

impl Quantize {
    /// Colour and alpha default: 8 bits, dithered by half a level
    /// (`Quantize "rgba" 255 0 255 0.5`).
    pub const COLOR: Quantize = Quantize { one: 255, min: 0, max: 255, dither: 0.5 };
    /// No quantization: floating-point output (`Quantize "z" 0 0 0 0`, the
    /// depth default).
    pub const FLOAT: Quantize = Quantize { one: 0, min: 0, max: 0, dither: 0.0 };

    /// A quantizer; with `one != 0`, `min <= max` is required, and the
    /// dither amplitude must be finite and not negative.
    pub fn new(one: i32, min: i32, max: i32, dither: f32) -> Result<Self, String> {
        let q = Quantize { one, min, max, dither };
        q.validate()?;
        Ok(q)
    }

    /// Checks the invariants [`Quantize::new`] asks for.
    pub fn validate(&self) -> Result<(), String> {
        if self.is_float() {
            return Ok(());
        }
        if self.min > self.max {
            return Err(format!("Quantize: min {} is greater than max {}", self.min, self.max));
        }
        if !(self.dither.is_finite() && self.dither >= 0.0) {
            return Err(format!("Quantize: dither amplitude must be a number >= 0, not {}", self.dither));
        }
        Ok(())
    }

    /// Whether quantization is off (`one == 0`).
    pub fn is_float(&self) -> bool {
        self.one == 0
    }

    /// The level for value `v` with dither noise `noise` in `[-1, 1]`:
    /// `clamp(floor(one * v + dither * noise + 0.5), min, max)`. NaN maps to
    /// level 0 clamped, infinities to the nearer bound. Only for
    /// `one != 0`.
    pub fn level(&self, v: f32, noise: f32) -> i64 {
        let x = f64::from(self.one) * f64::from(v) + f64::from(self.dither) * f64::from(noise);
        let l = if x.is_nan() {
            0
        } else {
            // saturating float-to-int cast; infinities go to the ends
            (x + 0.5).floor() as i64
        };
        l.clamp(i64::from(self.min), i64::from(self.max))
    }

    /// [`Quantize::level`] with this pixel's dither noise.
    pub fn quantize(&self, v: f32, x: u32, y: u32, channel: u32) -> i64 {
        let noise = if self.dither == 0.0 { 0.0 } else { dither_noise(x, y, channel) };
        self.level(v, noise)
    }
}

/// The dither noise of channel `channel` of raster pixel `(x, y)`: a hash of
/// the three mapped to `[-1, 1)`. Deterministic and independent of any
/// other state.
pub fn dither_noise(x: u32, y: u32, channel: u32) -> f32 {
    let key = u64::from(x) | (u64::from(y) << 32);
    let h = splitmix64(splitmix64(key) ^ (u64::from(channel).wrapping_add(1)).wrapping_mul(0xD6E8_FEB8_6659_FD93));
    // top 24 bits: exactly representable, uniform on [0, 1)
    let u = (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32);
    2.0 * u - 1.0
}

/// The SplitMix64 finalizer (Steele, Lea & Flood 2014).
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The imaging settings that apply after filtering: exposure, the two
/// quantizers and where the image lies in the raster (for the dither).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Imaging {
    /// `Exposure`.
    pub exposure: Exposure,
    /// `Quantize "rgba"`: colour and alpha.
    pub color: Quantize,
    /// `Quantize "z"`: depth.
    pub depth: Quantize,
    /// Raster coordinates of the image's top-left pixel (the crop window's
    /// corner), so that the dither of a pixel is the same whichever part of
    /// the frame is rendered.
    pub origin: (u32, u32),
}

impl Default for Imaging {
    fn default() -> Self {
        Imaging { exposure: Exposure::default(), color: Quantize::COLOR, depth: Quantize::FLOAT, origin: (0, 0) }
    }
}

/// What a channel of a processed image holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// Floating-point values (quantization off).
    Float,
    /// Integer levels of this quantizer, stored as `f32` (exact up to 2^24).
    Levels(Quantize),
}

/// An image after exposure and quantization, with what each channel holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Processed {
    /// The values: floats or integer levels, per [`Processed::samples`].
    pub image: Image,
    /// One entry per channel.
    pub samples: Vec<Sample>,
}

impl Processed {
    /// Whether every channel holds integer levels.
    pub fn all_levels(&self) -> bool {
        self.samples.iter().all(|s| matches!(s, Sample::Levels(_)))
    }

    /// The smallest and largest level any quantized channel may hold, if
    /// any channel is quantized.
    pub fn level_range(&self) -> Option<(i32, i32)> {
        self.samples
            .iter()
            .filter_map(|s| match s {
                Sample::Levels(q) => Some((q.min, q.max)),
                Sample::Float => None,
            })
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    }

    /// The image as floating point: quantized channels become `level / one`
    /// (so 1.0 stays 1.0, with the quantizer's steps, clamping and dither),
    /// float channels are unchanged. This is what float files and the
    /// in-memory display hold.
    pub fn to_float(&self) -> Image {
        let mut out = self.image.clone();
        let n = out.channels.max(1);
        for px in out.data.chunks_exact_mut(n) {
            for (v, s) in px.iter_mut().zip(&self.samples) {
                if let Sample::Levels(q) = s {
                    *v /= q.one as f32;
                }
            }
        }
        out
    }
}

impl Imaging {
    /// The quantizer of each channel of `mode`.
    pub fn quantizers(&self, mode: DisplayMode) -> Vec<Quantize> {
        mode.kinds()
            .into_iter()
            .map(|k| match k {
                ChannelKind::Color | ChannelKind::Alpha => self.color,
                ChannelKind::Depth => self.depth,
            })
            .collect()
    }

    /// Runs exposure and quantization over `image`, whose channels are
    /// those of `mode` in order. With `unpremultiply`, colour is divided by
    /// alpha (where alpha is not zero) before exposure, for displays that
    /// store straight alpha.
    pub fn process(&self, image: &Image, mode: DisplayMode, unpremultiply: bool) -> Result<Processed, String> {
        if image.channels != mode.channels() {
            return Err(format!(
                "display mode \"{mode}\" has {} channels, the image {}",
                mode.channels(),
                image.channels
            ));
        }
        if !image.is_consistent() {
            return Err(format!(
                "image data holds {} values, not {}x{}x{}",
                image.data.len(),
                image.width,
                image.height,
                image.channels
            ));
        }
        self.color.validate()?;
        self.depth.validate()?;
        let kinds = mode.kinds();
        let quant = self.quantizers(mode);
        let alpha = mode.alpha_index().filter(|_| unpremultiply && mode.color);
        let mut out = image.clone();
        let n = out.channels.max(1);
        // Row by row on every core (a pixel's values depend only on it and
        // its position): it runs after the frame, when nothing else does.
        let width = image.width.max(1);
        out.data.par_chunks_mut(n * width).enumerate().for_each(|(row, line)| {
            for (col, px) in line.chunks_exact_mut(n).enumerate() {
                let i = row * width + col;
                let x = self.origin.0.wrapping_add((i % image.width) as u32);
                let y = self.origin.1.wrapping_add((i / image.width) as u32);
                let a = alpha.map(|ai| px[ai]);
                for (c, v) in px.iter_mut().enumerate() {
                    if kinds[c] == ChannelKind::Color {
                        if let Some(a) = a.filter(|&a| a != 0.0) {
                            *v /= a;
                        }
                        *v = self.exposure.apply(*v);
                    }
                    if !quant[c].is_float() {
                        *v = quant[c].quantize(*v, x, y, c as u32) as f32;
                    }
                }
            }
        });
        let samples = quant.iter().map(|&q| if q.is_float() { Sample::Float } else { Sample::Levels(q) }).collect();
        Ok(Processed { image: out, samples })
    }
}
