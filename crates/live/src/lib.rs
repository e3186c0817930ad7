//! gpsort-live: the people and robots at a real table. The sorting loop's core
//! (`gpsort_sort::live`) says what to do in words and data and waits for an [`Operator`]'s
//! answer; this crate holds the two operators a real table has — the operator's web page, a
//! small local HTTP server a person follows and answers ([`page`]), and a robot reached over
//! ROS 2, instructions out and answers back as JSON on `std_msgs/String` topics ([`robot`]) —
//! and the table's camera: the frame sources, a folder frames arrive in ([`folder`]), a ROS 1
//! or ROS 2 topic or a recording ([`camera`]).
//!
//! It must not know how frames become objects — segmentation, descriptors, classifiers, the
//! simulator, the study, drawing (`gpsort-segment`, `gpsort-features`, `gpsort-classify`,
//! `gpsort-world`, `gpsort-compose`, `gpsort-show`, `gpsort-report`): it gets instructions,
//! pictures as PNG bytes and rows of plain data.
//!
//! [`Operator`]: gpsort_sort::live::Operator

pub mod camera;
pub mod folder;
pub mod page;
pub mod robot;

/// Why the page or the robot could not start.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The page's HTTP server could not bind or start.
    #[error("the operator page on {addr}: {why}")]
    Page {
        /// The address asked for.
        addr: String,
        /// What went wrong.
        why: String,
    },
    /// The robot's ROS 2 topics could not be set up.
    #[error("the robot's ROS 2 topics: {0}")]
    Ros2(String),
    /// A frame source could not be opened.
    #[error("{0}")]
    Source(String),
}
