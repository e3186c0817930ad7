//! Loading the real RGB-D object frames of `data/real/objects/<cat>/<inst>/view0-*`: a 16-bit
//! depth PNG, its intrinsics JSON (`fx, fy, cx, cy, depth_scale, width, height`) and the
//! object's 8-bit mask. Shared by `tests/real_sensors.rs` and `examples/real.rs`.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use gpsort_cloud::Cloud;
use gpsort_cloud::io::depth_png::{self, Intrinsics};

/// The repository's `data/real`.
pub fn data_real() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data/real")
}

/// One object frame: the organized cloud and the object's pixels.
pub struct Frame {
    /// `<category>/<instance>`.
    pub name: String,
    pub cloud: Cloud,
    pub mask: Vec<bool>,
}

fn intrinsics(path: &Path) -> Result<(Intrinsics, usize, usize), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let get = |k: &str| {
        v[k].as_f64()
            .ok_or_else(|| format!("{}: no number `{k}`", path.display()))
    };
    let k = Intrinsics {
        fx: get("fx")? as f32,
        fy: get("fy")? as f32,
        cx: get("cx")? as f32,
        cy: get("cy")? as f32,
        depth_scale: get("depth_scale")? as f32,
    };
    Ok((k, get("width")? as usize, get("height")? as usize))
}

fn mask(path: &Path, width: usize, height: usize) -> Result<Vec<bool>, String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let file = std::fs::File::open(path).map_err(|e| err(&e))?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .map_err(|e| err(&e))?;
    let info = reader.info();
    if (info.width as usize, info.height as usize) != (width, height)
        || info.color_type != png::ColorType::Grayscale
        || info.bit_depth != png::BitDepth::Eight
    {
        return Err(err(
            &"not an 8-bit greyscale mask of the depth image's size",
        ));
    }
    let mut buf = vec![
        0u8;
        reader
            .output_buffer_size()
            .ok_or_else(|| err(&"too large"))?
    ];
    let f = reader.next_frame(&mut buf).map_err(|e| err(&e))?;
    Ok(buf[..f.buffer_size()]
        .chunks_exact(f.line_size)
        .flat_map(|row| row[..width].iter().map(|&m| m > 0))
        .collect())
}

/// Read the frame in directory `dir` (`view0-depth.png`, `view0-intrinsics.json`,
/// `view0-mask.png`).
pub fn read(dir: &Path, root: &Path) -> Result<Frame, String> {
    let (k, w, h) = intrinsics(&dir.join("view0-intrinsics.json"))?;
    let depth = dir.join("view0-depth.png");
    let cloud = depth_png::read(&depth, &k).map_err(|e| e.to_string())?;
    if (cloud.width(), cloud.height()) != (w, h) {
        return Err(format!(
            "{}: size differs from the intrinsics",
            depth.display()
        ));
    }
    let mask = mask(&dir.join("view0-mask.png"), w, h)?;
    let name = dir
        .strip_prefix(root.join("objects"))
        .unwrap_or(dir)
        .display()
        .to_string();
    Ok(Frame { name, cloud, mask })
}

/// Every object frame (a directory with `view0-depth.png`) under `root/objects`, sorted.
pub fn all(root: &Path) -> Result<Vec<Frame>, String> {
    let list = |d: &Path| -> Result<Vec<PathBuf>, String> {
        let mut v: Vec<PathBuf> = std::fs::read_dir(d)
            .map_err(|e| format!("{}: {e}", d.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .collect();
        v.sort();
        Ok(v)
    };
    let mut frames = Vec::new();
    for cat in list(&root.join("objects"))? {
        for inst in list(&cat)? {
            if inst.join("view0-depth.png").exists() {
                frames.push(read(&inst, root)?);
            }
        }
    }
    Ok(frames)
}

/// Intersection over union of a set of pixel indices with the mask.
pub fn iou(indices: &[u32], mask: &[bool]) -> f64 {
    let area = mask.iter().filter(|&&m| m).count();
    let inter = indices.iter().filter(|&&i| mask[i as usize]).count();
    inter as f64 / (area + indices.len() - inter).max(1) as f64
}
