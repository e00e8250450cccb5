//! The attribute state of RISpec 3.2 section 4.2, as captured by each
//! primitive.

use std::sync::Arc;

use crate::math::{Mat4, Vec3};
use rib::ParamList;

/// A shader bound by a request: its name and parameter list.
#[derive(Clone, Debug, PartialEq)]
pub struct ShaderRef {
    /// The shader's name ("plastic").
    pub name: Arc<str>,
    /// Its parameters as given.
    pub params: Arc<ParamList>,
    /// Shader space to camera space (the transform at binding time).
    pub camera_from_shader: Mat4,
}

/// The attributes a primitive is rendered with.
#[derive(Clone, Debug, PartialEq)]
pub struct Attributes {
    /// `Color`.
    pub color: Vec3,
    /// `Opacity`.
    pub opacity: Vec3,
    /// `TextureCoordinates`: (s, t) at the corners (0,0), (1,0), (0,1), (1,1).
    pub st: [f32; 8],
    /// `Surface`.
    pub surface: Option<Arc<ShaderRef>>,
    /// `Displacement`.
    pub displacement: Option<Arc<ShaderRef>>,
    /// `Atmosphere`.
    pub atmosphere: Option<Arc<ShaderRef>>,
    /// Indices (into the frame's light list) of the lights that are on.
    pub lights: Vec<usize>,
    /// `Sides` (1 or 2).
    pub sides: u8,
    /// Whether `Orientation "inside"` / `ReverseOrientation` is in force
    /// (relative to the handedness of the current transform).
    pub inside: bool,
    /// `ShadingRate`: micropolygon area in pixels.
    pub shading_rate: f32,
    /// `ShadingInterpolation "smooth"` (else "constant").
    pub smooth: bool,
    /// `Matte`.
    pub matte: bool,
    /// `Attribute "identifier" "name"`.
    pub name: Option<Arc<str>>,
    /// `Attribute "displacementbound" "sphere"`, in camera-space units.
    pub displacement_bound: f32,
    /// The other attributes (`Attribute "user"` and renderer-specific ones).
    pub user: Vec<(Arc<str>, Arc<ParamList>)>,
}

impl Default for Attributes {
    fn default() -> Self {
        Attributes {
            color: Vec3::ONE,
            opacity: Vec3::ONE,
            st: [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0],
            surface: None,
            displacement: None,
            atmosphere: None,
            lights: Vec::new(),
            sides: 2,
            inside: false,
            shading_rate: 1.0,
            smooth: false,
            matte: false,
            name: None,
            displacement_bound: 0.0,
            user: Vec::new(),
        }
    }
}
