//! 16-bit depth images (PNG, as Kinect-style sensors and datasets such as TUM RGB-D store them)
//! ↔ organized clouds, through pinhole intrinsics.
//!
//! A pixel `(u, v)` (column, row) with raw value `d > 0` becomes the point
//! `z = d / depth_scale`, `x = (u − cx) z / fx`, `y = (v − cy) z / fy` (Open3D's and PCL's
//! convention: pixel centres at integer coordinates, +z forward). `d = 0` means no return and
//! becomes an invalid point. Writing inverts this for the z of each valid point.

use std::io::Cursor;
use std::path::Path;

use crate::io::{CameraError, Error, atomic_write, read_file};
use crate::{Cloud, Point};

/// Pinhole camera intrinsics and the depth unit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Intrinsics {
    /// Focal length along x, in pixels.
    pub fx: f32,
    /// Focal length along y, in pixels.
    pub fy: f32,
    /// Principal point, column.
    pub cx: f32,
    /// Principal point, row.
    pub cy: f32,
    /// Raw depth units per metre (1000 for millimetres, 5000 for TUM RGB-D).
    pub depth_scale: f32,
}

impl Intrinsics {
    /// Default Kinect v1 intrinsics at 640×480 (the values PCL's OpenNI grabber uses:
    /// f = 525, centre 319.5, 239.5), depth in millimetres.
    pub const KINECT_V1: Intrinsics = Intrinsics {
        fx: 525.0,
        fy: 525.0,
        cx: 319.5,
        cy: 239.5,
        depth_scale: 1000.0,
    };

    fn check(&self) -> Result<(), String> {
        let positive = |v: f32| v.is_finite() && v > 0.0;
        if !positive(self.depth_scale) {
            return Err(format!(
                "depth scale {} is not positive (raw depth units per metre: 1000 for millimetres)",
                self.depth_scale
            ));
        }
        if !(positive(self.fx) && positive(self.fy)) {
            return Err(format!("focal lengths must be positive: {self:?}"));
        }
        if !(self.cx.is_finite() && self.cy.is_finite()) {
            return Err(format!("principal point must be finite: {self:?}"));
        }
        Ok(())
    }

    /// The point seen at pixel (`u`, `v`) with raw depth `d` (`None` for `d == 0`).
    pub fn unproject(&self, u: usize, v: usize, d: u16) -> Option<Point> {
        (d != 0).then(|| {
            let z = f32::from(d) / self.depth_scale;
            [
                (u as f32 - self.cx) * z / self.fx,
                (v as f32 - self.cy) * z / self.fy,
                z,
            ]
        })
    }
}

/// The depth unit when neither the intrinsics file nor the caller gives one: millimetres.
pub const DEFAULT_DEPTH_SCALE: f32 = 1000.0;

/// Intrinsics as a user gives them: `fx,fy,cx,cy` on the command line or a JSON file with keys
/// `fx`, `fy`, `cx`, `cy` and optionally `depth_scale`, `width`, `height` (what RealSense and
/// Open3D tools write, and what `data/real` holds). The depth scale and image size stay
/// optional here so a caller can tell "not given" from a value.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSpec {
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point, column.
    pub cx: f32,
    /// Principal point, row.
    pub cy: f32,
    /// Raw depth units per metre, when the source says.
    pub depth_scale: Option<f32>,
    /// Image size `(width, height)` the intrinsics are for, when the source says.
    pub size: Option<(usize, usize)>,
    /// Where they came from (a file, or `None` for text), for errors.
    pub source: Option<std::path::PathBuf>,
}

impl CameraSpec {
    /// `fx,fy,cx,cy` (four comma-separated numbers).
    pub fn parse_text(text: &str) -> Result<CameraSpec, String> {
        let v: Vec<f32> = text
            .split(',')
            .map(|t| {
                t.trim()
                    .parse::<f32>()
                    .map_err(|e| format!("intrinsics `{text}`: `{}`: {e}", t.trim()))
            })
            .collect::<Result<_, _>>()?;
        let [fx, fy, cx, cy] = <[f32; 4]>::try_from(v).map_err(|v| {
            format!(
                "intrinsics `{text}`: expected four numbers fx,fy,cx,cy, got {}",
                v.len()
            )
        })?;
        Ok(CameraSpec {
            fx,
            fy,
            cx,
            cy,
            depth_scale: None,
            size: None,
            source: None,
        })
    }

    /// A JSON intrinsics file.
    pub fn read_json(path: &Path) -> Result<CameraSpec, Error> {
        let bytes = read_file(path)?;
        Self::parse_json(&bytes, path)
    }

    /// [`CameraSpec::read_json`] on bytes in memory; `path` names them in errors.
    pub fn parse_json(bytes: &[u8], path: &Path) -> Result<CameraSpec, Error> {
        let err = |message: String| {
            Error::Camera(CameraError {
                path: path.to_owned(),
                message,
            })
        };
        let value: serde_json::Value = serde_json::from_slice(bytes)
            .map_err(|e| err(format!("not a JSON intrinsics file: {e}")))?;
        let obj = value.as_object().ok_or_else(|| {
            err("intrinsics must be a JSON object with keys fx, fy, cx, cy".into())
        })?;
        let number = |key: &str| -> Result<Option<f64>, Error> {
            match obj.get(key) {
                None | Some(serde_json::Value::Null) => Ok(None),
                Some(v) => v
                    .as_f64()
                    .map(Some)
                    .ok_or_else(|| err(format!("`{key}` is `{v}`, not a number"))),
            }
        };
        let required = |key: &str| -> Result<f32, Error> {
            number(key)?.map(|v| v as f32).ok_or_else(|| {
                err(format!(
                    "the intrinsics have no `{key}` (need fx, fy, cx, cy; optionally depth_scale, width, height)"
                ))
            })
        };
        let size = match (number("width")?, number("height")?) {
            (Some(w), Some(h)) if w >= 1.0 && h >= 1.0 && w.fract() == 0.0 && h.fract() == 0.0 => {
                Some((w as usize, h as usize))
            }
            (None, None) => None,
            (w, h) => {
                return Err(err(format!(
                    "width {w:?} and height {h:?} must both be given as positive whole numbers"
                )));
            }
        };
        Ok(CameraSpec {
            fx: required("fx")?,
            fy: required("fy")?,
            cx: required("cx")?,
            cy: required("cy")?,
            depth_scale: number("depth_scale")?.map(|v| v as f32),
            size,
            source: Some(path.to_owned()),
        })
    }

    /// A command-line value: an existing file (or one named `*.json`) is read as JSON, anything
    /// else parsed as `fx,fy,cx,cy`.
    pub fn from_arg(arg: &str) -> Result<CameraSpec, Error> {
        let path = Path::new(arg);
        if path.is_file() || arg.to_ascii_lowercase().ends_with(".json") {
            return Self::read_json(path);
        }
        Self::parse_text(arg).map_err(|message| {
            Error::Camera(CameraError {
                path: path.to_owned(),
                message,
            })
        })
    }

    /// The intrinsics with the depth scale `scale` if given, else the spec's own, else
    /// [`DEFAULT_DEPTH_SCALE`].
    pub fn intrinsics(&self, scale: Option<f32>) -> Intrinsics {
        Intrinsics {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            depth_scale: scale.or(self.depth_scale).unwrap_or(DEFAULT_DEPTH_SCALE),
        }
    }

    /// Whether these intrinsics fit a `width × height` image: the size they name, if any, is
    /// that size, and the principal point lies inside the image (intrinsics of another
    /// resolution put it far outside, or at a fraction of where it belongs).
    pub fn check_size(&self, width: usize, height: usize) -> Result<(), String> {
        let from = match &self.source {
            Some(p) => format!(" (from {})", p.display()),
            None => String::new(),
        };
        if let Some((w, h)) = self.size
            && (w, h) != (width, height)
        {
            return Err(format!(
                "the image is {width}x{height} but the intrinsics{from} are for {w}x{h}"
            ));
        }
        let inside = |c: f32, n: usize| c.is_finite() && c >= -0.5 && c <= n as f32 - 0.5;
        if !(inside(self.cx, width) && inside(self.cy, height)) {
            return Err(format!(
                "the principal point ({}, {}) of the intrinsics{from} is outside the {width}x{height} image: they are for another image size",
                self.cx, self.cy
            ));
        }
        // A real camera's principal point is within a few per cent of the image centre; one
        // a fifth of the image or more away is almost always another resolution's (half-size
        // intrinsics put it at a quarter of the image).
        let (mx, my) = ((width as f32 - 1.0) / 2.0, (height as f32 - 1.0) / 2.0);
        if (self.cx - mx).abs() > 0.2 * width as f32 || (self.cy - my).abs() > 0.2 * height as f32 {
            return Err(format!(
                "the principal point ({}, {}) of the intrinsics{from} is far from the centre \
                 ({mx}, {my}) of the {width}x{height} image: they are for another image size",
                self.cx, self.cy
            ));
        }
        Ok(())
    }
}

/// An organized `width × height` cloud from raw depth values (row-major).
///
/// Panics if `depth.len() != width * height` or the intrinsics are not positive and finite.
pub fn from_depth(width: usize, height: usize, depth: &[u16], k: &Intrinsics) -> Cloud {
    assert_eq!(depth.len(), width * height, "one depth per pixel");
    if let Err(e) = k.check() {
        panic!("{e}");
    }
    let points = depth
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            k.unproject(i % width, i / width, d)
                .unwrap_or([f32::NAN; 3])
        })
        .collect();
    Cloud::organized(width, height, points)
}

/// Raw depth values (row-major) of an organized cloud: `round(z · depth_scale)` for valid
/// points, 0 for invalid ones. Fails if a valid depth is not in `(0, 65535 / depth_scale]`.
pub fn to_depth(cloud: &Cloud, k: &Intrinsics) -> Result<Vec<u16>, String> {
    k.check()?;
    let scale = f64::from(k.depth_scale);
    let mut out = vec![0u16; cloud.len()];
    for (i, p) in cloud.valid_points() {
        let raw = (f64::from(p[2]) * scale).round();
        if !(1.0..=65535.0).contains(&raw) {
            return Err(format!(
                "point {i} has depth {} m, outside what 16 bits at {} units/m hold (0, {:.3}]",
                p[2],
                k.depth_scale,
                65535.0 / scale
            ));
        }
        out[i] = raw as u16;
    }
    Ok(out)
}

/// Decode a 16-bit greyscale PNG into `(width, height, depth values)`.
pub fn decode(bytes: &[u8], path: &Path) -> Result<(usize, usize, Vec<u16>), Error> {
    let err = |message: String| Error::Png {
        path: path.to_owned(),
        message,
    };
    if bytes.is_empty() {
        return Err(Error::Empty {
            path: path.to_owned(),
        });
    }
    // The decoder's own limit (64 MiB) bounds what a hostile header can make it allocate.
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::IDENTITY);
    let mut reader = decoder.read_info().map_err(|e| err(e.to_string()))?;
    let info = reader.info();
    let (w, h) = (info.width as usize, info.height as usize);
    if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Sixteen {
        let hint = if info.color_type == png::ColorType::Grayscale {
            "an 8-bit image holds no metric depth; was it scaled for display?"
        } else {
            "a colour image? give it as the registered colour (--rgb), not as depth"
        };
        return Err(err(format!(
            "not a 16-bit greyscale depth image: {:?}, {}-bit ({hint})",
            info.color_type, info.bit_depth as u8
        )));
    }
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| err("image too large".into()))?;
    let mut buf = vec![0u8; size];
    let frame = reader
        .next_frame(&mut buf)
        .map_err(|e| err(e.to_string()))?;
    let row = frame.line_size;
    // PNG stores 16-bit samples big-endian.
    let mut depth = Vec::with_capacity(w * h);
    for r in buf[..frame.buffer_size()].chunks_exact(row).take(h) {
        depth.extend(
            r[..2 * w]
                .chunks_exact(2)
                .map(|b| u16::from_be_bytes([b[0], b[1]])),
        );
    }
    Ok((w, h, depth))
}

/// Encode depth values as a 16-bit greyscale PNG.
pub fn encode(width: usize, height: usize, depth: &[u16], path: &Path) -> Result<Vec<u8>, Error> {
    let err = |message: String| Error::Png {
        path: path.to_owned(),
        message,
    };
    let (w, h) = match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => (w, h),
        _ => return Err(err(format!("a {width}x{height} image cannot be a PNG"))),
    };
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Sixteen);
    let mut writer = encoder.write_header().map_err(|e| err(e.to_string()))?;
    let be: Vec<u8> = depth.iter().flat_map(|d| d.to_be_bytes()).collect();
    writer
        .write_image_data(&be)
        .map_err(|e| err(e.to_string()))?;
    writer.finish().map_err(|e| err(e.to_string()))?;
    Ok(out)
}

/// Read a 16-bit depth PNG as an organized cloud.
pub fn read(path: &Path, k: &Intrinsics) -> Result<Cloud, Error> {
    k.check().map_err(|message| Error::Png {
        path: path.to_owned(),
        message,
    })?;
    let (w, h, depth) = decode(&read_file(path)?, path)?;
    Ok(from_depth(w, h, &depth, k))
}

/// Write an organized cloud's depths as a 16-bit PNG, atomically.
pub fn write(path: &Path, cloud: &Cloud, k: &Intrinsics) -> Result<(), Error> {
    let unwritable = |message: String| Error::Unwritable {
        path: path.to_owned(),
        message,
    };
    if !cloud.is_organized() {
        return Err(unwritable("a depth image needs an organized cloud".into()));
    }
    let depth = to_depth(cloud, k).map_err(unwritable)?;
    atomic_write(path, &encode(cloud.width(), cloud.height(), &depth, path)?)
}
