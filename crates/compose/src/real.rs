//! A directory of labelled real views, read, described, classified and scored in one call:
//! what `gpsort eval recognition` prints and the demo's "Real data" section shows.
//!
//! The listing ([`crate::labelled`]) and the classification never stop at a bad view: what
//! could not be used is carried in [`Recognised::problems`] for the caller to report, and only
//! a directory with no usable view at all is an error.

use std::path::{Path, PathBuf};

use gpsort_classify::SavedModel;
use gpsort_sort::perception::BoxError;

use crate::bundle::Bundle;
use crate::labelled::{self, LabelledView, Problem};
use crate::progress::Progress;
use crate::scorecard::{self, Scorecard, ViewOutcome};

/// Level of the scorecard's intervals.
pub const LEVEL: f64 = 0.95;

/// Labelled real views classified and scored.
#[derive(Debug)]
pub struct Recognised {
    /// The scores (cluster-bootstrap intervals over instances).
    pub card: Scorecard,
    /// Every classified view.
    pub views: Vec<ViewOutcome>,
    /// Entries and views that could not be used, with why.
    pub problems: Vec<Problem>,
}

/// Why a directory could not be scored at all.
#[derive(Debug, thiserror::Error)]
pub enum RecogniseError {
    /// The directory cannot be listed, or holds no labelled view.
    #[error(transparent)]
    Listing(#[from] labelled::Error),
    /// The classifier failed on the batch of codes.
    #[error("{}: {source}", dir.display())]
    Classify {
        /// The directory.
        dir: PathBuf,
        /// What failed.
        source: BoxError,
    },
    /// Views were listed but none could be read and described.
    #[error("{}: no view could be read and described ({} problems: {})", dir.display(), problems.len(), list(problems))]
    NothingUsable {
        /// The directory.
        dir: PathBuf,
        /// Why each view was skipped.
        problems: Vec<Problem>,
    },
}

fn list(problems: &[Problem]) -> String {
    problems
        .iter()
        .map(Problem::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// List, read, describe and classify every view under `dir` with `classifier` (one of
/// `bundle`'s) and score the result: 95% intervals from `resamples` cluster-bootstrap draws
/// seeded with `seed`. `up` is the up direction of the object clouds no `frame.json` gives one
/// ([`labelled::Listing::with_default_up`]; None: estimated).
pub fn recognise(
    dir: &Path,
    up: Option<gpsort_cloud::Point>,
    bundle: &Bundle,
    classifier: &SavedModel,
    resamples: usize,
    seed: u64,
    progress: &dyn Progress,
) -> Result<Recognised, RecogniseError> {
    let listing = labelled::list(dir)?.with_default_up(up);
    let mut problems = listing.problems.clone();
    let views: Vec<&LabelledView> = listing.views.iter().collect();
    let stage = progress.stage(views.len() as u64, "views");
    let (classified, failed) =
        labelled::classify(&views, &bundle.describer(), classifier, || stage.step()).map_err(
            |source| RecogniseError::Classify {
                dir: dir.to_owned(),
                source,
            },
        )?;
    drop(stage);
    problems.extend(failed);
    let classes = bundle.classes();
    let outcomes: Vec<ViewOutcome> = classified
        .iter()
        .map(|(v, b)| {
            let truth = classes.iter().position(|c| c == &v.category);
            ViewOutcome::new(&v.category, &v.instance, &v.name, truth, b)
        })
        .collect();
    if outcomes.is_empty() {
        return Err(RecogniseError::NothingUsable {
            dir: dir.to_owned(),
            problems,
        });
    }
    let card = scorecard::score(&outcomes, classes, resamples, LEVEL, seed);
    Ok(Recognised {
        card,
        views: outcomes,
        problems,
    })
}
