//! The scene flags shared by `info`, `segment`, `classify`, `sort --live` and `teach`: a
//! PCD/PLY cloud or a 16-bit depth PNG with intrinsics (and an optional registered colour PNG),
//! in any of the camera conventions of `gpsort_cloud::frame`. Reading is gpsort-cloud's
//! (`io::scene`); here are the flags and the errors in their words. See `docs/io.md`.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use gpsort_cloud::Cloud;
use gpsort_cloud::frame::Convention;
use gpsort_cloud::io::scene::{SceneError, SceneOptions};

/// The frame the input's coordinates are in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum FrameArg {
    /// Decide from the points: all z > 0 is a camera looking along +z, all z < 0 one looking
    /// along −z; anything else must be said.
    #[default]
    Auto,
    /// A camera at the origin looking along +z, y down (OpenCV, PCL's OpenNI grabber).
    Camera,
    /// A camera at the origin looking along −z, y up (OpenGL).
    CameraGl,
    /// A robot or world frame with z up.
    ZUp,
}

/// The unit of a point-cloud file's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitArg {
    /// Metres (PCL's, ROS's).
    M,
    /// Centimetres.
    Cm,
    /// Millimetres (many industrial cameras' and object datasets' exports).
    Mm,
}

impl UnitArg {
    /// Metres per unit.
    pub fn metres(self) -> f32 {
        match self {
            UnitArg::M => 1.0,
            UnitArg::Cm => 0.01,
            UnitArg::Mm => 0.001,
        }
    }
}

/// How to read a scene (flattened into each command's arguments).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct SceneArgs {
    /// Intrinsics of a depth PNG input: `fx,fy,cx,cy`, or a JSON file with keys fx, fy, cx,
    /// cy and optionally depth_scale, width, height (default for `NAME-depth.png`:
    /// `NAME-intrinsics.json` beside it, if there is one).
    #[arg(long, value_name = "FX,FY,CX,CY|FILE.json", allow_hyphen_values = true)]
    pub intrinsics: Option<String>,
    /// Raw depth units per metre of a depth PNG (default: the intrinsics file's depth_scale,
    /// else 1000, i.e. millimetres).
    #[arg(long, value_name = "S")]
    pub depth_scale: Option<f32>,
    /// Registered colour image of a depth PNG (same size, pixel for pixel).
    #[arg(long, value_name = "COLOR.png")]
    pub rgb: Option<PathBuf>,
    /// The frame the input's coordinates are in; results are reported in it.
    #[arg(long, value_enum, default_value_t = FrameArg::Auto)]
    pub frame: FrameArg,
    /// The unit of a PCD/PLY file's coordinates; they are read into metres and results are
    /// reported in metres (a depth PNG's unit is --depth-scale).
    #[arg(long, value_enum, value_name = "UNIT")]
    pub units: Option<UnitArg>,
}

pub use gpsort_cloud::io::scene::{Scene, is_png};

impl FrameArg {
    /// The convention this flag names (`None`: detect it).
    pub fn convention(self) -> Option<Convention> {
        match self {
            FrameArg::Auto => None,
            FrameArg::Camera => Some(Convention::Camera),
            FrameArg::CameraGl => Some(Convention::CameraGl),
            FrameArg::ZUp => Some(Convention::ZUp),
        }
    }
}

impl SceneArgs {
    /// The library's options these flags describe.
    pub fn options(&self) -> SceneOptions {
        SceneOptions {
            intrinsics: self.intrinsics.clone(),
            depth_scale: self.depth_scale,
            rgb: self.rgb.clone(),
            frame: self.frame.convention(),
            unit: self.units.map(UnitArg::metres),
        }
    }

    /// Read the scene: the cloud in its own frame (a depth PNG unprojected with the
    /// intrinsics, colour from --rgb) and whether it was a PNG.
    pub fn read_input(&self, path: &Path) -> Result<(Cloud, bool)> {
        self.options().read_input(path).map_err(in_flags)
    }

    /// The convention of `cloud` (read from `path`): the flag's, or detected.
    pub fn convention(&self, path: &Path, cloud: &Cloud) -> Result<(Convention, String)> {
        self.options()
            .convention(path, cloud)
            .map(|(c, why)| match self.frame {
                FrameArg::Auto => (c, why),
                _ => (c, format!("--frame {}", c.name())),
            })
            .map_err(in_flags)
    }

    /// Read the scene and move it into gpsort's camera frame.
    pub fn load(&self, path: &Path) -> Result<Scene> {
        self.options().load(path).map_err(in_flags)
    }
}

/// A scene error in the words of the command line: what the user can type to fix it.
fn in_flags(e: SceneError) -> anyhow::Error {
    match e {
        SceneError::NotAPng { path } => anyhow!(
            "{}: --intrinsics, --depth-scale and --rgb apply to a depth PNG; this is a point-cloud file",
            path.display()
        ),
        SceneError::NoIntrinsics { path } => anyhow!(
            "{}: a depth PNG needs the camera's intrinsics: give --intrinsics fx,fy,cx,cy or --intrinsics FILE.json (keys fx, fy, cx, cy, depth_scale)",
            path.display()
        ),
        SceneError::Undecided { path, reason } => anyhow!(
            "{}: cannot tell the camera convention: {reason}; say it with --frame camera|camera-gl|z-up",
            path.display()
        ),
        SceneError::BadUnit { path, reason } => anyhow!(
            "{}: --units: {reason} (give --depth-scale for a depth PNG)",
            path.display()
        ),
        e @ SceneError::Read(_) => e.into(),
    }
}

/// What to try when segmentation finds nothing to work on, for its error message.
pub fn hint(scene: &Scene, e: &gpsort_segment::Error) -> String {
    match e {
        gpsort_segment::Error::NothingInRange { .. } => {
            let z = scene
                .camera
                .bounds()
                .map(|(lo, hi)| {
                    format!(
                        " (depth after the move to the camera frame: {:.2}..{:.2} m)",
                        lo[2], hi[2]
                    )
                })
                .unwrap_or_default();
            // A table top a few hundred units away is a file in millimetres or centimetres.
            let far = scene
                .camera
                .bounds()
                .is_some_and(|(lo, _)| lo[2].abs() > 50.0);
            format!(
                "{z}; the input was taken as --frame {}: if the camera looks along -z try --frame camera-gl, for a robot or world frame with z up --frame z-up, {}or widen --z-min/--z-max",
                scene.convention.name(),
                if far {
                    "if the coordinates are not in metres --units mm|cm, "
                } else {
                    ""
                }
            )
        }
        gpsort_segment::Error::NoTable { .. } => {
            "; if this is one segmented object without its table, use --object".to_string()
        }
        _ => String::new(),
    }
}

/// An up direction `x,y,z` (`--up`): three numbers, not all zero.
pub fn parse_up(s: &str) -> Result<[f32; 3], String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|t| t.trim().parse::<f32>().map_err(|e| format!("`{t}`: {e}")))
        .collect::<Result<_, _>>()?;
    let up = <[f32; 3]>::try_from(v)
        .map_err(|_| format!("expected three comma-separated numbers x,y,z, got `{s}`"))?;
    if !gpsort_compose::labelled::is_direction(up) {
        return Err(format!("`{s}` is not a direction"));
    }
    Ok(up)
}
