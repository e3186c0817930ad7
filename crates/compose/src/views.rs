//! Labelled real object views as the describer needs them: the object's points and the plane
//! it stands on ([`ObjectView`]), from the two forms real captures come in: a cloud of one
//! already segmented object (no table in it), or a whole RGB-D frame with a mask of the
//! object's pixels ([`load_frame`] reads one from its depth, intrinsics, colour and mask files).
//!
//! This is what `gpsort learn`, `gpsort eval recognition` and `gpsort classify --object` share.
//! Files are read by `gpsort_cloud::io`; the object's support comes from
//! `gpsort_features::support` when no up direction is given, the table of a frame from
//! `gpsort_segment`'s RANSAC on the pixels around the object that are not the object.

use std::path::{Path, PathBuf};

use gpsort_cloud::io::depth_png::CameraSpec;
use gpsort_cloud::io::rgbd::{self, Frame, FrameFiles};
use gpsort_cloud::{Cloud, Point};
use gpsort_features::shape::Plane;
use gpsort_features::support::{self, Support, UpSource};
use gpsort_segment::{RansacParams, fit_plane};

/// An object view larger than this along its principal axis (between the 2nd and 98th
/// percentiles, metres) is not one table-top object: the largest the simulator generates (a
/// milk carton lying down, ≈ 0.3 m) and the largest a gripper on a table handles are well below.
pub const MAX_OBJECT_EXTENT: f32 = 0.6;
/// A plane holding at least this fraction of an "object" cloud and spanning more than
/// [`MAX_PLANE_EXTENT`] is a table (with things on it, or bare).
const SCENE_PLANE_FRACTION: f32 = 0.4;
/// Extent (metres) of a plane that no single table-top object has as one face.
const MAX_PLANE_EXTENT: f32 = 0.4;
/// Fewest valid points an object view must have to describe it.
pub const MIN_OBJECT_POINTS: usize = 30;
/// Points of a frame's non-object pixels within this distance (metres) of the object's
/// centroid, projected, make the local table the object stands on.
pub const TABLE_RADIUS: f32 = 0.35;
/// Table inlier distance, metres; object pixels closer than this to the table are table seen
/// through the mask's edge and are dropped.
const TABLE_DISTANCE: f32 = 0.01;

/// Why a view cannot be made.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// A file could not be read or does not fit the others.
    #[error(transparent)]
    Io(#[from] gpsort_cloud::io::Error),
    /// The view has too few valid points.
    #[error("{what}: {found} valid object points; at least {MIN_OBJECT_POINTS} are needed")]
    TooFewPoints {
        /// What was looked at (a file, or "the masked pixels of FILE").
        what: String,
        /// Valid points found.
        found: usize,
    },
    /// The "object" cloud holds a whole scene.
    #[error(
        "{what}: this holds a whole scene, not one segmented object ({why}); classify it as a scene (without --object)"
    )]
    Scene {
        /// The cloud.
        what: String,
        /// What gave it away.
        why: String,
    },
    /// No table was found around the object in a frame.
    #[error("{what}: no table plane found among the pixels around the object ({why})")]
    NoTable {
        /// The frame.
        what: String,
        /// Why.
        why: String,
    },
    /// A mask that does not fit the frame.
    #[error("{what}: the mask has {mask} entries but the frame {points} pixels")]
    MaskSize {
        /// The frame.
        what: String,
        /// Mask entries.
        mask: usize,
        /// Frame pixels.
        points: usize,
    },
    /// An up direction of zero length or with non-finite components.
    #[error("up direction {0:?} is not a direction")]
    BadUp(Point),
}

/// One object view: its points and the plane it stands on.
#[derive(Clone, Debug)]
pub struct ObjectView {
    /// The object's valid points (unorganized), every channel carried along.
    pub cloud: Cloud,
    /// The table under it, normal up (towards the sensor for a frame).
    pub table: Plane,
    /// How the table's normal was found.
    pub up_source: UpSource,
    /// For a view cut from a frame: each object point's pixel index in the frame.
    pub pixels: Option<Vec<u32>>,
}

/// Read an RGB-D frame: `files` with `camera`, the depth scale `depth_scale` if given, else
/// the camera's, else 1000 (millimetres). See [`gpsort_cloud::io::rgbd::read_frame`].
pub fn load_frame(
    files: &FrameFiles,
    camera: &CameraSpec,
    depth_scale: Option<f32>,
) -> Result<Frame, ViewError> {
    Ok(rgbd::read_frame(files, camera, depth_scale)?)
}

/// A frame stored as `data/real` does (`<stem>-depth.png`, `<stem>-intrinsics.json`,
/// optionally `<stem>-color.png`, `<stem>-mask.png`). `Ok(None)` when there is no
/// `<stem>-depth.png`.
pub fn load_frame_stem(dir: &Path, stem: &str) -> Result<Option<(Frame, PathBuf)>, ViewError> {
    let Some((files, intrinsics)) = FrameFiles::from_stem(dir, stem) else {
        return Ok(None);
    };
    let camera = CameraSpec::read_json(&intrinsics)?;
    let frame = load_frame(&files, &camera, None)?;
    Ok(Some((frame, files.depth)))
}

fn dot(a: Point, b: Point) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Spread of `points` along their principal axis between the 2nd and 98th percentiles.
fn principal_extent(points: &[Point]) -> f32 {
    if points.len() < 3 {
        return 0.0;
    }
    let n = points.len() as f64;
    let mean: [f64; 3] =
        std::array::from_fn(|k| points.iter().map(|p| f64::from(p[k])).sum::<f64>() / n);
    let mut m = [[0.0f64; 3]; 3];
    for p in points {
        let d: [f64; 3] = std::array::from_fn(|k| f64::from(p[k]) - mean[k]);
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += d[i] * d[j];
            }
        }
    }
    // Power iteration: the largest axis is all that is needed.
    let mut v = [1.0f64, 0.7, 0.3];
    for _ in 0..50 {
        let w: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| m[i][j] * v[j]).sum());
        let l = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        if l <= 1e-300 {
            return 0.0;
        }
        v = w.map(|x| x / l);
    }
    let mut t: Vec<f64> = points
        .iter()
        .map(|p| (0..3).map(|k| (f64::from(p[k]) - mean[k]) * v[k]).sum())
        .collect();
    t.sort_unstable_by(f64::total_cmp);
    let q = |f: f64| t[((t.len() - 1) as f64 * f).round() as usize];
    (q(0.98) - q(0.02)) as f32
}

/// Refuse a cloud that is a table with things on it rather than one object.
fn check_not_scene(what: &str, points: &[Point]) -> Result<(), ViewError> {
    let extent = principal_extent(points);
    if extent > MAX_OBJECT_EXTENT {
        return Err(ViewError::Scene {
            what: what.into(),
            why: format!(
                "its points spread {extent:.2} m, more than the {MAX_OBJECT_EXTENT} m of any table-top object"
            ),
        });
    }
    let ransac = RansacParams {
        distance: TABLE_DISTANCE,
        ..RansacParams::default()
    };
    if let Some(fit) = fit_plane(points, &ransac) {
        let fraction = fit.inliers.len() as f32 / points.len() as f32;
        let plane: Vec<Point> = fit.inliers.iter().map(|&i| points[i as usize]).collect();
        let plane_extent = principal_extent(&plane);
        if fraction >= SCENE_PLANE_FRACTION && plane_extent > MAX_PLANE_EXTENT {
            return Err(ViewError::Scene {
                what: what.into(),
                why: format!(
                    "a plane {plane_extent:.2} m across, wider than any one object's face, holds {:.0} % of the points",
                    100.0 * fraction
                ),
            });
        }
    }
    Ok(())
}

/// What is known of a segmented object cloud's up direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Up {
    /// Given, in the cloud's frame.
    Given(Point),
    /// Unknown, but the cloud is in the frame of an upright camera (gpsort's camera frame):
    /// estimated, with ties between a box's faces decided by the image's up
    /// ([`support::estimate_up_in_camera`]).
    InCamera,
    /// Unknown, and so is the frame: estimated from the object alone, the sensor at the
    /// cloud's viewpoint ([`support::estimate_up`]).
    Unknown,
}

impl ObjectView {
    /// A view from a cloud of one segmented object (its valid points), `what` naming it in
    /// errors. The table is the plane across the up direction (given or estimated, as `up`
    /// says) through the object's lowest points.
    pub fn from_object(cloud: &Cloud, up: Up, what: &str) -> Result<Self, ViewError> {
        let object = cloud.valid_subset().cloud;
        let points: Vec<Point> = object.valid_points().map(|(_, p)| p).collect();
        if points.len() < MIN_OBJECT_POINTS {
            return Err(ViewError::TooFewPoints {
                what: what.into(),
                found: points.len(),
            });
        }
        check_not_scene(what, &points)?;
        let estimated = |s: Option<Support>| {
            s.ok_or(ViewError::TooFewPoints {
                what: what.into(),
                found: 0,
            })
        };
        let support: Support = match up {
            Up::Given(u) => support::given_up(&object, u).ok_or(ViewError::BadUp(u))?,
            Up::InCamera => estimated(support::estimate_up_in_camera(&object))?,
            Up::Unknown => estimated(support::estimate_up(&object, None))?,
        };
        Ok(ObjectView {
            cloud: object,
            table: support.plane,
            up_source: support.source,
            pixels: None,
        })
    }

    /// A view cut from a frame (`scene`, in a camera frame: sensor at the origin, looking along
    /// +z) by a mask of the object's pixels. The table is fitted (seeded RANSAC, seed 0) to the
    /// valid non-object pixels within [`TABLE_RADIUS`] of the object; the object is the valid
    /// masked pixels more than 1 cm above it.
    pub fn from_frame(scene: &Cloud, mask: &[bool], what: &str) -> Result<Self, ViewError> {
        if mask.len() != scene.len() {
            return Err(ViewError::MaskSize {
                what: what.into(),
                mask: mask.len(),
                points: scene.len(),
            });
        }
        let masked: Vec<(u32, Point)> = scene
            .valid_points()
            .filter(|(i, _)| mask[*i])
            .map(|(i, p)| (i as u32, p))
            .collect();
        let too_few = |found| ViewError::TooFewPoints {
            what: format!("the masked pixels of {what}"),
            found,
        };
        if masked.len() < MIN_OBJECT_POINTS {
            return Err(too_few(masked.len()));
        }
        let n = masked.len() as f32;
        let c: Point = std::array::from_fn(|k| masked.iter().map(|(_, p)| p[k]).sum::<f32>() / n);
        let near = |p: &Point| {
            let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
            dot(d, d) <= TABLE_RADIUS * TABLE_RADIUS
        };
        let around: Vec<Point> = scene
            .valid_points()
            .filter(|(i, p)| !mask[*i] && near(p))
            .map(|(_, p)| p)
            .collect();
        let no_table = |why: String| ViewError::NoTable {
            what: what.into(),
            why,
        };
        if around.len() < 3 * MIN_OBJECT_POINTS {
            return Err(no_table(format!(
                "{} valid pixels around the object",
                around.len()
            )));
        }
        let ransac = RansacParams {
            distance: TABLE_DISTANCE,
            ..RansacParams::default()
        };
        let fit =
            fit_plane(&around, &ransac).ok_or_else(|| no_table("RANSAC found no plane".into()))?;
        // fit_plane turns the normal towards the sensor at the origin: up, for a camera above.
        let plane = Plane::new(fit.plane.normal, fit.plane.d);
        let height = |p: Point| dot(plane.normal, p) + plane.d;
        let (pixels, points): (Vec<u32>, Vec<Point>) = masked
            .into_iter()
            .filter(|(_, p)| height(*p) > TABLE_DISTANCE)
            .unzip();
        if points.len() < MIN_OBJECT_POINTS {
            return Err(too_few(points.len()));
        }
        let cloud = scene.select(pixels.clone()).cloud;
        Ok(ObjectView {
            cloud,
            table: plane,
            up_source: UpSource::Given,
            pixels: Some(pixels),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn data(rel: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/real")
            .join(rel)
    }

    #[test]
    fn a_masked_real_frame_gives_the_object_above_its_table() {
        let dir = data("objects/mug/blue_mug");
        let (frame, depth) = load_frame_stem(&dir, "view0").unwrap().unwrap();
        assert!(depth.ends_with("view0-depth.png"));
        assert_eq!((frame.cloud.width(), frame.cloud.height()), (640, 480));
        assert!(frame.cloud.rgba().is_some());
        let mask = frame.mask.unwrap();
        let v = ObjectView::from_frame(&frame.cloud, &mask, "blue_mug").unwrap();
        let pixels = v.pixels.as_ref().unwrap();
        assert!(pixels.iter().all(|&i| mask[i as usize]));
        assert!(v.cloud.len() >= MIN_OBJECT_POINTS);
        // Every kept point is above the table, and the table faces the camera (up).
        let h = |p: Point| dot(v.table.normal, p) + v.table.d;
        assert!(v.cloud.valid_points().all(|(_, p)| h(p) > TABLE_DISTANCE));
        assert!(v.table.d > 0.0);
        // A mug is 8–12 cm tall.
        let top = v
            .cloud
            .valid_points()
            .map(|(_, p)| h(p))
            .fold(0.0, f32::max);
        assert!((0.06..0.16).contains(&top), "top {top}");
    }

    #[test]
    fn a_whole_scene_or_nothing_is_not_an_object() {
        let dir = data("objects/mug/blue_mug");
        let (frame, _) = load_frame_stem(&dir, "view0").unwrap().unwrap();
        let e = ObjectView::from_object(&frame.cloud, Up::Unknown, "frame.png").unwrap_err();
        assert!(matches!(e, ViewError::Scene { .. }), "{e}");
        assert!(e.to_string().contains("frame.png"));
        let empty = Cloud::from_points(vec![[f32::NAN; 3]; 10]);
        let e = ObjectView::from_object(&empty, Up::Unknown, "empty.pcd").unwrap_err();
        assert!(matches!(e, ViewError::TooFewPoints { found: 0, .. }), "{e}");
    }

    #[test]
    fn a_segmented_object_with_a_given_up_stands_on_its_lowest_points() {
        let cloud = gpsort_cloud::io::read(&data("objects/bottle/icub_bottle/view0.pcd")).unwrap();
        let v = ObjectView::from_object(&cloud, Up::Given([0.0, 0.0, 2.0]), "bottle").unwrap();
        assert_eq!(v.table.normal, [0.0, 0.0, 1.0]);
        assert_eq!(v.up_source, UpSource::Given);
        let below = v
            .cloud
            .valid_points()
            .filter(|(_, p)| p[2] + v.table.d < 0.0)
            .count();
        // 1 % of the points at most lie below the support plane.
        assert!(below as f32 <= 0.011 * v.cloud.len() as f32, "{below}");
        let e = ObjectView::from_object(&cloud, Up::Given([0.0; 3]), "bottle").unwrap_err();
        assert!(matches!(e, ViewError::BadUp(_)));
    }
}
