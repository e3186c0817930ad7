//! The two stages `gpsort serve` runs on a frame, and the time each step took.

use std::time::Duration;

use anyhow::{Context, bail};
use gpsort_cloud::Cloud;
use gpsort_compose::pipeline::{Pipeline, ViewClassifier};
use gpsort_ros::Labelling;
use gpsort_segment::Segmentation;
use gpsort_show::ClassPalette;
use gpsort_sort::perception::BoxError;

use super::{LabellerArg, ServeArgs};
use crate::cmd::labelling::labelling_of;

/// Time spent on one frame's perception, by step.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    /// Cutting out each object, FPFH and the Bag-of-Words code.
    pub describe: Duration,
    /// The classifier.
    pub classify: Duration,
    /// The segmentation's own stage times, when there was one.
    pub segment: Option<gpsort_segment::Timings>,
    /// Where the table plane came from.
    pub table_source: Option<gpsort_segment::TableSource>,
}

/// The two stages `gpsort serve` runs: segmentation in front, description, classification and
/// output behind.
pub(super) enum Stages {
    Model {
        pipeline: Box<Pipeline<gpsort_classify::SavedModel>>,
        palette: ClassPalette,
    },
    Truth,
}

/// What the front stage hands to the back stage.
pub(super) type Mid = Option<Segmentation>;

impl Stages {
    pub(super) fn new(args: &ServeArgs) -> anyhow::Result<Stages> {
        Ok(match args.labeller {
            LabellerArg::Truth => {
                args.unknown.unused("with --labeller truth");
                Stages::Truth
            }
            LabellerArg::Model => {
                let Some(dir) = &args.model else {
                    bail!(
                        "--labeller model needs --model DIR (a bundle from `gpsort demo` or `gpsort train`), or use --labeller truth"
                    );
                };
                let bundle = args
                    .unknown
                    .apply(gpsort_compose::bundle::Bundle::load(dir).with_context(|| {
                        format!("loading the model bundle {}", dir.display())
                    })?)?;
                let describer = bundle.describer();
                let classifier = bundle.into_classifier(args.classifier.into());
                let palette = ClassPalette::new(classifier.classes());
                // A first prediction forms the GP's predictive factors (≈ 0.3 s at n ≈ 1200);
                // do it before the first frame arrives, not while frames queue behind it.
                let width = describer.codebook.k()
                    + if describer.spec.shape {
                        gpsort_features::shape::SHAPE_LEN
                    } else {
                        0
                    };
                classifier
                    .classify(&vec![0.0; width])
                    .map_err(|e| anyhow::anyhow!("warming up the classifier: {e}"))?;
                // The same settings as `gpsort classify`, so both give the same answer.
                let pipeline = Box::new(gpsort_compose::study::pipeline(&describer, classifier));
                Stages::Model { pipeline, palette }
            }
        })
    }

    /// Segment; with `prior`, start from the previous frame's table and remember this one's.
    pub(super) fn front(
        &self,
        cloud: &Cloud,
        prior: Option<&mut Option<gpsort_segment::Table>>,
    ) -> Result<Mid, BoxError> {
        let Stages::Model { pipeline, .. } = self else {
            return Ok(None);
        };
        match prior {
            Some(prior) => pipeline.segment_following(cloud, prior),
            None => pipeline.segment_scene(cloud),
        }
    }

    pub(super) fn back(
        &self,
        cloud: &Cloud,
        seg: Mid,
        times: &mut StageTimes,
    ) -> Result<Labelling, BoxError> {
        match self {
            Stages::Model { pipeline, palette } => {
                let Some(seg) = seg else {
                    return Ok(Labelling::default());
                };
                let (d, steps) = pipeline.classify_segmented(cloud, &seg)?;
                times.describe = steps.describe;
                times.classify = steps.classify;
                times.segment = Some(seg.timings);
                times.table_source = Some(seg.table_source);
                Ok(labelling_of(cloud, Some(&seg), d, palette))
            }
            Stages::Truth => Ok(gpsort_ros::truth_labelling(cloud)),
        }
    }
}
