//! A scene as a depth camera or another pipeline hands it over: a point cloud (PCD, PLY) or a
//! 16-bit depth PNG with the camera's intrinsics (and, optionally, a registered colour image),
//! in whichever frame convention its producer used — read, and moved into gpsort's camera
//! frame (+z forward, y down) with the move kept, so that results go back out in the input's
//! frame. The one reader of `info`, `segment`, `classify` and the live loop's folder frames.

use std::path::{Path, PathBuf};

use crate::Cloud;
use crate::frame::{self, Convention, Rigid};
use crate::io::depth_png::CameraSpec;
use crate::io::rgbd::{FrameFiles, read_frame};
use crate::io::{self, Error};

/// How to read a scene file.
#[derive(Clone, Debug, Default)]
pub struct SceneOptions {
    /// Intrinsics of a depth PNG: `fx,fy,cx,cy`, or a JSON file holding fx, fy, cx, cy and
    /// optionally depth_scale, width, height. `None`: `NAME-intrinsics.json` beside
    /// `NAME-depth.png`, if there is one.
    pub intrinsics: Option<String>,
    /// Raw depth units per metre of a depth PNG (`None`: the intrinsics file's, else 1000).
    pub depth_scale: Option<f32>,
    /// Registered colour image of a depth PNG.
    pub rgb: Option<PathBuf>,
    /// The convention the coordinates are in (`None`: detected from the points, see
    /// [`frame::detect`]).
    pub frame: Option<Convention>,
    /// Metres per coordinate unit of a point-cloud file (0.001 for millimetres; `None`: 1,
    /// metres). The points are read into metres, and results are reported in metres.
    pub unit: Option<f32>,
}

/// A scene as read, and in gpsort's camera frame.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The points as the file gives them.
    pub input: Cloud,
    /// The same points in gpsort's camera frame.
    pub camera: Cloud,
    /// `camera = to_camera.apply(input)`.
    pub to_camera: Rigid,
    /// The convention the input was taken to be in.
    pub convention: Convention,
}

impl Scene {
    /// A point of the camera frame (a centroid) in the input's frame.
    pub fn to_input(&self, p: [f32; 3]) -> [f32; 3] {
        self.to_camera.inverse().apply(p)
    }
}

/// Why a scene could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file itself (see [`Error`]).
    #[error(transparent)]
    Read(#[from] Error),
    /// Depth-PNG options given for a point-cloud file.
    #[error("{}: intrinsics, a depth scale and a colour image apply to a depth PNG; this is a point-cloud file", path.display())]
    NotAPng {
        /// The file.
        path: PathBuf,
    },
    /// A depth PNG without intrinsics given or beside it.
    #[error("{}: a depth PNG needs the camera's intrinsics (fx, fy, cx, cy), given or as NAME-intrinsics.json beside NAME-depth.png", path.display())]
    NoIntrinsics {
        /// The file.
        path: PathBuf,
    },
    /// A unit for a depth PNG (its depth scale says it), or one that is not a positive number.
    #[error("{}: {reason}", path.display())]
    BadUnit {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// No convention given, and the points do not tell it.
    #[error("{}: cannot tell the camera convention: {reason}", path.display())]
    Undecided {
        /// The file.
        path: PathBuf,
        /// What the points showed.
        reason: String,
    },
}

/// Whether `path` is a PNG (by its first bytes, else its extension).
pub fn is_png(path: &Path) -> bool {
    let mut head = [0u8; 8];
    match std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head)) {
        Ok(()) => head == *b"\x89PNG\r\n\x1a\n",
        Err(_) => path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png")),
    }
}

/// Why `unit` (metres per coordinate unit) cannot apply to the file, if it cannot: checked
/// before the file is read.
fn unit_problem(unit: f32, png: bool) -> Option<String> {
    if png {
        Some(
            "a depth PNG's unit is its depth scale (raw units per metre), not a coordinate unit"
                .into(),
        )
    } else if !(unit > 0.0 && unit.is_finite()) {
        Some(format!("{unit} metres per unit is not a positive number"))
    } else {
        None
    }
}

impl SceneOptions {
    /// Whether any depth-PNG option is set.
    fn has_png_options(&self) -> bool {
        self.intrinsics.is_some() || self.depth_scale.is_some() || self.rgb.is_some()
    }

    /// The intrinsics of the depth PNG `path`: the given ones, else `NAME-intrinsics.json`
    /// beside `NAME-depth.png`.
    fn camera(&self, path: &Path) -> Result<CameraSpec, SceneError> {
        if let Some(arg) = &self.intrinsics {
            return Ok(CameraSpec::from_arg(arg)?);
        }
        // data/real's naming of a view's files (`FrameFiles::from_stem`).
        let sibling = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix("-depth.png"))
            .and_then(|stem| FrameFiles::from_stem(path.parent().unwrap_or(Path::new("")), stem))
            .map(|(_, intrinsics)| intrinsics)
            .filter(|p| p.is_file());
        match sibling {
            Some(p) => {
                tracing::info!("intrinsics from {}", p.display());
                Ok(CameraSpec::read_json(&p)?)
            }
            None => Err(SceneError::NoIntrinsics {
                path: path.to_owned(),
            }),
        }
    }

    /// The cloud in its own frame (a depth PNG unprojected with the intrinsics, colour from
    /// `rgb`) and whether it was a PNG.
    pub fn read_input(&self, path: &Path) -> Result<(Cloud, bool), SceneError> {
        let png = is_png(path);
        if let Some(reason) = self.unit.and_then(|unit| unit_problem(unit, png)) {
            return Err(SceneError::BadUnit {
                path: path.to_owned(),
                reason,
            });
        }
        if !png {
            if self.has_png_options() {
                return Err(SceneError::NotAPng {
                    path: path.to_owned(),
                });
            }
            let mut cloud = io::read(path)?;
            if let Some(unit) = self.unit {
                cloud.scale_coordinates(unit);
            }
            return Ok((cloud, false));
        }
        let camera = self.camera(path)?;
        let files = FrameFiles {
            depth: path.to_owned(),
            colour: self.rgb.clone(),
            mask: None,
        };
        Ok((read_frame(&files, &camera, self.depth_scale)?.cloud, true))
    }

    /// The convention of `cloud` (read from `path`) and why: the given one, or detected. A
    /// cloud with no valid point is taken to be in the camera frame (nothing to move).
    pub fn convention(
        &self,
        path: &Path,
        cloud: &Cloud,
    ) -> Result<(Convention, String), SceneError> {
        if let Some(c) = self.frame {
            return Ok((c, format!("given: {}", c.name())));
        }
        let d = frame::detect(cloud);
        match d.convention {
            Some(c) => Ok((c, d.reason)),
            None if cloud.valid_count() == 0 => Ok((Convention::Camera, d.reason)),
            None => Err(SceneError::Undecided {
                path: path.to_owned(),
                reason: d.reason,
            }),
        }
    }

    /// Read the scene and move it into gpsort's camera frame.
    pub fn load(&self, path: &Path) -> Result<Scene, SceneError> {
        let (input, _) = self.read_input(path)?;
        let (convention, reason) = self.convention(path, &input)?;
        if convention != Convention::Camera {
            tracing::info!("{}: {} ({reason})", path.display(), convention.name());
        }
        let (camera, to_camera) = frame::to_camera(&input, convention);
        Ok(Scene {
            input,
            camera,
            to_camera,
            convention,
        })
    }
}
