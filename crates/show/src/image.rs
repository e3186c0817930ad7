//! An RGB picture in memory, its PNG encoding, and the 2-D overlays drawn on top of renders:
//! rectangles, lines and arrows, text, and boxed labels such as "mug 0.93".

use std::io::Cursor;
use std::path::Path;

use gpsort_cloud::Rgba;

use crate::error::{Error, Result};
use crate::font;
use crate::fsutil::write_atomic;

/// Largest side accepted for a picture; bigger requests are a mistake, not a wish for 10 GB.
pub const MAX_SIDE: u32 = 16_384;

/// An 8-bit RGB image, row-major, top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Image {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

/// An axis-aligned pixel rectangle: columns `x0..x1`, rows `y0..y1` (end exclusive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// First column.
    pub x0: i64,
    /// First row.
    pub y0: i64,
    /// One past the last column.
    pub x1: i64,
    /// One past the last row.
    pub y1: i64,
}

impl Rect {
    /// The rectangle from its corner and size.
    pub fn new(x: i64, y: i64, width: i64, height: i64) -> Self {
        Rect {
            x0: x,
            y0: y,
            x1: x + width,
            y1: y + height,
        }
    }

    /// Whether pixel (`x`, `y`) is inside.
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }

    /// Width in pixels (0 if empty).
    pub fn width(&self) -> i64 {
        (self.x1 - self.x0).max(0)
    }

    /// Height in pixels (0 if empty).
    pub fn height(&self) -> i64 {
        (self.y1 - self.y0).max(0)
    }
}

/// Where a label's box sits relative to the position it is given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Anchor {
    /// The position is the box's top-left corner.
    #[default]
    TopLeft,
    /// The position is the box's centre.
    Center,
    /// The position is the box's bottom-left corner (a label sitting on top of a bounding box).
    BottomLeft,
}

/// How a text label is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LabelStyle {
    /// Text height in pixels.
    pub text_px: f32,
    /// Box fill; `None` draws the text alone.
    pub background: Option<Rgba>,
    /// Text colour; `None` picks black or white, whichever reads better on the background.
    pub text: Option<Rgba>,
    /// Space between text and box edge, in pixels.
    pub padding: u32,
    /// Where the box sits relative to the given position.
    pub anchor: Anchor,
}

impl Default for LabelStyle {
    fn default() -> Self {
        LabelStyle {
            text_px: 14.0,
            background: Some(Rgba::rgb(255, 255, 255)),
            text: None,
            padding: 3,
            anchor: Anchor::TopLeft,
        }
    }
}

/// Liang–Barsky clipping of segment `a`–`b` to the box `(xmin, ymin, xmax, ymax)`, so a line
/// with far-away ends costs only its visible part.
fn clip_segment(
    a: (f32, f32),
    b: (f32, f32),
    (xmin, ymin, xmax, ymax): (f32, f32, f32, f32),
) -> Option<((f32, f32), (f32, f32))> {
    if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
        return None;
    }
    // In f64: with far-away ends, f32 loses whole pixels in the interpolation.
    let (ax, ay, bx, by) = (a.0 as f64, a.1 as f64, b.0 as f64, b.1 as f64);
    let (dx, dy) = (bx - ax, by - ay);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, ax - xmin as f64),
        (dx, xmax as f64 - ax),
        (-dy, ay - ymin as f64),
        (dy, ymax as f64 - ay),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        ((ax + t0 * dx) as f32, (ay + t0 * dy) as f32),
        ((ax + t1 * dx) as f32, (ay + t1 * dy) as f32),
    ))
}

/// Perceived brightness in 0..=255 (Rec. 601 weights).
pub(crate) fn luma(c: Rgba) -> f32 {
    0.299 * c.r as f32 + 0.587 * c.g as f32 + 0.114 * c.b as f32
}

/// Black or white, whichever contrasts more with `background`.
pub fn contrasting_text(background: Rgba) -> Rgba {
    if luma(background) > 140.0 {
        Rgba::rgb(0, 0, 0)
    } else {
        Rgba::rgb(255, 255, 255)
    }
}

fn check_size(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(Error::Invalid(format!(
            "image size {width}x{height}: each side must be 1..={MAX_SIDE}"
        )));
    }
    Ok(())
}

impl Image {
    /// A `width × height` image filled with `background`.
    pub fn new(width: u32, height: u32, background: Rgba) -> Result<Self> {
        check_size(width, height)?;
        let n = width as usize * height as usize;
        let rgb = [background.r, background.g, background.b].repeat(n);
        Ok(Image { width, height, rgb })
    }

    /// Wrap raw RGB bytes (`3 * width * height`, row-major).
    pub fn from_raw(width: u32, height: u32, rgb: Vec<u8>) -> Result<Self> {
        check_size(width, height)?;
        crate::error::check_len(
            "RGB bytes (3 per pixel)",
            3 * width as usize * height as usize,
            rgb.len(),
        )?;
        Ok(Image { width, height, rgb })
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The raw RGB bytes.
    pub fn as_raw(&self) -> &[u8] {
        &self.rgb
    }

    /// The colour at (`x`, `y`), `None` outside the image.
    pub fn pixel(&self, x: i64, y: i64) -> Option<Rgba> {
        let i = self.offset(x, y)?;
        Some(Rgba::rgb(self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]))
    }

    fn offset(&self, x: i64, y: i64) -> Option<usize> {
        (x >= 0 && y >= 0 && x < self.width as i64 && y < self.height as i64)
            .then(|| 3 * (y as usize * self.width as usize + x as usize))
    }

    /// Set a pixel; outside the image nothing happens (overlays are clipped, never panic).
    pub fn set_pixel(&mut self, x: i64, y: i64, c: Rgba) {
        if let Some(i) = self.offset(x, y) {
            self.rgb[i..i + 3].copy_from_slice(&[c.r, c.g, c.b]);
        }
    }

    /// Mix `c` over the pixel with weight `alpha` in 0..=1 (times `c.a / 255`).
    pub fn blend_pixel(&mut self, x: i64, y: i64, c: Rgba, alpha: f32) {
        if let Some(i) = self.offset(x, y) {
            let a = (alpha * c.a as f32 / 255.0).clamp(0.0, 1.0);
            for (k, v) in [c.r, c.g, c.b].into_iter().enumerate() {
                let old = self.rgb[i + k] as f32;
                self.rgb[i + k] = (old + (v as f32 - old) * a).round() as u8;
            }
        }
    }

    /// Fill a rectangle (clipped to the image), blending by `c.a`.
    pub fn fill_rect(&mut self, r: Rect, c: Rgba) {
        let x0 = r.x0.max(0);
        let y0 = r.y0.max(0);
        let x1 = r.x1.min(self.width as i64);
        let y1 = r.y1.min(self.height as i64);
        for y in y0..y1 {
            for x in x0..x1 {
                self.blend_pixel(x, y, c, 1.0);
            }
        }
    }

    /// Draw a rectangle's outline `thickness` pixels wide, inside `r`.
    pub fn stroke_rect(&mut self, r: Rect, c: Rgba, thickness: u32) {
        let t = (thickness.max(1) as i64).min(r.width().min(r.height()).max(1));
        self.fill_rect(Rect { y1: r.y0 + t, ..r }, c);
        self.fill_rect(Rect { y0: r.y1 - t, ..r }, c);
        self.fill_rect(
            Rect {
                x1: r.x0 + t,
                y0: r.y0 + t,
                y1: r.y1 - t,
                ..r
            },
            c,
        );
        self.fill_rect(
            Rect {
                x0: r.x1 - t,
                y0: r.y0 + t,
                y1: r.y1 - t,
                ..r
            },
            c,
        );
    }

    /// Draw a straight line `thickness` pixels wide from `a` to `b` (pixel coordinates).
    pub fn draw_line(&mut self, a: (f32, f32), b: (f32, f32), c: Rgba, thickness: u32) {
        let margin = thickness as f32 + 1.0;
        let bounds = (
            -margin,
            -margin,
            self.width as f32 + margin,
            self.height as f32 + margin,
        );
        let Some((a, b)) = clip_segment(a, b, bounds) else {
            return; // nothing of it would be visible
        };
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let steps = dx.abs().max(dy.abs()).ceil().max(1.0) as usize;
        let half = thickness.max(1) as i64 / 2;
        let extra = thickness.max(1) as i64 - 2 * half; // 1 for odd widths
        for s in 0..=steps {
            let t = s as f32 / steps as f32;
            let x = (a.0 + dx * t).round() as i64;
            let y = (a.1 + dy * t).round() as i64;
            self.fill_rect(
                Rect {
                    x0: x - half,
                    y0: y - half,
                    x1: x + half + extra,
                    y1: y + half + extra,
                },
                c,
            );
        }
    }

    /// A line from `a` to `b` with an arrow head at `b` (for "moved from here to there").
    pub fn draw_arrow(&mut self, a: (f32, f32), b: (f32, f32), c: Rgba, thickness: u32) {
        self.draw_line(a, b, c, thickness);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1e-3 {
            return;
        }
        let head = (6.0 + 3.0 * thickness as f32).min(len * 0.5);
        let (ux, uy) = (dx / len, dy / len);
        for side in [-1.0f32, 1.0] {
            // 30° either side of the shaft, pointing back from the tip.
            let (s, co) = (0.5 * side, 0.866f32);
            let rx = -(ux * co - uy * s);
            let ry = -(uy * co + ux * s);
            self.draw_line(b, (b.0 + rx * head, b.1 + ry * head), c, thickness);
        }
    }

    /// Draw text with its top-left corner at (`x`, `y`); returns the rectangle it occupies.
    pub fn draw_text(&mut self, x: i64, y: i64, text: &str, px: f32, c: Rgba) -> Rect {
        font::rasterise(text, x as f32, y as f32, px, |gx, gy, cov| {
            self.blend_pixel(gx, gy, c, cov);
        });
        let (w, h) = font::text_size(text, px);
        Rect::new(x, y, w as i64, h as i64)
    }

    /// Draw a boxed text label (e.g. "mug 0.93") at (`x`, `y`) as `style.anchor` says, moved
    /// inside the image if it would stick out. Returns the box drawn.
    pub fn draw_label(&mut self, x: i64, y: i64, text: &str, style: &LabelStyle) -> Rect {
        let (tw, th) = font::text_size(text, style.text_px);
        let pad = style.padding as i64;
        let (bw, bh) = (tw as i64 + 2 * pad, th as i64 + 2 * pad);
        let (mut bx, mut by) = match style.anchor {
            Anchor::TopLeft => (x, y),
            Anchor::Center => (x - bw / 2, y - bh / 2),
            Anchor::BottomLeft => (x, y - bh),
        };
        // Keep the label readable: slide it inside the picture when it would be cut off.
        bx = bx.min(self.width as i64 - bw).max(0);
        by = by.min(self.height as i64 - bh).max(0);
        let rect = Rect::new(bx, by, bw, bh);
        let text_colour = match (style.text, style.background) {
            (Some(c), _) => c,
            (None, Some(bg)) => contrasting_text(bg),
            (None, None) => Rgba::rgb(0, 0, 0),
        };
        if let Some(bg) = style.background {
            self.fill_rect(rect, bg);
        }
        self.draw_text(bx + pad, by + pad, text, style.text_px, text_colour);
        rect
    }

    /// Encode as PNG (8-bit RGB).
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let err = |e: png::EncodingError| Error::Png {
            context: "encoding".into(),
            message: e.to_string(),
        };
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().map_err(err)?;
            w.write_image_data(&self.rgb).map_err(err)?;
            w.finish().map_err(err)?;
        }
        Ok(out)
    }

    /// Write as a PNG file, atomically.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.to_png()?)
    }

    /// Decode a PNG (any bit depth or colour type; alpha is dropped, grey expanded to RGB).
    pub fn from_png(bytes: &[u8]) -> Result<Self> {
        let err = |e: png::DecodingError| Error::Png {
            context: "decoding".into(),
            message: e.to_string(),
        };
        let mut dec = png::Decoder::new(Cursor::new(bytes));
        dec.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = dec.read_info().map_err(err)?;
        let size = reader.output_buffer_size().ok_or_else(|| Error::Png {
            context: "decoding".into(),
            message: "image too large".into(),
        })?;
        let mut buf = vec![0u8; size];
        let info = reader.next_frame(&mut buf).map_err(err)?;
        check_size(info.width, info.height)?;
        let channels = info.color_type.samples();
        let n = info.width as usize * info.height as usize;
        let mut rgb = Vec::with_capacity(3 * n);
        for row in buf.chunks(info.line_size).take(info.height as usize) {
            for px in row[..info.width as usize * channels].chunks(channels) {
                match channels {
                    1 | 2 => rgb.extend_from_slice(&[px[0], px[0], px[0]]),
                    _ => rgb.extend_from_slice(&px[..3]),
                }
            }
        }
        Image::from_raw(info.width, info.height, rgb)
    }

    /// Read a PNG file.
    pub fn read_png(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        Image::from_png(&bytes).map_err(|e| match e {
            Error::Png { message, .. } => Error::Png {
                context: path.display().to_string(),
                message,
            },
            other => other,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trips_pixels() {
        let mut img = Image::new(5, 3, Rgba::rgb(1, 2, 3)).unwrap();
        img.set_pixel(4, 2, Rgba::rgb(200, 100, 50));
        let back = Image::from_png(&img.to_png().unwrap()).unwrap();
        assert_eq!(back, img);
    }

    #[test]
    fn zero_and_huge_sizes_are_errors_not_allocations() {
        assert!(Image::new(0, 10, Rgba::default()).is_err());
        assert!(Image::new(10, MAX_SIDE + 1, Rgba::default()).is_err());
        assert!(Image::from_png(b"not a png").is_err());
    }

    #[test]
    fn label_near_the_edge_is_moved_inside() {
        let mut img = Image::new(100, 40, Rgba::rgb(0, 0, 0)).unwrap();
        let r = img.draw_label(95, 35, "bowl 0.51", &LabelStyle::default());
        assert!(r.x0 >= 0 && r.y0 >= 0 && r.x1 <= 100 && r.y1 <= 40, "{r:?}");
        // The box is white with black text in it.
        assert_eq!(img.pixel(r.x0, r.y0), Some(Rgba::rgb(255, 255, 255)));
    }

    #[test]
    fn overlays_far_off_the_image_are_clipped_silently() {
        let mut img = Image::new(8, 8, Rgba::rgb(0, 0, 0)).unwrap();
        img.stroke_rect(Rect::new(-100, -100, 50, 50), Rgba::rgb(255, 0, 0), 3);
        img.draw_line((-1e9, -50.0), (1e9, -50.0), Rgba::rgb(255, 0, 0), 2);
        img.draw_text(1000, 1000, "x", 12.0, Rgba::rgb(255, 0, 0));
        assert!(img.as_raw().iter().all(|&v| v == 0));
        // A very long line that does cross the picture is drawn where it crosses.
        img.draw_line((-1e9, 4.0), (1e9, 4.0), Rgba::rgb(255, 0, 0), 1);
        assert_eq!(img.pixel(3, 4), Some(Rgba::rgb(255, 0, 0)));
    }

    #[test]
    fn stroke_draws_the_border_only() {
        let mut img = Image::new(10, 10, Rgba::rgb(0, 0, 0)).unwrap();
        img.stroke_rect(Rect::new(1, 1, 8, 8), Rgba::rgb(0, 255, 0), 1);
        assert_eq!(img.pixel(1, 1), Some(Rgba::rgb(0, 255, 0)));
        assert_eq!(img.pixel(8, 5), Some(Rgba::rgb(0, 255, 0)));
        assert_eq!(img.pixel(5, 5), Some(Rgba::rgb(0, 0, 0)));
        assert_eq!(img.pixel(9, 9), Some(Rgba::rgb(0, 0, 0)));
    }
}
