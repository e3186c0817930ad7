//! What the loop needs from the world it acts on: the simulated table, or a robot.

use gpsort_cloud::{Cloud, Point};
use serde::Serialize;

use crate::perception::{BoxError, Detection};

/// Where a picked object goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Bin {
    /// The bin of one trained class.
    Class(usize),
    /// The bin for objects the system will not name.
    Unknown,
}

/// A physical object, as the table names it. Policies never see these: the loop uses them to
/// carry out actions and to score the episode.
pub type ObjectKey = u32;

/// The world the loop acts on.
pub trait Table {
    /// Take a depth observation of the table.
    fn observe(&mut self) -> Result<Cloud, BoxError>;

    /// Which physical object a grasp at `detection` (from the latest observation) takes hold
    /// of; `None` if it is nothing that can be picked (a phantom segment).
    fn resolve(&self, detection: &Detection) -> Option<ObjectKey>;

    /// Put an object into a bin.
    fn pick(&mut self, object: ObjectKey, bin: Bin) -> Result<(), BoxError>;

    /// Move an object to a clear spot of the table with a new orientation, chosen with `seed`.
    /// Returns where its centroid now is (in the observation frame), or `None` if there is no
    /// free space to put it.
    fn move_to_clear_spot(
        &mut self,
        object: ObjectKey,
        seed: u64,
    ) -> Result<Option<Point>, BoxError>;

    /// Objects still on the table.
    fn objects_on_table(&self) -> Vec<ObjectKey>;

    /// Ground truth, for scoring and logs only: the class index of an object, `None` if it is
    /// not of any trained class.
    fn truth(&self, object: ObjectKey) -> Option<usize>;
}
