//! The sorting loop's core: the paper's Algorithm 1 (`episode`) and its policies (single-shot,
//! random, GP-IPM threshold, fused evidence, information gain, isolate), the beliefs they act on,
//! the tracker that follows objects across looks, goals, and the statistics of the experiments
//! that regenerate the paper's tables.
//!
//! The loop meets the rest of the system through two traits: [`Perception`] turns a depth
//! observation into detections with class beliefs, and [`Table`] is the world it acts on. The
//! simulated table (`gpsort_compose::sim`), a real one (`live`: a camera and a person or robot
//! following instructions towards a `goal`) and a test's mock all plug in there.
//!
//! It must not know about segmentation, descriptors, classifiers, the simulated world, files
//! or drawing: its only gpsort dependency is `gpsort-cloud` (the camera's frames and the
//! detections' points). It writes no file: what it reports (a detection's [`Summary`], the
//! experiment's episode CSV text, serialisable summaries) is for its callers to write. Policies never see ground truth: only the episode log and the score do.

pub mod belief;
pub mod clearance;
pub mod episode;
pub mod experiment;
pub mod goal;
pub mod live;
pub mod perception;
pub mod policy;
pub mod stats;
pub mod table;
pub mod tracker;

pub use belief::Belief;
pub use episode::{Episode, EpisodeConfig, Outcome, Step, run_episode};
pub use perception::{Detection, Perception, Summary, summaries};
pub use policy::{Decision, Policy, PolicyKind, ViewModel};
pub use table::{Bin, Table};
