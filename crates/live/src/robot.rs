//! A robot as the hand, over ROS 2: each instruction goes out as a JSON payload on a
//! `std_msgs/String` topic (`/gpsort/instruction`), and the robot answers on another
//! (`/gpsort/answer`). The open instruction is sent again every few seconds until answered, so
//! an instruction published before the robot's subscription was discovered (or lost) is not
//! waited for in vain; the robot answers a repeated instruction id from its own record.
//! docs/live.md documents the payloads.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use gpsort_cloud::frame::Rigid;
use gpsort_ros::ros2::Ros2Node;
use gpsort_ros::ros2::text::{STRING, TextSubscription, encode_string};
use gpsort_sort::live::{Answer, Instruction, Operator, Status};
use gpsort_sort::perception::BoxError;
use serde::{Deserialize, Serialize};

use crate::page::Page;

/// Topic the instructions go out on.
pub const INSTRUCTION_TOPIC: &str = "/gpsort/instruction";
/// Topic the answers come back on.
pub const ANSWER_TOPIC: &str = "/gpsort/answer";
/// How often an unanswered instruction is sent again.
const RESEND: Duration = Duration::from_secs(2);

/// The frame of the latest input, so that coordinates go out in it: its `frame_id` and the
/// move from it into gpsort's camera frame.
pub type InputFrame = Arc<Mutex<Option<(String, Rigid)>>>;

/// An answer as the robot sends it.
#[derive(Deserialize, Serialize)]
pub struct RobotAnswer {
    /// The instruction's `id`.
    pub instruction: u64,
    /// `done`, `done_fallen` (moved, but it landed tilted or lying), `could_not` or
    /// `not_what_i_see`.
    pub answer: String,
    /// Why, for the log.
    #[serde(default)]
    pub note: String,
}

/// The robot, reached through a ROS 2 node; the page follows along.
pub struct Ros2Robot<'n> {
    node: &'n Ros2Node,
    answers: TextSubscription,
    frame: InputFrame,
    page: Arc<Page>,
    stop: Option<&'static std::sync::atomic::AtomicBool>,
}

impl<'n> Ros2Robot<'n> {
    /// Advertise the instruction topic and subscribe to the answers.
    pub fn new(
        node: &'n Ros2Node,
        frame: InputFrame,
        page: Arc<Page>,
        stop: Option<&'static std::sync::atomic::AtomicBool>,
    ) -> Result<Self, crate::Error> {
        let ros2 = |e: &dyn std::fmt::Display| crate::Error::Ros2(e.to_string());
        node.advertise(INSTRUCTION_TOPIC, STRING)
            .map_err(|e| ros2(&e))?;
        let answers = node.subscribe_text(ANSWER_TOPIC).map_err(|e| ros2(&e))?;
        Ok(Ros2Robot {
            node,
            answers,
            frame,
            page,
            stop,
        })
    }

    fn payload(&self, instruction: &Instruction) -> Result<String, BoxError> {
        let (frame_id, back) = match self.frame.lock().expect("frame lock").clone() {
            Some((id, to_camera)) => (id, to_camera.inverse()),
            None => ("camera".to_string(), Rigid::IDENTITY),
        };
        let bbox = instruction.bbox.map(|[lo, hi]| {
            // The box's corners moved back, boxed again (a rotation turns an axis-aligned box).
            let corners = (0..8).map(|k| {
                back.apply([
                    if k & 1 == 0 { lo[0] } else { hi[0] },
                    if k & 2 == 0 { lo[1] } else { hi[1] },
                    if k & 4 == 0 { lo[2] } else { hi[2] },
                ])
            });
            corners.fold([[f32::INFINITY; 3], [f32::NEG_INFINITY; 3]], |[a, b], p| {
                [
                    [a[0].min(p[0]), a[1].min(p[1]), a[2].min(p[2])],
                    [b[0].max(p[0]), b[1].max(p[1]), b[2].max(p[2])],
                ]
            })
        });
        // gpsort's instruction, with its coordinates in the input's frame, named.
        let mut payload = serde_json::to_value(instruction)?;
        payload["frame_id"] = frame_id.into();
        payload["centroid"] = serde_json::to_value(back.apply(instruction.centroid))?;
        payload["bbox"] = serde_json::to_value(bbox)?;
        Ok(payload.to_string())
    }
}

impl Operator for Ros2Robot<'_> {
    fn status(&mut self, _: &Status) {}

    fn instruct(
        &mut self,
        instruction: &Instruction,
        timeout: Option<Duration>,
    ) -> Result<Option<Answer>, BoxError> {
        self.page.show_instruction(instruction);
        let payload = encode_string(&self.payload(instruction)?);
        let started = Instant::now();
        let mut sent: Option<Instant> = None;
        let answer = loop {
            if sent.is_none_or(|t| t.elapsed() >= RESEND) {
                self.node.publish(INSTRUCTION_TOPIC, payload.clone());
                sent = Some(Instant::now());
            }
            let stopped = self
                .stop
                .is_some_and(|f| f.load(std::sync::atomic::Ordering::Relaxed));
            if stopped || timeout.is_some_and(|t| started.elapsed() >= t) {
                break None;
            }
            let Some(message) = self.answers.next(Duration::from_millis(200)) else {
                continue;
            };
            let parsed = message
                .map_err(|e| e.to_string())
                .and_then(|t| serde_json::from_str::<RobotAnswer>(&t).map_err(|e| e.to_string()));
            match parsed {
                Ok(a) if a.instruction == instruction.id => match a.answer.as_str() {
                    "done" => break Some(Answer::Done),
                    "done_fallen" => break Some(Answer::DoneFallen(a.note)),
                    "could_not" => break Some(Answer::CouldNot(a.note)),
                    "not_what_i_see" => break Some(Answer::NotWhatISee(a.note)),
                    other => tracing::warn!(
                        "{ANSWER_TOPIC}: answer {other:?} to instruction {}: expected done, done_fallen, could_not or not_what_i_see",
                        a.instruction
                    ),
                },
                Ok(a) => tracing::debug!(
                    "{ANSWER_TOPIC}: an answer to instruction {} while {} is open",
                    a.instruction,
                    instruction.id
                ),
                Err(e) => tracing::warn!("{ANSWER_TOPIC}: not an answer: {e}"),
            }
        };
        self.page.record_answer(instruction, answer.as_ref());
        Ok(answer)
    }
}
