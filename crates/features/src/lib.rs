//! Object descriptors: surface normals, FPFH (matching PCL), k-means codebooks and Bag-of-Words
//! encoders that turn one object view into one fixed-length vector, and a global shape
//! descriptor ([`shape`]: height and footprint in metres above a given table plane).
//!
//! Input is a [`gpsort_cloud::Cloud`] of one object (and, for [`shape`], the table plane as
//! plain numbers); output is plain `f32` vectors. This crate knows nothing about how objects
//! or tables were segmented, about classifiers or about the world.
//!
//! The pipeline a caller runs per object view: [`describe`] (normals from the cloud or by
//! [`estimate_normals`], then [`fpfh()`]) gives [`Descriptors`]; a [`Codebook`] trained once with
//! [`Codebook::train`] on descriptors sampled from training views turns them, through an
//! [`Encoder`], into one L2-normalised code per view. Work runs on the current rayon pool.
//! [`csv`] writes and reads the descriptor CSV of `gpsort features fpfh`.

mod codebook;
pub mod csv;
mod eigen;
mod encode;
mod error;
mod fpfh;
mod grid;
mod llc;
mod nearest;
mod normals;
mod organized;
pub mod pair;
mod prune;
pub mod shape;
pub mod support;

pub use codebook::{Algorithm, Codebook, KMeansParams, TrainReport};
pub use encode::Encoder;
pub use error::{Error, Result};
pub use fpfh::{Descriptors, FPFH_LEN, FpfhParams, FpfhReport, FpfhVariant, describe, fpfh};
pub use normals::{Neighbourhood, NormalParams, estimate_normals};
pub use organized::{OrganizedParams, organized_normals};
