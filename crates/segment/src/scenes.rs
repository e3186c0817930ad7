//! A directory of labelled scenes scored (mOSD's layout: `*.pcd` files with a `label` field
//! of ground truth, the scene number at the end of the name): gpsort's own segmentation and
//! any precomputed label clouds of the same scenes, per scene and per mOSD subset — what
//! `gpsort eval segmentation` and `examples/mosd` print.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use gpsort_cloud::Cloud;
use gpsort_cloud::io::{self, PcdEncoding};
use serde::Serialize;

use crate::eval::{EvalError, MeanScore, SceneScore, by_subset, mosd_subset, mosd_truth, score};
use crate::{Params, Segmentation, segment};

/// The method name of gpsort's own segmentation in the scores.
pub const GPSORT: &str = "gpsort";

/// Why a directory of scenes could not be scored.
#[derive(Debug, thiserror::Error)]
pub enum ScenesError {
    /// The directory could not be listed or an output written.
    #[error("reading or writing {}: {source}", path.display())]
    Io {
        /// The directory or file.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A scene or label cloud could not be read or written.
    #[error(transparent)]
    Cloud(#[from] io::Error),
    /// The directory holds no scene.
    #[error("{}: no .pcd scenes", dir.display())]
    Empty {
        /// The directory.
        dir: PathBuf,
    },
    /// A scene or a prediction has no labels.
    #[error("{}: no `label` field{}", path.display(), if *truth { " with ground truth" } else { "" })]
    NoLabels {
        /// The file.
        path: PathBuf,
        /// Whether it is the ground truth (else a prediction).
        truth: bool,
    },
    /// A prediction does not fit its scene.
    #[error("scoring {}: {source}", path.display())]
    Score {
        /// The prediction's file.
        path: PathBuf,
        /// What did not fit.
        source: EvalError,
    },
}

/// The scene number at the end of a file stem (`learn17` → 17).
pub fn scene_number(path: &Path) -> Option<usize> {
    let stem = path.file_stem()?.to_str()?;
    let digits: String = stem
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect();
    digits.chars().rev().collect::<String>().parse().ok()
}

/// The `*.pcd` scenes of `dir`, in scene order (then by name).
pub fn list(dir: &Path) -> Result<Vec<PathBuf>, ScenesError> {
    let io_err = |source| ScenesError::Io {
        path: dir.to_owned(),
        source,
    };
    let mut scenes = Vec::new();
    // An entry that cannot be read is no scene (as before: skipped, not fatal).
    for entry in std::fs::read_dir(dir).map_err(io_err)?.flatten() {
        let path = entry.path();
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("pcd"))
        {
            scenes.push(path);
        }
    }
    scenes.sort_by_key(|p| (scene_number(p), p.clone()));
    if scenes.is_empty() {
        return Err(ScenesError::Empty {
            dir: dir.to_owned(),
        });
    }
    Ok(scenes)
}

/// The label cloud of a segmentation: the input's grid and coordinates, fields `x y z label`.
pub fn label_cloud(input: &Cloud, labels: &[u32]) -> Cloud {
    let mut out = if input.is_organized() {
        Cloud::organized(input.width(), input.height(), input.xyz_raw().to_vec())
    } else {
        Cloud::from_points(input.xyz_raw().to_vec())
    };
    out.set_viewpoint(input.viewpoint());
    out.set_labels(labels.to_vec());
    out
}

/// What to score besides the ground truth.
#[derive(Clone, Debug, Default)]
pub struct Methods<'a> {
    /// Run gpsort's segmentation with these parameters (`None`: do not).
    pub gpsort: Option<&'a Params>,
    /// Write gpsort's label clouds here, under the scenes' names.
    pub save: Option<&'a Path>,
    /// Precomputed label clouds, NAME and directory (same file names as the scenes).
    pub predictions: &'a [(String, PathBuf)],
}

impl Methods<'_> {
    /// The method names, in the order of the scores.
    pub fn names(&self) -> Vec<String> {
        self.gpsort
            .map(|_| GPSORT.to_string())
            .into_iter()
            .chain(self.predictions.iter().map(|(n, _)| n.clone()))
            .collect()
    }
}

/// One scene's score by one method.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The scene's file name.
    pub scene: String,
    /// Its mOSD subset (`"other"` when the number says none).
    pub subset: &'static str,
    /// The method.
    pub method: String,
    /// The score.
    pub score: SceneScore,
}

/// Every scene's scores.
#[derive(Clone, Debug, Default)]
pub struct Scored {
    /// Per scene and method, scenes in order.
    pub rows: Vec<Row>,
    /// gpsort's segmentation time per scene, milliseconds.
    pub segment_ms: Vec<f64>,
}

impl Scored {
    /// Each method's mean scores per subset ([`by_subset`]).
    pub fn summary(&self, methods: &[String]) -> BTreeMap<String, Vec<(String, MeanScore)>> {
        methods
            .iter()
            .map(|m| {
                let scenes = self
                    .rows
                    .iter()
                    .filter(|r| &r.method == m)
                    .map(|r| (r.subset, &r.score));
                (m.clone(), by_subset(scenes))
            })
            .collect()
    }

    /// gpsort's mean segmentation time per scene, milliseconds (`None` when it did not run).
    pub fn mean_ms(&self) -> Option<f64> {
        (!self.segment_ms.is_empty())
            .then(|| self.segment_ms.iter().sum::<f64>() / self.segment_ms.len() as f64)
    }
}

/// Score `scenes` by `methods`, calling `step` after each scene with its path, the cloud read
/// and gpsort's segmentation of it (`None` when gpsort did not run or could not segment it),
/// so that a caller can go on from them without reading and segmenting the scene again. A
/// scene gpsort cannot segment counts as labelled nothing (every point 0), with a warning: a
/// failure is a score, not a reason to stop.
pub fn score_scenes(
    scenes: &[PathBuf],
    methods: &Methods,
    mut step: impl FnMut(&Path, &Cloud, Option<&Segmentation>),
) -> Result<Scored, ScenesError> {
    if let Some(dir) = methods.save {
        std::fs::create_dir_all(dir).map_err(|source| ScenesError::Io {
            path: dir.to_owned(),
            source,
        })?;
    }
    let mut out = Scored::default();
    for path in scenes {
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let subset = scene_number(path).and_then(mosd_subset).unwrap_or("other");
        let cloud = io::read(path)?;
        let truth = cloud.labels().ok_or_else(|| ScenesError::NoLabels {
            path: path.clone(),
            truth: true,
        })?;
        let mut push = |method: &str, labels: &[u32], from: &Path| -> Result<(), ScenesError> {
            let score = score(truth, labels, mosd_truth).map_err(|source| ScenesError::Score {
                path: from.to_owned(),
                source,
            })?;
            out.rows.push(Row {
                scene: name.clone(),
                subset,
                method: method.to_string(),
                score,
            });
            Ok(())
        };
        let mut seg = None;
        if let Some(params) = methods.gpsort {
            let t = Instant::now();
            seg = segment(&cloud, params)
                .inspect_err(|e| tracing::warn!("{name}: {e}"))
                .ok();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let nothing;
            let labels: &[u32] = match &seg {
                Some(s) => &s.labels,
                None => {
                    nothing = vec![0; cloud.len()];
                    &nothing
                }
            };
            if let Some(dir) = methods.save {
                let cloud = label_cloud(&cloud, labels);
                io::write_pcd(&dir.join(&name), &cloud, PcdEncoding::Binary)?;
            }
            push(GPSORT, labels, path)?;
            out.segment_ms.push(ms);
        }
        for (method, dir) in methods.predictions {
            let pred_path = dir.join(&name);
            let pred = io::read(&pred_path)?;
            let labels = pred.labels().ok_or_else(|| ScenesError::NoLabels {
                path: pred_path.clone(),
                truth: false,
            })?;
            push(method, labels, &pred_path)?;
        }
        step(path, &cloud, seg.as_ref());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_are_numbered_by_their_trailing_digits_and_listed_in_that_order() {
        assert_eq!(scene_number(Path::new("a/learn17.pcd")), Some(17));
        assert_eq!(scene_number(Path::new("test3d2.pcd")), Some(2));
        assert_eq!(scene_number(Path::new("scene.pcd")), None);
        let dir = tempfile::tempdir().unwrap();
        for name in ["learn10.pcd", "learn9.pcd", "notes.txt", "learn2.PCD"] {
            std::fs::write(dir.path().join(name), b"").unwrap();
        }
        let names: Vec<String> = list(dir.path())
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["learn2.PCD", "learn9.pcd", "learn10.pcd"]);
        let empty = tempfile::tempdir().unwrap();
        let err = list(empty.path()).unwrap_err();
        assert!(err.to_string().contains("no .pcd scenes"), "{err}");
    }

    #[test]
    fn a_prediction_scores_against_the_truth_and_gpsorts_labels_are_saved() {
        // A 4 × 1 organized scene: two table points, one object of two points.
        let dir = tempfile::tempdir().unwrap();
        let mut scene = Cloud::organized(
            4,
            1,
            vec![
                [0.0, 0.0, 1.0],
                [0.1, 0.0, 1.0],
                [0.2, 0.0, 1.0],
                [0.3, 0.0, 1.0],
            ],
        );
        // mOSD's truth: 1–9 the table, 20 object 2; gpsort's predictions: 1 table, 2 object.
        scene.set_labels(vec![
            1,
            1,
            gpsort_cloud::mosd::object_label(2),
            gpsort_cloud::mosd::object_label(2),
        ]);
        let scenes_dir = dir.path().join("scenes");
        std::fs::create_dir_all(&scenes_dir).unwrap();
        let path = scenes_dir.join("learn1.pcd");
        io::write_pcd(&path, &scene, PcdEncoding::Ascii).unwrap();
        let pred_dir = dir.path().join("pred");
        std::fs::create_dir_all(&pred_dir).unwrap();
        let perfect = label_cloud(&scene, &[1, 1, 2, 2]);
        io::write_pcd(&pred_dir.join("learn1.pcd"), &perfect, PcdEncoding::Ascii).unwrap();
        let predictions = [("perfect".to_string(), pred_dir.clone())];
        let params = Params::default();
        let save = dir.path().join("saved");
        let methods = Methods {
            gpsort: Some(&params),
            save: Some(&save),
            predictions: &predictions,
        };
        let mut steps = Vec::new();
        let scored = score_scenes(std::slice::from_ref(&path), &methods, |p, c, seg| {
            steps.push((p.to_owned(), c.len(), seg.is_some()))
        })
        .unwrap();
        // One step, with the scene's cloud and no segmentation (gpsort could not segment it).
        assert_eq!(steps, [(path.clone(), 4, false)]);
        assert_eq!(methods.names(), ["gpsort", "perfect"]);
        assert_eq!(scored.rows.len(), 2);
        let perfect = &scored.rows[1];
        assert_eq!(
            (perfect.method.as_str(), Some(perfect.subset)),
            ("perfect", mosd_subset(1))
        );
        assert!((perfect.score.f_measure - 1.0).abs() < 1e-12);
        // Four points hold no table: gpsort fails, which scores as labelled nothing.
        assert_eq!(scored.rows[0].score.predicted_objects, 0);
        let saved = io::read(&save.join("learn1.pcd")).unwrap();
        assert_eq!(saved.labels(), Some(&[0u32, 0, 0, 0][..]));
        assert!(scored.mean_ms().is_some());
        let summary = scored.summary(&methods.names());
        assert_eq!(summary.len(), 2);
        // A prediction without labels is refused by name.
        io::write_pcd(
            &pred_dir.join("learn1.pcd"),
            &Cloud::from_points(vec![[0.0; 3]; 4]),
            PcdEncoding::Ascii,
        )
        .unwrap();
        let only_pred = Methods {
            predictions: &predictions,
            ..Methods::default()
        };
        let err = score_scenes(&[path], &only_pred, |_, _, _| {}).unwrap_err();
        assert!(
            err.to_string().contains("pred/learn1.pcd") && err.to_string().contains("no `label`"),
            "{err}"
        );
    }
}
