//! One module per subcommand; shared set-up (logging, progress bars) lives here.

pub mod classify;
pub mod codebook;
pub mod data;
pub mod dataset;
pub mod demo;
pub mod encode;
pub mod eval;
pub mod evaluate;
pub mod experiment;
pub mod features;
pub mod identity;
pub mod info;
pub mod input;
pub mod labelling;
pub mod learn;
pub mod predict;
pub mod recording;
pub mod robot_sim;
pub mod scene;
pub mod segment;
pub mod serve;
pub mod sort;
pub mod sort_live;
pub mod teach;
pub mod train;
pub mod tune;

use gpsort_compose::bundle::Which;
use gpsort_compose::progress::{Progress, Stage};
use indicatif::{ProgressBar, ProgressStyle};

/// Route `tracing` to stderr; `-v` raises the level, `RUST_LOG` overrides it.
pub fn init_logging(verbose: u8) {
    let level = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    // rustdds (under `serve --ros2`) logs routine events of a working loopback link (every
    // 64 kB datagram, multicast unavailable on lo) as warnings and errors: silent unless
    // RUST_LOG asks for it. ros2-client warns that ROS_DISTRO is unset, which needs no ROS here.
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(format!(
            "{level},rustdds=off,ros2_client::distributions=error"
        ))
    });
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}

/// A flag that the first Ctrl-C sets (a second one ends the process at once), for loops that
/// should stop cleanly and say what they did.
pub fn ctrl_c() -> &'static std::sync::atomic::AtomicBool {
    use std::sync::atomic::{AtomicBool, Ordering};
    static FLAG: AtomicBool = AtomicBool::new(false);
    static INSTALLED: std::sync::Once = std::sync::Once::new();
    INSTALLED.call_once(|| {
        let installed = ctrlc::set_handler(|| {
            if FLAG.swap(true, Ordering::Relaxed) {
                std::process::exit(130);
            }
            eprintln!("gpsort: stopping (Ctrl-C again to quit at once)");
        });
        if let Err(e) = installed {
            tracing::warn!("Ctrl-C will end the process without a summary: {e}");
        }
    });
    &FLAG
}

/// A progress bar on stderr in gpsort's style; hidden when stderr is not a terminal.
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({elapsed}, eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// The study's progress as gpsort's bars on stderr, one bar per stage.
#[derive(Clone, Copy, Debug, Default)]
pub struct Bars;

/// A stage's bar, cleared when the stage ends.
struct StageBar(ProgressBar);

impl Progress for Bars {
    fn stage(&self, len: u64, what: &str) -> Box<dyn Stage + '_> {
        Box::new(StageBar(progress(len, what)))
    }

    fn say(&self, line: &str) {
        eprintln!("{line}");
    }
}

impl Stage for StageBar {
    fn step(&self) {
        self.0.inc(1);
    }
}

impl Drop for StageBar {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// How strict "unknown" is (`--unknown-above`), for the commands that classify with a model.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct UnknownArg {
    /// Call an object unknown when its novelty is above this many times the model's threshold
    /// (1: as calibrated on simulated distractors and held-out training views; 1.2 calls fewer
    /// objects unknown, 0.8 more). Novelty figures in the output are then multiples of the
    /// moved threshold.
    #[arg(
        long,
        value_name = "FACTOR",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    pub unknown_above: f64,
}

impl UnknownArg {
    /// `bundle` with its threshold moved.
    pub fn apply(
        &self,
        bundle: gpsort_compose::bundle::Bundle,
    ) -> anyhow::Result<gpsort_compose::bundle::Bundle> {
        use anyhow::Context;
        if bundle.novelty.is_none() && self.unknown_above != 1.0 {
            tracing::warn!(
                "--unknown-above has nothing to move: this model has no novelty threshold (it calls nothing unknown)"
            );
        }
        bundle
            .with_unknown_above(self.unknown_above)
            .context("--unknown-above")
    }

    /// Warn that the flag was given where no model classifies.
    pub fn unused(&self, why: &str) {
        if self.unknown_above != 1.0 {
            tracing::warn!("--unknown-above is not used {why}");
        }
    }
}

/// Which of a model bundle's classifiers a command uses (`--classifier`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ClassifierArg {
    /// Gaussian-process classifier (the paper's).
    #[default]
    Gp,
    /// The SVM baseline.
    Svm,
}

impl From<ClassifierArg> for Which {
    fn from(c: ClassifierArg) -> Which {
        match c {
            ClassifierArg::Gp => Which::Gp,
            ClassifierArg::Svm => Which::Svm,
        }
    }
}

impl std::fmt::Display for ClassifierArg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        Which::from(*self).fmt(f)
    }
}

/// Write `bytes` to `path` atomically ([`gpsort_atomic::write`]), making its directory if
/// needed (as every output of the report is), the error naming the file.
pub fn write_file(path: &std::path::Path, bytes: &[u8]) -> anyhow::Result<()> {
    use anyhow::Context;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    gpsort_atomic::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

/// Write `value` to `path` as pretty JSON, atomically.
pub fn write_json(path: &std::path::Path, value: &impl serde::Serialize) -> anyhow::Result<()> {
    write_file(path, serde_json::to_string_pretty(value)?.as_bytes())
}
