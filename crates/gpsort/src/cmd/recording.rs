//! The messages of a recording that `classify`, `segment` and `serve` read: the flags that
//! select them and the loop that reads them with a progress bar.

use std::ops::Range;
use std::path::{Path, PathBuf};

use gpsort_ros::{BagError, Frame, Recording, Selection};
use indicatif::ProgressBar;

/// Which messages of a recording `gpsort classify` and `gpsort segment` read.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct RecordingArgs {
    /// For ROS 2 MCAP and ROS 1 .bag input: the sensor_msgs/PointCloud2 topic (default: the
    /// recording's only PointCloud2 topic).
    #[arg(long)]
    pub topic: Option<String>,
    /// For recordings: first message of the topic to process (0-based).
    #[arg(long, conflicts_with = "messages")]
    pub start: Option<u64>,
    /// For recordings: how many messages to process (default: all from --start).
    #[arg(long, conflicts_with = "messages")]
    pub count: Option<u64>,
    /// For recordings: the messages to process, `A..B` (B excluded), `A..=B` or `A..`.
    #[arg(long, value_parser = parse_range)]
    pub messages: Option<Range<u64>>,
}

impl RecordingArgs {
    /// True when any recording option was given.
    pub fn given(&self) -> bool {
        self.topic.is_some()
            || self.start.is_some()
            || self.count.is_some()
            || self.messages.is_some()
    }

    /// The selection these options describe.
    pub fn selection(&self) -> Selection {
        Selection {
            topic: self.topic.clone(),
            range: Some(message_range(
                self.start.unwrap_or(0),
                self.count,
                self.messages.clone(),
            )),
        }
    }
}

/// The messages `first..first + count`, or `messages` when given.
pub fn message_range(first: u64, count: Option<u64>, messages: Option<Range<u64>>) -> Range<u64> {
    messages.unwrap_or(first..count.map_or(u64::MAX, |c| first.saturating_add(c)))
}

/// Parse `A..B`, `A..=B` or `A..` (message indices, 0-based).
pub fn parse_range(s: &str) -> Result<Range<u64>, String> {
    let num = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|e| format!("`{t}` in `{s}`: {e}"))
    };
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected A..B, A..=B or A.., got `{s}`"))?;
    let start = num(a)?;
    let end = if let Some(b) = b.strip_prefix('=') {
        num(b)?.saturating_add(1)
    } else if b.trim().is_empty() {
        u64::MAX
    } else {
        num(b)?
    };
    if end < start {
        return Err(format!("`{s}`: the range ends before it starts"));
    }
    Ok(start..end)
}

/// How a recording run went.
pub struct RecordingRun {
    /// Frames handed to the caller.
    pub frames: u64,
    /// Messages that did not decode, skipped.
    pub skipped: u64,
}

/// A progress bar over a recording: by messages (`unit`) when it knows how many are
/// selected, else by bytes read.
pub fn progress(rec: &Recording, unit: &'static str) -> ProgressBar {
    match rec.expected_frames() {
        Some(n) => super::progress(n, unit),
        None => super::progress(rec.bytes_read().1, "bytes"),
    }
}

/// Move `bar` ([`progress`]) past the message just read from `rec`.
pub fn advance(bar: &ProgressBar, rec: &Recording) {
    if rec.expected_frames().is_some() {
        bar.inc(1);
    } else {
        bar.set_position(rec.bytes_read().0);
    }
}

/// Read the selected frames of a recording with a progress bar, calling `each` on every
/// decoded frame. A message that does not decode is logged (and, with `json`, printed as a
/// JSON line `{"message": i, "error": …}`) and skipped; damage to the file ends the run with an
/// error after the intact frames were handled.
pub fn for_each_frame(
    path: &Path,
    sel: &Selection,
    json: bool,
    mut each: impl FnMut(Frame, &ProgressBar) -> anyhow::Result<()>,
) -> anyhow::Result<RecordingRun> {
    let mut rec = Recording::open(path, sel)?;
    eprintln!(
        "{}: topic {} ({:?}){}",
        path.display(),
        rec.topic(),
        rec.format(),
        rec.expected_frames()
            .map_or(String::new(), |n| format!(", {n} messages selected"))
    );
    let bar = progress(&rec, "messages");
    let mut run = RecordingRun {
        frames: 0,
        skipped: 0,
    };
    let mut fatal = None;
    while let Some(item) = rec.next() {
        match item {
            Ok(frame) => {
                run.frames += 1;
                each(frame, &bar)?;
            }
            Err(BagError::Message { index, source, .. }) => {
                run.skipped += 1;
                bar.suspend(|| {
                    eprintln!("{}: message {index} skipped: {source}", path.display());
                });
                if json {
                    let line = serde_json::json!({"message": index, "error": source.to_string()});
                    bar.suspend(|| println!("{line}"));
                }
            }
            Err(e) => fatal = Some(e),
        }
        advance(&bar, &rec);
    }
    bar.finish_and_clear();
    if let Some(e) = fatal {
        return Err(anyhow::Error::new(e).context(format!(
            "stopped after {} good messages ({} skipped)",
            run.frames, run.skipped
        )));
    }
    Ok(run)
}

/// The output path of message `index` for a prefix: `PREFIX.000042EXT`.
pub fn per_message_path(prefix: &Path, index: u64, ext: &str) -> PathBuf {
    let mut p = prefix.as_os_str().to_owned();
    p.push(format!(".{index:06}{ext}"));
    PathBuf::from(p)
}

/// A message that could not be handled: a warning, and a JSON line with `--json`.
pub fn report_failure(json: bool, index: u64, why: &str, bar: &ProgressBar) -> anyhow::Result<()> {
    bar.suspend(|| eprintln!("message {index}: {why}"));
    if json {
        let line = serde_json::json!({"message": index, "error": why});
        bar.suspend(|| println!("{line}"));
    }
    Ok(())
}

/// How the messages of a recording went.
#[derive(Clone, Copy, Debug, Default)]
pub struct Tally {
    /// Handled.
    pub done: u64,
    /// Decoded but not handled (no table, no valid point…).
    pub failed: u64,
}

impl Tally {
    /// Say how the run went (`command`: "gpsort classify"; `verb`: "classified").
    pub fn report(&self, command: &str, verb: &str, run: &RecordingRun) {
        eprintln!(
            "{command}: {} messages {verb}, {} failed, {} did not decode",
            self.done, self.failed, run.skipped
        );
    }

    /// Close the MCAP recording if one was made, and fail when no message of a non-empty
    /// selection could be handled (`verb` as in [`Tally::report`]).
    pub fn close(
        self,
        verb: &str,
        path: &Path,
        run: &RecordingRun,
        recorder: Option<(gpsort_ros::McapRecorder, &Path)>,
    ) -> anyhow::Result<()> {
        if let Some((r, p)) = recorder {
            let n = r.finish()?;
            eprintln!("wrote {n} frames to {}", p.display());
        }
        if self.done == 0 && run.frames + run.skipped > 0 {
            anyhow::bail!("{}: no message could be {verb}", path.display());
        }
        Ok(())
    }
}
