//! What the loop needs from the world it acts on: the simulated table, a person following
//! instructions, or a robot.

use gpsort_cloud::{Cloud, Point};
use serde::Serialize;

use crate::Belief;
use crate::perception::{BoxError, Detection};

/// Where a picked object goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Bin {
    /// The bin of one trained class.
    Class(usize),
    /// The bin for objects the system will not name.
    Unknown,
}

impl std::fmt::Display for Bin {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Bin::Class(c) => write!(f, "the bin of class {c}"),
            Bin::Unknown => write!(f, "the unknown bin"),
        }
    }
}

/// A physical object, as the table names it. Policies never see these: the loop uses them to
/// carry out actions and to score the episode.
pub type ObjectKey = u32;

/// What the loop asks the hand to do to one object, with what it knows about it: a person
/// needs the label and the confidence to follow an instruction, a robot the points and the
/// centroid.
#[derive(Clone, Copy, Debug)]
pub struct Request<'a> {
    /// The step of the episode this action is.
    pub step: usize,
    /// The track the object is followed by.
    pub track: usize,
    /// The object's latest detection (points of the latest observation, centroid).
    pub detection: &'a Detection,
    /// What the loop believes about the object: for a pick, the belief the policy's choice of
    /// bin rests on (`Decision::Bin::on`); for a move, all its views fused.
    pub belief: &'a Belief,
    /// Why the policy chose this action.
    pub reason: &'a str,
}

/// What became of an action.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Reply {
    /// Done. After a move, where the object's centroid now is if the hand knows (the simulator
    /// does; a person who put it "somewhere clear" does not).
    Done {
        /// The new centroid, in the observation frame.
        at: Option<Point>,
    },
    /// A move was done, but the object did not come to rest standing (tilted or lying, as a
    /// robot that checks its placement can tell): a view of it there is unlike the training
    /// views, which all stand upright, so the loop does not trust it as a placed view.
    Fallen {
        /// The new centroid, in the observation frame, if known.
        at: Option<Point>,
    },
    /// A move found no free space: the object is where it was.
    NoSpace,
    /// The hand tried and could not (a grasp that missed, an object out of reach): the object
    /// may still be on the table, so the loop looks again.
    Failed(String),
    /// The hand says the object is not what the loop says it is (an operator's "that is not
    /// what I see"): nothing was done.
    Disputed(String),
    /// The sorting goal leaves this object on the table (e.g. `unknown -> leave`): nothing was
    /// done and the loop should not ask again.
    Left,
}

/// The world the loop acts on.
pub trait Table {
    /// Take a depth observation of the table (for a real table: wait for a settled new frame).
    fn observe(&mut self) -> Result<Cloud, BoxError>;

    /// Which physical object a grasp at `detection` (from the latest observation) takes hold
    /// of; `None` if it is nothing that can be picked (a phantom segment).
    fn resolve(&self, detection: &Detection) -> Option<ObjectKey>;

    /// Put an object into a bin.
    fn pick(&mut self, object: ObjectKey, bin: Bin, request: &Request) -> Result<Reply, BoxError>;

    /// Move an object to a clear spot of the table with a new orientation, chosen with `seed`.
    fn move_to_clear_spot(
        &mut self,
        object: ObjectKey,
        seed: u64,
        request: &Request,
    ) -> Result<Reply, BoxError>;

    /// Objects still on the table; `None` when the table cannot know (a real table, where what
    /// is there is what the camera sees). A table that cannot count its objects cannot know
    /// their classes either: its episodes are logged, not scored.
    fn objects_on_table(&self) -> Option<Vec<ObjectKey>>;

    /// Ground truth, for scoring and logs only: the class index of an object, `None` if it is
    /// not of any trained class (or, on a table that cannot count, not known).
    fn truth(&self, object: ObjectKey) -> Option<usize>;
}
