//! A real table as the loop's [`Table`]: frames come from a camera, and a hand — a person
//! following instructions on a page, or a robot — carries out the actions and says how they
//! went.
//!
//! The loop cannot count a real table's objects or know their classes: what is there is what
//! the camera sees, so its episodes are logged, not scored ([`Table::objects_on_table`] is
//! `None`). A moved object's new spot is not known either ("somewhere clear"): the tracker
//! finds it as the clearest new segment.
//!
//! Faults have defined reactions, each logged and shown to the operator: no frame for a while
//! (wait, then give up with an error naming the camera), a frame that cannot be used (no
//! table in it: wait for the next), a frame taken while things still move (wait until two
//! frames agree, or no new one comes), no answer to an instruction (the action counts as
//! failed and the loop looks again), "could not" and "that is not what I see" (the loop looks
//! again and re-plans; a disputed bin is not asked for again).

use std::time::{Duration, Instant};

use gpsort_cloud::{Cloud, Point};
use serde::{Deserialize, Serialize};

use crate::Belief;
use crate::episode::{Episode, Outcome};
use crate::goal::{Goal, UnknownRule};
use crate::perception::{BoxError, Detection};
use crate::table::{Bin, ObjectKey, Reply, Request, Table};

/// Where frames come from: a live topic, a recording, a folder frames arrive in.
pub trait Camera {
    /// The next frame, waiting at most `wait`; `Ok(None)` if none came.
    fn next_frame(&mut self, wait: Duration) -> Result<Option<Cloud>, BoxError>;

    /// What the camera is, for messages ("folder frames/", "ROS 2 topic /points").
    fn name(&self) -> String;
}

/// A camera chosen at run time (a folder or a topic) is a camera.
impl<C: Camera + ?Sized> Camera for Box<C> {
    fn next_frame(&mut self, wait: Duration) -> Result<Option<Cloud>, BoxError> {
        (**self).next_frame(wait)
    }

    fn name(&self) -> String {
        (**self).name()
    }
}

/// What the hand is asked to do.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Action {
    /// Put the object into this bin.
    Bin {
        /// The bin's name, from the goal.
        bin: String,
    },
    /// The object is like none of the trained classes: say what it is by putting it where it
    /// belongs.
    Ask,
    /// Move the object somewhere clear, turned, so that it can be looked at again.
    Move,
    /// Put a new object alone on the table (teaching a category).
    Place,
    /// Turn the object on the spot about its vertical axis by about this many degrees
    /// (teaching a category: the paper's training views, one every 20°).
    Turn {
        /// Degrees.
        degrees: f64,
    },
}

/// One instruction, with everything a person or a robot needs to carry it out.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Instruction {
    /// Unique within a run; a reply names it.
    pub id: u64,
    /// The step of the episode.
    pub step: usize,
    /// The action.
    pub action: Action,
    /// The instruction in words ("put the mug (0.97) in bin 2").
    pub text: String,
    /// The track the object is followed by (its number in the pictures).
    pub track: usize,
    /// The class the object is called (`None`: unknown, or no evidence).
    pub label: Option<String>,
    /// The most probable class and its probability, all views fused.
    pub best: (String, f64),
    /// How unlike the training views the object is (above 1: unknown).
    pub novelty: Option<f64>,
    /// Centroid of the object's points, in the camera frame (metres).
    pub centroid: Point,
    /// The axis-aligned box of the object's points, `[min, max]`, in the camera frame
    /// (metres): with the centroid, what a grasp planner needs to find it.
    pub bbox: Option<[Point; 2]>,
    /// How many points of the latest frame the object has.
    pub points: usize,
    /// The object's points in the latest frame (indices into it; not in the JSON, which
    /// carries `points` and `centroid`).
    #[serde(skip)]
    pub pixels: Vec<u32>,
    /// Why the policy chose this.
    pub reason: String,
}

/// The hand's answer to an instruction.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "answer", content = "note", rename_all = "snake_case")]
pub enum Answer {
    /// Done as asked.
    Done,
    /// Moved as asked, but the object came to rest tilted or on its side (a robot can tell
    /// from its grasp; `note` says how): its next view is not one of it standing clear.
    DoneFallen(String),
    /// Tried and could not.
    CouldNot(String),
    /// The object is not what the instruction says ("that is not what I see").
    NotWhatISee(String),
}

/// What the operator is told while no instruction is open.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "state", content = "message", rename_all = "snake_case")]
pub enum Status {
    /// Waiting for a settled frame.
    Looking(String),
    /// A fault the operator may act on (the camera stopped, no table in view).
    Problem(String),
}

/// The person or robot that carries out instructions.
pub trait Operator {
    /// Show a status (nothing to do right now).
    fn status(&mut self, status: &Status);

    /// Give an instruction and wait for the answer, at most `timeout` (`Ok(None)`: no
    /// answer in time).
    fn instruct(
        &mut self,
        instruction: &Instruction,
        timeout: Option<Duration>,
    ) -> Result<Option<Answer>, BoxError>;
}

/// Timing and tolerances of a real table.
#[derive(Clone, Debug)]
pub struct LiveConfig {
    /// A frame is settled when the next one agrees with it — no more than `settle_share` of
    /// the pixels valid in either finds no pixel of the other frame within one pixel of it
    /// whose depth is within `settle_depth` metres (scaled by z² beyond 1 m, as a depth
    /// camera's noise grows) — or when no new frame comes for `quiet`.
    pub settle_depth: f32,
    /// See `settle_depth`.
    pub settle_share: f64,
    /// See `settle_depth`.
    pub quiet: Duration,
    /// No frame for this long: tell the operator the camera seems to have stopped.
    pub camera_warn: Duration,
    /// No usable frame for this long: give up.
    pub camera_give_up: Duration,
    /// No answer to an instruction for this long: the action counts as failed (`None`: wait
    /// for ever, as for a person who may step away).
    pub answer_timeout: Option<Duration>,
    /// Set (by a Ctrl-C handler, say) to end the run: waits for a frame end with an error,
    /// so that the caller can still write what was done.
    pub stop: Option<&'static std::sync::atomic::AtomicBool>,
}

impl LiveConfig {
    /// Whether the run was asked to stop.
    pub fn stopped(&self) -> bool {
        self.stop
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    }
}

impl Default for LiveConfig {
    fn default() -> Self {
        LiveConfig {
            settle_depth: 0.01,
            settle_share: 0.01,
            quiet: Duration::from_millis(700),
            camera_warn: Duration::from_secs(5),
            camera_give_up: Duration::from_secs(120),
            answer_timeout: None,
            stop: None,
        }
    }
}

/// Why a frame cannot be used, as a screen says (e.g. "no table plane found").
pub type Screen = Box<dyn FnMut(&Cloud) -> Result<(), String>>;

/// One thing the hand did, for the summary.
#[derive(Clone, Debug, Serialize)]
pub struct Done {
    /// The instruction.
    pub instruction: Instruction,
    /// The answer (`None`: none in time).
    pub answer: Option<Answer>,
    /// Seconds from the instruction to the answer.
    pub seconds: f64,
    /// Seconds from the settled frame being handed on to this instruction being given
    /// (perception and decision: what the operator waits for after the camera settles).
    pub latency: f64,
    /// Seconds the observation before this instruction waited for a settled, usable frame.
    pub settle: f64,
}

/// A real table seen by `camera`, acted on by `operator`, sorted towards `goal`.
pub struct LiveTable<C, O> {
    camera: C,
    operator: O,
    goal: Goal,
    config: LiveConfig,
    screen: Screen,
    /// Centroids of the latest observation's detections that were given keys.
    keys: Vec<Point>,
    key_base: u32,
    next_id: u64,
    observed_at: Instant,
    settle: f64,
    last_frame: Option<Cloud>,
    /// Every instruction and its answer, in order.
    pub done: Vec<Done>,
    /// Faults met (camera silences, unusable frames), for the summary.
    pub faults: Vec<String>,
}

impl<C: Camera, O: Operator> LiveTable<C, O> {
    /// A table; `screen` refuses frames perception cannot use (checked before every
    /// observation is handed on).
    pub fn new(camera: C, operator: O, goal: Goal, config: LiveConfig, screen: Screen) -> Self {
        LiveTable {
            camera,
            operator,
            goal,
            config,
            screen,
            keys: Vec::new(),
            key_base: 0,
            next_id: 0,
            observed_at: Instant::now(),
            settle: 0.0,
            last_frame: None,
            done: Vec::new(),
            faults: Vec::new(),
        }
    }

    /// The operator, for the caller's last words to it.
    pub fn operator_mut(&mut self) -> &mut O {
        &mut self.operator
    }

    /// The goal.
    pub fn goal(&self) -> &Goal {
        &self.goal
    }

    fn fault(&mut self, message: String) {
        tracing::warn!("{message}");
        self.operator.status(&Status::Problem(message.clone()));
        self.faults.push(message);
    }

    /// The next frame, waiting through silences until `camera_give_up`.
    fn wait_for_frame(&mut self, since: Instant) -> Result<Cloud, BoxError> {
        let mut warned = false;
        loop {
            if self.config.stopped() {
                return Err("stopped while waiting for a frame".into());
            }
            if let Some(f) = self.camera.next_frame(Duration::from_millis(250))? {
                return Ok(f);
            }
            let waited = since.elapsed();
            if waited >= self.config.camera_give_up {
                return Err(format!(
                    "{} sent no usable frame for {:.0} s: giving up",
                    self.camera.name(),
                    waited.as_secs_f64()
                )
                .into());
            }
            if !warned && waited >= self.config.camera_warn {
                warned = true;
                self.fault(format!(
                    "no frame from {} for {:.0} s: is the camera running? waiting",
                    self.camera.name(),
                    waited.as_secs_f64()
                ));
            }
        }
    }

    /// A frame after which the scene stopped changing.
    fn settled_frame(&mut self, since: Instant) -> Result<Cloud, BoxError> {
        let mut candidate = self.wait_for_frame(since)?;
        loop {
            match self.camera.next_frame(self.config.quiet)? {
                None => return Ok(candidate),
                Some(next) => {
                    let same = agree(&candidate, &next, &self.config);
                    candidate = next;
                    if same {
                        return Ok(candidate);
                    }
                }
            }
        }
    }

    /// Give the instruction for `action` (a bin for `class`, when it is a class's) and take
    /// the answer as the reply.
    fn ask(
        &mut self,
        request: &Request,
        action: Action,
        class: Option<usize>,
    ) -> Result<Reply, BoxError> {
        let instruction = self.instruction(request, action, class);
        tracing::info!("instruction {}: {}", instruction.id, instruction.text);
        let started = Instant::now();
        let latency = self.observed_at.elapsed().as_secs_f64();
        let answer = self
            .operator
            .instruct(&instruction, self.config.answer_timeout)?;
        let reply = match &answer {
            Some(Answer::Done) => Reply::Done { at: None },
            Some(Answer::DoneFallen(_)) => Reply::Fallen { at: None },
            Some(Answer::CouldNot(why)) => Reply::Failed(or(why, "the operator could not")),
            Some(Answer::NotWhatISee(why)) => {
                Reply::Disputed(or(why, "the operator says that is not what they see"))
            }
            None if self.config.stopped() => {
                self.done.push(Done {
                    instruction,
                    answer: None,
                    seconds: started.elapsed().as_secs_f64(),
                    latency,
                    settle: self.settle,
                });
                return Err("stopped before the instruction was answered".into());
            }
            None => {
                let message = format!(
                    "no answer to instruction {} within {:.0} s: counted as failed, looking again",
                    instruction.id,
                    started.elapsed().as_secs_f64()
                );
                self.fault(message.clone());
                Reply::Failed(message)
            }
        };
        self.done.push(Done {
            instruction,
            answer,
            seconds: started.elapsed().as_secs_f64(),
            latency,
            settle: self.settle,
        });
        Ok(reply)
    }

    fn instruction(
        &mut self,
        request: &Request,
        action: Action,
        class: Option<usize>,
    ) -> Instruction {
        self.next_id += 1;
        let classes = self.goal.classes();
        let belief: &Belief = request.belief;
        let (best, p) = belief.best();
        let best_name = classes.get(best).cloned().unwrap_or_default();
        // A pick names the class its bin is for (the policy's choice, which may rest on other
        // views than the best of this belief); anything else names what the object looks like.
        let label = match &action {
            Action::Bin { .. } => class.and_then(|c| classes.get(c).cloned()),
            _ => belief.called().and_then(|c| classes.get(c).cloned()),
        };
        let text = match &action {
            Action::Bin { bin } => match (&label, class) {
                (Some(name), Some(c)) => format!(
                    "put the {name} ({:.2}) in {bin}",
                    belief.proba.get(c).copied().unwrap_or(f64::NAN)
                ),
                _ => format!("put the unknown object (#{}) in {bin}", request.track),
            },
            Action::Ask if belief.is_unknown() => format!(
                "what is object #{}? It is like none of the trained classes{}: put it where it \
                 belongs",
                request.track,
                belief
                    .novelty
                    .map(|n| format!(" (novelty {n:.2})"))
                    .unwrap_or_default()
            ),
            Action::Ask => format!(
                "what is object #{}? It looked like a {best_name} ({p:.2}), but not to you: put it \
                 where it belongs",
                request.track
            ),
            Action::Move if belief.views == 0 => format!(
                "move object #{} somewhere clear, turned: too little of it is in view to say what \
                 it is",
                request.track
            ),
            Action::Move => format!(
                "move the unsure object #{} ({best_name}? {p:.2}) somewhere clear, turned",
                request.track
            ),
            // The sorting loop never asks these (teaching does, with its own words).
            Action::Place | Action::Turn { .. } => request.reason.to_string(),
        };
        Instruction {
            id: self.next_id,
            step: request.step,
            action,
            text,
            track: request.track,
            label,
            best: (best_name, p),
            novelty: belief.novelty,
            centroid: request.detection.centroid,
            bbox: self
                .last_frame
                .as_ref()
                .and_then(|f| bounding_box(f, &request.detection.pixels)),
            points: request.detection.pixels.len(),
            pixels: request.detection.pixels.clone(),
            reason: request.reason.to_string(),
        }
    }
}

fn or(s: &str, default: &str) -> String {
    if s.trim().is_empty() {
        default.to_string()
    } else {
        s.to_string()
    }
}

impl<C: Camera, O: Operator> Table for LiveTable<C, O> {
    fn observe(&mut self) -> Result<Cloud, BoxError> {
        self.operator.status(&Status::Looking(format!(
            "waiting for a settled frame from {}",
            self.camera.name()
        )));
        let since = Instant::now();
        loop {
            let frame = self.settled_frame(since)?;
            match (self.screen)(&frame) {
                Ok(()) => {
                    self.key_base += self.keys.len() as u32;
                    self.keys.clear();
                    self.observed_at = Instant::now();
                    self.settle = since.elapsed().as_secs_f64();
                    self.last_frame = Some(frame.clone());
                    return Ok(frame);
                }
                Err(why) => {
                    self.fault(format!(
                        "cannot use this frame ({why}): waiting for the next one"
                    ));
                    if since.elapsed() >= self.config.camera_give_up {
                        return Err(format!(
                            "{} sent no usable frame for {:.0} s (last: {why})",
                            self.camera.name(),
                            since.elapsed().as_secs_f64()
                        )
                        .into());
                    }
                }
            }
        }
    }

    /// Every detection is an object: a person or a robot at the table resolves what it is.
    fn resolve(&self, detection: &Detection) -> Option<ObjectKey> {
        let at = self
            .keys
            .iter()
            .position(|k| *k == detection.centroid)
            .unwrap_or(self.keys.len());
        Some(self.key_base + at as u32)
    }

    fn pick(&mut self, _: ObjectKey, bin: Bin, request: &Request) -> Result<Reply, BoxError> {
        self.remember(request.detection.centroid);
        let (action, class) = match bin {
            Bin::Class(c) => (
                Action::Bin {
                    bin: self.goal.bin_of(c).to_string(),
                },
                Some(c),
            ),
            Bin::Unknown => match self.goal.unknown().clone() {
                UnknownRule::Leave => return Ok(Reply::Left),
                UnknownRule::Ask => (Action::Ask, None),
                UnknownRule::Bin(bin) => (Action::Bin { bin }, None),
            },
        };
        self.ask(request, action, class)
    }

    fn move_to_clear_spot(
        &mut self,
        _: ObjectKey,
        _: u64,
        request: &Request,
    ) -> Result<Reply, BoxError> {
        self.remember(request.detection.centroid);
        self.ask(request, Action::Move, None)
    }

    fn objects_on_table(&self) -> Option<Vec<ObjectKey>> {
        None
    }

    fn truth(&self, _: ObjectKey) -> Option<usize> {
        None
    }
}

impl<C, O> LiveTable<C, O> {
    fn remember(&mut self, centroid: Point) {
        if !self.keys.contains(&centroid) {
            self.keys.push(centroid);
        }
    }
}

/// What a live run did, for its `summary.json` and the operator page's last screen.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// The goal, in its text form.
    pub goal: String,
    /// For a person: one line of counts, then one line per object binned.
    pub text: String,
    /// Every instruction and its answer, in order.
    pub instructions: Vec<Done>,
    /// The episode's outcome, when the loop ran to its end.
    pub outcome: Option<Outcome>,
    /// Faults met: the table's (camera silences, unusable frames) and the loop's notes.
    pub faults: Vec<String>,
    /// Seconds from a settled frame to its instruction (`None` before the first).
    pub latency_seconds: Option<LatencySummary>,
}

/// The median and worst of a run's latencies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LatencySummary {
    /// The median (the upper one of an even count).
    pub median: f64,
    /// The longest.
    pub max: f64,
}

impl<C, O> LiveTable<C, O> {
    /// What went where, how sure, how many actions: `episode` is the finished run, or `None`
    /// when the loop stopped on a fault (what was done before it is still summarised).
    pub fn summary(&self, episode: Option<&Episode>) -> Summary {
        let binned: Vec<&Done> = self
            .done
            .iter()
            .filter(|d| d.answer == Some(Answer::Done))
            .filter(|d| !matches!(d.instruction.action, Action::Move))
            .collect();
        let head = match episode {
            Some(e) => episode_line(e, binned.len()),
            None => format!("stopped after {} instructions", self.done.len()),
        };
        let mut latencies: Vec<f64> = self.done.iter().map(|d| d.latency).collect();
        latencies.sort_by(f64::total_cmp);
        Summary {
            goal: self.goal.to_string(),
            text: std::iter::once(head)
                .chain(binned.iter().map(|d| format!("  {}", d.instruction.text)))
                .collect::<Vec<_>>()
                .join("\n"),
            instructions: self.done.clone(),
            outcome: episode.map(|e| e.outcome.clone()),
            faults: self
                .faults
                .iter()
                .cloned()
                .chain(
                    episode
                        .into_iter()
                        .flat_map(|e| e.steps.iter().flat_map(|s| s.notes.clone())),
                )
                .collect(),
            latency_seconds: latencies.last().map(|&max| LatencySummary {
                median: latencies[latencies.len() / 2],
                max,
            }),
        }
    }
}

/// The summary's first line for a finished episode with `binned` objects put in bins.
fn episode_line(e: &Episode, binned: usize) -> String {
    let o = &e.outcome;
    // Objects the last observation saw, less the one the last (unobserved) step removed.
    let still = e
        .steps
        .iter()
        .rev()
        .find_map(|s| s.observation.as_ref())
        .map_or(0, |obs| obs.len())
        .saturating_sub(usize::from(
            e.steps.last().is_some_and(|s| s.observation.is_none()),
        ));
    format!(
        "sorted {binned} objects ({} seen at first): {} picks, {} moves, {} failed, {} disputed, {} observations{}",
        o.objects,
        o.picks,
        o.moves,
        o.failed,
        o.disputed,
        o.observations,
        match e.steps.last().map(|s| s.result.as_str()) {
            Some("table clear") => "; the table is clear".to_string(),
            _ => format!("; about {still} object(s) may be left on the table"),
        }
    )
}

/// Whether two frames show the same still scene (see [`LiveConfig::settle_depth`]). Frames of
/// different shapes never agree; unorganized clouds agree when their valid counts and
/// centroids do.
fn agree(a: &Cloud, b: &Cloud, config: &LiveConfig) -> bool {
    if a.len() != b.len() || a.width() != b.width() {
        return false;
    }
    if !a.is_organized() {
        let (ca, cb) = (centroid(a), centroid(b));
        let (na, nb) = (a.valid_count() as f64, b.valid_count() as f64);
        return (na - nb).abs() <= config.settle_share * na.max(nb)
            && ca
                .iter()
                .zip(&cb)
                .all(|(x, y)| (x - y).abs() <= config.settle_depth);
    }
    let either = (0..a.len())
        .filter(|&i| a.point(i).is_some() || b.point(i).is_some())
        .count();
    let changed = unmatched(a, b, config.settle_depth) + unmatched(b, a, config.settle_depth);
    changed as f64 <= config.settle_share * either.max(1) as f64
}

/// Valid pixels of `a` with no valid pixel of `b` within one pixel whose depth is within
/// `tolerance` (× z² beyond 1 m). A depth camera's frames of a still scene differ pixel by
/// pixel — noise, quantisation, returns flickering at edges and at grazing angles: two frames
/// of a still simulated Kinect table differ in 1.5% of their pixels by more than 1 cm or in
/// validity, so a plain per-pixel count never let a streaming camera settle — but nearly
/// every pixel finds its depth among its neighbours in the other frame (0.03% do not), while
/// a hand, or an object taken away, leaves whole regions unmatched (1.8–7.6% of the pixels
/// for one object of four).
fn unmatched(a: &Cloud, b: &Cloud, tolerance: f32) -> usize {
    let (w, h) = (a.width(), a.height());
    let mut n = 0;
    for y in 0..h {
        for x in 0..w {
            let Some(p) = a.point(y * w + x) else {
                continue;
            };
            let tol = tolerance * (p[2] * p[2]).max(1.0);
            let rows = y.saturating_sub(1)..=(y + 1).min(h - 1);
            let found = rows.into_iter().any(|yy| {
                (x.saturating_sub(1)..=(x + 1).min(w - 1)).any(|xx| {
                    b.point(yy * w + xx)
                        .is_some_and(|q| (q[2] - p[2]).abs() <= tol)
                })
            });
            if !found {
                n += 1;
            }
        }
    }
    n
}

fn bounding_box(c: &Cloud, pixels: &[u32]) -> Option<[Point; 2]> {
    let mut points = pixels.iter().filter_map(|&i| c.point(i as usize));
    let first = points.next()?;
    Some(points.fold([first, first], |[lo, hi], p| {
        [
            [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
            [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
        ]
    }))
}

fn centroid(c: &Cloud) -> [f32; 3] {
    let mut s = [0.0f64; 3];
    let mut n = 0.0;
    for (_, p) in c.valid_points() {
        for k in 0..3 {
            s[k] += p[k] as f64;
        }
        n += 1.0;
    }
    s.map(|v| (v / f64::max(n, 1.0)) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::VecDeque;

    fn frame(z: f32, moving: usize) -> Cloud {
        let pts = (0..100)
            .map(|i| [i as f32 * 0.01, 0.0, if i < moving { z + 0.1 } else { z }])
            .collect();
        Cloud::organized(10, 10, pts)
    }

    /// Frames queued with a gap (`None`: no frame within that wait).
    struct Script(VecDeque<Option<Cloud>>);

    impl Camera for Script {
        fn next_frame(&mut self, _: Duration) -> Result<Option<Cloud>, BoxError> {
            Ok(self.0.pop_front().flatten())
        }
        fn name(&self) -> String {
            "script".into()
        }
    }

    /// Statuses shown, and the answers to give in turn (then none).
    struct Log(Vec<Status>, VecDeque<Answer>);

    impl Operator for Log {
        fn status(&mut self, s: &Status) {
            self.0.push(s.clone());
        }
        fn instruct(
            &mut self,
            _: &Instruction,
            _: Option<Duration>,
        ) -> Result<Option<Answer>, BoxError> {
            Ok(self.1.pop_front())
        }
    }

    fn table(frames: Vec<Option<Cloud>>, screen: Screen) -> LiveTable<Script, Log> {
        let classes: Vec<String> = vec!["a".into(), "b".into()];
        LiveTable::new(
            Script(frames.into()),
            Log(Vec::new(), VecDeque::new()),
            Goal::one_bin_per_class(&classes),
            LiveConfig {
                camera_warn: Duration::ZERO,
                camera_give_up: Duration::from_millis(50),
                ..LiveConfig::default()
            },
            screen,
        )
    }

    /// A 64 × 48 view of a table at 1.2 m with a 12 × 12-pixel box at 0.9 m (if `with_box`),
    /// as a depth camera sees it: 3 mm of noise and 2% of the returns missing, drawn from
    /// `seed`.
    fn noisy_view(seed: u64, with_box: bool) -> Cloud {
        let mut state = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut uniform = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let (w, h) = (64, 48);
        let mut pts = Vec::with_capacity(w * h);
        let mut missing = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let on_box = with_box && (20..32).contains(&x) && (18..30).contains(&y);
                let z = if on_box { 0.9 } else { 1.2 };
                // The sum of three uniforms: near-Gaussian, σ = 3 mm.
                let noise = (uniform() + uniform() + uniform() - 1.5) * 0.006;
                pts.push([x as f32 * 0.01, y as f32 * 0.01, z + noise]);
                if uniform() < 0.02 {
                    missing.push(y * w + x);
                }
            }
        }
        let mut c = Cloud::organized(w, h, pts);
        for i in missing {
            c.invalidate(i);
        }
        c
    }

    #[test]
    fn frames_of_a_still_noisy_scene_agree_and_an_object_taken_away_does_not() {
        let config = LiveConfig::default();
        let (a, b) = (noisy_view(1, true), noisy_view(2, true));
        // Pixel by pixel the two differ in more than `settle_share` of the pixels (the
        // missing returns alone are 2% in each)...
        let differ = (0..a.len())
            .filter(|&i| match (a.point(i), b.point(i)) {
                (Some(p), Some(q)) => (p[2] - q[2]).abs() > config.settle_depth,
                (None, None) => false,
                _ => true,
            })
            .count();
        assert!(
            differ as f64 > 2.0 * config.settle_share * a.len() as f64,
            "{differ}"
        );
        // ...but each pixel finds its depth next to it in the other frame: still.
        assert!(agree(&a, &b, &config));
        assert!(agree(&b, &a, &config));
        // The box taken away (144 pixels, 4.7% of the view): not the same scene.
        let gone = noisy_view(3, false);
        assert!(!agree(&a, &gone, &config));
        assert!(!agree(&gone, &a, &config));
    }

    #[test]
    fn a_frame_is_taken_once_the_scene_stops_moving() {
        // A hand in view (30 pixels change between frames), then two frames that agree.
        let frames = vec![
            Some(frame(1.0, 30)),
            Some(frame(1.0, 0)),
            Some(frame(1.0, 30)),
            Some(frame(1.2, 0)),
            Some(frame(1.2, 0)),
        ];
        let mut t = table(frames, Box::new(|_| Ok(())));
        let f = t.observe().unwrap();
        assert_eq!(f.point(0).unwrap()[2], 1.2);
        // A single new frame and then quiet is settled too.
        let mut t = table(vec![Some(frame(1.5, 0)), None], Box::new(|_| Ok(())));
        assert_eq!(t.observe().unwrap().point(0).unwrap()[2], 1.5);
    }

    #[test]
    fn unusable_frames_and_a_silent_camera_are_reported_not_hidden() {
        // The first settled frame has no table; the second is fine.
        let frames = vec![Some(frame(0.2, 0)), None, Some(frame(1.0, 0)), None];
        let mut t = table(
            frames,
            Box::new(|c| {
                if c.point(0).unwrap()[2] < 0.5 {
                    Err("no table plane found".into())
                } else {
                    Ok(())
                }
            }),
        );
        assert_eq!(t.observe().unwrap().point(0).unwrap()[2], 1.0);
        assert_eq!(t.faults.len(), 1);
        assert!(t.faults[0].contains("no table plane found"));
        // A camera that never sends anything: a warning, then an error naming it.
        let mut t = table(vec![], Box::new(|_| Ok(())));
        let e = t.observe().unwrap_err().to_string();
        assert!(e.contains("script sent no usable frame"), "{e}");
        assert!(t.faults.iter().any(|f| f.contains("is the camera running")));
        assert!(
            t.operator
                .0
                .iter()
                .any(|s| matches!(s, Status::Problem(m) if m.contains("camera")))
        );
    }

    #[test]
    fn instructions_name_the_goal_bin_and_an_unanswered_one_counts_as_failed() {
        let classes: Vec<String> = vec!["mug".into(), "bowl".into()];
        let goal = Goal::parse("mug -> bin 2; * -> bin 1; unknown -> leave", &classes).unwrap();
        let mut t = table(vec![], Box::new(|_| Ok(())));
        t.goal = goal;
        let det = Detection {
            pixels: vec![1, 2, 3],
            centroid: [0.1, 0.0, 1.0],
            belief: Belief::new(vec![0.97, 0.03], None),
            clearance: 0.1,
        };
        let belief = det.belief.clone();
        let request = Request {
            step: 4,
            track: 7,
            detection: &det,
            belief: &belief,
            reason: "confident",
        };
        let reply = t.pick(0, Bin::Class(0), &request).unwrap();
        assert!(matches!(reply, Reply::Failed(m) if m.contains("no answer")));
        assert_eq!(t.done[0].instruction.text, "put the mug (0.97) in bin 2");
        assert_eq!(t.done[0].instruction.pixels, vec![1, 2, 3]);
        assert_eq!(t.pick(0, Bin::Unknown, &request).unwrap(), Reply::Left);
        assert_eq!(t.done.len(), 1, "leaving an object asks nothing");
        // The bin's class is named, with its confidence, even when this belief's best is
        // another (the policy chose on other views).
        t.pick(0, Bin::Class(1), &request).unwrap();
        assert_eq!(t.done[1].instruction.text, "put the bowl (0.03) in bin 1");
        assert_eq!(t.done[1].instruction.label.as_deref(), Some("bowl"));
        t.move_to_clear_spot(0, 0, &request).unwrap();
        assert!(
            t.done[2]
                .instruction
                .text
                .starts_with("move the unsure object #7 (mug? 0.97)")
        );
    }

    #[test]
    fn the_summary_lists_what_was_binned_and_the_worst_wait() {
        let classes: Vec<String> = vec!["mug".into(), "bowl".into()];
        let mut t = table(vec![], Box::new(|_| Ok(())));
        t.goal = Goal::parse("mug -> bin 2; * -> bin 1; unknown -> leave", &classes).unwrap();
        t.operator.1 =
            VecDeque::from([Answer::Done, Answer::Done, Answer::CouldNot("stuck".into())]);
        let det = Detection {
            pixels: vec![4, 5],
            centroid: [0.0, 0.0, 1.0],
            belief: Belief::new(vec![0.9, 0.1], None),
            clearance: 0.1,
        };
        let belief = det.belief.clone();
        let request = Request {
            step: 0,
            track: 2,
            detection: &det,
            belief: &belief,
            reason: "confident",
        };
        t.pick(0, Bin::Class(0), &request).unwrap();
        t.move_to_clear_spot(0, 0, &request).unwrap();
        t.pick(0, Bin::Class(1), &request).unwrap();
        for (d, latency) in t.done.iter_mut().zip([0.3, 0.1, 0.2]) {
            d.latency = latency;
        }
        t.faults.push("the camera was silent".into());

        // Stopped on a fault: only what was done.
        let s = t.summary(None);
        assert_eq!(s.goal, t.goal.to_string());
        assert_eq!(
            s.text,
            "stopped after 3 instructions\n  put the mug (0.90) in bin 2"
        );
        assert_eq!(s.instructions.len(), 3);
        assert!(s.outcome.is_none());
        assert_eq!(s.faults, ["the camera was silent"]);
        assert_eq!(
            s.latency_seconds,
            Some(LatencySummary {
                median: 0.2,
                max: 0.3
            })
        );

        // A finished episode: its counts first, and its notes among the faults. A move that
        // was done is not a binned object; a pick that could not be done is not either.
        let episode = Episode {
            policy: "isolate".into(),
            seed: 1,
            outcome: Outcome {
                objects: 3,
                picks: 2,
                moves: 1,
                failed: 1,
                observations: 4,
                ..Outcome::default()
            },
            steps: vec![],
        };
        let s = t.summary(Some(&episode));
        let first = s.text.lines().next().unwrap();
        assert_eq!(
            first,
            "sorted 1 objects (3 seen at first): 2 picks, 1 moves, 1 failed, 0 disputed, 4 observations; about 0 object(s) may be left on the table"
        );
        assert_eq!(s.text.lines().count(), 2);
        assert_eq!(s.outcome.unwrap().picks, 2);
    }

    #[test]
    fn every_answer_becomes_the_reply_the_loop_acts_on() {
        let mut t = table(vec![], Box::new(|_| Ok(())));
        t.operator.1 = VecDeque::from([
            Answer::Done,
            Answer::DoneFallen("it landed on its side".into()),
            Answer::CouldNot(String::new()),
            Answer::NotWhatISee("a cup".into()),
        ]);
        let det = Detection {
            pixels: vec![1],
            centroid: [0.0, 0.0, 1.0],
            belief: Belief::new(vec![0.5, 0.5], None),
            clearance: 0.0,
        };
        let belief = det.belief.clone();
        let request = Request {
            step: 0,
            track: 1,
            detection: &det,
            belief: &belief,
            reason: "unsure",
        };
        let mut replies = Vec::new();
        for _ in 0..4 {
            replies.push(t.move_to_clear_spot(0, 0, &request).unwrap());
        }
        assert_eq!(replies[0], Reply::Done { at: None });
        assert_eq!(replies[1], Reply::Fallen { at: None });
        assert!(matches!(&replies[2], Reply::Failed(m) if m == "the operator could not"));
        assert!(matches!(&replies[3], Reply::Disputed(m) if m == "a cup"));
    }
}
