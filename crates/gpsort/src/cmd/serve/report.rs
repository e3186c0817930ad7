//! The numbers of a `gpsort serve` run: frames per second, latency and stage times, printed
//! and written with `--stats-json`.

use std::time::Duration;

use gpsort_ros::staged::{FrameRecord, StagedStats, Summary};
use serde::Serialize;

use super::ServeArgs;
use super::stages::StageTimes;

/// The run's numbers, printed and written with --stats-json.
#[derive(Serialize)]
pub(super) struct RunReport {
    mode: &'static str,
    labeller: String,
    threads: usize,
    frames: usize,
    failed: u64,
    dropped_in_handoff: u64,
    dropped_by_mailbox: u64,
    wall_s: f64,
    frames_per_second: f64,
    points_per_frame: usize,
    table_prior: bool,
    table_from_prior: usize,
    table_searched: usize,
    latency_ms: SummaryJson,
    stage_ms: StageJson,
}

#[derive(Serialize)]
struct SummaryJson {
    mean: f64,
    p50: f64,
    p95: f64,
    max: f64,
}

impl From<Summary> for SummaryJson {
    fn from(s: Summary) -> Self {
        SummaryJson {
            mean: s.mean_ms,
            p50: s.p50_ms,
            p95: s.p95_ms,
            max: s.max_ms,
        }
    }
}

#[derive(Serialize)]
struct StageJson {
    decode: SummaryJson,
    segment: SummaryJson,
    segment_filter: SummaryJson,
    segment_plane: SummaryJson,
    segment_prism: SummaryJson,
    segment_normals: SummaryJson,
    segment_cluster: SummaryJson,
    queued: SummaryJson,
    describe: SummaryJson,
    classify: SummaryJson,
    back_total: SummaryJson,
    output: SummaryJson,
}

pub(super) fn run_report(
    args: &ServeArgs,
    stats: &StagedStats,
    back: &[StageTimes],
    mailbox_dropped: u64,
    points: usize,
) -> RunReport {
    let f = &stats.frames;
    let of =
        |pick: fn(&FrameRecord) -> Duration| SummaryJson::from(Summary::of(f.iter().map(pick)));
    let wall = stats.wall.as_secs_f64();
    RunReport {
        mode: if args.bag.is_some() {
            "recording"
        } else {
            "live"
        },
        labeller: format!("{:?}", args.labeller).to_lowercase(),
        threads: args.threads as usize,
        frames: f.len(),
        failed: stats.failed,
        dropped_in_handoff: stats.dropped,
        dropped_by_mailbox: mailbox_dropped,
        wall_s: wall,
        frames_per_second: stats.frames_per_second(),
        points_per_frame: points,
        table_prior: !args.no_table_prior,
        table_from_prior: back
            .iter()
            .filter(|t| t.table_source == Some(gpsort_segment::TableSource::Prior))
            .count(),
        table_searched: back
            .iter()
            .filter(|t| {
                t.table_source.is_some()
                    && t.table_source != Some(gpsort_segment::TableSource::Prior)
            })
            .count(),
        latency_ms: of(|r| r.latency),
        stage_ms: StageJson {
            decode: of(|r| r.decode),
            segment: of(|r| r.front),
            segment_filter: seg_of(back, |t| t.filter),
            segment_plane: seg_of(back, |t| t.plane),
            segment_prism: seg_of(back, |t| t.prism),
            segment_normals: seg_of(back, |t| t.normals),
            segment_cluster: seg_of(back, |t| t.cluster),
            queued: of(|r| r.queued),
            describe: Summary::of(back.iter().map(|t| t.describe)).into(),
            classify: Summary::of(back.iter().map(|t| t.classify)).into(),
            back_total: of(|r| r.back),
            output: of(|r| r.output),
        },
    }
}

fn seg_of(back: &[StageTimes], pick: fn(&gpsort_segment::Timings) -> Duration) -> SummaryJson {
    Summary::of(back.iter().filter_map(|t| t.segment.as_ref().map(pick))).into()
}

pub(super) fn print_report(r: &RunReport) {
    let s = &r.stage_ms;
    eprintln!(
        "gpsort serve: {} frames in {:.2} s ({:.1} frames/s from the first arrival to the last result, {} thread{}), {} skipped, {} dropped (hand-off {}, mailbox {})",
        r.frames,
        r.wall_s,
        r.frames_per_second,
        r.threads,
        if r.threads == 1 { "" } else { "s" },
        r.failed,
        r.dropped_in_handoff + r.dropped_by_mailbox,
        r.dropped_in_handoff,
        r.dropped_by_mailbox,
    );
    eprintln!(
        "  latency per frame ms: mean {:.1}, p50 {:.1}, p95 {:.1}, max {:.1}",
        r.latency_ms.mean, r.latency_ms.p50, r.latency_ms.p95, r.latency_ms.max
    );
    eprintln!(
        "  stages, mean ms: decode {:.1} | segment {:.1} | queued {:.1} | describe {:.1}, classify {:.1} (back {:.1}) | output {:.1}",
        s.decode.mean,
        s.segment.mean,
        s.queued.mean,
        s.describe.mean,
        s.classify.mean,
        s.back_total.mean,
        s.output.mean
    );
    if r.table_from_prior + r.table_searched > 0 {
        eprintln!(
            "  segment, mean ms: filter {:.1}, plane {:.1}, prism {:.1}, normals {:.1}, cluster {:.1}; table from the previous frame's plane {} times, searched {} times",
            s.segment_filter.mean,
            s.segment_plane.mean,
            s.segment_prism.mean,
            s.segment_normals.mean,
            s.segment_cluster.mean,
            r.table_from_prior,
            r.table_searched
        );
    }
}
