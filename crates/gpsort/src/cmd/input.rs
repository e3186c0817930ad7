//! Scene input shared by `info`, `segment` and `classify`: a PCD/PLY cloud or a 16-bit depth
//! PNG with intrinsics (and an optional registered colour PNG), in any of the camera
//! conventions of `gpsort_cloud::frame`, moved into gpsort's camera frame for the stages and
//! with the move back for what is reported. See `docs/io.md`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use gpsort_cloud::Cloud;
use gpsort_cloud::frame::{self, Convention, Rigid};
use gpsort_cloud::io::depth_png::CameraSpec;
use gpsort_cloud::io::rgbd::{FrameFiles, read_frame};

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
}

/// A scene as read, and in gpsort's camera frame.
pub struct Scene {
    /// The points as the file gives them (labels and clouds written are in this frame).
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

impl SceneArgs {
    /// Refuse depth-PNG options on a cloud file.
    fn check_cloud_options(&self, path: &Path) -> Result<()> {
        if self.intrinsics.is_some() || self.depth_scale.is_some() || self.rgb.is_some() {
            bail!(
                "{}: --intrinsics, --depth-scale and --rgb apply to a depth PNG; this is a point-cloud file",
                path.display()
            );
        }
        Ok(())
    }

    /// The intrinsics of the depth PNG `path`: `--intrinsics`, else `NAME-intrinsics.json`
    /// beside `NAME-depth.png`.
    fn camera(&self, path: &Path) -> Result<CameraSpec> {
        if let Some(arg) = &self.intrinsics {
            return Ok(CameraSpec::from_arg(arg)?);
        }
        let sibling = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_suffix("-depth.png"))
            .map(|stem| path.with_file_name(format!("{stem}-intrinsics.json")))
            .filter(|p| p.is_file());
        match sibling {
            Some(p) => {
                tracing::info!("intrinsics from {}", p.display());
                Ok(CameraSpec::read_json(&p)?)
            }
            None => bail!(
                "{}: a depth PNG needs the camera's intrinsics: give --intrinsics fx,fy,cx,cy or --intrinsics FILE.json (keys fx, fy, cx, cy, depth_scale)",
                path.display()
            ),
        }
    }

    /// Read the scene: the cloud in its own frame (a depth PNG unprojected with the
    /// intrinsics, colour from --rgb) and whether it was a PNG.
    pub fn read_input(&self, path: &Path) -> Result<(Cloud, bool)> {
        if !is_png(path) {
            self.check_cloud_options(path)?;
            return Ok((gpsort_cloud::io::read(path)?, false));
        }
        let camera = self.camera(path)?;
        let files = FrameFiles {
            depth: path.to_owned(),
            colour: self.rgb.clone(),
            mask: None,
        };
        let frame = read_frame(&files, &camera, self.depth_scale)?;
        Ok((frame.cloud, true))
    }

    /// The convention of `cloud` (read from `path`): the flag's, or detected.
    pub fn convention(&self, path: &Path, cloud: &Cloud) -> Result<(Convention, String)> {
        let given = |c: Convention| Ok((c, format!("--frame {}", c.name())));
        match self.frame {
            FrameArg::Camera => given(Convention::Camera),
            FrameArg::CameraGl => given(Convention::CameraGl),
            FrameArg::ZUp => given(Convention::ZUp),
            FrameArg::Auto => {
                let d = frame::detect(cloud);
                match d.convention {
                    Some(c) => Ok((c, d.reason)),
                    None if cloud.valid_count() == 0 => Ok((Convention::Camera, d.reason)),
                    None => Err(anyhow!(
                        "{}: cannot tell the camera convention: {}; say it with --frame camera|camera-gl|z-up",
                        path.display(),
                        d.reason
                    )),
                }
            }
        }
    }

    /// Read the scene and move it into gpsort's camera frame.
    pub fn load(&self, path: &Path) -> Result<Scene> {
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
            format!(
                "{z}; the input was taken as --frame {}: if the camera looks along -z try --frame camera-gl, for a robot or world frame with z up --frame z-up, or widen --z-min/--z-max",
                scene.convention.name()
            )
        }
        gpsort_segment::Error::NoTable { .. } => {
            "; if this is one segmented object without its table, use --object".to_string()
        }
        _ => String::new(),
    }
}

/// Write `ids` (row-major, `width × height`) as a 16-bit greyscale PNG, atomically.
pub fn write_id_png(path: &Path, width: usize, height: usize, ids: &[u16]) -> Result<()> {
    let bytes = gpsort_cloud::io::depth_png::encode(width, height, ids, path)?;
    gpsort_atomic::write(path, &bytes).with_context(|| format!("writing {}", path.display()))
}
