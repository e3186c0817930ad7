//! The paper's study run end to end and written up: what `gpsort demo` does.
//!
//! [`demo::run`] trains the study's model ([`gpsort_compose::study`]), runs Table I's sorting
//! experiments under the oracle and the realistic hand, the design ablations and the τ sweep,
//! classifies the real data it is given, and writes the report (HTML and Markdown, with its
//! figures) and the model directory. The sections live in their own modules: [`real`] (the
//! simulated numbers beside the real ones) and [`ablation`] (the design ablations and τ);
//! [`pictures`] turns detections into the objects of a picture, for the report and for the
//! commands that draw a classified scene; [`classified`] writes a classified scene's files.
//!
//! It knows every stage through `gpsort-compose` and draws through `gpsort-show`. It must not
//! know about transport or the command line (`gpsort-ros`, argument parsing): the binary maps
//! its flags to a [`demo::DemoConfig`] and draws the [`gpsort_compose::progress::Progress`]
//! this crate reports to.

pub mod ablation;
pub mod classified;
pub mod demo;
pub mod pictures;
pub mod real;

use gpsort_sort::stats::Interval;

/// Why the report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A stage of the study failed.
    #[error(transparent)]
    Study(#[from] gpsort_compose::study::StudyError),
    /// A picture, plot or the report's files could not be made or written.
    #[error(transparent)]
    Show(#[from] gpsort_show::Error),
    /// The real data could not be listed or scored.
    #[error(transparent)]
    Real(#[from] gpsort_compose::real::RecogniseError),
    /// The real data's directory could not be listed.
    #[error(transparent)]
    Listing(#[from] gpsort_compose::labelled::Error),
    /// A step that is none of the above, with what it was doing.
    #[error("{what}: {why}")]
    Step {
        /// What was being done.
        what: String,
        /// What went wrong.
        why: String,
    },
}

impl ReportError {
    /// A failed step: `what` was being done, `why` it failed.
    pub(crate) fn step(what: impl Into<String>, why: impl std::fmt::Display) -> Self {
        ReportError::Step {
            what: what.into(),
            why: why.to_string(),
        }
    }
}

/// The crate's result.
pub type Result<T> = std::result::Result<T, ReportError>;

/// A rate with its interval, in percent, aligned for a text table (`—` for no data).
pub fn percent(i: &Interval) -> String {
    if i.mean.is_nan() {
        return "—".into();
    }
    format!(
        "{:5.1}% [{:5.1}, {:5.1}]",
        100.0 * i.mean,
        100.0 * i.lo,
        100.0 * i.hi
    )
}

/// A rate with its interval, in percent, for the report's tables.
pub(crate) fn pct(i: &Interval) -> String {
    format!(
        "{:.1}% [{:.1}, {:.1}]",
        100.0 * i.mean,
        100.0 * i.lo,
        100.0 * i.hi
    )
}

/// A difference of two rates on the same scenes, in points with its interval.
pub(crate) fn points(d: &Interval) -> String {
    format!(
        "{:+.1} points [{:+.1}, {:+.1}]",
        100.0 * d.mean,
        100.0 * d.lo,
        100.0 * d.hi
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_and_differences_print_in_points() {
        let i = Interval {
            mean: 0.9642,
            lo: 0.902,
            hi: 1.0,
            n: 14,
        };
        assert_eq!(pct(&i), "96.4% [90.2, 100.0]");
        assert_eq!(percent(&i), " 96.4% [ 90.2, 100.0]");
        let d = Interval {
            mean: 0.303,
            lo: -0.0169,
            hi: 0.446,
            n: 14,
        };
        assert_eq!(points(&d), "+30.3 points [-1.7, +44.6]");
        let none = Interval {
            mean: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
            n: 0,
        };
        assert_eq!(percent(&none), "—");
    }
}
