//! A folder that frames arrive in, as the live loop's camera: every new PCD, PLY or depth PNG
//! (with its intrinsics, as `classify` reads one) is a frame, oldest first. For cameras without
//! ROS, and for tests that record a table frame by frame.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use gpsort_cloud::Cloud;
use gpsort_sort::live::Camera;
use gpsort_sort::perception::BoxError;

use gpsort_cloud::io::scene::SceneOptions;

use crate::Error;

/// Frames arriving in a folder.
pub struct FolderCamera {
    dir: PathBuf,
    scene: SceneOptions,
    /// The newest frame handed on: only files after it count as new.
    last: Option<(SystemTime, PathBuf)>,
    /// Files that could not be read, so each is reported once.
    bad: Vec<PathBuf>,
}

impl FolderCamera {
    /// Watch `dir`; frames are read as `scene` says (intrinsics, frame convention). The first
    /// frame is the newest one already there, if any.
    pub fn new(dir: &Path, scene: SceneOptions) -> Result<FolderCamera, Error> {
        if !dir.is_dir() {
            return Err(Error::Source(format!(
                "{}: not a folder (a source is a FOLDER, ros1:TOPIC, ros2:TOPIC or a recording FILE.mcap|FILE.bag[:/TOPIC])",
                dir.display()
            )));
        }
        let mut camera = FolderCamera {
            dir: dir.to_owned(),
            scene,
            last: None,
            bad: Vec::new(),
        };
        let existing = camera
            .new_frames()
            .map_err(|e| Error::Source(e.to_string()))?;
        if existing.len() > 1 {
            // Start from the newest frame already there, not a backlog.
            camera.last = existing.get(existing.len() - 2).cloned();
        }
        Ok(camera)
    }

    /// Frame files newer than the last one handed on, oldest first.
    fn new_frames(&self) -> Result<Vec<(SystemTime, PathBuf)>, BoxError> {
        let entries =
            std::fs::read_dir(&self.dir).map_err(|e| format!("{}: {e}", self.dir.display()))?;
        let mut frames: Vec<(SystemTime, PathBuf)> = entries
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| is_frame(p))
            .filter_map(|p| Some((std::fs::metadata(&p).ok()?.modified().ok()?, p)))
            .filter(|f| self.last.as_ref().is_none_or(|l| f > l))
            .collect();
        frames.sort();
        Ok(frames)
    }

    fn read(&self, path: &Path) -> Result<Cloud, gpsort_cloud::io::scene::SceneError> {
        Ok(self.scene.load(path)?.camera)
    }
}

/// A frame file: a cloud or a depth PNG, not a colour or mask PNG beside one, not a file still
/// being written (gpsort's and most tools' temporary names start with a dot).
fn is_frame(p: &Path) -> bool {
    let Some(name) = p.file_name().and_then(|n| n.to_str()) else {
        return false;
    };
    if name.starts_with('.') || name.ends_with('~') || name.ends_with(".tmp") {
        return false;
    }
    let lower = name.to_ascii_lowercase();
    lower.ends_with(".pcd")
        || lower.ends_with(".ply")
        || (lower.ends_with(".png")
            && ![
                "-color.png",
                "-colour.png",
                "-rgb.png",
                "-mask.png",
                "-labels.png",
            ]
            .iter()
            .any(|s| lower.ends_with(s)))
}

impl Camera for FolderCamera {
    fn next_frame(&mut self, wait: Duration) -> Result<Option<Cloud>, BoxError> {
        let until = Instant::now() + wait;
        loop {
            for (time, path) in self.new_frames()? {
                self.last = Some((time, path.clone()));
                match self.read(&path) {
                    Ok(cloud) => {
                        tracing::debug!("frame {}", path.display());
                        return Ok(Some(cloud));
                    }
                    Err(e) => {
                        // A bad frame is skipped, never the end of the loop.
                        if !self.bad.contains(&path) {
                            tracing::warn!("skipping frame {}: {e}", path.display());
                            self.bad.push(path);
                        }
                    }
                }
            }
            let now = Instant::now();
            if now >= until {
                return Ok(None);
            }
            std::thread::sleep((until - now).min(Duration::from_millis(50)));
        }
    }

    fn name(&self) -> String {
        format!("folder {}", self.dir.display())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_finished_depth_frames_and_clouds_are_frames() {
        for yes in ["a.pcd", "B.PLY", "x-depth.png", "frame0001.png"] {
            assert!(is_frame(Path::new(yes)), "{yes}");
        }
        for no in [
            ".a.pcd.tmp1234",
            "a.pcd~",
            "a.pcd.tmp",
            "x-color.png",
            "x-colour.png",
            "x-rgb.png",
            "x-mask.png",
            "x-labels.png",
            "notes.txt",
            "x-intrinsics.json",
        ] {
            assert!(!is_frame(Path::new(no)), "{no}");
        }
    }

    #[test]
    fn frames_arriving_are_handed_on_oldest_first_and_a_bad_one_is_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let mut camera = FolderCamera::new(dir.path(), SceneOptions::default()).unwrap();
        assert!(
            camera
                .next_frame(Duration::from_millis(20))
                .unwrap()
                .is_none()
        );
        let cloud = |z: f32| Cloud::organized(2, 1, vec![[0.0, 0.0, z], [0.1, 0.0, z]]);
        let write = |name: &str, c: &Cloud| {
            gpsort_cloud::io::pcd::write(
                &dir.path().join(name),
                c,
                gpsort_cloud::io::PcdEncoding::Binary,
            )
            .unwrap();
            // Distinct modification times, whatever the file system's resolution.
            std::thread::sleep(Duration::from_millis(20));
        };
        write("f1.pcd", &cloud(1.0));
        std::fs::write(dir.path().join("f2.pcd"), b"not a cloud").unwrap();
        std::thread::sleep(Duration::from_millis(20));
        write("f3.pcd", &cloud(2.0));
        let z = |c: Option<Cloud>| c.unwrap().point(0).unwrap()[2];
        assert_eq!(z(camera.next_frame(Duration::from_secs(1)).unwrap()), 1.0);
        assert_eq!(z(camera.next_frame(Duration::from_secs(1)).unwrap()), 2.0);
        assert!(camera.bad.iter().any(|p| p.ends_with("f2.pcd")));
        assert!(
            camera
                .next_frame(Duration::from_millis(20))
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn a_missing_folder_is_refused_naming_it() {
        let e = FolderCamera::new(Path::new("/no/such/folder"), SceneOptions::default());
        let e = e.err().unwrap().to_string();
        assert!(
            e.contains("/no/such/folder") && e.contains("not a folder"),
            "{e}"
        );
    }
}
