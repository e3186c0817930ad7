//! Two-stage processing over two threads, so that a stream keeps up when one core is not
//! enough: while the back stage (e.g. description and classification, then encoding and
//! sending the results) works on frame t, the front stage (reading, decoding and e.g.
//! segmentation) already works on frame t + 1.
//!
//! Between the stages sits a one-slot hand-off. Live ([`Handoff::DropOldest`]) a new frame
//! replaces one still waiting, which is counted as dropped: latency stays bounded by about two
//! frame times however slow the back stage is. From a recording ([`Handoff::Block`]) the front
//! waits instead, so every message is processed.
//!
//! The crate still knows nothing of what the stages compute: the front turns a cloud into any
//! `M: Send`, the back turns the cloud and that `M` into a [`Labelling`].

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Condvar, Mutex};
use std::time::{Duration, Instant};

use gpsort_cloud::Cloud;

use crate::label::Labelling;
use crate::pointcloud2::Header;
use crate::serve::{Outputs, publish};

/// What the front stage does when the back stage has not taken the previous frame yet.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Handoff {
    /// Replace the waiting frame with the new one (live streams); the old one is dropped.
    DropOldest,
    /// Wait until the back stage takes it (recordings: every message counts).
    Block,
    /// No second thread: the front runs the back stage itself, frame after frame (for
    /// comparison, or when only one core is free).
    Inline,
}

/// One input frame, as the source gives it.
pub struct Input {
    /// Index of the message in its stream.
    pub index: u64,
    /// The decoded cloud.
    pub cloud: Cloud,
    /// Its header.
    pub header: Header,
    /// Its time (log time of a recording, stamp live), nanoseconds.
    pub time_ns: u64,
    /// Sorting step, for episodes.
    pub step: Option<u32>,
    /// When reading and decoding it started.
    pub started: Instant,
}

/// What the source says next.
#[allow(clippy::large_enum_variant)] // one per frame, moved straight into the front stage
pub enum Next {
    /// A frame.
    Frame(Input),
    /// A message that could not be used: counted as failed, the stream goes on.
    Skip(String),
    /// Nothing now (a live time-out); ask again unless stopping.
    Idle,
    /// The stream is over.
    End,
}

/// Times of one frame that made it to the outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameRecord {
    /// Index of the message.
    pub index: u64,
    /// Reading and decoding.
    pub decode: Duration,
    /// The front stage.
    pub front: Duration,
    /// Waiting in the hand-off for the back stage.
    pub queued: Duration,
    /// The back stage.
    pub back: Duration,
    /// Encoding and sending or writing the results.
    pub output: Duration,
    /// From the start of reading to the results sent.
    pub latency: Duration,
    /// Objects found.
    pub objects: usize,
    /// When its reading started, since the start of the run.
    pub arrived: Duration,
    /// When its results were sent, since the start of the run.
    pub done: Duration,
}

/// What a staged run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StagedStats {
    /// Every frame sent to the outputs, in order.
    pub frames: Vec<FrameRecord>,
    /// Frames that failed (bad message, a stage's error, an output error), skipped.
    pub failed: u64,
    /// Frames replaced in the hand-off before the back stage took them.
    pub dropped: u64,
    /// Wall time of the run.
    pub wall: Duration,
}

impl StagedStats {
    /// Frames sent per second, from the arrival of the first frame to the results of the last
    /// (not counting the wait for the first message or the idle time after the last); 0 with
    /// fewer than one frame.
    pub fn frames_per_second(&self) -> f64 {
        match (self.frames.first(), self.frames.last()) {
            (Some(a), Some(b)) if b.done > a.arrived => {
                self.frames.len() as f64 / (b.done - a.arrived).as_secs_f64()
            }
            _ => 0.0,
        }
    }
}

struct Job<M> {
    input: Input,
    mid: M,
    decode: Duration,
    front: Duration,
    ready: Instant,
}

struct Slot<M> {
    job: Option<Job<M>>,
    closed: bool,
    dropped: u64,
}

/// Run `source` → `front` (this thread) → `back` + outputs (a second thread, unless
/// [`Handoff::Inline`]) until the source ends, `stop()` says so, or `max_frames` frames were
/// sent. A failure of any kind on one frame is logged, counted and skipped.
#[allow(clippy::too_many_arguments)]
pub fn run_staged<M, E, S, F, B>(
    source: S,
    front: F,
    mut back: B,
    out: &mut Outputs<'_>,
    handoff: Handoff,
    max_frames: Option<u64>,
    stop: impl Fn() -> bool + Sync,
) -> StagedStats
where
    M: Send,
    E: std::fmt::Display,
    S: FnMut() -> Next,
    F: FnMut(&Cloud) -> Result<M, E>,
    B: FnMut(&Cloud, M) -> Result<Labelling, E> + Send,
{
    let started = Instant::now();
    let sent = AtomicU64::new(0);
    let mut records = Vec::new();
    let mut back_failed = 0u64;
    let mut dropped = 0;
    // The back stage and its bookkeeping, the same on either thread layout.
    let mut deliver = |job: Job<M>| {
        finish(
            job,
            &mut back,
            out,
            &mut records,
            &mut back_failed,
            &sent,
            max_frames,
            started,
        )
    };
    let front_failed = if handoff == Handoff::Inline {
        front_loop(source, front, &sent, max_frames, &stop, &mut deliver)
    } else {
        let slot = Mutex::new(Slot::<M> {
            job: None,
            closed: false,
            dropped: 0,
        });
        let changed = Condvar::new();
        let failed = std::thread::scope(|scope| {
            scope.spawn(|| {
                loop {
                    let mut s = slot.lock().expect("hand-off lock");
                    let job = loop {
                        if let Some(j) = s.job.take() {
                            changed.notify_all();
                            break Some(j);
                        }
                        if s.closed {
                            break None;
                        }
                        s = changed.wait(s).expect("hand-off lock");
                    };
                    drop(s);
                    let Some(job) = job else { break };
                    deliver(job);
                }
            });
            let failed = front_loop(source, front, &sent, max_frames, &stop, |job| {
                let mut s = slot.lock().expect("hand-off lock");
                if handoff == Handoff::Block {
                    while s.job.is_some() {
                        s = changed.wait(s).expect("hand-off lock");
                    }
                }
                if s.job.replace(job).is_some() {
                    s.dropped += 1;
                }
                changed.notify_all();
            });
            slot.lock().expect("hand-off lock").closed = true;
            changed.notify_all();
            failed
        });
        dropped = slot.into_inner().expect("hand-off lock").dropped;
        failed
    };
    StagedStats {
        frames: records,
        failed: front_failed + back_failed,
        dropped,
        wall: started.elapsed(),
    }
}

/// Read and run the front stage on every frame, handing each result to `deliver`; returns the
/// frames that failed here.
fn front_loop<M, E: std::fmt::Display>(
    mut source: impl FnMut() -> Next,
    mut front: impl FnMut(&Cloud) -> Result<M, E>,
    sent: &AtomicU64,
    max_frames: Option<u64>,
    stop: &impl Fn() -> bool,
    mut deliver: impl FnMut(Job<M>),
) -> u64 {
    let mut failed = 0;
    while !stop() && max_frames.is_none_or(|m| sent.load(Ordering::Relaxed) < m) {
        let input = match source() {
            Next::Frame(i) => i,
            Next::Skip(why) => {
                failed += 1;
                tracing::warn!("message skipped: {why}");
                continue;
            }
            Next::Idle => continue,
            Next::End => break,
        };
        let decode = input.started.elapsed();
        let t = Instant::now();
        match front(&input.cloud) {
            Ok(mid) => deliver(Job {
                input,
                mid,
                decode,
                front: t.elapsed(),
                ready: Instant::now(),
            }),
            Err(e) => {
                failed += 1;
                tracing::warn!("frame {} skipped: {e}", input.index);
            }
        }
    }
    failed
}

/// The back stage and the outputs for one frame.
#[allow(clippy::too_many_arguments)]
fn finish<M, E: std::fmt::Display>(
    job: Job<M>,
    back: &mut impl FnMut(&Cloud, M) -> Result<Labelling, E>,
    out: &mut Outputs<'_>,
    records: &mut Vec<FrameRecord>,
    failed: &mut u64,
    sent: &AtomicU64,
    max_frames: Option<u64>,
    run_start: Instant,
) {
    if max_frames.is_some_and(|m| sent.load(Ordering::Relaxed) >= m) {
        return;
    }
    let queued = job.ready.elapsed();
    let t = Instant::now();
    let labelling = match back(&job.input.cloud, job.mid) {
        Ok(l) => l,
        Err(e) => {
            *failed += 1;
            tracing::warn!("frame {} skipped: {e}", job.input.index);
            return;
        }
    };
    let back_time = t.elapsed();
    let t = Instant::now();
    let i = &job.input;
    if let Err(e) = publish(&i.cloud, &i.header, i.time_ns, i.step, &labelling, out) {
        *failed += 1;
        tracing::warn!("frame {}: {e}", i.index);
        return;
    }
    sent.fetch_add(1, Ordering::Relaxed);
    records.push(FrameRecord {
        index: i.index,
        decode: job.decode,
        front: job.front,
        queued,
        back: back_time,
        output: t.elapsed(),
        latency: i.started.elapsed(),
        objects: labelling.objects.len(),
        arrived: i.started.saturating_duration_since(run_start),
        done: run_start.elapsed(),
    });
}

/// Mean, and the p50 / p95 / max of `values`, in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Mean.
    pub mean_ms: f64,
    /// Median.
    pub p50_ms: f64,
    /// 95th percentile (nearest rank).
    pub p95_ms: f64,
    /// Largest.
    pub max_ms: f64,
}

impl Summary {
    /// Summarise durations (all zero when there are none).
    pub fn of(values: impl IntoIterator<Item = Duration>) -> Summary {
        let mut v: Vec<f64> = values.into_iter().map(|d| d.as_secs_f64() * 1e3).collect();
        if v.is_empty() {
            return Summary::default();
        }
        v.sort_by(f64::total_cmp);
        let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Summary {
            mean_ms: v.iter().sum::<f64>() / v.len() as f64,
            p50_ms: rank(0.5),
            p95_ms: rank(0.95),
            max_ms: v[v.len() - 1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::label::LabelledObject;
    use gpsort_cloud::Rgba;
    use std::sync::atomic::{AtomicU64, Ordering};

    fn outputs() -> Outputs<'static> {
        Outputs {
            ros1: None,
            ros2: None,
            live: None,
            record: None,
            table_colour: Rgba::rgb(1, 1, 1),
            other_colour: Rgba::rgb(0, 0, 0),
        }
    }

    fn frames(n: u64) -> impl FnMut() -> Next {
        let mut k = 0;
        move || {
            if k == n {
                return Next::End;
            }
            k += 1;
            if k == 3 {
                return Next::Skip("garbage".into());
            }
            Next::Frame(Input {
                index: k - 1,
                cloud: Cloud::from_points(vec![[0.0, 0.0, k as f32]]),
                header: Header::default(),
                time_ns: k,
                step: None,
                started: Instant::now(),
            })
        }
    }

    #[test]
    fn blocking_handoff_processes_every_frame_in_order_across_two_threads() {
        let front_thread = std::thread::current().id();
        let back_threads = Mutex::new(Vec::new());
        let stats = run_staged(
            frames(8),
            |c: &Cloud| Ok::<_, String>(c.point(0).unwrap()[2] * 10.0),
            |c: &Cloud, m: f32| {
                back_threads
                    .lock()
                    .unwrap()
                    .push(std::thread::current().id());
                if m == 50.0 {
                    return Err("the back stage fails on frame 5".to_string());
                }
                assert_eq!(m, c.point(0).unwrap()[2] * 10.0, "mid belongs to its cloud");
                Ok(Labelling {
                    table: vec![],
                    objects: vec![LabelledObject::new(
                        c,
                        vec![0],
                        "x",
                        1.0,
                        Rgba::rgb(1, 2, 3),
                    )],
                })
            },
            &mut outputs(),
            Handoff::Block,
            None,
            || false,
        );
        let idx: Vec<u64> = stats.frames.iter().map(|r| r.index).collect();
        assert_eq!(
            idx,
            [0, 1, 3, 5, 6, 7],
            "skip (2) and back failure (4) left out"
        );
        assert_eq!((stats.failed, stats.dropped), (2, 0));
        assert!(stats.frames.iter().all(|r| r.objects == 1));
        assert!(
            back_threads
                .lock()
                .unwrap()
                .iter()
                .all(|&t| t != front_thread)
        );
    }

    #[test]
    fn drop_oldest_bounds_the_queue_when_the_back_stage_is_slow() {
        let backs = AtomicU64::new(0);
        let stats = run_staged(
            frames(12),
            |_: &Cloud| Ok::<_, String>(()),
            |_: &Cloud, ()| {
                backs.fetch_add(1, Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(30));
                Ok(Labelling::default())
            },
            &mut outputs(),
            Handoff::DropOldest,
            None,
            || false,
        );
        let n = stats.frames.len() as u64;
        assert_eq!(n, backs.load(Ordering::Relaxed));
        assert_eq!(n + stats.dropped + stats.failed, 12, "{stats:?}");
        assert!(
            stats.dropped > 0,
            "a fast source outruns a 30 ms back stage"
        );
        let idx: Vec<u64> = stats.frames.iter().map(|r| r.index).collect();
        assert!(idx.windows(2).all(|w| w[0] < w[1]), "order kept: {idx:?}");
        assert_eq!(
            *idx.last().unwrap(),
            11,
            "the newest frame is never dropped"
        );
    }

    #[test]
    fn inline_runs_both_stages_on_the_calling_thread() {
        let me = std::thread::current().id();
        let stats = run_staged(
            frames(6),
            |_: &Cloud| Ok::<_, String>(std::thread::current().id()),
            |_: &Cloud, front| {
                assert_eq!((front, std::thread::current().id()), (me, me));
                Ok(Labelling::default())
            },
            &mut outputs(),
            Handoff::Inline,
            None,
            || false,
        );
        assert_eq!((stats.frames.len(), stats.failed, stats.dropped), (5, 1, 0));
    }

    #[test]
    fn max_frames_stops_the_run() {
        let stats = run_staged(
            frames(100),
            |_: &Cloud| Ok::<_, String>(()),
            |_: &Cloud, ()| Ok(Labelling::default()),
            &mut outputs(),
            Handoff::Block,
            Some(4),
            || false,
        );
        assert_eq!(stats.frames.len(), 4);
    }

    #[test]
    fn summary_percentiles() {
        let s = Summary::of((1..=20).map(Duration::from_millis));
        assert_eq!((s.p50_ms, s.p95_ms, s.max_ms), (10.0, 19.0, 20.0));
        assert!((s.mean_ms - 10.5).abs() < 1e-9);
        assert_eq!(Summary::of([]), Summary::default());
    }
}
