//! # lichtspiel-render
//!
//! A REYES renderer (Cook, Carpenter & Catmull 1987) for the RenderMan
//! Interface 3.2: primitives are bounded, split until small on screen,
//! diced into grids of micropolygons, shaded a grid at a time and sampled
//! into depth-sorted visible-point lists per bucket, then filtered and
//! written by display drivers.

#![warn(missing_docs)]

pub mod display;
pub mod dso;
pub mod filter;
pub mod grid;
pub mod image;
pub mod math;
pub mod prim;
pub mod program;
pub mod attributes;
pub mod camera;
pub mod hider;
pub mod shading;
pub mod texture;
pub mod options;
pub mod state;
pub mod output;
pub mod filter_table;
