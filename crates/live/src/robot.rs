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

impl RobotAnswer {
    /// `answer` to instruction `instruction`, as the robot sends it.
    pub fn new(instruction: u64, answer: &Answer) -> Self {
        let (word, note) = match answer {
            Answer::Done => ("done", ""),
            Answer::DoneFallen(n) => ("done_fallen", n.as_str()),
            Answer::CouldNot(n) => ("could_not", n.as_str()),
            Answer::NotWhatISee(n) => ("not_what_i_see", n.as_str()),
        };
        RobotAnswer {
            instruction,
            answer: word.into(),
            note: note.into(),
        }
    }

    /// The answer it sends; why not, for a word that is none of the four.
    pub fn answer(&self) -> Result<Answer, String> {
        let note = self.note.clone();
        match self.answer.as_str() {
            "done" => Ok(Answer::Done),
            "done_fallen" => Ok(Answer::DoneFallen(note)),
            "could_not" => Ok(Answer::CouldNot(note)),
            "not_what_i_see" => Ok(Answer::NotWhatISee(note)),
            other => Err(format!(
                "answer {other:?} to instruction {}: expected done, done_fallen, could_not or not_what_i_see",
                self.instruction
            )),
        }
    }
}

/// An instruction as the robot reads it: the parts of the payload a robot acts on
/// (docs/live.md has all of it).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct RobotInstruction {
    /// Its id, which the answer names.
    pub id: u64,
    /// What to do.
    pub action: gpsort_sort::live::Action,
    /// The instruction in words.
    #[serde(default)]
    pub text: String,
    /// The object's centroid, in `frame_id`'s frame.
    pub centroid: gpsort_cloud::Point,
    /// The axis-aligned box of its points, `[min, max]`, in the same frame.
    #[serde(default)]
    pub bbox: Option<[gpsort_cloud::Point; 2]>,
    /// The frame of the coordinates (the input's).
    pub frame_id: String,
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
        payload(instruction, self.frame.lock().expect("frame lock").clone())
    }
}

/// The JSON payload of `instruction`, its coordinates moved from gpsort's camera frame into
/// the input's (`frame`: its id and the move from it into the camera frame; `None`: the
/// camera frame itself, named "camera").
pub fn payload(
    instruction: &Instruction,
    frame: Option<(String, Rigid)>,
) -> Result<String, BoxError> {
    let (frame_id, back) = match frame {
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
                Ok(a) if a.instruction == instruction.id => match a.answer() {
                    Ok(answer) => break Some(answer),
                    Err(why) => tracing::warn!("{ANSWER_TOPIC}: {why}"),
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

#[cfg(test)]
mod tests {
    use super::*;
    use gpsort_sort::live::Action;

    #[test]
    fn every_answer_goes_over_the_wire_and_back_and_an_unknown_word_is_refused() {
        for a in [
            Answer::Done,
            Answer::DoneFallen("tilted".into()),
            Answer::CouldNot("missed".into()),
            Answer::NotWhatISee("nothing there".into()),
        ] {
            let wire = serde_json::to_string(&RobotAnswer::new(7, &a)).unwrap();
            let back: RobotAnswer = serde_json::from_str(&wire).unwrap();
            assert_eq!((back.instruction, back.answer()), (7, Ok(a)));
        }
        let odd: RobotAnswer =
            serde_json::from_str(r#"{"instruction": 3, "answer": "maybe"}"#).unwrap();
        assert!(odd.answer().unwrap_err().contains("\"maybe\""));
    }

    #[test]
    fn a_robot_reads_the_payload_in_the_inputs_frame() {
        let instruction = Instruction {
            id: 4,
            step: 1,
            action: Action::Bin {
                bin: "bin 2".into(),
            },
            text: "put the mug (0.97) in bin 2".into(),
            track: 1,
            label: Some("mug".into()),
            best: ("mug".into(), 0.97),
            novelty: Some(0.8),
            centroid: [0.1, -0.05, 0.9],
            bbox: Some([[0.05, -0.1, 0.85], [0.15, 0.0, 0.95]]),
            points: 300,
            pixels: vec![1, 2, 3],
            reason: "confident".into(),
        };
        // A −z (OpenGL) camera: gpsort's camera frame is the input's turned about x.
        let to_camera = Rigid::HALF_TURN_X;
        let text = payload(&instruction, Some(("gl_cam".into(), to_camera))).unwrap();
        let read: RobotInstruction = serde_json::from_str(&text).unwrap();
        assert_eq!((read.id, read.frame_id.as_str()), (4, "gl_cam"));
        assert_eq!(read.action, instruction.action);
        let want = to_camera.inverse().apply(instruction.centroid);
        for k in 0..3 {
            assert!((read.centroid[k] - want[k]).abs() < 1e-6);
        }
        let [lo, hi] = read.bbox.unwrap();
        assert!((0..3).all(|k| lo[k] <= want[k] && want[k] <= hi[k]));
        // In the camera frame itself, nothing moves.
        let plain: RobotInstruction =
            serde_json::from_str(&payload(&instruction, None).unwrap()).unwrap();
        assert_eq!(
            (plain.centroid, plain.frame_id.as_str()),
            (instruction.centroid, "camera")
        );
    }
}
