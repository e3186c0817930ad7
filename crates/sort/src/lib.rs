//! The interactive sorting loop of the paper's Algorithm 1 and its policies (single-shot, random,
//! GP-IPM threshold, fused evidence, information gain), and the statistics of the experiments
//! that regenerate the paper's tables.
//!
//! The loop meets the rest of the system through two traits: [`Perception`] turns a depth
//! observation into detections with class beliefs, and [`Table`] is the world it acts on (the
//! simulated table in `sim`, or a real one in `live`: a camera and a person or robot following
//! instructions towards a `goal`). It knows nothing about file formats or how results are drawn,
//! and policies never see ground truth: only the episode log and the score do.

pub mod belief;
pub mod bundle;
pub mod calibrate;
pub mod classifier;
pub mod clearance;
pub mod episode;
pub mod experiment;
pub mod goal;
pub mod labelled;
pub mod live;
pub mod novelty;
pub mod perception;
pub mod pipeline;
pub mod policy;
pub mod recognition;
pub mod scorecard;
pub mod sim;
pub mod stats;
pub mod table;
pub mod teach;
pub mod tracker;
pub mod training;
pub mod views;

pub use belief::Belief;
pub use episode::{Episode, EpisodeConfig, Outcome, Step, run_episode};
pub use perception::{Detection, Perception};
pub use policy::{Decision, Policy, PolicyKind, ViewModel};
pub use table::{Bin, Table};
