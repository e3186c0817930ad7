//! Software rendering of clouds to pictures: a per-pixel image of an organized cloud, and a
//! z-buffered point-splat render of any cloud from a pinhole [`Camera`]. Overlays (boxes,
//! labels, arrows) are drawn on the returned [`Image`]; see [`annotate`].

use gpsort_cloud::{Cloud, Rgba};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::image::{Image, LabelStyle, Rect};
use crate::palette::{self, darken};

/// How far depth shading darkens the farthest point (the nearest stays as it is).
const DEPTH_DARKENING: f32 = 0.5;

/// Choices for [`render_organized`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrganizedStyle {
    /// Darken farther points (by distance from the viewpoint), so shape reads even in flat
    /// class colours.
    pub depth_shading: bool,
    /// Colour of pixels with no valid point.
    pub background: Rgba,
    /// Colour of valid points when the cloud has no colours (then always depth shaded).
    pub uncoloured: Rgba,
}

impl Default for OrganizedStyle {
    fn default() -> Self {
        OrganizedStyle {
            depth_shading: false,
            background: palette::BACKGROUND,
            uncoloured: Rgba::rgb(210, 210, 210),
        }
    }
}

/// Range of a set of depths, and the shading factor for one of them.
#[derive(Clone, Copy, Debug)]
struct DepthRange {
    near: f32,
    far: f32,
}

impl DepthRange {
    fn of(depths: impl Iterator<Item = f32>) -> Option<Self> {
        depths.fold(None, |r: Option<DepthRange>, z| {
            Some(match r {
                None => DepthRange { near: z, far: z },
                Some(r) => DepthRange {
                    near: r.near.min(z),
                    far: r.far.max(z),
                },
            })
        })
    }

    fn factor(&self, z: f32) -> f32 {
        let span = self.far - self.near;
        if span <= 1e-9 {
            1.0
        } else {
            1.0 - DEPTH_DARKENING * ((z - self.near) / span).clamp(0.0, 1.0)
        }
    }
}

fn point_colour(own: Option<&[Rgba]>, i: usize, uncoloured: Rgba) -> Rgba {
    own.map_or(uncoloured, |c| c[i])
}

/// One pixel per grid cell of an organized cloud (column = x, row = y): the point's colour, or
/// the background where the point is invalid. Depth shading uses each point's distance from
/// the cloud's viewpoint origin (its z, for a cloud in the sensor frame).
pub fn render_organized(cloud: &Cloud, style: &OrganizedStyle) -> Result<Image> {
    if !cloud.is_organized() {
        return Err(Error::Invalid(format!(
            "render_organized needs an organized cloud, got {}x{}",
            cloud.width(),
            cloud.height()
        )));
    }
    let (w, h) = (cloud.width() as u32, cloud.height() as u32);
    let mut img = Image::new(w, h, style.background)?;
    let own = cloud.rgba();
    let shade = style.depth_shading || own.is_none();
    // Distance from the sensor: z for a cloud in the sensor frame, and still right for a
    // cloud in world coordinates whose viewpoint says where the sensor was.
    let o = cloud.viewpoint().origin;
    let dist = |p: [f32; 3]| {
        ((p[0] - o[0]).powi(2) + (p[1] - o[1]).powi(2) + (p[2] - o[2]).powi(2)).sqrt()
    };
    let range = DepthRange::of(cloud.valid_points().map(|(_, p)| dist(p)));
    for (i, p) in cloud.valid_points() {
        let mut c = point_colour(own, i, style.uncoloured);
        if let (true, Some(r)) = (shade, range) {
            c = darken(c, r.factor(dist(p)));
        }
        img.set_pixel((i % cloud.width()) as i64, (i / cloud.width()) as i64, c);
    }
    Ok(img)
}

/// How big a splat is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PointSize {
    /// A fixed diameter in pixels.
    Pixels(u32),
    /// A fixed diameter in metres, so near points draw bigger (closes gaps in sparse clouds).
    Metres(f32),
}

/// Choices for [`render_points`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplatStyle {
    /// Splat diameter.
    pub point_size: PointSize,
    /// Darken farther points.
    pub depth_shading: bool,
    /// Colour where no point lands.
    pub background: Rgba,
    /// Colour of points when the cloud has no colours (then always depth shaded).
    pub uncoloured: Rgba,
}

impl Default for SplatStyle {
    fn default() -> Self {
        SplatStyle {
            point_size: PointSize::Pixels(2),
            depth_shading: true,
            background: palette::BACKGROUND,
            uncoloured: Rgba::rgb(210, 210, 210),
        }
    }
}

/// The largest splat radius in pixels; a point millimetres from the lens would otherwise paint
/// the whole picture.
const MAX_SPLAT_RADIUS: f32 = 32.0;

/// A render and its z-buffer (depth along the view axis, `f32::INFINITY` where empty).
#[derive(Clone, Debug, PartialEq)]
pub struct Render {
    /// The picture.
    pub image: Image,
    /// Depth per pixel, row-major.
    pub depth: Vec<f32>,
}

/// Draw every valid point of `cloud` as a round splat seen from `camera`, nearest wins.
pub fn render_points(cloud: &Cloud, camera: &Camera, style: &SplatStyle) -> Result<Image> {
    Ok(render_points_with_depth(cloud, camera, style)?.image)
}

/// [`render_points`], also returning the z-buffer.
pub fn render_points_with_depth(
    cloud: &Cloud,
    camera: &Camera,
    style: &SplatStyle,
) -> Result<Render> {
    let k = camera.intrinsics;
    k.validate()?;
    if let PointSize::Metres(m) = style.point_size
        && !(m.is_finite() && m >= 0.0)
    {
        return Err(Error::Invalid(format!(
            "point size {m} m must be finite and >= 0"
        )));
    }
    let (w, h) = (k.width as i64, k.height as i64);
    let mut depth = vec![f32::INFINITY; (w * h) as usize];
    // Which point owns each pixel; colours are looked up once per pixel at the end, so the
    // z-test loop touches only the two buffers.
    let mut owner = vec![u32::MAX; (w * h) as usize];
    let own = cloud.rgba();
    let shade = style.depth_shading || own.is_none();
    let xyz = cloud.xyz_raw();
    let valid = cloud.validity();
    let (mut near, mut far) = (f32::INFINITY, f32::NEG_INFINITY);

    for i in 0..cloud.len() {
        if !valid[i] {
            continue;
        }
        let c = camera.pose.world_to_camera(xyz[i]);
        let z = c[2];
        if z.is_nan() || z <= crate::camera::NEAR {
            continue;
        }
        let inv = 1.0 / z;
        let u = k.fx * c[0] * inv + k.cx;
        let v = k.fy * c[1] * inv + k.cy;
        if !(u.is_finite() && v.is_finite()) {
            continue;
        }
        near = near.min(z);
        far = far.max(z);
        let radius = match style.point_size {
            PointSize::Pixels(n) => n as f32 * 0.5,
            PointSize::Metres(m) => 0.5 * m * k.fx * inv,
        }
        .min(MAX_SPLAT_RADIUS);
        if radius <= 0.5 {
            // One pixel: the one whose centre is nearest (centres sit at integer coordinates).
            if u < -0.5 || v < -0.5 {
                continue;
            }
            let (x, y) = ((u + 0.5) as i64, (v + 0.5) as i64);
            if x < w && y < h {
                let idx = (y * w + x) as usize;
                if z < depth[idx] {
                    depth[idx] = z;
                    owner[idx] = i as u32;
                }
            }
            continue;
        }
        let reach = radius.ceil() as i64;
        let (cx, cy) = ((u + 0.5).floor() as i64, (v + 0.5).floor() as i64);
        if cx + reach < 0 || cy + reach < 0 || cx - reach >= w || cy - reach >= h {
            continue;
        }
        for y in (cy - reach).max(0)..=(cy + reach).min(h - 1) {
            let dy = y as f32 - v;
            for x in (cx - reach).max(0)..=(cx + reach).min(w - 1) {
                let dx = x as f32 - u;
                let centre = x == cx && y == cy;
                if !centre && dx * dx + dy * dy > radius * radius {
                    continue;
                }
                let idx = (y * w + x) as usize;
                if z < depth[idx] {
                    depth[idx] = z;
                    owner[idx] = i as u32;
                }
            }
        }
    }

    let range = (near <= far).then_some(DepthRange { near, far });
    let mut image = Image::new(k.width, k.height, style.background)?;
    for (idx, &o) in owner.iter().enumerate() {
        if o == u32::MAX {
            continue;
        }
        let mut colour = point_colour(own, o as usize, style.uncoloured);
        if let (true, Some(r)) = (shade, range) {
            colour = darken(colour, r.factor(depth[idx]));
        }
        image.set_pixel(idx as i64 % w, idx as i64 / w, colour);
    }
    Ok(Render { image, depth })
}

/// One labelled thing to mark on a picture: a box around `rect` in `colour`, and `text`
/// (e.g. "mug 0.93") in a label of that colour sitting on the box's top edge.
#[derive(Clone, Debug, PartialEq)]
pub struct Annotation {
    /// The region, e.g. from [`Camera::project_bounds`] or [`grid_bounds`].
    pub rect: Rect,
    /// The label text; empty for a box alone.
    pub text: String,
    /// Box and label colour.
    pub colour: Rgba,
}

/// Draw boxes and labels; returns each label's box (empty rectangle where there is no text).
/// A label sits on its box's top edge unless that would cover an earlier label; then it
/// tries just inside the top edge, then under the box.
pub fn annotate(image: &mut Image, annotations: &[Annotation], text_px: f32) -> Vec<Rect> {
    let thickness = ((text_px / 7.0).round() as u32).max(1);
    for a in annotations {
        image.stroke_rect(a.rect, a.colour, thickness);
    }
    let mut placed: Vec<Rect> = Vec::new();
    annotations
        .iter()
        .map(|a| {
            if a.text.is_empty() {
                return Rect::new(a.rect.x0, a.rect.y0, 0, 0);
            }
            let style = LabelStyle {
                text_px,
                background: Some(a.colour),
                ..LabelStyle::default()
            };
            let (tw, th) = crate::font::text_size(&a.text, text_px);
            let (bw, bh) = (
                tw as i64 + 2 * style.padding as i64,
                th as i64 + 2 * style.padding as i64,
            );
            let fit = |x: i64, y: i64| {
                let x = x.min(image.width() as i64 - bw).max(0);
                let y = y.min(image.height() as i64 - bh).max(0);
                Rect::new(x, y, bw, bh)
            };
            let candidates = [
                fit(a.rect.x0, a.rect.y0 - bh),
                fit(a.rect.x0, a.rect.y0),
                fit(a.rect.x0, a.rect.y1),
            ];
            let free = |r: &Rect| !placed.iter().any(|p| overlaps(p, r));
            let spot = candidates
                .iter()
                .copied()
                .find(free)
                .unwrap_or(candidates[0]);
            let drawn = image.draw_label(spot.x0, spot.y0, &a.text, &style);
            placed.push(drawn);
            drawn
        })
        .collect()
}

fn overlaps(a: &Rect, b: &Rect) -> bool {
    a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1
}

/// The grid rectangle of the given valid points of an organized cloud (columns and rows), for
/// annotating a [`render_organized`] picture. `None` if no index names a valid point.
pub fn grid_bounds(cloud: &Cloud, indices: &[u32]) -> Option<Rect> {
    let w = cloud.width();
    let mut r: Option<Rect> = None;
    for &i in indices {
        let i = i as usize;
        if i >= cloud.len() || !cloud.is_valid(i) {
            continue;
        }
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        r = Some(match r {
            None => Rect::new(x, y, 1, 1),
            Some(b) => Rect {
                x0: b.x0.min(x),
                y0: b.y0.min(y),
                x1: b.x1.max(x + 1),
                y1: b.y1.max(y + 1),
            },
        });
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{Intrinsics, Pose};

    #[test]
    fn nearer_point_wins_the_z_buffer() {
        let mut c = Cloud::from_points(vec![[0.0, 0.0, 2.0], [0.0, 0.0, 1.0]]);
        c.set_rgba(
            vec![Rgba::rgb(0, 0, 255), Rgba::rgb(255, 0, 0)],
            Default::default(),
        );
        let k = Intrinsics {
            fx: 10.0,
            fy: 10.0,
            cx: 5.0,
            cy: 5.0,
            width: 11,
            height: 11,
        };
        let cam = Camera::new(k, Pose::identity()).unwrap();
        let style = SplatStyle {
            point_size: PointSize::Pixels(1),
            depth_shading: false,
            ..SplatStyle::default()
        };
        let r = render_points_with_depth(&c, &cam, &style).unwrap();
        assert_eq!(r.image.pixel(5, 5), Some(Rgba::rgb(255, 0, 0)));
        assert_eq!(r.depth[5 * 11 + 5], 1.0);
        assert_eq!(r.image.pixel(4, 5), Some(palette::BACKGROUND));
        // Drawn in the other order, the answer is the same.
        let mut d = Cloud::from_points(vec![[0.0, 0.0, 1.0], [0.0, 0.0, 2.0]]);
        d.set_rgba(
            vec![Rgba::rgb(255, 0, 0), Rgba::rgb(0, 0, 255)],
            Default::default(),
        );
        let r2 = render_points(&d, &cam, &style).unwrap();
        assert_eq!(r2, r.image);
    }

    #[test]
    fn metric_splats_shrink_with_distance() {
        let k = Intrinsics {
            fx: 100.0,
            fy: 100.0,
            cx: 50.0,
            cy: 50.0,
            width: 101,
            height: 101,
        };
        let cam = Camera::new(k, Pose::identity()).unwrap();
        let style = SplatStyle {
            point_size: PointSize::Metres(0.1),
            ..SplatStyle::default()
        };
        let count = |z: f32| {
            let c = Cloud::from_points(vec![[0.0, 0.0, z]]);
            let r = render_points_with_depth(&c, &cam, &style).unwrap();
            r.depth.iter().filter(|d| d.is_finite()).count()
        };
        let (near, far) = (count(1.0), count(4.0));
        assert!(near > 4 * far && far >= 1, "near {near}, far {far}");
        // A point at the lens is capped, not a full-screen splat.
        assert!(count(0.002) < 101 * 101 / 2);
    }

    #[test]
    fn depth_shading_darkens_the_far_side() {
        let mut c = Cloud::organized(
            2,
            2,
            vec![
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 3.0],
                [0.0, 0.0, 2.0],
                [f32::NAN; 3],
            ],
        );
        c.set_rgba(vec![Rgba::rgb(200, 200, 200); 4], Default::default());
        let style = OrganizedStyle {
            depth_shading: true,
            ..OrganizedStyle::default()
        };
        let img = render_organized(&c, &style).unwrap();
        let l = |x, y| img.pixel(x, y).unwrap().r;
        assert!(l(0, 0) > l(0, 1) && l(0, 1) > l(1, 0));
        assert_eq!(img.pixel(1, 1), Some(palette::BACKGROUND));
        assert!(render_organized(&Cloud::from_points(vec![[0.0; 3]]), &style).is_err());
    }

    #[test]
    fn grid_bounds_ignores_invalid_and_out_of_range_indices() {
        let c = Cloud::organized(
            3,
            2,
            vec![
                [0.0, 0.0, 1.0],
                [f32::NAN; 3],
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
            ],
        );
        assert_eq!(grid_bounds(&c, &[1, 99]), None);
        assert_eq!(grid_bounds(&c, &[0, 5, 1]), Some(Rect::new(0, 0, 3, 2)));
    }

    #[test]
    fn labels_of_neighbouring_boxes_do_not_cover_each_other() {
        let mut img = Image::new(200, 120, palette::BACKGROUND).unwrap();
        let a = Annotation {
            rect: Rect::new(40, 50, 60, 40),
            text: "mug 0.93".into(),
            colour: palette::YELLOW,
        };
        let b = Annotation {
            rect: Rect::new(45, 52, 60, 40),
            text: "bowl 0.51".into(),
            colour: palette::BLUE,
        };
        let r = annotate(&mut img, &[a.clone(), b], 14.0);
        assert!(!overlaps(&r[0], &r[1]), "{r:?}");
        // The first label sits on its box's top edge.
        assert_eq!(r[0].y1, a.rect.y0);
    }
}
