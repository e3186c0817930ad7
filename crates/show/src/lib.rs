//! Showing results: colour-coded semantic clouds, rendered pictures, plots and exports to the
//! viewers robotics people use.
//!
//! It draws what it is given; it knows nothing about how labels or probabilities were computed.
//! Text is set in a typeface compiled into the crate, so every picture and plot draws the same
//! on a machine with no fonts installed.

pub mod camera;
mod error;
pub mod export;
mod font;
mod fsutil;
pub mod image;
pub mod palette;
pub mod picture;
pub mod plots;
pub mod render;
pub mod report;
pub mod semantic;

pub use camera::{Camera, Intrinsics, Pose};
pub use error::{Error, Result};
pub use font::text_size;
pub use fsutil::write_atomic;
pub use image::{Anchor, Image, LabelStyle, Rect};
pub use palette::ClassPalette;
pub use picture::{ObjectView, View, semantic_picture};
pub use render::{
    Annotation, OrganizedStyle, PointSize, Render, SplatStyle, annotate, grid_bounds,
    render_organized, render_points, render_points_with_depth,
};
pub use semantic::{
    Label, SemanticStyle, colour_by_class, colour_by_instance, labels_from_segments,
};
