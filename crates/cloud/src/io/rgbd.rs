//! An RGB-D frame from image files: a 16-bit depth PNG with its intrinsics, optionally a
//! registered colour PNG (one colour per depth pixel) and an object mask PNG (non-zero on the
//! object's pixels), as an organized [`Cloud`] with the colour in its rgb channel.
//!
//! Every size is checked against the depth image before anything is combined, and every error
//! names the file that does not fit and what it does not fit.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use crate::io::depth_png::{self, CameraSpec};
use crate::io::{CameraError, Error, read_file};
use crate::{Cloud, RgbStorage, Rgba};

/// The files of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameFiles {
    /// 16-bit depth PNG.
    pub depth: PathBuf,
    /// Registered colour PNG (8- or 16-bit grey, RGB or RGBA), same size as the depth.
    pub colour: Option<PathBuf>,
    /// Object mask PNG (any PNG; a pixel is the object's when any channel is non-zero).
    pub mask: Option<PathBuf>,
}

impl FrameFiles {
    /// The files of a view stored as `data/real` does: `<stem>-depth.png`, `<stem>-color.png`
    /// (if present), `<stem>-mask.png` (if present), `<stem>-intrinsics.json` (returned as the
    /// second value). `None` when there is no `<stem>-depth.png`.
    pub fn from_stem(dir: &Path, stem: &str) -> Option<(FrameFiles, PathBuf)> {
        let file = |suffix: &str| dir.join(format!("{stem}-{suffix}"));
        let depth = file("depth.png");
        if !depth.is_file() {
            return None;
        }
        let present = |p: PathBuf| p.is_file().then_some(p);
        Some((
            FrameFiles {
                depth,
                colour: present(file("color.png")),
                mask: present(file("mask.png")),
            },
            file("intrinsics.json"),
        ))
    }
}

/// An RGB-D frame: the organized cloud (colour in its rgb channel when a colour image was
/// given) and the object mask, one entry per pixel, when one was given.
#[derive(Clone, Debug)]
pub struct Frame {
    /// The depth image's points, `width × height`.
    pub cloud: Cloud,
    /// `true` on the mask's non-zero pixels.
    pub mask: Option<Vec<bool>>,
}

/// Read a frame. The depth scale is `depth_scale` if given, else the camera's, else
/// [`depth_png::DEFAULT_DEPTH_SCALE`].
pub fn read_frame(
    files: &FrameFiles,
    camera: &CameraSpec,
    depth_scale: Option<f32>,
) -> Result<Frame, Error> {
    let k = camera.intrinsics(depth_scale);
    let depth_path = &files.depth;
    let (w, h, depth) = depth_png::decode(&read_file(depth_path)?, depth_path)?;
    let camera_error = |message: String| {
        Error::Camera(CameraError {
            path: depth_path.clone(),
            message,
        })
    };
    camera.check_size(w, h).map_err(camera_error)?;
    if !(k.depth_scale.is_finite() && k.depth_scale > 0.0) {
        return Err(camera_error(format!(
            "depth scale {} is not positive (raw depth units per metre: 1000 for millimetres)",
            k.depth_scale
        )));
    }
    if !(k.fx.is_finite() && k.fx > 0.0 && k.fy.is_finite() && k.fy > 0.0) {
        return Err(camera_error(format!(
            "focal lengths fx {} and fy {} must be positive",
            k.fx, k.fy
        )));
    }
    let mut cloud = depth_png::from_depth(w, h, &depth, &k);
    if let Some(path) = &files.colour {
        let (cw, ch, rgba) = read_colour(path)?;
        same_size(path, (cw, ch), depth_path, (w, h), "colour image")?;
        cloud.set_rgba(rgba, RgbStorage::default());
    }
    let mask = match &files.mask {
        Some(path) => {
            let (mw, mh, mask) = read_mask(path)?;
            same_size(path, (mw, mh), depth_path, (w, h), "mask")?;
            Some(mask)
        }
        None => None,
    };
    Ok(Frame { cloud, mask })
}

fn same_size(
    path: &Path,
    size: (usize, usize),
    depth: &Path,
    depth_size: (usize, usize),
    what: &str,
) -> Result<(), Error> {
    if size == depth_size {
        return Ok(());
    }
    Err(Error::Png {
        path: path.to_owned(),
        message: format!(
            "the {what} is {}x{} but the depth image {} is {}x{}; it must be registered to the depth, pixel for pixel",
            size.0,
            size.1,
            depth.display(),
            depth_size.0,
            depth_size.1
        ),
    })
}

/// A PNG decoded to 8-bit samples: `(width, height, channels, samples)`.
fn decode_8bit(path: &Path) -> Result<(usize, usize, usize, Vec<u8>), Error> {
    let bytes = read_file(path)?;
    if bytes.is_empty() {
        return Err(Error::Empty {
            path: path.to_owned(),
        });
    }
    let err = |message: String| Error::Png {
        path: path.to_owned(),
        message,
    };
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    // Palettes and low bit depths expand to 8 bits, 16-bit samples keep their high byte.
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| err(e.to_string()))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| err("image too large".into()))?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| err(e.to_string()))?;
    let (w, h) = (frame.width as usize, frame.height as usize);
    let channels = frame.color_type.samples();
    let row = frame.line_size;
    let mut out = Vec::with_capacity(w * h * channels);
    for r in buf[..frame.buffer_size()].chunks_exact(row).take(h) {
        out.extend_from_slice(&r[..w * channels]);
    }
    Ok((w, h, channels, out))
}

/// A colour PNG as one opaque colour per pixel (grey images give grey colours).
pub fn read_colour(path: &Path) -> Result<(usize, usize, Vec<Rgba>), Error> {
    let (w, h, channels, s) = decode_8bit(path)?;
    let rgba = s
        .chunks_exact(channels)
        .map(|p| match channels {
            1 | 2 => Rgba::rgb(p[0], p[0], p[0]),
            _ => Rgba::rgb(p[0], p[1], p[2]),
        })
        .collect();
    Ok((w, h, rgba))
}

/// A mask PNG: `true` where any colour channel is non-zero (alpha is ignored).
pub fn read_mask(path: &Path) -> Result<(usize, usize, Vec<bool>), Error> {
    let (w, h, channels, s) = decode_8bit(path)?;
    let colour_channels = match channels {
        2 => 1,
        4 => 3,
        c => c,
    };
    let mask = s
        .chunks_exact(channels)
        .map(|p| p[..colour_channels].iter().any(|&v| v != 0))
        .collect();
    Ok((w, h, mask))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::depth_png::Intrinsics;

    fn write_png(path: &Path, w: u32, h: u32, colour: png::ColorType, data: &[u8]) {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, w, h);
        e.set_color(colour);
        e.set_depth(png::BitDepth::Eight);
        let mut wr = e.write_header().unwrap();
        wr.write_image_data(data).unwrap();
        wr.finish().unwrap();
        std::fs::write(path, out).unwrap();
    }

    fn spec() -> CameraSpec {
        CameraSpec {
            fx: 500.0,
            fy: 500.0,
            cx: 1.5,
            cy: 1.0,
            depth_scale: None,
            size: None,
            source: None,
        }
    }

    fn depth_file(dir: &Path, w: usize, h: usize) -> PathBuf {
        let path = dir.join("d.png");
        let depth: Vec<u16> = (0..w * h).map(|i| 1000 + i as u16).collect();
        let k = Intrinsics {
            depth_scale: 1000.0,
            ..Intrinsics::KINECT_V1
        };
        let cloud = depth_png::from_depth(w, h, &depth, &k);
        depth_png::write(&path, &cloud, &k).unwrap();
        path
    }

    #[test]
    fn colour_and_mask_land_on_their_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let depth = depth_file(dir.path(), 4, 3);
        let colour = dir.path().join("c.png");
        let rgb: Vec<u8> = (0..12).flat_map(|i| [i as u8, 2 * i as u8, 3]).collect();
        write_png(&colour, 4, 3, png::ColorType::Rgb, &rgb);
        let mask = dir.path().join("m.png");
        let m: Vec<u8> = (0..12).map(|i| if i == 5 { 255 } else { 0 }).collect();
        write_png(&mask, 4, 3, png::ColorType::Grayscale, &m);
        let files = FrameFiles {
            depth,
            colour: Some(colour),
            mask: Some(mask),
        };
        let f = read_frame(&files, &spec(), None).unwrap();
        assert_eq!((f.cloud.width(), f.cloud.height()), (4, 3));
        let c = f.cloud.rgba().unwrap();
        assert_eq!(c[7], Rgba::rgb(7, 14, 3));
        let m = f.mask.unwrap();
        assert_eq!(m.iter().filter(|&&v| v).count(), 1);
        assert!(m[5]);
        // z of pixel 0 is 1000 raw units at the default scale: 1 m.
        assert!((f.cloud.point(0).unwrap()[2] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn sizes_that_do_not_fit_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let depth = depth_file(dir.path(), 4, 3);
        let colour = dir.path().join("small.png");
        write_png(&colour, 2, 2, png::ColorType::Rgb, &[0; 12]);
        let files = FrameFiles {
            depth: depth.clone(),
            colour: Some(colour),
            mask: None,
        };
        let e = read_frame(&files, &spec(), None).unwrap_err().to_string();
        assert!(
            e.contains("small.png") && e.contains("2x2") && e.contains("4x3"),
            "{e}"
        );
        let files = FrameFiles {
            depth,
            colour: None,
            mask: None,
        };
        let mut sized = spec();
        sized.size = Some((640, 480));
        let e = read_frame(&files, &sized, None).unwrap_err().to_string();
        assert!(e.contains("d.png") && e.contains("640x480"), "{e}");
        let e = read_frame(&files, &spec(), Some(0.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("d.png") && e.contains("depth scale 0"), "{e}");
        let mut off = spec();
        off.cx = 319.5;
        let e = read_frame(&files, &off, None).unwrap_err().to_string();
        assert!(e.contains("principal point"), "{e}");
    }

    #[test]
    fn intrinsics_json_and_text() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k.json");
        std::fs::write(
            &p,
            r#"{"fx": 616.4, "fy": 616.2, "cx": 310.3, "cy": 236.6, "depth_scale": 1000, "width": 640, "height": 480}"#,
        )
        .unwrap();
        let k = CameraSpec::from_arg(p.to_str().unwrap()).unwrap();
        assert_eq!(k.size, Some((640, 480)));
        assert_eq!(k.depth_scale, Some(1000.0));
        assert_eq!(k.intrinsics(Some(5000.0)).depth_scale, 5000.0);
        let t = CameraSpec::from_arg("525, 525,319.5,239.5").unwrap();
        assert_eq!((t.fx, t.cy, t.depth_scale), (525.0, 239.5, None));
        assert_eq!(t.intrinsics(None).depth_scale, 1000.0);
        std::fs::write(&p, r#"{"fx": 616.4, "fy": 616.2, "cx": 310.3}"#).unwrap();
        let e = CameraSpec::read_json(&p).unwrap_err().to_string();
        assert!(e.contains("k.json") && e.contains("`cy`"), "{e}");
        assert!(CameraSpec::from_arg("1,2,3").is_err());
        let e = CameraSpec::from_arg("missing.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing.json"), "{e}");
    }
}
