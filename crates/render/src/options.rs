//! The options of RISpec 3.2 section 4.1: camera, display and renderer
//! settings fixed for a frame at WorldBegin.

use std::sync::Arc;

use crate::camera::Projection;
use crate::math::{Mat4, Vec3};
use rib::ParamList;

/// One `Display` request.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplaySpec {
    /// File name (a leading '+' is removed: it only means "another display").
    pub name: String,
    /// Driver: "file", "tiff", "png", "openexr", "framebuffer" ...
    pub kind: String,
    /// Channels: "rgb", "rgba", "z", ...
    pub mode: String,
    /// Driver parameters.
    pub params: Arc<ParamList>,
}

/// `Quantize` for one kind of channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuantizeSpec {
    /// The value 1.0 maps to (0: keep floats).
    pub one: i32,
    /// Smallest value written.
    pub min: i32,
    /// Largest value written.
    pub max: i32,
    /// Amplitude of the dither noise added before rounding.
    pub dither: f32,
}

/// The options in force.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// `Imager`: the shader run over the finished image.
    pub imager: Option<crate::attributes::ShaderRef>,
    /// `Format` x resolution.
    pub xres: u32,
    /// `Format` y resolution.
    pub yres: u32,
    /// `Format` pixel aspect ratio.
    pub pixel_aspect: f32,
    /// `FrameAspectRatio`, if given.
    pub frame_aspect: Option<f32>,
    /// `ScreenWindow` (left, right, bottom, top), if given.
    pub screen_window: Option<[f32; 4]>,
    /// `CropWindow` xmin, xmax, ymin, ymax in NDC.
    pub crop: [f32; 4],
    /// `Projection`.
    pub projection: Projection,
    /// `Clipping` near and far.
    pub clipping: (f32, f32),
    /// `PixelSamples`.
    pub pixel_samples: (f32, f32),
    /// `PixelFilter` name and widths.
    pub filter: (String, f32, f32),
    /// `Exposure` gain and gamma.
    pub exposure: (f32, f32),
    /// `Quantize "rgba"`.
    pub quantize_color: QuantizeSpec,
    /// `Quantize "z"`.
    pub quantize_z: QuantizeSpec,
    /// `Display` requests of the frame.
    pub displays: Vec<DisplaySpec>,
    /// `Option "limits" "bucketsize"`. The default is 64 x 64: each bucket
    /// dices and shades the pieces that reach it (and samples a margin of
    /// the filter's half width), so pieces that straddle buckets are
    /// shaded once per bucket. On the seed frame (two threads, the points
    /// waiting in depth bins; best and median of 5 runs taken in turns),
    /// 48 took 7.83 and 8.28 s of CPU, 64 7.17 and 7.88 s, for 83 and
    /// 101 MiB (96 and 128: no faster, 127 and 151 MiB); the same pixels.
    /// A later series of 4 had them within its noise (7.8 and 8.4 s, 7.5
    /// and 8.0 s), and so are they with the seed's shaders. (One bucket for
    /// the whole frame dices 2.2x fewer grids and 1.24x fewer
    /// micropolygons, for the same CPU time.)
    pub bucket_size: (usize, usize),
    /// `Option "limits" "gridsize"`: most micropolygons per grid.
    pub grid_size: usize,
    /// `Option "limits" "othreshold"`.
    pub othreshold: Vec3,
    /// `Option "searchpath" "archive"`.
    pub archive_path: Vec<String>,
    /// `Option "searchpath" "shader"`.
    pub shader_path: Vec<String>,
    /// `Option "searchpath" "texture"`.
    pub texture_path: Vec<String>,
    /// `Option "searchpath" "procedural"`.
    pub procedural_path: Vec<String>,
    /// `Option "statistics" "endofframe"`.
    pub statistics: i32,
    /// The transform at WorldBegin: world to camera.
    pub camera_from_world: Mat4,
    /// Other options, kept for shaders (`option()`) and the record.
    pub other: Vec<(Arc<str>, Arc<ParamList>)>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            imager: None,
            xres: 640,
            yres: 480,
            pixel_aspect: 1.0,
            frame_aspect: None,
            screen_window: None,
            crop: [0.0, 1.0, 0.0, 1.0],
            projection: Projection::Orthographic,
            clipping: (f32::EPSILON, f32::INFINITY),
            pixel_samples: (2.0, 2.0),
            filter: ("gaussian".to_string(), 2.0, 2.0),
            exposure: (1.0, 1.0),
            quantize_color: QuantizeSpec { one: 255, min: 0, max: 255, dither: 0.5 },
            quantize_z: QuantizeSpec { one: 0, min: 0, max: 0, dither: 0.0 },
            displays: Vec::new(),
            bucket_size: (64, 64),
            grid_size: 256,
            othreshold: Vec3::splat(0.996),
            archive_path: vec![".".to_string()],
            shader_path: vec![".".to_string()],
            texture_path: vec![".".to_string()],
            procedural_path: vec![".".to_string()],
            statistics: 0,
            camera_from_world: Mat4::IDENTITY,
            other: Vec::new(),
        }
    }
}

impl Options {
    /// The frame aspect ratio: given, or from the resolution.
    pub fn frame_aspect(&self) -> f32 {
        self.frame_aspect.unwrap_or(self.xres as f32 * self.pixel_aspect / self.yres.max(1) as f32)
    }

    /// The pixels of the crop window: x0, x1, y0, y1 (half-open), as PRMan
    /// rounds them (ceil of each edge), so that abutting crop windows tile
    /// the image exactly.
    pub fn crop_pixels(&self) -> (usize, usize, usize, usize) {
        let [x0, x1, y0, y1] = self.crop;
        let fx = |f: f32| ((f.clamp(0.0, 1.0) * self.xres as f32).ceil() as usize).min(self.xres as usize);
        let fy = |f: f32| ((f.clamp(0.0, 1.0) * self.yres as f32).ceil() as usize).min(self.yres as usize);
        (fx(x0), fx(x1), fy(y0), fy(y1))
    }
}
