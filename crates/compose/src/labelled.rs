//! Directories of labelled real object views, as a user captures them for `gpsort learn` and
//! `gpsort eval recognition`:
//!
//! ```text
//! DIR/<category>/<instance>/<view>.pcd | <view>.ply           a segmented object cloud
//! DIR/<category>/<instance>/<view>-depth.png                   a scene: 16-bit depth,
//!                           <view>-intrinsics.json             its intrinsics,
//!                          [<view>-color.png]                  registered colour,
//!                          [<view>-mask.png]                   the object's pixels (non-zero)
//! [DIR/][<category>/][<instance>/]frame.json                   {"up": [x, y, z]}
//! ```
//!
//! An object cloud has no table to stand on, so its up direction is estimated unless a
//! `frame.json` says it: the up direction, in the clouds' own frame, of every object cloud in
//! its directory and below (the nearest one counts), e.g. `{"up": [0, 0, 1]}` for captures in a
//! z-up robot frame. Scenes find their table and ignore it.
//!
//! This module only walks the tree and says what each file is; reading a view into an object
//! cloud is [`crate::views`]' job. It never stops at the first bad entry: a listing carries the
//! usable views and, separately, every entry it could not use with the reason, so that a
//! command can warn and go on with the rest. Only a root that is not a readable directory, or
//! one with no usable view at all, is an error.
//!
//! Instances, not views, are the independent samples of such a set (the views of one object are
//! alike); see [`crate::scorecard`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gpsort_cloud::io::depth_png::CameraSpec;
use gpsort_cloud::io::rgbd::FrameFiles;
use gpsort_cloud::{Cloud, Point};
use gpsort_features::shape::Plane;

use crate::pipeline::{DescribeError, Describer, ViewClassifier};
use crate::training::{DescriptorSpec, ViewDescriptors};
use crate::views::{self, ObjectView, Up, ViewError};
use gpsort_sort::Belief;

/// The category name of objects of none of the classes ("should come out unknown").
pub const OUT_OF_CLASS: &str = "other";

/// The file that gives the object clouds' up direction (see the module documentation).
pub const FRAME_FILE: &str = "frame.json";

/// Suffixes of a scene view's files.
const DEPTH: &str = "-depth.png";
const INTRINSICS: &str = "-intrinsics.json";
const COLOR: &str = "-color.png";
const MASK: &str = "-mask.png";

/// Where a view's data is.
#[derive(Clone, Debug, PartialEq)]
pub enum ViewSource {
    /// A segmented object cloud (PCD or PLY), no table in it.
    Object {
        /// The cloud file.
        path: PathBuf,
        /// Its up direction in its own frame, when a `frame.json` (or the command) says it;
        /// else it is estimated.
        up: Option<Point>,
    },
    /// A depth image of a scene with its intrinsics, optional colour and object mask.
    Scene {
        /// The 16-bit depth PNG.
        depth: PathBuf,
        /// The intrinsics JSON.
        intrinsics: PathBuf,
        /// A registered colour PNG.
        color: Option<PathBuf>,
        /// The object's mask (non-zero on its pixels).
        mask: Option<PathBuf>,
    },
}

impl ViewSource {
    /// The file that names the view in messages (the cloud, or the depth image).
    pub fn path(&self) -> &Path {
        match self {
            ViewSource::Object { path, .. } => path,
            ViewSource::Scene { depth, .. } => depth,
        }
    }
}

/// One labelled view.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelledView {
    /// The category directory's name.
    pub category: String,
    /// The instance directory's name, prefixed with the category (`mug/red_mug`) so that it is
    /// unique across the tree.
    pub instance: String,
    /// The view's name (file stem without the scene suffixes).
    pub name: String,
    /// Its files.
    pub source: ViewSource,
}

/// An entry of the tree that could not be used, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// The file or directory.
    pub path: PathBuf,
    /// What is wrong with it.
    pub why: String,
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.why)
    }
}

/// Everything found under a root.
#[derive(Clone, Debug, Default)]
pub struct Listing {
    /// The usable views, sorted by category, instance, name.
    pub views: Vec<LabelledView>,
    /// Entries that could not be used (empty categories and instances, stray and incomplete
    /// files), in walking order.
    pub problems: Vec<Problem>,
}

impl Listing {
    /// Category names with at least one view, sorted.
    pub fn categories(&self) -> Vec<String> {
        let mut c: Vec<String> = self.views.iter().map(|v| v.category.clone()).collect();
        c.dedup();
        c
    }

    /// The listing with every object cloud whose up direction no `frame.json` says given `up`
    /// (a command's `--up`; `None` leaves them to be estimated).
    pub fn with_default_up(mut self, up: Option<Point>) -> Listing {
        for v in &mut self.views {
            if let ViewSource::Object { up: u @ None, .. } = &mut v.source {
                *u = up;
            }
        }
        self
    }

    /// Number of distinct instances.
    pub fn instances(&self) -> usize {
        let mut i: Vec<&str> = self.views.iter().map(|v| v.instance.as_str()).collect();
        i.dedup();
        i.len()
    }
}

/// Why a directory cannot be listed at all.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The root (or a directory under it) cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The directory.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// The root's `frame.json` cannot be used.
    #[error("{0}")]
    Frame(Problem),
    /// Nothing usable under the root.
    #[error("{path}: no labelled view (expected <category>/<instance>/<view>.pcd|.ply or <view>-depth.png + <view>-intrinsics.json){}", details(.problems))]
    Empty {
        /// The root.
        path: PathBuf,
        /// What was found instead.
        problems: Vec<Problem>,
    },
}

fn details(problems: &[Problem]) -> String {
    if problems.is_empty() {
        return String::new();
    }
    let list: Vec<String> = problems.iter().map(Problem::to_string).collect();
    format!("; {}", list.join("; "))
}

/// Files a user keeps beside data without meaning them as data.
fn ignored(name: &str) -> bool {
    name.starts_with('.') || name.to_ascii_lowercase().starts_with("readme") || name == FRAME_FILE
}

/// What a `frame.json` holds.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FrameFile {
    up: Point,
}

/// The up direction `dir`'s `frame.json` gives, else `inherited`; a file that is not valid JSON
/// of that shape, or whose `up` is no direction, is a problem.
fn frame_up(dir: &Path, inherited: Option<Point>) -> Result<Option<Point>, Problem> {
    let path = dir.join(FRAME_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(inherited),
        Err(e) => {
            return Err(Problem {
                path,
                why: e.to_string(),
            });
        }
    };
    let bad = |why: String| Problem {
        path: path.clone(),
        why: format!("{why} (expected {{\"up\": [x, y, z]}}, the object clouds' up direction)"),
    };
    let frame: FrameFile = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
    if !is_direction(frame.up) {
        return Err(bad(format!("up {:?} is not a direction", frame.up)));
    }
    Ok(Some(frame.up))
}

/// Whether `v` can be an up direction: finite and not zero (its length does not matter). The
/// one check of a `frame.json`'s up and of an `--up X,Y,Z` argument.
pub fn is_direction(v: Point) -> bool {
    let len = v.iter().map(|c| c * c).sum::<f32>().sqrt();
    len.is_finite() && len > 0.0
}

/// Entries of a directory (names not valid UTF-8 become problems), sorted by name.
fn entries(dir: &Path, problems: &mut Vec<Problem>) -> Result<Vec<(String, PathBuf)>, Error> {
    let io = |source| Error::Io {
        path: dir.to_owned(),
        source,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        match path.file_name().and_then(|n| n.to_str()) {
            Some(name) if ignored(name) => {}
            Some(name) => out.push((name.to_string(), path.clone())),
            None => problems.push(Problem {
                path,
                why: "name is not valid UTF-8; skipped".into(),
            }),
        }
    }
    out.sort();
    Ok(out)
}

/// List the labelled views under `root` (see the module documentation for the layout).
pub fn list(root: &Path) -> Result<Listing, Error> {
    if !root.is_dir() {
        return Err(Error::Io {
            path: root.to_owned(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "not a directory"),
        });
    }
    let mut listing = Listing::default();
    let root_up = frame_up(root, None).map_err(Error::Frame)?;
    let categories = entries(root, &mut listing.problems)?;
    for (category, cat_path) in categories {
        if !cat_path.is_dir() {
            listing.problems.push(Problem {
                path: cat_path,
                why: "a file where a category directory was expected; skipped".into(),
            });
            continue;
        }
        let before = listing.views.len();
        let cat_up = match frame_up(&cat_path, root_up) {
            Ok(up) => up,
            Err(p) => {
                listing.problems.push(skipping(p, &category));
                continue;
            }
        };
        for (instance, inst_path) in entries(&cat_path, &mut listing.problems)? {
            if !inst_path.is_dir() {
                listing.problems.push(Problem {
                    path: inst_path,
                    why: "a file where an instance directory was expected (views go in \
                          <category>/<instance>/); skipped"
                        .into(),
                });
                continue;
            }
            let id = format!("{category}/{instance}");
            let up = match frame_up(&inst_path, cat_up) {
                Ok(up) => up,
                Err(p) => {
                    listing.problems.push(skipping(p, &id));
                    continue;
                }
            };
            let (views, problems) = instance_views(&inst_path, &category, &id, up)?;
            if views.is_empty() && problems.is_empty() {
                listing.problems.push(Problem {
                    path: inst_path,
                    why: "empty instance directory".into(),
                });
            }
            listing.views.extend(views);
            listing.problems.extend(problems);
        }
        if listing.views.len() == before {
            listing.problems.push(Problem {
                path: cat_path,
                why: format!("category {category:?} has no usable view"),
            });
        }
    }
    if listing.views.is_empty() {
        return Err(Error::Empty {
            path: root.to_owned(),
            problems: listing.problems,
        });
    }
    Ok(listing)
}

/// A bad `frame.json`, whose directory's views are left out rather than read with a guessed up.
fn skipping(p: Problem, what: &str) -> Problem {
    Problem {
        why: format!("{}; the views of {what} skipped", p.why),
        ..p
    }
}

/// The role of one file of an instance directory.
enum Part {
    Cloud,
    Depth,
    Intrinsics,
    Color,
    Mask,
}

fn part_of(name: &str) -> Option<(&str, Part)> {
    let lower = name.to_ascii_lowercase();
    for (suffix, part) in [
        (DEPTH, Part::Depth),
        (INTRINSICS, Part::Intrinsics),
        (COLOR, Part::Color),
        (MASK, Part::Mask),
    ] {
        if lower.ends_with(suffix) {
            return Some((&name[..name.len() - suffix.len()], part));
        }
    }
    for ext in [".pcd", ".ply"] {
        if lower.ends_with(ext) {
            return Some((&name[..name.len() - ext.len()], Part::Cloud));
        }
    }
    None
}

#[derive(Default)]
struct Parts {
    cloud: Vec<PathBuf>,
    depth: Option<PathBuf>,
    intrinsics: Option<PathBuf>,
    color: Option<PathBuf>,
    mask: Option<PathBuf>,
}

/// The views of one instance directory, and the files in it that make none.
fn instance_views(
    dir: &Path,
    category: &str,
    instance: &str,
    up: Option<Point>,
) -> Result<(Vec<LabelledView>, Vec<Problem>), Error> {
    let mut problems = Vec::new();
    let mut by_view: BTreeMap<String, Parts> = BTreeMap::new();
    for (name, path) in entries(dir, &mut problems)? {
        if path.is_dir() {
            problems.push(Problem {
                path,
                why: "a directory inside an instance (views are files); skipped".into(),
            });
            continue;
        }
        let Some((stem, part)) = part_of(&name) else {
            problems.push(Problem {
                path,
                why: "not a view file (.pcd, .ply, -depth.png, -intrinsics.json, -color.png, \
                      -mask.png); skipped"
                    .into(),
            });
            continue;
        };
        let p = by_view.entry(stem.to_string()).or_default();
        match part {
            Part::Cloud => p.cloud.push(path),
            Part::Depth => p.depth = Some(path),
            Part::Intrinsics => p.intrinsics = Some(path),
            Part::Color => p.color = Some(path),
            Part::Mask => p.mask = Some(path),
        }
    }
    let mut views = Vec::new();
    for (name, p) in by_view {
        let view = |source| LabelledView {
            category: category.to_string(),
            instance: instance.to_string(),
            name: name.clone(),
            source,
        };
        let extras: Vec<&PathBuf> = [&p.intrinsics, &p.color, &p.mask]
            .into_iter()
            .flatten()
            .collect();
        match (p.cloud.as_slice(), p.depth, p.intrinsics.clone()) {
            ([cloud], None, None) if p.color.is_none() && p.mask.is_none() => {
                views.push(view(ViewSource::Object {
                    path: cloud.clone(),
                    up,
                }));
            }
            ([], Some(depth), Some(intrinsics)) => views.push(view(ViewSource::Scene {
                depth,
                intrinsics,
                color: p.color,
                mask: p.mask,
            })),
            ([], Some(depth), None) => problems.push(Problem {
                path: depth,
                why: format!("no {name}{INTRINSICS} beside it; view skipped"),
            }),
            ([], None, _) => {
                for path in extras {
                    problems.push(Problem {
                        path: path.clone(),
                        why: format!("no {name}{DEPTH} beside it; skipped"),
                    });
                }
            }
            (clouds, depth, _) => problems.push(Problem {
                path: dir.join(&name),
                why: format!(
                    "view {name:?} is given more than once ({} clouds{}); skipped",
                    clouds.len(),
                    if depth.is_some() {
                        " and a depth image"
                    } else if !extras.is_empty() {
                        " and scene files"
                    } else {
                        ""
                    }
                ),
            }),
        }
    }
    Ok((views, problems))
}

/// Read a view into its object cloud and the table it stands on ([`ObjectView`]): an object
/// cloud with its support estimated; a frame cut by its mask, or, without a mask, its largest
/// segmented object (the view of one object alone on a table).
pub fn load(view: &LabelledView) -> Result<ObjectView, ViewError> {
    match &view.source {
        ViewSource::Object { path, up } => {
            let cloud = gpsort_cloud::io::read(path)?;
            let what = path.display().to_string();
            match up {
                Some(u) => ObjectView::from_object(&cloud, Up::Given(*u), &what),
                None => object_in_its_frame(&cloud, &what),
            }
        }
        ViewSource::Scene {
            depth,
            intrinsics,
            color,
            mask,
        } => {
            let files = FrameFiles {
                depth: depth.clone(),
                colour: color.clone(),
                mask: mask.clone(),
            };
            let camera = CameraSpec::read_json(intrinsics)?;
            let frame = views::load_frame(&files, &camera, None)?;
            let what = depth.display().to_string();
            let mask = match frame.mask {
                Some(m) => m,
                None => largest_object(&frame.cloud, &what)?,
            };
            ObjectView::from_frame(&frame.cloud, &mask, &what)
        }
    }
}

/// An object cloud whose up no one gave, read as `classify --object` reads one: a cloud in a
/// camera frame (every point in front of a camera at the origin, looking along +z or, OpenGL,
/// −z) is moved into gpsort's camera frame and its up estimated there, where the image's up
/// decides between a box's faces; a cloud in another frame (a robot's) is estimated alone.
fn object_in_its_frame(cloud: &Cloud, what: &str) -> Result<ObjectView, ViewError> {
    use gpsort_cloud::frame::{self, Convention};
    match frame::detect(cloud).convention {
        Some(Convention::Camera) => ObjectView::from_object(cloud, Up::InCamera, what),
        Some(c @ Convention::CameraGl) => {
            ObjectView::from_object(&frame::to_camera(cloud, c).0, Up::InCamera, what)
        }
        _ => {
            // `classify --object` refuses such a cloud; a listing goes on, but says so.
            tracing::warn!(
                "{what}: not in a camera frame (a robot's or the world's?): its up is estimated \
                 from the object alone; give it in a {FRAME_FILE} beside it or with --up"
            );
            ObjectView::from_object(cloud, Up::Unknown, what)
        }
    }
}

/// The mask of the largest object gpsort's segmentation finds in a frame.
fn largest_object(frame: &Cloud, what: &str) -> Result<Vec<bool>, ViewError> {
    let no_object = |why: String| ViewError::NoTable {
        what: what.to_string(),
        why: format!("no mask given, and segmenting the frame found no object: {why}"),
    };
    let seg = gpsort_segment::segment(frame, &gpsort_segment::Params::default())
        .map_err(|e| no_object(e.to_string()))?;
    let largest = seg
        .objects
        .iter()
        .max_by_key(|o| o.indices.len())
        .ok_or_else(|| no_object("the table is bare".into()))?;
    let mut mask = vec![false; frame.len()];
    for &i in &largest.indices {
        mask[i as usize] = true;
    }
    Ok(mask)
}

/// The descriptors of one labelled view's object cloud standing on `table`, as
/// [`crate::training::describe_views`] gives them for a simulated view (so that the training
/// functions take real and simulated views alike). `index` numbers the view within the set.
pub fn describe(
    view: &LabelledView,
    index: usize,
    object: &Cloud,
    table: &Plane,
    spec: &DescriptorSpec,
) -> Result<ViewDescriptors, DescribeError> {
    let (rows, shape) = Describer::rows_and_shape(object, table, spec)?;
    Ok(ViewDescriptors {
        category: view.category.clone(),
        instance: view.instance.clone(),
        view: index,
        points: object.valid_count(),
        rows,
        shape,
        sensor: None,
        heap: false,
    })
}

/// Each usable view with its belief, and the views that could not be read or described.
pub type Classified<'a> = (Vec<(&'a LabelledView, Belief)>, Vec<Problem>);

/// Views classified as `gpsort classify` classifies an object: read, code on its table
/// ([`Describer::code_on`]), all codes in one batch through `classifier`. Returns each usable
/// view with its belief, and the views that could not be read or described with why.
pub fn classify<'a>(
    views: &[&'a LabelledView],
    describer: &Describer,
    classifier: &impl ViewClassifier,
    mut on_view: impl FnMut(),
) -> Result<Classified<'a>, gpsort_sort::perception::BoxError> {
    let mut coded: Vec<(&LabelledView, Vec<f32>)> = Vec::new();
    let mut problems = Vec::new();
    for &v in views {
        let code = load(v)
            .map_err(gpsort_sort::perception::BoxError::from)
            .and_then(|o| Ok(describer.code_on(&o.cloud, Some(&o.table))?));
        match code {
            Ok(c) => coded.push((v, c)),
            Err(e) => problems.push(Problem {
                path: v.source.path().to_owned(),
                why: format!("{e}; view skipped"),
            }),
        }
        on_view();
    }
    let codes: Vec<&[f32]> = coded.iter().map(|(_, c)| c.as_slice()).collect();
    // The novelty is set as the scene pipeline sets it, so that "unknown" means the same here
    // as in `classify`, `serve` and `sort`.
    let beliefs = classifier
        .classify_all(&codes)?
        .into_iter()
        .zip(&codes)
        .map(|(b, code)| describer.with_novelty(b, code))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((
        coded.into_iter().map(|(v, _)| v).zip(beliefs).collect(),
        problems,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(root: &Path, rel: &str) {
        let p = root.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, b"").unwrap();
    }

    #[test]
    fn views_of_both_kinds_are_found_and_sorted() {
        let t = tempfile::tempdir().unwrap();
        touch(t.path(), "mug/b/view1.pcd");
        touch(t.path(), "mug/a/view0-depth.png");
        touch(t.path(), "mug/a/view0-intrinsics.json");
        touch(t.path(), "mug/a/view0-mask.png");
        touch(t.path(), "bowl/c/v.PLY");
        touch(t.path(), "README.md");
        let l = list(t.path()).unwrap();
        assert!(l.problems.is_empty(), "{:?}", l.problems);
        let ids: Vec<(&str, &str)> = l
            .views
            .iter()
            .map(|v| (v.instance.as_str(), v.name.as_str()))
            .collect();
        assert_eq!(
            ids,
            [("bowl/c", "v"), ("mug/a", "view0"), ("mug/b", "view1")]
        );
        assert_eq!(l.categories(), ["bowl", "mug"]);
        assert_eq!(l.instances(), 3);
        match &l.views[1].source {
            ViewSource::Scene { color, mask, .. } => {
                assert!(color.is_none());
                assert!(mask.as_ref().unwrap().ends_with("view0-mask.png"));
            }
            s => panic!("{s:?}"),
        }
    }

    #[test]
    fn bad_entries_are_named_and_the_rest_is_kept() {
        let t = tempfile::tempdir().unwrap();
        touch(t.path(), "mug/a/view0.pcd");
        touch(t.path(), "mug/a/notes.txt");
        touch(t.path(), "mug/a/view1-depth.png"); // no intrinsics
        touch(t.path(), "mug/a/view2-mask.png"); // no depth
        touch(t.path(), "mug/a/view3.pcd");
        touch(t.path(), "mug/a/view3.ply"); // twice
        touch(t.path(), "mug/stray.pcd"); // a view without an instance
        std::fs::create_dir_all(t.path().join("bowl/empty")).unwrap();
        std::fs::create_dir_all(t.path().join("box")).unwrap();
        touch(t.path(), "loose.pcd");
        let l = list(t.path()).unwrap();
        assert_eq!(l.views.len(), 1);
        let named = |needle: &str, why: &str| {
            l.problems
                .iter()
                .any(|p| p.path.to_string_lossy().ends_with(needle) && p.why.contains(why))
        };
        assert!(named("notes.txt", "not a view file"), "{:?}", l.problems);
        assert!(named("view1-depth.png", "view1-intrinsics.json"));
        assert!(named("view2-mask.png", "view2-depth.png"));
        assert!(named("view3", "more than once"));
        assert!(named("mug/stray.pcd", "instance directory"));
        assert!(named("bowl/empty", "empty instance"));
        assert!(named("bowl", "\"bowl\" has no usable view"));
        assert!(named("box", "\"box\" has no usable view"));
        assert!(named("loose.pcd", "category directory"));
    }

    #[test]
    fn a_root_without_views_is_an_error_that_says_what_it_found() {
        let t = tempfile::tempdir().unwrap();
        touch(t.path(), "mug/a/photo.jpg");
        let e = list(t.path()).unwrap_err().to_string();
        assert!(
            e.contains("no labelled view") && e.contains("photo.jpg"),
            "{e}"
        );
        let e = list(&t.path().join("missing")).unwrap_err().to_string();
        assert!(
            e.contains("missing") && e.contains("not a directory"),
            "{e}"
        );
    }

    fn write(root: &Path, rel: &str, text: &str) {
        let p = root.join(rel);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }

    fn ups(l: &Listing) -> Vec<(&str, Option<Point>)> {
        l.views
            .iter()
            .map(|v| match &v.source {
                ViewSource::Object { up, .. } => (v.instance.as_str(), *up),
                ViewSource::Scene { .. } => (v.instance.as_str(), None),
            })
            .collect()
    }

    #[test]
    fn the_nearest_frame_file_gives_the_up_and_a_default_fills_the_rest() {
        let t = tempfile::tempdir().unwrap();
        write(t.path(), "frame.json", r#"{"up": [0, 0, 1]}"#);
        write(t.path(), "mug/gl/frame.json", r#"{"up": [0, 1, 0]}"#);
        touch(t.path(), "mug/gl/v.pcd");
        touch(t.path(), "mug/robot/v.pcd");
        let l = list(t.path()).unwrap();
        assert!(l.problems.is_empty(), "{:?}", l.problems);
        assert_eq!(
            ups(&l),
            [
                ("mug/gl", Some([0.0, 1.0, 0.0])),
                ("mug/robot", Some([0.0, 0.0, 1.0]))
            ]
        );

        // Without a frame.json at the root, a command's default fills only the unsaid ones.
        std::fs::remove_file(t.path().join("frame.json")).unwrap();
        let l = list(t.path()).unwrap();
        assert_eq!(ups(&l)[1], ("mug/robot", None));
        let l = l.with_default_up(Some([1.0, 0.0, 0.0]));
        assert_eq!(
            ups(&l),
            [
                ("mug/gl", Some([0.0, 1.0, 0.0])),
                ("mug/robot", Some([1.0, 0.0, 0.0]))
            ]
        );
    }

    #[test]
    fn a_bad_frame_file_skips_its_views_and_says_why() {
        let t = tempfile::tempdir().unwrap();
        write(t.path(), "mug/a/frame.json", r#"{"up": [0, 0]}"#);
        write(t.path(), "mug/b/frame.json", r#"{"up": [0, 0, 0]}"#);
        write(t.path(), "bowl/frame.json", r#"{"frame": "z-up"}"#);
        for v in ["mug/a/v.pcd", "mug/b/v.pcd", "mug/c/v.pcd", "bowl/d/v.pcd"] {
            touch(t.path(), v);
        }
        let l = list(t.path()).unwrap();
        let ids: Vec<&str> = l.views.iter().map(|v| v.instance.as_str()).collect();
        assert_eq!(ids, ["mug/c"]);
        let said: Vec<String> = l.problems.iter().map(Problem::to_string).collect();
        assert_eq!(said.len(), 3, "{said:?}");
        assert!(said[0].contains("bowl/frame.json") && said[0].contains("bowl skipped"));
        assert!(said[1].contains("mug/a/frame.json") && said[1].contains("mug/a skipped"));
        assert!(said[2].contains("not a direction"), "{}", said[2]);

        // At the root, nothing under it can be trusted: an error naming the file.
        write(t.path(), "frame.json", "up");
        let e = list(t.path()).unwrap_err().to_string();
        assert!(e.contains("frame.json") && e.contains("expected"), "{e}");
    }
}
