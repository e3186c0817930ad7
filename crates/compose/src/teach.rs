//! Teaching a model a new category from a few views of one object (the paper's future work):
//! the views are described with the model's own codebook and encoder, the GP is refitted on its
//! training codes plus the new ones with its kernel hyper-parameters kept (one Laplace fit, no
//! search: seconds, not the minutes of a full training), the SVM is refitted on the same codes,
//! and the new views join the novelty model's training codes, so that the new object is no
//! longer "unknown". The policies' calibration (τ) is kept: it was chosen for the old classes.

use std::sync::Arc;

use gpsort_classify::{ClassMap, GpOptions, Mat, Model, ModelOptions, SvmOptions};

use crate::bundle::Bundle;
use crate::training;

/// Why a category could not be added.
#[derive(Debug, thiserror::Error)]
pub enum TeachError {
    /// The name is already a class.
    #[error("{0:?} is already a class of this model")]
    Exists(String),
    /// No usable view.
    #[error("no view of {0:?} could be described")]
    NoViews(String),
    /// A code of the wrong length (another codebook or encoder).
    #[error("a view's code has {got} values, the model's codes {want}")]
    CodeLength {
        /// The view's.
        got: usize,
        /// The model's.
        want: usize,
    },
    /// The model's GP is not a GP.
    #[error("the model's GP classifier is missing")]
    NoGp,
    /// The new model could not classify its own views.
    #[error("checking the new model: {0}")]
    Check(#[source] gpsort_classify::ClassifyError),
    /// The new views could not join the novelty model's codes.
    #[error("adding the views to the novelty model: {0}")]
    Novelty(#[source] crate::novelty::NoveltyError),
    /// Refitting failed.
    #[error("refitting the {what}: {source}")]
    Fit {
        /// Which classifier.
        what: &'static str,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// `bundle` with `name` added as a new class from `codes` (one per view, described with the
/// bundle's describer).
pub fn add_category(bundle: &Bundle, name: &str, codes: &[Vec<f32>]) -> Result<Bundle, TeachError> {
    if bundle.classes().iter().any(|c| c == name) {
        return Err(TeachError::Exists(name.to_string()));
    }
    if codes.is_empty() {
        return Err(TeachError::NoViews(name.to_string()));
    }
    let Model::Gp(gp) = &bundle.gp.model else {
        return Err(TeachError::NoGp);
    };
    let (x, y) = (gp.train_x(), gp.train_y());
    let d = x.ncols();
    if let Some(c) = codes.iter().find(|c| c.len() != d) {
        return Err(TeachError::CodeLength {
            got: c.len(),
            want: d,
        });
    }
    let n = x.nrows();
    let new_class = gp.classes();
    let x2 = Mat::from_fn(n + codes.len(), d, |i, j| {
        if i < n {
            x[(i, j)]
        } else {
            f64::from(codes[i - n][j])
        }
    });
    let mut y2 = y.to_vec();
    y2.extend(std::iter::repeat_n(new_class, codes.len()));
    let mut names = bundle.classes().to_vec();
    names.push(name.to_string());
    let classes = ClassMap { names };
    let amplitudes = gp.has_class_amplitudes();
    // The new class's amplitude: the mean of the others' (in log).
    let theta = gp.hyper_layout().with_new_class(&gp.hyper());
    let gp_opts = GpOptions {
        theta: Some(theta),
        model: ModelOptions {
            class_amplitudes: amplitudes,
            ..ModelOptions::default()
        },
        seed: bundle.seed,
        ..GpOptions::default()
    };
    let fit = |what| move |source| TeachError::Fit { what, source };
    let gp = training::fit_gp(&x2, &y2, &classes, &gp_opts).map_err(fit("GP"))?;
    let svm_opts = SvmOptions {
        seed: bundle.seed,
        ..SvmOptions::default()
    };
    let svm = training::fit_svm(&x2, &y2, &classes, &svm_opts).map_err(fit("SVM"))?;
    let novelty = match bundle.novelty.as_ref() {
        Some(m) => {
            let mut m = (**m).clone();
            m.add_codes(codes).map_err(TeachError::Novelty)?;
            Some(Arc::new(m))
        }
        None => None,
    };
    Ok(Bundle {
        descriptors: bundle.descriptors.clone(),
        codebook: bundle.codebook.clone(),
        encoder: bundle.encoder,
        gp,
        svm,
        seed: bundle.seed,
        calibration: bundle.calibration.clone(),
        novelty,
        // The classes are no longer the simulated study's.
        split: None,
    })
}

/// How a category is taught by showing it: the paper's capture, done by a person — put the
/// object alone on the table, then turn it a step at a time, one view per step.
#[derive(Clone, Debug, PartialEq)]
pub struct Showing {
    /// The new category's name.
    pub name: String,
    /// Views to take.
    pub views: usize,
    /// Degrees to turn the object between views.
    pub turn_deg: f64,
}

/// One view taken: the object's points in the frame, their centroid, its code.
#[derive(Clone, Debug, PartialEq)]
pub struct TakenView {
    /// The object's pixels in the frame.
    pub pixels: Vec<u32>,
    /// Their centroid, in the frame's (camera) coordinates.
    pub centroid: gpsort_cloud::Point,
    /// Its code ([`crate::pipeline::Describer`]).
    pub code: Vec<f32>,
}

/// How a showing ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Shown {
    /// The codes of the views taken, in order.
    pub codes: Vec<Vec<f32>>,
    /// The operator stopped early, saying why (`None`: every view was taken).
    pub stopped: Option<String>,
}

/// Why a showing could not go on.
#[derive(Debug, thiserror::Error)]
pub enum ShowError {
    /// Stopped from outside (Ctrl-C).
    #[error("stopped (Ctrl-C) after {views} views: the model is unchanged")]
    Stopped {
        /// Views taken by then.
        views: usize,
    },
    /// Frame after frame held nothing to describe.
    #[error(
        "no object to describe in {frames} frames in a row: is the {name} on the table, in view?"
    )]
    NothingInView {
        /// The category.
        name: String,
        /// Frames in a row.
        frames: usize,
    },
    /// The operator, the camera, the description or a caller's step failed.
    #[error("{0}")]
    Step(gpsort_sort::perception::BoxError),
}

/// Frames in a row with nothing to describe before a showing gives up.
pub const MISSES: usize = 3;

/// Take the views of a [`Showing`]: instruct the operator (place, then turn), observe a
/// settled frame after each answer, and describe the largest object in it with `describer`
/// (the model's own codebook and encoder). `on_view` gets each frame and the view taken from
/// it (to keep the capture, show it). "Not what I see" or no answer asks again; "could not"
/// ends the showing with the views taken so far.
pub fn show(
    showing: &Showing,
    describer: &crate::pipeline::Describer,
    operator: &mut dyn gpsort_sort::live::Operator,
    mut observe: impl FnMut() -> Result<gpsort_cloud::Cloud, gpsort_sort::perception::BoxError>,
    stop: Option<&std::sync::atomic::AtomicBool>,
    mut on_view: impl FnMut(
        &gpsort_cloud::Cloud,
        &TakenView,
    ) -> Result<(), gpsort_sort::perception::BoxError>,
) -> Result<Shown, ShowError> {
    use gpsort_sort::live::{Action, Answer, Instruction};
    let name = &showing.name;
    let mut codes: Vec<Vec<f32>> = Vec::new();
    let (mut id, mut misses) = (0u64, 0usize);
    let mut last: Option<(gpsort_cloud::Point, usize)> = None;
    while codes.len() < showing.views {
        id += 1;
        let (action, text) = if codes.is_empty() {
            (
                Action::Place,
                format!("put the {name} alone on the table, then press Done"),
            )
        } else {
            (
                Action::Turn {
                    degrees: showing.turn_deg,
                },
                format!(
                    "turn the {name} on the spot by about {:.0}° (view {} of {}), then press Done",
                    showing.turn_deg,
                    codes.len() + 1,
                    showing.views
                ),
            )
        };
        let (centroid, points) = last.unwrap_or(([0.0; 3], 0));
        let instruction = Instruction {
            id,
            step: codes.len(),
            action,
            text,
            track: 0,
            label: Some(name.clone()),
            best: (name.clone(), 1.0),
            novelty: None,
            centroid,
            bbox: None,
            points,
            pixels: Vec::new(),
            reason: format!(
                "teaching {name}: {} of {} views",
                codes.len(),
                showing.views
            ),
        };
        match operator
            .instruct(&instruction, None)
            .map_err(ShowError::Step)?
        {
            // A view of it lying is still a view of it.
            Some(Answer::Done | Answer::DoneFallen(_)) => {}
            Some(Answer::CouldNot(why)) => {
                return Ok(Shown {
                    codes,
                    stopped: Some(why),
                });
            }
            Some(Answer::NotWhatISee(_)) => continue,
            None if stop.is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed)) => {
                return Err(ShowError::Stopped { views: codes.len() });
            }
            None => continue,
        }
        let frame = observe().map_err(ShowError::Step)?;
        let Some(view) = largest_object(&frame, describer).map_err(ShowError::Step)? else {
            misses += 1;
            tracing::warn!("no object to describe in this frame");
            if misses >= MISSES {
                return Err(ShowError::NothingInView {
                    name: name.clone(),
                    frames: misses,
                });
            }
            continue;
        };
        misses = 0;
        on_view(&frame, &view).map_err(ShowError::Step)?;
        last = Some((view.centroid, view.pixels.len()));
        codes.push(view.code);
    }
    Ok(Shown {
        codes,
        stopped: None,
    })
}

/// The largest segmented object of `frame` that has a code (default segmentation).
fn largest_object(
    frame: &gpsort_cloud::Cloud,
    describer: &crate::pipeline::Describer,
) -> Result<Option<TakenView>, gpsort_sort::perception::BoxError> {
    let params = gpsort_segment::Params::default();
    let (_, objects) = crate::pipeline::describe_scene(
        frame,
        &params,
        describer,
        crate::study::MIN_OBJECT_POINTS,
    )?;
    Ok(objects
        .into_iter()
        .filter_map(|o| {
            Some(TakenView {
                code: o.code?,
                pixels: o.pixels,
                centroid: o.centroid,
            })
        })
        .max_by_key(|v| v.pixels.len()))
}

/// How many of `codes` the model's GP calls its last class (the one just taught): a check of
/// the fit on its own views, not a recognition figure.
pub fn called_last_class(bundle: &Bundle, codes: &[Vec<f32>]) -> Result<usize, TeachError> {
    let Some(d) = codes.first().map(Vec::len) else {
        return Ok(0);
    };
    use gpsort_classify::Classifier;
    let rows = Mat::from_fn(codes.len(), d, |i, j| f64::from(codes[i][j]));
    let model = &bundle.gp.model;
    let proba = model
        .predict_proba(rows.as_ref())
        .map_err(TeachError::Check)?;
    let last = bundle.classes().len().saturating_sub(1);
    Ok(model
        .decide(rows.as_ref(), proba.as_ref())
        .into_iter()
        .filter(|&c| c == last)
        .count())
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_sort::live::{Answer, Instruction, Operator, Status};
    use gpsort_world::{Arrangement, Category, SceneSpec, World, procedural};

    /// Answers from a script, then "could not"; records what it was told.
    struct Scripted {
        answers: Vec<Answer>,
        told: Vec<Instruction>,
    }

    impl Operator for Scripted {
        fn status(&mut self, _: &Status) {}
        fn instruct(
            &mut self,
            instruction: &Instruction,
            _: Option<std::time::Duration>,
        ) -> Result<Option<Answer>, gpsort_sort::perception::BoxError> {
            self.told.push(instruction.clone());
            Ok(Some(if self.answers.is_empty() {
                Answer::CouldNot("enough".into())
            } else {
                self.answers.remove(0)
            }))
        }
    }

    fn describer() -> crate::pipeline::Describer {
        // Words spread over the FPFH cube: any code of the right length will do here.
        let words: Vec<f32> = (0..16 * 33).map(|i| ((i * 37) % 101) as f32).collect();
        crate::pipeline::Describer {
            spec: crate::training::DescriptorSpec {
                shape: true,
                ..Default::default()
            },
            codebook: gpsort_features::Codebook::from_words(words, 33).unwrap(),
            encoder: gpsort_features::Encoder::HardSqrt,
            novelty: None,
        }
    }

    #[test]
    fn a_showing_places_then_turns_and_keeps_one_code_per_answered_view() {
        let models = vec![std::sync::Arc::new(
            procedural::generate(Category::Mug, 3).unwrap(),
        )];
        let spec = SceneSpec {
            objects: 1,
            arrangement: Arrangement::Uncluttered,
            ..SceneSpec::default()
        };
        let (mut world, _) = World::new(spec, &models, 5).unwrap();
        let camera = world.default_camera();
        let showing = Showing {
            name: "cup".into(),
            views: 3,
            turn_deg: 120.0,
        };
        // Done, "not what I see" (asked again, no view taken), done, then could not.
        let mut operator = Scripted {
            answers: vec![
                Answer::Done,
                Answer::NotWhatISee("wrong table".into()),
                Answer::DoneFallen("it tipped".into()),
            ],
            told: Vec::new(),
        };
        let mut seen = Vec::new();
        let shown = show(
            &showing,
            &describer(),
            &mut operator,
            || {
                let mut c = world.observe(&camera).cloud;
                c.clear_labels();
                Ok(c)
            },
            None,
            |frame, view| {
                assert!(view.pixels.iter().all(|&p| (p as usize) < frame.len()));
                seen.push(view.pixels.len());
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(shown.codes.len(), 2);
        assert_eq!(shown.stopped.as_deref(), Some("enough"));
        assert!(
            shown
                .codes
                .iter()
                .all(|c| c.len() == 16 + gpsort_features::shape::SHAPE_LEN)
        );
        assert_eq!(seen.len(), 2);
        let kinds: Vec<&str> = operator
            .told
            .iter()
            .map(|i| match i.action {
                gpsort_sort::live::Action::Place => "place",
                gpsort_sort::live::Action::Turn { .. } => "turn",
                _ => "other",
            })
            .collect();
        assert_eq!(kinds, ["place", "turn", "turn", "turn"]);
        assert!(
            operator.told[1].text.contains("120°") && operator.told[1].text.contains("view 2 of 3")
        );
    }

    #[test]
    fn an_empty_table_gives_up_after_a_few_frames() {
        let models = vec![std::sync::Arc::new(
            procedural::generate(Category::Bowl, 3).unwrap(),
        )];
        let spec = SceneSpec {
            objects: 1,
            ..SceneSpec::default()
        };
        let (mut world, _) = World::new(spec, &models, 5).unwrap();
        // The one object goes into a bin: the table is bare.
        let id = world.on_table()[0];
        world.pick(id, 1).unwrap();
        let camera = world.default_camera();
        let mut operator = Scripted {
            answers: vec![Answer::Done; 5],
            told: Vec::new(),
        };
        let showing = Showing {
            name: "cup".into(),
            views: 2,
            turn_deg: 180.0,
        };
        let err = show(
            &showing,
            &describer(),
            &mut operator,
            || Ok(world.observe(&camera).cloud),
            None,
            |_, _| Ok(()),
        )
        .unwrap_err();
        assert!(
            matches!(err, ShowError::NothingInView { frames: MISSES, .. }),
            "{err}"
        );
    }
}
