//! The stages composed into what the commands run: a depth view segmented, described and
//! classified (`pipeline`, with the `classifier` adapters and `novelty`'s "unknown"), the
//! simulated table the loop acts on (`sim`) and a simulated robot's hands (`robot`), training
//! sets captured in simulation (`training`, and `heap_views` cut from simulated heaps),
//! recognition scores (`recognition`, `scorecard`; `real` scores a labelled directory of real
//! views; `novelty_trade` says what moving the novelty threshold would trade there), the
//! calibration of the policies (`calibrate`), model directories (`bundle`), real labelled views
//! (`views`, `labelled`), a model learnt from a user's own captures (`learn`), new categories
//! taught by showing (`teach`), and the paper's study in simulation with its design ablations
//! (`study`, `ablation`), whose long stages report through `progress`.
//!
//! This is the one crate that knows every stage from `gpsort-cloud` to `gpsort-sort`; the
//! stages do not know about each other through it. It must not know about drawing or transport
//! (`gpsort-show`, `gpsort-ros`), and it holds no command-line handling: that is the binary's.

pub mod ablation;
pub mod bundle;
pub mod calibrate;
pub mod classifier;
pub mod heap_views;
pub mod labelled;
pub mod learn;
pub mod novelty;
pub mod novelty_trade;
pub mod pieces;
pub mod pipeline;
pub mod progress;
pub mod real;
pub mod recognition;
pub mod robot;
pub mod scorecard;
pub mod sim;
pub mod study;
pub mod teach;
pub mod training;
pub mod views;
