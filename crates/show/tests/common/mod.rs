//! Helpers shared by the integration tests (included with `mod common;`).

#![allow(dead_code, missing_docs)]

pub mod scene;

use std::path::PathBuf;

use gpsort_show::Image;

/// Where a test writes its pictures: `$GPSORT_SHOW_KEEP/<name>` when that is set (to look at
/// them), else a temporary directory that is removed afterwards.
pub struct OutDir {
    pub path: PathBuf,
    _tmp: Option<tempfile::TempDir>,
}

pub fn out_dir(name: &str) -> OutDir {
    match std::env::var_os("GPSORT_SHOW_KEEP") {
        Some(root) => {
            let path = PathBuf::from(root).join(name);
            std::fs::create_dir_all(&path).unwrap();
            OutDir { path, _tmp: None }
        }
        None => {
            let tmp = tempfile::tempdir().unwrap();
            OutDir {
                path: tmp.path().to_owned(),
                _tmp: Some(tmp),
            }
        }
    }
}

/// Write a picture as PNG and decode it again, so every check is on what a viewer would see.
pub fn through_png(img: &Image, dir: &OutDir, file: &str) -> Image {
    let path = dir.path.join(file);
    img.write_png(&path).unwrap();
    Image::read_png(&path).unwrap()
}

pub fn luma(c: gpsort_cloud::Rgba) -> f32 {
    0.299 * c.r as f32 + 0.587 * c.g as f32 + 0.114 * c.b as f32
}
