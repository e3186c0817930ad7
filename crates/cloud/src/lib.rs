//! The foundation of gpsort: the point-cloud type with an explicit validity mask, reading and
//! writing the files depth cameras and PCL produce (PCD, PLY, 16-bit depth PNG), simple filters,
//! and a kd-tree for neighbour search.
//!
//! Everything downstream builds on [`Cloud`]. This crate knows nothing about tables, objects,
//! descriptors or classes: it holds points and moves them between memory and files.

mod cloud;
pub mod filter;
pub mod frame;
pub mod io;
pub mod kdtree;
pub mod mosd;

pub use cloud::{
    Cloud, ExtraField, Normals, Point, RgbStorage, Rgba, ScalarType, Subset, Viewpoint,
};
pub use kdtree::{KdTree, Neighbour};
